//! The psychometric function (Qu & Meyer eq. 3; Nachmias 1981; SPEC §2.8):
//! `P(c) = 1 − exp(−(|c|/α)^β)`, α = 1 (threshold, in threshold units), β = 3.5 (slope).
//!
//! The metric works with the exponent `u = (|c|/α)^β = −ln(1 − P)`: log-space pooling
//! (SPEC §2.9) and probability summation are sums of `u`, so only the footprint `mean` needs an
//! exponential per pixel ([`exp_neg`], a vectorisable f32 exponential accurate to ~2 ulp).

/// Default threshold α (SPEC §2.8).
pub const DEFAULT_ALPHA: f64 = 1.0;
/// Default slope β (SPEC §2.8, Nachmias 1981).
pub const DEFAULT_BETA: f64 = 3.5;

/// `P(c) = 1 − exp(−(|c|/α)^β)` in f64 (reference form).
#[cfg(test)]
pub(crate) fn probability(c: f64, alpha: f64, beta: f64) -> f64 {
    -(-(c.abs() / alpha).powf(beta)).exp_m1()
}

/// Writes `u = (|c|/α)^β` for every element (`β = 3.5` has a fast exact path: `t³·√t`).
pub fn exponents(c: &[f32], alpha: f32, beta: f32, u: &mut [f32]) {
    let inv = 1.0 / alpha;
    if beta == 3.5 {
        cube_sqrt(c, inv, u);
    } else if beta == 2.0 {
        for (u, &c) in u.iter_mut().zip(c) {
            let t = c.abs() * inv;
            *u = t * t;
        }
    } else {
        for (u, &c) in u.iter_mut().zip(c) {
            *u = (c.abs() * inv).powf(beta);
        }
    }
}

/// `u = t³·√t` with `t = |c|·inv` (β = 3.5): with AVX where the CPU has it (8 square roots per
/// instruction instead of 4), the same correctly rounded operations either way, so the same
/// bits.
fn cube_sqrt(c: &[f32], inv: f32, u: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, the target feature's only requirement.
        unsafe { cube_sqrt_avx(c, inv, u) };
        return;
    }
    cube_sqrt_portable(c, inv, u);
}

/// [`cube_sqrt`] compiled for AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn cube_sqrt_avx(c: &[f32], inv: f32, u: &mut [f32]) {
    cube_sqrt_portable(c, inv, u);
}

/// [`cube_sqrt`]'s loop.
#[inline(always)]
fn cube_sqrt_portable(c: &[f32], inv: f32, u: &mut [f32]) {
    for (u, &c) in u.iter_mut().zip(c) {
        let t = c.abs() * inv;
        *u = t * t * t * t.sqrt(); // SPEC §2.8: t^3.5
    }
}

/// Adds `(|c|·f/α)^β` to every `u` (probability summation over channels, each contrast `c`
/// divided by its masking elevation: `f = max(1, m)^−0.7`).
pub fn add_exponents(c: &[f32], factor: &[f32], alpha: f32, beta: f32, u: &mut [f32]) {
    let inv = 1.0 / alpha;
    for ((u, &c), &f) in u.iter_mut().zip(c).zip(factor) {
        let t = c.abs() * f * inv;
        *u += if beta == 3.5 {
            t * t * t * t.sqrt() // SPEC §2.8: t^3.5
        } else {
            t.powf(beta)
        };
    }
}

const LOG2E: f32 = std::f32::consts::LOG2_E;
const LN2_HI: f32 = 0.693_145_75; // Cody–Waite split of ln 2 (hi has 16 significant bits)
const LN2_LO: f32 = 1.428_606_8e-6;
const ROUND_MAGIC: f32 = 12_582_912.0; // 1.5·2^23: adding and subtracting rounds to an integer

/// `exp(−u)` for `u ≥ 0` in f32 (branch-free, vectorisable): range reduction `−u = n·ln2 + r`,
/// `|r| ≤ ln2/2`, degree-6 Taylor polynomial (truncation `r⁷/7! < 1.2e-7` relative), scaled by
/// `2^n` through the exponent bits. Clamped at `u = 87` (`exp(−87) ≈ 1.6e-38`), exactly 1 at 0.
#[inline(always)]
pub fn exp_neg(u: f32) -> f32 {
    let x = (-u).clamp(-87.0, 0.0);
    let t = x * LOG2E + ROUND_MAGIC;
    let n = t - ROUND_MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // 2^n from the integer n held in t's mantissa (t is in [2^23, 2^24), one unit per ulp):
    // integer operations only, so the loop vectorises (a float-to-int cast saturates, which
    // does not); n + 127 ≥ 1 since x ≥ −87.
    let bits = t
        .to_bits()
        .wrapping_sub(ROUND_MAGIC.to_bits())
        .wrapping_add(127)
        << 23;
    p * f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_std() {
        // 4e-7 relative: the polynomial's 1.2e-7 plus f32 rounding of the reduction (~2 ulp).
        let mut u = 0.0f32;
        while u < 80.0 {
            let want = (-f64::from(u)).exp();
            let got = f64::from(exp_neg(u));
            assert!(
                (got / want - 1.0).abs() < 4e-7,
                "exp(-{u}) = {got}, want {want}"
            );
            u += 0.0137;
        }
        assert_eq!(exp_neg(0.0), 1.0);
        // The exponent bits from the mantissa are the cast's (the form before, 2026-12-18).
        let mut u = 0.0f32;
        while u < 100.0 {
            let x = (-u).clamp(-87.0, 0.0);
            let n = (x * LOG2E + ROUND_MAGIC) - ROUND_MAGIC;
            let r = (x - n * LN2_HI) - n * LN2_LO;
            let p = 1.0
                + r * (1.0
                    + r * (0.5
                        + r * (1.0 / 6.0
                            + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
            let cast = p * f32::from_bits(((n as i32 + 127) as u32) << 23);
            assert_eq!(exp_neg(u).to_bits(), cast.to_bits(), "exp(-{u})");
            u += 0.0071;
        }
        assert!(exp_neg(1e30) >= 0.0 && exp_neg(1e30) < 1e-37);
    }

    #[test]
    fn the_avx_exponents_are_the_portable_ones() {
        // Every remainder of the vector loops, values from 0 through huge contrasts.
        let c: Vec<f32> = (0..67)
            .map(|i| (i as f32 - 30.0) * 0.37f32.powi(i % 9 - 4))
            .collect();
        for n in [0, 1, 7, 8, 9, 31, 67] {
            let (mut a, mut b) = (vec![0.0f32; n], vec![0.0f32; n]);
            cube_sqrt(&c[..n], 1.25, &mut a);
            cube_sqrt_portable(&c[..n], 1.25, &mut b);
            assert!(
                a.iter().zip(&b).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{n}"
            );
        }
    }

    #[test]
    fn threshold_is_one_minus_one_over_e() {
        assert!((probability(1.0, 1.0, 3.5) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
        assert!((probability(-2.0, 2.0, 3.5) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
        let mut u = [0.0f32; 3];
        exponents(&[1.0, -2.0, 0.5], 1.0, 3.5, &mut u);
        assert!((u[1] - 2f32.powf(3.5)).abs() < 1e-5 && (u[2] - 0.5f32.powf(3.5)).abs() < 1e-7);
        exponents(&[1.0, -2.0, 0.5], 1.0, 3.0, &mut u);
        assert!((u[1] - 8.0).abs() < 1e-5);
    }
}
