//! A parsed glTF 2.0 file behind [`super::load`] (SPEC §1 "Input"): the JSON (glTF 2.0 §3
//! "Concepts", via `gltf::json`), required extensions (`extensionsRequired`, glTF 2.0 "Specifying Extensions") and the
//! loaded buffers.
//!
//! The `gltf` crate is used for the JSON schema only (`gltf::json::Root`); the GLB container,
//! buffers, URIs and accessors are read here with every index and length checked, because
//! (a) `gltf`'s validation refuses `KHR_mesh_quantization` (any required extension it does not
//! itself implement) and its `Reader` only yields `f32` positions, and (b) parts of `gltf` 1.4
//! panic on malformed input (GLB headers shorter than 12 bytes, invalid percent-encoding in URIs,
//! out-of-range `POSITION` accessor indices during validation). Bad input here is a
//! [`SceneError`] naming the file and the part, never a panic.

use std::path::{Path, PathBuf};

use gltf::json;

use super::glb::split_glb;
use super::options::{self, LoadOptions};
use super::uri::{self, base64_decode, Target};
use super::SceneError;

/// A URI's target after the containment rule.
enum Source<'u> {
    /// A `data:` payload (base64, still encoded).
    Data(&'u str),
    /// A file; `inside`: the folder it must resolve into (None: external URIs allowed).
    File {
        path: PathBuf,
        inside: Option<PathBuf>,
    },
}

/// Required extensions this loader implements. `MSFT_lod`: the node itself is LOD 0, which is
/// what a plain load draws; [`crate::chain`] reads the coarser levels. `KHR_texture_transform`:
/// applied to the base colour texture's coordinates ([`super::UvTransform`]).
const SUPPORTED_REQUIRED: &[&str] = &["KHR_mesh_quantization", "MSFT_lod", "KHR_texture_transform"];

/// Required extensions that only change what this loader ignores anyway (lights, PBR terms other
/// than the base colour): loaded with a warning.
fn tolerated_required(ext: &str) -> bool {
    (ext.starts_with("KHR_materials_") && ext != "KHR_materials_variants")
        || ext == "KHR_lights_punctual"
}

/// A parsed glTF file with its buffers loaded, ready to turn (parts of) its default scene into
/// a [`Model`](super::Model).
#[derive(Debug)]
pub struct Document {
    pub(super) file: String,
    pub(super) stem: String,
    pub(super) root: json::Root,
    pub(super) buffers: Vec<Vec<u8>>,
    pub(super) base: Option<PathBuf>,
    pub(super) warnings: Vec<String>,
    pub(super) options: LoadOptions,
}

impl Document {
    /// Reads and parses a `.gltf` or `.glb` file and loads its buffers (external ones relative to
    /// the file's folder) under the default [`LoadOptions`].
    pub fn open(path: &Path) -> Result<Self, SceneError> {
        Self::open_with(path, &LoadOptions::default())
    }

    /// [`Document::open`] under `options`: only a regular file is read, a GLB up to its header's
    /// length, a `.gltf` up to [`LoadOptions::max_file_bytes`].
    pub fn open_with(path: &Path, options: &LoadOptions) -> Result<Self, SceneError> {
        let file = path.display().to_string();
        let io = |source| SceneError::Io {
            file: file.clone(),
            what: "the file".into(),
            source,
        };
        let head = options::read_prefix(path, 12, options.max_file_bytes).map_err(io)?;
        let bytes = match head.get(..4) {
            // A GLB says how long it is (glTF 2.0 §4.3): read that much and no more.
            Some(b"glTF") if head.len() == 12 => {
                let length = u32::from_le_bytes([head[8], head[9], head[10], head[11]]);
                options::read_prefix(path, u64::from(length).max(12), options.max_file_bytes)
                    .map_err(io)?
            }
            _ => options::read_regular(path, options.max_file_bytes).map_err(io)?,
        };
        let base = path
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    PathBuf::from(".")
                } else {
                    p.to_path_buf()
                }
            })
            .unwrap_or_else(|| PathBuf::from("."));
        let stem = super::file_stem(path);
        Self::parse(&bytes, file, stem, Some(base), *options)
    }

    /// Parses glTF bytes (JSON or GLB); `name` names the file in messages; `base` resolves
    /// relative URIs (none: external references are an error).
    pub fn from_bytes(bytes: &[u8], name: &str, base: Option<PathBuf>) -> Result<Self, SceneError> {
        Self::from_bytes_with(bytes, name, base, &LoadOptions::default())
    }

    /// [`Document::from_bytes`] under `options`.
    pub fn from_bytes_with(
        bytes: &[u8],
        name: &str,
        base: Option<PathBuf>,
        options: &LoadOptions,
    ) -> Result<Self, SceneError> {
        let stem = super::file_stem(Path::new(name));
        Self::parse(bytes, name.to_owned(), stem, base, *options)
    }

    fn parse(
        bytes: &[u8],
        file: String,
        stem: String,
        base: Option<PathBuf>,
        options: LoadOptions,
    ) -> Result<Self, SceneError> {
        let (json_bytes, bin) = if bytes.starts_with(b"glTF") {
            split_glb(bytes, &file)?
        } else {
            (bytes, None)
        };
        let root: json::Root = serde_json::from_slice(json_bytes).map_err(|source| {
            let head = &bytes[..bytes.len().min(super::format::SNIFF_BYTES)];
            match super::format::sniff(head, &file) {
                Some(super::format::FileKind::OtherModel(format)) => SceneError::NotGltf {
                    what: format!("{} file", super::format::with_article(format)),
                    hint: super::format::conversion_hint(format, &file),
                    file: file.clone(),
                },
                Some(super::format::FileKind::Table) => SceneError::NotGltf {
                    what: "a facetlod table".into(),
                    hint: "give the model it was baked from (`facetlod inspect` shows a \
                               table)"
                        .into(),
                    file: file.clone(),
                },
                _ => SceneError::Json {
                    file: file.clone(),
                    source,
                },
            }
        })?;
        let mut warnings = Vec::new();
        for ext in &root.extensions_required {
            if SUPPORTED_REQUIRED.contains(&ext.as_str()) {
                continue;
            }
            if tolerated_required(ext) {
                warnings.push(format!(
                    "{file}: required extension `{ext}` only affects what facetlod ignores; \
                     loaded without it"
                ));
                continue;
            }
            return Err(SceneError::UnsupportedExtension {
                file,
                extension: ext.clone(),
            });
        }
        let mut doc = Document {
            file,
            stem,
            root,
            buffers: Vec::new(),
            base,
            warnings,
            options,
        };
        doc.check_image_uris()?;
        doc.buffers = doc.load_buffers(bin)?;
        Ok(doc)
    }

    /// The file name used in messages.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The parsed glTF JSON (for node names and extensions such as `MSFT_lod`).
    pub fn json(&self) -> &json::Root {
        &self.root
    }

    /// Warnings raised while parsing (extensions).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    pub(super) fn invalid(&self, part: impl Into<String>, reason: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            file: self.file.clone(),
            part: part.into(),
            reason: reason.into(),
        }
    }

    /// The options this document was opened under.
    pub fn options(&self) -> &LoadOptions {
        &self.options
    }

    fn outside(&self, what: &str, uri: &str, reason: &str) -> SceneError {
        SceneError::OutsideAsset {
            file: self.file.clone(),
            part: what.to_owned(),
            uri: uri::shortened(uri),
            reason: reason.to_owned(),
        }
    }

    /// Where a buffer's or image's `uri` points ([`uri::parse`]), after the containment rule
    /// ([`options`]): a file outside the model's folder is refused unless
    /// [`LoadOptions::allow_external_uris`]. `what` names the part.
    fn source<'u>(&self, uri: &'u str, what: &str) -> Result<Source<'u>, SceneError> {
        let external = |reason: &str| self.outside(what, uri, reason);
        let allow = self.options.allow_external_uris;
        match uri::parse(uri).map_err(|e| self.invalid(what, e.to_string()))? {
            Target::Data(data) => Ok(Source::Data(data)),
            Target::FileScheme(_) if !allow => Err(external("is a file: URI")),
            Target::FileScheme(path) => Ok(Source::File { path, inside: None }),
            Target::Relative(relative) => {
                let Some(base) = &self.base else {
                    return Err(self.invalid(
                        what,
                        format!(
                            "external URI {:?} but no folder to resolve it against",
                            uri::shortened(uri)
                        ),
                    ));
                };
                if allow {
                    return Ok(Source::File {
                        path: base.join(relative),
                        inside: None,
                    });
                }
                options::check_contained(&relative).map_err(|e| external(e.describe()))?;
                Ok(Source::File {
                    path: base.join(relative),
                    inside: Some(base.clone()),
                })
            }
        }
    }

    /// The bytes a buffer's or image's `uri` names ([`Document::source`]), at most `length`
    /// of them (a buffer's `byteLength`; `None`: the whole file); `what` names the part.
    pub(super) fn read_uri(
        &self,
        uri: &str,
        what: &str,
        length: Option<u64>,
    ) -> Result<Vec<u8>, SceneError> {
        let (path, inside) = match self.source(uri, what)? {
            Source::Data(data) => {
                return base64_decode(data).map_err(|e| self.invalid(what, e.to_string()))
            }
            Source::File { path, inside } => (path, inside),
        };
        let io = |source| SceneError::Io {
            file: self.file.clone(),
            what: format!("{what} ({})", path.display()),
            source,
        };
        if let Some(base) = inside {
            // A symbolic link inside the folder may still point elsewhere.
            if !options::resolves_inside(&path, &base).map_err(io)? {
                return Err(self.outside(what, uri, "leads outside through a symbolic link"));
            }
        }
        let max = self.options.max_file_bytes;
        match length {
            Some(n) => options::read_prefix(&path, n, max),
            // No declared length (an image): the whole file, within the limit.
            None => options::read_regular(&path, max),
        }
        .map_err(io)
    }

    /// Applies the containment rule to every image URI up front, so that a hostile URI is an
    /// error even when no material samples its image.
    fn check_image_uris(&self) -> Result<(), SceneError> {
        for (i, image) in self.root.images.iter().enumerate() {
            if let Some(uri) = &image.uri {
                self.source(uri, &format!("image {i}"))?;
            }
        }
        Ok(())
    }

    fn load_buffers(&self, mut bin: Option<&[u8]>) -> Result<Vec<Vec<u8>>, SceneError> {
        let mut out = Vec::with_capacity(self.root.buffers.len());
        for (i, b) in self.root.buffers.iter().enumerate() {
            let what = match &b.uri {
                Some(u) if u.starts_with("data:") => format!("buffer {i} (data URI)"),
                Some(u) => format!("buffer {i} (uri {:?})", uri::shortened(u)),
                None => format!("buffer {i} (GLB BIN chunk)"),
            };
            let data = match &b.uri {
                // Read no more than the buffer declares (glTF 2.0 §5.10: the file may be longer).
                Some(uri) => self.read_uri(uri, &what, Some(b.byte_length.0))?,
                None => bin
                    .take()
                    .ok_or_else(|| {
                        self.invalid(&what, "no uri and no (unused) GLB BIN chunk to use")
                    })?
                    .to_vec(),
            };
            let need = b.byte_length.0;
            if need == 0 {
                // glTF 2.0 §5.10: byteLength ≥ 1.
                return Err(self.invalid(&what, "byteLength is 0 (glTF requires at least 1)"));
            }
            if (data.len() as u64) < need {
                return Err(self.invalid(
                    &what,
                    format!("has {} bytes but byteLength is {need}", data.len()),
                ));
            }
            out.push(data);
        }
        Ok(out)
    }
}
