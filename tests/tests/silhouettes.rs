//! Paper §2.1 / Figure 4: "the silhouette edges are more visible" for low-resolution models.
//! Render a finely and a coarsely tessellated sphere (Phong shading, so the interior shading is
//! nearly exact and what remains is the polygonal outline), run the metric, and compare the
//! visibility map near the silhouettes with the visibility inside the object.
//!
//! On the Stanford bunny against its gltfpack LODs the interior is about as visible as the
//! silhouette band (the simplifier removes real surface detail everywhere); see
//! `docs/rendering.md`.

use facetlod_bake::camera::{view_directions, Bounds, Camera, Projection};
use facetlod_bake::image::Image;
use facetlod_bake::metric::{evaluate, MetricSettings, Viewing};
use facetlod_bake::procedural::icosphere;
use facetlod_bake::render::{RenderSettings, Renderer};
use facetlod_bake::scene::Model;

/// Whether pixel (i, j) lies within `r` pixels (Chebyshev) of a silhouette of either render:
/// a partly covered pixel, or a change between covered and uncovered.
fn near_silhouette(a: &Image, b: &Image, i: usize, j: usize, r: usize) -> bool {
    let inside = |img: &Image, x: usize, y: usize| img.get(x, y).map(|c| c > 0.5);
    let (w, h) = (a.width(), a.height());
    let centre = (inside(a, i, j), inside(b, i, j));
    for y in j.saturating_sub(r)..(j + r + 1).min(h) {
        for x in i.saturating_sub(r)..(i + r + 1).min(w) {
            for img in [a, b] {
                let c = img.get(x, y).unwrap_or(0.0);
                if c > 0.0 && c < 1.0 {
                    return true;
                }
            }
            if (inside(a, x, y), inside(b, x, y)) != centre {
                return true;
            }
        }
    }
    false
}

/// Mean visibility `(silhouette band, interior)` of `lod` against `reference` over a few views.
fn band_and_interior(reference: &Model, lod: &Model, distance: f64, light: f64) -> (f64, f64) {
    let bounds = Bounds::of_model(reference);
    // A small viewport keeps the test fast; the projected size is what matters for the metric.
    let projection = Projection {
        fov_y_deg: 60.0,
        viewport_height: 540,
    };
    let settings = RenderSettings::default(); // Phong, headlight, 2×2 samples
    let (r_ref, r_lod) = (
        Renderer::new(reference).expect("BVH"),
        Renderer::new(lod).expect("BVH"),
    );
    let viewing = Viewing::new(1.0, light); // the paper's Figure 4: 1 m
    let metric = MetricSettings::default();
    let (mut band_sum, mut band_n, mut inner_sum, mut inner_n) = (0.0f64, 0usize, 0.0f64, 0usize);
    for &k in &[0usize, 5, 13, 20] {
        let camera =
            Camera::new(&bounds, view_directions()[k], distance, &projection).expect("camera");
        let a = r_ref.render(&camera, &settings).expect("render");
        let b = r_lod.render(&camera, &settings).expect("render");
        let eval = evaluate(
            &a.value,
            &a.coverage,
            &b.value,
            &b.coverage,
            &viewing,
            &metric,
        )
        .expect("metric");
        let n = a.value.width();
        for j in 0..n {
            for i in 0..n {
                let p = eval.visibility.get(i, j).unwrap_or(0.0) as f64;
                if near_silhouette(&a.coverage, &b.coverage, i, j, 2) {
                    band_sum += p;
                    band_n += 1;
                } else if a.coverage.get(i, j) == Some(1.0)
                    && !near_silhouette(&a.coverage, &b.coverage, i, j, 8)
                {
                    inner_sum += p;
                    inner_n += 1;
                }
            }
        }
    }
    assert!(band_n > 1000 && inner_n > 1000, "too few pixels to compare");
    (band_sum / band_n as f64, inner_sum / inner_n as f64)
}

#[test]
fn silhouettes_are_the_most_visible_part_of_a_coarse_spheres_faceting() {
    let (fine, coarse) = (icosphere(5), icosphere(2));
    for (distance, light) in [(3.0, 100.0), (6.0, 30.0)] {
        let (band, inner) = band_and_interior(&fine, &coarse, distance, light);
        eprintln!("D = {distance}, L = {light}: silhouette band {band:.4}, interior {inner:.4}");
        // The claim is qualitative; require a clear margin so that a metric or renderer that
        // spread visibility evenly over the object would fail (measured ratios are printed).
        assert!(
            band > 2.0 * inner,
            "silhouettes ({band:.4}) not clearly more visible than the interior ({inner:.4})"
        );
    }
}
