#!/usr/bin/env bash
# Renders the object-insertion ground truth of this folder (issue 26, item 4) with
# tools/render_insert_gt.py (../shared/tools/render_gt.py extended to place a box) under Debian
# 12's `blender` (3.4, Cycles on the CPU, about a minute here). Run once; the results are
# committed, so neither CI nor the tests need Blender.
#   tests/data/insert_gt/make.sh [DATA_DIR]   (default ../shared/data)
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../../.." && pwd)"
DATA="$(cd "${1:-$ROOT/../shared/data}" && pwd)"
cp "$DATA/meshes/morse_furniture/IKEA_low_table_LACK_1.obj" "$HERE/mesh.obj"
blender -b -P "$ROOT/tools/render_insert_gt.py" -- "$HERE/mesh.obj" "$HERE" \
  DarkWoodMat="$DATA/textures/qt3d_ceramic_diamond_512.png:700" \
  --az -40 --el 40 --dist 1.7 --size 256 --samples 48 \
  --at w:0.03,0.04,0.45 --box 0.06,0.05,0.06 --rotate 25 >"$HERE/.render.log" 2>&1 || { tail -20 "$HERE/.render.log"; exit 1; }
rm -f "$HERE/.render.log"
