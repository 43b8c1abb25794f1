//! CSF filtering in the frequency domain (SPEC §2.5–2.6; Daly 1993's VDP filtering stage):
//! `c = IFFT(S · FFT(C))` with `C` zero-padded by at least `ceil(ppd/2)` pixels (half a degree)
//! on every side to a 2-3-5-smooth size, and cropped back. `c` is in threshold units.
//!
//! [`CsfFilter`]: the CSF weights `S(ρ, θ)/(PW·PH)` on a [`SignalPlan`]'s grid for one viewing
//! condition (the inverse FFT's `1/(PW·PH)` is folded in); `Send + Sync`, shareable across
//! threads. The FFTs are [`crate::fft`]'s; the rest of a cell is [`crate::cell`]'s.
//!
//! Bin → frequency (SPEC §2.5): bin `k` of an `M`-point axis is `k/M` cycles/pixel for
//! `k ≤ M/2` and `(k − M)/M` above; `ρ = ppd·√(fx² + fy²)` cycles/degree, `θ = atan2(fy, fx)`
//! (`cos 4θ = 1 − 8 fx² fy² / (fx² + fy²)²`).

use std::ops::Range;

use rayon::prelude::*;
use realfft::num_complex::Complex;

use crate::csf::{Csf, CsfParams};
use crate::fft::size::min_padding;
use crate::fft::{check_dims, SignalPlan, Spectrum, Workspace};
use crate::viewing::Viewing;
use crate::MetricError;

/// Daly's CSF on one plan's frequency grid for one viewing condition (SPEC §2.4–2.6).
///
/// [`CsfFilter::new`] stores the weights (`4·(PW/2 + 1)·PH` bytes); [`CsfFilter::unstored`]
/// evaluates them column by column as each filtering needs them (the same `f32`s, so the same
/// results bit for bit, at the cost of one CSF evaluation per bin per filtering): for windows
/// too large to hold one filter per cell.
#[derive(Clone)]
pub struct CsfFilter {
    plan: SignalPlan,
    viewing: Viewing,
    ppd: f64,
    image_area_deg2: f64,
    csf: Csf,
    /// Empty for an unstored filter.
    pub(crate) weights: Vec<f32>,
}

impl std::fmt::Debug for CsfFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsfFilter")
            .field("plan", &self.plan)
            .field("viewing", &self.viewing)
            .field("ppd", &self.ppd)
            .field("image_area_deg2", &self.image_area_deg2)
            .finish()
    }
}

impl CsfFilter {
    /// The CSF weights for `viewing` on `plan`'s grid; `i² = (W/ppd)·(H/ppd)` from the
    /// unpadded image size (SPEC §2.4). Errors if the padding is below `ceil(ppd/2)`.
    pub fn new(plan: &SignalPlan, viewing: &Viewing) -> Result<Self, MetricError> {
        let mut f = Self::unstored(plan, viewing)?;
        let (_, _, pw, ph) = plan.dims();
        let mut weights = vec![0.0f32; (pw / 2 + 1) * ph];
        for (kx, col) in weights.chunks_exact_mut(ph).enumerate() {
            f.column(kx, col);
        }
        f.weights = weights;
        Ok(f)
    }

    /// Stored filters ([`CsfFilter::new`]) for `viewings`, which must share the CSF's powers
    /// ([`Csf::shares_powers_with`]: the same observer distance and eccentricity, any
    /// luminance): each bin's frequencies and luminance-independent powers are evaluated once
    /// for all of them ([`Csf::powers`], the same numbers each filter's own evaluation gives,
    /// so the same weights bit for bit), in parallel over columns. `None` when they do not
    /// share them.
    pub(crate) fn new_sharing(
        plan: &SignalPlan,
        viewings: &[Viewing],
    ) -> Result<Option<Vec<Self>>, MetricError> {
        let mut filters = viewings
            .iter()
            .map(|v| Self::unstored(plan, v))
            .collect::<Result<Vec<_>, _>>()?;
        let Some(first) = filters.first() else {
            return Ok(Some(filters));
        };
        if !filters
            .iter()
            .all(|f| f.ppd.to_bits() == first.ppd.to_bits() && f.csf.shares_powers_with(&first.csf))
        {
            return Ok(None);
        }
        let (_, _, pw, ph) = plan.dims();
        let mut weights = vec![vec![0.0f32; (pw / 2 + 1) * ph]; filters.len()];
        // Column kx of every filter, as one task.
        let mut columns: Vec<Vec<&mut [f32]>> = (0..=pw / 2).map(|_| Vec::new()).collect();
        for w in weights.iter_mut() {
            for (kx, col) in w.chunks_exact_mut(ph).enumerate() {
                columns[kx].push(col);
            }
        }
        let filters_ref = &filters;
        columns
            .par_iter_mut()
            .enumerate()
            .for_each(|(kx, cols)| Self::columns_sharing(filters_ref, kx, cols));
        for (f, w) in filters.iter_mut().zip(weights) {
            f.weights = w;
        }
        Ok(Some(filters))
    }

    /// [`CsfFilter::column`] `kx` of each of `filters` (sharing their powers) into `cols`.
    fn columns_sharing(filters: &[Self], kx: usize, cols: &mut [&mut [f32]]) {
        let Some(first) = filters.first() else {
            return;
        };
        let ph = first.plan.dims().3;
        first.each_bin(kx, |ky, rho, cos4| {
            let powers = first.csf.powers(rho, cos4);
            for (f, col) in filters.iter().zip(cols.iter_mut()) {
                let s = f.weight(f.csf.sensitivity_of(&powers));
                col[ky] = s;
                col[(ph - ky) % ph] = s; // S(fx, −fy) = S(fx, fy)
            }
        });
    }

    /// [`CsfFilter::new`] without the stored weights: each filtering evaluates them per column
    /// of bins ([`CsfFilter::is_stored`] false). Bit-identical results, no `4·S` bytes held.
    pub fn unstored(plan: &SignalPlan, viewing: &Viewing) -> Result<Self, MetricError> {
        viewing.validate()?;
        let ppd = viewing.pixels_per_degree();
        if plan.padding() < min_padding(ppd) {
            return Err(MetricError::InsufficientPadding {
                padding: plan.padding(),
                needed: min_padding(ppd),
            });
        }
        let (w, h, _, _) = plan.dims();
        let image_area_deg2 = (w as f64 / ppd) * (h as f64 / ppd);
        let csf = Csf::new(&CsfParams {
            adaptation_luminance: viewing.adaptation_luminance,
            image_area_deg2,
            distance_m: viewing.observer_distance_m,
            eccentricity_deg: viewing.eccentricity_deg,
        });
        Ok(Self {
            plan: plan.clone(),
            viewing: *viewing,
            ppd,
            image_area_deg2,
            csf,
            weights: Vec::new(),
        })
    }

    /// Whether the weights are stored ([`CsfFilter::new`]) or evaluated per filtering
    /// ([`CsfFilter::unstored`]).
    pub fn is_stored(&self) -> bool {
        !self.weights.is_empty()
    }

    /// The weights of column `kx` (`PH` bins, `ky` = 0..PH) into `col`: `S/(PW·PH)`, the
    /// inverse FFT's normalisation folded in.
    fn column(&self, kx: usize, col: &mut [f32]) {
        let ph = self.plan.dims().3;
        self.each_bin(kx, |ky, rho, cos4| {
            let s = self.weight(self.csf.sensitivity_cos4(rho, cos4));
            col[ky] = s;
            col[(ph - ky) % ph] = s; // S(fx, −fy) = S(fx, fy)
        });
    }

    /// Calls `bin(ky, ρ, cos 4θ)` for the bins `ky = 0 ..= PH/2` of column `kx` (ρ in cycles
    /// per degree).
    #[inline]
    fn each_bin(&self, kx: usize, mut bin: impl FnMut(usize, f64, f64)) {
        let (_, _, pw, ph) = self.plan.dims();
        let fx = kx as f64 / pw as f64;
        for ky in 0..=ph / 2 {
            let fy = ky as f64 / ph as f64;
            let f2 = fx * fx + fy * fy;
            let cos4 = if f2 > 0.0 {
                1.0 - 8.0 * fx * fx * fy * fy / (f2 * f2)
            } else {
                1.0
            };
            bin(ky, self.ppd * f2.sqrt(), cos4);
        }
    }

    /// The stored weight of sensitivity `s`: `S/(PW·PH)`, the inverse FFT's normalisation
    /// folded in.
    #[inline]
    fn weight(&self, s: f64) -> f32 {
        let (_, _, pw, ph) = self.plan.dims();
        let norm = 1.0 / (pw as f64 * ph as f64);
        (s * norm) as f32
    }

    /// The viewing condition.
    pub fn viewing(&self) -> &Viewing {
        &self.viewing
    }
    /// Pixels per degree.
    pub fn pixels_per_degree(&self) -> f64 {
        self.ppd
    }
    /// The image area `i²` in square degrees used by the CSF.
    pub fn image_area_deg2(&self) -> f64 {
        self.image_area_deg2
    }
    /// The plan this filter was built for.
    pub fn plan(&self) -> &SignalPlan {
        &self.plan
    }
    /// The CSF `S` (without the FFT normalisation) at bin `(kx, ky)`, `kx ≤ PW/2`.
    pub fn sensitivity_at(&self, kx: usize, ky: usize) -> f32 {
        let (_, _, pw, ph) = self.plan.dims();
        let w = if self.is_stored() {
            self.weights[kx * ph + ky]
        } else {
            let mut col = vec![0.0f32; ph];
            self.column(kx, &mut col);
            col[ky]
        };
        w * (pw * ph) as f32
    }

    /// `c = IFFT(S·FFT(C))`, cropped: returns the filtered contrast (row-major, image size,
    /// threshold units), stored in `ws`.
    pub fn filter<'w>(
        &self,
        spectrum: &Spectrum,
        ws: &'w mut Workspace,
    ) -> Result<&'w [f32], MetricError> {
        self.filter_rows(spectrum, ws, true, |_, _, _| {}, |_| false)?;
        Ok(&ws.c)
    }

    /// [`CsfFilter::filter`] calling `per_row(j, c_row, u_row)` on each cropped row `j` of
    /// the filtered contrast right after its inverse transform (while it is in cache), with
    /// the matching row of `ws.u`: the psychometric function is fused into the crop this way.
    /// `keep`: also leave the filtered contrast in `ws.c`.
    pub(crate) fn filter_rows(
        &self,
        spectrum: &Spectrum,
        ws: &mut Workspace,
        keep: bool,
        per_row: impl FnMut(usize, &mut [f32], &mut [f32]),
        stop: impl FnMut(&[f32]) -> bool,
    ) -> Result<bool, MetricError> {
        let dims = self.plan.dims();
        check_dims("spectrum", dims, spectrum.dims)?;
        check_dims("workspace", dims, ws.dims)?;
        let data = &spectrum.data;
        let mut buf = Vec::new();
        let multiply = |bins: Range<usize>, out: &mut [Complex<f32>]| {
            let weights = self.block_weights(bins.clone(), &mut buf);
            weigh(out, &data[bins], weights);
        };
        self.plan.inverse_blocks(ws, multiply, keep, per_row, stop)
    }

    /// The weights of the whole columns `bins` (indices `kx·PH + ky`): the stored ones, or for
    /// an unstored filter evaluated into `buf`.
    pub(crate) fn block_weights<'b>(
        &'b self,
        bins: Range<usize>,
        buf: &'b mut Vec<f32>,
    ) -> &'b [f32] {
        if self.is_stored() {
            return &self.weights[bins];
        }
        let ph = self.plan.dims().3;
        buf.resize(bins.len(), 0.0);
        for (c, col) in buf.chunks_exact_mut(ph).enumerate() {
            self.column(bins.start / ph + c, col);
        }
        buf
    }
}

/// `out[k] = spectrum[k]·weights[k]` (the CSF multiply): with AVX where the CPU has it (four
/// complex values per instruction), the same products either way.
fn weigh(out: &mut [Complex<f32>], spectrum: &[Complex<f32>], weights: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, the target feature's only requirement.
        unsafe { weigh_avx(out, spectrum, weights) };
        return;
    }
    weigh_portable(out, spectrum, weights);
}

/// [`weigh`] compiled for AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn weigh_avx(out: &mut [Complex<f32>], spectrum: &[Complex<f32>], weights: &[f32]) {
    weigh_portable(out, spectrum, weights);
}

/// [`weigh`]'s loop.
#[inline(always)]
fn weigh_portable(out: &mut [Complex<f32>], spectrum: &[Complex<f32>], weights: &[f32]) {
    for ((o, s), &g) in out.iter_mut().zip(spectrum).zip(weights) {
        *o = Complex::new(s.re * g, s.im * g);
    }
}
