//! The bake engine: for every (LOD, view, light L, observer distance d, camera distance D) of
//! SPEC §3, the probability that the LOD's faceting is visible (Qu & Meyer, "Faceting Artifact
//! Analysis", eq. 3 pooled per SPEC §2.9–2.10), as a table's bytes ([`bake_chain`]) or as the
//! values alone ([`probabilities`], what the LOD search and the hiding search evaluate).
//!
//! Work is never done twice (see `docs/bake.md`):
//! * each (model, view, D) is rendered once — the reference's render and its response image
//!   serve every LOD; LOD 0 is not rendered again when it is the reference (its value is 0);
//! * one forward FFT of each faceting signal serves every (L, d) cell ([`crate::metric::MetricPlan`]);
//! * CSF filters are planned once per (window size, L, d) for each D and shared by all views
//!   and LODs;
//! * views run in parallel on a local `rayon` pool of `--jobs` threads ([`in_pool`]); D is the
//!   outer loop, so only the images of the views in flight are alive (memory is bounded by the
//!   largest window times the thread count, not by the grid);
//! * per-view results are reduced in view order, so the bytes do not depend on `--jobs`.
//!
//! One view at one distance is scored by [`crate::score::Scorer`]; the grid loop (`grid`) runs
//! it over the grid; [`cost`] estimates the time and [`memory`] plans the views in flight.

pub mod cost;
mod grid;
pub mod memory;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::chain::Chain;
use crate::config::BakeSettings;
use crate::error::BakeError;
use crate::progress::Progress;
use crate::render::refine;
use crate::scene::Model;
use crate::score::Scorer;
use grid::{GridBake, GridValues};

/// Runs `f` on a pool of `jobs` worker threads (0 = one per core): the one thread pool of the
/// library's long work (bakes, the LOD search, the hiding search).
pub fn in_pool<T: Send>(jobs: usize, f: impl FnOnce() -> T + Send) -> Result<T, BakeError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("facetlod-{i}"))
        .build()
        .map_err(|_| BakeError::Threads(jobs))?;
    Ok(pool.install(f))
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

/// The bytes of a baked table and its statistics.
pub struct Baked {
    /// The table file's bytes.
    pub bytes: Vec<u8>,
    /// The view-aggregate values the table quantises, clamped, in its order.
    pub probabilities: Vec<f64>,
    /// The per-view values, with `--per-view`.
    pub per_view: Option<Vec<f64>>,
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
    /// The same estimate in parts: the probe (its measured time), base rendering, edge
    /// refinement, metric.
    pub phase_estimates: [Duration; 4],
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
        let bytes = encode(name, s, hash, &lods, aggregate.clone(), per_view.clone())?;
        return Ok(Baked {
            bytes,
            probabilities: aggregate,
            per_view,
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
            phase_estimates: [Duration::ZERO; 4],
        });
    }
    in_pool(jobs, || {
        let mem =
            memory::plan(chain, s, rayon::current_num_threads(), max_memory).map_err(|over| {
                BakeError::Memory {
                    name: name.to_owned(),
                    over,
                }
            })?;
        bake_chain_in_pool(name, chain, s, hash, &mem, progress)
    })?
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
    checked_reference(name, chain)?;
    let mem = memory::plan(chain, s, rayon::current_num_threads(), None).map_err(|over| {
        BakeError::Memory {
            name: name.to_owned(),
            over,
        }
    })?;
    let scorer = Scorer::new(name, chain, s)?;
    let mut grid = GridBake::new(name, chain, s, &scorer, progress).with_memory_plan(&mem);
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
    checked_reference(name, chain)?;
    let scorer = Scorer::new(name, chain, s)?;
    let values = GridBake::new(name, chain, s, &scorer, progress)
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
    let bytes = encode(name, s, hash, &lods, aggregate.clone(), per_view.clone())?;
    let timings = Timings {
        bvh: stats.bvh,
        render: stats.phases.render,
        metric_stages: stats.metric_stages,
        refine: stats.phases.refine,
        metric: stats.phases.metric,
        write: stats.reduce + t_write.elapsed(),
        ..Timings::default()
    };
    Ok(Baked {
        bytes,
        probabilities: aggregate,
        per_view,
        lods,
        rays: stats.phases.rays + stats.phases.refinement.rays,
        refinement: stats.phases.refinement,
        timings,
        memory_estimate: 0,
        streamed: Vec::new(),
        time_estimate: estimate.wall(),
        phase_estimates: {
            let [render, refine, metric] = estimate.phase_walls();
            [estimate.probe, render, refine, metric]
        },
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
        let s = crate::config::Preset::Preview.settings();
        let e = bake_chain("hand", &chain, &s, [0; 32], 1, &crate::progress::NoProgress);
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
