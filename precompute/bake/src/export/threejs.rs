//! three.js `LOD`: `lod.addLevel(object, distance, hysteresis)` per level, as JSON. three.js shows
//! level `i` once the camera distance (to the `LOD` object's position, divided by `camera.zoom`)
//! reaches `distance_i`, and while a level is shown its threshold is lowered to
//! `distance_i · (1 − hysteresis_i)`; a switch that the runtime makes at `D` (coming closer) and
//! `D_h` (moving away) is `distance = R·D_h`, `hysteresis = 1 − D/D_h`. A level whose band is
//! hidden uses `distance` itself, so a band reaching the next level's switch would make three.js
//! skip a level coming back: the plan ends each band halfway to the next switch ([`super::Clip`]).
//! Sources: `docs/export.md`; checked with three.js itself in `tests/engines/threejs.mjs`.

use super::{jnum, provenance, ExportError, Format, SwitchPlan};

/// three.js's `(distance, hysteresis)` for a switch at `begin` coming closer and
/// `begin_hysteresis` moving away (bounding radii), bounding radius `radius`.
pub fn level(begin: f32, begin_hysteresis: f32, radius: f32) -> (f32, f32) {
    if begin_hysteresis > 0.0 {
        (radius * begin_hysteresis, 1.0 - begin / begin_hysteresis)
    } else {
        (0.0, 0.0)
    }
}

/// The distances where three.js switches a level: `(coming closer, moving away)`.
pub fn switch_points(distance: f32, hysteresis: f32) -> (f32, f32) {
    (distance - distance * hysteresis, distance)
}

/// The JSON: levels in `addLevel` order.
pub fn write(plan: &SwitchPlan, name: &str) -> Result<String, ExportError> {
    let r = plan.radius(Format::Threejs)?;
    let levels: Vec<serde_json::Value> = plan
        .levels
        .iter()
        .map(|l| {
            let (distance, hysteresis) = level(l.begin, l.begin_hysteresis, r);
            serde_json::json!({
                "lod": l.lod,
                "triangles": l.triangles,
                "distance": jnum(distance),
                "hysteresis": jnum(hysteresis),
            })
        })
        .collect();
    let json = serde_json::json!({
        "object": name,
        "about": provenance(plan, name, Format::Threejs),
        "usage": "for (const l of levels) lod.addLevel(meshes[l.lod], l.distance, l.hysteresis)",
        "radius": jnum(r),
        "center": plan.settings.center.iter().map(|&c| jnum(c)).collect::<Vec<_>>(),
        "placement": "put the LOD object at `center` (the bounding-sphere centre, model coordinates): three.js measures to the LOD object's position",
        "levels": levels,
    });
    Ok(serde_json::to_string_pretty(&json).unwrap_or_default() + "\n")
}
