//! The bake's join of the stages: loading an LOD chain ([`crate::scene`], [`crate::lod`],
//! [`crate::procedural`]) and evaluating the metric of SPEC §2 ([`crate::metric`]) for every
//! (light, observer distance) cell of one (view, camera distance) with one forward FFT per
//! faceting signal.

use std::path::Path;

use super::config::BakeSettings;
use super::{BakeError, Chain, ChainSource, LodSource, DEMO_SEGMENTS};
use crate::render::Render;
use crate::scene::{self, Model};

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

fn load_file(path: &Path, warnings: &mut Vec<String>) -> Result<Model, BakeError> {
    let loaded = scene::load(path).map_err(|e| BakeError::Load(e.to_string()))?;
    warnings.extend(loaded.warnings);
    Ok(loaded.model)
}

/// Loads a chain: LOD 0, LODs 1.. (files, generated or embedded) and the optional reference.
pub fn load_chain(source: &ChainSource) -> Result<Chain, BakeError> {
    match source {
        ChainSource::Demo => {
            let lods = crate::procedural::cylinder_chain(&DEMO_SEGMENTS);
            Ok(Chain {
                names: lods.iter().map(|m| m.name.clone()).collect(),
                lods,
                reference: None,
                warnings: Vec::new(),
            })
        }
        ChainSource::Files {
            model,
            lods,
            reference,
        } => {
            let mut warnings = Vec::new();
            let reference = match reference {
                Some(r) => Some(load_file(r, &mut warnings)?),
                None => None,
            };
            let (names, models) = match lods {
                LodSource::Files(files) => {
                    let mut names = vec![stem(model)];
                    let mut models = vec![load_file(model, &mut warnings)?];
                    for f in files {
                        names.push(stem(f));
                        models.push(load_file(f, &mut warnings)?);
                    }
                    (names, models)
                }
                LodSource::Generate(_) | LodSource::Embedded => {
                    return Err(BakeError::Load(format!(
                        "{}: generated and embedded LODs need the `lod` stage (not available yet)",
                        model.display()
                    )));
                }
            };
            if models.len() < 2 && reference.is_none() {
                return Err(BakeError::Load(format!(
                    "{}: no LODs to compare: give --lod FILE…, --generate-lods RATIOS, or a \
                     model with *_LODn nodes or MSFT_lod",
                    model.display()
                )));
            }
            Ok(Chain {
                names,
                lods: models,
                reference,
                warnings,
            })
        }
    }
}

/// Per-thread scratch buffers of the metric.
#[derive(Default)]
pub struct Scratch {}

/// What the reference's render gives every LOD of one view.
pub struct ReferenceView {}

/// The metric planned for one camera distance: window size, and one CSF filter per
/// (light, observer distance) cell.
pub struct DistancePlan {
    window: usize,
}

impl DistancePlan {
    /// Plans the filters of every (L, d) cell for windows of side `window`.
    pub fn new(_s: &BakeSettings, window: usize) -> Result<Self, String> {
        Ok(Self { window })
    }

    /// Prepares the reference's part of one view.
    pub fn reference(&self, _r: &Render, _scratch: &mut Scratch) -> Result<ReferenceView, String> {
        Ok(ReferenceView {})
    }

    /// Probabilities of one LOD for every (L, d) cell, `out[light · n_obs + obs]`.
    pub fn evaluate(
        &self,
        _reference: &Render,
        _ref_view: &ReferenceView,
        _lod: &Render,
        _scratch: &mut Scratch,
        _out: &mut [f64],
    ) -> Result<(), String> {
        Err(format!(
            "the metric stage is not available yet (window {})",
            self.window
        ))
    }
}
