//! The padded-size cost model ([`facetlod_metric::fast_size`]) against measurement: for every
//! 2-3-5-smooth length in a range, the time of a square cell's FFT pair (rows c2r + columns c2c,
//! as the metric runs them; minimum of 7 runs) beside the length the model picks for it. Then
//! one `mean` cell at the smallest padded size against the chosen one, for the given window sizes.
//!
//! `cargo run --release -p facetlod-metric --example fft_sizes -- [lo hi] [window…]`
//! (default `150 2600 1024 1080 744 548`; the figures: docs/benchmarks/history.md#metric-benchmarks-issue-3).

use std::time::Instant;

use facetlod_metric::image::Image;
use facetlod_metric::{
    fast_size, smooth_size, Aggregator, CsfFilter, Footprint, MetricSettings, SignalPlan, Viewing,
};
use realfft::RealFftPlanner;
use rustfft::{num_complex::Complex, FftPlanner};

/// Minimum over `runs` of `f`'s wall time, in ms.
fn best_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

/// An `n × n` cell's inverse FFT pair: `n/2 + 1` column c2c transforms and `n` row c2r ones.
fn fft_pair_ms(n: usize) -> f64 {
    let c2r = RealFftPlanner::<f32>::new().plan_fft_inverse(n);
    let col = FftPlanner::<f32>::new().plan_fft_inverse(n);
    let hw = n / 2 + 1;
    let zero = Complex::new(0.0f32, 0.0);
    let mut scratch = vec![zero; c2r.get_scratch_len().max(col.get_inplace_scratch_len())];
    let mut cols = vec![Complex::new(0.1f32, 0.2); hw * n];
    let (mut row, mut real) = (vec![zero; hw], vec![0.0f32; n]);
    let reps = (4_000_000 / (n * n)).max(1);
    best_ms(7, || {
        for _ in 0..reps {
            col.process_with_scratch(&mut cols, &mut scratch);
            for _ in 0..n {
                row.fill(zero);
                // The DC (and, for even n, Nyquist) bins of a real signal's spectrum are real.
                row[0] = Complex::new(1.0, 0.0);
                c2r.process_with_scratch(&mut row, &mut real, &mut scratch)
                    .expect("c2r");
            }
        }
    }) / reps as f64
}

/// One `mean` cell (d = 0.5 m, 100 cd/m²) of an `n × n` window in a `p²` frame for each `p` of
/// `padded`, interleaved round by round so that the host's noise hits both alike; the minimum of
/// 30 rounds each, in ms.
fn cells_ms(n: usize, padded: [usize; 2]) -> [f64; 2] {
    let img = Image::from_vec(
        n,
        n,
        (0..n * n)
            .map(|i| ((i * 7919) % 1000) as f32 * 1e-4)
            .collect(),
    )
    .expect("image");
    let settings = MetricSettings {
        aggregator: Aggregator::Mean,
        ..MetricSettings::default()
    };
    let fp = Footprint::full(n, n);
    let mut cells = padded.map(|p| {
        let plan = SignalPlan::padded_to(n, n, p, p).expect("plan");
        let (mut ws, mut spectrum) = (plan.workspace(), plan.zero_spectrum());
        plan.forward_into(&img, &mut spectrum, &mut ws)
            .expect("forward");
        let filter = CsfFilter::new(&plan, &Viewing::new(0.5, 100.0)).expect("filter");
        (filter, spectrum, ws)
    });
    let mut best = [f64::INFINITY; 2];
    for _ in 0..30 {
        for ((filter, spectrum, ws), b) in cells.iter_mut().zip(&mut best) {
            *b = b.min(best_ms(1, || {
                let cell = filter.evaluate(spectrum, &fp, None, &settings, ws);
                std::hint::black_box(cell.expect("cell").probability());
            }));
        }
    }
    best
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    let (lo, hi) = match args.as_slice() {
        [lo, hi, ..] => (*lo, *hi),
        _ => (150, 2600),
    };
    println!("length  FFT pair (ms)  model's pick for this length as a minimum");
    for n in (lo..=hi).filter(|&n| smooth_size(n) == n) {
        println!("{n:6}  {:12.3}  {}", fft_pair_ms(n), fast_size(n));
    }
    let windows = args
        .get(2..)
        .filter(|w| !w.is_empty())
        .map_or(vec![1024, 1080, 744, 548], <[usize]>::to_vec);
    // The bake's default padding: half a degree at the farthest observer (3 m).
    let pad = facetlod_metric::min_padding(Viewing::new(3.0, 100.0).pixels_per_degree());
    println!("\nwindow  smallest padded size: cell (ms)  chosen: cell (ms)");
    for n in windows {
        let (smallest, chosen) = (smooth_size(n + 2 * pad), fast_size(n + 2 * pad));
        let [t0, t1] = cells_ms(n, [smallest, chosen]);
        println!("{n:6}  {smallest:6}: {t0:8.2}  {chosen:6}: {t1:8.2}");
    }
}
