//! Scene loading: glTF 2.0 (`.gltf` + buffers, `.glb`) into one triangle [`Model`] per SPEC §1.
//!
//! SPEC §1 "Input": every mesh primitive reachable from the default scene (or scene 0), with node
//! transforms applied, forms one object; triangles only (strips and fans converted, points and
//! lines skipped with a warning). SPEC §1 "Normals": glTF `NORMAL` where present, otherwise
//! angle-weighted vertex normals over positions welded by exact position ([`normals`]).
//! SPEC §1 "Value of a sample": the material's linear luminance `a` (Rec. 709 weights of the
//! sRGB-decoded base colour factor × texture; `KHR_texture_transform` on the texture applied to
//! the vertex UVs, see [`UvTransform`]).
//!
//! [`load`] / [`load_bytes`] return a [`LoadedModel`]: the [`Model`] plus the warnings the CLI
//! prints (the library never prints) and a few counts. Bad input is a [`SceneError`] naming the
//! file and the part, never a panic. The [`Model`], [`Material`] and [`Texture`] types are the
//! contract the renderer, the LOD stage and the bake share — see `docs/architecture.md`;
//! `docs/models.md` records the loading choices.

mod accessor;
mod bounds;
mod document;
pub mod format;
mod glb;
pub mod gltf_writer;
mod graph;
mod material;
mod mesh;
pub mod normals;
pub mod options;
pub mod uri;

use std::path::Path;
use std::sync::Arc;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Rec. 709 luminance weights of linear RGB (SPEC §1).
pub const REC709: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Linear luminance of a linear RGB triple with Rec. 709 weights (SPEC §1).
pub fn luminance(rgb: [f32; 3]) -> f32 {
    REC709[0] * rgb[0] + REC709[1] * rgb[1] + REC709[2] * rgb[2]
}

/// The sRGB electro-optical transfer function (IEC 61966-2-1): encoded value in 0..1 → linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// How texture coordinates outside 0..1 wrap (glTF sampler `wrapS`/`wrapT`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Wrap {
    /// `REPEAT` (10497), the glTF default.
    #[default]
    Repeat,
    /// `CLAMP_TO_EDGE` (33071).
    ClampToEdge,
    /// `MIRRORED_REPEAT` (33648).
    MirroredRepeat,
}

impl Wrap {
    /// Maps an integer texel coordinate into `0..n` per this mode.
    pub fn wrap_index(self, i: i64, n: u32) -> u32 {
        let n = i64::from(n.max(1));
        let w = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::ClampToEdge => i.clamp(0, n - 1),
            Wrap::MirroredRepeat => {
                let p = i.rem_euclid(2 * n);
                if p < n {
                    p
                } else {
                    2 * n - 1 - p
                }
            }
        };
        w as u32
    }
}

/// A linear-luminance texture (already sRGB-decoded and reduced to luminance with Rec. 709
/// weights), sampled bilinearly with wrapping per the glTF sampler (repeat by default).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Linear luminance per texel, row-major from the top row (glTF UV (0, 0) is the top-left).
    pub texels: Vec<f32>,
    /// Wrap mode along u (glTF `wrapS`).
    pub wrap_s: Wrap,
    /// Wrap mode along v (glTF `wrapT`).
    pub wrap_t: Wrap,
}

impl Texture {
    /// A texture with repeat wrapping (the glTF default sampler).
    pub fn new(width: u32, height: u32, texels: Vec<f32>) -> Self {
        Self {
            width,
            height,
            texels,
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
        }
    }

    /// Texel (i, j) with i, j already wrapped into range.
    pub fn texel(&self, i: u32, j: u32) -> f32 {
        self.texels
            .get(j as usize * self.width as usize + i as usize)
            .copied()
            .unwrap_or(0.0)
    }

    /// Bilinear lookup at texture coordinate `uv` (glTF convention: u right, v down, texel
    /// centres at `(i + 0.5)/width`), wrapping per `wrap_s`/`wrap_t`. 1.0 for an empty texture.
    pub fn sample(&self, uv: Vec2) -> f32 {
        if self.width == 0 || self.height == 0 || self.texels.is_empty() {
            return 1.0;
        }
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        if !x.is_finite() || !y.is_finite() {
            return self.texel(0, 0);
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let i0 = self.wrap_s.wrap_index(x0, self.width);
        let i1 = self.wrap_s.wrap_index(x0 + 1, self.width);
        let j0 = self.wrap_t.wrap_index(y0, self.height);
        let j1 = self.wrap_t.wrap_index(y0 + 1, self.height);
        let top = self.texel(i0, j0) * (1.0 - fx) + self.texel(i1, j0) * fx;
        let bottom = self.texel(i0, j1) * (1.0 - fx) + self.texel(i1, j1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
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
    /// The base colour texture's coordinates per position — the `TEXCOORD_n` set its
    /// `texCoord` names (normally `TEXCOORD_0`), with its `KHR_texture_transform` applied —
    /// or empty when the model has none.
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

    /// Axis-aligned bounding box `(min, max)` of the vertices referenced by triangles
    /// (of all vertices when there are no triangles); `None` for a model without vertices.
    pub fn aabb(&self) -> Option<(Vec3, Vec3)> {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let mut any = false;
        self.for_each_used_position(|p| {
            lo = lo.min(p);
            hi = hi.max(p);
            any = true;
        });
        any.then_some((lo, hi))
    }

    /// Bounding sphere per SPEC §1 "Views": centre = the middle of the axis-aligned bounding box,
    /// radius = the largest distance from it to a vertex (the vertices triangles reference).
    /// `(Vec3::ZERO, 0.0)` without vertices. Computed by [`Bounds::of_model`], the type the
    /// cameras use.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let b = Bounds::of_model(self);
        (b.center, b.radius)
    }

    fn for_each_used_position(&self, mut f: impl FnMut(Vec3)) {
        if self.triangles.is_empty() {
            self.positions.iter().copied().for_each(f);
            return;
        }
        let mut used = vec![false; self.positions.len()];
        for t in &self.triangles {
            for &v in t {
                if let Some(u) = used.get_mut(v as usize) {
                    *u = true;
                }
            }
        }
        for (p, u) in self.positions.iter().zip(used) {
            if u {
                f(*p);
            }
        }
    }

    /// Material of triangle `t` (the default material where the model has none).
    pub fn material_of(&self, t: usize) -> Material {
        let m = self.triangle_materials.get(t).copied().unwrap_or(0) as usize;
        self.materials.get(m).cloned().unwrap_or_default()
    }

    /// Checks the internal consistency the renderer relies on: one normal (and UV, if any) per
    /// position, finite positions, triangle indices in range, one material index per triangle
    /// (or none) and each in range. Returns the first problem.
    pub fn check(&self) -> Result<(), ModelError> {
        let n = self.positions.len();
        let length = |attribute, len, expected| {
            if len == expected {
                Ok(())
            } else {
                Err(ModelError::AttributeLength {
                    attribute,
                    len,
                    expected,
                })
            }
        };
        length(Attribute::Normals, self.normals.len(), n)?;
        if !self.uvs.is_empty() {
            length(Attribute::Uvs, self.uvs.len(), n)?;
        }
        if let Some(vertex) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(ModelError::NonFinite {
                attribute: "position",
                vertex,
            });
        }
        for (triangle, tri) in self.triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&v| v as usize >= n) {
                return Err(ModelError::IndexOutOfRange {
                    triangle,
                    index,
                    count: n,
                });
            }
        }
        if !self.triangle_materials.is_empty() {
            length(
                Attribute::TriangleMaterials,
                self.triangle_materials.len(),
                self.triangles.len(),
            )?;
            let count = self.materials.len().max(1);
            if let Some((triangle, &material)) = self
                .triangle_materials
                .iter()
                .enumerate()
                .find(|(_, &m)| m as usize >= count)
            {
                return Err(ModelError::MaterialOutOfRange {
                    triangle,
                    material,
                    count,
                });
            }
        }
        Ok(())
    }

    /// Drops vertices no triangle references, keeping the order of the rest (triangles with
    /// out-of-range indices are left untouched; [`Model::check`] reports them).
    pub fn compact(&mut self) {
        let n = self.positions.len();
        let mut remap = vec![u32::MAX; n];
        for t in &self.triangles {
            for &v in t {
                if let Some(r) = remap.get_mut(v as usize) {
                    *r = 0;
                }
            }
        }
        let mut next = 0u32;
        for r in remap.iter_mut() {
            if *r == 0 {
                *r = next;
                next += 1;
            }
        }
        for t in &mut self.triangles {
            for v in t.iter_mut() {
                if let Some(&r) = remap.get(*v as usize) {
                    *v = r;
                }
            }
        }
        fn apply<T: Copy + Default>(v: &mut Vec<T>, remap: &[u32], count: usize) {
            if v.is_empty() {
                return;
            }
            let mut out = vec![T::default(); count];
            for (i, &r) in remap.iter().enumerate() {
                if r != u32::MAX {
                    if let Some(x) = v.get(i) {
                        out[r as usize] = *x;
                    }
                }
            }
            *v = out;
        }
        let count = next as usize;
        apply(&mut self.positions, &remap, count);
        apply(&mut self.normals, &remap, count);
        apply(&mut self.uvs, &remap, count);
    }
}

/// A per-vertex or per-triangle array of a [`Model`] whose length must match another's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attribute {
    /// `normals` (one per position).
    Normals,
    /// `uvs` (one per position, or none).
    Uvs,
    /// `triangle_materials` (one per triangle, or none).
    TriangleMaterials,
}

impl std::fmt::Display for Attribute {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Attribute::Normals => "normals",
            Attribute::Uvs => "uvs",
            Attribute::TriangleMaterials => "triangle_materials",
        })
    }
}

/// An inconsistent [`Model`] ([`Model::check`]): what is wrong, by index.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    /// An attribute array has the wrong length.
    #[error("{attribute} has {len} entries, expected {expected}")]
    AttributeLength {
        /// The array.
        attribute: Attribute,
        /// Its length.
        len: usize,
        /// The length it must have (positions, or triangles for `triangle_materials`).
        expected: usize,
    },
    /// A vertex position, normal or UV is NaN or infinite.
    #[error("{attribute} of vertex {vertex} is not finite")]
    NonFinite {
        /// `position`, `normal` or `uv`.
        attribute: &'static str,
        /// The vertex.
        vertex: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but there are only {count} vertices")]
    IndexOutOfRange {
        /// The triangle.
        triangle: usize,
        /// The bad vertex index.
        index: u32,
        /// Number of vertices.
        count: usize,
    },
    /// A triangle refers to a material that does not exist.
    #[error("triangle {triangle} uses material {material}, but there are only {count}")]
    MaterialOutOfRange {
        /// The triangle.
        triangle: usize,
        /// The bad material index.
        material: u32,
        /// Number of materials (1 when the model has none: the default material).
        count: usize,
    },
}

/// Counts gathered while loading (for the CLI and the bake report).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoadStats {
    /// Mesh instances (node × mesh) visited.
    pub mesh_instances: usize,
    /// Triangle primitives read.
    pub primitives: usize,
    /// Primitives skipped (points, lines, no `POSITION`, …).
    pub skipped_primitives: usize,
    /// Zero-area triangles dropped (SPEC §1: triangles only; degenerate ones render nothing).
    pub zero_area_dropped: usize,
    /// Vertices whose normal was computed (no usable `NORMAL`).
    pub computed_normals: usize,
    /// Vertices whose normal came from `NORMAL`.
    pub file_normals: usize,
}

/// A loaded model, the warnings to print, and the loading counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadedModel {
    /// The object.
    pub model: Model,
    /// Human-readable warnings, each naming the file and the part (the library never prints).
    pub warnings: Vec<String>,
    /// Counts.
    pub stats: LoadStats,
}

/// Why a model could not be loaded. Every variant names the file (and the part where useful).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file (or an external buffer/image it references) could not be read.
    #[error("{file}: cannot read {what}: {source}")]
    Io {
        /// The glTF file.
        file: String,
        /// What was being read (the file itself, `buffer 0 (uri "a.bin")`, …).
        what: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A binary glTF container that is truncated or malformed.
    #[error("{file}: not a valid GLB container: {reason}")]
    Glb {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// The JSON could not be parsed as glTF 2.0.
    #[error("{file}: invalid glTF JSON: {source}")]
    Json {
        /// The file.
        file: String,
        /// The parser's error (with line and column).
        #[source]
        source: serde_json::Error,
    },
    /// A file of another kind than glTF: a model in another format (OBJ, FBX, …) or a table.
    #[error("{file}: {what}, not glTF 2.0 (.glb or .gltf), the format facetlod reads: {hint}")]
    NotGltf {
        /// The file.
        file: String,
        /// What it is (`a Wavefront OBJ file`).
        what: String,
        /// What to do (how to convert it).
        hint: String,
    },
    /// The file declares a required extension this loader cannot decode.
    #[error("{file}: requires the glTF extension `{extension}`, which facetlod cannot decode")]
    UnsupportedExtension {
        /// The file.
        file: String,
        /// The extension's name.
        extension: String,
    },
    /// A part of the file is invalid (index out of range, missing buffer, bad accessor, …).
    #[error("{file}: {part}: {reason}")]
    Invalid {
        /// The file.
        file: String,
        /// The part: `mesh 2 ("body") primitive 0 attribute POSITION`, `buffer 1`, …
        part: String,
        /// What is wrong.
        reason: String,
    },
    /// A URI that leaves the model's folder, refused by [`LoadOptions`] (asset containment).
    #[error(
        "{file}: {part}: URI {uri:?} {reason}: facetlod reads only files inside the model's \
         folder (--allow-external-uris lifts this for trusted assets)"
    )]
    OutsideAsset {
        /// The glTF file.
        file: String,
        /// The buffer or image.
        part: String,
        /// The URI as written (shortened to 80 characters).
        uri: String,
        /// How it leaves (`is an absolute path`, …).
        reason: String,
    },
    /// Nothing drawable: no triangle reachable from the scene survived loading.
    #[error("{file}: no triangles{detail}")]
    NoTriangles {
        /// The file.
        file: String,
        /// Extra context (e.g. which scene or LOD).
        detail: String,
    },
}

/// A model file's name without folder and extension (`bunny` for `models/bunny.glb`), the whole
/// path as written when it has none: the default name of a model, its LODs and its table.
pub fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// Loads a `.gltf` (external or embedded buffers) or `.glb` file: every triangle reachable from
/// the default scene (or scene 0) with node transforms applied (SPEC §1).
pub fn load(path: impl AsRef<Path>) -> Result<LoadedModel, SceneError> {
    load_with(path, &LoadOptions::default())
}

/// [`load`] under `options` (what the load may read: [`options`]).
pub fn load_with(path: impl AsRef<Path>, options: &LoadOptions) -> Result<LoadedModel, SceneError> {
    Document::open_with(path.as_ref(), options)?.load_scene()
}

/// Loads a glTF from bytes (`.gltf` JSON or `.glb`). `name` names the file in errors and is the
/// model's name; `base_dir` resolves relative URIs of external buffers and images (without it,
/// external references are an error; `data:` URIs and the GLB chunk always work).
pub fn load_bytes(
    bytes: &[u8],
    name: &str,
    base_dir: Option<&Path>,
) -> Result<LoadedModel, SceneError> {
    let doc = Document::from_bytes(bytes, name, base_dir.map(Path::to_path_buf))?;
    doc.load_scene()
}

/// The JSON chunk of a GLB container (`None` when `bytes` is not a valid GLB).
pub fn glb_json(bytes: &[u8]) -> Option<&[u8]> {
    glb::split_glb(bytes, "").ok().map(|(json, _)| json)
}

pub use self::bounds::Bounds;
pub use self::document::Document;
pub use self::graph::Visit;
pub use self::material::{TextureTransformError, UvTransform, KHR_TEXTURE_TRANSFORM};
pub use self::options::LoadOptions;

#[cfg(test)]
pub(crate) mod tests;
