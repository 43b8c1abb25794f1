//! Export: a table's switch distances in the units and files of the engines that select LODs by
//! distance or projected size (Unity, Unreal, Godot, Bevy, three.js, glTF `MSFT_lod`), and as
//! JSON/CSV for custom pipelines. Formulas and their sources: `docs/export.md`.
//!
//! For one viewing condition (light level L, observer distance d, threshold τ) the runtime's
//! switch distances ([`Selector::switch_distances`], the same ones `facetlod tune` prints) are
//! taken to a target camera (vertical FOV, viewport height) by SPEC §4's projected-size rule
//! ([`Projection::distance_for_reference`]), giving a [`SwitchPlan`]: the LODs an engine draws and
//! the camera distance (in bounding radii) where each begins. Each format module converts those
//! distances with its engine's own formula, so the engine switches where the table says.
//!
//! ```
//! # use facetlod_tables::{write_table, Metadata, TableInput};
//! # let bytes = write_table(&TableInput {
//! #     light: vec![100.0], observer: vec![0.5], camera: vec![2.0, 64.0],
//! #     triangle_counts: vec![5000, 500], metadata: Metadata::default(),
//! #     probabilities: vec![0.0, 0.9, 0.0, 0.1], per_view: None,
//! # }).unwrap();
//! use facetlod_bake::export::{ExportSettings, Format, SwitchPlan};
//! let selector = facetlod_runtime::Selector::open(&bytes)?;
//! let settings = ExportSettings { radius: Some(1.5), ..ExportSettings::new(100.0, 0.5, 0.25) };
//! let plan = SwitchPlan::new(&selector, &settings)?;
//! assert_eq!(plan.levels.len(), 2);
//! let godot = facetlod_bake::export::render(Format::Godot, &plan, "bunny")?;
//! assert!(godot[0].text().contains("visibility_range_end"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bevy;
pub mod gltf;
pub mod godot;
pub mod paths;
pub mod table;
pub mod threejs;
pub mod unity;
pub mod unreal;

use facetlod_runtime::{Projection, Query, Selector};
use facetlod_tables::MAX_LODS;

/// An export format (with the `clap` feature also a `--format` value: `unity`, `threejs`, …).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Format {
    /// Unity: `LODGroup` prefab YAML and the model importer's `lODScreenPercentages`.
    Unity,
    /// Unreal Engine: an editor Python script setting the LOD screen sizes, and their JSON.
    Unreal,
    /// Godot 4: a `.tscn` fragment with visibility ranges per LOD node.
    Godot,
    /// Bevy: `VisibilityRange` components as a `.scn.ron` fragment.
    Bevy,
    /// three.js: `LOD.addLevel` arguments as JSON.
    Threejs,
    /// glTF: the LOD chain as one GLB with `MSFT_lod` and screen coverages.
    Gltf,
    /// JSON: every number of the plan and the table slice it came from.
    Json,
    /// CSV: one row per exported LOD.
    Csv,
}

impl Format {
    /// Every format, in documentation order.
    pub const ALL: [Format; 8] = [
        Self::Unity,
        Self::Unreal,
        Self::Godot,
        Self::Bevy,
        Self::Threejs,
        Self::Gltf,
        Self::Json,
        Self::Csv,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Unity => "unity",
            Self::Unreal => "unreal",
            Self::Godot => "godot",
            Self::Bevy => "bevy",
            Self::Threejs => "threejs",
            Self::Gltf => "gltf",
            Self::Json => "json",
            Self::Csv => "csv",
        }
    }

    /// Whether the engine's rule can follow the runtime's hysteresis band (three.js's per-level
    /// hysteresis, Bevy's cross-fade) while drawing exactly one LOD at a time. Godot's margins
    /// cannot (a hidden node appears only inside the narrowed range, so a camera that starts or
    /// jumps into the band sees nothing), and Unity, Unreal and glTF have none.
    pub fn has_hysteresis(self) -> bool {
        matches!(self, Self::Threejs | Self::Bevy | Self::Json | Self::Csv)
    }

    /// The engine or file kind, for messages.
    pub fn engine(self) -> &'static str {
        match self {
            Self::Unity => "Unity's LODGroup",
            Self::Unreal => "Unreal's LOD screen size",
            Self::Godot => "Godot's visibility range",
            Self::Bevy => "Bevy's VisibilityRange",
            Self::Threejs => "three.js's LOD",
            Self::Gltf => "glTF MSFT_lod",
            Self::Json => "JSON",
            Self::Csv => "CSV",
        }
    }

    /// Whether the format's numbers are world distances (so it needs the bounding radius).
    pub fn needs_radius(self) -> bool {
        matches!(self, Self::Godot | Self::Bevy | Self::Threejs)
    }

    /// The usual file extension of its main output.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Unity => "yaml",
            Self::Unreal => "py",
            Self::Godot => "tscn",
            Self::Bevy => "scn.ron",
            Self::Threejs | Self::Json => "json",
            Self::Gltf => "glb",
            Self::Csv => "csv",
        }
    }
}

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A setting outside its domain.
    #[error("{name} = {value}: {rule}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f32,
        /// What it must be.
        rule: &'static str,
    },
    /// A world-unit format without the bounding radius.
    #[error(
        "--format {format} writes world distances: give the object's world bounding radius \
         (--radius R) or the model (--model FILE)"
    )]
    NeedsRadius {
        /// The format.
        format: &'static str,
    },
    /// The glTF export without the chain's models, or with another number of LODs.
    #[error("{0}")]
    Chain(String),
}

/// The hysteresis margin of [`ExportSettings::new`] and of `facetlod export` without `--margin`.
pub const DEFAULT_MARGIN: f32 = 0.05;

/// The viewing condition and target camera of an export.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ExportSettings {
    /// Light level L in cd/m² (SPEC §2.1).
    pub light: f32,
    /// Observer distance on the table's axis in metres (after any display conversion).
    pub observer: f32,
    /// Threshold τ: the coarsest LOD with probability ≤ τ (SPEC §4).
    pub threshold: f32,
    /// Hysteresis margin in probability units (SPEC §4): moving away, an LOD is taken where its
    /// probability reaches τ − margin; coming back, left where it exceeds τ. Engines with a
    /// distance hysteresis or crossfade get the band between the two distances.
    pub margin: f32,
    /// The target camera's vertical field of view in degrees (`None`: the table's).
    pub fov_y_deg: Option<f32>,
    /// The target viewport height in pixels (`None`: the table's).
    pub viewport_height_px: Option<f32>,
    /// The object's world bounding radius (the table's bounding sphere at the object's scale);
    /// needed by the world-unit formats.
    pub radius: Option<f32>,
    /// The bounding sphere's centre in the model's coordinates (Unity's reference point).
    pub center: [f32; 3],
}

impl ExportSettings {
    /// Settings for a viewing condition with the table's own camera, margin 0.05, no radius.
    pub fn new(light: f32, observer: f32, threshold: f32) -> Self {
        Self {
            light,
            observer,
            threshold,
            margin: DEFAULT_MARGIN,
            fov_y_deg: None,
            viewport_height_px: None,
            radius: None,
            center: [0.0; 3],
        }
    }

    fn check(&self) -> Result<(), ExportError> {
        let bad = |name, value, rule| Err(ExportError::Setting { name, value, rule });
        let positive = "must be finite and > 0";
        if !(self.light > 0.0 && self.light.is_finite()) {
            return bad("light", self.light, positive);
        }
        if !(self.observer > 0.0 && self.observer.is_finite()) {
            return bad("observer", self.observer, positive);
        }
        if !(0.0..=1.0).contains(&self.threshold) {
            return bad("threshold", self.threshold, "must be in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.margin) {
            return bad("margin", self.margin, "must be in [0, 1]");
        }
        if let Some(f) = self.fov_y_deg {
            if !(f > 0.0 && f < 180.0) {
                return bad("fov", f, "must be in (0, 180) degrees");
            }
        }
        if let Some(h) = self.viewport_height_px {
            if !(h > 0.0 && h.is_finite()) {
                return bad("viewport", h, positive);
            }
        }
        if let Some(r) = self.radius {
            if !(r > 0.0 && r.is_finite()) {
                return bad("radius", r, positive);
            }
        }
        Ok(())
    }
}

/// One LOD an engine draws, from the camera distance where it begins to the next level's.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Level {
    /// The table's LOD index.
    pub lod: usize,
    /// Its triangle count.
    pub triangles: u32,
    /// Camera distance (bounding radii, target camera) from which the runtime selects this LOD
    /// or coarser, at τ: where an engine without hysteresis switches to it, and where one with
    /// hysteresis switches back to the finer level. 0 for the first level.
    pub begin: f32,
    /// The same at τ − margin (≥ `begin`, at most halfway in ln D to the next level's `begin`,
    /// see [`Clip`]): where an engine with hysteresis switches to this level when moving away.
    /// 0 for the first level.
    pub begin_hysteresis: f32,
    /// `begin` on the table's own camera axis (reference projection).
    pub begin_table: f32,
    /// `begin_hysteresis` on the table's axis.
    pub begin_hysteresis_table: f32,
}

/// An LOD the plan leaves out, and why.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Omitted {
    /// Not selected at the far end of the table's camera axis: never used.
    NeverReached,
    /// A coarser LOD is acceptable from the same distance: its range is empty.
    EmptyRange,
}

/// A hysteresis band cut short: the τ − margin switch lies at or past halfway (in ln D) to the
/// next level's begin (or is infinite, or past the table's far end for the last level). A band
/// reaching the next switch makes engines that keep per-level state (three.js) skip a level on
/// the way back; the band then ends at the halfway point (the table's far end for the last).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Clip {
    /// The table's LOD index.
    pub lod: usize,
    /// Where the band would end (target camera, bounding radii; may be infinite).
    pub wanted: f32,
    /// Where it ends.
    pub end: f32,
    /// The next level's begin (`None` for the last level).
    pub next: Option<f32>,
}

/// The LODs an engine draws for one viewing condition, and where each begins.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SwitchPlan {
    /// The settings it was made with.
    pub settings: ExportSettings,
    /// The target camera's vertical FOV in degrees (the settings' or the table's).
    pub fov_y_deg: f32,
    /// The target viewport height in pixels.
    pub viewport_height_px: f32,
    /// The levels in order of distance; the first is LOD 0.
    pub levels: Vec<Level>,
    /// The LODs left out.
    pub omitted: Vec<(usize, Omitted)>,
    /// The levels whose hysteresis band was cut short (see [`Clip`]).
    pub clipped: Vec<Clip>,
    /// Whether the runtime's choice never decreased with distance (then the engine's choice is
    /// the runtime's at every distance; otherwise never coarser).
    pub monotone: bool,
    /// The table's camera axis (reference projection) and the same distances at the target camera.
    pub table_axis: Vec<f32>,
    /// [`Self::table_axis`] at the target camera.
    pub camera_axis: Vec<f32>,
    /// Probability of each LOD (outer) at each camera-axis point (inner), at (L, d).
    pub probabilities: Vec<Vec<f32>>,
    /// Triangle count of every LOD of the table.
    pub triangles: Vec<u32>,
}

impl SwitchPlan {
    /// The plan for `settings` over `selector`'s table.
    pub fn new(selector: &Selector<'_>, settings: &ExportSettings) -> Result<Self, ExportError> {
        settings.check()?;
        let meta = selector.table().metadata();
        let fov_y_deg = settings.fov_y_deg.unwrap_or(meta.fov_y_deg);
        let viewport_height_px = settings
            .viewport_height_px
            .unwrap_or(meta.viewport_height_px as f32);
        let projection = selector.projection(fov_y_deg.to_radians(), viewport_height_px);
        let to_camera = |d: f32| projection.distance_for_reference(d);
        let (l, o, t) = (settings.light, settings.observer, settings.threshold);
        let mut at_tau = [0f32; MAX_LODS];
        let mut at_margin = [0f32; MAX_LODS];
        let sw = selector.switch_distances(l, o, t, &mut at_tau);
        selector.switch_distances(l, o, (t - settings.margin).max(0.0), &mut at_margin);
        let n = sw.needed;
        let triangles: Vec<u32> = selector.table().triangle_counts().collect();
        let mut levels = vec![Level {
            lod: 0,
            triangles: triangles.first().copied().unwrap_or(0),
            begin: 0.0,
            begin_hysteresis: 0.0,
            begin_table: 0.0,
            begin_hysteresis_table: 0.0,
        }];
        let mut omitted = Vec::new();
        let mut kept = Vec::new();
        for j in 1..=n {
            let d = at_tau[j - 1];
            if !d.is_finite() {
                omitted.push((j, Omitted::NeverReached));
                continue;
            }
            // A coarser LOD that begins at the same distance makes this one's range empty.
            if at_tau[j..n].first().is_some_and(|&next| next <= d) {
                omitted.push((j, Omitted::EmptyRange));
                continue;
            }
            kept.push((j, d, at_margin[j - 1]));
        }
        let far = selector.table().camera_axis().iter().last().unwrap_or(1.0);
        let mut clipped = Vec::new();
        for (k, &(j, d, dh)) in kept.iter().enumerate() {
            // The band ends halfway (in ln D) to the next level's begin, or at the table's far
            // end: never at or past the next switch, never infinite (docs/export.md).
            let cap = kept
                .get(k + 1)
                .map_or(far.max(d), |&(_, next, _)| (d * next).sqrt().clamp(d, next));
            let want = dh.max(d);
            let dh = want.min(cap);
            if want > cap {
                clipped.push(Clip {
                    lod: j,
                    wanted: want,
                    end: dh,
                    next: kept.get(k + 1).map(|&(_, next, _)| to_camera(next)),
                });
            }
            levels.push(Level {
                lod: j,
                triangles: triangles.get(j).copied().unwrap_or(0),
                begin: to_camera(d),
                begin_hysteresis: to_camera(dh),
                begin_table: d,
                begin_hysteresis_table: dh,
            });
        }
        for c in &mut clipped {
            c.wanted = to_camera(c.wanted);
            c.end = to_camera(c.end);
        }
        let table_axis: Vec<f32> = selector.table().camera_axis().iter().collect();
        let camera_axis = table_axis.iter().map(|&d| to_camera(d)).collect();
        let probabilities = (0..selector.lod_count())
            .map(|lod| {
                table_axis
                    .iter()
                    .map(|&d| {
                        selector
                            .probability(lod, &Query::new(l, o, d))
                            .map_or(1.0, |e| e.probability)
                    })
                    .collect()
            })
            .collect();
        Ok(Self {
            settings: *settings,
            fov_y_deg,
            viewport_height_px,
            levels,
            omitted,
            clipped,
            monotone: sw.monotone,
            table_axis,
            camera_axis,
            probabilities,
            triangles,
        })
    }

    /// tan(fov_y / 2) of the target camera.
    pub fn tan_half_fov(&self) -> f32 {
        (self.fov_y_deg.to_radians() * 0.5).tan()
    }

    /// The world bounding radius, or the error a world-unit `format` gives without it.
    pub fn radius(&self, format: Format) -> Result<f32, ExportError> {
        self.settings.radius.ok_or(ExportError::NeedsRadius {
            format: format.name(),
        })
    }

    /// The projection of the target camera (for checks that go back to the table's axis).
    pub fn projection(&self, selector: &Selector<'_>) -> Projection {
        selector.projection(self.fov_y_deg.to_radians(), self.viewport_height_px)
    }
}

/// One output file of an export: a suffix to add to the output's stem (`""` for the main file)
/// and its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Output {
    /// `""` for the main output, else what replaces its extension (`".json"`).
    pub suffix: &'static str,
    /// The file's bytes.
    pub bytes: Vec<u8>,
}

impl Output {
    fn main(text: String) -> Self {
        Self {
            suffix: "",
            bytes: text.into_bytes(),
        }
    }

    /// The bytes as text (lossy for binary outputs).
    pub fn text(&self) -> std::borrow::Cow<'_, str> {
        String::from_utf8_lossy(&self.bytes)
    }
}

/// The files of `format` for `plan`; `name` names the object in them. The glTF format needs the
/// models: use [`gltf::write`].
pub fn render(format: Format, plan: &SwitchPlan, name: &str) -> Result<Vec<Output>, ExportError> {
    render_file(format, plan, name, None)
}

/// [`render`] for a main output file named `file` (the Unreal script's usage line names it;
/// default `NAME_set_lods.py`).
pub fn render_file(
    format: Format,
    plan: &SwitchPlan,
    name: &str,
    file: Option<&str>,
) -> Result<Vec<Output>, ExportError> {
    Ok(match format {
        Format::Unity => unity::write(plan, name),
        Format::Unreal => unreal::write(plan, name, file),
        Format::Godot => vec![Output::main(godot::write(plan, name)?)],
        Format::Bevy => bevy::write(plan, name)?,
        Format::Threejs => vec![Output::main(threejs::write(plan, name)?)],
        Format::Json => vec![Output::main(table::json(plan, name))],
        Format::Csv => vec![Output::main(table::csv(plan))],
        Format::Gltf => {
            return Err(ExportError::Chain(
                "--format gltf writes the LOD chain's meshes: give the models (--model FILE \
                 --lod FILE ..., or --demo)"
                    .into(),
            ))
        }
    })
}

/// A number as the shortest decimal that reads back as the same `f32` (deterministic, and what
/// the golden files hold).
pub(crate) fn num(x: f32) -> String {
    if x == 0.0 {
        "0.0".into()
    } else if x.fract() == 0.0 && x.abs() < 1e7 {
        format!("{x:.1}")
    } else {
        format!("{x}")
    }
}

/// Adds the viewing condition and the camera a plan was made for (`light`, `observer`,
/// `threshold`, `margin`, `fov_y_deg`, `viewport_height_px`, `radius`, `center`) to the JSON
/// object `doc`: the keys the JSON export and the glTF's `extras.facetlod` share.
pub(crate) fn add_condition(doc: &mut serde_json::Value, plan: &SwitchPlan) {
    let s = &plan.settings;
    let fields = [
        ("light", jnum(s.light)),
        ("observer", jnum(s.observer)),
        ("threshold", jnum(s.threshold)),
        ("margin", jnum(s.margin)),
        ("fov_y_deg", jnum(plan.fov_y_deg)),
        ("viewport_height_px", jnum(plan.viewport_height_px)),
        ("radius", s.radius.map_or(serde_json::Value::Null, jnum)),
        ("center", s.center.iter().map(|&c| jnum(c)).collect()),
    ];
    if let Some(map) = doc.as_object_mut() {
        map.extend(fields.map(|(k, v)| (k.to_string(), v)));
    }
}

/// A number for JSON: the shortest decimal of the `f32` (not its f64 expansion), `null` when not
/// finite.
pub(crate) fn jnum(x: f32) -> serde_json::Value {
    if x.is_finite() {
        format!("{x}")
            .parse::<f64>()
            .map_or(serde_json::Value::Null, serde_json::Value::from)
    } else {
        serde_json::Value::Null
    }
}

/// A header comment's lines: what the numbers were made for, and the notes of
/// [`SwitchPlan::notes`] for `format`.
pub(crate) fn provenance(plan: &SwitchPlan, name: &str, format: Format) -> Vec<String> {
    let s = &plan.settings;
    let mut lines = vec![
        format!("facetlod export of {name}: switch distances for L = {} cd/m², observer {} m (table axis), threshold {}, hysteresis margin {}", num(s.light), num(s.observer), num(s.threshold), num(s.margin)),
        format!("target camera: vertical FOV {}°, viewport height {} px{}", num(plan.fov_y_deg), num(plan.viewport_height_px),
            s.radius.map_or(String::new(), |r| format!(", bounding radius {}", num(r)))),
    ];
    lines.extend(plan.notes(format));
    lines
}

impl SwitchPlan {
    /// What a user of `format`'s file should know: left-out LODs, a choice that is not
    /// monotone, a margin the format cannot express, hysteresis bands cut short. The CLI prints
    /// them on stderr; every file carries them in its header.
    pub fn notes(&self, format: Format) -> Vec<String> {
        let mut lines = Vec::new();
        for (lod, why) in &self.omitted {
            lines.push(match why {
                Omitted::NeverReached => {
                    format!("LOD {lod} is left out: never acceptable within the table's distances")
                }
                Omitted::EmptyRange => format!(
                    "LOD {lod} is left out: a coarser LOD is acceptable from the same distance"
                ),
            });
        }
        if !self.monotone {
            lines.push("the runtime's choice is not monotone in distance: these levels are never coarser than it, and finer in places".into());
        }
        if self.settings.margin > 0.0 && !format.has_hysteresis() && self.levels.len() > 1 {
            lines.push(format!(
                "{} has no hysteresis that keeps exactly one LOD drawn: each LOD switches at \
                 threshold {} both ways (the margin is not used)",
                format.engine(),
                num(self.settings.threshold)
            ));
        }
        if format.has_hysteresis() {
            for c in &self.clipped {
                let wanted = if c.wanted.is_finite() {
                    format!("D {}", num(c.wanted))
                } else {
                    "no distance (never reached at threshold − margin)".into()
                };
                lines.push(match c.next {
                    Some(next) => format!(
                        "LOD {}'s hysteresis band is cut at D {} (halfway in ln D to the next \
                         switch at D {next}) instead of {wanted}, so that no level is skipped on \
                         the way back",
                        c.lod,
                        num(c.end)
                    ),
                    None => format!(
                        "LOD {}'s hysteresis band is cut at the table's far end D {} instead of \
                         {wanted}",
                        c.lod,
                        num(c.end)
                    ),
                });
            }
        }
        lines
    }
}

#[cfg(test)]
mod engine_tests;
#[cfg(test)]
mod tests;
