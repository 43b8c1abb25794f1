//! `facetlod bake --part K/N` and `facetlod merge` (issue 36): the N part files of a bake,
//! baked in any order, merge into a table byte-identical to the whole bake's, content hash
//! included; a rerun keeps an unchanged part; a merge refuses missing, repeated, foreign and
//! truncated parts and never overwrites a part with the table.

mod common;

use std::path::Path;

use common::{error_line, run, stderr, stdout};

fn scratch_dir(name: &str) -> std::path::PathBuf {
    common::scratch_in("parts", name)
}

/// A small demo bake: the preview grid at a low resolution, per-view values on (so the merge
/// must carry the per-view block too).
const SMALL: &[&str] = &[
    "--preset",
    "preview",
    "--viewport-height",
    "48",
    "--per-view",
    "-q",
];

fn bake(dir: &Path, extra: &[&str]) {
    let mut args = vec!["bake"];
    args.extend_from_slice(SMALL);
    args.extend_from_slice(extra);
    let o = run(dir, &args);
    assert!(
        o.status.success(),
        "{:?}: {}{}",
        args,
        stdout(&o),
        stderr(&o)
    );
}

fn part_name(k: u32, n: u32) -> String {
    format!("demo.part-{k}-of-{n}.facetlod-part")
}

fn merge(dir: &Path, parts: &[String], out: &str) -> std::process::Output {
    let mut args: Vec<&str> = vec!["merge"];
    args.extend(parts.iter().map(String::as_str));
    args.extend(["-o", out]);
    run(dir, &args)
}

#[test]
fn parts_merge_into_the_whole_bakes_table_for_1_2_3_and_5_parts() {
    let dir = scratch_dir("identity");
    bake(&dir, &["-o", "whole.facetlod"]);
    let whole = std::fs::read(dir.join("whole.facetlod")).unwrap();
    for n in [1u32, 2, 3, 5] {
        // Bake the parts last to first: the order must not matter.
        for k in (1..=n).rev() {
            bake(
                &dir,
                &["-o", "demo.facetlod", "--part", &format!("{k}/{n}")],
            );
        }
        let mut parts: Vec<String> = (1..=n).map(|k| part_name(k, n)).collect();
        parts.reverse();
        let out = format!("merged-{n}.facetlod");
        let o = merge(&dir, &parts, &out);
        assert!(o.status.success(), "merge {n}: {}", stderr(&o));
        assert!(
            stdout(&o).contains(&format!("merged {n} parts")),
            "{}",
            stdout(&o)
        );
        let merged = std::fs::read(dir.join(&out)).unwrap();
        assert!(
            merged == whole,
            "{n} parts: the merged table differs from the whole bake"
        );
    }
    // A rerun of an unchanged part keeps it (same content hash); `-q` left out to see that.
    let o = run(
        &dir,
        &[
            &["bake"],
            &SMALL[..SMALL.len() - 1],
            &["-o", "demo.facetlod", "--part", "2/3"],
        ]
        .concat(),
    );
    assert!(stdout(&o).contains("unchanged"), "{}", stdout(&o));
}

#[test]
fn a_merge_refuses_incomplete_repeated_foreign_and_damaged_parts() {
    let dir = scratch_dir("refusals");
    for k in 1..=3 {
        bake(&dir, &["-o", "demo.facetlod", "--part", &format!("{k}/3")]);
    }
    // The same demo with other settings: a part of a different bake.
    bake(
        &dir,
        &[
            "-o",
            "other.facetlod",
            "--part",
            "3/3",
            "--background",
            "0.3",
        ],
    );
    let p = |k| part_name(k, 3);
    let missing = error_line(&merge(&dir, &[p(1), p(3)], "t.facetlod"));
    assert!(missing.contains("part 2/3 is missing"), "{missing}");
    let twice = error_line(&merge(&dir, &[p(1), p(1), p(2)], "t.facetlod"));
    assert!(twice.contains("given twice"), "{twice}");
    let foreign = error_line(&merge(
        &dir,
        &[p(1), p(2), "other.part-3-of-3.facetlod-part".into()],
        "t.facetlod",
    ));
    assert!(foreign.contains("bake"), "{foreign}");
    let before = std::fs::read(dir.join(p(1))).unwrap();
    let onto = error_line(&merge(&dir, &[p(1), p(2), p(3)], &p(1)));
    assert!(onto.contains("replace the part file"), "{onto}");
    assert_eq!(
        std::fs::read(dir.join(p(1))).unwrap(),
        before,
        "a part was overwritten"
    );
    // A truncated part: a clear error, no table written.
    std::fs::write(dir.join("cut.facetlod-part"), &before[..before.len() / 2]).unwrap();
    let cut = error_line(&merge(
        &dir,
        &["cut.facetlod-part".into(), p(2), p(3)],
        "t.facetlod",
    ));
    assert!(cut.contains("cut.facetlod-part"), "{cut}");
    assert!(
        !dir.join("t.facetlod").exists(),
        "a failed merge wrote a table"
    );
    // `--part` with `--report` is refused by name: a part has no table to report on.
    let o = run(&dir, &["bake", "--part", "1/2", "--report"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--report"), "{}", stderr(&o));
    for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
        let o = run(&dir, &["bake", "--part", bad]);
        assert!(!o.status.success(), "--part {bad} was accepted");
        assert!(stderr(&o).contains("--part"), "{bad}: {}", stderr(&o));
    }
}
