//! `camera` stage: the 24 rhombicuboctahedron views, the reference projection and the
//! per-distance square image window of SPEC §1.
//!
//! Qu & Meyer (§2) place "a sphere of cameras at the vertices of a rhombicuboctahedron"; SPEC §1
//! fixes the rest: the cameras look at the centre of the reference's bounding sphere from `D·R`
//! away, with a perspective projection of vertical field of view `fov_y` on a viewport of `H`
//! pixels, and only the square window of side `N = ceil(2·r_px·1.1) + 16` around the principal
//! point is rendered, so a pixel is the size it really has on screen at that distance.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// The bounding sphere the cameras are placed from, owned by [`crate::scene`] (re-exported for
/// the callers of `camera::Bounds`).
pub use crate::scene::Bounds;

/// Errors from building a camera.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// The camera distance (in bounding radii) must be finite and greater than 1.
    #[error("camera distance D = {0} bounding radii is invalid: it must be finite and > 1")]
    Distance(f64),
    /// The view direction must be finite and non-zero.
    #[error("view direction {0:?} is invalid: it must be finite and non-zero")]
    View(Vec3),
    /// The projection is unusable.
    #[error("projection is invalid: fov_y = {fov_y_deg}° must be in (0, 180) and the viewport height {viewport_height} px must be > 0")]
    Projection {
        /// Vertical field of view in degrees.
        fov_y_deg: f64,
        /// Viewport height in pixels.
        viewport_height: u32,
    },
    /// The bounding sphere is unusable (empty model, non-finite or zero radius).
    #[error("bounding sphere (centre {center:?}, radius {radius}) is invalid: the radius must be finite and > 0")]
    Bounds {
        /// Sphere centre.
        center: Vec3,
        /// Sphere radius.
        radius: f32,
    },
}

/// The reference projection of SPEC §1: vertical field of view and viewport height.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Projection {
    /// Vertical field of view in degrees (SPEC §1 default 60°).
    pub fov_y_deg: f64,
    /// Viewport height in pixels (SPEC §1 default 1080).
    pub viewport_height: u32,
}

impl Default for Projection {
    fn default() -> Self {
        Self {
            fov_y_deg: 60.0,
            viewport_height: 1080,
        }
    }
}

impl Projection {
    /// Whether the projection is usable: `0 < fov_y < 180°` and `H > 0`.
    pub fn is_valid(&self) -> bool {
        self.fov_y_deg.is_finite()
            && self.fov_y_deg > 0.0
            && self.fov_y_deg < 180.0
            && self.viewport_height > 0
    }

    /// The focal length in pixels, `f = (H/2) / tan(fov_y/2)` (SPEC §1).
    pub fn focal_px(&self) -> f64 {
        0.5 * f64::from(self.viewport_height) / (0.5 * self.fov_y_deg.to_radians()).tan()
    }

    /// The projected radius in pixels of the bounding sphere seen from `D` bounding radii,
    /// `r_px = (H/2) / tan(fov_y/2) / sqrt(D² − 1)` (SPEC §1); infinite for `D ≤ 1`.
    pub fn projected_radius_px(&self, distance_radii: f64) -> f64 {
        let s = distance_radii * distance_radii - 1.0;
        if s > 0.0 {
            self.focal_px() / s.sqrt()
        } else {
            f64::INFINITY
        }
    }

    fn check(&self) -> Result<(), CameraError> {
        if self.is_valid() {
            Ok(())
        } else {
            Err(CameraError::Projection {
                fov_y_deg: self.fov_y_deg,
                viewport_height: self.viewport_height,
            })
        }
    }
}

/// Refuses a bounding sphere the cameras cannot be placed from (empty model, non-finite or zero
/// radius).
fn check_bounds(bounds: &Bounds) -> Result<(), CameraError> {
    if bounds.center.is_finite() && bounds.radius.is_finite() && bounds.radius > 0.0 {
        Ok(())
    } else {
        Err(CameraError::Bounds {
            center: bounds.center,
            radius: bounds.radius,
        })
    }
}

/// The 24 view directions (unit vectors from the centre towards the camera) at the vertices of
/// a rhombicuboctahedron: all sign and cyclic permutations of `(1, 1, 1+√2)`, normalised
/// (SPEC §1; Qu & Meyer §2).
///
/// The order is the table format's canonical one, [`facetlod_tables::VIEW_DIRECTIONS`]: view
/// `k·8 + s` has its large component on axis `k` (0 = x, 1 = y, 2 = z) and bits 0, 1, 2 of `s`
/// negate x, y, z. Per-view table values use the same index.
pub fn view_directions() -> [Vec3; facetlod_tables::VIEW_COUNT] {
    facetlod_tables::VIEW_DIRECTIONS.map(Vec3::from)
}

/// Side `N` in pixels of the square window rendered at camera distance `D` (bounding radii):
/// `N = ceil(2·r_px·1.1) + 16`, clamped to the viewport height `H` (SPEC §1). An invalid
/// distance (`D ≤ 1` or not finite) gives `H`.
pub fn window_size(projection: &Projection, distance_radii: f64) -> usize {
    let h = projection.viewport_height as usize;
    if !distance_radii.is_finite() || distance_radii <= 1.0 || !projection.is_valid() {
        return h;
    }
    let r_px = projection.projected_radius_px(distance_radii);
    let n = (2.0 * r_px * 1.1).ceil() + 16.0; // SPEC §1: 10 % margin plus 8 px each side
    if n.is_finite() && n < h as f64 {
        n as usize
    } else {
        h
    }
}

/// A pinhole camera looking at the bounding sphere's centre from `D·R` away (SPEC §1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Camera position (object space): `centre + D·R·view`.
    pub position: Vec3,
    /// Unit vector from the camera towards the sphere's centre.
    pub forward: Vec3,
    /// Unit image-right vector, `normalise(forward × Y)` (see [`Camera::new`] for `forward ∥ Y`).
    pub right: Vec3,
    /// Unit image-up vector, `right × forward`.
    pub up: Vec3,
    /// Focal length in pixels, `f = (H/2)/tan(fov_y/2)`.
    pub focal: f64,
    /// Side `N` of the square window in pixels.
    pub window: usize,
    /// Camera distance in bounding radii.
    pub distance_radii: f64,
    /// The bounding sphere the camera was placed around.
    pub bounds: Bounds,
}

impl Camera {
    /// The camera for view direction `view` (from the centre towards the camera; need not be
    /// unit length) at `D = distance_radii` bounding radii with the given reference projection.
    ///
    /// `right = normalise(forward × Y)` and `up = right × forward` (SPEC §1). When `forward` is
    /// (nearly) parallel to Y, where that is undefined, `right = +X` is used instead, so looking
    /// straight down gives `up = −Z` and looking straight up gives `up = +Z`.
    pub fn new(
        bounds: &Bounds,
        view: Vec3,
        distance_radii: f64,
        projection: &Projection,
    ) -> Result<Camera, CameraError> {
        if !(distance_radii.is_finite() && distance_radii > 1.0) {
            return Err(CameraError::Distance(distance_radii));
        }
        if !view.is_finite() || view.length_squared() <= f32::MIN_POSITIVE {
            return Err(CameraError::View(view));
        }
        projection.check()?;
        check_bounds(bounds)?;
        let view = view.normalize();
        let forward = -view;
        let side = forward.cross(Vec3::Y);
        // |forward × Y| = sin(angle to Y); below ~1e-6 the direction is numerically unstable.
        let right = if side.length_squared() > 1e-12 {
            side.normalize()
        } else {
            Vec3::X
        };
        let up = right.cross(forward).normalize();
        let dist = distance_radii * f64::from(bounds.radius);
        let position = bounds.center + view * dist as f32;
        if !position.is_finite() {
            return Err(CameraError::Distance(distance_radii));
        }
        Ok(Camera {
            position,
            forward,
            right,
            up,
            focal: projection.focal_px(),
            window: window_size(projection, distance_radii),
            distance_radii,
            bounds: *bounds,
        })
    }

    /// The projected radius in pixels of the bounding sphere from this camera,
    /// `f / sqrt(D² − 1)` (SPEC §1; `D > 1` by construction).
    pub fn projected_radius_px(&self) -> f64 {
        let s = self.distance_radii * self.distance_radii - 1.0;
        self.focal / s.max(f64::MIN_POSITIVE).sqrt()
    }

    /// The (unnormalised) direction of the ray through image point `(x, y)` in pixels from the
    /// principal point (x right, y down): `x/f·right − y/f·up + forward` (SPEC §1).
    pub fn ray_direction(&self, x: f64, y: f64) -> Vec3 {
        let inv_f = 1.0 / self.focal;
        self.right * (x * inv_f) as f32 - self.up * (y * inv_f) as f32 + self.forward
    }

    /// The image point `(x, y)` (pixels from the principal point, x right, y down) where a
    /// point in front of the camera projects, or `None` behind or at the camera plane.
    pub fn project(&self, p: Vec3) -> Option<(f64, f64)> {
        let d = p - self.position;
        let z = f64::from(d.dot(self.forward));
        if z <= 0.0 {
            return None;
        }
        let x = f64::from(d.dot(self.right)) / z * self.focal;
        let y = -f64::from(d.dot(self.up)) / z * self.focal;
        Some((x, y))
    }

    /// The window position (fractional pixel column, row; pixel `(i, j)` spans `[i, i+1)`)
    /// of image point `(x, y)`.
    pub fn image_to_window(&self, x: f64, y: f64) -> (f64, f64) {
        let half = self.window as f64 / 2.0;
        (x + half, y + half)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_directions_are_the_rhombicuboctahedron() {
        let v = view_directions();
        let c = 1.0 + std::f32::consts::SQRT_2;
        let norm = (2.0 + c * c).sqrt();
        for (k, d) in v.iter().enumerate() {
            assert!((d.length() - 1.0).abs() < 1e-6);
            // Two coordinates are ±1/norm and one is ±c/norm.
            let mut a = [d.x.abs(), d.y.abs(), d.z.abs()];
            a.sort_by(f32::total_cmp);
            assert!((a[0] - 1.0 / norm).abs() < 1e-6 && (a[1] - 1.0 / norm).abs() < 1e-6);
            assert!((a[2] - c / norm).abs() < 1e-6, "view {k}");
            // Distinct.
            for e in &v[..k] {
                assert!(d.distance(*e) > 0.1);
            }
        }
        // A rhombicuboctahedron's vertices: each has 4 nearest neighbours at the edge length,
        // 2/norm (the edge between (1,1,c) and (-1,1,c)).
        let edge = 2.0 / norm;
        for d in &v {
            let n = v
                .iter()
                .filter(|e| (d.distance(**e) - edge).abs() < 1e-5)
                .count();
            assert_eq!(n, 4);
        }
        // The canonical order of the table format: large component on axis k = index / 8,
        // bits of index % 8 negate x, y, z.
        for (i, d) in v.iter().enumerate() {
            let big = [d.x.abs(), d.y.abs(), d.z.abs()]
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(k, _)| k);
            assert_eq!(big, Some(i / 8));
            let neg = [d.x < 0.0, d.y < 0.0, d.z < 0.0];
            for (bit, &n) in neg.iter().enumerate() {
                assert_eq!(n, (i % 8) & (1 << bit) != 0, "view {i}");
            }
        }
        // Symmetric set: the mean is the origin.
        let mean: Vec3 = v.iter().copied().sum::<Vec3>() / 24.0;
        assert!(mean.length() < 1e-6);
    }

    #[test]
    fn window_follows_spec_formula() {
        let p = Projection::default();
        // D = 2: r_px = 540/tan 30° / sqrt 3 = 540 exactly; N = ceil(1188) + 16 = 1204 > 1080.
        assert!((p.projected_radius_px(2.0) - 540.0).abs() < 1e-9);
        assert_eq!(window_size(&p, 2.0), 1080);
        // D = 8: r_px = 935.307/sqrt(63) = 117.838…; N = ceil(259.24) + 16 = 276.
        let r = 540.0 / (30f64.to_radians().tan()) / 63f64.sqrt();
        assert_eq!(window_size(&p, 8.0), (2.2 * r).ceil() as usize + 16);
        assert_eq!(window_size(&p, 8.0), 276);
        // Invalid distances clamp to H.
        assert_eq!(window_size(&p, 1.0), 1080);
        assert_eq!(window_size(&p, f64::NAN), 1080);
        // Monotone decreasing in D.
        let mut last = usize::MAX;
        for d in [1.5, 2.0, 3.0, 4.0, 8.0, 16.0, 64.0] {
            let n = window_size(&p, d);
            assert!(n <= last);
            last = n;
        }
    }

    #[test]
    fn camera_frame_and_projection_of_the_sphere() {
        let b = Bounds {
            center: Vec3::new(1.0, -2.0, 3.0),
            radius: 2.5,
        };
        let p = Projection::default();
        for view in view_directions() {
            let cam = Camera::new(&b, view, 4.0, &p).unwrap();
            assert!((cam.position.distance(b.center) - 10.0).abs() < 1e-4);
            assert!(cam.forward.dot(cam.right).abs() < 1e-6);
            assert!(cam.forward.dot(cam.up).abs() < 1e-6);
            assert!(cam.up.y > 0.0, "up points upwards for the 24 views");
            // The centre projects to the principal point.
            let (x, y) = cam.project(b.center).unwrap();
            assert!(x.abs() < 1e-3 && y.abs() < 1e-3);
            // A tangent point of the sphere (seen from the camera) projects at r_px.
            let dist = 10.0f32;
            let sin_a = b.radius / dist;
            let cos_a = (1.0 - sin_a * sin_a).sqrt();
            let tangent_dir = cam.forward * cos_a + cam.up * sin_a;
            let tangent = cam.position + tangent_dir * (dist * cos_a);
            let (_, ty) = cam.project(tangent).unwrap();
            assert!((ty.abs() - p.projected_radius_px(4.0)).abs() < 0.05);
            // Ray through a projected point points at it.
            let q = b.center + cam.right * 0.7 - cam.up * 0.3;
            let (qx, qy) = cam.project(q).unwrap();
            let d = cam.ray_direction(qx, qy).normalize();
            assert!(d.dot((q - cam.position).normalize()) > 1.0 - 1e-6);
        }
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let b = Bounds {
            center: Vec3::ZERO,
            radius: 1.0,
        };
        let p = Projection::default();
        assert!(matches!(
            Camera::new(&b, Vec3::Z, 1.0, &p),
            Err(CameraError::Distance(_))
        ));
        assert!(Camera::new(&b, Vec3::Z, f64::INFINITY, &p).is_err());
        assert!(matches!(
            Camera::new(&b, Vec3::ZERO, 2.0, &p),
            Err(CameraError::View(_))
        ));
        let bad = Projection {
            fov_y_deg: 0.0,
            viewport_height: 1080,
        };
        assert!(Camera::new(&b, Vec3::Z, 2.0, &bad).is_err());
        let empty = Bounds::of_model(&crate::scene::Model::default());
        assert!(Camera::new(&empty, Vec3::Z, 2.0, &p).is_err());
        // Straight down / up along Y still gives an orthonormal frame.
        for v in [Vec3::Y, -Vec3::Y] {
            let cam = Camera::new(&b, v, 2.0, &p).unwrap();
            assert!(cam.right.is_normalized() && cam.up.is_normalized());
            assert!(cam.right.dot(cam.forward).abs() < 1e-6);
            assert!(cam.up.dot(cam.forward).abs() < 1e-6);
        }
    }
}
