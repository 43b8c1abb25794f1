//! Writer → reader round trips on several table shapes, and the writer's refusals.
#![cfg(feature = "std")]
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use facetlod_tables::{
    write_table, Aggregator, AxisName, LightDirection, Metadata, Shading, Table, TableError,
    TableInput, ViewAggregation, WriteError, ALL_VIEWS, FORMAT_VERSION, HEADER_SIZE,
    REFINEMENT_CONVERGED, REFINEMENT_EXACT, REFINEMENT_NONE, REFINEMENT_SPEC, VIEW_COUNT,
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
            masking_channels: seed % 2 == 1,
            edge_samples: 512,
            refinement_rule: REFINEMENT_SPEC,
            edge_tolerance: 0.0,
            light: LightDirection::Object([0.25, -1.5, 3.0]),
            ambient: 0.125,
            background: 0.5,
            eccentricity_deg: 7.5,
            pooling_sigma_deg: 0.45,
            masking_exponent: 0.6,
            // Per-view tables need all 24 views.
            view_mask: if per_view { ALL_VIEWS } else { 0x00A5_0F01 },
            edge_span: 0.0625,
            edge_difference: 0.03125,
            texture: Some(facetlod_tables::PerlinTexture {
                frequency: 3.0,
                contrast: 0.25,
                seed: seed as u32,
                stretch: [0.0, 0.0, 2.0],
            }),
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
    // The stored u16 (P = q / 65535 in f32 recovers q exactly).
    let stored = |view: Option<usize>, l: usize, o: usize, c: usize, lod: usize| {
        t.probability(view, l, o, c, lod)
            .map(|p| (f64::from(p) * 65535.0).round() as u16)
    };
    let mut i = 0;
    for l in 0..nl {
        for o in 0..no {
            for c in 0..nc {
                for lod in 0..nlod {
                    let expect = q(inp.probabilities[i]);
                    assert_eq!(stored(None, l, o, c, lod), Some(expect));
                    // Quantisation error ≤ half a step.
                    let p = t.probability(None, l, o, c, lod).unwrap();
                    assert!((f64::from(p) - inp.probabilities[i]).abs() <= 0.5 / 65535.0 + 1e-7);
                    if let Some(pv) = &inp.per_view {
                        for v in 0..VIEW_COUNT {
                            let want = q(pv[v * nl * no * nc * nlod + i]);
                            assert_eq!(stored(Some(v), l, o, c, lod), Some(want));
                        }
                    } else {
                        assert_eq!(stored(Some(0), l, o, c, lod), None);
                    }
                    i += 1;
                }
            }
        }
    }
    // Out of range indices give None, never a panic.
    assert_eq!(stored(None, nl, 0, 0, 0), None);
    assert_eq!(stored(None, 0, no, 0, 0), None);
    assert_eq!(stored(None, 0, 0, nc, 0), None);
    assert_eq!(stored(None, 0, 0, 0, nlod), None);
    assert_eq!(stored(Some(VIEW_COUNT), 0, 0, 0, 0), None);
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
    assert_eq!(t.version(), 2);
    assert_eq!(FORMAT_VERSION, 2);
    assert_eq!(HEADER_SIZE, 192);
}

#[test]
fn defaults_are_the_spec_defaults() {
    let m = Metadata::default();
    assert_eq!((m.fov_y_deg, m.viewport_height_px), (60.0, 1080));
    assert_eq!(m.pixel_pitch_m, 0.000_277);
    assert_eq!((m.shading, m.alpha, m.beta), (Shading::Phong, 1.0, 3.5));
    assert_eq!(m.aggregator, Aggregator::Detect);
    assert_eq!(m.view_aggregation, ViewAggregation::Mean);
    assert_eq!((m.samples_per_axis, m.masking), (2, false));
    assert_eq!((m.edge_samples, m.refinement_rule), (256, 1));
    assert_eq!(m.light, LightDirection::Headlight);
    assert_eq!((m.ambient, m.background), (0.0, 0.18));
    assert_eq!((m.eccentricity_deg, m.pooling_sigma_deg), (0.0, 0.3));
    assert_eq!(m.masking_exponent, 0.7);
    assert_eq!((m.view_mask, m.rendered_view_count()), (0xFF_FFFF, 24));
    assert_eq!((m.edge_span, m.edge_difference), (0.05, 0.025));
    assert_eq!(m.content_hash, [0; 32]);
    assert_eq!(m.invalid_field(), None);
}

#[test]
fn every_new_field_round_trips() {
    // Each version-2 field on its own, away from its default, and the light in all three kinds.
    let base = input(2, 1, 2, 2, false, 11);
    type Edit = fn(&mut Metadata);
    let variants: &[(&str, Edit)] = &[
        ("edge_samples", |m| m.edge_samples = 1),
        ("edge_samples max", |m| m.edge_samples = u32::MAX),
        ("no refinement", |m| {
            m.edge_samples = 0;
            m.refinement_rule = REFINEMENT_NONE;
        }),
        ("stopping rule", |m| {
            m.refinement_rule = REFINEMENT_CONVERGED;
            m.edge_tolerance = 0.008;
        }),
        ("exact coverage", |m| {
            m.refinement_rule = REFINEMENT_EXACT;
            m.edge_tolerance = 0.008;
        }),
        ("exact coverage, exhaustive sampling", |m| {
            m.refinement_rule = REFINEMENT_EXACT;
            m.edge_tolerance = 0.0;
        }),
        ("headlight", |m| m.light = LightDirection::Headlight),
        ("camera light", |m| {
            m.light = LightDirection::Camera([0.0, 0.0, 1.0])
        }),
        ("object light", |m| {
            m.light = LightDirection::Object([-1e-30, 0.0, 0.0])
        }),
        ("ambient", |m| m.ambient = 3.25),
        ("background", |m| m.background = 0.0),
        ("eccentricity", |m| m.eccentricity_deg = 20.0),
        ("pooling", |m| m.pooling_sigma_deg = 1e-3),
        ("masking exponent", |m| m.masking_exponent = 0.0),
        ("one view", |m| m.view_mask = 1 << 23),
        ("other view", |m| m.view_mask = 1),
        ("all views", |m| m.view_mask = ALL_VIEWS),
        ("edge span", |m| m.edge_span = 0.0),
        ("edge difference", |m| m.edge_difference = 1e6),
    ];
    for (name, f) in variants {
        let mut inp = base.clone();
        f(&mut inp.metadata);
        let bytes = write_table(&inp).unwrap_or_else(|e| panic!("{name}: {e}"));
        let t = Table::open(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(t.metadata(), inp.metadata, "{name}");
        let m = t.metadata();
        assert_eq!(
            m.rendered_view_count(),
            inp.metadata.view_mask.count_ones(),
            "{name}"
        );
        for v in 0..VIEW_COUNT {
            assert_eq!(
                m.renders_view(v),
                inp.metadata.view_mask & (1 << v) != 0,
                "{name}"
            );
        }
        assert!(!m.renders_view(VIEW_COUNT));
    }
}

#[test]
fn header_layout_matches_the_format_document() {
    // Offsets of docs/table-format.md, checked on real bytes.
    let inp = input(2, 3, 4, 5, false, 9);
    let b = write_table(&inp).unwrap();
    let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    assert_eq!(&b[0..8], b"FACETLOD");
    assert_eq!(u16::from_le_bytes([b[8], b[9]]), 2);
    assert_eq!(u16::from_le_bytes([b[10], b[11]]), 192);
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
    assert_eq!(&b[60..64], &[1, 3, 1, 2]); // …, masking 2: per channel (seed 9 is odd)
    assert_eq!(u32_at(64), 3);
    // Version 2's fields.
    assert_eq!(u32_at(68), 512); // edge_samples
    assert_eq!(&b[72..76], &[1, 2, 0, 0]); // refinement rule 1, object-space light, zero
    assert_eq!((f32_at(76), f32_at(80), f32_at(84)), (0.25, -1.5, 3.0));
    assert_eq!((f32_at(88), f32_at(92)), (0.125, 0.5)); // ambient, background
    assert_eq!((f32_at(96), f32_at(100)), (7.5, 0.45)); // eccentricity, pooling σ
    assert_eq!(f32_at(104), 0.6); // masking exponent
    assert_eq!(u32_at(108), 0x00A5_0F01); // view mask
    assert_eq!((f32_at(112), f32_at(116)), (0.0625, 0.03125)); // edge rule thresholds
    assert_eq!(&b[120..124], &[1, 0, 0, 0]); // texture kind 1 (Perlin), zero
    assert_eq!(u32_at(124), 9); // texture seed
    assert_eq!((f32_at(128), f32_at(132)), (3.0, 0.25)); // frequency, contrast
    assert_eq!((f32_at(136), f32_at(140), f32_at(144)), (0.0, 0.0, 2.0)); // stretch
    assert!(b[148..160].iter().all(|&x| x == 0)); // reserved
    assert_eq!(&b[160..192], &inp.metadata.content_hash);
    assert_eq!(f32_at(192), 1.0); // first light value
    let tri = 192 + 4 * (2 + 3 + 4);
    assert_eq!(u32_at(tri), 10_000);
    let prob = tri + 4 * 5;
    let p1 = u16::from_le_bytes([b[prob + 2], b[prob + 3]]);
    assert_eq!(p1, (inp.probabilities[1] * 65535.0).round() as u16);
    let end = prob + 2 * 2 * 3 * 4 * 5;
    assert_eq!(b.len(), end.div_ceil(8) * 8 + 8);
    let sum = u64::from_le_bytes(b[b.len() - 8..].try_into().unwrap());
    assert_eq!(sum, xxhash_rust::xxh3::xxh3_64(&b[..b.len() - 8]));

    // The headlight stores kind 0 and an all-zero direction; a camera-space light kind 1.
    let mut inp = input(1, 1, 1, 1, false, 9);
    inp.metadata.light = LightDirection::Headlight;
    let b = write_table(&inp).unwrap();
    assert_eq!(b[73], 0);
    assert!(b[76..88].iter().all(|&x| x == 0));
    inp.metadata.light = LightDirection::Camera([1.0, 2.0, -4.0]);
    let b = write_table(&inp).unwrap();
    assert_eq!(b[73], 1);
    assert_eq!(f32::from_le_bytes(b[84..88].try_into().unwrap()), -4.0);
}

#[test]
fn writer_refuses_invalid_input() {
    let mut good = input(2, 2, 3, 2, false, 10);
    // The cases below that add per-view values need all 24 views.
    good.metadata.view_mask = ALL_VIEWS;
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
    // Version 2's fields.
    let meta = |f: &dyn Fn(&mut Metadata)| bad(&|i| f(&mut i.metadata));
    let invalid = WriteError::InvalidMetadata;
    assert_eq!(meta(&|m| m.refinement_rule = 2), invalid("refinement_rule"));
    assert_eq!(
        meta(&|m| m.refinement_rule = REFINEMENT_NONE),
        invalid("refinement_rule")
    );
    assert_eq!(meta(&|m| m.edge_samples = 0), invalid("refinement_rule"));
    // The stopping rule's tolerance: 0 exactly without it, finite > 0 with it.
    assert_eq!(
        meta(&|m| m.edge_tolerance = 0.008),
        invalid("refinement_rule")
    );
    for x in [0.0, -0.0, -1e-3, f32::NAN, f32::INFINITY] {
        assert_eq!(
            meta(&|m| {
                m.refinement_rule = REFINEMENT_CONVERGED;
                m.edge_tolerance = x;
            }),
            invalid("refinement_rule")
        );
    }
    // Exact coverage: its sampled pixels' tolerance finite ≥ 0; never without edge samples;
    // no rule past it.
    for x in [-1e-3, f32::NAN, f32::INFINITY] {
        assert_eq!(
            meta(&|m| {
                m.refinement_rule = REFINEMENT_EXACT;
                m.edge_tolerance = x;
            }),
            invalid("refinement_rule")
        );
    }
    assert_eq!(
        meta(&|m| {
            m.refinement_rule = REFINEMENT_EXACT;
            m.edge_samples = 0;
        }),
        invalid("refinement_rule")
    );
    assert_eq!(
        meta(&|m| m.refinement_rule = REFINEMENT_EXACT + 1),
        invalid("refinement_rule")
    );
    for v in [
        [0.0, 0.0, 0.0],
        [-0.0, 0.0, 0.0],
        [f32::NAN, 1.0, 0.0],
        [0.0, f32::INFINITY, 0.0],
    ] {
        assert_eq!(
            meta(&|m| m.light = LightDirection::Camera(v)),
            invalid("light_direction")
        );
        assert_eq!(
            meta(&|m| m.light = LightDirection::Object(v)),
            invalid("light_direction")
        );
    }
    for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1.0, -1e-30] {
        assert_eq!(meta(&|m| m.ambient = x), invalid("ambient"));
        assert_eq!(meta(&|m| m.background = x), invalid("background"));
        assert_eq!(
            meta(&|m| m.eccentricity_deg = x),
            invalid("eccentricity_deg")
        );
        assert_eq!(
            meta(&|m| m.pooling_sigma_deg = x),
            invalid("pooling_sigma_deg")
        );
        assert_eq!(
            meta(&|m| m.masking_exponent = x),
            invalid("masking_exponent")
        );
        assert_eq!(meta(&|m| m.edge_span = x), invalid("edge_span"));
        assert_eq!(meta(&|m| m.edge_difference = x), invalid("edge_difference"));
    }
    assert_eq!(
        meta(&|m| m.pooling_sigma_deg = 0.0),
        invalid("pooling_sigma_deg")
    );
    assert_eq!(meta(&|m| m.view_mask = 0), invalid("view_mask"));
    assert_eq!(meta(&|m| m.view_mask = 1 << 24), invalid("view_mask"));
    assert_eq!(
        meta(&|m| m.view_mask = ALL_VIEWS | 1 << 31),
        invalid("view_mask")
    );
    // Per-view values need all 24 views.
    assert_eq!(
        bad(&|i| {
            i.metadata.view_mask = ALL_VIEWS & !(1 << 5);
            i.per_view = Some(vec![0.5; 24 * 24]);
        }),
        invalid("view_mask")
    );
    assert!(meta(&|m| m.view_mask = 0).to_string().contains("view_mask"));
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
    // A version-1 table was written by an older facetlod: the message says to rebake it.
    let old = TableError::UnsupportedVersion(1).to_string();
    assert!(old.contains("version 1"), "{old}");
    assert!(old.contains("older"), "{old}");
    assert!(old.contains("rebake it with this facetlod"), "{old}");
    let newer = TableError::UnsupportedVersion(3).to_string();
    assert!(newer.contains("newer"), "{newer}");
    assert!(TableError::BadHeaderSize.to_string().contains("192"));
    assert!(TableError::ChecksumMismatch
        .to_string()
        .contains("checksum"));
}

#[test]
fn format_limits_are_enforced_by_the_writer_and_the_reader() {
    use facetlod_tables::{MAX_AXIS_LEN, MAX_LODS};
    // At the limits: 32 points on every axis, 16 LODs.
    let mut inp = input(1, 1, 1, MAX_LODS, false, 12);
    inp.light = (0..MAX_AXIS_LEN).map(|i| 1.0 + i as f64).collect();
    inp.camera = (0..MAX_AXIS_LEN).map(|i| 2.0 + i as f64).collect();
    inp.observer = (0..MAX_AXIS_LEN).map(|i| 0.1 + i as f64).collect();
    inp.probabilities = vec![0.5; MAX_AXIS_LEN.pow(3) * MAX_LODS];
    let bytes = write_table(&inp).unwrap();
    let t = Table::open(&bytes).unwrap();
    assert_eq!(
        (t.lod_count(), t.camera_axis().len()),
        (MAX_LODS, MAX_AXIS_LEN)
    );
    // One more is refused by the writer, naming the axis and the limit.
    let mut over = inp.clone();
    over.camera.push(100.0);
    let e = write_table(&over).unwrap_err();
    assert_eq!(
        e,
        WriteError::AxisLength {
            axis: AxisName::Camera,
            len: MAX_AXIS_LEN + 1
        }
    );
    assert!(e.to_string().contains("need 1 to 32"), "{e}");
    let mut over = inp.clone();
    over.triangle_counts.push(1);
    assert_eq!(
        write_table(&over).unwrap_err(),
        WriteError::LodCount(MAX_LODS + 1)
    );
    // And by the reader, after the checksum: a count over the limit is `OverLimit`.
    let small = write_table(&input(2, 2, 2, 2, false, 13)).unwrap();
    for (at, n) in [
        (20, MAX_LODS + 1),
        (24, MAX_AXIS_LEN + 1),
        (28, 1000),
        (32, u32::MAX as usize),
    ] {
        let mut b = small.clone();
        b[at..at + 4].copy_from_slice(&(n as u32).to_le_bytes());
        let body = b.len() - 8;
        let sum = xxhash_rust::xxh3::xxh3_64(&b[..body]);
        b[body..].copy_from_slice(&sum.to_le_bytes());
        let e = Table::open(&b).unwrap_err();
        assert_eq!(e, TableError::OverLimit, "count at {at} = {n}");
        assert!(e.to_string().contains("more than 32 points"), "{e}");
    }
}
