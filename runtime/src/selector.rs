//! Interpolated probabilities and LOD selection (SPEC §4): multilinear interpolation over
//! (ln L, d, ln D), clamped at the axis ends, and the coarsest-LOD-under-threshold rule.

use facetlod_tables::{Axis, Table, TableError, VIEW_COUNT, VIEW_DIRECTIONS};

/// How many leading values of the light and camera axes have their logarithm cached in a [`Selector`]
/// (the SPEC default grid has 5 and 11; longer axes compute the rest on the fly).
const LN_CACHE: usize = 32;

/// A query: where, how bright and how far (SPEC §4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Query {
    /// Light level L in cd/m² (display luminance of a white surface lit head-on).
    pub light: f32,
    /// Observer distance d in metres (eye to screen).
    pub observer_distance: f32,
    /// Camera distance D in bounding radii at the table's reference projection
    /// (see [`Selector::reference_camera_distance`] and [`Selector::camera_distance`]).
    pub camera_distance: f32,
    /// Optional direction from the object's centre towards the camera, in object space (any length).
    /// Used only when the table keeps per-view values; otherwise, and when it is zero or not finite,
    /// the view aggregate is used.
    pub view_direction: Option<[f32; 3]>,
}

impl Query {
    /// A query without a view direction.
    pub const fn new(light: f32, observer_distance: f32, camera_distance: f32) -> Self {
        Self { light, observer_distance, camera_distance, view_direction: None }
    }
    /// The same query with a view direction (object space, centre → camera).
    pub const fn with_view_direction(mut self, direction: [f32; 3]) -> Self {
        self.view_direction = Some(direction);
        self
    }
}

/// An interpolated probability of visibility.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Probability in [0, 1] (1 when the query had a NaN).
    pub probability: f32,
    /// Whether some query coordinate was outside the grid (and clamped to its end) or NaN.
    pub outside_grid: bool,
}

/// The result of a selection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Selection {
    /// The selected LOD (0 = finest).
    pub lod: usize,
    /// Its interpolated probability of visibility (1 when the query had a NaN).
    pub probability: f32,
    /// Whether some query coordinate was outside the grid (and clamped) or NaN.
    pub outside_grid: bool,
}

/// One axis' interpolation bracket: values `i0` and `i1 = i0 + 1` (or `i0` again) with weight `t` on `i1`.
#[derive(Clone, Copy, Debug)]
struct Bracket {
    i0: usize,
    i1: usize,
    t: f32,
    outside: bool,
}

/// The 8 corner offsets and weights of one query, ready to be applied to any LOD.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Corners {
    offsets: [usize; 8],
    weights: [f32; 8],
    pub(crate) outside: bool,
}

impl Corners {
    /// Interpolated probability of `lod` (`lod < lod_count`), in [0, 1].
    #[inline]
    pub(crate) fn value(&self, table: &Table<'_>, lod: usize) -> f32 {
        let mut acc = 0.0f32;
        for (off, w) in self.offsets.iter().zip(&self.weights) {
            // Offsets come from an opened table's own dimensions, so `raw` never misses; a miss would
            // read as 1 (visible), the safe side.
            let v = table.raw(off + lod).unwrap_or(u16::MAX);
            acc += w * f32::from(v);
        }
        (acc * (1.0 / 65535.0)).clamp(0.0, 1.0)
    }
}

/// A selector over one opened table. Holds the [`Table`] (borrowed bytes) and a few cached values;
/// it never allocates. Create one per table, share it between objects that use the same table.
#[derive(Clone, Copy, Debug)]
pub struct Selector<'a> {
    table: Table<'a>,
    ln_light: [f32; LN_CACHE],
    ln_camera: [f32; LN_CACHE],
    /// tan(fov_y/2) of the table's reference projection.
    tan_half_fov: f32,
    /// The table's reference viewport height H in pixels.
    viewport_height: f32,
}

fn ln_cache(axis: Axis<'_>) -> [f32; LN_CACHE] {
    let mut out = [0.0; LN_CACHE];
    for (slot, v) in out.iter_mut().zip(axis.iter()) {
        *slot = libm::logf(v);
    }
    out
}

/// Finds the bracket of `x` on `axis`. `ln` is `Some(cache)` for a logarithmic axis. `x` is not NaN.
#[inline]
fn bracket(axis: Axis<'_>, ln: Option<&[f32; LN_CACHE]>, x: f32) -> Bracket {
    let n = axis.len();
    let first = axis.get(0).unwrap_or(x);
    let last = axis.get(n.saturating_sub(1)).unwrap_or(x);
    let low = Bracket { i0: 0, i1: 0, t: 0.0, outside: x < first };
    if n <= 1 {
        return Bracket { outside: x != first, ..low };
    }
    if x <= first {
        return low;
    }
    if x >= last {
        return Bracket { i0: n - 1, i1: n - 1, t: 0.0, outside: x > last };
    }
    // Largest i with axis[i] <= x (binary search; axis[0] <= x < axis[n-1] here).
    let (mut lo, mut hi) = (0usize, n - 1);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if axis.get(mid).is_some_and(|m| m <= x) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let a0 = axis.get(lo).unwrap_or(first);
    let a1 = axis.get(hi).unwrap_or(last);
    let t = match ln {
        None => (x - a0) / (a1 - a0),
        Some(cache) => {
            let l = |i: usize, a: f32| cache.get(i).copied().unwrap_or_else(|| libm::logf(a));
            let (l0, l1) = if hi < LN_CACHE { (l(lo, a0), l(hi, a1)) } else { (libm::logf(a0), libm::logf(a1)) };
            (libm::logf(x) - l0) / (l1 - l0)
        }
    };
    Bracket { i0: lo, i1: hi, t: t.clamp(0.0, 1.0), outside: false }
}

impl<'a> Selector<'a> {
    /// Opens `bytes` as a table (see [`Table::open`]: every check, including the checksum, runs here once).
    pub fn open(bytes: &'a [u8]) -> Result<Self, TableError> {
        Table::open(bytes).map(Self::new)
    }

    /// A selector over an already opened table.
    pub fn new(table: Table<'a>) -> Self {
        let m = table.metadata();
        Self {
            table,
            ln_light: ln_cache(table.light_axis()),
            ln_camera: ln_cache(table.camera_axis()),
            tan_half_fov: libm::tanf(m.fov_y_deg.to_radians() * 0.5),
            viewport_height: m.viewport_height_px as f32,
        }
    }

    /// The table.
    pub fn table(&self) -> &Table<'a> {
        &self.table
    }

    /// Number of LODs (≥ 1).
    pub fn lod_count(&self) -> usize {
        self.table.lod_count()
    }

    /// tan(fov_y/2) and H of the table's reference projection.
    pub(crate) fn reference_projection(&self) -> (f32, f32) {
        (self.tan_half_fov, self.viewport_height)
    }

    /// The probability block for a view direction: nearest of the 24 views (largest dot product), or the
    /// aggregate (block 0) without per-view data or a usable direction.
    #[inline]
    fn block(&self, direction: Option<[f32; 3]>) -> usize {
        let Some(d) = direction else { return 0 };
        if !self.table.has_per_view() || !d.iter().all(|c| c.is_finite()) || d == [0.0; 3] {
            return 0;
        }
        let mut best = 0;
        let mut best_dot = f32::NEG_INFINITY;
        for (k, v) in VIEW_DIRECTIONS.iter().enumerate() {
            let dot = v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
            if dot > best_dot {
                best_dot = dot;
                best = k;
            }
        }
        // Directions are finite, so some dot beats −∞; `best < VIEW_COUNT`.
        1 + best.min(VIEW_COUNT - 1)
    }

    /// Corner offsets and weights for `query`, or `None` when a coordinate is NaN.
    #[inline]
    pub(crate) fn corners(&self, query: &Query) -> Option<Corners> {
        if query.light.is_nan() || query.observer_distance.is_nan() || query.camera_distance.is_nan() {
            return None;
        }
        let t = &self.table;
        let bl = bracket(t.light_axis(), Some(&self.ln_light), query.light);
        let bo = bracket(t.observer_axis(), None, query.observer_distance);
        let bc = bracket(t.camera_axis(), Some(&self.ln_camera), query.camera_distance);
        let (no, nc, nlod) = (t.observer_axis().len(), t.camera_axis().len(), t.lod_count());
        let base = self.block(query.view_direction) * t.block_len();
        let mut offsets = [0usize; 8];
        let mut weights = [0.0f32; 8];
        let mut k = 0;
        for (l, wl) in [(bl.i0, 1.0 - bl.t), (bl.i1, bl.t)] {
            for (o, wo) in [(bo.i0, 1.0 - bo.t), (bo.i1, bo.t)] {
                for (c, wc) in [(bc.i0, 1.0 - bc.t), (bc.i1, bc.t)] {
                    if let (Some(off), Some(w)) = (offsets.get_mut(k), weights.get_mut(k)) {
                        *off = base + ((l * no + o) * nc + c) * nlod;
                        *w = wl * wo * wc;
                    }
                    k += 1;
                }
            }
        }
        Some(Corners { offsets, weights, outside: bl.outside || bo.outside || bc.outside })
    }

    /// The interpolated probability that LOD `lod`'s faceting is visible for `query`.
    ///
    /// `None` when `lod ≥ lod_count()`. A NaN coordinate gives probability 1 with `outside_grid`;
    /// values below or above an axis (including ±∞, zero and negative values) clamp to its end with
    /// `outside_grid`.
    pub fn probability(&self, lod: usize, query: &Query) -> Option<Estimate> {
        if lod >= self.lod_count() {
            return None;
        }
        Some(match self.corners(query) {
            Some(c) => Estimate { probability: c.value(&self.table, lod), outside_grid: c.outside },
            None => Estimate { probability: 1.0, outside_grid: true },
        })
    }

    /// The coarsest LOD whose interpolated probability is ≤ `threshold`, with that probability; LOD 0
    /// (with its probability) when none is (SPEC §4).
    ///
    /// `threshold` is a probability: ≤ 0 accepts only LODs whose value is exactly 0, ≥ 1 accepts every
    /// LOD (so the coarsest is chosen); NaN accepts none (LOD 0). A NaN query coordinate selects LOD 0
    /// with probability 1 and `outside_grid`.
    pub fn select(&self, query: &Query, threshold: f32) -> Selection {
        let Some(c) = self.corners(query) else { return nan_selection() };
        select_with(&self.table, &c, threshold)
    }
}

/// The answer to a query with a NaN: the finest LOD, visibility unknown (reported as 1).
pub(crate) fn nan_selection() -> Selection {
    Selection { lod: 0, probability: 1.0, outside_grid: true }
}

/// Coarsest LOD with value ≤ threshold, else LOD 0.
#[inline]
pub(crate) fn select_with(table: &Table<'_>, c: &Corners, threshold: f32) -> Selection {
    for lod in (1..table.lod_count()).rev() {
        let p = c.value(table, lod);
        if p <= threshold {
            return Selection { lod, probability: p, outside_grid: c.outside };
        }
    }
    Selection { lod: 0, probability: c.value(table, 0), outside_grid: c.outside }
}
