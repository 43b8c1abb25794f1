//! `preset`: the named sets of defaults under every layer.

use serde::{Deserialize, Serialize};

use super::{
    invalid, Aggregator, BakeSettings, ConfigError, LightSetting, Shading, ViewAggregation,
    VIEW_COUNT,
};

/// A named set of defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// SPEC's defaults (see [`Preset::description`]).
    #[default]
    Default,
    /// A coarse grid for quick looks (see [`Preset::description`]).
    Preview,
}

impl std::str::FromStr for Preset {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        Preset::ALL
            .into_iter()
            .find(|p| p.as_str().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| invalid("preset", format!("`{s}` is not `default` or `preview`")))
    }
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 2] = [Preset::Default, Preset::Preview];

    /// The name in configs and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Preset::Default => "default",
            Preset::Preview => "preview",
        }
    }

    /// One line on what the preset holds (the CLI's help).
    pub fn description(self) -> &'static str {
        match self {
            Preset::Default => {
                "SPEC's defaults: 5 lights × 6 observer distances × 15 camera distances (2 … 256 \
                 radii), H = 1080, 2×2 base samples, up to 512 per edge pixel"
            }
            Preset::Preview => {
                "A coarse grid: 3 × 3 × 8 cells (D = 2 … 256), H = 360, the default sampling (the \
                 demo in about 4 s, the bunny with four LODs in about 12 s on 2 idle cores)"
            }
        }
    }

    /// The settings of this preset (all of them valid).
    pub fn settings(self) -> BakeSettings {
        let spec = BakeSettings {
            lights: vec![1.0, 10.0, 30.0, 100.0, 300.0],
            observer_distances: vec![0.3, 0.5, 0.7, 1.0, 2.0, 3.0],
            camera_distances: vec![
                2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0, 96.0, 128.0, 192.0,
                256.0,
            ],
            fov_y_deg: 60.0,
            viewport_height: 1080,
            samples: 2,
            edge_samples: crate::render::DEFAULT_EDGE_SAMPLES,
            edge_tolerance: crate::render::DEFAULT_EDGE_TOLERANCE,
            coverage: crate::render::Coverage::default(),
            shading: Shading::Phong,
            light: LightSetting::Headlight,
            ambient: 0.0,
            background: 0.18,
            views: (0..VIEW_COUNT).collect(),
            pixel_pitch: 0.000277,
            eccentricity: 0.0,
            alpha: 1.0,
            beta: 3.5,
            masking: false,
            masking_channels: false,
            aggregator: Aggregator::Detect,
            pooling_sigma_deg: 0.3,
            view_aggregate: ViewAggregation::Mean,
            per_view: false,
            texture: None,
        };
        match self {
            Preset::Default => spec,
            Preset::Preview => BakeSettings {
                lights: vec![1.0, 30.0, 300.0],
                observer_distances: vec![0.3, 1.0, 3.0],
                camera_distances: vec![2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 256.0],
                viewport_height: 360,
                ..spec
            },
        }
    }
}
