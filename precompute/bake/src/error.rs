//! The library's error: what failed (loading, rendering, the metric, writing), naming the file
//! or the model and the camera distance. Every stage returns it, so a job's failure reads the same
//! wherever it happened.

use std::path::PathBuf;

use crate::bake::hash;
use crate::chain::LodError;
use crate::engine::memory;
use crate::write;

/// Why a bake failed. Messages name the file and the part.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// Loading a model or building its LODs (the message names the file).
    #[error(transparent)]
    Lod(#[from] LodError),
    /// A model without LODs to compare and without a separate reference.
    #[error(
        "{}: no LODs to compare: give --lod FILE…, --generate-lods RATIOS, or a model with \
         *_LODn nodes or MSFT_lod",
        model.display()
    )]
    NoLods {
        /// LOD 0's file.
        model: PathBuf,
    },
    /// A generated LOD's file would replace a file facetlod did not write.
    #[error(
        "{}: exists and was not written by facetlod; the bake would write a generated LOD \
         there: move it, or choose another output",
        path.display()
    )]
    LodFileExists {
        /// The file.
        path: PathBuf,
    },
    /// A chain without models (only a [`crate::chain::Chain`] built by hand can be empty).
    #[error("{name}: the LOD chain is empty")]
    EmptyChain {
        /// The job's name.
        name: String,
    },
    /// Reading a file for the content hash.
    #[error(transparent)]
    Hash(#[from] hash::HashError),
    /// Rendering.
    #[error("rendering {model}")]
    Render {
        /// The model (LOD name).
        model: String,
        /// The cause.
        #[source]
        source: crate::render::RenderError,
    },
    /// A camera of the grid cannot be placed.
    #[error("{model}: placing the camera at D = {distance}")]
    Camera {
        /// The job's name.
        model: String,
        /// The camera distance (bounding radii).
        distance: f64,
        /// The cause.
        #[source]
        source: crate::camera::CameraError,
    },
    /// A chain built by hand whose names do not match its LODs.
    #[error("{name}: the chain has {lods} LODs but {names} names")]
    InconsistentChain {
        /// The job's name.
        name: String,
        /// LODs in the chain.
        lods: usize,
        /// Names in the chain.
        names: usize,
    },
    /// More LODs than the table format holds.
    #[error("{name}: {count} LODs is more than the table format's {max}")]
    TooManyLods {
        /// The job's name.
        name: String,
        /// LODs in the chain.
        count: usize,
        /// [`facetlod_tables::MAX_LODS`].
        max: usize,
    },
    /// The metric.
    #[error("{model}: the metric at D = {distance}")]
    Metric {
        /// The model (LOD name).
        model: String,
        /// The camera distance (bounding radii).
        distance: f64,
        /// The cause.
        #[source]
        source: crate::metric::MetricError,
    },
    /// The table writer refused the data.
    #[error("{path}: cannot build the table")]
    Table {
        /// The output file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: facetlod_tables::WriteError,
    },
    /// Writing the table.
    #[error(transparent)]
    Write(#[from] write::WriteError),
    /// The output file is one of the inputs (a typo in `-o` would replace a model).
    #[error(
        "{}: the output table would replace the input {}; choose another output",
        output.display(),
        input.display()
    )]
    OutputIsInput {
        /// The output.
        output: PathBuf,
        /// The input it names.
        input: PathBuf,
    },
    /// A part of a split bake (`--part K/N`).
    #[error(transparent)]
    Part(#[from] crate::parts::PartError),
    /// The thread pool.
    #[error("cannot start {0} worker threads")]
    Threads(usize),
    /// The bake's estimated peak memory is over the limit ([`memory::plan`]).
    #[error("{name}: {over}")]
    Memory {
        /// The job.
        name: String,
        /// The estimate and the limit.
        over: memory::OverLimit,
    },
}
