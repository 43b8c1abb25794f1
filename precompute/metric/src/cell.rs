//! The stage chain of one (light, observer distance) cell, as the plan drives it: the CSF
//! multiply and inverse FFT ([`crate::filter`]), masking (SPEC §2.7), the psychometric function
//! (§2.8) and the aggregator with its pooling (§2.9), each row as the inverse FFT leaves it,
//! with or without the pictures ([`Cell::probability`], [`Cell::maps`]).

use std::cell::RefCell;

use crate::aggregate::{aggregate, aggregate_one};
use crate::channels::CHANNELS;
use crate::contrast::Footprint;
use crate::fft::{Spectrum, Workspace};
use crate::filter::CsfFilter;
use crate::image::Image;
use crate::masking::MaskingMap;
use crate::pooling::{GaussianPool, Peak, SaturationWatch};
use crate::{psychometric, Aggregator, MetricError, MetricSettings, Probabilities};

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
