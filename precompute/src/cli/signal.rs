//! `facetlod signal` (in progress).
use clap::Args;

pub(super) const EXAMPLES: &str = "";

/// `facetlod signal`.
#[derive(Debug, Args)]
pub struct SignalArgs {}

pub(super) fn run(_a: SignalArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}
