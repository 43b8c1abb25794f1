//! Godot 4: `visibility_range_begin/end` (world units) with `_margin`s per LOD node, fade mode
//! disabled, so that the margins act as hysteresis. A node changes visibility when the camera's
//! distance passes `begin ± begin_margin` (or `end ± end_margin`); a switch that the runtime
//! makes at `D` (coming closer) and `D_h` (moving away) is the threshold `R·(D + D_h)/2` with
//! margin `R·(D_h − D)/2`. Sources: `docs/export.md`.

use super::{num, provenance, ExportError, Format, SwitchPlan};

/// Godot's threshold and margin (world units) for a switch at `begin` coming closer and
/// `begin_hysteresis` moving away (bounding radii), for bounding radius `radius`.
pub fn threshold_and_margin(begin: f32, begin_hysteresis: f32, radius: f32) -> (f32, f32) {
    (
        radius * 0.5 * (begin + begin_hysteresis),
        radius * 0.5 * (begin_hysteresis - begin),
    )
}

/// The distances (world units) where a threshold with a margin switches: `(coming closer,
/// moving away)` = `(threshold − margin, threshold + margin)`.
pub fn switch_points(threshold: f32, margin: f32) -> (f32, f32) {
    (threshold - margin, threshold + margin)
}

/// The `.tscn` fragment: one `MeshInstance3D` per level.
pub fn write(plan: &SwitchPlan, name: &str) -> Result<String, ExportError> {
    let r = plan.radius(Format::Godot)?;
    let mut s = String::new();
    for line in provenance(plan, name) {
        s += &format!("; {line}\n");
    }
    s += "; Visibility ranges for the LOD nodes (distances from the camera to each node's AABB\n";
    s += "; centre, world units); assign each node its LOD mesh. Fade mode disabled: the margins\n";
    s += "; are hysteresis.\n";
    for (k, level) in plan.levels.iter().enumerate() {
        s += &format!(
            "\n[node name=\"{name}_LOD{k}\" type=\"MeshInstance3D\" parent=\".\"]\n; facetlod LOD {} ({} triangles)\n",
            level.lod, level.triangles
        );
        if k > 0 {
            let (t, m) = threshold_and_margin(level.begin, level.begin_hysteresis, r);
            s += &format!(
                "visibility_range_begin = {}\nvisibility_range_begin_margin = {}\n",
                num(t),
                num(m)
            );
        }
        if let Some(next) = plan.levels.get(k + 1) {
            let (t, m) = threshold_and_margin(next.begin, next.begin_hysteresis, r);
            s += &format!(
                "visibility_range_end = {}\nvisibility_range_end_margin = {}\n",
                num(t),
                num(m)
            );
        }
        s += "visibility_range_fade_mode = 0\n";
    }
    Ok(s)
}
