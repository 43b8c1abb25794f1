//! What the binary's test files share: running `facetlod` in a scratch folder and reading what
//! it printed. (`mod common;` in each test file; not every file uses every helper.)
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const BIN: &str = env!("CARGO_BIN_EXE_facetlod");

/// A new empty folder for one test (`prefix` names the test file, `name` the test).
pub fn scratch_in(prefix: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facetlod-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// `facetlod ARGS` run in `dir`.
pub fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run facetlod")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The error line of a failed run: the only `error:` line of stderr.
pub fn error_line(o: &Output) -> String {
    assert!(!o.status.success(), "expected a failure: {}", stdout(o));
    let err = stderr(o);
    let errors: Vec<&str> = err.lines().filter(|l| l.contains("error:")).collect();
    assert_eq!(errors.len(), 1, "exactly one error line: {err}");
    errors[0].to_string()
}
