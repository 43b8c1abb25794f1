//! Regenerates the renderer's figures in `docs/figures/` (see `docs/rendering.md`).
//!
//! `cargo run --release -p facetlod --example render_figures [-- out_dir]`
//!
//! * `render-figure1-scanline.png`: Qu & Meyer's Figure 1, a scanline of flat, Gouraud and Phong
//!   renders of a 16-segment cylinder under the headlight (perpendicular to its axis) against
//!   the analytic profile I(x) = sqrt(r² − x²)/r.
//! * `render-cylinder-{flat,gouraud,phong}.png`: the three renders, and
//!   `render-cylinder-signal-{flat,gouraud,phong}.png`: their faceting signals against a
//!   256-segment reference rendered with the same model (diverging map, common scale).
//! * `render-bunny-signal.png` / `render-bunny-visibility.png`: Figure 4, the faceting signal of
//!   the Stanford bunny against its 10 % LOD (view 0, D = 3, Phong) as contrast
//!   `C = 3·(f(v_ref) − f(v_lod))` and its visibility map at 1 m and 100 cd/m² (the metric).

// The CLI's plotting module (the binary has no library target to import it from).
#[allow(dead_code)]
#[path = "../src/figure.rs"]
mod figure;

use facetlod_bake::camera::{view_directions, Bounds, Camera, Projection};
use facetlod_bake::image::Image;
use facetlod_bake::procedural;
use facetlod_bake::render::analytic::{self, Cylinder};
use facetlod_bake::render::{RenderSettings, Renderer, Shading};
use figure::{LinePlot, Series};

fn main() -> anyhow::Result<()> {
    let out = figure::example_out_dir()?;

    // Figure 1: fov 20°, D = 8 (mild perspective), 16-segment open unit cylinder, headlight.
    let proj = Projection {
        fov_y_deg: 20.0,
        viewport_height: 1080,
    };
    let lod = procedural::cylinder(16, false);
    let reference = procedural::cylinder(256, false);
    let cam = Camera::new(&Bounds::of_model(&lod), glam::Vec3::Z, 8.0, &proj)?;
    let n = cam.window;
    let row = n / 2;
    let exact = Cylinder {
        radius: 1.0,
        half_height: 1.0,
    };
    let (rl, rr) = (Renderer::new(&lod)?, Renderer::new(&reference)?);
    // Object x of pixel column i on the scanline: where its ray meets the plane z = 0.
    let x_of = |i: usize| -> f64 {
        let d = cam.ray_direction(i as f64 + 0.5 - n as f64 / 2.0, 0.5);
        let t = -f64::from(cam.position.z) / f64::from(d.z);
        f64::from(cam.position.x) + t * f64::from(d.x)
    };
    let mut series = Vec::new();
    let mut pics = Vec::new();
    let mut signals = Vec::new();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let s = RenderSettings {
            shading,
            ..RenderSettings::default()
        };
        let img = rl.render_region(&cam, &s, 0..n, row..row + 1)?;
        let pts: Vec<(f64, f64)> = (0..n)
            .filter(|&i| img.coverage.get(i, 0) == Some(1.0))
            .map(|i| (x_of(i), f64::from(img.value.get(i, 0).unwrap_or(0.0))))
            .collect();
        series.push(Series::line(shading.as_str(), pts));
        let full = rl.render(&cam, &s)?;
        let refr = rr.render(&cam, &s)?;
        let sig = Image::from_vec(
            n,
            n,
            full.value
                .data()
                .iter()
                .zip(refr.value.data())
                .map(|(a, b)| a - b)
                .collect(),
        )
        .ok_or_else(|| anyhow::anyhow!("size"))?;
        pics.push((shading, full));
        signals.push((shading, sig));
    }
    let ideal = analytic::render(&exact, &cam, &RenderSettings::default(), 0..n, row..row + 1)?;
    let pts: Vec<(f64, f64)> = (0..n)
        .filter(|&i| ideal.coverage.get(i, 0) == Some(1.0))
        .map(|i| (x_of(i), f64::from(ideal.value.get(i, 0).unwrap_or(0.0))))
        .collect();
    series.push(Series::line("analytic sqrt(r²−x²)/r", pts));
    LinePlot {
        title: "Figure 1: scanline of a 16-segment cylinder, light perpendicular to the axis"
            .into(),
        x_label: "x (object units, r = 1)".into(),
        y_label: "I = n·l".into(),
        x_range: Some((-1.05, 1.05)),
        y_range: Some((0.0, 1.05)),
        series,
        size: (900, 600),
        ..LinePlot::default()
    }
    .save_png(&out.join("render-figure1-scanline.png"))?;
    let scale = signals
        .iter()
        .map(|(_, s)| figure::max_abs(s))
        .fold(0.0f32, f32::max);
    for ((shading, img), (_, sig)) in pics.iter().zip(&signals) {
        figure::save_gray(
            &out.join(format!("render-cylinder-{}.png", shading.as_str())),
            &img.value,
            0.0,
            1.0,
        )?;
        figure::save_signed(
            &out.join(format!("render-cylinder-signal-{}.png", shading.as_str())),
            sig,
            Some(scale),
        )?;
        let e: f64 = sig.data().iter().map(|v| f64::from(*v).powi(2)).sum();
        println!(
            "cylinder-16 vs 256, {}: faceting energy Σ(Δv)² = {e:.3}",
            shading.as_str()
        );
    }

    // Figure 4: the bunny against its 10 % LOD.
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/models");
    let (bref, blod) = (
        format!("{models}/stanford-bunny.glb"),
        format!("{models}/stanford-bunny-0.1.glb"),
    );
    if !std::path::Path::new(&bref).exists() {
        println!("{bref} missing: Figure 4 skipped");
        return Ok(());
    }
    let mref = facetlod_bake::scene::load(&bref)?.model;
    let mlod = facetlod_bake::scene::load(&blod)?.model;
    let cam = Camera::new(
        &Bounds::of_model(&mref),
        view_directions()[0],
        3.0,
        &Projection::default(),
    )?;
    let s = RenderSettings::default();
    let a = Renderer::new(&mref)?.render(&cam, &s)?;
    let b = Renderer::new(&mlod)?.render(&cam, &s)?;
    let c = facetlod_bake::metric::faceting_contrast(
        &a.value,
        &a.coverage,
        &b.value,
        &b.coverage,
        100.0,
        100.0,
    )?;
    figure::save_signed(&out.join("render-bunny-signal.png"), &c, None)?;
    let viewing = facetlod_bake::metric::Viewing::new(1.0, 100.0);
    let ev = facetlod_bake::metric::evaluate(
        &a.value,
        &a.coverage,
        &b.value,
        &b.coverage,
        &viewing,
        &facetlod_bake::metric::MetricSettings::default(),
    )?;
    figure::save_heat(&out.join("render-bunny-visibility.png"), &ev.visibility)?;
    println!(
        "bunny vs 10 % LOD, view 0, D = 3, 1 m, 100 cd/m²: {:?}",
        ev.probabilities
    );
    Ok(())
}
