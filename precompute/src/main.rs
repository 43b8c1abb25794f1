//! The `facetlod` command line (see `facetlod --help` and `docs/cli.md`): parse, run, and on
//! failure print one line naming the file and the problem and exit with status 1.
use std::process::ExitCode;

fn main() -> ExitCode {
    match facetlod::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("facetlod: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
