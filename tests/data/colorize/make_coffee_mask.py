#!/usr/bin/env python3
# The cup's mask in ../shared/data/photos/skimage_coffee.png (600x400, python3-skimage's
# "coffee", BSD-3) for the colorization's cross-over figure (docs/colorize.md, issue 23 item
# 8b): drawn by hand as the rim's ellipse, the body's polygon and the handle's ellipse (GrabCut
# from a box took only the white rim and the coffee: the red body matches the saucer).
# Usage: python3 make_coffee_mask.py  (writes coffee_mask.png next to this file)
import os
import cv2
import numpy as np

m = np.zeros((400, 600), np.uint8)
cv2.ellipse(m, (290, 112), (118, 94), 0, 0, 360, 255, -1)
body = np.array([(174, 115), (408, 115), (400, 180), (380, 235), (350, 265), (300, 282), (255, 280), (222, 262),
                 (195, 225), (180, 180)], np.int32)
cv2.fillPoly(m, [body], 255)
cv2.ellipse(m, (228, 268), (30, 38), 0, 0, 360, 255, -1)
cv2.imwrite(os.path.join(os.path.dirname(os.path.abspath(__file__)), "coffee_mask.png"), m)
