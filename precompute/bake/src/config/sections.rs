//! The sections of the schema: `[grid]`, `[render]` (with `[render.texture]`), `[metric]` and
//! `[table]`.
//!
//! One schema for the TOML file, the manifest's `[settings]` and the command line: each section
//! below is deserialised from TOML and, with the `clap` feature (the `facetlod` binary's), parsed
//! from flags. A field's doc comment is its `--help` line; the key in brackets is its TOML key.

use serde::{Deserialize, Serialize};

#[cfg(feature = "clap")]
use super::flags;
use super::{invalid, Aggregator, ConfigError, Shading, ViewAggregation, ViewsSpec};
use crate::render::Coverage;

/// `[grid]`: the three axes of the table (SPEC §3).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[cfg_attr(feature = "clap", command(next_help_heading = "Settings"))]
#[serde(deny_unknown_fields)]
pub struct RawGrid {
    /// Light levels L in cd/m², increasing [grid.lights].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_delimiter = ',', value_name = "L,..")
    )]
    pub lights: Option<Vec<f64>>,
    /// Observer distances d in metres, increasing [grid.observer_distances].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_delimiter = ',', value_name = "D,..")
    )]
    pub observer_distances: Option<Vec<f64>>,
    /// Camera distances D in bounding radii, increasing, > 1 [grid.camera_distances].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_delimiter = ',', value_name = "D,..")
    )]
    pub camera_distances: Option<Vec<f64>>,
}

/// `[render]`: projection, sampling and shading (SPEC §1).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[cfg_attr(feature = "clap", command(next_help_heading = "Settings"))]
#[serde(deny_unknown_fields)]
pub struct RawRender {
    /// Reference vertical field of view in degrees [render.fov_y].
    #[cfg_attr(feature = "clap", arg(long = "fov", value_name = "DEG"))]
    pub fov_y: Option<f64>,
    /// Reference viewport height H in pixels [render.viewport_height].
    #[cfg_attr(feature = "clap", arg(long, value_name = "PX"))]
    pub viewport_height: Option<i64>,
    /// Samples per pixel per axis (s × s) [render.samples].
    #[cfg_attr(feature = "clap", arg(long, value_name = "S"))]
    pub samples: Option<i64>,
    /// Samples of each refined edge pixel, 0 = no refinement [render.edge_samples].
    #[cfg_attr(feature = "clap", arg(long, value_name = "N"))]
    pub edge_samples: Option<i64>,
    /// Stopping tolerance of the edge refinement, in units of v (0 = every discontinuous
    /// (reference, LOD) pair to all edge samples) [render.edge_tolerance].
    #[cfg_attr(feature = "clap", arg(long, value_name = "V"))]
    pub edge_tolerance: Option<f64>,
    /// Edge pixels: exact (visible fragments clipped to the pixel, where few enough) or
    /// sampled [render.coverage].
    #[cfg_attr(feature = "clap", arg(long, value_parser = flags::names::<Coverage>(Coverage::NAMES)))]
    pub coverage: Option<Coverage>,
    /// Shading model [render.shading].
    #[cfg_attr(feature = "clap", arg(long, value_parser = flags::names::<Shading>(Shading::NAMES)))]
    pub shading: Option<Shading>,
    /// Light direction: headlight, camera:X,Y,Z or object:X,Y,Z [render.light_direction].
    #[cfg_attr(feature = "clap", arg(long, value_name = "DIR"))]
    pub light_direction: Option<String>,
    /// Ambient term k_a [render.ambient].
    #[cfg_attr(feature = "clap", arg(long, value_name = "K"))]
    pub ambient: Option<f64>,
    /// Background value v_bg [render.background].
    #[cfg_attr(feature = "clap", arg(long, value_name = "V"))]
    pub background: Option<f64>,
    /// Views to render: all, or indices 0-23 like 0,5,12 [render.views].
    #[cfg_attr(feature = "clap", arg(long, value_name = "all|K,.."))]
    pub views: Option<ViewsSpec>,
    /// A solid texture on every model (config only; `facetlod mask` sets its own)
    /// [render.texture = { kind = "perlin", frequency, contrast, seed, stretch }].
    #[cfg_attr(feature = "clap", arg(skip))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture: Option<RawTexture>,
}

/// `[render.texture]`: a solid Perlin noise texture (`render::noise`; Qu & Meyer §4).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTexture {
    /// `"perlin"` (the only kind).
    pub kind: String,
    /// Dominant frequency in cycles per bounding radius, > 0.
    pub frequency: f64,
    /// Contrast a in [0, 1]: albedo × (1 + a·n).
    pub contrast: f64,
    /// Lattice seed (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u32>,
    /// Anisotropy direction; its length k > 1 elongates the noise k times along it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stretch: Option<[f64; 3]>,
}

impl RawTexture {
    /// The validated texture.
    pub fn resolve(&self) -> Result<crate::render::noise::PerlinTexture, ConfigError> {
        if self.kind != "perlin" {
            return Err(invalid(
                "render.texture.kind",
                format!("`{}` is not `perlin`", self.kind),
            ));
        }
        let t = crate::render::noise::PerlinTexture {
            frequency: self.frequency as f32,
            contrast: self.contrast as f32,
            seed: self.seed.unwrap_or(0),
            stretch: self.stretch.unwrap_or_default().map(|c| c as f32),
        };
        if !(self.frequency.is_finite() && self.frequency > 0.0) {
            return Err(invalid(
                "render.texture.frequency",
                "must be finite and > 0",
            ));
        }
        if !(0.0..=1.0).contains(&self.contrast) {
            return Err(invalid("render.texture.contrast", "must be in [0, 1]"));
        }
        if !t.is_valid() {
            return Err(invalid("render.texture.stretch", "must be finite"));
        }
        Ok(t)
    }

    /// The layer form of `t`.
    pub fn from_texture(t: &crate::render::noise::PerlinTexture) -> Self {
        Self {
            kind: "perlin".into(),
            frequency: f64::from(t.frequency),
            contrast: f64::from(t.contrast),
            seed: Some(t.seed),
            stretch: Some(t.stretch.map(f64::from)),
        }
    }
}

/// `[metric]`: display and perceptual constants (SPEC §2).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[cfg_attr(feature = "clap", command(next_help_heading = "Settings"))]
#[serde(deny_unknown_fields)]
pub struct RawMetric {
    /// Display pixel pitch in metres [metric.pixel_pitch].
    #[cfg_attr(feature = "clap", arg(long, value_name = "M"))]
    pub pixel_pitch: Option<f64>,
    /// Eccentricity in degrees [metric.eccentricity].
    #[cfg_attr(feature = "clap", arg(long, value_name = "DEG"))]
    pub eccentricity: Option<f64>,
    /// Psychometric α [metric.alpha].
    #[cfg_attr(feature = "clap", arg(long, value_name = "A"))]
    pub alpha: Option<f64>,
    /// Psychometric β [metric.beta].
    #[cfg_attr(feature = "clap", arg(long, value_name = "B"))]
    pub beta: Option<f64>,
    /// Texture masking: `--masking` on, `--masking=false` off [metric.masking].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "BOOL", num_args = 0..=1, require_equals = true, default_missing_value = "true")
    )]
    pub masking: Option<bool>,
    /// Per-view aggregator [metric.aggregator].
    #[cfg_attr(feature = "clap", arg(long, value_parser = flags::names::<Aggregator>(Aggregator::NAMES)))]
    pub aggregator: Option<Aggregator>,
    /// σ of the detect pooling in degrees [metric.pooling_sigma].
    #[cfg_attr(feature = "clap", arg(long, value_name = "DEG"))]
    pub pooling_sigma: Option<f64>,
    /// With masking: mask within a log-Gabor bank's 36 channels and sum over them, selective in
    /// frequency and orientation (opt-in; off: SPEC §2.7's single channel)
    /// [metric.masking_channels].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "BOOL", num_args = 0..=1, require_equals = true, default_missing_value = "true")
    )]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub masking_channels: Option<bool>,
}

/// `[table]`: what the table keeps.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[cfg_attr(feature = "clap", command(next_help_heading = "Settings"))]
#[serde(deny_unknown_fields)]
pub struct RawTable {
    /// Aggregate over views: mean (default) or max [table.view_aggregate].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_parser = flags::names::<ViewAggregation>(ViewAggregation::NAMES))
    )]
    pub view_aggregate: Option<ViewAggregation>,
    /// Also keep the 24 per-view values: `--per-view` on, `--per-view=false` off [table.per_view].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "BOOL", num_args = 0..=1, require_equals = true, default_missing_value = "true")
    )]
    pub per_view: Option<bool>,
}
