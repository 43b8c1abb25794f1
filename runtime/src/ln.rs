//! The natural logarithm of the interpolation keys (SPEC §4 interpolates in ln L and ln D): a
//! table-driven `ln` evaluated in f64 and rounded once to f32, so it is at least as accurate as
//! `libm::logf` (which it replaces on the per-query path) without that function's division.
//!
//! `x = 2^e · m` with `m ∈ [1, 2)`; `c = 1 + j/128` is the table point nearest to `m` (the top 7
//! mantissa bits, rounded), so `ln x = e·ln 2 + ln c + ln(1 + r)` with `r = m/c − 1`,
//! `|r| ≤ 1/256`, and `ln(1 + r) = r − r²/2 + r³/3 − r⁴/4` to within `|r|⁵/5 < 1.2e-13` (absolute).
//! For `c ≥ 1.5` the table holds `ln(c/2)` and the exponent is taken as `e + 1`. Near x = 1 — the only
//! place where ln x is small — the table point is exactly 1 (`c = 1` just above, `c/2 = 1` just
//! below), so ln x is the series in an exactly computed `r` alone and its relative error stays below
//! `r⁴/5 < 1e-10`; elsewhere `|ln x| > 0.0039` and the relative error is below 3e-11. Either way the
//! f32 result is the correctly rounded one except at near-halfway cases (1 ulp).

/// Mantissa bits that index the tables (after rounding).
const TABLE_BITS: u32 = 7;
const STEPS: usize = 1 << TABLE_BITS;
/// Table points `c = 1 + j/128` for `j = 0..=128`.
const TABLE_LEN: usize = STEPS + 1;
/// Table entries from this index on (`c ≥ 1.5`) hold `ln(c/2)` (see the module doc).
const HALF_FROM: usize = STEPS / 2;

/// `1 / (1 + j/128)` in f64.
// Indices in a const block: out of range would fail the build, not panic at run time.
#[allow(clippy::indexing_slicing)]
const INV: [f64; TABLE_LEN] = {
    let mut t = [0.0; TABLE_LEN];
    let mut j = 0;
    while j < TABLE_LEN {
        t[j] = 1.0 / (1.0 + j as f64 / STEPS as f64);
        j += 1;
    }
    t
};

/// `ln(1 + j/128)`, or `ln((1 + j/128)/2)` from [`HALF_FROM`] on, in f64, from
/// `ln c = 2·atanh((c − 1)/(c + 1))` summed at compile time: with `|s| = |c − 1|/(c + 1) ≤ 1/3`, 40
/// terms of `s^(2k+1)/(2k+1)` leave a remainder below `9^-40`, so the values are exact to f64
/// rounding (and `ln 1 = 0` exactly at both ends).
#[allow(clippy::indexing_slicing)]
const LN: [f64; TABLE_LEN] = {
    let mut t = [0.0; TABLE_LEN];
    let mut j = 0;
    while j < TABLE_LEN {
        let mut c = 1.0 + j as f64 / STEPS as f64;
        if j >= HALF_FROM {
            c *= 0.5;
        }
        let s = (c - 1.0) / (c + 1.0);
        let s2 = s * s;
        let mut term = s;
        let mut sum = 0.0;
        let mut k = 0;
        while k < 40 {
            sum += term / (2 * k + 1) as f64;
            term *= s2;
            k += 1;
        }
        t[j] = 2.0 * sum;
        j += 1;
    }
    t
};

/// Natural logarithm of `x`, rounded once from f64 (see the module doc for the error). Positive
/// normal numbers take the table path; zero, subnormals, negative numbers, infinities and NaN go to
/// `libm::logf` (−∞, its value, NaN, +∞, NaN).
#[inline(always)]
pub(crate) fn ln(x: f32) -> f32 {
    let bits = x.to_bits();
    // Exponent field 1..=254: a positive normal number (the sign bit makes `bits` too large).
    let biased = bits >> 23;
    if !(1..=254).contains(&biased) {
        return libm::logf(x);
    }
    let mantissa = bits & 0x007f_ffff;
    // Nearest table point: the top TABLE_BITS mantissa bits, rounded (0..=128).
    let j = ((mantissa >> (22 - TABLE_BITS)) + 1) as usize >> 1;
    let e = biased as i32 - 127 + i32::from(j >= HALF_FROM);
    let m = f64::from(f32::from_bits(mantissa | 0x3f80_0000));
    let inv = INV.get(j).copied().unwrap_or(1.0);
    let ln_c = LN.get(j).copied().unwrap_or(0.0);
    let r = m * inv - 1.0;
    let r2 = r * r;
    // r − r²/2 + r³/3 − r⁴/4, grouped to shorten the dependency chain.
    let poly = r + r2 * (r * (1.0 / 3.0) - 0.5) - r2 * r2 * 0.25;
    (f64::from(e) * core::f64::consts::LN_2 + ln_c + poly) as f32
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    /// Against f64 `ln` rounded to f32, over every 997th f32 bit pattern of the positive normal numbers
    /// and the neighbourhood of 1 (where the result is smallest): at most 1 ulp apart (the f64
    /// evaluation rounds once, so it differs from the correctly rounded value only in near-halfway
    /// cases), and the value agrees with f64 `ln` to 1e-7 relative.
    #[test]
    fn matches_f64_ln_to_an_ulp() {
        let check = |x: f32| {
            let want = f64::from(x).ln();
            let got = ln(x);
            let ulp = (got.to_bits() as i64 - (want as f32).to_bits() as i64).abs();
            assert!(
                ulp <= 1 && (f64::from(got) - want).abs() <= 1e-7 * want.abs().max(1e-30),
                "ln({x:e}) = {got:e}, want {want:e}"
            );
        };
        let mut bits = 0x0080_0000u32;
        while bits < 0x7f80_0000 {
            check(f32::from_bits(bits));
            bits += 997;
        }
        for k in 1..100_000u32 {
            check(f32::from_bits(0x3f80_0000 + k));
            check(f32::from_bits(0x3f80_0000 - k));
        }
        check(1.0);
        assert_eq!(ln(1.0), 0.0);
    }

    /// The special values follow `libm::logf`.
    #[test]
    fn special_values() {
        assert_eq!(ln(0.0), f32::NEG_INFINITY);
        assert_eq!(ln(-0.0), f32::NEG_INFINITY);
        assert_eq!(ln(f32::INFINITY), f32::INFINITY);
        assert!(ln(-1.0).is_nan() && ln(f32::NAN).is_nan() && ln(f32::NEG_INFINITY).is_nan());
        let sub = f32::from_bits(1);
        assert_eq!(ln(sub), libm::logf(sub));
    }
}
