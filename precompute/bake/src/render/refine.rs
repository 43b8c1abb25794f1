//! Converged box filtering of a chain's renders (SPEC §1, "Sampling").
//!
//! The faceting signal is the *difference* of two renders, so a sampler's error that does not
//! cancel between them is read as faceting: a silhouette that moves by 0.02 px flips whole
//! columns of a regular `s × s` grid and shows as a high-contrast line. A pixel's value must be
//! the average over its square, as converged MSAA/TAA shows it.
//!
//! SPEC §1 gives a rule that converges and allows any other that converges as well at no more
//! cost. This module's rule (version [`REFINEMENT_RULE`] in table headers) keeps SPEC's base and
//! its edge test, and makes the refinement progressive and per (reference, LOD) pair:
//!
//! 1. *Base*: the `s × s` grid of [`Renderer::render`], the same for every model.
//! 2. *Edge pixels* ([`edge_pixels`]): where, in the render of the reference or of any LOD, the
//!    base samples disagree on hit/miss or their values span more than [`EDGE_SPAN`]; then also
//!    their 8 neighbours. (SPEC's third test, reference and LOD pixel values differing by more
//!    than 0.025, is left to step 3: a difference that is smooth over a pixel is already
//!    measured by the base grid, and the discontinuities it would catch lie next to a pixel
//!    the first two tests flag.)
//! 3. *Refinement* ([`refine_chain`]): every edge pixel is rendered again for every model with
//!    the first `S_edge / 8` points of a per-pixel digitally shifted Sobol' (0, 2)-sequence
//!    (Sobol' 1967; every power-of-two prefix is a (0, m, 2)-net, like the Hammersley set SPEC
//!    names), the shift a hash of (view, camera distance, pixel) ([`PixelKey`]); where an LOD's
//!    difference to the reference is still discontinuous inside the pixel, that LOD and the
//!    reference double their points, up to `S_edge`, until the difference has converged (the
//!    stopping rule, [`EdgeSampling`]; with a tolerance of 0 they get all `S_edge` at once).
//!
//! The same points serve the reference and every LOD, whatever the thread count.
//! `docs/rendering.md` has the convergence curves and the cost.

use rayon::prelude::*;

use super::{light_direction, packet, Frame, Hit, Render, RenderError, RenderSettings, Renderer};
use crate::camera::Camera;

/// Default `S_edge`: samples of each refined edge pixel. SPEC §1 suggests 256; with it, doubling
/// changed a cell of the demo's preview table by 0.066 (limit 0.05), with 512 by 0.039, and the
/// bunny's by 0.020 and 0.011 (limit 0.02) (`tests/tests/convergence.rs`, `docs/rendering.md`).
pub const DEFAULT_EDGE_SAMPLES: u32 = 512;
/// Largest `S_edge` accepted.
pub const MAX_EDGE_SAMPLES: u32 = 4096;
/// Version of the edge rule recorded in table headers with the default stopping rule: 0 = no
/// refinement, 1 = SPEC §1's edge pixels refined progressively as [`refine_chain`] describes,
/// every discontinuous pair to all points (tolerance 0), 2 = the same with the stopping rule.
pub const REFINEMENT_RULE: u8 = facetlod_tables::REFINEMENT_CONVERGED;
/// Edge rule: a pixel whose base sample values span more than this is an edge pixel (SPEC §1).
pub const EDGE_SPAN: f32 = 0.05;
/// Second stage of the refinement: an (LOD, reference) pair goes on to all `S_edge` points in
/// a pixel where their per-sample differences span more than this (SPEC §1 uses the same
/// 0.025 for pixel differences in its rule).
pub const EDGE_DIFFERENCE: f32 = 0.025;
/// Default tolerance of the stopping rule ([`EdgeSampling::tolerance`]): a (reference, LOD)
/// pair whose difference is discontinuous in a pixel stops doubling its points once the standard
/// error of its mean difference, estimated from 8 blocks of its points, is at most this
/// (in units of `v`, scaled down for small objects by [`EdgeSampling::tolerance_at`]).
pub const DEFAULT_EDGE_TOLERANCE: f64 = 0.008;
/// Largest stopping tolerance accepted.
pub const MAX_EDGE_TOLERANCE: f64 = 1.0;
/// Projected radius (pixels) from which the stopping rule uses all of its tolerance.
pub const CONVERGED_RADIUS_PX: f64 = 180.0;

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
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The base-2 radical inverse φ₂(k): k's bits mirrored about the binary point.
pub fn radical_inverse(k: u32) -> f64 {
    f64::from(k.reverse_bits()) / 4_294_967_296.0
}

/// The edge pixels of one view of a chain (step 2 of the module docs), as sorted indices
/// `j · N + i` into the window. `renders[0]` is the reference, the rest its LODs (a model
/// listed twice does no harm); all have the window's size.
pub fn edge_pixels(renders: &[&Render]) -> Vec<u32> {
    let Some(first) = renders.first() else {
        return Vec::new();
    };
    let (w, h) = (first.value.width(), first.value.height());
    let n = w * h;
    if renders
        .iter()
        .any(|r| r.value.len() != n || r.coverage.len() != n || r.span.len() != n)
    {
        return Vec::new();
    }
    let mut seed = vec![false; n];
    for r in renders {
        seed_edges(r, &mut seed);
    }
    dilate_edges(&seed, w, h)
}

/// Marks in `seed` (one flag per pixel of `render`'s window, row-major) the pixels of `render`
/// that step 2's rule flags before the dilation: base samples that disagree on hit/miss or
/// whose values span more than [`EDGE_SPAN`]. Flags already set stay set, so one seed
/// gathers a chain's models one render at a time ([`dilate_edges`] then gives
/// [`edge_pixels`]). A seed of another size is left as it is.
pub fn seed_edges(render: &Render, seed: &mut [bool]) {
    let w = render.value.width();
    let n = seed.len();
    if render.coverage.len() != n || render.span.len() != n {
        return;
    }
    let (coverage, span) = (render.coverage.data(), render.span.data());
    seed.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(j, row)| {
            for (i, flag) in row.iter_mut().enumerate() {
                let p = j * w + i;
                let c = coverage[p];
                *flag |= (c > 0.0 && c < 1.0) || span[p] > EDGE_SPAN;
            }
        });
}

/// The pixels of a `w × h` seed ([`seed_edges`]) dilated by their 8 neighbours, as sorted
/// indices `j · w + i`: the edge pixels.
pub fn dilate_edges(seed: &[bool], w: usize, h: usize) -> Vec<u32> {
    let mut out = Vec::new();
    if seed.len() != w * h {
        return out;
    }
    for j in 0..h {
        let (j0, j1) = (j.saturating_sub(1), (j + 1).min(h - 1));
        for i in 0..w {
            let (i0, i1) = (i.saturating_sub(1), (i + 1).min(w - 1));
            let hit = (j0..=j1).any(|y| seed[y * w + i0..=y * w + i1].iter().any(|&f| f));
            if hit {
                out.push((j * w + i) as u32);
            }
        }
    }
    out
}

/// Statistics of one refinement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Refinement {
    /// Edge pixels found by the rule (per model, summed over views).
    pub pixels: u64,
    /// Of those, the pixels where the reference went on to all `S_edge` samples (the rest
    /// stopped at the first stage or at a later one; see [`refine_chain`]).
    pub full_pixels: u64,
    /// Rays traced by the refinement, summed over the models.
    pub rays: u64,
}

impl Refinement {
    /// Adds another refinement's counts.
    pub fn add(&mut self, other: Refinement) {
        self.pixels += other.pixels;
        self.full_pixels += other.full_pixels;
        self.rays += other.rays;
    }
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
static SOBOL_POINTS: [(u32, u32); MAX_EDGE_SAMPLES as usize] = {
    let mut t = [(0u32, 0u32); MAX_EDGE_SAMPLES as usize];
    let mut k = 0;
    while k < t.len() {
        t[k] = sobol_point(k as u32);
        k += 1;
    }
    t
};

/// [`sobol`]'s point `k`, from the generator matrices.
const fn sobol_point(k: u32) -> (u32, u32) {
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

/// Samples of one pixel traced over a range of sample indices: their sum and hit count.
#[derive(Clone, Copy, Debug, Default)]
struct PixelSamples {
    sum: f64,
    hits: u32,
}

impl Renderer {
    /// Renders the window pixels `pixels` (indices `j · N + i`) with the first `samples` points
    /// of the per-pixel scrambled sequence (as [`refine_chain`] does, without its first stage)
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
            let inv = 1.0 / f64::from(samples);
            render.value.data_mut()[p as usize] = (t.sum * inv) as f32;
            render.coverage.data_mut()[p as usize] = (f64::from(t.hits) * inv) as f32;
        }
        Ok(pixels.len() as u64 * u64::from(samples))
    }

    /// The frame constants for refining `pixels` of `render`, after checking they fit.
    fn frame(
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
    fn frame_at(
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
    fn sample_pixels(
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
    fn pixel(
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
    fn shade_packet(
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

/// The scrambled sequence's points of one pixel: its corner in image coordinates and its
/// digital shift.
struct PixelPoints {
    px: f64,
    py: f64,
    sx: u32,
    sy: u32,
}

impl PixelPoints {
    fn new(ctx: &Frame, key: PixelKey, (i, j): (usize, usize)) -> Self {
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
    fn cell(&self, k: u32, (bx, by): (u32, u32)) -> u32 {
        let (x, y) = sobol(k);
        let top = |v: u32, bits: u32| v.checked_shr(32 - bits).unwrap_or(0);
        top(x ^ self.sx, bx) | top(y ^ self.sy, by) << bx
    }

    /// The points `ks` as `(cell, k)` pairs ([`PixelPoints::cell`] of the cut `cells`) into
    /// `out`, sorted by cell, then point: a counting sort (stable, so each cell's points stay
    /// in increasing order), the order `sort_unstable` gives the pairs.
    fn by_cell(&self, ks: std::ops::Range<u32>, cells: (u32, u32), out: &mut Vec<(u32, u32)>) {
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
    fn cell_rect(&self, cell: u32, (bx, by): (u32, u32)) -> packet::ScreenBounds {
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
    fn packet_of(&self, ctx: &Frame, ks: &[u32]) -> packet::Packet {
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
    fn packet(&self, ctx: &Frame, k: u32, lanes: usize) -> packet::Packet {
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

impl PixelSamples {
    #[inline]
    fn add(&mut self, value: f32, hit: bool) {
        self.sum += f64::from(value);
        self.hits += u32::from(hit);
    }
}

fn check_samples(samples: u32) -> Result<(), RenderError> {
    if samples == 0 || samples > MAX_EDGE_SAMPLES {
        return Err(RenderError::EdgeSamplesOutOfRange {
            samples,
            max: MAX_EDGE_SAMPLES,
        });
    }
    Ok(())
}

impl EdgeSampling {
    /// Checks `S_edge` (1 to [`MAX_EDGE_SAMPLES`]) and the tolerance (finite, ≥ 0).
    fn check(&self) -> Result<(), RenderError> {
        check_samples(self.samples)?;
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(RenderError::EdgeToleranceOutOfRange(self.tolerance));
        }
        Ok(())
    }
}

/// Edge pixels per rayon task.
const PIXELS_PER_TASK: usize = 16;

/// Samples of the first refinement stage for `S_edge` samples: `S_edge / 8`, 1 to 128.
pub fn first_stage_samples(edge_samples: u32) -> u32 {
    (edge_samples / 8).clamp(1, 128).min(edge_samples)
}

/// Whether the first-stage samples of the reference `r` and an LOD `l` of one pixel show a
/// discontinuity of their difference: a sample where one hits and the other misses, or a
/// difference `v_ref − v_lod` whose values over the pixel's samples span more than
/// [`EDGE_DIFFERENCE`] (two different surfaces, a silhouette, a facet edge). A difference that
/// is smooth over the pixel is measured by the first stage's stratified points already.
fn difference_is_discontinuous(r: (&[f32], &[bool]), l: (&[f32], &[bool])) -> bool {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for ((rv, rh), (lv, lh)) in r.0.iter().zip(r.1).zip(l.0.iter().zip(l.1)) {
        if rh != lh {
            return true;
        }
        let d = rv - lv;
        lo = lo.min(d);
        hi = hi.max(d);
    }
    hi - lo > EDGE_DIFFERENCE
}

/// Refines one view of a chain in place (SPEC §1's converged box filter), `renderers[m]`
/// drawing `renders[m]`, index 0 the reference. `samples` (`S_edge`) 0 leaves the base renders.
///
/// Progressive, with the same points on both sides of every difference:
/// 1. the edge pixels ([`edge_pixels`]) are rendered for every model with the first
///    [`first_stage_samples`] points (64 of 512) of a per-pixel scrambled Sobol'
///    (0, 2)-sequence;
/// 2. where LOD m's difference to the reference is discontinuous within the pixel (a sample
///    where one hits and the other misses, or per-sample differences spanning more than
///    [`EDGE_DIFFERENCE`]), LOD m and the reference double their points, up to `S_edge`, until
///    the block standard error of the mean difference is within `sampling`'s tolerance
///    ([`EdgeSampling::tolerance_at`]; tolerance 0: all `S_edge` points at once). Where the
///    reference went on further for another LOD, m is compared with the reference's estimate
///    over m's own points ([`ChainRefinement::reference_patches`]).
///
/// The scramble is a digital shift (XOR of the points' bits with a hash of (view, camera
/// distance, pixel), [`PixelKey`]), which keeps every prefix a (0, m, 2)-net; it plays the
/// part of SPEC §1's Cranley–Patterson rotation.
pub fn refine_chain(
    renderers: &[&Renderer],
    renders: &mut [Render],
    camera: &Camera,
    settings: &RenderSettings,
    key: PixelKey,
    sampling: EdgeSampling,
) -> Result<ChainRefinement, RenderError> {
    let samples = sampling.samples;
    if samples == 0 || renders.is_empty() {
        return Ok(ChainRefinement::default());
    }
    sampling.check()?;
    if renderers.len() != renders.len() {
        return Err(RenderError::RendererCountMismatch {
            renderers: renderers.len(),
            renders: renders.len(),
        });
    }
    let mut pixels = {
        let refs: Vec<&Render> = renders.iter().collect();
        edge_pixels(&refs)
    };
    if pixels.is_empty() {
        return Ok(ChainRefinement::default());
    }
    // Every model's frame is the camera's (checked against each render); one serves all.
    let frames = renderers
        .iter()
        .zip(renders.iter())
        .map(|(r, render)| r.frame(camera, settings, render, &pixels))
        .collect::<Result<Vec<_>, _>>()?;
    let models = renders.len();
    let ChainSamples {
        total,
        count,
        reference_at,
    } = sample_chain(
        renderers,
        &frames[0],
        &mut pixels,
        key,
        sampling,
        camera,
        true,
    );
    let rays = count.iter().map(|&c| u64::from(c)).sum();
    // The reference's estimate over an LOD's points where the reference went on further for
    // another LOD: that LOD is compared with the same points as its own estimate.
    let mut patches = vec![Vec::new(); models];
    for (m, patch) in patches.iter_mut().enumerate().skip(1) {
        for (q, &p) in pixels.iter().enumerate() {
            let (r, l) = (q * models, q * models + m);
            if count[r] > count[l] {
                let t = &reference_at[l];
                let inv = 1.0 / f64::from(count[l]);
                patch.push(Patch {
                    pixel: p,
                    value: (t.sum * inv) as f32,
                    coverage: (f64::from(t.hits) * inv) as f32,
                });
            }
        }
    }
    // Each model's estimate over its own points.
    for (q, &p) in pixels.iter().enumerate() {
        for (m, render) in renders.iter_mut().enumerate() {
            let i = q * models + m;
            let inv = 1.0 / f64::from(count[i].max(1));
            render.value.data_mut()[p as usize] = (total[i].sum * inv) as f32;
            render.coverage.data_mut()[p as usize] = (f64::from(total[i].hits) * inv) as f32;
        }
    }
    let full_pixels = (0..pixels.len())
        .filter(|&q| count[q * models] >= samples)
        .count();
    Ok(ChainRefinement {
        stats: Refinement {
            pixels: pixels.len() as u64,
            full_pixels: full_pixels as u64,
            rays,
        },
        reference_patches: patches,
    })
}

/// Every model's samples of the edge pixels `pixels` ([`refine_chain`]'s steps 1 and 2), which
/// it sorts tile by tile (row-major tiles, row-major pixels in each) so that consecutive pixels
/// share their tile's triangles ([`ChainScratch::tiles`]); each pixel's values do not depend on
/// the order. Indexed `q * models + m` for sorted pixel q and model m.
fn sample_chain(
    renderers: &[&Renderer],
    ctx: &Frame,
    pixels: &mut [u32],
    key: PixelKey,
    sampling: EdgeSampling,
    camera: &Camera,
    by_cells: bool,
) -> ChainSamples {
    let samples = sampling.samples;
    let models = renderers.len();
    let n = ctx.window.max(1);
    pixels.sort_unstable_by_key(|&p| (tile_of((p as usize % n, p as usize / n), n), p));
    let slots = pixels.len() * models;
    let mut total = vec![PixelSamples::default(); slots];
    let mut count = vec![0u32; slots];
    let mut reference_at = vec![PixelSamples::default(); slots];
    let chunk = PIXELS_PER_TASK * models;
    let stages = (
        first_stage_samples(samples),
        samples,
        sampling.tolerance_at(camera),
    );
    pixels
        .par_chunks(PIXELS_PER_TASK)
        .zip(total.par_chunks_mut(chunk))
        .zip(count.par_chunks_mut(chunk))
        .zip(reference_at.par_chunks_mut(chunk))
        // One scratch per rayon worker, reused from pixel to pixel.
        .for_each_init(
            || ChainScratch {
                by_cells,
                ..ChainScratch::new(models, samples)
            },
            |scratch, (((ps, t), c), r)| {
                let per_pixel = t
                    .chunks_mut(models)
                    .zip(c.chunks_mut(models))
                    .zip(r.chunks_mut(models));
                for (&p, ((total, count), reference_at)) in ps.iter().zip(per_pixel) {
                    let ij = (p as usize % n, p as usize / n);
                    let out = PixelOut {
                        total,
                        count,
                        reference_at,
                    };
                    chain_pixel(renderers, ctx, key, ij, stages, scratch, out);
                }
            },
        );
    ChainSamples {
        total,
        count,
        reference_at,
    }
}

/// What [`sample_chain`] measured, per (edge pixel, model) slot.
struct ChainSamples {
    /// The model's samples over its own points.
    total: Vec<PixelSamples>,
    /// Its points.
    count: Vec<u32>,
    /// The reference's samples over the model's points.
    reference_at: Vec<PixelSamples>,
}

impl PixelSamples {
    /// The box-filtered (value, coverage) over `count` points.
    fn estimate(&self, count: u32) -> (f32, f32) {
        let inv = 1.0 / f64::from(count.max(1));
        ((self.sum * inv) as f32, (f64::from(self.hits) * inv) as f32)
    }
}

/// One LOD refined against the reference at given edge pixels ([`refine_pair`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PairRefinement {
    /// The reference's estimate of each edge pixel over the LOD's points.
    pub reference: Vec<Patch>,
    /// The LOD's estimate of each edge pixel, in the same order.
    pub lod: Vec<Patch>,
    /// Counts (the reference's rays are this pair's).
    pub stats: Refinement,
}

/// [`refine_chain`] for one (reference, LOD) pair at a chain's edge pixels `pixels` (from
/// [`edge_pixels`] of the whole chain, or [`seed_edges`] and [`dilate_edges`] one render at a
/// time), without the renders: the reference's and the LOD's estimate of each pixel, for a
/// caller that holds one LOD's render at a time. Bit for bit what [`refine_chain`] gives the
/// LOD and the reference as that LOD sees it (its render, or the reference patched with
/// [`ChainRefinement::reference_patches`]): a pair's stages depend only on its own two
/// models' samples, and the same points serve both. The reference is traced again for each
/// pair, so the rays of a chain are more than [`refine_chain`]'s.
pub fn refine_pair(
    renderers: [&Renderer; 2],
    camera: &Camera,
    settings: &RenderSettings,
    key: PixelKey,
    sampling: EdgeSampling,
    pixels: &[u32],
) -> Result<PairRefinement, RenderError> {
    let samples = sampling.samples;
    if samples == 0 || pixels.is_empty() {
        return Ok(PairRefinement::default());
    }
    sampling.check()?;
    let ctx = renderers[0].frame_at(camera, settings, pixels)?;
    let mut pixels = pixels.to_vec();
    let ChainSamples { total, count, .. } =
        sample_chain(&renderers, &ctx, &mut pixels, key, sampling, camera, true);
    let mut out = PairRefinement {
        reference: Vec::with_capacity(pixels.len()),
        lod: Vec::with_capacity(pixels.len()),
        stats: Refinement {
            pixels: pixels.len() as u64,
            full_pixels: 0,
            rays: count.iter().map(|&c| u64::from(c)).sum(),
        },
    };
    for (q, &pixel) in pixels.iter().enumerate() {
        // Both models trace the same stages: the reference's count is the LOD's.
        let (r, l) = (2 * q, 2 * q + 1);
        out.stats.full_pixels += u64::from(count[r] >= samples);
        for (slot, list) in [(r, &mut out.reference), (l, &mut out.lod)] {
            let (value, coverage) = total[slot].estimate(count[slot]);
            list.push(Patch {
                pixel,
                value,
                coverage,
            });
        }
    }
    Ok(out)
}

/// Side of the square tiles of pixels whose triangles [`refine_chain`] gathers once for all
/// the tile's edge pixels ([`packet::tile_triangles`]).
const TILE: usize = 4;

/// The row-major index of the tile holding pixel `(i, j)` of an `n`-pixel-wide window.
fn tile_of((i, j): (usize, usize), n: usize) -> usize {
    (j / TILE) * n.div_ceil(TILE) + i / TILE
}

/// One model's triangles of the last tile gathered ([`packet::tile_triangles`]).
#[derive(Clone, Default)]
struct TileTriangles {
    /// `tile + 1` of the tile they are for (0: none yet).
    key: usize,
    /// Whether the gathering completed (else each pixel gathers its own).
    complete: bool,
    slots: Vec<u32>,
    /// Each slot's reach on the image plane ([`packet::screen_bounds`]).
    bounds: Vec<packet::ScreenBounds>,
    /// Each slot's pixel-independent test values ([`packet::prepare`]).
    prepared: Vec<packet::Prepared>,
}

/// Per-worker buffers of [`refine_chain`]: each model's candidate triangles of the current
/// pixel (gathered once, for every stage) and of its tile, and its samples (`stride` =
/// `S_edge` per model).
struct ChainScratch {
    tiles: Vec<TileTriangles>,
    candidates: Vec<Vec<packet::Candidate>>,
    /// The current stage's points, cell by cell ([`cells_of_packets`]).
    order: Vec<(u32, u32)>,
    /// Whether stages are traced cell by cell (else in point order, the same bits: a test's
    /// reference).
    by_cells: bool,
    gathered: Vec<bool>,
    values: Vec<f32>,
    hits: Vec<bool>,
    /// Per model: still going on to the next stage.
    active: Vec<bool>,
    stride: usize,
}

impl ChainScratch {
    fn new(models: usize, samples: u32) -> Self {
        let stride = samples as usize;
        Self {
            tiles: vec![TileTriangles::default(); models],
            candidates: vec![Vec::new(); models],
            order: Vec::new(),
            by_cells: true,
            gathered: vec![false; models],
            values: vec![0.0; models * stride],
            hits: vec![false; models * stride],
            active: vec![false; models],
            stride,
        }
    }

    /// Model m's first `n` samples.
    fn kept(&self, m: usize, n: usize) -> (&[f32], &[bool]) {
        let r = m * self.stride..m * self.stride + n;
        (&self.values[r.clone()], &self.hits[r])
    }
}

/// One edge pixel's results in [`refine_chain`], one slot per model.
struct PixelOut<'a> {
    /// The model's samples, over its first `count` points.
    total: &'a mut [PixelSamples],
    /// Points traced for the model.
    count: &'a mut [u32],
    /// The reference's samples over the model's `count` points (what the model is compared
    /// with where the reference went on further for another LOD).
    reference_at: &'a mut [PixelSamples],
}

/// Blocks of a stage's points in the stopping rule.
const BLOCKS: usize = 8;

/// Whether a pair's difference has converged over its `n` points: the standard error of the
/// mean difference `v_ref − v_lod`, estimated from the spread of its means over [`BLOCKS`]
/// consecutive blocks of `n / BLOCKS` points (each block a (0, m, 2)-net of the scrambled
/// sequence when `n` is a power of two), is at most `tolerance`. The blocks of a
/// net are stratified together, so the estimate over all `n` points errs less than this.
fn converged(reference: &[f32], lod: &[f32], tolerance: f64) -> bool {
    let n = reference.len().min(lod.len());
    let size = n / BLOCKS;
    if size == 0 || tolerance <= 0.0 {
        return false;
    }
    let mut means = [0.0f64; BLOCKS];
    for (b, mean) in means.iter_mut().enumerate() {
        let r = b * size..(b + 1) * size;
        let d: f64 = reference[r.clone()]
            .iter()
            .zip(&lod[r])
            .map(|(&a, &b)| f64::from(a) - f64::from(b))
            .sum();
        *mean = d / size as f64;
    }
    let mean = means.iter().sum::<f64>() / BLOCKS as f64;
    let var =
        means.iter().map(|m| (m - mean) * (m - mean)).sum::<f64>() / (BLOCKS * (BLOCKS - 1)) as f64;
    var <= tolerance * tolerance
}

/// How [`refine_chain`] samples edge pixels: `S_edge` and the stopping rule's tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeSampling {
    /// `S_edge`: the most points of an edge pixel (0: no refinement).
    pub samples: u32,
    /// The stopping rule's tolerance (units of `v`) for an object of projected radius at least
    /// [`CONVERGED_RADIUS_PX`]; 0 takes every discontinuous pair to all `samples`
    /// (rule 1, [`facetlod_tables::REFINEMENT_SPEC`]).
    pub tolerance: f64,
}

impl EdgeSampling {
    /// `samples` points with the default stopping rule ([`DEFAULT_EDGE_TOLERANCE`]).
    pub fn new(samples: u32) -> Self {
        Self {
            samples,
            tolerance: DEFAULT_EDGE_TOLERANCE,
        }
    }

    /// `samples` points, every discontinuous pair to all of them (no stopping rule).
    pub fn exhaustive(samples: u32) -> Self {
        Self {
            samples,
            tolerance: 0.0,
        }
    }

    /// The stopping rule's tolerance at `camera`: [`Self::tolerance`] for an object of
    /// projected radius `r_px` ≥ [`CONVERGED_RADIUS_PX`], scaled by `(r_px / 180)²` below. A
    /// small object's faceting signal is a few pixels, each of which weighs in the pooled
    /// response, so their error must be smaller (measured: `docs/rendering.md`, "Stopping
    /// rule").
    pub fn tolerance_at(&self, camera: &Camera) -> f64 {
        self.tolerance * tolerance_scale(camera.projected_radius_px())
    }
}

/// The share of the stopping rule's tolerance an object of projected radius `r_px` gets:
/// `min(1, r_px / CONVERGED_RADIUS_PX)²` ([`EdgeSampling::tolerance_at`]).
pub fn tolerance_scale(r_px: f64) -> f64 {
    let s = (r_px / CONVERGED_RADIUS_PX).min(1.0);
    s * s
}

/// Every stage of edge pixel `(i, j)` for every model ([`refine_chain`]'s steps 1 and 2, with
/// `(first, samples)` points): the pixel's candidates are gathered once per model and serve
/// every stage, and each packet of points is built once and traced for every model that needs
/// it. Each model's sums run in sample order, as with one model at a time.
fn chain_pixel(
    renderers: &[&Renderer],
    ctx: &Frame,
    key: PixelKey,
    (i, j): (usize, usize),
    (first, samples, tolerance): (u32, u32, f64),
    scratch: &mut ChainScratch,
    out: PixelOut<'_>,
) {
    let points = PixelPoints::new(ctx, key, (i, j));
    let frustum = ctx.pixel_frustum(points.px, points.py);
    {
        let ChainScratch {
            tiles,
            candidates,
            gathered,
            ..
        } = &mut *scratch;
        let tile_key = 1 + tile_of((i, j), ctx.window);
        let corner = |t: usize| (t / TILE * TILE) as f64 - ctx.half;
        // The largest |x| and |y| of the tile's pixel edges.
        let reach = |t: usize| corner(t).abs().max((corner(t) + TILE as f64).abs());
        let mut tile_frustum = None;
        let mut screen = None;
        for (((r, c), g), tile) in renderers
            .iter()
            .zip(candidates.iter_mut())
            .zip(gathered.iter_mut())
            .zip(tiles.iter_mut())
        {
            if tile.key != tile_key {
                tile.key = tile_key;
                let f = tile_frustum
                    .get_or_insert_with(|| ctx.square_frustum(corner(i), corner(j), TILE as f64));
                tile.complete = packet::tile_triangles(r, f, &mut tile.slots);
                if tile.complete {
                    let screen = screen.get_or_insert_with(|| ctx.screen());
                    let reach = (reach(i), reach(j));
                    packet::screen_bounds(r, screen, &tile.slots, reach, &mut tile.bounds);
                    packet::prepare(r, ctx.origin, &tile.slots, &mut tile.prepared);
                }
            }
            *g = if tile.complete {
                let tile = (&tile.prepared[..], &tile.bounds[..]);
                packet::pixel_triangles_in(&frustum, tile, (points.px, points.py), c)
            } else {
                packet::pixel_triangles(r, &frustum, c)
            };
        }
    }
    scratch.active.fill(true);
    let scratch_by_cells = scratch.by_cells;
    let mut hit_buf = [Hit::MISS; packet::LANES];
    let models = renderers.len();
    let stride = scratch.stride;
    // Stage 1 for every model, then stages that double the points of the pairs still going on.
    let (mut n, mut next) = (0u32, first);
    loop {
        let ChainScratch {
            candidates,
            gathered,
            values,
            hits,
            active,
            order,
            ..
        } = &mut *scratch;
        let cells = cells_of_packets(next - n).filter(|_| scratch_by_cells);
        // Every active model traces the stage cell by cell. A ray's hit does not depend on
        // its packet where the model's candidates were gathered ([`packet::trace_candidates`]);
        // [`packet::trace`] tests a box for the whole packet, so there a ray grazing a box face
        // can find a hit only because another ray of its packet entered the box, and other
        // packets can change such a ray's hit (one cell of the demo's preview table moved by
        // one 16-bit step when the cells came; the bunny's full table did not move).
        if let Some(cells) = cells {
            // The stage's points cell by cell, so that each packet's rays stay close (fewer
            // candidates per packet before every ray has its hit); the values are summed in
            // point order after.
            points.by_cell(n..next, cells, order);
            for chunk in order.chunks(packet::LANES) {
                // Each cell holds one packet of the stage (a (0, m, 2)-net): its rectangle.
                let within = points.cell_rect(chunk[0].0, cells);
                let mut ks = [0u32; packet::LANES];
                for (k, &(_, p)) in ks.iter_mut().zip(chunk) {
                    *k = p;
                }
                let chunk = &ks[..chunk.len()];
                let rays = points.packet_of(ctx, chunk);
                for (m, r) in renderers.iter().enumerate() {
                    if !active[m] {
                        continue;
                    }
                    let (vs, hs) = (&mut values[m * stride..], &mut hits[m * stride..]);
                    r.shade_packet(
                        ctx,
                        (&candidates[m], &within),
                        gathered[m],
                        &rays,
                        chunk.len(),
                        &mut hit_buf,
                        |l, v, h| {
                            let k = chunk[l] as usize;
                            (vs[k], hs[k]) = (v, h);
                        },
                    );
                }
            }
            for m in (0..models).filter(|&m| active[m]) {
                let r = m * stride + n as usize..m * stride + next as usize;
                for (&v, &h) in values[r.clone()].iter().zip(&hits[r]) {
                    out.total[m].add(v, h);
                }
            }
        } else {
            // Too few points for cells (or the point order asked for): 16 consecutive points
            // per packet.
            let mut k = n;
            while k < next {
                let lanes = ((next - k) as usize).min(packet::LANES);
                let rays = points.packet(ctx, k, lanes);
                for (m, r) in renderers.iter().enumerate() {
                    if !active[m] {
                        continue;
                    }
                    let base = m * stride + k as usize;
                    let (vs, hs) = (
                        &mut values[base..base + lanes],
                        &mut hits[base..base + lanes],
                    );
                    let acc = &mut out.total[m];
                    r.shade_packet(
                        ctx,
                        (&candidates[m], &packet::ScreenBounds::ALL),
                        gathered[m],
                        &rays,
                        lanes,
                        &mut hit_buf,
                        |l, v, h| {
                            acc.add(v, h);
                            (vs[l], hs[l]) = (v, h);
                        },
                    );
                }
                k += lanes as u32;
            }
        }
        for (c, _) in out.count.iter_mut().zip(active.iter()).filter(|(_, &a)| a) {
            *c = next;
        }
        n = next;
        let mut any = false;
        for m in 1..models {
            if !scratch.active[m] {
                continue;
            }
            let (r, l) = (scratch.kept(0, n as usize), scratch.kept(m, n as usize));
            let go = n < samples
                && (n > first || difference_is_discontinuous(r, l))
                && !converged(r.0, l.0, tolerance);
            if !go {
                scratch.active[m] = false;
                out.reference_at[m] = out.total[0];
            }
            any |= go;
        }
        scratch.active[0] = any;
        if !any {
            break;
        }
        next = n.saturating_mul(2).min(samples);
    }
}

/// How [`chain_pixel`] cuts the pixel for a stage of `points` points (`(bx, by)`: `2^bx`
/// columns, `2^by` rows), so that each cell holds one packet of [`packet::LANES`] points:
/// `2^k` cells, `k = ⌊log₂(points / 16)⌋`, as square as may be. A stage of `2^m` consecutive
/// points of the scrambled (0, 2)-sequence is a (0, m, 2)-net, so every cell of area
/// `2^(4−m)` holds exactly 16 of them. `None` below 32 points: one sweep in point order.
fn cells_of_packets(points: u32) -> Option<(u32, u32)> {
    let k = (points / packet::LANES as u32)
        .checked_ilog2()
        .filter(|&k| k >= 1)?;
    Some((k.div_ceil(2), k / 2))
}

/// One pixel of the reference as a particular LOD must see it (see [`ChainRefinement`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    /// Window pixel index `j · N + i`.
    pub pixel: u32,
    /// Box-filtered value.
    pub value: f32,
    /// Coverage.
    pub coverage: f32,
}

/// What [`refine_chain`] reports besides the refined renders.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChainRefinement {
    /// Counts.
    pub stats: Refinement,
    /// `reference_patches[m]` (m ≥ 1): pixels where the reference went on to all points but
    /// LOD m did not, with the reference's first-stage estimate. Compare LOD m with the
    /// reference render patched by these ([`ChainRefinement::reference_patches`]), so both sides of
    /// every difference use the same points. Empty for index 0.
    pub reference_patches: Vec<Vec<Patch>>,
}

impl ChainRefinement {
    /// The pixels where the reference went on to all points but model `m` did not, with the
    /// reference's first-stage estimate: compare model `m` with the reference patched by these
    /// (`facetlod_metric::Reference::with_pixels`). Empty for index 0 and when none.
    pub fn reference_patches(&self, m: usize) -> &[Patch] {
        self.reference_patches.get(m).map_or(&[], Vec::as_slice)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Projection;
    use crate::procedural;
    use crate::scene::Bounds;

    #[test]
    fn radical_inverse_mirrors_the_bits() {
        assert_eq!(radical_inverse(0), 0.0);
        assert_eq!(radical_inverse(1), 0.5);
        assert_eq!(radical_inverse(2), 0.25);
        assert_eq!(radical_inverse(3), 0.75);
        assert_eq!(radical_inverse(6), 0.375);
    }

    #[test]
    fn every_power_of_two_prefix_of_the_sequence_is_a_net() {
        // A (0, m, 2)-net in base 2: for every split of the unit square into 2^m boxes of
        // 2^a × 2^(m−a) (a = 0 … m), each box holds exactly one of the first 2^m points, for
        // the raw sequence and after a per-pixel digital shift.
        let unit = |b: u32| f64::from(b) / 4_294_967_296.0;
        for m in [4u32, 5, 8] {
            let n = 1u32 << m;
            for (sx, sy) in [(0, 0), PixelKey::new(5, 12.0).scramble(3, 7)] {
                for a in 0..=m {
                    let mut boxes = vec![0u32; n as usize];
                    for k in 0..n {
                        let (x, y) = sobol(k);
                        let (x, y) = (unit(x ^ sx), unit(y ^ sy));
                        let bx = (x * f64::from(1u32 << a)) as u32;
                        let by = (y * f64::from(1u32 << (m - a))) as u32;
                        boxes[(by * (1 << a) + bx) as usize] += 1;
                    }
                    assert!(boxes.iter().all(|&c| c == 1), "m {m} a {a}");
                }
            }
        }
    }

    #[test]
    fn pixel_scrambles_are_deterministic_and_spread() {
        let a = PixelKey::new(3, 48.0);
        assert_eq!(a.scramble(10, 20), PixelKey::new(3, 48.0).scramble(10, 20));
        assert_ne!(a.scramble(10, 20), a.scramble(11, 20));
        assert_ne!(a.scramble(10, 20), PixelKey::new(4, 48.0).scramble(10, 20));
        assert_ne!(a.scramble(10, 20), PixelKey::new(3, 64.0).scramble(10, 20));
        // Mean of many shifts ≈ 0.5 (uniform): 4096 samples, σ of the mean ≈ 0.0045.
        let (mut sx, mut sy) = (0.0f64, 0.0f64);
        for p in 0..4096 {
            let (x, y) = a.scramble(p % 64, p / 64);
            sx += f64::from(x) / 4_294_967_296.0;
            sy += f64::from(y) / 4_294_967_296.0;
        }
        assert!((sx / 4096.0 - 0.5).abs() < 0.02 && (sy / 4096.0 - 0.5).abs() < 0.02);
    }

    fn cylinder_view(segments: u32, d: f64) -> (Renderer, Camera) {
        let m = procedural::cylinder(segments, true);
        let bounds = Bounds::of_model(&m);
        let proj = Projection {
            fov_y_deg: 60.0,
            viewport_height: 360,
        };
        let cam = Camera::new(&bounds, crate::camera::view_directions()[0], d, &proj).unwrap();
        (Renderer::new(&m).unwrap(), cam)
    }

    #[test]
    fn refined_coverage_converges_to_the_silhouette_area() {
        // The refined total coverage of a 256-gon cylinder must match its projected area
        // (estimated with 64 × 64 regular samples per pixel) better than the 2×2 grid does.
        let (r, cam) = cylinder_view(256, 6.0);
        let s = RenderSettings::default();
        let base = r.render(&cam, &s).unwrap();
        let mut refined = base.clone();
        let pixels = edge_pixels(&[&base]);
        assert!(!pixels.is_empty());
        r.render_pixels(&cam, &s, PixelKey::new(0, 6.0), 256, &pixels, &mut refined)
            .unwrap();
        let fine = RenderSettings {
            samples_per_axis: 64,
            ..s
        };
        let exact = r.render(&cam, &fine).unwrap();
        let area = |x: &Render| x.coverage.data().iter().map(|&c| f64::from(c)).sum::<f64>();
        let (a_base, a_ref, a_exact) = (area(&base), area(&refined), area(&exact));
        // The 64 × 64 grid's own error: ≤ 1/64 px per row on each of the two vertical sides of
        // a ~74-px-tall cylinder, ≈ 0.03 % of its ~6,000 px² area; allow 0.1 %.
        let err_ref = (a_ref - a_exact).abs() / a_exact;
        let err_base = (a_base - a_exact).abs() / a_exact;
        assert!(err_ref < 1e-3, "refined area off by {err_ref}");
        assert!(err_ref <= err_base, "refined {err_ref} vs base {err_base}");
        // Interior and background pixels are untouched.
        let set: std::collections::HashSet<u32> = pixels.iter().copied().collect();
        for p in 0..base.value.len() as u32 {
            if !set.contains(&p) {
                assert_eq!(
                    base.value.data()[p as usize],
                    refined.value.data()[p as usize]
                );
            }
        }
    }

    #[test]
    fn edge_pixels_follow_the_rule() {
        // A 5 × 5 window: one pixel with partial coverage in the LOD only flags itself and its
        // 8 neighbours; so does a base value span beyond EDGE_SPAN.
        let img = |v: f32| crate::image::Image::filled(5, 5, v);
        let flat = Render {
            value: img(0.5),
            coverage: img(1.0),
            span: img(0.0),
            rays: 0,
            hits: 0,
        };
        let mut lod = flat.clone();
        lod.coverage.data_mut()[0] = 0.5;
        let mut e = edge_pixels(&[&flat, &lod]);
        e.sort_unstable();
        assert_eq!(e, vec![0, 1, 5, 6]);
        // A smooth difference alone is left to the base grid.
        let mut lod = flat.clone();
        lod.value.data_mut()[12] = 0.6;
        assert!(edge_pixels(&[&flat, &lod]).is_empty());
        lod.span.data_mut()[12] = EDGE_SPAN * 1.1;
        assert_eq!(
            edge_pixels(&[&flat, &lod]),
            vec![6, 7, 8, 11, 12, 13, 16, 17, 18]
        );
        let mut spread = flat.clone();
        spread.span.data_mut()[24] = EDGE_SPAN * 1.1;
        assert_eq!(edge_pixels(&[&spread]), vec![18, 19, 23, 24]);
    }

    #[test]
    fn the_block_standard_error_is_the_textbook_one() {
        // Blocks of 4 points with mean differences 0, 0.01, …, 0.07: the standard error of the
        // mean of 8 block means is sd / √8 with the sample sd (n − 1).
        let reference = vec![0.5f32; 32];
        let lod: Vec<f32> = (0..32).map(|k| 0.5 - 0.01 * (k / 4) as f32).collect();
        let means: Vec<f64> = (0..8).map(|b| 0.01 * b as f64).collect();
        let mean = means.iter().sum::<f64>() / 8.0;
        let sd = (means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / 7.0).sqrt();
        let se = sd / 8f64.sqrt();
        // f32 inputs: the block means carry ~1e-8 of rounding, far below the 1e-6 margins.
        assert!(converged(&reference, &lod, se + 1e-6));
        assert!(!converged(&reference, &lod, se - 1e-6));
        // A constant difference has converged at any positive tolerance, never at 0 (rule 1).
        let shifted: Vec<f32> = reference.iter().map(|v| v - 0.25).collect();
        assert!(converged(&reference, &shifted, 1e-9));
        assert!(!converged(&reference, &shifted, 0.0));
        // Fewer points than blocks: no estimate, so no stop.
        assert!(!converged(&reference[..7], &shifted[..7], 1.0));
    }

    #[test]
    fn the_tolerance_shrinks_with_the_square_of_small_radii() {
        let (_, near) = cylinder_view(16, 1.5);
        let (_, far) = cylinder_view(16, 24.0);
        let s = EdgeSampling::new(512);
        assert_eq!(s.tolerance_at(&near), DEFAULT_EDGE_TOLERANCE);
        let r = far.focal / (24.0f64 * 24.0 - 1.0).sqrt();
        let expected = DEFAULT_EDGE_TOLERANCE * (r / CONVERGED_RADIUS_PX).powi(2);
        assert!((s.tolerance_at(&far) - expected).abs() < 1e-15);
        assert_eq!(EdgeSampling::exhaustive(512).tolerance_at(&near), 0.0);
    }

    #[test]
    fn the_stopping_rule_keeps_each_difference_within_its_tolerance() {
        // A 256-gon reference and a 24-gon LOD (silhouettes and rims that differ in every edge
        // pixel) at D = 1.6, where the object is 360 / 2 / tan 30° / √(1.6² − 1) ≈ 250 px in
        // radius, so the whole tolerance applies.
        let (reference, cam) = cylinder_view(256, 1.6);
        let (lod, _) = cylinder_view(24, 1.6);
        let s = RenderSettings::default();
        let key = PixelKey::new(2, 1.6);
        let run = |sampling: EdgeSampling| {
            let mut renders = vec![
                reference.render(&cam, &s).unwrap(),
                lod.render(&cam, &s).unwrap(),
            ];
            let r =
                refine_chain(&[&reference, &lod], &mut renders, &cam, &s, key, sampling).unwrap();
            (renders, r.stats)
        };
        let (exact, exact_stats) = run(EdgeSampling::exhaustive(512));
        let (fast, fast_stats) = run(EdgeSampling::new(512));
        assert_eq!(exact_stats.pixels, fast_stats.pixels);
        // The rule must save rays here (most pixels' differences are smooth or converge early).
        assert!(
            fast_stats.rays * 10 < exact_stats.rays * 7,
            "{} vs {} rays",
            fast_stats.rays,
            exact_stats.rays
        );
        let diff = |r: &[Render], p: usize| r[0].value.data()[p] - r[1].value.data()[p];
        let errors: Vec<f64> = (0..exact[0].value.len())
            .map(|p| f64::from((diff(&exact, p) - diff(&fast, p)).abs()))
            .filter(|&e| e > 0.0)
            .collect();
        assert!(!errors.is_empty());
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let worst = errors.iter().copied().fold(0.0, f64::max);
        // A standard error of at most 0.008 per stopped pixel (the block estimate is
        // conservative for a net), against the 512-point estimate, which has its own error
        // (≈ 1/512 of an edge's contrast). Measured: mean 0.0015, worst 0.0128; a tolerance of
        // 0.05 gives 0.0020 and 0.032, so these bounds catch a rule that stops too early.
        assert!(mean < DEFAULT_EDGE_TOLERANCE / 4.0, "mean error {mean}");
        assert!(worst < 2.0 * DEFAULT_EDGE_TOLERANCE, "worst error {worst}");
        eprintln!(
            "stopping rule: {} vs {} rays, {} pixels changed, mean {mean:.5}, worst {worst:.5}",
            fast_stats.rays,
            exact_stats.rays,
            errors.len()
        );
    }

    #[test]
    fn a_stages_cells_hold_one_packet_each() {
        // `cells_of_packets` cuts the pixel so that each cell holds exactly one packet of a
        // stage's points: the stages of a default refinement (64, 64, 128 and 256 points), for
        // two pixel scrambles.
        let stages = [(0u32, 64u32), (64, 128), (128, 256), (256, 512)];
        for key in [PixelKey::new(0, 2.0), PixelKey::new(7, 48.0)] {
            for (i, j) in [(0, 0), (13, 5)] {
                let points = PixelPoints {
                    px: 0.0,
                    py: 0.0,
                    sx: key.scramble(i, j).0,
                    sy: key.scramble(i, j).1,
                };
                for (n, next) in stages {
                    let cells = cells_of_packets(next - n).unwrap();
                    let mut count = vec![0usize; 1 << (cells.0 + cells.1)];
                    for k in n..next {
                        count[points.cell(k, cells) as usize] += 1;
                    }
                    assert!(
                        count.iter().all(|&c| c == packet::LANES),
                        "{n}..{next}: {count:?}"
                    );
                    // The counting sort of the points by cell is the pairs' sorted order.
                    let mut sorted: Vec<_> =
                        (n..next).map(|k| (points.cell(k, cells), k)).collect();
                    sorted.sort_unstable();
                    let mut by_cell = vec![(9, 9); 3];
                    points.by_cell(n..next, cells, &mut by_cell);
                    assert_eq!(by_cell, sorted, "{n}..{next}");
                }
            }
        }
        assert_eq!(cells_of_packets(16), None);
        assert_eq!(cells_of_packets(100), Some((1, 1)));
    }

    #[test]
    fn tracing_cell_by_cell_gives_the_point_orders_samples_bit_for_bit() {
        // A ray's hit does not depend on its packet (except a ray grazing a BVH box face in
        // the traversal fallback, none here), and the sums run in point order either way: the
        // chain's samples are the same bits, near (the first stage only, mostly) and far (most
        // pixels to all points, many triangles per pixel).
        for (segments, d) in [(64, 3.0), (512, 24.0)] {
            let (reference, cam) = cylinder_view(1024, d);
            let (lod, _) = cylinder_view(segments, d);
            let s = RenderSettings::default();
            let renders = [
                reference.render(&cam, &s).unwrap(),
                lod.render(&cam, &s).unwrap(),
            ];
            let mut pixels = edge_pixels(&[&renders[0], &renders[1]]);
            let ctx = reference.frame(&cam, &s, &renders[0], &pixels).unwrap();
            let key = PixelKey::new(0, d);
            let run = |by_cells: bool, pixels: &mut [u32]| {
                let sampling = EdgeSampling::new(512);
                let chain = sample_chain(
                    &[&reference, &lod],
                    &ctx,
                    pixels,
                    key,
                    sampling,
                    &cam,
                    by_cells,
                );
                let bits = |v: &[PixelSamples]| -> Vec<(u64, u32)> {
                    v.iter().map(|p| (p.sum.to_bits(), p.hits)).collect()
                };
                (bits(&chain.total), chain.count, bits(&chain.reference_at))
            };
            let cells = run(true, &mut pixels);
            assert!(
                cells.1.iter().any(|&c| c > 64),
                "some pixel went past the first stage"
            );
            assert_eq!(
                cells,
                run(false, &mut pixels),
                "{segments} segments, D = {d}"
            );
        }
    }

    #[test]
    fn refinement_is_identical_for_every_thread_count() {
        let (r, cam) = cylinder_view(64, 12.0);
        let s = RenderSettings::default();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut renders = vec![r.render(&cam, &s).unwrap()];
                let sampling = EdgeSampling::new(64);
                refine_chain(
                    &[&r],
                    &mut renders,
                    &cam,
                    &s,
                    PixelKey::new(0, 12.0),
                    sampling,
                )
                .unwrap();
                renders.remove(0)
            })
        };
        assert_eq!(run(1), run(3));
    }
}
