//! The triangle kernels: one triangle against every lane of a packet (Möller–Trumbore, SoA),
//! and a list of candidate triangles against a packet.

use glam::Vec4;

use super::candidates::Candidate;
use super::screen::ScreenBounds;
use super::traverse::fmax;
use super::{Packet, F, LANES, LANES_X, LANES_Y};
use crate::render::lanes::Lanes;
#[cfg(target_arch = "x86_64")]
use crate::render::lanes::{Avx2, F8};
use crate::render::{Hit, Renderer};

/// Barycentric tolerance of the triangle test (see [`intersect`]).
pub(super) const EDGE_EPS: f32 = 1e-6;

/// A lane without a hit.
pub(super) const NO_SLOT: u32 = u32::MAX;

/// Each lane's closest hit so far: distance, BVH slot and barycentrics.
pub(crate) struct Closest {
    pub(super) tmax: F,
    slot: [u32; LANES],
    hu: F,
    hv: F,
}

impl Closest {
    /// No hits yet: active lanes search to infinity, inactive ones nowhere.
    #[inline(always)]
    pub(crate) fn new(p: &Packet) -> Self {
        let mut tmax = [f32::NEG_INFINITY; LANES];
        for (l, t) in tmax.iter_mut().enumerate() {
            if p.active & (1 << l) != 0 {
                *t = f32::INFINITY;
            }
        }
        Self {
            tmax,
            slot: [NO_SLOT; LANES],
            hu: [0.0; LANES],
            hv: [0.0; LANES],
        }
    }

    /// The largest current hit distance over the lanes.
    #[inline(always)]
    pub(super) fn far(&self) -> f32 {
        let mut far = f32::NEG_INFINITY;
        for &t in &self.tmax {
            far = fmax(far, t);
        }
        far
    }

    /// The hits as [`Hit`]s ([`Hit::MISS`] where a lane found none).
    #[inline(always)]
    pub(crate) fn write(&self, out: &mut [Hit; LANES]) {
        for (l, o) in out.iter_mut().enumerate() {
            *o = if self.slot[l] != NO_SLOT {
                Hit {
                    slot: self.slot[l],
                    t: self.tmax[l],
                    u: self.hu[l],
                    v: self.hv[l],
                }
            } else {
                Hit::MISS
            };
        }
    }
}

/// Intersects BVH slot `s` with every lane (obvhs `RtTriangle::intersect`, SoA), `V::W`
/// lanes at a time ([`Lanes`]), each operation in the same order as the scalar formula, so
/// every lane gets the same bits as it.
#[inline(always)]
pub(super) fn intersect<V: Lanes>(
    isa: V::Token,
    r: &Renderer,
    s: usize,
    p: &Packet,
    hits: &mut Closest,
) {
    intersect_beyond::<V>(isa, r, s, p, f32::NEG_INFINITY, hits);
}

/// [`intersect`] for a triangle no lane can hit before `tenter`: a group of lanes whose
/// hits are all nearer than that is skipped (it could take no hit from it: `t ≥ tenter >
/// tmax`, not even a tie).
#[inline(always)]
pub(super) fn intersect_beyond<V: Lanes>(
    isa: V::Token,
    r: &Renderer,
    s: usize,
    p: &Packet,
    tenter: f32,
    hits: &mut Closest,
) {
    intersect_rows::<V>(isa, r, s, p, tenter, (0, LANES_Y - 1), hits);
}

/// [`intersect_beyond`] on the lane groups that hold some of the packet's sample rows
/// `rows.0 ..= rows.1` (a group of `V::W` lanes holds `V::W / LANES_X` rows): the others
/// keep their hits. The same arithmetic on every lane it tests.
#[inline(always)]
pub(crate) fn intersect_rows<V: Lanes>(
    isa: V::Token,
    r: &Renderer,
    s: usize,
    p: &Packet,
    tenter: f32,
    rows: (usize, usize),
    hits: &mut Closest,
) {
    let Closest { tmax, slot, hu, hv } = hits;
    let tri = &r.rt[s];
    let c = tri.v0 - p.origin;
    let (e1, e2, ng) = (tri.e1, tri.e2, tri.ng);
    let ngc = V::splat(isa, ng.dot(c));
    let (cx, cy, cz) = (V::splat(isa, c.x), V::splat(isa, c.y), V::splat(isa, c.z));
    let (e1x, e1y, e1z) = (
        V::splat(isa, e1.x),
        V::splat(isa, e1.y),
        V::splat(isa, e1.z),
    );
    let (e2x, e2y, e2z) = (
        V::splat(isa, e2.x),
        V::splat(isa, e2.y),
        V::splat(isa, e2.z),
    );
    let (ngx, ngy, ngz) = (
        V::splat(isa, ng.x),
        V::splat(isa, ng.y),
        V::splat(isa, ng.z),
    );
    let s32 = s as u32;
    let (eps, one, zero) = (
        V::splat(isa, -EDGE_EPS),
        V::splat(isa, 1.0),
        V::splat(isa, 0.0),
    );
    for g in (0..LANES).step_by(V::W) {
        if (g + V::W - 1) / LANES_X < rows.0 || g / LANES_X > rows.1 {
            continue;
        }
        let tm = V::load(isa, &tmax[g..]);
        if V::bits(tm.ge(V::splat(isa, tenter))) == 0 {
            continue;
        }
        let (dx, dy, dz) = (
            V::load(isa, &p.dx[g..]),
            V::load(isa, &p.dy[g..]),
            V::load(isa, &p.dz[g..]),
        );
        // r = d × c
        let rx = dy * cz - dz * cy;
        let ry = dz * cx - dx * cz;
        let rz = dx * cy - dy * cx;
        let inv_det = one / (dx * ngx + dy * ngy + dz * ngz);
        let u = (rx * e2x + ry * e2y + rz * e2z) * inv_det;
        let v = (rx * e1x + ry * e1y + rz * e1z) * inv_det;
        let w = one - u - v;
        // Watertight in practice: Möller–Trumbore's rounding can let a ray through the shared
        // edge or vertex of two triangles (both tests fail by an ulp) onto the back of the
        // object; a tolerance of EDGE_EPS in barycentric units closes those cracks (a ray
        // within it of an edge hits both triangles at the same t and the lower slot wins).
        let inside = V::and(V::and(u.ge(eps), v.ge(eps)), w.ge(eps));
        let t = inv_det * ngc;
        let valid = V::and(V::and(inside, inv_det.ne(zero)), t.ge(zero));
        let mut take = V::bits(V::and(valid, t.lt(tm)));
        // A tie in t (a ray through a shared edge) goes to the lower slot.
        let ties = V::bits(V::and(valid, t.eq(tm)));
        if ties != 0 {
            for k in 0..V::W {
                if ties & (1 << k) != 0 && s32 < slot[g + k] {
                    take |= 1 << k;
                }
            }
        }
        if take == 0 {
            continue;
        }
        let mask = V::mask_of(isa, take);
        V::select(mask, t, tm).store(&mut tmax[g..]);
        V::select(mask, u, V::load(isa, &hu[g..])).store(&mut hu[g..]);
        V::select(mask, v, V::load(isa, &hv[g..])).store(&mut hv[g..]);
        for k in 0..V::W {
            if take & (1 << k) != 0 {
                slot[g + k] = s32;
            }
        }
    }
}

/// Closest hits of the packet's active rays among the triangles `candidates` (from
/// [`pixel_triangles`] for a frustum holding every ray of the packet): the same as [`trace`]'s,
/// since the candidates include every triangle any of the rays can hit and ties go to the
/// lower slot — except where [`trace`]'s ray–box tests round a ray grazing a box's face out of
/// it (rare: a few rays of a bake): the candidates, tested without boxes, keep that hit.
/// `within`: an image rectangle holding every ray of the packet (e.g. its cell of the pixel;
/// [`ScreenBounds::ALL`] for any packet); candidates whose bounds miss it are skipped.
pub(crate) fn trace_candidates(
    r: &Renderer,
    candidates: &[Candidate],
    within: &ScreenBounds,
    p: &Packet,
    out: &mut [Hit; LANES],
) {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = Avx2::detect() {
        // SAFETY: the token proves the CPU has AVX2, all the twin enables.
        return unsafe { trace_candidates_avx2(avx2, r, candidates, within, p, out) };
    }
    trace_candidates_in::<Vec4>((), r, candidates, within, p, out)
}

/// [`trace_candidates`] compiled for AVX2, with eight-lane groups.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn trace_candidates_avx2(
    avx2: Avx2,
    r: &Renderer,
    candidates: &[Candidate],
    within: &ScreenBounds,
    p: &Packet,
    out: &mut [Hit; LANES],
) {
    trace_candidates_in::<F8>(avx2, r, candidates, within, p, out)
}

/// [`trace_candidates`] with `V::W`-lane groups.
#[inline(always)]
pub(crate) fn trace_candidates_in<V: Lanes>(
    isa: V::Token,
    r: &Renderer,
    candidates: &[Candidate],
    within: &ScreenBounds,
    p: &Packet,
    out: &mut [Hit; LANES],
) {
    let mut hits = Closest::new(p);
    if p.active != 0 {
        for c in candidates {
            // Sorted by entry: every later triangle is behind every lane's hit too.
            if c.tenter > hits.far() {
                break;
            }
            // A triangle whose image lies outside the packet's rectangle is not hit by any of
            // its rays (the bounds cover the plane test's slack, [`screen_bounds`]).
            if !c.bounds.overlaps(within) {
                continue;
            }
            intersect_beyond::<V>(isa, r, c.slot as usize, p, c.tenter, &mut hits);
        }
    }
    hits.write(out);
}
