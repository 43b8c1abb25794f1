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

pub use facetlod_bake::test_util::{in_ci, shared_dir, shared_model};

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
