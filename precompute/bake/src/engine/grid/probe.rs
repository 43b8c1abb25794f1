//! The probe before a bake's grid loop ([`GridBake::probe`]): the chain rendered, refined and
//! timed at a few projected radii on this machine, for the time estimate
//! ([`cost::estimate_probed`], `docs/reliability.md`, "Time").

use std::time::{Duration, Instant};

use super::{ChunkRenders, GridBake};
use crate::camera;
use crate::engine::cost;
use crate::error::BakeError;
use crate::metric::StageTimes;
use crate::render::refine;

/// The loop's first chunk of views at its first distance, rendered and refined by the probe
/// exactly as the loop does it (same distance, views and sampling), handed to the loop
/// ([`GridBake::distance`]) instead of being done twice, with the time it took.
pub(super) struct ProbedChunk {
    /// The camera distance's index in the settings.
    pub ci: usize,
    /// The chunk's views.
    pub views: Vec<usize>,
    pub renders: ChunkRenders,
    pub patches: Vec<refine::ChainRefinement>,
    /// The refinement's counts for the chunk.
    pub refinement: refine::Refinement,
    /// Wall time of the chunk's rendering and of its refinement.
    pub render: Duration,
    pub refine: Duration,
}

impl GridBake<'_> {
    /// The chain rendered and refined (sampled rule) on [`PROBE_VIEWS`] views spread over the
    /// settings', at [`probe_radii`] spanning the grid's projected radii, timed: rays and
    /// times per view and pixel of radius (about a second of CPU on the bunny's chain). Where
    /// the largest of those radii is the loop's first distance's (the preview's D = 2), that
    /// point is the loop's first chunk instead, and comes back for the loop to use.
    pub(super) fn probe(&self) -> Result<(cost::Probe, Option<ProbedChunk>), BakeError> {
        if self.s.edge_samples == 0 || self.s.views.is_empty() {
            return Ok((cost::Probe::UNMEASURED, None));
        }
        let proj = self.scorer.projection();
        let threads = rayon::current_num_threads();
        let k = PROBE_VIEWS.min(self.s.views.len());
        let views: Vec<usize> = (0..k)
            .map(|i| self.s.views[i * self.s.views.len() / k])
            .collect();
        let sampling = refine::EdgeSampling {
            coverage: refine::Coverage::Sampled,
            ..self.s.edge_sampling()
        };
        let radii: Vec<f64> = self
            .s
            .camera_distances
            .iter()
            .map(|&d| {
                proj.projected_radius_px(d)
                    .min(camera::window_size(proj, d) as f64)
            })
            .collect();
        let mut probe = cost::Probe::UNMEASURED;
        let probe_radii = probe_radii(&radii);
        let first = self.first_chunk(sampling, &radii, &probe_radii);
        let mut probed = None;
        for (i, &r_px) in probe_radii.iter().enumerate() {
            let last = i + 1 == probe_radii.len();
            let (dist, views) = match (&first, last) {
                (Some(views), true) => (self.s.camera_distances[0], views),
                _ => ((proj.focal_px() / r_px).hypot(1.0), &views),
            };
            let k = views.len();
            let t = Instant::now();
            let mut renders = self.render_chunk(views, dist)?;
            let render = t.elapsed();
            let t = Instant::now();
            let mut stats = refine::Refinement::default();
            let patches = self.refine_chunk(views, dist, sampling, &mut renders, &mut stats)?;
            let refine = t.elapsed();
            let (render_ns, refine_ns) =
                (cost::cpu_ns(render, threads), cost::cpu_ns(refine, threads));
            // Masking's cells cost many times a plain one (36 channels: about 20×); their
            // rates stay the project's rather than make the probe a large part of the bake.
            if last && !self.s.masking {
                (probe.metric_factor, probe.plan_bin_ns) =
                    self.probe_metric(dist, &renders, &patches)?;
                probe.window_growth = self.window_growth(camera::window_size(proj, dist));
            }
            let n = camera::window_size(proj, dist) as f64;
            let per = k as f64 * r_px;
            probe.points.push(cost::ProbePoint {
                r_px,
                rays: stats.rays as f64 / per,
                refine_ns: refine_ns / per,
                base_rays: self.scorer.per_view() as f64
                    * f64::from(self.s.samples * self.s.samples)
                    * n
                    * n,
                base_ns: render_ns / k as f64,
            });
            if last && first.is_some() {
                probed = Some(ProbedChunk {
                    ci: 0,
                    views: views.clone(),
                    renders,
                    patches,
                    refinement: stats,
                    render,
                    refine,
                });
            }
        }
        Ok((probe, probed))
    }

    /// The views of the loop's first chunk at its first distance, where the probe's largest
    /// radius is that distance's and the loop would render and refine the chunk as the probe
    /// does (the same sampling, not streamed); else `None`.
    fn first_chunk(
        &self,
        sampling: refine::EdgeSampling,
        grid_radii: &[f64],
        probe_radii: &[f64],
    ) -> Option<Vec<usize>> {
        let (&r0, &top) = (grid_radii.first()?, probe_radii.last()?);
        let streamed = self.memory.and_then(|m| m.distances.first()?.streamed);
        // The radii are one computation's result or its cap; the tolerance is rounding's.
        let same_radius = (r0 - top).abs() <= 1e-9 * top;
        (same_radius && streamed.is_none() && sampling == self.scorer.edge_sampling()).then(|| {
            let n = self.chunk_len(0).min(self.s.views.len());
            self.s.views[..n].to_vec()
        })
    }

    /// The metric on [`PROBE_METRIC_VIEWS`] of the probe's views at `dist`: its thread time
    /// over what the project's rates give for it ([`cost::metric_ns`]), and the filters'
    /// planning in CPU nanoseconds per cell and evaluated bin ([`cost::planned_bins`]).
    fn probe_metric(
        &self,
        dist: f64,
        renders: &ChunkRenders,
        patches: &[refine::ChainRefinement],
    ) -> Result<(f64, f64), BakeError> {
        let t = Instant::now();
        let plan = self.scorer.plan(dist, &self.cells, usize::MAX)?;
        let planning = cost::cpu_ns(t.elapsed(), rayon::current_num_threads());
        let per_view = self.scorer.per_view();
        let k = PROBE_METRIC_VIEWS.min(renders.cams.len());
        let some = ChunkRenders {
            cams: renders.cams[..k].to_vec(),
            renders: renders.renders[..k * per_view].to_vec(),
        };
        let mut spent = StageTimes::default();
        for r in self.compare_chunk(&plan, dist, &some, &patches[..k]) {
            spent += r?.1;
        }
        let n = camera::window_size(self.scorer.projection(), dist);
        let compared = self.scorer.rendered().len();
        let counted = cost::metric_ns(self.s, n, k as f64, compared, &self.cells);
        let measured = spent.total().as_secs_f64() * 1e9;
        let factor = if counted > 0.0 && measured > 0.0 {
            (measured / counted).clamp(METRIC_FACTOR_RANGE.0, METRIC_FACTOR_RANGE.1)
        } else {
            1.0
        };
        let bins = self.cells.len() as f64 * cost::planned_bins(n, &self.cells);
        Ok((factor, if bins > 0.0 { planning / bins } else { 0.0 }))
    }

    /// [`cost::Probe::window_growth`]: a forward transform timed on the probe's window (`n`
    /// pixels a side) and on the grid's largest; `(0, 0, 1)` if either cannot be planned.
    fn window_growth(&self, n: usize) -> (f64, f64, f64) {
        let proj = self.scorer.projection();
        let largest = self
            .s
            .camera_distances
            .iter()
            .map(|&d| camera::window_size(proj, d))
            .max()
            .unwrap_or(n);
        let per_unit = |side: usize| -> Option<f64> {
            let plan = facetlod_metric::SignalPlan::for_viewings(side, side, &self.cells).ok()?;
            let image = facetlod_metric::image::Image::filled(side, side, 0.5);
            let mut ws = plan.workspace();
            let mut spectrum = plan.zero_spectrum();
            // The fastest of three (the first also warms the plan and the buffers).
            let mut best = f64::INFINITY;
            for _ in 0..3 {
                let t = Instant::now();
                plan.forward_into(&image, &mut spectrum, &mut ws).ok()?;
                best = best.min(t.elapsed().as_secs_f64());
            }
            Some(best * 1e9 / cost::window_units(side, &self.cells))
        };
        if largest <= n {
            return cost::NO_WINDOW_GROWTH;
        }
        match (per_unit(n), per_unit(largest)) {
            (Some(a), Some(b)) if a > 0.0 && b > 0.0 => (
                cost::window_units(n, &self.cells),
                cost::window_units(largest, &self.cells),
                b / a,
            ),
            _ => cost::NO_WINDOW_GROWTH,
        }
    }
}

/// Ratio between the probe's successive radii: rays per pixel of radius change by up to about
/// 2× over it (`docs/reliability.md`, "Time").
const PROBE_RADIUS_STEP: f64 = 4.0;

/// The probe's radii (pixels, increasing): from the grid's smallest projected radius (at least
/// one pixel) to its largest, capped at the radius from which the stopping rule has all of its
/// tolerance ([`refine::CONVERGED_RADIUS_PX`]; above it the rays grow with the radius alone),
/// evenly spaced in `log r` at most [`PROBE_RADIUS_STEP`] apart.
fn probe_radii(grid_radii: &[f64]) -> Vec<f64> {
    let finite = || {
        grid_radii
            .iter()
            .copied()
            .filter(|r| r.is_finite() && *r > 0.0)
    };
    let (Some(lo), Some(hi)) = (finite().reduce(f64::min), finite().reduce(f64::max)) else {
        return Vec::new();
    };
    let hi = hi.clamp(1.0, refine::CONVERGED_RADIUS_PX);
    let lo = lo.clamp(1.0, hi);
    let steps = ((hi / lo).ln() / PROBE_RADIUS_STEP.ln()).ceil().max(0.0) as usize;
    if steps == 0 {
        return vec![hi];
    }
    (0..=steps)
        .map(|i| lo * (hi / lo).powf(i as f64 / steps as f64))
        .collect()
}

/// The range the probe's metric factor is held to (a machine several times faster or slower
/// than this project's, or a probe disturbed by other work).
const METRIC_FACTOR_RANGE: (f64, f64) = (0.25, 8.0);

/// Views of the probe's metric (of its [`PROBE_VIEWS`], at its largest radius): one per thread
/// of the project's machine.
const PROBE_METRIC_VIEWS: usize = 2;

/// Views of the refinement probe.
const PROBE_VIEWS: usize = 3;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{load_chain, ChainSource, NoProgress};
    use crate::config::Preset;
    use crate::score::Scorer;

    #[test]
    fn the_probe_spans_the_grids_radii_in_steps_of_at_most_four() {
        let s = crate::config::BakeSettings::default();
        let proj = s.projection();
        let radii: Vec<f64> = s
            .camera_distances
            .iter()
            .map(|&d| {
                proj.projected_radius_px(d)
                    .min(camera::window_size(&proj, d) as f64)
            })
            .collect();
        let p = probe_radii(&radii);
        let lo = radii.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((p[0] - lo).abs() < 1e-9, "{p:?}");
        assert!(
            (p[p.len() - 1] - refine::CONVERGED_RADIUS_PX).abs() < 1e-9,
            "{p:?}"
        );
        for w in p.windows(2) {
            assert!(
                w[1] > w[0] && w[1] / w[0] <= PROBE_RADIUS_STEP + 1e-9,
                "{p:?}"
            );
        }
        // Few points: the default grid's 3.7 … 540 px in four.
        assert_eq!(p.len(), 4, "{p:?}");
        // A grid of far distances alone: its radii, not the capped one.
        assert_eq!(probe_radii(&[6.0, 12.0]), vec![6.0, 12.0]);
        assert_eq!(probe_radii(&[50.0]), vec![50.0]);
        assert_eq!(probe_radii(&[0.2, 400.0]).first(), Some(&1.0));
        assert!(probe_radii(&[f64::INFINITY]).is_empty());
    }

    /// The preview's settings on 6 views and one cell at `camera_distances`.
    fn small_grid(camera_distances: Vec<f64>) -> crate::config::BakeSettings {
        crate::config::BakeSettings {
            camera_distances,
            views: (0..24).step_by(4).collect(),
            lights: vec![100.0],
            observer_distances: vec![0.5],
            ..Preset::Preview.settings()
        }
    }

    #[test]
    fn the_loop_given_the_probes_chunk_computes_what_it_would_have() {
        let chain = load_chain(&ChainSource::Demo, &Default::default()).unwrap();
        // D = 3 first: its 110 px are the probe's largest radius, so its first chunk is lent.
        let s = small_grid(vec![3.0, 12.0]);
        let scorer = Scorer::new("demo", &chain, &s).unwrap();
        let grid = GridBake::new("demo", &chain, &s, &scorer, &NoProgress);
        let (_, probed) = grid.probe().unwrap();
        let probed = probed.expect("the first distance's radius is the probe's largest");
        assert_eq!(
            (probed.ci, probed.views.len()),
            (0, grid.chunk_len(0).min(6))
        );
        let mut lent = super::super::LoopStats::default();
        let (with, _) = grid.distance(0, 3.0, 1, &mut lent, Some(probed)).unwrap();
        let mut own = super::super::LoopStats::default();
        let (without, _) = grid.distance(0, 3.0, 1, &mut own, None).unwrap();
        let bits = |r: &super::super::ViewResults| -> Vec<Vec<u64>> {
            r.iter()
                .map(|v| v.as_ref().unwrap().iter().map(|x| x.to_bits()).collect())
                .collect()
        };
        assert_eq!(bits(&with), bits(&without));
        let counts = |l: &super::super::LoopStats| {
            let r = l.phases.refinement;
            (l.phases.rays, r.rays, r.pixels, r.full_pixels)
        };
        assert_eq!(counts(&lent), counts(&own));
        assert!(lent.phases.render > Duration::ZERO && lent.phases.refine > Duration::ZERO);
    }

    #[test]
    fn the_probe_predicts_the_refinement_rays() {
        let chain = load_chain(&ChainSource::Demo, &Default::default()).unwrap();
        // Projected radii 110, 80, 53 and 26 px: the probe measures 26, 54 and 110 px.
        let s = small_grid(vec![3.0, 4.0, 6.0, 12.0]);
        let scorer = Scorer::new("demo", &chain, &s).unwrap();
        let grid = GridBake::new("demo", &chain, &s, &scorer, &NoProgress);
        let (probe, _) = grid.probe().unwrap();
        let e = cost::estimate_probed(&s, scorer.per_view(), scorer.rendered().len(), 1, probe);
        let predicted: f64 = e.distances.iter().map(|d| d.refine_rays).sum();
        let measured = grid.run().unwrap().stats.phases.refinement.rays as f64;
        // The probe's rays per pixel of radius, interpolated in log r and scaled by each
        // distance's radius: on the previews 0.79–1.14× the rays traced (demo 0.98;
        // docs/reliability.md, "Time"). 15 % leaves room for the probe's 3 views against this
        // grid's 6.
        let ratio = predicted / measured;
        assert!(
            (ratio - 1.0).abs() < 0.15,
            "predicted {predicted}, traced {measured}"
        );
    }
}
