//! Loader tests: every feature and every kind of bad input, built in code with
//! [`super::gltf_writer`], plus the shared real models.

use std::path::PathBuf;

use glam::{Mat3, Mat4, Quat, Vec3};
use serde_json::json;

use super::gltf_writer::{component, unit_cube, GltfWriter};
use super::normals::angle_weighted_normals;
use super::*;

pub(crate) use crate::test_util::shared_model;

fn cube_writer() -> GltfWriter {
    let (p, n, idx) = unit_cube();
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({"name": "cube"}));
    w
}

fn load_w(w: &GltfWriter) -> Result<LoadedModel, SceneError> {
    load_bytes(&w.to_gltf_embedded(), "test.gltf", None)
}

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facetlod-scene-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn cube_embedded_glb_and_external_agree() {
    let w = cube_writer();
    let a = load_w(&w).expect("embedded");
    let b = load_bytes(&w.to_glb(), "cube.glb", None).expect("glb");
    let dir = tmp_dir("ext");
    let (json, bin) = w.to_gltf_external("cube%20data.bin");
    std::fs::write(dir.join("cube.gltf"), json).unwrap();
    std::fs::write(dir.join("cube data.bin"), bin).unwrap();
    let c = load(dir.join("cube.gltf")).expect("external");
    assert_eq!(a.model.triangle_count(), 12);
    assert_eq!(a.model.positions, b.model.positions);
    assert_eq!(a.model.triangles, c.model.triangles);
    assert_eq!(c.model.name, "cube");
    assert_eq!(a.stats.file_normals, 24);
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    let (centre, r) = a.model.bounding_sphere();
    assert!(centre.length() < 1e-7);
    assert!((r - 0.75f32.sqrt()).abs() < 1e-6);
    // Every triangle's winding agrees with its (flat, outward) file normal.
    for t in &a.model.triangles {
        let [p0, p1, p2] = t.map(|v| a.model.positions[v as usize]);
        let g = (p1 - p0).cross(p2 - p0);
        assert!(g.dot(a.model.normals[t[0] as usize]) > 0.0);
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn node_hierarchy_transforms_positions_and_normals() {
    let (p, n, idx) = unit_cube();
    let mut w = GltfWriter::new();
    let pos = w.positions(&p);
    let flat: Vec<f32> = n.iter().flatten().copied().collect();
    let nrm = w.floats(&flat, "VEC3");
    let ind = w.indices(&idx);
    let mesh = w.mesh(vec![
        json!({"attributes": {"POSITION": pos, "NORMAL": nrm}, "indices": ind}),
    ]);
    let q = Quat::from_rotation_z(0.7);
    let child = w.node(json!({"mesh": mesh, "scale": [2.0, 1.0, 0.5],
        "rotation": q.to_array()}));
    let parent_m = Mat4::from_translation(Vec3::new(3.0, -1.0, 2.0));
    let parent = w.node(json!({"children": [child],
        "matrix": parent_m.to_cols_array()}));
    w.add_root(parent);
    let m = load_w(&w).unwrap().model;
    // Independent composition: T_parent · R · S.
    let world = parent_m * Mat4::from_quat(q) * Mat4::from_scale(Vec3::new(2.0, 1.0, 0.5));
    let nm = Mat3::from_mat4(world).inverse().transpose();
    assert_eq!(m.positions.len(), 24);
    for (k, src) in p.iter().enumerate() {
        let want = world.transform_point3(Vec3::from(*src));
        // f32 matrix products: a few ulps of coordinates ≈ 3.
        assert!(m.positions[k].distance(want) < 1e-5);
        let wn = (nm * Vec3::from(n[k])).normalize();
        assert!(m.normals[k].distance(wn) < 1e-5);
    }
}

#[test]
fn mirrored_node_keeps_winding_consistent_with_normals() {
    let (p, n, idx) = unit_cube();
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({"scale": [-1.0, 1.0, 1.0]}));
    let m = load_w(&w).unwrap().model;
    for t in &m.triangles {
        let [p0, p1, p2] = t.map(|v| m.positions[v as usize]);
        let g = (p1 - p0).cross(p2 - p0);
        // Normals transformed by the inverse transpose stay outward; the winding was flipped
        // so the geometric normal agrees.
        let nv = m.normals[t[0] as usize];
        assert!(g.dot(nv) > 0.0, "triangle {t:?}");
        assert!(nv.dot(p0) > 0.0, "outward");
    }
}

#[test]
fn quantized_attributes_are_dequantized() {
    // KHR_mesh_quantization: positions as normalised i16, a second primitive with plain u16
    // positions, normals as normalised i8.
    let mut w = GltfWriter::new();
    w.json_mut()["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    w.json_mut()["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    let qp: [[i16; 3]; 3] = [[0, 0, 0], [32767, 0, 0], [0, -32767, 16384]];
    let mut bytes = Vec::new();
    for v in qp {
        for c in v {
            bytes.extend(c.to_le_bytes());
        }
        bytes.extend([0, 0]); // pad each element to 8 bytes (4-byte alignment)
    }
    let view = w.push_view(&bytes, Some(8));
    let pos = w.push_accessor(view, component::I16, 3, "VEC3", true);
    let nb: Vec<u8> = [[0i8, 0, 127, 0], [0, 0, 127, 0], [0, 0, 127, 0]]
        .iter()
        .flatten()
        .map(|&c| c as u8)
        .collect();
    let nview = w.push_view(&nb, Some(4));
    let nrm = w.push_accessor(nview, component::I8, 3, "VEC3", true);
    let ub: Vec<u8> = [[10u16, 0, 0, 0], [12, 0, 0, 0], [10, 3, 0, 0]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let uview = w.push_view(&ub, Some(8));
    let upos = w.push_accessor(uview, component::U16, 3, "VEC3", false);
    let mesh = w.mesh(vec![
        json!({"attributes": {"POSITION": pos, "NORMAL": nrm}}),
        json!({"attributes": {"POSITION": upos}}),
    ]);
    let node = w.node(json!({"mesh": mesh}));
    w.add_root(node);
    let m = load_w(&w).expect("quantized").model;
    assert_eq!(m.triangle_count(), 2);
    assert_eq!(m.positions[1], Vec3::new(1.0, 0.0, 0.0));
    assert_eq!(m.positions[2], Vec3::new(0.0, -1.0, 16384.0 / 32767.0));
    assert_eq!(m.positions[5], Vec3::new(10.0, 3.0, 0.0));
    assert_eq!(m.normals[0], Vec3::Z);
}

#[test]
fn strips_fans_and_non_indexed_and_skipped_modes() {
    let mut w = GltfWriter::new();
    // A flat strip of 4 vertices (2 triangles) and a fan of 5 (3 triangles) in z = 0.
    let strip = w.positions(&[
        [0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
    ]);
    let fan = w.positions(&[
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ]);
    let tri = w.positions(&[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]);
    let mesh = w.mesh(vec![
        json!({"attributes": {"POSITION": strip}, "mode": 5}),
        json!({"attributes": {"POSITION": fan}, "mode": 6}),
        json!({"attributes": {"POSITION": tri}}),
        json!({"attributes": {"POSITION": tri}, "mode": 1}),
        json!({"attributes": {"POSITION": tri}, "mode": 0}),
    ]);
    let node = w.node(json!({"mesh": mesh}));
    w.add_root(node);
    let l = load_w(&w).unwrap();
    assert_eq!(l.model.triangle_count(), 2 + 3 + 1);
    assert_eq!(l.stats.skipped_primitives, 2);
    assert_eq!(
        l.warnings.iter().filter(|w| w.contains("skipped")).count(),
        2,
        "{:?}",
        l.warnings
    );
    assert!(l
        .warnings
        .iter()
        .all(|w| w.starts_with("test.gltf: mesh 0 primitive")));
    // All converted triangles face the same way (strip odd triangles swapped, fan consistent).
    let m = &l.model;
    for t in &m.triangles {
        let [a, b, c] = t.map(|v| m.positions[v as usize]);
        let g = (b - a).cross(c - a);
        assert!(g.z.abs() > 0.0 && g.x == 0.0 && g.y == 0.0);
        // The strip starts clockwise seen from +z (0,0)->(0,1)->(1,0); the fan and the
        // triangle counter-clockwise.
        let first_is_strip = t[0] < 4;
        assert_eq!(g.z < 0.0, first_is_strip, "triangle {t:?}");
    }
}

#[test]
fn computed_normals_weld_seams_and_match_spec() {
    // A tetrahedron-like open mesh with one vertex duplicated (UV seam): no NORMAL.
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 0.0], // duplicate of 0
    ];
    let idx = [0, 2, 1, 4, 1, 3, 0, 3, 2];
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, None, &idx, json!({}));
    let l = load_w(&w).unwrap();
    let m = &l.model;
    assert_eq!(l.stats.computed_normals, 5);
    assert_eq!(m.normals[0], m.normals[4]);
    let expect = angle_weighted_normals(&m.positions, &m.triangles);
    assert_eq!(m.normals, expect);
    // The corner at the origin touches three faces with right angles: the normal is the
    // (negative) diagonal.
    assert!(m.normals[0].distance(-Vec3::ONE.normalize()) < 1e-5);
}

fn png_bytes(w: u32, h: u32, rgb: &[u8]) -> Vec<u8> {
    let img = ::image::RgbImage::from_raw(w, h, rgb.to_vec()).expect("image size");
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ::image::ImageFormat::Png)
        .expect("png");
    out.into_inner()
}

fn textured_writer(image_bytes: &[u8], factor: [f32; 4]) -> GltfWriter {
    let mut w = GltfWriter::new();
    let pos = w.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let uv = w.floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0], "VEC2");
    let view = w.push_view(image_bytes, None);
    let j = w.json_mut();
    j["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
    j["samplers"] = json!([{"wrapS": 33071, "wrapT": 33648}]);
    j["textures"] = json!([{"source": 0, "sampler": 0}]);
    j["materials"] = json!([{"pbrMetallicRoughness": {
        "baseColorFactor": factor, "baseColorTexture": {"index": 0}}}]);
    let mesh = w.mesh(vec![
        json!({"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "material": 0}),
    ]);
    let node = w.node(json!({"mesh": mesh}));
    w.add_root(node);
    w
}

#[test]
fn base_colour_texture_is_linear_luminance_with_wrap_modes() {
    let rgb = [255u8, 0, 0, 0, 255, 0, 0, 0, 255, 128, 128, 128];
    let w = textured_writer(&png_bytes(2, 2, &rgb), [1.0, 1.0, 1.0, 1.0]);
    let l = load_w(&w).unwrap();
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    let mat = &l.model.materials[0];
    let t = mat.texture.as_ref().expect("texture");
    assert_eq!((t.width, t.height), (2, 2));
    assert_eq!(
        (t.wrap_s, t.wrap_t),
        (Wrap::ClampToEdge, Wrap::MirroredRepeat)
    );
    // Independent: sRGB 128 → ((128/255 + 0.055)/1.055)^2.4 = 0.21586.
    let grey = ((128.0f32 / 255.0 + 0.055) / 1.055).powf(2.4);
    let want = [0.2126, 0.7152, 0.0722, grey];
    for (a, b) in t.texels.iter().zip(want) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    assert_eq!(mat.base_luminance, 1.0);
    assert_eq!(l.model.uvs.len(), 3);

    // A coloured factor: base_luminance × texel is lum(factor ⊙ rgb) (SPEC §1).
    let f = [0.5, 0.25, 1.0, 1.0];
    let l = load_w(&textured_writer(&png_bytes(2, 2, &rgb), f)).unwrap();
    let mat = &l.model.materials[0];
    let t = mat.texture.as_ref().unwrap();
    let lf = 0.2126 * 0.5 + 0.7152 * 0.25 + 0.0722;
    assert!((mat.base_luminance - lf).abs() < 1e-6);
    assert!((mat.base_luminance * t.texels[0] - 0.2126 * 0.5).abs() < 1e-6);
    assert!((mat.base_luminance * t.texels[1] - 0.7152 * 0.25).abs() < 1e-6);
}

#[test]
fn texture_sampling_is_bilinear_and_wraps() {
    let mut t = Texture::new(2, 1, vec![0.0, 1.0]);
    // Texel centres at u = 0.25 and 0.75; halfway is the mean.
    assert_eq!(t.sample(glam::Vec2::new(0.25, 0.5)), 0.0);
    assert_eq!(t.sample(glam::Vec2::new(0.5, 0.5)), 0.5);
    // Repeat: u = 1.0 is halfway between the last and the first texel.
    assert_eq!(t.sample(glam::Vec2::new(1.0, 0.5)), 0.5);
    t.wrap_s = Wrap::ClampToEdge;
    assert_eq!(t.sample(glam::Vec2::new(1.0, 0.5)), 1.0);
    assert_eq!(Wrap::MirroredRepeat.wrap_index(-1, 4), 0);
    assert_eq!(Wrap::MirroredRepeat.wrap_index(4, 4), 3);
    assert_eq!(Wrap::Repeat.wrap_index(-1, 4), 3);
}

#[test]
fn undecodable_or_missing_texture_falls_back_to_factor() {
    let l = load_w(&textured_writer(b"\x89PNG\r\n\x1a\nnot really", [0.5; 4])).unwrap();
    assert!(l.model.materials[0].texture.is_none());
    assert!((l.model.materials[0].base_luminance - 0.5).abs() < 1e-6);
    assert!(
        l.warnings
            .iter()
            .any(|w| w.contains("base colour texture 0") && w.contains("factor")),
        "{:?}",
        l.warnings
    );
    // A missing external image file: also a warning, not an error.
    let mut w = textured_writer(&[0u8; 4], [1.0; 4]);
    w.json_mut()["images"] = json!([{"uri": "missing.png"}]);
    let dir = tmp_dir("img");
    std::fs::write(dir.join("m.gltf"), w.to_gltf_embedded()).unwrap();
    let l = load(dir.join("m.gltf")).unwrap();
    assert!(l.model.materials[0].texture.is_none());
    assert!(
        l.warnings.iter().any(|w| w.contains("missing.png")),
        "{:?}",
        l.warnings
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn unsupported_required_extension_is_refused_by_name() {
    let mut w = cube_writer();
    w.json_mut()["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let e = load_w(&w).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("KHR_draco_mesh_compression") && msg.contains("test.gltf"),
        "{msg}"
    );
    w.json_mut()["extensionsRequired"] = json!(["EXT_meshopt_compression"]);
    assert!(
        matches!(load_w(&w), Err(SceneError::UnsupportedExtension { extension, .. })
        if extension == "EXT_meshopt_compression")
    );
}

fn err_text(r: Result<LoadedModel, SceneError>) -> String {
    match r {
        Ok(l) => panic!(
            "expected an error, loaded {} triangles",
            l.model.triangle_count()
        ),
        Err(e) => e.to_string(),
    }
}

#[test]
fn truncated_and_corrupt_files_are_errors_not_panics() {
    let glb = cube_writer().to_glb();
    for len in 0..glb.len() {
        // Every prefix: an error (or, where only trailing padding is lost, a load) — no panic.
        let _ = load_bytes(&glb[..len], "cut.glb", None);
    }
    assert!(err_text(load_bytes(&glb[..100], "cut.glb", None)).contains("cut.glb"));
    assert!(err_text(load_bytes(&glb[..5], "cut.glb", None)).contains("truncated"));
    // Seeded byte flips (xorshift64): never a panic.
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    for _ in 0..300 {
        let mut b = glb.clone();
        for _ in 0..4 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let i = (s % b.len() as u64) as usize;
            b[i] ^= (s >> 32) as u8 | 1;
        }
        let _ = load_bytes(&b, "flip.glb", None);
    }
    let j = err_text(load_bytes(
        b"{\"asset\": {\"version\": \"2.0\"",
        "bad.gltf",
        None,
    ));
    assert!(j.contains("bad.gltf") && j.contains("JSON"), "{j}");
    let j = err_text(load_bytes(b"", "empty.gltf", None));
    assert!(j.contains("empty.gltf"), "{j}");
}

#[test]
fn missing_or_short_buffers_name_the_buffer() {
    let w = cube_writer();
    let (json, _) = w.to_gltf_external("gone.bin");
    let dir = tmp_dir("buf");
    std::fs::write(dir.join("a.gltf"), &json).unwrap();
    let e = err_text(load(dir.join("a.gltf")));
    assert!(e.contains("buffer 0") && e.contains("gone.bin"), "{e}");
    std::fs::write(dir.join("gone.bin"), [0u8; 10]).unwrap();
    let e = err_text(load(dir.join("a.gltf")));
    assert!(e.contains("buffer 0") && e.contains("byteLength"), "{e}");
    // From bytes without a folder: external references are refused by name.
    let e = err_text(load_bytes(&json, "a.gltf", None));
    assert!(e.contains("gone.bin"), "{e}");
    std::fs::remove_dir_all(dir).ok();
    // A GLB whose buffer has no BIN chunk.
    let mut w = cube_writer();
    let mut glb_json = w.json_mut().clone();
    glb_json["buffers"] = json!([{"byteLength": 64}]);
    let e = err_text(load_bytes(glb_json.to_string().as_bytes(), "x.gltf", None));
    assert!(e.contains("buffer 0"), "{e}");
}

#[test]
fn bad_indices_accessors_and_references_are_named() {
    let (p, n, mut idx) = unit_cube();
    idx[7] = 99;
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({}));
    let e = err_text(load_w(&w));
    assert!(
        e.contains("mesh 0 primitive 0 indices") && e.contains("99"),
        "{e}"
    );

    let mut w = cube_writer();
    w.json_mut()["accessors"][0]["count"] = json!(1000);
    let e = err_text(load_w(&w));
    assert!(
        e.contains("attribute POSITION") && e.contains("overrun"),
        "{e}"
    );

    let mut w = cube_writer();
    w.json_mut()["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(42);
    assert!(err_text(load_w(&w)).contains("accessor 42"));

    let mut w = cube_writer();
    w.json_mut()["nodes"][0]["mesh"] = json!(7);
    assert!(err_text(load_w(&w)).contains("mesh 7"));

    let mut w = cube_writer();
    w.json_mut()["nodes"][0]["children"] = json!([0]);
    assert!(err_text(load_w(&w)).contains("cycle"));

    let mut w = cube_writer();
    w.json_mut()["bufferViews"][0]["byteLength"] = json!(1 << 20);
    assert!(err_text(load_w(&w)).contains("buffer view 0"));

    let mut w = cube_writer();
    w.json_mut()["scene"] = json!(3);
    assert!(err_text(load_w(&w)).contains("default scene 3"));
}

#[test]
fn non_finite_positions_are_an_error() {
    let (mut p, n, idx) = unit_cube();
    p[5][1] = f32::NAN;
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({}));
    let e = err_text(load_w(&w));
    assert!(e.contains("POSITION") && e.contains("vertex 5"), "{e}");
    p[5][1] = f32::INFINITY;
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({}));
    assert!(err_text(load_w(&w)).contains("not finite"));
}

#[test]
fn zero_area_triangles_are_dropped_and_counted() {
    let (p, n, mut idx) = unit_cube();
    idx.extend([0, 0, 1, 2, 2, 2]);
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({}));
    let l = load_w(&w).unwrap();
    assert_eq!(l.model.triangle_count(), 12);
    assert_eq!(l.stats.zero_area_dropped, 2);
    assert!(l.warnings.iter().any(|w| w.contains("dropped 2 zero-area")));
}

#[test]
fn empty_meshes_and_no_triangles() {
    let mut w = cube_writer();
    let empty = w.mesh(vec![]);
    let node = w.node(json!({"mesh": empty}));
    w.add_root(node);
    let l = load_w(&w).unwrap();
    assert!(l
        .warnings
        .iter()
        .any(|w| w.contains("mesh 1: no primitives")));

    let mut w = GltfWriter::new();
    let empty = w.mesh(vec![]);
    let node = w.node(json!({"mesh": empty}));
    w.add_root(node);
    assert!(matches!(load_w(&w), Err(SceneError::NoTriangles { .. })));
    // Only degenerate triangles: no triangles either.
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(
        &[[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        None,
        &[0, 1, 2],
        json!({}),
    );
    let e = err_text(load_w(&w));
    assert!(e.contains("test.gltf") && e.contains("no triangles"), "{e}");
    // Only lines.
    let mut w = GltfWriter::new();
    let pos = w.positions(&[[0.0; 3], [1.0, 0.0, 0.0]]);
    let mesh = w.mesh(vec![json!({"attributes": {"POSITION": pos}, "mode": 1})]);
    let node = w.node(json!({"mesh": mesh}));
    w.add_root(node);
    assert!(matches!(load_w(&w), Err(SceneError::NoTriangles { .. })));
}

#[test]
fn several_materials_are_kept_per_triangle() {
    let mut w = GltfWriter::new();
    let a = w.positions(&[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let b = w.positions(&[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]);
    w.json_mut()["materials"] = json!([
        {"pbrMetallicRoughness": {"baseColorFactor": [0.0, 1.0, 0.0, 1.0]}},
    ]);
    let mesh = w.mesh(vec![
        json!({"attributes": {"POSITION": a}, "material": 0}),
        json!({"attributes": {"POSITION": b}}),
    ]);
    let node = w.node(json!({"mesh": mesh}));
    w.add_root(node);
    let m = load_w(&w).unwrap().model;
    assert_eq!(m.triangle_materials, vec![0, 1]);
    assert!((m.materials[0].base_luminance - 0.7152).abs() < 1e-6);
    assert_eq!(m.materials[1], Material::default());
    assert!(m.check().is_ok());
}

#[test]
fn shared_models_load_with_their_readme_counts() {
    // (file, triangles, textured, normals from the file)
    let cases = [
        ("stanford-bunny.glb", 69_451, false, false),
        ("spot.glb", 5_856, true, false),
        ("fandisk.glb", 12_946, false, false),
        ("teapot.glb", 6_320, false, false),
        ("suzanne.glb", 968, false, true),
    ];
    for (name, tris, textured, normals) in cases {
        let Some(path) = shared_model(name) else {
            return;
        };
        let l = load(&path).unwrap_or_else(|e| panic!("{e}"));
        let m = &l.model;
        assert_eq!(m.triangle_count(), tris, "{name}");
        assert!(m.check().is_ok(), "{name}");
        assert_eq!(
            m.materials.iter().any(|x| x.texture.is_some()),
            textured,
            "{name}"
        );
        assert_eq!(l.stats.file_normals > 0, normals, "{name}");
        if textured {
            assert_eq!(m.uvs.len(), m.positions.len());
            let t = m.materials[0].texture.as_ref().unwrap();
            assert!(t.width > 0 && t.texels.iter().all(|x| (0.0..=1.0).contains(x)));
        }
        for n in &m.normals {
            assert!((n.length() - 1.0).abs() < 1e-4, "{name}: normal {n:?}");
        }
    }
    let Some(path) = shared_model("suzanne.glb") else {
        return;
    };
    let m = load(path).unwrap().model;
    let (lo, hi) = m.aabb().unwrap();
    assert!(
        (lo.cmpgt(Vec3::ZERO) | hi.cmplt(Vec3::ZERO)).any(),
        "README: Suzanne's bbox does not contain the origin"
    );
    let (c, r) = m.bounding_sphere();
    assert!(c.length() > 0.0 && r > 0.0);
}

#[test]
fn compact_keeps_vertex_order_and_drops_unused() {
    let mut m = Model {
        positions: (0..5).map(|i| Vec3::splat(i as f32)).collect(),
        normals: vec![Vec3::Z; 5],
        uvs: (0..5).map(|i| glam::Vec2::splat(i as f32)).collect(),
        triangles: vec![[4, 0, 2]],
        ..Model::default()
    };
    m.compact();
    assert_eq!(m.triangles, vec![[2, 0, 1]]);
    assert_eq!(
        m.positions,
        vec![Vec3::splat(0.0), Vec3::splat(2.0), Vec3::splat(4.0)]
    );
    assert_eq!(m.uvs[2], glam::Vec2::splat(4.0));
    assert!(m.check().is_ok());
}

#[test]
fn absurd_accessor_count_is_an_error_not_an_allocation() {
    let mut w = cube_writer();
    w.json_mut()["accessors"][0]["count"] = json!(1u64 << 40);
    let e = err_text(load_w(&w));
    assert!(e.contains("accessor 0") && e.contains("count"), "{e}");
}

// ---- KHR_texture_transform -------------------------------------------------------------------

/// Grey levels of the 4×4 test texture, row-major from the top row: all distinct.
const TT_GREYS: [u8; 16] = [
    0, 16, 32, 48, 64, 80, 96, 112, 128, 144, 160, 176, 192, 208, 224, 240,
];

/// Linear luminance of texel (i, j) of the test texture (sRGB-decoded grey; Rec. 709 weights
/// sum to 1).
fn tt_texel(i: usize, j: usize) -> f32 {
    let g = f32::from(TT_GREYS[j * 4 + i]) / 255.0;
    if g <= 0.04045 {
        g / 12.92
    } else {
        ((g + 0.055) / 1.055).powf(2.4)
    }
}

/// One triangle per entry of `prims` (UV sets, material index), all sharing one POSITION
/// accessor; material `m` reads the 4×4 grey texture (default sampler: REPEAT) with
/// `KHR_texture_transform` = `exts[m]` when `Some`.
fn tt_writer(
    prims: &[(Vec<[[f32; 2]; 3]>, usize)],
    exts: &[Option<serde_json::Value>],
) -> GltfWriter {
    let rgb: Vec<u8> = TT_GREYS.iter().flat_map(|&g| [g, g, g]).collect();
    let png = png_bytes(4, 4, &rgb);
    let mut w = GltfWriter::new();
    let pos = w.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let mut primitives = Vec::new();
    for (sets, material) in prims {
        let mut attributes = json!({"POSITION": pos});
        for (k, set) in sets.iter().enumerate() {
            let flat: Vec<f32> = set.iter().flatten().copied().collect();
            attributes[format!("TEXCOORD_{k}")] = json!(w.floats(&flat, "VEC2"));
        }
        primitives.push(json!({"attributes": attributes, "material": material}));
    }
    let view = w.push_view(&png, None);
    let materials: Vec<serde_json::Value> = exts
        .iter()
        .enumerate()
        .map(|(m, ext)| {
            let mut info = json!({"index": 0});
            if let Some(e) = ext {
                info["extensions"] = json!({"KHR_texture_transform": e});
            }
            json!({"name": format!("mat{m}"),
                   "pbrMetallicRoughness": {"baseColorTexture": info}})
        })
        .collect();
    let j = w.json_mut();
    j["extensionsUsed"] = json!(["KHR_texture_transform"]);
    j["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
    j["textures"] = json!([{"source": 0}]);
    j["materials"] = json!(materials);
    let mesh = w.mesh(primitives);
    let node = w.node(json!({"mesh": mesh}));
    w.add_root(node);
    w
}

/// Independent evaluation of the extension README's `translation * rotation * scale` as 3×3
/// homogeneous matrices, with the rotation `[[cos, sin], [-sin, cos]]` (rows).
fn tt_expected(uv: [f32; 2], offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> glam::Vec2 {
    let (s, c) = rotation.sin_cos();
    let t = Mat3::from_cols(Vec3::X, Vec3::Y, Vec3::new(offset[0], offset[1], 1.0));
    // Columns of [[c, s, 0], [-s, c, 0], [0, 0, 1]].
    let r = Mat3::from_cols(Vec3::new(c, -s, 0.0), Vec3::new(s, c, 0.0), Vec3::Z);
    let sc = Mat3::from_diagonal(Vec3::new(scale[0], scale[1], 1.0));
    (t * r * sc * Vec3::new(uv[0], uv[1], 1.0)).truncate()
}

/// The texel (i, j) a REPEAT-wrapped coordinate lands in.
fn tt_texel_at(uv: glam::Vec2) -> (usize, usize) {
    let i = (uv.x * 4.0).floor().rem_euclid(4.0) as usize;
    let j = (uv.y * 4.0).floor().rem_euclid(4.0) as usize;
    (i, j)
}

#[test]
fn texture_transform_offset_rotation_scale_move_the_sampled_texel() {
    use std::f32::consts::FRAC_PI_2;
    // (vertex UVs, offset, rotation, scale, the texels the transformed corners must read).
    // Every transformed UV lands on a texel centre ((k + 0.5) / 4), so the bilinear lookup
    // returns exactly that texel.
    type Case = ([[f32; 2]; 3], [f32; 2], f32, [f32; 2], [(usize, usize); 3]);
    let cases: [(&str, Case); 5] = [
        (
            "offset",
            (
                [[0.125, 0.125], [0.375, 0.125], [0.125, 0.375]],
                [0.25, 0.5],
                0.0,
                [1.0, 1.0],
                [(1, 2), (2, 2), (1, 3)],
            ),
        ),
        (
            "scale",
            (
                // (0.375, 0.25) → (1.125, 0.125): REPEAT wraps u to 0.125.
                [[0.125, 0.25], [0.125, 0.75], [0.375, 0.25]],
                [0.0, 0.0],
                0.0,
                [3.0, 0.5],
                [(1, 0), (1, 1), (0, 0)],
            ),
        ),
        (
            // +π/2 maps (u, v) to (v, −u): (0.125, 0.375) → (0.375, −0.125) ≡ (0.375, 0.875)
            // → texel (1, 3); the opposite direction would read texel (2, 0).
            "rotation",
            (
                [[0.125, 0.375], [0.375, 0.125], [0.625, 0.875]],
                [0.0, 0.0],
                FRAC_PI_2,
                [1.0, 1.0],
                [(1, 3), (0, 2), (3, 1)],
            ),
        ),
        (
            // The README's example: "only the lower left quadrant of the source image".
            "readme example",
            (
                [[0.25, 0.25], [0.75, 0.25], [0.25, 0.75]],
                [0.0, 1.0],
                FRAC_PI_2,
                [0.5, 0.5],
                [(0, 3), (0, 2), (1, 3)],
            ),
        ),
        (
            "all three",
            (
                // −π/2 after the scale: (u, v) → (−v, u/2), then the offset:
                // (0.5, 0.25) → (−0.125, 0.875), (1, 0.5) → (−0.375, 1.125), (0, 0) → offset.
                [[0.5, 0.25], [1.0, 0.5], [0.0, 0.0]],
                [0.125, 0.625],
                -FRAC_PI_2,
                [0.5, 1.0],
                [(3, 3), (2, 0), (0, 2)],
            ),
        ),
    ];
    for (name, (uvs, offset, rotation, scale, texels)) in cases {
        let ext = json!({"offset": offset, "rotation": rotation, "scale": scale});
        let l = load_w(&tt_writer(&[(vec![uvs], 0)], &[Some(ext)])).unwrap();
        assert!(l.warnings.is_empty(), "{name}: {:?}", l.warnings);
        let m = &l.model;
        let tex = m.materials[0].texture.as_ref().expect("texture");
        assert_eq!(m.uvs.len(), 3, "{name}");
        for k in 0..3 {
            let want = tt_expected(uvs[k], offset, rotation, scale);
            assert!(
                m.uvs[k].distance(want) < 1e-6,
                "{name} vertex {k}: {:?} vs {want:?}",
                m.uvs[k]
            );
            assert_eq!(tt_texel_at(want), texels[k], "{name} vertex {k}: {want:?}");
            let (i, j) = texels[k];
            let got = tex.sample(m.uvs[k]);
            assert!(
                (got - tt_texel(i, j)).abs() < 1e-5,
                "{name} vertex {k}: sampled {got}, texel ({i}, {j}) is {}",
                tt_texel(i, j)
            );
            // …and the transform matters: the stored UV reads another texel.
            let plain = tex.sample(glam::Vec2::from(uvs[k]));
            assert!((plain - got).abs() > 1e-3, "{name} vertex {k}");
        }
    }
}

#[test]
fn texture_transform_absent_or_default_is_the_identity() {
    let uvs = [[0.1, 0.2], [0.7, 0.3], [-0.4, 1.9]];
    let want: Vec<glam::Vec2> = uvs.iter().map(|&u| glam::Vec2::from(u)).collect();
    for ext in [
        None,
        Some(json!({})),
        Some(json!({"offset": [0, 0], "rotation": 0, "scale": [1, 1]})),
    ] {
        let l = load_w(&tt_writer(&[(vec![uvs], 0)], std::slice::from_ref(&ext))).unwrap();
        assert!(l.warnings.is_empty(), "{ext:?}: {:?}", l.warnings);
        assert_eq!(l.model.uvs, want, "{ext:?}");
    }
    assert_eq!(
        UvTransform::IDENTITY.apply([0.3, -2.5]),
        glam::Vec2::new(0.3, -2.5)
    );
}

#[test]
fn texture_transform_is_per_material_on_shared_vertex_data() {
    // Two primitives read the same POSITION and TEXCOORD_0 accessors (the writer makes one
    // accessor per primitive, so point the second at the first's), with different materials:
    // only the transformed material's copy of the vertices moves.
    let uvs = [[0.125, 0.125], [0.375, 0.125], [0.125, 0.375]];
    let mut w = tt_writer(
        &[(vec![uvs], 0), (vec![uvs], 1)],
        &[Some(json!({"offset": [0.5, 0.25]})), None],
    );
    let first = w.json_mut()["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"].clone();
    w.json_mut()["meshes"][0]["primitives"][1]["attributes"]["TEXCOORD_0"] = first;
    let m = load_w(&w).unwrap().model;
    assert_eq!(m.uvs.len(), 6);
    assert_eq!(m.triangle_materials, vec![0, 1]);
    for (k, &uv) in uvs.iter().enumerate() {
        let t = m.triangles[0][k] as usize;
        let p = m.triangles[1][k] as usize;
        assert_eq!(m.uvs[t], glam::Vec2::from(uv) + glam::Vec2::new(0.5, 0.25));
        assert_eq!(m.uvs[p], glam::Vec2::from(uv));
    }
}

#[test]
fn texture_transform_tex_coord_override() {
    let set0 = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let set1 = [[0.125, 0.125], [0.375, 0.125], [0.125, 0.375]];
    // texCoord 1 overrides the textureInfo's set 0; the transform applies to set 1.
    let ext = json!({"texCoord": 1, "offset": [0.25, 0.0]});
    let l = load_w(&tt_writer(&[(vec![set0, set1], 0)], &[Some(ext)])).unwrap();
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    for (k, &uv) in set1.iter().enumerate() {
        let want = tt_expected(uv, [0.25, 0.0], 0.0, [1.0, 1.0]);
        assert_eq!(l.model.uvs[k], want);
    }
    // A texCoord naming a set the primitive lacks: the README's fallback (the textureInfo's set
    // holds the already transformed coordinates), with a warning.
    let ext = json!({"texCoord": 3, "offset": [0.25, 0.0]});
    let l = load_w(&tt_writer(&[(vec![set0, set1], 0)], &[Some(ext)])).unwrap();
    assert!(
        l.warnings
            .iter()
            .any(|w| w.contains("texCoord 3") && w.contains("TEXCOORD_0")),
        "{:?}",
        l.warnings
    );
    let want: Vec<glam::Vec2> = set0.iter().map(|&u| glam::Vec2::from(u)).collect();
    assert_eq!(l.model.uvs, want);
    assert!(l.model.materials[0].texture.is_some());
}

#[test]
fn texture_transform_required_loads_without_a_warning() {
    let uvs = [[0.125, 0.125], [0.375, 0.125], [0.125, 0.375]];
    let mut w = tt_writer(&[(vec![uvs], 0)], &[Some(json!({"offset": [0.25, 0.5]}))]);
    w.json_mut()["extensionsRequired"] = json!(["KHR_texture_transform"]);
    let l = load_w(&w).unwrap();
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    assert_eq!(l.model.uvs[0], glam::Vec2::new(0.375, 0.625));
}

#[test]
fn bad_texture_transform_is_an_error_naming_file_and_material() {
    let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    for (ext, what) in [
        (json!({"scale": [1e39, 1.0]}), "scale[0]"),
        (json!({"offset": [0.0, -1e300]}), "offset[1]"),
        (json!({"rotation": 1e39}), "rotation"),
        (json!({"rotation": "half"}), "rotation"),
        (json!({"offset": [0.5]}), "offset"),
        (json!({"texCoord": -1}), "texCoord"),
        (json!({"texCoord": 0.5}), "texCoord"),
        (json!([1, 2]), "not a JSON object"),
    ] {
        let e = err_text(load_w(&tt_writer(&[(vec![uvs], 0)], &[Some(ext.clone())])));
        assert!(
            e.contains("test.gltf")
                && e.contains("material 0 (\"mat0\")")
                && e.contains("KHR_texture_transform")
                && e.contains(what),
            "{ext}: {e}"
        );
    }
    // Finite parameters whose product overflows: also an error, not a silent ∞.
    let e = err_text(load_w(&tt_writer(
        &[(vec![[[0.0, 0.0], [1e30, 0.0], [0.0, 1.0]]], 0)],
        &[Some(json!({"scale": [1e30, 1.0]}))],
    )));
    assert!(e.contains("test.gltf") && e.contains("non-finite"), "{e}");
}

#[test]
fn a_zero_byte_length_and_a_huge_uri_get_short_clear_errors() {
    let json = |buffer: &str| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{buffer}],"meshes":[],"nodes":[],"scenes":[{{"nodes":[]}}]}}"#
        )
    };
    let e = err_text(load_bytes(
        json(r#"{"byteLength":0,"uri":"data:application/octet-stream;base64,"}"#).as_bytes(),
        "zero.gltf",
        None,
    ));
    assert!(e.contains("byteLength is 0"), "{e}");
    let long = "x:".to_string() + &"a".repeat(100_000);
    let e = err_text(load_bytes(
        json(&format!(r#"{{"byteLength":4,"uri":"{long}"}}"#)).as_bytes(),
        "long.gltf",
        None,
    ));
    assert!(
        e.len() < 400 && e.contains('…'),
        "one short line: {} chars",
        e.len()
    );
}

/// Writes `cube.gltf` into `root/asset/` with its buffer at `bin_uri` (the buffer's bytes go to
/// `root/asset/<bin_file>`) and returns the model path.
fn external_cube(root: &Path, bin_uri: &str, bin_file: &Path) -> PathBuf {
    let asset = root.join("asset");
    // `sub/` exists, so that the OS can resolve `sub/../…` when external URIs are allowed.
    std::fs::create_dir_all(asset.join("sub")).unwrap();
    let (json, bin) = cube_writer().to_gltf_external(bin_uri);
    let bin_path = asset.join(bin_file);
    std::fs::create_dir_all(bin_path.parent().unwrap()).unwrap();
    std::fs::write(&bin_path, bin).unwrap();
    let model = asset.join("cube.gltf");
    std::fs::write(&model, json).unwrap();
    model
}

#[test]
fn uris_leaving_the_models_folder_are_refused_unless_allowed() {
    let root = tmp_dir("contain");
    let trusted = LoadOptions {
        allow_external_uris: true,
        ..LoadOptions::default()
    };
    let outside = root.join("outside.bin");
    let abs = outside.display().to_string();
    let file_uri = format!("file://{abs}");
    // (URI as written, file the bytes go to relative to the asset folder, reason in the error)
    let cases: Vec<(&str, PathBuf, &str)> = vec![
        ("../outside.bin", "../outside.bin".into(), "climbs out"),
        ("%2e%2e/outside.bin", "../outside.bin".into(), "climbs out"),
        (
            "sub/../../outside.bin",
            "../outside.bin".into(),
            "climbs out",
        ),
        (&abs, outside.clone(), "absolute path"),
        (&file_uri, outside.clone(), "file: URI"),
    ];
    for (uri, file, reason) in &cases {
        let model = external_cube(&root, uri, file);
        let e = load(&model).unwrap_err();
        assert!(
            matches!(e, SceneError::OutsideAsset { .. }),
            "{uri}: not refused: {e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(reason) && msg.contains("buffer 0") && msg.contains("--allow-external"),
            "{uri}: {msg}"
        );
        let m = load_with(&model, &trusted).unwrap_or_else(|e| panic!("{uri} allowed: {e}"));
        assert_eq!(m.model.triangle_count(), 12, "{uri}");
    }
    // Inside the folder, `..` that stays inside is fine.
    let model = external_cube(&root, "sub/../in.bin", Path::new("in.bin"));
    assert_eq!(load(&model).unwrap().model.triangle_count(), 12);
    // A symbolic link inside the folder that points outside.
    #[cfg(unix)]
    {
        std::fs::write(&outside, b"x").unwrap();
        let model = external_cube(&root, "link.bin", Path::new("real.bin"));
        let link = root.join("asset/link.bin");
        let _ = std::fs::remove_file(&link);
        let real_outside = root.join("real-outside.bin");
        std::fs::copy(root.join("asset/real.bin"), &real_outside).unwrap();
        std::os::unix::fs::symlink(&real_outside, &link).unwrap();
        let e = load(&model).unwrap_err().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        assert_eq!(
            load_with(&model, &trusted).unwrap().model.triangle_count(),
            12
        );
        // A device is never read, even when allowed.
        if Path::new("/dev/zero").exists() {
            let model = external_cube(&root, "file:///dev/zero", Path::new("unused.bin"));
            let e = load_with(&model, &trusted).unwrap_err().to_string();
            assert!(e.contains("not a regular file"), "{e}");
        }
    }
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn image_uris_are_contained_even_when_no_material_uses_them() {
    let root = tmp_dir("contain-img");
    let model = external_cube(&root, "cube.bin", Path::new("cube.bin"));
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    json["images"] = json!([{"uri": "../../etc/passwd"}]);
    std::fs::write(&model, serde_json::to_vec(&json).unwrap()).unwrap();
    let e = load(&model).unwrap_err().to_string();
    assert!(
        e.contains("image 0") && e.contains("../../etc/passwd"),
        "{e}"
    );
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn image_dimensions_are_checked_before_decoding() {
    // A PNG header claiming 20000 × 20000 texels over a few bytes of data: refused by the
    // header alone (decoding it would need 4.8 GB of linear RGB).
    let png = crate::test_util::png_claiming(png_bytes(1, 1, &[255, 255, 255]), 20_000, 20_000);
    let w = textured_writer(&png, [1.0; 4]);
    let e = load_w(&w).unwrap_err().to_string();
    assert!(
        e.contains("20000 × 20000") && e.contains("--max-image-size"),
        "{e}"
    );
    // A real 4 × 4 image against a limit of 2.
    let w = textured_writer(&png_bytes(4, 4, &[128; 48]), [1.0; 4]);
    let small = LoadOptions {
        max_image_side: 2,
        ..LoadOptions::default()
    };
    let doc = Document::from_bytes_with(&w.to_gltf_embedded(), "t.gltf", None, &small).unwrap();
    let e = doc.load_scene().unwrap_err().to_string();
    assert!(e.contains("4 × 4") && e.contains("2 × 2"), "{e}");
    assert!(load_w(&w).unwrap().model.materials[0].texture.is_some());
}
