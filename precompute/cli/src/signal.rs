//! `facetlod signal MODEL --lod LODFILE|N --view K --distance D`: renders one view of the
//! reference and an LOD exactly as the bake does and writes the pictures of the metric's stages
//! (Qu & Meyer Figure 4): the two renders, the signed faceting signal, its spectrum, the filtered
//! contrast and the visibility map as PNG, and the linear values and coverage as 32-bit float
//! OpenEXR; it prints the probability of visibility under every aggregator.
//!
//! `--lod` is a file, or an index into the model's own LOD chain (`*_LODn` nodes or `MSFT_lod`,
//! found as `facetlod bake` finds them, so `--lod 2` is the table's LOD 2): a non-negative
//! integer is an index unless a file of that name exists (see [`LodArg::parse`]).

use std::path::{Path, PathBuf};

use clap::Args;

use crate::figure;
use facetlod_bake::bake::{self, ChainSource, LodSource};
use facetlod_bake::chain::{LodChain, LodError};
use facetlod_bake::config::{RawConfig, RawMetric, RawRender};
use facetlod_bake::generate::pack::{self, FoundChain};
use facetlod_bake::image::Image;
use facetlod_bake::metric::{self, SignalPlan};
use facetlod_bake::scene::{Document, LoadOptions, Model};
use facetlod_bake::score::Scorer;

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod signal bunny.glb --lod bunny-0.1.glb --view 3 --distance 4 --out-dir signal/
  facetlod signal spot.glb --lod spot-0.1.glb --view 0 --distance 3 --light 300 --observer 0.7 --masking
  facetlod signal bunny.glb --lod bunny-0.03.glb --view 5 --distance 2 --shading flat --samples 4
  facetlod signal rock.glb --lod 2 --view 0 --distance 6    # LOD 2 of rock.glb's own chain

--lod N (a non-negative integer) picks LOD N of the model's own chain (nodes named *_LOD0,
*_LOD1, ... or the MSFT_lod extension, as `facetlod bake` finds them; LOD 0 is the finest)
unless a file or directory named N exists: an existing path always wins.";

/// `facetlod signal`.
#[derive(Debug, Args)]
pub struct SignalArgs {
    /// The model (LOD 0; the reference unless --reference is given).
    pub model: PathBuf,
    /// The LOD to compare with the reference: a file, or N = LOD N of the model's own chain
    /// (*_LODn nodes or MSFT_lod) when no file named N exists.
    #[arg(short, long, value_name = "FILE|N")]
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
    /// Light level L in cd/m² (the shared default, 100).
    #[arg(long, value_name = "L", default_value_t = facetlod_bake::generate::DEFAULT_LIGHT)]
    pub light: f64,
    /// Observer distance d in metres (the shared default, 0.5).
    #[arg(long, value_name = "M", default_value_t = facetlod_bake::generate::DEFAULT_OBSERVER)]
    pub observer: f64,
    /// Directory for the pictures (created if missing).
    #[arg(short, long, value_name = "DIR", default_value = "signal")]
    pub out_dir: PathBuf,
    /// A bake config TOML whose [render] and [metric] keys apply (flags win).
    #[arg(short, long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub render: RawRender,
    #[command(flatten)]
    pub metric: RawMetric,
    #[command(flatten)]
    pub load: crate::LoadArgs,
}

/// What `--lod` names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LodArg {
    /// An LOD file.
    File(PathBuf),
    /// LOD `n` of the model's own chain (`*_LODn` nodes or `MSFT_lod`).
    Embedded(usize),
}

impl LodArg {
    /// `--lod`'s reading: an index when the argument is a non-negative decimal integer (ASCII
    /// digits only, fitting `usize`) **and** no file or directory of that name exists (relative
    /// to the working directory, as files are read); anything else is a file path. So a file
    /// named `2` wins over LOD 2.
    pub fn parse(arg: &Path) -> Self {
        if !arg.exists() {
            if let Some(s) = arg.to_str() {
                if !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) {
                    if let Ok(n) = s.parse() {
                        return Self::Embedded(n);
                    }
                }
            }
        }
        Self::File(arg.to_path_buf())
    }
}

/// The two models `signal` (and `mask`) compare.
pub(super) struct Models {
    pub(super) reference: Model,
    pub(super) lod: Model,
    /// The LOD in messages: its file, or `MODEL LOD n`.
    pub(super) lod_label: String,
}

/// The model's own LOD chain exactly as `facetlod bake` finds it for a model without LOD files
/// (`bake::chain::load_chain`, `LodSource::Embedded`): `*_LODn` nodes with at least 2 levels,
/// else `MSFT_lod` with at least 2 levels. `Err` names why neither applies.
fn embedded_chain(
    model: &Path,
    reference: Option<&Path>,
    load: &LoadOptions,
) -> anyhow::Result<Result<(LodChain, &'static str), String>> {
    let doc = Document::open_with(model, load)?;
    let why = |r: Result<LodChain, LodError>| -> anyhow::Result<String> {
        match r {
            Ok(c) => Ok(format!("{} level only", c.len())),
            Err(LodError::Invalid { reason, .. }) => Ok(reason),
            Err(e @ LodError::Scene(_)) => Err(e.into()),
        }
    };
    let named = match LodChain::named_nodes_from_document(&doc, model, reference) {
        Ok(c) if c.len() >= 2 => return Ok(Ok((c, "*_LODn nodes"))),
        r => why(r)?,
    };
    let msft = match LodChain::msft_lod_from_document(&doc, model, reference) {
        Ok(c) if c.len() >= 2 => return Ok(Ok((c, "MSFT_lod"))),
        r => why(r)?,
    };
    Ok(Err(format!("*_LODn nodes: {named}; MSFT_lod: {msft}")))
}

/// The chain `facetlod bake MODEL` generated for a model without LODs, found by the table's
/// default name (the model's) in the current directory (the bake's default `--output-dir`),
/// then beside the model.
fn generated_chain(model: &Path) -> Option<FoundChain> {
    let stem = facetlod_bake::scene::file_stem(model);
    let beside = model
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    [Path::new("."), beside]
        .into_iter()
        .find_map(|dir| pack::find_chain(dir, &stem))
}

/// Loads the reference and the LOD `--lod` names (printing the loader's warnings): `lod` read
/// by [`LodArg::parse`].
pub(super) fn load_models(
    model: &Path,
    lod: &Path,
    reference: Option<&Path>,
    load: &LoadOptions,
) -> anyhow::Result<Models> {
    match LodArg::parse(lod) {
        LodArg::File(path) => {
            let chain = bake::load_chain(
                &ChainSource::Files {
                    model: model.to_path_buf(),
                    lods: LodSource::Files(vec![path.clone()]),
                    reference: reference.map(Path::to_path_buf),
                },
                load,
            )?;
            for w in &chain.warnings {
                eprintln!("warning: {}", crate::shorten_long_words(w));
            }
            for n in &chain.notes {
                eprintln!("{n}");
            }
            let mut lods = chain.lods;
            let lod = lods
                .pop()
                .ok_or_else(|| anyhow::anyhow!("{}: no LOD", path.display()))?;
            let reference = match chain.reference {
                Some(r) => r,
                None if lods.is_empty() => lod.clone(),
                None => lods.swap_remove(0),
            };
            Ok(Models {
                reference,
                lod,
                lod_label: path.display().to_string(),
            })
        }
        LodArg::Embedded(n) => {
            let m = model.display();
            let (chain, source) = match embedded_chain(model, reference, load)? {
                Ok(c) => c,
                Err(why) => match generated_chain(model) {
                    // The chain `facetlod bake MODEL` generated (the table's name is the
                    // model's): LOD n's file, or the packed file's own chain.
                    Some(FoundChain::Files(files)) if n >= 1 && n <= files.len() => {
                        eprintln!(
                            "LOD {n} of the chain the bake generated: {}",
                            files[n - 1].display()
                        );
                        return load_models(model, &files[n - 1], reference, load);
                    }
                    Some(FoundChain::Packed(file)) => {
                        eprintln!("the chain the bake generated: {}", file.display());
                        return load_models(&file, lod, reference, load);
                    }
                    found => {
                        let generated = match found {
                            Some(FoundChain::Files(f)) => {
                                format!("; the generated chain beside it has LODs 1..={}", f.len())
                            }
                            _ => String::new(),
                        };
                        anyhow::bail!(
                            "{m}: --lod {n}: the model has no LOD chain of its own to index \
                             ({why}){generated}; give --lod FILE, or a model with nodes named \
                             *_LOD0, *_LOD1, … or MSFT_lod"
                        )
                    }
                },
            };
            let len = chain.len();
            if n >= len {
                anyhow::bail!(
                    "{m}: --lod {n} is out of range: the model's own LOD chain ({source}) has \
                     {len} LODs, 0..={}",
                    len - 1
                );
            }
            for w in &chain.warnings {
                eprintln!("warning: {}", crate::shorten_long_words(w));
            }
            let counts: Vec<String> = chain
                .triangle_counts()
                .iter()
                .map(usize::to_string)
                .collect();
            outln!(
                "LOD {n} of {m}'s own chain ({source}; {len} LODs of {} triangles)",
                counts.join(", ")
            );
            let lod = chain.lods.into_iter().nth(n).expect("index checked");
            Ok(Models {
                reference: chain.reference,
                lod,
                lod_label: format!("{m} LOD {n}"),
            })
        }
    }
}

/// Records a written picture in `written`, or names the file in the error.
pub(super) fn save(
    path: &Path,
    r: Result<(), figure::FigureError>,
    written: &mut Vec<PathBuf>,
) -> anyhow::Result<()> {
    r.map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    written.push(path.to_path_buf());
    Ok(())
}

/// The spectrum's log-magnitude picture, centred (DC in the middle).
pub(super) fn spectrum_image(c: &Image, viewing: &metric::Viewing) -> anyhow::Result<Image> {
    let plan = SignalPlan::for_viewings(c.width(), c.height(), [viewing])?;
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
    if a.view >= facetlod_bake::camera::view_directions().len() {
        anyhow::bail!("--view {} is outside 0..=23", a.view);
    }
    if !(a.distance.is_finite() && a.distance > 1.0) {
        anyhow::bail!("--distance {} must be > 1 bounding radius", a.distance);
    }
    crate::check::positive("--light", a.light)?;
    crate::check::positive("--observer", a.observer)?;
    let file = match &a.config {
        Some(p) => RawConfig::from_file(p)?,
        None => RawConfig::default(),
    };
    let flags = RawConfig {
        render: a.render.clone(),
        metric: a.metric.clone(),
        ..RawConfig::default()
    };
    let s = file.overlay(&flags)?.resolve()?;
    let models = load_models(&a.model, &a.lod, a.reference.as_deref(), &a.load.options()?)?;
    let (reference, lod) = (&models.reference, &models.lod);
    // Rendered, refined (the bake's points for this view and distance) and scored as the bake
    // does, for this one viewing condition, so the pictures show what the table measured.
    let viewing = s.viewing(a.light, a.observer);
    let name = a.model.display().to_string();
    let scored = Scorer::pair(&name, reference, &models.lod_label, lod, &s)?.score(
        a.view,
        a.distance,
        std::slice::from_ref(&viewing),
        true,
    )?;
    let cam = scored.camera;
    let maps = scored.maps.expect("scored with maps");
    let r_ref = maps.reference;
    let lod_maps = maps.lods.into_iter().next().expect("one LOD");
    let (r_lod, c) = (lod_maps.render, lod_maps.signal);
    let ev = lod_maps
        .cells
        .into_iter()
        .next()
        .expect("one viewing condition");
    std::fs::create_dir_all(&a.out_dir).map_err(|e| {
        anyhow::anyhow!("{}: cannot create the directory: {e}", a.out_dir.display())
    })?;
    let dir = &a.out_dir;
    let mut written = Vec::new();
    let vmax = r_ref
        .value
        .data()
        .iter()
        .chain(r_lod.value.data())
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
        s.aggregator.as_str()
    );
    outln!("  wrote {} files to {}", written.len(), dir.display());
    Ok(())
}
