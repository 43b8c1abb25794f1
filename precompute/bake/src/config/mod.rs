//! Bake settings: the grid and every constant of SPEC §1–3, from a TOML file and/or command-line
//! flags (flags win), validated into [`BakeSettings`].
//!
//! Layering, as ripgrep does it: preset defaults (`default` = SPEC's values, `preview` = a coarse
//! grid for quick looks) ← the TOML file ← the flags. Every key is optional at every layer;
//! validation happens once, on the merged result, and its errors name the key (`grid.lights`).
//! The keys, their defaults and the preset values are listed in `docs/bake.md`.
//!
//! The schema by file: [`preset`](Preset) in `preset.rs`, the sections (`[grid]`, `[render]`,
//! `[metric]`, `[table]`) in `sections.rs`, their non-numeric values in `values.rs`, a layer
//! ([`RawConfig`]) and its merging and validation in `raw.rs` (single values in `validate.rs`),
//! the validated [`BakeSettings`] in `bake_settings.rs`.

use std::path::PathBuf;

mod bake_settings;
mod preset;
mod raw;
mod sections;
mod validate;
mod values;

pub use bake_settings::BakeSettings;
pub use preset::Preset;
pub(crate) use raw::toml_message;
pub use raw::RawConfig;
pub use sections::{RawGrid, RawMetric, RawRender, RawTable, RawTexture};
pub use values::{Aggregator, LightSetting, Shading, ViewAggregation, ViewsSpec};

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

#[cfg(test)]
mod tests {
    use std::path::Path;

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
