#!/bin/sh
# The colorization's cross-over protocol (Liu et al. 2017; issue 23 item 8b): photos of one
# shape onto meshes of another, the camera estimated. Usage, from the repository root after
# building `retex`:  sh tests/data/colorize/crossover.sh OUT_DIR
# then  python3 tests/data/colorize/crossover_figure.py OUT_DIR docs/images
set -e
out=${1:-out/crossover}
D=../shared/data
R=./build/apps/retex/retex
S=tests/data/transfer_scenes
M=$D/meshes/morse_furniture
run() { name=$1; shift; $R colorize --quiet --view-size 384 --seed 1 "$@" -o "$out/$name" > "$out/$name.log" 2>&1 || echo "failed: $name"; }
mkdir -p "$out"
run pello_on_stefan    --image $D/transfer_scenes/pello/photo.png --shape $M/IKEA_chair_STEFAN.obj --up +z
run pello_on_rolling   --image $D/transfer_scenes/pello/photo.png --shape $M/Rolling_Chair.obj --up +z
run red_chair_on_pello --image $D/transfer_scenes/red_chair/photo.png --shape $M/IKEA_chair_PELLO.obj --up +z
run torsby_on_lack     --image $S/torsby_brick/photo.png --shape $M/IKEA_low_table_LACK_1.obj --up +z
run coffee_on_cup      --image $D/photos/skimage_coffee.png --mask tests/data/colorize/coffee_mask.png --shape $D/meshes/morse_cups/Cup_Blue.obj --up +y
run coffee_on_mug      --image $D/photos/skimage_coffee.png --mask tests/data/colorize/coffee_mask.png --shape $D/meshes/mujoco_mug/mug.obj --up +y
