//! Local log-space pooling of the visibility map (SPEC §2.9): `P_loc = 1 − exp(G_σ ∗ ln(1 − P))`
//! with `G_σ` a normalised Gaussian of σ = 0.3° (`0.3·ppd` pixels), zero outside the image. Since
//! `ln(1 − P) = −u` with `u = (|c|/α)^β`, this is `P_loc = 1 − exp(−G_σ ∗ u)`.
//!
//! The Gaussian is Deriche's 4th-order recursive approximation (R. Deriche, "Recursively
//! implementing the Gaussian and its derivatives", INRIA RR-1893, 1993), in the parallel form of
//! two second-order sections per direction (well conditioned in f32), normalised to unit DC gain
//! (Farnebäck & Westin 2006's correction), run causally and anti-causally and summed: with zero
//! initial states this is exactly zero extension outside the image. Cost: 16 multiply-adds per
//! pixel per axis, independent of σ. Columns are filtered row by row (vectorised across the row),
//! then the image is transposed and filtered again.
//!
//! Error bound: the normalised 1-D kernel differs from the sampled normalised Gaussian by at most
//! 4.6e-4 of its peak and by 5.6e-4 in L1 norm for every σ ≥ 2 px (measured over σ = 2…57);
//! in 2-D the L1 error of the separable kernel is ≤ 1.2e-3, so
//! `|G̃∗u − G∗u| ≤ 1.2e-3 · max u` everywhere, and the pooled probability errs by at most
//! `1.2e-3 · max u · exp(−G∗u)` (≤ 4.4e-4 where `max u ≤ 1`). Below σ = 2 px an exact truncated
//! sampled Gaussian (radius ⌈5σ⌉) is used; σ = 0 disables pooling.

use std::ops::Range;

/// Deriche 1993, 4th order: `h(x) = (a0 cos(w0 x/σ) + a1 sin(w0 x/σ)) e^{−b0 x/σ}
/// + (c0 cos(w1 x/σ) + c1 sin(w1 x/σ)) e^{−b1 x/σ}` for x ≥ 0.
const DERICHE: [(f64, f64, f64, f64); 2] = [
    // (cos coefficient, sin coefficient, decay b, frequency w) — Deriche 1993, Gaussian fit
    (1.6797, 3.7342, 1.7831, 0.6318),
    (-0.6803, -0.2598, 1.7228, 1.9970),
];

/// Below this σ (pixels) the exact sampled kernel is used instead of the recursion.
pub const IIR_MIN_SIGMA: f64 = 2.0;

/// A pooled exponent from which the `detect` probability `1 − exp(−x)` is exactly 1.0 in `f64`:
/// `exp(−45) ≈ 2.9e-20` is far below half an ulp of 1 (5.6e-17), and libm's `expm1` returns −1
/// outright below −56·ln 2 ≈ −38.8 (`GaussianPool::saturates`).
pub const SATURATED: f64 = 45.0;

/// The recursive kernel's error bound relative to `max u` (1.2e-3, module docs) plus `f32`
/// rounding (the sections' few ulps per step over the kernel's memory, ≈ 1e-5), rounded up.
const IIR_BOUND: f64 = 2e-3;

/// The relative loss `g²/(2σ²)` allowed between the rows that [`GaussianPool::max_pooled`]
/// filters first (15 %: a gap of 0.55 σ, 5 rows at σ = 9.4 px, 31 at 57 px); only the rows
/// next to those within this loss of the largest are filtered after them. Measured on the
/// benchmark's cells (docs/benchmarks/metric.md): 5 % filters more rows first, 30 % more rows
/// after, both slower.
const SAMPLED_LOSS: f64 = 0.15;

/// One second-order section: causal `y[n] = b0 x[n] + b1 x[n−1] + a1 y[n−1] + a2 y[n−2]`,
/// anti-causal `y[n] = c1 x[n+1] + c2 x[n+2] + a1 y[n+1] + a2 y[n+2]`.
#[derive(Clone, Copy, Debug)]
struct Section {
    b0: f32,
    b1: f32,
    c1: f32,
    c2: f32,
    a1: f32,
    a2: f32,
}

#[derive(Clone, Debug)]
enum Kind {
    Identity,
    Fir(Vec<f32>),
    Iir([Section; 2]),
}

/// A Gaussian of σ pixels, planned once (coefficients only; cheap).
#[derive(Clone, Debug)]
pub struct GaussianPool {
    sigma: f64,
    kind: Kind,
}

/// Lanes of the widest vectors the recursion runs on (AVX: 8 × f32): the strips of the
/// second pass are padded to a multiple.
const PAD: usize = 8;

/// Rows of the image per strip of [`GaussianPool::max_pooled`]'s second pass: 64 rows of a
/// 1280-pixel window are 320 KiB per buffer.
const STRIP: usize = 64;

/// [`GaussianPool::saturates`] on an image still being written row by row (the inverse
/// transform's rows): it keeps the largest `u` of the rows seen so far and, once the ±σ window
/// around it is complete, tries the bound there, once per such maximum. The rows not yet
/// written only add terms ≥ 0 to the window's sum, so a bound that holds on the first rows
/// holds on the whole image: the cell's `detect` probability is then exactly 1.0 and the
/// remaining rows need not be computed.
#[derive(Debug)]
pub(crate) struct SaturationWatch<'p> {
    pool: &'p GaussianPool,
    w: usize,
    umax: f32,
    /// The first row holding `umax` (its place in the row is found when needed).
    row: usize,
    seen: usize,
    tested: Option<(usize, usize)>,
}

impl<'p> SaturationWatch<'p> {
    /// A watch over rows of width `w`, none seen yet.
    pub(crate) fn new(pool: &'p GaussianPool, w: usize) -> Self {
        Self {
            pool,
            w,
            umax: f32::NEG_INFINITY,
            row: 0,
            seen: 0,
            tested: None,
        }
    }

    /// The largest `u` of the image whose rows are `u` and its first place `(x, y)` (rows not
    /// yet seen are scanned first): what [`GaussianPool::saturates`] and
    /// [`GaussianPool::max_pooled`] would scan the image for. `None` for an empty image.
    pub(crate) fn peak(&mut self, u: &[f32]) -> Option<Peak> {
        self.scan(u);
        (self.seen > 0).then(|| Peak {
            umax: self.umax,
            at: self.at(u),
        })
    }

    /// The first place `(x, y)` of `umax` in `u` (the rows seen).
    fn at(&self, u: &[f32]) -> (usize, usize) {
        let (w, m) = (self.w, self.umax);
        let row = &u[self.row * w..(self.row + 1) * w];
        (row.iter().position(|&v| v == m).unwrap_or(0), self.row)
    }

    /// Takes row `j` (the next one: rows come in order) into the running maximum, as it is
    /// written.
    pub(crate) fn row(&mut self, j: usize, row: &[f32]) {
        if j != self.seen {
            return; // out of order: `scan` will see it
        }
        let m = row_max(row);
        if m > self.umax {
            (self.umax, self.row) = (m, j);
        }
        self.seen = j + 1;
    }

    /// Takes the rows of `u` not seen yet into the running maximum.
    fn scan(&mut self, u: &[f32]) {
        let w = self.w;
        if w == 0 {
            return;
        }
        for j in self.seen..u.len() / w {
            self.row(j, &u[j * w..(j + 1) * w]);
        }
    }

    /// Whether the pooled maximum of the image whose first `u.len() / w` rows are `u` is
    /// certainly at least [`SATURATED`] (rows not yet seen are scanned first).
    pub(crate) fn saturated(&mut self, u: &[f32]) -> bool {
        let w = self.w;
        if w == 0 {
            return false;
        }
        self.scan(u);
        let rows = self.seen;
        let umax = f64::from(self.umax);
        if !(umax >= SATURATED && umax.is_finite())
            || rows <= self.row + self.pool.window_radius(1.0)
        {
            return false;
        }
        let at = self.at(u);
        if self.tested == Some(at) {
            return false;
        }
        self.tested = Some(at);
        self.pool
            .window_saturates(&u[..rows * w], w, rows, at, umax, 1.0)
    }
}

/// The largest exponent of an image and its first place `(x, y)` in row-major order (NaNs
/// ignored; −∞ at (0, 0) for an image of NaNs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Peak {
    pub(crate) umax: f32,
    pub(crate) at: (usize, usize),
}

/// Per-thread buffers for [`GaussianPool`].
#[derive(Clone, Debug, Default)]
pub struct PoolScratch {
    a: Vec<f32>,
    b: Vec<f32>,
    rows: Vec<f32>,
    /// [`GaussianPool::max_sampled`]'s rows filtered first, their maxima, the rows between.
    list: Vec<usize>,
    maxima: Vec<f32>,
    between: Vec<usize>,
}

impl GaussianPool {
    /// Plans a Gaussian of standard deviation `sigma_px` pixels (0 or less: no pooling).
    pub fn new(sigma_px: f64) -> Self {
        let kind = if sigma_px.is_nan() || sigma_px <= 0.0 || !sigma_px.is_finite() {
            Kind::Identity
        } else if sigma_px < IIR_MIN_SIGMA {
            let r = (5.0 * sigma_px).ceil() as i64;
            let k: Vec<f64> = (-r..=r)
                .map(|n| (-((n * n) as f64) / (2.0 * sigma_px * sigma_px)).exp())
                .collect();
            let s: f64 = k.iter().sum();
            Kind::Fir(k.iter().map(|&v| (v / s) as f32).collect())
        } else {
            Kind::Iir(deriche_sections(sigma_px))
        };
        Self {
            sigma: sigma_px,
            kind,
        }
    }

    /// σ in pixels.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// `max_x (G_σ ∗ u)(x)` over the `w × h` image `u` (row-major), zero outside.
    pub fn max_pooled(&self, u: &[f32], w: usize, h: usize, s: &mut PoolScratch) -> f32 {
        if let Kind::Identity = self.kind {
            return u.iter().copied().fold(0.0, f32::max);
        }
        if let Kind::Iir(_) = &self.kind {
            return self.max_sampled(u, w, h, s, self.row_step(), None);
        }
        self.run(u, w, h, s);
        s.a.iter().copied().fold(0.0, f32::max)
    }

    /// [`GaussianPool::max_pooled`] with the image's largest value already known (the
    /// [`SaturationWatch`]'s [`Peak`]); the same bits.
    pub(crate) fn max_pooled_peak(
        &self,
        u: &[f32],
        w: usize,
        h: usize,
        s: &mut PoolScratch,
        peak: Peak,
    ) -> f32 {
        if let Kind::Iir(_) = &self.kind {
            return self.max_sampled(u, w, h, s, self.row_step(), Some(peak.umax));
        }
        self.max_pooled(u, w, h, s)
    }

    /// Rows between the rows [`GaussianPool::max_sampled`] filters first: the gap `g` whose
    /// bound `g²/(2σ²)` is [`SAMPLED_LOSS`] (1 for σ below 1.9 px: every row).
    fn row_step(&self) -> usize {
        ((2.0 * SAMPLED_LOSS).sqrt() * self.sigma).floor().max(1.0) as usize
    }

    /// [`GaussianPool::max_pooled`] for the recursion: columns (all of them) into `s.a`, then
    /// the row filter on every `step`-th row and the last, and only then on the rows between
    /// two of those rows that may hold the maximum. The result is bit-identical to filtering
    /// every row: each row's recursion is the same arithmetic whichever rows are filtered with
    /// it, and the rows skipped provably hold no larger value.
    ///
    /// The bound. Let `f = G_σ ∗ u` be the exact pooled map, continued between pixels, `f̃` the
    /// recursion's (`|f̃ − f| ≤ E = IIR_BOUND·max u`, the module's error bound), and `F` its
    /// largest value, at pixel `(x, y)` between the filtered rows `a < y < b` (`b − a ≤ g`).
    /// Along any line a Gaussian's second derivative is at least `−G/σ²`, and `u ≥ 0`, so
    /// `f'' ≥ −f/σ² ≥ −F_c/σ²` on the column `x`, with `F_c` the continuous maximum of `f`.
    /// On the side of `y` where `f` does not decrease, the filtered row `r ∈ {a, b}` then has
    /// `f(x, r) ≥ f(x, y) − F_c·g²/(2σ²)`. At the continuous maximum the gradient is zero and a
    /// pixel lies within `√2/2`, so `F_c ≤ (F + E)/(1 − 1/(4σ²))`. With
    /// `ε = g²/(2σ²)/(1 − 1/(4σ²))`: row `r`'s largest `f̃` is at least
    /// `F·(1 − ε) − E·(2 + ε) ≥ M·(1 − ε) − E·(2 + ε) = T`, `M` being the largest value on the
    /// filtered rows. So the rows between two filtered rows that both stay below `T` cannot
    /// hold `F`; all the others are filtered.
    fn max_sampled(
        &self,
        u: &[f32],
        w: usize,
        h: usize,
        s: &mut PoolScratch,
        step: usize,
        umax: Option<f32>,
    ) -> f32 {
        let Kind::Iir(sec) = &self.kind else {
            return self.max_pooled(u, w, h, s);
        };
        s.a.resize(w * h, 0.0);
        s.rows.resize(5 * w.max(h.next_multiple_of(PAD)), 0.0);
        iir_columns(u, &mut s.a, w, h, sec, &mut s.rows, None);
        let mut list = std::mem::take(&mut s.list);
        let mut maxima = std::mem::take(&mut s.maxima);
        list.clear();
        if step <= 1 || h <= 2 * step {
            list.extend(0..h);
        } else {
            list.extend((0..h).step_by(step));
            if list.last() != Some(&(h - 1)) {
                list.push(h - 1);
            }
        }
        rows_max(sec, (w, h), &list, &mut maxima, s);
        let mut max = maxima.iter().copied().fold(0.0f32, f32::max);
        if list.len() < h {
            let umax = umax.unwrap_or_else(|| u.chunks_exact(w).map(row_max).fold(0.0, f32::max));
            let umax = f64::from(umax.max(0.0));
            let (sigma, gap) = (self.sigma, step as f64);
            let eps = gap * gap / (2.0 * sigma * sigma) / (1.0 - 1.0 / (4.0 * sigma * sigma));
            let e = IIR_BOUND * umax;
            let t = f64::from(max) * (1.0 - eps) - e * (2.0 + eps);
            let mut between = std::mem::take(&mut s.between);
            between.clear();
            for (k, pair) in list.windows(2).enumerate() {
                if f64::from(maxima[k]) >= t || f64::from(maxima[k + 1]) >= t {
                    between.extend(pair[0] + 1..pair[1]);
                }
            }
            rows_max(sec, (w, h), &between, &mut maxima, s);
            max = maxima.iter().copied().fold(max, f32::max);
            s.between = between;
        }
        s.list = list;
        s.maxima = maxima;
        max
    }

    /// Whether [`GaussianPool::max_pooled`] of `u` (non-negative exponents, `w × h`) is
    /// certainly at least [`SATURATED`], from a lower bound at the largest `u`: the exact
    /// Gaussian-weighted sum over a window of ±σ, then ±4σ, around it (every term is ≥ 0, so a
    /// truncated sum is below the full one) less the fast kernel's error bound. A cell where it
    /// holds has `detect` probability exactly 1.0 without pooling: the pooled map is skipped,
    /// not approximated. Costs one pass over `u` and `(2σ + 1)²` multiply-adds, `(8σ + 1)²`
    /// more where the small window does not settle it.
    pub fn saturates(&self, u: &[f32], w: usize, h: usize) -> bool {
        if w == 0 || h == 0 || u.len() != w * h {
            return false;
        }
        let mut watch = SaturationWatch::new(self, w);
        watch
            .peak(u)
            .is_some_and(|peak| self.saturates_at(u, w, h, peak))
    }

    /// [`GaussianPool::saturates`] with the image's [`Peak`] already known.
    pub(crate) fn saturates_at(&self, u: &[f32], w: usize, h: usize, peak: Peak) -> bool {
        let umax = f64::from(peak.umax);
        if !(umax >= SATURATED && umax.is_finite()) || u.len() != w * h {
            return false;
        }
        [1.0, 4.0]
            .into_iter()
            .any(|reach| self.window_saturates(u, w, h, peak.at, umax, reach))
    }

    /// The half width of [`GaussianPool::window_saturates`]' window of `reach` σ.
    fn window_radius(&self, reach: f64) -> usize {
        match &self.kind {
            Kind::Identity => 0,
            Kind::Fir(k) => k.len() / 2,
            Kind::Iir(_) => (reach * self.sigma).ceil() as usize,
        }
    }

    /// [`GaussianPool::saturates`]' bound at `(x0, y0)`, where `u` is `umax` (≥ [`SATURATED`]),
    /// with a window of ±`reach`·σ for the recursion. `u` may be the first `h` rows of a
    /// taller image: the rows below add terms ≥ 0, so a bound that holds here holds there.
    fn window_saturates(
        &self,
        u: &[f32],
        w: usize,
        h: usize,
        (x0, y0): (usize, usize),
        umax: f64,
        reach: f64,
    ) -> bool {
        match &self.kind {
            Kind::Identity => true,
            // The kernel itself; f32 sums of (2r + 1)² terms round by far less than 1e-4.
            Kind::Fir(k) => {
                let k: Vec<f64> = k.iter().map(|&v| f64::from(v)).collect();
                window_sum(u, w, h, (x0, y0), &k) - 1e-4 * umax >= SATURATED
            }
            // The sampled Gaussian normalised over the lattice, the recursion's reference: its
            // lattice sum is √(2π)·σ·(1 + 2·Σₖ e^{−2π²σ²k²}) (Poisson), within 1e-30 of √(2π)·σ
            // for σ ≥ 2, so dividing by slightly more keeps the bound a lower one. A window of
            // ±σ settles most saturated cells (their max u is far past 45) at 1/16 of the ±4σ
            // window's cost, which is tried next.
            Kind::Iir(_) => {
                let sigma = self.sigma;
                let total = (2.0 * std::f64::consts::PI).sqrt() * sigma * (1.0 + 1e-12);
                let r = self.window_radius(reach) as i64;
                let g: Vec<f64> = (-r..=r)
                    .map(|n| (-((n * n) as f64) / (2.0 * sigma * sigma)).exp() / total)
                    .collect();
                window_sum(u, w, h, (x0, y0), &g) - IIR_BOUND * umax >= SATURATED
            }
        }
    }

    /// `G_σ ∗ u` into `out` (row-major `w × h`; the recursive kernel's tiny negative lobes can
    /// leave values down to −4.6e-4·max u where `u` is 0 nearby).
    pub fn pool(&self, u: &[f32], w: usize, h: usize, s: &mut PoolScratch, out: &mut [f32]) {
        if let Kind::Identity = self.kind {
            out.copy_from_slice(u);
            return;
        }
        self.run(u, w, h, s);
        // s.a holds the result transposed (h wide, w tall).
        transpose(&s.a, out, h, w);
    }

    /// Leaves the pooled image, transposed (`h` wide, `w` tall), in `s.a`.
    fn run(&self, u: &[f32], w: usize, h: usize, s: &mut PoolScratch) {
        let n = w * h;
        s.a.resize(n, 0.0);
        s.b.resize(n, 0.0);
        s.rows.resize(5 * w.max(h), 0.0);
        self.columns(u, &mut s.a, w, h, &mut s.rows);
        transpose(&s.a, &mut s.b, w, h);
        self.columns(&s.b, &mut s.a, h, w, &mut s.rows);
    }

    /// Filters every column of the `w × h` image `src` into `dst`.
    fn columns(&self, src: &[f32], dst: &mut [f32], w: usize, h: usize, rows: &mut [f32]) {
        match &self.kind {
            Kind::Identity => dst.copy_from_slice(src),
            Kind::Fir(k) => {
                let r = k.len() / 2;
                for j in 0..h {
                    let out = &mut dst[j * w..(j + 1) * w];
                    out.fill(0.0);
                    for (t, &kt) in k.iter().enumerate() {
                        let jj = j as isize + t as isize - r as isize;
                        if jj < 0 || jj >= h as isize {
                            continue;
                        }
                        let jj = jj as usize;
                        for (o, &x) in out.iter_mut().zip(&src[jj * w..(jj + 1) * w]) {
                            *o += kt * x;
                        }
                    }
                }
            }
            Kind::Iir(sec) => {
                iir_columns(src, dst, w, h, sec, rows, None);
            }
        }
    }
}

/// The largest value of each row `rows[k]` of the row-filtered `s.a` (`w × h`, the column
/// pass's result) into `maxima[k]`: the rows in strips of up to [`STRIP`], each transposed
/// (so its rows are columns again) and filtered keeping only each column's maximum.
fn rows_max(
    sec: &[Section; 2],
    (w, h): (usize, usize),
    rows: &[usize],
    maxima: &mut Vec<f32>,
    s: &mut PoolScratch,
) {
    maxima.clear();
    // Strips a whole number of vectors wide (zero rows added), so that no lane of the
    // recursion runs in a scalar remainder loop.
    let strip = STRIP.min(h);
    let cap = strip.next_multiple_of(PAD);
    s.b.resize(2 * cap * w, 0.0);
    let (src, dst) = s.b.split_at_mut(cap * w);
    for chunk in rows.chunks(strip) {
        let n = chunk.len();
        let m = n.next_multiple_of(PAD);
        let (src, dst) = (&mut src[..m * w], &mut dst[..m * w]);
        if n == m && chunk[n - 1] - chunk[0] == n - 1 {
            let j0 = chunk[0];
            transpose(&s.a[j0 * w..(j0 + n) * w], src, w, n);
        } else {
            for (k, &j) in chunk.iter().enumerate() {
                dst[k * w..(k + 1) * w].copy_from_slice(&s.a[j * w..(j + 1) * w]);
            }
            dst[n * w..].fill(0.0);
            transpose(dst, src, w, m);
        }
        let at = maxima.len();
        maxima.resize(at + m, f32::NEG_INFINITY);
        iir_columns(src, dst, m, w, sec, &mut s.rows, Some(&mut maxima[at..]));
        maxima.truncate(at + n);
    }
}

/// The largest value of `row` (NaNs ignored; −∞ for an empty row), 16 lanes at a time so it
/// vectorises.
#[inline(always)]
fn row_max(row: &[f32]) -> f32 {
    const LANES: usize = 16;
    let mut lanes = [f32::NEG_INFINITY; LANES];
    let mut chunks = row.chunks_exact(LANES);
    for c in &mut chunks {
        for l in 0..LANES {
            lanes[l] = if c[l] > lanes[l] { c[l] } else { lanes[l] };
        }
    }
    for &v in chunks.remainder() {
        lanes[0] = if v > lanes[0] { v } else { lanes[0] };
    }
    lanes.iter().copied().fold(f32::NEG_INFINITY, f32::max)
}

/// `Σ g(dy)·g(dx)·u(y0 + dy, x0 + dx)` over the separable window `g` (odd length, centred on
/// `(x0, y0)`), zero outside the `w × h` image, in f64.
fn window_sum(u: &[f32], w: usize, h: usize, (x0, y0): (usize, usize), g: &[f64]) -> f64 {
    let r = g.len() / 2;
    // Columns x0 − r + k for k in k0..k1, clipped to the image.
    let k0 = r.saturating_sub(x0);
    let k1 = g.len().min(w + r - x0);
    let mut lower = 0.0f64;
    if k0 >= k1 {
        return lower;
    }
    for (dy, &gy) in g.iter().enumerate() {
        let Some(y) = (y0 + dy).checked_sub(r).filter(|&y| y < h) else {
            continue;
        };
        let row = &u[y * w + x0 + k0 - r..y * w + x0 + k1 - r];
        let acc: f64 = g[k0..k1]
            .iter()
            .zip(row)
            .map(|(&gx, &v)| gx * f64::from(v))
            .sum();
        lower += gy * acc;
    }
    lower
}

/// Filters every column of the `w × h` image `src` into `dst` (rows vectorised across the
/// row); with `lane_max` (one value per column, initially −∞) keeps each column's maximum
/// there instead of the result (`dst` is then scratch) and returns the largest (otherwise 0).
///
/// Compiled twice: for the build's target and, on x86-64, for AVX2, which runs where the CPU
/// has it (8 lanes instead of SSE2's 4). Both do the same additions and multiplications in the
/// same order (Rust never fuses them into FMAs, and AVX2 alone has none), so they give the same
/// bits (`tests::the_avx2_recursion_is_the_portable_one_bit_for_bit`).
fn iir_columns(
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
struct IirPass<'a> {
    src: &'a [f32],
    dst: &'a mut [f32],
    size: (usize, usize),
    sec: &'a [Section; 2],
    rows: &'a mut [f32],
    lane_max: Option<&'a mut [f32]>,
}

/// [`iir_columns`] compiled for CPUs with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn iir_columns_avx2(pass: IirPass<'_>) -> f32 {
    iir_columns_portable(pass)
}

/// [`iir_columns`]' body, for the build's target (and inlined into [`iir_columns_avx2`]).
#[inline(always)]
fn iir_columns_portable(pass: IirPass<'_>) -> f32 {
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
fn causal_row(sec: &[Section; 2], x: [&[f32]; 2], out: &mut [f32], state: [&mut [f32]; 4]) {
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
fn anticausal_row(sec: &[Section; 2], x: [&[f32]; 2], out: &mut [f32], state: [&mut [f32]; 4]) {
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

/// Out-of-place transpose of the `w × h` row-major `src` into `dst` (`h × w`): 8 × 8 blocks in
/// AVX registers where the CPU has AVX, the generic 32 × 32 tiles elsewhere and for the last
/// columns and rows. Moves only, so both give the same bits.
pub(crate) fn transpose(src: &[f32], dst: &mut [f32], w: usize, h: usize) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, the target feature's only requirement.
        unsafe { transpose_avx(src, dst, w, h) };
        return;
    }
    transpose_tiles(src, dst, (w, h), 0..w, 0..h);
}

/// [`transpose`]'s generic loop over the columns `cols` and rows `rows` of `src`, in 32 × 32
/// tiles.
fn transpose_tiles(
    src: &[f32],
    dst: &mut [f32],
    (w, h): (usize, usize),
    cols: Range<usize>,
    rows: Range<usize>,
) {
    const T: usize = 32;
    for jb in rows.clone().step_by(T) {
        for ib in cols.clone().step_by(T) {
            for j in jb..(jb + T).min(rows.end) {
                for i in ib..(ib + T).min(cols.end) {
                    dst[i * h + j] = src[j * w + i];
                }
            }
        }
    }
}

/// [`transpose`] with AVX: 8 × 8 blocks (the classic unpack / shuffle / lane-permute
/// sequence), then the generic loop for the last columns and rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn transpose_avx(src: &[f32], dst: &mut [f32], w: usize, h: usize) {
    use std::arch::x86_64::*;
    let (w8, h8) = (w / 8 * 8, h / 8 * 8);
    // Every block reads src[(j + a)·w + i .. + 8] and writes dst[(i + b)·h + j .. + 8] for
    // i + 8 ≤ w, j + 8 ≤ h: inside both slices, checked once here.
    assert!(src.len() >= w * h && dst.len() >= w * h);
    let (s, d) = (src.as_ptr(), dst.as_mut_ptr());
    for j in (0..h8).step_by(8) {
        for i in (0..w8).step_by(8) {
            // SAFETY: in bounds (asserted above); unaligned loads and stores.
            unsafe {
                let row = |a: usize| _mm256_loadu_ps(s.add((j + a) * w + i));
                let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
                let (r4, r5, r6, r7) = (row(4), row(5), row(6), row(7));
                let t0 = _mm256_unpacklo_ps(r0, r1);
                let t1 = _mm256_unpackhi_ps(r0, r1);
                let t2 = _mm256_unpacklo_ps(r2, r3);
                let t3 = _mm256_unpackhi_ps(r2, r3);
                let t4 = _mm256_unpacklo_ps(r4, r5);
                let t5 = _mm256_unpackhi_ps(r4, r5);
                let t6 = _mm256_unpacklo_ps(r6, r7);
                let t7 = _mm256_unpackhi_ps(r6, r7);
                let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
                let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
                let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
                let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
                let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
                let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
                let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
                let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
                let out = |b: usize, v: __m256| _mm256_storeu_ps(d.add((i + b) * h + j), v);
                out(0, _mm256_permute2f128_ps::<0x20>(u0, u4));
                out(1, _mm256_permute2f128_ps::<0x20>(u1, u5));
                out(2, _mm256_permute2f128_ps::<0x20>(u2, u6));
                out(3, _mm256_permute2f128_ps::<0x20>(u3, u7));
                out(4, _mm256_permute2f128_ps::<0x31>(u0, u4));
                out(5, _mm256_permute2f128_ps::<0x31>(u1, u5));
                out(6, _mm256_permute2f128_ps::<0x31>(u2, u6));
                out(7, _mm256_permute2f128_ps::<0x31>(u3, u7));
            }
        }
    }
    // The columns right of the blocks (all rows), then the rows below them.
    transpose_tiles(src, dst, (w, h), w8..w, 0..h);
    transpose_tiles(src, dst, (w, h), 0..w8, h8..h);
}

/// Second-order sections of Deriche's 4th-order Gaussian at σ pixels, normalised to DC gain 1.
fn deriche_sections(sigma: f64) -> [Section; 2] {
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

/// Direct Gaussian-weighted sum `Σ_y G_σ(x − y) u(y)` in f64 (normalised over the whole
/// lattice, zero outside the image): the O(N²·σ²) reference the fast paths are tested against.
pub fn naive_pool(u: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    let r = (8.0 * sigma).ceil() as i64 + 1;
    let g: Vec<f64> = (-r..=r)
        .map(|n| (-((n * n) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = g.iter().sum();
    let g: Vec<f64> = g.iter().map(|v| v / s).collect();
    let mut out = vec![0.0; w * h];
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let mut acc = 0.0;
            for dy in -r..=r {
                let yy = y + dy;
                if yy < 0 || yy >= h as i64 {
                    continue;
                }
                for dx in -r..=r {
                    let xx = x + dx;
                    if xx < 0 || xx >= w as i64 {
                        continue;
                    }
                    acc += g[(dy + r) as usize]
                        * g[(dx + r) as usize]
                        * f64::from(u[(yy * w as i64 + xx) as usize]);
                }
            }
            out[(y * w as i64 + x) as usize] = acc;
        }
    }
    out
}

#[cfg(test)]
mod tests {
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
                        let bits: Vec<u32> =
                            out.iter().chain(&lanes).map(|v| v.to_bits()).collect();
                        results.push((max.to_bits(), bits));
                    }
                    assert!(results[0] == results[1], "{w} × {h}, σ {sigma}, {max_only}");
                }
            }
        }
    }

    #[test]
    fn the_transpose_is_the_definition() {
        // Sizes below, at and past the 8 × 8 blocks, with both remainders.
        let mut next = rng(5);
        for (w, h) in [(1, 1), (3, 8), (8, 8), (9, 17), (64, 40), (203, 117)] {
            let src: Vec<f32> = (0..w * h).map(|_| next()).collect();
            let mut dst = vec![f32::NAN; w * h];
            transpose(&src, &mut dst, w, h);
            for j in 0..h {
                for i in 0..w {
                    assert_eq!(
                        dst[i * h + j].to_bits(),
                        src[j * w + i].to_bits(),
                        "{w} × {h}"
                    );
                }
            }
            let mut generic = vec![f32::NAN; w * h];
            transpose_tiles(&src, &mut generic, (w, h), 0..w, 0..h);
            assert!(generic
                .iter()
                .zip(&dst)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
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
}
