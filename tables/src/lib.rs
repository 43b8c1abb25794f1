//! The facetlod LOD visibility table: a fixed, versioned, little-endian binary layout that is read in
//! place from a `&[u8]` (SPEC §3). The byte-level layout is in `docs/table-format.md`.
//!
//! A table holds, for every LOD and every grid cell of (light level L in cd/m², observer distance d in
//! metres, camera distance D in bounding radii), the probability that the LOD's faceting is visible
//! (Qu & Meyer, "Faceting Artifact Analysis", eq. 3 pooled per SPEC §2.9–2.10), stored as a u16 unorm
//! `round(P · 65535)`. One grid cell's values for all LODs are adjacent (LOD fastest-varying), so one
//! interpolation corner is one short run of bytes. Optionally the table also keeps the 24 per-view values
//! (views in the order of [`VIEW_DIRECTIONS`]) after the view aggregate, which is always present.
//!
//! * [`Table::open`] validates a table (size, magic, version — only version 2 is read; version 1 tables
//!   give [`TableError::UnsupportedVersion`] and must be rebaked —, whole-file xxh3-64 checksum, dimensions,
//!   metadata, axes), decodes its metadata once and then reads it in place; it never allocates and
//!   never panics.
//! * `write_table` (feature `std`) builds the bytes from a `TableInput` and refuses invalid input
//!   with a `WriteError`.
//!
//! Limits: 1 ..= [`MAX_AXIS_LEN`] (32) points per axis and 1 ..= [`MAX_LODS`] (16) LODs, what the
//! runtime's fixed-length bracket and all-LODs-at-once evaluation handle; the writer refuses larger
//! input and the reader larger tables ([`TableError::OverLimit`]).
//!
//! ```
//! # #[cfg(feature = "std")] {
//! use facetlod_tables::{write_table, Metadata, Table, TableInput};
//! let input = TableInput {
//!     light: vec![10.0, 100.0],
//!     observer: vec![0.5],
//!     camera: vec![2.0, 8.0],
//!     triangle_counts: vec![1000, 100],
//!     metadata: Metadata::default(),
//!     // index ((light · n_obs + obs) · n_cam + cam) · n_lods + lod
//!     probabilities: vec![0.0, 0.9, 0.0, 0.2, 0.0, 1.0, 0.0, 0.5],
//!     per_view: None,
//! };
//! let bytes = write_table(&input).unwrap();
//! let table = Table::open(&bytes).unwrap();
//! assert_eq!(table.lod_count(), 2);
//! // stored as round(0.5 · 65535) = 32768
//! assert_eq!(table.probability(None, 1, 0, 1, 1), Some(32768.0 / 65535.0));
//! # }
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(feature = "std")]
extern crate std;

mod grid;
mod layout;
mod meta;
mod reader;
mod views;
#[cfg(feature = "std")]
mod writer;

pub use grid::Grid;
pub use layout::{
    CHECKSUM_SIZE, FLAG_PER_VIEW, FORMAT_VERSION, HEADER_SIZE, MAGIC, MAX_AXIS_LEN, MAX_FILE_SIZE,
    MAX_LODS,
};
pub use meta::{
    Aggregator, LightDirection, Metadata, PerlinTexture, Shading, UnknownName, ViewAggregation,
    ALL_VIEWS, REFINEMENT_CONVERGED, REFINEMENT_EXACT, REFINEMENT_NONE, REFINEMENT_SPEC,
};
pub use reader::{Axis, Table, TableError};
pub use views::{view_directions, VIEW_COUNT, VIEW_DIRECTIONS};
#[cfg(feature = "std")]
pub use writer::read_file;
#[cfg(feature = "std")]
pub use writer::{write_table, AxisName, TableInput, WriteError};
