//! The points of an edge pixel: the Sobol' (0, 2)-sequence, digitally shifted per pixel by a
//! hash of (view, camera distance, pixel), and the rays through them.

use super::MAX_EDGE_SAMPLES;
use crate::render::{packet, Frame};

/// The seed of one (view, camera distance) of a bake: every pixel's scramble is a hash of it
/// and the pixel, so the reference and every LOD get the same points, and the bake,
/// `facetlod signal` and the figures agree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PixelKey(u64);

impl PixelKey {
    /// The key of view `view` (index into the 24 directions) at camera distance `distance`
    /// (bounding radii).
    pub fn new(view: usize, distance: f64) -> Self {
        Self(splitmix64(
            splitmix64(view as u64 ^ 0x6661_6365_746c_6f64) ^ distance.to_bits(),
        ))
    }

    /// The digital shift `(sx, sy)` of pixel `(i, j)`: the bits XORed into its points'
    /// coordinates (32-bit fixed point in [0, 1)).
    pub fn scramble(self, i: usize, j: usize) -> (u32, u32) {
        let h = splitmix64(self.0 ^ splitmix64(((j as u64) << 32) | i as u64));
        ((h >> 32) as u32, h as u32)
    }
}

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): a fixed, well-mixed 64-bit hash.
pub(super) fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The base-2 radical inverse φ₂(k): k's bits mirrored about the binary point.
pub fn radical_inverse(k: u32) -> f64 {
    f64::from(k.reverse_bits()) / 4_294_967_296.0
}

/// Point `k` of the Sobol' (0, 2)-sequence in base 2 (Sobol' 1967): `x` the van der Corput
/// radical inverse, `y` the second Sobol' dimension (generator: Pascal's triangle mod 2). Every
/// prefix of `2^m` points is a (0, m, 2)-net like the `2^m`-point Hammersley set, so a first
/// stage of 32 points and a full set of 256 are both stratified, and the second stage reuses the
/// first's samples.
pub fn sobol(k: u32) -> (u32, u32) {
    match SOBOL_POINTS.get(k as usize) {
        Some(&p) => p,
        None => sobol_point(k),
    }
}

/// The first [`MAX_EDGE_SAMPLES`] points of [`sobol`], computed at compile time: the
/// refinement's inner loop reads them instead of running the generator matrix per point.
pub(super) static SOBOL_POINTS: [(u32, u32); MAX_EDGE_SAMPLES as usize] = {
    let mut t = [(0u32, 0u32); MAX_EDGE_SAMPLES as usize];
    let mut k = 0;
    while k < t.len() {
        t[k] = sobol_point(k as u32);
        k += 1;
    }
    t
};

/// [`sobol`]'s point `k`, from the generator matrices.
pub(super) const fn sobol_point(k: u32) -> (u32, u32) {
    let x = k.reverse_bits();
    let (mut y, mut v, mut bits) = (0u32, 1u32 << 31, k);
    while bits != 0 {
        if bits & 1 != 0 {
            y ^= v;
        }
        bits >>= 1;
        v ^= v >> 1;
    }
    (x, y)
}

/// The scrambled sequence's points of one pixel: its corner in image coordinates and its
/// digital shift.
pub(super) struct PixelPoints {
    pub(super) px: f64,
    pub(super) py: f64,
    pub(super) sx: u32,
    pub(super) sy: u32,
}

impl PixelPoints {
    pub(super) fn new(ctx: &Frame, key: PixelKey, (i, j): (usize, usize)) -> Self {
        let (sx, sy) = key.scramble(i, j);
        Self {
            px: i as f64 - ctx.half,
            py: j as f64 - ctx.half,
            sx,
            sy,
        }
    }

    /// The cell of the pixel holding point `k` when the pixel is cut into `2^bx` columns and
    /// `2^by` rows (the top bits of each shifted coordinate), row-major.
    #[inline]
    pub(super) fn cell(&self, k: u32, (bx, by): (u32, u32)) -> u32 {
        let (x, y) = sobol(k);
        let top = |v: u32, bits: u32| v.checked_shr(32 - bits).unwrap_or(0);
        top(x ^ self.sx, bx) | top(y ^ self.sy, by) << bx
    }

    /// The points `ks` as `(cell, k)` pairs ([`PixelPoints::cell`] of the cut `cells`) into
    /// `out`, sorted by cell, then point: a counting sort (stable, so each cell's points stay
    /// in increasing order), the order `sort_unstable` gives the pairs.
    pub(super) fn by_cell(
        &self,
        ks: std::ops::Range<u32>,
        cells: (u32, u32),
        out: &mut Vec<(u32, u32)>,
    ) {
        let mut start = [0u32; 1 + MAX_EDGE_SAMPLES as usize / packet::LANES];
        let cell_count = 1usize << (cells.0 + cells.1);
        out.clear();
        if cell_count >= start.len() {
            out.extend(ks.map(|k| (self.cell(k, cells), k)));
            out.sort_unstable();
            return;
        }
        for k in ks.clone() {
            start[self.cell(k, cells) as usize + 1] += 1;
        }
        for c in 0..cell_count {
            start[c + 1] += start[c];
        }
        out.resize(ks.len(), (0, 0));
        for k in ks {
            let c = self.cell(k, cells);
            let at = &mut start[c as usize];
            out[*at as usize] = (c, k);
            *at += 1;
        }
    }

    /// The image rectangle of cell `cell` of [`PixelPoints::cell`]'s cut `(bx, by)`, widened
    /// by 1e-3 px for its rounding to `f32` (an ulp of a coordinate under 2¹⁴ px is under
    /// 1e-3 px): every point of the cell lies in it, as the rays through them do.
    pub(super) fn cell_rect(&self, cell: u32, (bx, by): (u32, u32)) -> packet::ScreenBounds {
        let (cx, cy) = (cell & ((1 << bx) - 1), cell >> bx);
        let (w, h) = (0.5f64.powi(bx as i32), 0.5f64.powi(by as i32));
        let (x0, y0) = (self.px + f64::from(cx) * w, self.py + f64::from(cy) * h);
        const PAD: f64 = 1e-3;
        packet::ScreenBounds::rect(
            [(x0 - PAD) as f32, (x0 + w + PAD) as f32],
            [(y0 - PAD) as f32, (y0 + h + PAD) as f32],
        )
    }

    /// The rays through the points `ks` (at most [`packet::LANES`]).
    #[inline]
    pub(super) fn packet_of(&self, ctx: &Frame, ks: &[u32]) -> packet::Packet {
        let unit = |bits: u32| f64::from(bits) / 4_294_967_296.0;
        let mut rays = packet::Packet::empty(ctx.origin);
        for (lane, &k) in ks.iter().enumerate().take(packet::LANES) {
            let (x, y) = sobol(k);
            rays.set(
                lane,
                ctx.direction(self.px + unit(x ^ self.sx), self.py + unit(y ^ self.sy)),
            );
        }
        rays
    }

    /// The rays through points `k .. k + lanes`.
    #[inline]
    pub(super) fn packet(&self, ctx: &Frame, k: u32, lanes: usize) -> packet::Packet {
        let unit = |bits: u32| f64::from(bits) / 4_294_967_296.0;
        let mut rays = packet::Packet::empty(ctx.origin);
        for lane in 0..lanes {
            let (x, y) = sobol(k + lane as u32);
            rays.set(
                lane,
                ctx.direction(self.px + unit(x ^ self.sx), self.py + unit(y ^ self.sy)),
            );
        }
        rays
    }
}

/// How [`chain_pixel`] cuts the pixel for a stage of `points` points (`(bx, by)`: `2^bx`
/// columns, `2^by` rows), so that each cell holds one packet of [`packet::LANES`] points:
/// `2^k` cells, `k = ⌊log₂(points / 16)⌋`, as square as may be. A stage of `2^m` consecutive
/// points of the scrambled (0, 2)-sequence is a (0, m, 2)-net, so every cell of area
/// `2^(4−m)` holds exactly 16 of them. `None` below 32 points: one sweep in point order.
pub(super) fn cells_of_packets(points: u32) -> Option<(u32, u32)> {
    let k = (points / packet::LANES as u32)
        .checked_ilog2()
        .filter(|&k| k >= 1)?;
    Some((k.div_ceil(2), k / 2))
}
