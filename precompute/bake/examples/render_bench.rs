//! Ray-tracing throughput of the renderer on the Stanford bunny (issue 4's benchmark).
//!
//! `cargo run --release -p facetlod-bake --example render_bench [-- path/to/model.glb [window] [s]]`
//!
//! Renders the 24 SPEC §1 views at the camera distance whose window is `window` px (default
//! 1024; Phong, headlight, s × s samples, default s = 1) on 1 and 2 threads, and prints the BVH
//! build time, rays traced, Mrays/s (all primary rays, hits and misses) and an FNV-1a checksum
//! of all value images' bits (identical for every thread count).

use std::time::Instant;

use facetlod_bake::camera::{view_directions, window_size, Bounds, Camera, Projection};
use facetlod_bake::render::{RenderSettings, Renderer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).cloned().unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/models/stanford-bunny.glb"
        )
        .to_string()
    });
    let window: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(1024);
    let s: u32 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let model = facetlod_bake::scene::load(&path)?.model;
    let proj = Projection::default();
    // The camera distance whose window is `window` px: invert N = ceil(2.2·r_px) + 16.
    let r_px = (window as f64 - 16.0) / 2.2;
    let d = (1.0 + (proj.focal_px() / r_px).powi(2)).sqrt();
    assert_eq!(window_size(&proj, d), window, "window for D = {d}");
    let bounds = Bounds::of_model(&model);
    let mut build = Vec::new();
    let mut renderer = None;
    for _ in 0..5 {
        let t = Instant::now();
        let r = Renderer::new(&model)?;
        build.push(t.elapsed().as_secs_f64() * 1e3);
        renderer = Some(r);
    }
    let renderer = renderer.ok_or("no renderer")?;
    build.sort_by(f64::total_cmp);
    println!(
        "model {} ({} triangles), BVH build median {:.1} ms (obvhs BVH2 medium_build, 5 runs), D = {d:.4}, window {window}², s = {s}",
        path,
        renderer.triangle_count(),
        build[2]
    );
    let settings = RenderSettings {
        samples_per_axis: s,
        ..RenderSettings::default()
    };
    let cams: Vec<Camera> = view_directions()
        .iter()
        .map(|v| Camera::new(&bounds, *v, d, &proj))
        .collect::<Result<_, _>>()?;
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let mut times = Vec::new();
        let mut rays = 0u64;
        let mut hits = 0u64;
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        for rep in 0..3 {
            let t = Instant::now();
            let renders = pool.install(|| {
                cams.iter()
                    .map(|c| renderer.render(c, &settings))
                    .collect::<Result<Vec<_>, _>>()
            })?;
            times.push(t.elapsed().as_secs_f64());
            if rep == 0 {
                for r in &renders {
                    rays += r.rays;
                    hits += r.hits;
                    for v in r.value.data() {
                        for b in v.to_bits().to_le_bytes() {
                            hash = (hash ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
                        }
                    }
                }
            }
        }
        times.sort_by(f64::total_cmp);
        let t = times[1];
        println!(
            "{threads} thread(s): {rays} rays ({:.1} % hit) in {:.3} s (median of 3) = {:.2} Mrays/s; checksum {hash:016x}",
            100.0 * hits as f64 / rays as f64,
            t,
            rays as f64 / t / 1e6
        );
    }
    Ok(())
}
