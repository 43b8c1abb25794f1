//! LODs a bake makes itself: meshoptimizer at the `--generate-lods` ratios, or, for a model
//! given without any LODs, the perceptual search of [`crate::generate`]. The bake keeps them: they
//! are written beside the table (`NAME_LOD1.glb` … or one `NAME_lods.glb`, [`pack`]), each file
//! recording how it was made (`asset.extras.facetlod`: the method, its ratios or target
//! triangle counts and search settings, the simplifier's version, the table's content hash),
//! so that `export`, `report` and `signal` find the chain from the table's name and a rebake
//! reproduces it. A model that no simplification can replace invisibly gets a one-LOD table.

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use super::{BakeJob, BakeOptions};
use crate::chain::{Chain, ChainSource, LodSource};
use crate::chain::{LodError, SIMPLIFIER};
use crate::error::BakeError;
use crate::generate::pack::{self, Pack};
use crate::generate::{LodsSettings, MIN_TRIANGLES};
use crate::progress::Progress;
use crate::scene::file_stem;

/// How a bake's chain came to be.
#[derive(Clone, Debug)]
pub(super) enum Made {
    /// Given: LOD files, the model's own `*_LODn` nodes or `MSFT_lod`, or the demo.
    Given,
    /// meshoptimizer at these triangle ratios (`--generate-lods`).
    Ratios(Vec<f64>),
    /// The perceptual search (a model without LODs): its settings and, per generated LOD, the
    /// target distance, the simplifier's target triangle count, its rung and the probability.
    Search {
        settings: Box<LodsSettings>,
        lods: Vec<(f64, usize, &'static str, f64)>,
    },
    /// No simplification is invisible: the table has LOD 0 alone. The reason, in words.
    NoneNeeded(String),
}

impl Made {
    /// How a job's loaded chain was made, when it was loaded by [`super::load_chain`].
    pub(super) fn of_source(source: &ChainSource) -> Made {
        match source {
            ChainSource::Files {
                lods: LodSource::Generate(r),
                ..
            } => Made::Ratios(r.clone()),
            _ => Made::Given,
        }
    }

    /// Whether the bake made LODs it must write.
    pub(super) fn generated(&self) -> bool {
        matches!(self, Made::Ratios(_) | Made::Search { .. })
    }

    /// The record of how the LODs were made (the files' `asset.extras.facetlod`); `None` for a
    /// chain the bake did not make. Deterministic: the same inputs give the same record.
    pub(super) fn provenance(
        &self,
        job: &BakeJob,
        chain: &Chain,
        hash: &[u8; 32],
    ) -> Option<Value> {
        let lod0 = chain.lods.first()?.triangle_count();
        let model = match &job.source {
            ChainSource::Files { model, .. } => {
                model.file_name().map(|n| n.to_string_lossy().into_owned())
            }
            ChainSource::Demo => None,
        };
        let triangles = |k: usize| chain.lods.get(k).map(|m| m.triangle_count());
        let (method, lods, search) = match self {
            Made::Given | Made::NoneNeeded(_) => return None,
            Made::Ratios(ratios) => {
                let lods: Vec<Value> = ratios
                    .iter()
                    .enumerate()
                    .map(|(i, &r)| {
                        json!({
                            "lod": i + 1,
                            "ratio": r,
                            "target_triangles": ((r * lod0 as f64).round() as usize).max(1),
                            "triangles": triangles(i + 1),
                        })
                    })
                    .collect();
                ("ratios", lods, Value::Null)
            }
            Made::Search { settings, lods } => {
                let lods: Vec<Value> = lods
                    .iter()
                    .enumerate()
                    .map(|(i, &(distance, target, rung, p))| {
                        json!({
                            "lod": i + 1,
                            "distance": distance,
                            "target_triangles": target,
                            "ratio": target as f64 / lod0.max(1) as f64,
                            "triangles": triangles(i + 1),
                            "simplifier_rung": rung,
                            "probability": p,
                        })
                    })
                    .collect();
                let search = json!({
                    "distances": settings.distances,
                    "light": settings.light,
                    "observer": settings.observer,
                    "threshold": settings.threshold,
                    "max_evaluations": settings.max_evaluations,
                    "tolerance": settings.tolerance,
                    "probability_tolerance": settings.probability_tolerance,
                    "simplify": settings.simplify,
                });
                ("perceptual search", lods, search)
            }
        };
        Some(json!({
            "made_by": concat!("facetlod bake ", env!("CARGO_PKG_VERSION")),
            "method": method,
            "model": model,
            "lod0_triangles": lod0,
            "lods": lods,
            "search": search,
            "simplifier": SIMPLIFIER,
            "table_content_hash": super::hash::hex(hash),
        }))
    }

    /// The record in one line of words, for the bake's summary (`None` as in
    /// [`Self::provenance`]).
    pub(super) fn describe(&self, chain: &Chain) -> Option<String> {
        let lod0 = chain.lods.first()?.triangle_count().max(1);
        match self {
            Made::Given | Made::NoneNeeded(_) => None,
            Made::Ratios(r) => Some(format!(
                "LODs generated at the ratios {r:?} of LOD 0 by {SIMPLIFIER}"
            )),
            Made::Search { settings, lods } => {
                let targets: Vec<String> = lods
                    .iter()
                    .zip(chain.lods.iter().skip(1))
                    .map(|((d, t, _, _), m)| {
                        format!(
                            "D = {d}: {} triangles (target {t} = {:.4} of LOD 0)",
                            m.triangle_count(),
                            *t as f64 / lod0 as f64
                        )
                    })
                    .collect();
                Some(format!(
                    "LODs generated by the perceptual search (L = {} cd/m², d = {} m, τ = {}) \
                     with {SIMPLIFIER}, targets {}",
                    settings.light,
                    settings.observer,
                    settings.threshold,
                    targets.join(", ")
                ))
            }
        }
    }
}

/// The LOD files a bake writes for its generated chain, as `(path, bytes)`, checked before the
/// grid loop: none may be one of the job's inputs, and an existing file is replaced only when
/// facetlod wrote it ([`pack::made_by_facetlod`]).
pub(super) fn planned_files(
    job: &BakeJob,
    chain: &Chain,
    pack_as: Pack,
    provenance: Option<&Value>,
) -> Result<Vec<(PathBuf, Vec<u8>)>, BakeError> {
    let (dir, stem) = beside(&job.output);
    let files = pack::chain_files(&chain.lods, &stem, &dir, pack_as, provenance);
    for (path, _) in &files {
        if let Some(input) = job
            .inputs()
            .into_iter()
            .find(|i| crate::write::same_file(i, path))
        {
            return Err(BakeError::OutputIsInput {
                output: path.clone(),
                input: input.to_path_buf(),
            });
        }
        if path.exists() && !pack::made_by_facetlod(path) {
            return Err(BakeError::LodFileExists { path: path.clone() });
        }
    }
    Ok(files)
}

/// Writes the planned files, then removes the generated LOD files of an earlier bake of this
/// table that the new chain no longer has (`NAME_LODk.glb` past its last LOD, written by
/// facetlod), so the files beside a table are always its chain.
pub(super) fn write_files(
    job: &BakeJob,
    files: &[(PathBuf, Vec<u8>)],
    lods: usize,
) -> Result<(), BakeError> {
    for (path, bytes) in files {
        crate::write::write_atomic(path, bytes)?;
    }
    let (dir, stem) = beside(&job.output);
    let first_file = pack::lod_path(&dir, &stem, 1);
    let first = if files.iter().any(|(p, _)| *p == first_file) {
        lods.max(2)
    } else {
        1
    };
    for k in first..facetlod_tables::MAX_LODS {
        let stale = pack::lod_path(&dir, &stem, k);
        if files.iter().any(|(p, _)| *p == stale) {
            continue;
        }
        if !stale.exists() {
            break;
        }
        if pack::made_by_facetlod(&stale) {
            let _ = std::fs::remove_file(&stale);
        }
    }
    Ok(())
}

/// Whether the LOD files of a `--generate-lods` job's table are beside it (an unchanged table
/// whose generated LODs were removed is rebaked, which writes them again). Other jobs: true.
pub(super) fn files_present(job: &BakeJob) -> bool {
    match &job.source {
        ChainSource::Files {
            lods: LodSource::Generate(_),
            ..
        } => {
            let (dir, stem) = beside(&job.output);
            pack::find_chain(&dir, &stem).is_some()
        }
        _ => true,
    }
}

/// The folder and the name the generated chain of table `output` has: the table's own.
pub fn beside(output: &Path) -> (PathBuf, String) {
    let dir = output
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    (dir, file_stem(output))
}

/// The chain of a model given without LODs: generated perceptually ([`crate::generate`], its
/// defaults over the job's rendering and metric), with a notice saying so; LOD 0 alone when no
/// simplification is invisible (or the model is too small to simplify).
pub(super) fn perceptual_chain(
    model: &Path,
    job: &BakeJob,
    opts: &BakeOptions,
    progress: &dyn Progress,
) -> Result<(Chain, Made), BakeError> {
    let loaded = crate::scene::load_with(model, &opts.load).map_err(LodError::from)?;
    let settings = LodsSettings::new(job.settings.clone());
    let stem = file_stem(model);
    let alone = |why: String, warnings: Vec<String>| {
        let mut m = loaded.model.clone();
        m.name = format!("{stem}_LOD0");
        let chain = Chain {
            names: vec![m.name.clone()],
            lods: vec![m],
            reference: None,
            warnings,
            notes: Vec::new(),
        };
        (chain, Made::NoneNeeded(why))
    };
    if loaded.model.triangle_count() <= MIN_TRIANGLES {
        let why = format!(
            "{} triangles, nothing to simplify",
            loaded.model.triangle_count()
        );
        return Ok(alone(why, loaded.warnings));
    }
    progress.info(&format!(
        "{}: no LODs given; generating them perceptually (as `facetlod lods` does: D = {:?}, \
         L = {} cd/m², d = {} m, τ = {}); --generate-lods RATIOS for fixed ratios",
        model.display(),
        settings.distances,
        settings.light,
        settings.observer,
        settings.threshold
    ));
    let recompute = loaded.stats.file_normals == 0;
    let g = crate::generate::generate(
        &loaded.model,
        recompute,
        &settings,
        opts.jobs,
        &StepsOnly(progress),
    )
    .map_err(|e| match e {
        crate::generate::LodsError::Bake(b) => b,
        other => BakeError::Lod(LodError::Invalid {
            source_name: model.display().to_string(),
            reason: other.to_string(),
        }),
    })?;
    let mut chain = g.chain(&stem);
    if chain.lods.len() < 2 {
        // One note instead of a warning per distance: nothing failed.
        let why = format!(
            "no simplification is invisible at D = {:?} (τ = {})",
            settings.distances, settings.threshold
        );
        return Ok(alone(why, loaded.warnings));
    }
    chain.warnings.splice(0..0, loaded.warnings);
    for line in g.lod_lines().iter().skip(1) {
        progress.info(&format!("generated {line}"));
    }
    let lods = g
        .lods()
        // A step that yields an LOD always has its evaluation (`Generation::lods`).
        .filter_map(|(_, s)| {
            let e = s.chosen.as_ref()?;
            Some((s.distance, e.target, e.method.as_str(), e.probability))
        })
        .collect();
    let made = Made::Search {
        settings: Box::new(settings),
        lods,
    };
    Ok((chain, made))
}

/// Forwards the search's progress lines (a generation inside a bake has no bar of its own);
/// its warnings come back in the chain ([`crate::generate::Generation::warnings`]), printed once.
struct StepsOnly<'a>(&'a dyn Progress);

impl Progress for StepsOnly<'_> {
    fn begin(&self, _: &str, _: u64) {}
    fn advance(&self, _: u64, _: &str) {}
    fn note(&self, _: &str) {}
    fn info(&self, message: &str) {
        self.0.info(message);
    }
    fn end(&self) {}
}
