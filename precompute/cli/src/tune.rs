//! `facetlod tune TABLE --threshold T,..`: threshold tuning. For each threshold, the camera
//! distances at which each LOD switches in and out (what the runtime selects, sampled on a fine
//! log-spaced sweep of the table's camera axis and refined by bisection), the triangles drawn
//! averaged over the sweep compared with always drawing LOD 0, an optional plot of probability
//! against camera distance per LOD with the threshold lines, and `--budget N`: the smallest
//! threshold whose average triangle count stays ≤ N.

use std::path::PathBuf;

use clap::Args;

use crate::check;

use crate::display::Resolved;
use crate::figure::{LinePlot, Series};
use facetlod_bake::tune::{CameraReport, Sweep};

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod tune bunny.facetlod                       # τ = 0.25, L = 100 cd/m², d = 0.5 m, the table's display
  facetlod tune bunny.facetlod --threshold 0.25 --model bunny.glb   # distances also in metres
  facetlod tune bunny.facetlod --threshold 0.05,0.1,0.25,0.5 --light 300 --observer 0.7 --plot tune.png
  facetlod tune bunny.facetlod --budget 20000          # smallest threshold averaging ≤ 20000 triangles
  facetlod tune bunny.facetlod --threshold 0.25 --display phone-6   # a phone's pitch, distance, light and panel
  facetlod tune bunny.facetlod --display desktop-4k-27 --viewport 1080 --fov 75   # a 1080p render on a 4K screen
  facetlod tune bunny.facetlod --threshold 0.25 --compare-displays all   # phone, handheld, monitors, TV side by side";

/// The most camera distances a sweep takes (`--steps`): far more than a plot can show.
const MAX_STEPS: usize = 100_000;

/// `facetlod tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// The table file.
    pub table: PathBuf,
    /// Thresholds τ to tabulate (comma-separated; default 0.25 unless --budget).
    #[arg(long, short, value_name = "T,..", value_delimiter = ',')]
    pub threshold: Vec<f32>,
    /// The viewing condition, the display and the camera (default: the table's own pitch, FOV
    /// and viewport).
    #[command(flatten)]
    pub viewing: crate::display::ViewingArgs,
    /// The object's world bounding radius: camera distances also in world units (metres).
    #[arg(long, value_name = "R", conflicts_with = "model")]
    pub radius: Option<f32>,
    /// LOD 0's model file: its bounding sphere's radius, as --radius.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// What loading --model may read.
    #[command(flatten)]
    pub load: crate::LoadArgs,
    /// Write a PNG plot of probability against camera distance per LOD, with the thresholds.
    #[arg(long, value_name = "PNG")]
    pub plot: Option<PathBuf>,
    /// Find the smallest threshold whose average triangle count over the sweep is ≤ N.
    #[arg(long, value_name = "N")]
    pub budget: Option<f64>,
    /// Camera distances in the sweep (log-spaced over the table's camera axis).
    #[arg(long, value_name = "N", default_value_t = 512)]
    pub steps: usize,
    /// Also compare display presets side by side (comma-separated, or `all`): each one's
    /// switch distances at its pitch, viewing distance and light level, on its panel full screen.
    #[arg(long, value_name = "PRESET,..|all", value_delimiter = ',')]
    pub compare_displays: Vec<String>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

fn print_displays(rows: &[crate::display::DisplayRow]) {
    outln!(
        "display presets side by side (each at its pitch, viewing distance and light level, on its \
         panel full screen; D_j = where LOD j or coarser begins, bounding radii):"
    );
    for r in rows {
        let d: Vec<String> = r
            .switch_distances
            .iter()
            .map(|x| {
                if x.is_finite() {
                    format!("{x:>8.2}")
                } else {
                    format!("{:>8}", "never")
                }
            })
            .collect();
        outln!(
            "  {:<17} τ = {:<5} pitch {:.3} mm, {:.2} m, L {:>5.1}, {:>4} px:  D_1.. = {}",
            r.display,
            r.threshold,
            r.pixel_pitch * 1000.0,
            r.observer,
            r.light,
            r.viewport_px,
            d.join(" ")
        );
    }
}

/// A camera distance with its size on screen and, with a radius, its world distance.
fn switch_words(s: &facetlod_bake::tune::Switch) -> String {
    if !s.distance.is_finite() {
        return format!("LOD {} never", s.lod);
    }
    let world = s.world_distance.map_or_else(String::new, |w| {
        format!(", camera {w:.3} m from its centre")
    });
    format!(
        "LOD {} at D {:.3}: the bounding sphere {:.0} px high = {:.1} % of the screen height{world}",
        s.lod, s.distance, s.screen_px, s.screen_percent
    )
}

fn print_report(c: &CameraReport, tris: &[f64]) {
    let r = &c.report;
    outln!("threshold τ = {}", r.threshold);
    for i in &r.intervals {
        outln!(
            "  LOD {:<3} ({:>9} triangles)  D {:>8.3} .. {:<8.3}",
            i.lod,
            tris[i.lod],
            i.from,
            i.to
        );
    }
    outln!("  switch distances for engines (LOD j or coarser from D on; `facetlod export`):");
    for s in &c.switches {
        outln!("    {}", switch_words(s));
    }
    outln!(
        "  average triangles drawn over the sweep: {:.0} = {:.1} % of always drawing LOD 0 ({})",
        r.average_triangles,
        100.0 * r.fraction_of_lod0,
        tris[0]
    );
}

/// The object's world radius: `--radius`, or `--model`'s bounding sphere.
fn radius(a: &TuneArgs) -> anyhow::Result<Option<f32>> {
    if let Some(r) = a.radius {
        check::positive("--radius", r.into())?;
        return Ok(Some(r));
    }
    let Some(model) = &a.model else {
        return Ok(None);
    };
    let loaded = facetlod_bake::scene::load_with(model, &a.load.options()?)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    Ok(Some(
        facetlod_bake::scene::Bounds::of_model(&loaded.model).radius,
    ))
}

/// The first line: the viewing condition and the camera in force.
fn print_viewing(a: &TuneArgs, v: &Resolved, sweep: (f32, f32), radius: Option<f32>) {
    outln!(
        "{}: L = {} cd/m², d = {} m; camera {}; D in bounding radii of that camera{}",
        a.table.display(),
        v.light,
        v.observer,
        v.camera_words(&a.viewing),
        radius.map_or_else(String::new, |r| format!(" (radius {r:.3} m)"))
    );
    outln!(
        "  swept over the table's camera axis D = {} .. {} at its projection ({} log-spaced steps)",
        sweep.0,
        sweep.1,
        a.steps
    );
    if let Some(words) = v.display_words() {
        outln!("  display: {words}");
    }
}

pub(super) fn run(mut a: TuneArgs) -> anyhow::Result<()> {
    if a.threshold.is_empty() && a.budget.is_none() {
        a.threshold = vec![facetlod_runtime::viewing::DEFAULT_THRESHOLD];
    }
    for &t in &a.threshold {
        check::probability("--threshold", t.into())?;
    }
    if let Some(b) = a.budget {
        check::non_negative("--budget", b)?;
    }
    if !(2..=MAX_STEPS).contains(&a.steps) {
        anyhow::bail!("--steps {} must be in 2..={MAX_STEPS}", a.steps);
    }
    let bytes = super::read_table_file(&a.table)?;
    let selector = super::open_selector(&bytes, &a.table)?;
    let v = a.viewing.resolve(&selector)?;
    let radius = radius(&a)?;
    let camera = v.camera(&selector, radius);
    let sweep = Sweep::new(selector, v.light, v.table_observer, a.steps);
    let tris: Vec<f64> = sweep.triangles().to_vec();
    let (d0, d1) = sweep.range();
    let reports: Vec<CameraReport> = a
        .threshold
        .iter()
        .map(|&t| camera.report(&sweep.analyse(t)))
        .collect();
    let budget = a
        .budget
        .map(|b| (b, sweep.budget(b).map(|r| camera.report(&r))));
    let displays = if a.compare_displays.is_empty() {
        Vec::new()
    } else {
        let t = if a.threshold.is_empty() {
            budget
                .iter()
                .filter_map(|(_, r)| r.as_ref().map(|r| r.report.threshold))
                .collect()
        } else {
            a.threshold.clone()
        };
        crate::display::compare_displays(&a.compare_displays, &selector, &t, a.viewing.fov)?
    };
    if a.json {
        let j = serde_json::json!({
            "light": v.light, "observer": v.observer,
            "pixel_pitch": v.pixel_pitch, "table_observer": v.table_observer,
            "fov_y_deg": v.fov_y_deg, "viewport_px": v.viewport_px, "radius": radius,
            "sweep": { "from": d0, "to": d1, "steps": a.steps, "spacing": "log", "axis": "table" },
            "triangles": tris,
            "thresholds": reports,
            "budget": budget.as_ref().map(|(b, r)| serde_json::json!({ "budget": b, "result": r })),
            "displays": displays,
        });
        outln!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print_viewing(&a, &v, (d0, d1), radius);
        for r in &reports {
            print_report(r, &tris);
        }
        if let Some((b, r)) = &budget {
            match r {
                Some(r) => {
                    outln!(
                        "budget {b} triangles: smallest threshold that fits is τ = {}",
                        r.report.threshold
                    );
                    print_report(r, &tris);
                }
                None => outln!(
                    "budget {b} triangles: not reachable, even τ = 1 (always the coarsest LOD) draws more"
                ),
            }
        }
        if !displays.is_empty() {
            print_displays(&displays);
        }
    }
    if let Some(path) = &a.plot {
        let mut plot = LinePlot {
            title: format!(
                "{}: L = {} cd/m², d = {} m{}",
                a.table.display(),
                v.light,
                v.observer,
                if v.table_observer == v.observer {
                    String::new()
                } else {
                    format!(", pitch {:.3} mm", v.pixel_pitch * 1000.0)
                }
            ),
            x_label: format!(
                "camera distance D (bounding radii, {}° FOV, {} px viewport)",
                v.fov_y_deg, v.viewport_px
            ),
            y_label: "probability of visibility".into(),
            x_log: true,
            y_range: Some((0.0, 1.0)),
            ..LinePlot::default()
        };
        for (lod, lod_tris) in tris.iter().enumerate() {
            let pts = sweep
                .distances()
                .iter()
                .map(|&d| {
                    let p = sweep.probability(lod, d).map_or(f64::NAN, f64::from);
                    (f64::from(camera.distance(d)), p)
                })
                .collect();
            plot.series
                .push(Series::line(format!("LOD {lod} ({lod_tris} tris)"), pts));
        }
        let mut lines: Vec<f32> = a.threshold.clone();
        if let Some((_, Some(r))) = &budget {
            lines.push(r.report.threshold);
        }
        for t in lines {
            plot.hlines.push((f64::from(t), format!("τ = {t}")));
        }
        plot.save_png(path)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(())
}
