# facetlod export of fixed: switch distances for L = 100.0 cd/m², observer 0.5 m (table axis), threshold 0.25, hysteresis margin 0.05
# target camera: vertical FOV 70.0°, viewport height 1440.0 px, bounding radius 1.5
# Unity's LODGroup has no hysteresis that keeps exactly one LOD drawn: each LOD switches at threshold 0.25 both ways (the margin is not used)
# Model importer settings (the model's .meta file): under `ModelImporter:` → `meshes:`,
# for meshes named *_LOD0 … *_LODn, one entry per level in this order:
#   fixed_LOD0 ← facetlod LOD 0
#   fixed_LOD1 ← facetlod LOD 1
#   fixed_LOD2 ← facetlod LOD 2
#   fixed_LOD3 ← facetlod LOD 3
meshes:
  lODScreenPercentages:
  - 0.17401801
  - 0.09555658
  - 0.056799583
  - 0.0
