//! Interpolated probabilities and LOD selection (SPEC §4): multilinear interpolation over
//! (ln L, d, ln D), clamped at the axis ends, and the coarsest-LOD-under-threshold rule.

use facetlod_tables::{Axis, Table, TableError, VIEW_COUNT};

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
        Self {
            light,
            observer_distance,
            camera_distance,
            view_direction: None,
        }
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

/// The 8 corner offsets (flat index of the corner's LOD 0) and weights (already divided by 65535) of
/// one query, ready to be applied to any LOD.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Corners {
    offsets: [usize; 8],
    weights: [f32; 8],
    pub(crate) lods: usize,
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
            acc += w * f32::from(table.raw(off + lod).unwrap_or(u16::MAX));
        }
        acc.clamp(0.0, 1.0)
    }
}

/// The first [`AXIS_CACHE`] keys of an axis (ln of the value on a logarithmic axis, the value itself on
/// a linear one). `len` is the axis length when it fits, else 0 (the axis is then searched in place).
#[derive(Clone, Copy, Debug)]
struct Keys {
    k: [f32; AXIS_CACHE],
    /// `1 / (k[i+1] − k[i])` (0 where the keys are equal), so a bracket needs no division.
    inv: [f32; AXIS_CACHE],
    len: usize,
}

/// Axes up to this many points are searched in a cache inside the [`Selector`] (the SPEC default grid
/// has 5, 6 and 11).
const AXIS_CACHE: usize = 32;

impl Keys {
    fn new(axis: Axis<'_>, log: bool) -> Self {
        // Unused slots hold +∞ so a fixed-length count of "keys ≤ x" ignores them (x < +∞ there).
        let mut k = [f32::INFINITY; AXIS_CACHE];
        for (slot, v) in k.iter_mut().zip(axis.iter()) {
            *slot = if log { libm::logf(v) } else { v };
        }
        let mut inv = [0.0; AXIS_CACHE];
        for (slot, pair) in inv.iter_mut().zip(k.windows(2)) {
            if let &[a, b] = pair {
                let den = b - a;
                *slot = if den > 0.0 { 1.0 / den } else { 0.0 };
            }
        }
        Self {
            k,
            inv,
            len: if axis.len() <= AXIS_CACHE {
                axis.len()
            } else {
                0
            },
        }
    }

    /// Bracket of key `x` (not NaN; ±∞ allowed).
    #[inline]
    fn bracket(&self, x: f32) -> Bracket {
        let keys = self.k.get(..self.len).unwrap_or(&[]);
        let n = keys.len();
        // Number of keys ≤ x: a branch-free binary search (the loop count depends only on n, the step
        // is a conditional move), so random queries cost no mispredicted branches.
        let mut base = 0usize;
        let mut size = n;
        while size > 1 {
            let half = size / 2;
            let mid = base + half;
            base = if keys.get(mid).is_some_and(|&k| k <= x) {
                mid
            } else {
                base
            };
            size -= half;
        }
        let count = base + usize::from(keys.get(base).is_some_and(|&k| k <= x));
        let first = keys.first().copied().unwrap_or(x);
        let last = keys.last().copied().unwrap_or(x);
        if count == 0 || n <= 1 {
            return Bracket {
                i0: 0,
                i1: 0,
                t: 0.0,
                outside: x != first,
            };
        }
        if count >= n {
            return Bracket {
                i0: n - 1,
                i1: n - 1,
                t: 0.0,
                outside: x > last,
            };
        }
        let (i0, i1) = (count - 1, count);
        let k0 = keys.get(i0).copied().unwrap_or(first);
        let inv = self.inv.get(i0).copied().unwrap_or(0.0);
        let t = ((x - k0) * inv).clamp(0.0, 1.0);
        Bracket {
            i0,
            i1,
            t,
            outside: false,
        }
    }
}

/// A selector over one opened table. Holds the [`Table`] (borrowed bytes) and a few cached values
/// (the axes' keys, the reference projection); it never allocates. Create one per table and share it
/// between the objects that use that table.
#[derive(Clone, Copy, Debug)]
pub struct Selector<'a> {
    table: Table<'a>,
    light: Keys,
    observer: Keys,
    camera: Keys,
    /// tan(fov_y/2) of the table's reference projection.
    tan_half_fov: f32,
    /// The table's reference viewport height H in pixels.
    viewport_height: f32,
}

/// Bracket of `x` (not NaN) on an axis too long for the cache, searched in place. `log`: interpolate
/// in ln.
fn bracket_in_place(axis: Axis<'_>, log: bool, x: f32) -> Bracket {
    let n = axis.len();
    let first = axis.get(0).unwrap_or(x);
    let last = axis.get(n.saturating_sub(1)).unwrap_or(x);
    if x <= first || n <= 1 {
        return Bracket {
            i0: 0,
            i1: 0,
            t: 0.0,
            outside: x != first,
        };
    }
    if x >= last {
        return Bracket {
            i0: n - 1,
            i1: n - 1,
            t: 0.0,
            outside: x > last,
        };
    }
    // Largest i with axis[i] <= x (axis[0] < x < axis[n-1] here).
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
    let f = |v: f32| if log { libm::logf(v) } else { v };
    let den = f(a1) - f(a0);
    let t = if den > 0.0 {
        ((f(x) - f(a0)) / den).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Bracket {
        i0: lo,
        i1: hi,
        t,
        outside: false,
    }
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
            light: Keys::new(table.light_axis(), true),
            observer: Keys::new(table.observer_axis(), false),
            camera: Keys::new(table.camera_axis(), true),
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

    /// The probability block for a view direction: the nearest of the 24 views, or the aggregate
    /// (block 0) without per-view data or a usable direction.
    ///
    /// Nearest in closed form: a view's dot product with `d` is `S·(|dx|+|dy|+|dz|) + (B−S)·|d_k|` when
    /// its signs match `d`'s (and smaller otherwise), so the nearest view has `d`'s signs and its large
    /// component on the axis of `d`'s largest |component| (first of equals).
    #[inline]
    fn block(&self, direction: Option<[f32; 3]>) -> usize {
        let Some([x, y, z]) = direction else { return 0 };
        if !(self.table.has_per_view() && x.is_finite() && y.is_finite() && z.is_finite()) {
            return 0;
        }
        let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
        if ax == 0.0 && ay == 0.0 && az == 0.0 {
            return 0;
        }
        let k = if ax >= ay && ax >= az {
            0
        } else if ay >= az {
            1
        } else {
            2
        };
        let s = usize::from(x < 0.0) | usize::from(y < 0.0) << 1 | usize::from(z < 0.0) << 2;
        1 + (k * 8 + s).min(VIEW_COUNT - 1)
    }

    /// Bracket on a logarithmic axis: x ≤ 0 (and −∞) clamps low, +∞ clamps high.
    #[inline]
    fn log_bracket(keys: &Keys, axis: Axis<'_>, x: f32) -> Bracket {
        if keys.len == 0 {
            return bracket_in_place(axis, true, x);
        }
        let key = if x > 0.0 {
            libm::logf(x)
        } else {
            f32::NEG_INFINITY
        };
        keys.bracket(key)
    }

    /// Corner runs and weights for `query`, or `None` when a coordinate is NaN.
    #[inline]
    pub(crate) fn corners(&self, query: &Query) -> Option<Corners> {
        if query.light.is_nan()
            || query.observer_distance.is_nan()
            || query.camera_distance.is_nan()
        {
            return None;
        }
        let t = &self.table;
        let bl = Self::log_bracket(&self.light, t.light_axis(), query.light);
        let bo = if self.observer.len == 0 {
            bracket_in_place(t.observer_axis(), false, query.observer_distance)
        } else {
            self.observer.bracket(query.observer_distance)
        };
        let bc = Self::log_bracket(&self.camera, t.camera_axis(), query.camera_distance);
        let (no, nc, nlod) = (
            t.observer_axis().len(),
            t.camera_axis().len(),
            t.lod_count(),
        );
        let base = self.block(query.view_direction) * t.block_len();
        let mut offsets = [0usize; 8];
        let mut weights = [0.0f32; 8];
        let mut k = 0;
        for (l, wl) in [(bl.i0, 1.0 - bl.t), (bl.i1, bl.t)] {
            for (o, wo) in [(bo.i0, 1.0 - bo.t), (bo.i1, bo.t)] {
                let wlo = wl * wo * (1.0 / 65535.0);
                for (c, wc) in [(bc.i0, 1.0 - bc.t), (bc.i1, bc.t)] {
                    if let (Some(off), Some(w)) = (offsets.get_mut(k), weights.get_mut(k)) {
                        *off = base + ((l * no + o) * nc + c) * nlod;
                        *w = wlo * wc;
                    }
                    k += 1;
                }
            }
        }
        Some(Corners {
            offsets,
            weights,
            lods: nlod,
            outside: bl.outside || bo.outside || bc.outside,
        })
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
            Some(c) => Estimate {
                probability: c.value(&self.table, lod),
                outside_grid: c.outside,
            },
            None => Estimate {
                probability: 1.0,
                outside_grid: true,
            },
        })
    }

    /// The coarsest LOD whose interpolated probability is ≤ `threshold`, with that probability; LOD 0
    /// (with its probability) when none is (SPEC §4).
    ///
    /// `threshold` is a probability: ≤ 0 accepts only LODs whose value is exactly 0, ≥ 1 accepts every
    /// LOD (so the coarsest is chosen); NaN accepts none (LOD 0). A NaN query coordinate selects LOD 0
    /// with probability 1 and `outside_grid`.
    pub fn select(&self, query: &Query, threshold: f32) -> Selection {
        let Some(c) = self.corners(query) else {
            return nan_selection();
        };
        select_with(&self.table, &c, threshold)
    }
}

/// The answer to a query with a NaN: the finest LOD, visibility unknown (reported as 1).
pub(crate) fn nan_selection() -> Selection {
    Selection {
        lod: 0,
        probability: 1.0,
        outside_grid: true,
    }
}

/// Coarsest LOD with value ≤ threshold, else LOD 0.
#[inline]
pub(crate) fn select_with(table: &Table<'_>, c: &Corners, threshold: f32) -> Selection {
    let at = |lod: usize, probability: f32| Selection {
        lod,
        probability,
        outside_grid: c.outside,
    };
    for lod in (1..c.lods).rev() {
        let p = c.value(table, lod);
        if p <= threshold {
            return at(lod, p);
        }
    }
    at(0, c.value(table, 0))
}
