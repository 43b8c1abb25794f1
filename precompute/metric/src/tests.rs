//! End-to-end tests of the metric: threshold grating, paper Figure 3, the paper's §2.2/§2.5
//! claims, pooling against direct evaluation, formula cases, symmetry and error handling.

use super::aggregate::aggregate;
use super::pooling::{naive_pool, GaussianPool, PoolScratch};
use super::*;

fn sine_image(w: usize, h: usize, amplitude: f64, cycles_per_px: f64, theta: f64) -> Image {
    let (c, s) = (theta.cos(), theta.sin());
    let mut data = Vec::with_capacity(w * h);
    for j in 0..h {
        for i in 0..w {
            let x = (i as f64 - w as f64 / 2.0) * c + (j as f64 - h as f64 / 2.0) * s;
            data.push((amplitude * (std::f64::consts::TAU * cycles_per_px * x).cos()) as f32);
        }
    }
    Image::from_vec(w, h, data).unwrap()
}

fn run_contrast(c: &Image, viewing: &Viewing, settings: &MetricSettings) -> Evaluation {
    let plan = SignalPlan::for_viewings(c.width(), c.height(), [viewing]).unwrap();
    let mut ws = plan.workspace();
    let spec = plan.forward(c, &mut ws).unwrap();
    let f = CsfFilter::new(&plan, viewing).unwrap();
    let fp = Footprint::full(c.width(), c.height());
    f.evaluate(&spec, &fp, None, settings, &mut ws)
        .and_then(|cell| cell.maps())
        .unwrap()
}

#[test]
fn threshold_grating_peaks_at_one() {
    // A 4 cpd vertical grating at 0.5 m (ppd ≈ 31.5) of contrast 1/S(ρ) on a 384² image.
    // Discretisation: the image window spreads the grating's line spectrum over ±2/384 cycles/px
    // (±0.16 cpd) where S varies by < 0.5%; the peak sampled at pixel centres is within
    // 1 − cos(π·ρ/ppd) ≈ 0 of the continuous one because x = 0 is a pixel position. Tolerance 1%
    // on |c| (and so β·1% ≈ 3.5% relative on −ln(1 − P)).
    let viewing = Viewing::new(0.5, 100.0);
    let ppd = viewing.pixels_per_degree();
    let (w, h) = (384, 384);
    let rho = 4.0;
    let plan = SignalPlan::for_viewings(w, h, [&viewing]).unwrap();
    let f = CsfFilter::new(&plan, &viewing).unwrap();
    let params = CsfParams {
        adaptation_luminance: 100.0,
        image_area_deg2: f.image_area_deg2(),
        distance_m: 0.5,
        eccentricity_deg: 0.0,
    };
    let s = csf::sensitivity(rho, 0.0, &params);
    let c = sine_image(w, h, 1.0 / s, rho / ppd, 0.0);
    let mut ws = plan.workspace();
    let spec = plan.forward(&c, &mut ws).unwrap();
    let e = f
        .evaluate(
            &spec,
            &Footprint::full(w, h),
            None,
            &MetricSettings::default(),
            &mut ws,
        )
        .and_then(|cell| cell.maps())
        .unwrap();
    // The image centre (w/2, h/2) is a peak of the cosine.
    let centre = (h / 2) * w + w / 2;
    let c0 = e.filtered_contrast.data()[centre];
    assert!((c0 - 1.0).abs() < 0.01, "|c| at the peak = {c0}");
    let p0 = f64::from(e.visibility.data()[centre]);
    let want = 1.0 - (-1.0f64).exp();
    assert!(
        (p0 - want).abs() < 0.015,
        "P at the peak = {p0}, want {want}"
    );
    // Half a period away (a trough) the magnitude is the same.
    let half = (ppd / rho / 2.0).round() as usize;
    let c1 = e.filtered_contrast.data()[centre + half];
    assert!((c1 + 1.0).abs() < 0.02, "trough {c1}");
}

/// The Figure 3 setting documented in docs/metric.md: a 260² sine patch, 13 periods of 20 px
/// (3.15 cpd at 1 m), contrast 0.85 %, at 100 cd/m²; the average (`mean`) probability.
pub(crate) fn figure3_patch() -> Image {
    sine_image(260, 260, 0.0085, 1.0 / 20.0, 0.0)
}

#[test]
fn figure3_visibility_falls_with_distance() {
    let patch = figure3_patch();
    let settings = MetricSettings::default();
    let mut means = Vec::new();
    let mut visible_share = Vec::new();
    for d in [1.0, 2.0, 3.0] {
        let e = run_contrast(&patch, &Viewing::new(d, 100.0), &settings);
        means.push(e.probabilities.mean);
        let n = e.visibility.data().iter().filter(|&&p| p > 0.5).count();
        visible_share.push(n as f64 / e.visibility.len() as f64);
    }
    eprintln!("Figure 3 means {means:?}, share of P > 0.5: {visible_share:?}");
    // Paper: 0.71, 0.52, 0.41. Ours (docs/metric.md), to 0.005 (implementation changes beyond that
    // must update the docs).
    for (got, want) in means.iter().zip([0.687, 0.595, 0.382]) {
        assert!((got - want).abs() < 0.005, "means {means:?}");
    }
    assert!(means[0] > means[1] && means[1] > means[2]);
    // The bright bands (peaks and troughs) narrow.
    assert!(visible_share[0] > visible_share[1] && visible_share[1] > visible_share[2]);
}

/// A small faceting-like signal: an 8-segment flat-shaded disc's intensity steps, scaled by
/// `gain` (the full-strength steps are far above threshold, where every probability saturates).
fn faceted_contrast(n: usize, gain: f64) -> Image {
    let mut data = vec![0.0f32; n * n];
    let r = n as f64 * 0.4;
    for j in 0..n {
        for i in 0..n {
            let x = i as f64 + 0.5 - n as f64 / 2.0;
            let y = j as f64 + 0.5 - n as f64 / 2.0;
            let rr = (x * x + y * y).sqrt();
            if rr < r {
                let smooth = (1.0 - (rr / r).powi(2)).sqrt();
                let a = y.atan2(x);
                let seg = std::f64::consts::TAU / 8.0;
                let ac = ((a / seg).floor() + 0.5) * seg;
                let flat = smooth * (a - ac).cos().max(0.0);
                data[j * n + i] = (gain * 3.0 * (smooth.cbrt() - flat.max(1e-6).cbrt())) as f32;
            }
        }
    }
    Image::from_vec(n, n, data).unwrap()
}

#[test]
fn brighter_is_more_visible_and_farther_is_less() {
    let c = faceted_contrast(96, 0.02);
    let s = MetricSettings::default();
    let at = |d: f64, l: f64| run_contrast(&c, &Viewing::new(d, l), &s).probabilities;
    let dim = at(0.5, 1.0);
    let mid = at(0.5, 10.0);
    let bright = at(0.5, 100.0);
    assert!(
        dim.detect < mid.detect && mid.detect < bright.detect,
        "{dim:?} {mid:?} {bright:?}"
    );
    assert!(dim.mean < mid.mean && mid.mean < bright.mean);
    let near = at(0.3, 100.0);
    let far = at(2.0, 100.0);
    assert!(
        near.detect > bright.detect && bright.detect > far.detect,
        "{near:?} {far:?}"
    );
    assert!(near.mean > far.mean);
}

#[test]
fn detect_equals_naive_pooling_of_the_map() {
    let c = faceted_contrast(48, 0.05);
    let viewing = Viewing::new(0.3, 100.0); // σ = 0.3·18.9 ≈ 5.7 px
    let s = MetricSettings::default();
    let e = run_contrast(&c, &viewing, &s);
    let u: Vec<f32> = e
        .filtered_contrast
        .data()
        .iter()
        .map(|&c| c.abs().powf(3.5))
        .collect();
    let sigma = 0.3 * viewing.pixels_per_degree();
    let naive = naive_pool(&u, 48, 48, sigma);
    let nmax = naive.iter().copied().fold(0.0, f64::max);
    let want = 1.0 - (-nmax).exp();
    let umax = u.iter().copied().fold(0.0, f32::max) as f64;
    // The pooling's bound (docs/metric.md): 1.2e-3·max u on the exponent, ×exp(−x) ≤ 1 on P
    // (+ f32 slack).
    assert!(
        (e.probabilities.detect - want).abs() <= 1.2e-3 * umax + 1e-5,
        "detect {} naive {want}",
        e.probabilities.detect
    );
    assert!(e.probabilities.detect <= e.probabilities.max + 1e-6);
}

#[test]
fn single_pixel_and_one_degree_region() {
    let ppd = 31.5;
    let sigma = 0.3 * ppd;
    let (w, h) = (121, 121);
    let pool = GaussianPool::new(sigma);
    let mut s = PoolScratch::default();
    // One pixel of P = 0.9 in the middle: P_loc = 1 − (1 − P)^{G(0)}, G(0) = 1/(Σ g)².
    let p0: f64 = 0.9;
    let mut u = vec![0.0f32; w * h];
    u[60 * w + 60] = (-(1.0 - p0).ln()) as f32;
    let fp = Footprint::full(w, h);
    let r = aggregate(&u, &fp, pool.max_pooled(&u, w, h, &mut s));
    let g1: f64 = (-60..=60)
        .map(|n: i32| (-(f64::from(n * n)) / (2.0 * sigma * sigma)).exp())
        .sum();
    let want = 1.0 - (1.0 - p0).powf(1.0 / (g1 * g1));
    // Recursive-Gaussian peak error ≤ 4.6e-4 relative per axis (docs/metric.md), ×2 axes.
    assert!(
        (r.detect / want - 1.0).abs() < 1.5e-3,
        "{} vs {want}",
        r.detect
    );
    assert!((r.max - p0).abs() < 1e-6);
    assert!((r.psum - p0).abs() < 1e-6);
    assert!((r.mean - p0 / (w * h) as f64).abs() < 1e-9);
    // A disc of 1° diameter with P = 0.5: at its centre the Gaussian mass inside is
    // 1 − exp(−r²/(2σ²)) = 1 − exp(−0.25/0.18), so P_loc = 1 − 0.5^0.7506.
    let rad = 0.5 * ppd;
    let p1: f64 = 0.5;
    for (k, v) in u.iter_mut().enumerate() {
        let (x, y) = ((k % w) as f64 - 60.0, (k / w) as f64 - 60.0);
        *v = if x * x + y * y <= rad * rad {
            (-(1.0 - p1).ln()) as f32
        } else {
            0.0
        };
    }
    let r = aggregate(&u, &fp, pool.max_pooled(&u, w, h, &mut s));
    let mass = 1.0 - (-0.25f64 / 0.18).exp();
    let want = 1.0 - (1.0 - p1).powf(mass);
    // Pixelating a disc of radius 15.75 px changes the enclosed Gaussian mass by ~1%.
    assert!(
        (r.detect / want - 1.0).abs() < 0.01,
        "{} vs {want}",
        r.detect
    );
    assert!((r.max - p1).abs() < 1e-6);
}

#[test]
fn identical_images_give_zero_and_swapping_is_symmetric() {
    let n = 40;
    let cov = Image::from_vec(
        n,
        n,
        (0..n * n)
            .map(|k| {
                if (k % n) > 8 && (k % n) < 30 {
                    1.0
                } else {
                    0.0
                }
            })
            .collect(),
    )
    .unwrap();
    let reference = Image::from_vec(
        n,
        n,
        (0..n * n)
            .map(|k| {
                if cov.data()[k] > 0.0 {
                    0.2 + 0.01 * (k % 17) as f32
                } else {
                    0.18
                }
            })
            .collect(),
    )
    .unwrap();
    let mut lod = reference.clone();
    for (k, v) in lod.data_mut().iter_mut().enumerate() {
        if k % 5 == 0 && cov.data()[k] > 0.0 {
            *v *= 1.1;
        }
    }
    let v = Viewing::new(0.3, 100.0);
    let s = MetricSettings::default();
    let same = evaluate(&reference, &cov, &reference, &cov, &v, &s).unwrap();
    assert!(same.visibility.data().iter().all(|&p| p == 0.0));
    assert_eq!(same.probabilities, Probabilities::default());
    let a = evaluate(&reference, &cov, &lod, &cov, &v, &s).unwrap();
    let b = evaluate(&lod, &cov, &reference, &cov, &v, &s).unwrap();
    assert!(a.probabilities.detect > 0.0);
    assert_eq!(a.probabilities, b.probabilities); // FFT(−C) = −FFT(C) exactly
    assert_eq!(a.visibility, b.visibility);
    // Masking (SPEC §2.7) only ever lowers visibility.
    let m = MetricSettings { masking: true, ..s };
    let am = evaluate(&reference, &cov, &lod, &cov, &v, &m).unwrap();
    assert!(am.probabilities.detect <= a.probabilities.detect);
    assert!(am.probabilities.mean <= a.probabilities.mean);
}

#[test]
fn non_finite_input_is_an_error() {
    let ok = Image::filled(16, 16, 0.5);
    let v = Viewing::default();
    let s = MetricSettings::default();
    for bad_value in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut bad = ok.clone();
        bad.data_mut()[37] = bad_value;
        for k in 0..4 {
            let mut imgs = [&ok, &ok, &ok, &ok];
            imgs[k] = &bad;
            let r = evaluate(imgs[0], imgs[1], imgs[2], imgs[3], &v, &s);
            assert!(
                matches!(r, Err(MetricError::NonFinite { x: 5, y: 2, .. })),
                "{k}: {r:?}"
            );
        }
    }
    let bad_settings = MetricSettings {
        beta: f64::NAN,
        ..s
    };
    assert!(evaluate(&ok, &ok, &ok, &ok, &v, &bad_settings).is_err());
    assert!(evaluate(&ok, &ok, &ok, &ok, &Viewing::new(0.0, 10.0), &s).is_err());
}

#[test]
fn planned_objects_can_be_shared_across_threads() {
    // Compile-time property the bake relies on: plans, filters, spectra and masking maps are
    // shared read-only between threads; a workspace moves into one thread.
    fn shared<T: Send + Sync>() {}
    fn moved<T: Send>() {}
    shared::<SignalPlan>();
    shared::<CsfFilter>();
    shared::<Spectrum>();
    shared::<MaskingMap>();
    moved::<Workspace>();
    // And a cell evaluated on another thread gives the identical result.
    let c = faceted_contrast(40, 0.05);
    let v = Viewing::new(0.3, 100.0);
    let s = MetricSettings::default();
    let here = run_contrast(&c, &v, &s).probabilities;
    let there = std::thread::spawn(move || run_contrast(&c, &v, &s).probabilities)
        .join()
        .unwrap();
    assert_eq!(here, there);
}

#[test]
fn single_aggregator_evaluation_equals_the_full_one() {
    // `probability` computes one aggregator with the same passes and summation order as
    // `maps`, so the values must be bit-identical (with and without masking).
    let n = 40;
    let c = faceted_contrast(n, 0.08);
    let reference = Image::filled(n, n, 0.3);
    let mut partial = vec![1.0f32; n * n];
    for v in &mut partial[..n * 7] {
        *v = 0.0; // a footprint that is not the whole image
    }
    let cov = Image::from_vec(n, n, partial).unwrap();
    let fp = Footprint::new(&cov, &cov).unwrap();
    for (d, masking) in [(0.3, false), (0.5, true)] {
        let viewing = Viewing::new(d, 100.0);
        let settings = MetricSettings {
            masking,
            ..MetricSettings::default()
        };
        let plan = SignalPlan::for_viewings(n, n, [&viewing]).unwrap();
        let mut ws = plan.workspace();
        let f = CsfFilter::new(&plan, &viewing).unwrap();
        let m = masking.then(|| {
            let rs = plan
                .forward(
                    &reference_contrast(&reference, 100.0, 100.0).unwrap(),
                    &mut ws,
                )
                .unwrap();
            MaskingMap::new(&f, &rs, settings.masking_exponent, None, &mut ws).unwrap()
        });
        let spec = plan.forward(&c, &mut ws).unwrap();
        let all = f
            .evaluate(&spec, &fp, m.as_ref(), &settings, &mut ws)
            .and_then(|cell| cell.maps())
            .unwrap()
            .probabilities;
        assert!(all.detect > 0.0 && all.mean > 0.0, "{all:?}");
        for &a in Aggregator::ALL {
            let one_settings = MetricSettings {
                aggregator: a,
                ..settings
            };
            let one = f
                .evaluate(&spec, &fp, m.as_ref(), &one_settings, &mut ws)
                .map(|cell| cell.probability())
                .unwrap();
            assert_eq!(one.to_bits(), all.get(a).to_bits(), "{a:?} at {d} m");
        }
    }
}

/// A seeded generator of values in [0, 1) (splitmix64), for test images.
pub(crate) fn unit_values(seed: u64, n: usize) -> Vec<f32> {
    let mut state = seed;
    (0..n)
        .map(|_| {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect()
}

/// Filters planned together (cells that differ only in luminance share the CSF's powers) are
/// the filters planned one by one, weight for weight, in the cells' order, whatever is stored.
#[test]
fn filters_planned_together_are_each_filter_bit_for_bit() {
    let n = 40;
    // Two observer distances, interleaved with three luminances, and a lone third distance.
    let cells: Vec<Viewing> = [
        (0.5, 1.0),
        (2.0, 1.0),
        (0.5, 30.0),
        (2.0, 30.0),
        (0.5, 300.0),
        (3.0, 100.0),
        (2.0, 300.0),
    ]
    .iter()
    .map(|&(d, l)| Viewing::new(d, l))
    .collect();
    for stored in [usize::MAX, 4] {
        let plan = MetricPlan::with_stored_filters(n, n, &cells, MetricSettings::default(), stored)
            .unwrap();
        let signal = plan.signal_plan();
        let (_, _, pw, ph) = signal.dims();
        for (i, (f, v)) in plan.filters().iter().zip(&cells).enumerate() {
            assert_eq!(f.viewing(), v);
            assert_eq!(f.is_stored(), i < stored);
            let alone = CsfFilter::new(signal, v).unwrap();
            for kx in 0..=pw / 2 {
                for ky in 0..ph {
                    assert_eq!(
                        f.sensitivity_at(kx, ky).to_bits(),
                        alone.sensitivity_at(kx, ky).to_bits(),
                        "cell {i} bin ({kx}, {ky})"
                    );
                }
            }
        }
    }
}

/// A `detect` cell whose rows stop early (the pooled maximum certainly saturated in the first
/// rows: `SaturationWatch`) gives what the whole cell gives, 1.0, and a cell that does not
/// saturate is computed whole: the plan's `compare` (which may stop) against the maps
/// (which never do), bit for bit.
#[test]
fn rows_stopped_at_saturation_give_the_whole_cells_probability() {
    let (w, h) = (64, 256);
    let reference = Image::filled(w, h, 0.5);
    let cov = Image::filled(w, h, 1.0);
    for (gain, saturates) in [(1.0f32, true), (0.004, false)] {
        // A faceting signal in the first rows only: the watch can decide by row 64 of 256.
        let lod = Image::from_vec(
            w,
            h,
            unit_values(9, w * h)
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    if i / w < 40 {
                        0.5 + gain * (v - 0.5)
                    } else {
                        0.5
                    }
                })
                .collect(),
        )
        .unwrap();
        let cells = [Viewing::new(0.5, 100.0), Viewing::new(3.0, 1.0)];
        let plan = MetricPlan::new(w, h, &cells, MetricSettings::default()).unwrap();
        let mut scratch = plan.scratch();
        let prepared = plan
            .prepare_reference(&reference, &cov, &mut scratch)
            .unwrap();
        let mut got = [0.0; 2];
        plan.compare(&prepared, &lod, &cov, &mut scratch, &mut got)
            .unwrap();
        for (k, &p) in got.iter().enumerate() {
            let maps = plan
                .compare_maps(&prepared, &lod, &cov, k, &mut scratch)
                .unwrap();
            assert_eq!(
                p.to_bits(),
                maps.probabilities.detect.to_bits(),
                "gain {gain} cell {k}"
            );
        }
        assert_eq!(got[0] == 1.0, saturates, "{got:?}");
    }
}

#[test]
fn the_plan_equals_contrast_then_filter_bit_for_bit() {
    // `MetricPlan` computes the reference's response once; each comparison must still give
    // exactly what the step-by-step path gives (faceting_contrast with L = L_a = 1, a forward
    // FFT, `probability` per cell), with and without masking, and a patched reference exactly
    // what preparing the patched image gives.
    let n = 48;
    let reference = Image::from_vec(n, n, unit_values(1, n * n)).unwrap();
    let lod = Image::from_vec(n, n, unit_values(2, n * n)).unwrap();
    let mut cov: Vec<f32> = unit_values(3, n * n);
    cov.iter_mut()
        .for_each(|c| *c = if *c < 0.3 { 0.0 } else { *c });
    let cov = Image::from_vec(n, n, cov).unwrap();
    let full = Image::filled(n, n, 1.0);
    let cells: Vec<Viewing> = [(0.3, 10.0), (1.0, 100.0)]
        .iter()
        .map(|&(d, l)| Viewing::new(d, l))
        .collect();
    // Every filter stored, the first only, none (evaluated per use): the same bits.
    for (masking, stored) in [
        (false, usize::MAX),
        (true, usize::MAX),
        (false, 1),
        (true, 0),
    ] {
        let settings = MetricSettings {
            masking,
            ..MetricSettings::default()
        };
        let plan = MetricPlan::with_stored_filters(n, n, &cells, settings, stored).unwrap();
        let stored_count = plan.filters().iter().filter(|f| f.is_stored()).count();
        assert_eq!(stored_count, stored.min(cells.len()));
        let mut scratch = plan.scratch();
        let prepared = plan
            .prepare_reference(&reference, &cov, &mut scratch)
            .unwrap();
        let mut got = [0.0; 2];
        plan.compare(&prepared, &lod, &full, &mut scratch, &mut got)
            .unwrap();

        let sp = plan.signal_plan();
        let mut ws = sp.workspace();
        let c = faceting_contrast(&reference, &cov, &lod, &full, 1.0, 1.0).unwrap();
        let maps = plan
            .compare_maps(&prepared, &lod, &full, 0, &mut scratch)
            .unwrap();
        assert_eq!(scratch.faceting_signal(), &c);
        assert_eq!(maps.probabilities.detect, got[0]);
        let spec = sp.forward(&c, &mut ws).unwrap();
        let fp = Footprint::new(&cov, &full).unwrap();
        let rs = sp
            .forward(&reference_contrast(&reference, 1.0, 1.0).unwrap(), &mut ws)
            .unwrap();
        for (k, f) in plan.filters().iter().enumerate() {
            let m = masking.then(|| MaskingMap::new(f, &rs, 0.7, None, &mut ws).unwrap());
            let want = f
                .evaluate(&spec, &fp, m.as_ref(), &settings, &mut ws)
                .map(|cell| cell.probability())
                .unwrap();
            assert!(want > 0.0);
            assert_eq!(
                got[k].to_bits(),
                want.to_bits(),
                "cell {k}, masking {masking}"
            );
        }

        // A patched reference: three pixels replaced.
        let patch = [
            (5usize, 0.9f32, 1.0f32),
            (100, 0.0, 0.0),
            (n * n - 1, 0.25, 0.5),
        ];
        let patched = prepared.with_pixels(patch);
        let mut image = reference.clone();
        let mut image_cov = cov.clone();
        for &(i, v, c) in &patch {
            image.data_mut()[i] = v;
            image_cov.data_mut()[i] = c;
        }
        let mut a = [0.0; 2];
        let mut b = [0.0; 2];
        plan.compare(&patched, &lod, &cov, &mut scratch, &mut a)
            .unwrap();
        let direct = plan
            .prepare_reference(&image, &image_cov, &mut scratch)
            .unwrap();
        plan.compare(&direct, &lod, &cov, &mut scratch, &mut b)
            .unwrap();
        if masking {
            // The masker stays the unpatched reference's: equal only without masking.
            assert!(a.iter().all(|p| p.is_finite()));
        } else {
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        }
    }
}

#[test]
fn the_plan_rejects_wrong_sizes() {
    let plan =
        MetricPlan::new(8, 8, &[Viewing::new(0.5, 100.0)], MetricSettings::default()).unwrap();
    let mut scratch = plan.scratch();
    let small = Image::filled(4, 8, 0.5);
    let ok = Image::filled(8, 8, 0.5);
    assert!(matches!(
        plan.prepare_reference(&small, &ok, &mut scratch),
        Err(MetricError::SizeMismatch { .. })
    ));
    let r = plan.prepare_reference(&ok, &ok, &mut scratch).unwrap();
    let mut out = [0.0];
    assert!(plan
        .compare(&r, &small, &ok, &mut scratch, &mut out)
        .is_err());
    assert!(plan.compare_maps(&r, &ok, &ok, 1, &mut scratch).is_err());
}

#[test]
fn the_scratch_times_each_stage_within_the_calls() {
    // Every stage of a prepare + compare is timed (non-zero: each does work on 48² pixels), and
    // the stages of a call add up to no more than the call's own wall time.
    let n = 48;
    let reference = Image::from_vec(n, n, unit_values(4, n * n)).unwrap();
    let lod = Image::from_vec(n, n, unit_values(5, n * n)).unwrap();
    let full = Image::filled(n, n, 1.0);
    let cells = [Viewing::new(0.5, 100.0), Viewing::new(2.0, 10.0)];
    let settings = MetricSettings {
        aggregator: Aggregator::Detect,
        ..MetricSettings::default()
    };
    let plan = MetricPlan::new(n, n, &cells, settings).unwrap();
    let mut scratch = plan.scratch();
    assert_eq!(scratch.times(), StageTimes::default());
    let start = std::time::Instant::now();
    let prepared = plan
        .prepare_reference(&reference, &full, &mut scratch)
        .unwrap();
    let prepare_wall = start.elapsed();
    let after_prepare = scratch.times();
    assert!(!after_prepare.reference.is_zero() && after_prepare.reference <= prepare_wall);
    let mut out = [0.0; 2];
    let start = std::time::Instant::now();
    plan.compare(&prepared, &lod, &full, &mut scratch, &mut out)
        .unwrap();
    let compare_wall = start.elapsed();
    let t = scratch.times();
    for (stage, d) in [
        ("signal", t.signal),
        ("forward", t.forward),
        ("filter", t.filter),
        ("aggregate", t.aggregate),
    ] {
        assert!(!d.is_zero(), "{stage} not timed");
    }
    assert_eq!(t.reference, after_prepare.reference);
    assert!(t.total() - t.reference <= compare_wall);
}
