//! Switch distances: SPEC §4's selection laid out along the camera-distance axis, for engines that
//! choose LODs by distance or projected size (Unity's `LODGroup`, Unreal's screen sizes, Godot's
//! visibility ranges, three.js `LOD`). For a light level, observer distance and threshold τ,
//! [`Selector::switch_distances`] gives, for each LOD `j ≥ 1`, the camera distance `D_j` from which
//! on the runtime selects LOD `j` or a coarser one all the way to the axis's far end.
//!
//! An engine that draws LOD `j` on `[D_j, D_{j+1})` is then never coarser than the runtime: it
//! draws `min` over farther distances of the runtime's choice. Where the runtime's choice does not
//! decrease with distance (every chain seen so far) the two agree exactly;
//! [`Switches::monotone`] says whether that held on the sweep.

use crate::selector::{Query, Selector};

/// Camera distances the sweep samples, log-spaced over the table's camera axis (about 34 per
/// interval of a 15-distance axis) before each switch is refined by bisection.
pub const SWITCH_SWEEP_STEPS: usize = 512;

/// Bisection steps in ln D per switch: the bracket shrinks to below one ulp of `f32` first.
const BISECTION_STEPS: usize = 40;

/// What [`Selector::switch_distances`] found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Switches {
    /// Switch distances the table has: `lod_count − 1` (the length `out` needs).
    pub needed: usize,
    /// How many were written: `min(needed, out.len())`.
    pub written: usize,
    /// Whether the runtime's choice never decreased with distance on the sweep (then an engine
    /// using the switch distances selects exactly what the runtime selects at every sampled
    /// distance).
    pub monotone: bool,
}

impl Selector<'_> {
    /// Writes `D_1, …, D_{n−1}` (for `n` LODs) into `out`: `D_j` is the smallest camera distance (in
    /// bounding radii at the table's reference projection) from which, to the far end of the camera
    /// axis, [`Selector::select`] with `light`, `observer` and `threshold` chooses LOD `j` or
    /// coarser. `D_j` is the axis's first distance when that holds from the start, and `+∞` when
    /// the runtime does not choose LOD `j` or coarser at the axis's far end (the LOD is never
    /// used). The values never decrease with `j`.
    ///
    /// A NaN argument gives LOD 0 everywhere (SPEC §4), so every `D_j` is `+∞`. Entries past
    /// [`Switches::written`] are left as they were. No allocation, no panic.
    ///
    /// ```
    /// # use facetlod_runtime::Selector;
    /// # use facetlod_tables::{write_table, Metadata, TableInput};
    /// # let bytes = write_table(&TableInput {
    /// #     light: vec![100.0], observer: vec![0.5], camera: vec![2.0, 8.0],
    /// #     triangle_counts: vec![5000, 500], metadata: Metadata::default(),
    /// #     probabilities: vec![0.0, 0.9, 0.0, 0.1], per_view: None,
    /// # }).unwrap();
    /// let selector = Selector::open(&bytes)?;
    /// let mut d = [0.0f32; 1];
    /// let s = selector.switch_distances(100.0, 0.5, 0.5, &mut d);
    /// assert_eq!((s.needed, s.written), (1, 1));
    /// // p(LOD 1) falls from 0.9 at D = 2 to 0.1 at D = 8, linearly in ln D: 0.5 at D = 4.
    /// assert!((d[0] - 4.0).abs() < 1e-4);
    /// # Ok::<(), facetlod_runtime::Error>(())
    /// ```
    pub fn switch_distances(
        &self,
        light: f32,
        observer: f32,
        threshold: f32,
        out: &mut [f32],
    ) -> Switches {
        let needed = self.lod_count().saturating_sub(1);
        let written = needed.min(out.len());
        let out = out.get_mut(..written).unwrap_or_default();
        out.fill(f32::INFINITY);
        let lod_at = |d: f32| self.select(&Query::new(light, observer, d), threshold).lod;
        let axis = self.table().camera_axis();
        let d0 = axis.get(0).unwrap_or(1.0);
        let d1 = axis.get(axis.len().saturating_sub(1)).unwrap_or(d0);
        let (l0, l1) = (libm::logf(d0), libm::logf(d1));
        let at = |i: usize| {
            if i == 0 {
                return d0;
            }
            let t = i as f32 / (SWITCH_SWEEP_STEPS - 1) as f32;
            libm::expf(l0 + t * (l1 - l0)).clamp(d0, d1)
        };
        let steps = if d1 > d0 { SWITCH_SWEEP_STEPS } else { 1 };
        // Backward from the far end: `suffix` = the smallest choice from sample i to the end.
        let mut suffix = lod_at(at(steps - 1));
        let (mut later, mut monotone) = (suffix, true);
        for i in (0..steps - 1).rev() {
            let (x, lod) = (at(i), lod_at(at(i)));
            monotone &= lod <= later;
            later = lod;
            if lod < suffix {
                // LODs lod+1 ..= suffix switch in between x and the next sample.
                for j in lod + 1..=suffix {
                    let d = refine(&lod_at, x, at(i + 1), j);
                    if let Some(slot) = out.get_mut(j - 1) {
                        *slot = d;
                    }
                }
                suffix = lod;
            }
        }
        for slot in out.iter_mut().take(suffix) {
            *slot = at(0);
        }
        Switches {
            needed,
            written,
            monotone,
        }
    }
}

/// The distance in `(a, b]` where the choice reaches LOD `j` or coarser (`lod_at(a) < j ≤
/// lod_at(b)`), by bisection in ln D.
fn refine(lod_at: &impl Fn(f32) -> usize, mut a: f32, mut b: f32, j: usize) -> f32 {
    for _ in 0..BISECTION_STEPS {
        let m = libm::sqrtf(a * b);
        if m <= a || m >= b {
            break;
        }
        if lod_at(m) >= j {
            b = m;
        } else {
            a = m;
        }
    }
    b
}
