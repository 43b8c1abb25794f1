# facetlod export of facetlod-demo: switch distances for L = 100.0 cd/m², observer 0.5 m (table axis), threshold 0.25, hysteresis margin 0.0
# target camera: vertical FOV 60.0°, viewport height 1080.0 px, bounding radius 1.4142135
# LOD screen sizes for the static mesh of facetlod-demo: run in the Unreal Editor (Python Editor
# Script Plugin), e.g. `py demo_set_lods.py /Game/Path/To/Mesh`. Its LODs 0..4 must be the
# exported levels in order:
#   UE LOD 0 = facetlod LOD 0 (1024 triangles)
#   UE LOD 1 = facetlod LOD 1 (256 triangles)
#   UE LOD 2 = facetlod LOD 2 (192 triangles)
#   UE LOD 3 = facetlod LOD 3 (160 triangles)
#   UE LOD 4 = facetlod LOD 4 (128 triangles)
# The sizes assume UE's bounds radius equals the table's bounding radius (scale each size
# by R_ue / R otherwise) and r.StaticMeshLODDistanceScale 1.
import sys

import unreal

SCREEN_SIZES = [1.0, 0.06629293, 0.03195503, 0.027191317, 0.013882861]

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
