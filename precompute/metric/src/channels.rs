//! Channel decomposition for masking that is selective in frequency and orientation (opt-in,
//! `MetricSettings::masking_channels`): a bank of complex log-Gabor filters (Field 1987,
//! "Relations between the statistics of natural images and the response properties of cortical
//! cells"), [`BANDS`] octave bands × [`ORIENTATIONS`] orientations, in the role of Daly 1993's
//! cortex transform. Masking acts within each channel and the channels meet by probability
//! summation (Watson 1987, "Efficiency of a model human image code"; Qu & Meyer eq. 3):
//!
//! * channel `k` of the CSF-filtered faceting signal: `t_k = IFFT(W_k · S · FFT(C))`, the even
//!   (real) part, so that `Σ_k t_k` is SPEC §2.5's `c` (the bank is a partition of unity);
//! * the masker's *envelope* in the channel: `m_k = |IFFT(W_k · S · (1 + sgn) · FFT(C_ref))|`,
//!   the magnitude of the analytic (one-sided) response: a periodic masker has no zero crossings
//!   in it, unlike the pointwise `|c_m|` of SPEC §2.7;
//! * the exponent `u = Σ_k (|t_k| / (α · max(1, m_k)^0.7))^β` (SPEC §2.7's threshold elevation in
//!   each channel, §2.8's psychometric function, summed over channels), then §2.9's pooling.
//!
//! `W_k(ρ, θ) = R_b(ρ) · A_o(θ)`: `R_b` a Gaussian in log₂ ρ around [`BAND_CENTRES_CPD`] with σ =
//! [`BAND_SIGMA_OCTAVES`], `A_o` a Gaussian in θ (mod 180°) around `o · 30°` with σ =
//! [`ORIENTATION_SIGMA_DEG`], each normalised to sum to 1 over its set, so `Σ_k W_k = 1` at
//! every frequency. A frequency below the lowest centre (or above the highest) falls into the
//! lowest (highest) band; DC is all in band 0, split evenly over the orientations.
//!
//! Cost: `2·BANDS·ORIENTATIONS` inverse transforms per reference and cell for the masker
//! envelopes (kept as per-channel factors, `BANDS·ORIENTATIONS` maps of the window), and
//! `BANDS·ORIENTATIONS` per LOD and cell for the signal, against one for SPEC §2.7's single
//! channel. `docs/metric.md` ("Masking by texture") gives the measured figures.

use std::ops::Range;

use realfft::num_complex::Complex;

use super::MetricError;
use crate::fft::{check_dims, Spectrum, Workspace};
use crate::filter::CsfFilter;

/// Radial bands, one octave apart.
pub const BANDS: usize = 6;
/// Orientations, `180° / ORIENTATIONS` apart.
pub const ORIENTATIONS: usize = 6;
/// Channels of the bank.
pub const CHANNELS: usize = BANDS * ORIENTATIONS;
/// Band centres in cycles per degree: 0.5 … 16, one octave apart, across the CSF's pass band
/// (its peak is at 2–6 cycles/degree for the SPEC's viewing conditions).
pub const BAND_CENTRES_CPD: [f64; BANDS] = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0];
/// σ of each band's Gaussian in log₂ frequency (half-amplitude full bandwidth 1.2 octaves,
/// the cortex transform's about 1 octave).
pub const BAND_SIGMA_OCTAVES: f64 = 0.5;
/// σ of each orientation's Gaussian in degrees (half-amplitude full bandwidth 35°; cortical
/// orientation bandwidths are 30–45°).
pub const ORIENTATION_SIGMA_DEG: f64 = 15.0;

/// The bank's weights on one plan's half spectrum for one viewing (pixels per degree): built
/// once per cell, shared by every reference and LOD of that cell.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelBank {
    dims: (usize, usize, usize, usize),
    /// `R_b` per bin, band-major (`BANDS` × bins).
    radial: Vec<f32>,
    /// `A_o` per bin, orientation-major.
    angular: Vec<f32>,
    /// `sgn cos(θ − θ_o)` per bin, orientation-major: which half plane is the analytic side.
    side: Vec<i8>,
}

/// Softmax of `−d_i² / (2σ²)`: weights that sum to 1 and follow Gaussians of the distances.
fn partition<const N: usize>(d: [f64; N], sigma: f64) -> [f64; N] {
    let e = d.map(|d| -d * d / (2.0 * sigma * sigma));
    let top = e.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let w = e.map(|e| (e - top).exp());
    let sum: f64 = w.iter().sum();
    w.map(|w| w / sum)
}

impl ChannelBank {
    /// The bank on `filter`'s grid at its pixels per degree.
    pub fn new(filter: &CsfFilter) -> Self {
        let dims = filter.plan().dims();
        let (_, _, pw, ph) = dims;
        let hw = pw / 2 + 1;
        let bins = hw * ph;
        let ppd = filter.pixels_per_degree();
        let mut radial = vec![0.0f32; BANDS * bins];
        let mut angular = vec![0.0f32; ORIENTATIONS * bins];
        let mut side = vec![0i8; ORIENTATIONS * bins];
        let step = std::f64::consts::PI / ORIENTATIONS as f64;
        let sigma_theta = ORIENTATION_SIGMA_DEG.to_radians();
        for kx in 0..hw {
            let fx = kx as f64 / pw as f64;
            for ky in 0..ph {
                let fy = if ky > ph / 2 {
                    ky as f64 - ph as f64
                } else {
                    ky as f64
                } / ph as f64;
                let i = kx * ph + ky;
                let rho = ppd * fx.hypot(fy);
                if rho == 0.0 {
                    radial[i] = 1.0; // DC: band 0
                    for o in 0..ORIENTATIONS {
                        angular[o * bins + i] = 1.0 / ORIENTATIONS as f32;
                    }
                    continue;
                }
                let r = partition(
                    BAND_CENTRES_CPD.map(|c| (rho / c).log2()),
                    BAND_SIGMA_OCTAVES,
                );
                for (b, r) in r.iter().enumerate() {
                    radial[b * bins + i] = *r as f32;
                }
                let theta = fy.atan2(fx);
                let d = std::array::from_fn::<f64, ORIENTATIONS, _>(|o| {
                    // Distance on the 180° circle of orientations.
                    let t = (theta - o as f64 * step).rem_euclid(std::f64::consts::PI);
                    t.min(std::f64::consts::PI - t)
                });
                let a = partition(d, sigma_theta);
                for (o, a) in a.iter().enumerate() {
                    angular[o * bins + i] = *a as f32;
                    let c = (theta - o as f64 * step).cos();
                    // |c| < 1e-9: the boundary bin (θ ⊥ θ_o), where A_o is ~e^−18 anyway.
                    side[o * bins + i] = if c > 1e-9 {
                        1
                    } else if c < -1e-9 {
                        -1
                    } else {
                        0
                    };
                }
            }
        }
        Self {
            dims,
            radial,
            angular,
            side,
        }
    }

    /// `W_k` at bin `(kx, ky)` of the half spectrum (`kx ≤ PW/2`), channel `k = b·ORIENTATIONS + o`.
    pub fn weight(&self, k: usize, kx: usize, ky: usize) -> f32 {
        let (_, _, pw, ph) = self.dims;
        let bins = (pw / 2 + 1) * ph;
        let i = kx * ph + ky;
        let (b, o) = (k / ORIENTATIONS, k % ORIENTATIONS);
        self.radial[b * bins + i] * self.angular[o * bins + i]
    }

    /// Channel `k`'s CSF-filtered response to `spectrum`, cropped, row by row: `per_row` is
    /// called on each as [`CsfFilter`]'s own filtering does (nothing is left in `ws.c`): the even part, or with
    /// `odd` its quadrature partner (the Hilbert transform across the channel's orientation),
    /// so that `hypot(even, odd)` is the analytic response's magnitude.
    pub(crate) fn response(
        &self,
        filter: &CsfFilter,
        spectrum: &Spectrum,
        k: usize,
        odd: bool,
        ws: &mut Workspace,
        per_row: impl FnMut(usize, &mut [f32], &mut [f32]),
    ) -> Result<(), MetricError> {
        let dims = filter.plan().dims();
        check_dims("channel bank", dims, self.dims)?;
        check_dims("spectrum", dims, spectrum.dims)?;
        check_dims("workspace", dims, ws.dims)?;
        let bins = spectrum.data().len();
        let (b, o) = (k / ORIENTATIONS, k % ORIENTATIONS);
        let radial = &self.radial[b * bins..(b + 1) * bins];
        let angular = &self.angular[o * bins..(o + 1) * bins];
        let side = &self.side[o * bins..(o + 1) * bins];
        let data = spectrum.data();
        let mut buf = Vec::new();
        let fill = |r: Range<usize>, out: &mut [Complex<f32>]| {
            let weights = filter.block_weights(r.clone(), &mut buf);
            let gains = weights
                .iter()
                .zip(&radial[r.clone()])
                .zip(&angular[r.clone()]);
            let bins_in = out.iter_mut().zip(&data[r.clone()]).zip(gains);
            if odd {
                // −i · sgn · W · S · F: Hermitian again (sgn flips with the frequency's sign),
                // so the inverse transform is real.
                for (((o, s), ((&g, &r), &a)), &sd) in bins_in.zip(&side[r]) {
                    let w = g * r * a * f32::from(sd);
                    *o = Complex::new(s.im * w, -s.re * w);
                }
            } else {
                for ((o, s), ((&g, &r), &a)) in bins_in {
                    let w = g * r * a;
                    *o = Complex::new(s.re * w, s.im * w);
                }
            }
        };
        filter
            .plan()
            .inverse_blocks(ws, fill, false, per_row, |_| false)
            .map(|_| ())
    }

    /// The masker's envelope `m_k` in every channel, `CHANNELS` maps of the image, channel-major
    /// (allocates them; once per reference and cell).
    pub fn envelopes(
        &self,
        filter: &CsfFilter,
        spectrum: &Spectrum,
        ws: &mut Workspace,
    ) -> Result<Vec<f32>, MetricError> {
        let (w, h) = (filter.plan().width(), filter.plan().height());
        let n = w * h;
        let mut out = vec![0.0f32; CHANNELS * n];
        for (k, m) in out.chunks_exact_mut(n).enumerate() {
            self.response(filter, spectrum, k, false, ws, |j, c, _| {
                m[j * w..(j + 1) * w].copy_from_slice(c);
            })?;
            self.response(filter, spectrum, k, true, ws, |j, c, _| {
                for (m, &q) in m[j * w..(j + 1) * w].iter_mut().zip(c.iter()) {
                    *m = m.hypot(q);
                }
            })?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fft::SignalPlan;
    use crate::image::Image;
    use crate::Viewing;

    fn setup(n: usize) -> (CsfFilter, ChannelBank, Workspace) {
        let v = Viewing::new(0.6, 100.0);
        let plan = SignalPlan::for_viewings(n, n, [&v]).unwrap();
        let filter = CsfFilter::new(&plan, &v).unwrap();
        let bank = ChannelBank::new(&filter);
        let ws = plan.workspace();
        (filter, bank, ws)
    }

    #[test]
    fn the_bank_is_a_partition_of_unity() {
        let (filter, bank, _) = setup(48);
        let (_, _, pw, ph) = filter.plan().dims();
        for kx in 0..=pw / 2 {
            for ky in 0..ph {
                let s: f32 = (0..CHANNELS).map(|k| bank.weight(k, kx, ky)).sum();
                // f32 products of weights that sum to 1 in f64: a few ulp.
                assert!((s - 1.0).abs() < 1e-5, "({kx}, {ky}): {s}");
            }
        }
    }

    #[test]
    fn the_even_channels_sum_to_the_csf_filtered_signal() {
        let n = 40;
        let (filter, bank, mut ws) = setup(n);
        // A seeded pseudo-random image (an LCG), so every channel has energy.
        let mut x = 12345u32;
        let data: Vec<f32> = (0..n * n)
            .map(|_| {
                x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (x >> 8) as f32 / (1u32 << 24) as f32 - 0.5
            })
            .collect();
        let img = Image::from_vec(n, n, data).unwrap();
        let spectrum = filter.plan().forward(&img, &mut ws).unwrap();
        let whole = filter.filter(&spectrum, &mut ws).unwrap().to_vec();
        let mut sum = vec![0.0f32; n * n];
        for k in 0..CHANNELS {
            bank.response(&filter, &spectrum, k, false, &mut ws, |j, c, _| {
                for (s, &c) in sum[j * n..(j + 1) * n].iter_mut().zip(c.iter()) {
                    *s += c;
                }
            })
            .unwrap();
        }
        let scale = whole.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        for (a, b) in sum.iter().zip(&whole) {
            // 36 f32 inverse transforms summed: round-off of ~1e-5 of the largest value.
            assert!((a - b).abs() <= 1e-4 * scale, "{a} vs {b}");
        }
    }

    #[test]
    fn a_grating_lands_in_its_channel_with_a_flat_envelope() {
        // A vertical grating (frequency vector along x) at 4 cycles/degree: the band-3,
        // orientation-0 channel carries it, and its envelope is flat across the grating's
        // zero crossings (within the window's middle, away from the edges).
        let n = 96;
        let (filter, bank, mut ws) = setup(n);
        let ppd = filter.pixels_per_degree();
        let f = 4.0 / ppd; // cycles per pixel
        let data: Vec<f32> = (0..n * n)
            .map(|i| (std::f64::consts::TAU * f * (i % n) as f64).sin() as f32)
            .collect();
        let img = Image::from_vec(n, n, data).unwrap();
        let spectrum = filter.plan().forward(&img, &mut ws).unwrap();
        let env = bank.envelopes(&filter, &spectrum, &mut ws).unwrap();
        let energy: Vec<f64> = env
            .chunks_exact(n * n)
            .map(|m| m.iter().map(|&v| f64::from(v).powi(2)).sum())
            .collect();
        let best = (0..CHANNELS)
            .max_by(|&a, &b| energy[a].total_cmp(&energy[b]))
            .unwrap();
        assert_eq!(best, 3 * ORIENTATIONS, "energies {energy:?}");
        let m = &env[best * n * n..(best + 1) * n * n];
        let row = &m[(n / 2) * n + n / 4..(n / 2) * n + 3 * n / 4];
        let (lo, hi) = row
            .iter()
            .fold((f32::INFINITY, 0.0f32), |(l, h), &v| (l.min(v), h.max(v)));
        // The even response alone goes through zero twice a period; the envelope varies by
        // the bank's leakage only.
        assert!(lo > 0.8 * hi, "envelope {lo} … {hi}");
    }
}
