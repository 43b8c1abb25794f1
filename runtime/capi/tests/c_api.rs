//! The C API from C: `tests/c/capi_test.c`, compiled with the system `cc` (`-Wall -Wextra
//! -Werror`, and once more with `-fsanitize=address,undefined`) against `include/facetlod.h` and
//! this crate's static library, opens a table, checks every error status and hysteresis, and
//! answers 10,000 random queries, which must equal the Rust runtime's answers bit for bit. The
//! header must also compile as C++.

#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::path::{Path, PathBuf};
use std::process::Command;

use facetlod_runtime::{Display, Query, Selector};
use facetlod_tables::{write_table, Metadata, TableInput};

/// splitmix64: a seeded generator (no `rand`).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A 5-LOD table on SPEC's default axes whose probabilities grow with the LOD and the light and
/// fall with the distances, as baked tables do.
fn table() -> Vec<u8> {
    let light = vec![1.0, 10.0, 30.0, 100.0, 300.0];
    let observer = vec![0.3, 0.5, 0.7, 1.0, 2.0, 3.0];
    let camera: Vec<f64> = (0..15).map(|i| 2.0 * 2f64.powf(i as f64 / 2.0)).collect();
    let lods = 5;
    let mut p = Vec::new();
    for (li, _) in light.iter().enumerate() {
        for (oi, _) in observer.iter().enumerate() {
            for (ci, _) in camera.iter().enumerate() {
                for lod in 0..lods {
                    let v = lod as f64 * 0.3 * (1.0 + li as f64 * 0.2)
                        / (1.0 + oi as f64 * 0.5 + ci as f64 * 0.6);
                    p.push(if lod == 0 { 0.0 } else { v.min(1.0) });
                }
            }
        }
    }
    write_table(&TableInput {
        light,
        observer,
        camera,
        triangle_counts: vec![20000, 8000, 3000, 1000, 300],
        metadata: Metadata::default(),
        probabilities: p,
        per_view: None,
    })
    .expect("table")
}

/// This crate's static library. The `cargo test` that built this test built the library with
/// all its crate types, `staticlib` included, into the directory of this executable
/// (`target/<profile>/deps`), so that one is used: it is the same compilation as the rlib the
/// test links. Where it is not there (another build tool), it is built here, by the cargo that
/// runs the test, into a target directory of its own (the outer build's is locked meanwhile).
fn static_library() -> PathBuf {
    let beside = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.join("libfacetlod_capi.a")));
    if let Some(lib) = beside.filter(|p| p.is_file()) {
        return lib;
    }
    let target = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("capi-build");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "build",
            "--offline",
            "-p",
            "facetlod-capi",
            "--lib",
            "--target-dir",
        ])
        .arg(&target)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    target.join("debug/libfacetlod_capi.a")
}

fn cc(args: &[&str]) -> std::process::Output {
    Command::new("cc").args(args).output().expect("cc runs")
}

#[test]
fn c_programs_get_the_rust_runtimes_answers() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let lib = static_library();
    assert!(lib.is_file(), "{} not built", lib.display());
    let work = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("capi");
    std::fs::create_dir_all(&work).unwrap();
    let bytes = table();
    let table_path = work.join("t.facetlod");
    std::fs::write(&table_path, &bytes).unwrap();
    // 10,000 queries over and beyond the grid, with a few NaN and infinite values.
    let mut rng = Rng(0x00FA_CE71_0D00);
    let mut queries = Vec::new();
    let mut q = Vec::new();
    for i in 0..10_000 {
        let mut v = [
            0.5 * 700f32.powf(rng.unit()),
            0.2 + 3.5 * rng.unit(),
            1.5 + 300.0 * rng.unit() * rng.unit(),
            rng.unit(),
        ];
        if i % 997 == 0 {
            v[(i / 997) % 4] = if i % 2 == 0 { f32::NAN } else { f32::INFINITY };
        }
        q.push(v);
        for x in v {
            queries.extend_from_slice(&x.to_le_bytes());
        }
    }
    let queries_path = work.join("q.bin");
    std::fs::write(&queries_path, &queries).unwrap();
    let include = crate_dir.join("include");
    let source = crate_dir.join("tests/c/capi_test.c");
    let s = |p: &Path| p.display().to_string();
    // The header is also C++.
    let cxx = Command::new("c++")
        .args(["-fsyntax-only", "-Wall", "-Wextra", "-Werror", "-x", "c++"])
        .arg(include.join("facetlod.h"))
        .output()
        .expect("c++ runs");
    assert!(
        cxx.status.success(),
        "{}",
        String::from_utf8_lossy(&cxx.stderr)
    );
    let selector = Selector::open(&bytes).unwrap();
    for (name, extra) in [
        ("plain", &[][..]),
        (
            "sanitized",
            &["-fsanitize=address,undefined", "-fno-omit-frame-pointer"][..],
        ),
    ] {
        let exe = work.join(format!("capi_test_{name}"));
        let mut args = vec!["-std=c11", "-O1", "-g", "-Wall", "-Wextra", "-Werror"];
        args.extend_from_slice(extra);
        let (inc, src, lib_s, exe_s) = (format!("-I{}", s(&include)), s(&source), s(&lib), s(&exe));
        args.extend_from_slice(&[&inc, &src, &lib_s, "-o", &exe_s, "-lpthread", "-ldl", "-lm"]);
        let out = cc(&args);
        assert!(
            out.status.success(),
            "{name}: cc failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let answers = work.join(format!("a_{name}.bin"));
        let run = Command::new(&exe)
            .args([&table_path, &queries_path, &answers])
            .output()
            .expect("run");
        assert!(
            run.status.success(),
            "{name}: {}{}",
            String::from_utf8_lossy(&run.stdout),
            String::from_utf8_lossy(&run.stderr)
        );
        let a = std::fs::read(&answers).unwrap();
        assert_eq!(a.len(), q.len() * 12, "{name}");
        for (i, (v, rec)) in q.iter().zip(a.chunks(12)).enumerate() {
            let word = |k: usize| u32::from_le_bytes(rec[4 * k..4 * k + 4].try_into().unwrap());
            let rt = selector.select(&Query::new(v[0], v[1], v[2]), v[3]);
            assert_eq!(word(0) as usize, rt.lod, "{name}: query {i} {v:?}");
            assert_eq!(word(1), rt.probability.to_bits(), "{name}: query {i} {v:?}");
            assert_eq!(word(2) == 1, rt.outside_grid, "{name}: query {i} {v:?}");
        }
        // The switch distances of the first 200 queries' (light, observer, threshold), bit for bit.
        let sw = std::fs::read(work.join(format!("a_{name}.bin.switch"))).unwrap();
        let n = selector.lod_count() - 1;
        assert_eq!(sw.len(), 200 * (n + 2) * 4, "{name}");
        for (i, (v, rec)) in q.iter().zip(sw.chunks(4 * (n + 2))).enumerate() {
            let mut ds = vec![0.0f32; n];
            selector.switch_distances(v[0], v[1], v[3], &mut ds);
            // The display and camera conversions, as the C program computed them.
            ds.push(selector.table_observer_distance(&Display::new(v[3] / 1000.0, 0.0), v[1]));
            ds.push(selector.camera_distance(1.5 * v[2], 1.5, 1.2, 1440.0));
            let c: Vec<u32> = rec
                .chunks(4)
                .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
                .collect();
            let r: Vec<u32> = ds.iter().map(|d| d.to_bits()).collect();
            assert_eq!(c, r, "{name}: switch distances of query {i} {v:?}");
        }
    }
}
