//! Helpers for tests of this crate and of the crates above it (feature `test-util`): the shared
//! real models, a seeded generator, and the glTF writer that builds fixtures in code.
//!
//! Real models live in `../shared/models/` beside the repository (never copied into it):
//! [`shared_model`] finds them; when they are absent a test is skipped with a printed notice,
//! except under CI (`CI=true` or `CI=1`), where a missing model is a failure.

use std::path::{Path, PathBuf};

pub use crate::scene::gltf_writer;

/// The shared data directory: `$FACETLOD_SHARED`, else `<repository>/../shared`.
pub fn shared_dir() -> PathBuf {
    match std::env::var_os("FACETLOD_SHARED") {
        Some(dir) => PathBuf::from(dir),
        // This crate is `<repository>/precompute/bake`.
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared"),
    }
}

/// Whether we run under CI (`CI=true` or `CI=1`), where missing shared data is an error.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// Path of `<shared>/models/<name>`, or `None` (with a printed notice) when it is absent
/// outside CI. Panics under CI when the model is missing, so CI cannot silently skip.
pub fn shared_model(name: &str) -> Option<PathBuf> {
    let path = shared_dir().join("models").join(name);
    if path.is_file() {
        return Some(path);
    }
    if in_ci() {
        panic!(
            "CI is set but the shared model {} is missing (set FACETLOD_SHARED or check out ../shared)",
            path.display()
        );
    }
    eprintln!(
        "notice: skipping, shared model {} not found (fresh clone without ../shared)",
        path.display()
    );
    None
}

/// splitmix64 (Steele, Lea & Flood 2014): a tiny seeded generator, so tests need no `rand`.
#[derive(Clone, Debug)]
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A value in [0, 1) with 24 random bits.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// `png` (a valid PNG) with its header claiming `width × height` texels, the header chunk's
/// CRC-32 recomputed so that a decoder reads the claim: a small file that says it is huge.
/// IHDR's width and height are at bytes 16..24 (after the 8-byte signature and the chunk's
/// length and type), followed by the CRC over type and data (bytes 12..29).
pub fn png_claiming(mut png: Vec<u8>, width: u32, height: u32) -> Vec<u8> {
    if png.len() >= 33 {
        png[16..20].copy_from_slice(&width.to_be_bytes());
        png[20..24].copy_from_slice(&height.to_be_bytes());
        let crc = crc32(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
    }
    png
}

/// CRC-32 (ISO 3309, the PNG chunk checksum), bitwise.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}
