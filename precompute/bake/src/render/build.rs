//! Building a [`Renderer`]: the model's checks, its traceable triangles, the BVH and the
//! per-triangle data in the BVH's leaf order.

use std::time::{Duration, Instant};

use glam::Vec2;
use obvhs::{bvh2::Bvh2, rt_triangle::RtTriangle, triangle::Triangle, BvhBuildParams};

use super::{RenderError, Renderer, ShadeTri};
use crate::scene::{Material, Model, ModelError};

impl Renderer {
    /// Validates the model and builds its BVH (obvhs BVH2, `medium_build`). Zero-area triangles
    /// are dropped and counted ([`Renderer::dropped_triangles`]).
    pub fn new(model: &Model) -> Result<Renderer, RenderError> {
        check_attributes(model)?;
        let materials = checked_materials(model)?;
        let Traceable {
            tris,
            kept,
            dropped,
        } = Traceable::of(model)?;
        let start = Instant::now();
        let bvh = obvhs::bvh2::builder::build_bvh2_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let build_time = start.elapsed();
        let has_uvs = !model.uvs.is_empty();
        let LeafOrder { rt, shade, source } = LeafOrder::of(model, &bvh, &tris, &kept, has_uvs);
        let depth = bvh_depth(&bvh);
        Ok(Renderer {
            bvh,
            rt,
            shade,
            source,
            materials,
            has_uvs,
            depth,
            triangles: tris.len(),
            dropped,
            build_time,
        })
    }
}

/// Checks the model's arrays ([`Model::check`]: lengths, finite positions, vertex and material
/// indices) and that its normals and UVs are finite.
pub(super) fn check_attributes(model: &Model) -> Result<(), RenderError> {
    let bad_model = |source| RenderError::Model {
        model: model.name.clone(),
        source,
    };
    model.check().map_err(bad_model)?;
    let has_uvs = !model.uvs.is_empty();
    let non_finite = |attribute, vertex| bad_model(ModelError::NonFinite { attribute, vertex });
    for (i, n) in model.normals.iter().enumerate() {
        if !n.is_finite() {
            return Err(non_finite("normal", i));
        }
        if has_uvs && !model.uvs[i].is_finite() {
            return Err(non_finite("uv", i));
        }
    }
    Ok(())
}

/// The model's materials (one default material where it has none), each with a texture whose
/// texels match its size and a finite base luminance.
pub(super) fn checked_materials(model: &Model) -> Result<Vec<Material>, RenderError> {
    let materials = if model.materials.is_empty() {
        vec![Material::default()]
    } else {
        model.materials.clone()
    };
    for (k, m) in materials.iter().enumerate() {
        if let Some(t) = &m.texture {
            let expected = t.width as usize * t.height as usize;
            if expected == 0 || t.texels.len() != expected {
                return Err(RenderError::BadTexture {
                    model: model.name.clone(),
                    material: k,
                    width: t.width,
                    height: t.height,
                    len: t.texels.len(),
                });
            }
        }
        if !m.base_luminance.is_finite() {
            return Err(RenderError::NonFiniteLuminance {
                model: model.name.clone(),
                material: k,
            });
        }
    }
    Ok(materials)
}

/// The model's triangles with a non-zero, finite area: what the BVH is built from.
pub(super) struct Traceable {
    /// The triangles, in model order.
    tris: Vec<Triangle>,
    /// `tris[i]` is model triangle `kept[i]`.
    kept: Vec<u32>,
    /// Zero-area (or non-finite) triangles left out.
    dropped: usize,
}

impl Traceable {
    /// The traceable triangles of `model`; an error where there is none.
    fn of(model: &Model) -> Result<Traceable, RenderError> {
        let mut tris = Vec::with_capacity(model.triangles.len());
        let mut kept = Vec::with_capacity(model.triangles.len());
        let mut dropped = 0;
        for (t, idx) in model.triangles.iter().enumerate() {
            let p = idx.map(|i| model.positions[i as usize]);
            let ng = (p[1] - p[0]).cross(p[2] - p[0]);
            if !ng.is_finite() || ng.length_squared() <= 0.0 {
                dropped += 1;
                continue;
            }
            tris.push(Triangle {
                v0: p[0].into(),
                v1: p[1].into(),
                v2: p[2].into(),
            });
            kept.push(t as u32);
        }
        if tris.is_empty() {
            return Err(RenderError::NoTriangles {
                model: model.name.clone(),
                dropped,
            });
        }
        Ok(Traceable {
            tris,
            kept,
            dropped,
        })
    }
}

/// The per-triangle data in BVH leaf order (`bvh.primitive_indices`).
pub(super) struct LeafOrder {
    rt: Vec<RtTriangle>,
    shade: Vec<ShadeTri>,
    source: Vec<u32>,
}

impl LeafOrder {
    /// Reorders `tris` (model triangles `kept`) as the BVH's leaves reference them.
    fn of(model: &Model, bvh: &Bvh2, tris: &[Triangle], kept: &[u32], has_uvs: bool) -> LeafOrder {
        let len = bvh.primitive_indices.len();
        let mut out = LeafOrder {
            rt: Vec::with_capacity(len),
            shade: Vec::with_capacity(len),
            source: Vec::with_capacity(len),
        };
        for &pi in &bvh.primitive_indices {
            let pi = pi as usize;
            let t = kept[pi] as usize;
            out.rt.push(RtTriangle::from(&tris[pi]));
            out.shade.push(ShadeTri::of(model, t, has_uvs));
            out.source.push(t as u32);
        }
        out
    }
}

impl ShadeTri {
    /// The shading data of model triangle `t`.
    fn of(model: &Model, t: usize, has_uvs: bool) -> ShadeTri {
        let idx = model.triangles[t];
        let p = idx.map(|i| model.positions[i as usize]);
        let ng = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let n = idx.map(|i| model.normals[i as usize]);
        let uv = if has_uvs {
            idx.map(|i| model.uvs[i as usize])
        } else {
            [Vec2::ZERO; 3]
        };
        ShadeTri {
            n,
            ng,
            uv,
            material: model.triangle_materials.get(t).copied().unwrap_or(0),
        }
    }
}

/// The number of levels of a BVH2 (1 for a lone root leaf).
pub(super) fn bvh_depth(bvh: &Bvh2) -> usize {
    let mut deepest = 0;
    let mut todo = vec![(0usize, 1usize)];
    while let Some((i, d)) = todo.pop() {
        let Some(node) = bvh.nodes.get(i) else {
            continue;
        };
        deepest = deepest.max(d);
        if node.prim_count == 0 {
            let c = node.first_index as usize;
            todo.push((c, d + 1));
            todo.push((c + 1, d + 1));
        }
    }
    deepest
}
