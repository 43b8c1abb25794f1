//! Optional contrast masking by the reference's own content (Qu & Meyer §4's texture masking;
//! SPEC §2.7; Daly 1993's threshold elevation in its simplest form): with `c_m` the CSF-filtered
//! reference contrast `3·(r_ref − mean r_ref)`, `c ← c / max(1, |c_m|)^0.7`. The divisor depends
//! on the reference and the viewing condition only, so one [`MaskingMap`] per (view, camera
//! distance, light, observer distance) serves every LOD.

use std::sync::Arc;

use super::channels::{ChannelBank, CHANNELS};
use super::MetricError;
use crate::fft::{Spectrum, Workspace};
use crate::filter::CsfFilter;

/// Default masking exponent (SPEC §2.7).
pub const DEFAULT_MASKING_EXPONENT: f64 = 0.7;

/// Per-pixel factors `max(1, |c_m|)^(−exponent)` for one reference and one filter.
#[derive(Clone, Debug, PartialEq)]
///
/// With a channel bank ([`MaskingMap::new`]'s `bank`) the factors are per channel, from the masker's
/// envelope in each (`channels` module): `CHANNELS` maps, channel-major.
pub struct MaskingMap {
    width: usize,
    height: usize,
    factor: Vec<f32>,
    bank: Option<Arc<ChannelBank>>,
}

impl MaskingMap {
    /// Filters the reference's own contrast spectrum with `filter` and derives the factors:
    /// per pixel from `|c_m|` (SPEC §2.7), or with `bank` (built for `filter`; see the
    /// `channels` module) per channel, `max(1, m_k)^(−exponent)` from the masker's envelope
    /// `m_k` in each channel.
    pub fn new(
        filter: &CsfFilter,
        reference_spectrum: &Spectrum,
        exponent: f64,
        bank: Option<Arc<ChannelBank>>,
        ws: &mut Workspace,
    ) -> Result<Self, MetricError> {
        check_exponent(exponent)?;
        let masker = match &bank {
            Some(b) => b.envelopes(filter, reference_spectrum, ws)?,
            None => filter
                .filter(reference_spectrum, ws)?
                .iter()
                .map(|c| c.abs())
                .collect(),
        };
        Ok(Self::elevation(filter, masker, exponent, bank))
    }

    /// SPEC §2.7's elevation `1 / max(1, m)^exponent` of the masker `m` (`|c_m|`, or a
    /// channel's envelope), in place.
    fn elevation(
        filter: &CsfFilter,
        mut factor: Vec<f32>,
        exponent: f64,
        bank: Option<Arc<ChannelBank>>,
    ) -> Self {
        let e = exponent as f32;
        for f in &mut factor {
            *f = f.max(1.0).powf(-e);
        }
        Self {
            width: filter.plan().width(),
            height: filter.plan().height(),
            factor,
            bank,
        }
    }

    /// The channel bank of a per-channel map (`None`: SPEC §2.7's single channel).
    pub fn bank(&self) -> Option<&ChannelBank> {
        self.bank.as_deref()
    }

    /// Channel `k`'s factors of a per-channel map, row-major (`None` past the last channel or
    /// for a single-channel map).
    pub fn channel_factors(&self, k: usize) -> Option<&[f32]> {
        let n = self.width * self.height;
        (self.bank.is_some() && k < CHANNELS).then(|| &self.factor[k * n..(k + 1) * n])
    }

    /// Row-major per-pixel factors (≤ 1); per channel, channel-major, with a bank.
    pub fn factors(&self) -> &[f32] {
        &self.factor
    }

    /// Image size.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }
}

fn check_exponent(exponent: f64) -> Result<(), MetricError> {
    if exponent.is_finite() && exponent >= 0.0 {
        Ok(())
    } else {
        Err(MetricError::InvalidParameter {
            name: "masking_exponent",
            value: exponent,
        })
    }
}
