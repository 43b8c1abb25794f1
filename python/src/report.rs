//! What a bake returns to Python: the library's [`BakeReport`] (or the skip), with the fields of
//! the CLI's summary line and `--summary-json` record.

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use facetlod_bake::bake::hash::hex;
use facetlod_bake::bake::BakeReport;
use facetlod_bake::parts::MergeReport;

/// The outcome of one bake.
#[pyclass(module = "facetlod._facetlod", frozen, get_all)]
pub struct Report {
    /// `baked`, `unchanged` (the table's content hash matched), `no-lods-needed`, or `merged`
    /// (a table [`crate::parts::merge`] joined from parts).
    pub status: &'static str,
    /// The job's name.
    pub name: String,
    /// The table.
    pub output: String,
    /// Its content hash (hex).
    pub content_hash: String,
    /// The table's size in bytes (0 when unchanged).
    pub bytes: usize,
    /// Per LOD: `{"name", "triangles", "min", "max"}` (the visibility range over the grid).
    pub lods: Vec<Py<PyDict>>,
    /// Grid cells per LOD.
    pub cells: usize,
    /// Views rendered.
    pub views: usize,
    /// Rays traced.
    pub rays: u64,
    /// Wall seconds of this call.
    pub seconds: f64,
    /// The grid loop's estimated wall seconds (before it started).
    pub estimated_seconds: f64,
    /// Wall seconds per stage: load, bvh, render, refine, metric, write, total.
    pub timings: Py<PyDict>,
    /// The estimated peak memory in bytes.
    pub memory_estimate: u64,
    /// The LOD files the bake generated and wrote beside the table.
    pub lod_files: Vec<String>,
    /// How those LODs were made, in words.
    pub generated: Option<String>,
    /// Why no LODs were needed (the table has LOD 0 alone).
    pub no_lods_needed: Option<String>,
    /// Each distinct warning once.
    pub warnings: Vec<String>,
}

impl Report {
    pub fn unchanged(
        name: &str,
        output: &Path,
        hash: &[u8; 32],
        seconds: f64,
        warnings: Vec<String>,
    ) -> Report {
        Python::attach(|py| Report {
            status: "unchanged",
            name: name.to_owned(),
            output: output.display().to_string(),
            content_hash: hex(hash),
            bytes: 0,
            lods: Vec::new(),
            cells: 0,
            views: 0,
            rays: 0,
            seconds,
            estimated_seconds: 0.0,
            timings: PyDict::new(py).unbind(),
            memory_estimate: 0,
            lod_files: Vec::new(),
            generated: None,
            no_lods_needed: None,
            warnings,
        })
    }

    /// The table a merge of parts wrote (named after its file).
    pub fn merged(m: &MergeReport, seconds: f64) -> Report {
        let name = m.output.file_stem().unwrap_or_default().to_string_lossy();
        let mut r = Report::unchanged(&name, &m.output, &m.hash, seconds, Vec::new());
        r.status = "merged";
        r.bytes = m.bytes;
        r
    }

    pub fn baked(r: &BakeReport, seconds: f64, warnings: Vec<String>) -> Report {
        Python::attach(|py| {
            let lods = r
                .lods
                .iter()
                .map(|l| {
                    let d = PyDict::new(py);
                    // Setting str/number items on a fresh dict does not fail.
                    let _ = d.set_item("name", &l.name);
                    let _ = d.set_item("triangles", l.triangles);
                    let _ = d.set_item("min", l.min);
                    let _ = d.set_item("max", l.max);
                    d.unbind()
                })
                .collect();
            let t = &r.timings;
            let timings = PyDict::new(py);
            for (k, v) in [
                ("load", t.load),
                ("bvh", t.bvh),
                ("render", t.render),
                ("refine", t.refine),
                ("metric", t.metric),
                ("write", t.write),
                ("total", t.total),
            ] {
                let _ = timings.set_item(k, v.as_secs_f64());
            }
            Report {
                status: if r.no_lods_needed.is_some() {
                    "no-lods-needed"
                } else {
                    "baked"
                },
                name: r.name.clone(),
                output: r.output.display().to_string(),
                content_hash: hex(&r.hash),
                bytes: r.bytes,
                lods,
                cells: r.cells,
                views: r.views,
                rays: r.rays,
                seconds,
                estimated_seconds: r.time_estimate.as_secs_f64(),
                timings: timings.unbind(),
                memory_estimate: r.memory_estimate,
                lod_files: r
                    .lod_files
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect(),
                generated: r.generated.clone(),
                no_lods_needed: r.no_lods_needed.clone(),
                warnings,
            }
        })
    }
}

#[pymethods]
impl Report {
    /// The `message` of the summary record: why no LODs were needed, or how the LODs were made.
    #[getter]
    fn message(&self) -> Option<String> {
        self.no_lods_needed
            .clone()
            .or_else(|| self.generated.clone())
    }

    fn __repr__(&self) -> String {
        format!(
            "Report({:?}: {} {}, {:.2} s)",
            self.name, self.status, self.output, self.seconds
        )
    }
}
