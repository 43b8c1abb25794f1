//! A renderer's camera on the table's camera-distance axis, by the projected-size invariant (SPEC §4):
//! `sqrt(D_ref² − 1) = sqrt(D² − 1) · tan(φ/2)/tan(fov_y/2) · H/h`, so that the bounding sphere covers
//! as many pixels (`r_px = (h/2)/tan(φ/2)/sqrt(D² − 1)`, SPEC §1) as at `D_ref` with the table's
//! reference projection (`fov_y`, `H`). [`Projection::reference_distance`] is the one conversion; the
//! other functions are thin helpers over it.

use crate::selector::Selector;

/// A renderer's projection, converted once per camera change: then a multiply and a square root per
/// object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// `(tan(φ/2)/tan(fov_y/2) · H/h)²`; NaN for an invalid projection.
    scale_sq: f32,
}

impl Projection {
    /// The factor squared between `D² − 1` and `D_ref² − 1` (NaN for an invalid projection).
    pub fn scale_squared(&self) -> f32 {
        self.scale_sq
    }

    /// `D_ref` for a camera at `D` bounding radii from the object's centre. `D ≤ 1` (inside the
    /// bounding sphere, 0 and negative values included) and `+∞` are returned unchanged, outside every
    /// camera axis (> 1), so they clamp to its nearest end; NaN stays NaN (LOD 0). An invalid
    /// projection gives NaN.
    #[inline]
    pub fn reference_distance(&self, camera_distance: f32) -> f32 {
        let d = camera_distance;
        if self.scale_sq.is_nan() {
            return f32::NAN;
        }
        // D ≤ 1, NaN (`NaN > 1` is false) and +∞ are unchanged.
        if !(d > 1.0 && d < f32::INFINITY) {
            return d;
        }
        // (D − 1)(D + 1) rather than D² − 1: no cancellation near D = 1.
        libm::sqrtf(1.0 + (d - 1.0) * (d + 1.0) * self.scale_sq)
    }

    /// The inverse of [`reference_distance`](Self::reference_distance): the camera distance `D` (in
    /// bounding radii) at this projection that matches `D_ref` on the table's axis,
    /// `sqrt(1 + (D_ref² − 1) / scale²)`. The same values pass through unchanged (`D_ref ≤ 1`, `+∞`,
    /// NaN); an invalid projection gives NaN. Engines that switch LODs by distance use it to place
    /// a table's switch distances in their own camera.
    #[inline]
    pub fn distance_for_reference(&self, reference_distance: f32) -> f32 {
        let d = reference_distance;
        if self.scale_sq.is_nan() {
            return f32::NAN;
        }
        if !(d > 1.0 && d < f32::INFINITY) {
            return d;
        }
        libm::sqrtf(1.0 + (d - 1.0) * (d + 1.0) / self.scale_sq)
    }

    /// `D_ref` for an object whose bounding sphere (the one the table was baked with, scaled to the
    /// world) has radius `bounding_radius`, its centre `world_distance` from the camera (same units).
    #[inline]
    pub fn reference_distance_world(&self, world_distance: f32, bounding_radius: f32) -> f32 {
        self.reference_distance(camera_distance_in_radii(world_distance, bounding_radius))
    }
}

/// `world_distance / bounding_radius`, the camera distance in bounding radii without a projection
/// change; NaN when `bounding_radius` is not finite and > 0, or `world_distance` is negative or
/// NaN (a distance is never negative: such a value is a caller's bug, answered with LOD 0).
#[inline]
pub fn camera_distance_in_radii(world_distance: f32, bounding_radius: f32) -> f32 {
    if bounding_radius > 0.0 && bounding_radius.is_finite() && world_distance >= 0.0 {
        world_distance / bounding_radius
    } else {
        f32::NAN
    }
}

impl Selector<'_> {
    /// The conversion for a camera with vertical field of view `fov_y_rad` (radians, in (0, π)) and
    /// viewport height `viewport_height_px` (pixels, > 0); other or NaN arguments give a projection
    /// whose distances are NaN (LOD 0).
    pub fn projection(&self, fov_y_rad: f32, viewport_height_px: f32) -> Projection {
        let (tan_ref, h_ref) = (self.tan_half_fov, self.viewport_height);
        let valid = fov_y_rad > 0.0
            && fov_y_rad < core::f32::consts::PI
            && viewport_height_px > 0.0
            && viewport_height_px.is_finite();
        let scale = libm::tanf(fov_y_rad * 0.5) / tan_ref * h_ref / viewport_height_px;
        let scale_sq = if valid && scale.is_finite() {
            scale * scale
        } else {
            f32::NAN
        };
        Projection { scale_sq }
    }

    /// `D_ref` for a camera at `D` bounding radii with another FOV or viewport height.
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
