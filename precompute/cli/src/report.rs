//! `facetlod report TABLE -o report.html`: one self-contained HTML page that a person opens after
//! a bake — the summary (LODs, settings in words, switch distances per threshold in bounding
//! radii, on screen in pixels and % of the screen's height, in metres given a radius, triangles
//! saved), probability against camera distance (the chosen viewing condition large, then small
//! multiples over every light level and observer distance), the LOD the runtime picks over
//! (camera distance × observer distance) per light level, the per-view spread where the table
//! keeps the 24 views, and the `export` commands for these settings. Plots are inline SVG;
//! nothing outside the file is referenced and no script runs. Every number is the library's:
//! `facetlod_bake::tune` and the runtime's `Selector`. This file holds the arguments and options;
//! `page.rs` the sections, `plots.rs` the pictures.

use std::path::{Path, PathBuf};

use clap::Args;
use facetlod_runtime::{viewing, Selector};

use crate::check;

mod page;
mod plots;

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod report bunny.facetlod -o bunny-report.html
  facetlod report bunny.facetlod --threshold 0.1,0.25 --light 300 --observer 0.7
  facetlod report bunny.facetlod --display phone-6 -o bunny-phone.html
  facetlod report bunny.facetlod --compare-displays all            # phone, handheld, monitors, TV
  facetlod bake bunny.glb --generate-lods 0.5,0.1 --report       # bunny.facetlod + bunny.html";

/// `facetlod report`.
#[derive(Debug, Args)]
#[command(
    mut_arg("light", |a| a.help("Light level L in cd/m² of the summary and the large plot \
        (default 100, or the preset's)")),
    mut_arg("observer", |a| a.help("Observer distance d in metres (default 0.5, or the preset's)"))
)]
pub struct ReportArgs {
    /// The table file.
    pub table: PathBuf,
    /// Thresholds τ to show (comma-separated).
    #[arg(long, short, value_name = "T,..", value_delimiter = ',', default_values_t = [viewing::DEFAULT_THRESHOLD])]
    pub threshold: Vec<f32>,
    /// The viewing condition, the display and the camera of the switch distances (default: the
    /// table's own pitch, FOV and viewport).
    #[command(flatten)]
    pub viewing: crate::display::ViewingArgs,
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
    /// The object's world bounding radius in metres, for camera distances in metres (default:
    /// the --model's bounding sphere).
    #[arg(long, value_name = "R")]
    pub radius: Option<f32>,
}

/// What the page is made for.
pub(crate) struct Options {
    /// The chain the table was baked from, for the "why" pictures.
    pub chain: Option<facetlod_bake::bake::Chain>,
    /// Display presets to compare (`--compare-displays`).
    pub displays: Vec<crate::display::DisplayRow>,
    pub thresholds: Vec<f32>,
    pub light: f32,
    pub observer: f32,
    pub table_observer: f32,
    pub pixel_pitch: f32,
    /// The game camera's vertical FOV in degrees (`None`: the table's).
    pub fov_y_deg: Option<f32>,
    /// The game's viewport height in pixels (`None`: the table's).
    pub viewport_px: Option<f32>,
    /// The object's world bounding radius (`--radius`, else the model's bounding sphere).
    pub radius: Option<f32>,
    /// The flags that give the object again (`--model M --lod L…`, `--demo`, `--radius R`), for
    /// the page's commands.
    pub object_flags: Vec<String>,
}

pub(super) fn run(a: ReportArgs) -> anyhow::Result<()> {
    for &t in &a.threshold {
        check::probability("--threshold", t.into())?;
    }
    if let Some(r) = a.radius {
        check::positive("--radius", r.into())?;
    }
    let bytes = super::read_table_file(&a.table)?;
    let selector = super::open_selector(&bytes, &a.table)?;
    let v = a.viewing.resolve(&selector)?;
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
        crate::display::compare_displays(
            &a.compare_displays,
            &selector,
            &a.threshold,
            a.viewing.fov,
        )?
    };
    let radius = a.radius.or_else(|| {
        let model = chain.as_ref()?.reference()?;
        Some(facetlod_bake::scene::Bounds::of_model(model).radius)
    });
    let options = Options {
        // The display rule: --fov, --viewport, else the preset's panel, else the table's.
        fov_y_deg: a.viewing.fov,
        viewport_px: a.viewing.viewport_px(),
        radius,
        object_flags: object_flags(&a),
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

/// The report of `bake --report`: beside the table (`NAME.html`), the shared defaults
/// ([`facetlod_runtime::viewing`]: τ = 0.25, L = 100 cd/m², d = 0.5 m) on the table's own display.
pub(crate) fn write_default(table: &Path) -> anyhow::Result<()> {
    let bytes = super::read_table_file(table)?;
    let selector = Selector::open(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
    let options = Options {
        displays: Vec::new(),
        chain: None,
        thresholds: vec![viewing::DEFAULT_THRESHOLD],
        light: viewing::DEFAULT_LIGHT,
        observer: viewing::DEFAULT_OBSERVER_M,
        table_observer: viewing::DEFAULT_OBSERVER_M,
        pixel_pitch: selector.pixel_pitch(),
        fov_y_deg: None,
        viewport_px: None,
        radius: None,
        object_flags: Vec::new(),
    };
    write(table, &bytes, &options, &table.with_extension("html"))
}

/// Builds the page for the table at `path` (its `bytes`) and writes it to `out` atomically.
pub(crate) fn write(path: &Path, bytes: &[u8], o: &Options, out: &Path) -> anyhow::Result<()> {
    if facetlod_bake::write::same_file(path, out) {
        anyhow::bail!(
            "{}: the report would replace the table; choose another -o",
            out.display()
        );
    }
    let selector = super::open_selector(bytes, path)?;
    let html = page::page(path, bytes.len(), &selector, o)?;
    facetlod_bake::write::write_atomic(out, html.as_bytes())?;
    eprintln!(
        "report written to {} ({} kB)",
        out.display(),
        html.len() / 1000
    );
    Ok(())
}

/// The flags of `a` that name the object (the chain or its radius), as the user gave them.
fn object_flags(a: &ReportArgs) -> Vec<String> {
    let mut f = Vec::new();
    if a.chain.demo {
        f.push("--demo".into());
    }
    if let Some(m) = &a.chain.model {
        f.extend(["--model".into(), m.display().to_string()]);
        for l in &a.chain.lods {
            f.extend(["--lod".into(), l.display().to_string()]);
        }
        if let Some(r) = &a.chain.generate_lods {
            let r: Vec<String> = r.iter().map(f64::to_string).collect();
            f.extend(["--generate-lods".into(), r.join(",")]);
        }
    }
    if let Some(r) = a.radius {
        f.extend(["--radius".into(), r.to_string()]);
    }
    f
}
