//! Interpolated probabilities and LOD selection (SPEC §4): multilinear interpolation over
//! (ln L, d, ln D), clamped at the axis ends, and the coarsest-LOD-under-threshold rule. One
//! evaluation ([`Selector::evaluate`], all LODs at once) serves `select`, `probability` and
//! [`Hysteresis`](crate::Hysteresis).

use facetlod_tables::{Axis, Table, TableError, MAX_AXIS_LEN, MAX_LODS, VIEW_COUNT};

use crate::ln::ln;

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
        let view_direction = None;
        Self {
            light,
            observer_distance,
            camera_distance,
            view_direction,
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

/// The answer to a query with a NaN: the finest LOD, visibility unknown (reported as 1).
pub(crate) const NAN_SELECTION: Selection = Selection {
    lod: 0,
    probability: 1.0,
    outside_grid: true,
};

/// Lanes per half of an evaluation; tables of up to `HALF` LODs need only the upper half.
const HALF: usize = 8;
const _: () = assert!(2 * HALF == MAX_LODS && MAX_LODS <= 32);

/// Every LOD's interpolated probability for one query: LOD `k` is lane `k + 16 − lod_count` of the
/// two halves (lanes below hold whatever precedes a corner's run of LODs and are never read).
pub(crate) struct Lanes {
    p: [[f32; HALF]; 2],
    outside: bool,
}

/// The bracket for `c` axis keys ≤ a query's key `x`: the byte offsets of its two points and the
/// weight on the second, `t = clamp((x − from) · scale + bias, 0, 1)`. Inside the axis (`0 < c < len`):
/// points `c − 1` and `c`, `from` the key of `c − 1`, `scale` 1 / (key step) (0 for equal keys), `bias`
/// 0; below it (`c = 0`): the first two points, t = 0; above it (`c ≥ len`): the last two, t = 1.
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    from: f32,
    scale: f32,
    bias: f32,
    off: [u32; 2],
}

/// One axis, bracketed without a search or a data-dependent branch (the one bracket algorithm): its values
/// padded with +∞, which a query's value is counted against, and a [`Slot`] per count, whose weights are
/// in keys (ln of the value on a logarithmic axis, the value on a linear one). The count needs no
/// logarithm (ln is increasing), so the corner reads it decides do not wait for the query's ln.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Keys {
    v: [f32; MAX_AXIS_LEN],
    slots: [Slot; MAX_AXIS_LEN + 1],
    first: f32,
    last: f32,
    len: usize,
}

impl Keys {
    /// `stride`: bytes between consecutive points' values.
    fn new(axis: Axis<'_>, log: bool, stride: usize) -> Self {
        let mut k = [f32::INFINITY; MAX_AXIS_LEN];
        let mut values = [f32::INFINITY; MAX_AXIS_LEN];
        for ((key, value), v) in k.iter_mut().zip(values.iter_mut()).zip(axis.iter()) {
            *key = if log { ln(v) } else { v };
            *value = v;
        }
        let n = axis.len();
        let last = n.saturating_sub(1);
        // Below the table's u32 file size.
        let off = |i: usize| (i * stride) as u32;
        let mut slots = [Slot::default(); MAX_AXIS_LEN + 1];
        for (c, s) in slots.iter_mut().enumerate() {
            let i0 = c.clamp(1, last.max(1)) - 1;
            s.off = [off(i0), off((i0 + 1).min(last))];
            match (c.checked_sub(1).and_then(|i| k.get(i)), k.get(c)) {
                _ if c >= n => s.bias = 1.0,
                (Some(&k0), Some(&k1)) => {
                    let den = k1 - k0;
                    (s.from, s.scale) = (k0, if den > 0.0 { 1.0 / den } else { 0.0 });
                }
                _ => {}
            }
        }
        let last = values.get(last).copied().unwrap_or(0.0);
        Self {
            v: values,
            slots,
            first: values[0],
            last,
            len: n,
        }
    }

    /// Bracket of value `x` (not NaN) with key `key` (its ln on a logarithmic axis, −∞ for x ≤ 0; `x`
    /// on a linear one): the two points' offsets, the weight on the second (exactly 0 or 1, i.e.
    /// exactly the end value, outside the axis) and whether `x` is outside.
    #[inline(always)]
    fn bracket(&self, x: f32, key: f32) -> ([u32; 2], f32, bool) {
        // +∞ also counts the +∞ padding: those slots equal the last. `kc` is finite: `(k − 0) · 0` = 0.
        let s = self.slots.get(self.count(x)).copied().unwrap_or_default();
        let kc = key.clamp(f32::MIN, f32::MAX);
        let t = ((kc - s.from) * s.scale + s.bias).clamp(0.0, 1.0);
        (s.off, t, (x < self.first) | (x > self.last))
    }

    /// Number of axis values ≤ `x` (not NaN): a fixed-length compare of the first 8, 16 or 32 (a few
    /// SIMD compares, a move-mask and a population count).
    #[inline(always)]
    fn count(&self, x: f32) -> usize {
        #[inline(always)]
        fn le<const N: usize>(k: &[f32; MAX_AXIS_LEN], x: f32) -> usize {
            let Some(k) = k.first_chunk::<N>() else {
                return 0;
            };
            k.iter().fold(0u32, |c, &k| c + u32::from(k <= x)) as usize
        }
        match self.len {
            0..=8 => le::<8>(&self.v, x),
            9..=16 => le::<16>(&self.v, x),
            _ => le::<MAX_AXIS_LEN>(&self.v, x),
        }
    }
}

/// The key of a value on a logarithmic axis: ln x, and −∞ (below every key) for x ≤ 0.
#[inline(always)]
fn log_key(x: f32) -> f32 {
    if x > 0.0 {
        ln(x)
    } else {
        f32::NEG_INFINITY
    }
}

/// A selector over one opened table: the [`Table`] (borrowed bytes) and cached values (the axes' keys,
/// the reference projection); it never allocates. Create one per table and share it between objects.
#[derive(Clone, Copy, Debug)]
pub struct Selector<'a> {
    table: Table<'a>,
    bytes: &'a [u8],
    keys: [Keys; 3],
    /// Byte offset of the 8-value window that ends with the last LOD of grid cell 0 in block 0.
    origin: usize,
    block_bytes: usize,
    lods: usize,
    /// Lane of LOD 0: `16 − lods`.
    shift: usize,
    per_view: bool,
    /// `1 << lod` in the lane of each LOD, 0 in the others (data, so that [`below`] becomes SIMD).
    bits: [[u32; HALF]; 2],
    /// tan(fov_y/2) and H of the table's reference projection.
    pub(crate) tan_half_fov: f32,
    pub(crate) viewport_height: f32,
}

impl<'a> Selector<'a> {
    /// Opens `bytes` as a table ([`Table::open`]: every check, the checksum included, runs once here).
    pub fn open(bytes: &'a [u8]) -> Result<Self, TableError> {
        Table::open(bytes).map(Self::new)
    }

    /// A selector over an already opened table.
    pub fn new(table: Table<'a>) -> Self {
        let (g, m) = (table.grid(), table.metadata());
        // Byte strides of the flat index ((light · n_obs + obs) · n_cam + cam) · n_lods + lod.
        let sc = 2 * g.lods;
        let (so, shift) = (sc * g.cameras, (2 * HALF).saturating_sub(g.lods));
        Self {
            table,
            bytes: table.as_bytes(),
            keys: [
                Keys::new(table.light_axis(), true, so * g.observers),
                Keys::new(table.observer_axis(), false, so),
                Keys::new(table.camera_axis(), true, sc),
            ],
            // The section starts after at least the 192-byte header, so this never wraps.
            origin: (table.probability_offset() + sc).wrapping_sub(2 * HALF),
            block_bytes: 2 * g.block_len(),
            lods: g.lods,
            shift,
            per_view: table.has_per_view(),
            bits: core::array::from_fn(|h| {
                core::array::from_fn(|i| {
                    (h * HALF + i).checked_sub(shift).map_or(0, |lod| 1 << lod)
                })
            }),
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
        self.lods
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
        let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
        let usable = x.is_finite() && y.is_finite() && z.is_finite() && ax.max(ay).max(az) > 0.0;
        if !(self.per_view && usable) {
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

    /// Every LOD's probability for `query` (`None` for a NaN coordinate): each corner's run of LODs is
    /// read as windows of 8 values ending at its last LOD (what precedes a run is inside the table, at
    /// least its header), and each lane sums the 8 corners in the same order whatever the LOD count.
    #[inline(always)]
    pub(crate) fn evaluate(&self, query: &Query) -> Option<Lanes> {
        let Query {
            light,
            observer_distance: obs,
            camera_distance: cam,
            ..
        } = *query;
        if light.is_nan() || obs.is_nan() || cam.is_nan() {
            return None;
        }
        let [kl, ko, kc] = &self.keys;
        let (ol, tl, xl) = kl.bracket(light, log_key(light));
        let (oo, to, xo) = ko.bracket(obs, obs);
        let (oc, tc, xc) = kc.bracket(cam, log_key(cam));
        let base = self.origin + self.block(query.view_direction) * self.block_bytes;
        let mut p = [[0.0f32; HALF]; 2];
        let [lo, hi] = &mut p;
        // Each lane sums the 8 corners in the same order, with or without the lower half.
        let axes = [(ol, tl), (oo, to), (oc, tc)];
        if self.lods > HALF {
            for_each_corner(base, axes, |start, w| {
                add_window(hi, self.bytes, start, w);
                add_window(lo, self.bytes, start.wrapping_sub(2 * HALF), w);
            });
        } else {
            for_each_corner(base, axes, |start, w| add_window(hi, self.bytes, start, w));
        }
        for a in p.as_flattened_mut() {
            *a = a.clamp(0.0, 1.0);
        }
        Some(Lanes {
            p,
            outside: xl | xo | xc,
        })
    }

    /// LOD `lod`'s probability in `lanes` (1 past the last LOD).
    #[inline(always)]
    pub(crate) fn lane(&self, lanes: &Lanes, lod: usize) -> f32 {
        lanes
            .p
            .as_flattened()
            .get(lod + self.shift)
            .copied()
            .unwrap_or(1.0)
    }

    /// The mask (bit `lod`) of the LODs whose probability in `lanes` is ≤ `limit`; none for a NaN limit.
    #[inline(always)]
    pub(crate) fn below(&self, lanes: &Lanes, limit: f32) -> u32 {
        let ([lo, hi], [blo, bhi]) = (&lanes.p, &self.bits);
        let upper = below(hi, bhi, limit);
        if self.lods > HALF {
            upper | below(lo, blo, limit)
        } else {
            upper
        }
    }

    /// LOD `lod` with its probability in `lanes`.
    #[inline(always)]
    pub(crate) fn selection(&self, lanes: &Lanes, lod: usize) -> Selection {
        let (probability, outside_grid) = (self.lane(lanes, lod), lanes.outside);
        Selection {
            lod,
            probability,
            outside_grid,
        }
    }

    /// The interpolated probability that LOD `lod`'s faceting is visible for `query`.
    ///
    /// `None` when `lod ≥ lod_count()`. A NaN coordinate gives probability 1 with `outside_grid`;
    /// values below or above an axis (including ±∞, zero and negative values) clamp to its end with
    /// `outside_grid`.
    pub fn probability(&self, lod: usize, query: &Query) -> Option<Estimate> {
        if lod >= self.lods {
            return None;
        }
        let s = self
            .evaluate(query)
            .map_or(NAN_SELECTION, |l| self.selection(&l, lod));
        Some(Estimate {
            probability: s.probability,
            outside_grid: s.outside_grid,
        })
    }

    /// The coarsest LOD whose interpolated probability is ≤ `threshold`, with that probability; LOD 0
    /// (with its probability) when none is (SPEC §4).
    ///
    /// `threshold` is a probability: ≤ 0 accepts only LODs whose value is exactly 0, ≥ 1 accepts every
    /// LOD (so the coarsest is chosen); NaN accepts none (LOD 0). A NaN query coordinate selects LOD 0
    /// with probability 1 and `outside_grid`.
    pub fn select(&self, query: &Query, threshold: f32) -> Selection {
        match self.evaluate(query) {
            // The coarsest LOD ≥ 1 with p ≤ τ, else LOD 0, without a branch.
            Some(l) => self.selection(&l, highest_or_zero(self.below(&l, threshold) & !1)),
            None => NAN_SELECTION,
        }
    }
}

/// Calls `f(start, weight)` for the 8 corners of a query's cell, in order (light, then observer,
/// then camera distance, each low end first): `start` is `base` plus the three axes' byte
/// offsets, `weight` the product of their interpolation weights over 65535 (each axis' offsets
/// and `t` as [`Keys::bracket`] gives them).
#[inline(always)]
fn for_each_corner(base: usize, axes: [([u32; 2], f32); 3], mut f: impl FnMut(usize, f32)) {
    let pair = |([o0, o1], t): ([u32; 2], f32)| [(o0, 1.0 - t), (o1, t)];
    let [l, o, c] = axes.map(pair);
    for (l, wl) in l {
        for (o, wo) in o {
            let wlo = wl * wo * (1.0 / 65535.0);
            for (c, wc) in c {
                f(base + (l + o + c) as usize, wlo * wc);
            }
        }
    }
}

/// Adds the window of 8 values starting at byte `start`, weighted by `w`, to `acc` (lanes
/// independent: SIMD). A window outside the bytes (impossible in an opened table) reads as 1
/// (visible), the safe side.
#[inline(always)]
fn add_window(acc: &mut [f32; HALF], bytes: &[u8], start: usize, w: f32) {
    let window = bytes.get(start..start.wrapping_add(2 * HALF));
    let window: &[u8; 2 * HALF] = window
        .and_then(|b| b.try_into().ok())
        .unwrap_or(&[0xff; 16]);
    for (a, pair) in acc.iter_mut().zip(window.chunks_exact(2)) {
        if let &[lo, hi] = pair {
            *a += w * f32::from(u16::from_le_bytes([lo, hi]));
        }
    }
}

/// The OR of `bits[i]` over the lanes where `p[i] <= limit` (none for a NaN limit), in SIMD.
#[inline(always)]
fn below(p: &[f32; HALF], bits: &[u32; HALF], limit: f32) -> u32 {
    p.iter()
        .zip(bits)
        .fold(0u32, |m, (&v, &bit)| m | if v <= limit { bit } else { 0 })
}

/// Index of the highest set bit of `mask`, 0 when none is (without a branch).
#[inline(always)]
pub(crate) fn highest_or_zero(mask: u32) -> usize {
    (31 - (mask | 1).leading_zeros()) as usize
}
