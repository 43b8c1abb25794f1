//! Perceptual LOD selection at run time from a facetlod table (SPEC §4): `no_std`, no `alloc`, no
//! `unsafe`, no panics.
//!
//! The table (written by the `facetlod` bake, format in `docs/table-format.md`) gives, for each LOD and
//! each grid point of light level L (cd/m²), observer distance d (m) and camera distance D (bounding radii
//! at the table's reference projection), the probability that the LOD's faceting is visible (Qu & Meyer,
//! "Faceting Artifact Analysis", eq. 3, pooled per SPEC §2). A renderer opens the table once, converts
//! each object's distance to D with [`Selector::camera_distance`], and asks for the coarsest LOD whose
//! probability is at most a threshold:
//!
//! ```
//! use facetlod_runtime::{Hysteresis, Query, Selector};
//! # use facetlod_tables::{write_table, Metadata, TableInput};
//! # // A 2-LOD table over L ∈ {10, 100}, d ∈ {0.5}, D ∈ {2, 8}; a bake writes real ones.
//! # let bytes = write_table(&TableInput {
//! #     light: vec![10.0, 100.0], observer: vec![0.5], camera: vec![2.0, 8.0],
//! #     triangle_counts: vec![5000, 500], metadata: Metadata::default(),
//! #     probabilities: vec![0.0, 0.6, 0.0, 0.1, 0.0, 0.9, 0.0, 0.3], per_view: None,
//! # }).unwrap();
//! // `bytes` can be a `static` from `include_bytes!`; opening checks it and never allocates.
//! let selector = Selector::open(&bytes)?;
//!
//! // An object of world radius 1.5 m, 9 m from a camera with a 70° vertical FOV on a 1440-px viewport.
//! let d_ref = selector.camera_distance(9.0, 1.5, 70f32.to_radians(), 1440.0);
//! let query = Query::new(100.0, 0.5, d_ref); // 100 cd/m², viewer 0.5 m from the screen
//! let choice = selector.select(&query, 0.5); // coarsest LOD with P(visible) ≤ 0.5
//! assert_eq!(choice.lod, 1);
//! assert!(choice.probability <= 0.5 && !choice.outside_grid);
//!
//! // Per object, keep 4 bytes of state so the choice does not flicker near a switch point.
//! let mut state = Hysteresis::new();
//! assert_eq!(state.select(&selector, &query, 0.5, 0.05).lod, 1);
//! # Ok::<(), facetlod_runtime::Error>(())
//! ```
//!
//! Another display than the table's (a 4K monitor, a TV, a phone) converts by equal pixels per
//! degree with [`Display`] and [`Selector::display_query`] (SPEC §4).
//!
//! Bad input never panics: see [`Selector::select`], [`Selector::probability`], [`Projection`] and
//! [`Hysteresis::select`] for what NaN, infinite, zero and negative values give. Per-view tables are
//! selected on the *nearest* of the 24 views to [`Query::view_direction`] (see `docs/runtime.md`).
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod display;
mod hysteresis;
mod ln;
mod projection;
mod selector;
mod switch;
pub mod viewing;

pub use display::Display;
/// The error of [`Selector::open`]: why bytes are not a valid table (`Copy`, `Display`,
/// `core::error::Error`).
pub use facetlod_tables::TableError as Error;
pub use facetlod_tables::{
    view_directions, Aggregator, Axis, LightDirection, Metadata, Shading, Table, ViewAggregation,
    VIEW_COUNT, VIEW_DIRECTIONS,
};
pub use hysteresis::Hysteresis;
pub use projection::{camera_distance_in_radii, Projection};
pub use selector::{Estimate, Query, Selection, Selector};
pub use switch::{Switches, SWITCH_SWEEP_STEPS};
