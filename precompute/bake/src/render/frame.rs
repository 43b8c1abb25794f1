//! The per-render constants: the camera's rays, pixel and tile frusta, the image plane.

use glam::{Vec3, Vec3A};

use super::{noise, packet, RenderSettings};
use crate::camera::Camera;

/// Per-render constants.
pub(crate) struct Frame {
    /// The camera window's side N.
    pub(super) window: usize,
    pub(super) origin: Vec3A,
    /// `right / f`.
    pub(super) right: Vec3A,
    /// `up / f`.
    pub(super) up: Vec3A,
    pub(super) forward: Vec3A,
    pub(super) half: f64,
    pub(super) s: usize,
    pub(super) light: Vec3,
    pub(super) settings: RenderSettings,
    pub(super) x0: usize,
    /// The solid texture in the camera's bounding-sphere frame.
    pub(super) noise: Option<noise::SolidNoise>,
}

impl Frame {
    /// The ray direction through image point `(x, y)`, in pixels from the window's centre
    /// (y down).
    #[inline(always)]
    pub(super) fn direction(&self, x: f64, y: f64) -> Vec3A {
        self.right * x as f32 - self.up * y as f32 + self.forward
    }

    /// The frustum of the pixel square `[px, px + 1] × [py, py + 1]` (image coordinates as in
    /// [`Frame::direction`]): every direction `direction(x, y)` with `(x, y)` in the square
    /// lies in it, rounding included ([`packet::PixelFrustum`]).
    pub(super) fn pixel_frustum(&self, px: f64, py: f64) -> packet::PixelFrustum {
        self.square_frustum(px, py, 1.0)
    }

    /// The image plane for [`packet::screen_bounds`].
    pub(super) fn screen(&self) -> packet::Screen {
        packet::Screen {
            origin: self.origin,
            right: self.right.as_dvec3(),
            up: self.up.as_dvec3(),
            forward: self.forward.as_dvec3(),
        }
    }

    /// The frustum of the square `[px, px + size] × [py, py + size]` (a tile of pixels), in the
    /// same sense as [`Frame::pixel_frustum`].
    pub(super) fn square_frustum(&self, px: f64, py: f64, size: f64) -> packet::PixelFrustum {
        // The side planes from the basis in f64: the plane of the directions with image
        // `x = x₀` is spanned by `right·x₀ + forward` and `up`, that of `y = y₀` by
        // `forward − up·y₀` and `right`. Crossing two corner directions instead, which differ
        // by a pixel's angle (about 1e-3), would cancel: in f32 their rounding tilts the plane
        // by up to 1e-4 rad, more than the tests' slack of 1e-5.
        let (r, u, f) = (
            self.right.as_dvec3(),
            self.up.as_dvec3(),
            self.forward.as_dvec3(),
        );
        let (x1, y1) = (px + size, py + size);
        let normals = [
            (f - u * py).cross(r),
            (r * x1 + f).cross(u),
            (f - u * y1).cross(r),
            (r * px + f).cross(u),
        ];
        packet::PixelFrustum::new(
            self.origin,
            [
                self.direction(px, py),
                self.direction(x1, py),
                self.direction(x1, y1),
                self.direction(px, y1),
            ],
            normals,
        )
    }

    /// The constants of `camera` and `settings` for window columns from `x0` on, with the light
    /// direction `light` (see [`light_direction`]).
    pub(super) fn new(camera: &Camera, settings: &RenderSettings, light: Vec3, x0: usize) -> Self {
        Self {
            window: camera.window,
            origin: camera.position.into(),
            right: Vec3A::from(camera.right) * (1.0 / camera.focal) as f32,
            up: Vec3A::from(camera.up) * (1.0 / camera.focal) as f32,
            forward: camera.forward.into(),
            half: camera.window as f64 / 2.0,
            s: settings.samples_per_axis as usize,
            light,
            settings: *settings,
            x0,
            noise: settings.texture.map(|t| {
                noise::SolidNoise::new(&t, camera.bounds.center.into(), camera.bounds.radius)
            }),
        }
    }
}
