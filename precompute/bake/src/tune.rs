//! Threshold tuning over a table: for a light level and observer distance, where along the
//! camera-distance axis the runtime switches LODs for a threshold τ, the triangles that saves,
//! and the smallest τ that meets a triangle budget. `facetlod tune` prints it; the same answers
//! serve any tool that needs switch distances.
//!
//! ```no_run
//! # fn main() -> Result<(), facetlod_runtime::Error> {
//! let bytes = std::fs::read("bunny.facetlod").unwrap_or_default();
//! let selector = facetlod_runtime::Selector::open(&bytes)?;
//! let sweep = facetlod_bake::tune::Sweep::new(selector, 100.0, 0.5, 512);
//! let report = sweep.analyse(0.25);
//! for i in &report.intervals {
//!     println!("LOD {} from D = {} to {}", i.lod, i.from, i.to);
//! }
//! # Ok(())
//! # }
//! ```

use facetlod_runtime::{viewing, Projection, Query, Selector};

/// One LOD's switch-in/out interval `[from, to)` in camera distance.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Interval {
    /// LOD.
    pub lod: usize,
    /// Camera distance where it switches in (the sweep's start for the first).
    pub from: f32,
    /// Camera distance where it switches out (the sweep's end for the last).
    pub to: f32,
}

/// The analysis of one threshold.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ThresholdReport {
    /// τ.
    pub threshold: f32,
    /// Selected-LOD intervals along the sweep, in order of distance.
    pub intervals: Vec<Interval>,
    /// Triangles averaged over the log-spaced sweep.
    pub average_triangles: f64,
    /// That as a fraction of LOD 0's count.
    pub fraction_of_lod0: f64,
    /// For engines that switch by distance: `D_j` for LODs 1.., the distance from which the
    /// runtime selects LOD `j` or coarser to the sweep's end (`Selector::switch_distances`;
    /// `+∞`, JSON `null`, when never). Equal to the intervals' ends when the choice never
    /// decreases with distance.
    pub switch_distances: Vec<f32>,
}

/// The camera whose distances a tool prints: a vertical FOV and viewport height (a renderer's,
/// or a display preset's panel full screen), and optionally the object's world bounding radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The conversion from the table's axis; `None` when the camera is the table's reference
    /// projection (then distances pass through bit for bit).
    pub projection: Option<Projection>,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
    /// Viewport height in pixels.
    pub viewport_px: f32,
    /// The object's world bounding radius (metres in glTF), for distances in world units.
    pub radius: Option<f32>,
}

impl Camera {
    /// The table's own reference projection.
    pub fn table(selector: &Selector<'_>, radius: Option<f32>) -> Self {
        let m = selector.table().metadata();
        Self {
            projection: None,
            fov_y_deg: m.fov_y_deg,
            viewport_px: m.viewport_height_px as f32,
            radius,
        }
    }

    /// A camera of vertical FOV `fov_y_deg` on a `viewport_px` viewport (the table's, exactly,
    /// gives [`Camera::table`]).
    pub fn new(
        selector: &Selector<'_>,
        fov_y_deg: f32,
        viewport_px: f32,
        radius: Option<f32>,
    ) -> Self {
        let m = selector.table().metadata();
        if fov_y_deg == m.fov_y_deg && viewport_px == m.viewport_height_px as f32 {
            return Self::table(selector, radius);
        }
        Self {
            projection: Some(selector.projection(fov_y_deg.to_radians(), viewport_px)),
            fov_y_deg,
            viewport_px,
            radius,
        }
    }

    /// The camera distance (bounding radii, this camera) of the table's reference distance `d_ref`.
    pub fn distance(&self, d_ref: f32) -> f32 {
        self.projection
            .map_or(d_ref, |p| p.distance_for_reference(d_ref))
    }

    /// The table's reference distance of a camera distance `d` (bounding radii, this camera).
    pub fn reference(&self, d: f32) -> f32 {
        self.projection.map_or(d, |p| p.reference_distance(d))
    }

    /// Where a switch at the table's reference distance `d_ref` falls for this camera.
    pub fn switch(&self, lod: usize, d_ref: f32) -> Switch {
        let distance = self.distance(d_ref);
        let fraction = viewing::screen_height_fraction(distance, self.fov_y_deg.to_radians());
        let finite = distance.is_finite();
        Switch {
            lod,
            distance,
            distance_table: d_ref,
            screen_px: if finite {
                fraction * self.viewport_px
            } else {
                0.0
            },
            screen_percent: if finite { 100.0 * fraction } else { 0.0 },
            world_distance: self.radius.filter(|_| finite).map(|r| distance * r),
        }
    }

    /// `report` with its distances for this camera: the intervals' ends and the switch distances,
    /// and each switch with its size on screen and its world distance.
    pub fn report(&self, report: &ThresholdReport) -> CameraReport {
        let mut r = report.clone();
        for i in &mut r.intervals {
            i.from = self.distance(i.from);
            i.to = self.distance(i.to);
        }
        r.switch_distances = report
            .switch_distances
            .iter()
            .map(|&d| self.distance(d))
            .collect();
        CameraReport {
            switches: (report.switch_distances.iter().enumerate())
                .map(|(j, &d)| self.switch(j + 1, d))
                .collect(),
            switch_distances_table: report.switch_distances.clone(),
            report: r,
        }
    }
}

/// Where LOD `lod` (or a coarser one) begins for one camera.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Switch {
    /// The LOD.
    pub lod: usize,
    /// Camera distance in bounding radii for the camera (`+∞`, JSON `null`, when never).
    pub distance: f32,
    /// The same at the table's reference projection.
    pub distance_table: f32,
    /// The bounding sphere's height on screen there, pixels (0 when never).
    pub screen_px: f32,
    /// That as a percentage of the viewport's height.
    pub screen_percent: f32,
    /// Camera-to-centre distance in world units (with the camera's radius; none when never).
    pub world_distance: Option<f32>,
}

/// A [`ThresholdReport`] for one camera (its distances converted), with each switch on screen.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CameraReport {
    /// The analysis, its distances in bounding radii for the camera.
    #[serde(flatten)]
    pub report: ThresholdReport,
    /// The switch distances at the table's reference projection.
    pub switch_distances_table: Vec<f32>,
    /// Each switch with its size on screen and world distance.
    pub switches: Vec<Switch>,
}

/// A log-spaced sweep of camera distances over a table's camera axis at one light level and
/// observer distance: what the runtime selects along it, for any threshold.
pub struct Sweep<'a> {
    selector: Selector<'a>,
    light: f32,
    observer: f32,
    ds: Vec<f32>,
    tris: Vec<f64>,
}

impl<'a> Sweep<'a> {
    /// `steps` (≥ 2) camera distances log-spaced over the table's camera axis, at light `light`
    /// (cd/m²) and observer distance `observer` (m).
    pub fn new(selector: Selector<'a>, light: f32, observer: f32, steps: usize) -> Self {
        let cam = selector.table().camera_axis();
        let d0 = cam.get(0).unwrap_or(2.0);
        let d1 = cam.get(cam.len().saturating_sub(1)).unwrap_or(d0);
        let steps = steps.max(2);
        let ds: Vec<f32> = if d1 > d0 {
            (0..steps)
                .map(|i| {
                    let t = i as f32 / (steps - 1) as f32;
                    (d0.ln() + t * (d1.ln() - d0.ln())).exp().clamp(d0, d1)
                })
                .collect()
        } else {
            vec![d0; 2]
        };
        let tris = selector.table().triangle_counts().map(f64::from).collect();
        Self {
            selector,
            light,
            observer,
            ds,
            tris,
        }
    }

    /// The sweep's camera distances (bounding radii), increasing.
    pub fn distances(&self) -> &[f32] {
        &self.ds
    }

    /// The first and last camera distance.
    pub fn range(&self) -> (f32, f32) {
        (
            self.ds.first().copied().unwrap_or(0.0),
            self.ds.last().copied().unwrap_or(0.0),
        )
    }

    /// Triangle count of each LOD.
    pub fn triangles(&self) -> &[f64] {
        &self.tris
    }

    /// The interpolated probability of `lod` at camera distance `d` (the runtime's).
    pub fn probability(&self, lod: usize, d: f32) -> Option<f32> {
        self.selector
            .probability(lod, &Query::new(self.light, self.observer, d))
            .map(|e| e.probability)
    }

    /// The LOD the runtime selects at camera distance `d` for threshold `t`.
    pub fn lod_at(&self, d: f32, t: f32) -> usize {
        self.selector
            .select(&Query::new(self.light, self.observer, d), t)
            .lod
    }

    /// Distance where the selection changes between `a` (LOD `la`) and `b`, by bisection in ln D.
    fn refine(&self, mut a: f32, mut b: f32, la: usize, t: f32) -> f32 {
        for _ in 0..40 {
            let m = (a * b).sqrt();
            if m <= a || m >= b {
                break;
            }
            if self.lod_at(m, t) == la {
                a = m;
            } else {
                b = m;
            }
        }
        b
    }

    /// Where each LOD is selected along the sweep for threshold `t`, and the triangles drawn on
    /// average (the sweep is log-spaced, so each octave of distance weighs the same).
    pub fn analyse(&self, t: f32) -> ThresholdReport {
        let lods: Vec<usize> = self.ds.iter().map(|&d| self.lod_at(d, t)).collect();
        let mut intervals = Vec::new();
        let mut start = self.range().0;
        for i in 1..lods.len() {
            if lods[i] != lods[i - 1] {
                let at = self.refine(self.ds[i - 1], self.ds[i], lods[i - 1], t);
                intervals.push(Interval {
                    lod: lods[i - 1],
                    from: start,
                    to: at,
                });
                start = at;
            }
        }
        let last = *self.ds.last().unwrap_or(&start);
        intervals.push(Interval {
            lod: *lods.last().unwrap_or(&0),
            from: start,
            to: last,
        });
        let average = lods.iter().map(|&l| self.tris[l]).sum::<f64>() / lods.len().max(1) as f64;
        let mut switch_distances = vec![0.0; self.selector.lod_count().saturating_sub(1)];
        self.selector
            .switch_distances(self.light, self.observer, t, &mut switch_distances);
        ThresholdReport {
            threshold: t,
            intervals,
            switch_distances,
            average_triangles: average,
            fraction_of_lod0: if self.tris.first().is_some_and(|&t| t > 0.0) {
                average / self.tris[0]
            } else {
                0.0
            },
        }
    }

    /// The smallest threshold (among the probabilities the sweep can select on) with an average
    /// triangle count ≤ `budget`; `None` when even τ = 1 exceeds it.
    pub fn budget(&self, budget: f64) -> Option<ThresholdReport> {
        let mut candidates: Vec<f32> = vec![0.0];
        for &d in &self.ds {
            let q = Query::new(self.light, self.observer, d);
            for lod in 0..self.selector.lod_count() {
                if let Some(e) = self.selector.probability(lod, &q) {
                    candidates.push(e.probability);
                }
            }
        }
        candidates.push(1.0);
        candidates.sort_by(f32::total_cmp);
        candidates.dedup();
        // The average is non-increasing in τ for a chain whose triangle counts fall with the LOD
        // index; bisect over the sorted candidates, then step back to the first that fits.
        let fits = |t: f32| self.analyse(t).average_triangles <= budget;
        if !fits(1.0) {
            return None;
        }
        let (mut lo, mut hi) = (0usize, candidates.len() - 1);
        if fits(candidates[0]) {
            return Some(self.analyse(candidates[0]));
        }
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if fits(candidates[mid]) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(self.analyse(candidates[hi]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facetlod_tables::{write_table, Metadata, TableInput};

    /// A 2-LOD table on a 1 × 1 × 3 grid, LOD 1's probability 0.9, 0.5, 0.1 at D = 2, 8, 32.
    fn table() -> Vec<u8> {
        let input = TableInput {
            light: vec![100.0],
            observer: vec![0.5],
            camera: vec![2.0, 8.0, 32.0],
            triangle_counts: vec![1000, 100],
            metadata: Metadata::default(),
            probabilities: vec![0.0, 0.9, 0.0, 0.5, 0.0, 0.1],
            per_view: None,
        };
        write_table(&input).unwrap_or_default()
    }

    #[test]
    fn switch_distance_and_saving_match_the_interpolation() {
        let bytes = table();
        let Ok(selector) = Selector::open(&bytes) else {
            panic!("the test table opens");
        };
        let sweep = Sweep::new(selector, 100.0, 0.5, 257);
        // The runtime interpolates linearly in ln D: between D = 8 (0.5) and 32 (0.1), P = 0.25
        // at ln D = ln 8 + (0.25/0.4)·ln 4, i.e. D = 8 · 4^0.625 = 19.03.
        let r = sweep.analyse(0.25);
        assert_eq!(r.intervals.len(), 2);
        let expected = 8.0f32 * 4f32.powf(0.625);
        assert!(
            (r.intervals[0].to - expected).abs() < 1e-3 * expected,
            "{:?}",
            r.intervals
        );
        assert_eq!((r.intervals[0].lod, r.intervals[1].lod), (0, 1));
        // Log-spaced sweep from 2 to 32 (4 octaves): LOD 1 from 19.03 on, i.e. a fraction
        // ln(32/19.03)/ln 16 = 0.1875 of the sweep; average ≈ 1000 − 900 · 0.1875 = 831.
        let frac = (32.0f64 / f64::from(expected)).ln() / 16f64.ln();
        let avg = 1000.0 - 900.0 * frac;
        assert!(
            (r.average_triangles - avg).abs() < 5.0,
            "{} vs {avg}",
            r.average_triangles
        );
        // τ below every probability: LOD 0 all the way; a budget of 900 needs τ ≥ the
        // probability at which LOD 1 covers ≥ 1/9 of the sweep.
        assert_eq!(sweep.analyse(0.05).intervals.len(), 1);
        let b = sweep.budget(900.0).map(|r| r.average_triangles);
        assert!(b.is_some_and(|t| t <= 900.0), "{b:?}");
        assert!(sweep.budget(50.0).is_none());
    }
}
