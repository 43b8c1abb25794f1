//! Small things users hit (issue 33 §6), each through the `facetlod` binary: a model of another
//! format named with how to convert it, a misaligned LOD warned naming both bounds, `inspect`
//! on a model and its summary, values echoed as typed, the `lods` log's legend and count, long
//! names shortened, a list option given apart, and the preview's time claims agreeing. (The
//! unnamed temporary of table writes is tested in `facetlod_bake::write`.)

mod common;

use std::path::{Path, PathBuf};

use facetlod_bake::scene::gltf_writer::GltfWriter;
use serde_json::json;

use common::{error_line, run, stderr, stdout};

/// Settings that bake the demo in well under a second even in the dev profile.
const TINY: &[&str] = &[
    "--preset",
    "preview",
    "--viewport-height",
    "64",
    "--views",
    "0,8",
    "--camera-distances",
    "2,4,8",
    "--lights",
    "10,100",
    "--observer-distances",
    "0.5,2",
    "--edge-samples",
    "16",
];

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("users", name)
}

/// A UV sphere of radius `scale` at the origin as a `.glb`.
fn write_sphere(path: &Path, stacks: u32, slices: u32, scale: f32) {
    let m = facetlod_bake::procedural::uv_sphere(stacks, slices);
    let p: Vec<[f32; 3]> = m
        .positions
        .iter()
        .map(|v| (*v * scale).to_array())
        .collect();
    let idx: Vec<u32> = m.triangles.iter().flatten().copied().collect();
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, None, &idx, json!({"name": "ball"}));
    std::fs::write(path, w.to_glb()).expect("write glb");
}

/// The demo baked with [`TINY`] into `dir/t.facetlod`.
fn tiny_table(dir: &Path) -> &'static str {
    let mut args = vec!["bake", "-o", "t.facetlod", "--quiet"];
    args.extend_from_slice(TINY);
    let o = run(dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    "t.facetlod"
}

#[test]
fn a_model_of_another_format_is_named_with_how_to_convert_it() {
    let dir = scratch("obj");
    std::fs::write(
        dir.join("cow.obj"),
        "# exported\nmtllib cow.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    write_sphere(&dir.join("ball.glb"), 8, 16, 1.0);
    for args in [
        &["bake", "cow.obj"][..],
        &["bake", "ball.glb", "--lod", "cow.obj"],
        &["lods", "cow.obj"],
    ] {
        let e = error_line(&run(&dir, args));
        assert!(
            e.contains("cow.obj: a Wavefront OBJ file, not glTF 2.0")
                && e.contains("npx obj2gltf -i cow.obj -o cow.glb")
                && !e.contains("invalid glTF JSON"),
            "{args:?}: {e}"
        );
    }
    // OBJ text under another name is recognised by its statements.
    std::fs::copy(dir.join("cow.obj"), dir.join("cow.gltf")).unwrap();
    let e = error_line(&run(&dir, &["bake", "cow.gltf"]));
    assert!(e.contains("Wavefront OBJ"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_misaligned_lod_is_warned_naming_both_bounds() {
    let dir = scratch("bounds");
    write_sphere(&dir.join("ball.glb"), 16, 32, 1.0);
    // Another model 12 times as large given as LOD 1 (homer baked with `--lod cow.glb`).
    write_sphere(&dir.join("big.glb"), 8, 16, 12.0);
    let mut args = vec!["bake", "ball.glb", "--lod", "big.glb", "-o", "t.facetlod"];
    args.extend_from_slice(TINY);
    let o = run(&dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let warning = err
        .lines()
        .find(|l| l.contains("bounding sphere"))
        .unwrap_or_else(|| panic!("no bounds warning: {err}"));
    for want in [
        "warning: LOD 1 (\"big\")",
        "(centre (0.0000, 0.0000, 0.0000), radius 12.0000)",
        "does not match LOD 0's (centre (0.0000, 0.0000, 0.0000), radius 1.0000)",
        "12.00× as large",
        "tolerance 5 %",
    ] {
        assert!(warning.contains(want), "{want:?} missing in {warning}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn inspect_names_a_model_and_prints_a_summary_first() {
    let dir = scratch("inspect");
    write_sphere(&dir.join("ball.glb"), 8, 16, 1.0);
    let e = error_line(&run(&dir, &["inspect", "ball.glb"]));
    assert!(
        e.contains("ball.glb: a glTF model, not a facetlod table")
            && e.contains("`facetlod bake ball.glb` writes ball.facetlod")
            && !e.contains("bad magic"),
        "{e}"
    );
    // The other table commands say the same.
    let e = error_line(&run(&dir, &["tune", "ball.glb", "--threshold", "0.25"]));
    assert!(e.contains("a glTF model, not a facetlod table"), "{e}");
    // A missing file is still "cannot read".
    let e = error_line(&run(&dir, &["inspect", "gone.glb"]));
    assert!(e.contains("gone.glb: cannot read the table"), "{e}");

    let t = tiny_table(&dir);
    let summary = stdout(&run(&dir, &["inspect", t]));
    assert!(
        summary
            .contains("its range per LOD over the table's 2 light levels × 2 observer distances")
            && summary.contains("4 (L, d) slices of 3 camera distances: `--cells` prints them all"),
        "{summary}"
    );
    assert!(!summary.contains("L = 10 cd/m², d = 0.5 m"), "{summary}");
    // One summary row per LOD (the demo has 5): no slice printed by default.
    let rows = summary
        .lines()
        .filter(|l| l.trim_start().starts_with("LOD ") && l.contains(".."))
        .count();
    assert_eq!(rows, 5, "{summary}");
    let cells = stdout(&run(&dir, &["inspect", t, "--cells"]));
    for slice in [
        "L = 10 cd/m², d = 0.5 m",
        "L = 10 cd/m², d = 2 m",
        "L = 100 cd/m², d = 0.5 m",
        "L = 100 cd/m², d = 2 m",
    ] {
        assert!(cells.contains(slice), "{slice} missing: {cells}");
    }
    // --light/--observer pick one slice, as before.
    let one = stdout(&run(
        &dir,
        &["inspect", t, "--light", "100", "--observer", "2"],
    ));
    assert!(
        one.contains("L = 100 cd/m², d = 2 m") && !one.contains("d = 0.5 m"),
        "{one}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn values_are_echoed_as_typed() {
    let dir = scratch("typed");
    let t = tiny_table(&dir);
    let cases: Vec<Vec<&str>> = vec![
        vec!["tune", t, "--threshold", "-0.1"],
        vec![
            "select",
            t,
            "--light",
            "100",
            "--observer",
            "0.5",
            "--distance",
            "3",
            "-t",
            "-0.1",
        ],
        vec![
            "export",
            t,
            "--format",
            "json",
            "--threshold",
            "-0.1",
            "-o",
            "x.json",
        ],
        vec!["report", t, "--threshold", "-0.1", "-o", "x.html"],
        vec!["lods", "m.glb", "--threshold", "-0.1"],
        vec![
            "mask",
            "m.glb",
            "--lod",
            "m.glb",
            "--distance",
            "4",
            "--threshold",
            "-0.1",
        ],
    ];
    for args in &cases {
        let e = error_line(&run(&dir, args));
        assert!(
            e.contains("--threshold -0.1 is not a probability") && !e.contains("0.1000"),
            "{args:?}: {e}"
        );
    }
    let e = error_line(&run(
        &dir,
        &[
            "select",
            t,
            "--light",
            "100",
            "--observer",
            "-0.3",
            "--distance",
            "3",
            "-t",
            "0.2",
        ],
    ));
    assert!(e.contains("--observer -0.3 must be"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn lods_explains_lower_bounds_and_counts_every_evaluation() {
    let dir = scratch("lods");
    write_sphere(&dir.join("ball.glb"), 16, 32, 1.0);
    let triangles = 16 * 32 * 2 - 2 * 32;
    let budget = (triangles - 1).to_string();
    let args = [
        "lods",
        "ball.glb",
        "--budget",
        &budget,
        "--out-dir",
        "out",
        "--preset",
        "preview",
        "--viewport-height",
        "64",
        "--views",
        "0,8",
        "--camera-distances",
        "2,32",
        "--edge-samples",
        "16",
        "--max-evaluations",
        "4",
    ];
    let o = run(&dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let (err, out) = (stderr(&o), stdout(&o));
    assert!(
        err.contains("`P > x` a lower bound: the first views alone already put it over τ"),
        "no legend: {err}"
    );
    // Every candidate scored has its line; the summary counts them all, also those of the
    // distances the budget left out.
    let scored = err
        .lines()
        .filter(|l| l.trim_start().starts_with("LOD ") && l.contains("triangles, P "))
        .count();
    let summary = out
        .lines()
        .find(|l| l.contains("metric evaluations"))
        .unwrap_or_else(|| panic!("no summary: {out}"));
    assert!(
        summary.contains(&format!("({scored} metric evaluations")),
        "{scored} scored, summary: {summary}\n{err}"
    );
    let kept = out
        .lines()
        .filter(|l| l.starts_with("LOD ") && l.contains("evaluations,"))
        .count();
    assert!(kept >= 1, "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `.gltf` whose `edit` makes one name 100,000 characters long.
fn long_name_gltf(path: &Path, edit: impl FnOnce(&mut serde_json::Value, &str)) {
    let (p, n, idx) = facetlod_bake::scene::gltf_writer::unit_cube();
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({"name": "cube"}));
    let mut v: serde_json::Value = serde_json::from_slice(&w.to_gltf_embedded()).unwrap();
    edit(&mut v, &"a".repeat(100_000));
    std::fs::write(path, serde_json::to_vec(&v).unwrap()).unwrap();
}

#[test]
fn long_names_are_shortened_in_errors() {
    let dir = scratch("long");
    long_name_gltf(&dir.join("uri.gltf"), |v, long| {
        v["buffers"][0]["uri"] = json!(format!("{long}.bin"));
    });
    long_name_gltf(&dir.join("ext.gltf"), |v, long| {
        v["extensionsRequired"] = json!([long]);
    });
    long_name_gltf(&dir.join("mesh.gltf"), |v, long| {
        v["meshes"][0]["name"] = json!(long);
        v["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99);
    });
    for model in ["uri.gltf", "ext.gltf", "mesh.gltf"] {
        let e = error_line(&run(
            &dir,
            &["bake", model, "--lod", model, "-o", "t.facetlod"],
        ));
        assert!(
            e.len() < 1000 && e.contains('…'),
            "{model}: {} bytes",
            e.len()
        );
        assert!(e.starts_with(&format!("facetlod: error: {model}")), "{e}");
    }
    // The end of a long path stays: its extension.
    let e = error_line(&run(&dir, &["bake", "uri.gltf", "--lod", "uri.gltf"]));
    assert!(e.contains("aaaa.bin"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_list_option_given_apart_says_its_form() {
    let dir = scratch("apart");
    let t = tiny_table(&dir);
    let base = [
        "select",
        t,
        "--light",
        "100",
        "--observer",
        "0.5",
        "--distance",
        "3",
        "-t",
        "0.2",
    ];
    let mut args = base.to_vec();
    args.extend(["--view-dir", "0", "0", "1"]);
    let e = error_line(&run(&dir, &args));
    assert!(
        e.contains("--view-dir takes its values as one comma-separated argument, X,Y,Z")
            && e.contains("`--view-dir 0,0,1`"),
        "{e}"
    );
    // Negative components too, and the comma form still works.
    let mut args = base.to_vec();
    args.extend(["--view-dir", "-1", "0", "0", "--json"]);
    let e = error_line(&run(&dir, &args));
    assert!(e.contains("`--view-dir -1,0,0`"), "{e}");
    let mut args = base.to_vec();
    args.extend(["--view-dir", "-1,0,0"]);
    assert!(run(&dir, &args).status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

/// "about N s" after `after` in `text`.
fn seconds_after(text: &str, after: &str) -> Option<String> {
    let rest = &text[text.find(after)? + after.len()..];
    let rest = rest.trim_start().strip_prefix("about ")?;
    let n: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    (!n.is_empty() && rest[n.len()..].starts_with(" s")).then_some(n)
}

#[test]
fn the_preview_time_claims_agree_and_say_they_assume_an_idle_machine() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .unwrap()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
    let dir = scratch("time");
    let help = stdout(&run(&dir, &["bake", "--help"]))
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let in_readme = seconds_after(&readme, "`--preset preview` for a coarse grid in")
        .expect("the README's preview figure");
    let in_help = seconds_after(&help, "the demo in").expect("--help's preview figure");
    assert_eq!(
        in_readme, in_help,
        "README: {in_readme} s, --help: {in_help} s"
    );
    assert!(readme.contains(&format!("about {in_readme} s on 2 idle cores")));
    assert!(
        help.contains(&format!("about {in_help} s on 2 idle cores")),
        "{help}"
    );
    let mut args = vec!["bake", "-o", "t.facetlod"];
    args.extend_from_slice(TINY);
    let o = run(&dir, &args);
    assert!(
        stderr(&o).contains("threads of an idle machine"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
