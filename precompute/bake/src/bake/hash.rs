//! The content hash stored in a table's header (SPEC §3): BLAKE3 over the table format version,
//! this crate's version, every setting of the bake ([`BakeSettings`], canonical JSON), the
//! description of the LOD chain (its sources, generated ratios, procedural parameters), and the
//! bytes of every model file it reads — for a `.gltf`, also the external buffers and images its
//! JSON names. File *paths* are not hashed: moving a model does not force a rebake, editing it
//! does. `--jobs`, output paths and progress options are not hashed: they do not change the
//! bytes of the table.

use std::path::{Path, PathBuf};

use crate::config::BakeSettings;
use crate::scene;
use crate::scene::options::{self, LoadOptions};
use crate::scene::uri::{self, Target};

/// Domain separation for the key derivation (changing it invalidates every stored hash).
const CONTEXT: &str = "facetlod bake content hash, version 1";

/// Error reading a file that the hash covers.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot read ({role}): {source}")]
pub struct HashError {
    /// The file.
    pub path: PathBuf,
    /// What the file is (`model`, `LOD 2`, `buffer of model.gltf`, …).
    pub role: String,
    /// The cause.
    pub source: std::io::Error,
}

/// Incremental content hash of one bake.
pub struct ContentHasher {
    inner: blake3::Hasher,
}

impl ContentHasher {
    /// Starts a hash for `settings` and table format `format_version`.
    pub fn new(format_version: u32, settings: &BakeSettings) -> Self {
        let mut inner = blake3::Hasher::new_derive_key(CONTEXT);
        inner.update(&format_version.to_le_bytes());
        let mut h = Self { inner };
        h.field(b"crate", env!("CARGO_PKG_VERSION").as_bytes());
        // Serialising plain numbers, strings and enums cannot fail; the fallback keeps the hash
        // well defined regardless.
        let json = serde_json::to_vec(settings).unwrap_or_else(|_| format!("{settings:?}").into());
        h.field(b"settings", &json);
        // The sampler's rule is code, not a setting: a new rule must not reuse old tables.
        h.field(b"refinement rule", &[crate::render::REFINEMENT_RULE]);
        h
    }

    /// Adds a tagged, length-prefixed field (so that concatenations cannot collide).
    pub fn field(&mut self, tag: &[u8], bytes: &[u8]) {
        self.inner.update(&(tag.len() as u64).to_le_bytes());
        self.inner.update(tag);
        self.inner.update(&(bytes.len() as u64).to_le_bytes());
        self.inner.update(bytes);
    }

    /// Adds a model file's bytes; for a glTF (`.gltf` JSON or a GLB's JSON chunk), also the
    /// files its `buffers` and `images` name ([`uri::external_files`], buffers then images;
    /// `data:` URIs are inside the JSON already) — those `load` lets the loader read: a URI it
    /// refuses is left out, and the loader then reports it by name.
    pub fn file(&mut self, role: &str, path: &Path, load: &LoadOptions) -> Result<(), HashError> {
        let read = |p: &Path, role: String| {
            options::read_regular(p, load.max_file_bytes).map_err(|source| HashError {
                path: p.to_path_buf(),
                role,
                source,
            })
        };
        let bytes = read(path, role.to_string())?;
        self.field(role.as_bytes(), &bytes);
        let json = if bytes.starts_with(b"glTF") {
            scene::glb_json(&bytes)
        } else {
            path.extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("gltf"))
                .then_some(bytes.as_slice())
        };
        let Some(json) = json else {
            return Ok(());
        };
        let base = path.parent().unwrap_or_else(|| Path::new("."));
        let base = if base.as_os_str().is_empty() {
            Path::new(".")
        } else {
            base
        };
        // The files the loader reads, listed by the loader's own URI rules (none when the
        // JSON does not parse: the loader reports that error properly).
        for dep in uri::external_files(json) {
            let allow = load.allow_external_uris;
            let dep_path: PathBuf = match &dep.target {
                Target::Relative(rel) if allow || options::check_contained(rel).is_ok() => {
                    base.join(rel)
                }
                Target::FileScheme(p) if allow => p.clone(),
                _ => continue,
            };
            if !allow && !options::resolves_inside(&dep_path, base).unwrap_or(false) {
                // Outside through a link, or missing: the loader says which.
                continue;
            }
            let dep_role = format!("{role}: {}", dep.uri);
            let dep_bytes = read(&dep_path, format!("resource of {}", path.display()))?;
            self.field(dep_role.as_bytes(), &dep_bytes);
        }
        Ok(())
    }

    /// The 32-byte hash.
    pub fn finish(&self) -> [u8; 32] {
        *self.inner.finalize().as_bytes()
    }
}

/// Hex form of a hash (for messages and `inspect`).
pub fn hex(hash: &[u8; 32]) -> String {
    hash.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Preset;
    use crate::scene::LoadOptions;

    #[test]
    fn every_setting_and_byte_changes_the_hash() {
        let base = BakeSettings::default();
        let h0 = ContentHasher::new(1, &base).finish();
        assert_eq!(h0, ContentHasher::new(1, &base).finish(), "deterministic");
        assert_ne!(h0, ContentHasher::new(2, &base).finish(), "format version");
        let mut s = base.clone();
        s.beta = 3.6;
        assert_ne!(h0, ContentHasher::new(1, &s).finish(), "a metric constant");
        assert_ne!(
            h0,
            ContentHasher::new(1, &Preset::Preview.settings()).finish(),
            "the grid"
        );
        let mut a = ContentHasher::new(1, &base);
        a.field(b"model", b"abc");
        let mut b = ContentHasher::new(1, &base);
        b.field(b"model", b"abd");
        assert_ne!(a.finish(), b.finish(), "file bytes");
        // Length prefixes: ("ab", "c") and ("a", "bc") differ.
        let mut c = ContentHasher::new(1, &base);
        c.field(b"ab", b"c");
        let mut d = ContentHasher::new(1, &base);
        d.field(b"a", b"bc");
        assert_ne!(c.finish(), d.finish());
    }

    #[test]
    fn gltf_external_resources_are_covered() {
        let dir = std::env::temp_dir().join(format!("facetlod-hash-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let gltf = dir.join("m.gltf");
        std::fs::write(
            &gltf,
            r#"{"buffers":[{"uri":"my%20data.bin","byteLength":3}],"images":[{"uri":"data:x"}]}"#,
        )
        .unwrap();
        std::fs::write(dir.join("my data.bin"), b"abc").unwrap();
        let hash = |_: ()| {
            let mut h = ContentHasher::new(1, &BakeSettings::default());
            h.file("model", &gltf, &LoadOptions::default()).unwrap();
            h.finish()
        };
        let first = hash(());
        std::fs::write(dir.join("my data.bin"), b"abd").unwrap();
        let second = hash(());
        assert_ne!(first, second, "a changed .bin changes the hash");
        // A missing resource is left out (the loader then reports it by name).
        std::fs::remove_file(dir.join("my data.bin")).unwrap();
        let third = hash(());
        assert!(third != first && third != second);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn uris_outside_the_folder_are_read_only_when_allowed() {
        let root = std::env::temp_dir().join(format!("facetlod-hash-out-{}", std::process::id()));
        let dir = root.join("asset");
        std::fs::create_dir_all(&dir).unwrap();
        let gltf = dir.join("m.gltf");
        std::fs::write(
            &gltf,
            br#"{"asset": {"version": "2.0"},
                 "buffers": [{"uri": "../secret.bin", "byteLength": 3}]}"#,
        )
        .unwrap();
        let hash = |load: &LoadOptions| {
            let mut h = ContentHasher::new(1, &BakeSettings::default());
            h.file("model", &gltf, load).unwrap();
            h.finish()
        };
        let contained = LoadOptions::default();
        let trusted = LoadOptions {
            allow_external_uris: true,
            ..LoadOptions::default()
        };
        std::fs::write(root.join("secret.bin"), b"abc").unwrap();
        let (a, ta) = (hash(&contained), hash(&trusted));
        std::fs::write(root.join("secret.bin"), b"abd").unwrap();
        assert_eq!(a, hash(&contained), "the file outside is not read");
        assert_ne!(ta, hash(&trusted), "…unless external URIs are allowed");
        let _ = std::fs::remove_dir_all(&root);
    }
}
