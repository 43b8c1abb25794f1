//! Scene loading: glTF 2.0 (`.gltf` + buffers, `.glb`) into one triangle [`Model`] per SPEC §1.
//!
//! (Loading is filled in by issue 4; the [`Model`] type is the contract the renderer, the LOD
//! stage and the bake share — see `docs/architecture.md`.)

use std::sync::Arc;

use glam::{Vec2, Vec3};

/// A linear-luminance texture (already sRGB-decoded and reduced to luminance with Rec. 709
/// weights), sampled bilinearly with wrapping per the glTF sampler (repeat by default).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Linear luminance per texel, row-major from the top row (glTF UV (0, 0) is the top-left).
    pub texels: Vec<f32>,
}

/// A material as the renderer needs it: the linear luminance `a` of SPEC §1 is
/// `base_luminance × texture(uv)` (the texture term is 1 without a texture).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Luminance of the base colour factor (Rec. 709 weights of its linear RGB).
    pub base_luminance: f32,
    /// Base colour texture as linear luminance, if any and if it decoded.
    pub texture: Option<Arc<Texture>>,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            base_luminance: 1.0,
            texture: None,
        }
    }
}

/// One object: every triangle reachable from the default scene, in a common (object) space,
/// with node transforms applied.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Model {
    /// A human-readable name (file stem, node name or generator description).
    pub name: String,
    /// Vertex positions (object space).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, one per position (from `NORMAL` or computed per SPEC §1).
    pub normals: Vec<Vec3>,
    /// `TEXCOORD_0` per position, or empty when the model has none.
    pub uvs: Vec<Vec2>,
    /// Triangles as indices into the vertex arrays.
    pub triangles: Vec<[u32; 3]>,
    /// Material index (into `materials`) per triangle; empty means material 0 for all.
    pub triangle_materials: Vec<u32>,
    /// Materials; empty means one default material (luminance 1, no texture).
    pub materials: Vec<Material>,
}

impl Model {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }
}
