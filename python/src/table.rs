//! `facetlod.Table`: a table opened once (every check of the runtime's `Selector::open`), then
//! the runtime's own answers; `facetlod.export`: its switch distances in an engine's file.

use std::path::PathBuf;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyType};

use facetlod_bake::bake::hash::hex;
use facetlod_bake::export::{self, ExportSettings, Format, SwitchPlan};
use facetlod_runtime::viewing::{DEFAULT_LIGHT, DEFAULT_OBSERVER_M, DEFAULT_THRESHOLD};
use facetlod_runtime::{Query, Selector};

use crate::errors::{export_error, table_error};

/// A baked table, held in memory.
#[pyclass(module = "facetlod._facetlod", frozen)]
pub struct Table {
    bytes: Vec<u8>,
    path: Option<String>,
}

impl Table {
    /// The runtime's selector over the bytes (checked when the table was opened).
    fn selector(&self) -> PyResult<Selector<'_>> {
        Selector::open(&self.bytes).map_err(|e| table_error(&e, self.path.as_deref()))
    }
}

/// The answer of `Table.select`.
#[pyclass(module = "facetlod._facetlod", frozen, get_all)]
pub struct Selection {
    /// The selected LOD (0 = finest).
    pub lod: usize,
    /// Its interpolated probability of visibility.
    pub probability: f32,
    /// Whether the query was outside the grid (and clamped) or had a NaN.
    pub outside_grid: bool,
}

#[pymethods]
impl Selection {
    fn __repr__(&self) -> String {
        format!(
            "Selection(lod={}, probability={}, outside_grid={})",
            self.lod,
            self.probability,
            if self.outside_grid { "True" } else { "False" }
        )
    }
}

#[pymethods]
impl Table {
    /// Opens a table: a path (str or os.PathLike) or the file's bytes. Raises `TableError`
    /// when the bytes are not a valid table (magic, version, checksum, layout).
    #[classmethod]
    fn open(_cls: &Bound<'_, PyType>, source: &Bound<'_, PyAny>) -> PyResult<Table> {
        let (bytes, path) = if let Ok(b) = source.cast::<PyBytes>() {
            (b.as_bytes().to_vec(), None)
        } else if let Ok(b) = source.extract::<Vec<u8>>() {
            (b, None)
        } else if let Ok(p) = source.extract::<PathBuf>() {
            let bytes = facetlod_tables::read_file(&p)
                .map_err(|e| crate::errors::TableError::new_err(format!("{}: {e}", p.display())))?;
            (bytes, Some(p.display().to_string()))
        } else {
            return Err(PyTypeError::new_err(
                "Table.open takes a path or the table's bytes",
            ));
        };
        let table = Table { bytes, path };
        table.selector()?;
        Ok(table)
    }

    /// The coarsest LOD whose probability of visibility is at most `threshold` at light level
    /// `light` (cd/m²), observer distance `observer` (m) and camera distance `distance`
    /// (bounding radii at the table's projection): the runtime's `Selector::select`.
    #[pyo3(signature = (light=DEFAULT_LIGHT, observer=DEFAULT_OBSERVER_M, distance=8.0, threshold=DEFAULT_THRESHOLD))]
    fn select(
        &self,
        light: f32,
        observer: f32,
        distance: f32,
        threshold: f32,
    ) -> PyResult<Selection> {
        let s = self
            .selector()?
            .select(&Query::new(light, observer, distance), threshold);
        Ok(Selection {
            lod: s.lod,
            probability: s.probability,
            outside_grid: s.outside_grid,
        })
    }

    /// Each LOD's interpolated probability of visibility at (light, observer, distance).
    #[pyo3(signature = (light=DEFAULT_LIGHT, observer=DEFAULT_OBSERVER_M, distance=8.0))]
    fn probabilities(&self, light: f32, observer: f32, distance: f32) -> PyResult<Vec<f32>> {
        let s = self.selector()?;
        let q = Query::new(light, observer, distance);
        Ok((0..s.lod_count())
            .map(|lod| s.probability(lod, &q).map_or(1.0, |e| e.probability))
            .collect())
    }

    /// `D_1 … D_{n−1}`: from `D_j` on (bounding radii), to the axis's far end, the runtime
    /// selects LOD `j` or coarser (`inf`: never); the runtime's `switch_distances`.
    #[pyo3(signature = (light=DEFAULT_LIGHT, observer=DEFAULT_OBSERVER_M, threshold=DEFAULT_THRESHOLD))]
    fn switch_distances(&self, light: f32, observer: f32, threshold: f32) -> PyResult<Vec<f32>> {
        let s = self.selector()?;
        let mut out = vec![0.0f32; s.lod_count().saturating_sub(1)];
        s.switch_distances(light, observer, threshold, &mut out);
        Ok(out)
    }

    /// The number of LODs.
    #[getter]
    fn lod_count(&self) -> PyResult<usize> {
        Ok(self.selector()?.lod_count())
    }

    /// Each LOD's triangle count.
    #[getter]
    fn triangle_counts(&self) -> PyResult<Vec<u32>> {
        Ok(self.selector()?.table().triangle_counts().collect())
    }

    /// The grid's light levels (cd/m²).
    #[getter]
    fn lights(&self) -> PyResult<Vec<f32>> {
        Ok(self.selector()?.table().light_axis().iter().collect())
    }

    /// The grid's observer distances (m).
    #[getter]
    fn observer_distances(&self) -> PyResult<Vec<f32>> {
        Ok(self.selector()?.table().observer_axis().iter().collect())
    }

    /// The grid's camera distances (bounding radii).
    #[getter]
    fn camera_distances(&self) -> PyResult<Vec<f32>> {
        Ok(self.selector()?.table().camera_axis().iter().collect())
    }

    /// The content hash of the bake's inputs and settings (hex).
    #[getter]
    fn content_hash(&self) -> PyResult<String> {
        Ok(hex(self.selector()?.table().content_hash()))
    }

    /// The file the table was read from, if any.
    #[getter]
    fn path(&self) -> Option<&str> {
        self.path.as_deref()
    }

    /// The table's bytes.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.bytes)
    }

    fn __repr__(&self) -> String {
        let lods = self.selector().map(|s| s.lod_count()).unwrap_or(0);
        match &self.path {
            Some(p) => format!("Table({p:?}, {lods} LODs)"),
            None => format!("Table(<{} bytes>, {lods} LODs)", self.bytes.len()),
        }
    }
}

fn format_named(name: &str) -> PyResult<Format> {
    Format::ALL
        .into_iter()
        .find(|f| f.name() == name)
        .ok_or_else(|| {
            let names: Vec<&str> = Format::ALL.iter().map(|f| f.name()).collect();
            PyValueError::new_err(format!("format {name:?}: one of {}", names.join(", ")))
        })
}

/// `facetlod export TABLE --format F`: the files of `format` (`{suffix: bytes}`, suffix `""`
/// for the main file) for one viewing condition and game camera; written atomically beside
/// `output` when given. `gltf` needs the chain's meshes: use the CLI.
#[allow(clippy::too_many_arguments)] // the flags of `facetlod export`
#[pyfunction]
#[pyo3(name = "export", signature = (table, format, *, threshold=DEFAULT_THRESHOLD, light=DEFAULT_LIGHT, observer=DEFAULT_OBSERVER_M, margin=None, fov=None, viewport=None, radius=None, center=None, name="object", output=None))]
pub fn export_files<'py>(
    py: Python<'py>,
    table: &Table,
    format: &str,
    threshold: f32,
    light: f32,
    observer: f32,
    margin: Option<f32>,
    fov: Option<f32>,
    viewport: Option<f32>,
    radius: Option<f32>,
    center: Option<[f32; 3]>,
    name: &str,
    output: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let format = format_named(format)?;
    if let Some(m) = margin.filter(|&m| m > 0.0 && !format.has_hysteresis()) {
        return Err(export_error(&export::ExportError::Chain(format!(
            "margin {m}: {} cannot express a hysteresis band while drawing exactly one LOD \
             (docs/export.md); leave out margin",
            format.engine()
        ))));
    }
    let selector = table.selector()?;
    let settings = ExportSettings {
        margin: margin.unwrap_or(if format.has_hysteresis() {
            export::DEFAULT_MARGIN
        } else {
            0.0
        }),
        fov_y_deg: fov,
        viewport_height_px: viewport,
        radius,
        center: center.unwrap_or([0.0; 3]),
        ..ExportSettings::new(light, observer, threshold)
    };
    let plan = SwitchPlan::new(&selector, &settings).map_err(|e| export_error(&e))?;
    let file = output
        .as_deref()
        .and_then(|p| p.file_name())
        .map(|f| f.to_string_lossy().into_owned());
    let outputs =
        export::render_file(format, &plan, name, file.as_deref()).map_err(|e| export_error(&e))?;
    let result = PyDict::new(py);
    for o in &outputs {
        if let Some(path) = &output {
            let target = if o.suffix.is_empty() {
                path.clone()
            } else {
                let stem = path
                    .file_stem()
                    .map_or_else(|| "export".into(), |s| s.to_string_lossy().into_owned());
                path.with_file_name(format!("{stem}{}", o.suffix))
            };
            facetlod_bake::write::write_atomic(&target, &o.bytes)
                .map_err(|e| crate::errors::WriteError::new_err(crate::errors::one_line(&e)))?;
        }
        result.set_item(o.suffix, PyBytes::new(py, &o.bytes))?;
    }
    Ok(result)
}
