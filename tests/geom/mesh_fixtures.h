#pragma once
// Generated meshes shared by the geom tests and benchmarks.
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "io/mesh.h"

namespace retex::test {

// Axis-aligned cube [-h, h]^3 (+ offset), outward winding, 4 vertices per side (24 in
// all, so vertex normals equal the side's normal), one part per side ("+x", "-x", ...).
inline io::Mesh cubeMesh(float h = 0.5f, cv::Vec3f offset = {0, 0, 0}) {
  io::MeshData d;
  d.part_names = {"+x", "-x", "+y", "-y", "+z", "-z"};
  for (int axis = 0; axis < 3; ++axis)
    for (int sign : {1, -1}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      const int base = int(d.positions.size());
      const float su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
      for (int i = 0; i < 4; ++i) {
        OpenMesh::Vec3f p(0, 0, 0);
        p[axis] = sign * h + offset[axis];
        p[u] = su[i] * h + offset[u];
        p[v] = sv[i] * h + offset[v];
        d.positions.push_back(p);
        d.uvs.push_back({su[i] > 0 ? 1.0f : 0.0f, sv[i] > 0 ? 1.0f : 0.0f});
      }
      const int part = 2 * axis + (sign > 0 ? 0 : 1);
      // (u, v, axis) is right-handed: counter-clockwise in (u, v) faces +axis.
      std::vector<int> q = sign > 0 ? std::vector<int>{0, 1, 2, 3} : std::vector<int>{0, 3, 2, 1};
      std::vector<int> a{base + q[0], base + q[1], base + q[2]}, b{base + q[0], base + q[2], base + q[3]};
      d.addFace(a, part, {a[0], a[1], a[2]});
      d.addFace(b, part, {b[0], b[1], b[2]});
    }
  return io::buildMesh(d, {}, "cube");
}

// `n` random triangles with random winding inside [-1, 1]^3, each a separate component,
// overlapping and intersecting; part = face index % 5.
inline io::Mesh triangleSoup(int n, std::uint64_t seed, float size = 0.6f) {
  cv::RNG rng(seed);
  io::MeshData d;
  d.part_names = {"a", "b", "c", "d", "e"};
  for (int f = 0; f < n; ++f) {
    OpenMesh::Vec3f c(rng.uniform(-1.f, 1.f), rng.uniform(-1.f, 1.f), rng.uniform(-1.f, 1.f));
    std::vector<int> ids;
    for (int i = 0; i < 3; ++i) {
      ids.push_back(int(d.positions.size()));
      d.positions.push_back(c + OpenMesh::Vec3f(rng.uniform(-size, size), rng.uniform(-size, size),
                                                rng.uniform(-size, size)));
      d.uvs.push_back({rng.uniform(0.f, 1.f), rng.uniform(0.f, 1.f)});
    }
    d.addFace(ids, f % 5, ids);
  }
  return io::buildMesh(d, {}, "soup");
}

// UV sphere (or torus with minor radius `tube` > 0) of rings x segments quads, 2 triangles each.
inline io::Mesh sphereMesh(int rings, int segments, float radius = 1.0f, float tube = 0.0f) {
  io::MeshData d;
  const double pi = 3.14159265358979323846;
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s <= segments; ++s) {
      const double th = (tube > 0 ? 2 * pi : pi) * r / rings, ph = 2 * pi * s / segments;
      OpenMesh::Vec3f p;
      if (tube > 0)
        p = OpenMesh::Vec3f(float((radius + tube * std::cos(th)) * std::cos(ph)), float(tube * std::sin(th)),
                            float((radius + tube * std::cos(th)) * std::sin(ph)));
      else
        p = OpenMesh::Vec3f(float(radius * std::sin(th) * std::cos(ph)), float(radius * std::cos(th)),
                            float(radius * std::sin(th) * std::sin(ph)));
      d.positions.push_back(p);
      d.uvs.push_back({float(s) / segments, 1.0f - float(r) / rings});
    }
  auto id = [&](int r, int s) { return r * (segments + 1) + s; };
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      std::vector<int> a{id(r, s), id(r + 1, s), id(r + 1, s + 1)}, b{id(r, s), id(r + 1, s + 1), id(r, s + 1)};
      d.addFace(a, 0, a);
      d.addFace(b, 0, b);
    }
  return io::buildMesh(d, {}, "sphere");
}

}  // namespace retex::test
