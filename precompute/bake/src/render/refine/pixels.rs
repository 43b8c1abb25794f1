//! Tracing and shading the points of edge pixels for one model ([`Renderer::render_pixels`]),
//! and the packet step every model of a chain's stages shares (`shade_packet`).

use rayon::prelude::*;

use super::points::PixelPoints;
use super::stopping::check_samples;
use super::PixelKey;
use crate::camera::Camera;
use crate::render::{
    light_direction, packet, Frame, Hit, Render, RenderError, RenderSettings, Renderer,
};

/// Edge pixels per rayon task.
pub(super) const PIXELS_PER_TASK: usize = 16;

/// Samples of one pixel traced over a range of sample indices: their sum and hit count.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PixelSamples {
    pub(super) sum: f64,
    /// Hits (a whole number), or an exact pixel's coverage (module `exact`, with no points).
    pub(super) hits: f64,
}

impl PixelSamples {
    #[inline]
    pub(super) fn add(&mut self, value: f32, hit: bool) {
        self.sum += f64::from(value);
        self.hits += f64::from(u8::from(hit));
    }

    /// An exact pixel's `(value, coverage)`, read back by [`Self::estimate`] with no points.
    pub(super) fn exact((value, coverage): (f64, f64)) -> Self {
        Self {
            sum: value,
            hits: coverage,
        }
    }
}

impl PixelSamples {
    /// The box-filtered (value, coverage) over `count` points.
    pub(super) fn estimate(&self, count: u32) -> (f32, f32) {
        let inv = 1.0 / f64::from(count.max(1));
        ((self.sum * inv) as f32, (self.hits * inv) as f32)
    }
}

impl Renderer {
    /// Renders the window pixels `pixels` (indices `j · N + i`) with the first `samples` points
    /// of the per-pixel scrambled sequence (as [`refine_chain`](super::refine_chain) does, without its first stage)
    /// and writes their box-filtered value and coverage into `render` (a base render of the
    /// same camera). Returns the rays traced. `render.span` keeps the base measurement.
    pub fn render_pixels(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        key: PixelKey,
        samples: u32,
        pixels: &[u32],
        render: &mut Render,
    ) -> Result<u64, RenderError> {
        check_samples(samples)?;
        let ctx = self.frame(camera, settings, render, pixels)?;
        let traced = self.sample_pixels(&ctx, key, 0..samples, pixels);
        for (&p, t) in pixels.iter().zip(&traced) {
            let (value, coverage) = t.estimate(samples);
            render.value.data_mut()[p as usize] = value;
            render.coverage.data_mut()[p as usize] = coverage;
        }
        Ok(pixels.len() as u64 * u64::from(samples))
    }

    /// The frame constants for refining `pixels` of `render`, after checking they fit.
    pub(super) fn frame(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        render: &Render,
        pixels: &[u32],
    ) -> Result<Frame, RenderError> {
        let n = camera.window;
        if render.value.width() != n || render.value.height() != n || render.coverage.len() != n * n
        {
            return Err(RenderError::RenderSizeMismatch {
                width: render.value.width(),
                height: render.value.height(),
                window: n,
            });
        }
        self.frame_at(camera, settings, pixels)
    }

    /// The frame constants for refining `pixels` of `camera`'s window, after checking they lie
    /// in it.
    pub(super) fn frame_at(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        pixels: &[u32],
    ) -> Result<Frame, RenderError> {
        settings.validate()?;
        let n = camera.window;
        if let Some(&p) = pixels.iter().find(|&&p| p as usize >= n * n) {
            return Err(RenderError::PixelOutsideWindow {
                pixel: p,
                window: n,
            });
        }
        Ok(Frame::new(
            camera,
            settings,
            light_direction(settings, camera)?,
            0,
        ))
    }

    /// Traces samples `range` of every pixel of `pixels`, in parallel over pixels.
    pub(super) fn sample_pixels(
        &self,
        ctx: &Frame,
        key: PixelKey,
        range: std::ops::Range<u32>,
        pixels: &[u32],
    ) -> Vec<PixelSamples> {
        let n = ctx.window.max(1);
        let mut sums = vec![PixelSamples::default(); pixels.len()];
        pixels
            .par_chunks(PIXELS_PER_TASK)
            .zip(sums.par_chunks_mut(PIXELS_PER_TASK))
            // One candidate buffer per rayon worker, reused from pixel to pixel.
            .for_each_init(Vec::new, |candidates, (chunk, out)| {
                for (&p, slot) in chunk.iter().zip(out.iter_mut()) {
                    let (i, j) = (p as usize % n, p as usize / n);
                    *slot = self.pixel(ctx, key, range.clone(), (i, j), candidates);
                }
            });
        sums
    }

    /// Samples `range` of pixel `(i, j)`: the scrambled sequence points, traced in packets;
    /// `candidates` is scratch for the pixel's triangles.
    pub(super) fn pixel(
        &self,
        ctx: &Frame,
        key: PixelKey,
        range: std::ops::Range<u32>,
        (i, j): (usize, usize),
        candidates: &mut Vec<packet::Candidate>,
    ) -> PixelSamples {
        let points = PixelPoints::new(ctx, key, (i, j));
        // Every point of the pixel lies in its square: the triangles that square's frustum may
        // reach are gathered once, and each packet tests only them (the same hits as a
        // traversal per packet, without repeating the traversal 32 times).
        let gathered =
            packet::pixel_triangles(self, &ctx.pixel_frustum(points.px, points.py), candidates);
        let mut acc = PixelSamples::default();
        let mut out = [Hit::MISS; packet::LANES];
        let mut k = range.start;
        while k < range.end {
            let lanes = ((range.end - k) as usize).min(packet::LANES);
            let rays = points.packet(ctx, k, lanes);
            self.shade_packet(
                ctx,
                (candidates, &packet::ScreenBounds::ALL),
                gathered,
                &rays,
                lanes,
                &mut out,
                |_, v, hit| acc.add(v, hit),
            );
            k += lanes as u32;
        }
        acc
    }

    /// Traces the packet `rays` (its first `lanes` lanes) against this model's pixel
    /// candidates (the BVH where `gathered` is false) and shades each lane: `f(lane, value,
    /// hit)`, in lane order, so sums over it are in sample order whatever the grouping.
    /// `within`: an image rectangle holding the packet's rays ([`packet::trace_candidates`]).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(super) fn shade_packet(
        &self,
        ctx: &Frame,
        (candidates, within): (&[packet::Candidate], &packet::ScreenBounds),
        gathered: bool,
        rays: &packet::Packet,
        lanes: usize,
        out: &mut [Hit; packet::LANES],
        mut f: impl FnMut(usize, f32, bool),
    ) {
        if gathered {
            packet::trace_candidates(self, candidates, within, rays, out);
        } else {
            packet::trace(self, rays, out);
        }
        for (lane, h) in out.iter().take(lanes).enumerate() {
            if h.slot != u32::MAX {
                f(lane, self.shade(ctx, h, rays.dir(lane)), true);
            } else {
                f(lane, ctx.settings.background, false);
            }
        }
    }
}
