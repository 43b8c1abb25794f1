//! `facetlod tune` (in progress).
use clap::Args;

pub(super) const EXAMPLES: &str = "";

/// `facetlod tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {}

pub(super) fn run(_a: TuneArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}
