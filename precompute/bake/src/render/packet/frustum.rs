//! The frustum of a pixel (or a tile of pixels) and its conservative tests against boxes and
//! triangles: what may be hit by some ray through the pixel.

use glam::{DVec3, Vec3A, Vec4};

/// Relative margin of [`PixelFrustum`]'s tests, far above `f32` rounding (≈ 6e-8 per
/// operation) and the 1e-6 barycentric tolerance of [`intersect`], so no hit is ever culled.
pub(super) const FRUSTUM_MARGIN: f32 = 1e-5;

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
    pub(super) fn reaches(&self, lo: Vec3A, hi: Vec3A) -> Option<f32> {
        let (lo, hi) = self.inside(lo, hi)?;
        Some(self.entry(near_length(lo, hi)))
    }

    /// The entry bound of a box whose point nearest the origin is `near` away.
    #[inline(always)]
    pub(super) fn entry(&self, near: f32) -> f32 {
        near / self.max_len * (1.0 - FRUSTUM_MARGIN)
    }

    /// Whether some ray of the frustum may hit the triangle `v` (its corners rebuilt to within
    /// `ulps` per axis): false only when all three corners lie behind one side plane by more
    /// than the margin, relative to their distance and the triangle's size, which covers
    /// [`intersect`]'s barycentric tolerance (1e-6 of an edge) and its rounding.
    #[inline(always)]
    pub(super) fn may_meet_triangle(&self, v: [Vec3A; 3], ulps: Vec3A) -> bool {
        self.corners_may_meet(&Corners::of(self.origin, v, ulps))
    }

    /// [`Self::may_meet_triangle`] of the corners `c` (relative to the origin, with their
    /// slacks).
    #[inline(always)]
    pub(super) fn corners_may_meet(&self, c: &Corners) -> bool {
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
    pub(super) fn barycentrics_may_pass(&self, t: &obvhs::rt_triangle::RtTriangle) -> bool {
        self.barycentrics_pass(&Barycentric::of(self.origin, t))
    }

    /// [`Self::barycentrics_may_pass`] of the triangle's prepared vectors `b`.
    #[inline(always)]
    pub(super) fn barycentrics_pass(&self, b: &Barycentric) -> bool {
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
    pub(super) fn inside(&self, lo: Vec3A, hi: Vec3A) -> Option<(Vec3A, Vec3A)> {
        let (lo, hi) = widen(self.origin, lo, hi);
        self.meets_widened(lo, hi).then_some((lo, hi))
    }

    /// [`Self::inside`]'s plane test of a box already widened and relative to the origin.
    #[inline(always)]
    pub(super) fn meets_widened(&self, lo: Vec3A, hi: Vec3A) -> bool {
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
pub(super) fn widen(origin: Vec3A, lo: Vec3A, hi: Vec3A) -> (Vec3A, Vec3A) {
    let pad = (hi - lo + (hi - origin).abs().max((lo - origin).abs())) * FRUSTUM_MARGIN;
    (lo - pad - origin, hi + pad - origin)
}

/// The distance from the origin to the nearest point of the box `[lo, hi]` (relative to it).
#[inline(always)]
pub(super) fn near_length(lo: Vec3A, hi: Vec3A) -> f32 {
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
    pub(super) fn of(origin: Vec3A, v: [Vec3A; 3], ulps: Vec3A) -> Self {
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
    pub(super) fn of(origin: Vec3A, t: &obvhs::rt_triangle::RtTriangle) -> Self {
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
