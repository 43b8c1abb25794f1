//! The grid loop of a bake: for each camera distance D the metric plan and the views in chunks,
//! each chunk in the [`Scorer`]'s phases (render, refine, compare), reduced in view order
//! ([`GridBake::run`]).

use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::cost::{self, TimeEstimate};
use super::memory::MemoryPlan;
use super::scatter;
use crate::camera::{self, Camera};
use crate::chain::Chain;
use crate::config::{BakeSettings, ViewAggregation};
use crate::error::BakeError;
use crate::metric::{MetricPlan, StageTimes, Viewing};
use crate::progress::Progress;
use crate::render::{refine, Render};
use crate::score::{PhaseStats, Scorer};

mod probe;

use probe::ProbedChunk;

/// What the grid loop produces: the view-aggregated and per-view probabilities (unclamped)
/// and the loop's statistics.
pub(super) struct GridValues {
    /// The view aggregate, in the table's order ([`facetlod_tables::Grid::index`]).
    pub aggregate: Vec<f64>,
    /// One such block per view of [`facetlod_tables::VIEW_COUNT`], with `--per-view`.
    pub per_view: Option<Vec<f64>>,
    /// Times, rays and refinement counts.
    pub stats: LoopStats,
    /// Whether a distance stopped early ([`GridBake::stop_above`]): its values are lower bounds.
    pub lower_bounds: bool,
    /// The time estimate made before the loop ([`GridBake::with_probe`]).
    pub estimate: TimeEstimate,
}

/// Wall times and counts of the grid loop.
#[derive(Default)]
pub(super) struct LoopStats {
    /// BVH builds.
    pub bvh: Duration,
    /// Rendering, refinement and the metric, their wall times and counts.
    pub phases: PhaseStats,
    /// The metric's stages, thread time summed over the workers (filter planning not included).
    pub metric_stages: StageTimes,
    /// Reducing the views' values per distance.
    pub reduce: Duration,
}

/// Per-view results of one distance, in view order (errors kept per view).
type ViewResults = Vec<Result<Vec<f64>, BakeError>>;

/// One view's values with the time its metric stages took (or the view's error).
type ViewValues = Result<(Vec<f64>, StageTimes), BakeError>;

/// The renders of a chunk of views: `renders[v * per_view + m]` is model `m`
/// ([`Scorer::render`]) of view `chunk[v]`, seen by `cams[v]`.
#[derive(Clone)]
struct ChunkRenders {
    cams: Vec<Camera>,
    renders: Vec<Render>,
}

/// The grid loop of one chain's bake.
pub(super) struct GridBake<'a> {
    name: &'a str,
    s: &'a BakeSettings,
    scorer: &'a Scorer,
    progress: &'a dyn Progress,
    cells: Vec<Viewing>,
    grid: facetlod_tables::Grid,
    memory: Option<&'a MemoryPlan>,
    stop_above: Option<f64>,
    probe: bool,
}

impl<'a> GridBake<'a> {
    /// The loop of job `name` over `s`'s grid, scoring `chain`'s views with `scorer`.
    pub(super) fn new(
        name: &'a str,
        chain: &Chain,
        s: &'a BakeSettings,
        scorer: &'a Scorer,
        progress: &'a dyn Progress,
    ) -> Self {
        Self {
            name,
            s,
            scorer,
            progress,
            cells: s.cells(),
            grid: facetlod_tables::Grid {
                lights: s.lights.len(),
                observers: s.observer_distances.len(),
                cameras: s.camera_distances.len(),
                lods: chain.lods.len(),
            },
            memory: None,
            stop_above: None,
            probe: false,
        }
    }

    /// Measures the chain's rendering, refinement and metric on this machine before the loop
    /// ([`Self::probe`]), so that the time estimate reported to the progress (and the progress
    /// units) follow this model and machine rather than the project's rates.
    pub(super) fn with_probe(mut self) -> Self {
        self.probe = true;
        self
    }

    /// Stops a distance once every rendered LOD's view aggregate in every cell is certainly
    /// above `threshold`: after the first views (in view order, so the stop does not depend on
    /// the thread count) whose values alone put the aggregate's lower bound over it (the mean's
    /// sum so far over the view count, the maximum so far). The values left are those lower
    /// bounds ([`GridValues::lower_bounds`]).
    pub(super) fn stop_above(mut self, threshold: f64) -> Self {
        self.stop_above = Some(threshold);
        self
    }

    /// Renders as many views at once per distance as `plan` says (default: two per thread).
    pub(super) fn with_memory_plan(mut self, plan: &'a MemoryPlan) -> Self {
        self.memory = Some(plan);
        self
    }

    /// Values per view and camera distance: `values[lod][light][obs]`.
    fn per_cell(&self) -> usize {
        self.grid.lights * self.grid.observers
    }

    /// The loop's estimated time: with [`Self::with_probe`] and a bake longer than
    /// [`PROBE_ABOVE`], from this chain's rendering and refinement measured on this machine
    /// ([`Self::probe`]), else from the default density of refinement rays.
    /// A probe's first chunk of the loop ([`ProbedChunk`]) comes back with it.
    fn estimate(&self) -> Result<(TimeEstimate, Option<ProbedChunk>), BakeError> {
        let threads = rayon::current_num_threads();
        let models = self.scorer.per_view();
        let compared = self.scorer.rendered().len();
        let streamed = |e: TimeEstimate| match self.memory {
            Some(plan) => e.with_streaming(self.s, compared, plan),
            None => e,
        };
        let prior = streamed(cost::estimate(
            self.s,
            models,
            compared,
            threads,
            cost::DEFAULT_REFINE_RATE,
        ));
        if !self.probe || prior.wall() < PROBE_ABOVE {
            return Ok((prior, None));
        }
        let t0 = Instant::now();
        let (probe, probed) = self.probe()?;
        let spent = t0.elapsed();
        let mut e = streamed(cost::estimate_probed(
            self.s, models, compared, threads, probe,
        ));
        // The loop's own work done early is the loop's (its rendering and refinement).
        let lent = probed
            .as_ref()
            .map_or(Duration::ZERO, |p| p.render + p.refine);
        e.probe = spent.saturating_sub(lent);
        Ok((e, probed))
    }

    /// The views in flight at camera distance `ci`: memory, not results, depends on it
    /// (results are per view; a streamed distance has one at a time).
    fn chunk_len(&self, ci: usize) -> usize {
        self.memory
            .and_then(|m| m.views_at_once(ci))
            .unwrap_or(2 * rayon::current_num_threads().max(1))
            .max(1)
    }

    /// Runs every camera distance, reporting the estimate and the progress (in estimated
    /// microseconds of CPU time, so that the bar's rate and ETA follow the work).
    pub(super) fn run(&self) -> Result<GridValues, BakeError> {
        let (estimate, mut probed) = self.estimate()?;
        self.progress
            .estimated(self.name, &estimate, self.memory.map(|m| m.peak));
        let views = self.s.views.len().max(1) as f64;
        let units: Vec<u64> = estimate
            .distances
            .iter()
            .map(|d| ((d.cpu_seconds() * 1e6 / views).ceil() as u64).max(1))
            .collect();
        let total = units.iter().map(|u| u * self.s.views.len() as u64).sum();
        self.progress.begin(self.name, total);
        let block = self.grid.block_len();
        let mut out = GridValues {
            aggregate: vec![0.0f64; block],
            per_view: self
                .s
                .per_view
                .then(|| vec![0.0f64; facetlod_tables::VIEW_COUNT * block]),
            stats: LoopStats {
                bvh: self.scorer.build_time(),
                ..LoopStats::default()
            },
            lower_bounds: false,
            estimate,
        };
        for (ci, &dist) in self.s.camera_distances.iter().enumerate() {
            let done = probed.take_if(|p| p.ci == ci);
            let (results, stopped) = self.distance(ci, dist, units[ci], &mut out.stats, done)?;
            out.lower_bounds |= stopped;
            let t = Instant::now();
            self.reduce(ci, results, &mut out)?;
            out.stats.reduce += t.elapsed();
        }
        self.progress.end();
        Ok(out)
    }

    /// Every view at camera distance `dist`, in chunks of a few views per thread, each chunk in
    /// phases (render every (view, model) pair in parallel, refine, then the metric of every
    /// view in parallel): only a chunk's images are alive at a time, and the phases' wall times
    /// split render/refine/metric. The per-view results come in view order. `probed`: a chunk
    /// the probe rendered and refined already.
    fn distance(
        &self,
        ci: usize,
        dist: f64,
        units_per_view: u64,
        stats: &mut LoopStats,
        mut probed: Option<ProbedChunk>,
    ) -> Result<(ViewResults, bool), BakeError> {
        let window = camera::window_size(self.scorer.projection(), dist);
        let streamed = self.memory.and_then(|m| m.distances.get(ci)?.streamed);
        // Filters planned once per (window, L, d) and shared by every view and LOD (streamed:
        // only those the memory plan has room for are stored).
        let t_plan = Instant::now();
        let stored = streamed.map_or(usize::MAX, |s| s.stored_filters);
        let plan = self.scorer.plan(dist, &self.cells, stored)?;
        stats.phases.metric += t_plan.elapsed();
        let step = format!("D = {dist} ({window}² px)");
        let chunk_len = self.chunk_len(ci);
        let mut results = Vec::with_capacity(self.s.views.len());
        for chunk in self.s.views.chunks(chunk_len) {
            let chunk_results = if streamed.is_some() {
                let mut out = Vec::with_capacity(chunk.len());
                for &k in chunk {
                    out.push(self.scorer.stream(&plan, k, dist, &mut stats.phases));
                }
                out
            } else {
                let done = probed.take_if(|p| p.views == chunk);
                self.chunk_values(&plan, chunk, dist, stats, done)?
            };
            self.progress
                .advance(units_per_view * chunk.len() as u64, &step);
            for r in chunk_results {
                results.push(r.map(|(values, times)| {
                    stats.metric_stages += times;
                    values
                }));
            }
            if let Some(m) = self.stop_after(&results) {
                results.truncate(m);
                return Ok((results, true));
            }
        }
        Ok((results, false))
    }

    /// The views of `chunk` in phases (render every (view, model) pair in parallel, refine,
    /// then the metric of every view in parallel), their wall times added to `stats`; `probed`:
    /// the chunk rendered and refined already, by the probe (its times and counts added).
    fn chunk_values(
        &self,
        plan: &MetricPlan,
        chunk: &[usize],
        dist: f64,
        stats: &mut LoopStats,
        probed: Option<ProbedChunk>,
    ) -> Result<Vec<ViewValues>, BakeError> {
        let stats = &mut stats.phases;
        let (renders, patches) = match probed {
            Some(p) => {
                stats.render += p.render;
                stats.refine += p.refine;
                stats.refinement.add(p.refinement);
                (p.renders, p.patches)
            }
            None => {
                let t = Instant::now();
                let mut renders = self.render_chunk(chunk, dist)?;
                stats.render += t.elapsed();
                let t = Instant::now();
                let sampling = self.scorer.edge_sampling();
                let patches =
                    self.refine_chunk(chunk, dist, sampling, &mut renders, &mut stats.refinement)?;
                stats.refine += t.elapsed();
                (renders, patches)
            }
        };
        stats.rays += renders.renders.iter().map(|r| r.rays).sum::<u64>();
        let t = Instant::now();
        let chunk_results = self.compare_chunk(plan, dist, &renders, &patches);
        stats.metric += t.elapsed();
        Ok(chunk_results)
    }

    /// With [`Self::stop_above`]: the first view count whose values put every rendered LOD's
    /// aggregate lower bound over the threshold (`None`: go on; also on any error, which the
    /// reduction reports).
    fn stop_after(&self, results: &[Result<Vec<f64>, BakeError>]) -> Option<usize> {
        let threshold = self.stop_above?;
        let n = self.s.views.len() as f64;
        let per_cell = self.per_cell();
        let mut acc = vec![0.0f64; self.grid.lods * per_cell];
        for (m, r) in results.iter().enumerate() {
            let values = r.as_ref().ok()?;
            let values: Vec<f64> = values
                .iter()
                .map(|v| {
                    if v.is_finite() {
                        v.clamp(0.0, 1.0)
                    } else {
                        1.0
                    }
                })
                .collect();
            accumulate(&mut acc, &values, self.s.view_aggregate, m == 0);
            let bound = |v: f64| match self.s.view_aggregate {
                ViewAggregation::Mean => v / n,
                ViewAggregation::Max => v,
            };
            let over = self.scorer.rendered().iter().all(|&li| {
                acc[li * per_cell..(li + 1) * per_cell]
                    .iter()
                    .all(|&v| bound(v) > threshold)
            });
            if over && m + 1 < self.s.views.len() {
                return Some(m + 1);
            }
        }
        None
    }

    /// Places the cameras of `chunk` and renders every (view, model) pair in parallel.
    fn render_chunk(&self, chunk: &[usize], dist: f64) -> Result<ChunkRenders, BakeError> {
        let cams = chunk
            .iter()
            .map(|&k| self.scorer.camera(k, dist))
            .collect::<Result<Vec<_>, _>>()?;
        let per_view = self.scorer.per_view();
        let pairs: Vec<(usize, usize)> = (0..chunk.len())
            .flat_map(|v| (0..per_view).map(move |m| (v, m)))
            .collect();
        let renders = pairs
            .par_iter()
            .map(|&(v, m)| self.scorer.render(m, &cams[v]))
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ChunkRenders { cams, renders })
    }

    /// Converged box filter (SPEC §1, `render::refine`): the chain's edge pixels of each view
    /// rendered again with up to S_edge stratified points, the same for every model; adds the
    /// counts to `stats`.
    fn refine_chunk(
        &self,
        chunk: &[usize],
        dist: f64,
        sampling: refine::EdgeSampling,
        renders: &mut ChunkRenders,
        stats: &mut refine::Refinement,
    ) -> Result<Vec<refine::ChainRefinement>, BakeError> {
        let cams = &renders.cams;
        let refined: Vec<Result<refine::ChainRefinement, BakeError>> = renders
            .renders
            .par_chunks_mut(self.scorer.per_view())
            .enumerate()
            .map(|(v, view_renders)| {
                self.scorer
                    .refine(chunk[v], dist, &cams[v], view_renders, sampling)
            })
            .collect::<Vec<_>>();
        let mut patches = Vec::with_capacity(refined.len());
        for r in refined {
            let r = r?;
            stats.add(r.stats);
            patches.push(r);
        }
        Ok(patches)
    }

    /// The metric of every view of a chunk in parallel (errors kept per view).
    fn compare_chunk(
        &self,
        plan: &MetricPlan,
        dist: f64,
        renders: &ChunkRenders,
        patches: &[refine::ChainRefinement],
    ) -> Vec<ViewValues> {
        let per_view = self.scorer.per_view();
        (0..renders.cams.len())
            .into_par_iter()
            .map(|v| {
                let view = &renders.renders[v * per_view..(v + 1) * per_view];
                self.scorer.compare(plan, dist, view, &patches[v])
            })
            .collect()
    }

    /// Reduces the per-view results of camera distance `ci` in view order (the bytes do not
    /// depend on the thread count) into `out`: the view aggregate and, with `--per-view`, each
    /// view's block.
    fn reduce(
        &self,
        ci: usize,
        results: Vec<Result<Vec<f64>, BakeError>>,
        out: &mut GridValues,
    ) -> Result<(), BakeError> {
        let aggregation = self.s.view_aggregate;
        let mut acc = vec![0.0f64; self.grid.lods * self.per_cell()];
        let mut first = true;
        for (&k, result) in self.s.views.iter().zip(results) {
            let values = result?;
            accumulate(&mut acc, &values, aggregation, first);
            first = false;
            if let Some(pv) = out.per_view.as_mut() {
                let len = self.grid.block_len();
                scatter(&mut pv[k * len..(k + 1) * len], &self.grid, &values, ci);
            }
        }
        if aggregation == ViewAggregation::Mean {
            // Over every view of the settings: a stopped distance's sum gives its lower bound.
            let n = self.s.views.len() as f64;
            acc.iter_mut().for_each(|v| *v /= n);
        }
        scatter(&mut out.aggregate, &self.grid, &acc, ci);
        Ok(())
    }
}

/// Bakes estimated (with the default refinement density) under this are not probed: the
/// probe would be a noticeable share of them, and their estimate matters little.
const PROBE_ABOVE: Duration = Duration::from_secs(5);

/// Adds one view's `values` to `acc`: the sum for the mean (divided once all views are in),
/// or the running maximum (`first`: the first view, which replaces `acc`).
fn accumulate(acc: &mut [f64], values: &[f64], aggregation: ViewAggregation, first: bool) {
    for (a, v) in acc.iter_mut().zip(values) {
        *a = match aggregation {
            ViewAggregation::Mean => *a + v,
            ViewAggregation::Max if first => *v,
            ViewAggregation::Max => a.max(*v),
        };
    }
}
