//! `facetlod merge PART… -o TABLE`: joins the part files of `facetlod bake --part K/N`
//! ([`facetlod_bake::parts::merge_files`]) into the table the whole bake writes, byte for byte.

use std::path::PathBuf;

use clap::Args;
use facetlod_bake::bake::hash::hex;
use facetlod_bake::parts;

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod bake bunny.glb -l bunny-0.1.glb --part 1/3     # -> bunny.part-1-of-3.facetlod-part
  facetlod bake bunny.glb -l bunny-0.1.glb --part 2/3     #    (on other machines, in any order)
  facetlod bake bunny.glb -l bunny-0.1.glb --part 3/3
  facetlod merge bunny.part-*-of-3.facetlod-part -o bunny.facetlod";

/// `facetlod merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The part files, all N of them, in any order.
    #[arg(value_name = "PART", required = true)]
    pub parts: Vec<PathBuf>,
    /// The table to write (atomically; never one of the parts).
    #[arg(short, long, value_name = "TABLE")]
    pub output: PathBuf,
}

pub(super) fn run(a: MergeArgs) -> anyhow::Result<()> {
    let r = parts::merge_files(&a.parts, &a.output)?;
    outln!(
        "{}: merged {} parts ({} bytes, content hash {})",
        r.output.display(),
        r.parts,
        r.bytes,
        hex(&r.hash)
    );
    Ok(())
}
