//! Tests of the converged sampler: the sequence and its scrambles, the edge and stopping rules,
//! convergence, and bit-identity across cell orders and thread counts.

use super::points::{cells_of_packets, PixelPoints};
use super::stopping::converged;
use super::*;
use crate::camera::Projection;
use crate::procedural;
use crate::render::packet;
use crate::scene::Bounds;

#[test]
fn radical_inverse_mirrors_the_bits() {
    assert_eq!(radical_inverse(0), 0.0);
    assert_eq!(radical_inverse(1), 0.5);
    assert_eq!(radical_inverse(2), 0.25);
    assert_eq!(radical_inverse(3), 0.75);
    assert_eq!(radical_inverse(6), 0.375);
}

#[test]
fn every_power_of_two_prefix_of_the_sequence_is_a_net() {
    // A (0, m, 2)-net in base 2: for every split of the unit square into 2^m boxes of
    // 2^a × 2^(m−a) (a = 0 … m), each box holds exactly one of the first 2^m points, for
    // the raw sequence and after a per-pixel digital shift.
    let unit = |b: u32| f64::from(b) / 4_294_967_296.0;
    for m in [4u32, 5, 8] {
        let n = 1u32 << m;
        for (sx, sy) in [(0, 0), PixelKey::new(5, 12.0).scramble(3, 7)] {
            for a in 0..=m {
                let mut boxes = vec![0u32; n as usize];
                for k in 0..n {
                    let (x, y) = sobol(k);
                    let (x, y) = (unit(x ^ sx), unit(y ^ sy));
                    let bx = (x * f64::from(1u32 << a)) as u32;
                    let by = (y * f64::from(1u32 << (m - a))) as u32;
                    boxes[(by * (1 << a) + bx) as usize] += 1;
                }
                assert!(boxes.iter().all(|&c| c == 1), "m {m} a {a}");
            }
        }
    }
}

#[test]
fn pixel_scrambles_are_deterministic_and_spread() {
    let a = PixelKey::new(3, 48.0);
    assert_eq!(a.scramble(10, 20), PixelKey::new(3, 48.0).scramble(10, 20));
    assert_ne!(a.scramble(10, 20), a.scramble(11, 20));
    assert_ne!(a.scramble(10, 20), PixelKey::new(4, 48.0).scramble(10, 20));
    assert_ne!(a.scramble(10, 20), PixelKey::new(3, 64.0).scramble(10, 20));
    // Mean of many shifts ≈ 0.5 (uniform): 4096 samples, σ of the mean ≈ 0.0045.
    let (mut sx, mut sy) = (0.0f64, 0.0f64);
    for p in 0..4096 {
        let (x, y) = a.scramble(p % 64, p / 64);
        sx += f64::from(x) / 4_294_967_296.0;
        sy += f64::from(y) / 4_294_967_296.0;
    }
    assert!((sx / 4096.0 - 0.5).abs() < 0.02 && (sy / 4096.0 - 0.5).abs() < 0.02);
}

fn cylinder_view(segments: u32, d: f64) -> (Renderer, Camera) {
    let m = procedural::cylinder(segments, true);
    let bounds = Bounds::of_model(&m);
    let proj = Projection {
        fov_y_deg: 60.0,
        viewport_height: 360,
    };
    let cam = Camera::new(&bounds, crate::camera::view_directions()[0], d, &proj).unwrap();
    (Renderer::new(&m).unwrap(), cam)
}

#[test]
fn refined_coverage_converges_to_the_silhouette_area() {
    // The refined total coverage of a 256-gon cylinder must match its projected area
    // (estimated with 64 × 64 regular samples per pixel) better than the 2×2 grid does.
    let (r, cam) = cylinder_view(256, 6.0);
    let s = RenderSettings::default();
    let base = r.render(&cam, &s).unwrap();
    let mut refined = base.clone();
    let pixels = edge_pixels(&[&base]);
    assert!(!pixels.is_empty());
    r.render_pixels(&cam, &s, PixelKey::new(0, 6.0), 256, &pixels, &mut refined)
        .unwrap();
    let fine = RenderSettings {
        samples_per_axis: 64,
        ..s
    };
    let exact = r.render(&cam, &fine).unwrap();
    let area = |x: &Render| x.coverage.data().iter().map(|&c| f64::from(c)).sum::<f64>();
    let (a_base, a_ref, a_exact) = (area(&base), area(&refined), area(&exact));
    // The 64 × 64 grid's own error: ≤ 1/64 px per row on each of the two vertical sides of
    // a ~74-px-tall cylinder, ≈ 0.03 % of its ~6,000 px² area; allow 0.1 %.
    let err_ref = (a_ref - a_exact).abs() / a_exact;
    let err_base = (a_base - a_exact).abs() / a_exact;
    assert!(err_ref < 1e-3, "refined area off by {err_ref}");
    assert!(err_ref <= err_base, "refined {err_ref} vs base {err_base}");
    // Interior and background pixels are untouched.
    let set: std::collections::HashSet<u32> = pixels.iter().copied().collect();
    for p in 0..base.value.len() as u32 {
        if !set.contains(&p) {
            assert_eq!(
                base.value.data()[p as usize],
                refined.value.data()[p as usize]
            );
        }
    }
}

#[test]
fn edge_pixels_follow_the_rule() {
    // A 5 × 5 window: one pixel with partial coverage in the LOD only flags itself and its
    // 8 neighbours; so does a base value span beyond EDGE_SPAN.
    let img = |v: f32| crate::image::Image::filled(5, 5, v);
    let flat = Render {
        value: img(0.5),
        coverage: img(1.0),
        span: img(0.0),
        rays: 0,
        hits: 0,
    };
    let mut lod = flat.clone();
    lod.coverage.data_mut()[0] = 0.5;
    let mut e = edge_pixels(&[&flat, &lod]);
    e.sort_unstable();
    assert_eq!(e, vec![0, 1, 5, 6]);
    // A smooth difference alone is left to the base grid.
    let mut lod = flat.clone();
    lod.value.data_mut()[12] = 0.6;
    assert!(edge_pixels(&[&flat, &lod]).is_empty());
    lod.span.data_mut()[12] = EDGE_SPAN * 1.1;
    assert_eq!(
        edge_pixels(&[&flat, &lod]),
        vec![6, 7, 8, 11, 12, 13, 16, 17, 18]
    );
    let mut spread = flat.clone();
    spread.span.data_mut()[24] = EDGE_SPAN * 1.1;
    assert_eq!(edge_pixels(&[&spread]), vec![18, 19, 23, 24]);
}

#[test]
fn the_block_standard_error_is_the_textbook_one() {
    // Blocks of 4 points with mean differences 0, 0.01, …, 0.07: the standard error of the
    // mean of 8 block means is sd / √8 with the sample sd (n − 1).
    let reference = vec![0.5f32; 32];
    let lod: Vec<f32> = (0..32).map(|k| 0.5 - 0.01 * (k / 4) as f32).collect();
    let means: Vec<f64> = (0..8).map(|b| 0.01 * b as f64).collect();
    let mean = means.iter().sum::<f64>() / 8.0;
    let sd = (means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / 7.0).sqrt();
    let se = sd / 8f64.sqrt();
    // f32 inputs: the block means carry ~1e-8 of rounding, far below the 1e-6 margins.
    assert!(converged(&reference, &lod, se + 1e-6));
    assert!(!converged(&reference, &lod, se - 1e-6));
    // A constant difference has converged at any positive tolerance, never at 0 (rule 1).
    let shifted: Vec<f32> = reference.iter().map(|v| v - 0.25).collect();
    assert!(converged(&reference, &shifted, 1e-9));
    assert!(!converged(&reference, &shifted, 0.0));
    // Fewer points than blocks: no estimate, so no stop.
    assert!(!converged(&reference[..7], &shifted[..7], 1.0));
}

#[test]
fn the_tolerance_shrinks_with_the_square_of_small_radii() {
    let (_, near) = cylinder_view(16, 1.5);
    let (_, far) = cylinder_view(16, 24.0);
    let s = EdgeSampling::new(512);
    assert_eq!(s.tolerance_at(&near), DEFAULT_EDGE_TOLERANCE);
    let r = far.focal / (24.0f64 * 24.0 - 1.0).sqrt();
    let expected = DEFAULT_EDGE_TOLERANCE * (r / CONVERGED_RADIUS_PX).powi(2);
    assert!((s.tolerance_at(&far) - expected).abs() < 1e-15);
    assert_eq!(EdgeSampling::exhaustive(512).tolerance_at(&near), 0.0);
}

#[test]
fn the_stopping_rule_keeps_each_difference_within_its_tolerance() {
    // A 256-gon reference and a 24-gon LOD (silhouettes and rims that differ in every edge
    // pixel) at D = 1.6, where the object is 360 / 2 / tan 30° / √(1.6² − 1) ≈ 250 px in
    // radius, so the whole tolerance applies.
    let (reference, cam) = cylinder_view(256, 1.6);
    let (lod, _) = cylinder_view(24, 1.6);
    let s = RenderSettings::default();
    let key = PixelKey::new(2, 1.6);
    let run = |sampling: EdgeSampling| {
        let mut renders = vec![
            reference.render(&cam, &s).unwrap(),
            lod.render(&cam, &s).unwrap(),
        ];
        let r = refine_chain(&[&reference, &lod], &mut renders, &cam, &s, key, sampling).unwrap();
        (renders, r.stats)
    };
    let (exact, exact_stats) = run(EdgeSampling::exhaustive(512));
    let (fast, fast_stats) = run(EdgeSampling::new(512));
    assert_eq!(exact_stats.pixels, fast_stats.pixels);
    // The rule must save rays here (most pixels' differences are smooth or converge early).
    assert!(
        fast_stats.rays * 10 < exact_stats.rays * 7,
        "{} vs {} rays",
        fast_stats.rays,
        exact_stats.rays
    );
    let diff = |r: &[Render], p: usize| r[0].value.data()[p] - r[1].value.data()[p];
    let errors: Vec<f64> = (0..exact[0].value.len())
        .map(|p| f64::from((diff(&exact, p) - diff(&fast, p)).abs()))
        .filter(|&e| e > 0.0)
        .collect();
    assert!(!errors.is_empty());
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let worst = errors.iter().copied().fold(0.0, f64::max);
    // A standard error of at most 0.008 per stopped pixel (the block estimate is
    // conservative for a net), against the 512-point estimate, which has its own error
    // (≈ 1/512 of an edge's contrast). Measured: mean 0.0015, worst 0.0128; a tolerance of
    // 0.05 gives 0.0020 and 0.032, so these bounds catch a rule that stops too early.
    assert!(mean < DEFAULT_EDGE_TOLERANCE / 4.0, "mean error {mean}");
    assert!(worst < 2.0 * DEFAULT_EDGE_TOLERANCE, "worst error {worst}");
    eprintln!(
        "stopping rule: {} vs {} rays, {} pixels changed, mean {mean:.5}, worst {worst:.5}",
        fast_stats.rays,
        exact_stats.rays,
        errors.len()
    );
}

#[test]
fn a_stages_cells_hold_one_packet_each() {
    // `cells_of_packets` cuts the pixel so that each cell holds exactly one packet of a
    // stage's points: the stages of a default refinement (64, 64, 128 and 256 points), for
    // two pixel scrambles.
    let stages = [(0u32, 64u32), (64, 128), (128, 256), (256, 512)];
    for key in [PixelKey::new(0, 2.0), PixelKey::new(7, 48.0)] {
        for (i, j) in [(0, 0), (13, 5)] {
            let points = PixelPoints {
                px: 0.0,
                py: 0.0,
                sx: key.scramble(i, j).0,
                sy: key.scramble(i, j).1,
            };
            for (n, next) in stages {
                let cells = cells_of_packets(next - n).unwrap();
                let mut count = vec![0usize; 1 << (cells.0 + cells.1)];
                for k in n..next {
                    count[points.cell(k, cells) as usize] += 1;
                }
                assert!(
                    count.iter().all(|&c| c == packet::LANES),
                    "{n}..{next}: {count:?}"
                );
                // The counting sort of the points by cell is the pairs' sorted order.
                let mut sorted: Vec<_> = (n..next).map(|k| (points.cell(k, cells), k)).collect();
                sorted.sort_unstable();
                let mut by_cell = vec![(9, 9); 3];
                points.by_cell(n..next, cells, &mut by_cell);
                assert_eq!(by_cell, sorted, "{n}..{next}");
            }
        }
    }
    assert_eq!(cells_of_packets(16), None);
    assert_eq!(cells_of_packets(100), Some((1, 1)));
}

#[test]
fn tracing_cell_by_cell_gives_the_point_orders_samples_bit_for_bit() {
    // A ray's hit does not depend on its packet (except a ray grazing a BVH box face in
    // the traversal fallback, none here), and the sums run in point order either way: the
    // chain's samples are the same bits, near (the first stage only, mostly) and far (most
    // pixels to all points, many triangles per pixel).
    for (segments, d) in [(64, 3.0), (512, 24.0)] {
        let (reference, cam) = cylinder_view(1024, d);
        let (lod, _) = cylinder_view(segments, d);
        let s = RenderSettings::default();
        let renders = [
            reference.render(&cam, &s).unwrap(),
            lod.render(&cam, &s).unwrap(),
        ];
        let mut pixels = edge_pixels(&[&renders[0], &renders[1]]);
        let ctx = reference.frame(&cam, &s, &renders[0], &pixels).unwrap();
        let key = PixelKey::new(0, d);
        let run = |by_cells: bool, pixels: &mut [u32]| {
            let sampling = EdgeSampling::new(512);
            let chain = sample_chain(
                &[&reference, &lod],
                &ctx,
                pixels,
                key,
                sampling,
                &cam,
                by_cells,
            );
            let bits = |v: &[PixelSamples]| -> Vec<(u64, u64)> {
                v.iter()
                    .map(|p| (p.sum.to_bits(), p.hits.to_bits()))
                    .collect()
            };
            (bits(&chain.total), chain.count, bits(&chain.reference_at))
        };
        let cells = run(true, &mut pixels);
        assert!(
            cells.1.iter().any(|&c| c > 64),
            "some pixel went past the first stage"
        );
        assert_eq!(
            cells,
            run(false, &mut pixels),
            "{segments} segments, D = {d}"
        );
    }
}

#[test]
fn refinement_is_identical_for_every_thread_count() {
    let (r, cam) = cylinder_view(64, 12.0);
    let s = RenderSettings::default();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut renders = vec![r.render(&cam, &s).unwrap()];
            let sampling = EdgeSampling::new(64);
            refine_chain(
                &[&r],
                &mut renders,
                &cam,
                &s,
                PixelKey::new(0, 12.0),
                sampling,
            )
            .unwrap();
            renders.remove(0)
        })
    };
    assert_eq!(run(1), run(3));
}
