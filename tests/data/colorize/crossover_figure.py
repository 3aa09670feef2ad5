#!/usr/bin/env python3
# Composes the cross-over runs of crossover.sh into small JPEGs: per run, the photo | the
# colorized mesh from the estimated camera | from a novel view, 180 px high.
# Usage: python3 crossover_figure.py OUT_DIR IMAGES_DIR
import os
import sys
import cv2
import numpy as np

out, images = sys.argv[1], sys.argv[2]
D = "../shared/data"
photos = {
    "pello_on_stefan": D + "/transfer_scenes/pello/photo.png",
    "pello_on_rolling": D + "/transfer_scenes/pello/photo.png",
    "red_chair_on_pello": D + "/transfer_scenes/red_chair/photo.png",
    "torsby_on_lack": "tests/data/transfer_scenes/torsby_brick/photo.png",
    "coffee_on_cup": D + "/photos/skimage_coffee.png",
    "coffee_on_mug": D + "/photos/skimage_coffee.png",
}


def load(path, h=180):
    im = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if im is None:
        return None
    if im.ndim == 3 and im.shape[2] == 4:  # alpha over white
        a = im[:, :, 3:4].astype(np.float32) / 255
        im = (im[:, :, :3].astype(np.float32) * a + 255 * (1 - a)).astype(np.uint8)
    return cv2.resize(im, (int(im.shape[1] * h / im.shape[0]), h), interpolation=cv2.INTER_AREA)


rows = []
for name, photo in photos.items():
    tiles = [load(photo), load(os.path.join(out, name, "renders", "estimated_view.png")),
             load(os.path.join(out, name, "renders", "novel_view.png"))]
    if any(t is None for t in tiles):
        print("missing", name)
        continue
    row = np.hstack(tiles)
    cv2.imwrite(os.path.join(images, "colorize_crossover_%s.jpg" % name), row, [cv2.IMWRITE_JPEG_QUALITY, 80])
    print(name, row.shape)
