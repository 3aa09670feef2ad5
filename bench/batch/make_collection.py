#!/usr/bin/env python3
"""Writes N co-aligned variants of a part-segmented OBJ (the bundled sample's proxy chair by
default): x scaled by sx * (1 + taper * z), y by sy, z by sz, from a fixed sequence, so every
run makes the same collection. Used by docs/examples (two variants) and by the >= 50-mesh
batch figures (bench/README.md, "retex batch")."""
import argparse
import math
import os


def variants(n):
    for i in range(n):
        t = (i + 0.5) / n
        yield (f"v{i:03d}", 0.8 + 0.5 * t, 0.9 + 0.2 * math.sin(7.1 * t), 0.85 + 0.3 * ((i * 37) % n) / max(1, n - 1),
               0.45 * math.sin(3.3 * t + 1.0))


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--mesh", default=os.path.join(here, "..", "..", "apps", "retex", "sample", "pello_permissive", "proxy.obj"))
    p.add_argument("-n", type=int, default=50)
    p.add_argument("-o", "--output", required=True)
    a = p.parse_args()
    lines = open(a.mesh).read().splitlines()
    os.makedirs(a.output, exist_ok=True)
    for name, sx, sy, sz, taper in variants(a.n):
        out = []
        for line in lines:
            if line.startswith("v "):
                x, y, z = (float(v) for v in line.split()[1:4])
                out.append(f"v {x * sx * (1 + taper * z):.6f} {y * sy:.6f} {z * sz:.6f}")
            else:
                out.append(line)
        with open(os.path.join(a.output, name + ".obj"), "w") as f:
            f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
