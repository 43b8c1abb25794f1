//! [`RawConfig`]: one unvalidated layer of settings (a TOML file, a manifest's `[settings]`, the
//! flags), the merging of layers and their validation into [`BakeSettings`].

use std::path::Path;

use serde::{Deserialize, Serialize};

#[cfg(feature = "clap")]
use super::flags;
use super::validate::{axis, non_negative, positive, views};
use super::{
    invalid, BakeSettings, ConfigError, Preset, RawGrid, RawMetric, RawRender, RawTable, VIEW_COUNT,
};

/// Unvalidated settings as read from a TOML file or from flags; every key optional. Layers are
/// merged with [`RawConfig::overlay`] and validated once by [`RawConfig::resolve`].
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// Preset defaults: `default` (SPEC's grid) or `preview` (coarse: the demo in about 4 s on 2 idle cores) [config: preset].
    #[cfg_attr(feature = "clap", arg(long, value_parser = flags::preset(), help_heading = "Settings"))]
    pub preset: Option<Preset>,
    /// `[grid]`.
    #[serde(default)]
    #[cfg_attr(feature = "clap", command(flatten))]
    pub grid: RawGrid,
    /// `[render]`.
    #[serde(default)]
    #[cfg_attr(feature = "clap", command(flatten))]
    pub render: RawRender,
    /// `[metric]`.
    #[serde(default)]
    #[cfg_attr(feature = "clap", command(flatten))]
    pub metric: RawMetric,
    /// `[table]`.
    #[serde(default)]
    #[cfg_attr(feature = "clap", command(flatten))]
    pub table: RawTable,
}

/// Merges `over` into `base`: keys of `over` win, sections merge key by key.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

impl RawConfig {
    /// Parses TOML text; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &Path) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Toml {
            path: origin.to_path_buf(),
            message: toml_message(&e, text),
        })
    }

    /// Reads and parses a TOML config file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = crate::scene::options::read_text(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// The layer as TOML: only the keys it sets.
    pub fn to_toml(&self) -> Result<String, ConfigError> {
        Ok(toml::to_string(self)?)
    }

    /// `self` with every key that `over` sets replaced by `over`'s value (flags over file):
    /// a merge of the two layers' TOML forms, so it covers every key of the schema.
    pub fn overlay(&self, over: &RawConfig) -> Result<Self, ConfigError> {
        let mut base = toml::Table::try_from(self)?;
        merge(&mut base, toml::Table::try_from(over)?);
        Ok(base.try_into()?)
    }

    /// The validated settings: the preset's values with every set key applied.
    pub fn resolve(&self) -> Result<BakeSettings, ConfigError> {
        let mut s = self.preset.unwrap_or_default().settings();
        if let Some(v) = &self.grid.lights {
            s.lights = axis("grid.lights", v, 0.0, "cd/m²")?;
        }
        if let Some(v) = &self.grid.observer_distances {
            s.observer_distances = axis("grid.observer_distances", v, 0.0, "m")?;
        }
        if let Some(v) = &self.grid.camera_distances {
            s.camera_distances = axis("grid.camera_distances", v, 1.0, "bounding radii")?;
        }
        let r = &self.render;
        if let Some(v) = r.fov_y {
            if !(v.is_finite() && v > 0.0 && v < 180.0) {
                return Err(invalid(
                    "render.fov_y",
                    format!("{v} is not an angle in (0, 180) degrees"),
                ));
            }
            s.fov_y_deg = v;
        }
        if let Some(v) = r.viewport_height {
            if !(16..=16384).contains(&v) {
                return Err(invalid(
                    "render.viewport_height",
                    format!("{v} pixels is outside 16..=16384"),
                ));
            }
            s.viewport_height = v as u32;
        }
        if let Some(v) = r.samples {
            if !(1..=16).contains(&v) {
                return Err(invalid(
                    "render.samples",
                    format!("{v} is outside 1..=16 (samples per pixel per axis)"),
                ));
            }
            s.samples = v as u32;
        }
        if let Some(v) = r.edge_samples {
            let max = i64::from(crate::render::MAX_EDGE_SAMPLES);
            if !(0..=max).contains(&v) {
                return Err(invalid(
                    "render.edge_samples",
                    format!("{v} is outside 0..={max} (samples per refined edge pixel; 0 = off)"),
                ));
            }
            s.edge_samples = v as u32;
        }
        if let Some(v) = r.edge_tolerance {
            let max = crate::render::MAX_EDGE_TOLERANCE;
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(invalid(
                    "render.edge_tolerance",
                    format!("{v} is outside 0..={max} (stopping tolerance of the edge refinement)"),
                ));
            }
            s.edge_tolerance = v;
        }
        if let Some(v) = r.coverage {
            s.coverage = v;
        }
        if let Some(v) = r.shading {
            s.shading = v;
        }
        if let Some(v) = &r.light_direction {
            s.light = v.parse()?;
        }
        if let Some(v) = r.ambient {
            s.ambient = non_negative("render.ambient", v)?;
        }
        if let Some(v) = r.background {
            s.background = non_negative("render.background", v)?;
        }
        if let Some(v) = &r.views {
            s.views = views(v)?;
        }
        if let Some(t) = &r.texture {
            s.texture = Some(t.resolve()?);
        }
        let m = &self.metric;
        if let Some(v) = m.pixel_pitch {
            s.pixel_pitch = positive("metric.pixel_pitch", v)?;
        }
        if let Some(v) = m.eccentricity {
            s.eccentricity = non_negative("metric.eccentricity", v)?;
        }
        if let Some(v) = m.alpha {
            s.alpha = positive("metric.alpha", v)?;
        }
        if let Some(v) = m.beta {
            s.beta = positive("metric.beta", v)?;
        }
        if let Some(v) = m.masking {
            s.masking = v;
        }
        if let Some(v) = m.masking_channels {
            s.masking_channels = v;
        }
        if let Some(v) = m.aggregator {
            s.aggregator = v;
        }
        if let Some(v) = m.pooling_sigma {
            s.pooling_sigma_deg = positive("metric.pooling_sigma", v)?;
        }
        if let Some(v) = self.table.view_aggregate {
            s.view_aggregate = v;
        }
        if let Some(v) = self.table.per_view {
            s.per_view = v;
        }
        if s.masking_channels && !s.masking {
            return Err(invalid(
                "metric.masking_channels",
                String::from(
                    "per-channel masking needs masking on (metric.masking = true, or --masking)",
                ),
            ));
        }
        if s.per_view && s.views.len() != VIEW_COUNT {
            return Err(invalid(
                "table.per_view",
                format!(
                    "per-view values need all {VIEW_COUNT} views, but render.views keeps {}",
                    s.views.len()
                ),
            ));
        }
        Ok(s)
    }
}

/// A TOML error as one line: `line N: message` (the message names the key).
pub(crate) fn toml_message(e: &toml::de::Error, text: &str) -> String {
    let message = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let line = text
                .get(..span.start)
                .map_or(0, |t| t.matches('\n').count())
                + 1;
            // The line itself, so that the key is named even where the message does not.
            let source = text.lines().nth(line - 1).unwrap_or("").trim();
            if source.is_empty() {
                format!("line {line}: {message}")
            } else {
                let source = crate::scene::uri::shortened(source);
                format!("line {line} (`{source}`): {message}")
            }
        }
        None => message,
    }
}
