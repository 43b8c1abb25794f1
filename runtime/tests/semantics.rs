//! Selection semantics (SPEC §4): exact grid values, interpolation, clamping, the coarsest-under-threshold
//! rule, thresholds 0 and 1, the FOV conversion, per-view selection and hysteresis.
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

mod common;

use common::{default_grid, idx, table_from, Rng, CAMERA, LIGHT, OBSERVER};
use facetlod_runtime::{camera_distance_in_radii, Hysteresis, Query, Selector, VIEW_DIRECTIONS};

const DIMS: (usize, usize, usize, usize) = (5, 6, 11, 4);

/// A default-grid table with random probabilities, and those probabilities as stored (quantised).
fn random_table(seed: u64) -> (Vec<u8>, Vec<f64>) {
    let mut rng = Rng(seed);
    let n = DIMS.0 * DIMS.1 * DIMS.2 * DIMS.3;
    let vals: Vec<f64> = (0..n).map(|_| rng.unit()).collect();
    let bytes = table_from(
        &LIGHT,
        &OBSERVER,
        &CAMERA,
        DIMS.3,
        &|l, o, c, lod| vals[idx(DIMS, l, o, c, lod)],
        None,
    );
    let q = vals
        .iter()
        .map(|p| (p * 65535.0).round() / 65535.0)
        .collect();
    (bytes, q)
}

/// Independent f64 multilinear interpolation over (ln L, d, ln D), clamped.
fn reference(vals: &[f64], lod: usize, light: f64, obs: f64, cam: f64) -> f64 {
    fn br(axis: &[f64], x: f64, log: bool) -> (usize, usize, f64) {
        let f = |v: f64| if log { v.ln() } else { v };
        let x = x.clamp(axis[0], axis[axis.len() - 1]);
        for i in 0..axis.len() - 1 {
            if x <= axis[i + 1] {
                return (
                    i,
                    i + 1,
                    (f(x) - f(axis[i])) / (f(axis[i + 1]) - f(axis[i])),
                );
            }
        }
        (axis.len() - 1, axis.len() - 1, 0.0)
    }
    let (l0, l1, tl) = br(&LIGHT, light, true);
    let (o0, o1, to) = br(&OBSERVER, obs, false);
    let (c0, c1, tc) = br(&CAMERA, cam, true);
    let mut acc = 0.0;
    for (l, wl) in [(l0, 1.0 - tl), (l1, tl)] {
        for (o, wo) in [(o0, 1.0 - to), (o1, to)] {
            for (c, wc) in [(c0, 1.0 - tc), (c1, tc)] {
                acc += wl * wo * wc * vals[idx(DIMS, l, o, c, lod)];
            }
        }
    }
    acc
}

#[test]
fn exact_values_at_grid_points() {
    let (bytes, vals) = random_table(11);
    let s = Selector::open(&bytes).unwrap();
    for (l, &lv) in LIGHT.iter().enumerate() {
        for (o, &ov) in OBSERVER.iter().enumerate() {
            for (c, &cv) in CAMERA.iter().enumerate() {
                let q = Query::new(lv as f32, ov as f32, cv as f32);
                for lod in 0..DIMS.3 {
                    let e = s.probability(lod, &q).unwrap();
                    // Grid points give weight exactly 1 on one corner: only the u16/65535 rounding in f32.
                    let want = vals[idx(DIMS, l, o, c, lod)];
                    assert!(
                        (f64::from(e.probability) - want).abs() < 1e-7,
                        "{l} {o} {c} {lod}"
                    );
                    assert!(!e.outside_grid);
                }
            }
        }
    }
}

#[test]
fn interpolation_between_grid_points_matches_an_independent_computation() {
    let (bytes, vals) = random_table(12);
    let s = Selector::open(&bytes).unwrap();
    // Midpoint in ln L between 30 and 100 is sqrt(3000): the plain average of the two values.
    let q = Query::new(3000f32.sqrt(), 0.5, 4.0);
    let want = 0.5 * (vals[idx(DIMS, 2, 1, 2, 2)] + vals[idx(DIMS, 3, 1, 2, 2)]);
    assert!((f64::from(s.probability(2, &q).unwrap().probability) - want).abs() < 2e-6);
    // Linear in d: a quarter of the way from 0.5 to 0.7.
    let q = Query::new(10.0, 0.55, 4.0);
    let want = 0.75 * vals[idx(DIMS, 1, 1, 2, 3)] + 0.25 * vals[idx(DIMS, 1, 2, 2, 3)];
    assert!((f64::from(s.probability(3, &q).unwrap().probability) - want).abs() < 2e-6);
    // Random interior points; tolerance: f32 weights and accumulation (a few ulps of 1).
    let mut rng = Rng(99);
    for _ in 0..2000 {
        let l = (1f64.ln() + rng.unit() * (300f64.ln() - 1f64.ln())).exp();
        let o = 0.3 + rng.unit() * 2.7;
        let c = (2f64.ln() + rng.unit() * (64f64.ln() - 2f64.ln())).exp();
        let q = Query::new(l as f32, o as f32, c as f32);
        for lod in 0..DIMS.3 {
            let want = reference(
                &vals,
                lod,
                f64::from(q.light),
                f64::from(q.observer_distance),
                f64::from(q.camera_distance),
            );
            let got = s.probability(lod, &q).unwrap();
            assert!(
                (f64::from(got.probability) - want).abs() < 1e-5,
                "{q:?} lod {lod}: {got:?} vs {want}"
            );
            assert!(!got.outside_grid);
        }
    }
}

#[test]
fn clamping_outside_the_grid_and_bad_values() {
    let (bytes, vals) = random_table(13);
    let s = Selector::open(&bytes).unwrap();
    let at = |l: usize, o: usize, c: usize, lod: usize| vals[idx(DIMS, l, o, c, lod)];
    let cases: [(Query, (usize, usize, usize)); 9] = [
        (Query::new(0.5, 0.5, 4.0), (0, 1, 2)),
        (Query::new(0.0, 0.5, 4.0), (0, 1, 2)),
        (Query::new(-3.0, 0.5, 4.0), (0, 1, 2)),
        (Query::new(f32::NEG_INFINITY, 0.5, 4.0), (0, 1, 2)),
        (Query::new(1e9, 0.5, 4.0), (4, 1, 2)),
        (Query::new(f32::INFINITY, 0.5, 4.0), (4, 1, 2)),
        (Query::new(10.0, -1.0, 4.0), (1, 0, 2)),
        (Query::new(10.0, 50.0, 0.5), (1, 5, 0)),
        (Query::new(10.0, 0.5, f32::INFINITY), (1, 1, 10)),
    ];
    for (q, (l, o, c)) in cases {
        for lod in 0..DIMS.3 {
            let e = s.probability(lod, &q).unwrap();
            assert!(
                (f64::from(e.probability) - at(l, o, c, lod)).abs() < 1e-7,
                "{q:?}"
            );
            assert!(e.outside_grid, "{q:?}");
        }
    }
    // Exactly at the axis ends is inside.
    assert!(
        !s.probability(0, &Query::new(300.0, 3.0, 64.0))
            .unwrap()
            .outside_grid
    );
    // NaN anywhere: probability 1, outside, and selection falls back to LOD 0.
    for q in [
        Query::new(f32::NAN, 0.5, 4.0),
        Query::new(10.0, f32::NAN, 4.0),
        Query::new(10.0, 0.5, f32::NAN),
    ] {
        let e = s.probability(1, &q).unwrap();
        assert_eq!((e.probability, e.outside_grid), (1.0, true));
        let sel = s.select(&q, 1.0);
        assert_eq!((sel.lod, sel.outside_grid), (0, true));
    }
    // A LOD past the last is None.
    assert!(s.probability(DIMS.3, &Query::new(10.0, 0.5, 4.0)).is_none());
}

#[test]
fn selection_is_the_coarsest_lod_under_the_threshold() {
    // Non-monotone in LOD on purpose: the rule is "coarsest with P ≤ τ", not "first to exceed".
    let p = [0.0, 0.2, 0.5, 0.8, 0.3];
    let bytes = table_from(&[10.0], &[0.5], &[4.0], 5, &|_, _, _, lod| p[lod], None);
    let s = Selector::open(&bytes).unwrap();
    let q = Query::new(10.0, 0.5, 4.0);
    let lod = |t: f32| s.select(&q, t).lod;
    assert_eq!(lod(0.4), 4);
    // ≤, not <: a threshold equal to LOD 4's stored value (round(0.3·65535)/65535) selects it, one
    // ulp less does not.
    let p4 = s.probability(4, &q).unwrap().probability;
    assert_eq!(lod(p4), 4);
    assert_eq!(lod(p4 - f32::EPSILON), 1);
    assert_eq!(lod(0.25), 1);
    assert_eq!(lod(0.1), 0);
    assert_eq!(lod(0.0), 0); // threshold 0: only exact zeros pass; LOD 0 is 0
    assert_eq!(lod(1.0), 4); // threshold 1: everything passes, coarsest
    assert_eq!(lod(-1.0), 0); // none passes: LOD 0
    assert_eq!(lod(f32::NAN), 0);
    let sel = s.select(&q, 0.25);
    assert!((sel.probability - 0.2).abs() < 1e-5);
    // With no LOD at zero, threshold 0 still returns LOD 0 (with its probability).
    let bytes = table_from(
        &[10.0],
        &[0.5],
        &[4.0],
        3,
        &|_, _, _, lod| 0.1 + 0.1 * lod as f64,
        None,
    );
    let s = Selector::open(&bytes).unwrap();
    let sel = s.select(&q, 0.0);
    assert_eq!(sel.lod, 0);
    assert!((sel.probability - 0.1).abs() < 1e-5);
    // Threshold 1 with probabilities of exactly 1 still passes.
    let bytes = table_from(&[10.0], &[0.5], &[4.0], 3, &|_, _, _, _| 1.0, None);
    assert_eq!(Selector::open(&bytes).unwrap().select(&q, 1.0).lod, 2);
}

#[test]
fn fov_conversion_keeps_the_projected_size_and_the_answer() {
    let bytes = default_grid(5, false);
    let s = Selector::open(&bytes).unwrap();
    let (fov_ref, h_ref) = (60f64.to_radians(), 1080.0);
    let r_px = |d: f64, fov: f64, h: f64| (h / 2.0) / (fov / 2.0).tan() / (d * d - 1.0).sqrt(); // SPEC §1
                                                                                                // Same projection: identity (to f32 rounding).
    for d in [1.5f32, 2.0, 5.0, 40.0, 100.0] {
        let r = s.reference_camera_distance(d, 60f32.to_radians(), 1080.0);
        assert!((r - d).abs() <= 2e-6 * d, "{d} -> {r}");
    }
    for (fov_deg, h) in [
        (90.0f32, 720.0f32),
        (30.0, 2160.0),
        (75.0, 1080.0),
        (60.0, 1440.0),
    ] {
        let proj = s.projection(fov_deg.to_radians(), h);
        for d in [1.2f32, 2.5, 7.0, 30.0, 200.0] {
            let d_ref = proj.reference_distance(d);
            let a = r_px(f64::from(d), f64::from(fov_deg).to_radians(), f64::from(h));
            let b = r_px(f64::from(d_ref), fov_ref, h_ref);
            // Same projected radius, to f32 precision.
            assert!(
                (a - b).abs() / a < 1e-5,
                "fov {fov_deg} h {h} d {d}: {a} px vs {b} px"
            );
            // The same projected size gives the same answer.
            let q_ref = Query::new(30.0, 0.7, d_ref);
            for t in [0.1f32, 0.3, 0.6] {
                assert_eq!(
                    s.select(&q_ref, t),
                    s.select(&Query::new(30.0, 0.7, proj.reference_distance(d)), t)
                );
            }
        }
    }
    // Two cameras that see the object at the same pixel size select the same LOD: a 90° camera at
    // D = 4 vs a 60° camera at the distance giving the same r_px.
    let d90 = 4.0f64;
    let k = (45f64.to_radians().tan() / 30f64.to_radians().tan()) * (1080.0 / 1080.0);
    let d60 = (1.0 + (d90 * d90 - 1.0) * k * k).sqrt();
    let a = s.select(
        &Query::new(
            100.0,
            0.5,
            s.reference_camera_distance(d90 as f32, 90f32.to_radians(), 1080.0),
        ),
        0.3,
    );
    let b = s.select(&Query::new(100.0, 0.5, d60 as f32), 0.3);
    assert_eq!(a.lod, b.lod);
    assert!((a.probability - b.probability).abs() < 1e-5);
    // World helper: distance / radius, then the conversion.
    let w = s.camera_distance(12.0, 2.0, 50f32.to_radians(), 900.0);
    assert_eq!(
        w,
        s.reference_camera_distance(6.0, 50f32.to_radians(), 900.0)
    );
    assert_eq!(camera_distance_in_radii(12.0, 2.0), 6.0);
    // Bad values: documented results, no panic.
    assert!(camera_distance_in_radii(1.0, 0.0).is_nan());
    assert!(camera_distance_in_radii(1.0, -2.0).is_nan());
    assert!(camera_distance_in_radii(1.0, f32::INFINITY).is_nan());
    assert!(s.reference_camera_distance(5.0, 0.0, 1080.0).is_nan());
    assert!(s.reference_camera_distance(5.0, 4.0, 1080.0).is_nan()); // > π: degrees passed by mistake
    assert!(s.reference_camera_distance(5.0, 1.0, 0.0).is_nan());
    assert!(s.reference_camera_distance(5.0, 1.0, f32::NAN).is_nan());
    assert_eq!(s.reference_camera_distance(0.5, 1.0, 1080.0), 0.5); // inside the sphere: unchanged
    assert_eq!(
        s.reference_camera_distance(f32::INFINITY, 1.0, 1080.0),
        f32::INFINITY
    );
    assert_eq!(s.select(&Query::new(100.0, 0.5, f32::NAN), 0.3).lod, 0);
}

#[test]
fn per_view_selects_the_nearest_view() {
    // View v's value for LOD 1 is v/23; the aggregate is 0.9.
    let bytes = table_from(
        &[10.0, 100.0],
        &[0.5],
        &[2.0, 8.0],
        2,
        &|_, _, _, lod| if lod == 0 { 0.0 } else { 0.9 },
        Some(&|v, _, _, _, lod| if lod == 0 { 0.0 } else { v as f64 / 23.0 }),
    );
    let s = Selector::open(&bytes).unwrap();
    let q = Query::new(30.0, 0.5, 3.0);
    for (v, dir) in VIEW_DIRECTIONS.iter().enumerate() {
        // Scaled and slightly perturbed: still nearest to view v (neighbours are ≥ 0.5 rad apart).
        let d = [dir[0] * 7.0 + 0.1, dir[1] * 7.0 - 0.2, dir[2] * 7.0 + 0.15];
        let p = s
            .probability(1, &q.with_view_direction(d))
            .unwrap()
            .probability;
        assert!(
            (f64::from(p) - v as f64 / 23.0).abs() < 1e-5,
            "view {v}: {p}"
        );
    }
    // Random directions: the view chosen is the brute-force nearest (largest dot product).
    let mut rng = Rng(21);
    for _ in 0..5000 {
        let d = [
            rng.unit() as f32 * 2.0 - 1.0,
            rng.unit() as f32 * 2.0 - 1.0,
            rng.unit() as f32 * 2.0 - 1.0,
        ];
        let dot = |v: &[f32; 3]| v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
        let best = (0..24)
            .max_by(|&a, &b| dot(&VIEW_DIRECTIONS[a]).total_cmp(&dot(&VIEW_DIRECTIONS[b])))
            .unwrap();
        let p = s
            .probability(1, &q.with_view_direction(d))
            .unwrap()
            .probability;
        assert!(
            (f64::from(p) - best as f64 / 23.0).abs() < 1e-5,
            "{d:?}: view {best}, got {p}"
        );
    }
    // No direction, zero, NaN or infinite direction: the aggregate.
    for d in [
        None,
        Some([0.0; 3]),
        Some([f32::NAN, 1.0, 0.0]),
        Some([f32::INFINITY, 0.0, 0.0]),
    ] {
        let q = Query {
            view_direction: d,
            ..q
        };
        assert!(
            (s.probability(1, &q).unwrap().probability - 0.9).abs() < 1e-5,
            "{d:?}"
        );
    }
    // A table without per-view data ignores the direction.
    let plain = table_from(
        &[10.0],
        &[0.5],
        &[2.0],
        2,
        &|_, _, _, lod| lod as f64 * 0.5,
        None,
    );
    let s = Selector::open(&plain).unwrap();
    assert!(
        (s.probability(1, &q.with_view_direction([1.0, 0.0, 0.0]))
            .unwrap()
            .probability
            - 0.5)
            .abs()
            < 1e-5
    );
}

#[test]
fn hysteresis_holds_under_jitter_and_switches_once_on_a_real_crossing() {
    // LOD 1's probability falls linearly in ln D from 0.8 at D = 2 to 0.0 at D = 32 (LOD 0 is 0).
    let cam = [2.0, 32.0];
    let bytes = table_from(
        &[100.0],
        &[0.5],
        &cam,
        2,
        &|_, _, c, lod| if lod == 0 { 0.0 } else { 0.8 - 0.8 * c as f64 },
        None,
    );
    let s = Selector::open(&bytes).unwrap();
    let (tau, margin) = (0.4f32, 0.05f32);
    // P(LOD 1) = 0.4 at D = 8 (the geometric middle). Jitter ±3% in D moves P by about ±0.009 < margin.
    let p_at = |d: f32| {
        s.probability(1, &Query::new(100.0, 0.5, d))
            .unwrap()
            .probability
    };
    assert!((p_at(8.0) - 0.4).abs() < 1e-4);
    let mut rng = Rng(5);
    let mut h = Hysteresis::new();
    let mut plain_switches = 0;
    let mut held_switches = 0;
    let (mut last_plain, mut last_held) = (None, None);
    for _ in 0..10_000 {
        let d = 8.0 * (1.0 + 0.03 * (2.0 * rng.unit() as f32 - 1.0));
        let q = Query::new(100.0, 0.5, d);
        let plain = s.select(&q, tau).lod;
        let held = h.select(&s, &q, tau, margin).lod;
        if last_plain.is_some_and(|l| l != plain) {
            plain_switches += 1;
        }
        if last_held.is_some_and(|l| l != held) {
            held_switches += 1;
        }
        last_plain = Some(plain);
        last_held = Some(held);
        // Never a LOD whose probability exceeds τ.
        assert!(s.probability(held, &q).unwrap().probability <= tau);
    }
    assert!(
        plain_switches > 1000,
        "the jitter really crosses the switch point ({plain_switches})"
    );
    assert!(
        held_switches <= 1,
        "hysteresis flip-flopped {held_switches} times"
    );

    // A real crossing: approach from far (coarse) to near and back, switching exactly once each way.
    let mut h = Hysteresis::new();
    let mut path: Vec<f32> = (0..200).map(|i| 30.0 - 28.0 * i as f32 / 199.0).collect();
    path.extend(path.clone().iter().rev());
    let mut lods = Vec::new();
    for &d in &path {
        let q = Query::new(100.0, 0.5, d + 0.02 * (rng.unit() as f32 - 0.5));
        lods.push(h.select(&s, &q, tau, margin).lod);
    }
    let switches: Vec<usize> = (1..lods.len())
        .filter(|&i| lods[i] != lods[i - 1])
        .collect();
    assert_eq!(lods[0], 1);
    assert_eq!(*lods.last().unwrap(), 1);
    assert_eq!(switches.len(), 2, "{switches:?}");
    // Going finer happens as soon as P(LOD 1) > τ (D < 8); going coarser only at P ≤ τ − margin (D ≥ 10.1).
    let d_finer = path[switches[0]];
    let d_coarser = path[switches[1]];
    assert!(d_finer < 8.0 && d_finer > 7.5, "{d_finer}");
    assert!(
        p_at(d_coarser) <= tau - margin + 1e-3 && d_coarser > 9.5,
        "{d_coarser}"
    );

    // State: 4 bytes, reset, and bad margins count as 0.
    assert!(core::mem::size_of::<Hysteresis>() <= 4);
    assert_eq!(h.current(), Some(1));
    h.reset();
    assert_eq!(h.current(), None);
    let q = Query::new(100.0, 0.5, 20.0);
    assert_eq!(h.select(&s, &q, tau, f32::NAN).lod, 1);
    assert_eq!(
        h.select(&s, &Query::new(100.0, 0.5, f32::NAN), tau, 0.1)
            .lod,
        0
    );
    assert_eq!(h.current(), Some(0));
}
