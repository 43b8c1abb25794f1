//! Progress of long work (bakes, the LOD search, the hiding search): the CLI draws a bar or
//! prints lines, tests and library callers pass [`NoProgress`].

#[allow(unused_imports)] // rustdoc links
use crate::engine::{cost, memory};

/// Progress reporting (the CLI draws a bar or prints lines; tests pass [`NoProgress`]).
pub trait Progress: Sync {
    /// A job starts; `total` work units (pixels × views summed over distances).
    fn begin(&self, job: &str, total: u64);
    /// `amount` units are done; `what` describes the current step.
    fn advance(&self, amount: u64, what: &str);
    /// A warning (of the loader, the LOD builder or the bake).
    fn note(&self, message: &str);
    /// The job is over.
    fn end(&self);
    /// An informational message (a generated LOD's statistics, how a chain was made); by
    /// default passed to [`Progress::note`].
    fn info(&self, message: &str) {
        self.note(message);
    }
    /// Before a job's work: its estimated wall time ([`cost`]) and peak memory
    /// ([`memory::plan`], where planned). Nothing by default.
    fn estimated(&self, _job: &str, _estimate: &cost::TimeEstimate, _peak_memory: Option<u64>) {}
}

/// Reports nothing.
pub struct NoProgress;

impl Progress for NoProgress {
    fn begin(&self, _: &str, _: u64) {}
    fn advance(&self, _: u64, _: &str) {}
    fn note(&self, _: &str) {}
    fn end(&self) {}
}
