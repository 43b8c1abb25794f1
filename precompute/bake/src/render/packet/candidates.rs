//! The candidate lists: the triangles a pixel's (or a tile's) frustum may reach, gathered once
//! by a traversal of the BVH or from the tile's list, for the packets inside it.

use glam::Vec3A;

use super::frustum::{near_length, widen, Barycentric, Corners, PixelFrustum};
use super::screen::ScreenBounds;
use super::traverse::STACK;
#[cfg(target_arch = "x86_64")]
use crate::render::lanes::Avx2;
use crate::render::Renderer;

/// Most triangles [`pixel_triangles`] looks at before it gives up: past it, the per-packet
/// traversal ([`trace`](super::trace)) costs less than testing every candidate (the timings:
/// docs/rendering.md, "Performance").
pub(crate) const MAX_CANDIDATES: usize = 768;

/// A triangle a pixel's frustum may reach: its BVH slot, a lower bound of the `t` of any
/// hit on it by a ray of the frustum, and where it lies on the image plane
/// ([`ScreenBounds::ALL`] where not computed): [`trace_candidates`] skips it for a packet whose
/// rays all pass outside those bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Candidate {
    pub tenter: f32,
    pub slot: u32,
    pub bounds: ScreenBounds,
}

/// A tile triangle with the parts of [`candidate`]'s tests that depend only on the triangle
/// and the view's origin, not on the pixel ([`prepare`]): each pixel of the tile reuses them
/// ([`pixel_triangles_in`]). The same values as [`candidate`] computes, so the same decisions.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prepared {
    slot: u32,
    /// The triangle's box, widened and relative to the origin ([`widen`]).
    lo: Vec3A,
    hi: Vec3A,
    /// [`near_length`] of that box.
    near: f32,
    corners: Corners,
    barycentric: Barycentric,
}

/// [`Prepared`] of triangles `slots` of `r` seen from `origin`, into `out`.
pub(crate) fn prepare(r: &Renderer, origin: Vec3A, slots: &[u32], out: &mut Vec<Prepared>) {
    out.clear();
    out.extend(slots.iter().map(|&slot| {
        let t = &r.rt[slot as usize];
        let (v, ulps, lo, hi) = triangle_box(t);
        let (lo, hi) = widen(origin, lo, hi);
        Prepared {
            slot,
            lo,
            hi,
            near: near_length(lo, hi),
            corners: Corners::of(origin, v, ulps),
            barycentric: Barycentric::of(origin, t),
        }
    }));
}

/// A triangle's corners rebuilt from obvhs's layout (`e1 = v0 − v1`, `e2 = v2 − v0`), the
/// per-axis bound of that rebuilding's rounding (about an ulp of the coordinates, which the
/// pad covers), and its box widened by it.
#[inline(always)]
pub(super) fn triangle_box(
    t: &obvhs::rt_triangle::RtTriangle,
) -> ([Vec3A; 3], Vec3A, Vec3A, Vec3A) {
    let (v1, v2) = (t.v0 - t.e1, t.v0 + t.e2);
    let ulps = (t.v0.abs() + t.e1.abs() + t.e2.abs()) * 1e-6;
    let (lo, hi) = (t.v0.min(v1).min(v2) - ulps, t.v0.max(v1).max(v2) + ulps);
    ([t.v0, v1, v2], ulps, lo, hi)
}

/// The triangles of `r`'s BVH that the pixel frustum `f` may reach (their boxes, widened by
/// the margin, meet it), sorted by their entry bound (then slot), into `out`. `false` (and
/// `out` unspecified) when the leaves the frustum reaches hold more than [`MAX_CANDIDATES`]
/// triangles, or the BVH is deeper than the stack.
pub(crate) fn pixel_triangles(r: &Renderer, f: &PixelFrustum, out: &mut Vec<Candidate>) -> bool {
    out.clear();
    let complete = reached_leaves(r, f, MAX_CANDIDATES, |slot| {
        if let Some(c) = candidate(r, f, slot, true) {
            out.push(c);
        }
    });
    if complete {
        sort_candidates(out);
    }
    complete
}

/// Most triangles the leaves a tile's frustum reaches may hold ([`tile_triangles`]).
pub(crate) const MAX_TILE_TRIANGLES: usize = 4 * MAX_CANDIDATES;

/// The triangles of `r`'s BVH that the frustum `f` of a tile of pixels may reach, by the box
/// and side-plane tests of [`pixel_triangles`] (not the barycentric one, which each pixel
/// applies), in traversal order, into `out`: what [`pixel_triangles_in`] filters for each pixel
/// of the tile. `false` when the reached leaves hold more than [`MAX_TILE_TRIANGLES`].
pub(crate) fn tile_triangles(r: &Renderer, f: &PixelFrustum, out: &mut Vec<u32>) -> bool {
    out.clear();
    reached_leaves(r, f, MAX_TILE_TRIANGLES, |slot| {
        if candidate(r, f, slot, false).is_some() {
            out.push(slot);
        }
    })
}

/// [`pixel_triangles`] for a pixel frustum `f` inside the tile frustum that gave `tile`
/// ([`tile_triangles`]): the same tests on the tile's triangles instead of a traversal. Every
/// triangle a ray of `f` can hit is in `tile` (its tests are conservative for every ray of the
/// tile, and the tile holds the pixel's rays), so [`trace_candidates`] finds the same hits as
/// with [`pixel_triangles`]' list (checked: bit-identical tables when both take the same
/// path); a triangle the pixel's own traversal would have kept and the tile's culled cannot be
/// hit. `false` when more than [`MAX_CANDIDATES`] remain — counted after the tests, where
/// [`pixel_triangles`] counts the reached leaves' triangles before them, so a few pixels that
/// went to [`trace`] now take [`trace_candidates`] (see its note). `bounds` (one per tile
/// triangle, [`screen_bounds`]) skip the triangles whose corners lie beyond the pixel square
/// `pixel = (px, py)` (`f`'s) by more than the plane test's slack, which [`candidate`] would
/// cull: the list is the same, only cheaper.
pub(crate) fn pixel_triangles_in(
    f: &PixelFrustum,
    tile: (&[Prepared], &[ScreenBounds]),
    pixel: (f64, f64),
    out: &mut Vec<Candidate>,
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if Avx2::detect().is_some() {
        // SAFETY: the token's existence proves the CPU has AVX2, all the twin enables.
        return unsafe { pixel_triangles_in_avx2(f, tile, pixel, out) };
    }
    pixel_triangles_in_for_target(f, tile, pixel, out)
}

/// [`pixel_triangles_in`] compiled for AVX2 (four `f64` lanes for the barycentric test's
/// corners; the same operations, so the same list).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pixel_triangles_in_avx2(
    f: &PixelFrustum,
    tile: (&[Prepared], &[ScreenBounds]),
    pixel: (f64, f64),
    out: &mut Vec<Candidate>,
) -> bool {
    pixel_triangles_in_for_target(f, tile, pixel, out)
}

/// [`pixel_triangles_in`]'s body, for the build's target (and inlined into its AVX2 twin).
#[inline(always)]
pub(super) fn pixel_triangles_in_for_target(
    f: &PixelFrustum,
    (tile, bounds): (&[Prepared], &[ScreenBounds]),
    (px, py): (f64, f64),
    out: &mut Vec<Candidate>,
) -> bool {
    out.clear();
    let (px, py) = (px as f32, py as f32);
    for (t, b) in tile.iter().zip(bounds) {
        if !b.meets(px, py) {
            continue;
        }
        // `candidate`'s tests in its order, on the prepared values.
        if f.meets_widened(t.lo, t.hi)
            && f.corners_may_meet(&t.corners)
            && f.barycentrics_pass(&t.barycentric)
        {
            out.push(Candidate {
                tenter: f.entry(t.near),
                slot: t.slot,
                bounds: *b,
            });
        }
    }
    sort_candidates(out);
    out.len() <= MAX_CANDIDATES
}

/// Sorted by entry bound, then slot.
pub(super) fn sort_candidates(out: &mut [Candidate]) {
    out.sort_unstable_by(|a, b| a.tenter.total_cmp(&b.tenter).then(a.slot.cmp(&b.slot)));
}

/// Calls `visit(slot)` for every triangle of the leaves of `r`'s BVH whose boxes (widened by
/// the margin) may meet `f`; `false` once those leaves hold more than `max` triangles, or when
/// the BVH is deeper than the stack.
#[inline(always)]
pub(super) fn reached_leaves(
    r: &Renderer,
    f: &PixelFrustum,
    max: usize,
    mut visit: impl FnMut(u32),
) -> bool {
    let nodes = &r.bvh.nodes;
    if nodes.is_empty() {
        return true;
    }
    if r.depth + 2 > STACK {
        return false;
    }
    let mut stack = [0u32; STACK];
    let mut sp = 0usize;
    if f.inside(nodes[0].aabb.min, nodes[0].aabb.max).is_some() {
        stack[0] = 0;
        sp = 1;
    }
    let mut triangles = 0usize;
    while sp > 0 {
        sp -= 1;
        let node = &nodes[stack[sp] as usize];
        if node.prim_count > 0 {
            triangles += node.prim_count as usize;
            if triangles > max {
                return false;
            }
            for slot in node.first_index..node.first_index + node.prim_count {
                visit(slot);
            }
            continue;
        }
        let li = node.first_index as usize;
        for c in [li, li + 1] {
            let child = &nodes[c];
            if sp < STACK && f.inside(child.aabb.min, child.aabb.max).is_some() {
                stack[sp] = c as u32;
                sp += 1;
            }
        }
    }
    true
}

/// Triangle `slot` as a candidate of frustum `f`, when its box (widened) meets `f` and its
/// corners are not all behind one side plane — and, with `barycentric`, when the barycentric
/// test may pass for some ray of `f`.
#[inline(always)]
pub(super) fn candidate(
    r: &Renderer,
    f: &PixelFrustum,
    slot: u32,
    barycentric: bool,
) -> Option<Candidate> {
    let t = &r.rt[slot as usize];
    let (v, ulps, lo, hi) = triangle_box(t);
    let tenter = f.reaches(lo, hi)?;
    // A thin or diagonal triangle's box can meet the frustum where the triangle does not: cull
    // it when all three corners are behind one side plane.
    let keep = f.may_meet_triangle(v, ulps) && (!barycentric || f.barycentrics_may_pass(t));
    keep.then_some(Candidate {
        tenter,
        slot,
        bounds: ScreenBounds::ALL,
    })
}
