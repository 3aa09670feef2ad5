#pragma once
// Helpers for the lib/io tests: generated meshes (file helpers are in support/test_support.h).
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "core/error.h"
#include "io/mesh.h"
#include "support/test_support.h"

namespace retex::test {

// A unit cube [0,1]^3 made of 6 quads (12 triangles after loading), two parts:
// "caps" (z = 0 and z = 1) and "sides". Every quad maps to its own UV square
// [0.1,0.4]x[0.2,0.8] shifted by the face index, so UVs have seams.
inline io::MeshData cubeData(bool with_uvs = true) {
  io::MeshData d;
  for (int i = 0; i < 8; ++i) {
    d.positions.emplace_back(float(i & 1), float((i >> 1) & 1), float((i >> 2) & 1));
  }
  // Outward-facing quads (counter-clockwise seen from outside).
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  d.part_names = {"caps", "sides"};
  for (int q = 0; q < 6; ++q) {
    std::vector<int> uv;
    if (with_uvs) {
      const float off = 0.1f * float(q);
      const float u0 = 0.05f + off * 0.5f, u1 = u0 + 0.3f;
      for (auto [u, v] : {std::pair{u0, 0.2f}, {u1, 0.2f}, {u1, 0.8f}, {u0, 0.8f}}) {
        uv.push_back(static_cast<int>(d.uvs.size()));
        d.uvs.emplace_back(u, v);
      }
    }
    d.addFace({quads[q][0], quads[q][1], quads[q][2], quads[q][3]}, q < 2 ? 0 : 1, uv);
  }
  return d;
}

inline io::Mesh cubeMesh(bool with_uvs = true) {
  return io::buildMesh(cubeData(with_uvs), {}, "cube");
}

// Expects `expr` to throw retex::InvalidInput whose what() contains `needle`.
#define REQUIRE_INVALID_INPUT(expr, needle)                                         \
  do {                                                                              \
    try {                                                                           \
      (void)(expr);                                                                 \
      FAIL("expected retex::InvalidInput containing '" << (needle) << "'");         \
    } catch (const ::retex::InvalidInput& e_) {                                     \
      INFO("what(): " << e_.what());                                                \
      CHECK(std::string(e_.what()).find(needle) != std::string::npos);              \
    }                                                                               \
  } while (0)

}  // namespace retex::test
