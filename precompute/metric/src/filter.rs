//! CSF filtering in the frequency domain (SPEC §2.5–2.6; Daly 1993's VDP filtering stage):
//! `c = IFFT(S · FFT(C))` with `C` zero-padded by at least `ceil(ppd/2)` pixels (half a degree)
//! on every side to a 2-3-5-smooth size, and cropped back. `c` is in threshold units.
//!
//! Plan once, run many:
//! - [`SignalPlan`]: FFT plans for one (image size, padded size); cheap to clone, `Send + Sync`.
//! - [`Spectrum`]: the forward transform of one zero-padded contrast image, kept *transposed*
//!   (`data[kx · PH + ky]`, `kx ∈ 0..=PW/2`) so the column transforms run on contiguous memory.
//!   One spectrum serves every (light, observer distance) cell.
//! - [`CsfFilter`]: the CSF weights `S(ρ, θ)/(PW·PH)` on that grid for one viewing condition
//!   (the inverse FFT's `1/(PW·PH)` is folded in); `Send + Sync`, shareable across threads.
//! - [`Workspace`]: per-thread scratch (FFT scratch, the product spectrum, the cropped filtered
//!   contrast, the pooling buffers); nothing is allocated per pixel or per evaluation.
//! - [`CsfFilter::evaluate`] → [`Cell`], then [`Cell::probability`] or [`Cell::maps`]: one (light, observer distance)
//!   cell — CSF multiply, inverse FFT, masking (SPEC §2.7), psychometric function (§2.8) and the
//!   aggregator (§2.9), with or without the pictures.
//!
//! Bin → frequency (SPEC §2.5): bin `k` of an `M`-point axis is `k/M` cycles/pixel for
//! `k ≤ M/2` and `(k − M)/M` above; `ρ = ppd·√(fx² + fy²)` cycles/degree, `θ = atan2(fy, fx)`
//! (`cos 4θ = 1 − 8 fx² fy² / (fx² + fy²)²`).

use std::cell::RefCell;
use std::ops::Range;
use std::sync::Arc;

use rayon::prelude::*;
use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use super::aggregate::{aggregate, aggregate_one};
use super::channels::CHANNELS;
use super::contrast::check_image;
use super::csf::{Csf, CsfParams};
use super::masking::MaskingMap;
use super::pooling::PoolScratch;
use super::pooling::{GaussianPool, Peak, SaturationWatch};
use super::viewing::Viewing;
use super::{psychometric, Aggregator, Footprint, MetricError, MetricSettings, Probabilities};
use crate::image::Image;

/// `ceil(ppd / 2)`: the minimum zero padding (pixels per side) of SPEC §2.6 for `ppd`.
pub fn min_padding(pixels_per_degree: f64) -> usize {
    (pixels_per_degree / 2.0).ceil().max(0.0) as usize
}

/// The padding SPEC §2.6 needs for every viewing in `viewings`: `ceil(ppd_max / 2)`.
fn padding_for<'a>(viewings: impl IntoIterator<Item = &'a Viewing>) -> Result<usize, MetricError> {
    let mut ppd_max: f64 = 0.0;
    for v in viewings {
        v.validate()?;
        ppd_max = ppd_max.max(v.pixels_per_degree());
    }
    Ok(min_padding(ppd_max))
}

/// The padded size of a `width × height` image with `min_pad` pixels on each side: per axis the
/// cheapest 2-3-5-smooth size ([`fast_size`]).
fn padded_size(width: usize, height: usize, min_pad: usize) -> (usize, usize) {
    (
        fast_size(width + 2 * min_pad),
        fast_size(height + 2 * min_pad),
    )
}

/// Cost of one factor 3 in an FFT's length, in units of a factor 2 (fitted to realfft/rustfft's
/// measured times over every 2-3-5-smooth length from 150 to 2600: `examples/fft_sizes.rs`,
/// docs/benchmarks/metric.md).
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

struct PlanInner {
    width: usize,
    height: usize,
    padded_width: usize,
    padded_height: usize,
    offset_x: usize,
    offset_y: usize,
    r2c: Arc<dyn RealToComplex<f32>>,
    c2r: crate::c2r::RowInverse,
    col_forward: Arc<dyn Fft<f32>>,
    col_inverse: Arc<dyn Fft<f32>>,
    scratch_len: usize,
}

/// FFT plans for `width × height` images zero-padded to `padded_width × padded_height`.
/// Cloning shares the plans.
#[derive(Clone)]
pub struct SignalPlan {
    inner: Arc<PlanInner>,
}

impl std::fmt::Debug for SignalPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SignalPlan")
            .field("width", &self.width())
            .field("height", &self.height())
            .field("padded_width", &self.padded_width())
            .field("padded_height", &self.padded_height())
            .finish()
    }
}

impl SignalPlan {
    /// Plans for `width × height` images padded by at least `min_pad` pixels on every side to
    /// the cheapest 2-3-5-smooth size ([`fast_size`]); the image sits in the middle of the padded frame.
    pub fn new(width: usize, height: usize, min_pad: usize) -> Result<Self, MetricError> {
        let (pw, ph) = padded_size(width, height, min_pad);
        Self::padded_to(width, height, pw, ph)
    }

    /// Plans for `width × height` images in the middle of an explicit `pw × ph` frame (at least
    /// the image; any size realfft and rustfft can plan): what [`SignalPlan::new`] does after
    /// choosing the size, open to measurements of other sizes (`examples/fft_sizes.rs`). The
    /// metric needs the frame's half-degree margin: a [`CsfFilter`] refuses a plan padded less.
    pub fn padded_to(
        width: usize,
        height: usize,
        pw: usize,
        ph: usize,
    ) -> Result<Self, MetricError> {
        if width == 0 || height == 0 {
            return Err(MetricError::EmptyImage);
        }
        if pw < width || ph < height {
            return Err(MetricError::FrameTooSmall {
                frame: (pw, ph),
                image: (width, height),
            });
        }
        let mut real = RealFftPlanner::<f32>::new();
        let mut cplx = FftPlanner::<f32>::new();
        let r2c = real.plan_fft_forward(pw);
        let c2r = crate::c2r::RowInverse::new(pw);
        let col_forward = cplx.plan_fft_forward(ph);
        let col_inverse = cplx.plan_fft_inverse(ph);
        let scratch_len = r2c
            .get_scratch_len()
            .max(c2r.scratch_len())
            .max(col_forward.get_inplace_scratch_len())
            .max(col_inverse.get_inplace_scratch_len());
        Ok(Self {
            inner: Arc::new(PlanInner {
                width,
                height,
                padded_width: pw,
                padded_height: ph,
                offset_x: (pw - width) / 2,
                offset_y: (ph - height) / 2,
                r2c,
                c2r,
                col_forward,
                col_inverse,
                scratch_len,
            }),
        })
    }

    /// Plans with the padding SPEC §2.6 needs for every viewing in `viewings`
    /// (`ceil(ppd_max / 2)`): one plan for all observer distances of a bake.
    pub fn for_viewings<'a>(
        width: usize,
        height: usize,
        viewings: impl IntoIterator<Item = &'a Viewing>,
    ) -> Result<Self, MetricError> {
        Self::new(width, height, padding_for(viewings)?)
    }

    /// The padded size `(PW, PH)` that [`SignalPlan::for_viewings`] would plan, without planning
    /// the FFTs (for memory estimates).
    pub fn padded_size_for<'a>(
        width: usize,
        height: usize,
        viewings: impl IntoIterator<Item = &'a Viewing>,
    ) -> Result<(usize, usize), MetricError> {
        Ok(padded_size(width, height, padding_for(viewings)?))
    }

    /// Image width.
    pub fn width(&self) -> usize {
        self.inner.width
    }
    /// Image height.
    pub fn height(&self) -> usize {
        self.inner.height
    }
    /// Padded width `PW` (2-3-5-smooth, [`fast_size`]).
    pub fn padded_width(&self) -> usize {
        self.inner.padded_width
    }
    /// Padded height `PH` (2-3-5-smooth, [`fast_size`]).
    pub fn padded_height(&self) -> usize {
        self.inner.padded_height
    }
    /// The smallest zero padding on any side, in pixels.
    pub fn padding(&self) -> usize {
        let p = &self.inner;
        p.offset_x.min(p.offset_y)
    }
    /// `PW/2 + 1`, the number of `kx` bins kept by the real transform.
    pub fn half_width(&self) -> usize {
        self.inner.padded_width / 2 + 1
    }

    pub(crate) fn dims(&self) -> (usize, usize, usize, usize) {
        let p = &self.inner;
        (p.width, p.height, p.padded_width, p.padded_height)
    }

    /// Fresh per-thread scratch for this plan (allocates once).
    pub fn workspace(&self) -> Workspace {
        let (w, h, pw, ph) = self.dims();
        let hw = pw / 2 + 1;
        Workspace {
            dims: (w, h, pw, ph),
            // One block of columns at a time ([`SignalPlan::inverse_blocks`]).
            product: vec![Complex::new(0.0, 0.0); COLUMN_BLOCK.min(hw) * ph],
            rows: vec![Complex::new(0.0, 0.0); hw * h],
            real_row: vec![0.0; pw],
            scratch: vec![Complex::new(0.0, 0.0); self.inner.scratch_len],
            // Allocated by the first call that keeps the whole filtered contrast, and by the
            // first inverse transform (not held while only forward transforms run).
            c: Vec::new(),
            u: Vec::new(),
            pool: PoolScratch::default(),
        }
    }

    /// An all-zero spectrum of this plan's size (to reuse with [`SignalPlan::forward_into`]).
    pub fn zero_spectrum(&self) -> Spectrum {
        let (w, h, pw, ph) = self.dims();
        Spectrum {
            dims: (w, h, pw, ph),
            data: vec![Complex::new(0.0, 0.0); (pw / 2 + 1) * ph],
        }
    }

    /// The forward transform of the zero-padded contrast image `contrast` (finite values,
    /// this plan's image size).
    pub fn forward(&self, contrast: &Image, ws: &mut Workspace) -> Result<Spectrum, MetricError> {
        let mut s = self.zero_spectrum();
        self.forward_into(contrast, &mut s, ws)?;
        Ok(s)
    }

    /// [`SignalPlan::forward`] into an existing spectrum (no allocation).
    pub fn forward_into(
        &self,
        contrast: &Image,
        spectrum: &mut Spectrum,
        ws: &mut Workspace,
    ) -> Result<(), MetricError> {
        let (w, h, _, _) = self.dims();
        check_image(contrast, "contrast", w, h)?;
        self.forward_rows(spectrum, ws, |j, row| row.copy_from_slice(contrast.row(j)))
    }

    /// [`SignalPlan::forward_into`] of the image whose row `j` `fill_row(j, row)` writes (the
    /// `width` pixels of the row, in a zeroed buffer): a faceting signal goes straight into
    /// the transform this way, without an image of its own.
    pub(crate) fn forward_rows(
        &self,
        spectrum: &mut Spectrum,
        ws: &mut Workspace,
        mut fill_row: impl FnMut(usize, &mut [f32]),
    ) -> Result<(), MetricError> {
        let (w, h, pw, ph) = self.dims();
        check_dims("workspace", self.dims(), ws.dims)?;
        check_dims("spectrum", self.dims(), spectrum.dims)?;
        let p = &self.inner;
        let hw = pw / 2 + 1;
        for j in 0..h {
            ws.real_row.fill(0.0);
            fill_row(j, &mut ws.real_row[p.offset_x..p.offset_x + w]);
            p.r2c
                .process_with_scratch(
                    &mut ws.real_row,
                    &mut ws.rows[j * hw..(j + 1) * hw],
                    &mut ws.scratch,
                )
                .map_err(fft_err)?;
        }
        spectrum.data.fill(Complex::new(0.0, 0.0));
        // spectrum[kx·PH + oy + j] = rows[j·hw + kx]: the zero rows stay zero.
        transpose_into(&ws.rows, hw, h, &mut spectrum.data, ph, p.offset_y);
        p.col_forward
            .process_with_scratch(&mut spectrum.data, &mut ws.scratch);
        Ok(())
    }
}

fn fft_err(e: realfft::FftError) -> MetricError {
    MetricError::Fft(e)
}

type Dims = (usize, usize, usize, usize);

pub(crate) fn check_dims(
    what: &'static str,
    expected: Dims,
    found: Dims,
) -> Result<(), MetricError> {
    if expected == found {
        Ok(())
    } else {
        Err(MetricError::PlanMismatch {
            what,
            expected,
            found,
        })
    }
}

/// `dst[i·dst_stride + offset + j] = src[j·w + i]` for the `w × h` row-major `src`, in tiles.
fn transpose_into<T: Copy>(
    src: &[T],
    w: usize,
    h: usize,
    dst: &mut [T],
    dst_stride: usize,
    offset: usize,
) {
    const T: usize = 16;
    for jb in (0..h).step_by(T) {
        for ib in (0..w).step_by(T) {
            for i in ib..(ib + T).min(w) {
                let d = &mut dst[i * dst_stride + offset..];
                for j in jb..(jb + T).min(h) {
                    d[j] = src[j * w + i];
                }
            }
        }
    }
}

/// [`transpose_from`] for the spectrum's complex values: 4 × 4 blocks moved as AVX registers
/// (a `Complex<f32>` is 8 bytes, one `f64` lane: the classic 4 × 4 `f64` transpose, pure data
/// movement) where the CPU has AVX, the generic tiles elsewhere and at the edges. The same
/// values land in the same places either way.
fn transpose_complex_from(
    src: &[Complex<f32>],
    src_stride: usize,
    offset: usize,
    dst: &mut [Complex<f32>],
    w: usize,
    h: usize,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, the target feature's only requirement.
        unsafe { transpose_complex_from_avx(src, src_stride, offset, dst, w, h) };
        return;
    }
    transpose_from(src, src_stride, offset, dst, w, h)
}

/// [`transpose_complex_from`] with AVX: 4 × 4 blocks, then the generic loop for the last
/// columns and rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn transpose_complex_from_avx(
    src: &[Complex<f32>],
    src_stride: usize,
    offset: usize,
    dst: &mut [Complex<f32>],
    w: usize,
    h: usize,
) {
    use std::arch::x86_64::*;
    let columns = src.len() / src_stride.max(1);
    let (c4, h4) = (columns / 4 * 4, h / 4 * 4);
    // Every block reads src[(i + a)·src_stride + offset + j .. + 4] and writes
    // dst[(j + b)·w + i .. + 4] for i + 4 ≤ columns, j + 4 ≤ h: inside both slices (checked
    // once here, as the generic loop would index them).
    if c4 > 0 && h4 > 0 {
        assert!((c4 - 1) * src_stride + offset + h4 <= src.len());
        assert!((h4 - 1) * w + c4 <= dst.len());
    }
    let (s, d) = (src.as_ptr() as *const f64, dst.as_mut_ptr() as *mut f64);
    for j in (0..h4).step_by(4) {
        for i in (0..c4).step_by(4) {
            // SAFETY: in bounds (asserted above); unaligned loads and stores.
            unsafe {
                let row = |a: usize| _mm256_loadu_pd(s.add((i + a) * src_stride + offset + j));
                let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
                let t0 = _mm256_unpacklo_pd(r0, r1);
                let t1 = _mm256_unpackhi_pd(r0, r1);
                let t2 = _mm256_unpacklo_pd(r2, r3);
                let t3 = _mm256_unpackhi_pd(r2, r3);
                let out = |b: usize, v: __m256d| _mm256_storeu_pd(d.add((j + b) * w + i), v);
                out(0, _mm256_permute2f128_pd::<0x20>(t0, t2));
                out(1, _mm256_permute2f128_pd::<0x20>(t1, t3));
                out(2, _mm256_permute2f128_pd::<0x31>(t0, t2));
                out(3, _mm256_permute2f128_pd::<0x31>(t1, t3));
            }
        }
    }
    // The generic tiles for the columns right of the blocks (all rows), then for the rows
    // below them.
    if c4 < columns {
        transpose_from(
            &src[c4 * src_stride..],
            src_stride,
            offset,
            &mut dst[c4..],
            w,
            h,
        );
    }
    if h4 < h {
        let (src, below) = (&src[..c4 * src_stride], &mut dst[h4 * w..]);
        transpose_from(src, src_stride, offset + h4, below, w, h - h4);
    }
}

/// `dst[j·w + i] = src[i·src_stride + offset + j]` for the `src.len() / src_stride` columns `i`
/// of `src` and `j < h`: the inverse of [`transpose_into`] (of a block of its columns, with
/// `dst` starting at the block's first column).
fn transpose_from<T: Copy>(
    src: &[T],
    src_stride: usize,
    offset: usize,
    dst: &mut [T],
    w: usize,
    h: usize,
) {
    // Tiles with contiguous stores (a row segment of `dst` at a time) and strided loads: the
    // strided stores of the other order stalled on the store buffer (`perf annotate`).
    const T: usize = 16;
    let columns = src.len() / src_stride.max(1);
    for jb in (0..h).step_by(T) {
        for ib in (0..columns).step_by(T) {
            let i1 = (ib + T).min(columns);
            for j in jb..(jb + T).min(h) {
                let out = &mut dst[j * w + ib..j * w + i1];
                for (o, i) in out.iter_mut().zip(ib..i1) {
                    *o = src[i * src_stride + offset + j];
                }
            }
        }
    }
}

/// The forward transform of one zero-padded contrast image, transposed (`data[kx·PH + ky]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    pub(crate) dims: Dims,
    data: Vec<Complex<f32>>,
}

impl Spectrum {
    /// Padded width and height of the transform.
    pub fn padded_size(&self) -> (usize, usize) {
        (self.dims.2, self.dims.3)
    }

    /// The half spectrum, transposed: `data()[kx · PH + ky]`, `kx ∈ 0..=PW/2`, `ky ∈ 0..PH`.
    pub fn data(&self) -> &[Complex<f32>] {
        &self.data
    }

    /// `|FFT(C)|` at bin `(kx, ky)` for any `kx ∈ 0..PW` (the other half by Hermitian symmetry).
    pub fn magnitude(&self, kx: usize, ky: usize) -> f32 {
        let (_, _, pw, ph) = self.dims;
        let (kx, ky) = if kx <= pw / 2 {
            (kx, ky)
        } else {
            (pw - kx, (ph - ky) % ph)
        };
        self.data[kx * ph + ky].norm()
    }
}

/// Per-thread scratch for one [`SignalPlan`] size.
pub struct Workspace {
    pub(crate) dims: Dims,
    pub(crate) product: Vec<Complex<f32>>,
    rows: Vec<Complex<f32>>,
    real_row: Vec<f32>,
    scratch: Vec<Complex<f32>>,
    pub(crate) c: Vec<f32>,
    pub(crate) u: Vec<f32>,
    pub(crate) pool: PoolScratch,
}

impl Workspace {
    /// The filtered contrast left by the last [`CsfFilter::filter`] or
    /// [`CsfFilter::evaluate`] (row-major, image size, masking applied if it was used); empty
    /// before the first. The metric's own comparisons ([`crate::MetricPlan::compare`]) do not
    /// keep it (each row is used as it comes out of the inverse transform).
    pub fn filtered_contrast(&self) -> &[f32] {
        &self.c
    }
}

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

/// Rows between [`SignalPlan::inverse_blocks`]' calls of its `stop` test.
const STOP_ROWS: usize = 32;

/// Columns (`kx`) per block of [`SignalPlan::inverse_blocks`]: 32 columns of a 1280-point
/// transform are 320 KiB, which the product, its column FFTs and the transpose share in L2.
const COLUMN_BLOCK: usize = 32;

impl SignalPlan {
    /// The inverse transform of a half spectrum, cropped row by row, calling
    /// `per_row(j, c_row, u_row)` on each row `j` right after its transform. The product is
    /// written block by block: for each block of [`COLUMN_BLOCK`] columns, `fill(bins,
    /// product)` writes the block's bins (`bins` indexes the transposed half spectrum) into
    /// the workspace's one block buffer, then the block's
    /// column transforms and its part of the transpose run while it is in cache. Each
    /// column's transform is the same computation as in one call over every column, so the
    /// result is bit-identical. `keep`: also leave the cropped result in `ws.c` (else each row
    /// is only lent to `per_row`). Every [`STOP_ROWS`] rows `stop(u)` sees the rows of `ws.u`
    /// written so far; `true` ends the transform there (`Ok(true)`; the later rows of `ws.u`
    /// and `ws.c` are then stale).
    pub(crate) fn inverse_blocks(
        &self,
        ws: &mut Workspace,
        mut fill: impl FnMut(Range<usize>, &mut [Complex<f32>]),
        keep: bool,
        mut per_row: impl FnMut(usize, &mut [f32], &mut [f32]),
        mut stop: impl FnMut(&[f32]) -> bool,
    ) -> Result<bool, MetricError> {
        let (w, h, pw, ph) = self.dims();
        let p = &self.inner;
        let hw = pw / 2 + 1;
        if keep {
            ws.c.resize(w * h, 0.0);
        }
        ws.u.resize(w * h, 0.0);
        for kx0 in (0..hw).step_by(COLUMN_BLOCK) {
            let bins = kx0 * ph..(kx0 + COLUMN_BLOCK).min(hw) * ph;
            let block = &mut ws.product[..bins.len()];
            fill(bins, block);
            p.col_inverse.process_with_scratch(block, &mut ws.scratch);
            transpose_complex_from(block, ph, p.offset_y, &mut ws.rows[kx0..], hw, h);
        }
        for j in 0..h {
            let row = &mut ws.rows[j * hw..(j + 1) * hw];
            row[0].im = 0.0; // real up to round-off; realfft rejects a non-zero imaginary DC
            if pw.is_multiple_of(2) {
                row[hw - 1].im = 0.0; // likewise the Nyquist bin
            }
            p.c2r
                .process(row, &mut ws.real_row, &mut ws.scratch)
                .map_err(fft_err)?;
            let cropped = &mut ws.real_row[p.offset_x..p.offset_x + w];
            let u_row = &mut ws.u[j * w..(j + 1) * w];
            if keep {
                let c_row = &mut ws.c[j * w..(j + 1) * w];
                c_row.copy_from_slice(cropped);
                per_row(j, c_row, u_row);
            } else {
                per_row(j, cropped, u_row);
            }
            if (j + 1) % STOP_ROWS == 0 && j + 1 < h && stop(&ws.u[..(j + 1) * w]) {
                return Ok(true);
            }
        }
        Ok(false)
    }
}

/// One view's result with the pictures the CLI draws.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Probability of visibility under every aggregator.
    pub probabilities: Probabilities,
    /// The filtered (and, if enabled, masked) contrast `c` in threshold units.
    pub filtered_contrast: Image,
    /// The visibility map `P(x) = 1 − exp(−(|c|/α)^β)`.
    pub visibility: Image,
    /// The pooled map `P_loc(x) = 1 − exp(G_σ ∗ ln(1 − P))` whose maximum is `detect`.
    pub pooled_visibility: Image,
}

/// One (light, observer distance) cell evaluated by [`CsfFilter::evaluate`]: the exponents
/// `u = (|c|/α)^β` of the filtered (and masked) contrast are in the workspace, ready for the
/// aggregator ([`Cell::probability`]) or the pictures ([`Cell::maps`]).
pub struct Cell<'a> {
    footprint: &'a Footprint,
    aggregator: Aggregator,
    pool: GaussianPool,
    width: usize,
    height: usize,
    ws: &'a mut Workspace,
    /// The rows stopped early: the pooled maximum is certainly saturated (`detect` is 1.0).
    saturated: bool,
    /// The largest exponent and its place, where the rows were watched (`detect`).
    peak: Option<Peak>,
}

impl CsfFilter {
    /// Evaluates one cell: CSF multiply, inverse FFT, masking (`masking` must come from this
    /// filter, or one of the same plan and viewing, and the same view; `None` when masking is
    /// off) and the psychometric function, each row as the inverse FFT leaves it. The
    /// filtered contrast stays in the workspace ([`Workspace::filtered_contrast`]).
    pub fn evaluate<'a>(
        &self,
        spectrum: &Spectrum,
        footprint: &'a Footprint,
        masking: Option<&MaskingMap>,
        settings: &MetricSettings,
        ws: &'a mut Workspace,
    ) -> Result<Cell<'a>, MetricError> {
        self.evaluate_keeping(spectrum, footprint, masking, settings, ws, true)
    }

    /// The cell's probability of visibility under the settings' aggregator: what
    /// [`CsfFilter::evaluate`] then [`Cell::probability`] give (the same bits), without keeping
    /// the filtered contrast, so that a `detect` cell may stop its rows as soon as the pooled
    /// maximum is certainly saturated. The bake's path.
    ///
    /// ```
    /// use facetlod_metric::{Footprint, CsfFilter, MetricSettings, SignalPlan, Viewing};
    /// use facetlod_metric::image::Image;
    /// let viewing = Viewing::new(0.5, 100.0);
    /// let plan = SignalPlan::for_viewings(64, 64, [&viewing]).unwrap();
    /// let filter = CsfFilter::new(&plan, &viewing).unwrap();
    /// let mut ws = plan.workspace();
    /// // A faceting signal: a bar of 0.5 contrast (about 12 times threshold after the CSF).
    /// let bar = (0..64 * 64).map(|i| if (28..36).contains(&(i % 64)) { 0.5 } else { 0.0 });
    /// let signal = Image::from_vec(64, 64, bar.collect()).unwrap();
    /// let spectrum = plan.forward(&signal, &mut ws).unwrap();
    /// let footprint = Footprint::full(64, 64);
    /// let p = filter
    ///     .probability(&spectrum, &footprint, None, &MetricSettings::default(), &mut ws)
    ///     .unwrap();
    /// assert!(p > 0.99);
    /// ```
    pub fn probability(
        &self,
        spectrum: &Spectrum,
        footprint: &Footprint,
        masking: Option<&MaskingMap>,
        settings: &MetricSettings,
        ws: &mut Workspace,
    ) -> Result<f64, MetricError> {
        self.evaluate_keeping(spectrum, footprint, masking, settings, ws, false)
            .map(Cell::probability)
    }

    /// [`CsfFilter::evaluate`]; `keep` false leaves no filtered contrast in the workspace
    /// (only the exponents, all [`Cell::probability`] needs).
    pub(crate) fn evaluate_keeping<'a>(
        &self,
        spectrum: &Spectrum,
        footprint: &'a Footprint,
        masking: Option<&MaskingMap>,
        settings: &MetricSettings,
        ws: &'a mut Workspace,
        keep: bool,
    ) -> Result<Cell<'a>, MetricError> {
        settings.validate()?;
        let (w, h) = (self.plan().width(), self.plan().height());
        if (footprint.width(), footprint.height()) != (w, h) {
            return Err(MetricError::SizeMismatch {
                what: "footprint",
                expected: (w, h),
                found: (footprint.width(), footprint.height()),
            });
        }
        let factors = match masking {
            Some(m) if m.size() != (w, h) => {
                return Err(MetricError::SizeMismatch {
                    what: "masking map",
                    expected: (w, h),
                    found: m.size(),
                })
            }
            Some(m) => Some(m.factors()),
            None => None,
        };
        let (alpha, beta) = (settings.alpha as f32, settings.beta as f32);
        let pool = GaussianPool::new(settings.pooling_sigma_deg * self.pixels_per_degree());
        let mut saturated = false;
        let mut peak = None;
        if let Some(bank) = masking.and_then(MaskingMap::bank) {
            // Per channel: u += (|t_k|·f_k/α)^β (the `channels` module), then c is shown as the
            // single contrast of the same summed exponent, α·u^(1/β).
            ws.u.fill(0.0);
            for k in 0..CHANNELS {
                let f = masking.and_then(|m| m.channel_factors(k)).ok_or(
                    MetricError::InvalidParameter {
                        name: "channel",
                        value: k as f64,
                    },
                )?;
                bank.response(self, spectrum, k, false, ws, |j, c, u| {
                    psychometric::add_exponents(c, &f[j * w..(j + 1) * w], alpha, beta, u);
                })?;
            }
            if keep {
                ws.c.resize(w * h, 0.0);
                let (c, u) = (&mut ws.c, &ws.u);
                for (c, &u) in c.iter_mut().zip(u) {
                    *c = alpha * u.max(0.0).powf(1.0 / beta);
                }
            }
        } else {
            // `detect`: the watch keeps the largest exponent of the rows as they come (for the
            // saturation bound and the pooling's row choice, without another pass over the
            // image); with no maps to keep, the rows may stop as soon as the pooled maximum is
            // certainly saturated.
            let watch = (settings.aggregator == Aggregator::Detect)
                .then(|| RefCell::new(SaturationWatch::new(&pool, w)));
            saturated = self.filter_rows(
                spectrum,
                ws,
                keep,
                |j, c, u| {
                    if let Some(f) = factors {
                        for (c, &f) in c.iter_mut().zip(&f[j * w..(j + 1) * w]) {
                            *c *= f; // SPEC §2.7
                        }
                    }
                    psychometric::exponents(c, alpha, beta, u);
                    if let Some(watch) = &watch {
                        watch.borrow_mut().row(j, u); // while the row is in L1
                    }
                },
                |u| !keep && watch.as_ref().is_some_and(|w| w.borrow_mut().saturated(u)),
            )?;
            if !saturated {
                peak = watch.and_then(|watch| watch.into_inner().peak(&ws.u));
            }
        }
        Ok(Cell {
            footprint,
            aggregator: settings.aggregator,
            pool,
            width: w,
            height: h,
            ws,
            saturated,
            peak,
        })
    }
}

impl Cell<'_> {
    /// The probability of visibility under the settings' aggregator (SPEC §2.9), bit-identical
    /// to the same field of [`Cell::maps`]'s, skipping what that aggregator does not need (the
    /// pooling unless `detect`, the exponential unless `mean`).
    pub fn probability(self) -> f64 {
        let Cell {
            footprint,
            aggregator,
            pool,
            width,
            height,
            ws,
            saturated,
            peak,
        } = self;
        if aggregator == Aggregator::Detect {
            // A pooled maximum certainly past saturation gives exactly 1.0 below.
            let (u, (w, h)) = (&ws.u, (width, height));
            if saturated
                || peak.map_or_else(
                    || pool.saturates(u, w, h),
                    |peak| pool.saturates_at(u, w, h, peak),
                )
            {
                return 1.0;
            }
            let pooled_max = match peak {
                Some(peak) => pool.max_pooled_peak(u, w, h, &mut ws.pool, peak),
                None => pool.max_pooled(u, w, h, &mut ws.pool),
            };
            -(-f64::from(pooled_max).max(0.0)).exp_m1()
        } else {
            aggregate_one(&ws.u, footprint, aggregator)
        }
    }

    /// Every aggregator, the filtered contrast, the visibility map and the pooled map
    /// (allocates three images; for pictures and the CLI).
    pub fn maps(self) -> Result<Evaluation, MetricError> {
        let Cell {
            footprint,
            pool,
            width: w,
            height: h,
            ws,
            ..
        } = self;
        let mut pooled = vec![0.0f32; w * h];
        pool.pool(&ws.u, w, h, &mut ws.pool, &mut pooled);
        let pooled_max = pooled.iter().copied().fold(0.0, f32::max);
        let probabilities = aggregate(&ws.u, footprint, pooled_max);
        let to_p = |u: &f32| (-(-f64::from(u.max(0.0))).exp_m1()) as f32;
        Ok(Evaluation {
            probabilities,
            filtered_contrast: Image::from_vec(w, h, ws.c.clone())
                .ok_or(MetricError::EmptyImage)?,
            visibility: Image::from_vec(w, h, ws.u.iter().map(to_p).collect())
                .ok_or(MetricError::EmptyImage)?,
            pooled_visibility: Image::from_vec(w, h, pooled.iter().map(to_p).collect())
                .ok_or(MetricError::EmptyImage)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX transpose of complex blocks moves every value where the generic one does, for
    /// block widths, heights and offsets that leave every remainder of its 4 × 4 blocks.
    #[test]
    fn the_complex_transpose_is_the_generic_one() {
        for (columns, ph, offset, h, w) in [
            (32, 40, 3, 33, 45),
            (7, 9, 0, 9, 7),
            (5, 12, 5, 6, 11),
            (8, 16, 2, 8, 11),
        ] {
            let src: Vec<Complex<f32>> = (0..columns * ph)
                .map(|k| Complex::new(k as f32, -(k as f32) - 0.5))
                .collect();
            // As short as the last row allows (the bake's blocks start mid-row).
            let len = (h - 1) * w + columns;
            let (mut a, mut b) = (vec![Complex::default(); len], vec![Complex::default(); len]);
            transpose_complex_from(&src, ph, offset, &mut a, w, h);
            transpose_from(&src, ph, offset, &mut b, w, h);
            assert_eq!(a, b, "{columns} × {ph}, offset {offset}, {h} rows");
            // Not vacuous: every row got its values.
            assert!(a[(h - 1) * w + columns - 1] != Complex::default());
        }
    }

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
                            * ((kx * (x + ox)) as f64 / pw as f64
                                + (ky * (y + oy)) as f64 / ph as f64);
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
                let s = crate::csf::sensitivity(
                    ppd * (fx * fx + fy * fy).sqrt(),
                    fy.atan2(fx),
                    &params,
                );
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
                            * ((kx * (x + ox)) as f64 / pw as f64
                                + (ky * (y + oy)) as f64 / ph as f64);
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
}
