#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "geom/views.h"
#include "io/mesh_io.h"
#include "mesh_fixtures.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("The 60 view directions are the vertices of a truncated icosahedron", "[geom]") {
  const auto d = geom::truncatedIcosahedronDirections();
  REQUIRE(d.size() == 60);
  for (const auto& v : d) CHECK(cv::norm(v) == Approx(1.0).margin(1e-12));
  // Nearest-neighbour angle: every vertex has exactly 3 neighbours at the edge angle
  // (edge 2 on a circumradius sqrt(9 phi + 10)), 90 edges in all, and no two vertices coincide.
  const double phi = (1 + std::sqrt(5.0)) / 2, radius = std::sqrt(9 * phi + 10);
  const double edge_cos = 1 - 2.0 / (radius * radius);  // |a - b| = 2 on the sphere of that radius
  int edges = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    double best = -2;
    int at_edge = 0;
    for (size_t j = 0; j < d.size(); ++j) {
      if (i == j) continue;
      const double c = d[i].dot(d[j]);
      CHECK(c < 1 - 1e-6);
      best = std::max(best, c);
      if (std::abs(c - edge_cos) < 1e-9) ++at_edge;
    }
    CAPTURE(i);
    CHECK(best == Approx(edge_cos).margin(1e-9));
    CHECK(at_edge == 3);
    edges += at_edge;
  }
  CHECK(edges / 2 == 90);
  // The documented order: view 0 is (0, 1, 3 phi) normalized, view 12 is (1, 2 + phi, 2 phi).
  CHECK(cv::norm(d[0] - cv::Vec3d(0, 1, 3 * phi) / radius) < 1e-12);
  CHECK(cv::norm(d[12] - cv::Vec3d(1, 2 + phi, 2 * phi) / radius) < 1e-12);
  CHECK(cv::norm(d[36] - cv::Vec3d(phi, 2, phi * phi * phi) / radius) < 1e-12);
}

namespace {
// Every vertex of `mesh` projects inside the image (with the margin to spare) and in front of the camera.
void requireFramed(const io::Mesh& mesh, const geom::ViewOptions& o) {
  const auto cams = geom::viewCameras(mesh, o);
  REQUIRE(cams.size() == 60);
  const auto sphere = geom::boundingSphere(mesh);
  for (int k = 0; k < 60; ++k) {
    CAPTURE(k, o.orthographic);
    const auto& c = cams[k];
    c.check();
    // The camera looks at the centre from direction k.
    const cv::Vec3d p = c.project(sphere.center);
    CHECK(p[0] == Approx(o.width / 2.0).margin(1e-6));
    CHECK(p[1] == Approx(o.height / 2.0).margin(1e-6));
    CHECK(c.forward().dot(geom::truncatedIcosahedronDirections()[k]) == Approx(-1).margin(1e-12));
    double lo_u = 1e9, hi_u = -1e9, lo_v = 1e9, hi_v = -1e9, lo_z = 1e9;
    for (auto v : mesh.tri.vertices()) {
      const auto& x = mesh.tri.point(v);
      const cv::Vec3d q = c.project({x[0], x[1], x[2]});
      lo_u = std::min(lo_u, q[0]);
      hi_u = std::max(hi_u, q[0]);
      lo_v = std::min(lo_v, q[1]);
      hi_v = std::max(hi_v, q[1]);
      lo_z = std::min(lo_z, q[2]);
    }
    CHECK(lo_z > 0);
    CHECK(lo_u > 0);
    CHECK(lo_v > 0);
    CHECK(hi_u < o.width);
    CHECK(hi_v < o.height);
    // Up on screen is mesh +y unless the view is (anti)parallel to it.
    const cv::Vec3d down(c.R(1, 0), c.R(1, 1), c.R(1, 2));
    CHECK(down.dot(cv::Vec3d(0, 1, 0)) < 0);
  }
}
}  // namespace

TEST_CASE("Every view frames the whole mesh, pinhole and orthographic, in mesh coordinates", "[geom]") {
  // An off-centre, elongated box: the mesh is not moved, so the views follow it.
  io::Mesh box = cubeMesh(0.5f, {10.0f, -3.0f, 2.0f});
  for (auto v : box.tri.vertices()) {
    auto p = box.tri.point(v);
    p[0] *= 3.0f;
    box.tri.set_point(v, p);
  }
  geom::ViewOptions o;
  o.width = 320;
  o.height = 200;
  requireFramed(box, o);
  o.orthographic = true;
  requireFramed(box, o);
  requireFramed(triangleSoup(200, 5), o);
}

TEST_CASE("viewCamera rejects out-of-range indices and bad options", "[geom]") {
  const io::Mesh cube = cubeMesh();
  CHECK_THROWS_AS(geom::viewCamera(cube, -1), InvalidArgument);
  CHECK_THROWS_AS(geom::viewCamera(cube, 60), InvalidArgument);
  CHECK_NOTHROW(geom::viewCamera(cube, 59));
  geom::ViewOptions o;
  o.fov_degrees = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.margin = -0.5;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.up = {0, 0, 0};
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  // Degenerate up: looking straight along it falls back instead of failing.
  o = {};
  o.up = geom::truncatedIcosahedronDirections()[7];
  CHECK_NOTHROW(geom::viewCamera(cube, 7, o).check());
}

TEST_CASE("Views frame a real mesh", "[geom][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/morse_furniture/IKEA_chair_PELLO.obj");
  geom::ViewOptions o;
  o.width = 256;
  o.height = 256;
  requireFramed(io::readMesh(data / "meshes/morse_furniture/IKEA_chair_PELLO.obj"), o);
}

}  // namespace retex::test
