//! Every truncation and every single-byte change of a valid table is rejected with an error.
#![cfg(feature = "std")]
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use facetlod_tables::{write_table, Metadata, Table, TableError, TableInput};

fn small(per_view: bool) -> Vec<u8> {
    let n = 2 * 2 * 3 * 2;
    write_table(&TableInput {
        light: vec![10.0, 100.0],
        observer: vec![0.5, 1.0],
        camera: vec![2.0, 4.0, 8.0],
        triangle_counts: vec![800, 200],
        metadata: Metadata::default(),
        probabilities: (0..n).map(|i| i as f64 / n as f64).collect(),
        per_view: per_view.then(|| (0..24 * n).map(|i| (i % 97) as f64 / 96.0).collect()),
    })
    .unwrap()
}

#[test]
fn every_truncation_is_rejected() {
    for per_view in [false, true] {
        let b = small(per_view);
        assert!(Table::open(&b).is_ok());
        for len in 0..b.len() {
            assert_eq!(
                Table::open(&b[..len]).unwrap_err(),
                TableError::Truncated,
                "len {len}"
            );
        }
        // And one byte too many.
        let mut longer = b.clone();
        longer.push(0);
        assert_eq!(Table::open(&longer).unwrap_err(), TableError::TrailingBytes);
    }
}

#[test]
fn every_single_byte_change_is_rejected() {
    for per_view in [false, true] {
        let b = small(per_view);
        let mut m = b.clone();
        // Every position, every other value (255 · len opens; the per-view table is ~1.3 KB).
        for pos in 0..b.len() {
            let orig = b[pos];
            for delta in 1..=255u8 {
                m[pos] = orig.wrapping_add(delta);
                assert!(
                    Table::open(&m).is_err(),
                    "byte {pos} changed by {delta} accepted"
                );
            }
            m[pos] = orig;
        }
        assert!(Table::open(&m).is_ok());
    }
}
