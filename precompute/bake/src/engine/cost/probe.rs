//! The rates a probe measured ([`Probe`]; taken by `GridBake::probe`, `engine/grid/probe.rs`)
//! and how the estimate reads them between and beyond the radii it measured.

/// What the probe measured at one projected radius ([`Probe`]): per view, the refinement's
/// rays and CPU time per pixel of radius, and the base rendering's rays and CPU time. CPU time
/// is the probe's wall time × threads × 0.95 ([`super::cpu_ns`]), so that the estimate's division by
/// the same gives the probe's own wall time back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbePoint {
    /// Projected radius of the bounding sphere (pixels).
    pub r_px: f64,
    /// Refinement rays per view and pixel of radius, with the stopping rule's tolerance at
    /// this radius.
    pub rays: f64,
    /// Refinement CPU nanoseconds per view and pixel of radius (candidate gathering
    /// included).
    pub refine_ns: f64,
    /// Base rays per view (every model).
    pub base_rays: f64,
    /// Base rendering CPU nanoseconds per view (every model): a part per triangle (each
    /// render bins the model's triangles), a part per ray.
    pub base_ns: f64,
}

/// A chain's rendering and refinement, measured before the bake on this machine at a few
/// projected radii spanning the grid's (`GridBake::probe`), sorted by radius. Between two
/// radii the estimate interpolates linearly in `log r` ([`Probe::at`]); the base rendering
/// linearly in its rays ([`Probe::base_ray_ns`]); the metric's factor with the window
/// ([`Probe::metric_factor_at`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// The measurements, by increasing radius.
    pub points: Vec<ProbePoint>,
    /// The metric's CPU time on the largest radius's window over [`super::metric_ns`]'s
    /// (this machine's and this chain's factor on the project's metric rates; 1 unmeasured).
    pub metric_factor: f64,
    /// CPU nanoseconds of the CSF filters' planning per cell and evaluated bin
    /// ([`super::planned_bins`]), measured on the same window (0 unmeasured).
    pub plan_bin_ns: f64,
    /// How the metric's cost per `P·log₂P` grows with the window on this machine (caches):
    /// `(u_probe, u_large, ratio)`, a forward transform's time per unit on the grid's largest
    /// window (`u_large` units) over that on the probe's (`u_probe`). The metric factor is
    /// multiplied by 1 at `u_probe`, `ratio` at `u_large`, linearly in `log u` between;
    /// `(0, 0, 1)` unmeasured.
    pub window_growth: (f64, f64, f64),
}

impl Probe {
    /// A probe without points or metric measurements: every factor neutral.
    pub const UNMEASURED: Probe = Probe {
        points: Vec::new(),
        metric_factor: 1.0,
        plan_bin_ns: 0.0,
        window_growth: NO_WINDOW_GROWTH,
    };

    /// The factor on the project's metric rates for a window of `u` units (`P·log₂P`).
    pub fn metric_factor_at(&self, u: f64) -> f64 {
        let (u0, u1, ratio) = self.window_growth;
        let growth = if !(u1 > u0 && u0 > 0.0) || u <= u0 {
            1.0
        } else if u >= u1 {
            ratio
        } else {
            1.0 + (ratio - 1.0) * (u / u0).ln() / (u1 / u0).ln()
        };
        self.metric_factor * growth
    }

    /// The probe's refinement interpolated at `r_px`: (rays, CPU ns) per view and pixel of
    /// radius; above the largest radius (where the stopping rule has all of its tolerance) its
    /// rays per pixel of radius, below the smallest falling as between the two smallest;
    /// `None` without points.
    pub fn at(&self, r_px: f64) -> Option<(f64, f64)> {
        let pts = &self.points;
        let (first, last) = (pts.first()?, pts.last()?);
        if pts.len() == 1 || r_px >= last.r_px {
            return Some((last.rays, last.refine_ns * self.ray_time_beyond(r_px)));
        }
        let (a, b) = if r_px <= first.r_px {
            (first, &pts[1])
        } else {
            let i = pts
                .iter()
                .position(|p| p.r_px >= r_px)
                .unwrap_or(pts.len() - 1);
            (&pts[i - 1], &pts[i])
        };
        let span = (b.r_px / a.r_px).ln();
        let t = if span > 0.0 {
            (r_px / a.r_px).ln() / span
        } else {
            1.0
        };
        let lerp = |x: f64, y: f64| (x + (y - x) * t).max(0.0);
        if r_px <= first.r_px {
            // Rays fall with the radius as between the two smallest; the time per ray stays.
            let per_ray = if a.rays > 0.0 {
                a.refine_ns / a.rays
            } else {
                0.0
            };
            let rays = lerp(a.rays, b.rays).min(a.rays);
            return Some((rays, rays * per_ray));
        }
        Some((lerp(a.rays, b.rays), lerp(a.refine_ns, b.refine_ns)))
    }

    /// Above the largest radius, the time per refinement ray relative to the largest's: it
    /// falls as between the two largest in `log r` (finer pixels, shorter candidate lists),
    /// never grows, and stops at [`RAY_TIME_FLOOR`] of it; 1 at or below the largest.
    fn ray_time_beyond(&self, r_px: f64) -> f64 {
        let pts = &self.points;
        let n = pts.len();
        if n < 2 || r_px <= pts[n - 1].r_px {
            return 1.0;
        }
        let (a, b) = (&pts[n - 2], &pts[n - 1]);
        if a.rays <= 0.0 || b.rays <= 0.0 || a.refine_ns <= 0.0 || b.refine_ns <= 0.0 {
            return 1.0;
        }
        let per_ray = (b.refine_ns / b.rays) / (a.refine_ns / a.rays);
        let slope = (per_ray.ln() / (b.r_px / a.r_px).ln()).min(0.0);
        (r_px / b.r_px).powf(slope).max(RAY_TIME_FLOOR)
    }

    /// CPU nanoseconds per base ray for a view of `rays` base rays: the probe's time per view
    /// interpolated linearly in the rays between its windows and extrapolated along the last
    /// two beyond the largest (each render bins the model's triangles, then traces its rays:
    /// a fixed part and a part per ray), held below the smallest; `None` without points.
    pub fn base_ray_ns(&self, rays: f64) -> Option<f64> {
        let pts = &self.points;
        let first = pts.first()?;
        let ns = if pts.len() == 1 {
            first.base_ns * rays / first.base_rays.max(1.0)
        } else if rays <= first.base_rays {
            first.base_ns
        } else {
            let i = pts
                .iter()
                .position(|p| p.base_rays >= rays)
                .unwrap_or(pts.len() - 1);
            let (a, b) = (&pts[i - 1], &pts[i]);
            let slope = if b.base_rays > a.base_rays {
                ((b.base_ns - a.base_ns) / (b.base_rays - a.base_rays)).max(0.0)
            } else {
                0.0
            };
            a.base_ns + slope * (rays - a.base_rays)
        };
        Some(if rays > 0.0 { ns / rays } else { 0.0 })
    }
}

/// The least share of the probe's largest radius's time per refinement ray that a larger
/// radius is given ([`Probe::at`]): the bunny's fell from 73 to 62 ns between 49 and 180 px
/// (Xeon host), so at the default grid's 540 px about 0.8 of it.
const RAY_TIME_FLOOR: f64 = 0.5;

/// [`Probe::window_growth`] unmeasured: the metric factor the same on every window.
pub const NO_WINDOW_GROWTH: (f64, f64, f64) = (0.0, 0.0, 1.0);

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    pub(in crate::engine::cost) fn point(
        r_px: f64,
        rays: f64,
        refine_ns: f64,
        base: (f64, f64),
    ) -> ProbePoint {
        ProbePoint {
            r_px,
            rays,
            refine_ns,
            base_rays: base.0,
            base_ns: base.1,
        }
    }

    pub(in crate::engine::cost) fn probe(points: Vec<ProbePoint>, metric_factor: f64) -> Probe {
        Probe {
            points,
            metric_factor,
            ..Probe::UNMEASURED
        }
    }

    #[test]
    fn the_probe_interpolates_in_log_radius() {
        let base = (1.0, 1.0);
        let p = probe(
            vec![
                point(4.0, 100.0, 8000.0, base),
                point(16.0, 300.0, 9000.0, base),
            ],
            1.0,
        );
        // At the measured radii, the measurements.
        assert_eq!(p.at(4.0), Some((100.0, 8000.0)));
        assert_eq!(p.at(16.0), Some((300.0, 9000.0)));
        // Half way in log r (8 px): the mean of the two.
        let (rays, ns) = p.at(8.0).unwrap();
        assert!(
            (rays - 200.0).abs() < 1e-9 && (ns - 8500.0).abs() < 1e-9,
            "{rays} {ns}"
        );
        // Above the largest radius, its rays per pixel of radius; its time per ray falls as
        // between the two (80 → 30 ns over 4×), here down to the floor, half of 30 ns.
        assert_eq!(p.at(500.0), Some((300.0, 4500.0)));
        let (_, ns) = p.at(32.0).unwrap();
        let expected = 9000.0 * 2f64.powf((30f64 / 80.0).ln() / 4f64.ln());
        assert!((ns - expected).abs() < 1e-6, "{ns} vs {expected}");
        // A time per ray that grows with the radius is held above the largest.
        let growing = probe(
            vec![
                point(4.0, 100.0, 1000.0, base),
                point(16.0, 300.0, 9000.0, base),
            ],
            1.0,
        );
        assert_eq!(growing.at(64.0), Some((300.0, 9000.0)));
        // Below the smallest, rays fall as between the two smallest (2 px: half a step below,
        // 100 − 200 / 2 = 0; 2^1.5 px: a quarter, 50), at the smallest's time per ray (80 ns).
        assert_eq!(p.at(2.0), Some((0.0, 0.0)));
        let (rays, ns) = p.at(2.0f64.powf(1.5)).unwrap();
        assert!(
            (rays - 50.0).abs() < 1e-9 && (ns - 4000.0).abs() < 1e-6,
            "{rays} {ns}"
        );
        // Rays that would grow below the smallest radius are held at its value.
        let falling = probe(
            vec![
                point(4.0, 300.0, 9000.0, base),
                point(16.0, 100.0, 8000.0, base),
            ],
            1.0,
        );
        assert_eq!(falling.at(1.0).map(|t| t.0), Some(300.0));
        assert_eq!(probe(Vec::new(), 1.0).at(10.0), None);
    }

    #[test]
    fn the_base_rendering_is_a_fixed_part_and_a_part_per_ray() {
        // 50 µs for 1,000 rays, 110 µs for 4,000: 20 ns a ray over 30 µs of triangles.
        let p = probe(
            vec![
                point(4.0, 0.0, 0.0, (1000.0, 50_000.0)),
                point(16.0, 0.0, 0.0, (4000.0, 110_000.0)),
            ],
            1.0,
        );
        let at = |rays: f64| p.base_ray_ns(rays).unwrap();
        assert!((at(1000.0) - 50.0).abs() < 1e-9 && (at(4000.0) - 27.5).abs() < 1e-9);
        assert!((at(2500.0) - 32.0).abs() < 1e-9, "{}", at(2500.0));
        // Beyond the largest window, along the same line: (30 µs + 8,000 × 20 ns) / 8,000.
        assert!((at(8000.0) - 23.75).abs() < 1e-9, "{}", at(8000.0));
        // Below the smallest, its time per view.
        assert!((at(500.0) - 100.0).abs() < 1e-9, "{}", at(500.0));
        assert_eq!(probe(Vec::new(), 1.0).base_ray_ns(10.0), None);
    }

    #[test]
    fn the_metric_factor_grows_with_the_window_as_measured() {
        let mut p = probe(Vec::new(), 2.0);
        p.window_growth = (1e6, 1e8, 1.5);
        assert_eq!(p.metric_factor_at(1e5), 2.0);
        assert_eq!(p.metric_factor_at(1e9), 3.0);
        assert!((p.metric_factor_at(1e7) - 2.5).abs() < 1e-12);
    }
}
