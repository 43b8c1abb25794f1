//! `--display PRESET` and `--pixel-pitch M` for `select` and `tune`: the viewing condition of a
//! real display, converted onto the table's observer axis by equal pixels per degree (SPEC §4,
//! [`facetlod_runtime::Display`]). A preset gives a pitch, a typical viewing distance and a light
//! level; `--pixel-pitch`, `--observer` and `--light` override its parts (`docs/runtime.md`).

use clap::{Args, ValueEnum};
use facetlod_runtime::{Display, Selector};

use crate::check;

/// A display class with typical viewing conditions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DisplayPreset {
    /// 24-inch 1920×1080 desktop monitor (SPEC's default pitch, 0.277 mm) at 0.6 m, L = 100 cd/m².
    #[value(name = "desktop-1080p-24")]
    Desktop1080p24,
    /// 27-inch 2560×1440 monitor (0.233 mm) at 0.65 m, L = 100 cd/m².
    #[value(name = "desktop-1440p-27")]
    Desktop1440p27,
    /// 27-inch 3840×2160 monitor (0.156 mm) at 0.6 m, L = 100 cd/m².
    #[value(name = "desktop-4k-27")]
    Desktop4k27,
    /// 65-inch 3840×2160 television (0.375 mm) at 2.5 m, L = 150 cd/m².
    #[value(name = "tv-4k-65")]
    Tv4k65,
    /// 7-inch 1280×800 handheld (0.118 mm) at 0.4 m, L = 150 cd/m².
    #[value(name = "handheld-800p-7")]
    Handheld800p7,
    /// 6-inch 2400×1080 phone (0.058 mm) at 0.3 m, L = 250 cd/m² (indoors; outdoors 500–1000).
    #[value(name = "phone-6")]
    Phone6,
}

impl DisplayPreset {
    /// The panel's height in pixels (a game's viewport height on it, full screen).
    pub fn panel_height_px(self) -> f32 {
        match self {
            Self::Desktop1080p24 | Self::Phone6 => 1080.0,
            Self::Desktop1440p27 => 1440.0,
            Self::Desktop4k27 | Self::Tv4k65 => 2160.0,
            Self::Handheld800p7 => 800.0,
        }
    }
}

/// What a preset stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viewing {
    /// The display (pitch from the panel's size; white level).
    pub display: Display,
    /// Typical eye-to-screen distance in metres.
    pub observer_m: f32,
    /// Typical light level L in cd/m² (SPEC §2.1: a head-lit white diffuse surface).
    pub light: f32,
}

impl DisplayPreset {
    /// The preset's panel, viewing distance and light level. The light levels are a white diffuse
    /// surface at half the display's typical SDR white (200 nits desktop, 300 TV and handheld, 500
    /// phone), the usual exposure of a game scene.
    pub fn viewing(self) -> Viewing {
        let (inches, w, h, white, observer_m) = match self {
            Self::Desktop1080p24 => (24.0, 1920.0, 1080.0, 200.0, 0.6),
            Self::Desktop1440p27 => (27.0, 2560.0, 1440.0, 200.0, 0.65),
            Self::Desktop4k27 => (27.0, 3840.0, 2160.0, 200.0, 0.6),
            Self::Tv4k65 => (65.0, 3840.0, 2160.0, 300.0, 2.5),
            Self::Handheld800p7 => (7.0, 1280.0, 800.0, 300.0, 0.4),
            Self::Phone6 => (6.0, 2400.0, 1080.0, 500.0, 0.3),
        };
        let display = Display::from_panel(inches, w, h, white);
        Viewing {
            display,
            observer_m,
            light: display.light_level(0.5),
        }
    }
}

/// `--display` and `--pixel-pitch`.
#[derive(Clone, Debug, Default, Args)]
pub struct DisplayArgs {
    /// A display preset: its pixel pitch, typical viewing distance and light level
    /// (--pixel-pitch, --observer and --light override each).
    #[arg(long, value_enum, value_name = "PRESET")]
    pub display: Option<DisplayPreset>,
    /// The display's pixel pitch in metres (default: the preset's, else the table's own).
    #[arg(long, value_name = "M")]
    pub pixel_pitch: Option<f32>,
}

/// The viewing condition on the table's axes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Resolved {
    /// Light level L in cd/m².
    pub light: f32,
    /// The observer's distance from the display in metres.
    pub observer: f32,
    /// The display's pixel pitch in metres.
    pub pixel_pitch: f32,
    /// The observer distance on the table's axis (`observer · p_table / pixel_pitch`).
    pub table_observer: f32,
}

impl DisplayArgs {
    /// `--light` and `--observer` (each None when not given) resolved with the preset, checked by
    /// name, and converted to the table's pitch. `default_*` apply without a preset.
    pub fn resolve(
        &self,
        selector: &Selector<'_>,
        light: Option<f32>,
        observer: Option<f32>,
        default_light: Option<f32>,
        default_observer: Option<f32>,
    ) -> anyhow::Result<Resolved> {
        let preset = self.display.map(DisplayPreset::viewing);
        let missing = |what: &str| {
            anyhow::anyhow!("give {what} or --display PRESET (e.g. --display desktop-4k-27)")
        };
        let light = light
            .or(preset.map(|p| p.light))
            .or(default_light)
            .ok_or_else(|| missing("--light L"))?;
        let observer = observer
            .or(preset.map(|p| p.observer_m))
            .or(default_observer)
            .ok_or_else(|| missing("--observer M"))?;
        let pitch = self
            .pixel_pitch
            .or(preset.map(|p| p.display.pixel_pitch_m))
            .unwrap_or_else(|| selector.pixel_pitch());
        check::positive("--light", light.into())?;
        check::positive("--observer", observer.into())?;
        check::positive("--pixel-pitch", pitch.into())?;
        let display = Display::new(pitch, 0.0);
        Ok(Resolved {
            light,
            observer,
            pixel_pitch: pitch,
            table_observer: selector.table_observer_distance(&display, observer),
        })
    }
}

/// One display preset's switch distances for one threshold (`tune` and `report`
/// `--compare-displays`).
#[derive(Debug, serde::Serialize)]
pub struct DisplayRow {
    pub display: String,
    pub pixel_pitch: f32,
    pub observer: f32,
    pub light: f32,
    pub table_observer: f32,
    pub viewport_px: f32,
    pub threshold: f32,
    /// At the table's reference projection.
    pub switch_distances_table: Vec<f32>,
    /// On the panel full screen with the table's FOV.
    pub switch_distances: Vec<f32>,
}

/// `--compare-displays`: the presets named (or all).
pub fn compare_displays(
    names: &[String],
    selector: &Selector<'_>,
    thresholds: &[f32],
) -> anyhow::Result<Vec<DisplayRow>> {
    let presets: Vec<DisplayPreset> = if names.iter().any(|n| n == "all") {
        DisplayPreset::value_variants().to_vec()
    } else {
        names
            .iter()
            .map(|n| {
                DisplayPreset::from_str(n, false).map_err(|_| {
                    let all: Vec<String> = DisplayPreset::value_variants()
                        .iter()
                        .filter_map(|p| p.to_possible_value().map(|v| v.get_name().to_string()))
                        .collect();
                    anyhow::anyhow!(
                        "--compare-displays {}: not a display preset ({}, or all)",
                        facetlod::scene::uri::shortened(n),
                        all.join(", ")
                    )
                })
            })
            .collect::<anyhow::Result<_>>()?
    };
    let fov = selector.table().metadata().fov_y_deg.to_radians();
    let mut rows = Vec::new();
    for p in presets {
        let v = p.viewing();
        let table_observer = selector.table_observer_distance(&v.display, v.observer_m);
        let h = p.panel_height_px();
        let projection = selector.projection(fov, h);
        for &t in thresholds {
            let mut d = vec![0f32; selector.lod_count().saturating_sub(1)];
            selector.switch_distances(v.light, table_observer, t, &mut d);
            rows.push(DisplayRow {
                display: p
                    .to_possible_value()
                    .map_or_else(String::new, |v| v.get_name().to_string()),
                pixel_pitch: v.display.pixel_pitch_m,
                observer: v.observer_m,
                light: v.light,
                table_observer,
                viewport_px: h,
                threshold: t,
                switch_distances: d
                    .iter()
                    .map(|&x| projection.distance_for_reference(x))
                    .collect(),
                switch_distances_table: d,
            });
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_have_their_panels_pitch() {
        let pitch = |p: DisplayPreset| p.viewing().display.pixel_pitch_m * 1000.0;
        // mm, from the panels' diagonals and resolutions (issue 16's figures).
        for (p, mm) in [
            (DisplayPreset::Desktop1080p24, 0.277),
            (DisplayPreset::Desktop1440p27, 0.233),
            (DisplayPreset::Desktop4k27, 0.156),
            (DisplayPreset::Tv4k65, 0.375),
            (DisplayPreset::Handheld800p7, 0.118),
            (DisplayPreset::Phone6, 0.058),
        ] {
            assert!((pitch(p) - mm).abs() < 0.001, "{p:?}: {}", pitch(p));
        }
        // Every preset round-trips through its command-line name.
        for p in DisplayPreset::value_variants() {
            let name = p.to_possible_value().unwrap();
            assert_eq!(DisplayPreset::from_str(name.get_name(), false), Ok(*p));
        }
    }
}
