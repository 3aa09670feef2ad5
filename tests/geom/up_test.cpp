// The up direction of a mesh (issue 19, item 2): detection between +Z and +Y from the
// support polygon of the mesh's base (lib/geom/up_axis.h), and the glTF rotation.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "geom/up_axis.h"
#include "io/export.h"
#include "io/mesh.h"
#include "io/mesh_io.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// Axis-aligned boxes (lo, hi) as one closed mesh per box, in a Z-up frame.
io::Mesh boxes(const std::vector<std::pair<cv::Vec3f, cv::Vec3f>>& list, bool y_up) {
  io::MeshData d;
  for (const auto& [lo, hi] : list) {
    const int base = int(d.positions.size());
    for (int i = 0; i < 8; ++i) {
      const cv::Vec3f p(i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]);
      // Y-up: the same object turned so that its up (+Z) is +Y: (x, y, z) -> (x, z, -y).
      d.positions.push_back(y_up ? OpenMesh::Vec3f(p[0], p[2], -p[1]) : OpenMesh::Vec3f(p[0], p[1], p[2]));
    }
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) d.addFace({base + q[0], base + q[1], base + q[2], base + q[3]});
  }
  return io::buildMesh(d, {}, "boxes");
}

// A chair: four legs, a seat, a backrest near the rear (-y, set in from the legs as on
// real chairs), Z-up (or turned to Y-up).
io::Mesh chair(bool y_up) {
  const float l = 0.04f;
  return boxes({{{-0.25f, -0.25f, 0}, {-0.25f + l, -0.25f + l, 0.45f}},
                {{0.25f - l, -0.25f, 0}, {0.25f, -0.25f + l, 0.45f}},
                {{-0.25f, 0.25f - l, 0}, {-0.25f + l, 0.25f, 0.45f}},
                {{0.25f - l, 0.25f - l, 0}, {0.25f, 0.25f, 0.45f}},
                {{-0.25f, -0.25f, 0.45f}, {0.25f, 0.25f, 0.5f}},
                {{-0.25f, -0.2f, 0.5f}, {0.25f, -0.15f, 0.95f}}},
               y_up);
}

}  // namespace

TEST_CASE("up: a chair stands on its feet whether it is stored Z-up or Y-up", "[geom][up]") {
  const geom::UpDetection z = geom::detectUp(chair(false));
  CAPTURE(z.describe());
  CHECK(z.up == cv::Vec3d(0, 0, 1));
  CHECK_FALSE(z.ambiguous);
  CHECK(z.support_z > 0.8);
  const geom::UpDetection y = geom::detectUp(chair(true));
  CAPTURE(y.describe());
  CHECK(y.up == cv::Vec3d(0, 1, 0));
  CHECK_FALSE(y.ambiguous);
  CHECK(y.support_y == Approx(z.support_z).margin(1e-6));
  // Lying on its back (the backrest's side is the lowest along +Z) the chair would not rest
  // on its feet: the backrest slab is what +Z finds, with the centroid off its polygon.
  CHECK(geom::supportRatio(chair(false), {0, -1, 0}) < z.support_z);
}

TEST_CASE("up: a cube is ambiguous and gets the documented default +Z", "[geom][up]") {
  const geom::UpDetection r = geom::detectUp(boxes({{{0, 0, 0}, {1, 1, 1}}}, false));
  CHECK(r.ambiguous);
  CHECK(r.up == cv::Vec3d(0, 0, 1));
  CHECK(r.describe().find("ambiguous") != std::string::npos);
  CHECK_THROWS_AS(geom::detectUp(io::Mesh{}), InvalidInput);
  geom::UpDetectOptions bad;
  bad.slab = 0;
  CHECK_THROWS_AS(geom::detectUp(chair(false), bad), InvalidArgument);
}

TEST_CASE("up: the furniture of the shared data is found standing", "[geom][up][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/morse_furniture");
  // morse-simulator furniture is Z-up (MANIFEST.md).
  int decided = 0;
  for (const auto& e : fs::directory_iterator(data / "meshes/morse_furniture")) {
    if (e.path().extension() != ".obj") continue;
    const geom::UpDetection r = geom::detectUp(io::readMesh(e.path()));
    INFO(e.path().filename().string() << ": " << r.describe());
    CHECK(r.up == cv::Vec3d(0, 0, 1));  // decided, or the default when ambiguous
    decided += r.ambiguous ? 0 : 1;
  }
  CHECK(decided >= 5);
  // The minetest kitchen chair is stored Z-up (rendered: its seat faces +Z), the office chair Y-up.
  const fs::path kitchen = data / "meshes/minetest_homedecor/homedecor_kitchen_chair.obj";
  if (fs::exists(kitchen)) {
    const geom::UpDetection r = geom::detectUp(io::readMesh(kitchen));
    INFO(r.describe());
    CHECK(r.up == cv::Vec3d(0, 0, 1));
    CHECK_FALSE(r.ambiguous);
  }
  const fs::path office = data / "meshes/minetest_homedecor/homedecor_office_chair_upscale.obj";
  if (fs::exists(office)) {
    const geom::UpDetection r = geom::detectUp(io::readMesh(office));
    INFO(r.describe());
    CHECK(r.up == cv::Vec3d(0, 1, 0));
    CHECK_FALSE(r.ambiguous);
  }
}

TEST_CASE("up: the glTF rotation takes the mesh's up to +Y by the smallest turn", "[geom][up][export]") {
  const cv::Matx33d z = io::rotationToYUp({0, 0, 2});
  CHECK(cv::norm(z * cv::Vec3d(1, 2, 3) - cv::Vec3d(1, 3, -2)) < 1e-12);  // Blender's glTF import undoes exactly this
  CHECK(cv::norm(io::rotationToYUp({0, 1, 0}) - cv::Matx33d::eye()) < 1e-12);
  const cv::Matx33d down = io::rotationToYUp({0, -1, 0});
  CHECK(cv::norm(down * cv::Vec3d(0, -1, 0) - cv::Vec3d(0, 1, 0)) < 1e-12);
  for (const cv::Vec3d& u : {cv::Vec3d(1, 0, 0), cv::Vec3d(0.3, -0.2, 0.9), cv::Vec3d(-1, -1e-9, 0)}) {
    CAPTURE(u);
    const cv::Matx33d R = io::rotationToYUp(u);
    CHECK(cv::norm(R * (u / cv::norm(u)) - cv::Vec3d(0, 1, 0)) < 1e-9);
    CHECK(cv::determinant(R) == Approx(1).margin(1e-9));
    CHECK(cv::norm(R.t() * R - cv::Matx33d::eye()) < 1e-9);
  }
  CHECK_THROWS_AS(io::rotationToYUp({0, 0, 0}), InvalidArgument);
}

}  // namespace retex::test
