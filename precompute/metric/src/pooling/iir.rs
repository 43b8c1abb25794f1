//! Deriche's recursive Gaussian (the module above): its second-order sections and the
//! recursion over the columns of an image, vectorised across each row.

/// Deriche 1993, 4th order: `h(x) = (a0 cos(w0 x/σ) + a1 sin(w0 x/σ)) e^{−b0 x/σ}
/// + (c0 cos(w1 x/σ) + c1 sin(w1 x/σ)) e^{−b1 x/σ}` for x ≥ 0.
const DERICHE: [(f64, f64, f64, f64); 2] = [
    // (cos coefficient, sin coefficient, decay b, frequency w) — Deriche 1993, Gaussian fit
    (1.6797, 3.7342, 1.7831, 0.6318),
    (-0.6803, -0.2598, 1.7228, 1.9970),
];

/// One second-order section: causal `y[n] = b0 x[n] + b1 x[n−1] + a1 y[n−1] + a2 y[n−2]`,
/// anti-causal `y[n] = c1 x[n+1] + c2 x[n+2] + a1 y[n+1] + a2 y[n+2]`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Section {
    b0: f32,
    b1: f32,
    c1: f32,
    c2: f32,
    a1: f32,
    a2: f32,
}

/// Filters every column of the `w × h` image `src` into `dst` (rows vectorised across the
/// row); with `lane_max` (one value per column, initially −∞) keeps each column's maximum
/// there instead of the result (`dst` is then scratch) and returns the largest (otherwise 0).
///
/// Compiled twice: for the build's target and, on x86-64, for AVX2, which runs where the CPU
/// has it (8 lanes instead of SSE2's 4). Both do the same additions and multiplications in the
/// same order (Rust never fuses them into FMAs, and AVX2 alone has none), so they give the same
/// bits (`tests::the_avx2_recursion_is_the_portable_one_bit_for_bit`).
pub(super) fn iir_columns(
    src: &[f32],
    dst: &mut [f32],
    w: usize,
    h: usize,
    sec: &[Section; 2],
    rows: &mut [f32],
    lane_max: Option<&mut [f32]>,
) -> f32 {
    let pass = IirPass {
        src,
        dst,
        size: (w, h),
        sec,
        rows,
        lane_max,
    };
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, the target feature's only requirement.
        return unsafe { iir_columns_avx2(pass) };
    }
    iir_columns_portable(pass)
}

/// The arguments of one [`iir_columns`] call.
pub(super) struct IirPass<'a> {
    pub(super) src: &'a [f32],
    pub(super) dst: &'a mut [f32],
    pub(super) size: (usize, usize),
    pub(super) sec: &'a [Section; 2],
    pub(super) rows: &'a mut [f32],
    pub(super) lane_max: Option<&'a mut [f32]>,
}

/// [`iir_columns`] compiled for CPUs with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn iir_columns_avx2(pass: IirPass<'_>) -> f32 {
    iir_columns_portable(pass)
}

/// [`iir_columns`]' body, for the build's target (and inlined into [`iir_columns_avx2`]).
#[inline(always)]
pub(super) fn iir_columns_portable(pass: IirPass<'_>) -> f32 {
    let (src, dst, (w, h)) = (pass.src, pass.dst, pass.size);
    let (sec, rows, mut lane_max) = (pass.sec, pass.rows, pass.lane_max);
    let (zero, rest) = rows.split_at_mut(w);
    let (p1, rest) = rest.split_at_mut(w);
    let (q1, rest) = rest.split_at_mut(w);
    let (p2, rest) = rest.split_at_mut(w);
    let q2 = &mut rest[..w];
    zero.fill(0.0);
    // Causal pass: y+[j] from x[j], x[j−1], y+[j−1] (p), y+[j−2] (q).
    for v in [&mut *p1, &mut *q1, &mut *p2, &mut *q2] {
        v.fill(0.0);
    }
    // Row 0, then blocks of BLOCK rows (each state loaded and stored once per block), then
    // the last rows one at a time; every row's arithmetic is the same in both forms.
    let mut j = 0;
    while j < h {
        let state = [&mut p1[..w], &mut q1[..w], &mut p2[..w], &mut q2[..w]];
        if j > 0 && j + BLOCK <= h {
            let x = &src[(j - 1) * w..(j + BLOCK) * w];
            causal_rows::<BLOCK>(sec, x, &mut dst[j * w..(j + BLOCK) * w], state);
            j += BLOCK;
            continue;
        }
        // Re-slicing to exactly `w` lets the compiler drop bounds checks and vectorise.
        let x = &src[j * w..][..w];
        let xm: &[f32] = if j > 0 {
            &src[(j - 1) * w..][..w]
        } else {
            &zero[..w]
        };
        causal_row(sec, [x, xm], &mut dst[j * w..][..w], state);
        j += 1;
    }
    // Anti-causal pass: y−[j] from x[j+1], x[j+2], y−[j+1], y−[j+2]; added to the output.
    // The last rows one at a time (they read the zeros below the image), then blocks down to
    // row 0 (a block of rows j0 .. j0 + BLOCK reads rows j0 + 1 ..= j0 + BLOCK + 1).
    let mut max = 0.0f32;
    for v in [&mut *p1, &mut *q1, &mut *p2, &mut *q2] {
        v.fill(0.0);
    }
    let mut j = h; // rows j.. are done
    while j > 0 {
        let state = [&mut p1[..w], &mut q1[..w], &mut p2[..w], &mut q2[..w]];
        if j + 2 <= h && j % BLOCK == 0 {
            let j0 = j - BLOCK;
            let x = &src[(j0 + 1) * w..(j + 2) * w];
            let out = &mut dst[j0 * w..j * w];
            match lane_max.as_deref_mut() {
                Some(m) => anticausal_rows::<BLOCK, true>(sec, x, out, state, &mut m[..w]),
                None => anticausal_rows::<BLOCK, false>(sec, x, out, state, &mut []),
            }
            j = j0;
            continue;
        }
        j -= 1;
        let x1: &[f32] = if j + 1 < h {
            &src[(j + 1) * w..][..w]
        } else {
            &zero[..w]
        };
        let x2: &[f32] = if j + 2 < h {
            &src[(j + 2) * w..][..w]
        } else {
            &zero[..w]
        };
        let out = &mut dst[j * w..][..w];
        anticausal_row(sec, [x1, x2], out, state);
        if let Some(m) = lane_max.as_deref_mut() {
            // Each column's maximum while the row is still in L1.
            for (m, &v) in m[..w].iter_mut().zip(out.iter()) {
                *m = if v > *m { v } else { *m };
            }
        }
    }
    if let Some(m) = lane_max {
        max = m[..w].iter().copied().fold(max, f32::max);
    }
    max
}

/// One row of [`iir_columns`]' causal pass: `y+[j]` from `x[j]`, `x[j−1]` (`x`) and the two
/// sections' last two outputs (`state`: p1, q1, p2, q2, updated), into `out`. A function of its
/// own (inlined) so that its slices are distinct arguments: the compiler then knows they do not
/// alias and vectorises the loop without run-time overlap checks.
#[inline(always)]
pub(super) fn causal_row(
    sec: &[Section; 2],
    x: [&[f32]; 2],
    out: &mut [f32],
    state: [&mut [f32]; 4],
) {
    let [s1, s2] = *sec;
    let [x, xm] = x;
    let [p1, q1, p2, q2] = state;
    let w = out.len();
    let (x, xm) = (&x[..w], &xm[..w]);
    let (p1, q1, p2, q2) = (&mut p1[..w], &mut q1[..w], &mut p2[..w], &mut q2[..w]);
    for i in 0..w {
        let n1 = s1.b0 * x[i] + s1.b1 * xm[i] + s1.a1 * p1[i] + s1.a2 * q1[i];
        let n2 = s2.b0 * x[i] + s2.b1 * xm[i] + s2.a1 * p2[i] + s2.a2 * q2[i];
        q1[i] = p1[i];
        p1[i] = n1;
        q2[i] = p2[i];
        p2[i] = n2;
        out[i] = n1 + n2;
    }
}

/// Rows per block of [`causal_rows`] and [`anticausal_rows`]: each state is loaded and stored
/// once per 4 rows instead of every row (the recursion's memory traffic, most of its cost).
const BLOCK: usize = 4;

/// [`causal_row`] on `K` consecutive rows: `x` holds the row above them and the `K` rows, `out`
/// the `K` output rows; the state stays in registers from row to row.
#[inline(always)]
fn causal_rows<const K: usize>(
    sec: &[Section; 2],
    x: &[f32],
    out: &mut [f32],
    state: [&mut [f32]; 4],
) {
    let [s1, s2] = *sec;
    let [p1, q1, p2, q2] = state;
    let w = p1.len();
    let (x, out) = (&x[..(K + 1) * w], &mut out[..K * w]);
    let (q1, p2, q2) = (&mut q1[..w], &mut p2[..w], &mut q2[..w]);
    for i in 0..w {
        let (mut a1, mut b1, mut a2, mut b2) = (p1[i], q1[i], p2[i], q2[i]);
        for r in 0..K {
            let (xr, xm) = (x[(r + 1) * w + i], x[r * w + i]);
            let n1 = s1.b0 * xr + s1.b1 * xm + s1.a1 * a1 + s1.a2 * b1;
            let n2 = s2.b0 * xr + s2.b1 * xm + s2.a1 * a2 + s2.a2 * b2;
            (b1, a1, b2, a2) = (a1, n1, a2, n2);
            out[r * w + i] = n1 + n2;
        }
        (p1[i], q1[i], p2[i], q2[i]) = (a1, b1, a2, b2);
    }
}

/// [`anticausal_row`] on `K` consecutive rows `j0 .. j0 + K`, from the last up: `x` holds the
/// rows `j0 + 1 ..= j0 + K + 1`, `out` the `K` rows; with `MAX`, each column's maximum of the
/// results is kept in `max`.
#[inline(always)]
fn anticausal_rows<const K: usize, const MAX: bool>(
    sec: &[Section; 2],
    x: &[f32],
    out: &mut [f32],
    state: [&mut [f32]; 4],
    max: &mut [f32],
) {
    let [s1, s2] = *sec;
    let [p1, q1, p2, q2] = state;
    let w = p1.len();
    let (x, out) = (&x[..(K + 1) * w], &mut out[..K * w]);
    let (q1, p2, q2) = (&mut q1[..w], &mut p2[..w], &mut q2[..w]);
    let max = if MAX { &mut max[..w] } else { max };
    for i in 0..w {
        let (mut a1, mut b1, mut a2, mut b2) = (p1[i], q1[i], p2[i], q2[i]);
        let mut m = if MAX { max[i] } else { 0.0 };
        for r in (0..K).rev() {
            let (x1, x2) = (x[r * w + i], x[(r + 1) * w + i]);
            let n1 = s1.c1 * x1 + s1.c2 * x2 + s1.a1 * a1 + s1.a2 * b1;
            let n2 = s2.c1 * x1 + s2.c2 * x2 + s2.a1 * a2 + s2.a2 * b2;
            (b1, a1, b2, a2) = (a1, n1, a2, n2);
            let v = out[r * w + i] + (n1 + n2);
            out[r * w + i] = v;
            if MAX {
                m = if v > m { v } else { m };
            }
        }
        (p1[i], q1[i], p2[i], q2[i]) = (a1, b1, a2, b2);
        if MAX {
            max[i] = m;
        }
    }
}

/// One row of [`iir_columns`]' anti-causal pass: `y−[j]` from `x[j+1]`, `x[j+2]` (`x`) and
/// the sections' state, added to `out` ([`causal_row`]'s form, for the same reason).
#[inline(always)]
pub(super) fn anticausal_row(
    sec: &[Section; 2],
    x: [&[f32]; 2],
    out: &mut [f32],
    state: [&mut [f32]; 4],
) {
    let [s1, s2] = *sec;
    let [x1, x2] = x;
    let [p1, q1, p2, q2] = state;
    let w = out.len();
    let (x1, x2) = (&x1[..w], &x2[..w]);
    let (p1, q1, p2, q2) = (&mut p1[..w], &mut q1[..w], &mut p2[..w], &mut q2[..w]);
    for i in 0..w {
        let n1 = s1.c1 * x1[i] + s1.c2 * x2[i] + s1.a1 * p1[i] + s1.a2 * q1[i];
        let n2 = s2.c1 * x1[i] + s2.c2 * x2[i] + s2.a1 * p2[i] + s2.a2 * q2[i];
        q1[i] = p1[i];
        p1[i] = n1;
        q2[i] = p2[i];
        p2[i] = n2;
        out[i] += n1 + n2;
    }
}

/// Second-order sections of Deriche's 4th-order Gaussian at σ pixels, normalised to DC gain 1.
pub(super) fn deriche_sections(sigma: f64) -> [Section; 2] {
    // Each term a cos(wn/σ)+b sin(wn/σ) times e^{−bn/σ} is 2·Re(α λ^n) with
    // λ = e^{(−b + i w)/σ}, α = (a − i b)/2.
    let mut raw = [(0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0); 2];
    let mut total = 0.0;
    for (k, &(ca, sa, decay, freq)) in DERICHE.iter().enumerate() {
        let mag = (-decay / sigma).exp();
        let (lr, li) = (mag * (freq / sigma).cos(), mag * (freq / sigma).sin());
        let (ar, ai) = (ca / 2.0, -sa / 2.0);
        // causal numerator: b0 = 2 Re α, b1 = −2 Re(α λ̄)
        let b0 = 2.0 * ar;
        let b1 = -2.0 * (ar * lr + ai * li);
        // β = α λ; anticausal: c1 = 2 Re β, c2 = −2 Re(β λ̄)
        let (br, bi) = (ar * lr - ai * li, ar * li + ai * lr);
        let c1 = 2.0 * br;
        let c2 = -2.0 * (br * lr + bi * li);
        let a1 = 2.0 * lr;
        let a2 = -(mag * mag);
        // DC gains: causal (b0 + b1)/(1 − a1 − a2), anti-causal (c1 + c2)/(1 − a1 − a2).
        total += (b0 + b1 + c1 + c2) / (1.0 - a1 - a2);
        raw[k] = (b0, b1, c1, c2, a1, a2);
    }
    raw.map(|(b0, b1, c1, c2, a1, a2)| Section {
        b0: (b0 / total) as f32,
        b1: (b1 / total) as f32,
        c1: (c1 / total) as f32,
        c2: (c2 / total) as f32,
        a1: a1 as f32,
        a2: a2 as f32,
    })
}
