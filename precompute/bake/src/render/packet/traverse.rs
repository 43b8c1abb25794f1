//! The BVH traversal of a packet: slab tests of each node's box against every lane, nearer
//! child first, the triangles of reached leaves by the kernels of module `intersect`.

use glam::{Vec3A, Vec4};

use super::intersect::{intersect, Closest};
use super::{Packet, F, LANES};
use crate::render::lanes::Lanes;
#[cfg(target_arch = "x86_64")]
use crate::render::lanes::{Avx2, F8};
use crate::render::{Hit, Renderer};

/// Traversal stack entries (a depth-first BVH2 traversal needs at most depth + 1).
pub(super) const STACK: usize = 256;

/// `min` for values that are never NaN (slab distances: finite products, ±∞): one `minps`,
/// where `f32::min`'s NaN handling costs several instructions per lane. Without NaNs it gives
/// the same value as `f32::min` (up to the sign of a zero, which no comparison here sees).
#[inline(always)]
pub(super) fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `max` for values that are never NaN (see [`fmin`]).
#[inline(always)]
pub(super) fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// obvhs's `safe_inverse`: `1/x`, with `±1/ε` for |x| ≤ ε.
#[inline(always)]
pub(super) fn safe_inverse(x: f32) -> f32 {
    if x.abs() <= f32::EPSILON {
        x.signum() / f32::EPSILON
    } else {
        1.0 / x
    }
}

/// Lanes whose ray enters the box `[lo, hi]` (given relative to the origin) before its
/// current `tmax`; also the smallest entry distance over those lanes. `V::W` lanes at a time
/// ([`Lanes`]), whose `min`/`max` are [`fmin`]/[`fmax`] (`minps`/`maxps` on x86-64).
#[inline(always)]
pub(super) fn box_mask<V: Lanes>(
    isa: V::Token,
    lo: Vec3A,
    hi: Vec3A,
    ix: &F,
    iy: &F,
    iz: &F,
    tmax: &F,
) -> (u32, f32) {
    let mut mask = 0u32;
    let mut tmin = V::splat(isa, f32::INFINITY);
    let s = |x| V::splat(isa, x);
    for g in (0..LANES).step_by(V::W) {
        let (ix, iy, iz) = (
            V::load(isa, &ix[g..]),
            V::load(isa, &iy[g..]),
            V::load(isa, &iz[g..]),
        );
        let (x0, x1) = (ix * s(lo.x), ix * s(hi.x));
        let (y0, y1) = (iy * s(lo.y), iy * s(hi.y));
        let (z0, z1) = (iz * s(lo.z), iz * s(hi.z));
        let tn = x0.min(x1).max(y0.min(y1)).max(z0.min(z1)).max(s(0.0));
        let tf = x0
            .max(x1)
            .min(y0.max(y1))
            .min(z0.max(z1))
            .min(V::load(isa, &tmax[g..]));
        let ok = tn.le(tf);
        mask |= V::bits(ok) << g;
        tmin = tmin.min(V::select(ok, tn, s(f32::INFINITY)));
    }
    (mask, tmin.min_element())
}

/// The packet's inverse directions as intervals over its active lanes:
/// `[x_min, y_min, z_min, x_max, y_max, z_max]`.
pub(super) type InvBounds = [f32; 6];

/// Whether some active lane of the packet may enter the box `[lo, hi]` (relative to the
/// origin) before `tfar`, the largest current `tmax` of the packet — a conservative interval
/// test done once per node for the whole packet (Wald et al. 2001; Boulos et al. 2007's
/// interval arithmetic). For a lane with inverse direction `i` in `[a, b]`, the rounded product
/// `lo·i` lies between `lo·a` and `lo·b` (rounding is monotone), so every lane's slab entry
/// is at least the smallest of the four corner products and its exit at most the largest:
/// when the largest entry bound exceeds the smallest exit bound no lane of [`box_mask`] can
/// pass. Exact culling, never a changed result.
#[inline(always)]
pub(super) fn packet_may_hit(lo: Vec3A, hi: Vec3A, ib: &InvBounds, tfar: f32) -> bool {
    let axis = |lo: f32, hi: f32, a: f32, b: f32| {
        let (p, q, r, s) = (lo * a, lo * b, hi * a, hi * b);
        (fmin(fmin(p, q), fmin(r, s)), fmax(fmax(p, q), fmax(r, s)))
    };
    let (nx, fx) = axis(lo.x, hi.x, ib[0], ib[3]);
    let (ny, fy) = axis(lo.y, hi.y, ib[1], ib[4]);
    let (nz, fz) = axis(lo.z, hi.z, ib[2], ib[5]);
    let tn = fmax(fmax(fmax(nx, ny), nz), 0.0);
    let tf = fmin(fmin(fmin(fx, fy), fz), tfar);
    tn <= tf
}

/// [`box_mask`] of a child node, after the packet-wide [`packet_may_hit`] test.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn child_mask<V: Lanes>(
    isa: V::Token,
    c: &obvhs::bvh2::node::Bvh2Node,
    o: Vec3A,
    ib: &InvBounds,
    far: f32,
    ix: &F,
    iy: &F,
    iz: &F,
    tmax: &F,
) -> (u32, f32) {
    let (lo, hi) = (c.aabb.min - o, c.aabb.max - o);
    if packet_may_hit(lo, hi, ib, far) {
        box_mask::<V>(isa, lo, hi, ix, iy, iz, tmax)
    } else {
        (0, f32::INFINITY)
    }
}

/// Closest hits of the packet's active rays (inactive lanes get [`Hit::MISS`]): eight lanes at
/// a time where the CPU has AVX2, else four; the same bits either way (module `lanes`).
pub(crate) fn trace(r: &Renderer, p: &Packet, out: &mut [Hit; LANES]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = Avx2::detect() {
        // SAFETY: the token proves the CPU has AVX2, all the twin enables.
        return unsafe { trace_avx2(avx2, r, p, out) };
    }
    trace_in::<Vec4>((), r, p, out)
}

/// [`trace`] compiled for AVX2, with eight-lane groups.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn trace_avx2(avx2: Avx2, r: &Renderer, p: &Packet, out: &mut [Hit; LANES]) {
    trace_in::<F8>(avx2, r, p, out)
}

/// [`trace`] with `V::W`-lane groups.
#[inline(always)]
pub(crate) fn trace_in<V: Lanes>(isa: V::Token, r: &Renderer, p: &Packet, out: &mut [Hit; LANES]) {
    if r.depth + 2 > STACK {
        // Deeper than the fixed stack: obvhs's own traversal, one ray at a time.
        for (lane, o) in out.iter_mut().enumerate() {
            *o = if p.active & (1 << lane) != 0 {
                r.trace_single(p.origin, p.dir(lane))
            } else {
                Hit::MISS
            };
        }
        return;
    }
    let mut ix = [0.0f32; LANES];
    let mut iy = [0.0f32; LANES];
    let mut iz = [0.0f32; LANES];
    let mut hits = Closest::new(p);
    for l in 0..LANES {
        ix[l] = safe_inverse(p.dx[l]);
        iy[l] = safe_inverse(p.dy[l]);
        iz[l] = safe_inverse(p.dz[l]);
    }
    let mut ib: InvBounds = [
        f32::INFINITY,
        f32::INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
    ];
    for l in 0..LANES {
        if p.active & (1 << l) != 0 {
            ib[0] = ib[0].min(ix[l]);
            ib[1] = ib[1].min(iy[l]);
            ib[2] = ib[2].min(iz[l]);
            ib[3] = ib[3].max(ix[l]);
            ib[4] = ib[4].max(iy[l]);
            ib[5] = ib[5].max(iz[l]);
        }
    }
    let nodes = &r.bvh.nodes;
    let o = p.origin;
    // Whole packets that miss the root box (most of a window around the object) stop here.
    let root_hit = !nodes.is_empty()
        && packet_may_hit(
            nodes[0].aabb.min - o,
            nodes[0].aabb.max - o,
            &ib,
            f32::INFINITY,
        );
    if p.active != 0 && root_hit {
        let mut stack: [(u32, f32); STACK] = [(0, 0.0); STACK];
        let mut sp = 0usize;
        let root = &nodes[0];
        let (m, t0) = box_mask::<V>(
            isa,
            root.aabb.min - o,
            root.aabb.max - o,
            &ix,
            &iy,
            &iz,
            &hits.tmax,
        );
        if m != 0 {
            stack[0] = (0, t0);
            sp = 1;
        }
        while sp > 0 {
            sp -= 1;
            let (ni, tenter) = stack[sp];
            // Skip a node every ray has since found a hit in front of.
            let far = hits.far();
            if tenter > far {
                continue;
            }
            let node = &nodes[ni as usize];
            if node.prim_count > 0 {
                let start = node.first_index as usize;
                let end = start + node.prim_count as usize;
                for s in start..end {
                    intersect::<V>(isa, r, s, p, &mut hits);
                }
                continue;
            }
            let li = node.first_index as usize;
            let (a, b) = (&nodes[li], &nodes[li + 1]);
            let (ma, ta) = child_mask::<V>(isa, a, o, &ib, far, &ix, &iy, &iz, &hits.tmax);
            let (mb, tb) = child_mask::<V>(isa, b, o, &ib, far, &ix, &iy, &iz, &hits.tmax);
            // Push the farther child first so the nearer one is visited next.
            let mut push = |idx: usize, t: f32, sp: &mut usize| {
                if *sp < stack.len() {
                    stack[*sp] = (idx as u32, t);
                    *sp += 1;
                }
            };
            match (ma != 0, mb != 0) {
                (true, true) => {
                    if ta <= tb {
                        push(li + 1, tb, &mut sp);
                        push(li, ta, &mut sp);
                    } else {
                        push(li, ta, &mut sp);
                        push(li + 1, tb, &mut sp);
                    }
                }
                (true, false) => push(li, ta, &mut sp),
                (false, true) => push(li + 1, tb, &mut sp),
                (false, false) => {}
            }
        }
    }
    hits.write(out);
}
