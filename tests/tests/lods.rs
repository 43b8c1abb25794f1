//! Perceptual LOD generation end to end (`facetlod_bake::generate`, issue 12) on the shared spot (5,856
//! triangles, a texture and UV seams): generate LODs for three target distances, bake the
//! generated chain's own table over the search's cells, and check with the runtime crate that
//! it picks LOD k at `D_k` — the chain switches where it was asked to.

use facetlod_bake::bake::{bake_chain, NoProgress};
use facetlod_bake::config::{BakeSettings, Preset};
use facetlod_bake::generate::{generate, LodsSettings};
use facetlod_bake::scene;
use facetlod_e2e::shared_model;
use facetlod_runtime::{Query, Selector};

#[test]
fn the_generated_chains_own_table_selects_lod_k_at_d_k() {
    let Some(path) = shared_model("spot.glb") else {
        return;
    };
    let loaded = scene::load(&path).unwrap();
    // The preview grid on 6 of the 24 views (CI time); the search and the table use the same.
    let bake = BakeSettings {
        views: vec![0, 4, 9, 13, 18, 22],
        ..Preset::Preview.settings()
    };
    let settings = LodsSettings {
        distances: vec![16.0, 48.0, 128.0],
        ..LodsSettings::new(bake)
    };
    let recompute = loaded.stats.file_normals == 0;
    let g = generate(&loaded.model, recompute, &settings, 0, &NoProgress).unwrap();
    assert_eq!(g.lods().count(), 3, "{:?}", g.report_lines());
    let counts: Vec<usize> = g.lods().map(|(m, _)| m.triangle_count()).collect();
    assert!(counts.windows(2).all(|w| w[1] < w[0]), "{counts:?}");
    // Every generated LOD keeps the model's UVs (spot is textured).
    assert!(g.lods().all(|(m, _)| m.uvs.len() == m.positions.len()));
    let (table_settings, _) = settings.table_settings().unwrap();
    let chain = g.chain("spot");
    let baked = bake_chain("spot", &chain, &table_settings, [0; 32], 0, &NoProgress).unwrap();
    let selector = Selector::open(&baked.bytes).unwrap();
    let tau = settings.threshold as f32;
    for (k, &d) in settings.distances.iter().enumerate() {
        let q = Query::new(settings.light as f32, settings.observer as f32, d as f32);
        let s = selector.select(&q, tau);
        assert_eq!(
            s.lod,
            k + 1,
            "at D = {d}: LOD {} with P = {} ({:?})",
            s.lod,
            s.probability,
            g.report_lines()
        );
    }
}
