//! `--model FILE [--lod FILE]… [--generate-lods R,…] | --demo`: the LOD chain a table was baked
//! from, given again to `export` (the glTF's meshes, the bounding sphere) and `report` (the "why"
//! pictures), with the bake's `--lod` / `--generate-lods` meaning and its input limits.

use std::path::{Path, PathBuf};

use clap::Args;
use facetlod_bake::bake::{self, Chain, ChainSource, LodSource};
use facetlod_bake::generate::pack::{self, FoundChain};
use facetlod_bake::scene::{file_stem, LoadOptions};

/// The chain options.
#[derive(Clone, Debug, Args)]
pub struct ChainArgs {
    /// LOD 0's model file: its bounding sphere (export) and, with --lod / --generate-lods as
    /// given to the bake or its own *_LODn nodes or MSFT_lod, the chain.
    #[arg(long, value_name = "FILE", conflicts_with = "demo")]
    pub model: Option<PathBuf>,
    /// An LOD file of the model, finest first (as given to the bake).
    #[arg(short, long = "lod", value_name = "FILE", requires = "model")]
    pub lods: Vec<PathBuf>,
    /// The meshoptimizer ratios the table was baked with (as given to the bake).
    #[arg(
        long,
        value_name = "RATIOS",
        value_delimiter = ',',
        conflicts_with = "lods",
        requires = "model"
    )]
    pub generate_lods: Option<Vec<f64>>,
    /// The built-in demo chain (the table from `facetlod bake` with no model).
    #[arg(long)]
    pub demo: bool,
    /// What loading the models may read.
    #[command(flatten)]
    pub load: crate::LoadArgs,
}

impl ChainArgs {
    /// Where the chain comes from; `None` when neither `--model` nor `--demo` was given.
    pub fn source(&self) -> Option<ChainSource> {
        if self.demo {
            return Some(ChainSource::Demo);
        }
        self.model.as_ref().map(|model| ChainSource::Files {
            model: model.clone(),
            lods: match (&self.generate_lods, self.lods.is_empty()) {
                (Some(r), _) => LodSource::Generate(r.clone()),
                (None, false) => LodSource::Files(self.lods.clone()),
                (None, true) => LodSource::Embedded,
            },
            reference: None,
        })
    }

    /// Loads the chain of `table` (a table of `lods` LODs), printing the loader's warnings;
    /// `None` without `--model` or `--demo`. A `--model` without LODs of its own (and no
    /// `--lod` or `--generate-lods`) is the chain the bake generated: `NAME_LOD1.glb` … or
    /// `NAME_lods.glb` beside the table, NAME the table's name; LOD 0 alone for a one-LOD
    /// table.
    pub fn load_for(&self, table: &Path, lods: usize) -> anyhow::Result<Option<Chain>> {
        let Some(source) = self.source() else {
            return Ok(None);
        };
        let load = self.load.options()?;
        let chain = match bake::load_chain(&source, &load) {
            Err(bake::BakeError::NoLods { model }) => generated_chain(&model, table, lods, &load)?,
            other => other?,
        };
        for w in &chain.warnings {
            eprintln!("warning: {w}");
        }
        for n in &chain.notes {
            eprintln!("{n}");
        }
        Ok(Some(chain))
    }
}

/// The chain a bake generated for `model` and wrote beside `table` ([`pack::find_chain`]), or
/// LOD 0 alone when the table has one LOD (no LODs were needed).
fn generated_chain(
    model: &Path,
    table: &Path,
    lods: usize,
    load: &LoadOptions,
) -> anyhow::Result<Chain> {
    if lods == 1 {
        let loaded = facetlod_bake::scene::load_with(model, load)?;
        return Ok(Chain {
            names: vec![file_stem(model)],
            lods: vec![loaded.model],
            reference: None,
            warnings: loaded.warnings,
            notes: Vec::new(),
        });
    }
    let (dir, stem) = bake::generated::beside(table);
    let Some(found) = pack::find_chain(&dir, &stem) else {
        anyhow::bail!(
            "{}: no LODs of its own, and no generated chain beside {} ({} or {}): give the \
             --lod FILE… or --generate-lods RATIOS it was baked with",
            model.display(),
            table.display(),
            pack::lod_path(&dir, &stem, 1).display(),
            pack::packed_path(&dir, &stem).display()
        );
    };
    let source = match &found {
        FoundChain::Files(files) => ChainSource::Files {
            model: model.to_path_buf(),
            lods: LodSource::Files(files.iter().take(lods.saturating_sub(1)).cloned().collect()),
            reference: None,
        },
        FoundChain::Packed(file) => ChainSource::Files {
            model: file.clone(),
            lods: LodSource::Embedded,
            reference: None,
        },
    };
    let list = match &found {
        FoundChain::Files(files) => files
            .iter()
            .take(lods.saturating_sub(1))
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        FoundChain::Packed(file) => file.display().to_string(),
    };
    eprintln!(
        "the chain the bake generated for {}: {list}",
        model.display()
    );
    Ok(bake::load_chain(&source, load)?)
}
