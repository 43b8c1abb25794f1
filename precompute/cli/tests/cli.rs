//! The `facetlod` binary as a person or a build script runs it: `--help` with examples
//! everywhere, one-line errors with a non-zero exit status, batch bakes that continue past a
//! failing model, the README's `facetlod bake` demo, `select --json` equal to the runtime,
//! identical bytes whatever `--jobs`, and a bake killed or interrupted midway leaving the old
//! table intact.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use facetlod_runtime::{Query, Selector};

use common::{error_line, run, stderr, stdout, BIN};

/// Settings that bake the demo in well under a second even in the dev profile.
const TINY: &[&str] = &[
    "--preset",
    "preview",
    "--viewport-height",
    "96",
    "--views",
    "0,8,16",
    "--camera-distances",
    "2,4,8",
    "--lights",
    "10,100",
    "--observer-distances",
    "0.5,2",
    "--quiet",
];

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("cli", name)
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= c.len() {
                out.push(A[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A UV sphere as a self-contained `.gltf` (positions + u32 indices in a data: URI; no
/// normals, so the loader computes them).
fn write_sphere(path: &Path, stacks: u32, slices: u32) {
    let m = facetlod_bake::procedural::uv_sphere(stacks, slices);
    let mut buf = Vec::new();
    for p in &m.positions {
        for c in p.to_array() {
            buf.extend_from_slice(&c.to_le_bytes());
        }
    }
    let pos_len = buf.len();
    for t in &m.triangles {
        for i in t {
            buf.extend_from_slice(&i.to_le_bytes());
        }
    }
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in &m.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3","min":{:?},"max":{:?}}},
{{"bufferView":1,"componentType":5125,"count":{},"type":"SCALAR"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{pos_len}}},{{"buffer":0,"byteOffset":{pos_len},"byteLength":{}}}],
"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}]}}"#,
        m.positions.len(),
        lo,
        hi,
        m.triangles.len() * 3,
        buf.len() - pos_len,
        buf.len(),
        base64(&buf)
    );
    std::fs::write(path, json).expect("write gltf");
}

#[test]
fn help_has_examples_everywhere() {
    let dir = scratch("help");
    for sub in [
        &[][..],
        &["bake"],
        &["inspect"],
        &["select"],
        &["tune"],
        &["export"],
        &["lods"],
        &["signal"],
        &["mask"],
    ] {
        let mut args: Vec<&str> = sub.to_vec();
        args.push("--help");
        let o = run(&dir, &args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(stdout(&o).contains("Examples:"), "{args:?} has no examples");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_one_clear_line_and_a_failure_status() {
    let dir = scratch("errors");
    let e = error_line(&run(&dir, &["bake", "missing.glb", "--quiet"]));
    assert!(
        e.contains("missing.glb") && e.contains("no such file"),
        "{e}"
    );

    std::fs::write(dir.join("bad.toml"), "[grid]\nlights = [10, 5]\n").unwrap();
    let e = error_line(&run(&dir, &["bake", "--config", "bad.toml"]));
    assert!(e.contains("grid.lights") && e.contains("increasing"), "{e}");

    std::fs::write(dir.join("typo.toml"), "[render]\nsampels = 2\n").unwrap();
    let e = error_line(&run(&dir, &["bake", "--config", "typo.toml"]));
    assert!(e.contains("typo.toml") && e.contains("sampels"), "{e}");

    let e = error_line(&run(&dir, &["bake", "--camera-distances", "0.5,2"]));
    assert!(e.contains("grid.camera_distances"), "{e}");

    let e = error_line(&run(&dir, &["bake", "--views", "0,24"]));
    assert!(e.contains("render.views"), "{e}");

    let e = error_line(&run(&dir, &["bake", "--shading", "toon"]));
    assert!(e.contains("toon"), "{e}");

    std::fs::write(dir.join("junk.facetlod"), b"not a table at all").unwrap();
    for cmd in ["inspect", "tune"] {
        let mut args = vec![cmd, "junk.facetlod"];
        if cmd == "tune" {
            args.extend(["--threshold", "0.2"]);
        }
        let e = error_line(&run(&dir, &args));
        assert!(e.contains("junk.facetlod"), "{cmd}: {e}");
    }
    // A table of format version 1 (written by an older facetlod): refused with a rebake hint.
    std::fs::write(
        dir.join("old.facetlod"),
        include_bytes!("../../../runtime/tests/data/tiny-v1.facetlod"),
    )
    .unwrap();
    for cmd in ["inspect", "tune"] {
        let mut args = vec![cmd, "old.facetlod"];
        if cmd == "tune" {
            args.extend(["--threshold", "0.2"]);
        }
        let e = error_line(&run(&dir, &args));
        assert!(
            e.contains("old.facetlod") && e.contains("version 1") && e.contains("rebake"),
            "{cmd}: {e}"
        );
    }
    let e = error_line(&run(
        &dir,
        &[
            "select",
            "nope.facetlod",
            "--light",
            "1",
            "--observer",
            "1",
            "--distance",
            "3",
            "--threshold",
            "0.1",
        ],
    ));
    assert!(e.contains("nope.facetlod"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn batch_continues_past_a_failing_model_and_fails_at_the_end() {
    let dir = scratch("batch");
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    write_sphere(&models.join("ball.gltf"), 24, 48);
    write_sphere(&models.join("ball-0.25.gltf"), 6, 12);
    std::fs::write(models.join("broken.gltf"), "{ this is not json").unwrap();
    let mut args = vec!["bake", "models", "--output-dir", "out"];
    args.extend_from_slice(TINY);
    let o = run(&dir, &args);
    let e = error_line(&o);
    assert!(
        e.contains("1 of 2 models failed") && e.contains("broken"),
        "{e}"
    );
    assert!(
        stderr(&o).contains("broken.gltf"),
        "the failure names the file: {}",
        stderr(&o)
    );
    let table = std::fs::read(dir.join("out").join("ball.facetlod")).expect("ball was baked");
    let t = facetlod_tables::Table::open(&table).expect("valid table");
    assert_eq!(t.lod_count(), 2, "ball-0.25.gltf was taken as ball's LOD 1");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_bake_select_inspect_tune_and_jobs_determinism() {
    let dir = scratch("demo");
    // The README's first command (with a tiny grid): no model bakes the built-in demo into
    // the current directory and says where.
    let mut args = vec!["bake", "--jobs", "2"];
    args.extend_from_slice(TINY);
    let o = run(&dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("facetlod-demo.facetlod"),
        "{}",
        stdout(&o)
    );
    let bytes = std::fs::read(dir.join("facetlod-demo.facetlod")).expect("demo table");

    // --jobs 1 writes the same bytes.
    let mut args = vec!["bake", "-o", "j1.facetlod", "--jobs", "1"];
    args.extend_from_slice(TINY);
    assert!(run(&dir, &args).status.success());
    assert_eq!(std::fs::read(dir.join("j1.facetlod")).unwrap(), bytes);

    // Unchanged: skipped.
    let mut args = vec!["bake", "-o", "j1.facetlod"];
    args.extend_from_slice(TINY);
    let o = run(&dir, &args);
    assert!(
        o.status.success() && stdout(&o).contains("unchanged"),
        "{}",
        stdout(&o)
    );

    // select --json is the runtime's answer.
    let selector = Selector::open(&bytes).expect("opens");
    for (light, obs, d, t) in [
        (10.0f32, 0.5f32, 2.0f32, 0.1f32),
        (100.0, 2.0, 5.0, 0.3),
        (50.0, 1.0, 8.0, 0.9),
        (3.0, 0.1, 40.0, 0.01),
    ] {
        let (ls, os, ds, ts) = (
            light.to_string(),
            obs.to_string(),
            d.to_string(),
            t.to_string(),
        );
        let o = run(
            &dir,
            &[
                "select",
                "facetlod-demo.facetlod",
                "--light",
                &ls,
                "--observer",
                &os,
                "--distance",
                &ds,
                "--threshold",
                &ts,
                "--json",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        let rt = selector.select(&Query::new(light, obs, d), t);
        assert_eq!(v["lod"].as_u64(), Some(rt.lod as u64));
        assert_eq!(
            v["probability"].as_f64().map(|p| p as f32),
            Some(rt.probability)
        );
        assert_eq!(v["outside_grid"].as_bool(), Some(rt.outside_grid));
    }

    // --display: the preset's pitch, distance and light, converted by the runtime's `Display`,
    // and its panel's height as the viewport of --distance.
    let o = run(
        &dir,
        &[
            "select",
            "facetlod-demo.facetlod",
            "--display",
            "desktop-4k-27",
            "--distance",
            "5",
            "--threshold",
            "0.3",
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let monitor = facetlod_runtime::Display::from_panel(27.0, 3840.0, 2160.0, 200.0);
    let fov = selector.table().metadata().fov_y_deg.to_radians();
    let d_ref = selector.projection(fov, 2160.0).reference_distance(5.0);
    assert_eq!(
        v["reference_camera_distance"].as_f64().map(|d| d as f32),
        Some(d_ref)
    );
    let q = selector.display_query(&monitor, 0.6, 100.0, d_ref);
    let rt = selector.select(&q, 0.3);
    assert_eq!(v["lod"].as_u64(), Some(rt.lod as u64));
    assert_eq!(
        v["probability"].as_f64().map(|p| p as f32),
        Some(rt.probability)
    );
    let table_d = v["viewing"]["table_observer"].as_f64().unwrap() as f32;
    assert_eq!(table_d, q.observer_distance);
    assert!((table_d / 0.6 - 0.277 / 0.1557).abs() < 0.01, "{table_d}");

    // inspect in words and JSON.
    let o = run(&dir, &["inspect", "facetlod-demo.facetlod"]);
    let text = stdout(&o);
    assert!(o.status.success() && text.contains("LOD 4"), "{text}");
    // Format version 2's header in words: light, sampling, views rendered.
    for part in [
        "format version 2",
        "light headlight",
        "background 0.18",
        "2×2 base samples per pixel, up to 512 per edge pixel (rule 2",
        "until the standard error of the difference is under 0.008",
        "pooling σ = 0.3°",
        "3 of 24: 0, 8, 16 rendered",
    ] {
        assert!(text.contains(part), "{part:?} missing in\n{text}");
    }
    let o = run(&dir, &["inspect", "facetlod-demo.facetlod", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["lods"].as_array().map(Vec::len), Some(5));
    assert_eq!(v["axes"]["camera_radii"].as_array().map(Vec::len), Some(3));
    assert_eq!(v["format_version"].as_u64(), Some(2));
    assert_eq!(v["light"]["kind"].as_str(), Some("headlight"));
    assert_eq!(v["sampling"]["edge_samples"].as_u64(), Some(512));
    assert_eq!(v["sampling"]["refinement_rule"].as_u64(), Some(2));
    assert_eq!(v["sampling"]["edge_tolerance"].as_f64(), Some(0.008));
    assert_eq!(v["background"].as_f64(), Some(0.18));
    assert_eq!(v["views_rendered"], serde_json::json!([0, 8, 16]));

    // tune with a plot and a budget.
    let o = run(
        &dir,
        &[
            "tune",
            "facetlod-demo.facetlod",
            "--threshold",
            "0.1,0.5",
            "--budget",
            "200",
            "--plot",
            "tune.png",
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let avg = |i: usize| {
        v["thresholds"][i]["average_triangles"]
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    assert!(
        avg(1) <= avg(0),
        "a higher threshold draws no more triangles"
    );
    if let Some(r) = v["budget"]["result"].as_object() {
        assert!(r["average_triangles"].as_f64().unwrap_or(f64::MAX) <= 200.0);
    }
    assert!(std::fs::metadata(dir.join("tune.png"))
        .map(|m| m.len() > 1000)
        .unwrap_or(false));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Starts a slow bake into `dir/t.facetlod` (SPEC's full default grid, one thread), waits until
/// it is in its grid loop, then stops it: `signal` None kills it (SIGKILL), else
/// `kill -<signal>` (TERM, INT, HUP). Returns its exit status and the stderr that followed.
fn stop_a_bake(dir: &Path, signal: Option<&str>) -> (std::process::ExitStatus, String) {
    let mut child = Command::new(BIN)
        .args([
            "bake",
            "-o",
            "t.facetlod",
            "--viewport-height",
            "1080",
            "--samples",
            "2",
            "--jobs",
            "1",
        ])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let err = child.stderr.take().expect("stderr");
    let mut lines = BufReader::new(err).lines();
    let mut saw_progress = false;
    for line in lines.by_ref() {
        let line = line.unwrap_or_default();
        if line.contains("baking") {
            saw_progress = true;
            break;
        }
    }
    assert!(
        saw_progress,
        "the bake reported progress before it was stopped"
    );
    // The bake is now in its grid loop (the table is written only at the very end).
    std::thread::sleep(std::time::Duration::from_millis(500));
    match signal {
        None => child.kill().expect("kill"),
        Some(sig) => {
            let ok = Command::new("kill")
                .arg(format!("-{sig}"))
                .arg(child.id().to_string())
                .status()
                .expect("kill(1)");
            assert!(ok.success());
        }
    }
    let status = child.wait().expect("wait");
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    (status, rest.join("\n"))
}

#[test]
fn a_bake_killed_or_interrupted_midway_leaves_the_old_table_intact() {
    let dir = scratch("kill");
    let mut args = vec!["bake", "-o", "t.facetlod"];
    args.extend_from_slice(TINY);
    assert!(run(&dir, &args).status.success());
    let old = std::fs::read(dir.join("t.facetlod")).expect("old table");
    // A slow bake of other settings (so it is not skipped) into the same table, stopped midway
    // by SIGKILL (no handler runs) and by the signals the handler catches.
    let signals: &[Option<&str>] = if cfg!(unix) {
        &[None, Some("TERM"), Some("INT")]
    } else {
        &[None]
    };
    for &signal in signals {
        let (status, rest) = stop_a_bake(&dir, signal);
        assert!(!status.success(), "{signal:?}: stopped, not finished");
        if signal.is_some() {
            // The handler's exit: 130, with a line saying so.
            assert_eq!(status.code(), Some(130), "{signal:?}: {rest}");
            assert!(rest.contains("facetlod: interrupted"), "{signal:?}: {rest}");
        }
        assert_eq!(
            std::fs::read(dir.join("t.facetlod")).unwrap(),
            old,
            "{signal:?}: old table damaged"
        );
        facetlod_tables::Table::open(&old).expect("still valid");
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            vec!["t.facetlod".to_string()],
            "{signal:?}: no partial file is left"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn signal_writes_every_picture() {
    let dir = scratch("signal");
    write_sphere(&dir.join("ball.gltf"), 24, 48);
    write_sphere(&dir.join("ball-lod.gltf"), 6, 12);
    let o = run(
        &dir,
        &[
            "signal",
            "ball.gltf",
            "--lod",
            "ball-lod.gltf",
            "--view",
            "2",
            "--distance",
            "3",
            "--viewport-height",
            "128",
            "--out-dir",
            "sig",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("probability of visibility"),
        "{}",
        stdout(&o)
    );
    for f in [
        "reference.png",
        "lod.png",
        "signal.png",
        "spectrum.png",
        "filtered.png",
        "visibility.png",
        "reference.exr",
        "reference-coverage.exr",
        "lod.exr",
        "lod-coverage.exr",
        "signal.exr",
        "visibility.exr",
    ] {
        assert!(dir.join("sig").join(f).is_file(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mask_reports_the_lower_bound_and_writes_the_pictures() {
    let dir = scratch("mask");
    write_sphere(&dir.join("ball.gltf"), 24, 48);
    write_sphere(&dir.join("ball-lod.gltf"), 8, 16);
    let args = [
        "mask",
        "ball.gltf",
        "--lod",
        "ball-lod.gltf",
        "--distance",
        "8",
        "--viewport-height",
        "96",
        "--views",
        "0,5",
        "--tolerance",
        "0.1",
        "--out-dir",
        "m",
    ];
    let o = run(&dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("faceting signal:") && out.contains("P without the texture"),
        "{out}"
    );
    // Either a lower bound or the plain statement that none exists.
    assert!(
        out.contains("a* = ") || out.contains("no contrast ≤ 1 hides the faceting"),
        "{out}"
    );
    for f in [
        "reference.png",
        "masked-reference.png",
        "masked-lod.png",
        "visibility.png",
        "masked-visibility.png",
        "comparison-renders.png",
        "comparison-visibility.png",
    ] {
        assert!(dir.join("m").join(f).is_file(), "{f} missing");
    }
    // Bad values are refused by name.
    for (flag, value) in [("--distance", "0.5"), ("--threshold", "2"), ("--view", "7")] {
        let mut bad: Vec<&str> = args.to_vec();
        match bad.iter().position(|a| *a == flag) {
            Some(i) => bad[i + 1] = value,
            None => bad.extend([flag, value]),
        }
        let o = run(&dir, &bad);
        assert!(!o.status.success(), "{flag} {value} accepted");
        assert!(error_line(&o).contains(flag), "{flag}: {}", error_line(&o));
    }
    // `--lod N` picks LOD N of the model's own chain, as `signal` does.
    write_lod_nodes(&dir.join("chain.gltf"), &[(24, 48), (8, 16)]);
    let mut own: Vec<&str> = args.to_vec();
    own[1] = "chain.gltf";
    own[3] = "1";
    let o = run(&dir, &own);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("LOD 1 of"), "{}", stdout(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// One `.gltf` whose default scene holds UV spheres as nodes `ball_LOD0`, `ball_LOD1`, … (one
/// per `(stacks, slices)`, finest first); returns their triangle counts.
fn write_lod_nodes(path: &Path, levels: &[(u32, u32)]) -> Vec<usize> {
    use facetlod_bake::scene::gltf_writer::GltfWriter;
    let mut w = GltfWriter::new();
    let mut counts = Vec::new();
    for (k, &(stacks, slices)) in levels.iter().enumerate() {
        let m = facetlod_bake::procedural::uv_sphere(stacks, slices);
        let pos: Vec<[f32; 3]> = m.positions.iter().map(|p| p.to_array()).collect();
        let idx: Vec<u32> = m.triangles.iter().flatten().copied().collect();
        w.add_triangle_mesh(
            &pos,
            None,
            &idx,
            serde_json::json!({ "name": format!("ball_LOD{k}") }),
        );
        counts.push(m.triangle_count());
    }
    std::fs::write(path, w.to_gltf_embedded()).expect("write gltf");
    counts
}

#[test]
fn signal_lod_index_picks_the_models_own_lod() {
    let dir = scratch("signal-index");
    let counts = write_lod_nodes(&dir.join("ball.gltf"), &[(24, 48), (12, 24), (6, 12)]);
    let tiny = ["--view", "2", "--distance", "3", "--viewport-height", "96"];
    let signal = |lod: &str, model: &str| {
        let mut args = vec!["signal", model, "--lod", lod, "--out-dir", "sig"];
        args.extend(tiny);
        run(&dir, &args)
    };

    // `--lod 1`: the embedded LOD 1 (ball_LOD1), compared with LOD 0.
    let o = signal("1", "ball.gltf");
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("LOD 1 of ball.gltf's own chain (*_LODn nodes; 3 LODs")
            && out.contains(&format!(
                "reference {} triangles, LOD {} triangles",
                counts[0], counts[1]
            )),
        "{counts:?}: {out}"
    );
    assert!(dir.join("sig").join("signal.png").is_file());

    // Out of range: says how many LODs there are.
    let e = error_line(&signal("3", "ball.gltf"));
    assert!(
        e.contains("ball.gltf")
            && e.contains("--lod 3")
            && e.contains("out of range")
            && e.contains("3 LODs"),
        "{e}"
    );

    // A file named `1` wins over the index.
    write_sphere(&dir.join("1"), 8, 16);
    let file_tris = facetlod_bake::procedural::uv_sphere(8, 16).triangle_count();
    assert!(!counts.contains(&file_tris));
    let o = signal("1", "ball.gltf");
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains(&format!("LOD {file_tris} triangles")) && !out.contains("own chain"),
        "{out}"
    );

    // A model without a chain of its own: a clear error naming the model.
    write_sphere(&dir.join("plain.gltf"), 8, 16);
    let e = error_line(&signal("2", "plain.gltf"));
    assert!(
        e.contains("plain.gltf") && e.contains("no LOD chain of its own"),
        "{e}"
    );

    // The help says so.
    let o = run(&dir, &["signal", "--help"]);
    assert!(stdout(&o).contains("FILE|N") && stdout(&o).contains("*_LOD0"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_closed_stdout_ends_the_command_quietly_instead_of_panicking() {
    // `facetlod … | head` closes the pipe early; the reader end is dropped here before the child
    // has started writing, so its first write fails with EPIPE (SIGPIPE is ignored by Rust).
    let mut child = Command::new(BIN)
        .arg("--help")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn facetlod");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for facetlod");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("panicked"),
        "panicked on a closed stdout: {err}"
    );
    assert!(
        out.status.success(),
        "status {:?}, stderr {err}",
        out.status
    );
}

#[test]
fn an_output_that_names_an_input_is_refused_and_the_input_kept() {
    let dir = scratch("output-is-input");
    write_sphere(&dir.join("m.gltf"), 6, 12);
    write_sphere(&dir.join("l.gltf"), 3, 6);
    let before = std::fs::read(dir.join("m.gltf")).unwrap();
    for out in ["m.gltf", "./l.gltf", "new/../m.gltf"] {
        let o = run(&dir, &["bake", "m.gltf", "--lod", "l.gltf", "-o", out]);
        let e = error_line(&o);
        assert!(e.contains("would replace the input"), "{out}: {e}");
    }
    assert_eq!(std::fs::read(dir.join("m.gltf")).unwrap(), before);
    // The same file as a model and an LOD: baked, with a warning.
    let o = run(
        &dir,
        &[
            "bake",
            "m.gltf",
            "--lod",
            "./m.gltf",
            "--preset",
            "preview",
            "--camera-distances",
            "8",
            "--views",
            "0",
            "--viewport-height",
            "64",
            "-o",
            "t.facetlod",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("is the same file as LOD 0"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_option_values_are_refused_by_name() {
    let dir = scratch("bad-values");
    let table = dir.join("t.facetlod");
    std::fs::write(
        &table,
        include_bytes!("../../../runtime/tests/data/tiny.facetlod"),
    )
    .unwrap();
    let t = table.to_str().unwrap();
    let q = ["--light", "100", "--observer", "0.5", "--distance", "4"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--threshold", "2"],
            "--threshold 2 is not a probability",
        ),
        (
            vec!["--threshold", "inf"],
            "--threshold inf is not a probability",
        ),
        (
            vec!["--threshold=-0.5"],
            "--threshold -0.5 is not a probability",
        ),
        (
            vec!["--threshold", "0.2", "--view-dir", "0,0,0"],
            "--view-dir",
        ),
        (
            vec!["--threshold", "0.2", "--view-dir", "nan,0,1"],
            "--view-dir",
        ),
    ];
    for (extra, want) in cases {
        let mut args = vec!["select", t];
        args.extend(q);
        args.extend(extra);
        let e = error_line(&run(&dir, &args));
        assert!(e.contains(want), "{args:?}: {e}");
    }
    let e = error_line(&run(
        &dir,
        &[
            "select",
            t,
            "--light",
            "-5",
            "--observer",
            "0.5",
            "--distance",
            "4",
            "--threshold",
            "0.2",
        ],
    ));
    assert!(e.contains("--light -5 must be"), "{e}");
    let e = error_line(&run(&dir, &["tune", t, "--budget", "nan"]));
    assert!(e.contains("--budget"), "{e}");
    let e = error_line(&run(
        &dir,
        &["tune", t, "--threshold", "0.2", "--steps", "4294967296"],
    ));
    assert!(e.contains("--steps"), "{e}");
    let e = error_line(&run(&dir, &["inspect", t, "--light", "nan"]));
    assert!(e.contains("--light"), "{e}");
    let e = error_line(&run(&dir, &["bake", "--fov", "-10", "--print-config"]));
    assert!(e.contains("render.fov_y"), "{e}");
    // The documented `--view-dir X,Y,Z` form works.
    let o = run(
        &dir,
        &[
            "select",
            t,
            "--light",
            "100",
            "--observer",
            "0.5",
            "--distance",
            "4",
            "--threshold",
            "0.2",
            "--view-dir",
            "0,0,1",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn table_reads_are_bounded_to_regular_files_of_a_tables_size() {
    let dir = scratch("bounded-reads");
    // A sparse file one byte over the largest possible table: refused before it is read.
    let big = dir.join("big.facetlod");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(facetlod_tables::MAX_FILE_SIZE as u64 + 1)
        .unwrap();
    let e = error_line(&run(&dir, &["inspect", big.to_str().unwrap()]));
    assert!(e.contains("larger than any facetlod table"), "{e}");
    // A folder, and on Unix an endless device.
    let e = error_line(&run(&dir, &["inspect", dir.to_str().unwrap()]));
    assert!(e.contains("not a regular file"), "{e}");
    #[cfg(unix)]
    {
        let e = error_line(&run(&dir, &["inspect", "/dev/zero"]));
        assert!(e.contains("not a regular file"), "{e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_writes_every_format_from_the_runtimes_switch_distances() {
    let dir = scratch("export");
    let mut args = vec!["bake"];
    args.extend_from_slice(TINY);
    assert!(run(&dir, &args).status.success());
    let table = "facetlod-demo.facetlod";
    let bytes = std::fs::read(dir.join(table)).unwrap();
    let selector = Selector::open(&bytes).unwrap();
    let base = [
        table,
        "--threshold",
        "0.25",
        "--light",
        "100",
        "--observer",
        "0.5",
    ];
    let export = |extra: &[&str]| {
        let mut a = vec!["export"];
        a.extend_from_slice(&base);
        a.extend_from_slice(extra);
        run(&dir, &a)
    };
    // JSON on stdout: the table-axis switch distances are the runtime's, bit for bit.
    let o = export(&["--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let mut d = vec![0f32; selector.lod_count() - 1];
    selector.switch_distances(100.0, 0.5, 0.25, &mut d);
    let levels = doc["levels"].as_array().unwrap();
    assert!(levels.len() >= 2, "{doc}");
    for l in &levels[1..] {
        let lod = l["lod"].as_u64().unwrap() as usize;
        let begin: f32 = l["begin_table"].to_string().parse().unwrap();
        assert_eq!(begin, d[lod - 1], "LOD {lod}");
    }
    // tune prints the same distances.
    let o = run(
        &dir,
        &[
            "tune",
            table,
            "--threshold",
            "0.25",
            "--light",
            "100",
            "--observer",
            "0.5",
        ],
    );
    assert!(
        stdout(&o).contains("switch distances for engines"),
        "{}",
        stdout(&o)
    );
    // Displays side by side: one row per preset and threshold, each the runtime's switches at the
    // preset's light level and converted observer distance, on its panel full screen.
    let o = run(
        &dir,
        &[
            "tune",
            table,
            "--threshold",
            "0.1,0.25",
            "--compare-displays",
            "all",
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = doc["displays"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    let row = |name: &str| {
        rows.iter()
            .find(|r| r["display"] == name && r["threshold"] == 0.25)
            .unwrap()
    };
    for r in rows {
        let f = |k: &str| r[k].as_f64().unwrap() as f32;
        let mut d = vec![0f32; selector.lod_count() - 1];
        selector.switch_distances(f("light"), f("table_observer"), f("threshold"), &mut d);
        let table: Vec<f32> = r["switch_distances_table"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().map_or(f32::INFINITY, |v| v as f32))
            .collect();
        assert_eq!(table, d, "{r}");
    }
    assert_ne!(
        row("phone-6")["switch_distances"],
        row("tv-4k-65")["switch_distances"],
        "a phone and a TV switch at different distances"
    );
    let line = error_line(&run(
        &dir,
        &["tune", table, "-t", "0.25", "--compare-displays", "crt"],
    ));
    assert!(line.contains("crt") && line.contains("phone-6"), "{line}");
    // Every format to a file, the second files beside the first.
    for (format, file, beside) in [
        ("unity", "u.yaml", Some("u.meta.yaml")),
        ("unreal", "set_lods.py", Some("set_lods.json")),
        ("godot", "g.tscn", None),
        ("bevy", "b.scn.ron", Some("b.scn.json")),
        ("threejs", "t.json", None),
        ("gltf", "demo-lod.glb", None),
        ("csv", "c.csv", None),
    ] {
        let o = export(&["--format", format, "--demo", "-o", file]);
        assert!(o.status.success(), "{format}: {}", stderr(&o));
        assert!(dir.join(file).is_file(), "{format}: {file}");
        if let Some(b) = beside {
            assert!(dir.join(b).is_file(), "{format}: {b}");
        }
    }
    let glb = std::fs::read(dir.join("demo-lod.glb")).unwrap();
    assert_eq!(&glb[..4], b"glTF");
    // A world-unit format without a radius, glTF without the chain or to stdout, a bad value,
    // and an output that names the table: one clear line each, the table kept.
    for (extra, expect) in [
        (&["--format", "godot"][..], "--radius"),
        (&["--format", "gltf", "-o", "x.glb"][..], "--model"),
        (&["--format", "gltf", "--demo"][..], "-o FILE.glb"),
        (&["--format", "json", "--margin", "-0.1"][..], "--margin"),
        (&["--format", "json", "--fov", "190"][..], "--fov"),
        (
            &["--format", "csv", "--demo", "-o", table][..],
            "would replace the input",
        ),
    ] {
        let line = error_line(&export(extra));
        assert!(line.contains(expect), "{extra:?}: {line}");
    }
    assert_eq!(std::fs::read(dir.join(table)).unwrap(), bytes);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn export_never_writes_what_an_engine_cannot_follow() {
    let dir = scratch("export-engines");
    let mut args = vec!["bake"];
    args.extend_from_slice(TINY);
    assert!(run(&dir, &args).status.success());
    let table = "facetlod-demo.facetlod";
    let export = |extra: &[&str]| {
        let mut a = vec![
            "export",
            table,
            "--light",
            "100",
            "--observer",
            "0.5",
            "--demo",
        ];
        a.extend_from_slice(extra);
        run(&dir, &a)
    };
    // τ ≤ margin: no LOD reaches τ − margin; every band is cut (a note on stderr and in the
    // file), and no three.js distance is null (three.js files a null level at distance 0).
    let o = export(&["--format", "threejs", "--threshold", "0.05"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let levels = doc["levels"].as_array().unwrap();
    assert!(levels.len() >= 2, "{doc}");
    for l in levels {
        assert!(l["distance"].is_f64() && l["hysteresis"].is_f64(), "{l}");
    }
    assert!(
        stderr(&o).contains("note: LOD") && stderr(&o).contains("is cut at"),
        "{}",
        stderr(&o)
    );
    let about = doc["about"].to_string();
    assert!(about.contains("is cut at"), "{about}");
    // Formats without a hysteresis that keeps one LOD drawn refuse an explicit margin by name,
    // and without one say margin 0 and write no Godot margins.
    for format in ["godot", "unity", "unreal", "gltf"] {
        let line = error_line(&export(&[
            "--format", format, "-t", "0.25", "--margin", "0.1",
        ]));
        assert!(
            line.contains("--margin 0.1") && line.contains("hysteresis"),
            "{format}: {line}"
        );
    }
    let o = export(&["--format", "godot", "-t", "0.25"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = stdout(&o);
    assert!(
        g.starts_with("[gd_scene format=3]") && !g.contains("_margin"),
        "{g}"
    );
    assert!(g.contains("hysteresis margin 0.0"), "{g}");
    // The Unreal script's usage line names the file it is written to.
    let o = export(&["--format", "unreal", "-t", "0.25", "-o", "bunny_lods.py"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let py = std::fs::read_to_string(dir.join("bunny_lods.py")).unwrap();
    assert!(
        py.contains("`py bunny_lods.py ") && !py.contains("set_lods.py"),
        "{py}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn select_takes_negative_view_directions_and_passes_the_observer_through() {
    let dir = scratch("select-exact");
    let mut args = vec!["bake"];
    args.extend_from_slice(TINY);
    assert!(run(&dir, &args).status.success());
    let table = "facetlod-demo.facetlod";
    let bytes = std::fs::read(dir.join(table)).unwrap();
    let selector = Selector::open(&bytes).unwrap();
    // `--view-dir -1,0,0` (docs/cli.md), not "unexpected argument '-1'".
    let o = run(
        &dir,
        &[
            "select",
            table,
            "--light",
            "100",
            "--observer",
            "0.5",
            "--distance",
            "4",
            "-t",
            "0.25",
            "--view-dir",
            "-1,0,0",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Observer distances that `d · p / p` in f32 moves by an ulp (the issue's value among them):
    // without a pitch conversion they reach the runtime unchanged, so the CLI equals the C API
    // (which takes the observer as given) bit for bit.
    for observer in ["1.95121455", "0.7", "2.3", "1.1", "0.30000001"] {
        let o = run(
            &dir,
            &[
                "select",
                table,
                "--light",
                "36.4995766",
                "--observer",
                observer,
                "--distance",
                "3.24649286",
                "--threshold",
                "0.5",
                "--json",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let doc: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        let given: f32 = observer.parse().unwrap();
        let seen: f32 = doc["viewing"]["table_observer"]
            .to_string()
            .parse()
            .unwrap();
        assert_eq!(seen.to_bits(), given.to_bits(), "{observer}: {doc}");
        let (light, distance) = ("36.4995766".parse().unwrap(), "3.24649286".parse().unwrap());
        let want = selector.select(&Query::new(light, given, distance), 0.5);
        let p: f32 = doc["probability"].to_string().parse().unwrap();
        assert_eq!(p.to_bits(), want.probability.to_bits(), "{observer}: {doc}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tiny per-view demo table and its report (`--threshold 0.1,0.25`), in `dir`.
fn demo_report(dir: &Path) -> (Vec<u8>, String) {
    // TINY's grid with all 24 views (per-view values need them).
    let mut args = vec!["bake", "--per-view", "-o", "t.facetlod"];
    let mut tiny = TINY.iter();
    while let Some(&a) = tiny.next() {
        if a == "--views" {
            tiny.next();
        } else {
            args.push(a);
        }
    }
    let o = run(dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(
        dir,
        &[
            "report",
            "t.facetlod",
            "--threshold",
            "0.1,0.25",
            "--demo",
            "--compare-displays",
            "phone-6,tv-4k-65",
            "-o",
            "r.html",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    (
        std::fs::read(dir.join("t.facetlod")).unwrap(),
        std::fs::read_to_string(dir.join("r.html")).unwrap(),
    )
}

#[test]
fn report_is_one_self_contained_page_with_the_runtimes_numbers() {
    let dir = scratch("report");
    let (bytes, html) = demo_report(&dir);
    assert_report_reads_well(&html, &bytes, &[0.1, 0.25]);
    let selector = Selector::open(&bytes).unwrap();
    assert!(html.len() < 3_000_000, "{} bytes", html.len());
    let dom = tl::parse(&html, tl::ParserOptions::default()).expect("parses as HTML");
    let parser = dom.parser();
    for id in [
        "summary",
        "displays",
        "probability",
        "lod-map",
        "views",
        "why",
    ] {
        assert!(dom.get_element_by_id(id).is_some(), "section {id}");
    }
    // Every switch distance in the summary is the runtime's, for its threshold.
    let mut checked = 0;
    for t in dom.query_selector("table.switches").unwrap() {
        let t = t.get(parser).unwrap().as_tag().unwrap();
        let tau: f32 = t
            .attributes()
            .get("data-threshold")
            .flatten()
            .unwrap()
            .as_utf8_str()
            .parse()
            .unwrap();
        let mut d = vec![0f32; selector.lod_count() - 1];
        selector.switch_distances(100.0, 0.5, tau, &mut d);
        for cell in t.query_selector(parser, "td[data-switch]").unwrap() {
            let cell = cell.get(parser).unwrap().as_tag().unwrap();
            let attr = |k: &str| {
                cell.attributes()
                    .get(k)
                    .flatten()
                    .unwrap()
                    .as_utf8_str()
                    .into_owned()
            };
            let lod: usize = attr("data-lod").parse().unwrap();
            let want = d[lod - 1];
            match attr("data-switch").as_str() {
                "never" => assert!(want.is_infinite()),
                v => assert_eq!(v.parse::<f32>().unwrap(), want, "τ {tau} LOD {lod}"),
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 2 * (selector.lod_count() - 1));
    // Two presets × two thresholds side by side.
    let displays = dom
        .query_selector("table.displays")
        .unwrap()
        .next()
        .unwrap();
    let displays = displays.get(parser).unwrap().as_tag().unwrap();
    let rows = displays.query_selector(parser, "tr").unwrap().count();
    assert_eq!(rows, 1 + 2 * 2);
    // Plots: the large one, one per (L, d) of the grid, and one LOD map per light level.
    let table = selector.table();
    let (nl, no) = (table.light_axis().len(), table.observer_axis().len());
    // The large plot, one per (L, d), one LOD map per light level and the views' map.
    assert_eq!(
        dom.query_selector("svg").unwrap().count(),
        1 + nl * no + nl + 1
    );
    // The hardest views are listed (a per-view table).
    assert!(dom.get_element_by_id("hardest").is_some());
    // Why: each LOD that switches in (first threshold) at its hardest view — the table's
    // per-view maximum at that distance — with its four pictures embedded.
    let mut d = vec![0f32; selector.lod_count() - 1];
    selector.switch_distances(100.0, 0.5, 0.1, &mut d);
    let figures: Vec<_> = dom.query_selector("figure.why").unwrap().collect();
    assert_eq!(figures.len(), d.iter().filter(|x| x.is_finite()).count());
    for f in figures {
        let f = f.get(parser).unwrap().as_tag().unwrap();
        let attr = |k: &str| {
            f.attributes()
                .get(k)
                .flatten()
                .unwrap()
                .as_utf8_str()
                .into_owned()
        };
        let (lod, view): (usize, usize) = (
            attr("data-lod").parse().unwrap(),
            attr("data-view").parse().unwrap(),
        );
        let at = |v: usize| {
            let q = Query::new(100.0, 0.5, d[lod - 1])
                .with_view_direction(facetlod_runtime::VIEW_DIRECTIONS[v]);
            selector.probability(lod, &q).unwrap().probability
        };
        assert!(
            (0..24).all(|v| at(v) <= at(view)),
            "LOD {lod}: view {view} is not the hardest"
        );
        let p: f32 = attr("data-probability").parse().unwrap();
        assert!((0.0..=1.0).contains(&p));
        let imgs: Vec<_> = f.query_selector(parser, "img").unwrap().collect();
        assert_eq!(imgs.len(), 4);
        for i in imgs {
            let i = i.get(parser).unwrap().as_tag().unwrap();
            let src = i
                .attributes()
                .get("src")
                .flatten()
                .unwrap()
                .as_utf8_str()
                .into_owned();
            assert!(
                src.starts_with("data:image/png;base64,"),
                "{}",
                &src[..40.min(src.len())]
            );
        }
    }
    // Nothing outside the page: no scripts, links, frames or URLs to fetch; pictures are data.
    for tag in ["script", "link", "iframe", "object", "embed"] {
        assert_eq!(dom.query_selector(tag).unwrap().count(), 0, "<{tag}>");
    }
    for node in dom.nodes() {
        if let Some(tag) = node.as_tag() {
            for (k, v) in tag.attributes().iter() {
                let v = v.unwrap_or_default();
                let data = k == "src" && v.starts_with("data:image/png;base64,");
                assert!(
                    data || !matches!(k.as_ref(), "src" | "href" | "xlink:href" | "srcset"),
                    "<{} {k}={}>",
                    tag.name().as_utf8_str(),
                    &v[..60.min(v.len())]
                );
                if k != "xmlns" {
                    assert!(!v.contains("://"), "{k}={v}");
                }
            }
        }
    }
    assert!(!html.contains("url(") && !html.contains("@import"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tiny table without per-view values (TINY) in `dir`, `a.facetlod`.
fn aggregate_table(dir: &Path) -> Vec<u8> {
    let mut args = vec!["bake", "-o", "a.facetlod"];
    args.extend(TINY);
    let o = run(dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::read(dir.join("a.facetlod")).unwrap()
}

fn tag_attr(t: &tl::HTMLTag<'_>, k: &str) -> Option<String> {
    t.attributes()
        .get(k)
        .flatten()
        .map(|v| v.as_utf8_str().into_owned())
}

/// Whether the figures' font is on this machine (plots have text only then).
fn plot_font() -> bool {
    std::env::var_os("FACETLOD_FONT").is_some()
        || [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
        ]
        .iter()
        .any(|p| Path::new(p).is_file())
}

/// The page as a reader meets it: every section has content (a table, plot or picture), the
/// content hash is shown once, every plot has both axes labelled and ticked, the large plot's
/// legend tells the thresholds' switch points apart, and "what next" has the export commands.
fn assert_report_reads_well(html: &str, bytes: &[u8], thresholds: &[f32]) {
    let selector = Selector::open(bytes).unwrap();
    let hash: String = selector
        .table()
        .content_hash()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(
        html.matches(&hash).count(),
        1,
        "the content hash is shown once"
    );
    let dom = tl::parse(html, tl::ParserOptions::default()).expect("parses as HTML");
    let parser = dom.parser();
    let mut ids = Vec::new();
    for s in dom.query_selector("section").unwrap() {
        let s = s.get(parser).unwrap().as_tag().unwrap();
        let id = tag_attr(s, "id").unwrap_or_default();
        let content: usize = ["table", "svg", "figure", "img"]
            .iter()
            .map(|t| s.query_selector(parser, t).unwrap().count())
            .sum();
        assert!(
            content > 0,
            "section #{id} has no content: {}",
            s.inner_text(parser)
        );
        ids.push(id);
    }
    assert!(
        ids.iter().any(|i| i == "next"),
        "no \"what next\" section: {ids:?}"
    );
    let text_of = |svg: &tl::HTMLTag<'_>| -> Vec<String> {
        svg.query_selector(parser, "text")
            .unwrap()
            .map(|t| t.get(parser).unwrap().inner_text(parser).trim().to_string())
            .collect()
    };
    let font = plot_font();
    let mut plots = 0;
    for id in ["probability", "lod-map"] {
        let sec = dom.get_element_by_id(id).unwrap();
        let sec = sec.get(parser).unwrap().as_tag().unwrap();
        for svg in sec.query_selector(parser, "svg").unwrap() {
            let svg = svg.get(parser).unwrap().as_tag().unwrap();
            let texts = text_of(svg);
            if id == "probability" && !font {
                continue;
            }
            plots += 1;
            assert!(
                texts.iter().any(|t| t.starts_with("camera distance")),
                "#{id}: a plot without an x-axis label: {texts:?}"
            );
            assert!(
                texts
                    .iter()
                    .any(|t| t.starts_with("probability") || t.starts_with("observer distance")),
                "#{id}: a plot without a y-axis label: {texts:?}"
            );
            let ticks = texts.iter().filter(|t| t.parse::<f64>().is_ok()).count();
            assert!(ticks >= 4, "#{id}: {ticks} tick labels: {texts:?}");
            // Not the eleven 0.0–1.0 ticks that overlapped on a small multiple.
            let width: f64 = tag_attr(svg, "width").unwrap().parse().unwrap();
            let unit: Vec<_> = texts
                .iter()
                .filter(|t| t.starts_with("0.") || *t == "1.0")
                .collect();
            assert!(
                width >= 400.0 || unit.len() <= 6,
                "#{id}: {} probability ticks on a {width}-px plot: {unit:?}",
                unit.len()
            );
        }
    }
    assert!(plots > 2, "{plots} plots checked");
    if font {
        let sec = dom.get_element_by_id("probability").unwrap();
        let sec = sec.get(parser).unwrap().as_tag().unwrap();
        let big = sec.query_selector(parser, "svg").unwrap().next().unwrap();
        let texts = text_of(big.get(parser).unwrap().as_tag().unwrap());
        for t in thresholds {
            for want in [format!("τ = {t}"), format!("switch, τ = {t}")] {
                assert!(texts.contains(&want), "legend entry {want:?}: {texts:?}");
            }
        }
    }
}

/// The report's export commands (section "what next") run as written and give the runtime's
/// switch distances; with --radius the page gives each switch in metres and on screen.
#[test]
fn report_reads_well_and_its_export_command_runs() {
    let dir = scratch("report-reads");
    let bytes = aggregate_table(&dir);
    let o = run(
        &dir,
        &[
            "report",
            "a.facetlod",
            "-t",
            "0.1,0.3",
            "--radius",
            "2",
            "-o",
            "a.html",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(dir.join("a.html")).unwrap();
    assert_report_reads_well(&html, &bytes, &[0.1, 0.3]);
    assert!(
        !html.contains("id=\"views\""),
        "a per-view section for an aggregate table"
    );
    let selector = Selector::open(&bytes).unwrap();
    let m = selector.table().metadata();
    let tan = (m.fov_y_deg.to_radians() * 0.5).tan();
    let dom = tl::parse(&html, tl::ParserOptions::default()).unwrap();
    let parser = dom.parser();
    let mut rows = 0;
    let tables = dom.query_selector("table.switches").unwrap();
    for row in tables.flat_map(|t| {
        let t = t.get(parser).unwrap().as_tag().unwrap();
        t.query_selector(parser, "tr").unwrap().collect::<Vec<_>>()
    }) {
        let row = row.get(parser).unwrap().as_tag().unwrap();
        let cell = |k: &str| {
            row.query_selector(parser, &format!("td[{k}]"))
                .unwrap()
                .next()
                .map(|c| tag_attr(c.get(parser).unwrap().as_tag().unwrap(), k).unwrap())
        };
        let Some(d) = cell("data-camera") else {
            continue;
        };
        let d: f32 = d.parse().unwrap();
        let px: f32 = cell("data-px").unwrap().parse().unwrap();
        let pct: f32 = cell("data-percent").unwrap().parse().unwrap();
        let metres: f32 = cell("data-metres").unwrap().parse().unwrap();
        let want = m.viewport_height_px as f32 / (tan * (d * d - 1.0).sqrt());
        assert!((px - want).abs() <= 1e-3 * want, "{px} px, want {want}");
        assert!((pct - 100.0 * want / m.viewport_height_px as f32).abs() < 1e-3 * pct);
        assert_eq!(metres, 2.0 * d);
        rows += 1;
    }
    assert!(rows > 0, "no finite switch distance");
    // The JSON export command, as the page shows it, run in the table's folder.
    let next = dom.get_element_by_id("next").unwrap();
    let codes: Vec<String> = next
        .get(parser)
        .unwrap()
        .as_tag()
        .unwrap()
        .query_selector(parser, "code")
        .unwrap()
        .map(|c| c.get(parser).unwrap().inner_text(parser).into_owned())
        .collect();
    let cmd = codes
        .iter()
        .find(|l| l.contains("--format json"))
        .unwrap_or_else(|| panic!("no JSON export command: {codes:?}"));
    let words: Vec<&str> = cmd.split_whitespace().collect();
    assert_eq!(&words[..3], ["facetlod", "export", "a.facetlod"], "{cmd}");
    for want in ["--threshold", "0.1", "--light", "--observer"] {
        assert!(words.contains(&want), "{want} in {cmd}");
    }
    let o = run(&dir, &words[1..]);
    assert!(o.status.success(), "{cmd}: {}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("a-lods.json")).unwrap()).unwrap();
    let mut d = vec![0f32; selector.lod_count() - 1];
    selector.switch_distances(100.0, 0.5, 0.1, &mut d);
    let first = d.iter().copied().find(|x| x.is_finite()).unwrap();
    assert!(
        json.to_string().contains(&first.to_string()),
        "switch {first} not in {json}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_renders_in_a_headless_browser() {
    let browser = ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| {
            Command::new(b)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        });
    let Some(browser) = browser else {
        eprintln!("note: no chromium on PATH; the report's browser check is skipped");
        return;
    };
    let dir = scratch("report-browser");
    demo_report(&dir);
    let shot = dir.join("shot.png");
    let url = format!("file://{}", dir.join("r.html").display());
    let o = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1280,2000",
        ])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .expect("browser runs");
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && shot.is_file(), "{log}");
    // No console messages (the page has no script) and no failed loads.
    for line in log.lines() {
        assert!(
            !line.contains("CONSOLE") && !line.contains("Failed to load"),
            "{line}"
        );
    }
    // Not blank: text and plots cover part of the page, and the plots' first LOD colour (the
    // palette's blue, curves and the LOD map) is there.
    let img = image::open(&shot).unwrap().to_rgb8();
    let total = (img.width() * img.height()) as f64;
    let ink = img
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c < 200))
        .count() as f64;
    let blue = img
        .pixels()
        .filter(|p| {
            (p.0[0] as i32).abs() < 30
                && (p.0[1] as i32 - 114).abs() < 30
                && (p.0[2] as i32 - 178).abs() < 30
        })
        .count();
    assert!(ink / total > 0.02, "ink {:.3}", ink / total);
    assert!(blue > 500, "blue pixels {blue}");
    // Laid out by the browser, for the per-view page and one without per-view values: every
    // section shows a table, plot or picture; every plot has an x-axis label (horizontal) and a
    // y-axis label (vertical), the views' map too; no two texts of a plot overlap (ticks, labels,
    // legend).
    aggregate_table(&dir);
    let o = run(&dir, &["report", "a.facetlod", "-o", "a.html"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for page in ["r.html", "a.html"] {
        let problems = browser_layout_problems(browser, &dir, page);
        assert_eq!(problems, "ok", "{page}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// What the browser's layout of `page` (in `dir`) shows wrong, or `ok`: a copy of the page with a
/// checking script appended is loaded and its DOM dumped (`--dump-dom`).
fn browser_layout_problems(browser: &str, dir: &Path, page: &str) -> String {
    const CHECK: &str = r#"<script>(function(){var out=[];
function box(e){return e.getBoundingClientRect();}
document.querySelectorAll('section').forEach(function(s){
 var c=[].slice.call(s.querySelectorAll('table,svg,figure,img')).filter(function(e){return box(e).height>20;});
 if(!c.length) out.push('section #'+s.id+' shows no table, plot or picture');});
document.querySelectorAll('#probability svg, #lod-map svg, #views svg').forEach(function(svg,i){
 var t=[].slice.call(svg.querySelectorAll('text')).filter(function(e){return e.textContent.trim().length>0;});
 var r=t.map(box);
 if(!t.some(function(e,k){return /distance|azimuth/.test(e.textContent)&&r[k].width>r[k].height;})) out.push('plot '+i+': no x-axis label');
 if(!t.some(function(e,k){return /probability|observer|elevation/.test(e.textContent)&&r[k].height>r[k].width;})) out.push('plot '+i+': no y-axis label');
 for(var a=0;a<r.length;a++)for(var b=a+1;b<r.length;b++){
  var w=Math.min(r[a].right,r[b].right)-Math.max(r[a].left,r[b].left);
  var h=Math.min(r[a].bottom,r[b].bottom)-Math.max(r[a].top,r[b].top);
  if(w>1&&h>1) out.push('plot '+i+': "'+t[a].textContent+'" overlaps "'+t[b].textContent+'"');}});
var p=document.createElement('pre');p.id='layout-checks';p.textContent=out.length?out.join('\n'):'ok';
document.body.appendChild(p);})();</script>"#;
    let html = std::fs::read_to_string(dir.join(page)).unwrap();
    let checked = dir.join(format!("checked-{page}"));
    std::fs::write(
        &checked,
        html.replace("</body>", &format!("{CHECK}</body>")),
    )
    .unwrap();
    let o = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--window-size=1280,2000",
            "--dump-dom",
        ])
        .arg(format!("file://{}", checked.display()))
        .output()
        .expect("browser runs");
    let dom = String::from_utf8_lossy(&o.stdout);
    let start = dom
        .find("<pre id=\"layout-checks\">")
        .unwrap_or_else(|| panic!("no checks in the dumped DOM: {}", stderr(&o)));
    let rest = &dom[start + "<pre id=\"layout-checks\">".len()..];
    rest[..rest.find("</pre>").unwrap()]
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

/// `facetlod lods` writes one file per LOD (or one packed file), reports a line per LOD, bakes
/// the chain's table with `--table`, and refuses to write over its input; `facetlod bake MODEL`
/// without LODs generates them perceptually and says so.
#[test]
fn lods_generates_files_and_a_table_and_bake_without_lods_uses_it() {
    let dir = scratch("lods");
    write_sphere(&dir.join("ball.gltf"), 24, 48);
    let fast = [
        "--preset",
        "preview",
        "--viewport-height",
        "96",
        "--views",
        "0,8,16",
        "--edge-samples",
        "16",
    ];
    let mut args = vec![
        "lods",
        "ball.gltf",
        "--at",
        "6,24",
        "--out-dir",
        "out",
        "--table",
        "ball.facetlod",
    ];
    args.extend(fast);
    let o = run(&dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for want in [
        "LOD 1:",
        "LOD 2:",
        "evaluations",
        "wrote out/ball_LOD1.glb",
        "wrote ball.facetlod",
    ] {
        assert!(out.contains(want), "{want:?} missing in {out}");
    }
    for f in ["out/ball_LOD1.glb", "out/ball_LOD2.glb", "ball.facetlod"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // The table's grid got the search's cells, and its chain is LOD 0 + the two files.
    let bytes = std::fs::read(dir.join("ball.facetlod")).unwrap();
    let table = facetlod_tables::Table::open(&bytes).unwrap();
    assert_eq!(table.grid().lods, 3);
    assert!(
        table.camera_axis().iter().any(|d| d == 6.0)
            && table.camera_axis().iter().any(|d| d == 24.0)
    );
    // --display: the search and the table at the preset's pitch, distance and light.
    let mut phone = vec![
        "lods",
        "ball.gltf",
        "--display",
        "phone-6",
        "--at",
        "24",
        "--out-dir",
        "phone",
        "--table",
        "phone.facetlod",
        "-q",
    ];
    phone.extend(fast);
    let o = run(&dir, &phone);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(dir.join("phone.facetlod")).unwrap();
    let t = facetlod_tables::Table::open(&bytes).unwrap();
    assert!((t.metadata().pixel_pitch_m - 5.79e-5).abs() < 1e-7);
    assert!(
        t.light_axis().iter().any(|l| l == 250.0) && t.observer_axis().iter().any(|d| d == 0.3)
    );
    // --pack nodes: one file with ball_LOD0 … nodes.
    let mut packed = vec!["lods", "ball.gltf", "--count", "1", "--pack", "nodes", "-q"];
    packed.extend(fast);
    let o = run(&dir, &packed);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("ball_lods.glb").is_file());
    // Never over the input.
    let mut over = vec!["lods", "ball.gltf", "--table", "ball.gltf"];
    over.extend(fast);
    let e = error_line(&run(&dir, &over));
    assert!(e.contains("input model"), "{e}");
    // A bake of the bare model makes its own chain.
    let mut bake = vec!["bake", "ball.gltf", "-o", "auto.facetlod"];
    bake.extend(fast);
    let o = run(&dir, &bake);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("generating them perceptually"),
        "{}",
        stderr(&o)
    );
    // Informational lines (the notice, the generated LODs) are not printed as warnings.
    assert!(
        !stderr(&o).contains("warning: ball.gltf: no LODs given")
            && !stderr(&o).contains("warning: generated"),
        "{}",
        stderr(&o)
    );
    let bytes = std::fs::read(dir.join("auto.facetlod")).unwrap();
    assert!(facetlod_tables::Table::open(&bytes).unwrap().grid().lods >= 2);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The `--observer` paragraph of `facetlod CMD --help`.
fn observer_help(dir: &Path, cmd: &str) -> String {
    let help = stdout(&run(dir, &[cmd, "--help"]));
    let mut lines = help
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("--observer"));
    let first = lines.next().unwrap_or_default().to_string();
    let rest: Vec<&str> = lines
        .take_while(|l| !l.trim_start().starts_with('-'))
        .collect();
    format!("{first} {}", rest.join(" "))
}

#[test]
fn every_command_has_the_same_viewing_defaults() {
    let dir = scratch("defaults");
    // The library defines them once; the bake's LOD search uses the same (was d = 0.6 m).
    assert_eq!(
        facetlod_bake::generate::DEFAULT_OBSERVER,
        f64::from(facetlod_runtime::viewing::DEFAULT_OBSERVER_M)
    );
    assert_eq!(
        facetlod_bake::generate::DEFAULT_LIGHT,
        f64::from(facetlod_runtime::viewing::DEFAULT_LIGHT)
    );
    assert_eq!(
        facetlod_bake::generate::DEFAULT_THRESHOLD,
        f64::from(facetlod_runtime::viewing::DEFAULT_THRESHOLD)
    );
    for cmd in ["tune", "select", "export", "report", "lods", "signal"] {
        let h = observer_help(&dir, cmd);
        assert!(h.contains("0.5") && !h.contains("0.6"), "{cmd}: {h}");
    }
    let table = dir.join("t.facetlod");
    std::fs::write(
        &table,
        include_bytes!("../../../runtime/tests/data/tiny.facetlod"),
    )
    .unwrap();
    let t = table.to_str().unwrap();
    // No --threshold, --light or --observer: τ = 0.25, L = 100, d = 0.5 in tune, export and
    // select, as spelled out.
    let explicit = ["--threshold", "0.25", "--light", "100", "--observer", "0.5"];
    for args in [
        vec!["tune", t, "--json"],
        vec!["export", t, "--format", "json"],
        vec!["select", t, "--distance", "4", "--json"],
    ] {
        let o = run(&dir, &args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let mut with = args.clone();
        with.extend(explicit);
        let w = run(&dir, &with);
        assert!(w.status.success(), "{with:?}: {}", stderr(&w));
        assert_eq!(stdout(&o), stdout(&w), "{args:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn one_preset_gives_the_same_switch_distances_in_every_command() {
    let dir = scratch("display-rule");
    let mut args = vec!["bake"];
    args.extend_from_slice(TINY);
    assert!(run(&dir, &args).status.success());
    let table = "facetlod-demo.facetlod";
    let json = |args: &[&str]| -> serde_json::Value {
        let o = run(&dir, args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        serde_json::from_str(&stdout(&o)).unwrap()
    };
    let floats = |v: &serde_json::Value| -> Vec<f32> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().map_or(f32::INFINITY, |v| v as f32))
            .collect()
    };
    for preset in ["desktop-4k-27", "phone-6"] {
        let t = "0.25";
        let tune = json(&["tune", table, "-t", t, "--display", preset, "--json"]);
        let d = floats(&tune["thresholds"][0]["switch_distances"]);
        assert!(d.iter().any(|x| x.is_finite()), "{preset}: {d:?}");
        // --compare-displays: the same preset, the same distances.
        let cmp = json(&[
            "tune",
            table,
            "-t",
            t,
            "--compare-displays",
            preset,
            "--json",
        ]);
        assert_eq!(
            floats(&cmp["displays"][0]["switch_distances"]),
            d,
            "{preset}"
        );
        // The preset's panel, not the table's viewport (the table's distances differ).
        let panel = tune["viewport_px"].as_f64().unwrap();
        assert_eq!(panel, cmp["displays"][0]["viewport_px"].as_f64().unwrap());
        assert_ne!(panel, 96.0, "{preset}");
        assert_ne!(floats(&tune["thresholds"][0]["switch_distances_table"]), d);
        // --viewport says otherwise: the table's viewport gives the table's distances.
        let own = json(&[
            "tune",
            table,
            "-t",
            t,
            "--display",
            preset,
            "--viewport",
            "96",
            "--json",
        ]);
        assert_eq!(
            floats(&own["thresholds"][0]["switch_distances"]),
            floats(&tune["thresholds"][0]["switch_distances_table"])
        );
        // The display explained in a user's words, in tune and select.
        for cmd in ["tune", "select"] {
            let mut args = vec![cmd, table, "-t", t, "--display", preset];
            if cmd == "select" {
                args.extend(["--distance", "8"]);
            }
            let text = stdout(&run(&dir, &args));
            assert!(
                text.contains("finer than the 0.277 mm the table was baked for")
                    && text.contains("so facets hide nearer the camera")
                    && !text.contains("equal pixels per degree"),
                "{cmd} {preset}: {text}"
            );
        }
        // export: each level begins there.
        let ex = json(&[
            "export",
            table,
            "-t",
            t,
            "--format",
            "json",
            "--display",
            preset,
        ]);
        for l in ex["levels"].as_array().unwrap().iter().skip(1) {
            let lod = l["lod"].as_u64().unwrap() as usize;
            assert_eq!(
                l["begin"].as_f64().unwrap() as f32,
                d[lod - 1],
                "{preset} {lod}"
            );
        }
        // select: LOD 0 just before D_1, LOD 1 or coarser just after, at the same camera.
        let d1 = d[0];
        for (at, coarser) in [(d1 * 0.999, false), (d1 * 1.001, true)] {
            let at = at.to_string();
            let s = json(&[
                "select",
                table,
                "-t",
                t,
                "--display",
                preset,
                "--distance",
                &at,
                "--json",
            ]);
            assert_eq!(
                s["lod"].as_u64().unwrap() >= 1,
                coarser,
                "{preset} at {at}: {s}"
            );
        }
        // report: its switch table (data-camera: the camera's distance; data-switch: the table's).
        let o = run(
            &dir,
            &[
                "report",
                table,
                "-t",
                t,
                "--display",
                preset,
                "-o",
                "r.html",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let html = std::fs::read_to_string(dir.join("r.html")).unwrap();
        for (j, dj) in d.iter().enumerate() {
            // `data-switch` is the table's axis, `data-camera` the camera in force.
            let cell = if dj.is_finite() {
                format!("data-camera=\"{dj}\"")
            } else {
                format!("data-lod=\"{}\" data-switch=\"never\"", j + 1)
            };
            assert!(html.contains(&cell), "{preset}: LOD {}: no {cell}", j + 1);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tune_prints_switches_on_screen_and_in_metres() {
    let dir = scratch("tune-units");
    let table = dir.join("t.facetlod");
    std::fs::write(
        &table,
        include_bytes!("../../../runtime/tests/data/tiny.facetlod"),
    )
    .unwrap();
    let t = table.to_str().unwrap();
    write_sphere(&dir.join("ball.gltf"), 8, 16);
    let args = ["tune", t, "--fov", "70", "--viewport", "1440"];
    for (extra, radius) in [
        (&["--radius", "2.5"][..], 2.5f64),
        (&["--model", "ball.gltf"][..], 1.0),
    ] {
        let mut a = args.to_vec();
        a.extend(extra);
        let mut j = a.clone();
        j.push("--json");
        let o = run(&dir, &j);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert!((v["radius"].as_f64().unwrap() - radius).abs() < 1e-2, "{v}");
        let radius = v["radius"].as_f64().unwrap();
        let text = stdout(&run(&dir, &a));
        let switches = v["thresholds"][0]["switches"].as_array().unwrap();
        assert!(!switches.is_empty());
        for s in switches {
            let f = |k: &str| s[k].as_f64().unwrap();
            if s["distance"].is_null() {
                continue;
            }
            let d = f("distance");
            // The bounding sphere's height: 1440 / (tan 35° · sqrt(D² − 1)) px.
            let px = 1440.0 / (35f64.to_radians().tan() * (d * d - 1.0).sqrt());
            assert!((f("screen_px") - px).abs() < 1e-3 * px, "{s}");
            assert!(
                (f("screen_percent") - 100.0 * px / 1440.0).abs() < 1e-3,
                "{s}"
            );
            assert!(
                (f("world_distance") - d * radius).abs() < 1e-3 * d * radius,
                "{s}"
            );
            // The text says the same, in words.
            let line = format!(
                "LOD {} at D {d:.3}: the bounding sphere {:.0} px high = {:.1} % of the screen \
                 height, camera {:.3} m from its centre",
                s["lod"],
                f("screen_px"),
                f("screen_percent"),
                f("world_distance")
            );
            assert!(text.contains(&line), "{line}\n{text}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
