//! How a bake's time scales (issue 10): against the reference's triangle count at a fixed grid,
//! and against the window pixels at a fixed model. The claim to check: the cost grows with
//! pixels × views, not with triangles. Writes `docs/figures/bake-scaling-*.png` and prints the
//! tables for `docs/benchmarks/history.md#bake-benchmark`.
//!
//! `cargo run --release -p facetlod --example scaling [-- out_dir]`
//!
//! * Triangles: icospheres of 1,280 to 327,680 triangles and a UV sphere of 1,036,800, each
//!   against the same 320-triangle icosphere as its LOD, and the shared models (`../shared/models`, skipped when absent) against
//!   their coarsest shared LOD; the preview grid on 6 spread views.
//! * Pixels: the demo chain on the preview grid at viewport heights 180 … 1080 (window pixels
//!   grow as H²), 6 views.

// The CLI's plotting module (the binary has no library target to import it from).
#[allow(dead_code)]
#[path = "../src/figure.rs"]
mod figure;

use std::path::Path;
use std::time::Instant;

use facetlod_bake::bake::{bake_chain, load_chain, Chain, ChainSource, LodSource, NoProgress};
use facetlod_bake::camera;
use facetlod_bake::config::{BakeSettings, Preset};
use facetlod_bake::procedural;
use figure::{LinePlot, Series};

/// One bake's wall time and its split (seconds): total, rendering (with the BVH builds),
/// refinement, metric.
fn bake(chain: &Chain, s: &BakeSettings) -> [f64; 4] {
    let t = Instant::now();
    let b = bake_chain("scaling", chain, s, [0; 32], 0, &NoProgress).expect("bake");
    [
        t.elapsed().as_secs_f64(),
        (b.timings.bvh + b.timings.render).as_secs_f64(),
        b.timings.refine.as_secs_f64(),
        b.timings.metric.as_secs_f64(),
    ]
}

fn settings() -> BakeSettings {
    BakeSettings {
        views: vec![0, 5, 10, 13, 18, 23],
        ..Preset::Preview.settings()
    }
}

/// Window pixels of one view summed over the camera distances.
fn window_pixels(s: &BakeSettings) -> f64 {
    let proj = s.projection();
    s.camera_distances
        .iter()
        .map(|&d| (camera::window_size(&proj, d) as f64).powi(2))
        .sum()
}

fn series(name: &str, points: &[(f64, [f64; 4])], k: usize) -> Series {
    Series::line(name, points.iter().map(|&(x, t)| (x, t[k])).collect())
}

fn plot(title: &str, x_label: &str, points: &[(f64, [f64; 4])], file: &Path) {
    let plot = LinePlot {
        title: title.into(),
        x_label: x_label.into(),
        y_label: "wall seconds on 2 threads".into(),
        x_log: true,
        y_log: true,
        series: vec![
            series("whole bake", points, 0),
            series("rendering", points, 1),
            series("edge refinement", points, 2),
            series("metric", points, 3),
        ],
        ..LinePlot::default()
    };
    plot.save_png(file).expect("figure");
    println!("wrote {}\n", file.display());
}

fn main() {
    let out = figure::example_out_dir().expect("output directory");
    let s = settings();

    println!("## Against triangles (preview grid, 6 views)");
    println!("| model | triangles | bake s | rendering s | refinement s | metric s |");
    println!("|---|---|---|---|---|---|");
    let mut by_triangles = Vec::new();
    let coarse = procedural::icosphere(2);
    // Icospheres up to the generator's limit (327,680 triangles), then a 1M-triangle UV sphere.
    let fine_models: Vec<(String, facetlod_bake::scene::Model)> = (3..=7u32)
        .map(|k| (format!("icosphere({k})"), procedural::icosphere(k)))
        .chain(std::iter::once((
            "UV sphere 720 × 720".to_string(),
            procedural::uv_sphere(720, 720),
        )))
        .collect();
    for (label, fine) in fine_models {
        let tris = fine.triangle_count() as f64;
        let chain = Chain {
            names: vec![label.clone(), "icosphere 2".into()],
            lods: vec![fine, coarse.clone()],
            reference: None,
            warnings: Vec::new(),
            notes: Vec::new(),
        };
        let t = bake(&chain, &s);
        println!(
            "| {label} vs icosphere(2) | {tris} | {:.2} | {:.2} | {:.2} | {:.2} |",
            t[0], t[1], t[2], t[3]
        );
        by_triangles.push((tris, t));
    }
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/models");
    for name in ["fandisk", "spot", "stanford-bunny"] {
        let (model, lod) = (
            shared.join(format!("{name}.glb")),
            shared.join(format!("{name}-0.03.glb")),
        );
        if !(model.is_file() && lod.is_file()) {
            println!("(skipped {name}: ../shared/models absent)");
            continue;
        }
        let source = ChainSource::Files {
            model,
            lods: LodSource::Files(vec![lod]),
            reference: None,
        };
        let chain = load_chain(&source, &Default::default()).expect("chain");
        let tris = chain.lods[0].triangle_count() as f64;
        let t = bake(&chain, &s);
        println!(
            "| {name} vs its 3 % LOD | {tris} | {:.2} | {:.2} | {:.2} | {:.2} |",
            t[0], t[1], t[2], t[3]
        );
    }
    plot(
        "Bake time against the reference's triangles (sphere vs a 320-triangle LOD)",
        "triangles of the reference (log)",
        &by_triangles,
        &out.join("bake-scaling-triangles.png"),
    );

    println!("## Against window pixels (demo chain, preview grid, 6 views)");
    println!("| viewport height | window pixels per view | bake s | rendering s | refinement s | metric s |");
    println!("|---|---|---|---|---|---|");
    let demo = load_chain(&ChainSource::Demo, &Default::default()).expect("demo");
    let mut by_pixels = Vec::new();
    for h in [180u32, 360, 720, 1080] {
        let s = BakeSettings {
            viewport_height: h,
            ..settings()
        };
        let px = window_pixels(&s);
        let t = bake(&demo, &s);
        println!(
            "| {h} | {px:.0} | {:.2} | {:.2} | {:.2} | {:.2} |",
            t[0], t[1], t[2], t[3]
        );
        by_pixels.push((px, t));
    }
    plot(
        "Bake time against window pixels (demo chain, viewport 180…1080 px)",
        "window pixels per view, summed over the camera distances (log)",
        &by_pixels,
        &out.join("bake-scaling-pixels.png"),
    );
}
