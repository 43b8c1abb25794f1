//! `facetlod export TABLE --format F --threshold T`: a table's switch distances for one viewing
//! condition, in the units and files of Unity, Unreal, Godot, Bevy, three.js and glTF, or as
//! JSON/CSV ([`facetlod_bake::export`]; formulas in `docs/export.md`).

use std::path::{Path, PathBuf};

use clap::Args;
use facetlod_bake::export::{self, ExportSettings, Format, Output, SwitchPlan};
use facetlod_bake::scene::Bounds;

use crate::check;

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod export bunny.facetlod --format unity --threshold 0.25 -o bunny-lods.yaml
  facetlod export bunny.facetlod --format unreal --threshold 0.25 --fov 60 --viewport 1440 -o set_lods.py
  facetlod export bunny.facetlod --format godot --threshold 0.25 --radius 0.8 -o bunny-lods.tscn
  facetlod export bunny.facetlod --format threejs --threshold 0.25 --model bunny.glb --display phone-6
  facetlod export bunny.facetlod --format gltf --threshold 0.25 --model bunny.glb --lod bunny-0.5.glb \\
      --lod bunny-0.1.glb -o bunny-lod.glb
  facetlod export facetlod-demo.facetlod --format json --threshold 0.25 --demo";

/// `facetlod export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The table file.
    pub table: PathBuf,
    /// The engine or file format.
    #[arg(long, short, value_enum)]
    pub format: Format,
    /// Visibility threshold τ: each LOD is used from where its probability is ≤ τ (default 0.25).
    #[arg(long, short, value_name = "T", default_value_t = facetlod_runtime::viewing::DEFAULT_THRESHOLD)]
    pub threshold: f32,
    /// Hysteresis margin in probability units (default 0.05): moving away an LOD is taken at
    /// τ − margin (three.js and Bevy get the band between; formats without a hysteresis that
    /// keeps one LOD drawn, unity/unreal/godot/gltf, refuse an explicit margin > 0).
    #[arg(long, value_name = "M")]
    pub margin: Option<f32>,
    /// The viewing condition, the display and the game camera (default: the table's own pitch,
    /// FOV and viewport).
    #[command(flatten)]
    pub viewing: crate::display::ViewingArgs,
    /// The object's world bounding radius (default: the model's bounding sphere, unscaled).
    #[arg(long, value_name = "R")]
    pub radius: Option<f32>,
    /// The chain (`--model`, `--lod`, `--generate-lods`, `--demo`): the bounding sphere, and
    /// the meshes of --format gltf.
    #[command(flatten)]
    pub chain: crate::chain::ChainArgs,
    /// The output file (extra files of a format go beside it); default: standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// The path of an extra output: `out` with its extension replaced by `suffix` (`a.yaml` +
/// `.meta.yaml` → `a.meta.yaml`).
fn beside(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "export".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}{suffix}"))
}

pub(super) fn run(a: ExportArgs) -> anyhow::Result<()> {
    let format = a.format;
    check::probability("--threshold", a.threshold.into())?;
    if let Some(m) = a.margin {
        check::probability("--margin", m.into())?;
        if m > 0.0 && !format.has_hysteresis() {
            anyhow::bail!(
                "--margin {m}: {} cannot express a hysteresis band while drawing exactly one LOD \
                 (docs/export.md); leave out --margin (each LOD then switches at the threshold)",
                format.engine()
            );
        }
    }
    if let Some(r) = a.radius {
        check::positive("--radius", r.into())?;
    }
    let bytes = super::read_table_file(&a.table)?;
    let selector = super::open_selector(&bytes, &a.table)?;
    let v = a.viewing.resolve(&selector)?;
    // The chain (for glTF) or LOD 0 alone (for its bounding sphere).
    let chain = if format == Format::Gltf || a.chain.demo {
        let chain = a
            .chain
            .load_for(&a.table, selector.table().lod_count())?
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "--format gltf writes the LOD chain: give the models it was baked from \
                 (--model FILE with --lod FILE.. or --generate-lods), or --demo"
                )
            })?;
        Some(chain)
    } else {
        None
    };
    let bounds = match (&chain, &a.chain.model) {
        (Some(c), _) => c.reference().map(Bounds::of_model),
        (None, Some(model)) => {
            let loaded = facetlod_bake::scene::load_with(model, &a.chain.load.options()?)?;
            for w in &loaded.warnings {
                eprintln!("warning: {w}");
            }
            Some(Bounds::of_model(&loaded.model))
        }
        (None, None) => None,
    };
    let settings = ExportSettings {
        light: v.light,
        observer: v.table_observer,
        threshold: a.threshold,
        // Formats without hysteresis switch at τ: their files say margin 0.
        margin: a.margin.unwrap_or(if format.has_hysteresis() {
            export::DEFAULT_MARGIN
        } else {
            0.0
        }),
        // As given (the files say when the table's camera is used); the same camera as `v`'s.
        fov_y_deg: a.viewing.fov,
        viewport_height_px: a.viewing.viewport_px(),
        radius: a.radius.or(bounds.map(|b| b.radius)),
        center: bounds.map_or([0.0; 3], |b| b.center.to_array()),
    };
    let plan = SwitchPlan::new(&selector, &settings)?;
    let name = a
        .chain
        .model
        .as_deref()
        .unwrap_or(&a.table)
        .file_stem()
        .map_or_else(|| "object".into(), |s| s.to_string_lossy().into_owned());
    let name = if a.chain.demo {
        "facetlod-demo".to_string()
    } else {
        name
    };
    let outputs = match (&chain, format) {
        (Some(c), Format::Gltf) => vec![Output {
            suffix: "",
            bytes: export::gltf::write(&plan, &name, &c.lods)?,
        }],
        _ => {
            let file = a.output.as_deref().and_then(Path::file_name);
            let file = file.map(|f| f.to_string_lossy().into_owned());
            export::render_file(format, &plan, &name, file.as_deref())?
        }
    };
    for note in plan.notes(format) {
        eprintln!("note: {note}");
    }
    match &a.output {
        None => {
            if format == Format::Gltf {
                anyhow::bail!("--format gltf writes a binary GLB: give -o FILE.glb");
            }
            for o in &outputs {
                if o.suffix.is_empty() {
                    out!("{}", o.text());
                } else {
                    eprintln!(
                        "note: the {} file of this format is written with -o FILE",
                        o.suffix
                    );
                }
            }
        }
        Some(path) => {
            let mut inputs = vec![a.table.clone()];
            inputs.extend(a.chain.model.iter().cloned());
            inputs.extend(a.chain.lods.iter().cloned());
            for o in &outputs {
                let target = if o.suffix.is_empty() {
                    path.clone()
                } else {
                    beside(path, o.suffix)
                };
                if let Some(i) = inputs
                    .iter()
                    .find(|i| facetlod_bake::write::same_file(i, &target))
                {
                    anyhow::bail!(
                        "{}: the output would replace the input {}; choose another -o",
                        target.display(),
                        i.display()
                    );
                }
                facetlod_bake::write::write_atomic(&target, &o.bytes)?;
                eprintln!("wrote {}", target.display());
            }
        }
    }
    Ok(())
}
