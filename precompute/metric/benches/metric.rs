//! Benchmarks of the perceptual metric (issue 3): the forward transform of a faceting signal and
//! one (light, observer distance) cell as the bake evaluates it (`CsfFilter::probability`: CSF
//! multiply + inverse FFT + psychometric function + the aggregator, `detect` pooling by
//! default), at 512² and 1024², padded for the bake's default observer distances (up to 3 m:
//! 95 px per side, padded by cost to 720² and 1280²). Run:
//! `cargo bench -p facetlod-metric --bench metric -- --measurement-time 3 --warm-up-time 1`
//! (`examples/cell_times` gives minima and medians of many runs, steadier on a noisy host).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use facetlod_metric::image::Image;
use facetlod_metric::{
    Aggregator, ChannelBank, CsfFilter, Footprint, GaussianPool, MaskingMap, MetricSettings,
    PoolScratch, SignalPlan, Viewing,
};

/// An 16-segment flat-shaded disc against the smooth one (the faceting signal of a cylinder's
/// cap seen head-on), with a weak gain so that probabilities are not saturated.
fn faceted(n: usize) -> (Image, Footprint) {
    let mut data = vec![0.0f32; n * n];
    let mut cov = vec![0.0f32; n * n];
    let r = n as f64 * 0.45;
    let seg = std::f64::consts::TAU / 16.0;
    for j in 0..n {
        for i in 0..n {
            let x = i as f64 + 0.5 - n as f64 / 2.0;
            let y = j as f64 + 0.5 - n as f64 / 2.0;
            let rr = (x * x + y * y).sqrt();
            if rr < r {
                let smooth = (1.0 - (rr / r).powi(2)).sqrt();
                let a = y.atan2(x);
                let flat = smooth * (a - ((a / seg).floor() + 0.5) * seg).cos();
                data[j * n + i] = (0.05 * (smooth.cbrt() - flat.max(1e-6).cbrt())) as f32;
                cov[j * n + i] = 1.0;
            }
        }
    }
    let cov = Image::from_vec(n, n, cov).unwrap_or_else(|| Image::filled(n, n, 1.0));
    let fp = Footprint::new(&cov, &cov).unwrap_or_else(|_| Footprint::full(n, n));
    (
        Image::from_vec(n, n, data).unwrap_or_else(|| Image::filled(n, n, 0.0)),
        fp,
    )
}

fn bench(c: &mut Criterion) {
    let viewings: Vec<Viewing> = [0.3, 0.5, 0.7, 1.0, 2.0, 3.0]
        .iter()
        .map(|&d| Viewing::new(d, 100.0))
        .collect();
    let settings = MetricSettings::default();
    for n in [512usize, 1024] {
        let (contrast, footprint) = faceted(n);
        let plan = SignalPlan::for_viewings(n, n, &viewings).expect("plan");
        let mut ws = plan.workspace();
        let mut spectrum = plan.zero_spectrum();
        // The spectrum every cell below filters: computed here, not only inside the forward
        // benchmark, which a filter on the benchmark names may skip (the cells then timed an
        // all-zero spectrum).
        plan.forward_into(&contrast, &mut spectrum, &mut ws)
            .expect("fwd");
        let label = format!("{n}² (padded {}²)", plan.padded_width());
        c.bench_function(&format!("metric/forward {label}"), |b| {
            b.iter(|| {
                plan.forward_into(black_box(&contrast), &mut spectrum, &mut ws)
                    .expect("fwd")
            })
        });
        let filter = CsfFilter::new(&plan, &viewings[1]).expect("filter");
        let far = CsfFilter::new(&plan, &viewings[5]).expect("filter");
        let detect = MetricSettings {
            aggregator: Aggregator::Detect,
            ..settings
        };
        c.bench_function(&format!("metric/cell d=3 m {label}"), |b| {
            b.iter(|| {
                far.probability(black_box(&spectrum), &footprint, None, &detect, &mut ws)
                    .expect("cell")
            })
        });
        for a in [Aggregator::Detect, Aggregator::Mean] {
            c.bench_function(
                &format!("metric/cell {} only d=0.5 m {label}", a.as_str()),
                |b| {
                    b.iter(|| {
                        let one = MetricSettings {
                            aggregator: a,
                            ..settings
                        };
                        filter
                            .probability(black_box(&spectrum), &footprint, None, &one, &mut ws)
                            .expect("cell")
                    })
                },
            );
        }
        c.bench_function(&format!("metric/csf multiply + inverse {label}"), |b| {
            b.iter(|| {
                let _ = filter
                    .filter(black_box(&spectrum), &mut ws)
                    .expect("filter");
            })
        });
        // The d = 0.5 m cell's exponents, computed here (not left by a benchmark that a name
        // filter may skip).
        let u: Vec<f32> = filter
            .filter(&spectrum, &mut ws)
            .expect("filter")
            .iter()
            .map(|c| c.abs().powf(3.5))
            .collect();
        let pool = GaussianPool::new(0.3 * viewings[1].pixels_per_degree());
        let mut ps = PoolScratch::default();
        c.bench_function(&format!("metric/detect pooling {n}²"), |b| {
            b.iter(|| pool.max_pooled(black_box(&u), n, n, &mut ps))
        });
        c.bench_function(&format!("metric/filter planning {label}"), |b| {
            b.iter(|| CsfFilter::new(&plan, black_box(&viewings[1])).expect("filter"))
        });
        if n == 512 {
            // Masking, SPEC §2.7's single channel against the opt-in channel bank (36 log-Gabor
            // channels): the map once per reference and cell, then each masked cell (the
            // signal's own spectrum serves as the masker here).
            let bank = std::sync::Arc::new(ChannelBank::new(&filter));
            c.bench_function(&format!("metric/masking map pointwise {label}"), |b| {
                b.iter(|| {
                    MaskingMap::new(&filter, black_box(&spectrum), 0.7, None, &mut ws).expect("map")
                })
            });
            c.bench_function(&format!("metric/masking map channels {label}"), |b| {
                b.iter(|| {
                    MaskingMap::new(
                        &filter,
                        black_box(&spectrum),
                        0.7,
                        Some(bank.clone()),
                        &mut ws,
                    )
                    .expect("map")
                })
            });
            c.bench_function(&format!("metric/channel bank planning {label}"), |b| {
                b.iter(|| ChannelBank::new(black_box(&filter)))
            });
            let masked = MetricSettings {
                masking: true,
                ..detect
            };
            for (name, map) in [
                (
                    "pointwise",
                    MaskingMap::new(&filter, &spectrum, 0.7, None, &mut ws),
                ),
                (
                    "channels",
                    MaskingMap::new(&filter, &spectrum, 0.7, Some(bank.clone()), &mut ws),
                ),
            ] {
                let map = map.expect("map");
                c.bench_function(&format!("metric/cell masked {name} d=0.5 m {label}"), |b| {
                    b.iter(|| {
                        filter
                            .probability(
                                black_box(&spectrum),
                                &footprint,
                                Some(&map),
                                &masked,
                                &mut ws,
                            )
                            .expect("cell")
                    })
                });
            }
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
