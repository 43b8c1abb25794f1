//! Joining part files into the whole bake's table ([`merge`], [`merge_files`]).

use std::path::{Path, PathBuf};

use facetlod_tables::{Grid, Table, TableInput, VIEW_COUNT};

use super::{PartError, PartFile};
use crate::write;

/// What [`merge_files`] wrote.
#[derive(Clone, Debug)]
pub struct MergeReport {
    /// The table.
    pub output: PathBuf,
    /// Parts joined.
    pub parts: usize,
    /// The table's size in bytes.
    pub bytes: usize,
    /// Its content hash (the whole bake's).
    pub hash: [u8; 32],
}

/// One opened part: its file, its contents and its table.
struct Opened<'a> {
    path: &'a Path,
    file: &'a PartFile,
    table: Table<'a>,
}

/// The table the whole bake writes, from all `n` of its parts (in any order): the parts must
/// be K = 1 ..= N once each, of one bake (same header, axes, LODs), their distances the whole
/// camera axis once.
pub fn merge(parts: &[(PathBuf, PartFile)]) -> Result<Vec<u8>, PartError> {
    let (first_path, first) = parts.first().ok_or(PartError::Empty)?;
    let opened = parts
        .iter()
        .map(|(path, file)| {
            let table = Table::open(&file.table).map_err(|e| PartError::Malformed {
                path: path.clone(),
                reason: format!("its table does not open: {e}"),
            })?;
            Ok(Opened { path, file, table })
        })
        .collect::<Result<Vec<_>, PartError>>()?;
    check_set(&opened, first_path, first)?;
    let t0 = &opened[0].table;
    let (nl, no, nlod) = (
        t0.light_axis().len(),
        t0.observer_axis().len(),
        t0.lod_count(),
    );
    let m = first.cameras.len();
    let whole = Grid {
        lights: nl,
        observers: no,
        cameras: m,
        lods: nlod,
    };
    let block = whole.block_len();
    let mut probabilities = vec![0.0; block];
    let mut per_view = first
        .per_view
        .as_ref()
        .map(|_| vec![0.0; VIEW_COUNT * block]);
    for o in &opened {
        let grid = o.table.grid();
        let local = grid.block_len();
        let mismatch = |reason: &str| PartError::Mismatch {
            path: o.path.to_path_buf(),
            reason: reason.to_owned(),
        };
        if o.file.probabilities.len() != local {
            return Err(mismatch("its value count does not match its table's grid"));
        }
        scatter(
            &grid,
            &whole,
            &o.file.indices,
            &o.file.probabilities,
            &mut probabilities,
        );
        match (per_view.as_mut(), o.file.per_view.as_ref()) {
            (Some(all), Some(pv)) if pv.len() == VIEW_COUNT * local => {
                for v in 0..VIEW_COUNT {
                    let (src, dst) = (&pv[v * local..(v + 1) * local], v * block);
                    scatter(
                        &grid,
                        &whole,
                        &o.file.indices,
                        src,
                        &mut all[dst..dst + block],
                    );
                }
            }
            (None, None) => {}
            _ => {
                return Err(mismatch(
                    "its per-view values do not match the other parts'",
                ))
            }
        }
    }
    let input = TableInput {
        light: t0.light_axis().iter().map(f64::from).collect(),
        observer: t0.observer_axis().iter().map(f64::from).collect(),
        camera: first.cameras.clone(),
        triangle_counts: t0.triangle_counts().collect(),
        metadata: t0.metadata(),
        probabilities,
        per_view,
    };
    facetlod_tables::write_table(&input).map_err(|source| PartError::Table {
        path: first_path.clone(),
        source,
    })
}

/// Checks that the parts are one bake's K = 1 ..= N once each and cover its camera axis once.
fn check_set(opened: &[Opened<'_>], first_path: &Path, first: &PartFile) -> Result<(), PartError> {
    let n = first.part.n as usize;
    let m = first.cameras.len();
    let mut seen_part = vec![false; n];
    let mut seen_distance = vec![false; m];
    let t0 = &opened[0].table;
    for o in opened {
        let mismatch = |reason: String| PartError::Mismatch {
            path: o.path.to_path_buf(),
            reason,
        };
        let f = o.file;
        if f.part.n as usize != n || f.cameras != first.cameras {
            return Err(mismatch(format!(
                "part {} is of another split or grid than {} (part {})",
                f.part,
                first_path.display(),
                first.part
            )));
        }
        let t = &o.table;
        let same_bake = t.metadata() == t0.metadata()
            && t.light_axis().iter().eq(t0.light_axis().iter())
            && t.observer_axis().iter().eq(t0.observer_axis().iter())
            && t.triangle_counts().eq(t0.triangle_counts())
            && t.has_per_view() == t0.has_per_view();
        if !same_bake {
            return Err(mismatch(format!(
                "part {} is of another bake than {} (header, axes or LODs differ)",
                f.part,
                first_path.display()
            )));
        }
        if std::mem::replace(&mut seen_part[f.part.k as usize - 1], true) {
            return Err(mismatch(format!("part {} is given twice", f.part)));
        }
        let axis: Vec<f32> = t.camera_axis().iter().collect();
        let expected: Option<Vec<f32>> = f
            .indices
            .iter()
            .map(|&i| first.cameras.get(i).map(|&c| c as f32))
            .collect();
        if expected.as_ref() != Some(&axis) {
            return Err(mismatch(
                "its distances do not match its table's camera axis".into(),
            ));
        }
        for &i in &f.indices {
            if std::mem::replace(&mut seen_distance[i], true) {
                return Err(mismatch(format!(
                    "camera distance {} is in two parts",
                    first.cameras[i]
                )));
            }
        }
    }
    if let Some(k) = seen_part.iter().position(|s| !s) {
        return Err(PartError::Mismatch {
            path: first_path.to_path_buf(),
            reason: format!("part {}/{n} is missing", k + 1),
        });
    }
    if let Some(i) = seen_distance.iter().position(|s| !s) {
        return Err(PartError::Mismatch {
            path: first_path.to_path_buf(),
            reason: format!("no part has camera distance {}", first.cameras[i]),
        });
    }
    Ok(())
}

/// Writes a part's table-ordered block `src` (grid `part`, distances `indices` of the whole)
/// into the whole table's block `dst` (the one index rule, [`Grid::index`]).
fn scatter(part: &Grid, whole: &Grid, indices: &[usize], src: &[f64], dst: &mut [f64]) {
    for l in 0..part.lights {
        for o in 0..part.observers {
            for (c, &ci) in indices.iter().enumerate() {
                for lod in 0..part.lods {
                    if let (Some(i), Some(j)) =
                        (part.index(l, o, c, lod), whole.index(l, o, ci, lod))
                    {
                        dst[j] = src[i];
                    }
                }
            }
        }
    }
}

/// Reads the part files `paths`, merges them ([`merge`]) and writes the table to `output`
/// atomically (never over one of the parts).
pub fn merge_files(paths: &[PathBuf], output: &Path) -> Result<MergeReport, PartError> {
    if let Some(input) = paths.iter().find(|p| write::same_file(p, output)) {
        return Err(PartError::OutputIsInput {
            output: output.to_path_buf(),
            input: input.clone(),
        });
    }
    let parts = paths
        .iter()
        .map(|p| {
            let bytes = std::fs::read(p).map_err(|source| PartError::Read {
                path: p.clone(),
                source,
            })?;
            Ok((p.clone(), PartFile::from_bytes(&bytes, p)?))
        })
        .collect::<Result<Vec<_>, PartError>>()?;
    let bytes = merge(&parts)?;
    let hash = *Table::open(&bytes)
        .map_err(|e| PartError::Malformed {
            path: output.to_path_buf(),
            reason: format!("the merged table does not open: {e}"),
        })?
        .content_hash();
    write::write_atomic(output, &bytes)?;
    Ok(MergeReport {
        output: output.to_path_buf(),
        parts: parts.len(),
        bytes: bytes.len(),
        hash,
    })
}
