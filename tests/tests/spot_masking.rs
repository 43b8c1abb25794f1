//! A textured model (`spot.glb`: TEXCOORD_0 + an embedded PNG base colour) bakes end to end,
//! and texture masking (SPEC §2.7, Qu & Meyer §4), when on, lowers its LODs' visibility: the
//! texture's own contrast raises the threshold of the faceting signal it hides.

use facetlod_bake::bake::{bake_chain, load_chain, ChainSource, LodSource, NoProgress};
use facetlod_bake::config::{BakeSettings, Preset};
use facetlod_e2e::shared_model;
use facetlod_tables::Table;

fn settings(masking: bool) -> BakeSettings {
    BakeSettings {
        // Far enough that the coarse LODs are not visible with certainty everywhere (a cell at
        // P = 1 cannot show the effect).
        lights: vec![10.0, 300.0],
        observer_distances: vec![1.0, 3.0],
        camera_distances: vec![6.0, 12.0, 24.0],
        viewport_height: 360,
        samples: 1,
        views: vec![0, 6, 12, 18],
        masking,
        ..Preset::Preview.settings()
    }
}

#[test]
fn textured_spot_bakes_and_masking_lowers_visibility() {
    let (Some(model), Some(lod1), Some(lod2)) = (
        shared_model("spot.glb"),
        shared_model("spot-0.25.glb"),
        shared_model("spot-0.03.glb"),
    ) else {
        return;
    };
    let chain = load_chain(
        &ChainSource::Files {
            model,
            lods: LodSource::Files(vec![lod1, lod2]),
            reference: None,
        },
        &Default::default(),
    )
    .expect("spot loads");
    assert!(
        chain.lods[0].materials.iter().any(|m| m.texture.is_some()),
        "spot.glb carries its texture"
    );
    let bake = |masking| {
        let b =
            bake_chain("spot", &chain, &settings(masking), [0; 32], 2, &NoProgress).expect("bake");
        let t = Table::open(&b.bytes).expect("opens");
        assert_eq!(t.metadata().masking, masking);
        let mut sum = 0.0f64;
        let mut values = Vec::new();
        for l in 0..2 {
            for o in 0..2 {
                for c in 0..3 {
                    for lod in 1..3 {
                        let p = t.probability(None, l, o, c, lod).expect("in range");
                        values.push(p);
                        sum += f64::from(p);
                    }
                }
            }
        }
        (sum, values)
    };
    let (plain, pv) = bake(false);
    let (masked, mv) = bake(true);
    println!("without masking {plain:.3}: {pv:?}\nwith masking {masked:.3}: {mv:?}");
    assert!(
        plain > 0.5,
        "spot's LODs are visible somewhere on the grid ({plain})"
    );
    assert!(plain < 23.0, "not saturated everywhere ({plain} of 24)");
    // Masking only divides the filtered contrast by factors ≥ 1, so no cell may rise (beyond
    // u16 rounding of the stored probability, 1/65535), and the total must fall.
    for (a, b) in pv.iter().zip(&mv) {
        assert!(
            *b <= *a + 2.0 / 65535.0,
            "masking raised a cell from {a} to {b}"
        );
    }
    assert!(
        masked < plain - 0.5,
        "masking lowers visibility: {masked} vs {plain}"
    );
}
