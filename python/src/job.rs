//! Jobs: `plan()` expands a folder, a manifest or model files into one [`Job`] per asset
//! exactly as `facetlod bake SOURCE --output-dir OUT` does ([`batch::expand`]), each with its
//! inputs, content hash, estimated seconds and output path; [`Job::bake`] runs it in-process
//! with the GIL released. A job pickles as JSON (for Ray's workers).

use std::path::PathBuf;
use std::sync::OnceLock;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyType;
use serde_json::{json, Value};

use facetlod_bake::bake::batch::{self, BatchRequest, JobResult};
use facetlod_bake::bake::hash::hex;
use facetlod_bake::bake::{self, BakeJob, BakeOutcome, ChainSource, LodSource};
use facetlod_bake::engine::{cost, memory};
use facetlod_bake::scene::LoadOptions;

use crate::errors::{bake_error, batch_error};
use crate::options::BakeRunOptions;
use crate::progress::PyProgress;
use crate::report::Report;
use crate::settings;

/// One asset of a plan: what `facetlod bake` would bake for it.
#[pyclass(module = "facetlod._facetlod", frozen)]
pub struct Job {
    /// The job, or None when the input could not become one (`error` says why).
    pub(crate) job: Option<BakeJob>,
    name: String,
    error: Option<String>,
    hash: Option<[u8; 32]>,
    up_to_date: bool,
    pub(crate) load: LoadOptions,
    estimate: OnceLock<f64>,
}

fn path_str(p: &std::path::Path) -> String {
    p.display().to_string()
}

impl Job {
    /// A planned job: its content hash and whether the existing table already has it.
    pub(crate) fn planned(result: JobResult, load: LoadOptions) -> Job {
        match result {
            Ok(job) => {
                let (hash, error) = match bake::content_hash(&job, &load) {
                    Ok(h) => (Some(h), None),
                    Err(e) => (None, Some(crate::errors::one_line(&e))),
                };
                let up_to_date = hash.is_some_and(|h| bake::up_to_date(&job, None, &h));
                Job {
                    name: job.name.clone(),
                    job: Some(job),
                    error,
                    hash,
                    up_to_date,
                    load,
                    estimate: OnceLock::new(),
                }
            }
            Err((name, e)) => Job {
                name,
                job: None,
                error: Some(crate::errors::one_line(&e)),
                hash: None,
                up_to_date: false,
                load,
                estimate: OnceLock::new(),
            },
        }
    }

    fn job(&self) -> PyResult<&BakeJob> {
        self.job.as_ref().ok_or_else(|| {
            crate::errors::InputError::new_err(format!(
                "{}: {}",
                self.name,
                self.error.as_deref().unwrap_or("not a job")
            ))
        })
    }

    /// Models rendered per view and LODs compared, for the time estimate; `factor` > 1 where
    /// the chain is still to be generated perceptually (the search renders candidates too).
    fn work(&self, job: &BakeJob) -> (usize, usize, f64) {
        let chain = |n: usize, reference: bool| match reference {
            true => (n + 1, n, 1.0),
            false => (n, n.saturating_sub(1), 1.0),
        };
        match &job.source {
            ChainSource::Demo => chain(bake::DEMO_SEGMENTS.len(), false),
            ChainSource::Files {
                lods, reference, ..
            } => match lods {
                LodSource::Files(f) => chain(1 + f.len(), reference.is_some()),
                LodSource::Generate(r) => chain(1 + r.len(), reference.is_some()),
                LodSource::Embedded => match bake::load_chain(&job.source, &self.load) {
                    Ok(c) => chain(c.lods.len(), c.reference.is_some()),
                    // No LODs: the perceptual search's chain (up to five targets), roughly
                    // twice its bake for the search's evaluations.
                    Err(_) => (6, 5, 2.0),
                },
            },
        }
    }

    fn to_value(&self) -> PyResult<Value> {
        let source = match &self.job {
            None => Value::Null,
            Some(j) => match &j.source {
                ChainSource::Demo => json!("demo"),
                ChainSource::Files {
                    model,
                    lods,
                    reference,
                } => json!({
                    "model": path_str(model),
                    "lods": match lods {
                        LodSource::Files(f) => json!({"files": f.iter().map(|p| path_str(p)).collect::<Vec<_>>()}),
                        LodSource::Generate(r) => json!({"generate": r}),
                        LodSource::Embedded => json!("embedded"),
                    },
                    "reference": reference.as_deref().map(path_str),
                }),
            },
        };
        let settings = match &self.job {
            Some(j) => Some(
                j.settings
                    .to_toml()
                    .map_err(|e| crate::errors::config_error(&e))?,
            ),
            None => None,
        };
        Ok(json!({
            "name": self.name,
            "output": self.job.as_ref().map(|j| path_str(&j.output)),
            "settings": settings,
            "source": source,
            "error": self.error,
            "hash": self.hash.as_ref().map(hex),
            "up_to_date": self.up_to_date,
            "load": {
                "allow_external_uris": self.load.allow_external_uris,
                "max_image_side": self.load.max_image_side,
                "max_file_bytes": self.load.max_file_bytes,
            },
        }))
    }

    fn from_value(v: &Value) -> PyResult<Job> {
        let bad = |what: &str| PyValueError::new_err(format!("not a facetlod job: {what}"));
        let s = |key: &str| v.get(key).and_then(Value::as_str).map(str::to_owned);
        let name = s("name").ok_or_else(|| bad("no name"))?;
        let load = &v["load"];
        let d = LoadOptions::default();
        let load = LoadOptions {
            allow_external_uris: load["allow_external_uris"].as_bool().unwrap_or(false),
            max_image_side: load["max_image_side"]
                .as_u64()
                .and_then(|x| u32::try_from(x).ok())
                .unwrap_or(d.max_image_side),
            max_file_bytes: load["max_file_bytes"].as_u64().unwrap_or(d.max_file_bytes),
        };
        let hash = s("hash").and_then(|h| unhex(&h));
        let job = match (&v["source"], s("output"), s("settings")) {
            (Value::Null, _, _) => None,
            (source, Some(output), Some(text)) => Some(BakeJob {
                name: name.clone(),
                source: source_from(source).ok_or_else(|| bad("source"))?,
                output: PathBuf::from(output),
                settings: settings::from_toml(&text)?,
            }),
            _ => return Err(bad("output or settings")),
        };
        Ok(Job {
            name,
            job,
            error: s("error"),
            hash,
            up_to_date: v["up_to_date"].as_bool().unwrap_or(false),
            load,
            estimate: OnceLock::new(),
        })
    }
}

fn unhex(h: &str) -> Option<[u8; 32]> {
    let mut out = [0u8; 32];
    if h.len() != 64 {
        return None;
    }
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = u8::from_str_radix(h.get(2 * i..2 * i + 2)?, 16).ok()?;
    }
    Some(out)
}

fn source_from(v: &Value) -> Option<ChainSource> {
    if v.as_str() == Some("demo") {
        return Some(ChainSource::Demo);
    }
    let paths = |a: &Value| -> Option<Vec<PathBuf>> {
        a.as_array()?
            .iter()
            .map(|p| p.as_str().map(PathBuf::from))
            .collect()
    };
    let lods = match &v["lods"] {
        Value::String(s) if s == "embedded" => LodSource::Embedded,
        l if l.get("files").is_some() => LodSource::Files(paths(&l["files"])?),
        l => LodSource::Generate(
            l.get("generate")?
                .as_array()?
                .iter()
                .map(Value::as_f64)
                .collect::<Option<Vec<f64>>>()?,
        ),
    };
    Some(ChainSource::Files {
        model: PathBuf::from(v["model"].as_str()?),
        lods,
        reference: v["reference"].as_str().map(PathBuf::from),
    })
}

#[pymethods]
impl Job {
    /// The asset's name (the table's file stem unless a manifest names it).
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// LOD 0's file (None for the built-in demo or a job that could not be described).
    #[getter]
    fn model(&self) -> Option<String> {
        match self.job.as_ref().map(|j| &j.source) {
            Some(ChainSource::Files { model, .. }) => Some(path_str(model)),
            _ => None,
        }
    }

    /// The LOD files given (finest first); empty when the LODs are embedded or generated.
    #[getter]
    fn lods(&self) -> Vec<String> {
        match self.job.as_ref().map(|j| &j.source) {
            Some(ChainSource::Files {
                lods: LodSource::Files(f),
                ..
            }) => f.iter().map(|p| path_str(p)).collect(),
            _ => Vec::new(),
        }
    }

    /// Every file the job reads: the model, its LOD files, the reference.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.job
            .as_ref()
            .map(|j| j.inputs().into_iter().map(path_str).collect())
            .unwrap_or_default()
    }

    /// The table the job writes (None when the input could not become a job).
    #[getter]
    fn output(&self) -> Option<String> {
        self.job.as_ref().map(|j| path_str(&j.output))
    }

    /// The content hash (hex) of the inputs and settings: the table header's.
    #[getter]
    fn content_hash(&self) -> Option<String> {
        self.hash.as_ref().map(hex)
    }

    /// Why the input could not become a job, or its inputs could not be hashed.
    #[getter]
    fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Whether the table exists with this content hash (with its generated LODs), as planned:
    /// the bake would skip it.
    #[getter]
    fn up_to_date(&self) -> bool {
        self.up_to_date
    }

    /// Estimated CPU seconds of the bake on one core of an idle machine
    /// (`facetlod_bake::engine::cost`, without the refinement probe: the default density of
    /// edge rays); divide by the cores. Computed on first use (a model with embedded LODs is
    /// loaded to count them).
    #[getter]
    fn estimated_seconds(&self) -> f64 {
        *self.estimate.get_or_init(|| match &self.job {
            None => 0.0,
            Some(job) => {
                let (models, compared, factor) = self.work(job);
                let e = cost::estimate(
                    &job.settings,
                    models,
                    compared,
                    1,
                    cost::DEFAULT_REFINE_RATE,
                );
                e.cpu_seconds() * factor
            }
        })
    }

    /// The grid's camera distances (bounding radii): a part bake splits along them.
    #[getter]
    fn camera_distances(&self) -> Vec<f64> {
        self.job
            .as_ref()
            .map(|j| j.settings.camera_distances.clone())
            .unwrap_or_default()
    }

    /// The job's settings as a TOML config file (what `--print-config` prints).
    #[getter]
    fn settings_toml(&self) -> PyResult<String> {
        let job = self.job()?;
        job.settings
            .to_toml()
            .map_err(|e| crate::errors::config_error(&e))
    }

    /// Bakes the job in this process, the GIL released; skipped (status `unchanged`) when the
    /// table's content hash matches, unless `force`. `jobs`: worker threads (0: one per core).
    /// `progress`: a callable taking one event dict (`kind`: begin, advance, estimated,
    /// warning, info, end). `part`: `(k, n)` bakes only part k of n of the grid into the part
    /// file beside the table (`facetlod bake --part K/N`; the report's `output`), for
    /// `facetlod.merge`. Raises `BakeError` (or its subclasses), `PartError` for a bad part.
    #[allow(clippy::too_many_arguments)] // the keyword arguments of `facetlod bake`
    #[pyo3(signature = (*, force=false, jobs=0, progress=None, max_memory=None, pack=None, part=None))]
    fn bake(
        &self,
        py: Python<'_>,
        force: bool,
        jobs: usize,
        progress: Option<Py<PyAny>>,
        max_memory: Option<&str>,
        pack: Option<&str>,
        part: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Report> {
        let job = self.job()?;
        let part = crate::parts::part_of(part)?;
        let opts = BakeRunOptions::new(jobs, force, self.load, max_memory, pack, part)?;
        run(py, job, &opts, progress)
    }

    /// The job as JSON (what a pickle holds): name, source, output, settings, hash.
    fn to_json(&self) -> PyResult<String> {
        Ok(self.to_value()?.to_string())
    }

    /// A job from [`Job::to_json`]'s text.
    #[classmethod]
    fn from_json(_cls: &Bound<'_, PyType>, text: &str) -> PyResult<Job> {
        let v: Value = serde_json::from_str(text)
            .map_err(|e| PyValueError::new_err(format!("not a facetlod job: {e}")))?;
        Job::from_value(&v)
    }

    fn __reduce__(slf: &Bound<'_, Self>) -> PyResult<(Py<PyAny>, (String,))> {
        let py = slf.py();
        let from = py.get_type::<Job>().getattr("from_json")?.unbind();
        Ok((from, (slf.get().to_json()?,)))
    }

    fn __repr__(&self) -> String {
        match (&self.job, &self.error) {
            (Some(j), None) => format!(
                "Job({:?} -> {:?}, {})",
                self.name,
                path_str(&j.output),
                if self.up_to_date {
                    "up to date"
                } else {
                    "to bake"
                }
            ),
            (_, Some(e)) => format!("Job({:?}, error {:?})", self.name, e),
            (None, None) => format!("Job({:?})", self.name),
        }
    }
}

/// Runs one job with the GIL released.
pub fn run(
    py: Python<'_>,
    job: &BakeJob,
    opts: &BakeRunOptions,
    progress: Option<Py<PyAny>>,
) -> PyResult<Report> {
    let progress = PyProgress::new(progress);
    let started = std::time::Instant::now();
    let options = opts.bake_options();
    let outcome = py.detach(|| bake::bake(job, &options, &progress));
    if let Some(e) = progress.take_error() {
        return Err(e);
    }
    let seconds = started.elapsed().as_secs_f64();
    match outcome {
        Ok(BakeOutcome::Skipped { output, hash }) => Ok(Report::unchanged(
            &job.name,
            &output,
            &hash,
            seconds,
            progress.warnings(),
        )),
        Ok(BakeOutcome::Baked(r)) => Ok(Report::baked(&r, seconds, progress.warnings())),
        Err(e) => Err(bake_error(&e)),
    }
}

/// The inputs of `plan()` and `bake()` as the CLI's request.
pub fn request(
    sources: Vec<PathBuf>,
    output_dir: Option<PathBuf>,
    generate: Option<Vec<f64>>,
) -> PyResult<BatchRequest> {
    if let Some(r) = &generate {
        if let Some(bad) = r
            .iter()
            .find(|x| !(x.is_finite() && **x > 0.0 && **x < 1.0))
        {
            return Err(PyValueError::new_err(format!(
                "generate: ratio {bad} is not in (0, 1)"
            )));
        }
    }
    let (manifests, inputs): (Vec<PathBuf>, Vec<PathBuf>) = sources.into_iter().partition(|p| {
        p.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
    });
    Ok(BatchRequest {
        inputs,
        manifests,
        output_dir,
        generate_lods: generate,
        ..Default::default()
    })
}

/// `facetlod.plan`: one job per asset of folders, manifests (`.toml`) and model files.
#[pyfunction]
#[pyo3(signature = (source, settings=None, output_dir=None, *, generate=None, allow_external_uris=false, max_image_size=None))]
pub fn plan(
    source: &Bound<'_, PyAny>,
    settings: Option<&Bound<'_, PyAny>>,
    output_dir: Option<PathBuf>,
    generate: Option<Vec<f64>>,
    allow_external_uris: bool,
    max_image_size: Option<u32>,
) -> PyResult<Vec<Job>> {
    let sources: Vec<PathBuf> = match source.extract::<PathBuf>() {
        Ok(p) => vec![p],
        Err(_) => source.extract()?,
    };
    let layers = settings::layers(settings)?;
    let req = request(sources, output_dir, generate)?;
    let load = crate::options::load_options(allow_external_uris, max_image_size)?;
    let jobs = batch::expand(&req, &layers).map_err(|e| batch_error(&e))?;
    Ok(source
        .py()
        .detach(|| jobs.into_iter().map(|j| Job::planned(j, load)).collect()))
}

/// `facetlod.bake`: one model (or the built-in demo) baked in-process.
#[allow(clippy::too_many_arguments)] // the keyword arguments of `facetlod bake`
#[pyfunction]
#[pyo3(signature = (model=None, lods=None, generate=None, settings=None, output=None, *, reference=None, output_dir=None, force=false, jobs=0, progress=None, max_memory=None, pack=None, part=None, allow_external_uris=false, max_image_size=None))]
pub fn bake_model(
    py: Python<'_>,
    model: Option<PathBuf>,
    lods: Option<Vec<PathBuf>>,
    generate: Option<Vec<f64>>,
    settings: Option<&Bound<'_, PyAny>>,
    output: Option<PathBuf>,
    reference: Option<PathBuf>,
    output_dir: Option<PathBuf>,
    force: bool,
    jobs: usize,
    progress: Option<Py<PyAny>>,
    max_memory: Option<&str>,
    pack: Option<&str>,
    part: Option<&Bound<'_, PyAny>>,
    allow_external_uris: bool,
    max_image_size: Option<u32>,
) -> PyResult<Report> {
    if let Some(m) = model.as_ref().filter(|m| m.is_dir()) {
        return Err(PyValueError::new_err(format!(
            "{}: is a folder; bake() takes one model file (plan() or facetlod.ray.bake_all for a folder)",
            m.display()
        )));
    }
    let layers = settings::layers(settings)?;
    let mut req = request(model.into_iter().collect(), output_dir, generate)?;
    req.lods = lods.unwrap_or_default();
    req.reference = reference;
    req.output = output;
    let load = crate::options::load_options(allow_external_uris, max_image_size)?;
    let part = crate::parts::part_of(part)?;
    let opts = BakeRunOptions::new(jobs, force, load, max_memory, pack, part)?;
    let mut list = batch::expand(&req, &layers).map_err(|e| batch_error(&e))?;
    let job = match (list.pop(), list.is_empty()) {
        (Some(Ok(job)), true) => job,
        (Some(Err((_, e))), true) => return Err(batch_error(&e)),
        _ => return Err(PyValueError::new_err("bake() takes one model")),
    };
    run(py, &job, &opts, progress)
}

/// The memory limit of a bake: None/"default" (¾ of the RAM), "none", or a size (`2G`).
pub fn max_memory(text: Option<&str>) -> PyResult<Option<u64>> {
    match text.map(str::trim) {
        None => Ok(memory::default_limit()),
        Some(t) if t.eq_ignore_ascii_case("default") => Ok(memory::default_limit()),
        Some(t) if t.eq_ignore_ascii_case("none") => Ok(None),
        Some(t) => memory::parse_size(t)
            .map(Some)
            .map_err(|e| PyValueError::new_err(format!("max_memory: {e}"))),
    }
}
