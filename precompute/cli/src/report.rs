//! `facetlod report TABLE -o report.html`: one self-contained HTML page that a person opens after
//! a bake — the summary (LODs, settings in words, switch distances per threshold in bounding
//! radii and in pixels, triangles saved), probability against camera distance (the chosen viewing
//! condition large, then small multiples over every light level and observer distance), the LOD
//! the runtime picks over (camera distance × observer distance) per light level, and the per-view
//! spread where the table keeps the 24 views. Plots are inline SVG; nothing outside the file is
//! referenced and no script runs. Every number is the library's: `facetlod::tune` and the
//! runtime's `Selector`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;
use facetlod::bake::hash::hex;
use facetlod::tune::Sweep;
use facetlod_runtime::{Query, Selector, VIEW_DIRECTIONS};

use crate::check;
use crate::figure::{LinePlot, Series, PALETTE};

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod report bunny.facetlod -o bunny-report.html
  facetlod report bunny.facetlod --threshold 0.1,0.25 --light 300 --observer 0.7
  facetlod report bunny.facetlod --display phone-6 -o bunny-phone.html
  facetlod report bunny.facetlod --compare-displays all            # phone, handheld, monitors, TV
  facetlod bake bunny.glb --generate-lods 0.5,0.1 --report       # bunny.facetlod + bunny.html";

/// `facetlod report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The table file.
    pub table: PathBuf,
    /// Thresholds τ to show (comma-separated).
    #[arg(long, short, value_name = "T,..", value_delimiter = ',', default_values_t = [0.25])]
    pub threshold: Vec<f32>,
    /// Light level L in cd/m² of the summary and the large plot (default 100, or the preset's).
    #[arg(long, value_name = "L")]
    pub light: Option<f32>,
    /// Observer distance d in metres (default 0.5, or the preset's).
    #[arg(long, value_name = "M")]
    pub observer: Option<f32>,
    /// The display (default: the table's own pitch).
    #[command(flatten)]
    pub display: crate::display::DisplayArgs,
    /// The HTML file (default: the table's name with `.html`).
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// The chain (`--model`, `--lod`, `--generate-lods`, `--demo`), for the "why" pictures:
    /// each LOD at its switch distance from the hardest view.
    #[command(flatten)]
    pub chain: crate::chain::ChainArgs,
    /// Also compare display presets side by side (comma-separated, or `all`), as `tune
    /// --compare-displays`.
    #[arg(long, value_name = "PRESET,..|all", value_delimiter = ',')]
    pub compare_displays: Vec<String>,
}

/// What the page is made for.
pub(crate) struct Options {
    /// The chain the table was baked from, for the "why" pictures.
    pub chain: Option<facetlod::bake::Chain>,
    /// Display presets to compare (`--compare-displays`).
    pub displays: Vec<crate::display::DisplayRow>,
    pub thresholds: Vec<f32>,
    pub light: f32,
    pub observer: f32,
    pub table_observer: f32,
    pub pixel_pitch: f32,
}

pub(super) fn run(a: ReportArgs) -> anyhow::Result<()> {
    for &t in &a.threshold {
        check::probability("--threshold", t.into())?;
    }
    let bytes = super::read_table_file(&a.table)?;
    let selector =
        Selector::open(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", a.table.display()))?;
    let v = a
        .display
        .resolve(&selector, a.light, a.observer, Some(100.0), Some(0.5))?;
    let out = a
        .output
        .clone()
        .unwrap_or_else(|| a.table.with_extension("html"));
    let chain = a.chain.load_for(&a.table, selector.table().lod_count())?;
    if let Some(chain) = &chain {
        let tris: Vec<u32> = selector.table().triangle_counts().collect();
        let have: Vec<u32> = chain
            .lods
            .iter()
            .map(|m| m.triangle_count() as u32)
            .collect();
        if tris != have {
            anyhow::bail!(
                "the models' triangle counts {have:?} are not the table's {tris:?}: not the \
                 chain {} was baked from",
                a.table.display()
            );
        }
    }
    let displays = if a.compare_displays.is_empty() {
        Vec::new()
    } else {
        crate::display::compare_displays(&a.compare_displays, &selector, &a.threshold)?
    };
    let options = Options {
        displays,
        chain,
        thresholds: a.threshold.clone(),
        light: v.light,
        observer: v.observer,
        table_observer: v.table_observer,
        pixel_pitch: v.pixel_pitch,
    };
    write(&a.table, &bytes, &options, &out)
}

/// The report of `bake --report`: beside the table (`NAME.html`), τ = 0.25, L = 100 cd/m²,
/// d = 0.5 m at the table's own pitch.
pub(crate) fn write_default(table: &Path) -> anyhow::Result<()> {
    let bytes = super::read_table_file(table)?;
    let selector = Selector::open(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
    let options = Options {
        displays: Vec::new(),
        chain: None,
        thresholds: vec![0.25],
        light: 100.0,
        observer: 0.5,
        table_observer: 0.5,
        pixel_pitch: selector.pixel_pitch(),
    };
    write(table, &bytes, &options, &table.with_extension("html"))
}

/// Builds the page for the table at `path` (its `bytes`) and writes it to `out` atomically.
pub(crate) fn write(path: &Path, bytes: &[u8], o: &Options, out: &Path) -> anyhow::Result<()> {
    if facetlod::bake::write::same_file(path, out) {
        anyhow::bail!(
            "{}: the report would replace the table; choose another -o",
            out.display()
        );
    }
    let selector = Selector::open(bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let html = page(path, bytes.len(), &selector, o)?;
    facetlod::bake::write::write_atomic(out, html.as_bytes())?;
    eprintln!(
        "report written to {} ({} kB)",
        out.display(),
        html.len() / 1000
    );
    Ok(())
}

/// Text for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn rgb(c: plotters::style::RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The projected diameter in pixels of the bounding sphere at camera distance `d` (SPEC §1:
/// `r_px = (H/2)/tan(φ/2)/sqrt(D² − 1)`) at the table's reference projection.
fn diameter_px(selector: &Selector<'_>, d: f32) -> f32 {
    let m = selector.table().metadata();
    let t = (m.fov_y_deg.to_radians() * 0.5).tan();
    m.viewport_height_px as f32 / (t * (d * d - 1.0).max(0.0).sqrt())
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:24px auto;max-width:1200px;color:#222;padding:0 16px}\
h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ccc}table{border-collapse:collapse;margin:8px 0}\
td,th{border:1px solid #ddd;padding:3px 8px;text-align:right}th{background:#f4f4f4}td.l,th.l{text-align:left}\
.multiples{display:grid;grid-template-columns:repeat(auto-fill,minmax(280px,1fr));gap:6px}\
.note{color:#555;font-size:.92em}.swatch{display:inline-block;width:14px;height:14px;vertical-align:middle;margin:0 4px 0 12px}\
code{background:#f4f4f4;padding:0 3px}";

fn page(path: &Path, len: usize, selector: &Selector<'_>, o: &Options) -> anyhow::Result<String> {
    let table = selector.table();
    let m = table.metadata();
    let name = path
        .file_stem()
        .map_or_else(|| "table".into(), |s| s.to_string_lossy().into_owned());
    let tris: Vec<u32> = table.triangle_counts().collect();
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>facetlod report: {n}</title><style>{STYLE}</style></head><body>\n\
         <h1>facetlod report: {n}</h1>\n",
        n = esc(&name)
    );
    // Summary.
    let _ = write!(
        h,
        "<section id=\"summary\"><h2>Summary</h2>\n<p><code>{}</code>: {} LODs, {} bytes, format \
         version {}, content hash <code>{}</code>.</p>\n<table><tr><th class=\"l\">setting</th>\
         <th class=\"l\">value</th></tr>\n",
        esc(&path.display().to_string()),
        tris.len(),
        len,
        table.version(),
        hex(table.content_hash())
    );
    for (label, text) in crate::inspect::settings_words(table) {
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td></tr>",
            esc(label),
            esc(&text)
        );
    }
    h +=
        "</table>\n<table id=\"lods\"><tr><th>LOD</th><th>triangles</th><th>% of LOD 0</th></tr>\n";
    for (i, t) in tris.iter().enumerate() {
        let pct = 100.0 * f64::from(*t) / f64::from(tris[0].max(1));
        let _ = writeln!(h, "<tr><td>{i}</td><td>{t}</td><td>{pct:.1}</td></tr>");
    }
    h += "</table>\n";
    let sweep = Sweep::new(*selector, o.light, o.table_observer, 512);
    let _ = writeln!(
        h,
        "<p>Viewing condition: light level L = {} cd/m², observer {} m from the display{}. \
         Switch distances D are camera distances in bounding radii at the table's projection \
         ({}° vertical FOV, {} px viewport): from D on the runtime selects that LOD or a coarser \
         one; the diameter is the bounding sphere's on screen there.</p>",
        o.light,
        o.observer,
        if o.table_observer == o.observer {
            String::new()
        } else {
            format!(
                " (pixel pitch {:.3} mm: {:.3} m on the table's axis)",
                o.pixel_pitch * 1e3,
                o.table_observer
            )
        },
        m.fov_y_deg,
        m.viewport_height_px
    );
    for &t in &o.thresholds {
        let r = sweep.analyse(t);
        let _ = writeln!(
            h,
            "<table class=\"switches\" data-threshold=\"{t}\"><tr><th colspan=\"3\">threshold τ = {t}: \
             {:.0} triangles drawn on average over the sweep, {:.1} % of always drawing LOD 0</th></tr>\
             <tr><th>LOD</th><th>switch distance D</th><th>diameter (px)</th></tr>",
            r.average_triangles,
            100.0 * r.fraction_of_lod0
        );
        for (j, d) in r.switch_distances.iter().enumerate() {
            if d.is_finite() {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td data-lod=\"{}\" data-switch=\"{d}\">{d:.3}</td><td>{:.1}</td></tr>",
                    j + 1,
                    j + 1,
                    diameter_px(selector, *d)
                );
            } else {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td data-lod=\"{}\" data-switch=\"never\">never</td><td></td></tr>",
                    j + 1,
                    j + 1
                );
            }
        }
        h += "</table>\n";
    }
    if !o.displays.is_empty() {
        h +=
            "<h3 id=\"displays\">Display presets side by side</h3>\n<p class=\"note\">Each preset \
              at its pixel pitch (converted by equal pixels per degree), typical viewing distance \
              and light level, on its panel full screen with the table's FOV: the camera distance \
              (bounding radii) where each LOD switches in.</p>\n<table class=\"displays\"><tr>\
              <th class=\"l\">display</th><th>pitch (mm)</th><th>distance (m)</th><th>L</th>\
              <th>viewport (px)</th><th>τ</th>";
        for j in 1..tris.len() {
            let _ = write!(h, "<th>LOD {j}</th>");
        }
        h += "</tr>\n";
        for r in &o.displays {
            let _ = write!(
                h,
                "<tr><td class=\"l\">{}</td><td>{:.3}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>",
                esc(&r.display),
                r.pixel_pitch * 1e3,
                r.observer,
                r.light,
                r.viewport_px,
                r.threshold
            );
            for d in &r.switch_distances {
                if d.is_finite() {
                    let _ = write!(h, "<td>{d:.2}</td>");
                } else {
                    h += "<td>never</td>";
                }
            }
            h += "</tr>\n";
        }
        h += "</table>\n";
    }
    h += "</section>\n";

    // Probability against camera distance.
    h += "<section id=\"probability\"><h2>Probability of visibility against camera distance</h2>\n";
    h += &plot(
        selector,
        &sweep,
        o.light,
        o.observer,
        &o.thresholds,
        (1000, 520),
    )?;
    h += "<p class=\"note\">Dashed: thresholds; dots: where each LOD switches in (the first \
          threshold). Below, every (L, d) of the table's grid.</p>\n<div class=\"multiples\">\n";
    for l in table.light_axis().iter() {
        for d in table.observer_axis().iter() {
            let s = Sweep::new(*selector, l, d, 96);
            h += &plot(selector, &s, l, d, &o.thresholds[..1], (280, 200))?;
        }
    }
    h += "</div></section>\n";

    // Chosen LOD map.
    let t0 = o.thresholds[0];
    let _ = write!(
        h,
        "<section id=\"lod-map\"><h2>The LOD the runtime picks (τ = {t0})</h2>\n<p>{}</p>\n",
        legend(tris.len())
    );
    for l in table.light_axis().iter() {
        h += &lod_map(selector, l, t0);
    }
    h += "</section>\n";

    // Per-view spread.
    h += "<section id=\"views\"><h2>Per-view spread</h2>\n";
    if table.has_per_view() {
        h += &views(selector, &sweep, o, t0);
    } else {
        h += "<p class=\"note\">This table keeps only the view aggregate; bake with \
              <code>--per-view</code> to see which of the 24 views are the hardest.</p>\n";
    }
    h += "</section>\n";
    if let Some(chain) = &o.chain {
        h += "<section id=\"why\"><h2>Why the switches are where they are</h2>\n";
        h += &why(selector, &sweep, o, chain, t0)?;
        h += "</section>\n";
    }
    h += "<p class=\"note\">Written by facetlod ";
    h += env!("CARGO_PKG_VERSION");
    h += "; the numbers are the runtime's and <code>facetlod tune</code>'s.</p>\n</body></html>\n";
    Ok(h)
}

/// Probability against D per LOD at (L, d), thresholds dashed, the first threshold's switch points.
fn plot(
    selector: &Selector<'_>,
    sweep: &Sweep<'_>,
    light: f32,
    observer: f32,
    thresholds: &[f32],
    size: (u32, u32),
) -> anyhow::Result<String> {
    let small = size.0 < 400;
    let mut p = LinePlot {
        title: format!("L = {light} cd/m², d = {observer} m"),
        x_label: if small {
            String::new()
        } else {
            "camera distance D (bounding radii, log)".into()
        },
        y_label: if small {
            String::new()
        } else {
            "probability of visibility".into()
        },
        x_log: true,
        y_range: Some((0.0, 1.0)),
        size,
        ..LinePlot::default()
    };
    for (lod, t) in sweep.triangles().iter().enumerate() {
        let pts = sweep
            .distances()
            .iter()
            .map(|&d| {
                (
                    f64::from(d),
                    sweep.probability(lod, d).map_or(f64::NAN, f64::from),
                )
            })
            .collect();
        let name = if small {
            String::new()
        } else {
            format!("LOD {lod} ({t} tris)")
        };
        p.series.push(Series::line(name, pts));
    }
    for &t in thresholds {
        p.hlines.push((
            f64::from(t),
            if small {
                String::new()
            } else {
                format!("τ = {t}")
            },
        ));
    }
    if let Some(&t) = thresholds.first() {
        let mut d = vec![0f32; selector.lod_count().saturating_sub(1)];
        selector.switch_distances(light, observer, t, &mut d);
        let pts = d
            .iter()
            .filter(|x| x.is_finite())
            .map(|&x| (f64::from(x), f64::from(t)))
            .collect();
        let mut s = Series::points(if small { "" } else { "switch" }, pts);
        s.colour = Some(plotters::style::RGBColor(0, 0, 0));
        p.series.push(s);
    }
    Ok(p.to_svg()? + "\n")
}

/// The LOD colours' legend.
fn legend(lods: usize) -> String {
    (0..lods)
        .map(|k| {
            format!(
                "<span class=\"swatch\" style=\"background:{}\"></span>LOD {k}",
                rgb(PALETTE[k % PALETTE.len()])
            )
        })
        .collect()
}

/// The chosen LOD over camera distance (x, log) × observer distance (y) at light `light`.
fn lod_map(selector: &Selector<'_>, light: f32, t: f32) -> String {
    let table = selector.table();
    let (cam, obs) = (table.camera_axis(), table.observer_axis());
    let (d0, d1) = (
        cam.get(0).unwrap_or(2.0),
        cam.get(cam.len() - 1).unwrap_or(2.0),
    );
    let (o0, o1) = (
        obs.get(0).unwrap_or(0.5),
        obs.get(obs.len() - 1).unwrap_or(0.5),
    );
    let (nx, ny, cw, ch, left, top) = (80usize, 30usize, 8.0, 7.0, 60.0, 24.0);
    let (w, hgt) = (left + nx as f64 * cw + 20.0, top + ny as f64 * ch + 40.0);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{hgt}\" role=\"img\" \
         aria-label=\"chosen LOD at L = {light}\"><text x=\"{left}\" y=\"16\" font-size=\"13\" \
         font-family=\"sans-serif\">L = {light} cd/m²</text>"
    );
    for iy in 0..ny {
        // Top row: the farthest observer.
        let o = o1 - (o1 - o0) * (iy as f32 + 0.5) / ny as f32;
        for ix in 0..nx {
            let d = d0 * (d1 / d0).powf((ix as f32 + 0.5) / nx as f32);
            let lod = selector.select(&Query::new(light, o, d), t).lod;
            let _ = write!(
                s,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{cw}\" height=\"{ch}\" fill=\"{}\"/>",
                left + ix as f64 * cw,
                top + iy as f64 * ch,
                rgb(PALETTE[lod % PALETTE.len()])
            );
        }
    }
    let bottom = top + ny as f64 * ch;
    let _ = writeln!(
        s,
        "<text x=\"4\" y=\"{:.0}\" font-size=\"11\" font-family=\"sans-serif\">d {o1} m</text>\
         <text x=\"4\" y=\"{:.0}\" font-size=\"11\" font-family=\"sans-serif\">d {o0} m</text>\
         <text x=\"{left}\" y=\"{:.0}\" font-size=\"11\" font-family=\"sans-serif\">D {d0}</text>\
         <text x=\"{:.0}\" y=\"{:.0}\" font-size=\"11\" font-family=\"sans-serif\" text-anchor=\"end\">D {d1}</text>\
         <text x=\"{:.0}\" y=\"{:.0}\" font-size=\"11\" font-family=\"sans-serif\" text-anchor=\"middle\">camera distance D (bounding radii, log) →</text></svg>",
        top + 10.0,
        bottom,
        bottom + 14.0,
        left + nx as f64 * cw,
        bottom + 14.0,
        left + nx as f64 * cw / 2.0,
        bottom + 30.0
    );
    s
}

/// The 24 views' worst probability at the switch distances, on a map of their directions.
fn views(selector: &Selector<'_>, sweep: &Sweep<'_>, o: &Options, t: f32) -> String {
    let r = sweep.analyse(t);
    let m = selector.table().metadata();
    let mut rows: Vec<(usize, f32)> = Vec::new();
    for (k, dir) in VIEW_DIRECTIONS.iter().enumerate() {
        if !m.renders_view(k) {
            continue;
        }
        let worst = r
            .switch_distances
            .iter()
            .enumerate()
            .filter(|(_, d)| d.is_finite())
            .filter_map(|(j, &d)| {
                let q = Query::new(o.light, o.table_observer, d).with_view_direction(*dir);
                selector.probability(j + 1, &q).map(|e| e.probability)
            })
            .fold(0f32, f32::max);
        rows.push((k, worst));
    }
    let (w, hgt) = (720.0, 300.0);
    let mut s = format!(
        "<p>For τ = {t}: each view's highest probability over the LODs at their switch \
         distances (the aggregate is ≤ τ there). Position: azimuth (x) and elevation (y) of the \
         direction from the object to the camera.</p>\n<svg xmlns=\"http://www.w3.org/2000/svg\" \
         width=\"{w}\" height=\"{hgt}\" role=\"img\" aria-label=\"per-view probabilities\">\
         <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{hgt}\" fill=\"#fafafa\" stroke=\"#ccc\"/>"
    );
    for &(k, p) in &rows {
        let [x, y, z] = VIEW_DIRECTIONS[k];
        let az = f64::from(x).atan2(f64::from(z));
        let n = f64::from(x * x + y * y + z * z).sqrt();
        let el = (f64::from(y) / n).asin();
        let cx = w / 2.0 + az / std::f64::consts::PI * (w / 2.0 - 40.0);
        let cy = hgt / 2.0 - el / std::f64::consts::FRAC_PI_2 * (hgt / 2.0 - 30.0);
        let c = crate::figure::heat(p.clamp(0.0, 1.0));
        let _ = write!(
            s,
            "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"16\" fill=\"rgb({},{},{})\" stroke=\"#333\"/>\
             <text x=\"{cx:.1}\" y=\"{:.1}\" font-size=\"10\" font-family=\"sans-serif\" \
             text-anchor=\"middle\">{k}: {p:.2}</text>",
            c[0],
            c[1],
            c[2],
            cy + 28.0
        );
    }
    s += "</svg>\n<table id=\"hardest\"><tr><th>view</th><th>direction</th><th>highest probability</th></tr>\n";
    let mut sorted = rows.clone();
    sorted.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    for (k, p) in sorted.iter().take(6) {
        let [x, y, z] = VIEW_DIRECTIONS[*k];
        let _ = writeln!(
            s,
            "<tr><td>{k}</td><td>({x:.2}, {y:.2}, {z:.2})</td><td data-view=\"{k}\">{p:.3}</td></tr>"
        );
    }
    s + "</table>\n"
}

/// Each LOD at its switch distance (first threshold) from its hardest view: the reference, the
/// LOD, the faceting signal and the visibility map, rendered and scored as the bake did
/// (`BakeSettings::from_metadata`), with the probability the render gives.
fn why(
    selector: &Selector<'_>,
    sweep: &Sweep<'_>,
    o: &Options,
    chain: &facetlod::bake::Chain,
    t: f32,
) -> anyhow::Result<String> {
    use facetlod::bake::config::BakeSettings;
    use facetlod::camera::{Bounds, Camera};
    use facetlod::metric::MetricPlan;
    use facetlod::render::{refine, Renderer};

    let table = selector.table();
    let s = BakeSettings::from_metadata(&table.metadata(), table.has_per_view());
    let (proj, rs) = (s.projection(), s.render_settings());
    let reference = chain
        .reference()
        .ok_or_else(|| anyhow::anyhow!("the chain has no model"))?;
    let bounds = Bounds::of_model(reference);
    let ref_renderer = Renderer::new(reference)?;
    let viewing = s.viewing(f64::from(o.light), f64::from(o.table_observer));
    let dirs = facetlod::camera::view_directions();
    let mut h = format!(
        "<p>For τ = {t}, each LOD at the distance where it switches in, from the view where its \
         faceting is most visible, rendered and scored as the bake did (L = {} cd/m², d = {} m \
         on the table's axis). Grey: the renders; blue–red: the faceting signal (the LOD minus the \
         reference after the cube-root nonlinearity); dark–yellow: the visibility map.</p>\n",
        o.light, o.table_observer
    );
    let report = sweep.analyse(t);
    for (j, &d) in report.switch_distances.iter().enumerate() {
        let lod = j + 1;
        if !d.is_finite() {
            continue;
        }
        let Some(model) = chain.lods.get(lod) else {
            continue;
        };
        let lod_renderer = Renderer::new(model)?;
        let views: Vec<usize> = (0..dirs.len())
            .filter(|&v| table.metadata().renders_view(v))
            .collect();
        // The hardest view: from the table's per-view values when it keeps them, else rendered.
        let score = |k: usize| -> anyhow::Result<(f32, Vec<String>)> {
            let cam = Camera::new(&bounds, dirs[k], f64::from(d), &proj)?;
            let mut pair = [
                ref_renderer.render(&cam, &rs)?,
                lod_renderer.render(&cam, &rs)?,
            ];
            refine::refine_chain(
                &[&ref_renderer, &lod_renderer],
                &mut pair,
                &cam,
                &rs,
                refine::PixelKey::new(k, f64::from(d)),
                s.edge_sampling(),
            )?;
            let [r_ref, r_lod] = pair;
            let (w, hh) = (r_ref.value.width(), r_ref.value.height());
            let plan = MetricPlan::new(w, hh, std::slice::from_ref(&viewing), s.metric_settings())?;
            let mut scratch = plan.scratch();
            let prepared = plan.prepare_reference(&r_ref.value, &r_ref.coverage, &mut scratch)?;
            let ev =
                plan.compare_maps(&prepared, &r_lod.value, &r_lod.coverage, 0, &mut scratch)?;
            let p = match s.aggregator {
                facetlod_runtime::Aggregator::Detect => ev.probabilities.detect,
                facetlod_runtime::Aggregator::Mean => ev.probabilities.mean,
                facetlod_runtime::Aggregator::Max => ev.probabilities.max,
                facetlod_runtime::Aggregator::Psum => ev.probabilities.psum,
            } as f32;
            let factor = (240 / w.max(1)).max(1);
            let up = |img: &facetlod::image::Image| crate::figure::upscale(img, factor);
            let vmax = r_ref
                .value
                .data()
                .iter()
                .chain(r_lod.value.data())
                .fold(0f32, |m, &v| m.max(v))
                .max(1e-6);
            let signal = scratch.faceting_signal().clone();
            let smax = crate::figure::max_abs(&signal).max(f32::MIN_POSITIVE);
            let pics = vec![
                crate::figure::png_data_uri(&up(&r_ref.value), crate::figure::gray(0.0, vmax))?,
                crate::figure::png_data_uri(&up(&r_lod.value), crate::figure::gray(0.0, vmax))?,
                crate::figure::png_data_uri(&up(&signal), |v| crate::figure::diverging(v / smax))?,
                crate::figure::png_data_uri(&up(&ev.visibility), crate::figure::heat)?,
            ];
            Ok((p, pics))
        };
        let (k, (p, pics)) = if table.has_per_view() {
            let k = views
                .iter()
                .copied()
                .max_by(|&a, &b| {
                    let pv = |v: usize| {
                        let q = Query::new(o.light, o.table_observer, d)
                            .with_view_direction(VIEW_DIRECTIONS[v]);
                        selector.probability(lod, &q).map_or(0.0, |e| e.probability)
                    };
                    pv(a).total_cmp(&pv(b)).then(b.cmp(&a))
                })
                .unwrap_or(0);
            (k, score(k)?)
        } else {
            let mut best: Option<(usize, (f32, Vec<String>))> = None;
            for &k in &views {
                let r = score(k)?;
                if best.as_ref().is_none_or(|(_, b)| r.0 > b.0) {
                    best = Some((k, r));
                }
            }
            best.ok_or_else(|| anyhow::anyhow!("the table renders no view"))?
        };
        let _ = write!(
            h,
            "<figure class=\"why\" data-lod=\"{lod}\" data-view=\"{k}\" data-probability=\"{p}\">\
             <figcaption>LOD {lod} ({} triangles) at D = {d:.3}, view {k}: probability {p:.3} for \
             this view (the table's view aggregate is τ = {t} there)</figcaption>",
            model.triangle_count()
        );
        for (pic, label) in pics
            .iter()
            .zip(["reference", "LOD", "faceting signal", "visibility"])
        {
            let _ = write!(
                h,
                "<img src=\"{pic}\" alt=\"{label}, LOD {lod}, view {k}\" title=\"{label}\" width=\"240\" height=\"240\" style=\"image-rendering:pixelated;margin:2px\">"
            );
        }
        h += "</figure>\n";
    }
    Ok(h)
}
