//! The sampler's convergence curve (SPEC §1): a table cell's value against the number of samples,
//! for the regular `s × s` grid alone and for the converged rule (2 × 2 base, up to `S_edge` points
//! in edge pixels, `render::refine`). Writes `docs/figures/rendering-convergence-*.png` and
//! prints the numbers for `docs/rendering.md`.
//!
//! `cargo run --release -p facetlod --example convergence [-- out_dir]`
//!
//! Cells (all 24 views, `detect`, mean over views), the ones of the converged-sampling issue:
//! * the demo cylinder, 64 vs 256 segments, at D = 48, 100 cd/m², 0.5 m;
//! * the Stanford bunny's 50 % LOD (shared, gltfpack) at D = 64, 30 cd/m², 0.5 m (skipped when
//!   `../shared` is absent).

// The CLI's plotting module (the binary has no library target to import it from).
#[allow(dead_code)]
#[path = "../src/figure.rs"]
mod figure;

use std::path::Path;
use std::time::Instant;

use facetlod_bake::bake::{bake_chain, load_chain, ChainSource, LodSource, NoProgress};
use facetlod_bake::config::{BakeSettings, Preset};
use facetlod_tables::Table;
use figure::{LinePlot, Series};

/// The probability of `lod` in a one-cell bake of `source` with the given sampling.
fn cell(source: &ChainSource, base: &BakeSettings, lod: usize, s: u32, edge: u32) -> (f64, f64) {
    let chain = load_chain(source, &Default::default()).expect("chain");
    let settings = BakeSettings {
        samples: s,
        edge_samples: edge,
        ..base.clone()
    };
    let t = Instant::now();
    let baked =
        bake_chain("convergence", &chain, &settings, [0; 32], 0, &NoProgress).expect("bake");
    let secs = t.elapsed().as_secs_f64();
    let table = Table::open(&baked.bytes).expect("table");
    (
        f64::from(table.probability(None, 0, 0, 0, lod).unwrap_or(f32::NAN)),
        secs,
    )
}

fn curve(name: &str, source: &ChainSource, base: BakeSettings, lod: usize, out: &Path) {
    println!("## {name}");
    println!("| sampling | samples per edge pixel | value | bake s |");
    println!("|---|---|---|---|");
    let mut grid = Vec::new();
    for s in [1u32, 2, 4, 8, 16] {
        let (v, t) = cell(source, &base, lod, s, 0);
        println!("| {s}×{s} regular grid | {} | {v:.4} | {t:.2} |", s * s);
        grid.push(((s * s) as f64, v));
    }
    let mut refined = Vec::new();
    for e in [16u32, 32, 64, 128, 256, 512, 1024] {
        let (v, t) = cell(source, &base, lod, 2, e);
        println!(
            "| 2×2 base + up to {e} per edge pixel (progressive rule) | {e} | {v:.4} | {t:.2} |"
        );
        refined.push((f64::from(e), v));
    }
    let plot = LinePlot {
        title: format!("Convergence: {name}"),
        x_label: "samples per pixel (grid) / per edge pixel (refined)".into(),
        y_label: "probability of visibility (mean of 24 views)".into(),
        x_log: true,
        y_range: Some((0.0, 1.0)),
        series: vec![
            Series::line("s×s regular grid", grid),
            Series::line(
                "2×2 base + up to S_edge per edge pixel (render::refine)",
                refined,
            ),
        ],
        ..LinePlot::default()
    };
    let file = out.join(format!(
        "rendering-convergence-{}.png",
        name.split(' ').next().unwrap_or("x")
    ));
    plot.save_png(&file).expect("figure");
    println!("wrote {}\n", file.display());
}

fn main() {
    let out = figure::example_out_dir().expect("output directory");
    let one = |l: f64, d: f64, dist: f64| BakeSettings {
        lights: vec![l],
        observer_distances: vec![d],
        camera_distances: vec![dist],
        ..Preset::Default.settings()
    };
    curve(
        "cylinder 64 vs 256 segments, D = 48, 100 cd/m², 0.5 m",
        &ChainSource::Demo,
        one(100.0, 0.5, 48.0),
        1,
        &out,
    );
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/models");
    let bunny = shared.join("stanford-bunny.glb");
    if bunny.is_file() {
        let source = ChainSource::Files {
            model: bunny,
            lods: LodSource::Files(vec![shared.join("stanford-bunny-0.5.glb")]),
            reference: None,
        };
        curve(
            "bunny 50 % LOD, D = 64, 30 cd/m², 0.5 m",
            &source,
            one(30.0, 0.5, 64.0),
            1,
            &out,
        );
    } else {
        println!("notice: {} not found, bunny curve skipped", bunny.display());
    }
}
