//! Primary visibility by binning, for the base render of a window much larger than the model's
//! triangle count: each triangle is sorted into the bands of rows its image-plane bounds meet
//! (the binning of a sort-middle rasteriser; Molnar et al. 1994, "A sorting classification of
//! parallel rendering") and tested, with the traversal's own ray–triangle test
//! ([`packet::intersect_rows`]), against just the 4 × 4 sample packets inside those bounds. A
//! BVH traversal per packet visits some 20 to 40 nodes; here a packet meets only the few
//! triangles whose bounds hold one of its samples, and a packet no triangle reaches is not
//! built at all.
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
use super::packet::{self, Closest, Packet, Projector, Screen, LANES_X, LANES_Y};
use super::Renderer;

/// A triangle's part of one band: its slot and the samples its bounds may hold, as inclusive
/// ranges of the region's sample columns and the band's sample rows.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Entry {
    slot: u32,
    cols: [u32; 2],
    rows: [u32; 2],
}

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

/// Triangles sorted into the bands of a region, each band's in slot order.
pub(crate) struct Bins {
    /// Band `b`'s entries are `entries[starts[b]..starts[b + 1]]`.
    starts: Vec<usize>,
    entries: Vec<Entry>,
}

impl Bins {
    /// Sorts every triangle of `r` into the bands of `grid` that its bounds on `screen` meet.
    pub(crate) fn new(r: &Renderer, screen: &Screen, grid: &Grid) -> Self {
        let s = grid.s;
        let edge = |a: usize, b: usize| {
            (a as f64 - grid.half)
                .abs()
                .max((b as f64 - grid.half).abs())
        };
        let reach = (
            edge(grid.x0, grid.x0 + grid.width),
            edge(grid.y0, grid.y0 + grid.height),
        );
        let projector = Projector::new(screen, reach);
        let band_samples = grid.band_rows * s;
        let bands = grid.height.div_ceil(grid.band_rows);
        // Each triangle's sample rectangle (region-relative), then a counting sort by band.
        let mut rects: Vec<(u32, [u32; 2], [u32; 2])> = Vec::with_capacity(r.rt.len());
        let mut counts = vec![0usize; bands + 1];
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
            rects.push((slot, cols, rows));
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
            };
            starts[bands]
        ];
        for (slot, cols, rows) in rects {
            for band in rows[0] as usize / band_samples..=rows[1] as usize / band_samples {
                let first = (band * band_samples) as u32;
                let last = first + band_samples as u32 - 1;
                entries[next[band]] = Entry {
                    slot,
                    cols,
                    rows: [rows[0].max(first) - first, rows[1].min(last) - first],
                };
                next[band] += 1;
            }
        }
        Self { starts, entries }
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
                });
            }
            starts.push(entries.len());
        }
        Self { starts, entries }
    }

    /// The entries of band `b` (rows relative to the band's first sample row).
    pub(crate) fn band(&self, b: usize) -> &[Entry] {
        &self.entries[self.starts[b]..self.starts[b + 1]]
    }
}

/// A band's packets: `blocks_x` × `blocks_y` packets of 4 × 4 samples in row-major order, each
/// built (by `packet_of(bx, by)`) and traced only where some entry's samples fall in it.
/// `None` for a packet no triangle reaches (all its samples miss).
pub(crate) fn trace_band(
    r: &Renderer,
    entries: &[Entry],
    (blocks_x, blocks_y): (usize, usize),
    packet_of: impl Fn(usize, usize) -> Packet,
) -> Vec<Option<(Packet, Closest)>> {
    let mut blocks = reached_blocks(entries, (blocks_x, blocks_y), packet_of);
    if packet::avx2() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 is available (checked at run time).
        unsafe {
            intersect_entries_avx2(r, entries, blocks_x, &mut blocks)
        }
    } else {
        intersect_entries::<glam::Vec4>(r, entries, blocks_x, &mut blocks)
    }
    blocks
}

/// The band's packets that some entry reaches, built, with no hits yet.
fn reached_blocks(
    entries: &[Entry],
    (blocks_x, blocks_y): (usize, usize),
    packet_of: impl Fn(usize, usize) -> Packet,
) -> Vec<Option<(Packet, Closest)>> {
    let mut blocks: Vec<Option<(Packet, Closest)>> = Vec::new();
    blocks.resize_with(blocks_x * blocks_y, || None);
    for e in entries {
        for by in e.rows[0] as usize / LANES_Y..=e.rows[1] as usize / LANES_Y {
            for bx in e.cols[0] as usize / LANES_X..=e.cols[1] as usize / LANES_X {
                let b = &mut blocks[by * blocks_x + bx];
                if b.is_none() {
                    let p = packet_of(bx, by);
                    let c = Closest::new(&p);
                    *b = Some((p, c));
                }
            }
        }
    }
    blocks
}

/// [`intersect_entries`] compiled for AVX2, with eight-lane groups.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn intersect_entries_avx2(
    r: &Renderer,
    entries: &[Entry],
    blocks_x: usize,
    blocks: &mut [Option<(Packet, Closest)>],
) {
    intersect_entries::<super::lanes::F8>(r, entries, blocks_x, blocks)
}

/// Each entry's triangle against the sample rows it may hit of every packet it reaches.
#[inline(always)]
fn intersect_entries<V: Lanes>(
    r: &Renderer,
    entries: &[Entry],
    blocks_x: usize,
    blocks: &mut [Option<(Packet, Closest)>],
) {
    for e in entries {
        let (r0, r1) = (e.rows[0] as usize, e.rows[1] as usize);
        for by in r0 / LANES_Y..=r1 / LANES_Y {
            let top = by * LANES_Y;
            let rows = (r0.max(top) - top, r1.min(top + LANES_Y - 1) - top);
            for bx in e.cols[0] as usize / LANES_X..=e.cols[1] as usize / LANES_X {
                if let Some((p, hits)) = &mut blocks[by * blocks_x + bx] {
                    packet::intersect_rows::<V>(
                        r,
                        e.slot as usize,
                        p,
                        f32::NEG_INFINITY,
                        rows,
                        hits,
                    );
                }
            }
        }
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
        if !packet::avx2() {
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
                intersect_entries::<glam::Vec4>(&r, bins.band(b), dims.0, &mut four);
                #[cfg(target_arch = "x86_64")]
                intersect_entries::<super::super::lanes::F8>(&r, bins.band(b), dims.0, &mut eight);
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
