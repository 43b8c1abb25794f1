//! `--model FILE [--lod FILE]… [--generate-lods R,…] | --demo`: the LOD chain a table was baked
//! from, given again to `export` (the glTF's meshes, the bounding sphere) and `report` (the "why"
//! pictures), with the bake's `--lod` / `--generate-lods` meaning and its input limits.

use std::path::PathBuf;

use clap::Args;
use facetlod::bake::{self, Chain, ChainSource, LodSource};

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

    /// Loads the chain (printing the loader's warnings); `None` without `--model` or `--demo`.
    pub fn load(&self) -> anyhow::Result<Option<Chain>> {
        let Some(source) = self.source() else {
            return Ok(None);
        };
        let chain = bake::load_chain(&source, &self.load.options()?)?;
        for w in &chain.warnings {
            eprintln!("warning: {w}");
        }
        for n in &chain.notes {
            eprintln!("{n}");
        }
        Ok(Some(chain))
    }
}
