//! Scoring one view: SPEC §1–§2 for one (view, camera distance) of a chain. The reference and
//! the LODs are rendered from the view, their edge pixels refined with the same points on both
//! sides of every difference (the converged box filter, [`refine`]), and the metric is run for
//! each viewing condition: [`Scorer::score`] returns every LOD's probabilities and, on request,
//! the stages' maps. A [`Scorer`] is prepared once per chain and settings (the BVHs, the
//! projection) and scores many views, as dssim prepares a reference once and compares many.
//!
//! The grid bake ([`crate::engine`]) runs the same phases over chunks of views ([`Scorer::render`],
//! [`Scorer::refine`], [`Scorer::compare`]) or one LOD at a time ([`Scorer::stream`]); the LOD
//! search and the hiding search go through the engine; `facetlod signal`, the report's "why"
//! pictures and the hiding pictures call [`Scorer::score`] with the maps.

use std::time::{Duration, Instant};

use crate::camera::{self, Camera, Projection};
use crate::chain::Chain;
use crate::config::BakeSettings;
use crate::error::BakeError;
use crate::image::Image;
use crate::metric::{Evaluation, MetricError, MetricPlan, MetricSettings, StageTimes, Viewing};
use crate::render::{refine, Render, RenderError, RenderSettings, Renderer};
use crate::scene::{Bounds, Model};
use facetlod_runtime::Aggregator;

/// The error of rendering `model` (a LOD name, "reference" or the job's name).
fn render_error(model: &str, source: RenderError) -> BakeError {
    BakeError::Render {
        model: model.to_string(),
        source,
    }
}

/// The error of the metric of `model` at camera distance `distance`.
pub(crate) fn metric_error(model: &str, distance: f64) -> impl FnOnce(MetricError) -> BakeError {
    let model = model.to_string();
    move |source| BakeError::Metric {
        model,
        distance,
        source,
    }
}

/// A chain prepared for scoring views: one BVH per model, built once, the cameras' projection
/// and the settings' rendering, sampling and metric.
pub struct Scorer {
    /// The job's name, in errors.
    name: String,
    /// The separate reference's renderer; `None` where LOD 0 is the reference.
    reference: Option<Renderer>,
    /// Every LOD's, finest first.
    lods: Vec<Renderer>,
    /// The LODs' names.
    names: Vec<String>,
    /// The LODs rendered per view besides the reference: every LOD, except LOD 0 when it is
    /// the reference (SPEC §3: LOD 0 against itself is 0; it is not rendered twice).
    rendered: Vec<usize>,
    /// Wall time of the BVH builds.
    build_time: Duration,
    bounds: Bounds,
    proj: Projection,
    rs: RenderSettings,
    sampling: refine::EdgeSampling,
    metric: MetricSettings,
    aggregator: Aggregator,
    directions: [glam::Vec3; 24],
}

/// Times and counts of the phases of scoring (summed over calls).
#[derive(Clone, Debug, Default)]
pub struct PhaseStats {
    /// Cameras and base ray tracing.
    pub render: Duration,
    /// Edge detection and refinement rendering.
    pub refine: Duration,
    /// Filter planning and the metric.
    pub metric: Duration,
    /// Base rays (refinement rays are in `refinement`).
    pub rays: u64,
    /// Edge pixels refined and the rays that took.
    pub refinement: refine::Refinement,
}

/// One view's score.
#[derive(Clone, Debug)]
pub struct ViewScore {
    /// The view's camera.
    pub camera: Camera,
    /// `probabilities[lod * cells + cell]` under the settings' aggregator; LOD 0 stays 0 when
    /// it is the reference.
    pub probabilities: Vec<f64>,
    /// With maps: the renders and each rendered LOD's stage maps.
    pub maps: Option<ViewMaps>,
}

/// The pictures behind a [`ViewScore`].
#[derive(Clone, Debug)]
pub struct ViewMaps {
    /// The reference's refined render.
    pub reference: Render,
    /// Each rendered LOD, in chain order.
    pub lods: Vec<LodMaps>,
}

/// One LOD's render and the metric's maps per viewing condition.
#[derive(Clone, Debug)]
pub struct LodMaps {
    /// Its index in the chain.
    pub lod: usize,
    /// Its refined render.
    pub render: Render,
    /// The faceting signal `C` (the LOD minus the reference after the nonlinearity).
    pub signal: Image,
    /// Per viewing condition: every aggregator's probability and the maps.
    pub cells: Vec<Evaluation>,
}

impl Scorer {
    /// Prepares `chain` (job `name`) for `s`'s rendering and metric.
    pub fn new(name: &str, chain: &Chain, s: &BakeSettings) -> Result<Self, BakeError> {
        let reference = chain.reference().ok_or_else(|| BakeError::EmptyChain {
            name: name.to_owned(),
        })?;
        let t0 = Instant::now();
        let separate = match &chain.reference {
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
        Ok(Self::prepared(
            name,
            reference,
            separate,
            lods,
            chain.names.clone(),
            rendered,
            build_time,
            s,
        ))
    }

    /// Prepares the pair of `reference` and one LOD (`lod_name` in errors) as a one-LOD chain.
    pub fn pair(
        name: &str,
        reference: &Model,
        lod_name: &str,
        lod: &Model,
        s: &BakeSettings,
    ) -> Result<Self, BakeError> {
        let t0 = Instant::now();
        let r = Renderer::new(reference).map_err(|e| render_error("reference", e))?;
        let l = Renderer::new(lod).map_err(|e| render_error(lod_name, e))?;
        let build_time = t0.elapsed();
        Ok(Self::prepared(
            name,
            reference,
            Some(r),
            vec![l],
            vec![lod_name.to_owned()],
            vec![0],
            build_time,
            s,
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn prepared(
        name: &str,
        reference: &Model,
        separate: Option<Renderer>,
        lods: Vec<Renderer>,
        names: Vec<String>,
        rendered: Vec<usize>,
        build_time: Duration,
        s: &BakeSettings,
    ) -> Self {
        Self {
            name: name.to_owned(),
            reference: separate,
            lods,
            names,
            rendered,
            build_time,
            bounds: Bounds::of_model(reference),
            proj: s.projection(),
            rs: s.render_settings(),
            sampling: s.edge_sampling(),
            metric: s.metric_settings(),
            aggregator: s.aggregator,
            directions: camera::view_directions(),
        }
    }

    /// The LODs of the chain.
    pub fn lod_count(&self) -> usize {
        self.lods.len()
    }

    /// The LODs rendered per view besides the reference (every LOD but LOD 0 when it is the
    /// reference).
    pub fn rendered(&self) -> &[usize] {
        &self.rendered
    }

    /// Models rendered per view: the reference, then the [`Scorer::rendered`] LODs.
    pub fn per_view(&self) -> usize {
        1 + self.rendered.len()
    }

    /// Wall time of the BVH builds.
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// The settings' edge sampling.
    pub fn edge_sampling(&self) -> refine::EdgeSampling {
        self.sampling
    }

    /// The cameras' projection.
    pub fn projection(&self) -> &Projection {
        &self.proj
    }

    /// The camera of view `view` (0–23, the table's order) at camera distance `distance`.
    pub fn camera(&self, view: usize, distance: f64) -> Result<Camera, BakeError> {
        let direction = self
            .directions
            .get(view)
            .copied()
            .unwrap_or(self.directions[0]);
        Camera::new(&self.bounds, direction, distance, &self.proj).map_err(|source| {
            BakeError::Camera {
                model: self.name.clone(),
                distance,
                source,
            }
        })
    }

    /// The metric planned for the window at `distance` and the viewing conditions `cells`,
    /// storing the first `stored` cells' filters (`usize::MAX`: all; the values do not depend
    /// on it).
    pub fn plan(
        &self,
        distance: f64,
        cells: &[Viewing],
        stored: usize,
    ) -> Result<MetricPlan, BakeError> {
        let window = camera::window_size(&self.proj, distance);
        MetricPlan::with_stored_filters(window, window, cells, self.metric, stored)
            .map_err(metric_error(&self.name, distance))
    }

    /// Renders model `m` (0 the reference, `1 + j` LOD `rendered[j]`) for `camera`.
    pub fn render(&self, m: usize, camera: &Camera) -> Result<Render, BakeError> {
        match m.checked_sub(1).map(|j| self.rendered[j]) {
            None => self
                .reference
                .as_ref()
                .unwrap_or(&self.lods[0])
                .render(camera, &self.rs)
                .map_err(|e| render_error("reference", e)),
            Some(li) => self.lods[li]
                .render(camera, &self.rs)
                .map_err(|e| render_error(&self.names[li], e)),
        }
    }

    /// The models rendered per view, in [`Scorer::per_view`] order.
    fn models(&self) -> Vec<&Renderer> {
        std::iter::once(self.reference.as_ref().unwrap_or(&self.lods[0]))
            .chain(self.rendered.iter().map(|&li| &self.lods[li]))
            .collect()
    }

    /// Refines one view's renders (`renders[m]` as [`Scorer::render`] numbers them) in place
    /// with `sampling` (SPEC §1's converged box filter, the same points for every model).
    pub fn refine(
        &self,
        view: usize,
        distance: f64,
        camera: &Camera,
        renders: &mut [Render],
        sampling: refine::EdgeSampling,
    ) -> Result<refine::ChainRefinement, BakeError> {
        refine::refine_chain(
            &self.models(),
            renders,
            camera,
            &self.rs,
            refine::PixelKey::new(view, distance),
            sampling,
        )
        .map_err(|e| render_error(&self.name, e))
    }

    /// One view's `values[lod][cell]`: the reference (`renders[0]`) compared with each
    /// rendered LOD (`renders[1 + j]`) under `plan`; LOD 0 stays 0 when it is the reference.
    /// With the time the metric's stages took.
    pub fn compare(
        &self,
        plan: &MetricPlan,
        distance: f64,
        renders: &[Render],
        patches: &refine::ChainRefinement,
    ) -> Result<(Vec<f64>, StageTimes), BakeError> {
        let per_cell = plan.filters().len();
        let ref_render = &renders[0];
        let mut scratch = plan.scratch();
        let mut reference = plan
            .prepare_reference(&ref_render.value, &ref_render.coverage, &mut scratch)
            .map_err(metric_error("reference", distance))?;
        let mut values = vec![0.0f64; self.lods.len() * per_cell];
        for (j, &li) in self.rendered.iter().enumerate() {
            // The reference as this LOD sees it (same points on both sides), patched in place
            // and set back after.
            let patch = patches.reference_patches(1 + j).iter();
            let saved =
                reference.set_pixels(patch.map(|p| (p.pixel as usize, p.value, p.coverage)));
            let lod = &renders[1 + j];
            let result = plan.compare(
                &reference,
                &lod.value,
                &lod.coverage,
                &mut scratch,
                &mut values[li * per_cell..(li + 1) * per_cell],
            );
            reference.set_pixels(saved);
            result.map_err(metric_error(&self.names[li], distance))?;
        }
        Ok((values, scratch.times()))
    }

    /// Scores view `view` at camera distance `distance` for each viewing condition of `cells`:
    /// renders, refines, runs the metric; with `maps`, also returns the renders and the
    /// stages' maps (which cost one more evaluation per cell).
    pub fn score(
        &self,
        view: usize,
        distance: f64,
        cells: &[Viewing],
        maps: bool,
    ) -> Result<ViewScore, BakeError> {
        let camera = self.camera(view, distance)?;
        let mut renders = (0..self.per_view())
            .map(|m| self.render(m, &camera))
            .collect::<Result<Vec<_>, _>>()?;
        let patches = self.refine(view, distance, &camera, &mut renders, self.sampling)?;
        let plan = self.plan(distance, cells, usize::MAX)?;
        if !maps {
            let (probabilities, _) = self.compare(&plan, distance, &renders, &patches)?;
            return Ok(ViewScore {
                camera,
                probabilities,
                maps: None,
            });
        }
        let (probabilities, maps) = self.maps(&plan, distance, renders, &patches)?;
        Ok(ViewScore {
            camera,
            probabilities,
            maps: Some(maps),
        })
    }

    /// [`Scorer::compare`] with every cell's maps.
    fn maps(
        &self,
        plan: &MetricPlan,
        distance: f64,
        renders: Vec<Render>,
        patches: &refine::ChainRefinement,
    ) -> Result<(Vec<f64>, ViewMaps), BakeError> {
        let n = plan.filters().len();
        let mut scratch = plan.scratch();
        let mut renders = renders.into_iter();
        let ref_render = renders.next().expect("the reference is rendered");
        let mut reference = plan
            .prepare_reference(&ref_render.value, &ref_render.coverage, &mut scratch)
            .map_err(metric_error("reference", distance))?;
        let mut values = vec![0.0f64; self.lods.len() * n];
        let mut lods = Vec::with_capacity(self.rendered.len());
        for ((j, &li), render) in self.rendered.iter().enumerate().zip(renders) {
            let patch = patches.reference_patches(1 + j).iter();
            let saved =
                reference.set_pixels(patch.map(|p| (p.pixel as usize, p.value, p.coverage)));
            let mut evaluations = Vec::with_capacity(n);
            let mut signal = None;
            for c in 0..n {
                let ev = plan
                    .compare_maps(&reference, &render.value, &render.coverage, c, &mut scratch)
                    .map_err(metric_error(&self.names[li], distance))?;
                values[li * n + c] = ev.probabilities.get(self.aggregator);
                signal.get_or_insert_with(|| scratch.faceting_signal().clone());
                evaluations.push(ev);
            }
            reference.set_pixels(saved);
            lods.push(LodMaps {
                lod: li,
                render,
                signal: signal.unwrap_or_else(|| Image::filled(1, 1, 0.0)),
                cells: evaluations,
            });
        }
        let maps = ViewMaps {
            reference: ref_render,
            lods,
        };
        Ok((values, maps))
    }

    /// One view with one LOD's images alive at a time, for windows too large for the chunked
    /// phases (the memory plan's streamed mode, masking off): every model rendered once for the
    /// chain's edge pixels ([`refine::seed_edges`]), then each LOD rendered again, refined
    /// against the reference at those pixels ([`refine::refine_pair`]) and compared, its images
    /// dropped before the metric's cells. The values are bit for bit those of
    /// [`Scorer::compare`] after [`Scorer::refine`]; the LODs' base renders and the reference's
    /// refinement rays are paid once more per LOD.
    pub fn stream(
        &self,
        plan: &MetricPlan,
        view: usize,
        distance: f64,
        stats: &mut PhaseStats,
    ) -> Result<(Vec<f64>, StageTimes), BakeError> {
        let cam = self.camera(view, distance)?;
        let refining = self.sampling.samples > 0;
        let t = Instant::now();
        let ((ref_value, ref_coverage), pixels) = self.stream_edges(&cam, refining, stats)?;
        stats.render += t.elapsed();
        let t = Instant::now();
        let mut times = StageTimes::default();
        let mut reference = {
            let mut scratch = plan.scratch();
            let r = plan
                .prepare_reference(&ref_value, &ref_coverage, &mut scratch)
                .map_err(metric_error("reference", distance))?;
            times += scratch.times();
            r
        };
        drop((ref_value, ref_coverage));
        stats.metric += t.elapsed();
        let per_cell = plan.filters().len();
        let mut values = vec![0.0f64; self.lods.len() * per_cell];
        let models = self.models();
        let key = refine::PixelKey::new(view, distance);
        for (j, &li) in self.rendered.iter().enumerate() {
            let t = Instant::now();
            let Render {
                mut value,
                mut coverage,
                rays,
                ..
            } = self.render(1 + j, &cam)?;
            stats.rays += rays;
            stats.render += t.elapsed();
            let t = Instant::now();
            let pair = refine::refine_pair(
                [models[0], models[1 + j]],
                &cam,
                &self.rs,
                key,
                self.sampling,
                &pixels,
            )
            .map_err(|e| render_error(&self.name, e))?;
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
            result.map_err(metric_error(&self.names[li], distance))?;
        }
        Ok((values, times))
    }

    /// The streamed view's reference values and coverage and the chain's dilated edge pixels,
    /// one render at a time (only the reference's value and coverage kept).
    fn stream_edges(
        &self,
        cam: &Camera,
        refining: bool,
        stats: &mut PhaseStats,
    ) -> Result<((Image, Image), Vec<u32>), BakeError> {
        let n = cam.window;
        let mut seed = vec![false; if refining { n * n } else { 0 }];
        let reference = self.render(0, cam)?;
        stats.rays += reference.rays;
        refine::seed_edges(&reference, &mut seed);
        let Render {
            value, coverage, ..
        } = reference;
        if refining {
            for m in 1..self.per_view() {
                let r = self.render(m, cam)?;
                stats.rays += r.rays;
                refine::seed_edges(&r, &mut seed);
            }
        }
        let pixels = refine::dilate_edges(&seed, n, n);
        Ok(((value, coverage), pixels))
    }
}
