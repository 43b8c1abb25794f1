//! LODs as nodes named `*_LOD0`, `*_LOD1`, … (the Unity/Unreal convention; SPEC §1 (b)) in one
//! glTF file, and the walk of the default scene's nodes that finds them.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use super::{invalid, LodChain, LodError, LodOrigin};
use crate::scene::{file_stem, Document, LoadOptions, SceneError, Visit};

/// Splits `name` into `(prefix, n)` when it ends in `_LOD<n>` (case-insensitive).
pub fn lod_suffix(name: &str) -> Option<(&str, u32)> {
    let upper = name.to_ascii_uppercase();
    let pos = upper.rfind("_LOD")?;
    let digits = name.get(pos + 4..)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((&name[..pos], digits.parse().ok()?))
}

/// Depth-first walk of a document's default scene: `(node, parent)` pairs in order.
pub(super) fn scene_nodes(doc: &Document) -> Result<Vec<(usize, Option<usize>)>, SceneError> {
    let mut w = Vec::new();
    let roots = doc.scene_roots(&mut w)?;
    let nodes = &doc.json().nodes;
    let mut out = Vec::new();
    let mut seen = vec![false; nodes.len()];
    let mut stack: Vec<(usize, Option<usize>)> = roots.iter().rev().map(|&r| (r, None)).collect();
    while let Some((n, parent)) = stack.pop() {
        let Some(node) = nodes.get(n) else {
            continue; // reported by the loader
        };
        if std::mem::replace(&mut seen[n], true) {
            continue;
        }
        out.push((n, parent));
        for c in node.children.iter().flatten().rev() {
            stack.push((c.value(), Some(n)));
        }
    }
    Ok(out)
}

impl LodChain {
    /// (b) Nodes named `*_LOD0`, `*_LOD1`, … in one file. Nodes sharing a parent and a name
    /// prefix form a group; chain level `k` draws, in each group, the node whose number is the
    /// `k`-th smallest number found in the file (or the group's coarsest below it when the
    /// group has fewer levels), and everything outside LOD nodes in every level.
    pub fn from_named_nodes(
        file: &Path,
        reference: Option<&Path>,
        load: &LoadOptions,
    ) -> Result<Self, LodError> {
        let doc = Document::open_with(file, load)?;
        Self::named_nodes_from_document(&doc, file, reference)
    }

    /// (b) from an already parsed document (e.g. bytes written by a test).
    pub fn named_nodes_from_document(
        doc: &Document,
        file: &Path,
        reference: Option<&Path>,
    ) -> Result<Self, LodError> {
        let nodes = scene_nodes(doc)?;
        let json = doc.json();
        let name_of = |n: usize| json.nodes.get(n).and_then(|x| x.name.as_deref());
        // group (parent, prefix) -> level -> nodes
        let mut groups: BTreeMap<(Option<usize>, String), BTreeMap<u32, Vec<usize>>> =
            BTreeMap::new();
        let mut node_group: HashMap<usize, ((Option<usize>, String), u32)> = HashMap::new();
        for &(n, parent) in &nodes {
            if let Some((prefix, level)) = name_of(n).and_then(lod_suffix) {
                let key = (parent, prefix.to_owned());
                groups
                    .entry(key.clone())
                    .or_default()
                    .entry(level)
                    .or_default()
                    .push(n);
                node_group.insert(n, (key, level));
            }
        }
        if groups.is_empty() {
            return Err(invalid(
                doc.file(),
                "no node of the default scene is named *_LOD<n>",
            ));
        }
        let levels: BTreeSet<u32> = groups.values().flat_map(|g| g.keys().copied()).collect();
        let mut warnings = Vec::new();
        let first_set: Vec<u32> = groups
            .values()
            .next()
            .map(|g| g.keys().copied().collect())
            .unwrap_or_default();
        if groups
            .values()
            .any(|g| g.keys().copied().collect::<Vec<_>>() != first_set)
        {
            warnings.push(format!(
                "{}: the *_LOD<n> groups have different level sets; a group without a level \
                 draws its nearest coarser-or-equal one",
                doc.file()
            ));
        }
        let mut lods = Vec::new();
        let mut origins = Vec::new();
        for &level in &levels {
            // Chosen level per group: the largest ≤ level, else the group's smallest.
            let chosen: HashMap<&(Option<usize>, String), u32> = groups
                .iter()
                .map(|(k, g)| {
                    let c = g
                        .keys()
                        .copied()
                        .rfind(|&l| l <= level)
                        .or_else(|| g.keys().next().copied())
                        .unwrap_or(level);
                    (k, c)
                })
                .collect();
            let mut drawn = Vec::new();
            let name = format!("{} LOD{level}", file_stem(Path::new(doc.file())));
            let loaded = doc.build(&name, &mut |n, node_name| match node_group.get(&n) {
                Some((key, l)) => {
                    if chosen.get(key) == Some(l) {
                        drawn.push(node_name.unwrap_or_default().to_owned());
                        Visit::Include
                    } else {
                        Visit::Skip
                    }
                }
                None => Visit::Include,
            })?;
            warnings.extend(loaded.warnings);
            lods.push(loaded.model);
            origins.push(LodOrigin::NamedNodes {
                path: file.to_path_buf(),
                level,
                nodes: drawn,
            });
        }
        let (r, ro) = Self::load_reference(reference, doc.options(), &mut warnings)?;
        Self::assemble(r, ro, lods, origins, warnings)
    }
}
