//! Converged box filtering of a chain's renders (SPEC §1, "Sampling").
//!
//! The faceting signal is the *difference* of two renders, so a sampler's error that does not
//! cancel between them is read as faceting: a silhouette that moves by 0.02 px flips whole
//! columns of a regular `s × s` grid and shows as a high-contrast line. A pixel's value must be
//! the average over its square, as converged MSAA/TAA shows it.
//!
//! SPEC §1 gives a rule that converges and allows any other that converges as well at no more
//! cost. This module's rule (version [`REFINEMENT_RULE`] in table headers) keeps SPEC's base and
//! its edge test, and makes the refinement progressive and per (reference, LOD) pair:
//!
//! 1. *Base*: the `s × s` grid of [`Renderer::render`], the same for every model.
//! 2. *Edge pixels* ([`edge_pixels`]): where, in the render of the reference or of any LOD, the
//!    base samples disagree on hit/miss or their values span more than [`EDGE_SPAN`]; then also
//!    their 8 neighbours. (SPEC's third test, reference and LOD pixel values differing by more
//!    than 0.025, is left to step 3: a difference that is smooth over a pixel is already
//!    measured by the base grid, and the discontinuities it would catch lie next to a pixel
//!    the first two tests flag.)
//! 3. *Refinement* ([`refine_chain`]): every edge pixel is rendered again for every model with
//!    the first `S_edge / 8` points of a per-pixel digitally shifted Sobol' (0, 2)-sequence
//!    (Sobol' 1967; every power-of-two prefix is a (0, m, 2)-net, like the Hammersley set SPEC
//!    names), the shift a hash of (view, camera distance, pixel) ([`PixelKey`]); where an LOD's
//!    difference to the reference is still discontinuous inside the pixel, that LOD and the
//!    reference double their points, up to `S_edge`, until the difference has converged (the
//!    stopping rule, [`EdgeSampling`]; with a tolerance of 0 they get all `S_edge` at once).
//!
//! The same points serve the reference and every LOD, whatever the thread count.
//! `docs/rendering.md` has the convergence curves and the cost.

mod candidates;
mod edges;
mod exact;
mod pixels;
mod points;
mod stages;
mod stopping;

use rayon::prelude::*;

use super::{Frame, Render, RenderError, RenderSettings, Renderer};
use crate::camera::Camera;
use candidates::tile_of;
use pixels::{PixelSamples, PIXELS_PER_TASK};
use stages::{chain_pixel, ChainScratch, PixelOut};

pub use edges::{dilate_edges, edge_pixels, seed_edges, EDGE_SPAN};
pub use points::{radical_inverse, sobol, PixelKey};
pub use stopping::{
    first_stage_samples, tolerance_scale, Coverage, EdgeSampling, CONVERGED_RADIUS_PX,
    DEFAULT_EDGE_TOLERANCE, EDGE_DIFFERENCE, MAX_EDGE_TOLERANCE,
};

/// Default `S_edge`: samples of each refined edge pixel. SPEC §1 suggests 256, which misses the
/// convergence requirement on the demo's table (docs/rendering.md, "Sampling").
pub const DEFAULT_EDGE_SAMPLES: u32 = 512;
/// Largest `S_edge` accepted.
pub const MAX_EDGE_SAMPLES: u32 = 4096;
/// Version of the edge rule recorded in table headers with the default stopping rule: 0 = no
/// refinement, 1 = SPEC §1's edge pixels refined progressively as [`refine_chain`] describes,
/// every discontinuous pair to all points (tolerance 0), 2 = the same with the stopping rule.
pub const REFINEMENT_RULE: u8 = facetlod_tables::REFINEMENT_CONVERGED;

/// Statistics of one refinement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Refinement {
    /// Edge pixels found by the rule (per model, summed over views).
    pub pixels: u64,
    /// Of those, the pixels where the reference went on to all `S_edge` samples (the rest
    /// stopped at the first stage or at a later one; see [`refine_chain`]).
    pub full_pixels: u64,
    /// Rays traced by the refinement, summed over the models.
    pub rays: u64,
    /// Of the edge pixels, those whose reference was resolved exactly ([`Coverage::Exact`]).
    pub exact_pixels: u64,
}

impl Refinement {
    /// Adds another refinement's counts.
    pub fn add(&mut self, other: Refinement) {
        self.pixels += other.pixels;
        self.full_pixels += other.full_pixels;
        self.rays += other.rays;
        self.exact_pixels += other.exact_pixels;
    }
}

/// Refines one view of a chain in place (SPEC §1's converged box filter), `renderers[m]`
/// drawing `renders[m]`, index 0 the reference. `samples` (`S_edge`) 0 leaves the base renders.
///
/// Progressive, with the same points on both sides of every difference:
/// 1. the edge pixels ([`edge_pixels`]) are rendered for every model with the first
///    [`first_stage_samples`] points (64 of 512) of a per-pixel scrambled Sobol'
///    (0, 2)-sequence;
/// 2. where LOD m's difference to the reference is discontinuous within the pixel (a sample
///    where one hits and the other misses, or per-sample differences spanning more than
///    [`EDGE_DIFFERENCE`]), LOD m and the reference double their points, up to `S_edge`, until
///    the block standard error of the mean difference is within `sampling`'s tolerance
///    ([`EdgeSampling::tolerance_at`]; tolerance 0: all `S_edge` points at once). Where the
///    reference went on further for another LOD, m is compared with the reference's estimate
///    over m's own points ([`ChainRefinement::reference_patches`]).
///
/// The scramble is a digital shift (XOR of the points' bits with a hash of (view, camera
/// distance, pixel), [`PixelKey`]), which keeps every prefix a (0, m, 2)-net; it plays the
/// part of SPEC §1's Cranley–Patterson rotation.
pub fn refine_chain(
    renderers: &[&Renderer],
    renders: &mut [Render],
    camera: &Camera,
    settings: &RenderSettings,
    key: PixelKey,
    sampling: EdgeSampling,
) -> Result<ChainRefinement, RenderError> {
    let samples = sampling.samples;
    if samples == 0 || renders.is_empty() {
        return Ok(ChainRefinement::default());
    }
    sampling.check()?;
    if renderers.len() != renders.len() {
        return Err(RenderError::RendererCountMismatch {
            renderers: renderers.len(),
            renders: renders.len(),
        });
    }
    let mut pixels = {
        let refs: Vec<&Render> = renders.iter().collect();
        edge_pixels(&refs)
    };
    if pixels.is_empty() {
        return Ok(ChainRefinement::default());
    }
    // Every model's frame is the camera's (checked against each render); one serves all.
    let frames = renderers
        .iter()
        .zip(renders.iter())
        .map(|(r, render)| r.frame(camera, settings, render, &pixels))
        .collect::<Result<Vec<_>, _>>()?;
    let models = renders.len();
    let ChainSamples {
        total,
        count,
        reference_at,
        exact,
    } = sample_chain(
        renderers,
        &frames[0],
        &mut pixels,
        key,
        sampling,
        camera,
        true,
    );
    let rays = count.iter().map(|&c| u64::from(c)).sum();
    // The reference's estimate over an LOD's points where the reference went on further for
    // another LOD: that LOD is compared with the same points as its own estimate.
    let mut patches = vec![Vec::new(); models];
    for (m, patch) in patches.iter_mut().enumerate().skip(1) {
        for (q, &p) in pixels.iter().enumerate() {
            let (r, l) = (q * models, q * models + m);
            let differs = if exact[r] {
                !exact[l]
            } else {
                count[r] > count[l]
            };
            if differs {
                let (value, coverage) = reference_at[l].estimate(count[l]);
                patch.push(Patch {
                    pixel: p,
                    value,
                    coverage,
                });
            }
        }
    }
    // Each model's estimate over its own points.
    for (q, &p) in pixels.iter().enumerate() {
        for (m, render) in renders.iter_mut().enumerate() {
            let i = q * models + m;
            let (value, coverage) = total[i].estimate(points_of(count[i], exact[i]));
            render.value.data_mut()[p as usize] = value;
            render.coverage.data_mut()[p as usize] = coverage;
        }
    }
    let full_pixels = (0..pixels.len())
        .filter(|&q| count[q * models] >= samples)
        .count();
    let exact_pixels = (0..pixels.len()).filter(|&q| exact[q * models]).count();
    Ok(ChainRefinement {
        stats: Refinement {
            pixels: pixels.len() as u64,
            full_pixels: full_pixels as u64,
            rays,
            exact_pixels: exact_pixels as u64,
        },
        reference_patches: patches,
    })
}

/// Every model's samples of the edge pixels `pixels` ([`refine_chain`]'s steps 1 and 2), which
/// it sorts tile by tile (row-major tiles, row-major pixels in each) so that consecutive pixels
/// share their tile's triangles ([`ChainScratch::tiles`]); each pixel's values do not depend on
/// the order. Indexed `q * models + m` for sorted pixel q and model m.
fn sample_chain(
    renderers: &[&Renderer],
    ctx: &Frame,
    pixels: &mut [u32],
    key: PixelKey,
    sampling: EdgeSampling,
    camera: &Camera,
    by_cells: bool,
) -> ChainSamples {
    let samples = sampling.samples;
    let models = renderers.len();
    let n = ctx.window.max(1);
    pixels.sort_unstable_by_key(|&p| (tile_of((p as usize % n, p as usize / n), n), p));
    let slots = pixels.len() * models;
    let mut total = vec![PixelSamples::default(); slots];
    let mut count = vec![0u32; slots];
    let mut reference_at = vec![PixelSamples::default(); slots];
    let mut exact = vec![false; slots];
    let chunk = PIXELS_PER_TASK * models;
    let stages = (
        first_stage_samples(samples),
        samples,
        sampling.tolerance_at(camera),
    );
    pixels
        .par_chunks(PIXELS_PER_TASK)
        .zip(total.par_chunks_mut(chunk))
        .zip(count.par_chunks_mut(chunk))
        .zip(reference_at.par_chunks_mut(chunk))
        .zip(exact.par_chunks_mut(chunk))
        // One scratch per rayon worker, reused from pixel to pixel.
        .for_each_init(
            || ChainScratch {
                by_cells,
                exact: sampling.coverage == Coverage::Exact,
                ..ChainScratch::new(models, samples)
            },
            |scratch, ((((ps, t), c), r), e)| {
                let per_pixel = t
                    .chunks_mut(models)
                    .zip(c.chunks_mut(models))
                    .zip(r.chunks_mut(models))
                    .zip(e.chunks_mut(models));
                for (&p, (((total, count), reference_at), exact)) in ps.iter().zip(per_pixel) {
                    let ij = (p as usize % n, p as usize / n);
                    let out = PixelOut {
                        total,
                        count,
                        reference_at,
                        exact,
                    };
                    chain_pixel(renderers, ctx, key, ij, stages, scratch, out);
                }
            },
        );
    ChainSamples {
        total,
        count,
        reference_at,
        exact,
    }
}

/// The points an estimate is over: an exact one's sums are the pixel's means already.
fn points_of(count: u32, exact: bool) -> u32 {
    if exact {
        1
    } else {
        count
    }
}

/// What [`sample_chain`] measured, per (edge pixel, model) slot.
struct ChainSamples {
    /// The model's samples over its own points.
    total: Vec<PixelSamples>,
    /// Its points.
    count: Vec<u32>,
    /// The reference's samples over the model's points.
    reference_at: Vec<PixelSamples>,
    /// Whether the slot's `total` is exact (no points).
    exact: Vec<bool>,
}

/// One LOD refined against the reference at given edge pixels ([`refine_pair`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PairRefinement {
    /// The reference's estimate of each edge pixel over the LOD's points.
    pub reference: Vec<Patch>,
    /// The LOD's estimate of each edge pixel, in the same order.
    pub lod: Vec<Patch>,
    /// Counts (the reference's rays are this pair's).
    pub stats: Refinement,
}

/// [`refine_chain`] for one (reference, LOD) pair at a chain's edge pixels `pixels` (from
/// [`edge_pixels`] of the whole chain, or [`seed_edges`] and [`dilate_edges`] one render at a
/// time), without the renders: the reference's and the LOD's estimate of each pixel, for a
/// caller that holds one LOD's render at a time. Bit for bit what [`refine_chain`] gives the
/// LOD and the reference as that LOD sees it (its render, or the reference patched with
/// [`ChainRefinement::reference_patches`]): a pair's stages depend only on its own two
/// models' samples, and the same points serve both. The reference is traced again for each
/// pair, so the rays of a chain are more than [`refine_chain`]'s.
pub fn refine_pair(
    renderers: [&Renderer; 2],
    camera: &Camera,
    settings: &RenderSettings,
    key: PixelKey,
    sampling: EdgeSampling,
    pixels: &[u32],
) -> Result<PairRefinement, RenderError> {
    let samples = sampling.samples;
    if samples == 0 || pixels.is_empty() {
        return Ok(PairRefinement::default());
    }
    sampling.check()?;
    let ctx = renderers[0].frame_at(camera, settings, pixels)?;
    let mut pixels = pixels.to_vec();
    let ChainSamples {
        total,
        count,
        reference_at,
        exact,
    } = sample_chain(&renderers, &ctx, &mut pixels, key, sampling, camera, true);
    let mut out = PairRefinement {
        reference: Vec::with_capacity(pixels.len()),
        lod: Vec::with_capacity(pixels.len()),
        stats: Refinement {
            pixels: pixels.len() as u64,
            full_pixels: 0,
            rays: count.iter().map(|&c| u64::from(c)).sum(),
            exact_pixels: 0,
        },
    };
    for (q, &pixel) in pixels.iter().enumerate() {
        // Both models trace the same stages: the reference's count is the LOD's, and its
        // estimate over them is `reference_at` (its exact one where the LOD's is exact too).
        let (r, l) = (2 * q, 2 * q + 1);
        out.stats.full_pixels += u64::from(count[r] >= samples);
        out.stats.exact_pixels += u64::from(exact[r]);
        let reference = reference_at[l].estimate(points_of(count[l], exact[l]));
        let lod = total[l].estimate(points_of(count[l], exact[l]));
        for ((value, coverage), list) in [(reference, &mut out.reference), (lod, &mut out.lod)] {
            list.push(Patch {
                pixel,
                value,
                coverage,
            });
        }
    }
    Ok(out)
}

/// One pixel of the reference as a particular LOD must see it (see [`ChainRefinement`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    /// Window pixel index `j · N + i`.
    pub pixel: u32,
    /// Box-filtered value.
    pub value: f32,
    /// Coverage.
    pub coverage: f32,
}

/// What [`refine_chain`] reports besides the refined renders.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChainRefinement {
    /// Counts.
    pub stats: Refinement,
    /// `reference_patches[m]` (m ≥ 1): pixels where the reference went on to all points but
    /// LOD m did not, with the reference's first-stage estimate. Compare LOD m with the
    /// reference render patched by these ([`ChainRefinement::reference_patches`]), so both sides of
    /// every difference use the same points. Empty for index 0.
    pub reference_patches: Vec<Vec<Patch>>,
}

impl ChainRefinement {
    /// The pixels where the reference went on to all points but model `m` did not, with the
    /// reference's first-stage estimate: compare model `m` with the reference patched by these
    /// (`facetlod_metric::Reference::with_pixels`). Empty for index 0 and when none.
    pub fn reference_patches(&self, m: usize) -> &[Patch] {
        self.reference_patches.get(m).map_or(&[], Vec::as_slice)
    }
}

#[cfg(test)]
mod tests;
