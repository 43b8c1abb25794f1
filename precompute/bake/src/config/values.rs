//! The values of the settings that are not plain numbers: the table's vocabulary, the light
//! direction and the view subset.

use std::fmt;

use serde::{Deserialize, Serialize};

use super::{invalid, ConfigError};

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
