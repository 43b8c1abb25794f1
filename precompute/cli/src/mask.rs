//! `facetlod mask MODEL --lod FILE --distance D`: Qu & Meyer §4's second application
//! ([`facetlod_bake::hiding`]): the lowest contrast of a solid Perlin noise texture, matched to the
//! faceting signal's frequency, that hides an LOD's faceting at one camera distance, with the
//! pictures before and after.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use facetlod_bake::bake::{self, Chain};
use facetlod_bake::hiding::{self, HidingPictures, HidingResult, HidingSettings, MaskingModel};
use facetlod_bake::scene::file_stem;

use crate::signal::save;
use crate::{check, figure};

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod mask bunny.glb --lod bunny-0.1.glb --distance 8 --preset preview
  facetlod mask bunny.glb --lod bunny-0.1.glb --distance 8 --light 300 --observer 0.5 --threshold 0.1
  facetlod mask bunny.glb --lod bunny-0.1.glb --distance 8 --frequency 40   # a given noise frequency
  facetlod mask pillar.glb --lod pillar-0.25.glb --distance 6 --stretch 0,4,0  # noise elongated along y

The noise is albedo × (1 + a·n) with n Perlin gradient noise in [−1, 1] (typical |n| ≈ 0.2), so
a = 1 is a strong texture; a* is the lowest a whose probability with masking is ≤ τ.";

/// Which masking model `mask` scores with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Per channel of a log-Gabor bank (selective in frequency and orientation).
    Channels,
    /// SPEC §2.7's single channel (divides by the masker's contrast at the same pixel).
    Pointwise,
}

/// `facetlod mask`.
#[derive(Debug, Args)]
#[command(mut_arg("jobs", |a| a.help("Worker threads (default: one per core)")))]
pub struct MaskArgs {
    /// LOD 0's model file (.glb/.gltf): the reference.
    pub model: PathBuf,
    /// The LOD whose faceting the texture should hide: a file, or N = LOD N of the model's own
    /// chain (*_LODn nodes or MSFT_lod) when no file named N exists (as `signal` reads it).
    #[arg(short, long, value_name = "FILE|N")]
    pub lod: PathBuf,
    /// Camera distance D in bounding radii (> 1).
    #[arg(long, value_name = "D")]
    pub distance: f64,
    /// Light level L in cd/m².
    #[arg(long, value_name = "L", default_value_t = 100.0)]
    pub light: f64,
    /// Observer distance d in metres.
    #[arg(long, value_name = "M", default_value_t = 0.6)]
    pub observer: f64,
    /// Visibility threshold τ.
    #[arg(long, short, value_name = "T", default_value_t = 0.25)]
    pub threshold: f64,
    /// Noise frequency in cycles per bounding radius (default: matched to the faceting signal's
    /// dominant frequency).
    #[arg(long, value_name = "F")]
    pub frequency: Option<f64>,
    /// Noise lattice seed.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u32,
    /// Anisotropic stretch X,Y,Z: a length k > 1 elongates the noise k times along it (to match
    /// an oriented faceting signal).
    #[arg(long, value_name = "X,Y,Z", value_delimiter = ',')]
    pub stretch: Option<Vec<f32>>,
    /// The bisection on the contrast stops at this bracket width.
    #[arg(long, value_name = "A", default_value_t = 0.01)]
    pub tolerance: f64,
    /// The masking model.
    #[arg(long = "masking-model", value_enum, default_value_t = ModelArg::Channels)]
    pub masking_model: ModelArg,
    /// The view of the pictures (default: the one whose faceting signal has the most energy).
    #[arg(long, value_name = "K")]
    pub view: Option<usize>,
    /// Directory for the pictures (created if missing).
    #[arg(short, long, value_name = "DIR", default_value = "mask")]
    pub out_dir: PathBuf,
    /// Threads, progress, what loading may read, and the rendering and metric settings (views,
    /// projection, sampling); masking is always on.
    #[command(flatten)]
    pub run: crate::RunArgs,
}

/// One line per contrast scored, on standard error.
struct Lines {
    quiet: bool,
}

impl bake::Progress for Lines {
    fn begin(&self, _: &str, total: u64) {
        if !self.quiet {
            eprintln!("bisecting on the contrast (about {total} evaluations)");
        }
    }
    fn advance(&self, _: u64, what: &str) {
        if !self.quiet && !what.is_empty() {
            eprintln!("  {what}");
        }
    }
    fn note(&self, message: &str) {
        if !self.quiet {
            eprintln!("  -> {message}");
        }
    }
    fn end(&self) {}
}

fn settings(a: &MaskArgs) -> anyhow::Result<HidingSettings> {
    check::positive("--light", a.light)?;
    check::positive("--observer", a.observer)?;
    check::probability("--threshold", a.threshold)?;
    a.run.jobs()?;
    let stretch = match &a.stretch {
        Some(v) => {
            let [x, y, z] = match v[..] {
                [x, y, z] if v.iter().all(|c| c.is_finite()) => [x, y, z],
                _ => anyhow::bail!("--stretch needs three finite components X,Y,Z"),
            };
            [x, y, z]
        }
        None => [0.0; 3],
    };
    let s = HidingSettings {
        light: a.light,
        observer: a.observer,
        threshold: a.threshold,
        frequency: a.frequency,
        seed: a.seed,
        stretch,
        tolerance: a.tolerance,
        model: match a.masking_model {
            ModelArg::Channels => MaskingModel::Channels,
            ModelArg::Pointwise => MaskingModel::Pointwise,
        },
        ..HidingSettings::new(a.distance, a.run.settings.resolve()?)
    };
    s.validate().map_err(|e| anyhow::anyhow!("--{e}"))?;
    Ok(s)
}

pub(super) fn run(a: MaskArgs) -> anyhow::Result<()> {
    let s = settings(&a)?;
    if let Some(k) = a.view {
        if !s.bake.views.contains(&k) {
            anyhow::bail!(
                "--view {k} is not one of the rendered views {:?}",
                s.bake.views
            );
        }
    }
    let chain = load_chain(&a)?;
    let progress = Lines { quiet: a.run.quiet };
    let r = hiding::lower_bound(&chain, &s, a.run.jobs.unwrap_or(0), &progress)?;
    let shown = print_result(&a, &s, &chain.names[1], &r);
    // The pictures: the view with the most signal energy unless given.
    let view = a
        .view
        .or_else(|| hiding::strongest_view(&r.per_view))
        .or(s.bake.views.first().copied())
        .unwrap_or(0);
    let plain = hiding::pictures(&chain, &s, view, r.noise_frequency, None)?;
    let masked = hiding::pictures(&chain, &s, view, r.noise_frequency, Some(shown))?;
    std::fs::create_dir_all(&a.out_dir).map_err(|e| {
        anyhow::anyhow!("{}: cannot create the directory: {e}", a.out_dir.display())
    })?;
    let written = write_pictures(&a.out_dir, &s, &plain, &masked)?;
    outln!(
        "view {view}: P = {:.3} without the texture, {:.3} at a = {shown:.3}",
        plain.probability,
        masked.probability
    );
    for p in &written {
        outln!("wrote {}", p.display());
    }
    Ok(())
}

/// The model and the LOD of `--lod` as a two-LOD chain.
fn load_chain(a: &MaskArgs) -> anyhow::Result<Chain> {
    let load = a.run.load.options()?;
    if !a.model.is_file() {
        anyhow::bail!("{}: no such file", a.model.display());
    }
    // `--lod FILE`, or `--lod N` for LOD N of the model's own chain, as `signal` reads it.
    let models = crate::signal::load_models(&a.model, &a.lod, None, &load)?;
    Ok(Chain {
        names: vec![file_stem(&a.model), models.lod_label.clone()],
        lods: vec![models.reference, models.lod],
        reference: None,
        warnings: Vec::new(),
        notes: Vec::new(),
    })
}

/// Prints the search's result (the LOD named `lod_label`): the faceting signal, the noise, and
/// the lowest contrast that hides the faceting; returns the contrast of the pictures (a*, else 1).
fn print_result(a: &MaskArgs, s: &HidingSettings, lod_label: &str, r: &HidingResult) -> f64 {
    let o = &r.overall;
    outln!(
        "{} vs {} at D = {}, L = {} cd/m², d = {} m, τ = {} ({} masking, {} views)",
        a.model.display(),
        lod_label,
        s.distance,
        s.light,
        s.observer,
        s.threshold,
        match s.model {
            MaskingModel::Channels => "per-channel",
            MaskingModel::Pointwise => "SPEC §2.7 pointwise",
        },
        s.bake.views.len()
    );
    if !a.run.quiet {
        for (k, v) in &r.per_view {
            match v {
                Some(v) => outln!(
                    "  view {k:2}: {:6.2} cycles/degree, orientation {:6.1}°, anisotropy {:.2}",
                    v.cycles_per_degree,
                    v.orientation_deg,
                    v.anisotropy
                ),
                None => outln!("  view {k:2}: no faceting signal"),
            }
        }
    }
    outln!(
        "faceting signal: {:.2} cycles/degree (orientation {:.1}°, anisotropy {:.2}) = {:.2} \
         cycles per bounding radius at D = {} ({:.1} px radius, {:.1} px/degree)",
        o.cycles_per_degree,
        o.orientation_deg,
        o.anisotropy,
        r.signal_frequency,
        s.distance,
        r.radius_px,
        r.pixels_per_degree
    );
    outln!(
        "noise: {:.2} cycles per bounding radius ({}), seed {}",
        r.noise_frequency,
        if s.frequency.is_some() {
            "given"
        } else {
            "matched"
        },
        s.seed
    );
    outln!("P without the texture: {:.3}", r.p0);
    let shown = match r.a_star {
        Some(a_star) => {
            outln!(
                "lowest contrast that hides the faceting: a* = {a_star:.3} (P = {:.3} ≤ τ = {}; \
                 to within {})",
                r.p_star,
                s.threshold,
                s.tolerance
            );
            a_star
        }
        None => {
            outln!(
                "no contrast ≤ 1 hides the faceting: P = {:.3} > τ = {} at a = 1 (the facets \
                 are too strong to mask at this distance; try a farther distance or another \
                 frequency)",
                r.p_star,
                s.threshold
            );
            1.0
        }
    };
    if let Some(p) = r.predicted {
        outln!("closed-form prediction (masking rule, median noise contrast): a ≈ {p:.3}");
    }
    shown
}

/// Writes the pictures without and with the texture into `dir`; returns the files written.
fn write_pictures(
    dir: &Path,
    s: &HidingSettings,
    plain: &HidingPictures,
    masked: &HidingPictures,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let vmax = [&plain.reference, &masked.reference, &masked.lod]
        .iter()
        .flat_map(|i| i.data().iter())
        .fold(0.0f32, |m, &v| m.max(v))
        .max(1e-6);
    for (name, img) in [
        ("reference.png", &plain.reference),
        ("lod.png", &plain.lod),
        ("masked-reference.png", &masked.reference),
        ("masked-lod.png", &masked.lod),
    ] {
        let p = dir.join(name);
        save(&p, figure::save_gray(&p, img, 0.0, vmax), &mut written)?;
    }
    let scale = figure::max_abs(&plain.signal).max(figure::max_abs(&masked.signal));
    for (name, img) in [
        ("signal.png", &plain.signal),
        ("masked-signal.png", &masked.signal),
    ] {
        let p = dir.join(name);
        figure::save_signed(&p, img, Some(scale))
            .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
        written.push(p);
    }
    // The faceting signal's spectrum (log magnitude, DC centred, 3 decades).
    let viewing = s.bake.viewing(s.light, s.observer);
    let p = dir.join("signal-spectrum.png");
    let spectrum = figure::upscale(
        &crate::signal::spectrum_image(&plain.signal, &viewing)?,
        (256 / plain.signal.width().max(1)).max(1),
    );
    save(
        &p,
        figure::save_log_magnitude(&p, &spectrum, 3.0),
        &mut written,
    )?;
    for (name, img) in [
        ("visibility.png", &plain.visibility),
        ("masked-visibility.png", &masked.visibility),
        ("pooled-visibility.png", &plain.pooled_visibility),
        ("masked-pooled-visibility.png", &masked.pooled_visibility),
    ] {
        let p = dir.join(name);
        save(&p, figure::save_heat(&p, img), &mut written)?;
    }
    // Side by side, enlarged to at least 256 px: the renders (reference, textured reference,
    // textured LOD) and the visibility maps (without, with the texture).
    let factor = (256 / plain.reference.width().max(1)).max(1);
    let up = |i: &facetlod_bake::image::Image| figure::upscale(i, factor);
    let renders = figure::hstack(
        &[
            &up(&plain.reference),
            &up(&masked.reference),
            &up(&masked.lod),
        ],
        4,
        vmax,
    );
    let p = dir.join("comparison-renders.png");
    save(&p, figure::save_gray(&p, &renders, 0.0, vmax), &mut written)?;
    let maps = figure::hstack(&[&up(&plain.visibility), &up(&masked.visibility)], 4, 0.0);
    let p = dir.join("comparison-visibility.png");
    save(&p, figure::save_heat(&p, &maps), &mut written)?;
    Ok(written)
}
