//! A table embedded with `include_bytes!` (a `static`, any alignment) opens and selects, and the
//! writer still produces exactly these bytes: the checked-in file pins format version 2's layout.
//! Regenerate (only after a deliberate format change) with
//! `FACETLOD_BLESS=1 cargo test -p facetlod-runtime --test static_table`.
//! `data/tiny-v1.facetlod` is the same table as version 1's writer produced it: it must be refused.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use facetlod_runtime::{Error, Query, Selector};
use facetlod_tables::{write_table, Metadata, TableInput};

static TABLE: &[u8] = include_bytes!("data/tiny.facetlod");
static TABLE_V1: &[u8] = include_bytes!("data/tiny-v1.facetlod");

fn input() -> TableInput {
    TableInput {
        light: vec![10.0, 100.0],
        observer: vec![0.5],
        camera: vec![2.0, 8.0],
        triangle_counts: vec![5000, 500],
        metadata: Metadata {
            content_hash: [0xAB; 32],
            ..Metadata::default()
        },
        probabilities: vec![0.0, 0.6, 0.0, 0.1, 0.0, 0.9, 0.0, 0.3],
        per_view: None,
    }
}

#[test]
fn static_table_opens_and_matches_the_writer() {
    let bytes = write_table(&input()).unwrap();
    if std::env::var_os("FACETLOD_BLESS").is_some() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.facetlod");
        std::fs::write(path, &bytes).unwrap();
        return;
    }
    assert_eq!(
        TABLE,
        &bytes[..],
        "format drift: the writer no longer produces the checked-in table"
    );
    let s = Selector::open(TABLE).unwrap();
    assert_eq!(s.table().content_hash(), &[0xAB; 32]);
    // At (100 cd/m², 0.5 m, D = 8) LOD 1 is 0.3: selected at τ = 0.3 (its stored value), not at 0.29.
    let q = Query::new(100.0, 0.5, 8.0);
    assert_eq!(s.select(&q, 0.30001).lod, 1);
    assert_eq!(s.select(&q, 0.29).lod, 0);
}

#[test]
fn version_1_table_is_refused_with_a_rebake_message() {
    assert_eq!(TABLE_V1.len(), 184);
    assert_eq!(&TABLE_V1[8..12], &[1, 0, 128, 0]); // version 1, header_size 128
    let e = Selector::open(TABLE_V1).unwrap_err();
    assert_eq!(e, Error::UnsupportedVersion(1));
    let msg = e.to_string();
    assert!(
        msg.contains("older") && msg.contains("rebake it with this facetlod"),
        "{msg}"
    );
}
