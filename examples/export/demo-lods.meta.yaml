# facetlod export of facetlod-demo: switch distances for L = 100.0 cd/m², observer 0.5 m (table axis), threshold 0.25, hysteresis margin 0.0
# target camera: vertical FOV 60.0°, viewport height 1080.0 px, bounding radius 1.4142135
# Model importer settings (the model's .meta file): under `ModelImporter:` → `meshes:`,
# for meshes named *_LOD0 … *_LODn, one entry per level in this order:
#   facetlod-demo_LOD0 ← facetlod LOD 0
#   facetlod-demo_LOD1 ← facetlod LOD 1
#   facetlod-demo_LOD2 ← facetlod LOD 2
#   facetlod-demo_LOD3 ← facetlod LOD 3
#   facetlod-demo_LOD4 ← facetlod LOD 4
meshes:
  lODScreenPercentages:
  - 0.06629293
  - 0.03195503
  - 0.027191317
  - 0.013882861
  - 0.0
