//! Daly's contrast sensitivity function (Daly 1993, "The visible differences predictor";
//! Qu & Meyer §3.2; SPEC §2.4), `S(ρ, θ, L_a, i², d, e)`.
//!
//! The paper's transcription of `S1` reads `(3.23(ρ²i²)^(−0.3) + 1)^(−0.2)`: it drops Daly's
//! exponent 5 on the first term. Daly's original, used here, is
//! `((3.23·(ρ²·i²)^(−0.3))^5 + 1)^(−1/5)`, a smooth minimum of 1 and the low-frequency rise.

use serde::{Deserialize, Serialize};

/// `P = 250`, the peak sensitivity scale (Daly 1993, eq. for S; SPEC §2.4).
pub const PEAK: f64 = 250.0;
/// `ε = 0.9` (Daly 1993, S1; SPEC §2.4).
pub const EPSILON: f64 = 0.9;
/// Oblique-effect strength `ob = 0.78` (Daly 1993, r_θ; SPEC §2.4).
pub const OBLIQUE: f64 = 0.78;
/// Eccentricity factor `k = 0.24` (Daly 1993, r_e; SPEC §2.4).
pub const ECCENTRICITY_K: f64 = 0.24;
/// Above `B_l·ε·ρ > 50` the sensitivity is set to 0 (SPEC §2.4; avoids overflow of `e^{Bερ}`).
pub const CUTOFF: f64 = 50.0;

/// The parameters of Daly's CSF other than frequency and orientation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CsfParams {
    /// Adaptation luminance `L_a` in cd/m².
    pub adaptation_luminance: f64,
    /// Image area `i²` in square degrees (SPEC §2.4: `(N/ppd)²`).
    pub image_area_deg2: f64,
    /// Observer (accommodation) distance `d` in metres.
    pub distance_m: f64,
    /// Eccentricity `e` in degrees.
    pub eccentricity_deg: f64,
}

/// Frequency-independent factors of `S`, computed once per parameter set.
#[derive(Clone, Copy, Debug)]
pub struct Csf {
    a_l: f64,
    b_l_eps: f64,
    i2: f64,
    r_ae: f64,
}

impl Csf {
    /// Precomputes `A_l`, `B_l·ε`, `r_a·r_e`.
    pub fn new(p: &CsfParams) -> Self {
        let la = p.adaptation_luminance;
        let a_l = 0.801 * (1.0 + 0.7 / la).powf(-0.2); // Daly 1993: A_l
        let b_l = 0.3 * (1.0 + 100.0 / la).powf(0.15); // Daly 1993: B_l
        let r_a = 0.856 * p.distance_m.powf(0.14); // Daly 1993: r_a (accommodation)
        let r_e = 1.0 / (1.0 + ECCENTRICITY_K * p.eccentricity_deg); // Daly 1993: r_e
        Self {
            a_l,
            b_l_eps: b_l * EPSILON,
            i2: p.image_area_deg2,
            r_ae: r_a * r_e,
        }
    }

    /// `S1(ρ)` (Daly 1993, with the exponent 5; SPEC §2.4); 0 at ρ ≤ 0 and beyond the cutoff.
    #[inline]
    pub fn s1(&self, rho: f64) -> f64 {
        self.s1_with(rho, self.low_power(rho))
    }

    /// `((3.23·(ρ²·i²)^(−0.3))^5 + 1)^(−1/5)`, the factor of `S1` that does not depend on the
    /// luminance (only on ρ and `i²`); 0 at ρ ≤ 0.
    #[inline]
    fn low_power(&self, rho: f64) -> f64 {
        if rho <= 0.0 {
            return 0.0;
        }
        let low = (3.23 * (rho * rho * self.i2).powf(-0.3)).powi(5); // Daly 1993: (3.23(ρ²i²)^-0.3)^5
        (low + 1.0).powf(-0.2)
    }

    /// [`Csf::s1`] with its [`Csf::low_power`] given.
    #[inline]
    fn s1_with(&self, rho: f64, low_power: f64) -> f64 {
        let be = self.b_l_eps * rho;
        if rho <= 0.0 || be > CUTOFF {
            return 0.0; // SPEC §2.4: S = 0 at DC and where B_l·ε·ρ > 50
        }
        low_power * self.a_l * EPSILON * rho * (-be).exp() * (1.0 + 0.06 * be.exp()).sqrt()
    }

    /// `S(ρ, θ)` with `cos 4θ` given directly (so callers on an FFT grid need no `atan2`).
    #[inline]
    pub fn sensitivity_cos4(&self, rho: f64, cos4theta: f64) -> f64 {
        self.sensitivity_of(&self.powers(rho, cos4theta))
    }

    /// The two frequencies [`Csf::sensitivity_cos4`] evaluates `S1` at and their factors
    /// `((3.23·(ρ²·i²)^(−0.3))^5 + 1)^(−1/5)`: the same for every CSF with this one's `i²` and `r_a·r_e` (any
    /// luminance), so filters that differ only in luminance can share them.
    #[inline]
    pub(crate) fn powers(&self, rho: f64, cos4theta: f64) -> Powers {
        let r_theta = (1.0 - OBLIQUE) / 2.0 * cos4theta + (1.0 + OBLIQUE) / 2.0; // Daly 1993: r_θ
        let rho_a = rho / (self.r_ae * r_theta);
        Powers {
            rho_a,
            low_a: self.low_power(rho_a),
            rho,
            low: self.low_power(rho),
        }
    }

    /// `S` from [`Csf::powers`] (of this CSF, or one with the same `i²` and `r_a·r_e`).
    #[inline]
    pub(crate) fn sensitivity_of(&self, p: &Powers) -> f64 {
        PEAK * self
            .s1_with(p.rho_a, p.low_a)
            .min(self.s1_with(p.rho, p.low)) // Daly 1993: S = P·min(..)
    }

    /// Whether [`Csf::powers`] of this CSF and of `other` are the same numbers.
    pub(crate) fn shares_powers_with(&self, other: &Csf) -> bool {
        self.i2.to_bits() == other.i2.to_bits() && self.r_ae.to_bits() == other.r_ae.to_bits()
    }
}

/// [`Csf::powers`]: `S1`'s two frequencies (`ρ/(r_a·r_e·r_θ)` and `ρ`) and their
/// luminance-independent factors.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Powers {
    rho_a: f64,
    low_a: f64,
    rho: f64,
    low: f64,
}

impl Csf {
    /// `S(ρ, θ)`: ρ in cycles/degree, θ in radians.
    #[inline]
    pub fn sensitivity(&self, rho: f64, theta: f64) -> f64 {
        self.sensitivity_cos4(rho, (4.0 * theta).cos())
    }
}

/// `S(ρ, θ, L_a, i², d, e)` in one call (ρ in cycles/degree, θ in radians).
#[cfg(test)]
pub(crate) fn sensitivity(rho: f64, theta: f64, params: &CsfParams) -> f64 {
    Csf::new(params).sensitivity(rho, theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(la: f64) -> CsfParams {
        CsfParams {
            adaptation_luminance: la,
            image_area_deg2: 1.0,
            distance_m: 0.5,
            eccentricity_deg: 0.0,
        }
    }

    /// Independent straight transcription of SPEC §2.4 (no shared helpers, θ via cos directly).
    fn spec_s(rho: f64, theta: f64, la: f64, i2: f64, d: f64, e: f64) -> f64 {
        let s1 = |r: f64| {
            let al = 0.801 * (1.0 + 0.7 / la).powf(-0.2);
            let bl = 0.3 * (1.0 + 100.0 / la).powf(0.15);
            ((3.23 * (r * r * i2).powf(-0.3)).powf(5.0) + 1.0).powf(-1.0 / 5.0)
                * al
                * 0.9
                * r
                * (-bl * 0.9 * r).exp()
                * (1.0 + 0.06 * (bl * 0.9 * r).exp()).sqrt()
        };
        let ra = 0.856 * d.powf(0.14);
        let re = 1.0 / (1.0 + 0.24 * e);
        let rt = 0.11 * (4.0 * theta).cos() + 0.89;
        250.0 * s1(rho / (ra * re * rt)).min(s1(rho))
    }

    #[test]
    fn spot_values() {
        // Values from the issue, computed independently; 1e-4 relative as the issue asks.
        let q = std::f64::consts::FRAC_PI_4;
        for (rho, theta, want) in [
            (1.0, 0.0, 42.0828),
            (4.5, 0.0, 157.288),
            (20.0, 0.0, 18.7821),
            (20.0, q, 7.5800),
        ] {
            let got = sensitivity(rho, theta, &p(50.0));
            assert!(
                (got / want - 1.0).abs() < 1e-4,
                "S({rho},{theta}) = {got}, want {want}"
            );
            let spec = spec_s(rho, theta, 50.0, 1.0, 0.5, 0.0);
            assert!((got / spec - 1.0).abs() < 1e-12);
        }
        // Another parameter set against the transcription.
        let pp = CsfParams {
            adaptation_luminance: 3.0,
            image_area_deg2: 30.0,
            distance_m: 2.0,
            eccentricity_deg: 4.0,
        };
        for rho in [0.3, 2.0, 7.0, 15.0, 40.0] {
            let got = sensitivity(rho, 0.3, &pp);
            let want = spec_s(rho, 0.3, 3.0, 30.0, 2.0, 4.0);
            assert!((got / want - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn dc_cutoff_luminance_and_oblique_effect() {
        let c = Csf::new(&p(50.0));
        assert_eq!(c.sensitivity(0.0, 0.0), 0.0);
        assert_eq!(c.sensitivity(1e4, 0.0), 0.0); // beyond B_l·ε·ρ > 50
        for rho in [0.5, 2.0, 4.5, 10.0, 30.0] {
            let mut last = 0.0;
            for la in [0.1, 1.0, 10.0, 100.0, 1000.0] {
                let s = sensitivity(rho, 0.0, &p(la));
                assert!(s > last, "S must rise with L_a at {rho} cpd");
                last = s;
            }
            // Oblique effect: less sensitive at 45° than at 0° and 90°, above a few cpd.
            if rho >= 4.5 {
                assert!(c.sensitivity(rho, std::f64::consts::FRAC_PI_4) < c.sensitivity(rho, 0.0));
                let s90 = c.sensitivity(rho, std::f64::consts::FRAC_PI_2);
                assert!((s90 / c.sensitivity(rho, 0.0) - 1.0).abs() < 1e-12);
            }
        }
    }
}
