//! Another display's pixel pitch by equal pixels per degree (SPEC §4): a table baked for a
//! 27-inch 4K panel (p′ = 0.155 mm) against the default-pitch table (0.277 mm) queried at
//! `d_table = d · p_table / p′` through the runtime's `Display`. The renders are the same; only
//! the CSF's accommodation term `r_a = 0.856·d^0.14` sees the other distance, so the converted
//! query must be close, and much closer than ignoring the pitch (`docs/runtime.md`).

use facetlod_bake::bake::NoProgress;
use facetlod_bake::bake::{bake_chain, load_chain, Chain, ChainSource, LodSource};
use facetlod_bake::config::{BakeSettings, Preset};
use facetlod_runtime::{Display, Query, Selector};

const FINE_PITCH: f64 = 0.000_155;
const OBSERVERS: [f64; 3] = [0.3, 0.6, 1.0];

/// The preview grid cut for CI: 2 lights, 3 observer distances, 5 camera distances, H = 240,
/// 6 views spread over the sphere; `pitch` and the observer axis as given.
fn settings(pitch: f64, observers: Vec<f64>) -> BakeSettings {
    BakeSettings {
        lights: vec![10.0, 100.0],
        observer_distances: observers,
        camera_distances: vec![2.0, 4.0, 8.0, 16.0, 32.0],
        viewport_height: 240,
        views: vec![0, 5, 10, 13, 18, 23],
        pixel_pitch: pitch,
        ..Preset::Preview.settings()
    }
}

/// The largest difference between the fine-pitch table and the default one queried (a) at the
/// converted observer distance, (b) at the same distance (ignoring the pitch), over every grid
/// point and LOD; (b) only where the same distance is inside the default table's axis.
fn errors(chain: &Chain, name: &str) -> (f32, f32) {
    let default_pitch = Preset::Preview.settings().pixel_pitch;
    // The default table's observer axis holds the converted distances (in the runtime's f32),
    // plus the fine axis's own points for the naive comparison.
    let ratio = (default_pitch as f32 / FINE_PITCH as f32) as f64;
    let mut axis: Vec<f64> = OBSERVERS.iter().map(|d| d * ratio).collect();
    axis.extend(OBSERVERS);
    axis.sort_by(f64::total_cmp);
    let fine = bake_chain(
        name,
        chain,
        &settings(FINE_PITCH, OBSERVERS.to_vec()),
        [0; 32],
        0,
        &NoProgress,
    )
    .expect("fine-pitch bake");
    let base = bake_chain(
        name,
        chain,
        &settings(default_pitch, axis),
        [0; 32],
        0,
        &NoProgress,
    )
    .expect("default-pitch bake");
    let (fine, base) = (
        Selector::open(&fine.bytes).unwrap(),
        Selector::open(&base.bytes).unwrap(),
    );
    let display = Display::new(FINE_PITCH as f32, 200.0);
    let (mut converted, mut naive) = (0.0f32, 0.0f32);
    for &l in &[10.0f32, 100.0] {
        for &d in &OBSERVERS {
            for &cam in &[2.0f32, 4.0, 8.0, 16.0, 32.0] {
                let d = d as f32;
                let q = base.display_query(&display, d, l, cam);
                assert!((q.observer_distance / d - ratio as f32).abs() < 1e-5);
                for lod in 0..fine.lod_count() {
                    let truth = fine.probability(lod, &Query::new(l, d, cam)).unwrap();
                    let conv = base.probability(lod, &q).unwrap();
                    assert!(!truth.outside_grid && !conv.outside_grid);
                    converted = converted.max((truth.probability - conv.probability).abs());
                    let same = base.probability(lod, &Query::new(l, d, cam)).unwrap();
                    naive = naive.max((truth.probability - same.probability).abs());
                }
            }
        }
    }
    eprintln!("{name}: pitch 0.155 mm vs the 0.277 mm table: converted max |ΔP| = {converted:.4}, ignoring the pitch {naive:.4}");
    (converted, naive)
}

#[test]
fn another_pitch_converts_by_equal_pixels_per_degree() {
    let lods = facetlod_bake::procedural::cylinder_chain(&facetlod_bake::bake::DEMO_SEGMENTS);
    let chain = Chain {
        names: lods.iter().map(|m| m.name.clone()).collect(),
        lods,
        reference: None,
        warnings: Vec::new(),
        notes: Vec::new(),
    };
    let (converted, naive) = errors(&chain, "demo");
    // Only r_a = 0.856·d^0.14 differs: at 1.79× the distance it is 8 % larger, which shifts the
    // CSF a little; measured max |ΔP| 0.086 on this grid (SPEC §4's held-out figure: 0.06 at a
    // switch), bounded at 0.12 for sampling noise across machines. Ignoring the pitch is off by
    // far more (measured 0.69: the 4K panel has 1.79× the pixels per degree).
    assert!(converted <= 0.12, "converted {converted}");
    assert!(
        naive >= 5.0 * converted,
        "naive {naive} vs converted {converted}"
    );
}

#[test]
fn another_pitch_converts_on_a_scanned_model() {
    let Some(model) = facetlod_bake::test_util::shared_model("stanford-bunny.glb") else {
        return;
    };
    let Some(lod) = facetlod_bake::test_util::shared_model("stanford-bunny-0.1.glb") else {
        return;
    };
    let chain = load_chain(
        &ChainSource::Files {
            model,
            lods: LodSource::Files(vec![lod]),
            reference: None,
        },
        &Default::default(),
    )
    .expect("bunny loads");
    let (converted, naive) = errors(&chain, "bunny");
    // Measured 0.077 converted, 0.80 ignoring the pitch (bounds as for the demo).
    assert!(converted <= 0.12, "converted {converted}");
    assert!(
        naive >= 5.0 * converted,
        "naive {naive} vs converted {converted}"
    );
}
