//! The engine checks' cases (`tests/engines/CASES.md`): seeded tables (monotone and not), every
//! export format over a grid of thresholds, margins and target cameras, and camera paths with the
//! runtime's answers, for the three.js, Babylon.js, Unity/Unreal (PyYAML) and Bevy checks that
//! `.ci/run` runs.
//!
//! `cargo run -p facetlod-bake --example engine_cases -- OUT [TABLE.facetlod]` (with a table,
//! its cases too, e.g. a real bake; the glTF then needs the chain and is left out).

use std::path::{Path, PathBuf};

use facetlod_bake::export::{self, paths, ExportSettings, Format, SwitchPlan};
use facetlod_bake::procedural::cylinder_chain;
use facetlod_bake::scene::{Bounds, Model};
use facetlod_runtime::Selector;
use facetlod_tables::{write_table, Metadata, TableInput};
use serde_json::json;

/// The demo's segments: 5 LODs.
const SEGMENTS: [u32; 5] = [256, 64, 48, 40, 32];

/// A 5-LOD table whose LOD `k` falls as `1 / (1 + (D / c_k)^e_k)` with distance, `c_k` growing
/// with `k` (seeded), scaled by light and observer; `bump` adds a dip of LOD 3 at short
/// distances, so that the runtime's choice is not monotone there.
fn table(seed: u64, bump: bool, triangles: &[u32]) -> Vec<u8> {
    let mut s = seed;
    let mut unit = move || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let light = vec![10.0, 100.0];
    let observer = vec![0.5, 1.0];
    let camera: Vec<f64> = (0..15).map(|i| 2.0 * 2f64.powf(i as f64 / 2.0)).collect();
    let mut c = vec![0.0f64];
    for k in 1..SEGMENTS.len() {
        c.push(c[k - 1].max(6.0) * (1.3 + 0.9 * unit()));
    }
    let e: Vec<f64> = (0..SEGMENTS.len()).map(|_| 1.5 + 1.5 * unit()).collect();
    let mut p = Vec::new();
    for l in 0..light.len() {
        for o in 0..observer.len() {
            for &d in &camera {
                for k in 0..SEGMENTS.len() {
                    let scale = [0.7, 1.0][l] * [1.0, 0.8][o];
                    let mut v = if k == 0 {
                        0.0
                    } else {
                        scale / (1.0 + (d / c[k]).powf(e[k]))
                    };
                    // LOD 3 acceptable early, then not, then again: a choice that is not
                    // monotone in distance.
                    if bump && k == 3 && (5.0..12.0).contains(&d) {
                        v *= 0.05;
                    }
                    p.push(v);
                }
            }
        }
    }
    write_table(&TableInput {
        light,
        observer,
        camera,
        triangle_counts: triangles.to_vec(),
        metadata: Metadata::default(),
        probabilities: p,
        per_view: None,
    })
    .expect("a valid table")
}

/// Writes one case's files and returns its record.
fn case(
    dir: &Path,
    id: &str,
    selector: &Selector<'_>,
    settings: &ExportSettings,
    chain: Option<&[Model]>,
) -> anyhow::Result<serde_json::Value> {
    let plan = SwitchPlan::new(selector, settings)?;
    let mut files = serde_json::Map::new();
    let mut write = |key: &str, file: String, bytes: &[u8]| -> anyhow::Result<()> {
        std::fs::write(dir.join(&file), bytes)?;
        files.insert(key.into(), json!(file));
        Ok(())
    };
    for (format, keys) in [
        (Format::Threejs, ["threejs", ""]),
        (Format::Unity, ["unity", "unity_meta"]),
        (Format::Unreal, ["unreal", "unreal_json"]),
        (Format::Godot, ["godot", ""]),
        (Format::Bevy, ["bevy", "bevy_json"]),
    ] {
        let main = match format {
            Format::Threejs => format!("{id}.threejs.json"),
            Format::Unreal => format!("{id}_set_lods.py"),
            f => format!("{id}.{}", f.extension()),
        };
        let outputs = export::render_file(format, &plan, id, Some(&main))?;
        for (o, key) in outputs.iter().zip(keys) {
            let file = if o.suffix.is_empty() {
                main.clone()
            } else {
                // The CLI's rule: the main file's last extension replaced (`x.yaml` →
                // `x.meta.yaml`, `x.scn.ron` → `x.scn.json`).
                let stem = main.rsplit_once('.').map_or(main.as_str(), |(s, _)| s);
                format!("{stem}{}", o.suffix)
            };
            write(key, file, &o.bytes)?;
        }
    }
    if let Some(chain) = chain {
        write(
            "gltf",
            format!("{id}.glb"),
            &export::gltf::write(&plan, id, chain)?,
        )?;
    }
    let r = settings.radius.unwrap_or(1.0);
    let levels: Vec<_> = plan
        .levels
        .iter()
        .map(|l| {
            json!({
                "lod": l.lod,
                "triangles": l.triangles,
                "begin_world": r * l.begin,
                "begin_hysteresis_world": r * l.begin_hysteresis,
            })
        })
        .collect();
    Ok(json!({
        "id": id,
        "lod_count": selector.lod_count(),
        "threshold": settings.threshold,
        "margin": settings.margin,
        "fov_y_deg": plan.fov_y_deg,
        "viewport_height_px": plan.viewport_height_px,
        "aspect": 16.0f32 / 9.0,
        "radius": r,
        "center": settings.center,
        "triangles": plan.triangles,
        "files": files,
        "levels": levels,
        "exact_hysteresis": plan.clipped.is_empty(),
        "monotone": plan.monotone,
        "clipped": plan.clipped,
        "paths": paths::camera_paths(selector, &plan, 3000, 1500, 7),
    }))
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args_os().skip(1);
    let dir = PathBuf::from(
        args.next()
            .ok_or_else(|| anyhow::anyhow!("usage: engine_cases OUT_DIR [TABLE.facetlod]"))?,
    );
    let extra = args.next().map(PathBuf::from);
    std::fs::create_dir_all(&dir)?;
    let chain = cylinder_chain(&SEGMENTS);
    let triangles: Vec<u32> = chain.iter().map(|m| m.triangle_count() as u32).collect();
    let bounds = Bounds::of_model(&chain[0]);
    let mut tables = vec![
        ("s1".to_string(), table(1, false, &triangles), true),
        ("s2".to_string(), table(2, false, &triangles), true),
        ("bump".to_string(), table(3, true, &triangles), true),
    ];
    if let Some(path) = &extra {
        tables.push(("table".into(), std::fs::read(path)?, false));
    }
    let mut cases = Vec::new();
    for (name, bytes, synthetic) in &tables {
        let selector = Selector::open(bytes).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        for threshold in [0.05f32, 0.1, 0.25, 0.5] {
            for margin in [0.0f32, 0.05, 0.15, 0.2] {
                for (fov, viewport) in [(60.0f32, 1080.0f32), (90.0, 2160.0)] {
                    let settings = ExportSettings {
                        margin,
                        fov_y_deg: Some(fov),
                        viewport_height_px: Some(viewport),
                        radius: Some(bounds.radius),
                        center: bounds.center.to_array(),
                        ..ExportSettings::new(100.0, 0.5, threshold)
                    };
                    let id = format!("{name}-t{threshold}-m{margin}-fov{fov}-h{viewport}");
                    let chain = synthetic.then_some(chain.as_slice());
                    cases.push(case(&dir, &id, &selector, &settings, chain)?);
                }
            }
        }
    }
    let count = cases.len();
    std::fs::write(
        dir.join("cases.json"),
        serde_json::to_vec(&json!({ "cases": cases }))?,
    )?;
    eprintln!(
        "wrote {count} cases to {}",
        dir.join("cases.json").display()
    );
    Ok(())
}
