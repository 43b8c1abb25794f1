//! Switch distances (`Selector::switch_distances`): checked against a dense independent sweep of
//! `select`, in closed form on a one-interval table, on a non-monotone chain, and on bad input.
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

mod common;

use common::{table_from, Rng, CAMERA, LIGHT, OBSERVER};
use facetlod_runtime::{Query, Selector};

/// The LOD an engine draws at `d` with switch distances `ds`: the number of switches at or before `d`.
fn engine_lod(ds: &[f32], d: f32) -> usize {
    ds.iter().filter(|&&s| s <= d).count()
}

#[test]
fn switch_distances_agree_with_a_dense_sweep_of_select() {
    // Chains whose probability falls with distance and rises with the LOD index, as bakes give.
    for seed in 0..20u64 {
        let mut rng = Rng(seed);
        let lods = 2 + rng.below(5);
        let scale: Vec<f64> = (0..lods).map(|l| l as f64 * (0.5 + rng.unit())).collect();
        let bytes = table_from(
            &LIGHT,
            &OBSERVER,
            &CAMERA,
            lods,
            &|l, o, c, lod| {
                (scale[lod] * (1.0 + l as f64) * (1.0 + 0.2 * o as f64) / (1.0 + c as f64).powi(2))
                    .min(1.0)
            },
            None,
        );
        let s = Selector::open(&bytes).unwrap();
        let (light, obs, tau) = (
            (1.0 + 299.0 * rng.unit()) as f32,
            (0.3 + 2.7 * rng.unit()) as f32,
            (0.05 + 0.5 * rng.unit()) as f32,
        );
        let mut ds = vec![f32::NAN; lods - 1];
        let sw = s.switch_distances(light, obs, tau, &mut ds);
        assert_eq!((sw.needed, sw.written), (lods - 1, lods - 1));
        assert!(sw.monotone, "seed {seed}");
        assert!(ds.windows(2).all(|w| w[0] <= w[1]), "{ds:?}");
        // Dense independent sweep: 20,000 log-spaced distances; away from a switch (relative 1e-4,
        // far above the bisection's ulp-sized bracket) the engine's LOD is the runtime's.
        let (d0, d1) = (CAMERA[0] as f32, CAMERA[CAMERA.len() - 1] as f32);
        for i in 0..20_000 {
            let d = d0 * (d1 / d0).powf(i as f32 / 19_999.0);
            if ds.iter().any(|&x| (d / x - 1.0).abs() < 1e-4) {
                continue;
            }
            let runtime = s.select(&Query::new(light, obs, d), tau).lod;
            assert_eq!(engine_lod(&ds, d), runtime, "seed {seed} D {d} ds {ds:?}");
        }
        // Each finite switch inside the axis is a real change: just before it the choice is finer.
        for (j, &x) in ds.iter().enumerate() {
            if x.is_finite() && x > d0 {
                let before = s.select(&Query::new(light, obs, x * (1.0 - 1e-5)), tau).lod;
                let after = s.select(&Query::new(light, obs, x), tau).lod;
                assert!(
                    before < j + 1 && after > j,
                    "seed {seed} switch {j}: {before} {after}"
                );
            }
        }
    }
}

#[test]
fn one_interval_in_closed_form() {
    // Probabilities linear in ln D between D = 2 and 32: p_k(D) = a_k (1 − t) + b_k t, t = ln(D/2)/ln 16;
    // p_k = τ at t = (a_k − τ)/(a_k − b_k).
    let (a, b) = ([0.0, 0.4, 0.8, 1.0], [0.0, 0.0, 0.2, 0.6]);
    let bytes = table_from(
        &[100.0],
        &[0.5],
        &[2.0, 32.0],
        4,
        &|_, _, c, lod| {
            if c == 0 {
                a[lod]
            } else {
                b[lod]
            }
        },
        None,
    );
    let s = Selector::open(&bytes).unwrap();
    let mut ds = [0.0f32; 3];
    let tau = 0.3;
    s.switch_distances(100.0, 0.5, tau, &mut ds);
    for k in 1..4 {
        let expect = if b[k] > f64::from(tau) {
            f64::INFINITY
        } else {
            let t = (a[k] - f64::from(tau)) / (a[k] - b[k]);
            2.0 * 16f64.powf(t)
        };
        // 2e-4 relative: the stored u16 probabilities move the crossing by ≤ 1/65535 in p, i.e.
        // ≤ ln 16 / 65535 / (a − b) ≈ 1e-4 in ln D, plus f32 interpolation.
        let got = f64::from(ds[k - 1]);
        assert!(
            got == expect || (got / expect - 1.0).abs() < 2e-4,
            "LOD {k}: {got} vs {expect}"
        );
    }
}

#[test]
fn a_non_monotone_choice_gives_conservative_switches() {
    // LOD 1 acceptable on [2, 4], not at 8, again from 16: an engine using it from 16 on only.
    let p1 = [0.1, 0.1, 0.9, 0.1, 0.1];
    let bytes = table_from(
        &[100.0],
        &[0.5],
        &[2.0, 4.0, 8.0, 16.0, 32.0],
        2,
        &|_, _, c, lod| if lod == 0 { 0.0 } else { p1[c] },
        None,
    );
    let s = Selector::open(&bytes).unwrap();
    let mut ds = [0.0f32; 1];
    let sw = s.switch_distances(100.0, 0.5, 0.25, &mut ds);
    assert!(!sw.monotone);
    // p = 0.25 between 8 and 16 at t = (0.9 − 0.25)/0.8: D = 8 · 2^0.8125.
    let expect = 8.0 * 2f32.powf(0.8125);
    assert!((ds[0] / expect - 1.0).abs() < 2e-4, "{} vs {expect}", ds[0]);
    // Never coarser than the runtime anywhere.
    for i in 0..2000 {
        let d = 2.0 * 16f32.powf(i as f32 / 1999.0);
        assert!(engine_lod(&ds, d) <= s.select(&Query::new(100.0, 0.5, d), 0.25).lod);
    }
}

#[test]
fn edges_and_bad_input() {
    let bytes = table_from(
        &[100.0],
        &[0.5],
        &[2.0, 32.0],
        3,
        &|_, _, c, lod| [[0.0, 0.0, 0.9], [0.0, 0.0, 0.9]][c][lod],
        None,
    );
    let s = Selector::open(&bytes).unwrap();
    let mut ds = [7.0f32; 4];
    // LOD 1 from the start, LOD 2 never.
    let sw = s.switch_distances(100.0, 0.5, 0.5, &mut ds);
    assert_eq!((sw.needed, sw.written), (2, 2));
    assert_eq!(&ds, &[2.0, f32::INFINITY, 7.0, 7.0]);
    // A short buffer is filled as far as it goes.
    let mut one = [0.0f32; 1];
    assert_eq!(s.switch_distances(100.0, 0.5, 0.5, &mut one).written, 1);
    assert_eq!(one[0], 2.0);
    assert_eq!(s.switch_distances(100.0, 0.5, 0.5, &mut []).written, 0);
    // NaN anywhere: LOD 0 everywhere.
    for (l, o, t) in [
        (f32::NAN, 0.5, 0.5),
        (100.0, f32::NAN, 0.5),
        (100.0, 0.5, f32::NAN),
    ] {
        let mut ds = [0.0f32; 2];
        s.switch_distances(l, o, t, &mut ds);
        assert_eq!(ds, [f32::INFINITY; 2]);
    }
    // One camera distance: a single sample.
    let bytes = table_from(
        &[100.0],
        &[0.5],
        &[4.0],
        2,
        &|_, _, _, lod| lod as f64 * 0.2,
        None,
    );
    let s = Selector::open(&bytes).unwrap();
    let mut ds = [0.0f32; 1];
    s.switch_distances(100.0, 0.5, 0.5, &mut ds);
    assert_eq!(ds[0], 4.0);
    s.switch_distances(100.0, 0.5, 0.1, &mut ds);
    assert_eq!(ds[0], f32::INFINITY);
}

#[test]
fn the_inverse_projection_round_trips() {
    let bytes = table_from(&[100.0], &[0.5], &[2.0, 32.0], 2, &|_, _, _, _| 0.0, None);
    let s = Selector::open(&bytes).unwrap();
    for (fov, h) in [
        (60f32, 1080f32),
        (90.0, 1440.0),
        (30.0, 720.0),
        (100.0, 2160.0),
    ] {
        let p = s.projection(fov.to_radians(), h);
        for d_ref in [1.5f32, 2.0, 7.3, 64.0, 1000.0] {
            let d = p.distance_for_reference(d_ref);
            // 1e-5 relative: two f32 square roots and a division.
            assert!(
                (p.reference_distance(d) / d_ref - 1.0).abs() < 1e-5,
                "{fov} {h} {d_ref}"
            );
        }
        for same in [1.0f32, 0.5, f32::INFINITY] {
            assert_eq!(p.distance_for_reference(same), same);
        }
        assert!(p.distance_for_reference(f32::NAN).is_nan());
    }
    assert!(s
        .projection(0.0, 1080.0)
        .distance_for_reference(4.0)
        .is_nan());
}
