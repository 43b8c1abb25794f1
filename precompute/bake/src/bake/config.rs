//! Bake settings: the grid and every constant of SPEC §1–3, from a TOML file and/or command-line
//! flags (flags win), validated into [`BakeSettings`].
//!
//! Layering, as ripgrep does it: preset defaults (`default` = SPEC's values, `preview` = a coarse
//! grid for quick looks) ← the TOML file ← the flags. Every key is optional at every layer;
//! validation happens once, on the merged result, and its errors name the key (`grid.lights`).
//! The keys, their defaults and the preset values are listed in `docs/bake.md`.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::camera::Projection;
use crate::metric::{MetricSettings, Viewing};
use crate::render::RenderSettings;

/// Number of views on the rhombicuboctahedron (SPEC §1).
pub use facetlod_tables::VIEW_COUNT;

/// A configuration error; always names the file or the key at fault.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The config file could not be read.
    #[error("{path}: cannot read the config file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The config file is not valid TOML or has an unknown key or a wrongly typed value.
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the key and the line).
        message: String,
    },
    /// A layer could not be written as TOML (a value TOML cannot hold, such as NaN keys).
    #[error("cannot merge the settings: {0}")]
    Serialize(#[from] toml::ser::Error),
    /// Merged layers do not form valid settings.
    #[error("cannot merge the settings: {0}")]
    Merge(#[from] toml::de::Error),
    /// A key has an invalid value.
    #[error("invalid `{key}`: {message}")]
    Invalid {
        /// The key (`section.name`, e.g. `grid.lights`; flags map onto the same keys).
        key: &'static str,
        /// What is wrong.
        message: String,
    },
}

fn invalid(key: &'static str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key,
        message: message.into(),
    }
}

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

/// The table's vocabulary (`facetlod_tables`): shading model (SPEC §1), per-view aggregator
/// (§2.9) and aggregation over views (§2.10), configured by their lowercase names.
pub use facetlod_tables::{Aggregator, Shading, ViewAggregation};

/// The directional light (SPEC §1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum LightSetting {
    /// Shines along the view direction (the default).
    Headlight,
    /// A fixed direction in camera space (x right, y up, z towards the viewer), towards the light.
    Camera([f64; 3]),
    /// A fixed direction in object space, towards the light.
    Object([f64; 3]),
}

impl fmt::Display for LightSetting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LightSetting::Headlight => write!(f, "headlight"),
            LightSetting::Camera([x, y, z]) => write!(f, "camera:{x},{y},{z}"),
            LightSetting::Object([x, y, z]) => write!(f, "object:{x},{y},{z}"),
        }
    }
}

impl std::str::FromStr for LightSetting {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        parse_light(s).map_err(|m| invalid("render.light_direction", m))
    }
}

/// [`LightSetting`]'s parser; [`ConfigError::Invalid`] puts its message under the key.
fn parse_light(s: &str) -> Result<LightSetting, String> {
    let s = s.trim();
    if s.eq_ignore_ascii_case("headlight") {
        return Ok(LightSetting::Headlight);
    }
    let (space, rest) = s
        .split_once(':')
        .ok_or_else(|| format!("`{s}` is not `headlight`, `camera:X,Y,Z` or `object:X,Y,Z`"))?;
    let parts: Vec<&str> = rest.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("`{s}`: a direction needs three components X,Y,Z"));
    }
    let mut v = [0.0f64; 3];
    for (slot, part) in v.iter_mut().zip(&parts) {
        *slot = part
            .trim()
            .parse::<f64>()
            .map_err(|_| format!("`{s}`: `{part}` is not a number"))?;
    }
    if !v.iter().all(|c| c.is_finite()) || v.iter().all(|c| *c == 0.0) {
        return Err(format!("`{s}`: the direction must be finite and not zero"));
    }
    match space.trim().to_ascii_lowercase().as_str() {
        "camera" => Ok(LightSetting::Camera(v)),
        "object" => Ok(LightSetting::Object(v)),
        other => Err(format!(
            "`{other}` is not a light space (use `camera` or `object`)"
        )),
    }
}

/// The view subset to render: `"all"` or a list of view indices (0–23).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ViewsSpec {
    /// `"all"` (any other string is an error at validation).
    Word(String),
    /// Explicit indices.
    List(Vec<i64>),
}

impl std::str::FromStr for ViewsSpec {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        if s.trim().eq_ignore_ascii_case("all") {
            return Ok(ViewsSpec::Word("all".into()));
        }
        s.split(',')
            .map(|p| {
                p.trim().parse::<i64>().map_err(|_| {
                    invalid(
                        "render.views",
                        format!("`{p}` is not a view index (0-23) or `all`"),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map(ViewsSpec::List)
    }
}

// One schema for the TOML file, the manifest's `[settings]` and the command line: each section
// below is deserialised from TOML and, with the `clap` feature (the `facetlod` binary's), parsed
// from flags. A field's doc comment is its `--help` line; the key in brackets is its TOML key.

/// `clap` value parsers for the table's vocabulary, by name (listed in `--help`).
#[cfg(feature = "clap")]
mod flags {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};

    /// A parser of one vocabulary enum by its lowercase names; the names were checked by
    /// `PossibleValuesParser`, so the parse cannot fail.
    pub fn names<T>(names: &'static [&'static str]) -> impl TypedValueParser<Value = T>
    where
        T: std::str::FromStr + Default + Clone + Send + Sync + 'static,
    {
        PossibleValuesParser::new(names).map(|s| s.parse().unwrap_or_default())
    }

    /// `--preset`, with each preset's description in `--help`.
    pub fn preset() -> impl TypedValueParser<Value = super::Preset> {
        let values =
            super::Preset::ALL.map(|p| PossibleValue::new(p.as_str()).help(p.description()));
        PossibleValuesParser::new(values).map(|s| s.parse().unwrap_or_default())
    }
}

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

fn positive(key: &'static str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("{v} must be a finite number > 0")))
    }
}

fn non_negative(key: &'static str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("{v} must be a finite number ≥ 0")))
    }
}

fn axis(key: &'static str, v: &[f64], above: f64, unit: &str) -> Result<Vec<f64>, ConfigError> {
    if v.is_empty() {
        return Err(invalid(key, "the axis needs at least one value"));
    }
    if v.len() > facetlod_tables::MAX_AXIS_LEN {
        return Err(invalid(
            key,
            format!(
                "{} values is more than {} (the table format's limit per axis)",
                v.len(),
                facetlod_tables::MAX_AXIS_LEN
            ),
        ));
    }
    for &x in v {
        if !(x.is_finite() && x > above) {
            return Err(invalid(
                key,
                format!("{x} must be a finite number > {above} ({unit})"),
            ));
        }
    }
    if let Some(w) = v.windows(2).find(|w| w[1] <= w[0]) {
        return Err(invalid(
            key,
            format!(
                "values must be strictly increasing, but {} is followed by {}",
                w[0], w[1]
            ),
        ));
    }
    Ok(v.to_vec())
}

fn views(v: &ViewsSpec) -> Result<Vec<usize>, ConfigError> {
    const KEY: &str = "render.views";
    match v {
        ViewsSpec::Word(w) if w.eq_ignore_ascii_case("all") => Ok((0..VIEW_COUNT).collect()),
        ViewsSpec::Word(w) => Err(invalid(KEY, format!("`{w}` is not `all` or a list"))),
        ViewsSpec::List(list) => {
            if list.is_empty() {
                return Err(invalid(KEY, "the list of views is empty"));
            }
            let mut out = Vec::with_capacity(list.len());
            for &k in list {
                if !(0..VIEW_COUNT as i64).contains(&k) {
                    return Err(invalid(KEY, format!("view {k} is outside 0..=23")));
                }
                let k = k as usize;
                if out.contains(&k) {
                    return Err(invalid(KEY, format!("view {k} is listed twice")));
                }
                out.push(k);
            }
            out.sort_unstable();
            Ok(out)
        }
    }
}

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

    /// The render settings of a bake.
    /// The edge refinement's sampling ([`crate::render::EdgeSampling`]).
    pub fn edge_sampling(&self) -> crate::render::EdgeSampling {
        crate::render::EdgeSampling {
            samples: self.edge_samples,
            tolerance: self.edge_tolerance,
        }
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<BakeSettings, ConfigError> {
        RawConfig::from_toml(text, Path::new("test.toml"))?.resolve()
    }

    #[test]
    fn settings_come_back_from_a_tables_header() {
        // Non-default values everywhere the header records something.
        let s = parse(
            "[render]\nfov_y = 75.0\nviewport_height = 720\nsamples = 3\nedge_samples = 64\n\
             shading = \"flat\"\nambient = 0.07\nbackground = 0.3\nviews = [0, 5, 23]\n\
             light_direction = \"camera:0.1,0.7,0.3\"\n\
             [metric]\npixel_pitch = 0.000155\neccentricity = 2.5\nalpha = 1.5\nbeta = 3.2\n\
             masking = true\naggregator = \"mean\"\npooling_sigma = 0.4\n\
             [table]\nview_aggregate = \"max\"\n",
        )
        .unwrap();
        let m = s.metadata([7; 32]);
        let back = BakeSettings::from_metadata(&m, false);
        assert_eq!(back.metadata([7; 32]), m);
        // The decimals, not their f32 expansions, so renders and metric match the bake's.
        assert_eq!(
            (back.ambient, back.pooling_sigma_deg, back.pixel_pitch),
            (0.07, 0.4, 0.000155)
        );
        assert_eq!(back.render_settings(), s.render_settings());
        assert_eq!(back.metric_settings(), s.metric_settings());
        assert_eq!(back.views, [0, 5, 23]);
    }

    #[test]
    fn defaults_are_spec_values() {
        let s = RawConfig::default().resolve().unwrap();
        assert_eq!(s.cell_count(), 5 * 6 * 15);
        assert_eq!(s.views.len(), 24);
        assert_eq!((s.fov_y_deg, s.viewport_height, s.samples), (60.0, 1080, 2));
        assert_eq!(s.background, 0.18);
        assert_eq!(s.pixel_pitch, 0.000277);
        assert_eq!((s.alpha, s.beta), (1.0, 3.5));
        assert_eq!(s.aggregator, Aggregator::Detect);
        assert_eq!(s.shading, Shading::Phong);
        assert_eq!(s.light, LightSetting::Headlight);
    }

    #[test]
    fn flags_win_over_file_and_preset_applies_first() {
        let file = RawConfig::from_toml(
            "preset = \"preview\"\n[grid]\nlights = [5, 50]\n[render]\nsamples = 3\n",
            Path::new("f.toml"),
        )
        .unwrap();
        let mut flags = RawConfig::default();
        flags.render.samples = Some(4);
        let s = file.overlay(&flags).unwrap().resolve().unwrap();
        assert_eq!(s.lights, vec![5.0, 50.0]); // file over preset
        assert_eq!(s.samples, 4); // flag over file
        assert_eq!(s.viewport_height, 360); // preview preset
    }

    #[test]
    fn the_effective_config_round_trips_through_toml() {
        let mut s = Preset::Preview.settings();
        s.views = vec![1, 5];
        s.light = LightSetting::Object([0.0, 1.0, 0.5]);
        s.masking = true;
        let back = parse(&s.to_toml().unwrap()).unwrap();
        assert_eq!(back, s);
        assert_eq!(
            parse(&BakeSettings::default().to_toml().unwrap()).unwrap(),
            BakeSettings::default()
        );
    }

    #[test]
    fn errors_name_the_key() {
        let cases = [
            ("[grid]\nlights = [10, 5]\n", "grid.lights"),
            (
                "[grid]\ncamera_distances = [1, 2]\n",
                "grid.camera_distances",
            ),
            (
                "[grid]\nobserver_distances = []\n",
                "grid.observer_distances",
            ),
            ("[render]\nsamples = 0\n", "render.samples"),
            ("[render]\nfov_y = 190\n", "render.fov_y"),
            (
                "[render]\nlight_direction = \"sideways\"\n",
                "render.light_direction",
            ),
            ("[render]\nviews = [0, 24]\n", "render.views"),
            ("[render]\nviews = [3, 3]\n", "render.views"),
            ("[metric]\nbeta = -1\n", "metric.beta"),
            (
                "[render]\nviews = [0]\n[table]\nper_view = true\n",
                "table.per_view",
            ),
        ];
        for (text, key) in cases {
            let err = parse(text).unwrap_err().to_string();
            assert!(
                err.contains(key),
                "{text:?} gave {err:?}, which does not name {key}"
            );
        }
    }

    #[test]
    fn unknown_keys_and_bad_types_are_toml_errors_naming_the_file_and_key() {
        let err = parse("[grid]\nlight = [1]\n").unwrap_err().to_string();
        assert!(err.contains("test.toml") && err.contains("light"), "{err}");
        let err = parse("[render]\nshading = \"toon\"\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("test.toml") && err.contains("toon"), "{err}");
    }

    #[test]
    fn light_settings_parse() {
        assert_eq!("headlight".parse().ok(), Some(LightSetting::Headlight));
        assert_eq!(
            "camera: 0, 1, 0".parse().ok(),
            Some(LightSetting::Camera([0.0, 1.0, 0.0]))
        );
        assert!("object:0,0,0".parse::<LightSetting>().is_err());
        assert!("object:1,2".parse::<LightSetting>().is_err());
    }
}
