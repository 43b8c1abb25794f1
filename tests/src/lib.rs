//! Helpers shared by facetlod's end-to-end tests (in `tests/tests/`).
//!
//! Real models live in `../shared/models/` next to the repository (never copied into it).
//! [`shared_model`] finds them; when they are absent the test is skipped with a printed
//! notice, except under `CI=true`, where a missing model is a failure.

use std::path::{Path, PathBuf};

/// The repository root (the workspace directory).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

/// The shared data directory: `$FACETLOD_SHARED`, else `<repo>/../shared`.
pub fn shared_dir() -> PathBuf {
    match std::env::var_os("FACETLOD_SHARED") {
        Some(dir) => PathBuf::from(dir),
        None => repo_root().join("..").join("shared"),
    }
}

/// Whether we run under CI (`CI=true`), where missing shared data is an error.
pub fn in_ci() -> bool {
    std::env::var("CI")
        .map(|v| v == "true" || v == "1")
        .unwrap_or(false)
}

/// Path of `../shared/models/<name>`, or `None` (with a printed notice) when it is absent
/// outside CI. Panics under `CI=true` when the model is missing, so CI cannot silently skip.
pub fn shared_model(name: &str) -> Option<PathBuf> {
    let path = shared_dir().join("models").join(name);
    if path.is_file() {
        return Some(path);
    }
    if in_ci() {
        panic!(
            "CI=true but the shared model {} is missing (set FACETLOD_SHARED or check out ../shared)",
            path.display()
        );
    }
    eprintln!(
        "notice: skipping, shared model {} not found (fresh clone without ../shared)",
        path.display()
    );
    None
}

/// A fresh, empty scratch directory for one test (under the system temp dir, unique per
/// process and name). Tests remove it when they pass; a failing test leaves it for inspection.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facetlod-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("cannot create the scratch directory {}: {e}", dir.display());
    }
    dir
}
