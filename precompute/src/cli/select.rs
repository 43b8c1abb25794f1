//! `facetlod select` (in progress).
use clap::Args;

pub(super) const EXAMPLES: &str = "";

/// `facetlod select`.
#[derive(Debug, Args)]
pub struct SelectArgs {}

pub(super) fn run(_a: SelectArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}
