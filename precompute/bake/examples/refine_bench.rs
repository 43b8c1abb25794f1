//! Cost and agreement of the two edge rules (sampled and exact coverage) on a chain.
//!
//! `cargo run --release -p facetlod-bake --example refine_bench [-- reference.glb lod.glb ...]`
//!
//! Defaults to the shared Stanford bunny and its four LODs. For windows of 1080, 548, 189 and
//! 102 px it renders 6 of SPEC §1's views of every model, then refines them on one thread with
//! the default sampled rule (512 points, stopping rule) and with exact coverage, alternately,
//! 3 times each, and prints the median times, their ratio, the rays, the share of edge pixels
//! resolved exactly, and how far the two rules' LOD differences `v_ref − v_lod` lie apart
//! (mean and largest over the edge pixels). With `FACETLOD_TRUTH=1`, also each rule's distance
//! to 4,096 points on every pair without the stopping rule (slow: minutes).

use std::time::Instant;

use facetlod_bake::camera::{view_directions, Bounds, Camera, Projection};
use facetlod_bake::render::refine::{refine_chain, Coverage, EdgeSampling, PixelKey};
use facetlod_bake::render::{Render, RenderSettings, Renderer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let shared = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/models/");
    let paths: Vec<String> = if args.is_empty() {
        ["", "-0.5", "-0.25", "-0.1", "-0.03"]
            .iter()
            .map(|s| format!("{shared}stanford-bunny{s}.glb"))
            .collect()
    } else {
        args
    };
    let models = paths
        .iter()
        .map(|p| facetlod_bake::scene::load(p).map(|l| l.model))
        .collect::<Result<Vec<_>, _>>()?;
    let renderers = models
        .iter()
        .map(Renderer::new)
        .collect::<Result<Vec<_>, _>>()?;
    let chain: Vec<&Renderer> = renderers.iter().collect();
    let bounds = Bounds::of_model(&models[0]);
    let proj = Projection::default();
    let settings = RenderSettings::default();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    println!("{} models, 6 views, one thread", chain.len());
    for window in [1080usize, 548, 189, 102] {
        let d = if window >= proj.viewport_height as usize {
            2.0
        } else {
            let r_px = (window as f64 - 16.0) / 2.2;
            (1.0 + (proj.focal_px() / r_px).powi(2)).sqrt()
        };
        let cams: Vec<Camera> = view_directions()
            .iter()
            .step_by(4)
            .map(|v| Camera::new(&bounds, *v, d, &proj))
            .collect::<Result<_, _>>()?;
        let base: Vec<Vec<Render>> = cams
            .iter()
            .map(|c| chain.iter().map(|r| r.render(c, &settings)).collect())
            .collect::<Result<_, _>>()?;
        let run = |sampling: EdgeSampling| {
            pool.install(|| {
                let t = Instant::now();
                let mut out = Vec::new();
                let (mut rays, mut pixels, mut exact) = (0, 0, 0);
                for (v, (cam, renders)) in cams.iter().zip(&base).enumerate() {
                    let mut renders = renders.clone();
                    let key = PixelKey::new(v, d);
                    let r = refine_chain(&chain, &mut renders, cam, &settings, key, sampling)
                        .expect("refine");
                    rays += r.stats.rays;
                    pixels += r.stats.pixels;
                    exact += r.stats.exact_pixels;
                    out.push(renders);
                }
                (t.elapsed().as_secs_f64(), out, rays, pixels, exact)
            })
        };
        let (mut ts, mut te) = (Vec::new(), Vec::new());
        let (mut sampled, mut exact) = (None, None);
        for _ in 0..3 {
            let s = run(EdgeSampling::new(512));
            ts.push(s.0);
            sampled = Some(s);
            let e = run(EdgeSampling {
                coverage: Coverage::Exact,
                ..EdgeSampling::new(512)
            });
            te.push(e.0);
            exact = Some(e);
        }
        let (s, e) = (sampled.ok_or("no run")?, exact.ok_or("no run")?);
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (ms, me) = (median(&mut ts), median(&mut te));
        let (mean, worst, n) = apart(&s.1, &e.1);
        println!(
            "window {window:4} (D = {d:.3}): sampled {ms:.3} s ({} Mrays), exact {me:.3} s ({} Mrays, {:.1} % of {} edge pixels exact): {:.2}× faster; differences apart by mean {:.5}, largest {:.4} over {n} pixels",
            s.2 / 1_000_000,
            e.2 / 1_000_000,
            100.0 * e.4 as f64 / e.3.max(1) as f64,
            e.3,
            ms / me,
            mean,
            worst
        );
        if std::env::var("FACETLOD_TRUTH").is_ok_and(|v| v == "1") {
            let truth = rayon::ThreadPoolBuilder::new()
                .build()?
                .install(|| run(EdgeSampling::exhaustive(4096)));
            for (name, rule) in [("sampled", &s.1), ("exact", &e.1)] {
                let (mean, worst, n) = apart(rule, &truth.1);
                println!(
                    "  {name} vs 4,096 points: mean {mean:.5}, largest {worst:.4} over {n} pixels"
                );
            }
        }
    }
    Ok(())
}

/// How far two refinements' LOD differences `v_ref − v_lod` lie apart, per view, LOD and
/// pixel: the mean over the pixels where they differ, the largest, and their count.
fn apart(a: &[Vec<Render>], b: &[Vec<Render>]) -> (f64, f64, usize) {
    let (mut sum, mut worst, mut n) = (0.0f64, 0.0f64, 0usize);
    for (a, b) in a.iter().zip(b) {
        for m in 1..a.len() {
            for p in 0..a[0].value.len() {
                let da = a[0].value.data()[p] - a[m].value.data()[p];
                let db = b[0].value.data()[p] - b[m].value.data()[p];
                let x = f64::from((da - db).abs());
                if x > 0.0 {
                    sum += x;
                    worst = worst.max(x);
                    n += 1;
                }
            }
        }
    }
    (sum / n.max(1) as f64, worst, n)
}
