//! Where triangles lie on the image plane: bounds that let a pixel or a packet skip the
//! triangles whose image misses it.

use glam::{DVec3, Vec3A};

use super::candidates::triangle_box;
use super::frustum::FRUSTUM_MARGIN;
use crate::render::Renderer;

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
pub(super) const SCREEN_PAD: f64 = 1e-2;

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
