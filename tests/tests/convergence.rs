//! Convergence of the sampler (SPEC §1, "Sampling — a converged box filter"): doubling the
//! refinement's sample count `S_edge` must change no table cell by more than 0.05 on the
//! built-in cylinder chain (whose axis-aligned silhouettes are the worst case for any sampler)
//! and by more than 0.02 on the Stanford bunny's chain, both on the preview grid. A table that
//! still moves when the sampler gets better measures the sampler, not the faceting.
//!
//! The default sampler stops refining a pixel once its estimate has converged (the stopping
//! rule, `docs/rendering.md`), so doubling its `S_edge` alone could hide an early stop that
//! errs. The tests compare it with the sampler made better in both ways at once: twice the
//! samples and no stopping rule (every discontinuous pair to all of them).
//!
//! The demo's table is baked on all 24 views, as a user bakes it. The bunny's is baked on 6 of
//! them (spread over the sphere) to stay within CI's time: a mean over fewer views averages less
//! noise away, so that is the stricter check; `FACETLOD_ALL_VIEWS=1` bakes all 24. Measured
//! (2026-12-17, `S_edge` = 512 with the stopping rule against 1024 without): demo 0.039 (the
//! same as 512 without the rule), bunny on the 6 views 0.017 (the same).

use facetlod_bake::bake::{bake_chain, load_chain, ChainSource, LodSource, NoProgress};
use facetlod_bake::config::{BakeSettings, Preset};
use facetlod_e2e::shared_model;
use facetlod_tables::Table;

/// The largest change of any cell (every LOD, light, observer and camera distance) between two
/// tables of the same grid, with the cell where it happens.
fn largest_change(a: &[u8], b: &[u8]) -> (f32, String) {
    let (a, b) = (
        Table::open(a).expect("table a"),
        Table::open(b).expect("table b"),
    );
    let mut worst = (0.0f32, String::new());
    for l in 0..a.light_axis().len() {
        for o in 0..a.observer_axis().len() {
            for c in 0..a.camera_axis().len() {
                for lod in 0..a.lod_count() {
                    let pa = a.probability(None, l, o, c, lod).expect("cell");
                    let pb = b.probability(None, l, o, c, lod).expect("cell");
                    if (pa - pb).abs() > worst.0 {
                        worst = (
                            (pa - pb).abs(),
                            format!(
                                "LOD {lod} L {} d {} D {}: {pa:.4} vs {pb:.4}",
                                a.light_axis().get(l).unwrap_or(f32::NAN),
                                a.observer_axis().get(o).unwrap_or(f32::NAN),
                                a.camera_axis().get(c).unwrap_or(f32::NAN),
                            ),
                        );
                    }
                }
            }
        }
    }
    worst
}

/// Bakes `source` with `base` (the default sampler) and with `2 · S_edge` samples and no
/// stopping rule; the largest change.
fn doubling(source: &ChainSource, base: BakeSettings) -> (f32, String) {
    let chain = load_chain(source, &Default::default()).expect("chain");
    let bake = |s: &BakeSettings| {
        bake_chain("convergence", &chain, s, [0; 32], 0, &NoProgress)
            .expect("bake")
            .bytes
    };
    assert!(
        base.edge_tolerance > 0.0,
        "the default sampler has a stopping rule"
    );
    let better = BakeSettings {
        edge_samples: 2 * base.edge_samples,
        edge_tolerance: 0.0,
        ..base.clone()
    };
    let (a, b) = (bake(&base), bake(&better));
    largest_change(&a, &b)
}

/// The preview preset, on 6 spread views unless `FACETLOD_ALL_VIEWS=1`.
fn preview() -> BakeSettings {
    let all = std::env::var("FACETLOD_ALL_VIEWS").is_ok_and(|v| v == "1");
    BakeSettings {
        views: if all {
            (0..24).collect()
        } else {
            vec![0, 5, 10, 13, 18, 23]
        },
        ..Preset::Preview.settings()
    }
}

#[test]
fn doubling_the_edge_samples_changes_the_demo_preview_table_by_at_most_0_05() {
    let (change, cell) = doubling(&ChainSource::Demo, Preset::Preview.settings());
    println!("demo preview table, S_edge ×2 without the stopping rule: largest change {change:.4} at {cell}");
    assert!(change <= 0.05, "largest change {change} at {cell}");
}

#[test]
fn doubling_the_edge_samples_changes_the_bunny_preview_table_by_at_most_0_02() {
    let Some(model) = shared_model("stanford-bunny.glb") else {
        return;
    };
    let mut lods = Vec::new();
    for r in ["0.5", "0.25", "0.1", "0.03"] {
        let Some(p) = shared_model(&format!("stanford-bunny-{r}.glb")) else {
            return;
        };
        lods.push(p);
    }
    let source = ChainSource::Files {
        model,
        lods: LodSource::Files(lods),
        reference: None,
    };
    let (change, cell) = doubling(&source, preview());
    println!("bunny preview table, S_edge ×2 without the stopping rule: largest change {change:.4} at {cell}");
    assert!(change <= 0.02, "largest change {change} at {cell}");
}
