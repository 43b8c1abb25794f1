//! `--light L`, `--observer M`, `--display PRESET`, `--pixel-pitch M`, `--fov DEG` and
//! `--viewport PX` for `select`, `tune`, `export` and `report` ([`ViewingArgs`]): the viewing condition of a real display, converted onto the table's
//! observer axis by equal pixels per degree (SPEC §4, [`facetlod_runtime::Display`]), and the
//! camera whose distances a command reads and prints. A preset gives a pitch, a typical viewing
//! distance, a light level and its panel's height as the viewport; `--pixel-pitch`, `--observer`,
//! `--light` and `--viewport` override its parts. Without them every command uses the shared
//! defaults of [`facetlod_runtime::viewing`] on the table's own display and camera
//! (`docs/cli.md#viewing-defaults`).

use clap::{Args, ValueEnum};
use facetlod_bake::tune::Camera;
use facetlod_runtime::{viewing, Display, Selector};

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

/// The viewing flags of `select`, `tune`, `export` and `report`, declared once: `--light` and
/// `--observer` (the viewing condition), then `--display`, `--pixel-pitch`, `--fov` and
/// `--viewport` (the display and the camera). A command whose help says more about `--light` or
/// `--observer` rewords their help line with `#[command(mut_arg(..))]`; the flags, their values
/// and their defaults are the same everywhere.
#[derive(Clone, Debug, Default, Args)]
pub struct ViewingArgs {
    /// Light level L in cd/m² (default 100, or the --display preset's).
    #[arg(long, value_name = "L")]
    pub light: Option<f32>,
    /// Observer distance d in metres (default 0.5, or the --display preset's).
    #[arg(long, value_name = "M")]
    pub observer: Option<f32>,
    /// A display preset: its pixel pitch, typical viewing distance and light level, and its
    /// panel's height as the viewport (--pixel-pitch, --observer, --light and --viewport override
    /// each).
    #[arg(long, value_enum, value_name = "PRESET")]
    pub display: Option<DisplayPreset>,
    /// The display's pixel pitch in metres (default: the preset's, else the table's own).
    #[arg(long, value_name = "M")]
    pub pixel_pitch: Option<f32>,
    /// The camera's vertical field of view in degrees (default: the table's).
    #[arg(long, value_name = "DEG")]
    pub fov: Option<f32>,
    /// The viewport height in pixels (default: the --display preset's panel, else the table's).
    #[arg(long, value_name = "PX")]
    pub viewport: Option<f32>,
}

/// The viewing condition in force: the display and observer on the table's axes, and the camera
/// whose distances the command reads and prints.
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
    /// The table's pixel pitch in metres.
    pub table_pixel_pitch: f32,
    /// The camera's vertical field of view in degrees (--fov, else the table's).
    pub fov_y_deg: f32,
    /// The viewport height in pixels (--viewport, else the preset's panel, else the table's).
    pub viewport_px: f32,
}

impl Resolved {
    /// The camera in force (and the object's world radius, for world distances).
    pub fn camera(&self, selector: &Selector<'_>, radius: Option<f32>) -> Camera {
        Camera::new(selector, self.fov_y_deg, self.viewport_px, radius)
    }

    /// The table's reference distance `d_ref` as a camera distance for the camera in force
    /// (unchanged, bit for bit, when it is the table's).
    pub fn camera_distance(&self, selector: &Selector<'_>, d_ref: f32) -> f32 {
        self.camera(selector, None).distance(d_ref)
    }

    /// The display in a user's words, when it is not the table's ([`display_words`]).
    pub fn display_words(&self) -> Option<String> {
        display_words(
            self.pixel_pitch,
            self.table_pixel_pitch,
            self.observer,
            self.table_observer,
        )
    }

    /// The camera in words: `60° vertical FOV on a 2160 px viewport (the table's FOV, the
    /// desktop-4k-27 panel full screen)`.
    pub fn camera_words(&self, args: &ViewingArgs) -> String {
        let panel = match (args.viewport, args.display) {
            (Some(_), _) => None,
            (None, Some(p)) => Some(format!(
                "the {} panel full screen",
                p.to_possible_value()
                    .map_or_else(String::new, |v| v.get_name().to_string())
            )),
            (None, None) => Some("the table's viewport".into()),
        };
        let from = match (args.fov.is_none(), panel) {
            (true, Some(p)) if p == "the table's viewport" => " (the table's)".to_string(),
            (true, Some(p)) => format!(" (the table's FOV, {p})"),
            (true, None) => " (the table's FOV)".to_string(),
            (false, Some(p)) => format!(" ({p})"),
            (false, None) => String::new(),
        };
        format!(
            "{}° vertical FOV on a {} px viewport{from}",
            self.fov_y_deg, self.viewport_px
        )
    }
}

/// A display of pitch `pitch` seen from `observer` metres, for a table baked at `table_pitch`, in
/// a user's words: its pixels against the table's, and the distance `table_observer` from which
/// the table's display looks the same (equal pixels per degree). `None` when it is the table's.
pub fn display_words(
    pitch: f32,
    table_pitch: f32,
    observer: f32,
    table_observer: f32,
) -> Option<String> {
    if table_observer == observer {
        return None;
    }
    let finer = pitch < table_pitch;
    Some(format!(
        "pixels {:.3} mm wide, {} than the {:.3} mm the table was baked for: seen from {} m they \
         look as {} as the table's display's do from {:.2} m, so facets {}",
        pitch * 1e3,
        if finer { "finer" } else { "coarser" },
        table_pitch * 1e3,
        observer,
        if finer { "small" } else { "large" },
        table_observer,
        if finer {
            "hide nearer the camera than on the table's display"
        } else {
            "stay visible farther from the camera than on the table's display"
        }
    ))
}

impl ViewingArgs {
    /// The display rule: the viewport height is `--viewport`, else the preset's panel (full
    /// screen); `None` for the table's.
    pub fn viewport_px(&self) -> Option<f32> {
        self.viewport
            .or(self.display.map(DisplayPreset::panel_height_px))
    }

    /// `--light` and `--observer` (each None when not given) resolved with the preset and the
    /// shared defaults ([`facetlod_runtime::viewing`]), checked by name, converted to the
    /// table's pitch; the camera from `--fov` and `--viewport` (else the preset's panel, else the
    /// table's).
    pub fn resolve(&self, selector: &Selector<'_>) -> anyhow::Result<Resolved> {
        let preset = self.display.map(DisplayPreset::viewing);
        let light = self
            .light
            .or(preset.map(|p| p.light))
            .unwrap_or(viewing::DEFAULT_LIGHT);
        let observer = self
            .observer
            .or(preset.map(|p| p.observer_m))
            .unwrap_or(viewing::DEFAULT_OBSERVER_M);
        let pitch = self
            .pixel_pitch
            .or(preset.map(|p| p.display.pixel_pitch_m))
            .unwrap_or_else(|| selector.pixel_pitch());
        check::positive("--light", light.into())?;
        check::positive("--observer", observer.into())?;
        check::positive("--pixel-pitch", pitch.into())?;
        if let Some(f) = self.fov {
            if !(f > 0.0 && f < 180.0) {
                anyhow::bail!("--fov {f} must be in (0, 180) degrees");
            }
        }
        if let Some(h) = self.viewport {
            check::positive("--viewport", h.into())?;
        }
        let m = selector.table().metadata();
        let viewport = self.viewport_px();
        let display = Display::new(pitch, 0.0);
        Ok(Resolved {
            light,
            observer,
            pixel_pitch: pitch,
            table_observer: selector.table_observer_distance(&display, observer),
            table_pixel_pitch: selector.pixel_pitch(),
            fov_y_deg: self.fov.unwrap_or(m.fov_y_deg),
            viewport_px: viewport.unwrap_or(m.viewport_height_px as f32),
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
    pub fov_y_deg: f32,
    pub viewport_px: f32,
    pub threshold: f32,
    /// At the table's reference projection.
    pub switch_distances_table: Vec<f32>,
    /// On the panel full screen with the FOV in force (`--fov`, else the table's).
    pub switch_distances: Vec<f32>,
}

/// `--compare-displays`: the presets named (or all), each resolved as `--display PRESET` with the
/// command's `--fov` (so its distances are that command's for the preset).
pub fn compare_displays(
    names: &[String],
    selector: &Selector<'_>,
    thresholds: &[f32],
    fov: Option<f32>,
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
                        facetlod_bake::scene::uri::shortened(n),
                        all.join(", ")
                    )
                })
            })
            .collect::<anyhow::Result<_>>()?
    };
    let mut rows = Vec::new();
    for p in presets {
        // The same resolution as `--display p` alone (its panel full screen), with the FOV given.
        let args = ViewingArgs {
            display: Some(p),
            fov,
            ..ViewingArgs::default()
        };
        let v = args.resolve(selector)?;
        for &t in thresholds {
            let mut d = vec![0f32; selector.lod_count().saturating_sub(1)];
            selector.switch_distances(v.light, v.table_observer, t, &mut d);
            rows.push(DisplayRow {
                display: p
                    .to_possible_value()
                    .map_or_else(String::new, |v| v.get_name().to_string()),
                pixel_pitch: v.pixel_pitch,
                observer: v.observer,
                light: v.light,
                table_observer: v.table_observer,
                fov_y_deg: v.fov_y_deg,
                viewport_px: v.viewport_px,
                threshold: t,
                switch_distances: d.iter().map(|&x| v.camera_distance(selector, x)).collect(),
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
