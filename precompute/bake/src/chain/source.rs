//! Loading the LOD chain a bake compares: LOD 0, LODs 1.. (files, generated or embedded) and
//! the optional reference, through [`crate::scene`], [`crate::chain`] and [`crate::procedural`].

use std::path::{Path, PathBuf};

use super::{LodChain, LodError, LodOrigin, SimplifyOptions};
use crate::error::BakeError;
use crate::scene::{file_stem, LoadOptions, Model};

/// What a bake reads: the built-in demo or model files.
#[derive(Clone, Debug, PartialEq)]
pub enum ChainSource {
    /// The built-in procedural demo: the paper's cylinder at several tessellations.
    Demo,
    /// A glTF model (LOD 0) and where its coarser LODs come from.
    Files {
        /// LOD 0.
        model: PathBuf,
        /// LODs 1..
        lods: LodSource,
        /// A separate reference ("gold standard"); LOD 0 is the reference without one.
        reference: Option<PathBuf>,
    },
}

/// Where LODs 1.. come from (SPEC §1).
#[derive(Clone, Debug, PartialEq)]
pub enum LodSource {
    /// Separate files, finest first.
    Files(Vec<PathBuf>),
    /// meshoptimizer simplification of LOD 0 at these triangle ratios.
    Generate(Vec<f64>),
    /// Inside the model file: `*_LODn` nodes or `MSFT_lod`.
    Embedded,
}

/// A loaded LOD chain: the models to compare and the reference they are compared against.
pub struct Chain {
    /// LOD names (file stems, node names or generator descriptions), finest first.
    pub names: Vec<String>,
    /// The LODs, finest first.
    pub lods: Vec<Model>,
    /// A separate reference; `None` means LOD 0 is the reference.
    pub reference: Option<Model>,
    /// Loader and LOD-builder warnings.
    pub warnings: Vec<String>,
    /// Informational messages: the generated LODs' statistics.
    pub notes: Vec<String>,
}

impl Chain {
    /// The reference model.
    pub fn reference(&self) -> Option<&Model> {
        self.reference.as_ref().or(self.lods.first())
    }
}

/// The built-in demo's segment counts: the reference (LOD 0) and four coarser tessellations.
pub const DEMO_SEGMENTS: [u32; 5] = [256, 64, 48, 40, 32];

fn origin_name(origin: &LodOrigin, fallback: &str, lod0_stem: &str) -> String {
    match origin {
        LodOrigin::File { path } => file_stem(path),
        LodOrigin::NamedNodes { path, level, .. } => format!("{}_LOD{level}", file_stem(path)),
        LodOrigin::MsftLod { path, level } => format!("{} MSFT_lod {level}", file_stem(path)),
        LodOrigin::Generated { ratio, .. } => format!("{lod0_stem} meshopt {ratio}"),
        LodOrigin::Given => fallback.to_string(),
    }
}

fn from_lod_chain(c: LodChain, model: &Path) -> Chain {
    let lod0_stem = file_stem(model);
    let warnings = c.warnings;
    let mut notes = Vec::new();
    let names: Vec<String> = c
        .lods
        .iter()
        .zip(&c.info)
        .map(|(m, info)| origin_name(&info.origin, &m.name, &lod0_stem))
        .collect();
    for (name, info) in names.iter().zip(&c.info) {
        if let LodOrigin::Generated {
            ratio,
            target_triangles,
            relative_error,
            absolute_error,
        } = info.origin
        {
            notes.push(format!(
                "generated {name}: {} triangles (target {target_triangles} = {ratio} × LOD 0), \
                 meshopt error {relative_error:.2e} of the extent ({absolute_error:.3e} model units)",
                info.triangles
            ));
        }
    }
    Chain {
        names,
        lods: c.lods,
        reference: (!c.reference_is_lod0).then_some(c.reference),
        warnings,
        notes,
    }
}

/// Loads a chain: LOD 0, LODs 1.. (files, generated or embedded) and the optional reference,
/// through [`crate::chain::LodChain`] (which also warns about misaligned LOD bounds); `load`:
/// what the loads may read.
pub fn load_chain(source: &ChainSource, load: &LoadOptions) -> Result<Chain, BakeError> {
    match source {
        ChainSource::Demo => {
            let lods = crate::procedural::cylinder_chain(&DEMO_SEGMENTS);
            Ok(Chain {
                names: lods.iter().map(|m| m.name.clone()).collect(),
                lods,
                reference: None,
                warnings: Vec::new(),
                notes: Vec::new(),
            })
        }
        ChainSource::Files {
            model,
            lods,
            reference,
        } => {
            // Counted before anything is loaded (a list of 100 LOD files is refused at once).
            let count = 1 + match lods {
                LodSource::Files(f) => f.len(),
                LodSource::Generate(r) => r.len(),
                LodSource::Embedded => 0,
            };
            if count > facetlod_tables::MAX_LODS {
                return Err(BakeError::TooManyLods {
                    name: file_stem(model),
                    count,
                    max: facetlod_tables::MAX_LODS,
                });
            }
            let reference = reference.as_deref();
            let mut same = Vec::new();
            let chain = match lods {
                LodSource::Files(files) => {
                    for (i, f) in files.iter().enumerate() {
                        if crate::scene::uri::same_file(f, model) {
                            same.push(format!(
                                "LOD {} ({}) is the same file as LOD 0 ({}): its faceting is 0 \
                                 everywhere",
                                i + 1,
                                f.display(),
                                model.display()
                            ));
                        }
                    }
                    let mut all = vec![model.clone()];
                    all.extend(files.iter().cloned());
                    LodChain::from_files(&all, reference, load)?
                }
                LodSource::Generate(ratios) => {
                    let ratios: Vec<f32> = ratios.iter().map(|&r| r as f32).collect();
                    LodChain::simplified(
                        model,
                        &ratios,
                        &SimplifyOptions::default(),
                        reference,
                        load,
                    )?
                }
                LodSource::Embedded => {
                    // `*_LODn` nodes first, then `MSFT_lod`; a file with neither is one model.
                    match LodChain::from_named_nodes(model, reference, load) {
                        Ok(c) if c.len() >= 2 => c,
                        Err(e @ LodError::Scene(_)) => return Err(e.into()),
                        _ => match LodChain::from_msft_lod(model, reference, load) {
                            Ok(c) if c.len() >= 2 => c,
                            Err(e @ LodError::Scene(_)) => return Err(e.into()),
                            // Neither: one model (an error below unless a reference is given).
                            _ => LodChain::from_files(&[model], reference, load)?,
                        },
                    }
                }
            };
            let mut chain = from_lod_chain(chain, model);
            chain.warnings.extend(same);
            if chain.lods.len() < 2 && chain.reference.is_none() {
                return Err(BakeError::NoLods {
                    model: model.clone(),
                });
            }
            Ok(chain)
        }
    }
}
