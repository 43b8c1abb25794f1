//! Fuzzes `Selector::open` on arbitrary bytes; whatever opens is queried with values taken from the
//! input's first bytes (any f32 bit pattern, NaN and infinities included). Nothing may panic.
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

fuzz_target!(|data: &[u8]| {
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
});
