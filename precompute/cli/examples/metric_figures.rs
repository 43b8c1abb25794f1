//! Regenerates the metric's figures in `docs/figures/metric-*.png` (issue 3, `docs/metric.md`):
//! the paper's Figure 3 (a sine patch and its visibility maps at 1, 2, 3 m), Daly's CSF over
//! frequency for several adaptation luminances, and a faceting signal (a 16-segment
//! flat-shaded cylinder against the smooth one, built analytically) with its spectrum's log
//! magnitude (the paper's Figure 2 frequency distributions) and its visibility maps.
//!
//! `cargo run --release -p facetlod --example metric_figures`

// The CLI's plotting module (the binary has no library target to import it from).
#[allow(dead_code)]
#[path = "../src/figure.rs"]
mod figure;

use std::path::{Path, PathBuf};

use anyhow::Result;
use facetlod_bake::image::Image;
use facetlod_bake::metric::{
    self, Csf, CsfFilter, CsfParams, Footprint, MetricSettings, SignalPlan, Viewing,
};
use figure::{LinePlot, Series};

fn out_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/figures")
}

/// The Figure 3 patch of `docs/metric.md`: 260², 13 periods of 20 px, contrast 0.85 %.
fn sine_patch() -> Image {
    let n = 260;
    let data = (0..n * n)
        .map(|k| {
            let x = (k % n) as f64 - n as f64 / 2.0;
            (0.0085 * (std::f64::consts::TAU * x / 20.0).cos()) as f32
        })
        .collect();
    Image::from_vec(n, n, data).unwrap_or_else(|| Image::filled(n, n, 0.0))
}

/// A cylinder (vertical axis, radius 0.4·n, height 0.8·n) under a headlight, smooth
/// (`v = cos φ` at the hit's angle φ = asin(x/r)) and flat-shaded with `segments` facets
/// (`v = cos φ_c`, φ_c the centre angle of the facet containing φ). Returns
/// (smooth value, flat value, coverage); background 0.18 (SPEC §1).
fn cylinder(n: usize, segments: u32) -> (Image, Image, Image) {
    let r = 0.4 * n as f64;
    let step = std::f64::consts::TAU / f64::from(segments);
    let mut smooth = Image::filled(n, n, 0.18);
    let mut flat = Image::filled(n, n, 0.18);
    let mut cov = Image::filled(n, n, 0.0);
    for j in 0..n {
        let y = j as f64 + 0.5 - n as f64 / 2.0;
        if y.abs() > 0.4 * n as f64 {
            continue;
        }
        for i in 0..n {
            let x = i as f64 + 0.5 - n as f64 / 2.0;
            if x.abs() >= r {
                continue;
            }
            let phi = (x / r).asin();
            // Facets start at φ = 0 half a facet off the view axis: one facet faces the viewer.
            let centre = ((phi / step + 0.5).floor()) * step;
            let k = j * n + i;
            smooth.data_mut()[k] = phi.cos() as f32;
            flat.data_mut()[k] = centre.cos().max(0.0) as f32;
            cov.data_mut()[k] = 1.0;
        }
    }
    (smooth, flat, cov)
}

fn main() -> Result<()> {
    let dir = out_dir();
    std::fs::create_dir_all(&dir)?;
    let settings = MetricSettings::default();

    // Figure 3: sine patch and its visibility maps at 1, 2, 3 m (100 cd/m²).
    let patch = sine_patch();
    figure::save_signed(&dir.join("metric-fig3-patch.png"), &patch, None)?;
    let viewings: Vec<Viewing> = [1.0, 2.0, 3.0]
        .iter()
        .map(|&d| Viewing::new(d, 100.0))
        .collect();
    let plan = SignalPlan::for_viewings(patch.width(), patch.height(), &viewings)?;
    let mut ws = plan.workspace();
    let spectrum = plan.forward(&patch, &mut ws)?;
    let fp = Footprint::full(patch.width(), patch.height());
    for v in &viewings {
        let f = CsfFilter::new(&plan, v)?;
        let e = f
            .evaluate(&spectrum, &fp, None, &settings, &mut ws)
            .and_then(|cell| cell.maps())?;
        let d = v.observer_distance_m;
        figure::save_heat(
            &dir.join(format!("metric-fig3-visibility-{d}m.png")),
            &e.visibility,
        )?;
        println!(
            "Figure 3, {d} m: mean {:.3} detect {:.3} max {:.3} (ppd {:.1}, {:.2} cpd)",
            e.probabilities.mean,
            e.probabilities.detect,
            e.probabilities.max,
            v.pixels_per_degree(),
            v.pixels_per_degree() / 20.0
        );
    }

    // Daly's CSF over frequency for several adaptation luminances.
    let mut plot = LinePlot {
        title: "Daly CSF S(ρ, θ = 0), i² = 100 deg², d = 0.5 m, e = 0".into(),
        x_label: "spatial frequency ρ (cycles/degree)".into(),
        y_label: "sensitivity S (1/threshold contrast)".into(),
        x_log: true,
        y_log: true,
        y_range: Some((1.0, 500.0)),
        ..LinePlot::default()
    };
    for la in [0.1, 1.0, 10.0, 100.0, 1000.0] {
        let p = CsfParams {
            adaptation_luminance: la,
            image_area_deg2: 100.0,
            distance_m: 0.5,
            eccentricity_deg: 0.0,
        };
        let pts = (0..=200)
            .map(|k| {
                let rho = 0.1 * 10f64.powf(f64::from(k) / 200.0 * 2.8);
                (rho, Csf::new(&p).sensitivity(rho, 0.0).max(1e-3))
            })
            .collect();
        plot.series
            .push(Series::line(format!("L_a = {la} cd/m²"), pts));
    }
    plot.save_png(&dir.join("metric-csf.png"))?;

    // Faceting signal of a 16-segment cylinder against the smooth one, 512², 0.5 m, 100 cd/m².
    let n = 512;
    let (smooth, flat, cov) = cylinder(n, 16);
    let c = metric::faceting_contrast(&smooth, &cov, &flat, &cov, 1.0, 1.0)?;
    figure::save_signed(&dir.join("metric-facet-signal.png"), &c, None)?;
    let v = Viewing::new(0.5, 100.0);
    let plan = SignalPlan::for_viewings(n, n, [&v])?;
    let mut ws = plan.workspace();
    let spectrum = plan.forward(&c, &mut ws)?;
    let (pw, ph) = (plan.padded_width(), plan.padded_height());
    // |FFT(C)| with DC in the middle (fftshift).
    let mut mag = Image::filled(pw, ph, 0.0);
    for y in 0..ph {
        for x in 0..pw {
            let kx = (x + pw - pw / 2) % pw;
            let ky = (y + ph - ph / 2) % ph;
            mag.data_mut()[y * pw + x] = spectrum.magnitude(kx, ky);
        }
    }
    figure::save_log_magnitude(&dir.join("metric-facet-spectrum.png"), &mag, 5.0)?;
    let f = CsfFilter::new(&plan, &v)?;
    let e = f
        .evaluate(
            &spectrum,
            &Footprint::new(&cov, &cov)?,
            None,
            &settings,
            &mut ws,
        )
        .and_then(|cell| cell.maps())?;
    figure::save_signed(
        &dir.join("metric-facet-filtered.png"),
        &e.filtered_contrast,
        None,
    )?;
    figure::save_heat(&dir.join("metric-facet-visibility.png"), &e.visibility)?;
    figure::save_heat(&dir.join("metric-facet-pooled.png"), &e.pooled_visibility)?;
    println!(
        "16-segment cylinder, 512², 0.5 m, 100 cd/m²: {:?} (padded {pw}×{ph}, ppd {:.1})",
        e.probabilities,
        v.pixels_per_degree()
    );
    println!("figures written to {}", dir.display());
    Ok(())
}
