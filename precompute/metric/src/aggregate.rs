//! From the visibility map to one probability of visibility per view (SPEC §2.9):
//! `detect` (default: the maximum of the log-space Gaussian-pooled map), `mean` (over the
//! footprint: the paper's per-image average, Qu & Meyer §3.4/§4), `max` (unpooled maximum over
//! the image) and `psum` (probability summation over the footprint, `1 − Π(1 − P)`).
//!
//! All work on `u = (|c|/α)^β = −ln(1 − P)`: `max P = 1 − exp(−max u)`,
//! `psum = 1 − exp(−Σ u)`, `detect = 1 − exp(−max G∗u)`; `mean` evaluates `1 − exp(−u)` per
//! footprint pixel. Sums run in a fixed order in f64 (deterministic whatever the threads).

use serde::{Deserialize, Serialize};

use super::contrast::Footprint;
use super::psychometric::exp_neg;

/// The per-view aggregators (SPEC §2.9): the table's vocabulary, `detect` (default), `mean`,
/// `max`, `psum`.
pub use facetlod_tables::Aggregator;

/// The probability of visibility of one view under every aggregator, each in [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Probabilities {
    /// [`Aggregator::Detect`].
    pub detect: f64,
    /// [`Aggregator::Mean`].
    pub mean: f64,
    /// [`Aggregator::Max`].
    pub max: f64,
    /// [`Aggregator::Psum`].
    pub psum: f64,
}

impl Probabilities {
    /// The value of one aggregator.
    pub fn get(&self, a: Aggregator) -> f64 {
        match a {
            Aggregator::Detect => self.detect,
            Aggregator::Mean => self.mean,
            Aggregator::Max => self.max,
            Aggregator::Psum => self.psum,
        }
    }
}

/// `1 − exp(−x)` in f64, accurate for small x.
fn p_of(x: f64) -> f64 {
    -(-x.max(0.0)).exp_m1()
}

/// Aggregates the exponent map `u` (image size) given the footprint and `max G∗u`.
pub fn aggregate(u: &[f32], footprint: &Footprint, pooled_max: f32) -> Probabilities {
    let (sum_p, sum_u, max_u) = sums_fast::<true, true, true>(u, footprint);
    let n = footprint.count();
    Probabilities {
        detect: p_of(f64::from(pooled_max)),
        mean: if n > 0 { sum_p / n as f64 } else { 0.0 },
        max: p_of(f64::from(max_u)),
        psum: p_of(sum_u),
    }
}

/// One aggregator other than `detect` from the exponent map `u`, computing only what it
/// needs; bit-identical to the same field of [`aggregate`] (same summation order).
/// `Aggregator::Detect` needs the pooled maximum: use [`aggregate`] or the filter's
/// `Cell::probability`; here it is the unpooled `max`.
pub fn aggregate_one(u: &[f32], footprint: &Footprint, aggregator: Aggregator) -> f64 {
    match aggregator {
        Aggregator::Mean => {
            let n = footprint.count();
            let (sum_p, _, _) = sums_fast::<true, false, false>(u, footprint);
            if n > 0 {
                sum_p / n as f64
            } else {
                0.0
            }
        }
        Aggregator::Psum => p_of(sums_fast::<false, true, false>(u, footprint).1),
        Aggregator::Max | Aggregator::Detect => {
            p_of(f64::from(sums_fast::<false, false, true>(u, footprint).2))
        }
    }
}

/// [`sums`], compiled for AVX2 where the CPU has it (its 8 lanes one register instead of two;
/// the same operations, so the same bits).
fn sums_fast<const P: bool, const U: bool, const M: bool>(
    u: &[f32],
    footprint: &Footprint,
) -> (f64, f64, f32) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, the target feature's only requirement.
        return unsafe { sums_avx2::<P, U, M>(u, footprint) };
    }
    sums::<P, U, M>(u, footprint)
}

/// [`sums`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sums_avx2<const P: bool, const U: bool, const M: bool>(
    u: &[f32],
    footprint: &Footprint,
) -> (f64, f64, f32) {
    sums::<P, U, M>(u, footprint)
}

/// `(Σ_footprint (1 − e^{−u}), Σ_footprint u, max u)`, each only if asked for (else 0).
#[inline(always)]
fn sums<const P: bool, const U: bool, const M: bool>(
    u: &[f32],
    footprint: &Footprint,
) -> (f64, f64, f32) {
    // f32 partial sums in 8 lanes (so the loop vectorises without reassociating a single
    // sum), per chunk of 4096 pixels, added in order in f64: deterministic and accurate.
    const LANES: usize = 8;
    const CHUNK: usize = 4096;
    let mut sum_p = 0.0f64;
    let mut sum_u = 0.0f64;
    let mut max_u = 0.0f32;
    for (uc, mc) in u.chunks(CHUNK).zip(footprint.mask().chunks(CHUNK)) {
        let (mut sp, mut su, mut mx) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
        let mut ul = uc.chunks_exact(LANES);
        let mut ml = mc.chunks_exact(LANES);
        for (ua, ma) in (&mut ul).zip(&mut ml) {
            for l in 0..LANES {
                let inside = f32::from(u8::from(ma[l]));
                let v = ua[l];
                if P {
                    sp[l] += inside * (1.0 - exp_neg(v));
                }
                if U {
                    su[l] += inside * v;
                }
                if M {
                    mx[l] = if v > mx[l] { v } else { mx[l] };
                }
            }
        }
        for (&v, &m) in ul.remainder().iter().zip(ml.remainder()) {
            let inside = f32::from(u8::from(m));
            if P {
                sp[0] += inside * (1.0 - exp_neg(v));
            }
            if U {
                su[0] += inside * v;
            }
            if M {
                mx[0] = mx[0].max(v);
            }
        }
        if P {
            sum_p += sp.iter().map(|&v| f64::from(v)).sum::<f64>();
        }
        if U {
            sum_u += su.iter().map(|&v| f64::from(v)).sum::<f64>();
        }
        if M {
            max_u = mx.iter().copied().fold(max_u, f32::max);
        }
    }
    (sum_p, sum_u, max_u)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_sums_are_the_portable_ones_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            println!("no AVX2 on this CPU: the portable sums are the only ones");
            return;
        }
        // Sizes around the 8 lanes and the 4096-pixel chunks, a footprint with holes, values
        // from 0 to saturated.
        for (w, h) in [(1, 1), (7, 3), (64, 65), (97, 131)] {
            let u: Vec<f32> = (0..w * h).map(|k| (k % 37) as f32 * 0.11).collect();
            let cov: Vec<f32> = (0..w * h).map(|k| f32::from(k % 5 != 0)).collect();
            let cov = Image::from_vec(w, h, cov).expect("image");
            let fp = Footprint::new(&cov, &cov).expect("footprint");
            // SAFETY: the CPU has AVX2 (checked above).
            let fast = unsafe { sums_avx2::<true, true, true>(&u, &fp) };
            let portable = sums::<true, true, true>(&u, &fp);
            assert_eq!(fast.0.to_bits(), portable.0.to_bits(), "{w} × {h}");
            assert_eq!(fast.1.to_bits(), portable.1.to_bits(), "{w} × {h}");
            assert_eq!(fast.2.to_bits(), portable.2.to_bits(), "{w} × {h}");
        }
    }
}
