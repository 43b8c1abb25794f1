//! Format version 2's header on the reader's side: version-1 tables are refused with
//! `UnsupportedVersion(1)` (and a "rebake" message), and every new field is checked even when the
//! checksum is recomputed after the change (so the semantic checks, not the checksum, reject it).
#![cfg(feature = "std")]
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use facetlod_tables::{
    write_table, LightDirection, Metadata, Table, TableError, TableInput, ALL_VIEWS, HEADER_SIZE,
};

fn table(metadata: Metadata, per_view: bool) -> Vec<u8> {
    let n = 2 * 2;
    write_table(&TableInput {
        light: vec![10.0, 100.0],
        observer: vec![0.5],
        camera: vec![2.0, 8.0],
        triangle_counts: vec![1],
        metadata,
        probabilities: (0..n).map(|i| i as f64 / n as f64).collect(),
        per_view: per_view.then(|| vec![0.25; 24 * n]),
    })
    .unwrap()
}

/// Recomputes the trailing xxh3-64 after an edit.
fn fix_checksum(b: &mut [u8]) {
    let n = b.len() - 8;
    let sum = xxhash_rust::xxh3::xxh3_64(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
}

/// `b` with `edit` applied and the checksum recomputed, opened.
fn open_edited(b: &[u8], edit: impl FnOnce(&mut Vec<u8>)) -> Result<Metadata, TableError> {
    let mut m = b.to_vec();
    edit(&mut m);
    fix_checksum(&mut m);
    Table::open(&m).map(|t| t.metadata())
}

fn put_f32(b: &mut [u8], at: usize, v: f32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// A version-1 table as version 1's writer laid it out (128-byte header, docs/table-format.md of
/// version 1): 2 light levels, 1 observer distance, 2 camera distances, 2 LODs.
fn version_1_table() -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(b"FACETLOD");
    b.extend_from_slice(&1u16.to_le_bytes()); // version 1
    b.extend_from_slice(&128u16.to_le_bytes()); // header_size 128
    for v in [0u32, 184, 2, 2, 1, 2, 1] {
        // flags, file_size, lods, light, observer, camera, views
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&60f32.to_le_bytes());
    b.extend_from_slice(&1080u32.to_le_bytes());
    for v in [0.000_277f32, 1.0, 3.5] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&[2, 0, 0, 0]); // phong, detect, mean, masking off
    b.extend_from_slice(&2u32.to_le_bytes()); // samples_per_axis
    b.extend_from_slice(&[0; 28]); // reserved
    b.extend_from_slice(&[0xAB; 32]); // content hash
    assert_eq!(b.len(), 128);
    for v in [10f32, 100.0, 0.5, 2.0, 8.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for t in [5000u32, 500] {
        b.extend_from_slice(&t.to_le_bytes());
    }
    for q in [0u16, 39321, 0, 6554, 0, 58982, 0, 19661] {
        b.extend_from_slice(&q.to_le_bytes());
    }
    b.resize(176, 0);
    b.extend_from_slice(&[0; 8]);
    fix_checksum(&mut b);
    b
}

#[test]
fn version_1_tables_are_refused_as_old() {
    let v1 = version_1_table();
    assert_eq!(v1.len(), 184);
    // The same bytes as version 1's worked example (its checksum was 0x2fdc819f0e77e12c).
    assert_eq!(&v1[176..], &0x2fdc_819f_0e77_e12c_u64.to_le_bytes());
    let e = Table::open(&v1).unwrap_err();
    assert_eq!(e, TableError::UnsupportedVersion(1));
    assert!(e.to_string().contains("rebake"), "{e}");
    // Shorter than a version-2 header, longer, or just the magic and version: still the version.
    assert_eq!(
        Table::open(&v1[..10]).unwrap_err(),
        TableError::UnsupportedVersion(1)
    );
    let mut long = v1.clone();
    long.resize(4096, 0);
    assert_eq!(
        Table::open(&long).unwrap_err(),
        TableError::UnsupportedVersion(1)
    );
    // A version-2 table relabelled as version 1 (checksum fixed) is refused the same way.
    let v2 = table(Metadata::default(), false);
    assert_eq!(
        open_edited(&v2, |b| b[8] = 1).unwrap_err(),
        TableError::UnsupportedVersion(1)
    );
    for v in [0u16, 3, 0xFFFF] {
        assert_eq!(
            open_edited(&v2, |b| b[8..10].copy_from_slice(&v.to_le_bytes())).unwrap_err(),
            TableError::UnsupportedVersion(v)
        );
    }
    // Fewer than 10 bytes cannot show a version.
    assert_eq!(Table::open(&v1[..9]).unwrap_err(), TableError::Truncated);
    assert_eq!(
        Table::open(b"NOTATABLE!").unwrap_err(),
        TableError::BadMagic
    );
}

#[test]
fn version_2_requires_header_size_192() {
    let b = table(Metadata::default(), false);
    assert_eq!(HEADER_SIZE, 192);
    assert_eq!(u16::from_le_bytes([b[10], b[11]]), 192);
    for hs in [0u16, 128, 191, 193, 256] {
        assert_eq!(
            open_edited(&b, |m| m[10..12].copy_from_slice(&hs.to_le_bytes())).unwrap_err(),
            TableError::BadHeaderSize,
            "header_size {hs}"
        );
    }
}

#[test]
fn invalid_new_fields_are_rejected() {
    let camera_light = Metadata {
        light: LightDirection::Camera([0.5, 0.5, 1.0]),
        ..Metadata::default()
    };
    let head = table(Metadata::default(), false);
    let cam = table(camera_light, false);
    assert_eq!(open_edited(&head, |_| ()), Ok(Metadata::default()));
    assert_eq!(open_edited(&cam, |_| ()), Ok(camera_light));
    let meta = Err(TableError::InvalidMetadata);

    // refinement_rule (72): unknown, or inconsistent with edge_samples (68) or the tolerance
    // (rule 2 needs one > 0; rule 3, exact coverage, takes its sampled pixels' ≥ 0).
    for r in [2u8, 4, 0xFF] {
        assert_eq!(open_edited(&head, |b| b[72] = r), meta, "rule {r}");
    }
    // Rule 3 with tolerance 0 is valid.
    let exact = open_edited(&head, |b| b[72] = 3).unwrap();
    assert_eq!(exact.refinement_rule, facetlod_tables::REFINEMENT_EXACT);
    assert_eq!(open_edited(&head, |b| b[72] = 0), meta);
    assert_eq!(open_edited(&head, |b| put_u32(b, 68, 0)), meta);
    let off = open_edited(&head, |b| {
        b[72] = 0;
        put_u32(b, 68, 0);
    })
    .unwrap();
    assert_eq!((off.edge_samples, off.refinement_rule), (0, 0));

    // light_kind (73): unknown byte.
    for k in [3u8, 4, 0x80, 0xFF] {
        assert_eq!(open_edited(&cam, |b| b[73] = k), meta, "light kind {k}");
    }
    // A headlight with any non-zero direction bits (−0.0 included).
    for at in [76, 80, 84] {
        assert_eq!(open_edited(&head, |b| put_f32(b, at, 1.0)), meta);
        assert_eq!(open_edited(&head, |b| put_f32(b, at, -0.0)), meta);
        assert_eq!(open_edited(&head, |b| b[at] = 1), meta);
    }
    // Camera/object light: all zero or non-finite.
    for kind in [1u8, 2] {
        assert_eq!(
            open_edited(&cam, |b| {
                b[73] = kind;
                b[76..88].fill(0);
            }),
            meta
        );
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(
                open_edited(&cam, |b| {
                    b[73] = kind;
                    put_f32(b, 80, x);
                }),
                meta
            );
        }
    }
    let obj = open_edited(&cam, |b| b[73] = 2).unwrap();
    assert_eq!(obj.light, LightDirection::Object([0.5, 0.5, 1.0]));
    // Kind 0 on a stored direction: not a headlight.
    assert_eq!(open_edited(&cam, |b| b[73] = 0), meta);

    // Floats: ambient 88, background 92, eccentricity 96, pooling σ 100, masking exponent 104,
    // edge span 112, edge difference 116: non-finite or negative; pooling σ also 0.
    for at in [88, 92, 96, 100, 104, 112, 116] {
        for x in [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -1.0,
            -f32::MIN_POSITIVE,
        ] {
            assert_eq!(
                open_edited(&head, |b| put_f32(b, at, x)),
                meta,
                "{at} = {x}"
            );
        }
        // 0 is allowed except for pooling σ.
        let zero = open_edited(&head, |b| put_f32(b, at, 0.0));
        assert_eq!(zero.is_ok(), at != 100, "{at} = 0");
    }

    // view_mask (108): zero, or bits ≥ 24.
    assert_eq!(open_edited(&head, |b| put_u32(b, 108, 0)), meta);
    for bit in 24..32 {
        assert_eq!(
            open_edited(&head, |b| put_u32(b, 108, ALL_VIEWS | 1 << bit)),
            meta
        );
        assert_eq!(open_edited(&head, |b| put_u32(b, 108, 1 << bit)), meta);
    }
    let one = open_edited(&head, |b| put_u32(b, 108, 1 << 7)).unwrap();
    assert_eq!((one.view_mask, one.rendered_view_count()), (1 << 7, 1));
    // A per-view table must have rendered all 24 views.
    let pv = table(Metadata::default(), true);
    assert!(open_edited(&pv, |_| ()).is_ok());
    assert_eq!(
        open_edited(&pv, |b| put_u32(b, 108, ALL_VIEWS & !(1 << 23))),
        meta
    );
}

#[test]
fn reserved_bytes_must_be_zero() {
    let b = table(Metadata::default(), false);
    for at in (74..76).chain(121..124).chain(152..160) {
        assert_eq!(
            open_edited(&b, |m| m[at] = 1).unwrap_err(),
            TableError::InvalidLayout,
            "byte {at}"
        );
    }
    // The stopping rule's tolerance (148..152) must be zero with rule 1: metadata too.
    for at in 148..152 {
        assert!(open_edited(&b, |m| m[at] = 1).is_err(), "byte {at}");
    }
    // The texture's bytes (kind 0: no texture) must be zero too; they are metadata.
    for at in std::iter::once(120).chain(124..148) {
        assert!(open_edited(&b, |m| m[at] = 1).is_err(), "byte {at}");
    }
    // The content hash (160..192) is opaque: any value opens.
    let m = open_edited(&b, |m| m[160..192].fill(0x5A)).unwrap();
    assert_eq!(m.content_hash, [0x5A; 32]);
}

#[test]
fn the_solid_texture_round_trips_and_leaves_untextured_tables_unchanged() {
    use facetlod_tables::PerlinTexture;
    // Without a texture, bytes 120 … 159 stay zero (so every untextured table is unchanged).
    let plain = table(Metadata::default(), false);
    assert!(plain[120..160].iter().all(|&b| b == 0));
    let t = PerlinTexture {
        frequency: 6.5,
        contrast: 0.3,
        seed: 42,
        stretch: [0.0, 4.0, 0.0],
    };
    let textured = table(
        Metadata {
            texture: Some(t),
            ..Metadata::default()
        },
        false,
    );
    assert_eq!(Table::open(&textured).unwrap().metadata().texture, Some(t));
    assert_eq!(textured[120], 1);
    assert_eq!(&textured[124..128], &42u32.to_le_bytes());
    // Bad values are refused by the reader: an unknown kind, a contrast over 1, stray bytes
    // with kind 0, a non-zero reserved byte.
    let bad = [
        open_edited(&textured, |b| b[120] = 2),
        open_edited(&textured, |b| put_f32(b, 132, 1.5)),
        open_edited(&textured, |b| put_f32(b, 128, -1.0)),
        open_edited(&plain, |b| put_u32(b, 124, 7)),
        open_edited(&textured, |b| b[121] = 1),
        open_edited(&plain, |b| b[150] = 1),
    ];
    for (i, r) in bad.iter().enumerate() {
        assert!(r.is_err(), "edit {i} accepted");
    }
    // The writer refuses an invalid texture too.
    let e = write_table(&TableInput {
        light: vec![10.0],
        observer: vec![0.5],
        camera: vec![2.0],
        triangle_counts: vec![1],
        metadata: Metadata {
            texture: Some(PerlinTexture { contrast: 2.0, ..t }),
            ..Metadata::default()
        },
        probabilities: vec![0.0],
        per_view: None,
    });
    assert!(e.is_err());
}

#[test]
fn the_masking_byte_holds_the_channel_model() {
    // Byte 63: 0 off, 1 SPEC §2.7's single channel, 2 per channel; 3 and above are unknown.
    let on = |channels| Metadata {
        masking: true,
        masking_channels: channels,
        ..Metadata::default()
    };
    let single = table(on(false), false);
    let channels = table(on(true), false);
    assert_eq!((single[63], channels[63]), (1, 2));
    let m = Table::open(&channels).unwrap().metadata();
    assert!(m.masking && m.masking_channels);
    let m = Table::open(&single).unwrap().metadata();
    assert!(m.masking && !m.masking_channels);
    for v in 3..=255u8 {
        assert!(
            open_edited(&single, |b| b[63] = v).is_err(),
            "masking byte {v}"
        );
    }
    // Channels without masking cannot be written.
    let e = write_table(&TableInput {
        light: vec![10.0],
        observer: vec![0.5],
        camera: vec![2.0],
        triangle_counts: vec![1],
        metadata: Metadata {
            masking_channels: true,
            ..Metadata::default()
        },
        probabilities: vec![0.0],
        per_view: None,
    });
    assert!(e.is_err());
}
