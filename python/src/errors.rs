//! The exception hierarchy: `facetlod.Error` and one subclass per kind of the library's typed
//! errors, each carrying `kind` (the Rust variant's name) and the one-line message the CLI
//! prints (the error and its causes, joined by `: `).

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::{create_exception, PyErr};

use facetlod_bake::bake::batch::BatchError as LibBatchError;
use facetlod_bake::bake::BakeError as LibBakeError;
use facetlod_bake::config::ConfigError as LibConfigError;
use facetlod_bake::export::ExportError as LibExportError;
use facetlod_bake::parts::PartError as LibPartError;

create_exception!(_facetlod, Error, PyException, "Every facetlod error.");
create_exception!(
    _facetlod,
    ConfigError,
    Error,
    "Invalid settings: the message names the key (`grid.lights`) or the file and line."
);
create_exception!(
    _facetlod,
    InputError,
    Error,
    "An input of a batch that cannot become a job (a missing file, a bad manifest entry)."
);
create_exception!(
    _facetlod,
    BakeError,
    Error,
    "A bake failed; `kind` is the library's variant (`Lod`, `Render`, `Metric`, `Memory`, ...)."
);
create_exception!(
    _facetlod,
    LoadError,
    BakeError,
    "The model or its LODs could not be read or hashed (deterministic: retrying does not help)."
);
create_exception!(
    _facetlod,
    WriteError,
    BakeError,
    "Writing the table or its generated LODs failed (I/O: may succeed when retried)."
);
create_exception!(
    _facetlod,
    TableError,
    Error,
    "A table that does not open (bad magic, version, checksum, layout)."
);
create_exception!(
    _facetlod,
    ExportError,
    Error,
    "An export that cannot be made."
);
create_exception!(
    _facetlod,
    PartError,
    Error,
    "A part that cannot be baked (`kind` `Spec`, `TooMany`), or part files that do not merge \
     (`Read`, `Malformed`, `Mismatch`, `Empty`, `OutputIsInput`)."
);

/// The error and its causes on one line, as the CLI prints them (`one_line`): each cause once.
pub fn one_line(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = String::new();
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(c) = cause {
        let text = c.to_string();
        if !out.contains(&text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

/// An exception of type `T` with `kind` set.
fn with_kind<T: pyo3::PyTypeInfo>(kind: &str, message: String) -> PyErr {
    Python::attach(|py| {
        let err = PyErr::new::<T, _>(message);
        // Setting an attribute on a fresh exception object cannot fail in practice; if it
        // does, the exception still carries the message.
        let _ = err.value(py).setattr("kind", kind);
        err
    })
}

/// The variant's name of a [`BakeError`].
fn bake_kind(e: &LibBakeError) -> &'static str {
    match e {
        LibBakeError::Lod(_) => "Lod",
        LibBakeError::NoLods { .. } => "NoLods",
        LibBakeError::LodFileExists { .. } => "LodFileExists",
        LibBakeError::EmptyChain { .. } => "EmptyChain",
        LibBakeError::Hash(_) => "Hash",
        LibBakeError::Render { .. } => "Render",
        LibBakeError::Camera { .. } => "Camera",
        LibBakeError::InconsistentChain { .. } => "InconsistentChain",
        LibBakeError::TooManyLods { .. } => "TooManyLods",
        LibBakeError::Metric { .. } => "Metric",
        LibBakeError::Table { .. } => "Table",
        LibBakeError::Write(_) => "Write",
        LibBakeError::OutputIsInput { .. } => "OutputIsInput",
        LibBakeError::Threads(_) => "Threads",
        LibBakeError::Part(_) => "Part",
        LibBakeError::Memory { .. } => "Memory",
    }
}

/// A bake's error as the exception of its kind.
pub fn bake_error(e: &LibBakeError) -> PyErr {
    if let LibBakeError::Part(p) = e {
        return part_error(p);
    }
    let kind = bake_kind(e);
    let message = one_line(e);
    match e {
        LibBakeError::Lod(_)
        | LibBakeError::NoLods { .. }
        | LibBakeError::Hash(_)
        | LibBakeError::LodFileExists { .. }
        | LibBakeError::OutputIsInput { .. }
        | LibBakeError::TooManyLods { .. } => with_kind::<LoadError>(kind, message),
        LibBakeError::Write(_) => with_kind::<WriteError>(kind, message),
        _ => with_kind::<BakeError>(kind, message),
    }
}

/// A part that cannot be baked, or parts that do not merge; a failed write is a `WriteError`
/// (I/O: may succeed when retried).
pub fn part_error(e: &LibPartError) -> PyErr {
    let kind = match e {
        LibPartError::Spec(_) => "Spec",
        LibPartError::TooMany { .. } => "TooMany",
        LibPartError::Read { .. } => "Read",
        LibPartError::Malformed { .. } => "Malformed",
        LibPartError::Mismatch { .. } => "Mismatch",
        LibPartError::Empty => "Empty",
        LibPartError::OutputIsInput { .. } => "OutputIsInput",
        LibPartError::Table { .. } => "Table",
        LibPartError::Write(_) => return with_kind::<WriteError>("Write", one_line(e)),
    };
    with_kind::<PartError>(kind, one_line(e))
}

/// Settings that do not validate.
pub fn config_error(e: &LibConfigError) -> PyErr {
    let kind = match e {
        LibConfigError::Io { .. } => "Io",
        LibConfigError::Toml { .. } => "Toml",
        LibConfigError::Serialize(_) => "Serialize",
        LibConfigError::Merge(_) => "Merge",
        LibConfigError::Invalid { .. } => "Invalid",
    };
    with_kind::<ConfigError>(kind, one_line(e))
}

/// A batch input that cannot become a job.
pub fn batch_error(e: &LibBatchError) -> PyErr {
    match e {
        LibBatchError::Config(c) => config_error(c),
        LibBatchError::Input { .. } => with_kind::<InputError>("Input", one_line(e)),
        LibBatchError::Manifest { .. } => with_kind::<InputError>("Manifest", one_line(e)),
    }
}

/// A table that does not open (`path` names the file, when there is one).
pub fn table_error(e: &facetlod_tables::TableError, path: Option<&str>) -> PyErr {
    let kind = format!("{e:?}");
    let kind = kind
        .split(['(', ' ', '{'])
        .next()
        .unwrap_or("Table")
        .to_owned();
    let message = match path {
        Some(p) => format!("{p}: {e}"),
        None => e.to_string(),
    };
    with_kind::<TableError>(&kind, message)
}

/// An export that cannot be made.
pub fn export_error(e: &LibExportError) -> PyErr {
    let kind = match e {
        LibExportError::Setting { .. } => "Setting",
        LibExportError::NeedsRadius { .. } => "NeedsRadius",
        LibExportError::Chain(_) => "Chain",
    };
    with_kind::<ExportError>(kind, one_line(e))
}

/// Registers the exception classes on the module, named `facetlod.X` (the package re-exports
/// them), so that they pickle by reference (a Ray task's error reaches the driver as itself).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let types = [
        ("Error", py.get_type::<Error>()),
        ("ConfigError", py.get_type::<ConfigError>()),
        ("InputError", py.get_type::<InputError>()),
        ("BakeError", py.get_type::<BakeError>()),
        ("LoadError", py.get_type::<LoadError>()),
        ("WriteError", py.get_type::<WriteError>()),
        ("TableError", py.get_type::<TableError>()),
        ("ExportError", py.get_type::<ExportError>()),
        ("PartError", py.get_type::<PartError>()),
    ];
    for (name, t) in types {
        t.setattr("__module__", "facetlod")?;
        m.add(name, t)?;
    }
    Ok(())
}
