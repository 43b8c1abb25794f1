//! glTF: the LOD chain written into one GLB, LOD 0's node carrying the `MSFT_lod` extension (the
//! other levels' nodes in order of distance) and `extras.MSFT_screencoverage`, the screen-height
//! fraction below which each level gives way to the next (UnityGLTF's reading; Babylon.js loads
//! `MSFT_lod` progressively and keeps the coverages only as metadata), plus `extras.facetlod`
//! with the numeric bounding radius and centre, the switch distances, L, d, τ and the target
//! projection, so any importer can recompute (`docs/export.md` has the Babylon recipe). The meshes are the chain as the bake saw it (node transforms applied,
//! positions and normals) with grey materials of the same luminance; textures, texture
//! coordinates and the original materials stay in the source assets. Sources: `docs/export.md`.

use serde_json::json;

use super::{add_condition, jnum, provenance, unity, ExportError, Format, SwitchPlan};
use crate::scene::gltf_writer::GltfWriter;
use crate::scene::Model;

/// Each level's screen coverage: the height fraction where the next level begins (as Unity's
/// transition height), 0 for the last.
pub fn screen_coverages(plan: &SwitchPlan) -> Vec<f32> {
    unity::transition_heights(plan)
}

/// One GLB with the levels of `plan`, `chain[lod]` being the table's LOD `lod`.
pub fn write(plan: &SwitchPlan, name: &str, chain: &[Model]) -> Result<Vec<u8>, ExportError> {
    if chain.len() != plan.triangles.len() {
        return Err(ExportError::Chain(format!(
            "the table has {} LODs, the models given {}",
            plan.triangles.len(),
            chain.len()
        )));
    }
    for (lod, (m, &t)) in chain.iter().zip(&plan.triangles).enumerate() {
        if m.triangle_count() != t as usize {
            return Err(ExportError::Chain(format!(
                "LOD {lod} ({}) has {} triangles, the table's LOD {lod} {t}: not the chain the \
                 table was baked from",
                m.name,
                m.triangle_count()
            )));
        }
    }
    let mut w = GltfWriter::new();
    let mut nodes = Vec::new();
    for (k, level) in plan.levels.iter().enumerate() {
        let m = &chain[level.lod];
        let mesh = mesh(&mut w, m, &format!("{name}_LOD{k}"));
        nodes.push(w.node(json!({ "name": format!("{name}_LOD{k}"), "mesh": mesh })));
    }
    let root = nodes[0];
    let coverages = screen_coverages(plan);
    let node = &mut w.json_mut()["nodes"][root];
    if nodes.len() > 1 {
        node["extensions"] = json!({ "MSFT_lod": { "ids": nodes[1..] } });
    }
    let mut facetlod = json!({
        "about": provenance(plan, name, Format::Gltf),
        "projection": {
            "fov_y_deg": jnum(plan.fov_y_deg),
            "viewport_height_px": jnum(plan.viewport_height_px),
            "radius_and_center": "facetlod's bounding sphere of LOD 0 (SPEC §1), in the GLB's coordinates",
        },
        "lods": plan.levels.iter().map(|l| l.lod).collect::<Vec<_>>(),
        "switch_distances_hysteresis": plan.levels[1..].iter().map(|l| jnum(l.begin_hysteresis)).collect::<Vec<_>>(),
        "switch_distances": plan.levels[1..].iter().map(|l| jnum(l.begin)).collect::<Vec<_>>(),
        "switch_distances_table": plan.levels[1..].iter().map(|l| jnum(l.begin_table)).collect::<Vec<_>>(),
        "distances": "camera distance to the bounding-sphere centre in bounding radii (world distance = radius × value): where each level after the first begins at the target camera (switch_distances, the runtime's select at the threshold), the same moving away with hysteresis (switch_distances_hysteresis) and at the table's reference projection (switch_distances_table); docs/export.md converts them for importers whose bounding sphere or coverage measure differ",
    });
    add_condition(&mut facetlod, plan);
    node["extras"] = json!({
        "MSFT_screencoverage": coverages.iter().map(|&c| jnum(c)).collect::<Vec<_>>(),
        "facetlod": facetlod,
    });
    w.add_root(root);
    let j = w.json_mut();
    j["asset"]["generator"] = json!(concat!("facetlod ", env!("CARGO_PKG_VERSION")));
    if nodes.len() > 1 {
        j["extensionsUsed"] = json!(["MSFT_lod"]);
    }
    Ok(w.to_glb())
}

/// A mesh of `m`: one primitive per material, each with a grey material of its luminance.
fn mesh(w: &mut GltfWriter, m: &Model, name: &str) -> usize {
    let positions: Vec<[f32; 3]> = m.positions.iter().map(|p| p.to_array()).collect();
    let pos = w.positions(&positions);
    let normals: Vec<f32> = m.normals.iter().flat_map(|n| n.to_array()).collect();
    set_target(w, pos, ARRAY_BUFFER);
    let mut attributes = json!({ "POSITION": pos });
    if m.normals.len() == m.positions.len() {
        let n = w.floats(&normals, "VEC3");
        set_target(w, n, ARRAY_BUFFER);
        attributes["NORMAL"] = json!(n);
    }
    let material_count = m.materials.len().max(1);
    let mut primitives = Vec::new();
    for mat in 0..material_count {
        let idx: Vec<u32> = m
            .triangles
            .iter()
            .enumerate()
            .filter(|(t, _)| m.triangle_materials.get(*t).map_or(0, |&x| x as usize) == mat)
            .flat_map(|(_, tri)| *tri)
            .collect();
        if idx.is_empty() {
            continue;
        }
        let material = material(w, &m.materials.get(mat).cloned().unwrap_or_default());
        let indices = w.indices(&idx);
        set_target(w, indices, ELEMENT_ARRAY_BUFFER);
        primitives
            .push(json!({ "attributes": attributes, "indices": indices, "material": material }));
    }
    let mesh = w.mesh(primitives);
    w.json_mut()["meshes"][mesh]["name"] = json!(name);
    mesh
}

/// `bufferView.target` for vertex attributes and indices (glTF 2.0 §5.11.5).
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// Sets the target of accessor `acc`'s buffer view.
fn set_target(w: &mut GltfWriter, acc: usize, target: u32) {
    let j = w.json_mut();
    if let Some(view) = j["accessors"][acc]["bufferView"].as_u64() {
        j["bufferViews"][view as usize]["target"] = json!(target);
    }
}

/// A grey metallic-roughness material of the renderer's luminance (linear).
fn material(w: &mut GltfWriter, m: &crate::scene::Material) -> usize {
    let g = m.base_luminance.clamp(0.0, 1.0);
    let j = w.json_mut();
    if !j["materials"].is_array() {
        j["materials"] = json!([]);
    }
    let list = j["materials"].as_array_mut().map_or(0, |a| {
        a.push(json!({
            "pbrMetallicRoughness": { "baseColorFactor": [jnum(g), jnum(g), jnum(g), 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0 }
        }));
        a.len() - 1
    });
    list
}
