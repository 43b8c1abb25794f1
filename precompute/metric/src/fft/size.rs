//! The padded FFT size (SPEC §2.6): at least `ceil(ppd/2)` pixels of zero padding per side, then
//! per axis the 2-3-5-smooth size that a cost model of the transforms picks.

use crate::viewing::Viewing;
use crate::MetricError;

/// `ceil(ppd / 2)`: the minimum zero padding (pixels per side) of SPEC §2.6 for `ppd`.
pub fn min_padding(pixels_per_degree: f64) -> usize {
    (pixels_per_degree / 2.0).ceil().max(0.0) as usize
}

/// The padding SPEC §2.6 needs for every viewing in `viewings`: `ceil(ppd_max / 2)`.
pub(crate) fn padding_for<'a>(
    viewings: impl IntoIterator<Item = &'a Viewing>,
) -> Result<usize, MetricError> {
    let mut ppd_max: f64 = 0.0;
    for v in viewings {
        v.validate()?;
        ppd_max = ppd_max.max(v.pixels_per_degree());
    }
    Ok(min_padding(ppd_max))
}

/// The padded size of a `width × height` image with `min_pad` pixels on each side: per axis the
/// cheapest 2-3-5-smooth size ([`fast_size`]).
pub(crate) fn padded_size(width: usize, height: usize, min_pad: usize) -> (usize, usize) {
    (
        fast_size(width + 2 * min_pad),
        fast_size(height + 2 * min_pad),
    )
}

/// Cost of one factor 3 in an FFT's length, in units of a factor 2 (fitted to realfft/rustfft's
/// measured times over every 2-3-5-smooth length from 150 to 2600: `examples/fft_sizes.rs`,
/// docs/benchmarks/history.md#metric-benchmarks-issue-3).
const FACTOR_3_COST: f64 = 2.0;
/// Cost of one factor 5, in units of a factor 2 (the same fit).
const FACTOR_5_COST: f64 = 4.5;
/// Cost multiplier of an odd length (the same fit: realfft's odd-length transforms cannot use the
/// half-length complex FFT).
const ODD_COST: f64 = 1.5;
/// What the rest of a cell (CSF multiply, transposes, psychometric function, aggregation) costs per
/// padded pixel, in the same units (fitted to whole cells at the bake's window sizes).
const PER_PIXEL_COST: f64 = 30.0;

/// The modelled cost per row or column of an `n`-point axis in a cell, ∝ `n · (FFT work per point
/// + the per-pixel rest)`; `None` unless `n` is 2-3-5-smooth.
fn axis_cost(n: usize) -> Option<f64> {
    let (mut k, mut work) = (n.max(1), 0.0);
    for (p, cost) in [(2, 1.0), (3, FACTOR_3_COST), (5, FACTOR_5_COST)] {
        while k.is_multiple_of(p) {
            k /= p;
            work += cost;
        }
    }
    let odd = if n % 2 == 1 { ODD_COST } else { 1.0 };
    (k == 1).then_some(n as f64 * (work * odd + PER_PIXEL_COST))
}

/// The 2-3-5-smooth size `m ≥ n` (SPEC §2.6: any such size is allowed) whose transforms cost least
/// by the model above, the smaller one on a tie: odd lengths and lengths with several factors 5
/// are slow (1215 = 3⁵·5 → 1280, 750 = 2·3·5³ → 768). A power of two lies below `2n`, so the search
/// ends there.
pub fn fast_size(n: usize) -> usize {
    let n = n.max(1);
    let mut best = (f64::INFINITY, n);
    for m in n..=2 * n {
        if let Some(cost) = axis_cost(m) {
            if cost < best.0 {
                best = (cost, m);
            }
        }
    }
    best.1
}

/// The smallest integer ≥ `n` whose only prime factors are 2, 3 and 5 (SPEC §2.6).
pub fn smooth_size(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut k = m;
        for p in [2, 3, 5] {
            while k.is_multiple_of(p) {
                k /= p;
            }
        }
        if k == 1 {
            return m;
        }
        m += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_sizes() {
        assert_eq!(smooth_size(1), 1);
        assert_eq!(smooth_size(7), 8);
        assert_eq!(smooth_size(1025), 1080);
        assert_eq!(smooth_size(1214), 1215);
        assert_eq!(smooth_size(97), 100);
    }

    /// The chosen sizes are 2-3-5-smooth, at least the minimum and at most twice it, and avoid the
    /// slow lengths the bake's default windows would get (SPEC §2.6 allows any 2-3-5-smooth size).
    #[test]
    fn fast_sizes() {
        for n in 1..3000 {
            let m = fast_size(n);
            assert!(
                m >= n && m <= 2 * n.max(1) && smooth_size(m) == m,
                "{n} → {m}"
            );
        }
        // Already cheap: unchanged.
        for n in [1, 2, 8, 216, 288, 384, 576, 960, 1024, 1280] {
            assert_eq!(fast_size(n), n);
        }
        // 3⁵·5 (odd) → 2⁸·5; 2·3·5³ → 2⁸·3; 3²·5² (odd) → 2⁴·3·5.
        assert_eq!(fast_size(1214), 1280);
        assert_eq!(fast_size(738), 768);
        assert_eq!(fast_size(223), 240);
        assert_eq!(min_padding(31.4), 16);
    }
}
