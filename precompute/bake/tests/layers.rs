//! The library's layering (docs/architecture.md, "Inside facetlod-bake: the layers"): every
//! module imports only from modules of a lower layer, so the engine cannot call back into LOD
//! generation or the job layer, nor the stages into the jobs. Read from the sources: each
//! `crate::NAME` outside comments and `#[cfg(test)]` modules is an edge.
//!
//! `error` and `progress` are the vocabulary every layer returns and reports in; their edges
//! up are type names (the variants' error types, a `TimeEstimate`), listed in `VOCABULARY_UP`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Each top-level module and its layer (higher uses lower).
const LAYERS: &[(&str, i32)] = &[
    ("error", -1),
    ("progress", -1),
    ("scene", 0),
    ("tune", 0),
    ("camera", 1),
    ("procedural", 1),
    ("write", 1),
    ("export", 1),
    ("render", 2),
    ("config", 3),
    ("chain", 3),
    ("score", 4),
    ("engine", 5),
    ("generate", 6),
    ("hiding", 6),
    ("parts", 7),
    ("bake", 8),
];

/// The vocabulary's edges up, each a type name only.
const VOCABULARY_UP: &[(&str, &str)] = &[
    ("error", "bake"),      // bake::hash::HashError, bake::batch::BatchError
    ("error", "camera"),    // CameraError
    ("error", "chain"),     // LodError
    ("error", "engine"),    // engine::memory's limit
    ("error", "parts"),     // PartError
    ("error", "render"),    // RenderError
    ("error", "write"),     // WriteError
    ("progress", "engine"), // engine::cost::TimeEstimate
];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without comments and without `#[cfg(test)] mod … { … }` blocks.
fn code(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let t = line.trim_start();
        if t == "#[cfg(test)]"
            && lines
                .peek()
                .is_some_and(|n| n.trim_start().starts_with("mod "))
        {
            let mut depth = 0i32;
            for l in lines.by_ref() {
                depth += l.matches('{').count() as i32 - l.matches('}').count() as i32;
                if depth <= 0 && l.contains('}') || l.trim_end().ends_with(';') && depth == 0 {
                    break;
                }
            }
            continue;
        }
        if t.starts_with("//") {
            continue;
        }
        let line = line.split(" //").next().unwrap_or(line);
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// The top-level module a file under `src/` belongs to (`None`: lib.rs, test_util, tests).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    let name = first.strip_suffix(".rs").unwrap_or(first);
    let is_test = rel
        .file_name()
        .and_then(|f| f.to_str())
        .is_some_and(|f| f == "tests.rs" || f.ends_with("_tests.rs"));
    (name != "lib" && name != "test_util" && !is_test).then(|| name.to_string())
}

#[test]
fn every_module_imports_only_from_lower_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let layer: BTreeMap<&str, i32> = LAYERS.iter().copied().collect();
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    let mut modules = std::collections::BTreeSet::new();
    let mut wrong = Vec::new();
    for file in &files {
        let Some(m) = module_of(&src, file) else {
            continue;
        };
        modules.insert(m.clone());
        let Some(&own) = layer.get(m.as_str()) else {
            wrong.push(format!("{m}: a module not in LAYERS (give it a layer)"));
            continue;
        };
        let text = code(&std::fs::read_to_string(file).unwrap());
        for (i, _) in text.match_indices("crate::") {
            let rest = &text[i + 7..];
            let dep: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let Some(&theirs) = layer.get(dep.as_str()) else {
                continue; // metric, image: the metric crate's re-exports
            };
            let allowed =
                dep == m || theirs < own || VOCABULARY_UP.contains(&(m.as_str(), dep.as_str()));
            if !allowed {
                wrong.push(format!(
                    "{} uses crate::{dep} (layer {theirs}) from layer {own}",
                    file.strip_prefix(&src).unwrap().display()
                ));
            }
        }
    }
    wrong.sort();
    wrong.dedup();
    assert!(
        wrong.is_empty(),
        "imports against the layering:\n{}",
        wrong.join("\n")
    );
    // Every module of LAYERS exists, so the list cannot go stale silently.
    for (name, _) in LAYERS {
        assert!(
            modules.contains(*name),
            "LAYERS names {name}, which is not a module"
        );
    }
}
