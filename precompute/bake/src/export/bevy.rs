//! Bevy: a `VisibilityRange { start_margin, end_margin, use_aabb }` per LOD entity (Bevy ≥ 0.14),
//! as a `.scn.ron` fragment and as JSON. Bevy draws an entity fully between `start_margin.end`
//! and `end_margin.start` and cross-fades it (dithered) inside the margins; a switch that the
//! runtime makes at `D` (coming closer) and `D_h` (moving away) becomes the cross-fade band
//! `R·D .. R·D_h`, where the coarser LOD is already acceptable. `use_aabb: true` (Bevy ≥ 0.15)
//! measures the distance to the mesh's AABB centre, the table's bounding-sphere centre. The
//! component's path is `bevy_render::view::visibility::range::VisibilityRange` up to Bevy 0.16
//! (`bevy_camera::visibility::range::…` from 0.17), and a scene file can hold it only once the app
//! registers serialisation for `Range<f32>`; the JSON serves code that builds the components.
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
    for line in provenance(plan, name) {
        s += &format!("// {line}\n");
    }
    s += "// One entity per LOD level (add its Mesh3d and Transform); distances in world units.\n";
    s += "// Bevy >= 0.15 (use_aabb); from 0.17 the path is bevy_camera::visibility::range::VisibilityRange.\n";
    s += "// Loading it needs Range<f32> registered with ReflectSerialize/ReflectDeserialize.\n";
    s += "(\n  resources: {},\n  entities: {\n";
    for (k, ((start, end), level)) in rs.iter().zip(&plan.levels).enumerate() {
        s += &format!(
            "    // {name} LOD {} ({} triangles)\n    {k}: (\n      components: {{\n        \"bevy_render::view::visibility::range::VisibilityRange\": (\n          start_margin: (start: {}, end: {}),\n          end_margin: (start: {}, end: {}),\n          use_aabb: true,\n        ),\n      }},\n    ),\n",
            level.lod,
            level.triangles,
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
