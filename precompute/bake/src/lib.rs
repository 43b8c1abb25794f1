//! facetlod's offline bake: load a model and its LOD chain, ray-trace the faceting signal from
//! 24 views, measure its visibility with Qu & Meyer's perceptual metric ([`facetlod_metric`],
//! re-exported as [`metric`]), and write a table that the `facetlod-runtime` crate reads in place.
//!
//! One module per pipeline stage (see `docs/architecture.md`):
//! [`scene`] → [`lod`] → [`camera`] → [`render`] → [`metric`] → [`bake`], and [`tune`] and
//! [`export`] on the baked table. The `facetlod` binary (package `facetlod`) is a thin command line over them.
//!
//! ```no_run
//! use facetlod_bake::bake::{self, config::Preset, ChainSource, NoProgress};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let chain = bake::load_chain(&ChainSource::Demo, &Default::default())?;
//! let settings = Preset::Preview.settings();
//! let baked = bake::bake_chain("demo", &chain, &settings, [0; 32], 0, &NoProgress)?;
//! std::fs::write("demo.facetlod", &baked.bytes)?;
//! # Ok(()) }
//! ```

pub mod bake;
pub mod camera;
pub mod chain;
pub mod config;
pub mod engine;
pub mod error;
pub mod export;
pub mod generate;
pub mod hiding;
pub mod parts;
pub mod procedural;
pub mod progress;
pub mod render;
pub mod scene;
pub mod score;
pub mod tune;
pub mod write;

#[cfg(any(test, feature = "test-util"))]
pub mod test_util;

/// The perceptual metric (the `facetlod-metric` crate).
pub use facetlod_metric as metric;
/// The single-channel image shared by the renderer and the metric.
pub use facetlod_metric::image;
