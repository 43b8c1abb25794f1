//! Unreal Engine: static-mesh LOD screen sizes. UE's screen size is the projected bounding-sphere
//! diameter over the screen height, `2 · (½ · P[1][1]) · R_ue / dist = R_ue / (dist ·
//! tan(fov_y/2))`, and it draws the coarsest LOD whose `ScreenSize` exceeds the current one; a
//! switch to LOD `k` at camera distance `D_k` (bounding radii) is `ScreenSize_k = (R_ue / R) /
//! (D_k · tan(fov_y/2))`, LOD 0 = 1.0. `.uasset` is a binary format, so the sizes are written as
//! an editor Python script (and JSON). Sources: `docs/export.md`.

use super::{jnum, num, provenance, Format, Output, SwitchPlan};

/// UE's screen size of the bounding sphere at camera distance `d` (bounding radii), for UE's
/// bounds radius equal to the table's (`ratio` = R_ue / R otherwise).
pub fn screen_size(d: f32, tan_half_fov: f32, ratio: f32) -> f32 {
    ratio / (d * tan_half_fov)
}

/// The camera distance (bounding radii) of a screen size: the inverse of [`screen_size`].
pub fn distance_at_screen_size(size: f32, tan_half_fov: f32, ratio: f32) -> f32 {
    ratio / (size * tan_half_fov)
}

/// Each level's `ScreenSize` (1.0 for LOD 0).
pub fn screen_sizes(plan: &SwitchPlan) -> Vec<f32> {
    let t = plan.tan_half_fov();
    plan.levels
        .iter()
        .map(|l| {
            if l.begin > 0.0 {
                screen_size(l.begin, t, 1.0)
            } else {
                1.0
            }
        })
        .collect()
}

/// The editor Python script and the JSON (suffix `.json`); `file` is the script's file name for
/// its usage line (default `NAME_set_lods.py`).
pub fn write(plan: &SwitchPlan, name: &str, file: Option<&str>) -> Vec<Output> {
    let sizes = screen_sizes(plan);
    let script = file.map_or_else(|| format!("{name}_set_lods.py"), str::to_owned);
    let mut py = String::new();
    for line in provenance(plan, name, Format::Unreal) {
        py += &format!("# {line}\n");
    }
    py += &format!(
        "# LOD screen sizes for the static mesh of {name}: run in the Unreal Editor (Python Editor\n\
         # Script Plugin), e.g. `py {script} /Game/Path/To/Mesh`. Its LODs 0..{} must be the\n\
         # exported levels in order:\n",
        sizes.len() - 1
    );
    for (k, l) in plan.levels.iter().enumerate() {
        py += &format!(
            "#   UE LOD {k} = facetlod LOD {} ({} triangles)\n",
            l.lod, l.triangles
        );
    }
    py += "# The sizes assume UE's bounds radius equals the table's bounding radius (scale each size\n";
    py += "# by R_ue / R otherwise) and r.StaticMeshLODDistanceScale 1.\n";
    py += "import sys\n\nimport unreal\n\n";
    py += &format!(
        "SCREEN_SIZES = [{}]\n\n",
        sizes.iter().map(|&s| num(s)).collect::<Vec<_>>().join(", ")
    );
    py += "\
def apply(asset_path, screen_sizes=SCREEN_SIZES):
    mesh = unreal.EditorAssetLibrary.load_asset(asset_path)
    if not isinstance(mesh, unreal.StaticMesh):
        raise ValueError(f\"{asset_path} is not a static mesh\")
    subsystem = unreal.get_editor_subsystem(unreal.StaticMeshEditorSubsystem)
    if mesh.get_num_lods() != len(screen_sizes):
        raise ValueError(
            f\"{asset_path} has {mesh.get_num_lods()} LODs, facetlod exported {len(screen_sizes)}\"
        )
    # Also turns UE's automatic screen sizes off (bAutoComputeLODScreenSize).
    if not subsystem.set_lod_screen_sizes(mesh, screen_sizes):
        raise RuntimeError(f\"set_lod_screen_sizes failed for {asset_path}\")
    unreal.EditorAssetLibrary.save_loaded_asset(mesh)


if __name__ == \"__main__\":
    apply(sys.argv[1])
";
    let json = serde_json::json!({
        "object": name,
        "about": provenance(plan, name, Format::Unreal),
        "screen_sizes": sizes.iter().map(|&s| jnum(s)).collect::<Vec<_>>(),
        "lods": plan.levels.iter().map(|l| l.lod).collect::<Vec<_>>(),
    });
    vec![
        Output::main(py),
        Output {
            suffix: ".json",
            bytes: (serde_json::to_string_pretty(&json).unwrap_or_default() + "\n").into_bytes(),
        },
    ]
}
