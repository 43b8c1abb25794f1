use super::iir::*;
use super::*;

#[test]
#[cfg(target_arch = "x86_64")]
fn the_avx2_recursion_is_the_portable_one_bit_for_bit() {
    if !std::arch::is_x86_feature_detected!("avx2") {
        println!("no AVX2 on this CPU: the portable recursion is the only one");
        return;
    }
    // Widths that leave every remainder of 4- and 8-lane loops, sparse and dense images,
    // the σ of the bake's observer distances.
    let mut next = rng(31);
    for (w, h) in [(1, 7), (13, 9), (64, 40), (203, 117)] {
        for sigma in [2.5, 9.5, 57.0] {
            let u: Vec<f32> = (0..w * h)
                .map(|i| if i % 7 < 2 { next() * 40.0 } else { 0.0 })
                .collect();
            let sec = deriche_sections(sigma);
            let mut rows = vec![0.0; 5 * w];
            for max_only in [false, true] {
                let mut results = Vec::new();
                for avx2 in [false, true] {
                    let mut out = vec![0.0f32; w * h];
                    let mut lanes = vec![f32::NEG_INFINITY; w];
                    let pass = IirPass {
                        src: &u,
                        dst: &mut out,
                        size: (w, h),
                        sec: &sec,
                        rows: &mut rows,
                        lane_max: max_only.then_some(&mut lanes[..]),
                    };
                    let max = if avx2 {
                        // SAFETY: the CPU has AVX2 (checked above).
                        unsafe { iir_columns_avx2(pass) }
                    } else {
                        iir_columns_portable(pass)
                    };
                    let bits: Vec<u32> = out.iter().chain(&lanes).map(|v| v.to_bits()).collect();
                    results.push((max.to_bits(), bits));
                }
                assert!(results[0] == results[1], "{w} × {h}, σ {sigma}, {max_only}");
            }
        }
    }
}

#[test]
fn the_rows_skipped_never_hold_the_maximum() {
    // max_pooled filters every few rows first, then only the rows that may hold the
    // maximum: bit-identical to filtering every row, on images built to defeat the bound
    // (isolated peaks between filtered rows, ridges across and along the rows, plateaus,
    // a peak far above a broad background) and for gaps up to 1.5 σ.
    let mut next = rng(29);
    let (w, h) = (97, 131);
    let mut images: Vec<(String, Vec<f32>)> = Vec::new();
    for peaks in [1usize, 3, 40] {
        let mut u = vec![0.0f32; w * h];
        for _ in 0..peaks {
            let at = (next() * (w * h) as f32) as usize % (w * h);
            u[at] = 1.0 + 100.0 * next();
        }
        images.push((format!("{peaks} peaks"), u));
    }
    for slope in [0.0f32, 0.3, 7.0] {
        let u = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f32, (k / w) as f32);
                let d = (y - slope * x - 40.0).abs();
                if d < 2.0 {
                    3.0
                } else {
                    0.0
                }
            })
            .collect();
        images.push((format!("ridge {slope}"), u));
    }
    let plateau = (0..w * h)
        .map(|k| if (k / w) % 50 < 30 { 2.0 } else { 0.0 })
        .collect();
    images.push(("plateau".into(), plateau));
    let spiky = (0..w * h)
        .map(|k| {
            if k == w * 64 + 40 {
                500.0
            } else {
                0.2 + 0.1 * next()
            }
        })
        .collect();
    images.push(("spike on noise".into(), spiky));
    images.push(("noise".into(), (0..w * h).map(|_| next()).collect()));
    for sigma in [2.5, 6.0, 9.5, 20.0, 57.0] {
        let pool = GaussianPool::new(sigma);
        let mut s = PoolScratch::default();
        for (name, u) in &images {
            let every = pool.max_sampled(u, w, h, &mut s, 1, None);
            let gaps = [pool.row_step(), 2, 3, 5, (1.5 * sigma) as usize];
            for step in gaps {
                let got = pool.max_sampled(u, w, h, &mut s, step, None);
                assert_eq!(
                    got.to_bits(),
                    every.to_bits(),
                    "{name}, σ {sigma}, gap {step}"
                );
            }
            assert_eq!(pool.max_pooled(u, w, h, &mut s).to_bits(), every.to_bits());
            // Against the pooled image itself.
            let mut out = vec![0.0f32; w * h];
            pool.pool(u, w, h, &mut s, &mut out);
            let full = out.iter().copied().fold(0.0f32, f32::max);
            assert_eq!(full.to_bits(), every.to_bits(), "{name}, σ {sigma}");
        }
    }
}

/// The recursion one row at a time (the form before the blocks), from `causal_row` and
/// `anticausal_row` alone: the reference the blocks must match bit for bit.
fn iir_rows(src: &[f32], dst: &mut [f32], (w, h): (usize, usize), sec: &[Section; 2]) {
    let zero = vec![0.0f32; w];
    let mut st = vec![vec![0.0f32; w]; 4];
    for j in 0..h {
        let xm = if j > 0 {
            &src[(j - 1) * w..j * w]
        } else {
            &zero[..]
        };
        let [p1, q1, p2, q2] = &mut st[..] else {
            unreachable!()
        };
        let x = [&src[j * w..(j + 1) * w], xm];
        causal_row(sec, x, &mut dst[j * w..(j + 1) * w], [p1, q1, p2, q2]);
    }
    st.iter_mut().for_each(|v| v.fill(0.0));
    for j in (0..h).rev() {
        let x1 = if j + 1 < h {
            &src[(j + 1) * w..(j + 2) * w]
        } else {
            &zero[..]
        };
        let x2 = if j + 2 < h {
            &src[(j + 2) * w..(j + 3) * w]
        } else {
            &zero[..]
        };
        let [p1, q1, p2, q2] = &mut st[..] else {
            unreachable!()
        };
        anticausal_row(
            sec,
            [x1, x2],
            &mut dst[j * w..(j + 1) * w],
            [p1, q1, p2, q2],
        );
    }
}

#[test]
fn the_blocks_are_the_rows_bit_for_bit() {
    // Heights around the blocks' (row 0 alone, blocks, the last rows alone), both passes,
    // with and without the columns' maxima.
    let mut next = rng(41);
    for (w, h) in [(3, 1), (5, 2), (9, 5), (16, 6), (7, 9), (33, 23), (64, 130)] {
        for sigma in [2.5, 9.5, 57.0] {
            let u: Vec<f32> = (0..w * h).map(|_| next() * 10.0).collect();
            let sec = deriche_sections(sigma);
            let mut want = vec![0.0f32; w * h];
            iir_rows(&u, &mut want, (w, h), &sec);
            let mut rows = vec![0.0; 5 * w];
            let mut got = vec![0.0f32; w * h];
            iir_columns(&u, &mut got, w, h, &sec, &mut rows, None);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "{w} × {h}, σ {sigma}");
            let mut lanes = vec![f32::NEG_INFINITY; w];
            let max = iir_columns(&u, &mut got, w, h, &sec, &mut rows, Some(&mut lanes));
            for i in 0..w {
                let column = (0..h)
                    .map(|j| want[j * w + i])
                    .fold(f32::NEG_INFINITY, f32::max);
                assert_eq!(
                    lanes[i].to_bits(),
                    column.to_bits(),
                    "{w} × {h}, column {i}"
                );
            }
            assert_eq!(
                max.to_bits(),
                want.iter().copied().fold(0.0, f32::max).to_bits()
            );
        }
    }
}

fn rng(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    }
}

#[test]
fn saturation_is_claimed_only_where_the_pooled_maximum_is_past_it() {
    // The claim's consequence: a detect probability of exactly 1.0 from that maximum on.
    for x in [SATURATED, 60.0, 1e3, 1e30, f64::INFINITY] {
        assert_eq!(-(-x).exp_m1(), 1.0, "{x}");
    }
    let (mut claimed, mut watched, mut early) = (0, 0, 0);
    for (k, sigma) in [0.0, 1.3, 2.5, 6.0, 14.0].into_iter().enumerate() {
        let (w, h) = (96, 80);
        let pool = GaussianPool::new(sigma);
        let mut s = PoolScratch::default();
        // Maps scaled across the saturation point: a broad bright blob (pooling keeps most
        // of it), a single spike (pooling spreads it) and sparse noise; each at several
        // gains, so the claim is tested on both sides of the line.
        for shape in 0..3 {
            let mut r = rng(7 + 13 * k as u64 + shape);
            let base: Vec<f32> = (0..w * h)
                .map(|i| {
                    let (x, y) = ((i % w) as f32, (i / w) as f32);
                    match shape {
                        0 => (-((x - 70.0).powi(2) + (y - 20.0).powi(2)) / 800.0).exp(),
                        1 => f32::from(i == 40 * w + 3),
                        _ => (r() - 0.6).max(0.0),
                    }
                })
                .collect();
            for gain in [10.0f32, 40.0, 47.0, 55.0, 80.0, 300.0, 1e4, 1e6] {
                let u: Vec<f32> = base.iter().map(|v| v * gain).collect();
                let pooled = f64::from(pool.max_pooled(&u, w, h, &mut s));
                if pool.saturates(&u, w, h) {
                    claimed += 1;
                    assert!(
                        pooled >= SATURATED,
                        "σ {sigma} shape {shape} ×{gain}: {pooled}"
                    );
                }
                // The watch over the rows as they come, every 8 rows: it may claim only
                // what the whole image's maximum bears out.
                let mut watch = SaturationWatch::new(&pool, w);
                if let Some(rows) = (8..h).step_by(8).find(|&r| watch.saturated(&u[..r * w])) {
                    watched += 1;
                    early += usize::from(rows < h / 2);
                    assert!(
                        pooled >= SATURATED,
                        "watch, σ {sigma} shape {shape} ×{gain}: {pooled} after {rows} rows"
                    );
                }
            }
        }
    }
    // Not vacuous: the blob and the noise saturate at the larger gains for every σ, and
    // the watch sees the blob (rows 0 … 40) saturate from its first half.
    assert!(claimed >= 20, "{claimed}");
    assert!(watched >= 15 && early >= 10, "{watched} {early}");
}

#[test]
fn recursive_gaussian_matches_naive_within_bound() {
    for (w, h, sigma) in [(23, 17, 2.5), (40, 31, 6.0), (37, 29, 1.3), (30, 30, 9.0)] {
        let mut r = rng(w as u64 * 31 + h as u64);
        // Sparse non-negative map (like a visibility exponent) plus a bright spot at a border.
        let mut u: Vec<f32> = (0..w * h).map(|_| (r() - 0.7).max(0.0) * 3.0).collect();
        u[w - 1] = 2.0;
        let want = naive_pool(&u, w, h, sigma);
        let pool = GaussianPool::new(sigma);
        let mut s = PoolScratch::default();
        let mut got = vec![0.0; w * h];
        pool.pool(&u, w, h, &mut s, &mut got);
        let umax = u.iter().copied().fold(0.0, f32::max) as f64;
        // The documented bound 1.2e-3·max u (plus f32 round-off, 1e-5·max u).
        let err = got
            .iter()
            .zip(&want)
            .map(|(&g, &n)| (f64::from(g) - n).abs())
            .fold(0.0, f64::max);
        assert!(
            err <= 1.21e-3 * umax,
            "σ={sigma}: error {err} vs max u {umax}"
        );
        let gmax = f64::from(pool.max_pooled(&u, w, h, &mut s));
        let nmax = want.iter().copied().fold(0.0, f64::max);
        assert!((gmax - nmax).abs() <= 1.21e-3 * umax);
    }
}

#[test]
fn the_strips_maximum_is_the_whole_images_bit_for_bit() {
    // Heights of one partial strip, whole strips and whole strips plus a partial one.
    for (w, h) in [(70, 150), (33, 64), (40, 20)] {
        for sigma in [2.5, 9.0] {
            let mut r = rng(w as u64 * 31 + h as u64);
            let u: Vec<f32> = (0..w * h).map(|_| r() * r() * 4.0).collect();
            let pool = GaussianPool::new(sigma);
            let mut s = PoolScratch::default();
            let mut out = vec![0.0; w * h];
            pool.pool(&u, w, h, &mut s, &mut out);
            let whole = out.iter().copied().fold(0.0, f32::max);
            let strips = pool.max_pooled(&u, w, h, &mut PoolScratch::default());
            assert_eq!(strips.to_bits(), whole.to_bits(), "{w}×{h}, σ = {sigma}");
        }
    }
}

#[test]
fn constant_interior_and_unit_mass() {
    // A single impulse in the middle of a large image: the pooled image sums to 1 (unit DC
    // gain; the recursive kernel's tails beyond the image, ±6σ, hold 2.6e-5 per axis).
    let (w, h) = (101, 101);
    let mut u = vec![0.0f32; w * h];
    u[50 * w + 50] = 1.0;
    let pool = GaussianPool::new(8.0);
    let mut out = vec![0.0; w * h];
    pool.pool(&u, w, h, &mut PoolScratch::default(), &mut out);
    let sum: f64 = out.iter().map(|&v| f64::from(v)).sum();
    assert!((sum - 1.0).abs() < 1e-4, "sum {sum}");
    // Peak of a 2-D Gaussian: 1/(2πσ²).
    let peak = f64::from(out[50 * w + 50]);
    let want = 1.0 / (2.0 * std::f64::consts::PI * 64.0);
    assert!((peak / want - 1.0).abs() < 2e-3, "peak {peak} want {want}");
}
