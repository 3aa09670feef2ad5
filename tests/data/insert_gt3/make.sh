#!/usr/bin/env bash
# Renders the third object-insertion ground truth (issue 26, item 4; HELD OUT: no choice of
# the insertion was made on it, its figures are reported apart) with tools/render_insert_gt.py
# under Debian 12's `blender` (3.4, Cycles on the CPU, about a minute here). Run once; the
# results are committed, so neither CI nor the tests need Blender.
#   tests/data/insert_gt3/make.sh [DATA_DIR]   (default ../shared/data)
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../../.." && pwd)"
DATA="$(cd "${1:-$ROOT/../shared/data}" && pwd)"
cp "$DATA/meshes/morse_furniture/IKEA_chair_STEFAN.obj" "$HERE/mesh.obj"
blender -b -P "$ROOT/tools/render_insert_gt.py" -- "$HERE/mesh.obj" "$HERE" \
  DarkWoodMat="$DATA/textures/blender_archimesh_fabric_diffuse.png:900" \
  --az -30 --el 40 --dist 1.8 --size 256 --samples 48 \
  --lights "1.0,-3.0,3.0:800;-2.5,1.5,2.0:250" --world 0.2 \
  --at w:0.0,-0.06,0.45 --box 0.07,0.06,0.05 --rotate 20 --box-color 0.5,0.45,0.15 >"$HERE/.render.log" 2>&1 || { tail -20 "$HERE/.render.log"; exit 1; }
rm -f "$HERE/.render.log"
