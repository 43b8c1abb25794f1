//! Generated LODs (SPEC §1 (d)): LOD 0 simplified with meshoptimizer (Garland & Heckbert 1997,
//! "Surface Simplification Using Quadric Error Metrics", as meshoptimizer implements it) at given
//! triangle ratios, material by material.
//!
//! meshoptimizer keeps attribute seams (vertices duplicated at one position with different
//! normals or UVs) watertight by collapsing only along them. On a flat-shaded low-poly model or
//! one whose every vertex sits on a UV seam nothing can move, and the "simplified" LOD is LOD 0
//! again. So [`simplify_to`] climbs a ladder and stops at the first rung that reaches the target
//! (within [`TARGET_MISS`]): (1) the seam-preserving simplifier; (2) the same with meshopt's
//! `Permissive` flag, which lets collapses cross seams (the kept corner keeps its own normal and
//! UV); (3) meshopt's sloppy simplifier (vertex clustering, always reaches the target, ignores
//! topology). A flat-shaded model (every corner's normal its face's) stays flat-shaded: after rung 2 or
//! 3 each triangle gets its own corners with its face normal.

use std::path::Path;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::{invalid, LodChain, LodError, LodOrigin};
use crate::scene::normals::angle_weighted_normals;
use crate::scene::{self, LoadOptions, Model};

/// The simplifier of generated LODs, as a table's provenance records it: the `meshopt` crate
/// (Rust bindings of meshoptimizer) at the version `Cargo.lock` pins (a test keeps them equal).
pub const SIMPLIFIER: &str = "meshoptimizer (meshopt crate 0.7.0)";

/// A simplification "reaches" its target when it has at most this many times the target's
/// triangles. Past it the next rung of the ladder is tried, and a chain warns about it.
pub const TARGET_MISS: f64 = 1.1;

/// Which rung of the simplification ladder produced an LOD.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// meshopt's seam-preserving quadric simplifier.
    Regular,
    /// The same, allowed to collapse across attribute seams (`Permissive`).
    Permissive,
    /// meshopt's sloppy (clustering) simplifier.
    Sloppy,
}

impl Method {
    /// The name in messages and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Regular => "meshopt",
            Method::Permissive => "meshopt permissive",
            Method::Sloppy => "meshopt sloppy",
        }
    }
}

/// One simplified LOD.
#[derive(Clone, Debug)]
pub struct Simplified {
    /// The model.
    pub model: Model,
    /// meshopt's resulting error, relative to the mesh extent.
    pub relative_error: f32,
    /// The same in model units.
    pub absolute_error: f32,
    /// The rung of the ladder that produced it.
    pub method: Method,
    /// The requested triangle count.
    pub target_triangles: usize,
}

impl Simplified {
    /// Whether the result has at most [`TARGET_MISS`] × the target's triangles.
    pub fn reached(&self) -> bool {
        self.model.triangle_count() as f64 <= TARGET_MISS * self.target_triangles as f64
    }
}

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

/// One simplified LOD at `ratio` (a fraction of `model`'s triangles), by the ladder of
/// [`simplify_to`].
pub fn simplify(
    model: &Model,
    ratio: f32,
    options: &SimplifyOptions,
    recompute_normals: bool,
) -> Simplified {
    let target = ((ratio as f64 * model.triangle_count() as f64).round() as usize).max(1);
    ladder(
        model,
        f64::from(ratio),
        target,
        options,
        recompute_normals,
        &format!("{} simplified to {ratio}", model.name),
    )
}

/// One simplified LOD of about `target` triangles: the first rung of the ladder (seam-preserving,
/// permissive, sloppy; see the module docs) that reaches it within [`TARGET_MISS`], else the
/// rung with the fewest triangles. Each material is simplified on its own, its borders locked.
/// `recompute_normals`: the normals were computed (SPEC §1), so compute them again on the new
/// geometry; otherwise the surviving vertices keep theirs.
pub fn simplify_to(
    model: &Model,
    target: usize,
    options: &SimplifyOptions,
    recompute_normals: bool,
) -> Simplified {
    let total = model.triangle_count().max(1);
    let target = target.clamp(1, total);
    let ratio = target as f64 / total as f64;
    ladder(
        model,
        ratio,
        target,
        options,
        recompute_normals,
        &format!("{} simplified to {target} triangles", model.name),
    )
}

fn ladder(
    model: &Model,
    ratio: f64,
    target: usize,
    options: &SimplifyOptions,
    recompute_normals: bool,
    name: &str,
) -> Simplified {
    let positions: Vec<[f32; 3]> = model.positions.iter().map(|p| p.to_array()).collect();
    let reached = |t: &Triangles| t.triangles.len() as f64 <= TARGET_MISS * target as f64;
    let mut best = run(model, &positions, ratio, options, Method::Regular);
    if !reached(&best) && !options.permissive {
        let p = run(model, &positions, ratio, options, Method::Permissive);
        if p.triangles.len() < best.triangles.len() {
            best = p;
        }
    }
    if !reached(&best) {
        let s = run(model, &positions, ratio, options, Method::Sloppy);
        if !s.triangles.is_empty() && s.triangles.len() < best.triangles.len() {
            best = s;
        }
    }
    let mut out = model.clone();
    let method = best.method;
    out.triangles = best.triangles;
    out.triangle_materials = best.materials;
    if method != Method::Regular && is_faceted(model) {
        facet(&mut out);
    } else if recompute_normals {
        out.normals = angle_weighted_normals(&out.positions, &out.triangles);
    }
    out.compact();
    out.name = name.to_owned();
    let scale = meshopt::simplify_scale_decoder(&positions);
    Simplified {
        model: out,
        relative_error: best.error,
        absolute_error: best.error * scale,
        method,
        target_triangles: target,
    }
}

/// The triangles of one rung.
struct Triangles {
    triangles: Vec<[u32; 3]>,
    materials: Vec<u32>,
    error: f32,
    method: Method,
}

/// One rung of the ladder on every material group.
fn run(
    model: &Model,
    positions: &[[f32; 3]],
    ratio: f64,
    options: &SimplifyOptions,
    method: Method,
) -> Triangles {
    let mut flags = meshopt::SimplifyOptions::None;
    if options.lock_border {
        flags |= meshopt::SimplifyOptions::LockBorder;
    }
    if options.permissive || method == Method::Permissive {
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
    let mut out = Triangles {
        triangles: Vec::new(),
        materials: Vec::new(),
        error: 0.0,
        method,
    };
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
        let target = ((ratio * n_tri as f64).round() as usize).max(1) * 3;
        let gflags = if groups.len() > 1 {
            flags | meshopt::SimplifyOptions::LockBorder
        } else {
            flags
        };
        let mut err = 0.0f32;
        let result = match method {
            Method::Regular | Method::Permissive => meshopt::simplify_decoder(
                &indices,
                positions,
                target,
                options.target_error,
                gflags,
                Some(&mut err),
            ),
            Method::Sloppy => meshopt::simplify_sloppy_decoder(
                &indices,
                positions,
                target,
                options.target_error,
                Some(&mut err),
            ),
        };
        out.error = out.error.max(err);
        for t in result.chunks_exact(3) {
            out.triangles.push([t[0], t[1], t[2]]);
            if groups.len() > 1 {
                out.materials.push(g);
            }
        }
    }
    out
}

/// Whether `model` is flat-shaded ("faceted"): every corner's normal is its triangle's face
/// normal (to within 0.5°, which an exporter's rounding stays under).
fn is_faceted(model: &Model) -> bool {
    const COS_TOLERANCE: f32 = 0.99996; // cos 0.5°
    !model.triangles.is_empty()
        && model.normals.len() == model.positions.len()
        && model.triangles.iter().all(|t| {
            let p = t.map(|v| model.positions[v as usize]);
            let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            face == Vec3::ZERO
                || t.iter()
                    .all(|&v| model.normals[v as usize].dot(face) >= COS_TOLERANCE)
        })
}

/// Gives every triangle its own three corners with its face normal (UVs kept per corner), so
/// that a flat-shaded model stays flat-shaded after collapses moved its corners.
fn facet(model: &mut Model) {
    let n = model.triangles.len() * 3;
    let mut positions = Vec::with_capacity(n);
    let mut normals = Vec::with_capacity(n);
    let mut uvs = Vec::with_capacity(if model.uvs.is_empty() { 0 } else { n });
    let mut triangles = Vec::with_capacity(model.triangles.len());
    for t in &model.triangles {
        let p = t.map(|v| model.positions[v as usize]);
        let face = (p[1] - p[0]).cross(p[2] - p[0]);
        let normal = if face.length_squared() > 0.0 {
            face.normalize()
        } else {
            model.normals.get(t[0] as usize).copied().unwrap_or(Vec3::Z)
        };
        let base = positions.len() as u32;
        for (k, &v) in t.iter().enumerate() {
            positions.push(p[k]);
            normals.push(normal);
            if let Some(uv) = model.uvs.get(v as usize) {
                uvs.push(*uv);
            }
        }
        triangles.push([base, base + 1, base + 2]);
    }
    model.positions = positions;
    model.normals = normals;
    if uvs.len() == n {
        model.uvs = uvs;
    } else {
        model.uvs.clear();
    }
    model.triangles = triangles;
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
            let k = lods.len();
            let sim = simplify(&lods[0], ratio, options, recompute);
            let target = sim.target_triangles;
            let got = sim.model.triangle_count();
            let lod0 = lods[0].triangle_count().max(1);
            if !sim.reached() {
                warnings.push(format!(
                    "LOD {k} of {:?}: the target was {ratio} × LOD 0 = {target} triangles, but \
                     {} reached only {got} ({:.3} of LOD 0): seams, borders or the error limit \
                     hold it",
                    lods[0].name,
                    sim.method.as_str(),
                    got as f64 / lod0 as f64
                ));
            } else if sim.method != Method::Regular {
                warnings.push(format!(
                    "LOD {k} of {:?}: the seam-preserving simplifier could not reach {target} \
                     triangles (every vertex on a seam or hard edge); {} did ({got})",
                    lods[0].name,
                    sim.method.as_str()
                ));
            }
            let previous = lods.last().map_or(0, Model::triangle_count);
            if got >= previous {
                warnings.push(format!(
                    "LOD {k} of {:?} (ratio {ratio}) left out: it has {got} triangles, no fewer \
                     than LOD {} ({previous}); a chain never holds the same LOD twice",
                    lods[0].name,
                    k - 1
                ));
                continue;
            }
            lods.push(sim.model);
            origins.push(LodOrigin::Generated {
                ratio,
                target_triangles: target,
                relative_error: sim.relative_error,
                absolute_error: sim.absolute_error,
            });
        }
        Self::assemble(reference, reference_origin, lods, origins, warnings)
    }
}
