//! Big assets in parts: `--part K/N` bakes a deterministic share of the grid (by camera
//! distance) into a part file, and a merge joins the parts into the table, byte-identical to
//! the whole bake. The API is `facetlod_bake::parts` (feature `parts`); a build without it
//! raises `PartError` saying so.

use std::path::PathBuf;

use pyo3::prelude::*;

use facetlod_bake::bake::BakeJob;

use crate::options::BakeRunOptions;
use crate::report::Report;

#[cfg(feature = "parts")]
mod imp {
    use super::*;
    use crate::errors::{bake_error, one_line, PartError};
    use crate::progress::PyProgress;
    use facetlod_bake::bake::{self, BakeOptions};
    use facetlod_bake::parts::{self, Part};

    pub fn bake_part(
        py: Python<'_>,
        job: &BakeJob,
        opts: &BakeRunOptions,
        k: u32,
        n: u32,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<String> {
        let part = Part::parse(&format!("{k}/{n}"))
            .map_err(|e| PartError::new_err(format!("part {k}/{n}: {}", one_line(&e))))?;
        let options = BakeOptions {
            part: Some(part),
            ..opts.bake_options()
        };
        let progress = PyProgress::new(progress);
        let outcome = py.detach(|| bake::bake(job, &options, &progress));
        if let Some(e) = progress.take_error() {
            return Err(e);
        }
        outcome.map_err(|e| bake_error(&e))?;
        Ok(parts::part_output(&job.output, part).display().to_string())
    }

    pub fn merge(py: Python<'_>, job: &BakeJob, files: &[PathBuf]) -> PyResult<Report> {
        let started = std::time::Instant::now();
        py.detach(|| parts::merge_files(files, &job.output))
            .map_err(|e| PartError::new_err(one_line(&e)))?;
        let hash = bake::existing_hash(&job.output).ok_or_else(|| {
            PartError::new_err(format!("{}: the merged table does not open", job.output.display()))
        })?;
        Ok(Report::merged(
            &job.name,
            &job.output,
            &hash,
            started.elapsed().as_secs_f64(),
        ))
    }
}

#[cfg(not(feature = "parts"))]
mod imp {
    use super::*;
    use crate::errors::PartError;

    const MISSING: &str = "this build of facetlod has no parts API (facetlod_bake::parts): \
                           rebuild the package with the `parts` feature";

    pub fn bake_part(
        _py: Python<'_>,
        _job: &BakeJob,
        _opts: &BakeRunOptions,
        k: u32,
        n: u32,
        _progress: Option<Py<PyAny>>,
    ) -> PyResult<String> {
        Err(PartError::new_err(format!("part {k}/{n}: {MISSING}")))
    }

    pub fn merge(_py: Python<'_>, _job: &BakeJob, _files: &[PathBuf]) -> PyResult<Report> {
        Err(PartError::new_err(MISSING))
    }
}

pub use imp::{bake_part, merge};
