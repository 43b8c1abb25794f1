//! The bake: for every (LOD, view, light L, observer distance d, camera distance D) of SPEC §3,
//! the probability that the LOD's faceting is visible (Qu & Meyer, "Faceting Artifact
//! Analysis", eq. 3 pooled per SPEC §2.9–2.10), written as one `facetlod-tables` table per model.
//!
//! Work is never done twice (see `docs/bake.md`):
//! * each (model, view, D) is rendered once — the reference's render and its response image
//!   serve every LOD; LOD 0 is not rendered again when it is the reference (its value is 0);
//! * one forward FFT of each faceting signal serves every (L, d) cell ([`crate::metric::MetricPlan`]);
//! * CSF filters are planned once per (window size, L, d) for each D and shared by all views
//!   and LODs;
//! * views run in parallel on a local `rayon` pool of `--jobs` threads; D is the outer loop, so
//!   only the images of the views in flight are alive (memory is bounded by the largest window
//!   times the thread count, not by the grid);
//! * per-view results are reduced in view order, so the bytes do not depend on `--jobs`.
//!
//! Settings: [`config`]; batch inputs: [`batch`]; content hash: [`hash`]; atomic writes:
//! [`write`](mod@write); the grid loop: `grid`.

pub mod batch;
pub mod chain;
pub mod config;
pub mod cost;
pub mod generated;
mod grid;
pub mod hash;
pub mod memory;
pub mod write;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::chain::LodError;
use crate::render::refine;
use crate::scene::{LoadOptions, Model};
pub use config::{BakeSettings, Preset};
use grid::{GridBake, GridValues, Renderers};

/// What a bake reads: the built-in demo or model files.
#[derive(Clone, Debug, PartialEq)]
pub enum ChainSource {
    /// The built-in procedural demo: the paper's cylinder at several tessellations.
    Demo,
    /// A glTF model (LOD 0) and where its coarser LODs come from.
    Files {
        /// LOD 0.
        model: PathBuf,
        /// LODs 1..
        lods: LodSource,
        /// A separate reference ("gold standard"); LOD 0 is the reference without one.
        reference: Option<PathBuf>,
    },
}

/// Where LODs 1.. come from (SPEC §1).
#[derive(Clone, Debug, PartialEq)]
pub enum LodSource {
    /// Separate files, finest first.
    Files(Vec<PathBuf>),
    /// meshoptimizer simplification of LOD 0 at these triangle ratios.
    Generate(Vec<f64>),
    /// Inside the model file: `*_LODn` nodes or `MSFT_lod`.
    Embedded,
}

/// One table to bake.
#[derive(Clone, Debug)]
pub struct BakeJob {
    /// Name in messages.
    pub name: String,
    /// The inputs.
    pub source: ChainSource,
    /// The table file to write.
    pub output: PathBuf,
    /// The validated settings.
    pub settings: BakeSettings,
}

impl BakeJob {
    /// The files the job reads (the model, its LOD files, the reference).
    pub fn inputs(&self) -> Vec<&Path> {
        match &self.source {
            ChainSource::Demo => Vec::new(),
            ChainSource::Files {
                model,
                lods,
                reference,
            } => {
                let mut v = vec![model.as_path()];
                if let LodSource::Files(files) = lods {
                    v.extend(files.iter().map(PathBuf::as_path));
                }
                v.extend(reference.as_deref());
                v
            }
        }
    }
}

/// Options that do not change the table's bytes (and are not hashed).
#[derive(Clone, Copy, Debug, Default)]
pub struct BakeOptions {
    /// Worker threads; 0 = one per core.
    pub jobs: usize,
    /// Rebake even when the existing table's content hash matches.
    pub force: bool,
    /// What loading the models may read (URI containment, file and image limits).
    pub load: LoadOptions,
    /// Memory limit in bytes ([`memory::plan`]); None: none.
    pub max_memory: Option<u64>,
    /// How the LODs the bake generates are written beside the table ([`generated`]).
    pub pack: crate::generate::pack::Pack,
}

/// Progress reporting (the CLI draws a bar or prints lines; tests pass [`NoProgress`]).
pub trait Progress: Sync {
    /// A job starts; `total` work units (pixels × views summed over distances).
    fn begin(&self, job: &str, total: u64);
    /// `amount` units are done; `what` describes the current step.
    fn advance(&self, amount: u64, what: &str);
    /// A warning (of the loader, the LOD builder or the bake).
    fn note(&self, message: &str);
    /// The job is over.
    fn end(&self);
    /// An informational message (a generated LOD's statistics, how a chain was made); by
    /// default passed to [`Progress::note`].
    fn info(&self, message: &str) {
        self.note(message);
    }
    /// Before a job's work: its estimated wall time ([`cost`]) and peak memory
    /// ([`memory::plan`], where planned). Nothing by default.
    fn estimated(&self, _job: &str, _estimate: &cost::TimeEstimate, _peak_memory: Option<u64>) {}
}

/// Reports nothing.
pub struct NoProgress;

impl Progress for NoProgress {
    fn begin(&self, _: &str, _: u64) {}
    fn advance(&self, _: u64, _: &str) {}
    fn note(&self, _: &str) {}
    fn end(&self) {}
}

/// Why a bake failed. Messages name the file and the part.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// Loading a model or building its LODs (the message names the file).
    #[error(transparent)]
    Lod(#[from] LodError),
    /// A model without LODs to compare and without a separate reference.
    #[error(
        "{}: no LODs to compare: give --lod FILE…, --generate-lods RATIOS, or a model with \
         *_LODn nodes or MSFT_lod",
        model.display()
    )]
    NoLods {
        /// LOD 0's file.
        model: PathBuf,
    },
    /// A generated LOD's file would replace a file facetlod did not write.
    #[error(
        "{}: exists and was not written by facetlod; the bake would write a generated LOD \
         there: move it, or choose another output",
        path.display()
    )]
    LodFileExists {
        /// The file.
        path: PathBuf,
    },
    /// A chain without models (only a [`Chain`] built by hand can be empty).
    #[error("{name}: the LOD chain is empty")]
    EmptyChain {
        /// The job's name.
        name: String,
    },
    /// Reading a file for the content hash.
    #[error(transparent)]
    Hash(#[from] hash::HashError),
    /// Rendering.
    #[error("rendering {model}")]
    Render {
        /// The model (LOD name).
        model: String,
        /// The cause.
        #[source]
        source: crate::render::RenderError,
    },
    /// A camera of the grid cannot be placed.
    #[error("{model}: placing the camera at D = {distance}")]
    Camera {
        /// The job's name.
        model: String,
        /// The camera distance (bounding radii).
        distance: f64,
        /// The cause.
        #[source]
        source: crate::camera::CameraError,
    },
    /// A chain built by hand whose names do not match its LODs.
    #[error("{name}: the chain has {lods} LODs but {names} names")]
    InconsistentChain {
        /// The job's name.
        name: String,
        /// LODs in the chain.
        lods: usize,
        /// Names in the chain.
        names: usize,
    },
    /// More LODs than the table format holds.
    #[error("{name}: {count} LODs is more than the table format's {max}")]
    TooManyLods {
        /// The job's name.
        name: String,
        /// LODs in the chain.
        count: usize,
        /// [`facetlod_tables::MAX_LODS`].
        max: usize,
    },
    /// The metric.
    #[error("{model}: the metric at D = {distance}")]
    Metric {
        /// The model (LOD name).
        model: String,
        /// The camera distance (bounding radii).
        distance: f64,
        /// The cause.
        #[source]
        source: crate::metric::MetricError,
    },
    /// The table writer refused the data.
    #[error("{path}: cannot build the table")]
    Table {
        /// The output file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: facetlod_tables::WriteError,
    },
    /// Writing the table.
    #[error(transparent)]
    Write(#[from] write::WriteError),
    /// The output file is one of the inputs (a typo in `-o` would replace a model).
    #[error(
        "{}: the output table would replace the input {}; choose another output",
        output.display(),
        input.display()
    )]
    OutputIsInput {
        /// The output.
        output: PathBuf,
        /// The input it names.
        input: PathBuf,
    },
    /// The thread pool.
    #[error("cannot start {0} worker threads")]
    Threads(usize),
    /// The bake's estimated peak memory is over the limit ([`memory::plan`]).
    #[error("{name}: {over}")]
    Memory {
        /// The job.
        name: String,
        /// The estimate and the limit.
        over: memory::OverLimit,
    },
}

/// A loaded LOD chain: the models to compare and the reference they are compared against.
pub struct Chain {
    /// LOD names (file stems, node names or generator descriptions), finest first.
    pub names: Vec<String>,
    /// The LODs, finest first.
    pub lods: Vec<Model>,
    /// A separate reference; `None` means LOD 0 is the reference.
    pub reference: Option<Model>,
    /// Loader and LOD-builder warnings.
    pub warnings: Vec<String>,
    /// Informational messages: the generated LODs' statistics.
    pub notes: Vec<String>,
}

impl Chain {
    /// The reference model.
    pub fn reference(&self) -> Option<&Model> {
        self.reference.as_ref().or(self.lods.first())
    }
}

/// Time split of one bake, all wall time: the grid loop alternates a rendering phase and a
/// metric phase (each using every worker thread), so `render + metric` is the loop's time.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timings {
    /// Loading models, building LODs, hashing (wall).
    pub load: Duration,
    /// BVH builds (wall).
    pub bvh: Duration,
    /// Cameras and base ray tracing (wall).
    pub render: Duration,
    /// Edge detection and refinement rendering (wall).
    pub refine: Duration,
    /// Filter planning, contrast, FFTs, CSF filtering, psychometric function, pooling (wall).
    pub metric: Duration,
    /// The metric's stages, thread time summed over the workers (the split of `metric`'s CPU
    /// time; filter planning, in `metric`, is not in it).
    pub metric_stages: crate::metric::StageTimes,
    /// Reducing the views' values into the table, encoding it and writing it (wall).
    pub write: Duration,
    /// Wall time of the whole bake.
    pub total: Duration,
}

/// One LOD in a bake's summary.
#[derive(Clone, Debug)]
pub struct LodReport {
    /// Its name.
    pub name: String,
    /// Triangle count.
    pub triangles: u32,
    /// Smallest probability over the grid (view aggregate).
    pub min: f64,
    /// Largest probability over the grid (view aggregate).
    pub max: f64,
}

/// What a finished bake reports.
#[derive(Clone, Debug)]
pub struct BakeReport {
    /// The job's name.
    pub name: String,
    /// The table written.
    pub output: PathBuf,
    /// Its content hash.
    pub hash: [u8; 32],
    /// Size of the table in bytes.
    pub bytes: usize,
    /// Per LOD.
    pub lods: Vec<LodReport>,
    /// Grid cells per LOD.
    pub cells: usize,
    /// Views rendered.
    pub views: usize,
    /// Rays traced in total (base and refinement).
    pub rays: u64,
    /// Edge pixels refined (summed over views and distances) and the rays that took.
    pub refinement: refine::Refinement,
    /// Time split.
    pub timings: Timings,
    /// Loader warnings.
    pub warnings: Vec<String>,
    /// The estimated peak memory in bytes ([`memory::plan`]).
    pub memory_estimate: u64,
    /// The camera distances the memory limit streamed ([`memory::Streamed`]), with their
    /// stored filters.
    pub streamed: Vec<(f64, memory::Streamed)>,
    /// The grid loop's wall time, estimated before it started ([`cost`]).
    pub time_estimate: Duration,
    /// The LOD files the bake generated and wrote beside the table ([`generated`]).
    pub lod_files: Vec<PathBuf>,
    /// How those LODs were made, in words (they record it in their `asset.extras.facetlod`).
    pub generated: Option<String>,
    /// Set when no simplification is invisible: the table has LOD 0 alone; why, in words.
    pub no_lods_needed: Option<String>,
}

/// The result of one job.
#[derive(Clone, Debug)]
pub enum BakeOutcome {
    /// The existing table has the same content hash (no `--force`).
    Skipped {
        /// The table.
        output: PathBuf,
        /// Its hash.
        hash: [u8; 32],
    },
    /// A new table was written.
    Baked(Box<BakeReport>),
}

/// The built-in demo's segment counts: the reference (LOD 0) and four coarser tessellations.
pub const DEMO_SEGMENTS: [u32; 5] = [256, 64, 48, 40, 32];

/// The content hash of a job (reads every input file, and every external file of a glTF that
/// `load` lets the loader read).
pub fn content_hash(job: &BakeJob, load: &LoadOptions) -> Result<[u8; 32], BakeError> {
    let mut h = hash::ContentHasher::new(u32::from(facetlod_tables::FORMAT_VERSION), &job.settings);
    match &job.source {
        ChainSource::Demo => {
            let desc = format!("demo cylinder chain, segments {DEMO_SEGMENTS:?}");
            h.field(b"demo", desc.as_bytes());
        }
        ChainSource::Files {
            model,
            lods,
            reference,
        } => {
            if let Some(r) = reference {
                h.file("reference", r, load)?;
            }
            h.file("LOD 0", model, load)?;
            match lods {
                LodSource::Files(files) => {
                    for (i, f) in files.iter().enumerate() {
                        h.file(&format!("LOD {}", i + 1), f, load)?;
                    }
                }
                LodSource::Generate(ratios) => {
                    h.field(b"generate", format!("{ratios:?}").as_bytes());
                }
                LodSource::Embedded => h.field(b"embedded", b""),
            }
        }
    }
    Ok(h.finish())
}

/// The content hash of an existing table at `path`, if it opens.
pub fn existing_hash(path: &Path) -> Option<[u8; 32]> {
    let bytes = facetlod_tables::read_file(path).ok()?;
    let table = facetlod_tables::Table::open(&bytes).ok()?;
    Some(*table.content_hash())
}

/// Runs one job: skip when unchanged, else load, bake and write atomically.
pub fn bake(
    job: &BakeJob,
    opts: &BakeOptions,
    progress: &dyn Progress,
) -> Result<BakeOutcome, BakeError> {
    let start = Instant::now();
    if let Some(input) = job
        .inputs()
        .into_iter()
        .find(|i| write::same_file(i, &job.output))
    {
        return Err(BakeError::OutputIsInput {
            output: job.output.clone(),
            input: input.to_path_buf(),
        });
    }
    let hash = content_hash(job, &opts.load)?;
    if !opts.force && existing_hash(&job.output) == Some(hash) && generated::files_present(job) {
        return Ok(BakeOutcome::Skipped {
            output: job.output.clone(),
            hash,
        });
    }
    let (chain, made) = match load_chain(&job.source, &opts.load) {
        Err(BakeError::NoLods { model })
            if matches!(
                job.source,
                ChainSource::Files {
                    lods: LodSource::Embedded,
                    reference: None,
                    ..
                }
            ) =>
        {
            generated::perceptual_chain(&model, job, opts, progress)?
        }
        other => (other?, generated::Made::of_source(&job.source)),
    };
    for w in &chain.warnings {
        progress.note(w);
    }
    for n in &chain.notes {
        progress.info(n);
    }
    let provenance = made.provenance(job, &chain, &hash);
    // Checked before the grid loop: a file in the way fails the job before the work.
    let lod_files = match made.generated() {
        true => generated::planned_files(job, &chain, opts.pack, provenance.as_ref())?,
        false => Vec::new(),
    };
    let load = start.elapsed();
    let mut baked = bake_chain_within(
        &job.name,
        &chain,
        &job.settings,
        hash,
        opts.jobs,
        opts.max_memory,
        progress,
    )?;
    let t_write = Instant::now();
    if made.generated() || matches!(made, generated::Made::NoneNeeded(_)) {
        // The LODs first: a table is never left without the chain it describes.
        generated::write_files(job, &lod_files, chain.lods.len())?;
    }
    write::write_atomic(&job.output, &baked.bytes)?;
    baked.timings.write += t_write.elapsed();
    baked.timings.load = load;
    baked.timings.total = start.elapsed();
    Ok(BakeOutcome::Baked(Box::new(BakeReport {
        name: job.name.clone(),
        output: job.output.clone(),
        hash,
        bytes: baked.bytes.len(),
        lods: baked.lods,
        cells: job.settings.cell_count(),
        views: job.settings.views.len(),
        rays: baked.rays,
        refinement: baked.refinement,
        timings: baked.timings,
        warnings: chain.warnings.clone(),
        memory_estimate: baked.memory_estimate,
        streamed: baked.streamed,
        time_estimate: baked.time_estimate,
        lod_files: lod_files.into_iter().map(|(p, _)| p).collect(),
        generated: made.describe(&chain),
        no_lods_needed: match made {
            generated::Made::NoneNeeded(why) => Some(why),
            _ => None,
        },
    })))
}

/// Loads a chain (models, LODs, reference); `load`: what the loads may read.
pub fn load_chain(source: &ChainSource, load: &LoadOptions) -> Result<Chain, BakeError> {
    chain::load_chain(source, load)
}

/// The bytes of a baked table and its statistics.
pub struct Baked {
    /// The table file's bytes.
    pub bytes: Vec<u8>,
    /// Per LOD.
    pub lods: Vec<LodReport>,
    /// Rays traced (base and refinement).
    pub rays: u64,
    /// Edge pixels refined (summed over views and distances) and the rays that took.
    pub refinement: refine::Refinement,
    /// Time split (`load` and `total` left for the caller).
    pub timings: Timings,
    /// The estimated peak memory in bytes ([`memory::plan`]).
    pub memory_estimate: u64,
    /// The camera distances the memory limit streamed ([`memory::Streamed`]), with their
    /// stored filters.
    pub streamed: Vec<(f64, memory::Streamed)>,
    /// The grid loop's wall time, estimated before it started ([`cost`]).
    pub time_estimate: Duration,
}

/// Bakes a loaded chain into table bytes, with `jobs` threads (0 = one per core).
pub fn bake_chain(
    name: &str,
    chain: &Chain,
    s: &BakeSettings,
    hash: [u8; 32],
    jobs: usize,
    progress: &dyn Progress,
) -> Result<Baked, BakeError> {
    bake_chain_within(name, chain, s, hash, jobs, None, progress)
}

/// [`bake_chain`] within `max_memory` bytes: fewer views in flight where the window is large,
/// streamed distances (one LOD's images at a time) where one view is still too much, and an
/// error before any work when even that would not fit ([`memory::plan`]). The table's bytes do
/// not depend on the limit.
pub fn bake_chain_within(
    name: &str,
    chain: &Chain,
    s: &BakeSettings,
    hash: [u8; 32],
    jobs: usize,
    max_memory: Option<u64>,
    progress: &dyn Progress,
) -> Result<Baked, BakeError> {
    if chain.reference.is_none() && chain.lods.len() == 1 {
        // LOD 0 alone, the reference: its values are exactly 0 (SPEC §3), nothing to render.
        checked_reference(name, chain)?;
        let t = Instant::now();
        let block = s.cell_count();
        let aggregate = vec![0.0; block];
        let per_view = s
            .per_view
            .then(|| vec![0.0; facetlod_tables::VIEW_COUNT * block]);
        let lods = lod_reports(chain, &aggregate);
        let bytes = encode(name, s, hash, &lods, aggregate, per_view)?;
        return Ok(Baked {
            bytes,
            lods,
            rays: 0,
            refinement: refine::Refinement::default(),
            timings: Timings {
                write: t.elapsed(),
                ..Timings::default()
            },
            memory_estimate: 0,
            streamed: Vec::new(),
            time_estimate: Duration::ZERO,
        });
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("facetlod-bake-{i}"))
        .build()
        .map_err(|_| BakeError::Threads(jobs))?;
    pool.install(|| {
        let mem =
            memory::plan(chain, s, rayon::current_num_threads(), max_memory).map_err(|over| {
                BakeError::Memory {
                    name: name.to_owned(),
                    over,
                }
            })?;
        bake_chain_in_pool(name, chain, s, hash, &mem, progress)
    })
}

/// The view-aggregated probabilities of `chain` over `s`'s grid, in the table's order
/// ([`facetlod_tables::Grid::index`]) and clamped as the table stores them, without encoding a
/// table: what [`crate::generate`] evaluates per candidate LOD. Runs on the current rayon pool
/// (`ThreadPool::install` picks the threads); no memory limit.
pub fn probabilities(
    name: &str,
    chain: &Chain,
    s: &BakeSettings,
    progress: &dyn Progress,
) -> Result<Vec<f64>, BakeError> {
    probabilities_until(name, chain, s, None, progress).map(|(v, _)| v)
}

/// [`probabilities`] that may stop a distance early once every LOD besides the reference is
/// certainly over `stop_above` in every cell (see the grid loop's `stop_above`): then the values
/// of that distance are lower bounds over the threshold and the flag is true. The stop does not
/// depend on the thread count.
pub fn probabilities_until(
    name: &str,
    chain: &Chain,
    s: &BakeSettings,
    stop_above: Option<f64>,
    progress: &dyn Progress,
) -> Result<(Vec<f64>, bool), BakeError> {
    let reference = checked_reference(name, chain)?;
    let mem = memory::plan(chain, s, rayon::current_num_threads(), None).map_err(|over| {
        BakeError::Memory {
            name: name.to_owned(),
            over,
        }
    })?;
    let renderers = Renderers::new(chain)?;
    let mut grid =
        GridBake::new(name, chain, reference, s, &renderers, progress).with_memory_plan(&mem);
    if let Some(t) = stop_above {
        grid = grid.stop_above(t);
    }
    let out = grid.run()?;
    let mut values = out.aggregate;
    clamp_probabilities(&mut values);
    Ok((values, out.lower_bounds))
}

/// [`bake_chain`] on the current thread pool: the renderers, the grid loop, the table.
fn bake_chain_in_pool(
    name: &str,
    chain: &Chain,
    s: &BakeSettings,
    hash: [u8; 32],
    mem: &memory::MemoryPlan,
    progress: &dyn Progress,
) -> Result<Baked, BakeError> {
    let reference = checked_reference(name, chain)?;
    let renderers = Renderers::new(chain)?;
    let values = GridBake::new(name, chain, reference, s, &renderers, progress)
        .with_memory_plan(mem)
        .with_probe()
        .run()?;
    let mut baked = finish_table(name, chain, s, hash, values)?;
    baked.memory_estimate = mem.peak;
    baked.streamed = mem
        .distances
        .iter()
        .filter_map(|d| Some((d.distance, d.streamed?)))
        .collect();
    Ok(baked)
}

/// The chain's reference, after checking it has 1 to [`facetlod_tables::MAX_LODS`] LODs.
fn checked_reference<'a>(name: &str, chain: &'a Chain) -> Result<&'a Model, BakeError> {
    let reference = chain.reference().ok_or_else(|| BakeError::EmptyChain {
        name: name.to_owned(),
    })?;
    let n_lods = chain.lods.len();
    if n_lods == 0 {
        return Err(BakeError::EmptyChain {
            name: name.to_owned(),
        });
    }
    if chain.names.len() != n_lods {
        return Err(BakeError::InconsistentChain {
            name: name.to_owned(),
            lods: n_lods,
            names: chain.names.len(),
        });
    }
    if n_lods > facetlod_tables::MAX_LODS {
        return Err(BakeError::TooManyLods {
            name: name.to_owned(),
            count: n_lods,
            max: facetlod_tables::MAX_LODS,
        });
    }
    Ok(reference)
}

/// The table of the grid loop's values: clamped, reported per LOD and encoded (the `write`
/// time; writing the file is the caller's).
fn finish_table(
    name: &str,
    chain: &Chain,
    s: &BakeSettings,
    hash: [u8; 32],
    values: GridValues,
) -> Result<Baked, BakeError> {
    let t_write = Instant::now();
    let GridValues {
        mut aggregate,
        mut per_view,
        stats,
        estimate,
        ..
    } = values;
    clamp_probabilities(&mut aggregate);
    if let Some(pv) = per_view.as_mut() {
        clamp_probabilities(pv);
    }
    let lods = lod_reports(chain, &aggregate);
    let bytes = encode(name, s, hash, &lods, aggregate, per_view)?;
    let timings = Timings {
        bvh: stats.bvh,
        render: stats.render,
        metric_stages: stats.metric_stages,
        refine: stats.refine,
        metric: stats.metric,
        write: stats.reduce + t_write.elapsed(),
        ..Timings::default()
    };
    Ok(Baked {
        bytes,
        lods,
        rays: stats.rays + stats.refinement.rays,
        refinement: stats.refinement,
        timings,
        memory_estimate: 0,
        streamed: Vec::new(),
        time_estimate: estimate.wall(),
    })
}

/// The table's bytes: `s`'s axes and metadata, the LODs' triangle counts, the values.
fn encode(
    name: &str,
    s: &BakeSettings,
    hash: [u8; 32],
    lods: &[LodReport],
    probabilities: Vec<f64>,
    per_view: Option<Vec<f64>>,
) -> Result<Vec<u8>, BakeError> {
    let input = facetlod_tables::TableInput {
        light: s.lights.clone(),
        observer: s.observer_distances.clone(),
        camera: s.camera_distances.clone(),
        triangle_counts: lods.iter().map(|l| l.triangles).collect(),
        metadata: s.metadata(hash),
        probabilities,
        per_view,
    };
    facetlod_tables::write_table(&input).map_err(|source| BakeError::Table {
        path: PathBuf::from(name),
        source,
    })
}

/// Probabilities into [0, 1]; a non-finite one becomes 1.
fn clamp_probabilities(values: &mut [f64]) {
    for v in values {
        *v = if v.is_finite() {
            v.clamp(0.0, 1.0)
        } else {
            1.0
        };
    }
}

/// Each LOD's name, triangle count and range over `aggregate` (table order, LOD fastest).
fn lod_reports(chain: &Chain, aggregate: &[f64]) -> Vec<LodReport> {
    let n_lods = chain.lods.len();
    (0..n_lods)
        .map(|li| {
            let vals = aggregate.iter().skip(li).step_by(n_lods);
            let (min, max) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
            LodReport {
                name: chain.names[li].clone(),
                triangles: chain.lods[li].triangle_count().min(u32::MAX as usize) as u32,
                min,
                max,
            }
        })
        .collect()
}

/// Writes `values[lod][light][obs]` of camera distance `ci` into a table-ordered block `out`
/// (the one index rule, [`facetlod_tables::Grid::index`]).
fn scatter(out: &mut [f64], grid: &facetlod_tables::Grid, values: &[f64], ci: usize) {
    let (nl, no) = (grid.lights, grid.observers);
    for lod in 0..grid.lods {
        for l in 0..nl {
            for o in 0..no {
                if let (Some(i), Some(&v)) = (
                    grid.index(l, o, ci, lod),
                    values.get((lod * nl + l) * no + o),
                ) {
                    out[i] = v;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hand_built_chain_with_missing_names_is_an_error_not_a_panic() {
        let lods = crate::procedural::cylinder_chain(&[16, 8]);
        let chain = Chain {
            names: vec!["only one".into()],
            lods,
            reference: None,
            warnings: Vec::new(),
            notes: Vec::new(),
        };
        let s = config::Preset::Preview.settings();
        let e = bake_chain("hand", &chain, &s, [0; 32], 1, &NoProgress);
        assert!(matches!(
            e,
            Err(BakeError::InconsistentChain {
                lods: 2,
                names: 1,
                ..
            })
        ));
    }

    #[test]
    fn the_cameras_views_are_the_tables_views_in_order() {
        // View index `k` of the settings and per-view block `k` of the table are one camera.
        let cams = crate::camera::view_directions();
        for (k, v) in facetlod_tables::VIEW_DIRECTIONS.iter().enumerate() {
            assert!(cams[k].distance(glam::Vec3::from(*v)) < 1e-6, "view {k}");
        }
    }

    #[test]
    fn scatter_matches_the_table_layout() {
        // values[lod][light][obs] of camera distance 1 of a 2 × 3 × 2 grid with 2 LODs.
        let (nl, no, nc, nlod) = (2, 3, 2, 2);
        let values: Vec<f64> = (0..nlod * nl * no).map(|i| i as f64).collect();
        let mut out = vec![-1.0; nl * no * nc * nlod];
        let grid = facetlod_tables::Grid {
            lights: nl,
            observers: no,
            cameras: nc,
            lods: nlod,
        };
        scatter(&mut out, &grid, &values, 1);
        for lod in 0..nlod {
            for l in 0..nl {
                for o in 0..no {
                    let idx = ((l * no + o) * nc + 1) * nlod + lod; // tables' TableInput order
                    assert_eq!(out[idx], values[(lod * nl + l) * no + o]);
                }
            }
        }
        assert_eq!(
            out.iter().filter(|v| **v < 0.0).count(),
            nl * no * nlod,
            "D = 0 untouched"
        );
    }
}
