use super::*;
use crate::camera::{view_directions, Camera};
use crate::config::{LightSetting, Preset};
use crate::procedural::cylinder_with;
use crate::scene::Bounds;

/// Side views of the cylinder (views whose largest component is x or z, 21° above or below the
/// equator), H = 240, 16 edge samples, a light from the camera's right and front and an ambient
/// term of 0.5. With a Lambertian light alone the faceting is strongest towards the terminator,
/// where the surface is dark and a multiplicative texture has little contrast to mask with; the
/// ambient term keeps the texture visible there, as on a real lit scene.
fn settings(distance: f64) -> HidingSettings {
    let bake = BakeSettings {
        viewport_height: 240,
        edge_samples: 16,
        views: vec![0, 3, 5, 6, 16, 19, 21, 22],
        light: LightSetting::Camera([1.0, 0.0, 1.0]),
        ambient: 0.5,
        ..Preset::Preview.settings()
    };
    HidingSettings::new(distance, bake)
}

/// Segments of the fixtures' geometry: the sector boundaries' one-segment blend is under a
/// pixel at the tests' sizes.
const FINE: u32 = 480;

/// The cylinder's faceting isolated from its outline: LOD 0 is the smooth cylinder (`FINE`
/// segments, analytic normals), the "LOD" the same geometry with the normals of `facets` flat
/// facets (every side vertex gets the normal of its facet's middle), so the two differ only in
/// shading, by a sawtooth across each facet: the faceting signal of Qu & Meyer §2's cylinder
/// without the silhouette's and rim's vertices, which otherwise dominate the `detect` maximum
/// and which an interior texture cannot mask.
fn chain(facets: u32) -> Chain {
    let smooth = cylinder_with(1.0, 0.6, FINE, true);
    let mut faceted = smooth.clone();
    let per = FINE / facets;
    for v in 0..2 * (FINE as usize + 1) {
        let j = (v / 2) as u32;
        // A vertex on a facet boundary keeps the facet to its right (the blend is one segment).
        let k = (j / per).min(facets - 1);
        let phi = std::f32::consts::TAU * (k as f32 + 0.5) / facets as f32;
        faceted.normals[v] = glam::Vec3::new(phi.cos(), 0.0, phi.sin());
    }
    Chain {
        names: vec!["smooth".into(), "faceted".into()],
        lods: vec![smooth, faceted],
        reference: None,
        warnings: Vec::new(),
        notes: Vec::new(),
    }
}

#[test]
fn the_cylinders_dominant_frequency_is_its_facets_projected_frequency() {
    let (facets, d) = (40u32, 4.0);
    let c = chain(facets);
    let s = settings(d);
    let (per_view, overall) = measure(&c, &s).unwrap();
    // The facets' projected frequency at the image centre, from the geometry alone: project
    // the facet boundaries on the cylinder's middle circle and take the spacing of the two
    // beside the principal point (the cylinder's axis projects to the image's vertical, so
    // the stripes are vertical).
    let bounds = Bounds::of_model(&c.lods[0]);
    let ppd = s.bake.viewing(s.light, s.observer).pixels_per_degree();
    for (k, spectrum) in &per_view {
        let cam = Camera::new(&bounds, view_directions()[*k], d, &s.bake.projection()).unwrap();
        let mut xs: Vec<f64> = (0..facets)
            .filter_map(|j| {
                let phi = std::f32::consts::TAU * j as f32 / facets as f32;
                let p = glam::Vec3::new(phi.cos(), 0.0, phi.sin());
                // Front-facing edges only.
                ((p - cam.position).dot(p) < 0.0)
                    .then(|| cam.project(p))
                    .flatten()
            })
            .map(|(x, _)| x)
            .collect();
        xs.sort_by(f64::total_cmp);
        let i = xs.partition_point(|&x| x < 0.0);
        let spacing = xs[i] - xs[i - 1];
        let expected = ppd / spacing;
        let got = spectrum.expect("energy");
        eprintln!(
            "view {k}: {:.2} cpd measured, {expected:.2} from the geometry",
            got.cycles_per_degree
        );
        // Within 10 % (the bound): the estimate is the peak ring's centroid, 1/8-octave
        // rings, on a window of about 100 px.
        assert!(
            (got.cycles_per_degree / expected - 1.0).abs() < 0.10,
            "view {k}: {:.2} cpd vs the facets' {expected:.2}",
            got.cycles_per_degree
        );
        // Vertical stripes: the frequency vector is along x, and the signal is oriented.
        assert!(
            got.orientation_deg.abs() < 15.0 && got.anisotropy > 0.5,
            "{got:?}"
        );
    }
    assert!(overall.is_some());
}

#[test]
fn predict_inverts_the_masking_rule() {
    // R0 = 2·Rτ: a ≥ 2^(1/0.7) / c1.
    let (alpha, beta, tau) = (1.0, 3.5, 0.25);
    let r = |p: f64| alpha * (-(1.0f64 - p).ln()).powf(1.0 / beta);
    let rt = r(tau);
    let p0 = 1.0 - (-(2.0 * rt / alpha).powf(beta)).exp();
    let a = predict(p0, tau, alpha, beta, 4.0, 0.7);
    assert!((a - 2f64.powf(1.0 / 0.7) / 4.0).abs() < 1e-9, "{a}");
    assert_eq!(predict(0.1, tau, alpha, beta, 4.0, 0.7), 0.0);
}

#[test]
fn nearest_channel_picks_band_and_orientation() {
    assert_eq!(nearest_channel(4.0, 0.0), 3 * ORIENTATIONS);
    assert_eq!(nearest_channel(5.0, 31.0), 3 * ORIENTATIONS + 1);
    assert_eq!(nearest_channel(100.0, -89.0), 5 * ORIENTATIONS + 3);
    assert_eq!(nearest_channel(0.1, 170.0), 0);
}

#[test]
fn masking_falls_with_contrast_the_bisection_crosses_tau_and_is_frequency_selective() {
    // 40 facets at D = 8: P ≈ 0.7 without a texture (checked below), near enough to the
    // threshold for a texture to matter.
    let c = chain(40);
    let s = HidingSettings {
        tolerance: 0.02,
        ..settings(8.0)
    };
    let r = lower_bound(&c, &s, 0, &NoProgress).unwrap();
    assert!(r.p0 > 0.5, "{r:?}");
    let f = r.noise_frequency;
    let p = |a: f64, f: f64| {
        crate::engine::probabilities("t", &c, &s.probe(f, Some(a)), &NoProgress).unwrap()[1]
    };
    // P falls as the contrast grows (masking).
    let mut last = r.p0;
    for a in [0.125, 0.25, 0.5, 0.75, 1.0] {
        let v = p(a, f);
        assert!(v <= last, "a = {a}: {v} after {last} ({:?})", r.evaluations);
        last = v;
    }
    assert!(last < 0.5 * r.p0, "a = 1 masks: {last} vs {}", r.p0);
    let a = r.a_star.expect("the matched noise hides the facets");
    eprintln!(
        "matched {f:.2} cycles/radius: p0 {:.3}, a* {a:.3} (P {:.3}), predicted {:?}",
        r.p0, r.p_star, r.predicted
    );
    // Crosses τ within the tolerance: a* meets it, a* − tolerance does not.
    assert!(r.p_star <= s.threshold && a > s.tolerance, "{r:?}");
    let below = p(a - s.tolerance, f);
    assert!(below > s.threshold, "P({}) = {below}", a - s.tolerance);
    // A noise 4 octaves below the signal's frequency masks less (the paper's premise): at the
    // matched a* it leaves the facets visible, and its own lower bound is higher (or none).
    assert!(p(a, f / 16.0) > s.threshold);
    let far = HidingSettings {
        frequency: Some(f / 16.0),
        ..s.clone()
    };
    let rf = lower_bound(&c, &far, 0, &NoProgress).unwrap();
    eprintln!("far: a* {:?}, P {:.3}", rf.a_star, rf.p_star);
    assert!(
        rf.a_star.is_none_or(|af| af > a),
        "far {:?} vs matched {a}",
        rf.a_star
    );
    // The closed form is of the bisection's order (it assumes every facet sits where the
    // noise's median contrast is, in one channel): within a factor of 4.
    let predicted = r.predicted.expect("a prediction");
    assert!(
        (0.25..4.0).contains(&(predicted / a)),
        "predicted {predicted} vs {a}"
    );
}

#[test]
fn spec_pointwise_masking_does_not_hide_the_facets() {
    // SPEC §2.7's single channel divides by |c_m| at the same pixel: the noise's zero crossings
    // leave the faceting there as visible as without it, and the texture's modulation of the
    // faceting adds energy, so the texture does not lower P (recorded in docs/metric.md as the
    // reason for the channel model).
    let c = chain(40);
    let s = HidingSettings {
        model: MaskingModel::Pointwise,
        ..settings(8.0)
    };
    let (_, overall) = measure(&c, &s).unwrap();
    let o = overall.unwrap();
    let radius_px = s.bake.projection().projected_radius_px(s.distance);
    let ppd = s.bake.viewing(s.light, s.observer).pixels_per_degree();
    let f = to_object(o.cycles_per_degree, radius_px, ppd);
    let p = |a: Option<f64>| {
        crate::engine::probabilities("t", &c, &s.probe(f, a), &NoProgress).unwrap()[1]
    };
    let (p0, p1) = (p(None), p(Some(1.0)));
    assert!(p1 > p0, "pointwise: {p0} → {p1}");
}
