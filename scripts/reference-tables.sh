#!/usr/bin/env bash
# Bakes the tables a redesign must leave byte-identical (docs/architecture.md, "Redesigns"):
#   scripts/reference-tables.sh OUT_DIR [FACETLOD_BINARY]
# then `cmp` each OUT_DIR/*.facetlod against a baseline baked before the change, e.g.
#   for t in before/*.facetlod; do cmp "$t" "after/$(basename "$t")"; done
set -euo pipefail
out=${1:?usage: reference-tables.sh OUT_DIR [FACETLOD_BINARY]}
bin=${2:-target/release/facetlod}
models=${FACETLOD_MODELS:-../shared/models}
mkdir -p "$out"
b() { "$bin" bake -q --jobs 2 --force "$@"; }
# SPEC's default grid: the demo and the bunny with its four shared LODs.
b -o "$out/demo-default.facetlod"
b "$models/stanford-bunny.glb" -l "$models/stanford-bunny-0.5.glb" -l "$models/stanford-bunny-0.25.glb" \
  -l "$models/stanford-bunny-0.1.glb" -l "$models/stanford-bunny-0.03.glb" -o "$out/bunny-default.facetlod"
# Previews: texture masking (one channel and the bank), per-view values, other aggregators and
# shading, a generated chain (the perceptual LOD search) and meshopt ratios.
b --preset preview --masking --per-view -o "$out/demo-preview-masking.facetlod"
b --preset preview --masking --masking-channels -o "$out/demo-preview-channels.facetlod"
b "$models/spot.glb" -l "$models/spot-0.25.glb" -l "$models/spot-0.03.glb" --preset preview --masking --per-view \
  -o "$out/spot-preview-masking.facetlod"
b "$models/fandisk.glb" -l "$models/fandisk-0.1.glb" --preset preview --shading flat --aggregator mean \
  --view-aggregate max -o "$out/fandisk-preview-flat.facetlod"
b "$models/suzanne.glb" --preset preview -o "$out/suzanne-preview-generated.facetlod"
b "$models/teapot.glb" --generate-lods 0.5,0.1 --preset preview --shading gouraud -o "$out/teapot-preview-ratios.facetlod"
ls -l "$out"
