//! One band of pixel rows: its samples traced in packets and box-filtered into pixels.

use glam::Vec3A;

use super::{packet, raster, Frame, Hit, Renderer};

impl Renderer {
    /// A band of pixel rows starting at window row `j0`: its `rows·s` sample rows are traced in
    /// packets of 4 × 4 neighbouring samples, by the traversal or, given the band of the
    /// region's bins, by them ([`raster::trace_band`]).
    pub(super) fn render_band(
        &self,
        ctx: &Frame,
        j0: usize,
        width: usize,
        out_band: BandOut<'_>,
        bins: Option<raster::Band<'_>>,
    ) -> u64 {
        let s = ctx.s;
        let rows = out_band.value.len() / width;
        let inv_s = 1.0 / s as f64;
        let sample_cols = width * s;
        let sample_rows = rows * s;
        // The direction of sample (column c, row r) of the band is `right·x − up·y + forward`
        // (SPEC §1): the two products per column and per row, each the same `f32` operation
        // as per sample. Sample row r is pixel row j0 + r / s, sub-row r % s; its image y is
        // j + (b' + 0.5)/s − N/2, and likewise x.
        let xs: Vec<Vec3A> = (0..sample_cols)
            .map(|c| {
                let x = (ctx.x0 * s + c) as f64 * inv_s + 0.5 * inv_s - ctx.half;
                ctx.right * x as f32
            })
            .collect();
        let ys: Vec<Vec3A> = (0..sample_rows)
            .map(|r| {
                let y = (j0 * s + r) as f64 * inv_s + 0.5 * inv_s - ctx.half;
                ctx.up * y as f32
            })
            .collect();
        // The packet of block (bx, by): samples 4·bx … and rows 4·by … of the band.
        let packet_of = |bx: usize, by: usize| {
            let (sx, sy) = (bx * packet::LANES_X, by * packet::LANES_Y);
            let rows_here = (sample_rows - sy).min(packet::LANES_Y);
            let cols_here = (sample_cols - sx).min(packet::LANES_X);
            let mut rays = packet::Packet::empty(ctx.origin);
            for b in 0..rows_here {
                for a in 0..cols_here {
                    let d = xs[sx + a] - ys[sy + b] + ctx.forward;
                    rays.set(b * packet::LANES_X + a, d);
                }
            }
            rays
        };
        let blocks_x = sample_cols.div_ceil(packet::LANES_X);
        let blocks_y = sample_rows.div_ceil(packet::LANES_Y);
        let binned = bins.map(|b| raster::trace_band(self, b, (blocks_x, blocks_y), packet_of));
        let inv = 1.0 / (s * s) as f32;
        let mut hits = 0u64;
        let mut write = |p: usize, (v, h, lo, hi): (f32, u32, f32, f32)| {
            out_band.value[p] = v * inv;
            out_band.coverage[p] = h as f32 * inv;
            out_band.span[p] = hi - lo;
            hits += u64::from(h);
        };
        let mut out = [Hit::MISS; packet::LANES];
        let mut values = [0.0f32; packet::LANES];
        // Where s divides the packet's sides every packet holds whole pixels (the band's
        // sample rows and columns are multiples of s): each pixel is summed from the packet
        // right away, and a packet whose samples all miss gives each of its pixels the sum of
        // s² background samples, computed once. Otherwise the samples are kept and summed
        // after.
        let whole = packet::LANES_X.is_multiple_of(s) && packet::LANES_Y.is_multiple_of(s);
        let background = ctx.settings.background;
        let missed = pixel_sum(std::iter::repeat_n((background, false), s * s));
        let mut samples = if whole {
            Vec::new()
        } else {
            vec![(0.0f32, false); sample_cols * sample_rows]
        };
        for by in 0..blocks_y {
            let sy = by * packet::LANES_Y;
            let rows_here = (sample_rows - sy).min(packet::LANES_Y);
            for bx in 0..blocks_x {
                let sx = bx * packet::LANES_X;
                let cols_here = (sample_cols - sx).min(packet::LANES_X);
                // The packet's hits (a packet no bin reaches has none, and no rays).
                let traced;
                let rays = match &binned {
                    Some(blocks) => match &blocks[by * blocks_x + bx] {
                        Some((rays, closest)) => {
                            closest.write(&mut out);
                            Some(rays)
                        }
                        None => {
                            out = [Hit::MISS; packet::LANES];
                            None
                        }
                    },
                    None => {
                        traced = packet_of(bx, by);
                        packet::trace(self, &traced, &mut out);
                        Some(&traced)
                    }
                };
                if whole && out.iter().all(|h| h.slot == u32::MAX) {
                    for pb in (0..rows_here).step_by(s) {
                        for pa in (0..cols_here).step_by(s) {
                            write(((sy + pb) / s) * width + (sx + pa) / s, missed);
                        }
                    }
                    continue;
                }
                for b in 0..rows_here {
                    for a in 0..cols_here {
                        let lane = b * packet::LANES_X + a;
                        let h = &out[lane];
                        values[lane] = match rays {
                            Some(rays) if h.slot != u32::MAX => self.shade(ctx, h, rays.dir(lane)),
                            _ => background,
                        };
                    }
                }
                if whole {
                    for pb in (0..rows_here).step_by(s) {
                        for pa in (0..cols_here).step_by(s) {
                            let lanes = (pb..pb + s)
                                .flat_map(|b| (pa..pa + s).map(move |a| b * packet::LANES_X + a));
                            let pixel =
                                pixel_sum(lanes.map(|l| (values[l], out[l].slot != u32::MAX)));
                            write(((sy + pb) / s) * width + (sx + pa) / s, pixel);
                        }
                    }
                } else {
                    for b in 0..rows_here {
                        for a in 0..cols_here {
                            let lane = b * packet::LANES_X + a;
                            samples[(sy + b) * sample_cols + sx + a] =
                                (values[lane], out[lane].slot != u32::MAX);
                        }
                    }
                }
            }
        }
        if !whole {
            let samples = &samples;
            for pr in 0..rows {
                for pc in 0..width {
                    let row = |b: usize| (pr * s + b) * sample_cols + pc * s;
                    let pixel =
                        pixel_sum((0..s).flat_map(|b| (0..s).map(move |a| samples[row(b) + a])));
                    write(pr * width + pc, pixel);
                }
            }
        }
        hits
    }
}

/// A pixel's samples `(value, hit)` in their order (sub-row, then sub-column): the sum of the
/// values, the hit count, and the smallest and largest value (`<`/`>`, which give `f32::min`'s
/// and `max`'s values on non-NaN inputs and also skip a NaN).
#[inline(always)]
pub(super) fn pixel_sum(samples: impl Iterator<Item = (f32, bool)>) -> (f32, u32, f32, f32) {
    let (mut v, mut h) = (0.0f32, 0u32);
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for (x, hit) in samples {
        v += x;
        lo = if x < lo { x } else { lo };
        hi = if x > hi { x } else { hi };
        h += u32::from(hit);
    }
    (v, h, lo, hi)
}

/// The output rows of one band.
pub(super) struct BandOut<'a> {
    pub(super) value: &'a mut [f32],
    pub(super) coverage: &'a mut [f32],
    pub(super) span: &'a mut [f32],
}
