//! Prepare the reference once, compare many LODs (the shape of dssim's `Dssim::create_image` →
//! `compare`): the metric of SPEC §2 for one window size and a set of viewing conditions
//! ("cells": light level × observer distance of a bake).
//!
//! * [`MetricPlan::new`] — once per window size: one FFT plan padded for the largest
//!   pixels-per-degree (SPEC §2.6) and one CSF filter per cell
//!   ([`MetricPlan::with_stored_filters`]: only some stored, the others evaluated per use).
//! * [`MetricPlan::prepare_reference`] — once per reference render: its values, its footprint
//!   and, with masking on, one masking map per cell (§2.7).
//! * [`MetricPlan::compare`] — per LOD: one faceting signal (§2.3) straight into one forward
//!   FFT ([`MetricPlan::transform`]), then per cell the CSF multiply, inverse FFT, masking,
//!   psychometric function and the aggregator (§2.4–2.9, [`MetricPlan::evaluate_cells`]).
//!
//! The observer is adapted to the light level (`L_a = L`, SPEC §2.1), so `Y/L_a = v` and one
//! reference response serves every cell.

use std::ops::AddAssign;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::contrast::check_image;
use crate::fft::{SignalPlan, Spectrum, Workspace};
use crate::filter::CsfFilter;
use crate::image::Image;
use crate::nonlinearity::response;
use crate::{ChannelBank, Evaluation, Footprint, MaskingMap, MetricError, MetricSettings, Viewing};

/// The metric planned for one window size and a list of viewing conditions (cells).
#[derive(Debug)]
pub struct MetricPlan {
    signal: SignalPlan,
    filters: Vec<CsfFilter>,
    /// One channel bank per cell with channel masking on, else empty.
    banks: Vec<Arc<ChannelBank>>,
    settings: MetricSettings,
}

/// Per-thread buffers of a [`MetricPlan`] (make one per worker with [`MetricPlan::scratch`]).
pub struct Scratch {
    ws: Workspace,
    spectrum: Spectrum,
    /// The faceting signal of the last [`MetricPlan::compare_maps`] (or the masker of the last
    /// reference with masking); 0 × 0 until one.
    contrast: Image,
    times: StageTimes,
}

/// The time a [`Scratch`]'s thread spent in each stage of the metric, summed over the calls of
/// [`MetricPlan::prepare_reference`] and [`MetricPlan::compare`] it served (thread time: sum the
/// workers' for a bake's CPU split).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// References prepared: their response (SPEC §2.2) and, with masking, the masking maps.
    pub reference: Duration,
    /// Faceting signals (SPEC §2.3): their footprints.
    pub signal: Duration,
    /// Forward FFTs of the faceting signals (§2.6), one per compared LOD, with the signal's
    /// responses and contrast, which each row computes as it goes into the transform.
    pub forward: Duration,
    /// Per cell: CSF multiply, inverse FFT, masking and psychometric function (§2.4–2.8).
    pub filter: Duration,
    /// Per cell: the aggregator (§2.9; for `detect`, the pooling and its maximum).
    pub aggregate: Duration,
}

impl StageTimes {
    /// The sum of the stages.
    pub fn total(&self) -> Duration {
        self.reference + self.signal + self.forward + self.filter + self.aggregate
    }
}

impl AddAssign for StageTimes {
    fn add_assign(&mut self, o: Self) {
        self.reference += o.reference;
        self.signal += o.signal;
        self.forward += o.forward;
        self.filter += o.filter;
        self.aggregate += o.aggregate;
    }
}

/// A reference render prepared for comparison: what every LOD's comparison shares.
#[derive(Clone, Debug)]
pub struct Reference {
    width: usize,
    height: usize,
    /// `v_ref` per pixel; its response `f(v_ref)` (SPEC §2.2 with `L_a = L`) is evaluated
    /// where a faceting signal needs it (5 bytes a pixel held instead of 9).
    value: Vec<f32>,
    /// Coverage > 0 (the reference's part of SPEC §2.9's footprint).
    covered: Vec<bool>,
    /// One masking map per cell, empty with masking off (shared by patched copies).
    masking: Arc<[MaskingMap]>,
}

impl Scratch {
    /// The forward transform of the contrast image in the scratch into its spectrum.
    fn forward(&mut self, plan: &SignalPlan) -> Result<(), MetricError> {
        plan.forward_into(&self.contrast, &mut self.spectrum, &mut self.ws)
    }

    /// The contrast image, `w × h` (allocated on first use).
    fn contrast_image(&mut self, w: usize, h: usize) -> &mut Image {
        if self.contrast.size() != (w, h) {
            self.contrast = Image::filled(w, h, 0.0);
        }
        &mut self.contrast
    }

    /// Time spent in each stage so far.
    pub fn times(&self) -> StageTimes {
        self.times
    }

    /// The faceting signal `C` of the last [`MetricPlan::compare_maps`] (SPEC §2.3; for
    /// pictures; [`MetricPlan::compare`] transforms each row as it is made and keeps none).
    pub fn faceting_signal(&self) -> &Image {
        &self.contrast
    }
}

impl Reference {
    /// The masking map of cell `cell` (SPEC §2.7, or per channel); `None` with masking off or
    /// past the last cell.
    pub fn masking_map(&self, cell: usize) -> Option<&MaskingMap> {
        self.masking.get(cell)
    }

    /// Image size (width, height).
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// A copy with some pixels replaced by other (value, coverage) estimates, e.g. where the
    /// reference was sampled with more points than the LOD it is compared with. `pixels` are
    /// row-major indices; those outside the image are ignored. The masking maps stay the
    /// reference's own (they describe its content, not the sampling of one pixel).
    pub fn with_pixels(&self, pixels: impl IntoIterator<Item = (usize, f32, f32)>) -> Self {
        let mut r = self.clone();
        r.set_pixels(pixels);
        r
    }

    /// [`Reference::with_pixels`] in place (no copy of the image). Returns the pixels' old
    /// estimates (coverage 1 or 0), which set them back the same way.
    pub fn set_pixels(
        &mut self,
        pixels: impl IntoIterator<Item = (usize, f32, f32)>,
    ) -> Vec<(usize, f32, f32)> {
        let mut old = Vec::new();
        for (i, value, coverage) in pixels {
            if let (Some(v), Some(cov)) = (self.value.get_mut(i), self.covered.get_mut(i)) {
                old.push((i, *v, f32::from(u8::from(*cov))));
                *v = value;
                *cov = coverage > 0.0;
            }
        }
        old
    }
}

/// The filters of `cells` on `signal`, the first `stored` stored: the stored filters of cells
/// that differ only in luminance are planned together ([`CsfFilter::new_sharing`], in
/// parallel over columns); the rest one by one (in parallel over cells). The same filters, in
/// the cells' order, as planning each alone.
fn plan_filters(
    signal: &SignalPlan,
    cells: &[Viewing],
    stored: usize,
) -> Result<Vec<CsfFilter>, MetricError> {
    let mut filters: Vec<Option<CsfFilter>> = (0..cells.len()).map(|_| None).collect();
    // Stored cells grouped by everything but the luminance, in first-appearance order.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, v) in cells.iter().enumerate().take(stored) {
        let key = |v: &Viewing| {
            [v.pixel_pitch_m, v.observer_distance_m, v.eccentricity_deg].map(f64::to_bits)
        };
        match groups.iter_mut().find(|g| key(&cells[g[0]]) == key(v)) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    for g in &groups {
        let viewings: Vec<Viewing> = g.iter().map(|&i| cells[i]).collect();
        if let Some(planned) = CsfFilter::new_sharing(signal, &viewings)? {
            for (&i, f) in g.iter().zip(planned) {
                filters[i] = Some(f);
            }
        }
    }
    let rest: Vec<usize> = (0..cells.len()).filter(|&i| filters[i].is_none()).collect();
    let planned = rest
        .par_iter()
        .map(|&i| {
            if i < stored {
                CsfFilter::new(signal, &cells[i])
            } else {
                CsfFilter::unstored(signal, &cells[i])
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    for (&i, f) in rest.iter().zip(planned) {
        filters[i] = Some(f);
    }
    Ok(filters.into_iter().flatten().collect())
}

impl MetricPlan {
    /// Plans the metric for `width × height` windows and one CSF filter per viewing in `cells`.
    pub fn new(
        width: usize,
        height: usize,
        cells: &[Viewing],
        settings: MetricSettings,
    ) -> Result<Self, MetricError> {
        Self::with_stored_filters(width, height, cells, settings, usize::MAX)
    }

    /// [`MetricPlan::new`] storing the weights of the first `stored` cells' filters only; the
    /// others are evaluated each time they filter ([`CsfFilter::unstored`]: the same results
    /// bit for bit, no `4·S` bytes per cell held, one CSF evaluation per bin per use). With
    /// channel masking every filter is stored (the bank's weights are stored anyway).
    pub fn with_stored_filters(
        width: usize,
        height: usize,
        cells: &[Viewing],
        settings: MetricSettings,
        stored: usize,
    ) -> Result<Self, MetricError> {
        settings.validate()?;
        let signal = SignalPlan::for_viewings(width, height, cells)?;
        let channels = settings.masking && settings.masking_channels;
        // The filters are independent (and costly: 2.4 s for 30 cells at 1280² on one core of
        // the project's machine), so they are planned on the caller's rayon pool, in order.
        let filters = plan_filters(&signal, cells, if channels { usize::MAX } else { stored })?;
        let banks = if channels {
            filters
                .par_iter()
                .map(|f| Arc::new(ChannelBank::new(f)))
                .collect()
        } else {
            Vec::new()
        };
        Ok(Self {
            signal,
            filters,
            banks,
            settings,
        })
    }

    /// The FFT plan.
    pub fn signal_plan(&self) -> &SignalPlan {
        &self.signal
    }

    /// The CSF filter of each cell, in the order of `cells`.
    pub fn filters(&self) -> &[CsfFilter] {
        &self.filters
    }

    /// The settings.
    pub fn settings(&self) -> &MetricSettings {
        &self.settings
    }

    /// Fresh per-thread buffers (allocates once).
    pub fn scratch(&self) -> Scratch {
        Scratch {
            ws: self.signal.workspace(),
            spectrum: self.signal.zero_spectrum(),
            contrast: Image::filled(0, 0, 0.0),
            times: StageTimes::default(),
        }
    }

    /// Prepares a reference render (`value` is the renderer's `v`, before multiplying by L):
    /// its values, its footprint and, with masking on, the masking map of every cell.
    pub fn prepare_reference(
        &self,
        value: &Image,
        coverage: &Image,
        scratch: &mut Scratch,
    ) -> Result<Reference, MetricError> {
        let start = Instant::now();
        let (w, h) = (self.signal.width(), self.signal.height());
        check_image(value, "reference value", w, h)?;
        check_image(coverage, "reference coverage", w, h)?;
        let covered = coverage.data().iter().map(|&c| c > 0.0).collect();
        let masking = if self.settings.masking {
            let response: Vec<f64> = value
                .data()
                .iter()
                .map(|&v| response(f64::from(v), 1.0))
                .collect();
            // SPEC §2.7: the masker is the reference's own contrast 3·(r_ref − mean r_ref),
            // the mean over the whole window.
            let mean = response.iter().sum::<f64>() / response.len() as f64;
            let rc = scratch.contrast_image(w, h).data_mut();
            for (c, &r) in rc.iter_mut().zip(&response) {
                *c = (3.0 * (r - mean)) as f32;
            }
            scratch.forward(&self.signal)?;
            let Scratch { ws, spectrum, .. } = scratch;
            self.filters
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    let e = self.settings.masking_exponent;
                    MaskingMap::new(f, spectrum, e, self.banks.get(i).cloned(), ws)
                })
                .collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        scratch.times.reference += start.elapsed();
        Ok(Reference {
            width: w,
            height: h,
            value: value.data().to_vec(),
            covered,
            masking: masking.into(),
        })
    }

    /// The faceting signal `C = 3·(r_ref − r_lod)` of one LOD (SPEC §2.3; 0 outside both
    /// footprints) and its forward transform into the scratch, row by row (`keep`: also the
    /// signal as an image, [`Scratch::faceting_signal`]); returns the footprint. With
    /// [`MetricPlan::evaluate_cells`] after it, this is [`MetricPlan::compare`] in two steps:
    /// the LOD's images are not needed for the second, so a caller short of memory can drop
    /// them in between.
    pub fn transform(
        &self,
        reference: &Reference,
        lod_value: &Image,
        lod_coverage: &Image,
        scratch: &mut Scratch,
    ) -> Result<Footprint, MetricError> {
        self.signal(reference, lod_value, lod_coverage, scratch, false)
    }

    fn signal(
        &self,
        reference: &Reference,
        lod_value: &Image,
        lod_coverage: &Image,
        scratch: &mut Scratch,
        keep: bool,
    ) -> Result<Footprint, MetricError> {
        let (w, h) = (self.signal.width(), self.signal.height());
        if reference.size() != (w, h) {
            return Err(MetricError::SizeMismatch {
                what: "prepared reference",
                expected: (w, h),
                found: reference.size(),
            });
        }
        check_image(lod_value, "LOD value", w, h)?;
        check_image(lod_coverage, "LOD coverage", w, h)?;
        let start = Instant::now();
        let mask: Vec<bool> = reference
            .covered
            .iter()
            .zip(lod_coverage.data())
            .map(|(&r, &l)| r || l > 0.0)
            .collect();
        if keep {
            scratch.contrast_image(w, h);
        }
        let masked = Instant::now();
        let Scratch {
            ws,
            spectrum,
            contrast,
            times,
        } = scratch;
        let row = |j: usize, out: &mut [f32]| {
            let r = j * w..(j + 1) * w;
            let pixels = reference.value[r.clone()]
                .iter()
                .zip(&lod_value.data()[r.clone()])
                .zip(&mask[r.clone()]);
            for (c, ((&vr, &l), &inside)) in out.iter_mut().zip(pixels) {
                if inside {
                    let rr = response(f64::from(vr), 1.0);
                    let rl = response(f64::from(l), 1.0);
                    *c = (3.0 * (rr - rl)) as f32; // SPEC §2.3: C = 3·(r_ref − r_lod)
                } // else 0 (the buffer's): SPEC §2.3, C = 0 outside both footprints
            }
            if keep {
                contrast.data_mut()[r].copy_from_slice(out);
            }
        };
        self.signal.forward_rows(spectrum, ws, row)?;
        // The signal's rows go straight into the row transforms: one pass, counted as the
        // forward FFT's (the footprint's mask before it as the signal's).
        times.signal += masked - start;
        times.forward += masked.elapsed();
        let footprint = Footprint::from_mask(w, h, mask);
        Ok(footprint)
    }

    /// The probability of visibility of one LOD in every cell, `out[cell]`, under the settings'
    /// aggregator (SPEC §2.9): one forward FFT of the faceting signal, then per cell the CSF
    /// multiply, inverse FFT, masking, psychometric function and the aggregator.
    pub fn compare(
        &self,
        reference: &Reference,
        lod_value: &Image,
        lod_coverage: &Image,
        scratch: &mut Scratch,
        out: &mut [f64],
    ) -> Result<(), MetricError> {
        let footprint = self.transform(reference, lod_value, lod_coverage, scratch)?;
        self.evaluate_cells(reference, &footprint, scratch, out)
    }

    /// The second step of [`MetricPlan::compare`]: every cell of the spectrum the last
    /// [`MetricPlan::transform`] left in `scratch`, with its `footprint`, into `out[cell]`.
    pub fn evaluate_cells(
        &self,
        reference: &Reference,
        footprint: &Footprint,
        scratch: &mut Scratch,
        out: &mut [f64],
    ) -> Result<(), MetricError> {
        let Scratch {
            ws,
            spectrum,
            times,
            ..
        } = scratch;
        for (i, (f, slot)) in self.filters.iter().zip(out.iter_mut()).enumerate() {
            let start = Instant::now();
            let masking = reference.masking.get(i);
            let cell =
                f.evaluate_keeping(spectrum, footprint, masking, &self.settings, ws, false)?;
            let filtered = Instant::now();
            *slot = cell.probability();
            times.filter += filtered - start;
            times.aggregate += filtered.elapsed();
        }
        Ok(())
    }

    /// One cell's result with every aggregator and the maps (for pictures; allocates them).
    pub fn compare_maps(
        &self,
        reference: &Reference,
        lod_value: &Image,
        lod_coverage: &Image,
        cell: usize,
        scratch: &mut Scratch,
    ) -> Result<Evaluation, MetricError> {
        let filter = self
            .filters
            .get(cell)
            .ok_or(MetricError::InvalidParameter {
                name: "cell",
                value: cell as f64,
            })?;
        let footprint = self.signal(reference, lod_value, lod_coverage, scratch, true)?;
        filter
            .evaluate(
                &scratch.spectrum,
                &footprint,
                reference.masking.get(cell),
                &self.settings,
                &mut scratch.ws,
            )
            .and_then(|cell| cell.maps())
    }
}
