//! A batch bake as a build system sees it: one record per model (`--summary-json`), the
//! closing counts, and each distinct warning printed once per model.

use std::collections::HashSet;
use std::path::Path;
use std::sync::Mutex;

use serde::Serialize;

use facetlod_bake::bake::batch::JobResult;
use facetlod_bake::bake::hash::hex;
use facetlod_bake::bake::{BakeError, BakeJob, BakeOutcome, ChainSource, LodSource, Progress};
use facetlod_bake::engine::cost;

use crate::bake::Reporter;

/// One model's line of the summary (`--summary-json`'s `assets`).
#[derive(Debug, Serialize)]
pub(crate) struct Record {
    /// The name in messages.
    name: String,
    /// LOD 0's file (none for the demo).
    model: Option<String>,
    /// The LOD files given.
    lods: Vec<String>,
    /// The table (none when the job could not be described).
    table: Option<String>,
    /// The LOD files the bake generated and wrote beside the table.
    generated_lods: Vec<String>,
    /// The table's content hash (hex), when it was written or kept.
    content_hash: Option<String>,
    /// `baked`, `unchanged`, `no-lods-needed`, `failed` or `not-attempted` (`--fail-fast`).
    status: &'static str,
    /// Wall time of this model.
    pub seconds: f64,
    /// The failure, why no LODs were needed, or how the LODs were made.
    pub message: Option<String>,
    /// The warnings printed for it, each once.
    warnings: Vec<String>,
}

impl Record {
    fn of_job(job: &BakeJob, status: &'static str) -> Record {
        let (model, lods) = match &job.source {
            ChainSource::Demo => (None, Vec::new()),
            ChainSource::Files { model, lods, .. } => (
                Some(model.display().to_string()),
                match lods {
                    LodSource::Files(f) => f.iter().map(|p| p.display().to_string()).collect(),
                    _ => Vec::new(),
                },
            ),
        };
        Record {
            name: job.name.clone(),
            model,
            lods,
            table: Some(job.output.display().to_string()),
            generated_lods: Vec::new(),
            content_hash: None,
            status,
            seconds: 0.0,
            message: None,
            warnings: Vec::new(),
        }
    }

    /// The record of a bake's outcome (its message filled in by the caller on failure).
    pub(crate) fn of(
        job: &BakeJob,
        outcome: &Result<BakeOutcome, BakeError>,
        warnings: Vec<String>,
    ) -> Record {
        let mut r = Record::of_job(job, "failed");
        r.warnings = warnings;
        match outcome {
            Ok(BakeOutcome::Skipped { hash, .. }) => {
                r.status = "unchanged";
                r.content_hash = Some(hex(hash));
            }
            Ok(BakeOutcome::Baked(report)) => {
                r.content_hash = Some(hex(&report.hash));
                r.generated_lods = report
                    .lod_files
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect();
                (r.status, r.message) = match &report.no_lods_needed {
                    Some(why) => ("no-lods-needed", Some(why.clone())),
                    None => ("baked", report.generated.clone()),
                };
            }
            Err(_) => {}
        }
        r
    }

    /// A model whose job could not be described (a bad manifest entry, a missing file).
    pub(crate) fn failed_to_start(name: &str, message: String) -> Record {
        Record {
            name: name.to_owned(),
            model: None,
            lods: Vec::new(),
            table: None,
            generated_lods: Vec::new(),
            content_hash: None,
            status: "failed",
            seconds: 0.0,
            message: Some(message),
            warnings: Vec::new(),
        }
    }

    /// A model `--fail-fast` left out.
    pub(crate) fn not_attempted(job: &JobResult) -> Record {
        let mut r = match job {
            Ok(j) => Record::of_job(j, "not-attempted"),
            Err((name, _)) => Record::failed_to_start(name, String::new()),
        };
        r.status = "not-attempted";
        r.message = Some("not attempted: an earlier model failed (--fail-fast)".into());
        r
    }

    /// The model failed after its table was written (`--report`).
    pub(crate) fn fail(&mut self, message: String) {
        self.status = "failed";
        self.message = Some(message);
    }
}

/// How many models ended how.
#[derive(Debug, Default, Serialize)]
pub(crate) struct Counts {
    pub baked: usize,
    pub unchanged: usize,
    pub no_lods_needed: usize,
    pub failed: usize,
    pub not_attempted: usize,
}

impl Counts {
    pub(crate) fn of(records: &[Record]) -> Counts {
        let mut c = Counts::default();
        for r in records {
            *match r.status {
                "baked" => &mut c.baked,
                "unchanged" => &mut c.unchanged,
                "no-lods-needed" => &mut c.no_lods_needed,
                "not-attempted" => &mut c.not_attempted,
                _ => &mut c.failed,
            } += 1;
        }
        c
    }

    /// `2 baked, 1 unchanged, 1 no LODs needed, 1 failed`.
    pub(crate) fn words(&self) -> String {
        let mut out = format!(
            "{} baked, {} unchanged, {} no LODs needed, {} failed",
            self.baked, self.unchanged, self.no_lods_needed, self.failed
        );
        if self.not_attempted > 0 {
            out += &format!(", {} not attempted", self.not_attempted);
        }
        out
    }
}

/// `--summary-json FILE` must not name one of the inputs.
pub(crate) fn refuse_summary_over_an_input(path: &Path, jobs: &[JobResult]) -> anyhow::Result<()> {
    for job in jobs.iter().flatten() {
        if let Some(input) = job
            .inputs()
            .into_iter()
            .find(|i| facetlod_bake::write::same_file(i, path))
        {
            anyhow::bail!(
                "--summary-json {}: that is the input {}; choose another file",
                path.display(),
                input.display()
            );
        }
    }
    Ok(())
}

/// One model's progress: each distinct warning and note printed once, the warnings kept for
/// its record.
pub(crate) struct Once<'a> {
    inner: &'a Reporter,
    seen: Mutex<HashSet<String>>,
    warnings: Mutex<Vec<String>>,
}

impl<'a> Once<'a> {
    pub(crate) fn new(inner: &'a Reporter) -> Self {
        Once {
            inner,
            seen: Mutex::new(HashSet::new()),
            warnings: Mutex::new(Vec::new()),
        }
    }

    /// The warnings printed, in order.
    pub(crate) fn warnings(&self) -> Vec<String> {
        lock(&self.warnings).clone()
    }

    fn first_time(&self, message: &str) -> bool {
        lock(&self.seen).insert(message.to_owned())
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Progress for Once<'_> {
    fn begin(&self, job: &str, total: u64) {
        self.inner.begin(job, total);
    }
    fn advance(&self, amount: u64, what: &str) {
        self.inner.advance(amount, what);
    }
    fn note(&self, message: &str) {
        if self.first_time(message) {
            lock(&self.warnings).push(message.to_owned());
            self.inner.note(message);
        }
    }
    fn info(&self, message: &str) {
        if self.first_time(message) {
            self.inner.info(message);
        }
    }
    fn end(&self) {
        self.inner.end();
    }
    fn estimated(&self, job: &str, estimate: &cost::TimeEstimate, peak_memory: Option<u64>) {
        self.inner.estimated(job, estimate, peak_memory);
    }
}
