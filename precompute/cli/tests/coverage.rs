//! `--coverage exact` / `render.coverage = "exact"` (issue 37): the table records refinement
//! rule 3 and `inspect` names it; `--coverage sampled` is the default bake byte for byte (its
//! content hash included, so caches of sampled bakes stay valid); the numbers of the two rules
//! differ but agree (both are converged box filters of the same renders).

mod common;

use std::path::Path;

use common::{run, stderr, stdout};

/// A small demo bake: the preview grid at a low resolution.
fn bake(dir: &Path, out: &str, extra: &[&str]) -> Vec<u8> {
    let mut args = vec![
        "bake",
        "--preset",
        "preview",
        "--viewport-height",
        "64",
        "-q",
        "-o",
        out,
    ];
    args.extend_from_slice(extra);
    let o = run(dir, &args);
    assert!(o.status.success(), "{args:?}: {}{}", stdout(&o), stderr(&o));
    std::fs::read(dir.join(out)).expect("table")
}

#[test]
fn exact_coverage_is_rule_3_and_sampled_is_the_default() {
    let dir = common::scratch_in("coverage", "rule");
    let default = bake(&dir, "default.facetlod", &[]);
    let sampled = bake(&dir, "sampled.facetlod", &["--coverage", "sampled"]);
    assert_eq!(default, sampled, "--coverage sampled is the default bake");
    std::fs::write(dir.join("exact.toml"), "[render]\ncoverage = \"exact\"\n").unwrap();
    let from_config = bake(&dir, "config.facetlod", &["--config", "exact.toml"]);
    let exact = bake(&dir, "exact.facetlod", &["--coverage", "exact"]);
    assert_eq!(exact, from_config, "the flag and the config key agree");
    assert_ne!(exact, default);

    let o = run(&dir, &["inspect", "exact.facetlod", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["sampling"]["refinement_rule"].as_u64(), Some(3));
    let words = v["sampling"]["refinement"].as_str().unwrap_or_default();
    assert!(words.contains("exact"), "{words}");

    // Both rules converge to the pixel means: their cells lie close (measured 2026-12-22 on
    // this grid: 0.039; the sampled rule alone moves its cells by up to 0.05 when doubled).
    let (a, b) = (
        facetlod_tables::Table::open(&default).expect("table"),
        facetlod_tables::Table::open(&exact).expect("table"),
    );
    let mut worst = 0.0f32;
    for l in 0..a.light_axis().len() {
        for o in 0..a.observer_axis().len() {
            for c in 0..a.camera_axis().len() {
                for lod in 0..a.lod_count() {
                    let pa = a.probability(None, l, o, c, lod).expect("cell");
                    let pb = b.probability(None, l, o, c, lod).expect("cell");
                    worst = worst.max((pa - pb).abs());
                }
            }
        }
    }
    eprintln!("sampled vs exact: largest cell change {worst:.4}");
    assert!(worst < 0.1, "cells apart by {worst}");
}

#[test]
fn an_unknown_coverage_rule_is_refused() {
    let dir = common::scratch_in("coverage", "unknown");
    let o = run(&dir, &["bake", "--coverage", "analytic", "-q"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("exact") && e.contains("sampled"), "{e}");
    std::fs::write(dir.join("bad.toml"), "[render]\ncoverage = \"analytic\"\n").unwrap();
    let o = run(&dir, &["bake", "--config", "bad.toml", "-q"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("coverage") && e.contains("exact"), "{e}");
    assert!(!dir.join("facetlod-demo.facetlod").exists());
}
