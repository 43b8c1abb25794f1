//! URIs of buffers and images (glTF 2.0 §2.8 "URIs": RFC 3986 references relative to the glTF
//! file, and `data:` URIs with base64 payloads): the one place that decides which file a URI
//! names, used by the loader to read it and by the bake's content hash to cover it.

use std::path::{Path, PathBuf};

/// Why a URI cannot be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum UriError {
    /// A `data:` URI without a `;base64,` payload.
    #[error("data URI is not base64-encoded")]
    DataNotBase64,
    /// A character outside the base64 alphabets (standard and URL-safe).
    #[error("invalid base64 character at offset {offset}")]
    Base64 {
        /// Byte offset in the payload.
        offset: usize,
    },
    /// A scheme other than `data:` and `file:`.
    #[error("unsupported URI scheme in {0:?}")]
    UnsupportedScheme(String),
    /// A `%XX` escape that is malformed or does not decode to UTF-8.
    #[error("malformed percent-encoding in {0:?}")]
    MalformedPercentEncoding(String),
}

/// What a buffer's or image's `uri` names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Target<'a> {
    /// The (still base64-encoded) payload of a `data:…;base64,…` URI.
    Data(&'a str),
    /// A file named relative to the glTF file's folder (percent-decoded).
    Relative(PathBuf),
    /// A `file:` or `file://` URI: the path as written (neither decoded nor resolved against
    /// the glTF file's folder).
    FileScheme(PathBuf),
}

/// `uri` cut to its first 80 characters with `…` (errors stay one readable line however long
/// a hostile URI is).
pub fn shortened(uri: &str) -> String {
    const KEEP: usize = 80;
    match uri.char_indices().nth(KEEP) {
        Some((cut, _)) => format!("{}…", &uri[..cut]),
        None => uri.to_owned(),
    }
}

/// Classifies `uri` (see [`Target`]); `Err` for URIs the loader cannot read.
pub fn parse(uri: &str) -> Result<Target<'_>, UriError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((_, data)) = rest.split_once(";base64,") else {
            return Err(UriError::DataNotBase64);
        };
        return Ok(Target::Data(data));
    }
    if let Some(p) = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))
    {
        return Ok(Target::FileScheme(PathBuf::from(p)));
    }
    if uri.contains(':') {
        return Err(UriError::UnsupportedScheme(shortened(uri)));
    }
    percent_decode(uri)
        .map(|p| Target::Relative(PathBuf::from(p)))
        .ok_or_else(|| UriError::MalformedPercentEncoding(shortened(uri)))
}

/// The glTF object a URI belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Owner {
    /// `buffers[i]`.
    Buffer(usize),
    /// `images[i]`.
    Image(usize),
}

/// One file outside the glTF JSON that it references.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExternalFile {
    /// Which buffer or image names it.
    pub owner: Owner,
    /// The URI as written in the JSON.
    pub uri: String,
    /// The file: [`Target::Relative`] or [`Target::FileScheme`].
    pub target: Target<'static>,
}

/// The external files a `.gltf` JSON references: the `uri`s of its `buffers`, then of its
/// `images`, in order. `data:` URIs (inside the JSON) and URIs [`parse`] refuses (the loader
/// reports those) are left out; so is everything when `json` does not parse.
pub fn external_files(json: &[u8]) -> Vec<ExternalFile> {
    let Ok(value) = serde_json::from_slice::<serde_json::Value>(json) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for list in ["buffers", "images"] {
        let Some(items) = value.get(list).and_then(|v| v.as_array()) else {
            continue;
        };
        for (i, item) in items.iter().enumerate() {
            let Some(uri) = item.get("uri").and_then(|u| u.as_str()) else {
                continue;
            };
            let target = match parse(uri) {
                Ok(Target::Relative(p)) => Target::Relative(p),
                Ok(Target::FileScheme(p)) => Target::FileScheme(p),
                Ok(Target::Data(_)) | Err(_) => continue,
            };
            let owner = if list == "buffers" {
                Owner::Buffer(i)
            } else {
                Owner::Image(i)
            };
            out.push(ExternalFile {
                owner,
                uri: uri.to_owned(),
                target,
            });
        }
    }
    out
}

/// Decodes standard base64 (RFC 4648, padding optional, whitespace ignored; the URL-safe
/// alphabet's `-` and `_` accepted too).
pub fn base64_decode(s: &str) -> Result<Vec<u8>, UriError> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    let mut acc = 0u32;
    let mut bits = 0u32;
    for (i, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return Err(UriError::Base64 { offset: i }),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

/// Decodes `%XX` escapes of a relative URI; `None` when an escape is malformed or not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// `path` with symbolic links resolved as far as it exists: `..` and `.` are first removed
/// lexically from the absolute path (so `missing/../x` is `x`, as a later write would create it),
/// then the longest existing prefix is canonicalised.
fn resolved(path: &Path) -> Option<PathBuf> {
    use std::path::Component;
    let absolute = std::path::absolute(path).ok()?;
    let mut lexical = PathBuf::new();
    for c in absolute.components() {
        match c {
            Component::ParentDir => {
                lexical.pop();
            }
            Component::CurDir => {}
            other => lexical.push(other),
        }
    }
    let mut rest = Vec::new();
    let mut prefix = lexical.as_path();
    loop {
        if let Ok(canonical) = prefix.canonicalize() {
            return Some(rest.iter().rev().fold(canonical, |p, c| p.join(c)));
        }
        rest.push(prefix.file_name()?.to_os_string());
        prefix = prefix.parent()?;
    }
}

/// Whether `a` and `b` name the same file: the same resolved path, or on Unix the same device
/// and inode (a hard link).
pub fn same_file(a: &Path, b: &Path) -> bool {
    let (Some(ra), Some(rb)) = (resolved(a), resolved(b)) else {
        return false;
    };
    if ra == rb {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(&ra), std::fs::metadata(&rb)) {
            return (ma.dev(), ma.ino()) == (mb.dev(), mb.ino());
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_are_classified_and_decoded_once() {
        assert_eq!(
            parse("data:application/octet-stream;base64,AAE="),
            Ok(Target::Data("AAE="))
        );
        assert_eq!(parse("data:text/plain,x"), Err(UriError::DataNotBase64));
        assert_eq!(
            parse("my%20data.bin"),
            Ok(Target::Relative("my data.bin".into()))
        );
        assert_eq!(parse("sub/a.bin"), Ok(Target::Relative("sub/a.bin".into())));
        assert_eq!(
            parse("file:///abs/a.bin"),
            Ok(Target::FileScheme("/abs/a.bin".into()))
        );
        assert_eq!(parse("file:a.bin"), Ok(Target::FileScheme("a.bin".into())));
        assert!(matches!(
            parse("http://x/a.bin"),
            Err(UriError::UnsupportedScheme(_))
        ));
        for bad in ["a%2", "a%zz", "a%ff"] {
            assert!(
                matches!(parse(bad), Err(UriError::MalformedPercentEncoding(_))),
                "{bad}"
            );
        }
        assert_eq!(base64_decode("AAE=").unwrap(), vec![0, 1]);
        assert_eq!(base64_decode("A*"), Err(UriError::Base64 { offset: 1 }));
    }

    #[test]
    fn external_files_lists_buffers_then_images() {
        let json = br#"{"asset": {"version": "2.0"},
                "images": [{"uri": "t%20x.png"}, {"uri": "data:image/png;base64,AA=="},
                           {"uri": "http://example.com/a.png"}],
                "buffers": [{"uri": "a.bin", "byteLength": 1}, {"byteLength": 1},
                            {"uri": "file:///b.bin", "byteLength": 1}]}"#;
        let files: Vec<(Owner, String)> = external_files(json)
            .into_iter()
            .map(|f| (f.owner, f.uri))
            .collect();
        assert!(external_files(b"not json").is_empty());
        assert_eq!(
            files,
            vec![
                (Owner::Buffer(0), "a.bin".to_owned()),
                (Owner::Buffer(2), "file:///b.bin".to_owned()),
                (Owner::Image(0), "t%20x.png".to_owned()),
            ]
        );
        assert_eq!(
            external_files(json)[2].target,
            Target::Relative("t x.png".into())
        );
    }
}
