//! Bevy: a `VisibilityRange { start_margin, end_margin, use_aabb }` per LOD entity (Bevy ≥ 0.14),
//! as a `.scn.ron` fragment and as JSON. Bevy draws an entity fully between `start_margin.end`
//! and `end_margin.start` and cross-fades it (dithered) inside the margins; a switch that the
//! runtime makes at `D` (coming closer) and `D_h` (moving away) becomes the cross-fade band
//! `R·D .. R·D_h`, where the coarser LOD is already acceptable. `use_aabb: true` (Bevy ≥ 0.15)
//! measures the distance to the mesh's AABB centre, the table's bounding-sphere centre. The scene
//! targets Bevy 0.19 (the newest release that builds with the project's toolchain; loaded by
//! `bevy_world_serialization`'s `WorldDeserializer` in `tests/bevy-scene/`): the component path
//! `bevy_camera::visibility::range::VisibilityRange` (Bevy ≥ 0.17), entity keys that are valid
//! `Entity::to_bits()` from Bevy 0.16 on, `inf` for an open end. The app must register
//! serialisation for `Range<f32>`; the JSON serves code that builds the components.
//! Sources: `docs/export.md`.

use super::{jnum, num, provenance, ExportError, Format, Output, SwitchPlan};

/// The `(start_margin, end_margin)` of each level in world units; the last level's end is `+∞`.
pub fn ranges(plan: &SwitchPlan, radius: f32) -> Vec<([f32; 2], [f32; 2])> {
    let band = |k: usize| {
        plan.levels.get(k).map_or([f32::INFINITY; 2], |l| {
            [radius * l.begin, radius * l.begin_hysteresis]
        })
    };
    (0..plan.levels.len())
        .map(|k| (if k == 0 { [0.0; 2] } else { band(k) }, band(k + 1)))
        .collect()
}

/// The scene's key of level `k`: `Entity::to_bits()` of index `k + 1`, generation 1 in Bevy
/// 0.16's layout, which Bevy 0.17+ (low 32 bits stored inverted, never 0) also accepts; keys are
/// only labels, the loader spawns new entities.
pub fn entity_key(k: usize) -> u64 {
    (1u64 << 32) | (k as u64 + 1)
}

/// A number in RON (`inf` for +∞).
fn ron(x: f32) -> String {
    if x.is_infinite() {
        "inf".into()
    } else {
        num(x)
    }
}

/// The `.scn.ron` fragment and the JSON (suffix `.json`).
pub fn write(plan: &SwitchPlan, name: &str) -> Result<Vec<Output>, ExportError> {
    let r = plan.radius(Format::Bevy)?;
    let rs = ranges(plan, r);
    let mut s = String::new();
    for line in provenance(plan, name, Format::Bevy) {
        s += &format!("// {line}\n");
    }
    s += "// One entity per LOD level (add its Mesh3d and Transform); distances in world units.\n";
    s += "// Bevy 0.17-0.20 (bevy_camera::visibility::range::VisibilityRange); checked with Bevy 0.19.1.\n";
    s += "// Entity keys are Entity::to_bits() labels, (1 << 32) | (k + 1): valid from Bevy 0.16 on.\n";
    s += "// Loading it needs Range<f32> registered with ReflectSerialize/ReflectDeserialize.\n";
    s += "(\n  resources: {},\n  entities: {\n";
    for (k, ((start, end), level)) in rs.iter().zip(&plan.levels).enumerate() {
        s += &format!(
            "    // {name} LOD {} ({} triangles)\n    {}: (\n      components: {{\n        \"bevy_camera::visibility::range::VisibilityRange\": (\n          start_margin: (start: {}, end: {}),\n          end_margin: (start: {}, end: {}),\n          use_aabb: true,\n        ),\n      }},\n    ),\n",
            level.lod,
            level.triangles,
            entity_key(k),
            ron(start[0]),
            ron(start[1]),
            ron(end[0]),
            ron(end[1])
        );
    }
    s += "  },\n)\n";
    let json: Vec<serde_json::Value> = rs
        .iter()
        .zip(&plan.levels)
        .map(|((start, end), l)| {
            // JSON has no infinity: an open end is null.
            serde_json::json!({
                "lod": l.lod,
                "triangles": l.triangles,
                "start_margin": [jnum(start[0]), jnum(start[1])],
                "end_margin": [jnum(end[0]), jnum(end[1])],
                "use_aabb": true,
            })
        })
        .collect();
    let json = serde_json::json!({ "object": name, "radius": jnum(r), "levels": json });
    Ok(vec![
        Output::main(s),
        Output {
            suffix: ".json",
            bytes: (serde_json::to_string_pretty(&json).unwrap_or_default() + "\n").into_bytes(),
        },
    ])
}
