//! Procedural models as GLB bytes (`facetlod.procedural`): the library's unit cylinders and
//! spheres, for tests and examples that need a model file without shipping one.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use facetlod_bake::generate::pack::lod_glb;
use facetlod_bake::procedural;

/// A capped unit cylinder with `segments` sides, as a GLB.
#[pyfunction]
pub fn cylinder_glb(py: Python<'_>, segments: u32) -> PyResult<Bound<'_, PyBytes>> {
    if !(3..=65536).contains(&segments) {
        return Err(PyValueError::new_err("segments: 3 to 65536"));
    }
    Ok(PyBytes::new(
        py,
        &lod_glb(&procedural::cylinder(segments, true)),
    ))
}

/// A unit UV sphere with `stacks` × `slices` quads, as a GLB.
#[pyfunction]
pub fn uv_sphere_glb(py: Python<'_>, stacks: u32, slices: u32) -> PyResult<Bound<'_, PyBytes>> {
    if !(2..=4096).contains(&stacks) || !(3..=4096).contains(&slices) {
        return Err(PyValueError::new_err(
            "stacks: 2 to 4096, slices: 3 to 4096",
        ));
    }
    Ok(PyBytes::new(
        py,
        &lod_glb(&procedural::uv_sphere(stacks, slices)),
    ))
}
