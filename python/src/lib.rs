//! The `facetlod._facetlod` extension module: the library in-process for Python (`import
//! facetlod`; the Python side is `python/facetlod/`). Bakes run with the GIL released.

mod errors;
mod fixtures;
mod job;
mod options;
mod parts;
mod progress;
mod report;
mod settings;
mod table;

use pyo3::prelude::*;

#[pymodule]
fn _facetlod(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<job::Job>()?;
    m.add_class::<report::Report>()?;
    m.add_class::<table::Table>()?;
    m.add_class::<table::Selection>()?;
    m.add_function(wrap_pyfunction!(job::plan, m)?)?;
    m.add_function(wrap_pyfunction!(job::bake_model, m)?)?;
    m.add_function(wrap_pyfunction!(parts::merge, m)?)?;
    m.add_function(wrap_pyfunction!(parts::part_path, m)?)?;
    m.add_function(wrap_pyfunction!(table::export_files, m)?)?;
    m.add_function(wrap_pyfunction!(settings::print_config, m)?)?;
    m.add_function(wrap_pyfunction!(fixtures::cylinder_glb, m)?)?;
    m.add_function(wrap_pyfunction!(fixtures::uv_sphere_glb, m)?)?;
    Ok(())
}
