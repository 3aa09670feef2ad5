#pragma once
// Closed generated meshes for the ray-casting and SDF tests and bench.
#include <cmath>
#include <functional>
#include <vector>

#include "io/mesh.h"

namespace retex::test {

// A closed, consistently outward-wound surface of revolution about z: `rings` rings between
// the poles z = 0 and z = length, radius(z) > 0 inside, `segments` around; one part.
inline io::Mesh revolutionMesh(int rings, int segments, double length, const std::function<double(double)>& radius) {
  io::MeshData d;
  const double pi = 3.14159265358979323846;
  d.positions.push_back({0, 0, 0});  // south pole
  for (int r = 1; r < rings; ++r) {
    const double z = length * r / rings, rad = radius(z);
    for (int s = 0; s < segments; ++s) {
      const double a = 2 * pi * s / segments;
      d.positions.push_back({float(rad * std::cos(a)), float(rad * std::sin(a)), float(z)});
    }
  }
  d.positions.push_back({0, 0, float(length)});  // north pole
  const int north = int(d.positions.size()) - 1;
  auto id = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) d.addFace({0, id(1, s + 1), id(1, s)});
  for (int r = 1; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      d.addFace({id(r, s), id(r, s + 1), id(r + 1, s + 1)});
      d.addFace({id(r, s), id(r + 1, s + 1), id(r + 1, s)});
    }
  for (int s = 0; s < segments; ++s) d.addFace({id(rings - 1, s), id(rings - 1, s + 1), north});
  return io::buildMesh(d, {}, "revolution");
}

// A dumbbell: two balls of radius 1 joined by a bar of radius `bar` (length 6 in all): thick
// ends and a thin middle, the SDF's textbook case.
inline io::Mesh dumbbellMesh(int rings = 48, int segments = 24, double bar = 0.3) {
  return revolutionMesh(rings, segments, 6.0, [bar](double z) {
    auto ball = [](double u) { return u <= 0 || u >= 2 ? 0.0 : std::sqrt(std::max(0.0, 1 - (u - 1) * (u - 1))); };
    const double r = std::max(ball(z), ball(z - 4));
    return std::max(r, (z > 0.5 && z < 5.5) ? bar : 0.0) + 1e-3;
  });
}

}  // namespace retex::test
