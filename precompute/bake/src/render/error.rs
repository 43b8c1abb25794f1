//! The errors of building a renderer and of rendering.

use super::{noise, Light};
use crate::scene::ModelError;

/// Errors from building a renderer or rendering.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// A solid texture setting out of range.
    #[error(
        "solid texture {0:?}: frequency must be finite and > 0, contrast in [0, 1], stretch finite"
    )]
    BadSolidTexture(noise::PerlinTexture),
    /// The model has no (non-degenerate) triangle to trace.
    #[error("model '{model}' has no renderable triangle ({dropped} zero-area triangles dropped)")]
    NoTriangles {
        /// Model name.
        model: String,
        /// Zero-area triangles dropped.
        dropped: usize,
    },
    /// The model is inconsistent ([`Model::check`](crate::scene::Model::check)) or has a non-finite normal or UV.
    #[error("model '{model}': {source}")]
    Model {
        /// Model name.
        model: String,
        /// What is wrong.
        #[source]
        source: ModelError,
    },
    /// A texture's texel array does not match its size.
    #[error(
        "model '{model}': texture of material {material} is {width}×{height} but has {len} texels"
    )]
    BadTexture {
        /// Model name.
        model: String,
        /// Material index.
        material: usize,
        /// Texture width.
        width: u32,
        /// Texture height.
        height: u32,
        /// Number of texels.
        len: usize,
    },
    /// A material's base luminance is NaN or infinite.
    #[error(
        "render settings: model '{model}': material {material} has a non-finite base luminance"
    )]
    NonFiniteLuminance {
        /// Model name.
        model: String,
        /// Material index.
        material: usize,
    },
    /// The light direction is not finite or is zero.
    #[error("render settings: light direction {light:?} must be finite and non-zero")]
    BadLight {
        /// The light.
        light: Light,
    },
    /// `samples_per_axis` is 0 or more than [`MAX_SAMPLES_PER_AXIS`](super::MAX_SAMPLES_PER_AXIS).
    #[error("render settings: samples_per_axis = {samples} must be in 1..={max}")]
    SamplesOutOfRange {
        /// The samples per axis asked for.
        samples: u32,
        /// [`MAX_SAMPLES_PER_AXIS`](super::MAX_SAMPLES_PER_AXIS).
        max: u32,
    },
    /// The background or the ambient term is NaN or infinite.
    #[error("render settings: background ({background}) and ambient ({ambient}) must be finite")]
    NonFiniteShading {
        /// The background value.
        background: f32,
        /// The ambient term.
        ambient: f32,
    },
    /// The stopping rule's tolerance is negative or not finite.
    #[error("render settings: edge tolerance = {0} must be finite and ≥ 0")]
    EdgeToleranceOutOfRange(f64),
    /// `S_edge` is 0 or more than [`MAX_EDGE_SAMPLES`](super::MAX_EDGE_SAMPLES) where refinement needs it.
    #[error("render settings: edge samples = {samples} must be in 1..={max}")]
    EdgeSamplesOutOfRange {
        /// The edge samples asked for.
        samples: u32,
        /// [`MAX_EDGE_SAMPLES`](super::MAX_EDGE_SAMPLES).
        max: u32,
    },
    /// A render to refine is not the camera window's size.
    #[error(
        "render settings: refinement of a {width}×{height} render with a {window}×{window} \
         camera window"
    )]
    RenderSizeMismatch {
        /// The render's width.
        width: usize,
        /// The render's height.
        height: usize,
        /// The camera window's side N.
        window: usize,
    },
    /// A pixel to refine is outside the camera window.
    #[error("render settings: pixel {pixel} is outside the {window}×{window} window")]
    PixelOutsideWindow {
        /// The pixel index (row-major).
        pixel: u32,
        /// The camera window's side N.
        window: usize,
    },
    /// A chain refinement with a different number of renderers and renders.
    #[error("render settings: {renderers} renderers for {renders} renders")]
    RendererCountMismatch {
        /// Renderers given.
        renderers: usize,
        /// Renders given.
        renders: usize,
    },
}
