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
//! Error bound (measured): `docs/metric.md` ("Error bound"). Below σ = 2 px an exact truncated
//! sampled Gaussian (radius ⌈5σ⌉) is used; σ = 0 disables pooling.

mod iir;

use self::iir::{deriche_sections, iir_columns, Section};
use crate::fft::transpose::transpose;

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
/// benchmark's cells (docs/benchmarks/history.md#metric-benchmarks-issue-3): 5 % filters more rows first, 30 % more rows
/// after, both slower.
const SAMPLED_LOSS: f64 = 0.15;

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
    /// certainly at least `SATURATED`, from a lower bound at the largest `u`: the exact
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

/// Direct Gaussian-weighted sum `Σ_y G_σ(x − y) u(y)` in f64 (normalised over the whole
/// lattice, zero outside the image): the O(N²·σ²) reference the fast paths are tested against.
#[cfg(test)]
pub(crate) fn naive_pool(u: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f64> {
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
mod tests;
