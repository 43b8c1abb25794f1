//! Fuzzes `Selector::open` on arbitrary bytes; whatever opens is queried with values taken from the
//! input's first bytes (any f32 bit pattern, NaN and infinities included). Nothing may panic.
//!
//! Raw bytes almost never pass the whole-file checksum, so the parser behind it would never be
//! reached: every input is tried twice, as it is and *sealed* — its `file_size` field (offset
//! 16) set to its length and its last 8 bytes replaced by the xxh3-64 of the rest, as a writer
//! would — so mutated headers, axes and blocks get to the layout and metadata checks.
#![no_main]

use facetlod_runtime::{Hysteresis, Query, Selector};
use libfuzzer_sys::fuzz_target;

fn f32_at(data: &[u8], i: usize) -> f32 {
    let mut b = [0u8; 4];
    for (k, slot) in b.iter_mut().enumerate() {
        *slot = data.get(i * 4 + k).copied().unwrap_or(0);
    }
    f32::from_le_bytes(b)
}

/// `data` with a valid length field and checksum (unchanged when shorter than a header).
fn sealed(data: &[u8]) -> Vec<u8> {
    let mut v = data.to_vec();
    let n = v.len();
    if n >= 24 {
        if let Ok(len) = u32::try_from(n) {
            v[16..20].copy_from_slice(&len.to_le_bytes());
        }
        let sum = xxhash_rust::xxh3::xxh3_64(&v[..n - 8]);
        v[n - 8..].copy_from_slice(&sum.to_le_bytes());
    }
    v
}

fn exercise(data: &[u8]) {
    if let Ok(s) = Selector::open(data) {
        let q = Query::new(f32_at(data, 0), f32_at(data, 1), f32_at(data, 2))
            .with_view_direction([f32_at(data, 3), f32_at(data, 4), f32_at(data, 5)]);
        let t = f32_at(data, 6);
        let sel = s.select(&q, t);
        assert!(sel.lod < s.lod_count());
        let mut h = Hysteresis::new();
        let _ = h.select(&s, &q, t, f32_at(data, 7));
        let _ = h.select(&s, &Query::new(f32_at(data, 8), 1.0, 4.0), t, 0.05);
        let _ = s.probability(data.len() % (s.lod_count() + 1), &q);
        let _ = s.camera_distance(
            f32_at(data, 9),
            f32_at(data, 10),
            f32_at(data, 11),
            f32_at(data, 12),
        );
    }
}

fuzz_target!(|data: &[u8]| {
    exercise(data);
    exercise(&sealed(data));
});
