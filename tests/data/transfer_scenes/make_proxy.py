#!/usr/bin/env python3
# Writes the "similar, not identical" proxy S of a ground-truth scene (issue 17, item 1).
#   make_proxy.py MESH.obj OUT.obj --scale SX,SY,SZ
#       the mesh rescaled per axis about its base centre (bounding-box centre in x and y,
#       lowest z: the proxy stands on the same floor), every other line kept as it is;
#   make_proxy.py MESH.obj OUT.obj --fit OTHER.obj
#       the mesh (another member of the class) mapped per axis onto OTHER's bounding box.
# Plain Python 3, no dependencies.
import sys

def bbox(path):
    lo, hi = [1e30] * 3, [-1e30] * 3
    for line in open(path):
        s = line.split()
        if s and s[0] == "v":
            p = [float(t) for t in s[1:4]]
            lo = [min(a, b) for a, b in zip(lo, p)]
            hi = [max(a, b) for a, b in zip(hi, p)]
    return lo, hi

src, dst, mode, arg = sys.argv[1:5]
lo, hi = bbox(src)
if mode == "--scale":
    k = [float(t) for t in arg.split(",")]
    base = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]]
    f = lambda p: [base[i] + k[i] * (p[i] - base[i]) for i in range(3)]
elif mode == "--fit":
    tlo, thi = bbox(arg)
    f = lambda p: [tlo[i] + (p[i] - lo[i]) * (thi[i] - tlo[i]) / (hi[i] - lo[i]) for i in range(3)]
else:
    sys.exit("usage: make_proxy.py MESH OUT --scale SX,SY,SZ | --fit OTHER")
with open(dst, "w") as out:
    for line in open(src):
        s = line.split()
        if s and s[0] == "v":
            q = f([float(t) for t in s[1:4]])
            out.write("v %.6f %.6f %.6f\n" % tuple(q))
        else:
            out.write(line)
