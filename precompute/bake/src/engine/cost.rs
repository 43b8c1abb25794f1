//! A bake's time, estimated before it starts (`docs/reliability.md`, "Time"): the work of each
//! camera distance counted from the settings and the chain, at per-thread rates, measured on
//! this machine for this chain where the bake probes it ([`Probe`]), else this project's.
//!
//! Per view at camera distance D (window N × N, projected radius `r_px`, `m` models per view,
//! `k` LODs compared with the reference, `c` cells):
//! * base rays `m · s² · N²`, at the probe's time per base ray at `r_px` (else
//!   [`BASE_RAY_NS`]);
//! * refinement rays and time: the edge pixels lie along the silhouettes and creases, whose
//!   length grows with the projected radius, and the stopping rule's tolerance grows with it
//!   too, so both depend on the model and on `r_px`. The bake measures them first
//!   (`GridBake::probe`: the chain rendered, refined and timed on 3 views at a few radii
//!   spanning the grid's, 0.5–2.5 s) and interpolates per pixel of radius in `log r`;
//!   without a probe, [`DEFAULT_REFINE_RATE`] rays at [`REFINE_RAY_NS`] each;
//! * the metric: per compared LOD one forward FFT and `c` cells, a forward transform costing a
//!   multiple of `P·log₂P` for the padded transform of `P = P_w·P_h` pixels ([`FORWARD_NS`]),
//!   a cell the same for its CSF multiply and inverse transform ([`CELL_FFT_NS`]) plus a
//!   multiple of the window's `N²` pixels for the psychometric function and the pooling
//!   ([`CELL_PIXEL_NS`]); more with masking. A probe scales these by the metric's time on its
//!   largest window over theirs, and adds the filters' planning at the rate it measured.
//!
//! The wall time is the CPU time over the threads: every phase of the grid loop keeps all of
//! them busy (views and models in parallel, then pixels).

use crate::camera;
use crate::config::BakeSettings;
use facetlod_metric::SignalPlan;

mod probe;
pub use probe::{Probe, ProbePoint, NO_WINDOW_GROWTH};

/// CPU nanoseconds per base ray (2×2 grid, shading and accumulation included), since the bins
/// of 2026-12-18 (`render::raster`): 14–22 ns on the bakes of `docs/reliability.md#time`
/// (bunny default grid 14.6, demo 21.6, demo preview 23), rounded up so that the estimate errs
/// high; portable build.
pub const BASE_RAY_NS: f64 = 25.0;

/// CPU nanoseconds per *estimated* refinement ray (the per-pixel candidate gathering included;
/// the probe's ray count, [`RefineRate`], times this is the refinement's CPU time), 2026-12-18:
/// bunny default grid 46, its preview 48, fandisk preview 39, demo 28–36, rounded up
/// (`docs/reliability.md#time`).
pub const REFINE_RAY_NS: f64 = 55.0;

/// CPU nanoseconds per `P·log₂P` of a forward transform of the faceting signal: 0.23 when first
/// measured (1024² window padded to 1215²: 6.98 ms,
/// `docs/benchmarks/history.md#metric-benchmarks-issue-3`); the metric's three rates were all scaled by 0.4 on 2026-12-18, when the bakes' metric took 0.24–0.40 of
/// the time they predicted (cells that stop at saturation, the rows' vectorised c2r), and the
/// two FFT rates by 0.75 later that day, when the bunny's default bake still spent about 23 s of
/// CPU on a metric estimated at about 60 (`docs/reliability.md#time`).
pub const FORWARD_NS: f64 = 0.069;

/// CPU nanoseconds per `P·log₂P` of one `detect` cell's CSF multiply and inverse transform
/// (first 0.31: a 1024² window padded to 1215², 19.0 ms a cell, half of it these; scaled by 0.4
/// as [`FORWARD_NS`], then by 0.75).
pub const CELL_FFT_NS: f64 = 0.093;

/// CPU nanoseconds per window pixel of one cell's psychometric function and pooling: 9 ns where
/// the cell is pooled (the other half of the 19.0 ms), about half that on average over a bake's
/// cells, many of which are saturated and skip the pooling (`facetlod_metric`'s
/// `GaussianPool::saturates`; fitted to the bunny's default bake: 51.6 s of metric), then
/// scaled by 0.4 as [`FORWARD_NS`], then halved when the pooling became 4× faster (its row pass
/// vectorised and run only on the rows that may hold the maximum, 2026-12-18).
pub const CELL_PIXEL_NS: f64 = 0.9;

/// Masking's factor on a cell (`docs/benchmarks/history.md#masking`, pointwise).
const MASKED_CELL_FACTOR: f64 = 1.2;

/// Per-channel masking: CPU nanoseconds per `P·log₂P` of a masked cell (36 channels;
/// `docs/benchmarks/history.md#masking`: a masked cell 92 ms, its masking map 300 ms, the bank
/// 123 ms at 512² padded to 720²).
pub const CHANNEL_CELL_NS: f64 = 9.4;

/// Per-channel masking: the reference's 36-channel masking map, per cell and view.
const CHANNEL_MAP_NS: f64 = 30.6;

/// Per-channel masking: the channel bank, per cell and camera distance.
const CHANNEL_BANK_NS: f64 = 12.5;

/// Exact coverage's refinement time over the sampled rule's (`render.coverage = "exact"`;
/// the probe measures the sampled rule): 1.17 on the bunny's default bake, 1.36 on its
/// preview (2026-12-22, `docs/rendering.md`, "Exact coverage").
pub const EXACT_REFINE_FACTOR: f64 = 1.3;

/// Refinement rays per view and pixel of projected radius without a probe, for the shared
/// bunny's chain: about 49 edge pixels per pixel of radius, three quarters of them to all 512
/// points for the reference and 2.5 of its 4 LODs without the stopping rule (≈ 60,000 rays),
/// about a third of that with it at its full tolerance.
pub const DEFAULT_REFINE_RATE: RefineRate = RefineRate {
    converged: 20_000.0,
    exhaustive: 60_000.0,
};

/// Refinement rays per view and pixel of projected radius: with the stopping rule's full
/// tolerance (objects of projected radius ≥ 180 px) and with none (the tolerance shrinks as
/// `(r_px / 180)²` below, [`crate::render::EdgeSampling::tolerance_at`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineRate {
    /// With the full tolerance.
    pub converged: f64,
    /// Without the stopping rule.
    pub exhaustive: f64,
}

impl RefineRate {
    /// No refinement rays.
    pub const ZERO: RefineRate = RefineRate {
        converged: 0.0,
        exhaustive: 0.0,
    };

    /// The rate for an object of projected radius `r_px`, between the two as the tolerance.
    pub fn at(&self, r_px: f64) -> f64 {
        let t = crate::render::refine::tolerance_scale(r_px);
        (self.exhaustive + (self.converged - self.exhaustive) * t).max(0.0)
    }
}

/// The rates an estimate counts by.
#[derive(Clone, Debug, PartialEq)]
pub enum Rates {
    /// Refinement rays from a density, at this project's measured per-ray rates.
    Default(RefineRate),
    /// This chain's rendering and refinement measured on this machine.
    Probed(Probe),
}

/// Share of the threads' time the grid loop keeps busy (measured: 1.9 of 2 threads).
const EFFICIENCY: f64 = 0.95;

/// CPU nanoseconds of a phase that took `wall` on `threads` threads, as [`TimeEstimate::wall`]
/// counts them (its inverse).
pub fn cpu_ns(wall: std::time::Duration, threads: usize) -> f64 {
    wall.as_secs_f64() * 1e9 * busy_threads(threads)
}

/// The threads' worth of CPU time a phase on `threads` threads gets per second of wall time.
fn busy_threads(threads: usize) -> f64 {
    let efficiency = if threads > 1 { EFFICIENCY } else { 1.0 };
    threads.max(1) as f64 * efficiency
}

/// The estimated work of one camera distance.
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceCost {
    /// Camera distance D (bounding radii).
    pub distance: f64,
    /// Window side N (pixels).
    pub window: usize,
    /// Base rays of every view and model.
    pub base_rays: f64,
    /// Refinement rays of every view (estimated).
    pub refine_rays: f64,
    /// CPU seconds of the base rendering, the refinement and the metric.
    pub cpu: [f64; 3],
}

impl DistanceCost {
    /// CPU seconds of this distance.
    pub fn cpu_seconds(&self) -> f64 {
        self.cpu.iter().sum()
    }
}

/// A bake's estimated time.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeEstimate {
    /// Per camera distance, in the settings' order.
    pub distances: Vec<DistanceCost>,
    /// Threads it was estimated for.
    pub threads: usize,
    /// The rates it counted by (probed or the default).
    pub rates: Rates,
    /// The probe's own wall time, spent before the loop and counted in [`TimeEstimate::wall`].
    pub probe: std::time::Duration,
}

impl TimeEstimate {
    /// Estimated CPU seconds of the grid loop.
    pub fn cpu_seconds(&self) -> f64 {
        self.distances.iter().map(DistanceCost::cpu_seconds).sum()
    }

    /// Estimated wall time of the grid loop on [`TimeEstimate::threads`] threads, the probe's
    /// time included.
    pub fn wall(&self) -> std::time::Duration {
        self.probe + self.wall_of(self.cpu_seconds())
    }

    /// Estimated wall time of each phase (base rendering, edge refinement, metric), as
    /// [`TimeEstimate::wall`] divides it.
    pub fn phase_walls(&self) -> [std::time::Duration; 3] {
        std::array::from_fn(|i| self.wall_of(self.distances.iter().map(|d| d.cpu[i]).sum()))
    }

    fn wall_of(&self, cpu_seconds: f64) -> std::time::Duration {
        let s = cpu_seconds / busy_threads(self.threads);
        std::time::Duration::from_secs_f64(if s.is_finite() { s.max(0.0) } else { 0.0 })
    }
}

/// CPU nanoseconds per CSF evaluation of an unstored filter's bin (half the bins are
/// evaluated, the other half mirrored): 2.1 s per unstored cell of the demo's 8192² window
/// padded to 8640² (`docs/reliability.md`, "Memory").
pub const CSF_BIN_NS: f64 = 115.0;

impl TimeEstimate {
    /// The estimate with the memory plan's streamed distances
    /// ([`super::memory::Streamed`]): each of the `compared` LODs rendered twice, the reference
    /// refined once per LOD (a pair's rays twice an LOD's instead of the chain's one
    /// reference), the unstored filters' CSF evaluated at each use, and the metric on one
    /// thread (counted as `threads` times its CPU time, so that the wall time holds).
    pub fn with_streaming(
        mut self,
        s: &BakeSettings,
        compared: usize,
        plan: &super::memory::MemoryPlan,
    ) -> Self {
        let views = s.views.len() as f64;
        let spp = f64::from(s.samples) * f64::from(s.samples);
        let cells = s.cells();
        let threads = self.threads.max(1) as f64;
        for (d, m) in self.distances.iter_mut().zip(&plan.distances) {
            let Some(streamed) = m.streamed else {
                continue;
            };
            let n2 = (d.window * d.window) as f64;
            let extra_base = views * compared as f64 * spp * n2;
            d.base_rays += extra_base;
            d.cpu[0] += extra_base * BASE_RAY_NS * 1e-9;
            let models = compared as f64 + 1.0;
            let factor = 2.0 * compared as f64 / models;
            d.refine_rays *= factor;
            d.cpu[1] *= factor;
            let (pw, ph) = SignalPlan::padded_size_for(d.window, d.window, &cells)
                .unwrap_or((d.window, d.window));
            let unstored = cells.len().saturating_sub(streamed.stored_filters) as f64;
            let evaluated = ((pw / 2 + 1) * (ph / 2 + 1)) as f64;
            d.cpu[2] += views * compared as f64 * unstored * evaluated * CSF_BIN_NS * 1e-9;
            d.cpu[2] *= threads;
        }
        self
    }
}

/// CSF bins a filter of an `n × n` window evaluates when planned (the padded spectrum's
/// quarter: the other bins mirror them), [`CSF_BIN_NS`]'s unit.
pub fn planned_bins(n: usize, cells: &[crate::metric::Viewing]) -> f64 {
    let (pw, ph) = SignalPlan::padded_size_for(n, n, cells).unwrap_or((n, n));
    ((pw / 2 + 1) * (ph / 2 + 1)) as f64
}

/// `P·log₂P` of an `n × n` window's padded transform for `cells`.
pub fn window_units(n: usize, cells: &[crate::metric::Viewing]) -> f64 {
    let (pw, ph) = SignalPlan::padded_size_for(n, n, cells).unwrap_or((n, n));
    fft_units(pw, ph)
}

/// `P·log₂P` of a padded transform of `pw × ph` pixels.
fn fft_units(pw: usize, ph: usize) -> f64 {
    let p = (pw * ph).max(2) as f64;
    p * p.log2()
}

/// The estimate for `s`'s grid with `models` renders per view (the reference and the LODs
/// rendered), `compared` LODs compared with the reference per view, on `threads` threads;
/// `rate` from [`DEFAULT_REFINE_RATE`] (a probed chain: [`estimate_probed`]).
pub fn estimate(
    s: &BakeSettings,
    models: usize,
    compared: usize,
    threads: usize,
    rate: RefineRate,
) -> TimeEstimate {
    let rate = if s.edge_samples == 0 {
        RefineRate::ZERO
    } else if s.edge_tolerance == 0.0 {
        RefineRate {
            converged: rate.exhaustive,
            ..rate
        }
    } else {
        rate
    };
    let rate = if s.coverage == crate::render::Coverage::Exact {
        RefineRate {
            converged: rate.converged * EXACT_REFINE_FACTOR,
            exhaustive: rate.exhaustive * EXACT_REFINE_FACTOR,
        }
    } else {
        rate
    };
    let per_view = |r_px: f64, _| (rate.at(r_px) * r_px, REFINE_RAY_NS, BASE_RAY_NS);
    estimate_with(s, models, compared, threads, per_view, Rates::Default(rate))
}

/// [`estimate`] from this chain's [`Probe`]: its refinement rays and times and its base
/// rendering's time per ray at each distance's projected radius (the metric at this
/// project's rates).
pub fn estimate_probed(
    s: &BakeSettings,
    models: usize,
    compared: usize,
    threads: usize,
    probe: Probe,
) -> TimeEstimate {
    let exact = if s.coverage == crate::render::Coverage::Exact {
        EXACT_REFINE_FACTOR
    } else {
        1.0
    };
    let per_view = |r_px: f64, base_rays: f64| {
        let base = probe.base_ray_ns(base_rays).unwrap_or(BASE_RAY_NS);
        match probe.at(r_px) {
            Some((rays, ns)) if rays > 0.0 => (rays * r_px, exact * ns / rays, base),
            _ => (0.0, 0.0, base),
        }
    };
    let rates = Rates::Probed(probe.clone());
    estimate_with(s, models, compared, threads, per_view, rates)
}

/// The estimate with `per_view(r_px, base_rays)` = (refinement rays of one view, CPU ns per
/// refinement ray, CPU ns per base ray) at projected radius `r_px`, for a view of `base_rays`
/// base rays.
fn estimate_with(
    s: &BakeSettings,
    models: usize,
    compared: usize,
    threads: usize,
    per_view: impl Fn(f64, f64) -> (f64, f64, f64),
    rates: Rates,
) -> TimeEstimate {
    let proj = s.projection();
    let cells = s.cells();
    let views = s.views.len() as f64;
    let spp = f64::from(s.samples) * f64::from(s.samples);
    let probe = match &rates {
        Rates::Default(_) => None,
        Rates::Probed(p) => Some(p),
    };
    let distances = s
        .camera_distances
        .iter()
        .map(|&d| {
            let n = camera::window_size(&proj, d);
            let r_px = proj.projected_radius_px(d).min(n as f64);
            let base_rays = views * models as f64 * spp * (n * n) as f64;
            let (rays, refine_ray_ns, base_ray_ns) =
                per_view(r_px, models as f64 * spp * (n * n) as f64);
            // The edge pixels cannot outnumber the window's pixels (each costs at most
            // S_edge points for every model).
            let cap = views * (n * n) as f64 * models as f64 * f64::from(s.edge_samples);
            let refine_rays = (views * rays).min(cap);
            let mut metric_ns = metric_ns(s, n, views, compared, &cells);
            if let Some(p) = probe {
                metric_ns = metric_ns * p.metric_factor_at(window_units(n, &cells))
                    + cells.len() as f64 * planned_bins(n, &cells) * p.plan_bin_ns;
            }
            DistanceCost {
                distance: d,
                window: n,
                base_rays,
                refine_rays,
                cpu: [
                    base_rays * base_ray_ns * 1e-9,
                    refine_rays * refine_ray_ns * 1e-9,
                    metric_ns * 1e-9,
                ],
            }
        })
        .collect();
    TimeEstimate {
        distances,
        threads: threads.max(1),
        rates,
        probe: std::time::Duration::ZERO,
    }
}

/// CPU nanoseconds of the metric of `views` views in an `n × n` window with `compared` LODs
/// and `cells`, at this project's rates.
pub fn metric_ns(
    s: &BakeSettings,
    n: usize,
    views: f64,
    compared: usize,
    cells: &[crate::metric::Viewing],
) -> f64 {
    let c = cells.len() as f64;
    let channels = s.masking && s.masking_channels;
    let u = window_units(n, cells);
    let plain_cell = CELL_FFT_NS * u + CELL_PIXEL_NS * (n * n) as f64;
    let cell = match (s.masking, channels) {
        (false, _) => plain_cell,
        (true, false) => MASKED_CELL_FACTOR * plain_cell,
        (true, true) => CHANNEL_CELL_NS * u,
    };
    let mut metric_ns = views * compared as f64 * (FORWARD_NS * u + c * cell);
    if s.masking {
        // The reference's masking maps, per view (and the channel bank per distance).
        let map = if channels {
            CHANNEL_MAP_NS * u
        } else {
            plain_cell
        };
        metric_ns += views * (FORWARD_NS * u + c * map);
        if channels {
            metric_ns += c * u * CHANNEL_BANK_NS;
        }
    }
    metric_ns
}

/// A duration as a person reads it: `850 ms`, `42 s`, `5 min 27 s`, `2 h 05 min`.
pub fn human(d: std::time::Duration) -> String {
    let s = d.as_secs_f64();
    if s < 1.0 {
        format!("{:.0} ms", s * 1e3)
    } else if s < 60.0 {
        format!("{s:.0} s")
    } else if s < 3600.0 {
        let m = (s / 60.0).floor();
        format!("{m:.0} min {:02.0} s", (s - 60.0 * m).floor())
    } else {
        let h = (s / 3600.0).floor();
        format!("{h:.0} h {:02.0} min", ((s - 3600.0 * h) / 60.0).floor())
    }
}

#[cfg(test)]
mod tests {
    use super::probe::tests::{point, probe};
    use super::*;
    use crate::config::Preset;

    #[test]
    fn the_estimate_counts_the_work_of_the_settings() {
        let s = Preset::Preview.settings();
        let e = estimate(&s, 5, 4, 2, DEFAULT_REFINE_RATE);
        assert_eq!(e.distances.len(), s.camera_distances.len());
        // Base rays: the bake's own count (the demo's preview bake reports 88.5 M base rays:
        // 246.4 M rays in all, 157.9 M of them refining).
        let base: f64 = e.distances.iter().map(|d| d.base_rays).sum();
        assert!((base / 88.5e6 - 1.0).abs() < 2e-3, "{base}");
        // The refinement scales with the projected radius r_px = 180 / tan 30° / sqrt(D² − 1)
        // times the rate at it: D = 2 (r_px = 180) gets the converged rate, D = 4 (r_px = 80.5)
        // one 1 − (80.5 / 180)² of the way to the exhaustive one.
        let ratio = e.distances[0].refine_rays / e.distances[1].refine_rays;
        let f = 180.0 / (30f64).to_radians().tan();
        let (r2, r4) = (f / 3f64.sqrt(), f / 15f64.sqrt());
        let at4 = 60_000.0 - 40_000.0 * (r4 / 180.0).powi(2);
        let expected = 20_000.0 * r2 / (at4 * r4);
        assert!((ratio - expected).abs() < 1e-9, "{ratio} vs {expected}");
        // Without the stopping rule, the exhaustive rate at every radius: sqrt(15/3).
        let mut exhaustive = s.clone();
        exhaustive.edge_tolerance = 0.0;
        let x = estimate(&exhaustive, 5, 4, 2, DEFAULT_REFINE_RATE);
        let ratio = x.distances[0].refine_rays / x.distances[1].refine_rays;
        assert!((ratio - 5f64.sqrt()).abs() < 1e-9, "{ratio}");
        // Twice the threads, about half the wall time; no refinement, less time.
        let one = estimate(&s, 5, 4, 1, DEFAULT_REFINE_RATE);
        let r = one.wall().as_secs_f64() / e.wall().as_secs_f64();
        assert!((1.8..2.0).contains(&r), "{r}");
        let mut plain = s.clone();
        plain.edge_samples = 0;
        let p = estimate(&plain, 5, 4, 2, DEFAULT_REFINE_RATE);
        assert!(p.distances.iter().all(|d| d.refine_rays == 0.0));
        assert!(p.wall() < e.wall());
        // Masking costs more metric time; per-channel masking much more.
        let mut masked = s.clone();
        masked.masking = true;
        let m = estimate(&masked, 5, 4, 2, RefineRate::ZERO);
        masked.masking_channels = true;
        let ch = estimate(&masked, 5, 4, 2, RefineRate::ZERO);
        let metric = |e: &TimeEstimate| e.distances.iter().map(|d| d.cpu[2]).sum::<f64>();
        assert!(metric(&m) > metric(&p) && metric(&ch) > 5.0 * metric(&m));
    }

    #[test]
    fn a_probed_estimate_gives_the_probe_its_own_time_back() {
        // One distance whose projected radius and window are the probe's: the estimate's
        // refinement and base rendering are the probe's per view, times the views, over the
        // threads.
        let mut s = Preset::Preview.settings();
        s.camera_distances = vec![4.0];
        let proj = s.projection();
        let r = proj.projected_radius_px(4.0);
        let n = camera::window_size(&proj, 4.0) as f64;
        let base_rays = 5.0 * 4.0 * n * n;
        let p = probe(
            vec![point(r, 1000.0, 50_000.0, (base_rays, 40.0 * base_rays))],
            2.0,
        );
        let threads = 2;
        let e = estimate_probed(&s, 5, 4, threads, p);
        let views = s.views.len() as f64;
        let d = &e.distances[0];
        assert!((d.refine_rays - views * 1000.0 * r).abs() < 1e-6 * d.refine_rays);
        let refine_wall = views * 50_000.0 * r * 1e-9;
        let spent = std::time::Duration::from_secs_f64(refine_wall / (threads as f64 * EFFICIENCY));
        assert!((cpu_ns(spent, threads) * 1e-9 - d.cpu[1]).abs() < 1e-6 * d.cpu[1]);
        let base = views * base_rays * 40e-9;
        assert!(
            (d.cpu[0] - base).abs() < 1e-9 * base,
            "{} vs {base}",
            d.cpu[0]
        );
        // The metric at the project's rates times the probe's factor.
        let plain = estimate(&s, 5, 4, threads, DEFAULT_REFINE_RATE);
        assert!((d.cpu[2] - 2.0 * plain.distances[0].cpu[2]).abs() < 1e-12);
        // The probe's own time is part of the wall time.
        let mut with_probe = e.clone();
        with_probe.probe = std::time::Duration::from_secs(3);
        assert_eq!(
            with_probe.wall(),
            e.wall() + std::time::Duration::from_secs(3)
        );
    }

    #[test]
    fn durations_read_as_people_write_them() {
        use std::time::Duration;
        assert_eq!(human(Duration::from_millis(850)), "850 ms");
        assert_eq!(human(Duration::from_secs_f64(42.4)), "42 s");
        assert_eq!(human(Duration::from_secs(327)), "5 min 27 s");
        assert_eq!(human(Duration::from_secs(7500)), "2 h 05 min");
    }
}
