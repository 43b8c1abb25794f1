//! What a load may read: the asset-containment rule for URIs and the bounds on every read and
//! decode (`docs/reliability.md`).
//!
//! A build farm bakes assets it did not make. A glTF's relative URIs are resolved inside the
//! model's folder (glTF 2.0 §2.8 says they are relative to the glTF file; nothing in the
//! format needs `..`). A URI that leaves the folder after percent-decoding and normalisation, an
//! absolute path, a `file:` URI, or one that reaches outside through a symbolic link is refused
//! with an error naming it, unless [`LoadOptions::allow_external_uris`] is set (for trusted
//! pipelines whose assets share a texture folder). Only regular files are read (never
//! `/dev/zero` or a FIFO), each at most the size its format allows, and an image's dimensions
//! are checked from its header before it is decoded.

use std::io::{Error, ErrorKind, Read};
use std::path::{Component, Path};

/// Default largest image width and height, in texels (a 16k × 16k texture is the largest that
/// current GPUs sample; it decodes to 3 GiB of linear RGB).
pub const DEFAULT_MAX_IMAGE_SIDE: u32 = 16_384;

/// Default largest file a load reads (a `.gltf`, `.glb`, buffer or image): 2 GiB. A GLB is at
/// most 4 GiB by its format; a model that large is far beyond what one bake can hold anyway.
pub const DEFAULT_MAX_FILE_BYTES: u64 = 2 << 30;

/// Largest config or manifest TOML read (16 MiB: thousands of models' worth of manifest).
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// What a load may read (see the module docs). `Default` is the safe policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadOptions {
    /// Read URIs that leave the model's folder (`..`, absolute paths, `file:` URIs, symbolic
    /// links to elsewhere). Off by default.
    pub allow_external_uris: bool,
    /// Largest image width and height accepted, checked from the header before decoding.
    pub max_image_side: u32,
    /// Largest file read (model, buffer or image).
    pub max_file_bytes: u64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            allow_external_uris: false,
            max_image_side: DEFAULT_MAX_IMAGE_SIDE,
            max_file_bytes: DEFAULT_MAX_FILE_BYTES,
        }
    }
}

/// Why a relative URI's path leaves the model's folder (lexically: before any file is touched).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Escape {
    /// An absolute path (`/etc/passwd`, `//server/share`, a Windows prefix).
    Absolute,
    /// More `..` than folders before them (`../x`, `a/../../x`).
    Parent,
}

impl Escape {
    /// A phrase for messages.
    pub fn describe(self) -> &'static str {
        match self {
            Escape::Absolute => "is an absolute path",
            Escape::Parent => "climbs out with `..`",
        }
    }
}

/// Checks that a decoded relative URI path stays inside its folder: no root, no prefix, and
/// never more `..` than names before it. A backslash counts as a separator too (it is not
/// valid in a URI, and it is one on Windows).
pub fn check_contained(relative: &Path) -> Result<(), Escape> {
    let text = relative.to_string_lossy();
    if text.starts_with('/') || text.starts_with('\\') {
        return Err(Escape::Absolute);
    }
    let mut depth = 0usize;
    for part in text.split(['/', '\\']) {
        match part {
            "" | "." => {}
            ".." => depth = depth.checked_sub(1).ok_or(Escape::Parent)?,
            _ => depth += 1,
        }
    }
    // Whatever std itself would see as a root or prefix (a drive letter on Windows).
    if relative
        .components()
        .any(|c| matches!(c, Component::Prefix(_) | Component::RootDir))
    {
        return Err(Escape::Absolute);
    }
    Ok(())
}

/// Whether `path` (which exists) resolves, through any symbolic links, inside `folder`.
pub fn resolves_inside(path: &Path, folder: &Path) -> std::io::Result<bool> {
    let real = path.canonicalize()?;
    let base = folder.canonicalize()?;
    Ok(real.starts_with(base))
}

fn open_regular(path: &Path) -> std::io::Result<(std::fs::File, u64)> {
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(Error::new(ErrorKind::InvalidInput, "not a regular file"));
    }
    Ok((file, meta.len()))
}

fn too_large(len: u64, max: u64) -> Error {
    Error::new(
        ErrorKind::InvalidData,
        format!("{len} bytes, more than the limit of {max} bytes"),
    )
}

/// Reads a whole regular file of at most `max` bytes: `Err` for a device, FIFO or folder
/// ([`ErrorKind::InvalidInput`]) and for a longer file ([`ErrorKind::InvalidData`], refused
/// before it is read).
pub fn read_regular(path: &Path, max: u64) -> std::io::Result<Vec<u8>> {
    let (file, len) = open_regular(path)?;
    if len > max {
        return Err(too_large(len, max));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // The file may grow while it is read: never read more than `max` (+1 to notice).
    file.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(too_large(bytes.len() as u64, max));
    }
    Ok(bytes)
}

/// Reads the first `len` bytes of a regular file (all of it when shorter), for a part whose
/// length the format declares (a buffer's `byteLength`, a GLB header's length); `len` over
/// `max` is refused before anything is read.
pub fn read_prefix(path: &Path, len: u64, max: u64) -> std::io::Result<Vec<u8>> {
    if len > max {
        return Err(too_large(len, max));
    }
    let (file, size) = open_regular(path)?;
    let mut bytes = Vec::with_capacity(size.min(len) as usize);
    file.take(len).read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// A regular UTF-8 text file of at most [`MAX_TEXT_BYTES`] (a config or a manifest).
pub fn read_text(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_regular(path, MAX_TEXT_BYTES)?)
        .map_err(|_| Error::new(ErrorKind::InvalidData, "not UTF-8 text"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn containment_is_lexical_and_counts_parents() {
        for ok in [
            "a.bin",
            "sub/a.bin",
            "./a.bin",
            "sub/../a.bin",
            "a/b/../../c.png",
        ] {
            assert_eq!(check_contained(Path::new(ok)), Ok(()), "{ok}");
        }
        for (bad, why) in [
            ("../a.bin", Escape::Parent),
            ("sub/../../a.bin", Escape::Parent),
            ("..\\a.bin", Escape::Parent),
            ("./..", Escape::Parent),
            ("/etc/passwd", Escape::Absolute),
            ("//server/share/a.bin", Escape::Absolute),
            ("\\a.bin", Escape::Absolute),
        ] {
            assert_eq!(check_contained(Path::new(bad)), Err(why), "{bad}");
        }
    }

    #[test]
    fn reads_are_bounded_and_regular_only() {
        let dir = std::env::temp_dir().join(format!("facetlod-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("ten.bin");
        std::fs::write(&f, [7u8; 10]).unwrap();
        assert_eq!(read_regular(&f, 100).unwrap().len(), 10);
        // A prefix: a buffer's byteLength of a longer file, or all of a shorter one.
        assert_eq!(read_prefix(&f, 4, 100).unwrap(), vec![7u8; 4]);
        assert_eq!(read_prefix(&f, 50, 100).unwrap().len(), 10);
        let e = read_prefix(&f, 101, 100).unwrap_err();
        assert_eq!(
            e.kind(),
            ErrorKind::InvalidData,
            "a declared length over the limit"
        );
        let e = read_regular(&f, 9).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::InvalidData);
        assert!(e.to_string().contains("10 bytes"), "{e}");
        let e = read_regular(&dir, 100).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::InvalidInput, "a folder");
        if Path::new("/dev/zero").exists() {
            for e in [
                read_regular(Path::new("/dev/zero"), 100).unwrap_err(),
                read_prefix(Path::new("/dev/zero"), 10, 100).unwrap_err(),
            ] {
                assert_eq!(e.kind(), ErrorKind::InvalidInput, "a device");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
