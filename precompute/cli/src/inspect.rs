//! `facetlod inspect TABLE`: the header and settings in words, the axes, the LODs with their
//! triangle counts and the probabilities as readable tables; `--json` for tools.

use std::path::PathBuf;

use clap::Args;
use facetlod_tables::{Aggregator, LightDirection, Metadata, Shading, Table, ViewAggregation};
use serde_json::json;

use facetlod_bake::bake::hash::hex;

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod inspect bunny.facetlod                               # a summary per LOD
  facetlod inspect bunny.facetlod --cells                       # every (L, d) slice
  facetlod inspect bunny.facetlod --light 100 --observer 0.5   # only that (L, d) slice
  facetlod inspect bunny.facetlod --json | jq '.lods'";

/// `facetlod inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The table file.
    pub table: PathBuf,
    /// Print JSON (header, axes, LODs, `probabilities[light][observer][camera][lod]`).
    #[arg(long)]
    pub json: bool,
    /// Show only the probabilities at the light level nearest to L (cd/m²).
    #[arg(long, value_name = "L")]
    pub light: Option<f64>,
    /// Show only the probabilities at the observer distance nearest to d (m).
    #[arg(long, value_name = "D")]
    pub observer: Option<f64>,
    /// Print the probabilities of every (L, d) slice (default: a summary per LOD; --light and
    /// --observer print the slices they pick).
    #[arg(long)]
    pub cells: bool,
}

fn shading(s: Shading) -> &'static str {
    match s {
        Shading::Flat => "flat",
        Shading::Gouraud => "gouraud",
        Shading::Phong => "phong",
    }
}

fn aggregator(a: Aggregator) -> &'static str {
    match a {
        Aggregator::Detect => "detect",
        Aggregator::Mean => "mean",
        Aggregator::Max => "max",
        Aggregator::Psum => "psum",
    }
}

fn view_aggregation(v: ViewAggregation) -> &'static str {
    match v {
        ViewAggregation::Mean => "mean",
        ViewAggregation::Max => "max",
    }
}

/// The light setting in words: `headlight`, `camera-space (x, y, z)` or `object-space (x, y, z)`.
fn light_words(l: &LightDirection) -> String {
    match l {
        LightDirection::Headlight => "headlight".to_string(),
        LightDirection::Camera([x, y, z]) => format!("camera-space ({x}, {y}, {z})"),
        LightDirection::Object([x, y, z]) => format!("object-space ({x}, {y}, {z})"),
    }
}

/// The light setting's kind, as the config spells it.
fn light_kind(l: &LightDirection) -> &'static str {
    match l {
        LightDirection::Headlight => "headlight",
        LightDirection::Camera(_) => "camera",
        LightDirection::Object(_) => "object",
    }
}

/// The rendered views' indices (0–23, increasing).
fn views(m: &Metadata) -> Vec<usize> {
    (0..facetlod_tables::VIEW_COUNT)
        .filter(|&v| m.renders_view(v))
        .collect()
}

/// The view subset in words: `all 24` or `5 of 24: 0, 3, …`.
fn views_words(m: &Metadata) -> String {
    let v = views(m);
    if v.len() == facetlod_tables::VIEW_COUNT {
        format!("all {}", v.len())
    } else {
        let list: Vec<String> = v.iter().map(ToString::to_string).collect();
        format!(
            "{} of {}: {}",
            v.len(),
            facetlod_tables::VIEW_COUNT,
            list.join(", ")
        )
    }
}

/// The refinement rule in words.
fn refinement_rule(rule: u8) -> &'static str {
    match rule {
        facetlod_tables::REFINEMENT_NONE => "none",
        facetlod_tables::REFINEMENT_SPEC => "progressive edge refinement",
        facetlod_tables::REFINEMENT_CONVERGED => "progressive edge refinement with a stopping rule",
        facetlod_tables::REFINEMENT_EXACT => {
            "exact edge pixels (visible fragments clipped to the pixel), the rest progressive with a stopping rule"
        }
        _ => "unknown",
    }
}

/// The sampling in words: `2×2 base, 256 samples per edge pixel (rule 1)` or `2×2 base, no edge
/// refinement`.
fn sampling_words(m: &Metadata) -> String {
    let s = m.samples_per_axis;
    if m.edge_samples == 0 {
        format!("{s}×{s} base samples per pixel, no edge refinement (rule 0)")
    } else {
        let stop = if m.edge_tolerance > 0.0 {
            format!(
                ", doubled from {} until the standard error of the difference is under {}",
                facetlod_bake::render::refine::first_stage_samples(m.edge_samples),
                m.edge_tolerance
            )
        } else {
            String::new()
        };
        format!(
            "{s}×{s} base samples per pixel, up to {} per edge pixel (rule {}: {}; edge where the \
             base samples disagree on hit/miss or span more than {}; more samples where an LOD's \
             difference to the reference spans more than {} inside the pixel{stop})",
            m.edge_samples,
            m.refinement_rule,
            refinement_rule(m.refinement_rule),
            m.edge_span,
            m.edge_difference
        )
    }
}

/// An f32 header value as the shortest f64 that prints like it (0.18, not 0.18000000715255737);
/// converting the JSON number back to f32 gives the stored value.
fn short(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

fn nearest(axis: &[f32], v: Option<f64>) -> Vec<usize> {
    match v {
        None => (0..axis.len()).collect(),
        Some(v) => {
            let best = axis
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    (f64::from(*a.1) - v)
                        .abs()
                        .total_cmp(&(f64::from(*b.1) - v).abs())
                })
                .map_or(0, |(i, _)| i);
            vec![best]
        }
    }
}

fn fmt_axis(a: &[f32]) -> String {
    a.iter()
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The table as JSON.
pub fn to_json(table: &Table<'_>, file: &std::path::Path) -> serde_json::Value {
    let light: Vec<f32> = table.light_axis().iter().collect();
    let obs: Vec<f32> = table.observer_axis().iter().collect();
    let cam: Vec<f32> = table.camera_axis().iter().collect();
    let block = |view: Option<usize>| -> serde_json::Value {
        (0..light.len())
            .map(|l| {
                (0..obs.len())
                    .map(|o| {
                        (0..cam.len())
                            .map(|c| {
                                (0..table.lod_count())
                                    .map(|lod| {
                                        table.probability(view, l, o, c, lod).unwrap_or(f32::NAN)
                                    })
                                    .collect::<Vec<_>>()
                            })
                            .collect::<Vec<_>>()
                    })
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
            .into()
    };
    let m = table.metadata();
    let per_view: serde_json::Value = if table.has_per_view() {
        (0..facetlod_tables::VIEW_COUNT)
            .map(|v| block(Some(v)))
            .collect::<Vec<_>>()
            .into()
    } else {
        serde_json::Value::Null
    };
    let mut out = json!({
        "file": file.display().to_string(),
        "bytes": table.as_bytes().len(),
        "format_version": table.version(),
        "content_hash": hex(table.content_hash()),
        "projection": { "fov_y_deg": short(m.fov_y_deg), "viewport_height_px": m.viewport_height_px },
        "pixel_pitch_m": short(m.pixel_pitch_m),
        "shading": shading(m.shading),
        "light": {
            "kind": light_kind(&m.light),
            "direction": match m.light {
                LightDirection::Headlight => serde_json::Value::Null,
                LightDirection::Camera(v) | LightDirection::Object(v) => json!(v.map(short)),
            },
            "description": light_words(&m.light),
        },
        "ambient": short(m.ambient),
        "background": short(m.background),
        "samples_per_axis": m.samples_per_axis,
        "sampling": {
            "base_samples_per_axis": m.samples_per_axis,
            "edge_samples": m.edge_samples,
            "refinement_rule": m.refinement_rule,
            "refinement": refinement_rule(m.refinement_rule),
            "edge_span": short(m.edge_span),
            "edge_difference": short(m.edge_difference),
            "edge_tolerance": short(m.edge_tolerance),
        },
        "alpha": short(m.alpha),
        "beta": short(m.beta),
        "eccentricity_deg": short(m.eccentricity_deg),
        "aggregator": aggregator(m.aggregator),
        "pooling_sigma_deg": short(m.pooling_sigma_deg),
        "view_aggregation": view_aggregation(m.view_aggregation),
        "masking": m.masking,
        "masking_exponent": short(m.masking_exponent),
        "views_rendered": views(&m),
        "view_mask": m.view_mask,
        "views_kept": table.view_count(),
        "axes": { "light_cd_m2": light, "observer_m": obs, "camera_radii": cam },
        "lods": table.triangle_counts().enumerate()
            .map(|(i, t)| json!({"lod": i, "triangles": t})).collect::<Vec<_>>(),
        "probabilities": block(None),
        "per_view": per_view,
    });
    // Only tables masked per channel have the key (other tables' JSON is unchanged).
    if m.masking_channels {
        out["masking_channels"] = json!(true);
    }
    // Only textured tables have the key (untextured tables' JSON is unchanged).
    if let Some(t) = m.texture {
        out["texture"] = json!({
            "kind": "perlin",
            "frequency_cycles_per_radius": short(t.frequency),
            "contrast": short(t.contrast),
            "seed": t.seed,
            "stretch": t.stretch.map(short),
        });
    }
    out
}

/// The header's settings in words, as `(label, text)` rows (`inspect` prints them; `report` shows
/// them in a table).
pub(crate) fn settings_words(table: &Table<'_>) -> Vec<(&'static str, String)> {
    let m = table.metadata();
    vec![
        ("content hash", hex(table.content_hash())),
        (
            "projection",
            format!(
                "vertical FOV {}°, viewport height {} px (camera distances are at this projection)",
                m.fov_y_deg, m.viewport_height_px
            ),
        ),
        (
            "display",
            format!("pixel pitch {} mm", m.pixel_pitch_m * 1e3),
        ),
        (
            "rendering",
            format!(
                "{} shading; light {}; ambient {}; background {}{}",
                shading(m.shading),
                light_words(&m.light),
                m.ambient,
                m.background,
                m.texture.map_or(String::new(), |t| format!(
                    "; solid Perlin noise texture: {} cycles per radius, contrast {}, seed {}, \
                     stretch {:?}",
                    t.frequency, t.contrast, t.seed, t.stretch
                ))
            ),
        ),
        ("sampling", sampling_words(&m)),
        (
            "metric",
            format!(
                "psychometric α = {}, β = {}; eccentricity {}°; masking {} (exponent {})",
                m.alpha,
                m.beta,
                m.eccentricity_deg,
                match (m.masking, m.masking_channels) {
                    (false, _) => "off",
                    (true, false) => "on",
                    (true, true) => "on, per channel",
                },
                m.masking_exponent
            ),
        ),
        (
            "aggregator",
            format!(
                "{} per view; pooling σ = {}°{}",
                aggregator(m.aggregator),
                m.pooling_sigma_deg,
                if m.aggregator == Aggregator::Detect {
                    ""
                } else {
                    " (used by detect only)"
                }
            ),
        ),
        (
            "views",
            format!(
                "{} rendered; {} over them{}",
                views_words(&m),
                view_aggregation(m.view_aggregation),
                if table.has_per_view() {
                    "; the 24 per-view values are kept too"
                } else {
                    ""
                }
            ),
        ),
    ]
}

pub(super) fn run(a: InspectArgs) -> anyhow::Result<()> {
    if let Some(l) = a.light {
        crate::check::positive("--light", l)?;
    }
    if let Some(d) = a.observer {
        crate::check::positive("--observer", d)?;
    }
    let bytes = super::read_table_file(&a.table)?;
    let table = Table::open(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", a.table.display()))?;
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&to_json(&table, &a.table))?
        );
        return Ok(());
    }
    let light: Vec<f32> = table.light_axis().iter().collect();
    let obs: Vec<f32> = table.observer_axis().iter().collect();
    let cam: Vec<f32> = table.camera_axis().iter().collect();
    outln!(
        "{}: facetlod table, format version {}, {} bytes, checksum ok",
        a.table.display(),
        table.version(),
        bytes.len()
    );
    for (label, text) in settings_words(&table) {
        outln!("  {label:<17} {text}");
    }
    outln!("axes");
    outln!("  light L            (cd/m²)          {}", fmt_axis(&light));
    outln!("  observer distance d (m)             {}", fmt_axis(&obs));
    outln!("  camera distance D  (bounding radii) {}", fmt_axis(&cam));
    outln!("LODs ({})", table.lod_count());
    let tris: Vec<u32> = table.triangle_counts().collect();
    for (i, t) in tris.iter().enumerate() {
        let pct = if tris[0] > 0 {
            100.0 * f64::from(*t) / f64::from(tris[0])
        } else {
            0.0
        };
        outln!("  LOD {i:<3} {t:>10} triangles ({pct:.1} % of LOD 0)");
    }
    if a.cells || a.light.is_some() || a.observer.is_some() {
        print_slices(&table, &a);
    } else {
        print_summary(&table);
    }
    Ok(())
}

/// Per LOD: the range of its probabilities over the whole table, at the nearest and at the
/// farthest camera distance; then how to see every cell.
fn print_summary(table: &Table<'_>) {
    let (nl, no, nc) = (
        table.light_axis().len(),
        table.observer_axis().len(),
        table.camera_axis().len(),
    );
    let cam: Vec<f32> = table.camera_axis().iter().collect();
    let range = |lod: usize, cams: &[usize]| {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for l in 0..nl {
            for o in 0..no {
                for &c in cams {
                    let p = table.probability(None, l, o, c, lod).unwrap_or(f32::NAN);
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
        }
        format!("{lo:.4} .. {hi:.4}")
    };
    let (near, far) = (cam.first().copied(), cam.last().copied());
    let plural =
        |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    outln!(
        "probability of visibility: its range per LOD over the table's {} × {} (--cells for \
         every value)",
        plural(nl, "light level", "light levels"),
        plural(no, "observer distance", "observer distances")
    );
    outln!(
        "    {:<7} {:>16} {:>20} {:>20}",
        "LOD",
        "all cells",
        format!("at D = {}", near.unwrap_or(f32::NAN)),
        format!("at D = {}", far.unwrap_or(f32::NAN))
    );
    let all: Vec<usize> = (0..nc).collect();
    for lod in 0..table.lod_count() {
        outln!(
            "    {:<7} {:>16} {:>20} {:>20}",
            format!("LOD {lod}"),
            range(lod, &all),
            range(lod, &[0]),
            range(lod, &[nc.saturating_sub(1)])
        );
    }
    outln!(
        "  {} of {}: `--cells` prints them all, `--light L --observer D` the nearest one; \
         `facetlod tune` gives the switch distances",
        plural(nl * no, "(L, d) slice", "(L, d) slices"),
        plural(nc, "camera distance", "camera distances")
    );
}

/// The probabilities of the (L, d) slices `a` picks (all with `--cells` alone).
fn print_slices(table: &Table<'_>, a: &InspectArgs) {
    let light: Vec<f32> = table.light_axis().iter().collect();
    let obs: Vec<f32> = table.observer_axis().iter().collect();
    let cam: Vec<f32> = table.camera_axis().iter().collect();
    outln!("probability of visibility (rows: camera distance D; columns: LOD)");
    for l in nearest(&light, a.light) {
        for o in nearest(&obs, a.observer) {
            outln!("  L = {} cd/m², d = {} m", light[l], obs[o]);
            let mut header = format!("    {:>8}", "D");
            for lod in 0..table.lod_count() {
                header.push_str(&format!(" {:>7}", format!("LOD {lod}")));
            }
            outln!("{header}");
            for (c, d) in cam.iter().enumerate() {
                let mut row = format!("    {d:>8}");
                for lod in 0..table.lod_count() {
                    let p = table.probability(None, l, o, c, lod).unwrap_or(f32::NAN);
                    row.push_str(&format!(" {p:>7.4}"));
                }
                outln!("{row}");
            }
        }
    }
}
