//! The run options of a bake (not hashed: they never change the table's bytes), from Python's
//! keyword arguments, checked as the CLI checks its flags.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use facetlod_bake::bake::BakeOptions;
use facetlod_bake::generate::pack::Pack;
use facetlod_bake::parts::Part;
use facetlod_bake::scene::LoadOptions;

/// The most worker threads a bake takes (the CLI's `--jobs` limit).
const MAX_JOBS: usize = 1024;

/// What `--allow-external-uris` and `--max-image-size` give.
pub fn load_options(
    allow_external_uris: bool,
    max_image_size: Option<u32>,
) -> PyResult<LoadOptions> {
    let d = LoadOptions::default();
    if max_image_size == Some(0) {
        return Err(PyValueError::new_err("max_image_size 0 must be at least 1"));
    }
    Ok(LoadOptions {
        allow_external_uris,
        max_image_side: max_image_size.unwrap_or(d.max_image_side),
        ..d
    })
}

/// `pack`: `files` (default), `nodes` or `msft-lod`.
fn pack(name: Option<&str>) -> PyResult<Pack> {
    match name.unwrap_or("files") {
        "files" => Ok(Pack::Files),
        "nodes" => Ok(Pack::Nodes),
        "msft-lod" => Ok(Pack::MsftLod),
        other => Err(PyValueError::new_err(format!(
            "pack {other:?}: give \"files\", \"nodes\" or \"msft-lod\""
        ))),
    }
}

/// A bake's run options.
#[derive(Clone, Copy, Debug)]
pub struct BakeRunOptions {
    jobs: usize,
    force: bool,
    load: LoadOptions,
    max_memory: Option<u64>,
    pack: Pack,
    part: Option<Part>,
}

impl BakeRunOptions {
    pub fn new(
        jobs: usize,
        force: bool,
        load: LoadOptions,
        max_memory: Option<&str>,
        pack_name: Option<&str>,
        part: Option<Part>,
    ) -> PyResult<Self> {
        if jobs > MAX_JOBS {
            return Err(PyValueError::new_err(format!(
                "jobs {jobs} is more than {MAX_JOBS} threads"
            )));
        }
        let jobs = match jobs {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        };
        Ok(Self {
            jobs,
            force,
            load,
            max_memory: crate::job::max_memory(max_memory)?,
            pack: pack(pack_name)?,
            part,
        })
    }

    /// The library's options.
    pub fn bake_options(&self) -> BakeOptions {
        BakeOptions {
            jobs: self.jobs,
            force: self.force,
            load: self.load,
            max_memory: self.max_memory,
            pack: self.pack,
            part: self.part,
        }
    }
}
