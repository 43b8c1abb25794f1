//! The scene graph (glTF 2.0 §3.5 "Scenes": the default scene, nodes and their hierarchy, node
//! transforms) walked into one [`Model`]: every mesh instance reachable from the scene, or the
//! nodes a [`Visit`] callback chooses (how `*_LODn` nodes and `MSFT_lod` pick a level).

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Mat3, Mat4, Quat, Vec3};
use gltf::json;

use super::document::Document;
use super::material::LinearImage;
use super::normals::angle_weighted_normals;
use super::{LoadStats, LoadedModel, Model, SceneError};

/// What a traversal does at a node (see [`Document::build`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Visit {
    /// Draw the node's mesh and visit its children.
    Include,
    /// Skip the node and its whole subtree.
    Skip,
    /// Draw this other node (its own local transform, under this node's parent) and its subtree
    /// instead (how `MSFT_lod` substitutes a coarser level).
    Replace(usize),
}

pub(super) struct Builder<'a> {
    pub(super) doc: &'a Document,
    pub(super) model: Model,
    pub(super) has_normal: Vec<bool>,
    pub(super) any_uv: bool,
    pub(super) warnings: Vec<String>,
    pub(super) stats: LoadStats,
    pub(super) materials: HashMap<(Option<usize>, bool), u32>,
    pub(super) images: HashMap<usize, Option<Arc<LinearImage>>>,
    /// The first error that must fail the load but arose where only a warning could be
    /// returned (an image refused by [`super::LoadOptions`]).
    pub(super) error: Option<SceneError>,
}

fn local_transform(node: &json::Node) -> Mat4 {
    if let Some(m) = node.matrix {
        return Mat4::from_cols_array(&m);
    }
    let t = node.translation.map(Vec3::from).unwrap_or(Vec3::ZERO);
    let s = node.scale.map(Vec3::from).unwrap_or(Vec3::ONE);
    let r = node
        .rotation
        .as_ref()
        .map(|q| Quat::from_array(q.0).normalize())
        .unwrap_or(Quat::IDENTITY);
    Mat4::from_scale_rotation_translation(s, r, t)
}

impl Document {
    /// Root nodes of the default scene (or scene 0; without scenes, every node no other node
    /// lists as a child, with a warning).
    pub fn scene_roots(&self, warnings: &mut Vec<String>) -> Result<Vec<usize>, SceneError> {
        let scene = match self.root.scene {
            Some(s) => Some(self.root.scenes.get(s.value()).ok_or_else(|| {
                self.invalid("scene", format!("default scene {} out of range", s.value()))
            })?),
            None => self.root.scenes.first(),
        };
        match scene {
            Some(s) => Ok(s.nodes.iter().map(|n| n.value()).collect()),
            None => {
                let mut is_child = vec![false; self.root.nodes.len()];
                for n in &self.root.nodes {
                    for c in n.children.iter().flatten() {
                        if let Some(x) = is_child.get_mut(c.value()) {
                            *x = true;
                        }
                    }
                }
                warnings.push(format!("{}: no scenes; drawing every root node", self.file));
                Ok((0..self.root.nodes.len())
                    .filter(|&i| !is_child[i])
                    .collect())
            }
        }
    }

    /// Loads the whole default scene (SPEC §1).
    pub fn load_scene(&self) -> Result<LoadedModel, SceneError> {
        self.build(&self.stem.clone(), &mut |_, _| Visit::Include)
    }

    /// Loads the default scene's triangles as one model, asking `visit(node, name)` at every node
    /// what to do (include, skip the subtree, or draw another node instead). The result's model
    /// is named `name`.
    pub fn build(
        &self,
        name: &str,
        visit: &mut dyn FnMut(usize, Option<&str>) -> Visit,
    ) -> Result<LoadedModel, SceneError> {
        let mut warnings = self.warnings.clone();
        let roots = self.scene_roots(&mut warnings)?;
        let mut b = Builder {
            doc: self,
            model: Model {
                name: name.to_owned(),
                ..Model::default()
            },
            has_normal: Vec::new(),
            any_uv: false,
            warnings,
            stats: LoadStats::default(),
            materials: HashMap::new(),
            images: HashMap::new(),
            error: None,
        };
        let mut path = Vec::new();
        for r in roots {
            b.node(r, Mat4::IDENTITY, visit, &mut path, false)?;
        }
        b.finish()
    }
}

impl Builder<'_> {
    pub(super) fn warn(&mut self, msg: String) {
        self.warnings.push(format!("{}: {msg}", self.doc.file));
    }

    fn node(
        &mut self,
        index: usize,
        parent: Mat4,
        visit: &mut dyn FnMut(usize, Option<&str>) -> Visit,
        path: &mut Vec<usize>,
        replaced: bool,
    ) -> Result<(), SceneError> {
        let doc = self.doc;
        let node = doc
            .root
            .nodes
            .get(index)
            .ok_or_else(|| doc.invalid(format!("node {index}"), "node index out of range"))?;
        if path.contains(&index) || path.len() > 1024 {
            return Err(doc.invalid(
                format!("node {index}"),
                "the node hierarchy contains a cycle (or is deeper than 1024)",
            ));
        }
        if !replaced {
            match visit(index, node.name.as_deref()) {
                Visit::Include => {}
                Visit::Skip => return Ok(()),
                Visit::Replace(other) => {
                    path.push(index);
                    let r = self.node(other, parent, visit, path, true);
                    path.pop();
                    return r;
                }
            }
        }
        let local = local_transform(node);
        if !local.is_finite() {
            return Err(doc.invalid(format!("node {index}"), "transform is not finite"));
        }
        let world = parent * local;
        if let Some(mesh) = node.mesh {
            if node.skin.is_some() {
                self.warn(format!("node {index}: skin ignored (bind pose drawn)"));
            }
            self.mesh(mesh.value(), world, index)?;
        }
        path.push(index);
        for c in node.children.iter().flatten() {
            self.node(c.value(), world, visit, path, false)?;
        }
        path.pop();
        Ok(())
    }

    fn mesh(&mut self, index: usize, world: Mat4, node: usize) -> Result<(), SceneError> {
        let doc = self.doc;
        let mesh = doc.root.meshes.get(index).ok_or_else(|| {
            doc.invalid(format!("node {node}"), format!("mesh {index} out of range"))
        })?;
        let mesh_part = match &mesh.name {
            Some(n) => format!("mesh {index} ({n:?})"),
            None => format!("mesh {index}"),
        };
        self.stats.mesh_instances += 1;
        if mesh.primitives.is_empty() {
            self.warn(format!("{mesh_part}: no primitives"));
        }
        let det = world.determinant();
        let m3 = Mat3::from_mat4(world);
        if det == 0.0 || !det.is_finite() {
            self.warn(format!(
                "{mesh_part} at node {node}: singular transform (determinant {det}); skipped"
            ));
            return Ok(());
        }
        let normal_matrix = m3.inverse().transpose();
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let part = format!("{mesh_part} primitive {p}");
            self.primitive(prim, &part, world, normal_matrix, det < 0.0)?;
        }
        Ok(())
    }

    pub(super) fn finish(mut self) -> Result<LoadedModel, SceneError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if self.stats.zero_area_dropped > 0 {
            let n = self.stats.zero_area_dropped;
            self.warn(format!("dropped {n} zero-area triangles"));
        }
        if self.model.triangles.is_empty() {
            return Err(SceneError::NoTriangles {
                file: self.doc.file.clone(),
                detail: format!(
                    " in the scene drawn for {:?} ({} mesh instances, {} primitives skipped)",
                    self.model.name, self.stats.mesh_instances, self.stats.skipped_primitives
                ),
            });
        }
        if !self.any_uv {
            self.model.uvs.clear();
        }
        // SPEC §1: computed normals where NORMAL is absent (or unusable), over welded positions.
        if self.has_normal.iter().any(|h| !h) {
            let computed = angle_weighted_normals(&self.model.positions, &self.model.triangles);
            for ((n, c), h) in self
                .model
                .normals
                .iter_mut()
                .zip(computed)
                .zip(&self.has_normal)
            {
                if !h {
                    *n = c;
                }
            }
        }
        // Count over referenced vertices only, then drop the unreferenced ones.
        let mut used = vec![false; self.model.positions.len()];
        for t in &self.model.triangles {
            for &v in t {
                used[v as usize] = true;
            }
        }
        for (u, h) in used.iter().zip(&self.has_normal) {
            if *u {
                if *h {
                    self.stats.file_normals += 1;
                } else {
                    self.stats.computed_normals += 1;
                }
            }
        }
        self.model.compact();
        if self.model.materials.len() <= 1 {
            self.model.triangle_materials.clear();
        }
        Ok(LoadedModel {
            model: self.model,
            warnings: self.warnings,
            stats: self.stats,
        })
    }
}
