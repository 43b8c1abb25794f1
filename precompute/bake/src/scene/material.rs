//! Materials and textures (glTF 2.0 §3.8 "Texture Data", §3.9 "Materials": the base colour
//! factor and texture only) and the `KHR_texture_transform` extension, turned into the
//! luminance [`Material`] and [`Texture`] of SPEC §1 "Value of a sample".

use std::sync::Arc;

use glam::Vec2;
use gltf::json;
use json::validation::Checked;

use super::document::Document;
use super::graph::Builder;
use super::{luminance, srgb_to_linear, Material, SceneError, Texture, Wrap};

/// The name of the `KHR_texture_transform` extension.
pub const KHR_TEXTURE_TRANSFORM: &str = "KHR_texture_transform";

/// A malformed `KHR_texture_transform` object ([`UvTransform::from_json`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TextureTransformError {
    /// The extension is not a JSON object.
    #[error("is not a JSON object: {0}")]
    NotObject(serde_json::Value),
    /// A property that must be a number is not.
    #[error("`{key}` is not a number: {value}")]
    NotNumber {
        /// The property (`rotation`, `offset[0]`, …).
        key: String,
        /// Its value.
        value: serde_json::Value,
    },
    /// A number that is not a finite 32-bit float (e.g. `1e39`).
    #[error("`{key}` = {value} is not a finite 32-bit float")]
    NotFinite {
        /// The property.
        key: String,
        /// Its value.
        value: serde_json::Value,
    },
    /// `offset` or `scale` is not an array of 2 numbers.
    #[error("`{key}` is not an array of 2 numbers: {value}")]
    NotPair {
        /// The property.
        key: String,
        /// Its value.
        value: serde_json::Value,
    },
    /// `texCoord` is not a non-negative 32-bit integer.
    #[error("`texCoord` is not a non-negative integer: {0}")]
    TexCoord(serde_json::Value),
}

/// `KHR_texture_transform` of a `textureInfo` (Khronos extension README): the texture is read at
/// `uv' = T(offset) · R(rotation) · S(scale) · uv`, i.e.
///
/// ```text
/// u' =  cos(r)·(s_u·u) + sin(r)·(s_v·v) + o_u
/// v' = −sin(r)·(s_u·u) + cos(r)·(s_v·v) + o_v
/// ```
///
/// with the rotation matrix `[[cos, sin], [−sin, cos]]` (rows): a positive rotation turns the
/// UVs counter-clockwise in glTF's u-right, v-down texture space. This is the direction of the
/// README's example JSON (offset `[0, 1]`, rotation π/2, scale ½ reads the lower-left quadrant),
/// of the `TextureTransformTest` sample model and of the Babylon.js, three.js and Blender
/// implementations (KhronosGroup/glTF issue #1563: the README's GLSL listing, read
/// column-major, is the transpose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// `offset` (default `[0, 0]`).
    pub offset: [f32; 2],
    /// `rotation` in radians (default 0).
    pub rotation: f32,
    /// `scale` (default `[1, 1]`).
    pub scale: [f32; 2],
    /// `texCoord`: overrides the `textureInfo`'s own set when present.
    pub tex_coord: Option<u32>,
}

impl Default for UvTransform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl UvTransform {
    /// The identity (every property at its default).
    pub const IDENTITY: Self = Self {
        offset: [0.0, 0.0],
        rotation: 0.0,
        scale: [1.0, 1.0],
        tex_coord: None,
    };

    /// The transformed coordinate `T · R · S · uv` (computed in f64, rounded once to f32).
    pub fn apply(&self, uv: [f32; 2]) -> Vec2 {
        let (s, c) = f64::from(self.rotation).sin_cos();
        let x = f64::from(self.scale[0]) * f64::from(uv[0]);
        let y = f64::from(self.scale[1]) * f64::from(uv[1]);
        Vec2::new(
            (c * x + s * y + f64::from(self.offset[0])) as f32,
            (-s * x + c * y + f64::from(self.offset[1])) as f32,
        )
    }

    /// Parses the extension object of a `textureInfo` (`None` without one). `Err` says what is
    /// malformed: not an object, a property of the wrong type or length, or a value that is not
    /// a finite 32-bit float (JSON cannot spell NaN or ∞, but `1e39` overflows f32).
    pub fn from_texture_info(
        info: &json::texture::Info,
    ) -> Result<Option<Self>, TextureTransformError> {
        let Some(v) = info
            .extensions
            .as_ref()
            .and_then(|e| e.others.get(KHR_TEXTURE_TRANSFORM))
        else {
            return Ok(None);
        };
        Self::from_json(v).map(Some)
    }

    /// Parses a `KHR_texture_transform` JSON object (see [`UvTransform::from_texture_info`]).
    pub fn from_json(v: &serde_json::Value) -> Result<Self, TextureTransformError> {
        let obj = v
            .as_object()
            .ok_or_else(|| TextureTransformError::NotObject(v.clone()))?;
        let number = |key: &str, x: &serde_json::Value| -> Result<f32, TextureTransformError> {
            let f = x.as_f64().ok_or_else(|| TextureTransformError::NotNumber {
                key: key.to_owned(),
                value: x.clone(),
            })?;
            let f32v = f as f32;
            if f32v.is_finite() {
                Ok(f32v)
            } else {
                Err(TextureTransformError::NotFinite {
                    key: key.to_owned(),
                    value: x.clone(),
                })
            }
        };
        let pair = |key: &str, default: [f32; 2]| -> Result<[f32; 2], TextureTransformError> {
            let Some(x) = obj.get(key) else {
                return Ok(default);
            };
            match x.as_array().map(Vec::as_slice) {
                Some([a, b]) => Ok([
                    number(&format!("{key}[0]"), a)?,
                    number(&format!("{key}[1]"), b)?,
                ]),
                _ => Err(TextureTransformError::NotPair {
                    key: key.to_owned(),
                    value: x.clone(),
                }),
            }
        };
        let offset = pair("offset", [0.0, 0.0])?;
        let scale = pair("scale", [1.0, 1.0])?;
        let rotation = match obj.get("rotation") {
            Some(x) => number("rotation", x)?,
            None => 0.0,
        };
        let tex_coord = match obj.get("texCoord") {
            None => None,
            Some(x) => Some(
                x.as_u64()
                    .and_then(|n| u32::try_from(n).ok())
                    .ok_or_else(|| TextureTransformError::TexCoord(x.clone()))?,
            ),
        };
        Ok(Self {
            offset,
            rotation,
            scale,
            tex_coord,
        })
    }
}

/// Decoded base colour image: linear RGB per texel.
pub(super) struct LinearImage {
    width: u32,
    height: u32,
    rgb: Vec<[f32; 3]>,
}

impl Document {
    /// Decodes image `index` into linear RGB. `Err(Fatal)`: the load must fail (a URI the
    /// containment rule refuses, an image over [`LoadOptions::max_image_side`](super::LoadOptions));
    /// `Err(Unusable)`: the material falls back to its factor with a warning.
    pub(super) fn decode_image(&self, index: usize) -> Result<LinearImage, ImageFailure> {
        let img = self
            .root
            .images
            .get(index)
            .ok_or_else(|| ImageFailure::Unusable(format!("image {index} out of range")))?;
        let what = format!("image {index}");
        let unusable = |e: String| ImageFailure::Unusable(e);
        let bytes: Vec<u8> = match (&img.uri, img.buffer_view) {
            (Some(uri), _) => match self.read_uri(uri, &what, None) {
                Ok(b) => b,
                Err(e @ SceneError::OutsideAsset { .. }) => return Err(ImageFailure::Fatal(e)),
                Err(e) => return Err(unusable(e.to_string())),
            },
            (None, Some(v)) => self
                .view_bytes(v.value(), &what)
                .map_err(|e| unusable(e.to_string()))?
                .0
                .to_vec(),
            (None, None) => return Err(unusable(format!("{what} has neither uri nor bufferView"))),
        };
        let format = image::guess_format(&bytes).map_err(|e| unusable(format!("{what}: {e}")))?;
        if !matches!(format, image::ImageFormat::Png | image::ImageFormat::Jpeg) {
            return Err(unusable(format!(
                "{what}: {format:?} is not a glTF base colour format (PNG, JPEG)"
            )));
        }
        let reader = || image::ImageReader::with_format(std::io::Cursor::new(&bytes), format);
        // The header's dimensions, before any pixel is decoded.
        let (w, h) = reader()
            .into_dimensions()
            .map_err(|e| unusable(format!("{what}: cannot decode: {e}")))?;
        let side = self.options.max_image_side;
        if w > side || h > side {
            return Err(ImageFailure::Fatal(self.invalid(
                &what,
                format!(
                    "{w} × {h} texels, more than the limit of {side} × {side} \
                     (--max-image-size raises it)"
                ),
            )));
        }
        let mut reader = reader();
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(side);
        limits.max_image_height = Some(side);
        reader.limits(limits);
        let decoded = reader
            .decode()
            .map_err(|e| unusable(format!("{what}: cannot decode: {e}")))?;
        let rgb = decoded.to_rgb32f();
        let (width, height) = rgb.dimensions();
        let rgb = rgb.pixels().map(|p| p.0.map(srgb_to_linear)).collect();
        Ok(LinearImage { width, height, rgb })
    }
}

/// Why an image gives no texture.
pub(super) enum ImageFailure {
    /// The load fails with this error.
    Fatal(SceneError),
    /// The material uses its factor (the message becomes a warning).
    Unusable(String),
}

impl Builder<'_> {
    /// Model material index for glTF material `index` (None: the glTF default material),
    /// creating it on first use; `with_uv` false drops the texture (no coordinates to read it).
    pub(super) fn material(&mut self, index: Option<usize>, with_uv: bool) -> u32 {
        if let Some(&m) = self.materials.get(&(index, with_uv)) {
            return m;
        }
        let doc = self.doc;
        let mut material = Material::default();
        if let Some(gm) = index.and_then(|i| doc.root.materials.get(i)) {
            let pbr = &gm.pbr_metallic_roughness;
            let f = pbr.base_color_factor.0;
            let factor = [f[0], f[1], f[2]];
            material.base_luminance = luminance(factor);
            if let (Some(info), true) = (&pbr.base_color_texture, with_uv) {
                material.texture = self.texture(info.index.value(), factor, index.unwrap_or(0));
            }
        }
        let id = self.model.materials.len() as u32;
        self.model.materials.push(material);
        self.materials.insert((index, with_uv), id);
        id
    }

    /// A luminance texture for glTF texture `index` under base colour `factor`. The texels
    /// are `lum(factor ⊙ rgb) / lum(factor)` so that `base_luminance × texel` is exactly the
    /// luminance of the linear base colour `factor ⊙ texture` of SPEC §1 even for a coloured
    /// factor (for a grey factor this is `lum(rgb)`).
    pub(super) fn texture(
        &mut self,
        index: usize,
        factor: [f32; 3],
        material: usize,
    ) -> Option<Arc<Texture>> {
        let doc = self.doc;
        let Some(tex) = doc.root.textures.get(index) else {
            self.warn(format!(
                "material {material}: base colour texture {index} out of range; using the factor"
            ));
            return None;
        };
        let source = tex.source.value();
        if !self.images.contains_key(&source) {
            let decoded = match doc.decode_image(source) {
                Ok(img) => Some(Arc::new(img)),
                Err(ImageFailure::Fatal(e)) => {
                    self.error.get_or_insert(e);
                    None
                }
                Err(ImageFailure::Unusable(e)) => {
                    self.warn(format!(
                        "material {material}: base colour texture {index}: {e}; using the base colour factor"
                    ));
                    None
                }
            };
            self.images.insert(source, decoded);
        }
        let img = self.images.get(&source).cloned().flatten()?;
        let (wrap_s, wrap_t) = match tex.sampler.and_then(|s| doc.root.samplers.get(s.value())) {
            Some(s) => (wrap(s.wrap_s), wrap(s.wrap_t)),
            None => (Wrap::Repeat, Wrap::Repeat),
        };
        let lf = luminance(factor);
        let texels = img
            .rgb
            .iter()
            .map(|c| {
                let l = luminance([c[0] * factor[0], c[1] * factor[1], c[2] * factor[2]]);
                if lf > 0.0 {
                    l / lf
                } else {
                    luminance(*c)
                }
            })
            .collect();
        Some(Arc::new(Texture {
            width: img.width,
            height: img.height,
            texels,
            wrap_s,
            wrap_t,
        }))
    }
}

fn wrap(m: Checked<json::texture::WrappingMode>) -> Wrap {
    match m {
        Checked::Valid(json::texture::WrappingMode::ClampToEdge) => Wrap::ClampToEdge,
        Checked::Valid(json::texture::WrappingMode::MirroredRepeat) => Wrap::MirroredRepeat,
        _ => Wrap::Repeat,
    }
}
