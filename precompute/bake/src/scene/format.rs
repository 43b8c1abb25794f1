//! What a file that is not what a command reads is: a model in another format than glTF (OBJ,
//! FBX, STL, PLY, COLLADA, Blender), a glTF model given where a table is read, or a facetlod table
//! given where a model is read. The loader and the table commands name it and say what to do
//! instead of passing on a parser's "expected value at line 1 column 1" or "bad magic".

use std::path::Path;

/// A file's kind, sniffed from its first bytes and its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// A glTF 2.0 model (`.glb` container or `.gltf` JSON).
    Gltf,
    /// A facetlod table (`FACETLOD` magic).
    Table,
    /// A model in a format facetlod does not read; its name (`Wavefront OBJ`, …).
    OtherModel(&'static str),
}

/// The first bytes that say what a file is: enough for every signature below.
pub const SNIFF_BYTES: usize = 4096;

/// OBJ statements a model file starts with (after comments and blank lines).
const OBJ_KEYWORDS: [&str; 10] = [
    "v", "vn", "vt", "vp", "f", "o", "g", "s", "mtllib", "usemtl",
];

fn extension(name: &str) -> String {
    Path::new(name)
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Whether the text's first statement is an OBJ one (`v 0 0 0`, `mtllib a.mtl`, …).
fn looks_like_obj(head: &[u8]) -> bool {
    let text = String::from_utf8_lossy(head);
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .and_then(|l| l.split_whitespace().next())
        .is_some_and(|k| OBJ_KEYWORDS.contains(&k))
}

/// What `head` (the file's first bytes, [`SNIFF_BYTES`] suffice) named `name` is; `None` when
/// neither its bytes nor its extension say.
pub fn sniff(head: &[u8], name: &str) -> Option<FileKind> {
    let ext = extension(name);
    let trimmed = head.trim_ascii_start();
    if head.starts_with(b"glTF") {
        return Some(FileKind::Gltf);
    }
    if head.starts_with(&facetlod_tables::MAGIC) {
        return Some(FileKind::Table);
    }
    if ext == "facetlod" {
        return Some(FileKind::Table);
    }
    if head.starts_with(b"Kaydara FBX Binary") || ext == "fbx" {
        return Some(FileKind::OtherModel("FBX"));
    }
    if head.starts_with(b"BLENDER") || ext == "blend" {
        return Some(FileKind::OtherModel("Blender (.blend)"));
    }
    if head.starts_with(b"ply\n") || head.starts_with(b"ply\r\n") || ext == "ply" {
        return Some(FileKind::OtherModel("PLY"));
    }
    if ext == "stl" || trimmed.starts_with(b"solid ") {
        return Some(FileKind::OtherModel("STL"));
    }
    if ext == "dae" || String::from_utf8_lossy(head).contains("<COLLADA") {
        return Some(FileKind::OtherModel("COLLADA (.dae)"));
    }
    if ["usd", "usda", "usdc", "usdz"].contains(&ext.as_str()) {
        return Some(FileKind::OtherModel("USD"));
    }
    if ext == "obj" || looks_like_obj(head) {
        return Some(FileKind::OtherModel("Wavefront OBJ"));
    }
    if ext == "glb" || ext == "gltf" || (trimmed.starts_with(b"{") && contains(head, b"\"asset\""))
    {
        return Some(FileKind::Gltf);
    }
    None
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

/// `format` (a name [`sniff`] gives) with its article: `an FBX`, `a Wavefront OBJ`.
pub fn with_article(format: &str) -> String {
    let article = if ["FBX", "STL"].contains(&format) {
        "an"
    } else {
        "a"
    };
    format!("{article} {format}")
}

/// What to do with a model of another format: convert it to glTF (one line, `file` and the
/// `.glb` it would become named).
pub fn conversion_hint(format: &str, file: &str) -> String {
    let glb = Path::new(file).with_extension("glb").display().to_string();
    let glb = super::uri::shortened(&glb);
    let file = super::uri::shortened(file);
    let obj = if format == "Wavefront OBJ" {
        format!("`npx obj2gltf -i {file} -o {glb}`, ")
    } else {
        String::new()
    };
    format!(
        "convert it first, e.g. with {obj}`assimp export {file} {glb}` or Blender (File > Import, \
         then File > Export > glTF 2.0 (.glb))"
    )
}

/// Reads the first [`SNIFF_BYTES`] of `path` (fewer for a short file; empty when unreadable).
pub fn read_head(path: &Path) -> Vec<u8> {
    use std::io::Read;
    let mut head = Vec::new();
    if let Ok(f) = std::fs::File::open(path) {
        let _ = f.take(SNIFF_BYTES as u64).read_to_end(&mut head);
    }
    head
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_from_bytes_and_names() {
        let obj = b"# Blender OBJ\n\nmtllib cow.mtl\nv 0 0 0\nf 1 2 3\n";
        assert_eq!(
            sniff(obj, "cow.txt"),
            Some(FileKind::OtherModel("Wavefront OBJ"))
        );
        assert_eq!(
            sniff(b"", "cow.OBJ"),
            Some(FileKind::OtherModel("Wavefront OBJ"))
        );
        assert_eq!(sniff(b"glTF\x02\0\0\0", "x.bin"), Some(FileKind::Gltf));
        assert_eq!(
            sniff(br#"{"asset":{"version":"2.0"}}"#, "x"),
            Some(FileKind::Gltf)
        );
        assert_eq!(sniff(b"FACETLOD....", "x.glb"), Some(FileKind::Table));
        assert_eq!(
            sniff(b"solid cube\n facet normal", "x"),
            Some(FileKind::OtherModel("STL"))
        );
        assert_eq!(
            sniff(b"ply\nformat ascii 1.0\n", "x"),
            Some(FileKind::OtherModel("PLY"))
        );
        assert_eq!(sniff(b"garbage", "x.gltf"), Some(FileKind::Gltf));
        assert_eq!(sniff(b"garbage", "x"), None);
        assert_eq!(with_article("STL"), "an STL");
        assert_eq!(with_article("Wavefront OBJ"), "a Wavefront OBJ");
        assert!(conversion_hint("Wavefront OBJ", "m/cow.obj")
            .contains("obj2gltf -i m/cow.obj -o m/cow.glb"));
    }
}
