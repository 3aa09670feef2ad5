#!/usr/bin/env bash
# Renders the second object-insertion ground truth (issue 26, item 4; a tuning scene like
# ../insert_gt) with tools/render_insert_gt.py under Debian 12's `blender` (3.4, Cycles on the
# CPU, about a minute here). Run once; the results are committed, so neither CI nor the tests
# need Blender.
#   tests/data/insert_gt2/make.sh [DATA_DIR]   (default ../shared/data)
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../../.." && pwd)"
DATA="$(cd "${1:-$ROOT/../shared/data}" && pwd)"
cp "$DATA/meshes/morse_furniture/IKEA_table_TORSBY.obj" "$HERE/mesh.obj"
blender -b -P "$ROOT/tools/render_insert_gt.py" -- "$HERE/mesh.obj" "$HERE" \
  DarkWoodMat="$DATA/textures/gimp_parque1.png:400" \
  --az 30 --el 35 --dist 2.7 --size 256 --samples 48 \
  --lights "-2.2,-2.0,2.8:650;2.5,0.5,1.2:150" --world 0.1 \
  --at w:0.15,-0.1,0.75 --box 0.1,0.08,0.07 --rotate -15 --box-color 0.15,0.35,0.6 >"$HERE/.render.log" 2>&1 || { tail -20 "$HERE/.render.log"; exit 1; }
rm -f "$HERE/.render.log"
