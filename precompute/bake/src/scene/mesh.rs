//! Mesh primitives (glTF 2.0 §3.7.2 "Meshes"): topology (triangles, strips and fans; points and
//! lines skipped), `POSITION`, `NORMAL` and the base colour texture's `TEXCOORD_n`, appended
//! to the model under the node's transform.

use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::json;
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

use super::graph::Builder;
use super::material::{UvTransform, KHR_TEXTURE_TRANSFORM};
use super::SceneError;

/// Where a primitive's texture coordinates come from: its material, the material's base colour
/// texture, the `TEXCOORD_n` set read and its `KHR_texture_transform` (after the fallback).
struct UvSource<'a> {
    material_index: Option<usize>,
    tex_info: Option<&'a json::texture::Info>,
    uv_set: u32,
    info_set: u32,
    transform: Option<UvTransform>,
}

impl<'a> Builder<'a> {
    pub(super) fn primitive(
        &mut self,
        prim: &json::mesh::Primitive,
        part: &str,
        world: Mat4,
        normal_matrix: Mat3,
        flip: bool,
    ) -> Result<(), SceneError> {
        let doc = self.doc;
        let Some(mode) = self.triangle_mode(prim, part) else {
            return Ok(());
        };
        let Some(pos_acc) = prim.attributes.get(&Checked::Valid(Semantic::Positions)) else {
            self.stats.skipped_primitives += 1;
            self.warn(format!("{part}: no POSITION attribute; skipped"));
            return Ok(());
        };
        if prim.targets.as_ref().is_some_and(|t| !t.is_empty()) {
            self.warn(format!("{part}: morph targets ignored (base mesh drawn)"));
        }
        let positions =
            doc.read_vec::<3>(pos_acc.value(), &format!("{part} attribute POSITION"))?;
        let nv = positions.len();
        let indices = self.indices(prim, part, nv)?;
        let tris = self.triangles(mode, &indices, part);
        if tris.is_empty() {
            self.stats.skipped_primitives += 1;
            self.warn(format!("{part}: no triangles (empty primitive)"));
            return Ok(());
        }
        self.check_positions(&tris, &positions, part)?;
        let source = self.uv_source(prim, part)?;
        let uvs = self.uvs(prim, part, nv, &source)?;
        let normals = self.normals(prim, part, nv)?;
        let mat = self.material(source.material_index, uvs.is_some());
        let base = self.model.positions.len() as u32;
        self.append_vertices(
            &positions,
            normals.as_deref(),
            uvs.as_deref(),
            part,
            (world, normal_matrix),
        );
        self.any_uv |= uvs.is_some();
        self.append_triangles(tris, base, mat, flip);
        self.stats.primitives += 1;
        Ok(())
    }

    /// The primitive's mode where it draws triangles; `None` (counted, with a warning) for an
    /// invalid mode or points and lines.
    fn triangle_mode(&mut self, prim: &json::mesh::Primitive, part: &str) -> Option<Mode> {
        let mode = match prim.mode {
            Checked::Valid(m) => m,
            Checked::Invalid => {
                self.stats.skipped_primitives += 1;
                self.warn(format!("{part}: invalid mode; skipped"));
                return None;
            }
        };
        if matches!(
            mode,
            Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
        ) {
            self.stats.skipped_primitives += 1;
            self.warn(format!(
                "{part}: {mode:?} skipped (triangles only, SPEC §1)"
            ));
            return None;
        }
        Some(mode)
    }

    /// The primitive's indices (checked against its `nv` vertices), or `0 .. nv` without.
    fn indices(
        &self,
        prim: &json::mesh::Primitive,
        part: &str,
        nv: usize,
    ) -> Result<Vec<u32>, SceneError> {
        let doc = self.doc;
        Ok(match prim.indices {
            Some(i) => {
                let idx = doc.read_indices(i.value(), &format!("{part} indices"))?;
                if let Some((k, &bad)) = idx.iter().enumerate().find(|(_, v)| **v as usize >= nv) {
                    return Err(doc.invalid(
                        format!("{part} indices"),
                        format!("index {k} is {bad}, past the {nv} vertices"),
                    ));
                }
                idx
            }
            None => (0..nv as u32).collect(),
        })
    }

    /// The triangles of a triangle `mode` over `indices`.
    fn triangles(&mut self, mode: Mode, indices: &[u32], part: &str) -> Vec<[u32; 3]> {
        let mut tris: Vec<[u32; 3]> = Vec::new();
        match mode {
            Mode::Triangles => {
                if !indices.len().is_multiple_of(3) {
                    self.warn(format!(
                        "{part}: {} indices is not a multiple of 3; the last {} ignored",
                        indices.len(),
                        indices.len() % 3
                    ));
                }
                tris.extend(indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
            }
            // glTF 2.0 §3.7.2.1: strip triangle i is (i, i+1, i+2), with the first two swapped
            // for odd i to keep the winding; fan triangle i is (0, i+1, i+2).
            Mode::TriangleStrip => {
                for i in 0..indices.len().saturating_sub(2) {
                    let (a, b, c) = (indices[i], indices[i + 1], indices[i + 2]);
                    tris.push(if i % 2 == 0 { [a, b, c] } else { [b, a, c] });
                }
            }
            Mode::TriangleFan => {
                for i in 1..indices.len().saturating_sub(1) {
                    tris.push([indices[0], indices[i], indices[i + 1]]);
                }
            }
            _ => unreachable!("non-triangle modes returned above"),
        }
        tris
    }

    /// NaN or infinite positions used by a triangle make the file unusable for the metric.
    fn check_positions(
        &self,
        tris: &[[u32; 3]],
        positions: &[[f32; 3]],
        part: &str,
    ) -> Result<(), SceneError> {
        for t in tris {
            for &v in t {
                if positions[v as usize].iter().any(|c| !c.is_finite()) {
                    return Err(self.doc.invalid(
                        format!("{part} attribute POSITION"),
                        format!("vertex {v} is not finite: {:?}", positions[v as usize]),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The primitive's material and the texture-coordinate set its base colour texture reads.
    fn uv_source(
        &mut self,
        prim: &json::mesh::Primitive,
        part: &str,
    ) -> Result<UvSource<'a>, SceneError> {
        let doc = self.doc;
        let material_index = prim.material.map(|m| m.value());
        let gm = match material_index {
            Some(m) => Some(doc.root.materials.get(m).ok_or_else(|| {
                doc.invalid(part.to_owned(), format!("material {m} out of range"))
            })?),
            None => None,
        };
        let tex_info = gm.and_then(|m| m.pbr_metallic_roughness.base_color_texture.as_ref());
        // KHR_texture_transform on the base colour texture. Each primitive appends its own
        // vertices (never shared with another primitive), so transforming this primitive's UVs
        // by its material's (affine) transform is exact.
        let mut transform = match (gm, tex_info) {
            (Some(m), Some(info)) => UvTransform::from_texture_info(info).map_err(|reason| {
                let mut material = format!("material {}", material_index.unwrap_or(0));
                if let Some(n) = &m.name {
                    material.push_str(&format!(" ({n:?})"));
                }
                doc.invalid(
                    format!("{material} baseColorTexture {KHR_TEXTURE_TRANSFORM}"),
                    reason.to_string(),
                )
            })?,
            _ => None,
        };
        let has_set = |set: u32| {
            prim.attributes
                .contains_key(&Checked::Valid(Semantic::TexCoords(set)))
        };
        let info_set = tex_info.map_or(0, |t| t.tex_coord);
        let mut uv_set = transform.and_then(|t| t.tex_coord).unwrap_or(info_set);
        if uv_set != info_set && !has_set(uv_set) && has_set(info_set) {
            // The README's fallback scheme: the textureInfo's own set holds the coordinates
            // with the transform already applied, for readers without the extension.
            self.warn(format!(
                "{part}: {KHR_TEXTURE_TRANSFORM} texCoord {uv_set} names TEXCOORD_{uv_set}, \
                 which the primitive lacks; reading the textureInfo's TEXCOORD_{info_set} \
                 untransformed"
            ));
            uv_set = info_set;
            transform = None;
        }
        Ok(UvSource {
            material_index,
            tex_info,
            uv_set,
            info_set,
            transform,
        })
    }

    /// The primitive's texture coordinates of `source` (one per vertex), transformed.
    fn uvs(
        &mut self,
        prim: &json::mesh::Primitive,
        part: &str,
        nv: usize,
        source: &UvSource<'_>,
    ) -> Result<Option<Vec<Vec2>>, SceneError> {
        let doc = self.doc;
        let UvSource {
            material_index,
            tex_info,
            uv_set,
            info_set,
            transform,
        } = *source;
        let uvs: Option<Vec<[f32; 2]>> = match prim
            .attributes
            .get(&Checked::Valid(Semantic::TexCoords(uv_set)))
        {
            Some(a) => {
                Some(doc.read_vec::<2>(a.value(), &format!("{part} attribute TEXCOORD_{uv_set}"))?)
            }
            None => None,
        };
        let uvs = match uvs {
            Some(u) if u.len() != nv => {
                return Err(doc.invalid(
                    format!("{part} attribute TEXCOORD_{uv_set}"),
                    format!("{} elements for {nv} positions", u.len()),
                ))
            }
            u => u,
        };
        if tex_info.is_some() && uvs.is_none() {
            let why = if uv_set != info_set {
                format!(" (named by {KHR_TEXTURE_TRANSFORM} texCoord)")
            } else {
                String::new()
            };
            self.warn(format!(
                "{part}: material has a base colour texture but no TEXCOORD_{uv_set}{why}; \
                 texture ignored"
            ));
        }
        // The transformed coordinates (identity without the extension).
        Ok(match (uvs, transform) {
            (Some(u), Some(t)) => {
                let out: Vec<Vec2> = u.iter().map(|&x| t.apply(x)).collect();
                if let Some(k) =
                    (0..nv).find(|&k| !out[k].is_finite() && u[k].iter().all(|c| c.is_finite()))
                {
                    return Err(doc.invalid(
                        format!("{part} attribute TEXCOORD_{uv_set}"),
                        format!(
                            "{KHR_TEXTURE_TRANSFORM} of material {} maps vertex {k} {:?} to \
                             the non-finite {:?}",
                            material_index.unwrap_or(0),
                            u[k],
                            out[k]
                        ),
                    ));
                }
                Some(out)
            }
            (Some(u), None) => Some(u.into_iter().map(Vec2::from).collect()),
            (None, _) => None,
        })
    }

    /// The primitive's normals (one per vertex), where it has them.
    fn normals(
        &self,
        prim: &json::mesh::Primitive,
        part: &str,
        nv: usize,
    ) -> Result<Option<Vec<[f32; 3]>>, SceneError> {
        let doc = self.doc;
        Ok(
            match prim.attributes.get(&Checked::Valid(Semantic::Normals)) {
                Some(a) => {
                    let n = doc.read_vec::<3>(a.value(), &format!("{part} attribute NORMAL"))?;
                    if n.len() != nv {
                        return Err(doc.invalid(
                            format!("{part} attribute NORMAL"),
                            format!("{} elements for {nv} positions", n.len()),
                        ));
                    }
                    Some(n)
                }
                None => None,
            },
        )
    }

    /// Appends the vertices under the node's `(world, normal_matrix)`: a zero or non-finite
    /// normal is left to be recomputed (with a warning).
    fn append_vertices(
        &mut self,
        positions: &[[f32; 3]],
        normals: Option<&[[f32; 3]]>,
        uvs: Option<&[Vec2]>,
        part: &str,
        (world, normal_matrix): (Mat4, Mat3),
    ) {
        let mut bad_normals = 0usize;
        for v in 0..positions.len() {
            self.model
                .positions
                .push(world.transform_point3(Vec3::from(positions[v])));
            let n = normals
                .map(|n| (normal_matrix * Vec3::from(n[v])).normalize_or_zero())
                .filter(|n| *n != Vec3::ZERO && n.is_finite());
            if normals.is_some() && n.is_none() {
                bad_normals += 1;
            }
            self.has_normal.push(n.is_some());
            self.model.normals.push(n.unwrap_or(Vec3::ZERO));
            match uvs {
                Some(u) => self.model.uvs.push(u[v]),
                None => self.model.uvs.push(Vec2::ZERO),
            }
        }
        if bad_normals > 0 {
            self.warn(format!(
                "{part}: {bad_normals} NORMAL values are zero or not finite; recomputed"
            ));
        }
    }

    /// Appends the triangles of vertices from `base` on with material `mat` (`flip`: reversed
    /// winding), dropping those of zero area.
    fn append_triangles(&mut self, tris: Vec<[u32; 3]>, base: u32, mat: u32, flip: bool) {
        let mut dropped = 0usize;
        for t in tris {
            let [a, b, c] = t.map(|v| self.model.positions[(base + v) as usize]);
            if (b - a).cross(c - a).length_squared() == 0.0 {
                dropped += 1;
                continue;
            }
            let t = if flip { [t[0], t[2], t[1]] } else { t };
            self.model.triangles.push(t.map(|v| base + v));
            self.model.triangle_materials.push(mat);
        }
        self.stats.zero_area_dropped += dropped;
    }
}
