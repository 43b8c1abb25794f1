//! `facetlod bake` as a stage of an asset pipeline (issue 33, parts 1 and 2): the LODs a bake
//! generates are kept beside the table and found again by `export`, `report` and `signal`; a
//! folder bake attempts every asset, gives a model nothing can simplify invisibly a one-LOD
//! table, reports failures with their reason, summarises (`--summary-json`) and stops early
//! only with `--fail-fast`; each warning is printed once; the README's "Baking your models"
//! block runs as written.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use facetlod_bake::scene::gltf_writer::GltfWriter;
use serde_json::{json, Value};

use common::{run, stderr, stdout};

/// Settings that make a bake (and the perceptual search inside it) take about a second.
const FAST: &[&str] = &[
    "--preset",
    "preview",
    "--viewport-height",
    "96",
    "--views",
    "0,8,16",
];

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("pipe", name)
}

/// `args` followed by [`FAST`].
fn run_fast(dir: &Path, args: &[&str]) -> Output {
    let mut all = args.to_vec();
    all.extend_from_slice(FAST);
    run(dir, &all)
}

fn ok(o: &Output) -> &Output {
    assert!(o.status.success(), "failed:\n{}\n{}", stdout(o), stderr(o));
    o
}

/// A glTF writer holding one mesh.
fn writer(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> GltfWriter {
    let mut w = GltfWriter::new();
    let indices: Vec<u32> = triangles.iter().flatten().copied().collect();
    w.add_triangle_mesh(positions, None, &indices, json!({}));
    w
}

/// A UV sphere as a `.glb` (no normals: the loader computes them).
fn write_sphere(path: &Path, stacks: u32, slices: u32) {
    write_model(path, &facetlod_bake::procedural::uv_sphere(stacks, slices));
}

/// A procedural model's positions and triangles as a `.glb`.
fn write_model(path: &Path, m: &facetlod_bake::scene::Model) {
    let p: Vec<[f32; 3]> = m.positions.iter().map(|v| v.to_array()).collect();
    std::fs::write(path, writer(&p, &m.triangles).to_glb()).unwrap();
}

/// An icosahedron, 20 triangles: at every default target distance each simplification of it
/// is visible (the small tile of issue 33).
fn write_tile(path: &Path) {
    write_model(path, &facetlod_bake::procedural::icosphere(0));
}

/// A bumpy 5 × 2 grid of quads (20 triangles): invisible simplifications exist only far away,
/// so the search warns about the near distances.
fn write_bumpy_tile(path: &Path) {
    let mut p = Vec::new();
    for j in 0..3 {
        for i in 0..6 {
            let z = if (i + j) % 2 == 1 { 0.3 } else { 0.0 };
            p.push([i as f32 * 0.4 - 1.0, j as f32 * 0.4 - 0.4, z]);
        }
    }
    let mut f = Vec::new();
    for j in 0..2u32 {
        for i in 0..5u32 {
            let a = j * 6 + i;
            f.push([a, a + 1, a + 7]);
            f.push([a, a + 7, a + 6]);
        }
    }
    std::fs::write(path, writer(&p, &f).to_glb()).unwrap();
}

/// A sphere whose file requires `EXT_meshopt_compression` (which facetlod does not decode).
fn write_meshopt_compressed(path: &Path) {
    let m = facetlod_bake::procedural::uv_sphere(6, 12);
    let p: Vec<[f32; 3]> = m.positions.iter().map(|v| v.to_array()).collect();
    let mut w = writer(&p, &m.triangles);
    w.json_mut()["extensionsUsed"] = json!(["EXT_meshopt_compression"]);
    w.json_mut()["extensionsRequired"] = json!(["EXT_meshopt_compression"]);
    std::fs::write(path, w.to_gltf_embedded()).unwrap();
}

/// The JSON chunk of a `.glb`.
fn glb_json(path: &Path) -> Value {
    let b = std::fs::read(path).unwrap();
    let len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&b[20..20 + len]).unwrap()
}

fn table(path: &Path) -> (usize, String) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let t = facetlod_tables::Table::open(&bytes).unwrap();
    let hash: String = t
        .content_hash()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    (t.lod_count(), hash)
}

/// `bake MODEL` with no LODs writes the chain it generates beside the table, each file saying
/// how it was made; `export --format gltf`, `report` and `signal` then find it from the
/// table's name with no more than `--model`; the same for `--generate-lods` and `--pack
/// nodes`; a file in the way that facetlod did not write is refused, untouched.
#[test]
fn bake_keeps_the_lods_it_generates_and_the_other_commands_find_them() {
    let dir = scratch("keep");
    write_sphere(&dir.join("ball.glb"), 24, 48);
    let o = run_fast(&dir, &["bake", "ball.glb"]);
    ok(&o);
    let (lods, hash) = table(&dir.join("ball.facetlod"));
    assert!(lods >= 2, "a chain was generated: {}", stderr(&o));
    for k in 1..lods {
        let f = dir.join(format!("ball_LOD{k}.glb"));
        assert!(f.is_file(), "{} kept beside the table", f.display());
        let rec = &glb_json(&f)["asset"]["extras"]["facetlod"];
        assert_eq!(rec["method"], "perceptual search", "{rec}");
        assert_eq!(rec["table_content_hash"], hash.as_str(), "{rec}");
        assert!(rec["simplifier"].as_str().unwrap().contains("meshopt"));
        assert!(rec["lods"][k - 1]["target_triangles"].as_u64().is_some());
        assert_eq!(rec["search"]["threshold"], 0.25);
    }
    assert!(!dir.join(format!("ball_LOD{lods}.glb")).exists());
    assert!(
        stdout(&o).contains("wrote the generated LODs: ./ball_LOD1.glb"),
        "says where: {}",
        stdout(&o)
    );
    ok(&run(
        &dir,
        &[
            "export",
            "ball.facetlod",
            "--format",
            "gltf",
            "--threshold",
            "0.25",
            "--model",
            "ball.glb",
            "-o",
            "ball-switch.glb",
        ],
    ));
    assert!(dir.join("ball-switch.glb").is_file());
    ok(&run(
        &dir,
        &[
            "report",
            "ball.facetlod",
            "--model",
            "ball.glb",
            "-o",
            "ball.html",
        ],
    ));
    let html = std::fs::read_to_string(dir.join("ball.html")).unwrap();
    assert!(
        html.contains("id=\"why\""),
        "the report has the chain's pictures"
    );
    let o = run(
        &dir,
        &[
            "signal",
            "ball.glb",
            "--lod",
            "1",
            "--distance",
            "16",
            "--out-dir",
            "sig",
        ],
    );
    assert!(stderr(ok(&o)).contains("ball_LOD1.glb"), "{}", stderr(&o));
    // Unchanged on a rerun; the files stay.
    let o = run_fast(&dir, &["bake", "ball.glb"]);
    assert!(stdout(ok(&o)).contains("unchanged"), "{}", stdout(&o));
    // Fixed ratios, written beside their own table, found by its name.
    ok(&run_fast(
        &dir,
        &[
            "bake",
            "ball.glb",
            "--generate-lods",
            "0.5,0.25",
            "-o",
            "fixed.facetlod",
        ],
    ));
    let rec = &glb_json(&dir.join("fixed_LOD2.glb"))["asset"]["extras"]["facetlod"];
    assert_eq!(rec["method"], "ratios");
    assert_eq!(rec["lods"][1]["ratio"], 0.25);
    // Removed LOD files are written again (the table is not "unchanged" without them).
    let lod2 = std::fs::read(dir.join("fixed_LOD2.glb")).unwrap();
    for k in [1, 2] {
        std::fs::remove_file(dir.join(format!("fixed_LOD{k}.glb"))).unwrap();
    }
    let again = [
        "bake",
        "ball.glb",
        "--generate-lods",
        "0.5,0.25",
        "-o",
        "fixed.facetlod",
    ];
    let o = run_fast(&dir, &again);
    assert!(!stdout(ok(&o)).contains("unchanged"), "{}", stdout(&o));
    assert_eq!(
        std::fs::read(dir.join("fixed_LOD2.glb")).unwrap(),
        lod2,
        "deterministic"
    );
    ok(&run(
        &dir,
        &[
            "export",
            "fixed.facetlod",
            "--format",
            "gltf",
            "--threshold",
            "0.25",
            "--model",
            "ball.glb",
            "-o",
            "fixed-switch.glb",
        ],
    ));
    // One packed file instead.
    ok(&run_fast(
        &dir,
        &[
            "bake",
            "ball.glb",
            "--generate-lods",
            "0.5",
            "--pack",
            "nodes",
            "-o",
            "packed.facetlod",
        ],
    ));
    assert!(dir.join("packed_lods.glb").is_file());
    assert!(!dir.join("packed_LOD1.glb").exists());
    ok(&run(
        &dir,
        &[
            "report",
            "packed.facetlod",
            "--model",
            "ball.glb",
            "-o",
            "packed.html",
        ],
    ));
    // Someone else's file where an LOD would go: refused before the work, and kept.
    std::fs::write(dir.join("mine_LOD1.glb"), b"an artist's file").unwrap();
    let o = run_fast(
        &dir,
        &[
            "bake",
            "ball.glb",
            "--generate-lods",
            "0.5",
            "-o",
            "mine.facetlod",
        ],
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("mine_LOD1.glb") && stderr(&o).contains("not written by facetlod"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(dir.join("mine_LOD1.glb")).unwrap(),
        b"an artist's file"
    );
    assert!(!dir.join("mine.facetlod").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A folder with a model that has LODs, one that nothing simplifies invisibly and one in an
/// unsupported compression: the first two get tables (the second a one-LOD table with a note,
/// not a failure), the third fails with its reason, the summary and `--summary-json` say so
/// per asset, the exit status is non-zero, a rerun keeps both tables, and `--fail-fast` stops
/// at the failure.
#[test]
fn a_folder_bake_finishes_every_asset_and_summarises_it() {
    let dir = scratch("folder");
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    write_sphere(&models.join("ball.glb"), 24, 48);
    write_sphere(&models.join("ball-0.25.glb"), 6, 12);
    write_tile(&models.join("tile.glb"));
    write_meshopt_compressed(&models.join("compressed.gltf"));
    let args = [
        "bake",
        "models",
        "--output-dir",
        "tables",
        "--summary-json",
        "summary.json",
    ];
    let o = run_fast(&dir, &args);
    assert!(!o.status.success(), "a failed asset fails the run");
    let err = stderr(&o);
    let last = err.lines().last().unwrap_or_default();
    assert!(last.contains("1 of 3 models failed: compressed"), "{err}");
    assert!(err.contains("EXT_meshopt_compression"), "the reason: {err}");
    let out = stdout(&o);
    assert!(
        out.contains("summary: 1 baked, 0 unchanged, 1 no LODs needed, 1 failed"),
        "{out}"
    );
    assert!(out.contains("tile: no LODs needed"), "{out}");
    assert!(
        !err.contains("warning: tile"),
        "no warning for the tile: {err}"
    );
    let (ball_lods, ball_hash) = table(&dir.join("tables/ball.facetlod"));
    assert_eq!(ball_lods, 2);
    let (tile_lods, tile_hash) = table(&dir.join("tables/tile.facetlod"));
    assert_eq!(tile_lods, 1, "LOD 0 alone");
    let summary: Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let assets = summary["assets"].as_array().unwrap();
    let by_name = |n: &str| {
        assets
            .iter()
            .find(|a| a["name"] == n)
            .unwrap_or_else(|| panic!("{n} in {summary}"))
            .clone()
    };
    let (ball, tile, bad) = (by_name("ball"), by_name("tile"), by_name("compressed"));
    assert_eq!(ball["status"], "baked");
    assert_eq!(ball["content_hash"], ball_hash.as_str());
    assert_eq!(ball["model"], "models/ball.glb");
    assert_eq!(ball["lods"][0], "models/ball-0.25.glb");
    assert_eq!(ball["table"], "tables/ball.facetlod");
    assert!(ball["seconds"].as_f64().unwrap() >= 0.0);
    assert_eq!(tile["status"], "no-lods-needed");
    assert_eq!(tile["content_hash"], tile_hash.as_str());
    assert!(tile["message"].as_str().unwrap().contains("invisible"));
    assert_eq!(bad["status"], "failed");
    assert!(bad["message"]
        .as_str()
        .unwrap()
        .contains("EXT_meshopt_compression"));
    assert_eq!(summary["counts"]["failed"], 1);
    // A rerun: both tables unchanged (the tile's search is not run again), the failure again.
    let o = run_fast(&dir, &args);
    assert!(!o.status.success());
    assert!(
        stdout(&o).contains("summary: 0 baked, 2 unchanged, 0 no LODs needed, 1 failed"),
        "{}",
        stdout(&o)
    );
    // --fail-fast: the models after the failure (in path order) are not attempted.
    let mut fast = args.to_vec();
    fast.extend(["--fail-fast", "--force"]);
    let o = run_fast(&dir, &fast);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--fail-fast: 1 not attempted"),
        "{}",
        stderr(&o)
    );
    let summary: Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let statuses: Vec<&str> = summary["assets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["status"].as_str().unwrap())
        .collect();
    assert_eq!(statuses, ["baked", "failed", "not-attempted"], "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The perceptual search inside a bake: each warning printed once (an unmet distance was
/// printed three times in three wordings), and its successes are not warnings.
#[test]
fn each_warning_is_printed_once_and_successes_are_not_warnings() {
    let dir = scratch("once");
    write_bumpy_tile(&dir.join("tile.glb"));
    let o = run_fast(&dir, &["bake", "tile.glb"]);
    ok(&o);
    let err = stderr(&o);
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning:")).collect();
    assert!(!warnings.is_empty(), "the near distances are unmet: {err}");
    let mut distinct = warnings.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), warnings.len(), "{err}");
    for w in &warnings {
        assert!(
            w.contains("no LOD was made"),
            "only unmet distances warn: {w}"
        );
        let d = w.split(':').nth(1).unwrap().trim();
        let mentions = err.lines().filter(|l| l.contains(&format!("{d}:"))).count();
        assert_eq!(mentions, 1, "{d} reported once: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The README's "Baking your models" block, line by line as written (with settings appended
/// to the commands that bake, so that it runs in seconds), on stand-in models named as in it.
#[test]
fn the_readmes_baking_block_runs_as_written() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let section = &readme[readme.find("## Baking your models").unwrap()..];
    let block = &section[section.find("```sh\n").unwrap() + 6..];
    let block = &block[..block.find("```").unwrap()];
    let dir = scratch("readme");
    write_sphere(&dir.join("bunny.glb"), 24, 48);
    write_sphere(&dir.join("bunny-0.5.glb"), 16, 32);
    write_sphere(&dir.join("bunny-0.25.glb"), 12, 24);
    std::fs::create_dir_all(dir.join("models")).unwrap();
    write_sphere(&dir.join("models/rock.glb"), 16, 32);
    write_tile(&dir.join("models/tile.glb"));
    std::fs::write(
        dir.join("assets.toml"),
        "output_dir = \"tables\"\n[[model]]\npath = \"bunny.glb\"\nname = \"hero\"\n\
         generate_lods = [0.5]\n",
    )
    .unwrap();
    std::fs::create_dir_all(dir.join("examples")).unwrap();
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/bake.toml"),
        dir.join("examples/bake.toml"),
    )
    .unwrap();
    let mut ran = 0;
    for line in block.lines() {
        let command = line.split("  #").next().unwrap().trim();
        if command.is_empty() {
            continue;
        }
        let words: Vec<&str> = command.split_whitespace().collect();
        assert_eq!(words[0], "facetlod", "{line}");
        let o = match words[1] {
            "bake" | "lods" | "mask" => run_fast(&dir, &words[1..]),
            _ => run(&dir, &words[1..]),
        };
        assert!(
            o.status.success(),
            "README line failed: {command}\n{}\n{}",
            stdout(&o),
            stderr(&o)
        );
        ran += 1;
    }
    assert!(ran >= 10, "{ran} commands");
    let _ = std::fs::remove_dir_all(&dir);
}
