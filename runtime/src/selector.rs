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

/// One axis' part of a query: the flat-index offsets of its two bracketing points (the axis index
/// times the axis' stride; the same offset twice on a one-point axis), the weight `t` on the second and
/// whether the coordinate was outside the axis.
#[derive(Clone, Copy, Debug)]
struct Bracket {
    off0: u32,
    off1: u32,
    t: f32,
    outside: bool,
}

/// The 8 corner offsets (flat index of the corner's LOD 0) and weights (already divided by 65535) of
/// one query, ready to be applied to any LOD.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Corners {
    /// Flat indices fit in u32: an opened table's are below its u32 file size.
    offsets: [u32; 8],
    weights: [f32; 8],
    pub(crate) lods: usize,
    pub(crate) outside: bool,
}

/// LODs evaluated together by [`Corners::lanes`]: tables with up to this many LODs take the fast path.
pub(crate) const LANES: usize = 8;

impl Corners {
    /// Interpolated probabilities of LODs `0..LANES` at once, each in [0, 1], from `probs` (the table's
    /// probability section as bytes). Lanes at and past `lods` hold the next cell's values and must be
    /// ignored. `None` when a corner's `LANES`-value window leaves the table (its last cell), so the
    /// caller falls back to [`value`](Self::value).
    ///
    /// Each lane is the same sum, in the same order, as [`value`](Self::value) computes for that LOD, so
    /// both give bit-identical results; the 8 lanes are independent, which the compiler turns into SIMD.
    #[inline]
    pub(crate) fn lanes(&self, probs: &[u8]) -> Option<[f32; LANES]> {
        let mut acc = [0.0f32; LANES];
        for (&off, &w) in self.offsets.iter().zip(&self.weights) {
            // At most 2 · u32::MAX + 16: no overflow, so one compare checks the window.
            let start = off as usize * 2;
            let window: &[u8; 2 * LANES] = probs.get(start..start + 2 * LANES)?.try_into().ok()?;
            for (a, pair) in acc.iter_mut().zip(window.chunks_exact(2)) {
                if let &[lo, hi] = pair {
                    *a += w * f32::from(u16::from_le_bytes([lo, hi]));
                }
            }
        }
        Some(acc.map(|a| a.clamp(0.0, 1.0)))
    }

    /// Interpolated probability of `lod` (`lod < lod_count`), in [0, 1].
    #[inline]
    pub(crate) fn value(&self, table: &Table<'_>, lod: usize) -> f32 {
        let mut acc = 0.0f32;
        for (off, w) in self.offsets.iter().zip(&self.weights) {
            // Offsets come from an opened table's own dimensions, so `raw` never misses; a miss would
            // read as 1 (visible), the safe side.
            acc += w * f32::from(table.raw(*off as usize + lod).unwrap_or(u16::MAX));
        }
        acc.clamp(0.0, 1.0)
    }
}

/// An axis' keys (ln of the value on a logarithmic axis, the value itself on a linear one) and, for
/// each possible count `c` of keys ≤ a query's key, the bracket's offsets and the affine map from the
/// key to the weight `t`, so that a query's bracket costs a few SIMD compares and no branch. `len` is the
/// axis length when it fits in [`AXIS_CACHE`], else 0 (the axis is then searched in place).
#[derive(Clone, Copy, Debug)]
struct Keys {
    /// The keys, padded with +∞ (which no clamped query key reaches).
    k: [f32; AXIS_CACHE],
    /// Per count `c`: `t = clamp((x − from[c]) · scale[c] + bias[c], 0, 1)`. Inside the axis
    /// (`1 ≤ c < len`) `from` is the key below, `scale` `1 / (k[c] − k[c−1])` (0 where the keys are equal)
    /// and `bias` 0; below the axis (`c = 0`) everything is 0 (t = 0, all weight on the first point);
    /// above it (`c ≥ len`) `bias` is 1 (t = 1, all weight on the last point).
    from: [f32; AXIS_CACHE + 1],
    scale: [f32; AXIS_CACHE + 1],
    bias: [f32; AXIS_CACHE + 1],
    /// Per count: the flat-index offsets (axis index × stride) of the two points: `(c − 1, c)` inside,
    /// the first two below, the last two above (both 0 on a one-point axis).
    off0: [u32; AXIS_CACHE + 1],
    off1: [u32; AXIS_CACHE + 1],
    first: f32,
    last: f32,
    len: usize,
}

/// Axes up to this many points are cached inside the [`Selector`] (the SPEC default grid has 5, 6 and
/// 11 points); the first [`SHORT_AXIS`] slots are compared when the axis fits in them.
const AXIS_CACHE: usize = 32;
const SHORT_AXIS: usize = 16;

impl Keys {
    /// `stride`: flat-index distance between consecutive points of the axis.
    fn new(axis: Axis<'_>, log: bool, stride: usize) -> Self {
        let key = |v: f32| if log { crate::ln::ln(v) } else { v };
        let mut k = [f32::INFINITY; AXIS_CACHE];
        for (slot, v) in k.iter_mut().zip(axis.iter()) {
            *slot = key(v);
        }
        let n = axis.len();
        let fits = n <= AXIS_CACHE;
        let mut keys = Self {
            k,
            from: [0.0; AXIS_CACHE + 1],
            scale: [0.0; AXIS_CACHE + 1],
            bias: [0.0; AXIS_CACHE + 1],
            off0: [0; AXIS_CACHE + 1],
            off1: [0; AXIS_CACHE + 1],
            first: k.first().copied().unwrap_or(0.0),
            last: k.get(n.saturating_sub(1)).copied().unwrap_or(0.0),
            len: if fits { n } else { 0 },
        };
        if !fits {
            return keys;
        }
        // Offsets fit in u32: an opened table's flat indices are below its u32 file size.
        let off = |i: usize| u32::try_from(i * stride).unwrap_or(u32::MAX);
        let last = n.saturating_sub(1);
        for c in 0..=AXIS_CACHE {
            // Bracket points (i0, i1): (0, 1) below, (c − 1, c) inside, (n − 2, n − 1) above.
            let i0 = c.clamp(1, last.max(1)) - 1;
            let i1 = (i0 + 1).min(last);
            let (from, scale, bias) = if c == 0 {
                (0.0, 0.0, 0.0)
            } else if c >= n {
                (0.0, 0.0, 1.0)
            } else {
                let (k0, k1) = (
                    k.get(c - 1).copied().unwrap_or(0.0),
                    k.get(c).copied().unwrap_or(0.0),
                );
                let den = k1 - k0;
                (k0, if den > 0.0 { 1.0 / den } else { 0.0 }, 0.0)
            };
            if let (Some(f), Some(s), Some(b), Some(o0), Some(o1)) = (
                keys.from.get_mut(c),
                keys.scale.get_mut(c),
                keys.bias.get_mut(c),
                keys.off0.get_mut(c),
                keys.off1.get_mut(c),
            ) {
                (*f, *s, *b, *o0, *o1) = (from, scale, bias, off(i0), off(i1));
            }
        }
        keys
    }

    /// Bracket of key `x` (not NaN; ±∞ allowed), for a cached axis (`len > 0`).
    ///
    /// Inside the axis the bracket is `(i, i + 1)` with `k[i] ≤ x < k[i+1]` and
    /// `t = clamp((x − k[i]) / (k[i+1] − k[i]), 0, 1)`. Below (above) the axis it is the first (last)
    /// two points with the whole weight, exactly, on the first (last) one, which gives exactly the end
    /// value. No branch depends on `x`.
    #[inline(always)]
    fn bracket(&self, x: f32) -> Bracket {
        // Finite, so that `(x − 0) · 0` is 0 outside the axis; inside the axis x is unchanged.
        let xc = x.clamp(f32::MIN, f32::MAX);
        let c = self.count(xc);
        let from = self.from.get(c).copied().unwrap_or(0.0);
        let scale = self.scale.get(c).copied().unwrap_or(0.0);
        let bias = self.bias.get(c).copied().unwrap_or(0.0);
        let t = ((xc - from) * scale + bias).clamp(0.0, 1.0);
        Bracket {
            off0: self.off0.get(c).copied().unwrap_or(0),
            off1: self.off1.get(c).copied().unwrap_or(0),
            t,
            outside: (x < self.first) | (x > self.last),
        }
    }

    /// Number of keys ≤ `x` (finite, so the +∞ padding never counts): a fixed-length compare of the
    /// first [`SHORT_AXIS`] (or all [`AXIS_CACHE`]) slots, a few SIMD compares. The keys increase, so
    /// those ≤ x are a prefix and the count is the number of trailing ones of the compare mask.
    #[inline(always)]
    fn count(&self, x: f32) -> usize {
        let (lo, hi) = self.k.split_at(SHORT_AXIS);
        if self.len <= SHORT_AXIS / 2 {
            le_count::<{ SHORT_AXIS / 2 }>(lo, x)
        } else if self.len <= SHORT_AXIS {
            le_count::<SHORT_AXIS>(lo, x)
        } else {
            le_count::<SHORT_AXIS>(lo, x) + le_count::<SHORT_AXIS>(hi, x)
        }
    }
}

/// Number of the first `N` elements of `k` that are ≤ `x`: a fixed-length compare that the compiler
/// turns into a few SIMD compares, a move-mask and a population count.
#[inline(always)]
fn le_count<const N: usize>(k: &[f32], x: f32) -> usize {
    let k: &[f32; N] = match k.get(..N).map(<&[f32; N]>::try_from) {
        Some(Ok(k)) => k,
        _ => return 0,
    };
    k.iter().fold(0u32, |c, &k| c + u32::from(k <= x)) as usize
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
    /// Flat-index strides of the light, observer and camera axes.
    strides: [usize; 3],
    /// [`Table::block_len`].
    block_len: usize,
    /// The probability section as bytes (every block), read by [`Corners::lanes`].
    probs: &'a [u8],
    /// `1 << lod` in slot `lod` for each LOD when the table has at most [`LANES`] LODs (the fast path),
    /// 0 in the other slots; all 0 otherwise (no fast path).
    lod_bits: [u32; LANES],
}

/// Bracket of `x` (not NaN) on an axis too long for the cache, searched in place. `log`: interpolate
/// in ln.
/// `stride`: flat-index distance between consecutive points (offsets of an opened table fit in u32).
fn bracket_in_place(axis: Axis<'_>, log: bool, x: f32, stride: usize) -> Bracket {
    let n = axis.len();
    let first = axis.get(0).unwrap_or(x);
    let last = axis.get(n.saturating_sub(1)).unwrap_or(x);
    if x <= first || n <= 1 {
        return Bracket {
            off0: 0,
            off1: 0,
            t: 0.0,
            outside: x != first,
        };
    }
    if x >= last {
        return Bracket {
            off0: ((n - 1) * stride) as u32,
            off1: ((n - 1) * stride) as u32,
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
    let f = |v: f32| if log { crate::ln::ln(v) } else { v };
    let den = f(a1) - f(a0);
    let t = if den > 0.0 {
        ((f(x) - f(a0)) / den).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Bracket {
        off0: (lo * stride) as u32,
        off1: (hi * stride) as u32,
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
        // Strides of the flat index ((light · n_obs + obs) · n_cam + cam) · n_lods + lod.
        let nlod = table.lod_count();
        let sc = nlod;
        let so = sc * table.camera_axis().len();
        let sl = so * table.observer_axis().len();
        Self {
            table,
            light: Keys::new(table.light_axis(), true, sl),
            observer: Keys::new(table.observer_axis(), false, so),
            camera: Keys::new(table.camera_axis(), true, sc),
            strides: [sl, so, sc],
            block_len: table.block_len(),
            tan_half_fov: libm::tanf(m.fov_y_deg.to_radians() * 0.5),
            viewport_height: m.viewport_height_px as f32,
            probs: table
                .raw_bytes(0, table.block_len() * table.view_blocks())
                .unwrap_or(&[]),
            lod_bits: core::array::from_fn(|lod| {
                if nlod <= LANES && lod < nlod {
                    1 << lod
                } else {
                    0
                }
            }),
        }
    }

    /// The probabilities of all LODs of a query at once when the fast path applies (see
    /// [`Corners::lanes`]), with the LODs' bits for [`below`].
    #[inline(always)]
    pub(crate) fn lanes(&self, c: &Corners) -> Option<([f32; LANES], &[u32; LANES])> {
        if self.lod_bits[0] == 0 {
            return None;
        }
        c.lanes(self.probs).map(|p| (p, &self.lod_bits))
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
    #[inline(always)]
    fn log_bracket(keys: &Keys, axis: Axis<'_>, x: f32, stride: usize) -> Bracket {
        if keys.len == 0 {
            return bracket_in_place(axis, true, x, stride);
        }
        let key = if x > 0.0 {
            crate::ln::ln(x)
        } else {
            f32::NEG_INFINITY
        };
        keys.bracket(key)
    }

    /// Corner runs and weights for `query`, or `None` when a coordinate is NaN.
    #[inline(always)]
    pub(crate) fn corners(&self, query: &Query) -> Option<Corners> {
        if query.light.is_nan()
            || query.observer_distance.is_nan()
            || query.camera_distance.is_nan()
        {
            return None;
        }
        let t = &self.table;
        let [sl, so, sc] = self.strides;
        let bl = Self::log_bracket(&self.light, t.light_axis(), query.light, sl);
        let bo = if self.observer.len == 0 {
            bracket_in_place(t.observer_axis(), false, query.observer_distance, so)
        } else {
            self.observer.bracket(query.observer_distance)
        };
        let bc = Self::log_bracket(&self.camera, t.camera_axis(), query.camera_distance, sc);
        // Below the u32 file size for an opened table (as every flat index).
        let base = (self.block(query.view_direction) * self.block_len) as u32;
        let mut offsets = [0u32; 8];
        let mut weights = [0.0f32; 8];
        let mut k = 0;
        for (l, wl) in [(bl.off0, 1.0 - bl.t), (bl.off1, bl.t)] {
            for (o, wo) in [(bo.off0, 1.0 - bo.t), (bo.off1, bo.t)] {
                let wlo = wl * wo * (1.0 / 65535.0);
                for (c, wc) in [(bc.off0, 1.0 - bc.t), (bc.off1, bc.t)] {
                    if let (Some(off), Some(w)) = (offsets.get_mut(k), weights.get_mut(k)) {
                        *off = base.wrapping_add(l).wrapping_add(o).wrapping_add(c);
                        *w = wlo * wc;
                    }
                    k += 1;
                }
            }
        }
        Some(Corners {
            offsets,
            weights,
            lods: t.lod_count(),
            outside: bl.outside | bo.outside | bc.outside,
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
        if let Some((p, bits)) = self.lanes(&c) {
            // Coarsest LOD ≥ 1 with p ≤ τ, else LOD 0: as `select_with`, without branches.
            let lod = highest_or_zero(below(&p, bits, threshold) & !1);
            return Selection {
                lod,
                probability: p.get(lod).copied().unwrap_or(1.0),
                outside_grid: c.outside,
            };
        }
        select_with(&self.table, &c, threshold)
    }
}

/// The OR of `bits[i]` over the lanes where `p[i] <= limit` (none for a NaN limit): with `bits[i]`
/// = `1 << i` for the lanes wanted and 0 for the others, the mask of the wanted lanes under the limit.
/// A fixed-length compare, AND and OR-reduction, which the compiler turns into a few SIMD
/// instructions (`bits` must be data, not a constant, for it to do so).
#[inline(always)]
pub(crate) fn below(p: &[f32; LANES], bits: &[u32; LANES], limit: f32) -> u32 {
    p.iter()
        .zip(bits)
        .fold(0u32, |m, (&v, &bit)| m | if v <= limit { bit } else { 0 })
}

/// Index of the highest set bit of `mask`, 0 when none is (without a branch).
#[inline(always)]
pub(crate) fn highest_or_zero(mask: u32) -> usize {
    (31 - (mask | 1).leading_zeros()) as usize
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

#[cfg(test)]
#[allow(
    clippy::unwrap_used,
    clippy::indexing_slicing,
    clippy::needless_range_loop
)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use facetlod_tables::{write_table, Metadata, TableInput};

    use super::*;
    use crate::Hysteresis;

    /// splitmix64.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        fn unit(&mut self) -> f32 {
            (self.next() >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// A table over `light × observer × camera` with random probabilities (per view too when asked).
    fn table(axes: [&[f64]; 3], lods: usize, per_view: bool, rng: &mut Rng) -> Vec<u8> {
        let cells = axes.iter().map(|a| a.len()).product::<usize>() * lods;
        let mut values = |n: usize| (0..n).map(|_| f64::from(rng.unit())).collect::<Vec<_>>();
        let probabilities = values(cells);
        let per_view = per_view.then(|| values(cells * VIEW_COUNT));
        write_table(&TableInput {
            light: axes[0].to_vec(),
            observer: axes[1].to_vec(),
            camera: axes[2].to_vec(),
            triangle_counts: (0..lods).map(|i| 1000 >> i).collect(),
            metadata: Metadata::default(),
            probabilities,
            per_view,
        })
        .unwrap()
    }

    /// A query over and beyond the axes, sometimes exactly on a grid point or at an extreme value.
    fn query(rng: &mut Rng, axes: [&[f64]; 3]) -> Query {
        let coord = |axis: &[f64], rng: &mut Rng| -> f32 {
            let (lo, hi) = (axis[0] as f32, axis[axis.len() - 1] as f32);
            match rng.next() % 16 {
                0 => axis[(rng.next() % axis.len() as u64) as usize] as f32,
                1 => [0.0, -1.0, f32::INFINITY, f32::NEG_INFINITY, f32::MAX, 1e-40]
                    [(rng.next() % 6) as usize],
                _ => lo * 0.8 + (hi * 1.25 - lo * 0.8) * rng.unit(),
            }
        };
        let q = Query::new(
            coord(axes[0], rng),
            coord(axes[1], rng),
            coord(axes[2], rng),
        );
        if rng.next() & 1 == 0 {
            q.with_view_direction([rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5])
        } else {
            q
        }
    }

    /// Hysteresis by its documented rules on the one-LOD-at-a-time path (`Corners::value`).
    fn hysteresis_reference(
        s: &Selector<'_>,
        c: &Corners,
        cur: Option<usize>,
        tau: f32,
        margin: f32,
    ) -> Selection {
        let t = s.table();
        let Some(cur) = cur else {
            return select_with(t, c, tau);
        };
        let n = t.lod_count();
        let cur = cur.min(n - 1);
        let at = |lod: usize| Selection {
            lod,
            probability: c.value(t, lod),
            outside_grid: c.outside,
        };
        let keeps = c.value(t, cur) <= tau;
        if !keeps {
            return (1..cur)
                .rev()
                .find(|&l| c.value(t, l) <= tau)
                .map_or(at(0), at);
        }
        (cur + 1..n)
            .rev()
            .find(|&l| c.value(t, l) <= tau - margin.max(0.0))
            .map_or(at(cur), at)
    }

    /// The all-LODs-at-once path (`Corners::lanes`, used for tables of ≤ 8 LODs) gives bit for bit
    /// what the one-LOD-at-a-time path gives, for `select`, `Hysteresis::select` and every LOD's value,
    /// on the SPEC default grid, a long axis (searched by the 32-slot compare), per-view data, and
    /// tables of 1, 5, 8 (fast path) and 9 (fallback) LODs; queries include grid points, clamped and
    /// extreme values.
    #[test]
    fn all_lods_at_once_matches_one_at_a_time() {
        let light: &[f64] = &[1.0, 10.0, 30.0, 100.0, 300.0];
        let observer: &[f64] = &[0.3, 0.5, 0.7, 1.0, 2.0, 3.0];
        let camera: &[f64] = &[2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0];
        let long: Vec<f64> = (0..24).map(|i| 1.5 * 1.2f64.powi(i)).collect();
        let mut rng = Rng(7);
        let mut fast = 0usize;
        for (axes, lods, per_view) in [
            ([light, observer, camera], 5, false),
            ([light, observer, camera], 5, true),
            ([light, observer, camera], 8, false),
            ([light, observer, camera], 9, false),
            ([light, observer, camera], 1, false),
            ([&light[..1], observer, &long[..]], 3, false),
        ] {
            let bytes = table(axes, lods, per_view, &mut rng);
            let s = Selector::open(&bytes).unwrap();
            let mut state = Hysteresis::new();
            for _ in 0..20_000 {
                let q = query(&mut rng, axes);
                let tau = rng.unit();
                let margin = rng.unit() * 0.2;
                let Some(c) = s.corners(&q) else { continue };
                if let Some((p, _)) = s.lanes(&c) {
                    fast += 1;
                    for lod in 0..lods {
                        assert_eq!(p[lod].to_bits(), c.value(s.table(), lod).to_bits());
                    }
                }
                assert_eq!(s.select(&q, tau), select_with(s.table(), &c, tau));
                let want = hysteresis_reference(&s, &c, state.current(), tau, margin);
                assert_eq!(state.select(&s, &q, tau, margin), want);
            }
        }
        // Most queries took the fast path (the others touch a table's last cell or have > 8 LODs).
        assert!(fast > 60_000, "{fast}");
    }
}
