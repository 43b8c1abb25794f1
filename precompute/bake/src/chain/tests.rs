//! Tests of the LOD chains: every source, the bounds check and the shared models.

use super::*;
use crate::scene::gltf_writer::{unit_cube, GltfWriter};
use crate::scene::tests::shared_model;
use serde_json::json;
use std::collections::HashMap;
use std::path::PathBuf;

/// A UV sphere of radius 1 with `n` segments and `n/2` rings (shared poles per ring quad
/// kept as separate vertices along the seam u = 0/1, like an exported UV-mapped sphere).
fn uv_sphere(n: u32) -> Model {
    let rings = n / 2;
    let mut m = Model {
        name: format!("sphere {n}"),
        ..Model::default()
    };
    for j in 0..=rings {
        let th = std::f32::consts::PI * j as f32 / rings as f32;
        for i in 0..=n {
            let ph = std::f32::consts::TAU * i as f32 / n as f32;
            let p = Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
            m.positions.push(p);
            m.normals.push(p);
            m.uvs.push(glam::Vec2::new(
                i as f32 / n as f32,
                j as f32 / rings as f32,
            ));
        }
    }
    let row = n + 1;
    for j in 0..rings {
        for i in 0..n {
            let a = j * row + i;
            let (b, c, d) = (a + 1, a + row, a + row + 1);
            if j > 0 {
                m.triangles.push([a, b, d]);
            }
            if j + 1 < rings {
                m.triangles.push([a, d, c]);
            }
        }
    }
    m
}

fn cube_model(scale: f32, offset: Vec3) -> Model {
    let (p, n, idx) = unit_cube();
    Model {
        name: "cube".into(),
        positions: p.iter().map(|v| Vec3::from(*v) * scale + offset).collect(),
        normals: n.iter().map(|v| Vec3::from(*v)).collect(),
        triangles: idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
        ..Model::default()
    }
}

#[test]
fn lod_suffix_parses_the_convention() {
    assert_eq!(lod_suffix("Rock_LOD0"), Some(("Rock", 0)));
    assert_eq!(lod_suffix("rock_lod12"), Some(("rock", 12)));
    assert_eq!(lod_suffix("Rock_LOD"), None);
    assert_eq!(lod_suffix("Rock_LOD1a"), None);
    assert_eq!(lod_suffix("Rock"), None);
}

#[test]
fn from_models_flags_misaligned_lods_by_index() {
    let chain = LodChain::from_models(
        None,
        vec![
            cube_model(1.0, Vec3::ZERO),
            cube_model(1.0, Vec3::new(0.01, 0.0, 0.0)),
            cube_model(1.0, Vec3::new(0.2, 0.0, 0.0)),
        ],
    )
    .unwrap();
    assert!(chain.reference_is_lod0);
    assert_eq!(chain.triangle_counts(), vec![12, 12, 12]);
    let r = 0.75f32.sqrt();
    // Deviation = centre offset / radius (radii are equal).
    assert!((chain.info[1].bounds_deviation - 0.01 / r).abs() < 1e-5);
    assert!((chain.info[2].bounds_deviation - 0.2 / r).abs() < 1e-5);
    assert_eq!(chain.warnings.len(), 1, "{:?}", chain.warnings);
    assert!(
        chain.warnings[0].starts_with("LOD 2 "),
        "{}",
        chain.warnings[0]
    );
    assert!(
        chain.warnings[0].contains("23.1 %"),
        "{}",
        chain.warnings[0]
    );
    // Both spheres are named: the LOD's and LOD 0's centres and radii.
    assert!(
        chain.warnings[0].contains("(centre (0.2000, 0.0000, 0.0000), radius 0.8660)")
            && chain.warnings[0]
                .contains("LOD 0's (centre (0.0000, 0.0000, 0.0000), radius 0.8660)"),
        "{}",
        chain.warnings[0]
    );
    // A separate reference: deviations are measured against it.
    let chain = LodChain::from_models(
        Some(cube_model(1.2, Vec3::ZERO)),
        vec![cube_model(1.0, Vec3::ZERO)],
    )
    .unwrap();
    assert!(!chain.reference_is_lod0);
    assert!((chain.info[0].bounds_deviation - 0.2 / 1.2).abs() < 1e-5);
    assert!(LodChain::from_models(None, vec![]).is_err());
    assert!(LodChain::from_models(None, vec![Model::default()]).is_err());
}

#[test]
fn generated_lods_hit_the_ratio_and_report_error() {
    let sphere = uv_sphere(64);
    let n0 = sphere.triangle_count();
    let chain =
        LodChain::generate(None, sphere, &[0.5, 0.25, 0.1], &SimplifyOptions::default()).unwrap();
    assert_eq!(chain.len(), 4);
    let mut last_err = 0.0;
    for (k, ratio) in [(1, 0.5), (2, 0.25), (3, 0.1)] {
        let got = chain.info[k].triangles as f64;
        let want = ratio * n0 as f64;
        // meshopt stops within a few collapses of the target on a closed smooth mesh; the
        // seam (duplicated vertices at u = 0/1) only collapses along itself.
        assert!((got - want).abs() <= 0.1 * want, "LOD {k}: {got} vs {want}");
        let LodOrigin::Generated {
            relative_error,
            absolute_error,
            ..
        } = chain.info[k].origin
        else {
            panic!("origin")
        };
        assert!(relative_error > last_err && absolute_error > 0.0);
        last_err = relative_error;
        assert!(chain.lods[k].check().is_ok());
        // Kept vertices still lie on the unit sphere; normals kept (a Model's count as given).
        for (p, n) in chain.lods[k].positions.iter().zip(&chain.lods[k].normals) {
            assert!((p.length() - 1.0).abs() < 1e-5 && p.distance(*n) < 1e-5);
        }
    }
    assert!(chain.warnings.is_empty(), "{:?}", chain.warnings);
    assert!(LodChain::generate(None, uv_sphere(8), &[0.0], &SimplifyOptions::default()).is_err());
    assert!(LodChain::generate(None, uv_sphere(8), &[1.5], &SimplifyOptions::default()).is_err());
}

fn tmp_file(tag: &str, bytes: &[u8]) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facetlod-lod-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(format!("{tag}.gltf"));
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn named_lod_nodes_form_levels() {
    let (p, n, idx) = unit_cube();
    let mut w = GltfWriter::new();
    let pos = w.positions(&p);
    let ind = w.indices(&idx);
    let ind1 = w.indices(&idx[..30]); // LOD1: 10 triangles (coarser stand-in)
    let _ = &n;
    let m0 = w.mesh(vec![
        json!({"attributes": {"POSITION": pos}, "indices": ind}),
    ]);
    let m1 = w.mesh(vec![
        json!({"attributes": {"POSITION": pos}, "indices": ind1}),
    ]);
    let a0 = w.node(json!({"name": "Box_LOD0", "mesh": m0}));
    let a1 = w.node(json!({"name": "Box_LOD1", "mesh": m1}));
    let b0 = w.node(json!({"name": "Lid_LOD0", "mesh": m0, "translation": [0.0, 0.2, 0.0]}));
    let parent = w.node(json!({"name": "Box", "children": [a0, a1, b0]}));
    w.add_root(parent);
    let path = tmp_file("named", &w.to_gltf_embedded());
    let chain = LodChain::from_named_nodes(&path, None, &LoadOptions::default()).unwrap();
    // Level 0: both LOD0 nodes; level 1: Box_LOD1 and (no Lid_LOD1) Lid_LOD0.
    assert_eq!(chain.triangle_counts(), vec![24, 22]);
    let LodOrigin::NamedNodes { level, nodes, .. } = &chain.info[1].origin else {
        panic!()
    };
    assert_eq!(
        (*level, nodes.clone()),
        (1, vec!["Box_LOD1".to_string(), "Lid_LOD0".to_string()])
    );
    assert!(chain
        .warnings
        .iter()
        .any(|w| w.contains("different level sets")));
    // A file without such names is an error naming it.
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, None, &idx, json!({"name": "plain"}));
    let path2 = tmp_file("plain", &w.to_gltf_embedded());
    let e = LodChain::from_named_nodes(&path2, None, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("plain.gltf") && e.contains("_LOD"), "{e}");
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
    std::fs::remove_dir_all(path2.parent().unwrap()).ok();
}

#[test]
fn msft_lod_substitutes_coarser_nodes_in_place() {
    let (p, _, idx) = unit_cube();
    let mut w = GltfWriter::new();
    let pos = w.positions(&p);
    let ind = w.indices(&idx);
    let ind1 = w.indices(&idx[..18]);
    let ind2 = w.indices(&idx[..6]);
    let m0 = w.mesh(vec![
        json!({"attributes": {"POSITION": pos}, "indices": ind}),
    ]);
    let m1 = w.mesh(vec![
        json!({"attributes": {"POSITION": pos}, "indices": ind1}),
    ]);
    let m2 = w.mesh(vec![
        json!({"attributes": {"POSITION": pos}, "indices": ind2}),
    ]);
    // Nodes 0 and 1 are the coarse levels (outside the scene); node 2 is LOD 0 under a
    // translated parent (node 3).
    let l1 = w.node(json!({"mesh": m1}));
    let l2 = w.node(json!({"mesh": m2}));
    let l0 = w.node(json!({"mesh": m0, "extensions": {"MSFT_lod": {"ids": [l1, l2]}}}));
    let parent = w.node(json!({"children": [l0], "translation": [5.0, 0.0, 0.0]}));
    w.add_root(parent);
    w.json_mut()["extensionsUsed"] = json!(["MSFT_lod"]);
    w.json_mut()["extensionsRequired"] = json!(["MSFT_lod"]);
    let path = tmp_file("msft", &w.to_gltf_embedded());
    let chain = LodChain::from_msft_lod(&path, None, &LoadOptions::default()).unwrap();
    assert_eq!(chain.triangle_counts(), vec![12, 6, 2]);
    for m in &chain.lods {
        // The parent's translation applies to every level.
        assert!(m.positions.iter().all(|p| (p.x - 5.0).abs() <= 0.5 + 1e-6));
    }
    // A plain load draws LOD 0.
    assert_eq!(scene::load(&path).unwrap().model.triangle_count(), 12);
    // Bad ids are errors naming the node.
    w.json_mut()["nodes"][l0]["extensions"]["MSFT_lod"]["ids"] = json!([1, 99]);
    let path2 = tmp_file("msft-bad", &w.to_gltf_embedded());
    let e = LodChain::from_msft_lod(&path2, None, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("node 2") && e.contains("99"), "{e}");
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
    std::fs::remove_dir_all(path2.parent().unwrap()).ok();
}

#[test]
fn shared_chains_from_files_are_aligned_and_coarser() {
    for stem in ["stanford-bunny", "spot", "fandisk"] {
        let names: Vec<String> = std::iter::once(format!("{stem}.glb"))
            .chain(
                ["0.5", "0.25", "0.1", "0.03"]
                    .iter()
                    .map(|r| format!("{stem}-{r}.glb")),
            )
            .collect();
        let mut paths = Vec::new();
        for n in &names {
            let Some(p) = shared_model(n) else {
                return;
            };
            paths.push(p);
        }
        let chain = LodChain::from_files(&paths, None, &LoadOptions::default()).unwrap();
        let counts = chain.triangle_counts();
        assert!(counts.windows(2).all(|w| w[1] < w[0]), "{stem}: {counts:?}");
        let dev: Vec<f32> = chain.info.iter().map(|i| i.bounds_deviation).collect();
        eprintln!("{stem}: triangles {counts:?}, bounds deviation {dev:?}");
        assert!(
            chain
                .warnings
                .iter()
                .all(|w| !w.contains("bounding sphere")),
            "{stem}: {:?}",
            chain.warnings
        );
    }
}

#[test]
fn bunny_generated_lods_near_ratio() {
    let Some(p) = shared_model("stanford-bunny.glb") else {
        return;
    };
    let chain = LodChain::simplified(
        &p,
        &[0.5, 0.25, 0.1],
        &SimplifyOptions::default(),
        None,
        &LoadOptions::default(),
    )
    .unwrap();
    let n0 = chain.info[0].triangles as f64;
    assert_eq!(n0, 69_451.0);
    for (k, ratio) in [(1, 0.5), (2, 0.25), (3, 0.1)] {
        let got = chain.info[k].triangles as f64;
        // The bunny's open borders (holes in its base) slide but stay; meshopt lands
        // within a couple of percent of the target.
        assert!((got / (ratio * n0) - 1.0).abs() < 0.05, "LOD {k}: {got}");
        assert!(chain.info[k].bounds_deviation < BOUNDS_TOLERANCE);
        // Normals were computed for the bunny (no NORMAL): recomputed for each LOD.
        assert!(chain.lods[k]
            .normals
            .iter()
            .all(|n| (n.length() - 1.0).abs() < 1e-4));
    }
    eprintln!(
        "bunny generated: {:?}",
        chain
            .info
            .iter()
            .map(|i| (i.triangles, i.origin.clone()))
            .collect::<Vec<_>>()
    );
}

/// Edges used by exactly one triangle, over positions welded by exact position.
fn open_edges(m: &Model) -> usize {
    let (remap, _) = crate::scene::normals::weld_by_position(&m.positions);
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (remap[t[k] as usize], remap[t[(k + 1) % 3] as usize]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    count.values().filter(|&&c| c == 1).count()
}

#[test]
fn spot_simplification_keeps_uv_seams_closed() {
    let Some(p) = shared_model("spot.glb") else {
        return;
    };
    let chain = LodChain::simplified(
        &p,
        &[0.5, 0.25],
        &SimplifyOptions::default(),
        None,
        &LoadOptions::default(),
    )
    .unwrap();
    let open0 = open_edges(&chain.lods[0]);
    eprintln!(
        "spot generated: {:?}, open edges of LOD 0: {open0}",
        chain.triangle_counts()
    );
    assert_eq!(open0, 0, "spot.glb is closed once welded (measured)");
    for k in 1..chain.len() {
        // Spot is closed once welded: the seams (duplicated vertices with other UVs) must
        // not open into cracks, and UVs must survive on every kept vertex.
        assert!(open_edges(&chain.lods[k]) <= open0, "LOD {k}");
        assert_eq!(chain.lods[k].uvs.len(), chain.lods[k].positions.len());
        assert!(chain.lods[k].materials[0].texture.is_some());
    }
    assert!(chain.info[2].triangles < chain.info[1].triangles);
}

/// `m` with every triangle given its own three corners (each vertex on a seam): with
/// `face_normals` the corners get the face's normal (a flat-shaded low-poly export), otherwise
/// they keep the smooth normal and get a UV of their own (a per-triangle atlas, where every
/// vertex is on a UV seam).
fn split_corners(m: &Model, face_normals: bool) -> Model {
    let mut out = Model {
        name: format!("{} split", m.name),
        ..Model::default()
    };
    for (t, tri) in m.triangles.iter().enumerate() {
        let p = tri.map(|v| m.positions[v as usize]);
        let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        let base = out.positions.len() as u32;
        for (k, &v) in tri.iter().enumerate() {
            out.positions.push(p[k]);
            out.normals.push(if face_normals {
                face
            } else {
                m.normals[v as usize]
            });
            let cell = glam::Vec2::new((t % 64) as f32, (t / 64) as f32) / 64.0;
            let corner = [glam::Vec2::ZERO, glam::Vec2::X, glam::Vec2::Y][k] / 80.0;
            out.uvs.push(cell + corner);
        }
        out.triangles.push([base, base + 1, base + 2]);
    }
    out
}

#[test]
fn a_flat_shaded_low_poly_model_is_simplified_and_stays_flat() {
    // 320 triangles, no vertex shared: the seam-preserving simplifier cannot move any vertex
    // (bevy's fox and the Kenney ship of issue 12 are like this).
    let flat = split_corners(&crate::procedural::icosphere(2), true);
    let n0 = flat.triangle_count();
    let chain =
        LodChain::generate(None, flat.clone(), &[0.5, 0.2], &SimplifyOptions::default()).unwrap();
    assert_eq!(chain.len(), 3, "{:?}", chain.warnings);
    for (k, ratio) in [(1, 0.5), (2, 0.2)] {
        let got = chain.info[k].triangles as f64;
        let want = ratio * n0 as f64;
        assert!(
            got <= TARGET_MISS * want && got > 0.5 * want,
            "LOD {k}: {got} vs {want}"
        );
        let lod = &chain.lods[k];
        assert!(lod.check().is_ok());
        // Still flat-shaded: every corner's normal is its face's (unit, outward on a sphere).
        for t in &lod.triangles {
            let p = t.map(|v| lod.positions[v as usize]);
            let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            for &v in t {
                assert!(lod.normals[v as usize].distance(face) < 1e-5);
            }
            assert!(face.dot(p[0] + p[1] + p[2]) > 0.0, "winding kept");
        }
    }
    // The user is told which simplifier did it, LOD by LOD.
    assert!(
        chain
            .warnings
            .iter()
            .filter(|w| w.contains("permissive") || w.contains("sloppy"))
            .count()
            == 2,
        "{:?}",
        chain.warnings
    );
    // The first rung alone stays at LOD 0 (why the ladder exists).
    let positions: Vec<[f32; 3]> = flat.positions.iter().map(|p| p.to_array()).collect();
    let idx: Vec<u32> = flat.triangles.iter().flatten().copied().collect();
    let first = meshopt::simplify_decoder(
        &idx,
        &positions,
        idx.len() / 2,
        1.0,
        meshopt::SimplifyOptions::None,
        None,
    );
    assert_eq!(first.len(), idx.len());
}

#[test]
fn a_model_with_every_vertex_on_a_uv_seam_is_simplified_and_keeps_its_uvs() {
    let sphere = crate::procedural::icosphere(3);
    let seams = split_corners(&sphere, false);
    let n0 = seams.triangle_count();
    let chain = LodChain::generate(None, seams, &[0.25], &SimplifyOptions::default()).unwrap();
    assert_eq!(chain.len(), 2, "{:?}", chain.warnings);
    let lod = &chain.lods[1];
    let got = lod.triangle_count() as f64;
    assert!(got <= TARGET_MISS * 0.25 * n0 as f64, "{got} of {n0}");
    assert_eq!(lod.uvs.len(), lod.positions.len());
    // Smooth normals kept (the model is not faceted): each is its vertex's direction.
    for (p, n) in lod.positions.iter().zip(&lod.normals) {
        assert!(p.normalize().distance(*n) < 1e-4);
    }
}

#[test]
fn a_generated_lod_no_coarser_than_the_last_is_left_out_with_a_warning() {
    let chain = LodChain::generate(
        None,
        uv_sphere(32),
        &[0.5, 0.5, 0.25],
        &SimplifyOptions::default(),
    )
    .unwrap();
    assert_eq!(chain.len(), 3, "LOD 0, 0.5, 0.25");
    let counts = chain.triangle_counts();
    assert!(counts.windows(2).all(|w| w[1] < w[0]), "{counts:?}");
    assert!(
        chain
            .warnings
            .iter()
            .any(|w| w.contains("LOD 2") && w.contains("left out")),
        "{:?}",
        chain.warnings
    );
}

#[test]
fn the_recorded_simplifier_version_is_the_locked_one() {
    // Generated LODs record `SIMPLIFIER`; it must name the meshopt version Cargo.lock pins.
    let lock = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../Cargo.lock"))
        .expect("the workspace's Cargo.lock");
    let at = lock
        .find("name = \"meshopt\"\nversion = \"")
        .expect("meshopt in Cargo.lock");
    let version = lock[at..].lines().nth(1).unwrap();
    let version = version
        .trim_start_matches("version = \"")
        .trim_end_matches('"');
    assert!(
        super::SIMPLIFIER.contains(&format!("meshopt crate {version})")),
        "{} vs Cargo.lock's meshopt {version}",
        super::SIMPLIFIER
    );
}
