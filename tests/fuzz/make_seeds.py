#!/usr/bin/env python3
"""Writes the mesh and camera seeds of tests/fuzz/corpus (fuzz_obj, fuzz_ply, fuzz_off,
fuzz_camera_json): python3 tests/fuzz/make_seeds.py tests/fuzz/corpus
The image and EXR seeds come from fuzz_make_seeds (make_seeds.cpp)."""
import json
import os
import struct
import sys

root = sys.argv[1]


def put(target, name, data):
    os.makedirs(os.path.join(root, target), exist_ok=True)
    with open(os.path.join(root, target, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


# ---- OBJ
put("fuzz_obj", "cube_parts.obj", """# unit cube, two groups, uvs and normals
mtllib cube.mtl
o cube
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 -1
vn 0 0 1
vn 0 -1 0
vn 1 0 0
vn 0 1 0
vn -1 0 0
g bottom top
usemtl wood
f 1/1/1 4/4/1 3/3/1 2/2/1
f 5/1/2 6/2/2 7/3/2 8/4/2
g sides
usemtl metal
f 1/1/3 2/2/3 6/3/3 5/4/3
f 2/1/4 3/2/4 7/3/4 6/4/4
f 3/1/5 4/2/5 8/3/5 7/4/5
f 4/1/6 1/2/6 5/3/6 8/4/6
""")
put("fuzz_obj", "relative_crlf.obj",
    "v 0 0 0 1\r\nv 1 0 0 1\r\nv 0 1 0 1\r\nv 1 1 0.5 0.2 0.3 0.4\r\n"
    "vn 0 0 1\r\nf -4//1 -3//1 -2//1\r\nfo -3//1 \\\r\n -1//1 -2//1\r\n")
put("fuzz_obj", "tris_uv.obj", "o plane\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "s 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
put("fuzz_obj", "nonmanifold.obj",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 2 1 5\nf 1 2 3\n")

# ---- PLY: one mesh (a tetrahedron with normals, uvs, parts, per-corner texcoords)
verts = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
norms = [(-0.57735, -0.57735, -0.57735), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
uvs = [(0, 0), (1, 0), (0, 1), (0.5, 0.5)]
faces = [((0, 2, 1), 0), ((0, 1, 3), 0), ((0, 3, 2), 1), ((1, 2, 3), 1)]


def ply_header(fmt, tex, extra=""):
    h = ["ply", "format %s 1.0" % fmt, "comment part 0 base", "comment part 1 roof top",
         "element vertex %d" % len(verts), "property float x", "property float y", "property float z",
         "property float nx", "property float ny", "property float nz", "property float u", "property float v",
         "element face %d" % len(faces), "property list uchar int vertex_indices", "property ushort part"]
    if tex:
        h.append("property list uchar float texcoord")
    h.append(extra + "end_header")
    return "\n".join(h) + "\n"


ascii = ply_header("ascii", True)
for v, n, t in zip(verts, norms, uvs):
    ascii += " ".join(str(x) for x in v + n + t) + "\n"
for f, p in faces:
    ascii += "3 %s %d 6 %s\n" % (" ".join(map(str, f)), p, " ".join("%g %g" % uvs[i] for i in f))
put("fuzz_ply", "tetra_ascii.ply", ascii)

for fmt, e in (("binary_little_endian", "<"), ("binary_big_endian", ">")):
    body = b""
    for v, n, t in zip(verts, norms, uvs):
        body += struct.pack(e + "8f", *(v + n + t))
    for f, p in faces:
        body += struct.pack(e + "B3iH", 3, *f, p)
        body += struct.pack(e + "B6f", 6, *[c for i in f for c in uvs[i]])
    put("fuzz_ply", "tetra_%s.ply" % fmt.split("_")[1], ply_header(fmt, True).encode() + body)

# Binary with other types, an extra element and a quad, no normals / uvs.
hdr = ("ply\nformat binary_little_endian 1.0\nobj_info made by make_seeds.py\nelement vertex 4\n"
       "property double x\nproperty double y\nproperty double z\nproperty uchar red\n"
       "element face 1\nproperty list uint uint vertex_index\nproperty int8 flags\n"
       "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n")
body = b"".join(struct.pack("<3dB", *v, 200) for v in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
body += struct.pack("<I4Ib", 4, 0, 1, 2, 3, -1) + struct.pack("<2i", 0, 2)
put("fuzz_ply", "quad_le_types.ply", hdr.encode() + body)

# ---- OFF
put("fuzz_off", "tetra.off", "OFF\n# a tetrahedron\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
    "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")
put("fuzz_off", "quad_color.off", "COFF\n4 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n"
    "0 1 0 9 9 9 255\n4 0 1 2 3 200 10 10\n")
put("fuzz_off", "stcn.off", "STCNOFF\r\n3 1 0\r\n0 0 0 0 0 1 1 0 0 1 0 0\r\n1 0 0 0 0 1 0 1 0 1 1 0\r\n"
    "0 1 0 0 0 1 0 0 1 1 0 1\r\n3 0 1 2\r\n")

# ---- camera JSON
pin = {"width": 512, "height": 384, "K": [[711.1, 0, 256.0], [0, 711.1, 192.0], [0, 0, 1]],
       "R": [[0.7660444431, -0.6427876097, 0], [-0.3213938048, -0.3830222216, -0.8660254038],
             [0.5566703992, 0.6634139482, -0.5]], "t": [0, 0, 4.0]}
put("fuzz_camera_json", "pinhole.json", json.dumps(pin, indent=1) + "\n")
ortho = {"width": 64, "height": 64, "K": [[32, 0.5, 32], [0, 32, 32], [0, 0, 1]],
         "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0.25, -1e-3, 10], "orthographic": True}
put("fuzz_camera_json", "orthographic.json", json.dumps(ortho) + "\n")
put("fuzz_camera_json", "extra_fields.json",
    '{"comment": "extra fields are ignored", "width": 1, "height": 16384, "orthographic": false,\n'
    ' "K": [[1e3, 0, 0.5], [0, 1e3, 0.5], [0, 0, 1.0]], "R": [[1,0,0],[0,1,0],[0,0,1]],\n'
    ' "t": [-1.5e-7, 2E+2, 3], "names": ["a", "\\u00e9", null, {"x": [1, 2.5, true]}]}\n')

# ---- COLMAP text model (fuzz_colmap): cameras.txt, a NUL, images.txt
put("fuzz_colmap", "pinhole_two_images.txt", """# Camera list with one line of data per camera:
#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]
# Number of cameras: 2
1 PINHOLE 640 480 500 510 320 240
2 SIMPLE_PINHOLE 320 200 300 160 100
\0# Image list with two lines of data per image:
#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME
#   POINTS2D[] as (X, Y, POINT3D_ID)
# Number of images: 2, mean observations per image: 1.5
1 0.9238795 0 0.3826834 0 0.1 -0.2 4.5 1 frames/a.jpg
10.5 20.25 7 30 40 -1
2 1 0 0 0 0 0 3 2 b.png

""")
put("fuzz_colmap", "radial_opencv_crlf.txt",
    "1 SIMPLE_RADIAL 100 80 90 50 40 0\r\n2 RADIAL 100 80 90 50 40 0 0\r\n"
    "3 OPENCV 64 48 60 61 32 24 0 0 0 0\r\n4 FULL_OPENCV 64 48 60 61 32 24 0 0 0 0 0 0 0 0\r\n"
    "\0"
    "7 0.5 0.5 0.5 0.5 1 2 3 1 one.jpg\r\n\r\n8 0.5 -0.5 0.5 -0.5 0 0 5 3 two words.jpg\r\n1 2 -1\r\n"
    "9 1 0 0 0 0 0 2 4 three.jpg\r\n\r\n")

# ---- Middlebury .flo (fuzz_flo): magic 202021.25, int32 width, height, float32 (u, v) pairs
import struct as _struct


def _flo(w, h, vals):
    return _struct.pack("<fii", 202021.25, w, h) + _struct.pack("<%df" % (2 * w * h), *vals)


put("fuzz_flo", "one_pixel.flo", _flo(1, 1, [0.5, -1.25]))
put("fuzz_flo", "three_by_two.flo", _flo(3, 2, [i * 0.5 - 1 for i in range(12)]))
put("fuzz_flo", "unknown_flow.flo", _flo(2, 1, [1e10, 1e10, 0.0, 2.0]))
# ---- points / tracks JSON (fuzz_points_json, fuzz_tracks_json; lib/io/points_json)
put('fuzz_points_json', 'objects_ids.json', '{"points": [{"id": 3, "x": 12.5, "y": 7}, {"id": 9, "x": 1e2, "y": 2E1}, {"x": 5, "y": 6}], "comment": "ids optional"}\n')
put('fuzz_points_json', 'objects_no_ids.json', '{\n  "points": [\n    {"x": -0.0, "y": 3},\n    {"x": 4, "y": 5, "label": "eye"}\n  ]\n}\n')
put('fuzz_points_json', 'pairs.json', '{"points": [[10, 20], [30.5, 40.25], [0, 0]]}\n')
put('fuzz_tracks_json', 'empty.json', '{"key_frame": 0, "frames": 1, "points": []}\n')
put('fuzz_tracks_json', 'two_points.json', '{"format": "retex-tracks", "version": 1, "key_frame": 1, "frames": 3, "points": [\n {"id": 0, "track": [[10.000, 20.000, 0.9500], [10.500, 20.250, 1.0000], null]},\n {"id": 7, "track": [null, [3.000, 4.000, 1.0000], [3.100, 4.200, 0.5000]]}\n]}\n')
