//! Primary visibility by binning, for the base render of a window much larger than the model's
//! triangle count: each triangle is sorted into the bands of rows its image-plane bounds meet
//! (the binning of a sort-middle rasteriser; Molnar et al. 1994, "A sorting classification of
//! parallel rendering") and tested, with the traversal's own ray–triangle test
//! ([`packet::intersect_rows`]), against just the 4 × 4 sample packets inside those bounds:
//! a packet meets only the few triangles whose bounds hold one of its samples instead of a
//! traversal's nodes, and a packet no triangle reaches is not built at all (the costs:
//! docs/rendering.md, "Performance").
//!
//! Each sample gets the closest hit (ties to the lower slot) among the triangles whose
//! [`ScreenBounds`] hold its image point: the same bounds that let the refinement skip a
//! triangle for a pixel ([`packet::pixel_triangles_in`]). Outside them all three corners lie
//! behind a side plane through the sample's ray by more than twice the frustum test's slack
//! (1e-5 of the distance, far above `f32` rounding and the triangle test's 1e-6 barycentric
//! tolerance), so no sample loses a hit the triangle test would give it. That is the hit a
//! traversal finds too, except for a hit that lies within the edge tolerance of a triangle but
//! just outside its leaf box, which the traversal's box test can drop and the bins keep (as the
//! refinement's candidate lists do). A sample's hit depends neither on the band nor on the
//! order of the triangles, so images do not depend on the thread count.

use super::lanes::Lanes;
#[cfg(target_arch = "x86_64")]
use super::lanes::{Avx2, F8};
use super::packet::{self, Closest, Packet, Projector, Screen, LANES_X, LANES_Y};
use super::Renderer;

/// A triangle's part of one band: its slot and the samples its bounds may hold, as inclusive
/// ranges of the region's sample columns and the band's sample rows.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Entry {
    slot: u32,
    cols: [u32; 2],
    rows: [u32; 2],
    /// The triangle's [`Edges`] in [`Bins`]' list, or [`NO_EDGES`].
    edges: u32,
}

/// [`Entry::edges`] of a triangle without [`Edges`].
const NO_EDGES: u32 = u32::MAX;

/// The sample grid of a region (`Renderer::render_region`), cut into bands of
/// `band_rows` pixel rows.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Grid {
    /// Samples per pixel per axis.
    pub s: usize,
    /// The region's first window column and row.
    pub x0: usize,
    pub y0: usize,
    /// The region's size in pixels.
    pub width: usize,
    pub height: usize,
    /// `N / 2` for the window side `N`.
    pub half: f64,
    /// Pixel rows per band.
    pub band_rows: usize,
}

impl Grid {
    /// The inclusive range of samples (indices from `first`, the region's first sample, to
    /// `first + count − 1`) whose image coordinate `(i + 0.5)/s − N/2` (as `render_band`
    /// computes it, `i` the window's sample index) lies in `[lo, hi]`; `None` when empty.
    fn samples_in(&self, (lo, hi): (f32, f32), first: usize, count: usize) -> Option<[u32; 2]> {
        // The bounds are padded far beyond this rounding (`SCREEN_PAD`); the extra thousandth
        // of a pixel only keeps the float-to-index steps on the safe side.
        const MARGIN: f64 = 1e-3;
        let s = self.s as f64;
        let a = ((f64::from(lo) - MARGIN + self.half) * s - 0.5).ceil();
        let b = ((f64::from(hi) + MARGIN + self.half) * s - 0.5).floor();
        let (first_f, last_f) = (first as f64, (first + count) as f64 - 1.0);
        // `max`/`min` also turn a NaN bound into the region's edge.
        let (a, b) = (a.max(first_f), b.min(last_f));
        if a > b {
            return None;
        }
        Some([(a - first_f) as u32, (b - first_f) as u32])
    }
}

/// A triangle's image, widened, as three half-planes `a·x + b·y + c ≥ 0` (image pixels, as
/// in `Frame::direction`): every sample the triangle test can give a hit lies inside all three.
/// The triangle is first widened on its own plane by `δ = 1e-6 + E` in barycentric units (the
/// test's edge tolerance, plus `E`, 1e-4 of the test's rounding scale `|c|·(|e1| + |e2|)·|p| /
/// |ng·c|`, the margin the refinement's barycentric cull keeps) and then projected; each edge
/// is moved out by [`EDGE_PAD`] more for the image coordinates' and the rays' `f32` rounding.
/// Triangles for which `E` exceeds 1e-2 (nearly edge-on, or tiny far away) or a widened corner
/// is near the eye plane get none: their bounds alone decide.
#[derive(Clone, Copy, Debug)]
struct Edges([[f64; 3]; 3]);

/// How far each edge of [`Edges`] is moved out (pixels): the `f32` image coordinates and ray
/// directions round by under 1e-3 px below 2¹⁴ px.
const EDGE_PAD: f64 = 1e-2;

/// Packet columns from which a triangle's bounds are worth narrowing by its edges, row by row.
const EDGES_FROM_BLOCKS: u32 = 3;

impl Edges {
    fn of(r: &Renderer, projector: &Projector<'_>, slot: u32) -> Option<Edges> {
        let t = &r.rt[slot as usize];
        let o = projector.screen().origin.as_dvec3();
        let (v0, e1, e2) = (t.v0.as_dvec3(), t.e1.as_dvec3(), t.e2.as_dvec3());
        // obvhs: e1 = v0 − v1, e2 = v2 − v0.
        let v = [v0, v0 - e1, v0 + e2];
        let c = v0 - o;
        let ngc = t.ng.as_dvec3().dot(c).abs();
        let far = v.iter().map(|&p| (p - o).length()).fold(0.0, f64::max);
        let rounding = 1e-4 * c.length() * (e1.length() + e2.length()) * far / ngc;
        // Also NaN (a degenerate or edge-on triangle, `ngc` = 0).
        if rounding.is_nan() || rounding >= 1e-2 {
            return None;
        }
        let delta = 1e-6 + rounding;
        let centroid = (v[0] + v[1] + v[2]) / 3.0;
        let mut q = [[0.0f64; 2]; 3];
        for (q, &p) in q.iter_mut().zip(&v) {
            // The corner where the other two barycentrics are −δ.
            let (x, y, _) = projector.image(p + (p - centroid) * (3.0 * delta) - o)?;
            *q = [x, y];
        }
        let mut e = [[0.0f64; 3]; 3];
        for (k, e) in e.iter_mut().enumerate() {
            let (p, n, opposite) = (q[k], q[(k + 1) % 3], q[(k + 2) % 3]);
            let (mut a, mut b) = (p[1] - n[1], n[0] - p[0]);
            let mut c = -(a * p[0] + b * p[1]);
            if a * opposite[0] + b * opposite[1] + c < 0.0 {
                (a, b, c) = (-a, -b, -c);
            }
            *e = [a, b, c + EDGE_PAD * (a.abs() + b.abs())];
        }
        e.iter()
            .flatten()
            .all(|v| v.is_finite())
            .then_some(Edges(e))
    }

    /// The image `x` range `[lo, hi]` where some point with `y` in `[y0, y1]` may lie inside
    /// all three half-planes (each edge's loosest bound over the two ends; `None`: empty).
    fn x_range(&self, y0: f64, y1: f64) -> Option<(f64, f64)> {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for &[a, b, c] in &self.0 {
            let g = (b * y0 + c).max(b * y1 + c);
            if a > 0.0 {
                lo = lo.max(-g / a);
            } else if a < 0.0 {
                hi = hi.min(-g / a);
            } else if g < 0.0 {
                return None;
            }
        }
        if lo.is_nan() || hi.is_nan() {
            // Cannot happen with finite edges; never cull on it.
            return Some((f64::NEG_INFINITY, f64::INFINITY));
        }
        (lo <= hi).then_some((lo, hi))
    }
}

/// Triangles sorted into the bands of a region, each band's in slot order.
pub(crate) struct Bins {
    /// Band `b`'s entries are `entries[starts[b]..starts[b + 1]]`.
    starts: Vec<usize>,
    entries: Vec<Entry>,
    /// The [`Edges`] of the triangles wide enough for them ([`EDGES_FROM_BLOCKS`]).
    edges: Vec<Edges>,
    grid: Grid,
}

impl Bins {
    /// Sorts every triangle of `r` into the bands of `grid` that its bounds on `screen` meet.
    pub(crate) fn new(r: &Renderer, screen: &Screen, grid: &Grid) -> Self {
        let s = grid.s;
        let farthest = |a: usize, b: usize| {
            (a as f64 - grid.half)
                .abs()
                .max((b as f64 - grid.half).abs())
        };
        let reach = (
            farthest(grid.x0, grid.x0 + grid.width),
            farthest(grid.y0, grid.y0 + grid.height),
        );
        let projector = Projector::new(screen, reach);
        let band_samples = grid.band_rows * s;
        let bands = grid.height.div_ceil(grid.band_rows);
        // Each triangle's sample rectangle (region-relative) and, for a wide one, its edges
        // (an index into `edges`), then a counting sort by band.
        let mut rects: Vec<(u32, [u32; 2], [u32; 2], u32)> = Vec::with_capacity(r.rt.len());
        let mut counts = vec![0usize; bands + 1];
        let mut edges = Vec::new();
        for slot in 0..r.rt.len() as u32 {
            let b = projector.bounds(r, slot);
            let (x, y) = (b.x(), b.y());
            let Some(cols) = grid.samples_in((x[0], x[1]), grid.x0 * s, grid.width * s) else {
                continue;
            };
            let Some(rows) = grid.samples_in((y[0], y[1]), grid.y0 * s, grid.height * s) else {
                continue;
            };
            for band in rows[0] as usize / band_samples..=rows[1] as usize / band_samples {
                counts[band + 1] += 1;
            }
            let mut edge = NO_EDGES;
            if cols[1] / LANES_X as u32 >= cols[0] / LANES_X as u32 + EDGES_FROM_BLOCKS {
                if let Some(e) = Edges::of(r, &projector, slot) {
                    edge = edges.len() as u32;
                    edges.push(e);
                }
            }
            rects.push((slot, cols, rows, edge));
        }
        for b in 0..bands {
            counts[b + 1] += counts[b];
        }
        let starts = counts.clone();
        let mut next = counts;
        let mut entries = vec![
            Entry {
                slot: 0,
                cols: [0, 0],
                rows: [0, 0],
                edges: NO_EDGES,
            };
            starts[bands]
        ];
        for (slot, cols, rows, edges) in rects {
            for band in rows[0] as usize / band_samples..=rows[1] as usize / band_samples {
                let first = (band * band_samples) as u32;
                let last = first + band_samples as u32 - 1;
                entries[next[band]] = Entry {
                    slot,
                    cols,
                    rows: [rows[0].max(first) - first, rows[1].min(last) - first],
                    edges,
                };
                next[band] += 1;
            }
        }
        Self {
            starts,
            entries,
            edges,
            grid: *grid,
        }
    }

    /// Every triangle of `r` in every band, over all of it: each sample is tested against
    /// every triangle (the definition the bounds must not change).
    #[cfg(test)]
    pub(crate) fn everywhere(r: &Renderer, grid: &Grid) -> Self {
        let band_samples = (grid.band_rows * grid.s) as u32;
        let bands = grid.height.div_ceil(grid.band_rows);
        let last_col = (grid.width * grid.s).max(1) as u32 - 1;
        let mut starts = vec![0];
        let mut entries = Vec::new();
        for b in 0..bands as u32 {
            let rows = (grid.height * grid.s) as u32 - b * band_samples;
            for slot in 0..r.rt.len() as u32 {
                entries.push(Entry {
                    slot,
                    cols: [0, last_col],
                    rows: [0, rows.min(band_samples) - 1],
                    edges: NO_EDGES,
                });
            }
            starts.push(entries.len());
        }
        Self {
            starts,
            entries,
            edges: Vec::new(),
            grid: *grid,
        }
    }

    /// Band `b`: its entries (rows relative to the band's first sample row) and what
    /// narrows them ([`Band`]).
    pub(crate) fn band(&self, b: usize) -> Band<'_> {
        Band {
            entries: &self.entries[self.starts[b]..self.starts[b + 1]],
            edges: &self.edges,
            grid: self.grid,
            first_row: self.grid.y0 * self.grid.s + b * self.grid.band_rows * self.grid.s,
        }
    }
}

/// One band of [`Bins`].
#[derive(Clone, Copy)]
pub(crate) struct Band<'a> {
    entries: &'a [Entry],
    edges: &'a [Edges],
    grid: Grid,
    /// The window's sample row of the band's first row.
    first_row: usize,
}

impl Band<'_> {
    /// The sample columns of entry `e` (region-relative, inclusive) in the band's sample rows
    /// `rows` (band-relative, inclusive): its bounds' columns, narrowed by its edges where it
    /// has them.
    #[inline]
    fn columns(&self, e: &Entry, rows: (usize, usize)) -> Option<[u32; 2]> {
        let Some(edges) = self.edges.get(e.edges as usize) else {
            return Some(e.cols);
        };
        let g = &self.grid;
        let y = |r: usize| (self.first_row + r) as f64 / g.s as f64 + 0.5 / g.s as f64 - g.half;
        let (lo, hi) = edges.x_range(y(rows.0), y(rows.1))?;
        let [a, b] = g.samples_in((lo as f32, hi as f32), g.x0 * g.s, g.width * g.s)?;
        let (a, b) = (a.max(e.cols[0]), b.min(e.cols[1]));
        (a <= b).then_some([a, b])
    }
}

/// A band's packets: `blocks_x` × `blocks_y` packets of 4 × 4 samples in row-major order, each
/// built (by `packet_of(bx, by)`) and traced only where some entry's samples fall in it.
/// `None` for a packet no triangle reaches (all its samples miss).
pub(crate) fn trace_band(
    r: &Renderer,
    band: Band<'_>,
    (blocks_x, blocks_y): (usize, usize),
    packet_of: impl Fn(usize, usize) -> Packet,
) -> Vec<Option<(Packet, Closest)>> {
    let mut blocks = reached_blocks(band, (blocks_x, blocks_y), packet_of);
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = Avx2::detect() {
        // SAFETY: the token proves the CPU has AVX2, all the twin enables.
        unsafe { intersect_entries_avx2(avx2, r, band, blocks_x, &mut blocks) };
        return blocks;
    }
    intersect_entries::<glam::Vec4>((), r, band, blocks_x, &mut blocks);
    blocks
}

/// Calls `f(bx, by, rows)` for every packet `(bx, by)` entry `e` reaches, with the packet's
/// sample rows `rows` (0 … 3) that the entry covers.
#[inline(always)]
fn each_block(band: &Band<'_>, e: &Entry, mut f: impl FnMut(usize, usize, (usize, usize))) {
    let (r0, r1) = (e.rows[0] as usize, e.rows[1] as usize);
    for by in r0 / LANES_Y..=r1 / LANES_Y {
        let top = by * LANES_Y;
        let rows = (r0.max(top), r1.min(top + LANES_Y - 1));
        let Some(cols) = band.columns(e, rows) else {
            continue;
        };
        for bx in cols[0] as usize / LANES_X..=cols[1] as usize / LANES_X {
            f(bx, by, (rows.0 - top, rows.1 - top));
        }
    }
}

/// The band's packets that some entry reaches, built, with no hits yet.
fn reached_blocks(
    band: Band<'_>,
    (blocks_x, blocks_y): (usize, usize),
    packet_of: impl Fn(usize, usize) -> Packet,
) -> Vec<Option<(Packet, Closest)>> {
    let mut blocks: Vec<Option<(Packet, Closest)>> = Vec::new();
    blocks.resize_with(blocks_x * blocks_y, || None);
    for e in band.entries {
        each_block(&band, e, |bx, by, _| {
            let b = &mut blocks[by * blocks_x + bx];
            if b.is_none() {
                let p = packet_of(bx, by);
                let c = Closest::new(&p);
                *b = Some((p, c));
            }
        });
    }
    blocks
}

/// [`intersect_entries`] compiled for AVX2, with eight-lane groups.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn intersect_entries_avx2(
    avx2: Avx2,
    r: &Renderer,
    band: Band<'_>,
    blocks_x: usize,
    blocks: &mut [Option<(Packet, Closest)>],
) {
    intersect_entries::<F8>(avx2, r, band, blocks_x, blocks)
}

/// Each entry's triangle against the sample rows it may hit of every packet it reaches.
#[inline(always)]
fn intersect_entries<V: Lanes>(
    isa: V::Token,
    r: &Renderer,
    band: Band<'_>,
    blocks_x: usize,
    blocks: &mut [Option<(Packet, Closest)>],
) {
    for e in band.entries {
        each_block(&band, e, |bx, by, rows| {
            if let Some((p, hits)) = &mut blocks[by * blocks_x + bx] {
                packet::intersect_rows::<V>(
                    isa,
                    r,
                    e.slot as usize,
                    p,
                    f32::NEG_INFINITY,
                    rows,
                    hits,
                );
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::super::{light_direction, Frame, Hit, RenderSettings};
    use super::*;
    use crate::camera::{view_directions, Camera, Projection};
    use crate::scene::Bounds;

    /// The four-lane kernel (portable builds) and the eight-lane one (AVX2) skip the same
    /// rows and give every sample the same hit.
    #[test]
    fn four_and_eight_lane_groups_give_the_same_hits() {
        #[cfg(target_arch = "x86_64")]
        if Avx2::detect().is_none() {
            eprintln!("notice: no AVX2 here; only the four-lane kernel runs");
            return;
        }
        let model = crate::procedural::icosphere(4);
        let r = Renderer::new(&model).unwrap();
        let settings = RenderSettings::default();
        let mut compared = 0;
        for view in view_directions().iter().step_by(5) {
            let cam = Camera::new(
                &Bounds::of_model(&model),
                *view,
                2.5,
                &Projection::default(),
            )
            .unwrap();
            let ctx = Frame::new(
                &cam,
                &settings,
                light_direction(&settings, &cam).unwrap(),
                0,
            );
            let grid = Grid {
                s: 2,
                x0: 0,
                y0: 0,
                width: cam.window,
                height: cam.window,
                half: ctx.half,
                band_rows: 8,
            };
            let bins = Bins::new(&r, &ctx.screen(), &grid);
            let dims = ((cam.window * 2).div_ceil(4), 4);
            for b in 0..cam.window.div_ceil(8) {
                let packet_of = |bx: usize, by: usize| {
                    let mut p = Packet::empty(ctx.origin);
                    for lane in 0..packet::LANES {
                        let (c, r) = (bx * 4 + lane % 4, b * 16 + by * 4 + lane / 4);
                        let at = |i: usize| (i as f64 + 0.5) / 2.0 - ctx.half;
                        p.set(lane, ctx.direction(at(c), at(r)));
                    }
                    p
                };
                let mut four = reached_blocks(bins.band(b), dims, packet_of);
                let mut eight = reached_blocks(bins.band(b), dims, packet_of);
                intersect_entries::<glam::Vec4>((), &r, bins.band(b), dims.0, &mut four);
                // Without AVX2 the eight-lane kernel cannot run: four lanes on both sides.
                #[cfg(target_arch = "x86_64")]
                let eight_lanes = Avx2::detect()
                    .map(|avx2| intersect_entries::<F8>(avx2, &r, bins.band(b), dims.0, &mut eight))
                    .is_some();
                #[cfg(not(target_arch = "x86_64"))]
                let eight_lanes = false;
                if !eight_lanes {
                    intersect_entries::<glam::Vec4>((), &r, bins.band(b), dims.0, &mut eight);
                }
                for (a, b) in four.iter().zip(&eight) {
                    let (mut ha, mut hb) = ([Hit::MISS; packet::LANES], [Hit::MISS; packet::LANES]);
                    if let (Some((_, a)), Some((_, b))) = (a, b) {
                        a.write(&mut ha);
                        b.write(&mut hb);
                        compared += ha.iter().filter(|h| h.slot != u32::MAX).count();
                    }
                    assert_eq!(ha, hb);
                }
            }
        }
        assert!(compared > 10_000, "{compared}");
    }
}
