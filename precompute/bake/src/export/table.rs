//! JSON and CSV: every number of a [`SwitchPlan`] for custom pipelines — the settings, each
//! level's switch distances on the table's axis and at the target camera (and in world units with
//! a radius), the projected-size values the engines use, and the table slice (each LOD's
//! probability along the camera axis at the plan's L and d) they came from.

use super::{jnum, provenance, unity, Format, SwitchPlan};

/// The JSON document.
pub fn json(plan: &SwitchPlan, name: &str) -> String {
    let s = &plan.settings;
    let t = plan.tan_half_fov();
    let world = |d: f32| s.radius.map_or(serde_json::Value::Null, |r| jnum(r * d));
    let levels: Vec<serde_json::Value> = plan
        .levels
        .iter()
        .map(|l| {
            serde_json::json!({
                "lod": l.lod,
                "triangles": l.triangles,
                "begin_table": jnum(l.begin_table),
                "begin_hysteresis_table": jnum(l.begin_hysteresis_table),
                "begin": jnum(l.begin),
                "begin_hysteresis": jnum(l.begin_hysteresis),
                "begin_world": world(l.begin),
                "begin_hysteresis_world": world(l.begin_hysteresis),
                "relative_height": if l.begin > 0.0 { jnum(unity::relative_height(l.begin, t)) } else { jnum(1.0) },
            })
        })
        .collect();
    let omitted: Vec<serde_json::Value> = plan
        .omitted
        .iter()
        .map(|(lod, why)| serde_json::json!({ "lod": lod, "reason": why }))
        .collect();
    let probabilities: Vec<Vec<serde_json::Value>> = plan
        .probabilities
        .iter()
        .map(|row| row.iter().map(|&p| jnum(p)).collect())
        .collect();
    let mut doc = serde_json::json!({
        "object": name,
        "about": provenance(plan, name, Format::Json),
        "distances": "camera distance to the bounding-sphere centre in bounding radii: *_table on the table's axis (its reference projection), the others at the target camera; *_world times the radius",
        "monotone": plan.monotone,
        "levels": levels,
        "omitted": omitted,
        "table_slice": {
            "camera_table": plan.table_axis.iter().map(|&d| jnum(d)).collect::<Vec<_>>(),
            "camera": plan.camera_axis.iter().map(|&d| jnum(d)).collect::<Vec<_>>(),
            "triangles": plan.triangles,
            "probability": probabilities,
        },
    });
    super::add_condition(&mut doc, plan);
    serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"
}

/// The CSV: a header and one row per level.
pub fn csv(plan: &SwitchPlan) -> String {
    let t = plan.tan_half_fov();
    let cell = |v: serde_json::Value| match v {
        serde_json::Value::Null => String::new(),
        v => v.to_string(),
    };
    let world = |d: f32| {
        plan.settings
            .radius
            .map_or(String::new(), |r| cell(jnum(r * d)))
    };
    let mut s = String::from(
        "lod,triangles,begin_table,begin_hysteresis_table,begin,begin_hysteresis,begin_world,begin_hysteresis_world,relative_height\n",
    );
    for l in &plan.levels {
        let h = if l.begin > 0.0 {
            unity::relative_height(l.begin, t)
        } else {
            1.0
        };
        s += &format!(
            "{},{},{},{},{},{},{},{},{}\n",
            l.lod,
            l.triangles,
            cell(jnum(l.begin_table)),
            cell(jnum(l.begin_hysteresis_table)),
            cell(jnum(l.begin)),
            cell(jnum(l.begin_hysteresis)),
            world(l.begin),
            world(l.begin_hysteresis),
            cell(jnum(h)),
        );
    }
    s
}
