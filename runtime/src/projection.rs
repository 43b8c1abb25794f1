//! Converting a renderer's camera to the table's camera-distance axis by the projected-size invariant
//! (SPEC §4): `sqrt(D_ref² − 1) = sqrt(D² − 1) · tan(φ/2)/tan(fov_y/2) · H/h`, i.e. the object's bounding
//! sphere covers the same number of pixels (`r_px = (h/2)/tan(φ/2)/sqrt(D² − 1)`, SPEC §1) as it would at
//! `D_ref` with the table's reference projection (`fov_y`, `H`).

use crate::selector::Selector;

/// A renderer's projection, converted once per camera change; [`Projection::reference_distance`] then
/// costs a multiply and a square root per object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// `(tan(φ/2)/tan(fov_y/2) · H/h)²`; NaN for an invalid projection.
    scale_sq: f32,
}

impl Projection {
    /// The factor squared between `D² − 1` and `D_ref² − 1` (NaN when the projection was invalid).
    pub fn scale_squared(&self) -> f32 {
        self.scale_sq
    }

    /// `D_ref` for a camera at `D` bounding radii from the object's centre.
    ///
    /// `D ≤ 1` (the camera inside the bounding sphere, including 0 and negative values) and `+∞` are
    /// returned unchanged: both lie outside every table's camera axis (which is > 1) and clamp to its
    /// nearest end. NaN stays NaN (and selects LOD 0). An invalid projection gives NaN.
    #[inline]
    pub fn reference_distance(&self, camera_distance: f32) -> f32 {
        let d = camera_distance;
        if self.scale_sq.is_nan() {
            return f32::NAN;
        }
        // D ≤ 1, or NaN (`NaN > 1` is false), or +∞: unchanged.
        let convertible = d > 1.0 && d < f32::INFINITY;
        if !convertible {
            return d;
        }
        // (D − 1)(D + 1) rather than D² − 1: no cancellation near D = 1.
        let q = (d - 1.0) * (d + 1.0) * self.scale_sq;
        libm::sqrtf(1.0 + q)
    }

    /// `D_ref` for an object whose bounding sphere (the sphere the table was baked with, scaled to the
    /// world: the reference's radius R times the object's scale) has world radius `bounding_radius`, its
    /// centre `world_distance` from the camera (same units). `bounding_radius` not > 0 or not finite
    /// gives NaN (LOD 0); otherwise see [`reference_distance`](Self::reference_distance).
    #[inline]
    pub fn reference_distance_world(&self, world_distance: f32, bounding_radius: f32) -> f32 {
        self.reference_distance(camera_distance_in_radii(world_distance, bounding_radius))
    }
}

/// `world_distance / bounding_radius`: the camera distance in bounding radii, without any projection
/// change. NaN when `bounding_radius` is not > 0 and finite, or `world_distance` is NaN.
#[inline]
pub fn camera_distance_in_radii(world_distance: f32, bounding_radius: f32) -> f32 {
    if bounding_radius > 0.0 && bounding_radius.is_finite() {
        world_distance / bounding_radius
    } else {
        f32::NAN
    }
}

impl Selector<'_> {
    /// The conversion for a renderer camera with vertical field of view `fov_y_rad` (radians, in (0, π))
    /// and viewport height `viewport_height_px` (pixels, > 0). Out-of-range or NaN arguments give a
    /// projection whose distances are NaN (so selection falls back to LOD 0).
    pub fn projection(&self, fov_y_rad: f32, viewport_height_px: f32) -> Projection {
        let (tan_ref, h_ref) = self.reference_projection();
        let valid = fov_y_rad > 0.0
            && fov_y_rad < core::f32::consts::PI
            && viewport_height_px > 0.0
            && viewport_height_px.is_finite();
        let scale = libm::tanf(fov_y_rad * 0.5) / tan_ref * h_ref / viewport_height_px;
        Projection {
            scale_sq: if valid && scale.is_finite() {
                scale * scale
            } else {
                f32::NAN
            },
        }
    }

    /// `D_ref` for a camera at `D` bounding radii with another FOV or viewport height
    /// (`self.projection(fov_y_rad, viewport_height_px).reference_distance(camera_distance)`).
    pub fn reference_camera_distance(
        &self,
        camera_distance: f32,
        fov_y_rad: f32,
        viewport_height_px: f32,
    ) -> f32 {
        self.projection(fov_y_rad, viewport_height_px)
            .reference_distance(camera_distance)
    }

    /// `D_ref` for an object at `world_distance` (camera to bounding-sphere centre) with world bounding
    /// radius `bounding_radius`, seen by a camera with `fov_y_rad` and `viewport_height_px`.
    pub fn camera_distance(
        &self,
        world_distance: f32,
        bounding_radius: f32,
        fov_y_rad: f32,
        viewport_height_px: f32,
    ) -> f32 {
        self.projection(fov_y_rad, viewport_height_px)
            .reference_distance_world(world_distance, bounding_radius)
    }
}
