//! A bake split into parts by camera distance, for farms: `facetlod bake --part K/N` bakes only
//! part K of N of the grid's camera distances into a part file, and [`merge_files`]
//! (`facetlod merge`) joins the N part files into the table the whole bake writes, byte for byte
//! and content hash included. A distance's values depend only on that distance (its window, its
//! views), so the parts are the whole bake's values, cut apart.
//!
//! The share ([`share`]) is deterministic: distances sorted by their estimated CPU time
//! ([`cost::estimate`] at its default refinement rate: the base rendering, the edge refinement
//! and the metric, so neither the near windows nor the far silhouettes are forgotten) are dealt
//! to the part with the least time so far (longest processing time first; ties to the lower
//! part, then the lower distance).
//!
//! A part file (`NAME.part-K-of-N.facetlod-part`) holds, little-endian: the magic `FLODPART`,
//! the format version (u32), K and N (u32), the whole camera axis (u32 count, f64 values), the
//! part's distance indices (u32 count, u32 values), a table of the part's distances (u64 length,
//! its bytes: the whole bake's header, axes and LODs, its camera axis cut to the part), and the
//! part's values before quantisation (u64 count, f64 values, then the same for the per-view
//! values), which the merge encodes as the whole bake does.

use std::path::{Path, PathBuf};

use crate::config::BakeSettings;
use crate::engine::cost;
use crate::write;

/// The part file's magic bytes.
const MAGIC: &[u8; 8] = b"FLODPART";
/// The part file format's version.
const VERSION: u32 = 1;
/// The part files' extension.
pub const PART_EXTENSION: &str = "facetlod-part";

/// Part `k` of `n` (1-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Part {
    /// Which part, 1 ..= n.
    pub k: u32,
    /// How many parts.
    pub n: u32,
}

/// Why a part could not be baked or merged.
#[derive(Debug, thiserror::Error)]
pub enum PartError {
    /// `--part` is not `K/N` with 1 ≤ K ≤ N.
    #[error("--part {0:?}: expected K/N with 1 ≤ K ≤ N, e.g. 2/3")]
    Spec(String),
    /// More parts than camera distances.
    #[error(
        "{n} parts but the grid has only {distances} camera distances: use at most {distances}"
    )]
    TooMany {
        /// Parts asked for.
        n: u32,
        /// Camera distances of the grid.
        distances: usize,
    },
    /// Reading a part file.
    #[error("{}: cannot read the part file", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Not a part file, or a damaged one.
    #[error("{}: not a facetlod part file ({reason})", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Parts of different bakes, or a set that is not K = 1 ..= N once each.
    #[error("{}: {reason}", path.display())]
    Mismatch {
        /// The file that does not fit.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// No part files given.
    #[error("no part files to merge")]
    Empty,
    /// The output would replace one of the parts.
    #[error("{}: the merged table would replace the part file {}; choose another output", output.display(), input.display())]
    OutputIsInput {
        /// The output.
        output: PathBuf,
        /// The part it names.
        input: PathBuf,
    },
    /// The table writer refused the merged data.
    #[error("{}: cannot build the merged table", path.display())]
    Table {
        /// The output.
        path: PathBuf,
        /// The cause.
        #[source]
        source: facetlod_tables::WriteError,
    },
    /// Writing the merged table.
    #[error(transparent)]
    Write(#[from] write::WriteError),
}

impl Part {
    /// Reads `K/N`.
    pub fn parse(text: &str) -> Result<Self, PartError> {
        let bad = || PartError::Spec(text.to_owned());
        let (k, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let k: u32 = k.trim().parse().map_err(|_| bad())?;
        let n: u32 = n.trim().parse().map_err(|_| bad())?;
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Self { k, n })
    }
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// The part file of `part` beside the table `output`: `bunny.facetlod` →
/// `bunny.part-2-of-3.facetlod-part`.
pub fn part_output(output: &Path, part: Part) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "table".into());
    output.with_file_name(format!(
        "{stem}.part-{}-of-{}.{PART_EXTENSION}",
        part.k, part.n
    ))
}

/// The chain the share plans for: the reference and four LODs rendered, four compared (the
/// demo's and the shared models' chains). The share is a function of the settings alone, so
/// that every machine, and a planner that has not loaded the models, deals the same parts.
const PLANNED_MODELS: usize = 5;

/// The indices (increasing) of `s`'s camera distances that part `part` bakes.
pub fn share(s: &BakeSettings, part: Part) -> Result<Vec<usize>, PartError> {
    let m = s.camera_distances.len();
    if part.n as usize > m {
        return Err(PartError::TooMany {
            n: part.n,
            distances: m,
        });
    }
    let cost = cost::estimate(
        s,
        PLANNED_MODELS,
        PLANNED_MODELS - 1,
        1,
        cost::DEFAULT_REFINE_RATE,
    );
    let seconds: Vec<f64> = cost.distances.iter().map(|d| d.cpu_seconds()).collect();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| seconds[b].total_cmp(&seconds[a]).then(a.cmp(&b)));
    let mut load = vec![0.0f64; part.n as usize];
    let mut mine = Vec::new();
    for i in order {
        let mut p = 0;
        for (q, l) in load.iter().enumerate() {
            if *l < load[p] {
                p = q;
            }
        }
        load[p] += seconds[i];
        if p + 1 == part.k as usize {
            mine.push(i);
        }
    }
    mine.sort_unstable();
    Ok(mine)
}

/// `s` cut to part `part`'s camera distances ([`share`]), with those indices.
pub fn part_settings(
    s: &BakeSettings,
    part: Part,
) -> Result<(BakeSettings, Vec<usize>), PartError> {
    let indices = share(s, part)?;
    let cut = BakeSettings {
        camera_distances: indices.iter().map(|&i| s.camera_distances[i]).collect(),
        ..s.clone()
    };
    Ok((cut, indices))
}

/// One part of a bake, as its file holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct PartFile {
    /// Which part.
    pub part: Part,
    /// The whole bake's camera axis.
    pub cameras: Vec<f64>,
    /// The part's indices into `cameras`, increasing.
    pub indices: Vec<usize>,
    /// The table of the part's distances (the whole bake's header).
    pub table: Vec<u8>,
    /// The part's view-aggregate values, clamped, in its table's order.
    pub probabilities: Vec<f64>,
    /// Its per-view values, with `--per-view`.
    pub per_view: Option<Vec<f64>>,
}

impl PartFile {
    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(64 + self.table.len() + 8 * self.probabilities.len());
        b.extend_from_slice(MAGIC);
        for v in [VERSION, self.part.k, self.part.n, self.cameras.len() as u32] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        self.cameras
            .iter()
            .for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
        b.extend_from_slice(&(self.indices.len() as u32).to_le_bytes());
        self.indices
            .iter()
            .for_each(|&i| b.extend_from_slice(&(i as u32).to_le_bytes()));
        b.extend_from_slice(&(self.table.len() as u64).to_le_bytes());
        b.extend_from_slice(&self.table);
        let values = |b: &mut Vec<u8>, v: &[f64]| {
            b.extend_from_slice(&(v.len() as u64).to_le_bytes());
            v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
        };
        values(&mut b, &self.probabilities);
        values(&mut b, self.per_view.as_deref().unwrap_or(&[]));
        b
    }

    /// Reads a part file's bytes (`path` names it in errors).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, PartError> {
        let bad = |reason: &str| PartError::Malformed {
            path: path.to_path_buf(),
            reason: reason.to_owned(),
        };
        let mut r = Reader { bytes, at: 0 };
        if r.take(8).ok_or_else(|| bad("too short"))? != MAGIC {
            return Err(bad("no FLODPART magic"));
        }
        let version = r.u32().ok_or_else(|| bad("truncated header"))?;
        if version != VERSION {
            return Err(bad(&format!(
                "format version {version}, expected {VERSION}"
            )));
        }
        let (k, n) = (r.u32(), r.u32());
        let part = match (k, n) {
            (Some(k), Some(n)) if k >= 1 && k <= n => Part { k, n },
            _ => return Err(bad("invalid part number")),
        };
        let m = r.u32().ok_or_else(|| bad("truncated header"))? as usize;
        let cameras = r.f64s(m).ok_or_else(|| bad("truncated camera axis"))?;
        let p = r.u32().ok_or_else(|| bad("truncated indices"))? as usize;
        let indices = (0..p)
            .map(|_| r.u32().map(|i| i as usize))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| bad("truncated indices"))?;
        let t = r.u64().ok_or_else(|| bad("truncated table"))?;
        let table = r
            .take(usize::try_from(t).map_err(|_| bad("table too large"))?)
            .ok_or_else(|| bad("truncated table"))?
            .to_vec();
        let mut values = || -> Option<Vec<f64>> {
            let len = usize::try_from(r.u64()?).ok()?;
            r.f64s(len)
        };
        let probabilities = values().ok_or_else(|| bad("truncated values"))?;
        let per_view = values().ok_or_else(|| bad("truncated per-view values"))?;
        if r.at != bytes.len() {
            return Err(bad("trailing bytes"));
        }
        Ok(Self {
            part,
            cameras,
            indices,
            table,
            probabilities,
            per_view: (!per_view.is_empty()).then_some(per_view),
        })
    }
}

/// A cursor over a part file's bytes (`None`: past the end).
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.at.checked_add(n)?;
        let s = self.bytes.get(self.at..end)?;
        self.at = end;
        Some(s)
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn f64s(&mut self, n: usize) -> Option<Vec<f64>> {
        let raw = self.take(n.checked_mul(8)?)?;
        raw.chunks_exact(8)
            .map(|c| c.try_into().ok().map(f64::from_le_bytes))
            .collect()
    }
}

mod merge;
pub use merge::{merge, merge_files, MergeReport};

#[cfg(test)]
mod tests;
