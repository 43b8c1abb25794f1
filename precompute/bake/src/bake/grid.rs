//! The grid loop of a bake: the chain's renderers ([`Renderers`]), then for each camera
//! distance D the metric plan and the views in chunks (render, refine, compare), reduced in
//! view order ([`GridBake::run`]).

use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::config::{BakeSettings, ViewAggregation};
use super::cost::{self, TimeEstimate};
use super::memory::MemoryPlan;
use super::{scatter, BakeError, Chain, Progress};
use crate::camera::{self, Camera, Projection};
use crate::metric::{MetricError, MetricPlan, MetricSettings, StageTimes, Viewing};
use crate::render::{refine, Render, RenderError, RenderSettings, Renderer};
use crate::scene::{Bounds, Model};

/// The error of rendering `model` (a LOD name, "reference" or the job's name).
fn render_error(model: &str, source: RenderError) -> BakeError {
    BakeError::Render {
        model: model.to_string(),
        source,
    }
}

/// The error of the metric of `model` at camera distance `distance`.
fn metric_error(model: &str, distance: f64) -> impl FnOnce(MetricError) -> BakeError {
    let model = model.to_string();
    move |source| BakeError::Metric {
        model,
        distance,
        source,
    }
}

/// One BVH per model of a chain, built once for every view and distance, and which of them are
/// rendered per view.
pub(super) struct Renderers<'a> {
    /// The separate reference's; `None` where LOD 0 is the reference.
    reference: Option<Renderer>,
    /// Every LOD's, finest first.
    lods: Vec<Renderer>,
    /// The LODs' names.
    names: &'a [String],
    /// The LODs rendered per view besides the reference: every LOD, except LOD 0 when it is
    /// the reference (SPEC §3: LOD 0 against itself is 0; it is not rendered twice).
    rendered: Vec<usize>,
    /// Wall time of the builds.
    build_time: Duration,
}

impl<'a> Renderers<'a> {
    /// Builds the BVHs of the reference (if separate) and of every LOD.
    pub(super) fn new(chain: &'a Chain) -> Result<Self, BakeError> {
        let t0 = Instant::now();
        let reference = match &chain.reference {
            Some(r) => Some(Renderer::new(r).map_err(|e| render_error("reference", e))?),
            None => None,
        };
        let lods: Vec<Renderer> = chain
            .lods
            .iter()
            .zip(&chain.names)
            .map(|(m, n)| Renderer::new(m).map_err(|e| render_error(n, e)))
            .collect::<Result<_, _>>()?;
        let build_time = t0.elapsed();
        let lod0_is_reference = chain.reference.is_none();
        let rendered = (0..chain.lods.len())
            .filter(|&li| !(li == 0 && lod0_is_reference))
            .collect();
        Ok(Self {
            reference,
            lods,
            names: &chain.names,
            rendered,
            build_time,
        })
    }

    /// The reference's renderer (LOD 0's without a separate reference).
    fn reference(&self) -> &Renderer {
        self.reference.as_ref().unwrap_or(&self.lods[0])
    }

    /// Models rendered per view: the reference, then the [`Renderers::rendered`] LODs.
    fn per_view(&self) -> usize {
        1 + self.rendered.len()
    }

    /// The models rendered per view, in [`Renderers::per_view`] order.
    fn models(&self) -> Vec<&Renderer> {
        std::iter::once(self.reference())
            .chain(self.rendered.iter().map(|&li| &self.lods[li]))
            .collect()
    }

    /// Renders model `m` (0 the reference, `1 + j` LOD `rendered[j]`) for `camera`.
    fn render(
        &self,
        m: usize,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Render, BakeError> {
        match m.checked_sub(1).map(|j| self.rendered[j]) {
            None => self
                .reference()
                .render(camera, settings)
                .map_err(|e| render_error("reference", e)),
            Some(li) => self.lods[li]
                .render(camera, settings)
                .map_err(|e| render_error(&self.names[li], e)),
        }
    }
}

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
    /// Cameras and base ray tracing.
    pub render: Duration,
    /// Edge detection and refinement rendering.
    pub refine: Duration,
    /// Filter planning and the metric.
    pub metric: Duration,
    /// The metric's stages, thread time summed over the workers (filter planning not included).
    pub metric_stages: StageTimes,
    /// Reducing the views' values per distance.
    pub reduce: Duration,
    /// Base rays (refinement rays are in `refinement`).
    pub rays: u64,
    /// Edge pixels refined and the rays that took.
    pub refinement: refine::Refinement,
}

/// Per-view results of one distance, in view order (errors kept per view).
type ViewResults = Vec<Result<Vec<f64>, BakeError>>;

/// One view's values with the time its metric stages took (or the view's error).
type ViewValues = Result<(Vec<f64>, StageTimes), BakeError>;

/// The renders of a chunk of views: `renders[v * per_view + m]` is model `m`
/// ([`Renderers::render`]) of view `chunk[v]`, seen by `cams[v]`.
#[derive(Clone)]
struct ChunkRenders {
    cams: Vec<Camera>,
    renders: Vec<Render>,
}

/// The grid loop of one chain's bake.
pub(super) struct GridBake<'a> {
    name: &'a str,
    names: &'a [String],
    s: &'a BakeSettings,
    renderers: &'a Renderers<'a>,
    progress: &'a dyn Progress,
    bounds: Bounds,
    proj: Projection,
    rs: RenderSettings,
    cells: Vec<Viewing>,
    metric_settings: MetricSettings,
    directions: [glam::Vec3; 24],
    grid: facetlod_tables::Grid,
    memory: Option<&'a MemoryPlan>,
    stop_above: Option<f64>,
    probe: bool,
}

impl<'a> GridBake<'a> {
    /// The loop of job `name` over `s`'s grid, `reference` placing the cameras.
    pub(super) fn new(
        name: &'a str,
        chain: &'a Chain,
        reference: &Model,
        s: &'a BakeSettings,
        renderers: &'a Renderers<'a>,
        progress: &'a dyn Progress,
    ) -> Self {
        Self {
            name,
            names: &chain.names,
            s,
            renderers,
            progress,
            bounds: Bounds::of_model(reference),
            proj: s.projection(),
            rs: s.render_settings(),
            cells: s.cells(),
            metric_settings: s.metric_settings(),
            directions: camera::view_directions(),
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

    /// Measures the chain's refinement on a small window before the loop
    /// ([`Self::probe_refinement`]), so that the time estimate reported to the progress (and
    /// the progress units) follow this model's silhouettes rather than the default's.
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
    /// [`PROBE_ABOVE`], from this chain's refinement on a small window, else from the default
    /// density of refinement rays.
    fn estimate(&self) -> Result<TimeEstimate, BakeError> {
        let with = |rate: cost::RefineRate| {
            let e = cost::estimate(
                self.s,
                self.renderers.per_view(),
                self.renderers.rendered.len(),
                rayon::current_num_threads(),
                rate,
            );
            match self.memory {
                Some(plan) => e.with_streaming(self.s, self.renderers.rendered.len(), plan),
                None => e,
            }
        };
        let prior = with(cost::DEFAULT_REFINE_RATE);
        if !self.probe || prior.wall() < PROBE_ABOVE {
            return Ok(prior);
        }
        Ok(with(self.probe_refinement()?))
    }

    /// Refinement rays per view and pixel of projected radius: the chain rendered and refined
    /// at a distance where the bounding sphere is [`PROBE_RADIUS_PX`] pixels in radius, from
    /// [`PROBE_VIEWS`] views spread over the settings' (a small share of a bake's time: a few
    /// thousand edge pixels).
    fn probe_refinement(&self) -> Result<cost::RefineRate, BakeError> {
        if self.s.edge_samples == 0 || self.s.views.is_empty() {
            return Ok(cost::RefineRate::ZERO);
        }
        let dist = (self.proj.focal_px() / PROBE_RADIUS_PX).hypot(1.0);
        let r_px = self.proj.projected_radius_px(dist);
        let k = PROBE_VIEWS.min(self.s.views.len());
        let views: Vec<usize> = (0..k)
            .map(|i| self.s.views[i * self.s.views.len() / k])
            .collect();
        let renders = self.render_chunk(&views, dist)?;
        // Once with the stopping rule's tolerance as large windows apply it (at 32 px the
        // rule scales it down), once without the rule (as the smallest windows nearly are).
        let rate = |tolerance: f64| -> Result<f64, BakeError> {
            let mut renders = renders.clone();
            let mut stats = refine::Refinement::default();
            let sampling = refine::EdgeSampling {
                tolerance,
                ..self.s.edge_sampling()
            };
            self.refine_chunk(&views, dist, sampling, &mut renders, &mut stats)?;
            Ok(stats.rays as f64 / (k as f64 * r_px))
        };
        let full = self.s.edge_tolerance / refine::tolerance_scale(r_px);
        let exhaustive = rate(0.0)?;
        let converged = if self.s.edge_tolerance > 0.0 {
            rate(full)?
        } else {
            exhaustive
        };
        Ok(cost::RefineRate {
            converged,
            exhaustive,
        })
    }

    /// Runs every camera distance, reporting the estimate and the progress (in estimated
    /// microseconds of CPU time, so that the bar's rate and ETA follow the work).
    pub(super) fn run(&self) -> Result<GridValues, BakeError> {
        let estimate = self.estimate()?;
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
                bvh: self.renderers.build_time,
                ..LoopStats::default()
            },
            lower_bounds: false,
            estimate,
        };
        for (ci, &dist) in self.s.camera_distances.iter().enumerate() {
            let (results, stopped) = self.distance(ci, dist, units[ci], &mut out.stats)?;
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
    /// split render/refine/metric. The per-view results come in view order.
    fn distance(
        &self,
        ci: usize,
        dist: f64,
        units_per_view: u64,
        stats: &mut LoopStats,
    ) -> Result<(ViewResults, bool), BakeError> {
        let window = camera::window_size(&self.proj, dist);
        let streamed = self.memory.and_then(|m| m.distances.get(ci)?.streamed);
        // Filters planned once per (window, L, d) and shared by every view and LOD (streamed:
        // only those the memory plan has room for are stored).
        let t_plan = Instant::now();
        let stored = streamed.map_or(usize::MAX, |s| s.stored_filters);
        let plan = MetricPlan::with_stored_filters(
            window,
            window,
            &self.cells,
            self.metric_settings,
            stored,
        )
        .map_err(metric_error(self.name, dist))?;
        stats.metric += t_plan.elapsed();
        let step = format!("D = {dist} ({window}² px)");
        // The views in flight: memory, not results, depends on it (results are per view; a
        // streamed distance has one at a time).
        let chunk_len = self
            .memory
            .and_then(|m| m.views_at_once(ci))
            .unwrap_or(2 * rayon::current_num_threads().max(1))
            .max(1);
        let mut results = Vec::with_capacity(self.s.views.len());
        for chunk in self.s.views.chunks(chunk_len) {
            let chunk_results = if streamed.is_some() {
                let mut out = Vec::with_capacity(chunk.len());
                for &k in chunk {
                    out.push(self.stream_view(&plan, k, dist, stats));
                }
                out
            } else {
                self.chunk_values(&plan, chunk, dist, stats)?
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
    /// then the metric of every view in parallel), their wall times added to `stats`.
    fn chunk_values(
        &self,
        plan: &MetricPlan,
        chunk: &[usize],
        dist: f64,
        stats: &mut LoopStats,
    ) -> Result<Vec<ViewValues>, BakeError> {
        let t = Instant::now();
        let mut renders = self.render_chunk(chunk, dist)?;
        stats.render += t.elapsed();
        stats.rays += renders.renders.iter().map(|r| r.rays).sum::<u64>();
        let t = Instant::now();
        let sampling = self.s.edge_sampling();
        let patches =
            self.refine_chunk(chunk, dist, sampling, &mut renders, &mut stats.refinement)?;
        stats.refine += t.elapsed();
        let t = Instant::now();
        let chunk_results = self.compare_chunk(plan, dist, &renders, &patches);
        stats.metric += t.elapsed();
        Ok(chunk_results)
    }

    /// The camera of view `k` at distance `dist`.
    fn camera(&self, k: usize, dist: f64) -> Result<Camera, BakeError> {
        Camera::new(&self.bounds, self.directions[k], dist, &self.proj).map_err(|source| {
            BakeError::Camera {
                model: self.name.to_owned(),
                distance: dist,
                source,
            }
        })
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
            let over = self.renderers.rendered.iter().all(|&li| {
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
            .map(|&k| self.camera(k, dist))
            .collect::<Result<Vec<_>, _>>()?;
        let per_view = self.renderers.per_view();
        let pairs: Vec<(usize, usize)> = (0..chunk.len())
            .flat_map(|v| (0..per_view).map(move |m| (v, m)))
            .collect();
        let renders = pairs
            .par_iter()
            .map(|&(v, m)| self.renderers.render(m, &cams[v], &self.rs))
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
        let models = self.renderers.models();
        let cams = &renders.cams;
        let refined: Vec<Result<refine::ChainRefinement, BakeError>> = renders
            .renders
            .par_chunks_mut(self.renderers.per_view())
            .enumerate()
            .map(|(v, view_renders)| {
                refine::refine_chain(
                    &models,
                    view_renders,
                    &cams[v],
                    &self.rs,
                    refine::PixelKey::new(chunk[v], dist),
                    sampling,
                )
                .map_err(|e| render_error(self.name, e))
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
        let per_view = self.renderers.per_view();
        (0..renders.cams.len())
            .into_par_iter()
            .map(|v| {
                let view = &renders.renders[v * per_view..(v + 1) * per_view];
                self.compare_view(plan, dist, view, &patches[v])
            })
            .collect()
    }

    /// One view's `values[lod][light][obs]`: the reference (`view[0]`) compared with each
    /// rendered LOD (`view[1 + j]`); LOD 0 stays 0 when it is the reference. With the time
    /// its stages took.
    fn compare_view(
        &self,
        plan: &MetricPlan,
        dist: f64,
        view: &[Render],
        patches: &refine::ChainRefinement,
    ) -> ViewValues {
        let per_cell = self.per_cell();
        let ref_render = &view[0];
        let mut scratch = plan.scratch();
        let mut reference = plan
            .prepare_reference(&ref_render.value, &ref_render.coverage, &mut scratch)
            .map_err(metric_error("reference", dist))?;
        let mut values = vec![0.0f64; self.grid.lods * per_cell];
        for (j, &li) in self.renderers.rendered.iter().enumerate() {
            // The reference as this LOD sees it (same points on both sides), patched in place
            // and set back after.
            let patch = patches.reference_patches(1 + j).iter();
            let saved =
                reference.set_pixels(patch.map(|p| (p.pixel as usize, p.value, p.coverage)));
            let lod = &view[1 + j];
            let result = plan.compare(
                &reference,
                &lod.value,
                &lod.coverage,
                &mut scratch,
                &mut values[li * per_cell..(li + 1) * per_cell],
            );
            reference.set_pixels(saved);
            result.map_err(metric_error(&self.names[li], dist))?;
        }
        Ok((values, scratch.times()))
    }

    /// One view with one LOD's images alive at a time, for windows too large for
    /// [`Self::compare_view`]'s way (the memory plan's streamed mode, masking off): every
    /// model rendered once for the chain's edge pixels ([`refine::seed_edges`]), then each LOD
    /// rendered again, refined against the reference at those pixels ([`refine::refine_pair`])
    /// and compared, its images dropped before the metric's cells. The values are bit for bit
    /// those of the chunked way; the LODs' base renders and the reference's refinement rays
    /// are paid once more per LOD.
    fn stream_view(
        &self,
        plan: &MetricPlan,
        k: usize,
        dist: f64,
        stats: &mut LoopStats,
    ) -> ViewValues {
        let cam = self.camera(k, dist)?;
        let n = cam.window;
        let models = self.renderers.models();
        let refining = self.s.edge_sampling().samples > 0;
        // The chain's edge pixels, one render at a time; the reference's values kept.
        let t = Instant::now();
        let mut seed = vec![false; if refining { n * n } else { 0 }];
        let reference = self.renderers.render(0, &cam, &self.rs)?;
        stats.rays += reference.rays;
        refine::seed_edges(&reference, &mut seed);
        let Render {
            value: ref_value,
            coverage: ref_coverage,
            span,
            ..
        } = reference;
        drop(span);
        if refining {
            for m in 1..models.len() {
                let r = self.renderers.render(m, &cam, &self.rs)?;
                stats.rays += r.rays;
                refine::seed_edges(&r, &mut seed);
            }
        }
        let pixels = refine::dilate_edges(&seed, n, n);
        drop(seed);
        stats.render += t.elapsed();
        let t = Instant::now();
        let mut times = StageTimes::default();
        let mut reference = {
            let mut scratch = plan.scratch();
            let r = plan
                .prepare_reference(&ref_value, &ref_coverage, &mut scratch)
                .map_err(metric_error("reference", dist))?;
            times += scratch.times();
            r
        };
        drop((ref_value, ref_coverage));
        stats.metric += t.elapsed();
        let per_cell = self.per_cell();
        let mut values = vec![0.0f64; self.grid.lods * per_cell];
        let key = refine::PixelKey::new(k, dist);
        for (j, &li) in self.renderers.rendered.iter().enumerate() {
            let t = Instant::now();
            let Render {
                mut value,
                mut coverage,
                rays,
                ..
            } = self.renderers.render(1 + j, &cam, &self.rs)?;
            stats.rays += rays;
            stats.render += t.elapsed();
            let t = Instant::now();
            let pair = refine::refine_pair(
                [models[0], models[1 + j]],
                &cam,
                &self.rs,
                key,
                self.s.edge_sampling(),
                &pixels,
            )
            .map_err(|e| render_error(self.name, e))?;
            stats.refinement.add(pair.stats);
            for p in &pair.lod {
                value.data_mut()[p.pixel as usize] = p.value;
                coverage.data_mut()[p.pixel as usize] = p.coverage;
            }
            stats.refine += t.elapsed();
            let t = Instant::now();
            // The reference as this LOD sees it, patched in place and set back after.
            let patch = pair.reference.iter();
            let saved =
                reference.set_pixels(patch.map(|p| (p.pixel as usize, p.value, p.coverage)));
            let mut scratch = plan.scratch();
            let result = plan
                .transform(&reference, &value, &coverage, &mut scratch)
                .and_then(|footprint| {
                    drop((value, coverage));
                    plan.evaluate_cells(
                        &reference,
                        &footprint,
                        &mut scratch,
                        &mut values[li * per_cell..(li + 1) * per_cell],
                    )
                });
            reference.set_pixels(saved);
            times += scratch.times();
            drop(scratch);
            stats.metric += t.elapsed();
            result.map_err(metric_error(&self.names[li], dist))?;
        }
        Ok((values, times))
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

/// Projected radius (pixels) of the refinement probe's window: small enough to cost a fraction
/// of a second, large enough that its edge pixels follow the silhouettes' length.
const PROBE_RADIUS_PX: f64 = 32.0;

/// Views of the refinement probe.
const PROBE_VIEWS: usize = 3;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::config::Preset;
    use crate::bake::{load_chain, ChainSource, NoProgress};

    #[test]
    fn the_probe_predicts_the_refinement_rays() {
        let chain = load_chain(&ChainSource::Demo, &Default::default()).unwrap();
        let mut s = Preset::Preview.settings();
        s.camera_distances = vec![3.0, 6.0];
        s.views = (0..24).step_by(4).collect();
        s.lights = vec![100.0];
        s.observer_distances = vec![0.5];
        let renderers = Renderers::new(&chain).unwrap();
        let reference = chain.reference().unwrap();
        let grid = GridBake::new("demo", &chain, reference, &s, &renderers, &NoProgress);
        let rate = grid.probe_refinement().unwrap();
        let e = cost::estimate(&s, renderers.per_view(), renderers.rendered.len(), 1, rate);
        let predicted: f64 = e.distances.iter().map(|d| d.refine_rays).sum();
        let measured = grid.run().unwrap().stats.refinement.rays as f64;
        // The estimate scales the probe's rays per pixel of radius by the projected radius; on
        // the shared models' preview bakes it came within 25 % of the rays traced (demo +6 %,
        // fandisk −23 %). 35 % leaves room for this smaller grid's six views.
        let ratio = predicted / measured;
        assert!(
            (ratio - 1.0).abs() < 0.35,
            "predicted {predicted}, traced {measured}"
        );
    }
}
