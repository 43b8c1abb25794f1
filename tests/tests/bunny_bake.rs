//! The Stanford bunny with its four shared LODs (`../shared/models/stanford-bunny{,-0.5,-0.25,
//! -0.1,-0.03}.glb`, made by gltfpack) baked end to end on the preview grid: the table opens
//! with the runtime crate and `facetlod select` answers exactly what the runtime answers; the
//! bytes do not depend on `--jobs`; an unchanged bake is skipped, a changed setting or
//! `--force` rebakes.

use std::path::PathBuf;

use facetlod_bake::bake::{
    bake, BakeJob, BakeOptions, BakeOutcome, ChainSource, LodSource, NoProgress,
};
use facetlod_bake::config::{BakeSettings, Preset};
use facetlod_e2e::{scratch_dir, shared_model};
use facetlod_runtime::{Query, Selector};

fn bunny_chain() -> Option<(PathBuf, Vec<PathBuf>)> {
    let model = shared_model("stanford-bunny.glb")?;
    let mut lods = Vec::new();
    for r in ["0.5", "0.25", "0.1", "0.03"] {
        lods.push(shared_model(&format!("stanford-bunny-{r}.glb"))?);
    }
    Some((model, lods))
}

/// The preview grid (3 × 3 × 8 cells, H = 360; the means below use the first 5 distances), on 6 of the 24 views to keep this test inside
/// CI's time (one bake of this grid; the determinism and skip checks run on two far distances).
fn settings() -> BakeSettings {
    BakeSettings {
        views: vec![0, 4, 9, 13, 18, 22],
        ..Preset::Preview.settings()
    }
}

fn job(model: PathBuf, lods: Vec<PathBuf>, output: PathBuf, settings: BakeSettings) -> BakeJob {
    BakeJob {
        name: "bunny".into(),
        source: ChainSource::Files {
            model,
            lods: LodSource::Files(lods),
            reference: None,
        },
        output,
        settings,
    }
}

#[test]
fn bunny_preview_bake_select_determinism_and_skip() {
    let Some((model, lods)) = bunny_chain() else {
        return;
    };
    let dir = scratch_dir("bunny");
    let out2 = dir.join("bunny-j2.facetlod");
    let j = job(model.clone(), lods.clone(), out2.clone(), settings());
    let opts = |jobs, force| BakeOptions {
        jobs,
        force,
        ..BakeOptions::default()
    };
    let report = match bake(&j, &opts(2, false), &NoProgress).expect("bake") {
        BakeOutcome::Baked(r) => r,
        BakeOutcome::Skipped { .. } => panic!("a fresh output cannot be skipped"),
    };
    println!("{:#?} {:?}", report.lods, report.timings);
    let tris: Vec<u32> = report.lods.iter().map(|l| l.triangles).collect();
    assert_eq!(
        tris[0], 69_451,
        "the bunny's triangle count (shared/models/README.md)"
    );
    assert!(
        tris.windows(2).all(|w| w[1] < w[0]),
        "LODs get coarser: {tris:?}"
    );
    assert_eq!(report.lods[0].max, 0.0, "LOD 0 is the reference");

    // The runtime opens it, and `select` is the runtime's answer.
    let bytes = std::fs::read(&out2).expect("table written");
    let selector = Selector::open(&bytes).expect("the runtime opens the table");
    assert_eq!(selector.lod_count(), 5);
    // Coarser LODs are more visible on average over the grid.
    let t = selector.table();
    let means: Vec<f64> = (0..5)
        .map(|lod| {
            let mut acc = 0.0;
            for l in 0..3 {
                for o in 0..3 {
                    for c in 0..5 {
                        acc += f64::from(t.probability(None, l, o, c, lod).unwrap_or(f32::NAN));
                    }
                }
            }
            acc / 45.0
        })
        .collect();
    println!("mean probability per LOD: {means:?}");
    assert!(
        means.windows(2).all(|w| w[1] > w[0]),
        "coarser LODs are more visible: {means:?}"
    );
    let mut distinct = std::collections::BTreeSet::new();
    for &light in &[1.0f32, 20.0, 300.0] {
        for &obs in &[0.3f32, 0.8, 3.0] {
            for &d in &[2.0f32, 3.0, 6.0, 11.0, 32.0, 100.0] {
                for &t in &[0.05f32, 0.25, 0.5] {
                    let rt = selector.select(&Query::new(light, obs, d), t);
                    distinct.insert(rt.lod);
                }
            }
        }
    }
    assert!(
        distinct.len() >= 3,
        "the queries exercise several LODs: {distinct:?}"
    );

    // A changed setting changes the hash, so the table is rebaked. The changed grid keeps two
    // far distances (D = 8 and 32: windows of 1/16 and 1/256 of D = 2's area), so the bakes
    // below cost about a tenth of the first.
    let mut changed = settings();
    changed.camera_distances = vec![8.0, 32.0];
    let jc = job(model.clone(), lods.clone(), out2.clone(), changed.clone());
    assert!(matches!(
        bake(&jc, &opts(2, false), &NoProgress).expect("bake"),
        BakeOutcome::Baked(_)
    ));
    let small = std::fs::read(&out2).expect("written");
    assert_ne!(small, bytes);

    // Determinism: one thread gives the same bytes (6 views × 2 distances × 5 LODs, every
    // parallel stage of the grid loop).
    let out1 = dir.join("bunny-j1.facetlod");
    let j1 = job(model, lods, out1.clone(), changed);
    assert!(matches!(
        bake(&j1, &opts(1, false), &NoProgress).expect("bake"),
        BakeOutcome::Baked(_)
    ));
    assert_eq!(
        std::fs::read(&out1).expect("written"),
        small,
        "--jobs 1 and --jobs 2 differ"
    );

    // Skip when unchanged; --force rebakes to the same bytes.
    assert!(matches!(
        bake(&jc, &opts(2, false), &NoProgress).expect("bake"),
        BakeOutcome::Skipped { .. }
    ));
    assert!(matches!(
        bake(&j1, &opts(2, true), &NoProgress).expect("bake"),
        BakeOutcome::Baked(_)
    ));
    assert_eq!(std::fs::read(&out1).expect("written"), small);
    let _ = std::fs::remove_dir_all(&dir);
}
