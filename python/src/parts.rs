//! Big assets in parts: `part=(k, n)` bakes a deterministic share of the grid (by camera
//! distance) into a part file beside the table (`facetlod bake --part K/N`), and
//! [`merge`] joins the N parts into the table, byte-identical to the whole bake
//! (`facetlod merge PART… -o TABLE`).

use std::path::PathBuf;

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use facetlod_bake::parts::{self, Part};

use crate::errors::part_error;
use crate::report::Report;

/// A part from Python: None, a `(k, n)` pair (1 ≤ k ≤ n) or the CLI's `"K/N"`.
pub fn part_of(value: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Part>> {
    let Some(v) = value.filter(|v| !v.is_none()) else {
        return Ok(None);
    };
    let text = if let Ok(s) = v.extract::<String>() {
        s
    } else if let Ok((k, n)) = v.extract::<(i64, i64)>() {
        format!("{k}/{n}")
    } else {
        return Err(PyTypeError::new_err(
            "part: give (k, n) with 1 <= k <= n, or \"K/N\"",
        ));
    };
    Part::parse(&text).map(Some).map_err(|e| part_error(&e))
}

/// The part file that part `k` of `n` of the table `table` is written to.
#[pyfunction]
pub fn part_path(table: PathBuf, k: u32, n: u32) -> PyResult<String> {
    let part = Part::parse(&format!("{k}/{n}")).map_err(|e| part_error(&e))?;
    Ok(parts::part_output(&table, part).display().to_string())
}

/// `facetlod merge PART… -o TABLE`: the N part files (any order) joined into `output`,
/// written atomically; byte-identical to the whole bake's table, content hash included.
#[pyfunction]
pub fn merge(py: Python<'_>, parts: Vec<PathBuf>, output: PathBuf) -> PyResult<Report> {
    let started = std::time::Instant::now();
    let r = py
        .detach(|| parts::merge_files(&parts, &output))
        .map_err(|e| part_error(&e))?;
    Ok(Report::merged(&r, started.elapsed().as_secs_f64()))
}
