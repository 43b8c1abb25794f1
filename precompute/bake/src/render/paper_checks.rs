//! Qu & Meyer's claims about the faceting signal (§2.1 Eqs. 1–2, §2.3, Figure 1), checked
//! quantitatively on rendered images (SPEC §5).
//!
//! Setup (Figure 1): an open cylinder around Y, seen from +Z with the headlight, so the light is
//! perpendicular to the axis and `I = n·l = cos θ` with θ the normal's angle from the light.
//! A narrow projection (fov_y 20°) at D = 8 keeps perspective mild; the analytic cylinder is
//! rendered at the same samples ([`super::analytic`]).

use glam::Vec3;

use super::analytic::{self, Cylinder};
use super::*;
use crate::camera::{Camera, Projection};
use crate::procedural;
use crate::scene::{Bounds, Model};

const PROJ: Projection = Projection {
    fov_y_deg: 20.0,
    viewport_height: 1080,
};
const D: f64 = 8.0;

/// One flat facet's faceting signal measured on the middle scanline.
#[derive(Debug)]
struct Facet {
    /// Signed angle of the facet normal from the light (θ_k), radians.
    theta: f64,
    /// The measured range of `flat − exact` across the facet: its step amplitude.
    amplitude: f64,
    /// Eq. 1 evaluated at the facet: `|dI/dx|(x_k) · w_k`.
    eq1: f64,
}

fn cylinder_camera(model: &Model) -> Camera {
    Camera::new(&Bounds::of_model(model), Vec3::Z, D, &PROJ).unwrap()
}

/// The middle two rows of the window (the scanline of Figure 1).
fn scanline_rows(cam: &Camera) -> std::ops::Range<usize> {
    cam.window / 2 - 1..cam.window / 2 + 1
}

/// Measures every front facet of an open `segments`-gon cylinder of radius `r` (flat shading).
fn facets(r: f64, segments: u32) -> Vec<Facet> {
    let model = procedural::cylinder_with(r as f32, 1.0, segments, false);
    let cam = cylinder_camera(&model);
    let n = cam.window;
    let settings = RenderSettings {
        shading: Shading::Flat,
        ..RenderSettings::default()
    };
    let rows = scanline_rows(&cam);
    let flat = Renderer::new(&model)
        .unwrap()
        .render_region(&cam, &settings, 0..n, rows.clone())
        .unwrap();
    let exact = Cylinder {
        radius: r,
        half_height: 1.0,
    };
    let ideal = analytic::render(&exact, &cam, &settings, 0..n, rows).unwrap();
    let half = n as f64 / 2.0;
    let step = 2.0 * std::f64::consts::PI / f64::from(segments);
    let mut out = Vec::new();
    for k in 0..segments {
        let (pa, pb) = (f64::from(k) * step, f64::from(k + 1) * step);
        let mid = 0.5 * (pa + pb);
        // Facet normal (cos φ, 0, sin φ); the headlight is +Z; front facets have sin φ > 0.
        if mid.sin() <= 0.0 {
            continue;
        }
        let theta = mid.cos().atan2(mid.sin()); // signed angle from +Z towards +X
        let vert = |phi: f64| Vec3::new((r * phi.cos()) as f32, 0.0, (r * phi.sin()) as f32);
        // Only facets whose both edges are in front of the perspective silhouette (the true
        // surface's rays through the facet then hit the arc between the two edges).
        let visible = |phi: f64| {
            let radial = Vec3::new(phi.cos() as f32, 0.0, phi.sin() as f32);
            (cam.position - vert(phi)).dot(radial) > 0.0
        };
        if !visible(pa) || !visible(pb) {
            continue;
        }
        let xa = cam.project(vert(pa)).unwrap().0 + half;
        let xb = cam.project(vert(pb)).unwrap().0 + half;
        let (xa, xb) = (xa.min(xb), xa.max(xb));
        // Pixels wholly inside the facet: [i, i + 1] ⊂ [xa, xb].
        let (i0, i1) = (xa.ceil() as usize, xb.floor() as usize);
        let covered = (i0..i1).all(|i| {
            (0..2).all(|row| {
                flat.coverage.get(i, row) == Some(1.0) && ideal.coverage.get(i, row) == Some(1.0)
            })
        });
        if i1 < i0 + 8 || !covered {
            continue;
        }
        // The facet's width in x (object units).
        let w = (r * pa.cos() - r * pb.cos()).abs();
        // The signal S = flat − exact per interior pixel (mean of the two rows), and its values
        // at the facet's two edges by linear extrapolation from the two outermost pixels on
        // each side (≤ 1.5 px; the curvature of S makes that error ≲ 1e-3 of the amplitude).
        let sig: Vec<f64> = (i0..i1)
            .map(|i| {
                (0..2)
                    .map(|row| {
                        f64::from(flat.value.get(i, row).unwrap())
                            - f64::from(ideal.value.get(i, row).unwrap())
                    })
                    .sum::<f64>()
                    / 2.0
            })
            .collect();
        let m = sig.len();
        let at_a = sig[0] + (sig[0] - sig[1]) * ((i0 as f64 + 0.5) - xa);
        let at_b = sig[m - 1] + (sig[m - 1] - sig[m - 2]) * (xb - (i1 as f64 - 0.5));
        let amplitude = (at_a - at_b).abs();
        // Eq. 1: dI/dx = −x / (r·sqrt(r² − x²)) at the facet's x_k = r·sin θ_k.
        let xk = r * theta.sin();
        let eq1 = (xk / (r * (r * r - xk * xk).sqrt())).abs() * w;
        out.push(Facet {
            theta,
            amplitude,
            eq1,
        });
    }
    out
}

#[test]
fn eq1_flat_faceting_amplitude_grows_towards_the_silhouette() {
    // Per facet, the measured step amplitude (the range of S = flat − exact across the facet,
    // edge values extrapolated from the interior pixels) must equal Eq. 1's |dI/dx|(x_k)·w_k,
    // which for a regular N-gon is exactly 2·sin θ_k·sin(π/N) (= cos(θ_k − π/N) − cos(θ_k +
    // π/N), the exact range, whatever the perspective, since rays through a facet's edges hit
    // the true surface at those edges). Tolerance 1 %: the extrapolation over ≤ 1.5 px and the
    // box filter's averaging of a curved S over a pixel (facets ≥ 8 px wide) err by ≲ 0.3 %.
    let f = facets(1.0, 16);
    assert!(f.len() >= 6, "{f:?}");
    for facet in &f {
        let rel = facet.amplitude / facet.eq1 - 1.0;
        assert!(rel.abs() < 0.01, "{facet:?}: {rel}");
        let exact = 2.0 * facet.theta.sin().abs() * (std::f64::consts::PI / 16.0).sin();
        assert!((facet.eq1 / exact - 1.0).abs() < 1e-9);
    }
    // Growth towards the silhouette on each side: amplitude increases with |θ|.
    for side in [1.0, -1.0] {
        let mut s: Vec<&Facet> = f.iter().filter(|x| x.theta * side > 0.0).collect();
        s.sort_by(|a, b| a.theta.abs().total_cmp(&b.theta.abs()));
        assert!(s.len() >= 3);
        for pair in s.windows(2) {
            assert!(pair[1].amplitude > pair[0].amplitude * 1.2, "{pair:?}");
        }
    }
}

/// Fitted K in `amplitude = K · |sin θ|` over a cylinder's measured facets.
fn amplitude_per_sin(r: f64, segments: u32) -> f64 {
    let f = facets(r, segments);
    assert!(f.len() >= 6);
    let (num, den) = f.iter().fold((0.0, 0.0), |(n, d), x| {
        let s = x.theta.sin().abs();
        (n + x.amplitude * s, d + s * s)
    });
    num / den
}

#[test]
fn eq2_flat_faceting_amplitude_shrinks_with_radius_at_fixed_facet_width() {
    // At a fixed facet width w (segments ∝ radius, SPEC §5) Eq. 1 gives an amplitude
    // 2·sin θ·sin(π/N) ≈ w·sin θ / r: it falls as 1/r, the decrease Eq. 2 describes. At a
    // fixed segment count it does not depend on r. Fitting amplitude = K·|sin θ| per cylinder,
    // K must be 2·sin(π/N) within 2 % (the Eq. 1 test's 1 %, doubled because the facets of
    // the 32- and 64-gons are only 8–30 px wide, where the edge extrapolation errs more;
    // measured −1.3 % at N = 32).
    let cases = [(1.0, 16), (2.0, 32), (4.0, 64)];
    let k: Vec<f64> = cases
        .iter()
        .map(|&(r, n)| {
            let k = amplitude_per_sin(r, n);
            let want = 2.0 * (std::f64::consts::PI / f64::from(n)).sin();
            assert!(
                (k / want - 1.0).abs() < 0.02,
                "r = {r}, N = {n}: K = {k}, Eq. 1: {want}"
            );
            k
        })
        .collect();
    // Same edge length 2·r·sin(π/N) ≈ 0.39 for all three; amplitude halves per doubling of r.
    // Predicted ratios sin(π/16)/sin(π/32) = 1.990 and sin(π/32)/sin(π/64) = 1.998.
    eprintln!("Eq. 2 K(r = 1, 2, 4) = {k:?}");
    assert!((k[0] / k[1] / 2.0 - 1.0).abs() < 0.03, "{k:?}");
    assert!((k[1] / k[2] / 2.0 - 1.0).abs() < 0.03, "{k:?}");
    // Fixed segment count: no dependence on the radius.
    let k2 = amplitude_per_sin(2.0, 16);
    assert!((k2 / k[0] - 1.0).abs() < 0.02, "{k2} vs {}", k[0]);
}

/// Sum of squared differences over pixels where both images are fully covered (or, with
/// `all`, over every pixel).
fn energy(a: &Render, b: &Render, all: bool) -> f64 {
    a.value
        .data()
        .iter()
        .zip(b.value.data())
        .zip(a.coverage.data().iter().zip(b.coverage.data()))
        .filter(|(_, (ca, cb))| all || (**ca == 1.0 && **cb == 1.0))
        .map(|((x, y), _)| (f64::from(*x) - f64::from(*y)).powi(2))
        .sum()
}

#[test]
fn section_2_3_faceting_energy_orders_flat_gouraud_phong() {
    // SPEC §5: each model's LOD against the reference rendered with the same model (as the
    // table does), and against the analytic surface (as the paper's Figure 2 does).
    let reference = procedural::cylinder(256, false);
    let lod = procedural::cylinder(16, false);
    let cam = cylinder_camera(&reference);
    let n = cam.window;
    let rows = n / 2 - 4..n / 2 + 4;
    let (rr, rl) = (
        Renderer::new(&reference).unwrap(),
        Renderer::new(&lod).unwrap(),
    );
    let exact = Cylinder {
        radius: 1.0,
        half_height: 1.0,
    };
    let mut vs_ref = Vec::new();
    let mut vs_exact = Vec::new();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let s = RenderSettings {
            shading,
            ..RenderSettings::default()
        };
        let a = rr.render_region(&cam, &s, 0..n, rows.clone()).unwrap();
        let b = rl.render_region(&cam, &s, 0..n, rows.clone()).unwrap();
        let ideal = analytic::render(&exact, &cam, &s, 0..n, rows.clone()).unwrap();
        vs_ref.push(energy(&a, &b, true));
        vs_exact.push(energy(&b, &ideal, false));
    }
    // Measured (docs/rendering.md): vs the reference 15.8 : 4.1 : 2.95; the ordering must hold
    // with a clear margin (×1.2) — not merely by round-off.
    eprintln!("§2.3 cylinder energies vs reference {vs_ref:?}, vs exact {vs_exact:?}");
    assert!(
        vs_ref[0] > 1.2 * vs_ref[1] && vs_ref[1] > 1.2 * vs_ref[2],
        "{vs_ref:?}"
    );
    assert!(
        vs_exact[0] > 1.2 * vs_exact[1] && vs_exact[1] > 1.2 * vs_exact[2],
        "{vs_exact:?}"
    );

    // The same on spheres (icosphere 2 against icosphere 5), full window.
    let reference = procedural::icosphere(5);
    let lod = procedural::icosphere(2);
    let cam = Camera::new(
        &Bounds::of_model(&reference),
        Vec3::new(0.3, 0.5, 0.8),
        8.0,
        &Projection::default(),
    )
    .unwrap();
    let (rr, rl) = (
        Renderer::new(&reference).unwrap(),
        Renderer::new(&lod).unwrap(),
    );
    let mut e = Vec::new();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let s = RenderSettings {
            shading,
            ..RenderSettings::default()
        };
        e.push(energy(
            &rr.render(&cam, &s).unwrap(),
            &rl.render(&cam, &s).unwrap(),
            true,
        ));
    }
    eprintln!("§2.3 icosphere energies {e:?}");
    assert!(e[0] > 1.2 * e[1] && e[1] > 1.2 * e[2], "{e:?}");
}

#[test]
fn figure1_profiles_follow_the_analytic_cylinder() {
    // Figure 1's curves: along the scanline over |x| < 0.9 r, flat deviates from
    // I(x) = sqrt(r² − x²)/r by up to its step amplitude 2·sin θ·sin(π/16) (≤ 0.36 there),
    // Gouraud less, Phong least. Phong's residual comes from the hit point on the chord rather
    // than the arc (the sagitta is 1 − cos(π/16) = 1.9 % of r): near |x| = 0.9 r, where
    // |dI/dx| ≈ 2, the facet's normal interpolation parameter and the true angle disagree by a
    // few hundredths; measured 0.030 (docs/rendering.md), bounded here by 0.04.
    let model = procedural::cylinder(16, false);
    let cam = cylinder_camera(&model);
    let n = cam.window;
    let r = Renderer::new(&model).unwrap();
    let rows = scanline_rows(&cam);
    let exact = Cylinder {
        radius: 1.0,
        half_height: 1.0,
    };
    let s = RenderSettings::default();
    let ideal = analytic::render(&exact, &cam, &s, 0..n, rows.clone()).unwrap();
    let mut max_dev = Vec::new();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let img = r
            .render_region(&cam, &RenderSettings { shading, ..s }, 0..n, rows.clone())
            .unwrap();
        let mut dev = 0.0f32;
        for i in 0..n {
            // |x| < 0.9 r in object units: the exact profile there is > 0.43.
            let want = ideal.value.get(i, 0).unwrap();
            if ideal.coverage.get(i, 0) != Some(1.0) || want < 0.44 {
                continue;
            }
            dev = dev.max((img.value.get(i, 0).unwrap() - want).abs());
        }
        max_dev.push(dev);
    }
    eprintln!("Figure 1 max deviations flat/gouraud/phong {max_dev:?}");
    assert!(max_dev[2] < 0.04, "{max_dev:?}");
    assert!(
        max_dev[0] > max_dev[1] && max_dev[1] > max_dev[2],
        "{max_dev:?}"
    );
    assert!(max_dev[0] < 0.36, "{max_dev:?}");
}
