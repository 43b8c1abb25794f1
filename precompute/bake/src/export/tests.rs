//! Export: each format's numbers taken back through its engine's own formula (written here from
//! the engines' sources, `docs/export.md`) to the runtime's switch distances (the engines' rules
//! along camera paths are in `engine_tests.rs`); golden files; the glTF read back as an `MSFT_lod`
//! chain.

use std::path::Path;

use facetlod_runtime::{Query, Selector};
use facetlod_tables::{write_table, Metadata, TableInput};
use serde_json::Value;

use super::*;
use crate::procedural::cylinder_chain;

/// Segments of the fixed chain: 4 capped cylinders.
const SEGMENTS: [u32; 4] = [64, 24, 12, 8];

/// The fixed table: 4 LODs over L ∈ {10, 100}, d ∈ {0.5, 1}, D ∈ {2 … 64}; p_k = min(1,
/// a_k (4/D)^1.5 s(L, d)), falling with distance and rising with the LOD index.
pub(super) fn fixed_table() -> Vec<u8> {
    let (light, observer, camera) = (
        vec![10.0, 100.0],
        vec![0.5, 1.0],
        vec![2.0, 4.0, 8.0, 16.0, 32.0, 64.0],
    );
    let a = [0.0, 0.6, 1.4, 3.0];
    let mut p = Vec::new();
    for l in 0..2 {
        for o in 0..2 {
            for &d in &camera {
                for &ak in &a {
                    let s = [0.6, 1.0][l] * [1.0, 0.7][o];
                    p.push((ak * (4.0f64 / d).powf(1.5) * s).min(1.0));
                }
            }
        }
    }
    let triangle_counts = cylinder_chain(&SEGMENTS)
        .iter()
        .map(|m| m.triangle_count() as u32)
        .collect();
    write_table(&TableInput {
        light,
        observer,
        camera,
        triangle_counts,
        metadata: Metadata::default(),
        probabilities: p,
        per_view: None,
    })
    .unwrap()
}

/// L = 100, d = 0.5, τ = 0.25, margin 0.05, a 70° camera on 1440 px, radius 1.5.
pub(super) fn fixed_settings() -> ExportSettings {
    ExportSettings {
        margin: 0.05,
        fov_y_deg: Some(70.0),
        viewport_height_px: Some(1440.0),
        radius: Some(1.5),
        center: [0.0, 0.25, 0.0],
        ..ExportSettings::new(100.0, 0.5, 0.25)
    }
}

/// The switch distances at the target camera computed here: the runtime's table-axis switches
/// taken through SPEC §4's invariant `sqrt(D_ref² − 1) = sqrt(D² − 1) · k` (equal projected
/// size), `k = tan(fov/2)/tan(φ/2) · H/h` for the table's FOV φ and viewport H, in f64.
fn expected(selector: &Selector<'_>, s: &ExportSettings, threshold: f32) -> Vec<f64> {
    let mut d = vec![0f32; selector.lod_count() - 1];
    selector.switch_distances(s.light, s.observer, threshold, &mut d);
    let m = selector.table().metadata();
    let k = (f64::from(s.fov_y_deg.unwrap()).to_radians() / 2.0).tan()
        / (f64::from(m.fov_y_deg).to_radians() / 2.0).tan()
        * f64::from(m.viewport_height_px)
        / f64::from(s.viewport_height_px.unwrap());
    d.iter()
        .map(|&r| (1.0 + (f64::from(r).powi(2) - 1.0) / (k * k)).sqrt())
        .collect()
}

/// `a` and `b` agree to 1e-4 relative (the bound; f32 text round trips are ~1e-7).
fn close(a: f64, b: f64, what: &str) {
    assert!((a / b - 1.0).abs() < 1e-4, "{what}: {a} vs {b}");
}

fn plan() -> (Vec<u8>, SwitchPlan) {
    let bytes = fixed_table();
    let selector = Selector::open(&bytes).unwrap();
    let plan = SwitchPlan::new(&selector, &fixed_settings()).unwrap();
    (bytes, plan)
}

/// Numbers after `key` on lines of `text` (`key value`).
fn values_after(text: &str, key: &str) -> Vec<f64> {
    text.lines()
        .filter_map(|l| l.trim().strip_prefix(key))
        .map(|v| v.split_whitespace().next().unwrap().parse().unwrap())
        .collect()
}

fn json_of(o: &Output) -> Value {
    serde_json::from_slice(&o.bytes).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::INFINITY))
        .collect()
}

#[test]
fn the_plan_is_the_runtimes_switches_at_the_target_camera() {
    let (bytes, plan) = plan();
    let selector = Selector::open(&bytes).unwrap();
    let s = fixed_settings();
    let (at_tau, at_margin) = (expected(&selector, &s, 0.25), expected(&selector, &s, 0.20));
    // Every LOD is reached on this table; none is omitted.
    assert_eq!(plan.levels.len(), 4);
    assert!(plan.omitted.is_empty() && plan.monotone);
    for (l, (t, m)) in plan.levels[1..].iter().zip(at_tau.iter().zip(&at_margin)) {
        close(f64::from(l.begin), *t, "begin");
        close(f64::from(l.begin_hysteresis), *m, "begin_hysteresis");
        assert!(l.begin_hysteresis > l.begin);
    }
    // And at those distances the runtime really switches (on the table's axis).
    for l in &plan.levels[1..] {
        let q = |d: f32| selector.select(&Query::new(100.0, 0.5, d), 0.25).lod;
        assert_eq!(q(l.begin_table), l.lod);
        assert_eq!(q(l.begin_table * 0.9999), l.lod - 1);
    }
}

#[test]
fn each_engines_formula_gives_back_the_switch_distances() {
    let (bytes, plan) = plan();
    let selector = Selector::open(&bytes).unwrap();
    let s = fixed_settings();
    let (at_tau, at_margin) = (expected(&selector, &s, 0.25), expected(&selector, &s, 0.20));
    let r = 1.5f64;
    let t = (70f64.to_radians() / 2.0).tan();

    // Unity: height = size·0.5/(dist·tan(fov/2)) (LODGroupExtensions); LOD i's value is where
    // LOD i + 1 begins.
    let unity = render(Format::Unity, &plan, "fixed").unwrap();
    let y = unity[0].text();
    let size = values_after(&y, "m_Size:")[0];
    close(size, 2.0 * r, "m_Size");
    let h = values_after(&y, "- screenRelativeHeight:");
    assert_eq!(h.len(), 4);
    assert_eq!(h[3], 0.0, "last LOD never culled");
    for i in 0..3 {
        close(size * 0.5 / (h[i] * t) / r, at_tau[i], "unity");
    }
    let meta = values_after(&unity[1].text(), "- ");
    assert_eq!(meta, h, "importer percentages = transition heights");

    // Unreal: ScreenSize = 2·(0.5·P11)·R/dist = R/(dist·tan(fov/2)); LOD i's size is where it begins.
    let ue = render(Format::Unreal, &plan, "fixed").unwrap();
    let sizes = floats(&json_of(&ue[1])["screen_sizes"]);
    assert_eq!(sizes[0], 1.0);
    for i in 1..4 {
        close(1.0 / (sizes[i] * t), at_tau[i - 1], "unreal");
    }
    assert!(ue[0]
        .text()
        .contains(&format!("SCREEN_SIZES = [1.0, {}", num(sizes[1] as f32))));

    // Godot (margins 0, fade disabled): LOD i + 1 from begin on, LOD i up to the f32 below it.
    let g = render(Format::Godot, &plan, "fixed").unwrap()[0]
        .text()
        .into_owned();
    let (end, begin) = (
        values_after(&g, "visibility_range_end ="),
        values_after(&g, "visibility_range_begin ="),
    );
    assert_eq!((end.len(), begin.len()), (3, 3));
    assert!(!g.contains("_margin ="), "no margins: {g}");
    for i in 0..3 {
        assert_eq!(end[i] as f32, (begin[i] as f32).next_down());
        close(begin[i] / r, at_tau[i], "godot");
    }

    // Bevy: LOD i + 1 fades in over start_margin, LOD i out over the same end_margin.
    let b = json_of(&render(Format::Bevy, &plan, "fixed").unwrap()[1]);
    let levels = b["levels"].as_array().unwrap();
    for i in 0..3 {
        let start = floats(&levels[i + 1]["start_margin"]);
        assert_eq!(start, floats(&levels[i]["end_margin"]));
        close(start[0] / r, at_tau[i], "bevy start");
        close(start[1] / r, at_margin[i], "bevy end");
    }
    assert!(levels[3]["end_margin"][0].is_null());

    // three.js: level i shows from distance_i, and while shown down to distance_i·(1 − hysteresis).
    let j: Value = serde_json::from_str(&threejs::write(&plan, "fixed").unwrap()).unwrap();
    let levels = j["levels"].as_array().unwrap();
    for i in 0..3 {
        let (d, hy) = (
            levels[i + 1]["distance"].as_f64().unwrap(),
            levels[i + 1]["hysteresis"].as_f64().unwrap(),
        );
        close(d / r, at_margin[i], "three.js away");
        close(d * (1.0 - hy) / r, at_tau[i], "three.js back");
    }

    // JSON and CSV carry the same distances.
    let doc = json_of(&render(Format::Json, &plan, "fixed").unwrap()[0]);
    let csv = table::csv(&plan);
    for i in 0..3 {
        close(
            doc["levels"][i + 1]["begin"].as_f64().unwrap(),
            at_tau[i],
            "json",
        );
        let row: Vec<&str> = csv.lines().nth(i + 2).unwrap().split(',').collect();
        close(row[4].parse().unwrap(), at_tau[i], "csv begin");
        close(
            row[7].parse::<f64>().unwrap() / r,
            at_margin[i],
            "csv world",
        );
    }

    // glTF: MSFT_screencoverage has Unity's semantics (UnityGLTF), ids + 1 values.
    let glb = gltf::write(&plan, "fixed", &cylinder_chain(&SEGMENTS)).unwrap();
    let json = crate::scene::glb_json(&glb).unwrap();
    let doc: Value = serde_json::from_slice(json).unwrap();
    let node = &doc["nodes"][doc["scenes"][0]["nodes"][0].as_u64().unwrap() as usize];
    let ids = node["extensions"]["MSFT_lod"]["ids"].as_array().unwrap();
    let cov = floats(&node["extras"]["MSFT_screencoverage"]);
    assert_eq!((ids.len(), cov.len()), (3, 4));
    for i in 0..3 {
        close(1.0 / (cov[i] * t), at_tau[i], "MSFT_screencoverage");
    }
    let facetlod = &node["extras"]["facetlod"];
    let raw = floats(&facetlod["switch_distances"]);
    let raw_h = floats(&facetlod["switch_distances_hysteresis"]);
    for i in 0..3 {
        close(raw[i], at_tau[i], "extras.facetlod");
        close(raw_h[i], at_margin[i], "extras.facetlod hysteresis");
    }
    // Numbers, not prose: an importer recomputes from them.
    assert_eq!(facetlod["radius"].as_f64(), Some(1.5));
    assert_eq!(floats(&facetlod["center"]), vec![0.0, 0.25, 0.0]);
}

#[test]
fn unity_selects_what_the_runtime_selects() {
    let (bytes, plan) = plan();
    let selector = Selector::open(&bytes).unwrap();
    let p = plan.projection(&selector);
    let h = unity::transition_heights(&plan);
    let t = plan.tan_half_fov();
    for i in 0..5000 {
        let d = 1.5 * 40f32.powf(i as f32 / 4999.0);
        // LODGroup: the first LOD whose transition height the object's height reaches.
        let height = unity::relative_height(d, t);
        let lod = h.iter().position(|&v| height >= v).unwrap_or(h.len());
        let rt = selector
            .select(&Query::new(100.0, 0.5, p.reference_distance(d)), 0.25)
            .lod;
        if plan.levels[1..]
            .iter()
            .any(|l| (d / l.begin - 1.0).abs() < 1e-4)
        {
            continue;
        }
        assert_eq!(plan.levels[lod].lod, rt, "D {d}");
    }
}

#[test]
fn the_gltf_reads_back_as_an_msft_lod_chain() {
    let (_, plan) = plan();
    let chain = cylinder_chain(&SEGMENTS);
    let glb = gltf::write(&plan, "fixed", &chain).unwrap();
    let dir = std::env::temp_dir().join(format!("facetlod-export-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fixed.glb");
    std::fs::write(&path, &glb).unwrap();
    let read = crate::chain::LodChain::from_msft_lod(&path, None, &Default::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let tris: Vec<usize> = read.lods.iter().map(|m| m.triangle_count()).collect();
    let want: Vec<usize> = plan
        .levels
        .iter()
        .map(|l| chain[l.lod].triangle_count())
        .collect();
    assert_eq!(tris, want);
    // A chain that is not the table's is refused, naming the LOD.
    let wrong = cylinder_chain(&[64, 24, 12, 9]);
    let e = gltf::write(&plan, "fixed", &wrong).unwrap_err().to_string();
    assert!(e.contains("LOD 3") && e.contains("not the chain"), "{e}");
    assert!(gltf::write(&plan, "fixed", &chain[..2]).is_err());
}

#[test]
fn bad_settings_and_missing_radius_are_named() {
    let bytes = fixed_table();
    let selector = Selector::open(&bytes).unwrap();
    for (s, name) in [
        (ExportSettings::new(f32::NAN, 0.5, 0.25), "light"),
        (ExportSettings::new(100.0, -1.0, 0.25), "observer"),
        (ExportSettings::new(100.0, 0.5, 1.5), "threshold"),
        (
            ExportSettings {
                fov_y_deg: Some(180.0),
                ..ExportSettings::new(100.0, 0.5, 0.25)
            },
            "fov",
        ),
        (
            ExportSettings {
                radius: Some(0.0),
                ..ExportSettings::new(100.0, 0.5, 0.25)
            },
            "radius",
        ),
    ] {
        let e = SwitchPlan::new(&selector, &s).unwrap_err().to_string();
        assert!(e.starts_with(name), "{e}");
    }
    let plan = SwitchPlan::new(&selector, &ExportSettings::new(100.0, 0.5, 0.25)).unwrap();
    for f in [Format::Godot, Format::Bevy, Format::Threejs] {
        let e = render(f, &plan, "x").unwrap_err().to_string();
        assert!(e.contains("--radius") && e.contains(f.name()), "{e}");
    }
    assert!(render(Format::Gltf, &plan, "x").is_err());
}

#[test]
fn unused_lods_are_left_out() {
    // LOD 1 is never better than LOD 2 (a coarser LOD acceptable from the same distance), and
    // LOD 3 never acceptable: the plan draws LODs 0 and 2.
    let p = |lod: usize, d: f64| [0.0, 0.9 * 4.0 / d, 0.3 * 4.0 / d, 1.0][lod].min(1.0);
    let camera = vec![2.0, 4.0, 8.0, 16.0];
    let mut probs = Vec::new();
    for &d in &camera {
        for lod in 0..4 {
            probs.push(p(lod, d));
        }
    }
    let bytes = write_table(&TableInput {
        light: vec![100.0],
        observer: vec![0.5],
        camera,
        triangle_counts: vec![1000, 500, 200, 100],
        metadata: Metadata::default(),
        probabilities: probs,
        per_view: None,
    })
    .unwrap();
    let selector = Selector::open(&bytes).unwrap();
    let plan = SwitchPlan::new(&selector, &ExportSettings::new(100.0, 0.5, 0.25)).unwrap();
    let lods: Vec<usize> = plan.levels.iter().map(|l| l.lod).collect();
    assert_eq!(lods, [0, 2]);
    assert_eq!(
        plan.omitted,
        [(1, Omitted::EmptyRange), (3, Omitted::NeverReached)]
    );
    let y = render(Format::Unity, &plan, "x").unwrap()[0]
        .text()
        .into_owned();
    assert!(y.contains("LOD 1 is left out") && y.contains("LOD 3 is left out"));
}

/// The golden files of every format for the fixed table (`FACETLOD_BLESS=1` rewrites them).
#[test]
fn golden_files() {
    let (_, plan) = plan();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/export");
    let bless = std::env::var_os("FACETLOD_BLESS").is_some();
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for f in Format::ALL {
        let outputs = if f == Format::Gltf {
            vec![Output {
                suffix: "",
                bytes: gltf::write(&plan, "fixed", &cylinder_chain(&SEGMENTS)).unwrap(),
            }]
        } else {
            render(f, &plan, "fixed").unwrap()
        };
        for o in outputs {
            let name = if o.suffix.is_empty() {
                format!("fixed-{}.{}", f.name(), f.extension())
            } else {
                format!("fixed-{}{}", f.name(), o.suffix)
            };
            files.push((name, o.bytes));
        }
    }
    if bless {
        std::fs::create_dir_all(&dir).unwrap();
    }
    for (name, bytes) in &files {
        let path = dir.join(name);
        if bless {
            std::fs::write(&path, bytes).unwrap();
            continue;
        }
        let golden = std::fs::read(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (FACETLOD_BLESS=1 writes it)", path.display()));
        assert!(
            &golden == bytes,
            "{name} differs from {} (FACETLOD_BLESS=1 rewrites it after a deliberate change)",
            path.display()
        );
    }
}
