//! facetlod's offline bake: load a model and its LOD chain, ray-trace the faceting signal from
//! 24 views, measure its visibility with Qu & Meyer's perceptual metric, and write a table
//! that the `facetlod-runtime` crate reads in place.
//!
//! One module per pipeline stage (see `docs/architecture.md`):
//! [`scene`] → [`lod`] → [`camera`] → [`render`] → [`metric`] → [`bake`], with [`cli`] on top.

pub mod bake;
pub mod camera;
pub mod cli;
pub mod figure;
pub mod image;
pub mod lod;
pub mod metric;
pub mod procedural;
pub mod render;
pub mod scene;
pub mod tune;
