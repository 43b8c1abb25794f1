//! Tests of perceptual LOD generation: the search against a known switch point (a synthetic
//! score with a closed-form crossing, and the real metric against an independent sweep), a
//! distance too close for any simplification, determinism, and the written files.

use super::pack::{chain_glb, lod_glb, Pack};
use super::*;
use crate::chain::LodChain;
use crate::config::Preset;
use crate::scene::{LoadOptions, Material, Texture};

/// Small, fast settings: H = 160, 6 of the 24 views, 32 samples per edge pixel. The search
/// does not depend on the resolution; these keep each evaluation near 0.1 s.
fn fast_settings(distances: &[f64], threshold: f64) -> LodsSettings {
    let bake = BakeSettings {
        viewport_height: 160,
        edge_samples: 32,
        views: vec![0, 4, 8, 12, 16, 20],
        ..Preset::Preview.settings()
    };
    LodsSettings {
        distances: distances.to_vec(),
        threshold,
        ..LodsSettings::new(bake)
    }
}

/// The real score of `candidate` at `D` (what [`generate`] uses), without the early stop.
fn real_probability(lod0: &Model, candidate: &Model, settings: &LodsSettings, d: f64) -> f64 {
    let chain = Chain {
        names: vec!["LOD 0".into(), "candidate".into()],
        lods: vec![lod0.clone(), candidate.clone()],
        reference: None,
        warnings: Vec::new(),
        notes: Vec::new(),
    };
    crate::engine::probabilities("test", &chain, &settings.probe(d), &NoProgress).unwrap()[1]
}

#[test]
fn the_search_finds_a_closed_form_switch_point() {
    // P(T) = logistic(−4 (ln T − ln T*) + logit τ): exactly τ at T* and decreasing, so the
    // coarsest mesh meeting τ has T* triangles (up to what meshopt can hit).
    let lod0 = crate::procedural::icosphere(4); // 5120 triangles
    let tau = 0.25;
    for t_star in [60.0f64, 700.0, 3000.0] {
        let settings = LodsSettings {
            max_evaluations: 20,
            ..fast_settings(&[10.0], tau)
        };
        let mut calls = 0;
        let mut score = |m: &Model, _d: f64| -> Result<Scored, LodsError> {
            calls += 1;
            let x = -4.0 * ((m.triangle_count() as f64).ln() - t_star.ln()) + logit(tau);
            Ok(Scored {
                probability: 1.0 / (1.0 + (-x).exp()),
                lower_bound: false,
            })
        };
        let g = search_all(&lod0, false, &settings, &NoProgress, &mut score).unwrap();
        let (m, step) = g.lods().next().expect("an LOD");
        let t = m.triangle_count() as f64;
        let p = step.chosen.unwrap().probability;
        assert!(p <= tau, "T* = {t_star}: chosen P {p}");
        // P ≤ τ means T ≥ T*; and within the search's tolerance above it (10 % in triangles,
        // twice for the simplifier landing beside its target; the probability tolerance, 0.02
        // below τ, is 2.7 % in triangles at this slope).
        assert!(
            t >= t_star && t <= t_star * (1.0 + settings.tolerance).powi(2),
            "T* = {t_star}: found {t}"
        );
        assert!(calls <= settings.max_evaluations, "{calls} evaluations");
    }
}

#[test]
fn the_search_agrees_with_an_independent_sweep_of_the_real_metric() {
    // An icosphere at D = 6: the metric's own crossing of τ, found by scoring a ladder of
    // simplifications 10 % apart, is where the search must end (within the ladder's spacing
    // and the search's tolerance).
    let lod0 = crate::procedural::icosphere(4);
    let (d, tau) = (6.0, 0.25);
    let settings = fast_settings(&[d], tau);
    let ladder: Vec<(usize, f64)> = (0..)
        .map(|i| (24.0 * 1.1f64.powi(i)).round() as usize)
        .take_while(|&t| t < lod0.triangle_count())
        .map(|t| {
            let m = simplify_to(&lod0, t, &settings.simplify, false).model;
            (
                m.triangle_count(),
                real_probability(&lod0, &m, &settings, d),
            )
        })
        .collect();
    // The known switch point: the coarsest rung from which every finer rung meets τ.
    let switch = ladder
        .iter()
        .rev()
        .take_while(|(_, p)| *p <= tau)
        .last()
        .map(|&(t, _)| t)
        .expect("the finest rungs meet τ");
    assert!(
        ladder.iter().any(|(_, p)| *p > tau),
        "the coarse rungs are visible: {ladder:?}"
    );
    let g = generate(&lod0, false, &settings, 0, &NoProgress).unwrap();
    let (m, step) = g.lods().next().expect("an LOD");
    let t = m.triangle_count() as f64;
    // The search's value is the metric's (no stale or aggregated number).
    let p = real_probability(&lod0, m, &settings, d);
    assert!(p <= tau && (p - step.chosen.unwrap().probability).abs() < 1e-12);
    let (lo, hi) = (switch as f64 / 1.25, switch as f64 * 1.25);
    assert!(
        t >= lo && t <= hi,
        "search {t} vs sweep {switch} (ladder {ladder:?}, evaluations {:?})",
        step.evaluations
    );
}

#[test]
fn a_distance_too_close_keeps_the_finer_lod_and_says_so() {
    // At D = 1.5 the sphere fills the view: no simplification is invisible at τ = 0.001.
    let lod0 = crate::procedural::icosphere(3);
    let settings = fast_settings(&[1.5, 200.0], 0.001);
    let g = generate(&lod0, false, &settings, 0, &NoProgress).unwrap();
    assert!(g.steps[0].lod.is_none(), "{:?}", g.steps[0].evaluations);
    assert!(!g.steps[0].evaluations.is_empty());
    assert!(g.steps[0]
        .evaluations
        .iter()
        .all(|e| e.probability > settings.threshold));
    let w = g.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("D = 1.5") && w[0].contains("LOD 0 stays in use"),
        "{w:?}"
    );
    // The chain has no LOD for that distance: nothing coarse where it would be seen.
    let chain = g.chain("sphere");
    assert_eq!(chain.lods.len(), 1 + g.lods().count());
    assert!(chain
        .lods
        .iter()
        .skip(1)
        .all(|m| { m.triangle_count() < lod0.triangle_count() }));
}

#[test]
fn generation_is_deterministic_whatever_the_thread_count() {
    let lod0 = crate::procedural::cylinder(96, true);
    let settings = LodsSettings {
        max_evaluations: 4,
        ..fast_settings(&[8.0, 32.0], 0.25)
    };
    let a = generate(&lod0, false, &settings, 1, &NoProgress).unwrap();
    let b = generate(&lod0, false, &settings, 2, &NoProgress).unwrap();
    let files = |g: &Generation| chain_glb(&g.chain("c").lods, "c", Pack::Nodes);
    assert_eq!(files(&a), files(&b));
    let ev = |g: &Generation| -> Vec<Vec<Evaluation>> {
        g.steps.iter().map(|s| s.evaluations.clone()).collect()
    };
    assert_eq!(ev(&a), ev(&b));
}

#[test]
fn settings_out_of_range_are_named() {
    let s = fast_settings(&[8.0], 0.25);
    for (bad, word) in [
        (
            LodsSettings {
                distances: vec![],
                ..s.clone()
            },
            "no target",
        ),
        (
            LodsSettings {
                distances: vec![8.0, 4.0],
                ..s.clone()
            },
            "increasing",
        ),
        (
            LodsSettings {
                distances: vec![0.5],
                ..s.clone()
            },
            "> 1",
        ),
        (
            LodsSettings {
                threshold: 1.5,
                ..s.clone()
            },
            "threshold",
        ),
        (
            LodsSettings {
                max_evaluations: 0,
                ..s.clone()
            },
            "evaluations",
        ),
    ] {
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains(word), "{e}");
    }
}

fn temp(tag: &str, bytes: &[u8]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("facetlod-lods-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(tag);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn written_chains_load_back_as_the_same_chain() {
    let lods: Vec<Model> = [4u32, 3, 2]
        .iter()
        .map(|&s| crate::procedural::icosphere(s))
        .collect();
    let counts: Vec<usize> = lods.iter().map(Model::triangle_count).collect();
    let load = LoadOptions::default();
    let nodes = temp("nodes.glb", &chain_glb(&lods, "ball", Pack::Nodes));
    let c = LodChain::from_named_nodes(&nodes, None, &load).unwrap();
    assert_eq!(c.triangle_counts(), counts);
    let msft = temp("msft.glb", &chain_glb(&lods, "ball", Pack::MsftLod));
    let c = LodChain::from_msft_lod(&msft, None, &load).unwrap();
    assert_eq!(c.triangle_counts(), counts);
    // One file: positions, normals, UVs and the material's luminance and texture come back.
    let mut m = crate::procedural::uv_sphere(12, 24);
    let texels: Vec<f32> = (0..64).map(|i| (i as f32 / 63.0).powi(2)).collect();
    m.materials = vec![Material {
        base_luminance: 0.6,
        texture: Some(std::sync::Arc::new(Texture::new(8, 8, texels.clone()))),
    }];
    let back = crate::scene::load_bytes(&lod_glb(&m), "one.glb", None)
        .unwrap()
        .model;
    assert_eq!(back.triangles.len(), m.triangles.len());
    // Corner by corner (the file holds only the vertices triangles use, in their order).
    for (ta, tb) in back.triangles.iter().zip(&m.triangles) {
        for (&va, &vb) in ta.iter().zip(tb) {
            let (va, vb) = (va as usize, vb as usize);
            assert!(back.positions[va].distance(m.positions[vb]) < 1e-6);
            assert!(back.normals[va].distance(m.normals[vb]) < 1e-6);
            assert!(back.uvs[va].distance(m.uvs[vb]) < 1e-6);
        }
    }
    let mat = &back.materials[0];
    assert!((mat.base_luminance - 0.6).abs() < 1e-6);
    let t = mat.texture.as_ref().expect("texture written");
    for (a, b) in t.texels.iter().zip(&texels) {
        // 16-bit sRGB: under 1e-4 in linear luminance.
        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
    }
}

#[test]
fn the_budget_keeps_the_fewest_lods_under_it() {
    // Three generated LODs of a synthetic generation: 1,000 triangles at D = 4, 300 at 16, 50
    // at 64, over D = 2 … 256 (7 octaves): LOD 0 (5,120) on the first octave.
    let lod0 = crate::procedural::icosphere(4);
    let step = |d: f64, t: usize| Step {
        distance: d,
        lod: Some(simplify_to(&lod0, t, &SimplifyOptions::default(), false).model),
        chosen: None,
        // Five candidates scored per distance.
        evaluations: vec![
            Evaluation {
                target: t,
                triangles: t,
                probability: 0.2,
                lower_bound: false,
                method: Method::Regular,
            };
            5
        ],
        finer_triangles: 0,
        seconds: 0.0,
    };
    let g = Generation {
        lod0: lod0.clone(),
        steps: vec![step(4.0, 1000), step(16.0, 300), step(64.0, 50)],
        threshold: 0.25,
        seconds: 0.0,
        dropped_evaluations: 0,
    };
    let t: Vec<f64> = g.lods().map(|(m, _)| m.triangle_count() as f64).collect();
    let n0 = lod0.triangle_count() as f64;
    // The closed form, per octave of ln D: (LOD 0 × 1 + T1 × 2 + T2 × 2 + T3 × 2) / 7.
    let all = (n0 + 2.0 * (t[0] + t[1] + t[2])) / 7.0;
    assert!((g.average_triangles(&[0, 1, 2], 2.0, 256.0) - all).abs() < 1e-9);
    assert!((g.average_triangles(&[], 2.0, 256.0) - n0).abs() < 1e-9);
    // A budget just above the first LOD alone: one LOD, the first.
    let one = (n0 + 6.0 * t[0]) / 7.0;
    let (keep, avg) = g.cheapest_within(one + 1.0, 2.0, 256.0).unwrap();
    assert_eq!(keep, vec![0]);
    assert!((avg - one).abs() < 1e-9);
    // Below every chain: none.
    assert!(g.cheapest_within(all - 1.0, 2.0, 256.0).is_none());
    // Keeping renumbers: the kept generation has the chosen LODs only.
    assert_eq!(g.keep(&[0, 2]).lods().count(), 2);
    // The metric evaluations that ran stay counted when the budget leaves their LOD out.
    assert_eq!(g.evaluations(), 15);
    assert_eq!(g.keep(&[0]).evaluations(), 15);
    assert_eq!(g.keep(&[0, 2]).keep(&[1]).evaluations(), 15);
    assert_eq!(budget_distances(256.0).len(), 13);
}
