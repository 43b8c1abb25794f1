//! Packet traversal of the obvhs BVH2 for coherent primary rays (Wald et al. 2001's "any ray
//! hits the box" packets): 4 × 4 neighbouring samples share one origin, so a node's slab
//! offsets `bounds − origin` and a triangle's `v0 − origin` and `ng·(v0 − origin)` are computed
//! once per packet and only the per-ray products run across the 16 lanes (plain arrays that
//! the compiler vectorises; no `target-cpu` needed).
//!
//! Each lane's result is that of obvhs's single-ray `RtTriangle::intersect` (Möller–Trumbore,
//! the same arithmetic) with the closest hit kept, except that the edge test has a tolerance of
//! 1e-6 in barycentric units so rays cannot slip through shared edges; ties in `t` go to the
//! lower BVH slot, so the hit does not depend on traversal order or on which other rays share
//! the packet.

use glam::{DVec3, Vec3A, Vec4};

use super::lanes::Lanes;
#[cfg(target_arch = "x86_64")]
use super::lanes::{Avx2, F8};
use super::{Hit, Renderer};

/// Packet width in samples.
pub(crate) const LANES_X: usize = 4;
/// Packet height in samples.
pub(crate) const LANES_Y: usize = 4;
/// Rays per packet.
pub(crate) const LANES: usize = LANES_X * LANES_Y;

type F = [f32; LANES];

/// Traversal stack entries (a depth-first BVH2 traversal needs at most depth + 1).
const STACK: usize = 256;

/// Barycentric tolerance of the triangle test (see [`intersect`]).
const EDGE_EPS: f32 = 1e-6;

/// Up to [`LANES`] rays from one origin; unused lanes are inactive.
pub(crate) struct Packet {
    pub origin: Vec3A,
    pub dx: F,
    pub dy: F,
    pub dz: F,
    pub active: u32,
}

impl Packet {
    pub fn empty(origin: Vec3A) -> Self {
        Self {
            origin,
            dx: [0.0; LANES],
            dy: [0.0; LANES],
            dz: [1.0; LANES],
            active: 0,
        }
    }

    pub fn set(&mut self, lane: usize, d: Vec3A) {
        self.dx[lane] = d.x;
        self.dy[lane] = d.y;
        self.dz[lane] = d.z;
        self.active |= 1 << lane;
    }

    pub fn dir(&self, lane: usize) -> Vec3A {
        Vec3A::new(self.dx[lane], self.dy[lane], self.dz[lane])
    }
}

/// `min` for values that are never NaN (slab distances: finite products, ±∞): one `minps`,
/// where `f32::min`'s NaN handling costs several instructions per lane. Without NaNs it gives
/// the same value as `f32::min` (up to the sign of a zero, which no comparison here sees).
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `max` for values that are never NaN (see [`fmin`]).
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// obvhs's `safe_inverse`: `1/x`, with `±1/ε` for |x| ≤ ε.
#[inline(always)]
fn safe_inverse(x: f32) -> f32 {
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
fn box_mask<V: Lanes>(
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
        let (ix, iy, iz) = (V::load(isa, &ix[g..]), V::load(isa, &iy[g..]), V::load(isa, &iz[g..]));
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
type InvBounds = [f32; 6];

/// Whether some active lane of the packet may enter the box `[lo, hi]` (relative to the
/// origin) before `tfar`, the largest current `tmax` of the packet — a conservative interval
/// test done once per node for the whole packet (Wald et al. 2001; Boulos et al. 2007's
/// interval arithmetic). For a lane with inverse direction `i` in `[a, b]`, the rounded product
/// `lo·i` lies between `lo·a` and `lo·b` (rounding is monotone), so every lane's slab entry
/// is at least the smallest of the four corner products and its exit at most the largest:
/// when the largest entry bound exceeds the smallest exit bound no lane of [`box_mask`] can
/// pass. Exact culling, never a changed result.
#[inline(always)]
fn packet_may_hit(lo: Vec3A, hi: Vec3A, ib: &InvBounds, tfar: f32) -> bool {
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
fn child_mask<V: Lanes>(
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
        return trace_avx2(avx2, r, p, out);
    }
    trace_in::<Vec4>((), r, p, out)
}

/// [`trace`] compiled for AVX2, with eight-lane groups.
#[cfg(target_arch = "x86_64")]
fn trace_avx2(avx2: Avx2, r: &Renderer, p: &Packet, out: &mut [Hit; LANES]) {
    #[target_feature(enable = "avx2")]
    fn compiled(avx2: Avx2, r: &Renderer, p: &Packet, out: &mut [Hit; LANES]) {
        trace_in::<F8>(avx2, r, p, out)
    }
    // SAFETY: the token proves the CPU has AVX2.
    unsafe { compiled(avx2, r, p, out) }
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

/// A lane without a hit.
const NO_SLOT: u32 = u32::MAX;

/// Each lane's closest hit so far: distance, BVH slot and barycentrics.
pub(crate) struct Closest {
    tmax: F,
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
    fn far(&self) -> f32 {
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
fn intersect<V: Lanes>(isa: V::Token, r: &Renderer, s: usize, p: &Packet, hits: &mut Closest) {
    intersect_beyond::<V>(isa, r, s, p, f32::NEG_INFINITY, hits);
}

/// [`intersect`] for a triangle no lane can hit before `tenter`: a group of lanes whose
/// hits are all nearer than that is skipped (it could take no hit from it: `t ≥ tenter >
/// tmax`, not even a tie).
#[inline(always)]
fn intersect_beyond<V: Lanes>(
    isa: V::Token,
    r: &Renderer, s: usize, p: &Packet, tenter: f32, hits: &mut Closest) {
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
    let (e1x, e1y, e1z) = (V::splat(isa, e1.x), V::splat(isa, e1.y), V::splat(isa, e1.z));
    let (e2x, e2y, e2z) = (V::splat(isa, e2.x), V::splat(isa, e2.y), V::splat(isa, e2.z));
    let (ngx, ngy, ngz) = (V::splat(isa, ng.x), V::splat(isa, ng.y), V::splat(isa, ng.z));
    let s32 = s as u32;
    let (eps, one, zero) = (V::splat(isa, -EDGE_EPS), V::splat(isa, 1.0), V::splat(isa, 0.0));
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

/// Most triangles [`pixel_triangles`] looks at before it gives up: past it, the per-packet
/// traversal ([`trace`]) costs less than testing every candidate. (Since the tile lists, the
/// cell rectangles and the AVX2 kernels, 768 beats 192 and 4,096 on the bunny's far
/// distances: docs/benchmarks/bake.md.)
pub(crate) const MAX_CANDIDATES: usize = 768;

/// Relative margin of [`PixelFrustum`]'s tests, far above `f32` rounding (≈ 6e-8 per
/// operation) and the 1e-6 barycentric tolerance of [`intersect`], so no hit is ever culled.
const FRUSTUM_MARGIN: f32 = 1e-5;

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

/// The rays through one pixel: from `origin`, with directions in the convex hull of the four
/// corner directions (a pixel's samples `right·x − up·y + forward` are affine in (x, y), so
/// every one lies in the hull of the corners' up to rounding, which the margin covers).
pub(crate) struct PixelFrustum {
    origin: Vec3A,
    /// Inward unit normals of the four side planes through the origin, as one `Vec4` per
    /// axis (plane k in lane k): the four planes are tested at once.
    nx: Vec4,
    ny: Vec4,
    nz: Vec4,
    /// Longest corner direction: `t ≥ distance / max |d|` for a hit at that distance.
    max_len: f32,
    /// The corner directions in `f64`, one array per axis (corner k in lane k), and their
    /// lengths: what [`PixelFrustum::barycentrics_pass`] needs of them, computed once.
    corner_axes: [[f64; 4]; 3],
    corner_lengths: [f64; 4],
}

impl PixelFrustum {
    /// The frustum of the corner directions `corners`, in order around the pixel, whose side
    /// planes (through the origin, plane k between corners k and k + 1) have the normals
    /// `normals` (either sign; computed in `f64` from the camera's basis, not from the
    /// corners, whose cross products cancel: `Frame::square_frustum`).
    pub fn new(origin: Vec3A, corners: [Vec3A; 4], normals: [DVec3; 4]) -> Self {
        let centre = corners.iter().fold(DVec3::ZERO, |c, d| c + d.as_dvec3());
        let mut planes = [Vec3A::ZERO; 4];
        for (plane, n) in planes.iter_mut().zip(normals) {
            let n = n.normalize_or_zero();
            *plane = (if n.dot(centre) < 0.0 { -n } else { n }).as_vec3a();
        }
        let max_len = corners.iter().map(|c| c.length()).fold(0.0f32, f32::max);
        let d = corners.map(|c| c.as_dvec3());
        Self {
            origin,
            nx: Vec4::from_array(planes.map(|n| n.x)),
            ny: Vec4::from_array(planes.map(|n| n.y)),
            nz: Vec4::from_array(planes.map(|n| n.z)),
            max_len,
            corner_axes: [d.map(|d| d.x), d.map(|d| d.y), d.map(|d| d.z)],
            corner_lengths: d.map(|d| d.length()),
        }
    }

    /// Whether some ray of the frustum may meet the box `[lo, hi]` (widened by the margin), and
    /// a lower bound of the `t` at which it would.
    #[inline(always)]
    fn reaches(&self, lo: Vec3A, hi: Vec3A) -> Option<f32> {
        let (lo, hi) = self.inside(lo, hi)?;
        Some(self.entry(near_length(lo, hi)))
    }

    /// The entry bound of a box whose point nearest the origin is `near` away.
    #[inline(always)]
    fn entry(&self, near: f32) -> f32 {
        near / self.max_len * (1.0 - FRUSTUM_MARGIN)
    }

    /// Whether some ray of the frustum may hit the triangle `v` (its corners rebuilt to within
    /// `ulps` per axis): false only when all three corners lie behind one side plane by more
    /// than the margin, relative to their distance and the triangle's size, which covers
    /// [`intersect`]'s barycentric tolerance (1e-6 of an edge) and its rounding.
    #[inline(always)]
    fn may_meet_triangle(&self, v: [Vec3A; 3], ulps: Vec3A) -> bool {
        self.corners_may_meet(&Corners::of(self.origin, v, ulps))
    }

    /// [`Self::may_meet_triangle`] of the corners `c` (relative to the origin, with their
    /// slacks).
    #[inline(always)]
    fn corners_may_meet(&self, c: &Corners) -> bool {
        // Per plane (lane): whether this corner is behind it by more than the slack.
        let behind = |k: usize| {
            let p = c.p[k];
            let d = self.nx * p.x + self.ny * p.y + self.nz * p.z;
            d.cmplt(Vec4::splat(-c.slack[k]))
        };
        !(behind(0) & behind(1) & behind(2)).any()
    }

    /// Whether [`intersect`]'s barycentric test may pass for some ray of the frustum: false
    /// when one barycentric coordinate is below −[`EDGE_EPS`] for every direction in the
    /// frustum by a wide margin (the triangle's projection misses the pixel square).
    ///
    /// For a direction `d`, [`intersect`]'s `u = d·(c × e2) / d·ng`, `v = d·(c × e1) / d·ng`
    /// and `w = 1 − u − v` are ratios of linear functions of `d`. Where `d·ng` keeps its sign
    /// over the four corners it keeps it over their hull, and `u < −m` is then the linear
    /// condition `sign·(d·(c × e2) + m·d·ng) < 0`: it holds on the whole hull when it holds at
    /// the corners. The corners are evaluated in `f64`; the margin `m` is 1e-6 plus 1e-4 of the
    /// largest `|d|·|c|·(|e1| + |e2|) / |d·ng|` over the hull — the scale of a coordinate's
    /// rounding and of its change under a relative 1e-5 change of direction (the frustum
    /// margin), which leaves about ten times what `f32` rounding can move a coordinate. Grazing
    /// triangles (`|d·ng|` under 1e-3 of `|d|·|ng|` at some corner) are kept.
    #[inline]
    fn barycentrics_may_pass(&self, t: &obvhs::rt_triangle::RtTriangle) -> bool {
        self.barycentrics_pass(&Barycentric::of(self.origin, t))
    }

    /// [`Self::barycentrics_may_pass`] of the triangle's prepared vectors `b`.
    #[inline(always)]
    fn barycentrics_pass(&self, b: &Barycentric) -> bool {
        let Barycentric {
            ng,
            ce2,
            ce1,
            ng_len,
            c_len,
            e_len,
        } = *b;
        // Corner by corner as glam's `DVec3::dot` and `length` compute them (the same
        // operations in the same order), four corners per loop so that they vectorise.
        let [x, y, z] = &self.corner_axes;
        let dot =
            |v: DVec3| std::array::from_fn::<f64, 4, _>(|k| x[k] * v.x + y[k] * v.y + z[k] * v.z);
        let dets = dot(ng);
        // u·det, v·det and w·det: d·(c × e2) is (d × c)·e2, as intersect computes u.
        let (uns, vns) = (dot(ce2), dot(ce1));
        let lens = &self.corner_lengths;
        if (0..4).any(|k| dets[k].abs() < 1e-3 * lens[k] * ng_len) {
            return true;
        }
        let d_max = lens.iter().fold(0.0f64, |m, &l| m.max(l));
        let nums: [[f64; 3]; 4] =
            std::array::from_fn(|k| [uns[k], vns[k], dets[k] - uns[k] - vns[k]]);
        let sign = dets[0].signum();
        if dets.iter().any(|d| d.signum() != sign) {
            return true;
        }
        let det_min = dets.iter().fold(f64::INFINITY, |a, d| a.min(d.abs()));
        let m = 1e-6 + 1e-4 * d_max * c_len * e_len / det_min;
        !(0..3).any(|b| (0..4).all(|k| sign * nums[k][b] < -m * dets[k].abs()))
    }

    /// The box `[lo, hi]` widened by the margin and relative to the origin, when some ray of
    /// the frustum may meet it.
    #[inline(always)]
    fn inside(&self, lo: Vec3A, hi: Vec3A) -> Option<(Vec3A, Vec3A)> {
        let (lo, hi) = widen(self.origin, lo, hi);
        self.meets_widened(lo, hi).then_some((lo, hi))
    }

    /// [`Self::inside`]'s plane test of a box already widened and relative to the origin.
    #[inline(always)]
    fn meets_widened(&self, lo: Vec3A, hi: Vec3A) -> bool {
        // Per plane (lane) n, the box corner p farthest along n: the box is outside when even
        // it is behind (by more than the margin; |p|₁ ≥ |p|₂, so the test only rejects less).
        let zero = Vec4::ZERO;
        let px = Vec4::select(self.nx.cmpge(zero), Vec4::splat(hi.x), Vec4::splat(lo.x));
        let py = Vec4::select(self.ny.cmpge(zero), Vec4::splat(hi.y), Vec4::splat(lo.y));
        let pz = Vec4::select(self.nz.cmpge(zero), Vec4::splat(hi.z), Vec4::splat(lo.z));
        let d = self.nx * px + self.ny * py + self.nz * pz;
        let l1 = px.abs() + py.abs() + pz.abs();
        !d.cmplt(-FRUSTUM_MARGIN * l1).any()
    }
}

/// The box `[lo, hi]` widened by the frustum margin and relative to `origin` (the part of
/// [`PixelFrustum::inside`] that does not depend on the pixel).
#[inline(always)]
fn widen(origin: Vec3A, lo: Vec3A, hi: Vec3A) -> (Vec3A, Vec3A) {
    let pad = (hi - lo + (hi - origin).abs().max((lo - origin).abs())) * FRUSTUM_MARGIN;
    (lo - pad - origin, hi + pad - origin)
}

/// The distance from the origin to the nearest point of the box `[lo, hi]` (relative to it).
#[inline(always)]
fn near_length(lo: Vec3A, hi: Vec3A) -> f32 {
    Vec3A::ZERO.clamp(lo, hi).length()
}

/// A triangle's corners relative to the origin and the slack of each
/// ([`PixelFrustum::may_meet_triangle`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Corners {
    p: [Vec3A; 3],
    slack: [f32; 3],
}

impl Corners {
    /// The corners `v` (rebuilt to within `ulps` per axis) seen from `origin`.
    #[inline(always)]
    fn of(origin: Vec3A, v: [Vec3A; 3], ulps: Vec3A) -> Self {
        let p = v.map(|v| v - origin);
        let size = (p[1] - p[0]).abs().max((p[2] - p[0]).abs()).element_sum();
        let pad = ulps.element_sum();
        let slack = p.map(|p| FRUSTUM_MARGIN * (p.abs().element_sum() + size) + pad);
        Self { p, slack }
    }
}

/// A triangle's vectors for [`PixelFrustum::barycentrics_may_pass`] in `f64` (`c = v0 −
/// origin`, `ng`, `c × e2`, `c × e1`) and the lengths `|ng|`, `|c|`, `|e1| + |e2|`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Barycentric {
    ng: DVec3,
    ce2: DVec3,
    ce1: DVec3,
    ng_len: f64,
    c_len: f64,
    e_len: f64,
}

impl Barycentric {
    #[inline(always)]
    fn of(origin: Vec3A, t: &obvhs::rt_triangle::RtTriangle) -> Self {
        let c = (t.v0 - origin).as_dvec3();
        let (e1, e2, ng) = (t.e1.as_dvec3(), t.e2.as_dvec3(), t.ng.as_dvec3());
        Self {
            ng,
            ce2: c.cross(e2),
            ce1: c.cross(e1),
            ng_len: ng.length(),
            c_len: c.length(),
            e_len: e1.length() + e2.length(),
        }
    }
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
fn triangle_box(t: &obvhs::rt_triangle::RtTriangle) -> ([Vec3A; 3], Vec3A, Vec3A, Vec3A) {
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

/// The camera's image plane as [`Frame`](super::Frame) holds it (`right / f`, `up / f`,
/// `forward`, the same `f32` vectors its pixel frustums are built from), in `f64`, for
/// [`screen_bounds`].
pub(crate) struct Screen {
    pub origin: Vec3A,
    pub right: DVec3,
    pub up: DVec3,
    pub forward: DVec3,
}

/// Added to every [`ScreenBounds`] (pixels): covers their rounding to `f32` (an ulp of a
/// coordinate below 2¹⁴ px is under 1e-3 px) with room to spare.
const SCREEN_PAD: f64 = 1e-2;

/// Where a triangle's corners lie on the image plane, widened so that [`pixel_triangles_in`]
/// can skip it for a pixel without running [`candidate`]: a pixel square outside these bounds
/// has one side plane that all three corners are behind by at least twice
/// [`PixelFrustum::may_meet_triangle`]'s slack, so that test culls the triangle too (see
/// [`screen_bounds`]). The first test costs four comparisons, where [`candidate`] costs a box
/// test, a plane test and an `f64` barycentric test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ScreenBounds {
    /// Image `x` range (pixels, as in `Frame::direction`).
    x: [f32; 2],
    /// Image `y` range (pixels, down).
    y: [f32; 2],
}

impl ScreenBounds {
    /// Bounds that never skip.
    pub const ALL: Self = Self {
        x: [f32::NEG_INFINITY, f32::INFINITY],
        y: [f32::NEG_INFINITY, f32::INFINITY],
    };

    /// The image rectangle `[x0, x1] × [y0, y1]` (pixels, as in `Frame::direction`).
    pub(crate) fn rect(x: [f32; 2], y: [f32; 2]) -> Self {
        Self { x, y }
    }

    /// Image `x` range `[x0, x1]` (pixels, as in `Frame::direction`).
    pub(crate) fn x(&self) -> [f32; 2] {
        self.x
    }

    /// Image `y` range `[y0, y1]` (pixels, down).
    pub(crate) fn y(&self) -> [f32; 2] {
        self.y
    }

    /// Whether the pixel square `[px, px + 1] × [py, py + 1]` meets the bounds.
    #[inline(always)]
    pub(crate) fn meets(&self, px: f32, py: f32) -> bool {
        self.overlaps(&Self::rect([px, px + 1.0], [py, py + 1.0]))
    }

    /// Whether the rectangle `o` meets the bounds.
    #[inline(always)]
    pub(crate) fn overlaps(&self, o: &Self) -> bool {
        self.x[1] >= o.x[0] && self.x[0] <= o.x[1] && self.y[1] >= o.y[0] && self.y[0] <= o.y[1]
    }
}

/// The [`ScreenBounds`] of triangles `slots` of `r` for the pixels whose edges lie within
/// `reach = (max |x|, max |y|)` pixels of the principal point, into `out` (one per slot).
///
/// A pixel frustum's side plane at image `x = x₀` has the inward unit normal
/// `n ∝ (f, 0, −x₀)` in the camera's (right, up, forward) basis, so a point `p` at depth
/// `c = p·forward > 0` with image coordinate `x(p) = f·(p·right)/c` has
/// `n·p = c·(x(p) − x₀) / √(f² + x₀²)`: it is behind the plane by more than a slack `s` exactly
/// when `x(p) < x₀ − s·√(f² + x₀²)/c` (and likewise for the other three sides and for `y`).
/// Each corner's bound is widened by twice [`PixelFrustum::may_meet_triangle`]'s slack for that
/// corner, taken at the largest `|x₀|` of the reach, plus [`SCREEN_PAD`]. The factor 2 leaves
/// that test's own rounding (its `f32` normals and products, a few 1e-7 of `|p|`, against a
/// slack of at least 1e-5 of `|p|₁`) and the basis' rounding here far inside the margin. A
/// triangle with a corner near or behind the eye plane gets [`ScreenBounds::ALL`].
pub(crate) fn screen_bounds(
    r: &Renderer,
    screen: &Screen,
    slots: &[u32],
    reach: (f64, f64),
    out: &mut Vec<ScreenBounds>,
) {
    let projector = Projector::new(screen, reach);
    out.clear();
    out.extend(slots.iter().map(|&slot| projector.bounds(r, slot)));
}

/// [`screen_bounds`]' constants for one image plane and reach.
pub(crate) struct Projector<'a> {
    screen: &'a Screen,
    /// `f²` for `x` and `y` (`1 / |right|²`, `1 / |up|²`).
    f2: (f64, f64),
    /// `√(f² + reach²)` for `x` and `y`.
    g: (f64, f64),
}

impl<'a> Projector<'a> {
    /// For the pixels whose edges lie within `reach = (max |x|, max |y|)` of the principal
    /// point ([`screen_bounds`]).
    pub(crate) fn new(screen: &'a Screen, reach: (f64, f64)) -> Self {
        let (fx2, fy2) = (
            1.0 / screen.right.length_squared(),
            1.0 / screen.up.length_squared(),
        );
        Self {
            screen,
            f2: (fx2, fy2),
            g: (
                (fx2 + reach.0 * reach.0).sqrt(),
                (fy2 + reach.1 * reach.1).sqrt(),
            ),
        }
    }

    /// The image plane.
    pub(crate) fn screen(&self) -> &'a Screen {
        self.screen
    }

    /// The image point `(x, y)` of `q` (relative to the origin) and its depth `q·forward`;
    /// `None` for a point that is not finite or lies near or behind the eye plane.
    #[inline(always)]
    pub(crate) fn image(&self, q: DVec3) -> Option<(f64, f64, f64)> {
        let (screen, (fx2, fy2)) = (self.screen, self.f2);
        let c = q.dot(screen.forward);
        if !q.is_finite() || c <= 1e-3 * q.length() {
            return None;
        }
        Some((
            q.dot(screen.right) * fx2 / c,
            -q.dot(screen.up) * fy2 / c,
            c,
        ))
    }

    /// The [`ScreenBounds`] of triangle `slot` of `r`.
    #[inline]
    pub(crate) fn bounds(&self, r: &Renderer, slot: u32) -> ScreenBounds {
        let (screen, (gx, gy)) = (self.screen, self.g);
        let t = &r.rt[slot as usize];
        // As in `candidate` and `may_meet_triangle`, bit for bit.
        let (v, ulps, _, _) = triangle_box(t);
        let p = v.map(|v| v - screen.origin);
        let size = (p[1] - p[0]).abs().max((p[2] - p[0]).abs()).element_sum();
        let pad = f64::from(ulps.element_sum());
        let (mut x, mut y) = (
            [f64::INFINITY, f64::NEG_INFINITY],
            [f64::INFINITY, f64::NEG_INFINITY],
        );
        for p in p {
            let slack =
                2.0 * (f64::from(FRUSTUM_MARGIN) * f64::from(p.abs().element_sum() + size) + pad);
            let Some((sx, sy, c)) = self.image(p.as_dvec3()) else {
                return ScreenBounds::ALL;
            };
            let (mx, my) = (slack * gx / c + SCREEN_PAD, slack * gy / c + SCREEN_PAD);
            x = [x[0].min(sx - mx), x[1].max(sx + mx)];
            y = [y[0].min(sy - my), y[1].max(sy + my)];
        }
        ScreenBounds {
            x: x.map(|v| v as f32),
            y: y.map(|v| v as f32),
        }
    }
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
    if let Some(avx2) = Avx2::detect() {
        return pixel_triangles_in_avx2(avx2, f, tile, pixel, out);
    }
    pixel_triangles_in_for_target(f, tile, pixel, out)
}

/// [`pixel_triangles_in`] compiled for AVX2 (four `f64` lanes for the barycentric test's
/// corners; the same operations, so the same list).
#[cfg(target_arch = "x86_64")]
fn pixel_triangles_in_avx2(
    _: Avx2,
    f: &PixelFrustum,
    tile: (&[Prepared], &[ScreenBounds]),
    pixel: (f64, f64),
    out: &mut Vec<Candidate>,
) -> bool {
    #[target_feature(enable = "avx2")]
    fn compiled(
        f: &PixelFrustum,
        tile: (&[Prepared], &[ScreenBounds]),
        pixel: (f64, f64),
        out: &mut Vec<Candidate>,
    ) -> bool {
        pixel_triangles_in_for_target(f, tile, pixel, out)
    }
    // SAFETY: the token proves the CPU has AVX2.
    unsafe { compiled(f, tile, pixel, out) }
}

/// [`pixel_triangles_in`]'s body, for the build's target (and inlined into its AVX2 twin).
#[inline(always)]
fn pixel_triangles_in_for_target(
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
fn sort_candidates(out: &mut [Candidate]) {
    out.sort_unstable_by(|a, b| a.tenter.total_cmp(&b.tenter).then(a.slot.cmp(&b.slot)));
}

/// Calls `visit(slot)` for every triangle of the leaves of `r`'s BVH whose boxes (widened by
/// the margin) may meet `f`; `false` once those leaves hold more than `max` triangles, or when
/// the BVH is deeper than the stack.
#[inline(always)]
fn reached_leaves(r: &Renderer, f: &PixelFrustum, max: usize, mut visit: impl FnMut(u32)) -> bool {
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
fn candidate(r: &Renderer, f: &PixelFrustum, slot: u32, barycentric: bool) -> Option<Candidate> {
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
        return trace_candidates_avx2(avx2, r, candidates, within, p, out);
    }
    trace_candidates_in::<Vec4>((), r, candidates, within, p, out)
}

/// [`trace_candidates`] compiled for AVX2, with eight-lane groups.
#[cfg(target_arch = "x86_64")]
fn trace_candidates_avx2(
    avx2: Avx2,
    r: &Renderer,
    candidates: &[Candidate],
    within: &ScreenBounds,
    p: &Packet,
    out: &mut [Hit; LANES],
) {
    #[target_feature(enable = "avx2")]
    fn compiled(
        avx2: Avx2,
        r: &Renderer,
        candidates: &[Candidate],
        within: &ScreenBounds,
        p: &Packet,
        out: &mut [Hit; LANES],
    ) {
        trace_candidates_in::<F8>(avx2, r, candidates, within, p, out)
    }
    // SAFETY: the token proves the CPU has AVX2.
    unsafe { compiled(avx2, r, candidates, within, p, out) }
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
