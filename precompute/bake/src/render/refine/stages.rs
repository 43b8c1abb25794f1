//! The refinement of one edge pixel for every model of a chain: its stages of points, traced
//! once per packet for every model still going on.

use super::candidates::{gather_candidates, TileTriangles};
use super::exact::{exact_pixel, ExactScratch};
use super::pixels::PixelSamples;
use super::points::{cells_of_packets, PixelPoints};
use super::stopping::{converged, difference_is_discontinuous};
use super::PixelKey;
use crate::render::{packet, Frame, Hit, Renderer};

/// Per-worker buffers of [`refine_chain`]: each model's candidate triangles of the current
/// pixel (gathered once, for every stage) and of its tile, and its samples (`stride` =
/// `S_edge` per model).
pub(super) struct ChainScratch {
    pub(super) tiles: Vec<TileTriangles>,
    pub(super) candidates: Vec<Vec<packet::Candidate>>,
    /// The current stage's points, cell by cell ([`cells_of_packets`]).
    pub(super) order: Vec<(u32, u32)>,
    /// Whether stages are traced cell by cell (else in point order, the same bits: a test's
    /// reference).
    pub(super) by_cells: bool,
    /// Whether pixels are resolved exactly where they can be (else sampled).
    pub(super) exact: bool,
    pub(super) exact_scratch: ExactScratch,
    pub(super) gathered: Vec<bool>,
    pub(super) values: Vec<f32>,
    pub(super) hits: Vec<bool>,
    /// Per model: still going on to the next stage.
    pub(super) active: Vec<bool>,
    pub(super) stride: usize,
}

impl ChainScratch {
    pub(super) fn new(models: usize, samples: u32) -> Self {
        let stride = samples as usize;
        Self {
            tiles: vec![TileTriangles::default(); models],
            candidates: vec![Vec::new(); models],
            order: Vec::new(),
            by_cells: true,
            exact: false,
            exact_scratch: ExactScratch::default(),
            gathered: vec![false; models],
            values: vec![0.0; models * stride],
            hits: vec![false; models * stride],
            active: vec![false; models],
            stride,
        }
    }

    /// Model m's first `n` samples.
    pub(super) fn kept(&self, m: usize, n: usize) -> (&[f32], &[bool]) {
        let r = m * self.stride..m * self.stride + n;
        (&self.values[r.clone()], &self.hits[r])
    }
}

/// One edge pixel's results in [`refine_chain`], one slot per model.
pub(super) struct PixelOut<'a> {
    /// The model's samples, over its first `count` points.
    pub(super) total: &'a mut [PixelSamples],
    /// Points traced for the model.
    pub(super) count: &'a mut [u32],
    /// The reference's samples over the model's `count` points (what the model is compared
    /// with where the reference went on further for another LOD).
    pub(super) reference_at: &'a mut [PixelSamples],
    /// Whether the model's estimate is exact (module `exact`): its `total` holds the pixel's
    /// means, over no points.
    pub(super) exact: &'a mut [bool],
}

/// Every stage of edge pixel `(i, j)` for every model ([`refine_chain`]'s steps 1 and 2, with
/// `(first, samples)` points): the pixel's candidates are gathered once per model and serve
/// every stage, and each packet of points is built once and traced for every model that needs
/// it. Each model's sums run in sample order, as with one model at a time.
pub(super) fn chain_pixel(
    renderers: &[&Renderer],
    ctx: &Frame,
    key: PixelKey,
    (i, j): (usize, usize),
    (first, samples, tolerance): (u32, u32, f64),
    scratch: &mut ChainScratch,
    mut out: PixelOut<'_>,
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
        let pixel = (&frustum, (points.px, points.py));
        gather_candidates(renderers, ctx, (i, j), pixel, tiles, candidates, gathered);
    }
    scratch.active.fill(true);
    let reference = if scratch.exact {
        resolve_exactly(renderers, ctx, (points.px, points.py), scratch, &mut out)
    } else {
        None
    };
    if !scratch.active.iter().any(|&a| a) {
        return;
    }
    let scratch_by_cells = scratch.by_cells;
    let mut hit_buf = [Hit::MISS; packet::LANES];
    // Stage 1 for every model, then stages that double the points of the pairs still going on.
    let (mut n, mut next) = (0u32, first);
    loop {
        let cells = cells_of_packets(next - n).filter(|_| scratch_by_cells);
        // Every active model traces the stage cell by cell. A ray's hit does not depend on
        // its packet where the model's candidates were gathered ([`packet::trace_candidates`]);
        // [`packet::trace`] tests a box for the whole packet, so there a ray grazing a box face
        // can find a hit only because another ray of its packet entered the box, and other
        // packets can change such a ray's hit (docs/rendering.md, "Performance").
        let stage = (&points, n, next);
        if let Some(cells) = cells {
            trace_stage_by_cells(
                renderers,
                ctx,
                stage,
                cells,
                scratch,
                out.total,
                &mut hit_buf,
            );
        } else {
            trace_stage_in_order(renderers, ctx, stage, scratch, out.total, &mut hit_buf);
        }
        for (c, _) in out
            .count
            .iter_mut()
            .zip(scratch.active.iter())
            .filter(|(_, &a)| a)
        {
            *c = next;
        }
        n = next;
        if !go_on(
            renderers.len(),
            n,
            (first, samples, tolerance),
            scratch,
            &mut out,
        ) {
            break;
        }
        next = n.saturating_mul(2).min(samples);
    }
    // The reference went on only for the LODs that are sampled; its own estimate is exact.
    if let Some(exact) = reference {
        out.total[0] = exact;
    }
}

/// The exact rule ([`exact_pixel`]) for every model of the pixel whose candidates are
/// complete: where the reference resolves, each LOD that resolves too is done (its
/// `reference_at` the reference's exact estimate) and leaves `scratch.active`; the others,
/// and the reference for them, go on to the sampled stages. Returns the reference's exact
/// estimate (`None`: every model is sampled).
fn resolve_exactly(
    renderers: &[&Renderer],
    ctx: &Frame,
    corner: (f64, f64),
    scratch: &mut ChainScratch,
    out: &mut PixelOut<'_>,
) -> Option<PixelSamples> {
    let ChainScratch {
        candidates,
        gathered,
        exact_scratch,
        active,
        ..
    } = scratch;
    let mut resolve = |m: usize| {
        gathered[m]
            .then(|| exact_pixel(renderers[m], ctx, &candidates[m], corner, exact_scratch))
            .flatten()
            .map(PixelSamples::exact)
    };
    let reference = resolve(0)?;
    out.exact[0] = true;
    let mut sampled = false;
    for (m, going_on) in active.iter_mut().enumerate().skip(1) {
        if let Some(lod) = resolve(m) {
            (out.total[m], out.reference_at[m], out.exact[m]) = (lod, reference, true);
            *going_on = false;
        } else {
            sampled = true;
        }
    }
    active[0] = sampled;
    if !sampled {
        out.total[0] = reference;
        out.reference_at[0] = reference;
    }
    Some(reference)
}

/// The stage of points `n .. next` of `points` for every active model, cell by cell (the cut
/// `cells`), so that each packet's rays stay close (fewer candidates per packet before every
/// ray has its hit); the values are summed into `total` in point order after.
pub(super) fn trace_stage_by_cells(
    renderers: &[&Renderer],
    ctx: &Frame,
    (points, n, next): (&PixelPoints, u32, u32),
    cells: (u32, u32),
    scratch: &mut ChainScratch,
    total: &mut [PixelSamples],
    hit_buf: &mut [Hit; packet::LANES],
) {
    let models = renderers.len();
    let stride = scratch.stride;
    let ChainScratch {
        candidates,
        gathered,
        values,
        hits,
        active,
        order,
        ..
    } = scratch;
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
                hit_buf,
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
            total[m].add(v, h);
        }
    }
}

/// The stage of points `n .. next` of `points` for every active model in point order, 16
/// consecutive points per packet (too few points for cells, or the point order asked for).
pub(super) fn trace_stage_in_order(
    renderers: &[&Renderer],
    ctx: &Frame,
    (points, n, next): (&PixelPoints, u32, u32),
    scratch: &mut ChainScratch,
    total: &mut [PixelSamples],
    hit_buf: &mut [Hit; packet::LANES],
) {
    let stride = scratch.stride;
    let mut k = n;
    while k < next {
        let lanes = ((next - k) as usize).min(packet::LANES);
        let rays = points.packet(ctx, k, lanes);
        for (m, r) in renderers.iter().enumerate() {
            if !scratch.active[m] {
                continue;
            }
            let base = m * stride + k as usize;
            let (vs, hs) = (
                &mut scratch.values[base..base + lanes],
                &mut scratch.hits[base..base + lanes],
            );
            let acc = &mut total[m];
            r.shade_packet(
                ctx,
                (&scratch.candidates[m], &packet::ScreenBounds::ALL),
                scratch.gathered[m],
                &rays,
                lanes,
                hit_buf,
                |l, v, h| {
                    acc.add(v, h);
                    (vs[l], hs[l]) = (v, h);
                },
            );
        }
        k += lanes as u32;
    }
}

/// After a stage of `n` points of `models` models, the stopping rule: which LODs (and so the
/// reference) go on to the next stage (`scratch.active`); a pair that stops records the
/// reference's samples over its points. False when none goes on.
pub(super) fn go_on(
    models: usize,
    n: u32,
    (first, samples, tolerance): (u32, u32, f64),
    scratch: &mut ChainScratch,
    out: &mut PixelOut<'_>,
) -> bool {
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
    any
}
