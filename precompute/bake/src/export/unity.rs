//! Unity `LODGroup`: `screenRelativeTransitionHeight` per LOD (prefab YAML, class 205) and the
//! model importer's `lODScreenPercentages` for meshes named `*_LOD0 … *_LODn`.
//!
//! Unity keeps LOD `i` while the object's screen-relative height
//! `size · lodBias / (2 · dist · tan(fov/2))` is at least LOD `i`'s transition height (`dist` from
//! the camera to the group's reference point, `size` its world size). With `m_Size = 2R` and the
//! reference point at the bounding sphere's centre, a switch at camera distance `D` (bounding
//! radii) is the height `1 / (D · tan(fov/2))`: `√3 / D` at a 60° FOV. Sources: `docs/export.md`.

use super::{num, provenance, Format, Output, SwitchPlan};

/// Screen-relative height of a bounding sphere (with `m_Size = 2R`) at camera distance `d`
/// (bounding radii), for lodBias 1.
pub fn relative_height(d: f32, tan_half_fov: f32) -> f32 {
    1.0 / (d * tan_half_fov)
}

/// The camera distance (bounding radii) where a transition height `h` is crossed: the inverse of
/// [`relative_height`].
pub fn distance_at_height(h: f32, tan_half_fov: f32) -> f32 {
    1.0 / (h * tan_half_fov)
}

/// Each level's transition height: the height where the next level begins; 0 for the last (never
/// culled).
pub fn transition_heights(plan: &SwitchPlan) -> Vec<f32> {
    let t = plan.tan_half_fov();
    (0..plan.levels.len())
        .map(|k| {
            plan.levels
                .get(k + 1)
                .map_or(0.0, |next| relative_height(next.begin, t))
        })
        .collect()
}

/// The prefab `LODGroup` document and the importer fragment (suffix `.meta.yaml`).
pub fn write(plan: &SwitchPlan, name: &str) -> Vec<Output> {
    let heights = transition_heights(plan);
    let size = plan.settings.radius.map_or(2.0, |r| 2.0 * r);
    let [cx, cy, cz] = plan.settings.center;
    let mut y = String::from("%YAML 1.1\n%TAG !u! tag:unity3d.com,2011:\n--- !u!205 &2050000001\n");
    for line in provenance(plan, name, Format::Unity) {
        y += &format!("# {line}\n");
    }
    y += "# Paste into the prefab of the object (its LOD renderers assigned in the editor). m_Size is\n";
    y += "# the bounding diameter in the group's local units; QualitySettings.lodBias 1.\n";
    y += "LODGroup:\n  m_ObjectHideFlags: 0\n  m_CorrespondingSourceObject: {fileID: 0}\n";
    y += "  m_PrefabInstance: {fileID: 0}\n  m_PrefabAsset: {fileID: 0}\n  m_GameObject: {fileID: 0}\n";
    y += "  serializedVersion: 2\n";
    y += &format!(
        "  m_LocalReferencePoint: {{x: {}, y: {}, z: {}}}\n  m_Size: {}\n",
        num(cx),
        num(cy),
        num(cz),
        num(size)
    );
    y += "  m_FadeMode: 0\n  m_AnimateCrossFading: 0\n  m_LastLODIsBillboard: 0\n  m_LODs:\n";
    for (level, h) in plan.levels.iter().zip(&heights) {
        y += &format!(
            "  - screenRelativeHeight: {}\n    fadeTransitionWidth: 0\n    renderers: []  # {name} LOD {} ({} triangles)\n",
            num(*h),
            level.lod,
            level.triangles
        );
    }
    y += "  m_Enabled: 1\n";
    let mut m = String::new();
    for line in provenance(plan, name, Format::Unity) {
        m += &format!("# {line}\n");
    }
    m +=
        "# Model importer settings (the model's .meta file): under `ModelImporter:` → `meshes:`,\n";
    m += "# for meshes named *_LOD0 … *_LODn, one entry per level in this order:\n";
    for (level, _) in plan.levels.iter().zip(&heights) {
        m += &format!(
            "#   {name}_LOD{} ← facetlod LOD {}\n",
            plan_index(plan, level.lod),
            level.lod
        );
    }
    m += "meshes:\n  lODScreenPercentages:\n";
    for h in &heights {
        m += &format!("  - {}\n", num(*h));
    }
    vec![
        Output::main(y),
        Output {
            suffix: ".meta.yaml",
            bytes: m.into_bytes(),
        },
    ]
}

/// The position of table LOD `lod` among the exported levels.
fn plan_index(plan: &SwitchPlan, lod: usize) -> usize {
    plan.levels.iter().position(|l| l.lod == lod).unwrap_or(lod)
}
