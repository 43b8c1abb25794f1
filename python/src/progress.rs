//! The library's [`Progress`] as calls of a Python function: the bake runs without the GIL,
//! and each event takes it back for the call. The callback's first exception is kept and
//! raised when the bake returns (the bake itself cannot be stopped from there).

use std::collections::HashSet;
use std::sync::Mutex;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use facetlod_bake::bake::Progress;
use facetlod_bake::engine::cost;

/// Events to an optional Python callable `callback(event: dict)`; each distinct warning once
/// (as the CLI prints them), kept for the job's record.
pub struct PyProgress {
    callback: Option<Py<PyAny>>,
    error: Mutex<Option<PyErr>>,
    seen: Mutex<HashSet<String>>,
    warnings: Mutex<Vec<String>>,
    done: Mutex<(u64, u64)>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl PyProgress {
    pub fn new(callback: Option<Py<PyAny>>) -> Self {
        Self {
            callback,
            error: Mutex::new(None),
            seen: Mutex::new(HashSet::new()),
            warnings: Mutex::new(Vec::new()),
            done: Mutex::new((0, 0)),
        }
    }

    /// The warnings reported, each once, in order.
    pub fn warnings(&self) -> Vec<String> {
        lock(&self.warnings).clone()
    }

    /// The callback's first exception, if it raised.
    pub fn take_error(&self) -> Option<PyErr> {
        lock(&self.error).take()
    }

    fn send(&self, kind: &str, job: &str, message: Option<&str>, extra: &[(&str, f64)]) {
        let Some(cb) = &self.callback else {
            return;
        };
        if lock(&self.error).is_some() {
            return;
        }
        let (done, total) = *lock(&self.done);
        let result = Python::attach(|py| -> PyResult<()> {
            let event = PyDict::new(py);
            event.set_item("kind", kind)?;
            event.set_item("job", job)?;
            event.set_item("done", done)?;
            event.set_item("total", total)?;
            event.set_item("message", message)?;
            for (k, v) in extra {
                event.set_item(*k, *v)?;
            }
            cb.call1(py, (event,))?;
            Ok(())
        });
        if let Err(e) = result {
            *lock(&self.error) = Some(e);
        }
    }

    fn first_time(&self, message: &str) -> bool {
        lock(&self.seen).insert(message.to_owned())
    }
}

impl Progress for PyProgress {
    fn begin(&self, job: &str, total: u64) {
        *lock(&self.done) = (0, total);
        self.send("begin", job, None, &[]);
    }

    fn advance(&self, amount: u64, what: &str) {
        {
            let mut d = lock(&self.done);
            d.0 = d.0.saturating_add(amount);
        }
        self.send("advance", "", Some(what), &[]);
    }

    fn note(&self, message: &str) {
        if self.first_time(message) {
            lock(&self.warnings).push(message.to_owned());
            self.send("warning", "", Some(message), &[]);
        }
    }

    fn info(&self, message: &str) {
        if self.first_time(message) {
            self.send("info", "", Some(message), &[]);
        }
    }

    fn end(&self) {
        self.send("end", "", None, &[]);
    }

    fn estimated(&self, job: &str, estimate: &cost::TimeEstimate, peak_memory: Option<u64>) {
        let mut extra = vec![
            ("seconds", estimate.wall().as_secs_f64()),
            ("threads", estimate.threads as f64),
        ];
        if let Some(m) = peak_memory {
            extra.push(("peak_memory", m as f64));
        }
        self.send("estimated", job, None, &extra);
    }
}
