//! LODs from the `MSFT_lod` node extension (SPEC §1 (c); Microsoft's vendor extension to
//! glTF 2.0): a node listing coarser nodes by index, each drawn in its place.

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use super::nodes::scene_nodes;
use super::{invalid, LodChain, LodError, LodOrigin};
use crate::scene::{file_stem, Document, LoadOptions, Visit};

impl LodChain {
    /// (c) The `MSFT_lod` extension: a node with `MSFT_lod.ids = [a, b, …]` is LOD 0 and nodes
    /// `a`, `b`, … are LODs 1, 2, …; each drawn in the node's place (its own local transform
    /// under the node's parent). A node with fewer levels than others draws its coarsest one.
    pub fn from_msft_lod(
        file: &Path,
        reference: Option<&Path>,
        load: &LoadOptions,
    ) -> Result<Self, LodError> {
        let doc = Document::open_with(file, load)?;
        Self::msft_lod_from_document(&doc, file, reference)
    }

    /// (c) from an already parsed document.
    pub fn msft_lod_from_document(
        doc: &Document,
        file: &Path,
        reference: Option<&Path>,
    ) -> Result<Self, LodError> {
        let json = doc.json();
        let mut ids: HashMap<usize, Vec<usize>> = HashMap::new();
        for (n, node) in json.nodes.iter().enumerate() {
            let Some(ext) = node
                .extensions
                .as_ref()
                .and_then(|e| e.others.get("MSFT_lod"))
            else {
                continue;
            };
            let list = ext.get("ids").and_then(|v| v.as_array()).ok_or_else(|| {
                invalid(
                    doc.file(),
                    format!("node {n}: MSFT_lod without an `ids` array"),
                )
            })?;
            let mut v = Vec::new();
            for id in list {
                let i = id
                    .as_u64()
                    .map(|i| i as usize)
                    .filter(|&i| i < json.nodes.len())
                    .ok_or_else(|| {
                        invalid(
                            doc.file(),
                            format!("node {n}: MSFT_lod id {id} is not a node index"),
                        )
                    })?;
                v.push(i);
            }
            ids.insert(n, v);
        }
        let in_scene: BTreeSet<usize> = scene_nodes(doc)?.into_iter().map(|(n, _)| n).collect();
        ids.retain(|n, _| in_scene.contains(n));
        if ids.is_empty() {
            return Err(invalid(
                doc.file(),
                "no node of the default scene has the MSFT_lod extension",
            ));
        }
        let mut warnings = Vec::new();
        let counts: BTreeSet<usize> = ids.values().map(Vec::len).collect();
        if counts.len() > 1 {
            warnings.push(format!(
                "{}: MSFT_lod nodes list different numbers of levels ({counts:?}); nodes with \
                 fewer draw their coarsest",
                doc.file()
            ));
        }
        let nlevels = 1 + counts.iter().max().copied().unwrap_or(0);
        let stem = file_stem(Path::new(doc.file()));
        let mut lods = Vec::new();
        let mut origins = Vec::new();
        for level in 0..nlevels {
            let loaded = doc.build(&format!("{stem} MSFT_lod {level}"), &mut |n, _| match ids
                .get(&n)
            {
                Some(v) if level > 0 && !v.is_empty() => {
                    Visit::Replace(v[(level - 1).min(v.len() - 1)])
                }
                _ => Visit::Include,
            })?;
            warnings.extend(loaded.warnings);
            lods.push(loaded.model);
            origins.push(LodOrigin::MsftLod {
                path: file.to_path_buf(),
                level,
            });
        }
        let (r, ro) = Self::load_reference(reference, doc.options(), &mut warnings)?;
        Self::assemble(r, ro, lods, origins, warnings)
    }
}
