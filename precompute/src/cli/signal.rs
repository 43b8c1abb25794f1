//! `facetlod signal MODEL --lod LODFILE --view K --distance D`: renders one view of the
//! reference and an LOD exactly as the bake does and writes the pictures of the metric's stages
//! (Qu & Meyer Figure 4): the two renders, the signed faceting signal, its spectrum, the filtered
//! contrast and the visibility map as PNG, and the linear values and coverage as 32-bit float
//! OpenEXR; it prints the probability of visibility under every aggregator.

use std::path::{Path, PathBuf};

use clap::Args;

use super::{MetricArgs, RenderArgs};
use crate::bake::config::RawConfig;
use crate::bake::{self, eval, ChainSource, LodSource};
use crate::camera::{Bounds, Camera};
use crate::figure;
use crate::image::Image;
use crate::metric::{self, faceting_contrast, SignalPlan};
use crate::render::Renderer;

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod signal bunny.glb --lod bunny-0.1.glb --view 3 --distance 4 --out-dir signal/
  facetlod signal spot.glb --lod spot-0.1.glb --view 0 --distance 3 --light 300 --observer 0.7 --masking
  facetlod signal bunny.glb --lod bunny-0.03.glb --view 5 --distance 2 --shading flat --samples 4";

/// `facetlod signal`.
#[derive(Debug, Args)]
pub struct SignalArgs {
    /// The model (LOD 0; the reference unless --reference is given).
    pub model: PathBuf,
    /// The LOD to compare with the reference.
    #[arg(short, long, value_name = "FILE")]
    pub lod: PathBuf,
    /// A separate reference model.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
    /// View index 0-23 (the rhombicuboctahedron directions, in the table's order).
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub view: usize,
    /// Camera distance D in bounding radii (> 1).
    #[arg(long, value_name = "D", default_value_t = 4.0)]
    pub distance: f64,
    /// Light level L in cd/m².
    #[arg(long, value_name = "L", default_value_t = 100.0)]
    pub light: f64,
    /// Observer distance d in metres.
    #[arg(long, value_name = "M", default_value_t = 0.5)]
    pub observer: f64,
    /// Directory for the pictures (created if missing).
    #[arg(short, long, value_name = "DIR", default_value = "signal")]
    pub out_dir: PathBuf,
    /// A bake config TOML whose [render] and [metric] keys apply (flags win).
    #[arg(short, long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub render: RenderArgs,
    #[command(flatten)]
    pub metric: MetricArgs,
}

fn save(
    path: &Path,
    r: Result<(), figure::FigureError>,
    written: &mut Vec<PathBuf>,
) -> anyhow::Result<()> {
    r.map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    written.push(path.to_path_buf());
    Ok(())
}

/// The spectrum's log-magnitude picture, centred (DC in the middle).
fn spectrum_image(c: &Image, viewing: &metric::Viewing) -> anyhow::Result<Image> {
    let plan = SignalPlan::for_viewings(c.width, c.height, [viewing])?;
    let mut ws = plan.workspace();
    let s = plan.forward(c, &mut ws)?;
    let (pw, ph) = s.padded_size();
    let mut data = Vec::with_capacity(pw * ph);
    for y in 0..ph {
        for x in 0..pw {
            let kx = (x + pw - pw / 2) % pw;
            let ky = (y + ph - ph / 2) % ph;
            data.push(s.magnitude(kx, ky));
        }
    }
    Image::from_vec(pw, ph, data).ok_or_else(|| anyhow::anyhow!("empty spectrum"))
}

pub(super) fn run(a: SignalArgs) -> anyhow::Result<()> {
    if a.view >= crate::camera::view_directions().len() {
        anyhow::bail!("--view {} is outside 0..=23", a.view);
    }
    if !(a.distance.is_finite() && a.distance > 1.0) {
        anyhow::bail!("--distance {} must be > 1 bounding radius", a.distance);
    }
    if !(a.light.is_finite() && a.light > 0.0) {
        anyhow::bail!("--light {} must be > 0 cd/m²", a.light);
    }
    if !(a.observer.is_finite() && a.observer > 0.0) {
        anyhow::bail!("--observer {} must be > 0 m", a.observer);
    }
    let file = match &a.config {
        Some(p) => RawConfig::from_file(p)?,
        None => RawConfig::default(),
    };
    let mut flags = RawConfig::default();
    a.render.apply(&mut flags);
    a.metric.apply(&mut flags);
    let s = file.overlay(&flags).resolve()?;
    let chain = bake::load_chain(&ChainSource::Files {
        model: a.model.clone(),
        lods: LodSource::Files(vec![a.lod.clone()]),
        reference: a.reference.clone(),
    })?;
    for w in &chain.warnings {
        eprintln!("warning: {w}");
    }
    let reference = chain
        .reference()
        .ok_or_else(|| anyhow::anyhow!("{}: no model", a.model.display()))?;
    let lod = chain
        .lods
        .last()
        .ok_or_else(|| anyhow::anyhow!("{}: no LOD", a.lod.display()))?;
    let proj = bake::projection(&s);
    let rs = bake::render_settings(&s);
    let cam = Camera::new(
        &Bounds::of_model(reference),
        crate::camera::view_directions()[a.view],
        a.distance,
        &proj,
    )?;
    let r_ref = Renderer::new(reference)
        .and_then(|r| r.render(&cam, &rs))
        .map_err(|e| anyhow::anyhow!("{}: rendering: {e}", a.model.display()))?;
    let r_lod = Renderer::new(lod)
        .and_then(|r| r.render(&cam, &rs))
        .map_err(|e| anyhow::anyhow!("{}: rendering: {e}", a.lod.display()))?;
    let viewing = eval::viewing(&s, a.light, a.observer);
    let ms = eval::metric_settings(&s);
    let ev = metric::evaluate(
        &r_ref.value,
        &r_ref.coverage,
        &r_lod.value,
        &r_lod.coverage,
        &viewing,
        &ms,
    )?;
    let c = faceting_contrast(
        &r_ref.value,
        &r_ref.coverage,
        &r_lod.value,
        &r_lod.coverage,
        1.0,
        1.0,
    )?;
    std::fs::create_dir_all(&a.out_dir).map_err(|e| {
        anyhow::anyhow!("{}: cannot create the directory: {e}", a.out_dir.display())
    })?;
    let dir = &a.out_dir;
    let mut written = Vec::new();
    let vmax = r_ref
        .value
        .data
        .iter()
        .chain(&r_lod.value.data)
        .fold(0.0f32, |m, &v| m.max(v))
        .max(1e-6);
    let p = dir.join("reference.png");
    save(
        &p,
        figure::save_gray(&p, &r_ref.value, 0.0, vmax),
        &mut written,
    )?;
    let p = dir.join("lod.png");
    save(
        &p,
        figure::save_gray(&p, &r_lod.value, 0.0, vmax),
        &mut written,
    )?;
    let p = dir.join("signal.png");
    let signal_scale =
        figure::save_signed(&p, &c, None).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    written.push(p);
    let p = dir.join("spectrum.png");
    save(
        &p,
        figure::save_log_magnitude(&p, &spectrum_image(&c, &viewing)?, 6.0),
        &mut written,
    )?;
    let p = dir.join("filtered.png");
    let filtered_scale = figure::save_signed(&p, &ev.filtered_contrast, None)
        .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    written.push(p);
    let p = dir.join("visibility.png");
    save(&p, figure::save_heat(&p, &ev.visibility), &mut written)?;
    let p = dir.join("pooled-visibility.png");
    save(
        &p,
        figure::save_heat(&p, &ev.pooled_visibility),
        &mut written,
    )?;
    for (name, img) in [
        ("reference.exr", &r_ref.value),
        ("reference-coverage.exr", &r_ref.coverage),
        ("lod.exr", &r_lod.value),
        ("lod-coverage.exr", &r_lod.coverage),
        ("signal.exr", &c),
        ("filtered.exr", &ev.filtered_contrast),
        ("visibility.exr", &ev.visibility),
    ] {
        let p = dir.join(name);
        save(&p, figure::save_exr(&p, img), &mut written)?;
    }
    outln!(
        "view {} at D = {} ({}² px window), L = {} cd/m², d = {} m ({:.1} pixels per degree)",
        a.view,
        a.distance,
        cam.window,
        a.light,
        a.observer,
        viewing.pixels_per_degree()
    );
    outln!(
        "  reference {} triangles, LOD {} triangles; faceting signal |C| ≤ {signal_scale:.4}, \
         filtered |c| ≤ {filtered_scale:.3} threshold units",
        reference.triangle_count(),
        lod.triangle_count()
    );
    let pr = ev.probabilities;
    outln!(
        "  probability of visibility: detect {:.4}, mean {:.4} (average over the footprint), \
         max {:.4}, psum {:.4}; the bake uses {}",
        pr.detect,
        pr.mean,
        pr.max,
        pr.psum,
        eval::aggregator(s.aggregator).name()
    );
    outln!("  wrote {} files to {}", written.len(), dir.display());
    Ok(())
}
