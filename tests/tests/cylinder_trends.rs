//! The built-in cylinder chain (the paper's §2 object at 256, 64, 32, 16, 8 segments:
//! the demo's earlier chain, whose factor-2 steps make the LOD trend unambiguous) baked end
//! to end, and the trends an LOD table must show (SPEC §2.9's rationale for `detect`; Qu & Meyer
//! §2.2, §2.5): coarser LODs are more visible; visibility falls as the camera moves away and as
//! the observer moves away from the screen; it rises with the light level. LOD 0 against itself
//! is exactly 0.

use facetlod_bake::bake::{bake_chain, Chain, NoProgress};
use facetlod_bake::config::{BakeSettings, Preset};
use facetlod_tables::Table;

/// A grid small enough for CI in the dev profile: 3 lights × 3 observer distances × 4 camera
/// distances, H = 240, the default (converged) sampling, 6 views spread over the sphere.
fn settings() -> BakeSettings {
    BakeSettings {
        lights: vec![1.0, 30.0, 300.0],
        observer_distances: vec![0.3, 1.0, 3.0],
        camera_distances: vec![2.0, 4.0, 8.0, 16.0],
        viewport_height: 240,
        views: vec![0, 5, 10, 13, 18, 23],
        ..Preset::Preview.settings()
    }
}

#[test]
fn cylinder_chain_shows_the_paper_trends() {
    let s = settings();
    let lods = facetlod_bake::procedural::cylinder_chain(&[256, 64, 32, 16, 8]);
    let chain = Chain {
        names: lods.iter().map(|m| m.name.clone()).collect(),
        lods,
        reference: None,
        warnings: Vec::new(),
        notes: Vec::new(),
    };
    let baked = bake_chain("demo", &chain, &s, [7; 32], 2, &NoProgress).expect("bake");
    let t = Table::open(&baked.bytes).expect("the table opens");
    assert_eq!(t.lod_count(), 5);
    assert_eq!(t.content_hash(), &[7; 32]);
    let (nl, no, nc) = (
        s.lights.len(),
        s.observer_distances.len(),
        s.camera_distances.len(),
    );
    let p = |l, o, c, lod| t.probability(None, l, o, c, lod).expect("in range");
    let sum = |f: &dyn Fn(usize, usize, usize, usize) -> bool| {
        let mut n = 0;
        for l in 0..nl {
            for o in 0..no {
                for c in 0..nc {
                    for lod in 1..5 {
                        n += usize::from(f(l, o, c, lod));
                    }
                }
            }
        }
        n
    };
    // Print the table, so a failure shows the numbers.
    for l in 0..nl {
        for o in 0..no {
            for c in 0..nc {
                let row: Vec<String> = (0..5)
                    .map(|lod| format!("{:.3}", p(l, o, c, lod)))
                    .collect();
                println!(
                    "L {} d {} D {}: {}",
                    s.lights[l],
                    s.observer_distances[o],
                    s.camera_distances[c],
                    row.join(" ")
                );
            }
        }
    }
    // LOD 0 is the reference: exactly 0 everywhere.
    assert_eq!(sum(&|l, o, c, _| p(l, o, c, 0) != 0.0), 0);
    // Tolerance: the detection probability is a maximum over a pooled map, so neighbouring
    // tessellations can tie or swap by a little where both are nearly invisible or both
    // saturate; 0.02 allows that while any real reversal of a trend fails.
    let tol = 0.02;
    let coarser = sum(&|l, o, c, lod| lod >= 2 && p(l, o, c, lod) + tol < p(l, o, c, lod - 1));
    assert_eq!(coarser, 0, "a coarser LOD is less visible than a finer one");
    let farther_camera =
        sum(&|l, o, c, lod| c >= 1 && p(l, o, c, lod) > p(l, o, c - 1, lod) + 0.05);
    assert_eq!(farther_camera, 0, "visibility rises with camera distance");
    let farther_observer =
        sum(&|l, o, c, lod| o >= 1 && p(l, o, c, lod) > p(l, o - 1, c, lod) + tol);
    assert_eq!(
        farther_observer, 0,
        "visibility rises with observer distance"
    );
    let brighter = sum(&|l, o, c, lod| l >= 1 && p(l, o, c, lod) + tol < p(l - 1, o, c, lod));
    assert_eq!(brighter, 0, "visibility falls with light level");
    // And the trends are real, not flat: compare the extremes of each axis, summed.
    let total = |f: &dyn Fn(usize, usize, usize, usize) -> f32| {
        let mut acc = 0.0;
        for l in 0..nl {
            for o in 0..no {
                for c in 0..nc {
                    for lod in 1..5 {
                        acc += f(l, o, c, lod);
                    }
                }
            }
        }
        acc
    };
    let coarsest = total(&|l, o, c, _| p(l, o, c, 4));
    let finest = total(&|l, o, c, _| p(l, o, c, 1));
    assert!(
        coarsest > finest + 1.0,
        "8 segments ({coarsest}) vs 64 ({finest})"
    );
    let near = total(&|l, o, _, lod| p(l, o, 0, lod));
    let far = total(&|l, o, _, lod| p(l, o, nc - 1, lod));
    assert!(near > far + 1.0, "D = 2 ({near}) vs D = 16 ({far})");
    let close = total(&|l, _, c, lod| p(l, 0, c, lod));
    let away = total(&|l, _, c, lod| p(l, no - 1, c, lod));
    assert!(close > away + 1.0, "d = 0.3 m ({close}) vs 3 m ({away})");
    let dim = total(&|_, o, c, lod| p(0, o, c, lod));
    let bright = total(&|_, o, c, lod| p(nl - 1, o, c, lod));
    assert!(
        bright > dim + 0.2,
        "300 cd/m² ({bright}) vs 1 cd/m² ({dim})"
    );
}
