#!/usr/bin/env bash
# Renders the ground-truth transfer scenes of this folder (issue 17, item 1) with
# ../shared/tools/render_gt.py under Debian 12's `blender` (3.4, Cycles on the CPU, ~15 s a
# scene here). Run once; the results are committed, so neither CI nor the tests need Blender.
#   tests/data/transfer_scenes/make_scenes.sh [DATA_DIR]   (default ../shared/data; ONLY=name renders one)
# Each scene: photo.png (RGBA), shading.exr (true linear shading, white albedo 0.8),
# camera.json, scene.json (+ "proxy", "holdout" and, for a proxy of another mesh,
# "proxy_parts": proxy part -> true part), proxy.obj. shading.png is dropped (8-bit, clipped).
# The two scenes named holdout_* are kept out of every tuning decision (docs/transfer.md).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../../.." && pwd)"
DATA="$(cd "${1:-$ROOT/../shared/data}" && pwd)"
TOOL="$DATA/../tools/render_gt.py"
M="$DATA/meshes/morse_furniture"; H="$DATA/meshes/minetest_homedecor"; T="$DATA/textures"

# scene NAME MESH "PROXY_MODE PROXY_ARG" HOLDOUT "AZ EL DIST" PART=TEX:TPU ...
scene() {
  local name="$1" mesh="$2" proxy="$3" holdout="$4" view="$5"; shift 5
  local out="$HERE/$name" az el dist
  [ -z "${ONLY:-}" ] || [ "$ONLY" = "$name" ] || return 0
  read -r az el dist <<<"$view"
  mkdir -p "$out"
  blender -b -P "$TOOL" -- "$mesh" "$out" "$@" --az "$az" --el "$el" --dist "$dist" --size 512 --samples 48 \
    >"$out/.render.log" 2>&1 || { tail -20 "$out/.render.log"; exit 1; }
  rm -f "$out/shading.png" "$out/.render.log"
  local mode arg
  read -r mode arg <<<"$proxy"
  if [ "$mode" = --fit ]; then  # another member of the class, mapped onto this mesh's bounding box
    python3 "$HERE/make_proxy.py" "$arg" "$out/proxy.obj" --fit "$mesh"
  else
    python3 "$HERE/make_proxy.py" "$mesh" "$out/proxy.obj" --scale "$arg"
  fi
  python3 - "$out/scene.json" "$proxy" "$holdout" <<'PY'
import json, sys, os
path, proxy, holdout = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
j = json.load(open(path))
mode, arg = proxy.split(" ", 1)
if mode == "--scale":
    j["proxy"] = {"mesh": j["mesh"], "scale": [float(t) for t in arg.split(",")]}
else:  # another mesh of the class: its parts and the true part each stands for
    j["proxy"] = {"mesh": os.path.basename(arg), "fit_onto_bounding_box_of": j["mesh"]}
    j["proxy_parts"] = {"LightGrayMat": "RedFabricMat", "ShinyWoodMat": "ChromeMat"}
j["holdout"] = holdout
json.dump(j, open(path, "w"), indent=1)
PY
  echo "[scenes] $name"
}

scene stefan_parquet "$M/IKEA_chair_STEFAN.obj" "--scale 0.95,1.06,1.03" 0 "35 15 2.4" \
  DarkWoodMat="$T/gimp_parque1.png:400"
scene torsby_brick "$M/IKEA_table_TORSBY.obj" "--scale 1.07,0.96,0.97" 0 "25 35 3.6" \
  DarkWoodMat="$T/skimage_brick.png:900" ChromeMat="$T/qt3d_walnut_512.png:600"
scene rolling_java "$M/Rolling_Chair.obj" "--scale 0.96,0.93,1.05" 0 "-30 25 2.0" \
  PurpleFabricMat="$T/gimp_java.png:500" GreyPlasticMat="$T/gimp_leather.png:500"
scene stool_woods "$M/Stool.obj" "--scale 1.04,1.08,0.95" 0 "20 40 2.0" \
  DarkerGrayPlasticMat="$T/gimp_wood1.png:400" OpaqueMetalMat="$T/qt3d_walnut_512.png:900"
scene lack_diamond "$M/IKEA_low_table_LACK_1.obj" "--scale 1.05,0.97,1.09" 0 "30 45 1.7" \
  DarkWoodMat="$T/qt3d_ceramic_diamond_512.png:700"
scene desk_granite "$M/Desk_1.obj" "--scale 0.97,1.04,1.06" 0 "-40 30 4.0" \
  ShinyGreyMat="$T/gimp_granite1.png:300" DarkGrayMetalMat="$T/skimage_gravel.png:700" \
  LightPlasticMat="$T/gimp_marble1.png:300"
scene red_chair_as_pello "$M/Red_Chair.obj" "--fit $M/IKEA_chair_PELLO.obj" 0 "-50 12 1.8" \
  RedFabricMat="$T/gimp_stone33.png:500"
scene kitchen_walnut "$H/homedecor_kitchen_chair.obj" "--scale 0.94,1.03,1.07" 0 "45 20 2.8" \
  1="$T/qt3d_walnut_512.png:500" 2="$T/gimp_burlap.png:400"
scene holdout_stefan_brick "$M/IKEA_chair_STEFAN.obj" "--scale 1.06,0.97,0.95" 1 "-60 28 2.4" \
  DarkWoodMat="$T/gimp_brick.png:500"
scene holdout_torsby_diamond "$M/IKEA_table_TORSBY.obj" "--scale 0.96,1.05,1.04" 1 "40 20 3.0" \
  DarkWoodMat="$T/qt3d_ceramic_diamond_512.png:600" ChromeMat="$T/gimp_rock.png:400"
