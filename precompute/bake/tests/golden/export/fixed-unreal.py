# facetlod export of fixed: switch distances for L = 100.0 cd/m², observer 0.5 m (table axis), threshold 0.25, hysteresis margin 0.05
# target camera: vertical FOV 70.0°, viewport height 1440.0 px, bounding radius 1.5
# Unreal's LOD screen size has no hysteresis that keeps exactly one LOD drawn: each LOD switches at threshold 0.25 both ways (the margin is not used)
# LOD screen sizes for the static mesh of fixed: run in the Unreal Editor (Python Editor
# Script Plugin), e.g. `py fixed_set_lods.py /Game/Path/To/Mesh`. Its LODs 0..3 must be the
# exported levels in order:
#   UE LOD 0 = facetlod LOD 0 (256 triangles)
#   UE LOD 1 = facetlod LOD 1 (96 triangles)
#   UE LOD 2 = facetlod LOD 2 (48 triangles)
#   UE LOD 3 = facetlod LOD 3 (32 triangles)
# The sizes assume UE's bounds radius equals the table's bounding radius (scale each size
# by R_ue / R otherwise) and r.StaticMeshLODDistanceScale 1.
import sys

import unreal

SCREEN_SIZES = [1.0, 0.17401801, 0.09555658, 0.056799583]

def apply(asset_path, screen_sizes=SCREEN_SIZES):
    mesh = unreal.EditorAssetLibrary.load_asset(asset_path)
    if not isinstance(mesh, unreal.StaticMesh):
        raise ValueError(f"{asset_path} is not a static mesh")
    subsystem = unreal.get_editor_subsystem(unreal.StaticMeshEditorSubsystem)
    if mesh.get_num_lods() != len(screen_sizes):
        raise ValueError(
            f"{asset_path} has {mesh.get_num_lods()} LODs, facetlod exported {len(screen_sizes)}"
        )
    # Also turns UE's automatic screen sizes off (bAutoComputeLODScreenSize).
    if not subsystem.set_lod_screen_sizes(mesh, screen_sizes):
        raise RuntimeError(f"set_lod_screen_sizes failed for {asset_path}")
    unreal.EditorAssetLibrary.save_loaded_asset(mesh)


if __name__ == "__main__":
    apply(sys.argv[1])
