use super::*;
use crate::csf::CsfParams;
use crate::filter::CsfFilter;

/// Naive O(N⁴) f64 DFT filtering of the zero-padded image with the filter's own weights
/// taken from an independent CSF evaluation per bin (atan2 for θ, signed frequencies).
fn naive_filter(img: &Image, plan: &SignalPlan, viewing: &Viewing) -> Vec<f64> {
    let (w, h, pw, ph) = plan.dims();
    let (ox, oy) = (plan.inner.offset_x, plan.inner.offset_y);
    let ppd = viewing.pixels_per_degree();
    let params = CsfParams {
        adaptation_luminance: viewing.adaptation_luminance,
        image_area_deg2: (w as f64 / ppd) * (h as f64 / ppd),
        distance_m: viewing.observer_distance_m,
        eccentricity_deg: viewing.eccentricity_deg,
    };
    let tau = std::f64::consts::TAU;
    let mut spec = vec![(0.0f64, 0.0f64); pw * ph];
    for ky in 0..ph {
        for kx in 0..pw {
            let (mut re, mut im) = (0.0, 0.0);
            for y in 0..h {
                for x in 0..w {
                    let v = f64::from(img.data()[y * w + x]);
                    let ph_ = -tau
                        * ((kx * (x + ox)) as f64 / pw as f64 + (ky * (y + oy)) as f64 / ph as f64);
                    re += v * ph_.cos();
                    im += v * ph_.sin();
                }
            }
            let sf = |k: usize, m: usize| {
                if k <= m / 2 {
                    k as f64 / m as f64
                } else {
                    (k as f64 - m as f64) / m as f64
                }
            };
            let (fx, fy) = (sf(kx, pw), sf(ky, ph));
            let s =
                crate::csf::sensitivity(ppd * (fx * fx + fy * fy).sqrt(), fy.atan2(fx), &params);
            spec[ky * pw + kx] = (re * s, im * s);
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for ky in 0..ph {
                for kx in 0..pw {
                    let (re, im) = spec[ky * pw + kx];
                    let a = tau
                        * ((kx * (x + ox)) as f64 / pw as f64 + (ky * (y + oy)) as f64 / ph as f64);
                    acc += re * a.cos() - im * a.sin();
                }
            }
            out[y * w + x] = acc / (pw * ph) as f64;
        }
    }
    out
}

#[test]
fn fft_filter_matches_naive_dft() {
    // Viewing from 0.15 m: ppd ≈ 9.5, so a 3-pixel pad suffices and the DFT stays small.
    // Sizes pick even and odd padded sizes (14+2·5 → 24, 11+2·5 → 21 → 24/25…).
    let viewing = Viewing::new(0.15, 40.0);
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    for (w, h) in [(14, 11), (9, 13)] {
        let data = (0..w * h)
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 40) as f32 / (1u64 << 24) as f32 - 0.5
            })
            .collect();
        let img = Image::from_vec(w, h, data).unwrap();
        let plan = SignalPlan::for_viewings(w, h, [&viewing]).unwrap();
        let mut ws = plan.workspace();
        let spec = plan.forward(&img, &mut ws).unwrap();
        let filt = CsfFilter::new(&plan, &viewing).unwrap();
        let got = filt.filter(&spec, &mut ws).unwrap().to_vec();
        let want = naive_filter(&img, &plan, &viewing);
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = got
            .iter()
            .zip(&want)
            .fold(0.0f64, |m, (&g, &n)| m.max((f64::from(g) - n).abs()));
        // 1e-6 relative to the largest |c|: f32 FFT round-off is ~1e-7 at these sizes.
        assert!(
            err <= 1e-6 * scale,
            "{w}×{h} (padded {:?}): err {err}, scale {scale}",
            (plan.padded_width(), plan.padded_height())
        );
    }
}

#[test]
fn mismatched_sizes_are_errors() {
    let v = Viewing::new(0.15, 40.0);
    let a = SignalPlan::for_viewings(10, 10, [&v]).unwrap();
    let b = SignalPlan::for_viewings(12, 10, [&v]).unwrap();
    let mut wa = a.workspace();
    let sa = a.forward(&Image::filled(10, 10, 0.1), &mut wa).unwrap();
    let fb = CsfFilter::new(&b, &v).unwrap();
    assert!(fb.filter(&sa, &mut wa).is_err());
    assert!(a.forward(&Image::filled(12, 10, 0.1), &mut wa).is_err());
    // Too little padding for a farther observer.
    assert!(CsfFilter::new(&a, &Viewing::new(3.0, 40.0)).is_err());
}
