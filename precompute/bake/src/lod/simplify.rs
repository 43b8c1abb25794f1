//! Generated LODs (SPEC §1 (d)): LOD 0 simplified with meshoptimizer at given triangle
//! ratios, material by material.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{invalid, LodChain, LodError, LodOrigin};
use crate::scene::normals::angle_weighted_normals;
use crate::scene::{self, LoadOptions, Model};

/// meshoptimizer settings for generated LODs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimplifyOptions {
    /// Keep the mesh's open borders fixed (meshopt `LockBorder`). Default false: borders may
    /// slide along themselves (meshopt never moves a border vertex off the border).
    pub lock_border: bool,
    /// Allow collapses across UV seams (meshopt `Permissive`). Default false: seams (vertices
    /// duplicated with different attributes) stay watertight and only collapse along the seam.
    pub permissive: bool,
    /// Largest relative error meshopt may introduce (fraction of the mesh extent); default 1.0,
    /// i.e. no limit, so that the triangle ratio decides.
    pub target_error: f32,
}

impl Default for SimplifyOptions {
    fn default() -> Self {
        Self {
            lock_border: false,
            permissive: false,
            target_error: 1.0,
        }
    }
}

/// One simplified LOD: the model, meshopt's relative error and the same in model units.
pub fn simplify(
    model: &Model,
    ratio: f32,
    options: &SimplifyOptions,
    recompute_normals: bool,
) -> (Model, f32, f32) {
    let positions: Vec<[f32; 3]> = model.positions.iter().map(|p| p.to_array()).collect();
    let mut flags = meshopt::SimplifyOptions::None;
    if options.lock_border {
        flags |= meshopt::SimplifyOptions::LockBorder;
    }
    if options.permissive {
        flags |= meshopt::SimplifyOptions::Permissive;
    }
    // Multi-material models: each material's triangles are simplified on their own with their
    // borders locked, so that the boundaries between materials stay closed (as gltfpack does
    // per primitive).
    let nmat = model.materials.len().max(1);
    let groups: Vec<u32> = if model.triangle_materials.is_empty() || nmat == 1 {
        vec![0]
    } else {
        (0..nmat as u32).collect()
    };
    let mut out = model.clone();
    out.triangles.clear();
    out.triangle_materials.clear();
    let mut max_err = 0.0f32;
    for &g in &groups {
        let indices: Vec<u32> = model
            .triangles
            .iter()
            .enumerate()
            .filter(|(t, _)| groups.len() == 1 || model.triangle_materials.get(*t) == Some(&g))
            .flat_map(|(_, t)| *t)
            .collect();
        if indices.is_empty() {
            continue;
        }
        let n_tri = indices.len() / 3;
        let target = ((ratio as f64 * n_tri as f64).round() as usize).max(1) * 3;
        let gflags = if groups.len() > 1 {
            flags | meshopt::SimplifyOptions::LockBorder
        } else {
            flags
        };
        let mut err = 0.0f32;
        let result = meshopt::simplify_decoder(
            &indices,
            &positions,
            target,
            options.target_error,
            gflags,
            Some(&mut err),
        );
        max_err = max_err.max(err);
        for t in result.chunks_exact(3) {
            out.triangles.push([t[0], t[1], t[2]]);
            if groups.len() > 1 {
                out.triangle_materials.push(g);
            }
        }
    }
    let scale = meshopt::simplify_scale_decoder(&positions);
    if recompute_normals {
        out.normals = angle_weighted_normals(&out.positions, &out.triangles);
    }
    out.compact();
    out.name = format!("{} simplified to {ratio}", model.name);
    (out, max_err, max_err * scale)
}

impl LodChain {
    /// (d) LOD 0 from `file`, then one meshopt-simplified LOD per ratio (fraction of LOD 0's
    /// triangles, each in (0, 1]).
    pub fn simplified(
        file: &Path,
        ratios: &[f32],
        options: &SimplifyOptions,
        reference: Option<&Path>,
        load: &LoadOptions,
    ) -> Result<Self, LodError> {
        let loaded = scene::load_with(file, load)?;
        let computed = loaded.stats.file_normals == 0;
        let mut warnings = loaded.warnings;
        let (r, ro) = Self::load_reference(reference, load, &mut warnings)?;
        let mut chain = Self::generate_inner(
            r,
            ro,
            loaded.model,
            LodOrigin::File {
                path: file.to_path_buf(),
            },
            ratios,
            options,
            computed,
        )?;
        warnings.append(&mut chain.warnings);
        chain.warnings = warnings;
        Ok(chain)
    }

    /// (d) from a model in memory: `lod0` followed by one simplified LOD per ratio. LOD 0's
    /// normals are kept (a `Model`'s normals count as given).
    pub fn generate(
        reference: Option<Model>,
        lod0: Model,
        ratios: &[f32],
        options: &SimplifyOptions,
    ) -> Result<Self, LodError> {
        Self::generate_inner(
            reference,
            None,
            lod0,
            LodOrigin::Given,
            ratios,
            options,
            false,
        )
    }

    fn generate_inner(
        reference: Option<Model>,
        reference_origin: Option<LodOrigin>,
        lod0: Model,
        lod0_origin: LodOrigin,
        ratios: &[f32],
        options: &SimplifyOptions,
        lod0_normals_computed: bool,
    ) -> Result<Self, LodError> {
        if let Some(r) = ratios
            .iter()
            .find(|r| r.is_nan() || **r <= 0.0 || **r > 1.0)
        {
            return Err(invalid(
                format!("simplification of {:?}", lod0.name),
                format!("triangle ratio {r} is not in (0, 1]"),
            ));
        }
        if options.target_error.is_nan() || options.target_error <= 0.0 {
            return Err(invalid(
                format!("simplification of {:?}", lod0.name),
                format!("target_error {} must be positive", options.target_error),
            ));
        }
        lod0.check()
            .map_err(|e| invalid(format!("model {:?}", lod0.name), e.to_string()))?;
        // A generated LOD has LOD 0's attributes: normals from the file are kept at the
        // surviving vertices, computed ones (SPEC §1) are computed again on the new geometry.
        let recompute = lod0_normals_computed;
        let mut warnings = Vec::new();
        let mut lods = vec![lod0];
        let mut origins = vec![lod0_origin];
        for &ratio in ratios {
            let (m, rel, abs) = simplify(&lods[0], ratio, options, recompute);
            let target = ((ratio as f64 * lods[0].triangle_count() as f64).round() as usize).max(1);
            if m.triangle_count() as f64 > 1.5 * target as f64 {
                warnings.push(format!(
                    "simplifying {:?} to {ratio}: meshopt stopped at {} triangles for a target of \
                     {target} (UV seams, borders or the error limit hold it)",
                    lods[0].name,
                    m.triangle_count()
                ));
            }
            lods.push(m);
            origins.push(LodOrigin::Generated {
                ratio,
                target_triangles: target,
                relative_error: rel,
                absolute_error: abs,
            });
        }
        Self::assemble(reference, reference_origin, lods, origins, warnings)
    }
}
