//! What fixes how a view is rendered: shading, light, samples, background, ambient, texture.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::{noise, RenderError, Shading};
use crate::camera::Camera;

/// The directional light (SPEC §1). Vectors point *towards* the light (the `l` of `n·l`) and
/// need not be unit length.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Light {
    /// Shines along the view direction: `l = −forward` (Qu & Meyer's "perpendicular" light).
    #[default]
    Headlight,
    /// Fixed in camera space: `[x, y, z]` with x = image right, y = image up, z = towards the
    /// viewer (`−forward`), so `Camera([0, 0, 1])` is the headlight.
    Camera([f32; 3]),
    /// Fixed in object space.
    Object([f32; 3]),
}

impl Light {
    /// The unit direction towards the light in object space for this camera.
    pub fn direction(&self, camera: &Camera) -> Result<Vec3, RenderError> {
        let v = match *self {
            Light::Headlight => -camera.forward,
            Light::Camera([x, y, z]) => camera.right * x + camera.up * y - camera.forward * z,
            Light::Object(v) => Vec3::from(v),
        };
        if v.is_finite() && v.length_squared() > 1e-20 {
            Ok(v.normalize())
        } else {
            Err(RenderError::BadLight { light: *self })
        }
    }
}

/// Everything that fixes how a view is rendered (SPEC §1 defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderSettings {
    /// Shading model (default `phong`).
    pub shading: Shading,
    /// Light (default headlight).
    pub light: Light,
    /// `s`: samples per pixel along each axis (default 2, so 4 samples per pixel).
    pub samples_per_axis: u32,
    /// Value `v_bg` of rays that miss (default 0.18).
    pub background: f32,
    /// Ambient term `k_a` (default 0).
    pub ambient: f32,
    /// A solid Perlin noise texture on every model (default none; [`noise`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture: Option<noise::PerlinTexture>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            shading: Shading::Phong,
            light: Light::Headlight,
            samples_per_axis: 2,
            background: 0.18,
            ambient: 0.0,
            texture: None,
        }
    }
}

/// The most samples per axis accepted (64² = 4096 samples per pixel).
pub const MAX_SAMPLES_PER_AXIS: u32 = 64;

impl RenderSettings {
    /// Checks the settings: `1 ≤ s ≤ 64`, finite background and ambient.
    pub fn validate(&self) -> Result<(), RenderError> {
        if self.samples_per_axis == 0 || self.samples_per_axis > MAX_SAMPLES_PER_AXIS {
            return Err(RenderError::SamplesOutOfRange {
                samples: self.samples_per_axis,
                max: MAX_SAMPLES_PER_AXIS,
            });
        }
        if let Some(t) = self.texture.filter(|t| !t.is_valid()) {
            return Err(RenderError::BadSolidTexture(t));
        }
        if !self.background.is_finite() || !self.ambient.is_finite() {
            return Err(RenderError::NonFiniteShading {
                background: self.background,
                ambient: self.ambient,
            });
        }
        Ok(())
    }
}

pub(super) fn light_direction(
    settings: &RenderSettings,
    camera: &Camera,
) -> Result<Vec3, RenderError> {
    settings.light.direction(camera)
}
