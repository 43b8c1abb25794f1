//! When an (LOD, reference) pair goes on to more points: the discontinuity test of its first
//! stage and the stopping rule on the block standard error of its mean difference.

use super::MAX_EDGE_SAMPLES;
use crate::camera::Camera;
use crate::render::RenderError;

/// Second stage of the refinement: an (LOD, reference) pair goes on to all `S_edge` points in
/// a pixel where their per-sample differences span more than this (SPEC §1 uses the same
/// 0.025 for pixel differences in its rule).
pub const EDGE_DIFFERENCE: f32 = 0.025;
/// Default tolerance of the stopping rule ([`EdgeSampling::tolerance`]): a (reference, LOD)
/// pair whose difference is discontinuous in a pixel stops doubling its points once the standard
/// error of its mean difference, estimated from 8 blocks of its points, is at most this
/// (in units of `v`, scaled down for small objects by [`EdgeSampling::tolerance_at`]).
pub const DEFAULT_EDGE_TOLERANCE: f64 = 0.008;
/// Largest stopping tolerance accepted.
pub const MAX_EDGE_TOLERANCE: f64 = 1.0;
/// Projected radius (pixels) from which the stopping rule uses all of its tolerance.
pub const CONVERGED_RADIUS_PX: f64 = 180.0;

/// Samples of the first refinement stage for `S_edge` samples: `S_edge / 8`, 1 to 128.
pub fn first_stage_samples(edge_samples: u32) -> u32 {
    (edge_samples / 8).clamp(1, 128).min(edge_samples)
}

/// Whether the first-stage samples of the reference `r` and an LOD `l` of one pixel show a
/// discontinuity of their difference: a sample where one hits and the other misses, or a
/// difference `v_ref − v_lod` whose values over the pixel's samples span more than
/// [`EDGE_DIFFERENCE`] (two different surfaces, a silhouette, a facet edge). A difference that
/// is smooth over the pixel is measured by the first stage's stratified points already.
pub(super) fn difference_is_discontinuous(r: (&[f32], &[bool]), l: (&[f32], &[bool])) -> bool {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for ((rv, rh), (lv, lh)) in r.0.iter().zip(r.1).zip(l.0.iter().zip(l.1)) {
        if rh != lh {
            return true;
        }
        let d = rv - lv;
        lo = lo.min(d);
        hi = hi.max(d);
    }
    hi - lo > EDGE_DIFFERENCE
}

/// Blocks of a stage's points in the stopping rule.
pub(super) const BLOCKS: usize = 8;

/// Whether a pair's difference has converged over its `n` points: the standard error of the
/// mean difference `v_ref − v_lod`, estimated from the spread of its means over [`BLOCKS`]
/// consecutive blocks of `n / BLOCKS` points (each block a (0, m, 2)-net of the scrambled
/// sequence when `n` is a power of two), is at most `tolerance`. The blocks of a
/// net are stratified together, so the estimate over all `n` points errs less than this.
pub(super) fn converged(reference: &[f32], lod: &[f32], tolerance: f64) -> bool {
    let n = reference.len().min(lod.len());
    let size = n / BLOCKS;
    if size == 0 || tolerance <= 0.0 {
        return false;
    }
    let mut means = [0.0f64; BLOCKS];
    for (b, mean) in means.iter_mut().enumerate() {
        let r = b * size..(b + 1) * size;
        let d: f64 = reference[r.clone()]
            .iter()
            .zip(&lod[r])
            .map(|(&a, &b)| f64::from(a) - f64::from(b))
            .sum();
        *mean = d / size as f64;
    }
    let mean = means.iter().sum::<f64>() / BLOCKS as f64;
    let var =
        means.iter().map(|m| (m - mean) * (m - mean)).sum::<f64>() / (BLOCKS * (BLOCKS - 1)) as f64;
    var <= tolerance * tolerance
}

/// How an edge pixel's value and coverage are found ([`EdgeSampling::coverage`]).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Coverage {
    /// Point samples: the progressive Sobol' stages of [`refine_chain`](super::refine_chain)
    /// (refinement rules 1 and 2).
    #[default]
    Sampled,
    /// Exact where the pixel's triangles are few enough: the visible fragments clipped to the
    /// pixel square, their shading integrated (module `exact`); the rest sampled (rule 3).
    Exact,
}

impl Coverage {
    /// Every name, as configurations and command lines spell them.
    pub const NAMES: &'static [&'static str] = &["sampled", "exact"];

    /// The name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Sampled => "sampled",
            Self::Exact => "exact",
        }
    }

    /// Whether point samples only (serde's `skip_serializing_if`).
    pub fn is_sampled(&self) -> bool {
        *self == Self::Sampled
    }
}

impl std::fmt::Display for Coverage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Coverage {
    type Err = facetlod_tables::UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "sampled" => Ok(Self::Sampled),
            "exact" => Ok(Self::Exact),
            _ => Err(facetlod_tables::UnknownName {
                kind: "coverage rule",
                expected: Self::NAMES,
            }),
        }
    }
}

/// How [`refine_chain`](super::refine_chain) samples edge pixels: `S_edge` and the stopping rule's tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeSampling {
    /// `S_edge`: the most points of an edge pixel (0: no refinement).
    pub samples: u32,
    /// The stopping rule's tolerance (units of `v`) for an object of projected radius at least
    /// [`CONVERGED_RADIUS_PX`]; 0 takes every discontinuous pair to all `samples`
    /// (rule 1, [`facetlod_tables::REFINEMENT_SPEC`]).
    pub tolerance: f64,
    /// Exact or sampled edge pixels; sampled ones follow `samples` and `tolerance`.
    pub coverage: Coverage,
}

impl EdgeSampling {
    /// `samples` points with the default stopping rule ([`DEFAULT_EDGE_TOLERANCE`]).
    pub fn new(samples: u32) -> Self {
        Self {
            samples,
            tolerance: DEFAULT_EDGE_TOLERANCE,
            coverage: Coverage::default(),
        }
    }

    /// `samples` points, every discontinuous pair to all of them (no stopping rule).
    pub fn exhaustive(samples: u32) -> Self {
        Self {
            samples,
            tolerance: 0.0,
            coverage: Coverage::Sampled,
        }
    }

    /// The stopping rule's tolerance at `camera`: [`Self::tolerance`] for an object of
    /// projected radius `r_px` ≥ [`CONVERGED_RADIUS_PX`], scaled by `(r_px / 180)²` below. A
    /// small object's faceting signal is a few pixels, each of which weighs in the pooled
    /// response, so their error must be smaller (measured: `docs/rendering.md`, "Stopping
    /// rule").
    pub fn tolerance_at(&self, camera: &Camera) -> f64 {
        self.tolerance * tolerance_scale(camera.projected_radius_px())
    }
}

/// The share of the stopping rule's tolerance an object of projected radius `r_px` gets:
/// `min(1, r_px / CONVERGED_RADIUS_PX)²` ([`EdgeSampling::tolerance_at`]).
pub fn tolerance_scale(r_px: f64) -> f64 {
    let s = (r_px / CONVERGED_RADIUS_PX).min(1.0);
    s * s
}

pub(super) fn check_samples(samples: u32) -> Result<(), RenderError> {
    if samples == 0 || samples > MAX_EDGE_SAMPLES {
        return Err(RenderError::EdgeSamplesOutOfRange {
            samples,
            max: MAX_EDGE_SAMPLES,
        });
    }
    Ok(())
}

impl EdgeSampling {
    /// Checks `S_edge` (1 to [`MAX_EDGE_SAMPLES`]) and the tolerance (finite, ≥ 0).
    pub(super) fn check(&self) -> Result<(), RenderError> {
        check_samples(self.samples)?;
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(RenderError::EdgeToleranceOutOfRange(self.tolerance));
        }
        Ok(())
    }
}
