//! The inverse real FFT of one row (half spectrum → real signal), as realfft 3.5's
//! `ComplexToRealEven` computes it, with its pre-processing step vectorised.
//!
//! An inverse real transform of even length `N` is one complex transform of length `N / 2` of
//! a pre-processed spectrum: each pair of bins `k` and `N/2 − k` is combined with the twiddle
//! `e^{2πik/N}` (the classic packing of a real signal into a complex one of half the length;
//! e.g. Sorensen, Jones, Heideman & Burrus, "Real-valued fast Fourier transform algorithms",
//! IEEE Trans. ASSP 35(6), 1987). realfft runs that step one pair at a time; here it runs four
//! pairs per AVX register where the CPU has AVX2, each lane with realfft's operations in its
//! order (no FMA), then the same rustfft plan of length `N / 2`. The output is realfft's, bit
//! for bit (`tests::the_rows_are_realffts_bit_for_bit`). Odd lengths go to realfft itself.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner};
use rustfft::{Fft, FftPlanner};

/// An inverse real FFT of one length, planned once.
#[derive(Clone)]
pub(crate) struct RowInverse {
    kind: Kind,
}

#[derive(Clone)]
enum Kind {
    /// Even lengths: the pre-processing here, then the half-length complex plan.
    Even {
        len: usize,
        /// realfft's twiddles: `conj(e^{−2πik/N})` for k = 1 … (⌈N/4⌉ − 1).
        twiddles: Vec<Complex<f32>>,
        fft: Arc<dyn Fft<f32>>,
    },
    /// Odd lengths: realfft's own transform.
    Odd(Arc<dyn ComplexToReal<f32>>),
}

impl RowInverse {
    /// Plans the inverse transform to `len` real values (`len / 2 + 1` bins in).
    pub(crate) fn new(len: usize) -> Self {
        if !len.is_multiple_of(2) {
            return Self {
                kind: Kind::Odd(RealFftPlanner::<f32>::new().plan_fft_inverse(len)),
            };
        }
        // As realfft's `ComplexToRealEven::new` and `compute_twiddle`.
        let count = if len.is_multiple_of(4) {
            len / 4
        } else {
            len / 4 + 1
        };
        let twiddles = (1..count)
            .map(|i| {
                let angle = -2f64 * std::f64::consts::PI / len as f64 * i as f64;
                Complex::new(angle.cos() as f32, angle.sin() as f32).conj()
            })
            .collect();
        Self {
            kind: Kind::Even {
                len,
                twiddles,
                fft: FftPlanner::<f32>::new().plan_fft_inverse(len / 2),
            },
        }
    }

    /// Scratch values [`RowInverse::process`] needs.
    pub(crate) fn scratch_len(&self) -> usize {
        match &self.kind {
            Kind::Even { fft, .. } => fft.get_outofplace_scratch_len(),
            Kind::Odd(c2r) => c2r.get_scratch_len(),
        }
    }

    /// The real signal of the half spectrum `input` (`len / 2 + 1` bins, overwritten; the
    /// imaginary parts of its first and, for even lengths, last bin must be zero) into
    /// `output` (`len` values).
    pub(crate) fn process(
        &self,
        input: &mut [Complex<f32>],
        output: &mut [f32],
        scratch: &mut [Complex<f32>],
    ) -> Result<(), realfft::FftError> {
        let (len, twiddles, fft) = match &self.kind {
            Kind::Odd(c2r) => return c2r.process_with_scratch(input, output, scratch),
            Kind::Even { len, twiddles, fft } => (*len, twiddles, fft),
        };
        let n = len / 2 + 1;
        assert!(
            input.len() == n
                && output.len() == len
                && scratch.len() >= fft.get_outofplace_scratch_len(),
            "buffer sizes"
        );
        // realfft: the first bin with the last, then pairs (k, n − 1 − k) from k = 1 with
        // twiddle k − 1, as far as the shorter of the two halves and the twiddles go.
        let first = input[0];
        let last = input[n - 1];
        let (sum, diff) = (first + last, first - last);
        input[0] = Complex::new(sum.re - sum.im, diff.re - diff.im);
        let pairs = (n / 2 - 1).min(n - n / 2 - 1).min(twiddles.len());
        let mut k = 1;
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is available; the function reads and writes only `input[1..=pairs]`
            // and `input[n − 1 − pairs .. n − 1]`, which `pairs` keeps apart.
            k = unsafe { pairs_avx2(input, twiddles, pairs) };
        }
        while k <= pairs {
            let (a, b) = pair(input[k], input[n - 1 - k], twiddles[k - 1]);
            input[k] = a;
            input[n - 1 - k] = b;
            k += 1;
        }
        if !n.is_multiple_of(2) {
            let c = input[n / 2];
            input[n / 2] = (c + c).conj();
        }
        // SAFETY: `Complex<f32>` is two `f32`s (`repr(C)`), so `len` reals are `len / 2`
        // complex values, as realfft views its output.
        let out: &mut [Complex<f32>] =
            unsafe { std::slice::from_raw_parts_mut(output.as_mut_ptr().cast(), len / 2) };
        fft.process_outofplace_with_scratch(&mut input[..len / 2], out, scratch);
        Ok(())
    }
}

/// realfft's pre-processing of the bins `a` (k) and `b` (n − 1 − k) with twiddle `t`.
#[inline(always)]
fn pair(a: Complex<f32>, b: Complex<f32>, t: Complex<f32>) -> (Complex<f32>, Complex<f32>) {
    let (sum, diff) = (a + b, a - b);
    let re = sum.im * t.re + diff.re * t.im;
    let im = sum.im * t.im - diff.re * t.re;
    (
        Complex::new(sum.re - re, diff.im - im),
        Complex::new(sum.re + re, -im - diff.im),
    )
}

/// [`pair`] for pairs k = 1, 2, … four at a time while a whole group of four fits in `pairs`;
/// returns the first k not done. Lane by lane the same operations as [`pair`]:
/// `re = sum.im·t.re + diff.re·t.im` and `im = sum.im·t.im + (−(diff.re·t.re))` (adding the
/// negation is subtracting), then `(sum.re − re, diff.im − im)` and `(sum.re + re,
/// −(diff.im + im))`, which is `−im − diff.im` (IEEE rounding is symmetric).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pairs_avx2(input: &mut [Complex<f32>], twiddles: &[Complex<f32>], pairs: usize) -> usize {
    use std::arch::x86_64::*;
    let n = input.len();
    let base = input.as_mut_ptr().cast::<f32>();
    let tw = twiddles.as_ptr().cast::<f32>();
    // −0.0 in the odd (imaginary) lanes: XOR negates them.
    let odd = _mm256_setr_ps(0.0, -0.0, 0.0, -0.0, 0.0, -0.0, 0.0, -0.0);
    let mut k = 1;
    while k + 3 <= pairs {
        // Bins k … k + 3, and n − 4 − k … n − 1 − k reversed (64-bit lanes = complex values).
        let pa = base.add(2 * k);
        let pb = base.add(2 * (n - 4 - k));
        let a = _mm256_loadu_ps(pa);
        let b = _mm256_castpd_ps(_mm256_permute4x64_pd::<0b00_01_10_11>(_mm256_castps_pd(
            _mm256_loadu_ps(pb),
        )));
        let t = _mm256_loadu_ps(tw.add(2 * (k - 1)));
        let sum = _mm256_add_ps(a, b);
        let diff = _mm256_sub_ps(a, b);
        let sum_im = _mm256_movehdup_ps(sum); // (sum.im, sum.im)
        let diff_re = _mm256_moveldup_ps(diff); // (diff.re, diff.re)
        let t_swapped = _mm256_permute_ps::<0b10_11_00_01>(t); // (t.im, t.re)
                                                               // (sum.im·t.re, sum.im·t.im) + (diff.re·t.im, −(diff.re·t.re)) = (re, im)
        let o = _mm256_add_ps(
            _mm256_mul_ps(sum_im, t),
            _mm256_xor_ps(_mm256_mul_ps(diff_re, t_swapped), odd),
        );
        let p = _mm256_blend_ps::<0b1010_1010>(sum, diff); // (sum.re, diff.im)
        let new_a = _mm256_sub_ps(p, o);
        let new_b = _mm256_xor_ps(_mm256_add_ps(p, o), odd);
        _mm256_storeu_ps(pa, new_a);
        _mm256_storeu_ps(
            pb,
            _mm256_castpd_ps(_mm256_permute4x64_pd::<0b00_01_10_11>(_mm256_castps_pd(
                new_b,
            ))),
        );
        k += 4;
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::unit_values;

    /// Every even and odd length from 1 to 40 and the bake's sizes: realfft's output, bit for
    /// bit, on random spectra (zero imaginary DC and Nyquist, as the inverse hands them over).
    #[test]
    fn the_rows_are_realffts_bit_for_bit() {
        let lengths: Vec<usize> = (1..=40)
            .chain([96, 360, 720, 750, 1080, 1152, 1215, 1280])
            .collect();
        for len in lengths {
            let ours = RowInverse::new(len);
            let theirs = RealFftPlanner::<f32>::new().plan_fft_inverse(len);
            let n = len / 2 + 1;
            for seed in 0..3 {
                let mut spectrum: Vec<Complex<f32>> = unit_values(seed * 1000 + len as u64, 2 * n)
                    .chunks_exact(2)
                    .map(|v| Complex::new(v[0] * 2.0 - 1.0, v[1] * 2.0 - 1.0))
                    .collect();
                spectrum[0].im = 0.0;
                if len % 2 == 0 {
                    spectrum[n - 1].im = 0.0;
                }
                let (mut a_in, mut b_in) = (spectrum.clone(), spectrum);
                let (mut a, mut b) = (vec![0.0f32; len], vec![0.0f32; len]);
                let mut scratch =
                    vec![Complex::new(0.0, 0.0); ours.scratch_len().max(theirs.get_scratch_len())];
                ours.process(&mut a_in, &mut a, &mut scratch).unwrap();
                theirs
                    .process_with_scratch(&mut b_in, &mut b, &mut scratch)
                    .unwrap();
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "length {len}");
            }
        }
    }
}
