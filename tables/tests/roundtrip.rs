//! Writer → reader round trips on several table shapes, and the writer's refusals.
#![cfg(feature = "std")]
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use facetlod_tables::{
    write_table, Aggregator, AxisName, Metadata, Shading, Table, TableError, TableInput,
    ViewAggregation, WriteError, VIEW_COUNT,
};

/// splitmix64: a tiny seeded generator (no `rand`).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn input(nl: usize, no: usize, nc: usize, lods: usize, per_view: bool, seed: u64) -> TableInput {
    let mut rng = Rng(seed);
    let n = nl * no * nc * lods;
    let mut probs: Vec<f64> = (0..n).map(|_| rng.unit()).collect();
    // Include the exact ends and the rounding midpoint.
    probs[0] = 0.0;
    if n > 1 {
        probs[n - 1] = 1.0;
    }
    TableInput {
        light: (0..nl).map(|i| 1.0 * 3f64.powi(i as i32)).collect(),
        observer: (0..no).map(|i| 0.3 + 0.4 * i as f64).collect(),
        camera: (0..nc).map(|i| 2.0 * 1.5f64.powi(i as i32)).collect(),
        triangle_counts: (0..lods).map(|i| 10_000 >> i).collect(),
        metadata: Metadata {
            fov_y_deg: 45.0,
            viewport_height_px: 1440,
            pixel_pitch_m: 0.0002,
            shading: Shading::Gouraud,
            alpha: 1.25,
            beta: 3.0,
            aggregator: Aggregator::Psum,
            view_aggregation: ViewAggregation::Max,
            samples_per_axis: 3,
            masking: true,
            content_hash: core::array::from_fn(|i| i as u8 ^ seed as u8),
        },
        probabilities: probs,
        per_view: per_view.then(|| (0..VIEW_COUNT * n).map(|_| rng.unit()).collect()),
    }
}

fn check_round_trip(inp: &TableInput) {
    let bytes = write_table(inp).unwrap();
    assert_eq!(bytes.len() % 8, 0, "checksum is 8-aligned");
    let t = Table::open(&bytes).unwrap();
    let (nl, no, nc, nlod) = (
        inp.light.len(),
        inp.observer.len(),
        inp.camera.len(),
        inp.triangle_counts.len(),
    );
    assert_eq!(t.lod_count(), nlod);
    assert_eq!(
        t.light_axis().iter().collect::<Vec<_>>(),
        inp.light.iter().map(|&v| v as f32).collect::<Vec<_>>()
    );
    assert_eq!(
        t.observer_axis().iter().collect::<Vec<_>>(),
        inp.observer.iter().map(|&v| v as f32).collect::<Vec<_>>()
    );
    assert_eq!(
        t.camera_axis().iter().collect::<Vec<_>>(),
        inp.camera.iter().map(|&v| v as f32).collect::<Vec<_>>()
    );
    assert_eq!(t.triangle_counts().collect::<Vec<_>>(), inp.triangle_counts);
    assert_eq!(t.metadata(), inp.metadata);
    assert_eq!(t.content_hash(), &inp.metadata.content_hash);
    assert_eq!(t.has_per_view(), inp.per_view.is_some());
    assert_eq!(t.view_count(), if inp.per_view.is_some() { 24 } else { 1 });
    let q = |p: f64| (p * 65535.0).round() as u16;
    let mut i = 0;
    for l in 0..nl {
        for o in 0..no {
            for c in 0..nc {
                for lod in 0..nlod {
                    let expect = q(inp.probabilities[i]);
                    assert_eq!(t.probability_u16(None, l, o, c, lod), Some(expect));
                    // Quantisation error ≤ half a step.
                    let p = t.probability(None, l, o, c, lod).unwrap();
                    assert!((f64::from(p) - inp.probabilities[i]).abs() <= 0.5 / 65535.0 + 1e-7);
                    if let Some(pv) = &inp.per_view {
                        for v in 0..VIEW_COUNT {
                            let want = q(pv[v * nl * no * nc * nlod + i]);
                            assert_eq!(t.probability_u16(Some(v), l, o, c, lod), Some(want));
                        }
                    } else {
                        assert_eq!(t.probability_u16(Some(0), l, o, c, lod), None);
                    }
                    i += 1;
                }
            }
        }
    }
    // Out of range indices give None, never a panic.
    assert_eq!(t.probability_u16(None, nl, 0, 0, 0), None);
    assert_eq!(t.probability_u16(None, 0, no, 0, 0), None);
    assert_eq!(t.probability_u16(None, 0, 0, nc, 0), None);
    assert_eq!(t.probability_u16(None, 0, 0, 0, nlod), None);
    assert_eq!(t.probability_u16(Some(VIEW_COUNT), 0, 0, 0, 0), None);
    assert_eq!(t.triangle_count(nlod), None);
    // Writing is deterministic.
    assert_eq!(write_table(inp).unwrap(), bytes);
}

#[test]
fn round_trips_of_several_shapes() {
    check_round_trip(&input(5, 6, 11, 5, false, 1)); // SPEC default grid, 5 LODs
    check_round_trip(&input(1, 1, 1, 1, false, 2)); // 1-point axes, 1 LOD
    check_round_trip(&input(1, 3, 1, 1, false, 3));
    check_round_trip(&input(2, 1, 4, 3, false, 4));
    check_round_trip(&input(2, 2, 2, 2, true, 5)); // per-view
    check_round_trip(&input(1, 1, 1, 1, true, 6)); // per-view, minimal
    check_round_trip(&input(5, 6, 11, 5, true, 7)); // per-view, default grid
}

#[test]
fn defaults_round_trip_and_open_from_unaligned_memory() {
    let mut inp = input(2, 2, 2, 2, false, 8);
    inp.metadata = Metadata::default();
    let bytes = write_table(&inp).unwrap();
    // Shift by one byte: the layout has alignment 1.
    let mut shifted = vec![0u8];
    shifted.extend_from_slice(&bytes);
    let t = Table::open(&shifted[1..]).unwrap();
    assert_eq!(t.metadata(), Metadata::default());
    assert_eq!(t.version(), 1);
}

#[test]
fn header_layout_matches_the_format_document() {
    // Offsets of docs/table-format.md, checked on real bytes.
    let inp = input(2, 3, 4, 5, false, 9);
    let b = write_table(&inp).unwrap();
    let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    assert_eq!(&b[0..8], b"FACETLOD");
    assert_eq!(u16::from_le_bytes([b[8], b[9]]), 1);
    assert_eq!(u16::from_le_bytes([b[10], b[11]]), 128);
    assert_eq!(u32_at(12), 0);
    assert_eq!(u32_at(16) as usize, b.len());
    assert_eq!(
        (u32_at(20), u32_at(24), u32_at(28), u32_at(32), u32_at(36)),
        (5, 2, 3, 4, 1)
    );
    assert_eq!(f32_at(40), 45.0);
    assert_eq!(u32_at(44), 1440);
    assert_eq!(f32_at(48), 0.0002);
    assert_eq!((f32_at(52), f32_at(56)), (1.25, 3.0));
    assert_eq!(&b[60..64], &[1, 3, 1, 1]);
    assert_eq!(u32_at(64), 3);
    assert_eq!(&b[96..128], &inp.metadata.content_hash);
    assert_eq!(f32_at(128), 1.0); // first light value
    let tri = 128 + 4 * (2 + 3 + 4);
    assert_eq!(u32_at(tri), 10_000);
    let prob = tri + 4 * 5;
    let p1 = u16::from_le_bytes([b[prob + 2], b[prob + 3]]);
    assert_eq!(p1, (inp.probabilities[1] * 65535.0).round() as u16);
    let end = prob + 2 * 2 * 3 * 4 * 5;
    assert_eq!(b.len(), end.div_ceil(8) * 8 + 8);
    let sum = u64::from_le_bytes(b[b.len() - 8..].try_into().unwrap());
    assert_eq!(sum, xxhash_rust::xxh3::xxh3_64(&b[..b.len() - 8]));
}

#[test]
fn writer_refuses_invalid_input() {
    let good = input(2, 2, 3, 2, false, 10);
    let bad = |f: &dyn Fn(&mut TableInput)| {
        let mut i = good.clone();
        f(&mut i);
        write_table(&i).unwrap_err()
    };
    assert_eq!(
        bad(&|i| i.light.clear()),
        WriteError::AxisLength {
            axis: AxisName::Light,
            len: 0
        }
    );
    assert_eq!(
        bad(&|i| i.observer[1] = f64::NAN),
        WriteError::NonFiniteAxis {
            axis: AxisName::Observer,
            index: 1
        }
    );
    assert_eq!(
        bad(&|i| i.camera[2] = f64::INFINITY),
        WriteError::NonFiniteAxis {
            axis: AxisName::Camera,
            index: 2
        }
    );
    // 1e300 overflows f32: non-finite after conversion.
    assert_eq!(
        bad(&|i| i.light[1] = 1e300),
        WriteError::NonFiniteAxis {
            axis: AxisName::Light,
            index: 1
        }
    );
    assert_eq!(
        bad(&|i| i.light[0] = 0.0),
        WriteError::AxisOutOfDomain {
            axis: AxisName::Light,
            index: 0
        }
    );
    assert_eq!(
        bad(&|i| i.observer[0] = -1.0),
        WriteError::AxisOutOfDomain {
            axis: AxisName::Observer,
            index: 0
        }
    );
    assert_eq!(
        bad(&|i| i.camera[0] = 1.0),
        WriteError::AxisOutOfDomain {
            axis: AxisName::Camera,
            index: 0
        }
    );
    assert_eq!(
        bad(&|i| i.camera[2] = i.camera[1]),
        WriteError::NonIncreasingAxis {
            axis: AxisName::Camera,
            index: 2
        }
    );
    assert_eq!(
        bad(&|i| i.light = vec![3.0, 1.0]),
        WriteError::NonIncreasingAxis {
            axis: AxisName::Light,
            index: 1
        }
    );
    // Distinct in f64, equal in f32.
    assert_eq!(
        bad(&|i| i.observer = vec![0.5, 0.5 + 1e-12]),
        WriteError::NonIncreasingAxis {
            axis: AxisName::Observer,
            index: 1
        }
    );
    assert_eq!(bad(&|i| i.triangle_counts.clear()), WriteError::LodCount(0));
    assert_eq!(
        bad(&|i| i.probabilities.pop().map(drop).unwrap_or(())),
        WriteError::ProbabilityCount {
            per_view: false,
            expected: 24,
            found: 23
        }
    );
    assert_eq!(
        bad(&|i| i.per_view = Some(vec![0.0; 5])),
        WriteError::ProbabilityCount {
            per_view: true,
            expected: 24 * 24,
            found: 5
        }
    );
    assert!(matches!(
        bad(&|i| i.probabilities[3] = 1.0 + 1e-9),
        WriteError::ProbabilityOutOfRange {
            view: None,
            index: 3,
            ..
        }
    ));
    assert!(matches!(
        bad(&|i| i.probabilities[4] = -0.1),
        WriteError::ProbabilityOutOfRange {
            view: None,
            index: 4,
            ..
        }
    ));
    assert!(matches!(
        bad(&|i| i.probabilities[5] = f64::NAN),
        WriteError::ProbabilityOutOfRange {
            view: None,
            index: 5,
            ..
        }
    ));
    assert!(matches!(
        bad(&|i| {
            let mut pv = vec![0.5; 24 * 24];
            pv[24 * 7 + 2] = 2.0;
            i.per_view = Some(pv)
        }),
        WriteError::ProbabilityOutOfRange {
            view: Some(7),
            index: 2,
            ..
        }
    ));
    assert_eq!(
        bad(&|i| i.metadata.fov_y_deg = 180.0),
        WriteError::InvalidMetadata("fov_y_deg")
    );
    assert_eq!(
        bad(&|i| i.metadata.viewport_height_px = 0),
        WriteError::InvalidMetadata("viewport_height_px")
    );
    assert_eq!(
        bad(&|i| i.metadata.pixel_pitch_m = f32::NAN),
        WriteError::InvalidMetadata("pixel_pitch_m")
    );
    assert_eq!(
        bad(&|i| i.metadata.alpha = 0.0),
        WriteError::InvalidMetadata("alpha")
    );
    assert_eq!(
        bad(&|i| i.metadata.beta = -1.0),
        WriteError::InvalidMetadata("beta")
    );
    assert_eq!(
        bad(&|i| i.metadata.samples_per_axis = 0),
        WriteError::InvalidMetadata("samples_per_axis")
    );
    // Messages name the part.
    assert!(bad(&|i| i.camera[0] = 0.5)
        .to_string()
        .contains("camera distance"));
}

#[test]
fn error_display_and_error_trait() {
    fn is_error<E: core::error::Error + Copy>(_: E) {}
    is_error(TableError::Truncated);
    assert!(TableError::UnsupportedVersion(7).to_string().contains('7'));
    assert!(TableError::ChecksumMismatch
        .to_string()
        .contains("checksum"));
}
