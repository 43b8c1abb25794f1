//! Godot 4: a scene (`.tscn`) with a `Node3D` root and one `MeshInstance3D` per LOD carrying
//! `visibility_range_begin/end` in world units, margins 0 and fade disabled.
//!
//! Godot's margins are per-node hysteresis (`renderer_scene_cull.cpp`,
//! `_visibility_range_check`): a visible node hides outside `[begin − margin, end + margin]`, a
//! hidden one shows only inside `[begin + margin, end − margin]`. Two adjacent nodes with margins
//! therefore both stay hidden when the camera starts (or jumps) inside the band, so this export
//! uses no margins: each LOD switches at the runtime's τ distance both ways, level `k` ending at
//! the `f32` just below level `k + 1`'s begin, so that at every distance exactly one node passes
//! Godot's `dist > end` / `dist < begin` tests. Sources: `docs/export.md`.

use super::{num, provenance, ExportError, Format, SwitchPlan};

/// The `(begin, end)` of each level in world units for bounding radius `radius`: 0 disables a
/// bound (Godot's convention), level `k`'s end is the `f32` below level `k + 1`'s begin.
pub fn ranges(plan: &SwitchPlan, radius: f32) -> Vec<(f32, f32)> {
    let begin = |k: usize| plan.levels.get(k).map(|l| radius * l.begin);
    (0..plan.levels.len())
        .map(|k| {
            let b = if k == 0 { 0.0 } else { begin(k).unwrap_or(0.0) };
            (b, begin(k + 1).map_or(0.0, f32::next_down))
        })
        .collect()
}

/// A node name Godot accepts: the object's name without `.:@/"%`, never empty.
fn node_name(name: &str) -> String {
    let n: String = name
        .chars()
        .map(|c| if ".:@/\"%".contains(c) { '_' } else { c })
        .collect();
    if n.is_empty() {
        "LOD".into()
    } else {
        n
    }
}

/// The `.tscn` scene: a `Node3D` root named after the object, one `MeshInstance3D` per level.
pub fn write(plan: &SwitchPlan, name: &str) -> Result<String, ExportError> {
    let r = plan.radius(Format::Godot)?;
    let root = node_name(name);
    let mut s = String::from("[gd_scene format=3]\n\n");
    for line in provenance(plan, name, Format::Godot) {
        s += &format!("; {line}\n");
    }
    s += "; Visibility ranges for the LOD nodes (distances from the camera to each node's AABB\n";
    s += "; centre, world units; keep the LOD meshes centred like LOD 0). Assign each node its\n";
    s += "; LOD mesh. Margins 0, fade disabled: exactly one node is drawn at every distance.\n";
    s += &format!("\n[node name=\"{root}\" type=\"Node3D\"]\n");
    for (k, ((begin, end), level)) in ranges(plan, r).iter().zip(&plan.levels).enumerate() {
        s += &format!(
            "\n[node name=\"{root}_LOD{k}\" type=\"MeshInstance3D\" parent=\".\"]\n; facetlod LOD {} ({} triangles)\n",
            level.lod, level.triangles
        );
        if *begin > 0.0 {
            s += &format!("visibility_range_begin = {}\n", num(*begin));
        }
        if *end > 0.0 {
            s += &format!("visibility_range_end = {}\n", num(*end));
        }
        s += "visibility_range_fade_mode = 0\n";
    }
    Ok(s)
}
