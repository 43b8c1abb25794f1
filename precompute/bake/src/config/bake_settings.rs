//! [`BakeSettings`]: the validated settings, and their render, metric and table forms.

use serde::Serialize;

use super::{
    Aggregator, ConfigError, LightSetting, Preset, RawConfig, RawGrid, RawMetric, RawRender,
    RawTable, RawTexture, Shading, ViewAggregation, ViewsSpec, VIEW_COUNT,
};
use crate::camera::Projection;
use crate::metric::{MetricSettings, Viewing};
use crate::render::{Coverage, RenderSettings};

/// Validated bake settings: the grid and every constant of SPEC §1–3. All of it goes into the
/// content hash (see [`crate::bake::hash`]); `--jobs`, paths and output options do not.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BakeSettings {
    /// Light axis L (cd/m²), strictly increasing, > 0.
    pub lights: Vec<f64>,
    /// Observer distance axis d (m), strictly increasing, > 0.
    pub observer_distances: Vec<f64>,
    /// Camera distance axis D (bounding radii), strictly increasing, > 1.
    pub camera_distances: Vec<f64>,
    /// Reference vertical field of view (degrees).
    pub fov_y_deg: f64,
    /// Reference viewport height H (pixels).
    pub viewport_height: u32,
    /// Samples per pixel per axis.
    pub samples: u32,
    /// Samples of each refined edge pixel (SPEC §1 `S_edge`; 0 = no refinement).
    pub edge_samples: u32,
    /// Stopping tolerance of the edge refinement (units of `v`; 0 = no stopping rule).
    pub edge_tolerance: f64,
    /// How edge pixels are resolved: exactly where they can be, or by samples only. Left out
    /// of the serialisation when sampled, so content hashes of sampled bakes are unchanged.
    #[serde(skip_serializing_if = "Coverage::is_sampled", default)]
    pub coverage: Coverage,
    /// Shading model.
    pub shading: Shading,
    /// Light direction.
    pub light: LightSetting,
    /// Ambient term k_a.
    pub ambient: f64,
    /// Background value v_bg.
    pub background: f64,
    /// View indices rendered (sorted, unique, < 24).
    pub views: Vec<usize>,
    /// Display pixel pitch (m).
    pub pixel_pitch: f64,
    /// Eccentricity (degrees).
    pub eccentricity: f64,
    /// Psychometric α.
    pub alpha: f64,
    /// Psychometric β.
    pub beta: f64,
    /// Texture masking.
    pub masking: bool,
    /// With `masking`: per-channel masking (`metric::channels`; opt-in). Left out of the
    /// serialisation when off, so content hashes are unchanged.
    #[serde(skip_serializing_if = "std::ops::Not::not", default)]
    pub masking_channels: bool,
    /// Per-view aggregator.
    pub aggregator: Aggregator,
    /// σ of the `detect` pooling (degrees).
    pub pooling_sigma_deg: f64,
    /// Mean or max over views.
    pub view_aggregate: ViewAggregation,
    /// Keep all 24 per-view values.
    pub per_view: bool,
    /// A solid Perlin noise texture on every model (`render::noise`); none by default. Left out
    /// of the settings' serialisation when none, so the content hash of untextured bakes is
    /// unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture: Option<crate::render::noise::PerlinTexture>,
}

impl Default for BakeSettings {
    fn default() -> Self {
        Preset::Default.settings()
    }
}

impl BakeSettings {
    /// Number of (light, observer distance, camera distance) cells.
    pub fn cell_count(&self) -> usize {
        self.lights.len() * self.observer_distances.len() * self.camera_distances.len()
    }

    /// The edge refinement's sampling ([`crate::render::EdgeSampling`]).
    pub fn edge_sampling(&self) -> crate::render::EdgeSampling {
        crate::render::EdgeSampling {
            samples: self.edge_samples,
            tolerance: self.edge_tolerance,
            coverage: self.coverage,
        }
    }

    /// The render settings of a bake.
    pub fn render_settings(&self) -> RenderSettings {
        use crate::render::Light;
        let f = |v: [f64; 3]| v.map(|c| c as f32);
        RenderSettings {
            shading: self.shading,
            light: match self.light {
                LightSetting::Headlight => Light::Headlight,
                LightSetting::Camera(v) => Light::Camera(f(v)),
                LightSetting::Object(v) => Light::Object(f(v)),
            },
            samples_per_axis: self.samples,
            background: self.background as f32,
            ambient: self.ambient as f32,
            texture: self.texture,
        }
    }

    /// The reference projection of a bake.
    pub fn projection(&self) -> Projection {
        Projection {
            fov_y_deg: self.fov_y_deg,
            viewport_height: self.viewport_height,
        }
    }

    /// The table header's metadata for these settings.
    pub fn metadata(&self, hash: [u8; 32]) -> facetlod_tables::Metadata {
        use facetlod_tables::LightDirection as L;
        facetlod_tables::Metadata {
            fov_y_deg: self.fov_y_deg as f32,
            viewport_height_px: self.viewport_height,
            pixel_pitch_m: self.pixel_pitch as f32,
            shading: self.shading,
            alpha: self.alpha as f32,
            beta: self.beta as f32,
            aggregator: self.aggregator,
            view_aggregation: self.view_aggregate,
            samples_per_axis: self.samples,
            masking: self.masking,
            masking_channels: self.masking && self.masking_channels,
            edge_samples: self.edge_samples,
            refinement_rule: if self.edge_samples == 0 {
                facetlod_tables::REFINEMENT_NONE
            } else if self.coverage == Coverage::Exact {
                facetlod_tables::REFINEMENT_EXACT
            } else if self.edge_tolerance == 0.0 {
                facetlod_tables::REFINEMENT_SPEC
            } else {
                crate::render::REFINEMENT_RULE
            },
            edge_tolerance: if self.edge_samples == 0 {
                0.0
            } else {
                self.edge_tolerance as f32
            },
            light: match self.light {
                LightSetting::Headlight => L::Headlight,
                LightSetting::Camera(v) => L::Camera(v.map(|c| c as f32)),
                LightSetting::Object(v) => L::Object(v.map(|c| c as f32)),
            },
            ambient: self.ambient as f32,
            background: self.background as f32,
            eccentricity_deg: self.eccentricity as f32,
            pooling_sigma_deg: self.pooling_sigma_deg as f32,
            masking_exponent: crate::metric::MetricSettings::default().masking_exponent as f32,
            // Indices ≥ 24 cannot come from a validated config; they would leave the mask (and the
            // writer then refuses an empty one).
            view_mask: self
                .views
                .iter()
                .filter(|&&v| v < facetlod_tables::VIEW_COUNT)
                .fold(0u32, |m, &v| m | 1 << v),
            edge_span: crate::render::EDGE_SPAN,
            edge_difference: crate::render::EDGE_DIFFERENCE,
            texture: self.texture,
            content_hash: hash,
        }
    }

    /// The settings that render and score one view as the bake of a table with header `m` did
    /// (projection, pitch, sampling, shading, light, metric, views, with the grid axes left at
    /// SPEC's defaults), so that `signal` and `report` pictures show what the table measured. Each
    /// `f32` of the header is read back as the shortest decimal that gives it (the config's `0.3`,
    /// not `0.30000001192…`). The inverse of [`Self::metadata`] on everything it records.
    pub fn from_metadata(m: &facetlod_tables::Metadata, per_view: bool) -> Self {
        use facetlod_tables::LightDirection as L;
        let dec = |x: f32| format!("{x}").parse::<f64>().unwrap_or(f64::from(x));
        let dir = |v: [f32; 3]| v.map(dec);
        Self {
            fov_y_deg: dec(m.fov_y_deg),
            viewport_height: m.viewport_height_px,
            samples: m.samples_per_axis,
            edge_samples: m.edge_samples,
            edge_tolerance: dec(m.edge_tolerance),
            coverage: if m.refinement_rule == facetlod_tables::REFINEMENT_EXACT {
                Coverage::Exact
            } else {
                Coverage::Sampled
            },
            shading: m.shading,
            light: match m.light {
                L::Headlight => LightSetting::Headlight,
                L::Camera(v) => LightSetting::Camera(dir(v)),
                L::Object(v) => LightSetting::Object(dir(v)),
            },
            ambient: dec(m.ambient),
            background: dec(m.background),
            views: (0..facetlod_tables::VIEW_COUNT)
                .filter(|&v| m.renders_view(v))
                .collect(),
            pixel_pitch: dec(m.pixel_pitch_m),
            eccentricity: dec(m.eccentricity_deg),
            alpha: dec(m.alpha),
            beta: dec(m.beta),
            masking: m.masking,
            masking_channels: m.masking_channels,
            aggregator: m.aggregator,
            pooling_sigma_deg: dec(m.pooling_sigma_deg),
            view_aggregate: m.view_aggregation,
            per_view,
            texture: m.texture,
            ..Self::default()
        }
    }

    /// The metric settings of a bake.
    pub fn metric_settings(&self) -> MetricSettings {
        MetricSettings {
            alpha: self.alpha,
            beta: self.beta,
            masking: self.masking,
            masking_channels: self.masking_channels,
            pooling_sigma_deg: self.pooling_sigma_deg,
            aggregator: self.aggregator,
            ..MetricSettings::default()
        }
    }

    /// The viewing condition of grid cell (L, d): the observer adapted to `L_a = L` (SPEC §2.1).
    pub fn viewing(&self, light: f64, observer: f64) -> Viewing {
        Viewing {
            pixel_pitch_m: self.pixel_pitch,
            observer_distance_m: observer,
            adaptation_luminance: light,
            eccentricity_deg: self.eccentricity,
        }
    }

    /// The viewing condition of every (L, d) cell, `[light · n_obs + obs]`.
    pub fn cells(&self) -> Vec<Viewing> {
        self.lights
            .iter()
            .flat_map(|&l| self.observer_distances.iter().map(move |&d| (l, d)))
            .map(|(l, d)| self.viewing(l, d))
            .collect()
    }

    /// The settings as a layer that sets every key (resolving it gives `self` back).
    pub fn to_raw(&self) -> RawConfig {
        RawConfig {
            preset: None,
            grid: RawGrid {
                lights: Some(self.lights.clone()),
                observer_distances: Some(self.observer_distances.clone()),
                camera_distances: Some(self.camera_distances.clone()),
            },
            render: RawRender {
                fov_y: Some(self.fov_y_deg),
                viewport_height: Some(i64::from(self.viewport_height)),
                samples: Some(i64::from(self.samples)),
                edge_samples: Some(i64::from(self.edge_samples)),
                edge_tolerance: Some(self.edge_tolerance),
                coverage: Some(self.coverage),
                shading: Some(self.shading),
                light_direction: Some(self.light.to_string()),
                ambient: Some(self.ambient),
                background: Some(self.background),
                views: Some(if self.views.len() == VIEW_COUNT {
                    ViewsSpec::Word("all".into())
                } else {
                    ViewsSpec::List(self.views.iter().map(|&v| v as i64).collect())
                }),
                texture: self.texture.as_ref().map(RawTexture::from_texture),
            },
            metric: RawMetric {
                pixel_pitch: Some(self.pixel_pitch),
                eccentricity: Some(self.eccentricity),
                alpha: Some(self.alpha),
                beta: Some(self.beta),
                masking: Some(self.masking),
                aggregator: Some(self.aggregator),
                pooling_sigma: Some(self.pooling_sigma_deg),
                masking_channels: self.masking_channels.then_some(true),
            },
            table: RawTable {
                view_aggregate: Some(self.view_aggregate),
                per_view: Some(self.per_view),
            },
        }
    }

    /// The settings as TOML (the effective configuration, for `--print-config` and the docs).
    pub fn to_toml(&self) -> Result<String, ConfigError> {
        self.to_raw().to_toml()
    }
}
