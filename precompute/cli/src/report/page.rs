//! The report's page: its sections in order, each a function that returns its HTML. A section is
//! written only when it has content (the per-view spread only for tables that keep the views).

use std::fmt::Write as _;
use std::path::Path;

use facetlod_bake::export::Format;
use facetlod_bake::tune::Sweep;
use facetlod_runtime::{Projection, Selector};

use super::plots;
use super::Options;

/// Text for HTML.
pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The camera the page's distances are given for: the table's reference projection unless the
/// options name another FOV or viewport height.
pub(super) struct Camera {
    pub fov_y_deg: f32,
    pub viewport_px: f32,
    /// Whether this is the table's own projection.
    pub is_table: bool,
    projection: Projection,
    radius: Option<f32>,
}

impl Camera {
    pub fn new(selector: &Selector<'_>, o: &Options) -> Self {
        let m = selector.table().metadata();
        let fov_y_deg = o.fov_y_deg.unwrap_or(m.fov_y_deg);
        let viewport_px = o.viewport_px.unwrap_or(m.viewport_height_px as f32);
        Self {
            fov_y_deg,
            viewport_px,
            is_table: fov_y_deg == m.fov_y_deg && viewport_px == m.viewport_height_px as f32,
            projection: selector.projection(fov_y_deg.to_radians(), viewport_px),
            radius: o.radius,
        }
    }

    /// The camera distance (bounding radii) for `d` on the table's axis.
    pub fn distance(&self, d: f32) -> f32 {
        self.projection.distance_for_reference(d)
    }

    /// The table's axis distance for the camera distance `d`.
    pub fn table_distance(&self, d: f32) -> f32 {
        self.projection.reference_distance(d)
    }

    /// The bounding sphere's height on screen in pixels at `d` on the table's axis (SPEC §1:
    /// `2 r_px = H / tan(φ/2) / sqrt(D² − 1)`, the same at every projection for the same `d`).
    pub fn height_px(&self, d: f32) -> f32 {
        let dc = self.distance(d);
        let t = (self.fov_y_deg.to_radians() * 0.5).tan();
        self.viewport_px / (t * ((dc - 1.0) * (dc + 1.0)).max(0.0).sqrt())
    }

    /// [`Self::height_px`] in % of the viewport's height.
    pub fn screen_percent(&self, d: f32) -> f32 {
        100.0 * self.height_px(d) / self.viewport_px
    }

    /// The camera's distance from the object's centre in metres, given the radius.
    pub fn metres(&self, d: f32) -> Option<f32> {
        self.radius.map(|r| r * self.distance(d))
    }
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:24px auto;max-width:1200px;color:#222;padding:0 16px}\
h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ccc}table{border-collapse:collapse;margin:8px 0}\
td,th{border:1px solid #ddd;padding:3px 8px;text-align:right}th{background:#f4f4f4}td.l,th.l{text-align:left}\
.multiples{display:grid;grid-template-columns:repeat(auto-fill,minmax(280px,1fr));gap:6px}\
.note{color:#555;font-size:.92em}.swatch{display:inline-block;width:14px;height:14px;vertical-align:middle;margin:0 4px 0 12px}\
code{background:#f4f4f4;padding:0 3px}pre{background:#f4f4f4;padding:8px;overflow-x:auto}";

/// The whole page.
pub(super) fn page(
    path: &Path,
    len: usize,
    selector: &Selector<'_>,
    o: &Options,
) -> anyhow::Result<String> {
    let table = selector.table();
    let name = path
        .file_stem()
        .map_or_else(|| "table".into(), |s| s.to_string_lossy().into_owned());
    let cam = Camera::new(selector, o);
    let sweep = Sweep::new(*selector, o.light, o.table_observer, 512);
    let mut h = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>facetlod report: {n}</title><style>{STYLE}</style></head><body>\n\
         <h1>facetlod report: {n}</h1>\n",
        n = esc(&name)
    );
    h += "<section id=\"summary\"><h2>Summary</h2>\n";
    h += &summary(path, len, selector);
    h += &switches(selector, &sweep, &cam, o);
    h += &displays(selector, o);
    h += "</section>\n";
    h += "<section id=\"probability\"><h2>Probability of visibility against camera distance</h2>\n";
    h += &probability(selector, &sweep, &cam, o)?;
    h += "</section>\n";
    h += &plots::lod_maps(selector, &cam, o.thresholds[0]);
    if table.has_per_view() {
        h += "<section id=\"views\"><h2>Per-view spread</h2>\n";
        h += &plots::views(selector, &sweep, o, o.thresholds[0]);
        h += "</section>\n";
    }
    if let Some(chain) = &o.chain {
        h += "<section id=\"why\"><h2>Why the switches are where they are</h2>\n";
        h += &plots::why(selector, &sweep, o, chain, o.thresholds[0])?;
        h += "</section>\n";
    }
    h += &next_steps(path, &name, selector, o);
    h += "<p class=\"note\">Written by facetlod ";
    h += env!("CARGO_PKG_VERSION");
    h += "; the numbers are the runtime's and <code>facetlod tune</code>'s.</p>\n</body></html>\n";
    Ok(h)
}

/// The file, its settings in words (the content hash among them, once), the LODs.
fn summary(path: &Path, len: usize, selector: &Selector<'_>) -> String {
    let table = selector.table();
    let tris: Vec<u32> = table.triangle_counts().collect();
    let mut h = format!(
        "<p><code>{}</code>: {} LODs, {} bytes, format version {}.</p>\n<table><tr><th \
         class=\"l\">setting</th><th class=\"l\">value</th></tr>\n",
        esc(&path.display().to_string()),
        tris.len(),
        len,
        table.version(),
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
    if !table.has_per_view() {
        h += "<p class=\"note\">This table keeps only the view aggregate; bake with \
              <code>--per-view</code> to see which of the 24 views are the hardest.</p>\n";
    }
    h
}

/// The viewing condition in words and, per threshold, where each LOD switches in: in bounding
/// radii, on screen (pixels, % of the screen's height) and, with a radius, in metres.
fn switches(selector: &Selector<'_>, sweep: &Sweep<'_>, cam: &Camera, o: &Options) -> String {
    let camera = if cam.is_table {
        "the table's camera"
    } else {
        "the game's camera"
    };
    let mut h = format!(
        "<p>Viewing condition: light level L = {} cd/m², observer {} m from the display{}. \
         Switch distances D are the camera's distances from the object's centre in bounding radii, \
         for {camera} ({}° vertical FOV, {} px viewport): from D on the runtime selects that LOD or \
         a coarser one. On screen: the bounding sphere's height there, in pixels and in % of the \
         screen's height. {}</p>\n",
        o.light,
        o.observer,
        crate::display::display_words(
            o.pixel_pitch,
            selector.pixel_pitch(),
            o.observer,
            o.table_observer
        )
        .map_or_else(String::new, |w| format!(" ({w})")),
        cam.fov_y_deg,
        cam.viewport_px,
        match o.radius {
            Some(r) => format!(
                "In metres: for a bounding radius of {r} m (<code>--radius</code>, else the \
                 model's bounding sphere in its units, taken as metres)."
            ),
            None => "Give <code>--radius R</code> (the object's bounding radius in metres) or \
                     <code>--model FILE</code> for the distances in metres."
                .into(),
        }
    );
    for &t in &o.thresholds {
        let r = sweep.analyse(t);
        let _ = writeln!(
            h,
            "<table class=\"switches\" data-threshold=\"{t}\"><tr><th colspan=\"{}\">threshold \
             τ = {t}: {:.0} triangles drawn on average over the sweep, {:.1} % of always drawing \
             LOD 0</th></tr><tr><th>LOD</th><th>switch distance D (radii)</th><th>on screen \
             (px)</th><th>% of screen height</th>{}</tr>",
            if o.radius.is_some() { 5 } else { 4 },
            r.average_triangles,
            100.0 * r.fraction_of_lod0,
            if o.radius.is_some() {
                "<th>camera distance (m)</th>"
            } else {
                ""
            }
        );
        for (j, d) in r.switch_distances.iter().enumerate() {
            let lod = j + 1;
            if !d.is_finite() {
                let _ = writeln!(
                    h,
                    "<tr><td>{lod}</td><td data-lod=\"{lod}\" data-switch=\"never\">never</td>\
                     <td></td><td></td>{}</tr>",
                    if o.radius.is_some() { "<td></td>" } else { "" }
                );
                continue;
            }
            let (px, pct) = (cam.height_px(*d), cam.screen_percent(*d));
            let _ = write!(
                h,
                "<tr><td>{lod}</td><td data-lod=\"{lod}\" data-switch=\"{d}\" \
                 data-camera=\"{dc}\">{dc:.3}</td><td data-px=\"{px}\">{px:.1}</td>\
                 <td data-percent=\"{pct}\">{pct:.1}</td>",
                dc = cam.distance(*d)
            );
            if let Some(m) = cam.metres(*d) {
                let _ = write!(h, "<td data-metres=\"{m}\">{m:.2}</td>");
            }
            h += "</tr>\n";
        }
        h += "</table>\n";
    }
    h
}

/// `--compare-displays`: each preset's switch distances.
fn displays(selector: &Selector<'_>, o: &Options) -> String {
    if o.displays.is_empty() {
        return String::new();
    }
    let mut h = String::from(
        "<h3 id=\"displays\">Display presets side by side</h3>\n<p class=\"note\">Each preset at \
         its pixel pitch (converted by equal pixels per degree), typical viewing distance and \
         light level, on its panel full screen with the table's FOV: the camera distance \
         (bounding radii) where each LOD switches in.</p>\n<table class=\"displays\"><tr>\
         <th class=\"l\">display</th><th>pitch (mm)</th><th>distance (m)</th><th>L</th>\
         <th>viewport (px)</th><th>τ</th>",
    );
    for j in 1..selector.lod_count() {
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
    h + "</table>\n"
}

/// The chosen condition's plot large, then the small multiples over the table's grid.
fn probability(
    selector: &Selector<'_>,
    sweep: &Sweep<'_>,
    cam: &Camera,
    o: &Options,
) -> anyhow::Result<String> {
    let table = selector.table();
    let mut h = plots::plot(
        selector,
        cam,
        sweep,
        (o.light, o.observer, o.table_observer),
        &o.thresholds,
        (1000, 520),
    )?;
    h += "<p class=\"note\">Dashed: the thresholds; markers: where each LOD switches in, one \
          marker shape per threshold. Below, every (L, d) of the table's grid (d on the table's \
          axis).</p>\n<div class=\"multiples\">\n";
    for l in table.light_axis().iter() {
        for d in table.observer_axis().iter() {
            let s = Sweep::new(*selector, l, d, 96);
            h += &plots::plot(selector, cam, &s, (l, d, d), &o.thresholds, (280, 200))?;
        }
    }
    Ok(h + "</div>\n")
}

/// A word for the shell: quoted unless it is plain.
fn shell(s: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "._/-+=,:@".contains(c);
    if !s.is_empty() && s.chars().all(plain) {
        s.into()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// What next: the `export` command of each engine for the page's settings (first threshold).
fn next_steps(path: &Path, name: &str, selector: &Selector<'_>, o: &Options) -> String {
    let t = o.thresholds[0];
    let mut view = format!(
        "--threshold {t} --light {} --observer {}",
        o.light, o.observer
    );
    if o.pixel_pitch != selector.pixel_pitch() {
        let _ = write!(view, " --pixel-pitch {}", o.pixel_pitch);
    }
    if let Some(f) = o.fov_y_deg {
        let _ = write!(view, " --fov {f}");
    }
    if let Some(v) = o.viewport_px {
        let _ = write!(view, " --viewport {v}");
    }
    let object: Vec<String> = o.object_flags.iter().map(|f| shell(f)).collect();
    let has_chain = o
        .object_flags
        .iter()
        .any(|f| f == "--model" || f == "--demo");
    let table = shell(&path.display().to_string());
    let mut h = format!(
        "<section id=\"next\"><h2>Next: these switch distances in your engine</h2>\n<p>The \
         same settings (τ = {t}) as files for an engine, with <code>facetlod export</code> \
         (<code>--margin M</code> sets the hysteresis band where the engine has one). \
         <code>facetlod tune {table} --threshold {t}</code> tries other thresholds.</p>\n\
         <table id=\"export\"><tr><th class=\"l\">engine</th><th class=\"l\">command</th></tr>\n"
    );
    for f in Format::ALL {
        let mut needs = Vec::new();
        if f == Format::Gltf && !has_chain {
            needs.push("--model FILE --lod FILE…".to_string());
        } else if f.needs_radius() && o.radius.is_none() {
            needs.push("--radius R".to_string());
        }
        let flags: Vec<String> = object.iter().cloned().chain(needs).collect();
        let mut cmd = format!("facetlod export {table} --format {} {view}", f.name());
        for flag in &flags {
            let _ = write!(cmd, " {flag}");
        }
        let _ = write!(
            cmd,
            " -o {}",
            shell(&format!("{name}-lods.{}", f.extension()))
        );
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\"><code>{}</code></td></tr>",
            esc(f.engine()),
            esc(&cmd)
        );
    }
    h + "</table>\n</section>\n"
}
