//! At least 1,000,000 seeded random and mutated inputs to `Selector::open` (and, for those that open,
//! queries with random and extreme values): nothing panics, and a table that opens answers in range.
//! Small tables keep this to a few seconds in the dev profile.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

mod common;

use common::{table_from, Rng};
use facetlod_runtime::{Hysteresis, Query, Selector};

const EXTREMES: [f32; 10] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    0.0,
    -0.0,
    -1.0,
    1e-38,
    1e38,
    1.0,
    5.0,
];

fn value(rng: &mut Rng) -> f32 {
    if rng.below(4) == 0 {
        EXTREMES[rng.below(EXTREMES.len())]
    } else {
        f32::from_bits(rng.next() as u32) // any bit pattern
    }
}

fn exercise(s: &Selector<'_>, rng: &mut Rng) {
    let mut h = Hysteresis::new();
    for _ in 0..2 {
        let mut q = Query::new(value(rng), value(rng), value(rng));
        if rng.below(2) == 0 {
            q = q.with_view_direction([value(rng), value(rng), value(rng)]);
        }
        let t = value(rng);
        let sel = s.select(&q, t);
        assert!(sel.lod < s.lod_count());
        assert!((0.0..=1.0).contains(&sel.probability));
        let hs = h.select(s, &q, t, value(rng));
        assert!(hs.lod < s.lod_count());
        let e = s.probability(rng.below(s.lod_count() + 1), &q);
        assert!(e.is_none_or(|e| (0.0..=1.0).contains(&e.probability)));
        let _ = s.camera_distance(value(rng), value(rng), value(rng), value(rng));
    }
}

/// Recomputes the trailing xxh3-64 so that a mutation reaches the checks after the checksum.
fn fix_checksum(b: &mut [u8]) {
    if b.len() >= 8 {
        let n = b.len() - 8;
        let sum = xxhash_rust::xxh3::xxh3_64(&b[..n]);
        b[n..].copy_from_slice(&sum.to_le_bytes());
    }
}

#[test]
fn a_million_random_and_mutated_inputs_never_panic() {
    let seeds = [
        table_from(
            &[10.0, 100.0],
            &[0.5],
            &[2.0, 8.0],
            2,
            &|l, _, c, lod| (l + c + lod) as f64 / 4.0,
            None,
        ),
        table_from(&[1.0], &[0.3, 3.0], &[4.0], 1, &|_, o, _, _| o as f64, None),
        table_from(
            &[10.0],
            &[0.5],
            &[2.0],
            2,
            &|_, _, _, lod| lod as f64,
            Some(&|v, _, _, _, _| v as f64 / 23.0),
        ),
    ];
    let mut rng = Rng(0x5EED);
    let mut opened = 0usize;
    let mut buf = Vec::with_capacity(2048);
    let total = 1_000_000;
    for i in 0..total {
        buf.clear();
        match i % 4 {
            // Pure random bytes, random length; half of them start with the magic and version.
            0 => {
                let len = rng.below(400);
                buf.extend((0..len).map(|_| rng.next() as u8));
                if rng.below(2) == 0 && len >= 10 {
                    buf[..10].copy_from_slice(b"FACETLOD\x02\x00");
                }
            }
            // 1–8 random byte changes, checksum left as is.
            1 | 2 => {
                buf.extend_from_slice(&seeds[rng.below(seeds.len())]);
                for _ in 0..1 + rng.below(8) {
                    let p = rng.below(buf.len());
                    buf[p] = rng.next() as u8;
                }
                if rng.below(8) == 0 {
                    buf.truncate(rng.below(buf.len() + 1));
                }
            }
            // Header/section changes with the checksum recomputed: exercises the semantic checks.
            _ => {
                buf.extend_from_slice(&seeds[rng.below(seeds.len())]);
                for _ in 0..1 + rng.below(3) {
                    let p = if rng.below(2) == 0 {
                        rng.below(facetlod_tables::HEADER_SIZE)
                    } else {
                        rng.below(buf.len())
                    };
                    buf[p] = if rng.below(3) == 0 {
                        [0u8, 1, 2, 24, 0x7f, 0x80, 0xff][rng.below(7)]
                    } else {
                        rng.next() as u8
                    };
                }
                fix_checksum(&mut buf);
            }
        }
        if let Ok(s) = Selector::open(&buf) {
            opened += 1;
            exercise(&s, &mut rng);
        }
    }
    // Some mutated tables with a fixed checksum are still valid (e.g. a changed probability or
    // content-hash byte): those were queried above.
    assert!(opened > 1000, "only {opened} inputs opened");
    for seed in &seeds {
        let s = Selector::open(seed).unwrap();
        for _ in 0..10_000 {
            exercise(&s, &mut rng);
        }
    }
}
