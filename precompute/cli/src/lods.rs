//! `facetlod lods MODEL`: perceptual LOD generation ([`facetlod_bake::generate`]): for each target camera
//! distance, the coarsest simplification of the model that is invisible there, written as LOD
//! files, with an optional table of the generated chain baked in the same run.

use std::path::{Path, PathBuf};

use clap::Args;
use facetlod_bake::bake::{self, hash::ContentHasher};
use facetlod_bake::generate::pack::{self, Pack};
use facetlod_bake::generate::{self, Generation, LodsSettings};
use facetlod_bake::scene::{self, file_stem};
use facetlod_bake::write;

use crate::check;

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod lods bunny.glb                                # LODs for D = 8, 16, 32, 64, 128 -> bunny_LOD1.glb …
  facetlod lods bunny.glb --at 6,12,24 --threshold 0.1 --out-dir lods/
  facetlod lods bunny.glb --count 3 --preset preview --table bunny.facetlod
  facetlod lods bunny.glb --budget 20000 --preset preview   # the fewest LODs averaging ≤ 20,000 triangles
  facetlod lods bunny.glb --display phone-6               # LODs for a phone's pitch, distance and light
  facetlod lods ship.glb --pack nodes                    # one ship_lods.glb with ship_LOD0 … nodes";

/// `facetlod lods`.
#[derive(Debug, Args)]
pub struct LodsArgs {
    /// LOD 0's model file (.glb/.gltf).
    pub model: PathBuf,
    /// Target camera distances D_k in bounding radii (at the reference projection), increasing:
    /// LOD k switches in at D_k. Default: 8,16,32,64,128.
    #[arg(
        long,
        value_name = "D,..",
        value_delimiter = ',',
        conflicts_with = "count"
    )]
    pub at: Option<Vec<f64>>,
    /// The first N distances of the octave ladder 8, 16, 32, … (instead of --at).
    #[arg(long, value_name = "N", conflicts_with = "budget")]
    pub count: Option<usize>,
    /// Instead of distances: the chain with the fewest LODs whose average triangles drawn over
    /// the camera axis (`tune`'s definition) stays under this many, every LOD invisible where it
    /// switches in (candidates every half octave from D = 4).
    #[arg(long, value_name = "TRIANGLES", conflicts_with = "at")]
    pub budget: Option<f64>,
    /// Light level L in cd/m² (default 100, or the --display preset's).
    #[arg(long, value_name = "L")]
    pub light: Option<f64>,
    /// Observer distance d in metres (default 0.5, or the --display preset's).
    #[arg(long, value_name = "M")]
    pub observer: Option<f64>,
    /// A display preset: LODs for its pixel pitch, typical viewing distance and light level
    /// (--pixel-pitch, --observer and --light override each).
    #[arg(long, value_enum, value_name = "PRESET")]
    pub display: Option<crate::display::DisplayPreset>,
    /// Visibility threshold τ: each LOD's probability at its distance stays ≤ τ.
    #[arg(long, short, value_name = "T", default_value_t = generate::DEFAULT_THRESHOLD)]
    pub threshold: f64,
    /// The search ends when its bracket of triangle counts is within this fraction.
    #[arg(long, value_name = "F", default_value_t = generate::DEFAULT_TOLERANCE)]
    pub tolerance: f64,
    /// … or when a candidate meets τ within this probability (0: never).
    #[arg(long, value_name = "P", default_value_t = generate::PROBABILITY_TOLERANCE)]
    pub probability_tolerance: f64,
    /// Metric evaluations per LOD at most.
    #[arg(long, value_name = "N", default_value_t = generate::DEFAULT_MAX_EVALUATIONS)]
    pub max_evaluations: usize,
    /// Where the LOD files go (default: the current directory).
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// How the chain is written: one file per LOD, `_LODn` nodes or `MSFT_lod` in one file.
    #[arg(long, value_enum, default_value_t = Pack::Files)]
    pub pack: Pack,
    /// Also bake the generated chain's table (over the settings' grid) to this file.
    #[arg(long, value_name = "FILE")]
    pub table: Option<PathBuf>,
    /// Threads, progress, what loading may read, and the rendering and metric settings (and the
    /// grid of --table).
    #[command(flatten)]
    pub run: crate::RunArgs,
}

/// The distances of `--at` / `--count` (default: [`generate::DEFAULT_DISTANCES`]).
fn distances(a: &LodsArgs) -> anyhow::Result<Vec<f64>> {
    match (&a.at, a.count) {
        (Some(at), _) => Ok(at.clone()),
        (None, Some(n)) => {
            if n == 0 || n >= facetlod_tables::MAX_LODS {
                anyhow::bail!(
                    "--count {n}: give 1 to {} LODs besides LOD 0",
                    facetlod_tables::MAX_LODS - 1
                );
            }
            Ok((0..n).map(|k| 8.0 * 2f64.powi(k as i32)).collect())
        }
        (None, None) => Ok(generate::DEFAULT_DISTANCES.to_vec()),
    }
}

/// What the per-evaluation lines say, printed before them.
pub(crate) const LEGEND: &str = "  each line: a candidate LOD (D = its target distance), its \
triangles and its probability of visibility P at D; `P = x` is the probability over every view, \
`P > x` a lower bound: the first views alone already put it over τ, so the search stopped \
rendering that candidate early (it is too coarse either way)";

/// Per-evaluation lines on standard error (one per candidate scored), unless quiet.
struct Lines {
    quiet: bool,
}

impl bake::Progress for Lines {
    fn begin(&self, job: &str, total: u64) {
        if !self.quiet {
            eprintln!("{job}: searching (at most {total} metric evaluations)");
            eprintln!("{LEGEND}");
        }
    }
    fn advance(&self, amount: u64, what: &str) {
        if !self.quiet && amount > 0 && !what.is_empty() {
            eprintln!("  {what}");
        }
    }
    fn note(&self, message: &str) {
        if !self.quiet {
            eprintln!("  -> {message}");
        }
    }
    fn end(&self) {}
}

/// The files of a generation: `(path, bytes)` per output.
fn outputs(g: &Generation, stem: &str, dir: &Path, pack_as: Pack) -> Vec<(PathBuf, Vec<u8>)> {
    pack::chain_files(&g.chain(stem).lods, stem, dir, pack_as, None)
}

pub(super) fn run(a: LodsArgs) -> anyhow::Result<()> {
    check::probability("--threshold", a.threshold)?;
    let jobs = a.run.jobs()?.unwrap_or(0);
    let (mut settings, (near, far)) = lods_settings(&a)?;
    let load = a.run.load.options()?;
    if !a.model.is_file() {
        anyhow::bail!("{}: no such file", a.model.display());
    }
    let loaded = scene::load_with(&a.model, &load)?;
    for w in &loaded.warnings {
        eprintln!("warning: {}", crate::shorten_long_words(w));
    }
    let recompute = loaded.stats.file_normals == 0;
    let stem = file_stem(&a.model);
    let dir = a.out_dir.clone().unwrap_or_else(|| PathBuf::from("."));
    refuse_replacing_the_model(&a, &stem, &dir, settings.distances.len())?;
    let progress = Lines { quiet: a.run.quiet };
    let mut g = generate::generate(&loaded.model, recompute, &settings, jobs, &progress)?;
    if let Some(budget) = a.budget {
        let lod0_triangles = loaded.model.triangle_count();
        g = within_budget(g, budget, (near, far), lod0_triangles, &mut settings)?;
    }
    write_lods(&g, &stem, &dir, a.pack, jobs, &settings)?;
    if let Some(table) = &a.table {
        bake_table(&a, table, &g, &stem, &settings, &load, jobs)?;
    }
    Ok(())
}

/// The search's settings from the flags (the --display preset's pitch, light and distance where
/// no flag gives them), and the near and far ends of the settings' camera axis.
fn lods_settings(a: &LodsArgs) -> anyhow::Result<(LodsSettings, (f64, f64))> {
    let mut bake_settings = a.run.settings.resolve()?;
    let preset = a.display.map(crate::display::DisplayPreset::viewing);
    if let (Some(v), None) = (preset, a.run.settings.metric.pixel_pitch) {
        bake_settings.pixel_pitch = f64::from(v.display.pixel_pitch_m);
    }
    let light = a
        .light
        .or(preset.map(|v| f64::from(v.light)))
        .unwrap_or(generate::DEFAULT_LIGHT);
    let observer = a
        .observer
        .or(preset.map(|v| f64::from(v.observer_m)))
        .unwrap_or(generate::DEFAULT_OBSERVER);
    let (near, far) = (
        bake_settings
            .camera_distances
            .first()
            .copied()
            .unwrap_or(2.0),
        bake_settings
            .camera_distances
            .last()
            .copied()
            .unwrap_or(256.0),
    );
    if let Some(b) = a.budget {
        if !(b.is_finite() && b > 0.0) {
            anyhow::bail!("--budget {b} must be a positive number of triangles");
        }
    }
    let settings = LodsSettings {
        distances: match a.budget {
            Some(_) => generate::budget_distances(far),
            None => distances(a)?,
        },
        light,
        observer,
        threshold: a.threshold,
        max_evaluations: a.max_evaluations,
        tolerance: a.tolerance,
        probability_tolerance: a.probability_tolerance,
        ..LodsSettings::new(bake_settings)
    };
    settings.validate()?;
    Ok((settings, (near, far)))
}

/// Refuses a run whose LOD files (`count` of them, or one packed file) or table would replace the
/// model.
fn refuse_replacing_the_model(
    a: &LodsArgs,
    stem: &str,
    dir: &Path,
    count: usize,
) -> anyhow::Result<()> {
    let planned: Vec<PathBuf> = match a.pack {
        Pack::Files => (1..=count)
            .map(|k| dir.join(format!("{stem}_LOD{k}.glb")))
            .collect(),
        _ => vec![dir.join(format!("{stem}_lods.glb"))],
    };
    for p in planned.iter().chain(a.table.iter()) {
        if write::same_file(p, &a.model) {
            anyhow::bail!(
                "{} is the input model; choose another --out-dir or --table",
                p.display()
            );
        }
    }
    Ok(())
}

/// `--budget`: the generation cut to the cheapest chain of invisible LODs that averages under
/// `budget` triangles over the camera axis `near … far` (and `settings.distances` to its
/// distances), with its line on standard output.
fn within_budget(
    g: Generation,
    budget: f64,
    (near, far): (f64, f64),
    lod0_triangles: usize,
    settings: &mut LodsSettings,
) -> anyhow::Result<Generation> {
    let Some((keep, average)) = g.cheapest_within(budget, near, far) else {
        let all: Vec<usize> = (0..g.lods().count()).collect();
        anyhow::bail!(
            "--budget {budget}: no chain of invisible LODs gets under it; the finest one \
             the search found (all {} LODs, from D = 4 on every half octave) averages {:.0} \
             triangles over D = {near} … {far} (LOD 0 has {})",
            all.len(),
            g.average_triangles(&all, near, far),
            lod0_triangles
        );
    };
    if keep.is_empty() {
        anyhow::bail!(
            "--budget {budget} is not below LOD 0's {} triangles: no LOD is needed",
            lod0_triangles
        );
    }
    let g = g.keep(&keep);
    settings.distances = g.lods().map(|(_, s)| s.distance).collect();
    outln!(
        "budget {budget} triangles: {} LODs, switching in at D = {:?}, average {average:.0} \
         triangles drawn over D = {near} … {far}",
        keep.len(),
        settings.distances
    );
    Ok(g)
}

/// Writes the generated LOD files into `dir` and prints the search's lines; an error when no LOD
/// could be made invisible.
fn write_lods(
    g: &Generation,
    stem: &str,
    dir: &Path,
    pack_as: Pack,
    jobs: usize,
    settings: &LodsSettings,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("creating {}: {e}", dir.display()))?;
    let files = if g.lods().next().is_some() {
        outputs(g, stem, dir, pack_as)
    } else {
        Vec::new()
    };
    for (path, bytes) in &files {
        write::write_atomic(path, bytes)?;
    }
    for line in g.report_lines() {
        outln!("{line}");
    }
    outln!(
        "{} LODs in {:.1} s ({} metric evaluations, {} threads)",
        g.lods().count(),
        g.seconds,
        g.evaluations(),
        if jobs == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            jobs
        }
    );
    for (path, _) in &files {
        outln!("wrote {}", path.display());
    }
    if g.lods().next().is_none() {
        anyhow::bail!(
            "no LOD could be made invisible at any of the distances {:?} (τ = {}); nothing \
             written: try farther distances or a higher threshold",
            settings.distances,
            settings.threshold
        );
    }
    Ok(())
}

/// `--table`: bakes the generated chain's table over the settings' grid with the search's own
/// cells added.
fn bake_table(
    a: &LodsArgs,
    table: &Path,
    g: &Generation,
    stem: &str,
    settings: &LodsSettings,
    load: &scene::LoadOptions,
    jobs: usize,
) -> anyhow::Result<()> {
    let chain = g.chain(stem);
    // The table holds the search's own cells: L, d and every D_k on its axes.
    let (bake_settings, added) = settings.table_settings()?;
    if !added.is_empty() && !a.run.quiet {
        eprintln!(
            "the table's grid gets the search's cells: {}",
            added.join(", ")
        );
    }
    let mut h = ContentHasher::new(u32::from(facetlod_tables::FORMAT_VERSION), &bake_settings);
    h.file("LOD 0", &a.model, load)?;
    h.field(
        b"lods",
        format!(
            "{:?} {} {} {} {} {} {}",
            settings.distances,
            settings.light,
            settings.observer,
            settings.threshold,
            settings.max_evaluations,
            settings.tolerance,
            settings.probability_tolerance
        )
        .as_bytes(),
    );
    let reporter = crate::bake::Reporter::new(a.run.quiet);
    let baked = bake::bake_chain(stem, &chain, &bake_settings, h.finish(), jobs, &reporter)?;
    write::write_atomic(table, &baked.bytes)?;
    outln!(
        "wrote {} ({} LODs, {} bytes)",
        table.display(),
        chain.lods.len(),
        baked.bytes.len()
    );
    Ok(())
}
