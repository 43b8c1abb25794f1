//! One metric cell's stages, as the bake runs them, timed robustly on a noisy host: for each
//! window size, the minimum and the median of many runs of the forward transform, the CSF
//! multiply + inverse transform, the `detect` pooling alone, and whole `detect` cells
//! ([`CsfFilter::probability`]) at the bake's nearest and farthest default observer distances
//! (0.5 m: σ = 9.4 px; 3 m: σ = 57 px). The image is the criterion bench's: a 16-segment faceted
//! disc, weak enough that no cell saturates (so no cell stops early).
//!
//! `cargo run --release -p facetlod-metric --example cell_times -- [runs] [size…]`
//! (default `60 512 1024`; the figures: docs/benchmarks/history.md#metric-benchmarks-issue-3).

use std::hint::black_box;
use std::time::Instant;

use facetlod_metric::image::Image;
use facetlod_metric::{
    CsfFilter, Footprint, GaussianPool, MetricSettings, PoolScratch, SignalPlan, Viewing,
};

/// The minimum and the median of `runs` wall times of `f`, in ms.
fn times(runs: usize, mut f: impl FnMut()) -> (f64, f64) {
    f(); // warm the caches and the buffers
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[0], t[t.len() / 2])
}

/// The benchmark's faceting signal: a 16-segment flat-shaded disc against the smooth one.
fn faceted(n: usize) -> Image {
    let r = n as f64 * 0.45;
    let seg = std::f64::consts::TAU / 16.0;
    let data = (0..n * n)
        .map(|k| {
            let x = (k % n) as f64 + 0.5 - n as f64 / 2.0;
            let y = (k / n) as f64 + 0.5 - n as f64 / 2.0;
            let rr = (x * x + y * y).sqrt();
            if rr >= r {
                return 0.0;
            }
            let smooth = (1.0 - (rr / r).powi(2)).sqrt();
            let a = y.atan2(x);
            let flat = smooth * (a - ((a / seg).floor() + 0.5) * seg).cos();
            (0.05 * (smooth.cbrt() - flat.max(1e-6).cbrt())) as f32
        })
        .collect();
    Image::from_vec(n, n, data).expect("a non-empty image")
}

fn main() {
    let args: Vec<usize> = match std::env::args().skip(1).map(|a| a.parse()).collect() {
        Ok(args) => args,
        Err(e) => {
            eprintln!("cell_times: the arguments are numbers (runs, then window sizes): {e}");
            std::process::exit(2);
        }
    };
    let runs = args.first().copied().unwrap_or(60).max(1);
    let sizes = if args.len() > 1 {
        args[1..].to_vec()
    } else {
        vec![512, 1024]
    };
    let viewings: Vec<Viewing> = [0.3, 0.5, 0.7, 1.0, 2.0, 3.0]
        .iter()
        .map(|&d| Viewing::new(d, 100.0))
        .collect();
    let settings = MetricSettings::default();
    println!("{runs} runs each; min / median, ms (one core)");
    for n in sizes {
        let plan = match SignalPlan::for_viewings(n, n, &viewings) {
            Ok(plan) => plan,
            Err(e) => {
                eprintln!("cell_times: no {n}² window: {e}");
                std::process::exit(2);
            }
        };
        let mut ws = plan.workspace();
        let signal = faceted(n);
        let footprint = Footprint::full(n, n);
        let mut spectrum = plan.zero_spectrum();
        let pw = plan.padded_width();
        let report = |what: &str, (min, median): (f64, f64)| {
            println!("{n}² (padded {pw}²) {what:<28} {min:7.3} / {median:7.3}");
        };
        report(
            "forward transform",
            times(runs, || {
                plan.forward_into(black_box(&signal), &mut spectrum, &mut ws)
                    .expect("forward")
            }),
        );
        let near = CsfFilter::new(&plan, &viewings[1]).expect("filter");
        let far = CsfFilter::new(&plan, &viewings[5]).expect("filter");
        report(
            "CSF multiply + inverse",
            times(runs, || {
                near.filter(black_box(&spectrum), &mut ws).expect("filter");
            }),
        );
        let u: Vec<f32> = near
            .filter(&spectrum, &mut ws)
            .expect("filter")
            .iter()
            .map(|c| c.abs().powf(3.5))
            .collect();
        let pool = GaussianPool::new(0.3 * viewings[1].pixels_per_degree());
        let mut ps = PoolScratch::default();
        report(
            "detect pooling, d = 0.5 m",
            times(runs, || {
                black_box(pool.max_pooled(black_box(&u), n, n, &mut ps));
            }),
        );
        for (name, filter) in [
            ("detect cell, d = 0.5 m", &near),
            ("detect cell, d = 3 m", &far),
        ] {
            report(
                name,
                times(runs, || {
                    let p = filter.probability(
                        black_box(&spectrum),
                        &footprint,
                        None,
                        &settings,
                        &mut ws,
                    );
                    black_box(p.expect("cell"));
                }),
            );
        }
    }
}
