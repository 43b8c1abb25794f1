//! The texture-spectrum analysis of Qu & Meyer §4 (the bake's `hiding` module): the dominant
//! frequency and orientation of a faceting signal from its CSF-weighted energy spectrum
//! `E = |F|²·S(ρ, θ)²` (the transform is the `fft` module's `square_spectrum`).

use crate::csf::Csf;
use crate::fft::square_spectrum;

/// The dominant frequency and orientation of one image's faceting signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalSpectrum {
    /// Dominant frequency in cycles per degree.
    pub cycles_per_degree: f64,
    /// Orientation of the dominant frequency vector in the image, degrees in (−90, 90]
    /// (0: the signal varies along x, i.e. vertical stripes).
    pub orientation_deg: f64,
    /// `|Σ E e^{2iθ}| / Σ E` in [0, 1]: 1 for stripes of one orientation, 0 for isotropic.
    pub anisotropy: f64,
    /// The CSF-weighted energy `Σ E` (the weight of this view in the overall figure).
    pub energy: f64,
}

/// The spectrum of `signal` (`n × n`, row-major) as `(ln ρ, θ, E)` per bin but DC, with
/// `E = |F|²·S(ρ, θ)²` (Daly's CSF `S`, `ρ` in cycles per degree at `ppd`).
fn weighted_bins(signal: &[f32], n: usize, ppd: f64, csf: &Csf) -> Vec<(f64, f64, f64)> {
    let data = square_spectrum(signal, n);
    let signed = |k: usize| {
        if k > n / 2 {
            k as f64 - n as f64
        } else {
            k as f64
        }
    };
    let mut bins = Vec::with_capacity(n * n);
    for y in 0..n {
        for x in 0..n {
            let (fx, fy) = (signed(x) / n as f64, signed(y) / n as f64);
            let rho = fx.hypot(fy) * ppd;
            if rho <= 0.0 {
                continue;
            }
            let theta = fy.atan2(fx);
            let s = csf.sensitivity(rho, theta);
            let e = data[y * n + x].norm_sqr() * s * s;
            if e > 0.0 && e.is_finite() {
                bins.push((rho.ln(), theta, e));
            }
        }
    }
    bins
}

/// The CSF-weighted spectrum of `signal` (`n × n`, row-major), with `ppd` pixels per degree:
/// `E(f) = |F(f)|² · S(ρ, θ)²` with Daly's CSF `S`. The dominant frequency is the peak of `E`
/// summed in 1/8-octave rings, refined by `E`'s centroid in ln ρ within a quarter octave of it
/// (a curved surface's facets crowd towards its silhouette, which spreads their energy above
/// the frequency where the signal is strongest; a narrow band keeps the estimate on the peak);
/// the orientation is `E`'s doubled-angle mean over that band. `None` for a signal without
/// energy or a size below 4.
pub fn signal_spectrum(signal: &[f32], n: usize, ppd: f64, csf: &Csf) -> Option<SignalSpectrum> {
    if n < 4 || signal.len() != n * n {
        return None;
    }
    let bins = weighted_bins(signal, n, ppd, csf);
    let total: f64 = bins.iter().map(|b| b.2).sum();
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    let ring = std::f64::consts::LN_2 / 8.0;
    let lo = bins.iter().map(|b| b.0).fold(f64::INFINITY, f64::min);
    let mut rings: Vec<f64> = Vec::new();
    for &(l, _, e) in &bins {
        let r = ((l - lo) / ring) as usize;
        if rings.len() <= r {
            rings.resize(r + 1, 0.0);
        }
        rings[r] += e;
    }
    let peak = rings
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(r, _)| r);
    let centre = lo + (peak as f64 + 0.5) * ring;
    let half = std::f64::consts::LN_2 / 4.0;
    let (mut sl, mut se, mut c2, mut s2) = (0.0, 0.0, 0.0, 0.0);
    for &(l, t, e) in bins.iter().filter(|b| (b.0 - centre).abs() <= half) {
        sl += e * l;
        se += e;
        c2 += e * (2.0 * t).cos();
        s2 += e * (2.0 * t).sin();
    }
    Some(SignalSpectrum {
        cycles_per_degree: (sl / se).exp(),
        orientation_deg: half_angle(s2, c2),
        anisotropy: (c2.hypot(s2) / se).min(1.0),
        energy: total,
    })
}

/// The orientation in (−90°, 90°] of a doubled-angle mean `(cos 2θ, sin 2θ)` sum.
pub fn half_angle(s2: f64, c2: f64) -> f64 {
    let o = 0.5 * s2.atan2(c2).to_degrees();
    if o <= -90.0 {
        o + 180.0
    } else {
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::csf::CsfParams;

    /// Vertical stripes of an 8-pixel period: the dominant frequency is theirs, the orientation
    /// 0° (the signal varies along x), the anisotropy 1.
    #[test]
    fn stripes_give_their_frequency_and_orientation() {
        let (n, ppd) = (64, 40.0);
        let csf = Csf::new(&CsfParams {
            adaptation_luminance: 100.0,
            image_area_deg2: (n as f64 / ppd).powi(2),
            distance_m: 0.5,
            eccentricity_deg: 0.0,
        });
        let signal: Vec<f32> = (0..n * n)
            .map(|i| (std::f64::consts::TAU * (i % n) as f64 / 8.0).sin() as f32)
            .collect();
        let s = signal_spectrum(&signal, n, ppd, &csf).unwrap();
        assert!((s.cycles_per_degree - ppd / 8.0).abs() < 1e-6, "{s:?}");
        assert!(s.orientation_deg.abs() < 1e-6, "{s:?}");
        assert!((s.anisotropy - 1.0).abs() < 1e-6, "{s:?}");
        assert!(signal_spectrum(&vec![0.0; n * n], n, ppd, &csf).is_none());
        assert!(signal_spectrum(&signal[..9], 3, ppd, &csf).is_none());
    }

    #[test]
    fn half_angles_are_in_the_half_open_interval() {
        assert_eq!(half_angle(0.0, 1.0), 0.0);
        assert!((half_angle(1.0, 0.0) - 45.0).abs() < 1e-12);
        assert!((half_angle(-0.0, -1.0) - 90.0).abs() < 1e-12);
    }
}
