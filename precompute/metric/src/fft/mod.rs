//! The FFT machinery of SPEC §2.5–2.6, shared by every stage that works in the frequency
//! domain: sizes ([`size`]), plans, the transposed half spectrum, the per-thread workspace, the
//! inverse transform row by row, and the transposes ([`transpose`]).
//!
//! - [`SignalPlan`]: FFT plans for one (image size, padded size); cheap to clone, `Send + Sync`.
//! - [`Spectrum`]: the forward transform of one zero-padded contrast image, kept *transposed*
//!   (`data[kx · PH + ky]`, `kx ∈ 0..=PW/2`) so the column transforms run on contiguous memory.
//!   One spectrum serves every (light, observer distance) cell.
//! - [`Workspace`]: per-thread scratch (FFT scratch, the product spectrum, the cropped filtered
//!   contrast, the pooling buffers); nothing is allocated per pixel or per evaluation.
//!
//! Bin → frequency (SPEC §2.5): bin `k` of an `M`-point axis is `k/M` cycles/pixel for
//! `k ≤ M/2` and `(k − M)/M` above.

mod c2r;
pub(crate) mod size;
pub(crate) mod transpose;

use std::ops::Range;
use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use self::size::{padded_size, padding_for};
use self::transpose::{transpose_complex_from, transpose_into};
use crate::contrast::check_image;
use crate::image::Image;
use crate::pooling::PoolScratch;
use crate::viewing::Viewing;
use crate::MetricError;

struct PlanInner {
    width: usize,
    height: usize,
    padded_width: usize,
    padded_height: usize,
    offset_x: usize,
    offset_y: usize,
    r2c: Arc<dyn RealToComplex<f32>>,
    c2r: c2r::RowInverse,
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
    /// the cheapest 2-3-5-smooth size ([`fast_size`](crate::fast_size)); the image sits in the
    /// middle of the padded frame.
    pub fn new(width: usize, height: usize, min_pad: usize) -> Result<Self, MetricError> {
        let (pw, ph) = padded_size(width, height, min_pad);
        Self::padded_to(width, height, pw, ph)
    }

    /// Plans for `width × height` images in the middle of an explicit `pw × ph` frame (at least
    /// the image; any size realfft and rustfft can plan): what [`SignalPlan::new`] does after
    /// choosing the size, open to measurements of other sizes (`examples/fft_sizes.rs`). The
    /// metric needs the frame's half-degree margin: a [`CsfFilter`](crate::CsfFilter) refuses a
    /// plan padded less.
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
        let c2r = c2r::RowInverse::new(pw);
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
    /// Padded width `PW` (2-3-5-smooth, [`fast_size`](crate::fast_size)).
    pub fn padded_width(&self) -> usize {
        self.inner.padded_width
    }
    /// Padded height `PH` (2-3-5-smooth, [`fast_size`](crate::fast_size)).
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

/// The forward transform of one zero-padded contrast image, transposed (`data[kx·PH + ky]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    pub(crate) dims: Dims,
    pub(crate) data: Vec<Complex<f32>>,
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
    /// The filtered contrast left by the last [`CsfFilter::filter`](crate::CsfFilter::filter) or
    /// [`CsfFilter::evaluate`](crate::CsfFilter::evaluate) (row-major, image size, masking
    /// applied if it was used); empty
    /// before the first. The metric's own comparisons ([`crate::MetricPlan::compare`]) do not
    /// keep it (each row is used as it comes out of the inverse transform).
    pub fn filtered_contrast(&self) -> &[f32] {
        &self.c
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

/// The 2-D DFT of the `n × n` row-major real `signal` in `f64` (unpadded, unnormalised:
/// `data[ky·n + kx]`): rustfft's `n`-point complex plan over the rows, then over the columns.
/// The texture-spectrum analysis' transform ([`crate::spectrum`]), apart from the metric's `f32`
/// padded real transforms.
pub(crate) fn square_spectrum(signal: &[f32], n: usize) -> Vec<Complex<f64>> {
    let mut data: Vec<Complex<f64>> = signal
        .iter()
        .map(|&v| Complex::new(f64::from(v), 0.0))
        .collect();
    let fft = FftPlanner::new().plan_fft_forward(n);
    for row in data.chunks_exact_mut(n) {
        fft.process(row);
    }
    let mut column = vec![Complex::new(0.0, 0.0); n];
    for x in 0..n {
        for (y, c) in column.iter_mut().enumerate() {
            *c = data[y * n + x];
        }
        fft.process(&mut column);
        for (y, c) in column.iter().enumerate() {
            data[y * n + x] = *c;
        }
    }
    data
}

#[cfg(test)]
mod tests;
