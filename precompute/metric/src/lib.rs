//! The perceptual metric of SPEC §2 (Qu & Meyer, "Faceting Artifact Analysis", §3): from a
//! reference render and an LOD render to a visibility map and a probability of visibility.
//!
//! Stages, one private module each: `nonlinearity` (cube root with CIE L*'s toe, §2.2) →
//! `contrast` (faceting signal `C`, [`faceting_contrast`], §2.3) → `filter` (Daly's [`Csf`] on
//! the FFT grid, [`CsfFilter`], §2.4–2.6) → `masking` (optional, [`MaskingMap`], §2.7) →
//! `psychometric` (§2.8) → `pooling` ([`GaussianPool`]) + `aggregate` ([`Aggregator`]) (§2.9);
//! `cell` chains them for one cell ([`Cell`]), `plan` drives the cells ([`MetricPlan`]) and
//! `fft` holds the FFT sizes, plans and transposes ([`SignalPlan`], [`fast_size`]); [`Viewing`]
//! describes display and observer, [`spectrum`] is the texture-spectrum analysis of Qu & Meyer
//! §4. `docs/metric.md` gives every equation, unit and default; `docs/architecture.md`
//! ("metric API") shows how the bake drives it:
//!
//! ```no_run
//! # use facetlod_metric::*;
//! # use facetlod_metric::image::Image;
//! # fn main() -> Result<(), MetricError> {
//! # let (r, rc, l, lc) = (Image::filled(64, 64, 0.5), Image::filled(64, 64, 1.0),
//! #     Image::filled(64, 64, 0.4), Image::filled(64, 64, 1.0));
//! let cells: Vec<Viewing> = [0.5, 1.0].iter().map(|&d| Viewing::new(d, 100.0)).collect();
//! let plan = MetricPlan::new(64, 64, &cells, MetricSettings::default())?; // once per window size
//! let mut scratch = plan.scratch();                                      // once per thread
//! let reference = plan.prepare_reference(&r, &rc, &mut scratch)?;        // once per view
//! let mut p = [0.0; 2];
//! plan.compare(&reference, &l, &lc, &mut scratch, &mut p)?;               // per LOD: p[cell]
//! # Ok(()) }
//! ```

mod aggregate;
mod cell;
mod channels;
mod contrast;
mod csf;
mod fft;
mod filter;
pub mod image;
mod masking;
mod nonlinearity;
mod plan;
mod pooling;
mod psychometric;
pub mod spectrum;
mod viewing;

use serde::{Deserialize, Serialize};

use crate::image::Image;

pub use aggregate::{Aggregator, Probabilities};
pub use cell::{Cell, Evaluation};
pub use channels::{ChannelBank, BAND_CENTRES_CPD, CHANNELS, ORIENTATIONS};
pub use contrast::{faceting_contrast, reference_contrast, Footprint};
pub use csf::{Csf, CsfParams};
pub use fft::size::{fast_size, min_padding, smooth_size};
pub use fft::{SignalPlan, Spectrum, Workspace};
pub use filter::CsfFilter;
pub use masking::{MaskingMap, DEFAULT_MASKING_EXPONENT};
pub use plan::{MetricPlan, Reference, Scratch, StageTimes};
pub use pooling::{GaussianPool, PoolScratch};
pub use psychometric::{DEFAULT_ALPHA, DEFAULT_BETA};
pub use viewing::{pixels_per_degree, Viewing, DEFAULT_PIXEL_PITCH_M};

/// Default pooling σ in degrees of visual angle (SPEC §2.9).
pub const DEFAULT_POOLING_SIGMA_DEG: f64 = 0.3;

/// Errors of the metric. The metric reads no files: callers add which file/view it was.
#[derive(Debug, thiserror::Error)]
pub enum MetricError {
    /// An input image has the wrong size.
    #[error("{what}: expected {expected:?} pixels (width, height), found {found:?}")]
    SizeMismatch {
        /// Which input.
        what: &'static str,
        /// Expected (width, height).
        expected: (usize, usize),
        /// Found (width, height).
        found: (usize, usize),
    },
    /// An input image has a NaN or infinite pixel.
    #[error("{what}: non-finite value {value} at pixel ({x}, {y})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Column.
        x: usize,
        /// Row.
        y: usize,
        /// The value.
        value: f32,
    },
    /// A parameter is out of range or not finite.
    #[error("metric parameter {name} = {value} is out of range")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A zero-sized image.
    #[error("empty image (zero width or height)")]
    EmptyImage,
    /// A spectrum, workspace or filter from a different plan size.
    #[error("{what} was made for (width, height, padded width, padded height) {found:?}, the plan is {expected:?}")]
    PlanMismatch {
        /// Which object.
        what: &'static str,
        /// The plan's dimensions.
        expected: (usize, usize, usize, usize),
        /// The object's dimensions.
        found: (usize, usize, usize, usize),
    },
    /// The plan pads less than half a degree for this viewing (SPEC §2.6).
    #[error("plan pads {padding} px but this viewing needs at least {needed} px (half a degree)")]
    InsufficientPadding {
        /// The plan's padding.
        padding: usize,
        /// `ceil(ppd/2)`.
        needed: usize,
    },
    /// An explicit padded frame smaller than the image ([`SignalPlan::padded_to`]).
    #[error("a {frame:?} px frame cannot hold a {image:?} px image")]
    FrameTooSmall {
        /// The frame's (width, height).
        frame: (usize, usize),
        /// The image's (width, height).
        image: (usize, usize),
    },
    /// The FFT library rejected its input.
    #[error("FFT failed: {0}")]
    Fft(#[from] realfft::FftError),
}

/// Settings of the metric beyond the viewing condition (SPEC §2.7–2.9 defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricSettings {
    /// Psychometric threshold α in threshold units (SPEC §2.8, default 1).
    pub alpha: f64,
    /// Psychometric slope β (SPEC §2.8, default 3.5).
    pub beta: f64,
    /// Contrast masking by the reference (SPEC §2.7, default off).
    pub masking: bool,
    /// Masking exponent (SPEC §2.7, default 0.7).
    pub masking_exponent: f64,
    /// σ of the `detect` pooling Gaussian in degrees (SPEC §2.9, default 0.3°).
    pub pooling_sigma_deg: f64,
    /// Opt-in, with `masking`: mask within the channels of a log-Gabor bank and sum the
    /// probabilities across them (`channels`) instead of SPEC §2.7's single channel.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub masking_channels: bool,
    /// The per-view aggregator a plan's [`MetricPlan::compare`] reports (SPEC §2.9, default
    /// `detect`).
    pub aggregator: Aggregator,
}

impl Default for MetricSettings {
    fn default() -> Self {
        Self {
            alpha: DEFAULT_ALPHA,
            beta: DEFAULT_BETA,
            masking: false,
            masking_exponent: DEFAULT_MASKING_EXPONENT,
            pooling_sigma_deg: DEFAULT_POOLING_SIGMA_DEG,
            masking_channels: false,
            aggregator: Aggregator::Detect,
        }
    }
}

impl MetricSettings {
    /// Checks α, β > 0, exponent ≥ 0, σ ≥ 0, all finite.
    pub fn validate(&self) -> Result<(), MetricError> {
        let bad = |name: &'static str, value: f64| MetricError::InvalidParameter { name, value };
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(bad("alpha", self.alpha));
        }
        if !(self.beta.is_finite() && self.beta > 0.0) {
            return Err(bad("beta", self.beta));
        }
        if !(self.masking_exponent.is_finite() && self.masking_exponent >= 0.0) {
            return Err(bad("masking_exponent", self.masking_exponent));
        }
        if !(self.pooling_sigma_deg.is_finite() && self.pooling_sigma_deg >= 0.0) {
            return Err(bad("pooling_sigma_deg", self.pooling_sigma_deg));
        }
        Ok(())
    }
}

/// One-call evaluation of one view for the CLI and pictures: a [`MetricPlan`] for this image
/// size and viewing, the reference prepared, one comparison with every aggregator and the maps.
/// A bake should keep the plan and the prepared reference instead (see the module docs).
pub fn evaluate(
    reference_value: &Image,
    reference_coverage: &Image,
    lod_value: &Image,
    lod_coverage: &Image,
    viewing: &Viewing,
    settings: &MetricSettings,
) -> Result<Evaluation, MetricError> {
    let (w, h) = (reference_value.width(), reference_value.height());
    let plan = MetricPlan::new(w, h, std::slice::from_ref(viewing), *settings)?;
    let mut scratch = plan.scratch();
    let reference = plan.prepare_reference(reference_value, reference_coverage, &mut scratch)?;
    plan.compare_maps(&reference, lod_value, lod_coverage, 0, &mut scratch)
}

#[cfg(test)]
mod tests;
