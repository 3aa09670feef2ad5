// Swept-stroke cuts (lib/geom/cut.h): the paper's parameterization, region labels against
// analytic nested spheres, the parity labels against per-pixel inside tests, and the model
// split by the cut (CGAL clip) keeping half a sphere with a textured cap.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/error.h"
#include "geom/cut.h"
#include "pipelines/volume/examples.h"

namespace retex::test {

namespace {

double meshVolume(const io::Mesh& m) {
  double v = 0;
  for (auto f : m.tri.faces()) {
    std::vector<OpenMesh::Vec3f> p;
    for (auto vh : m.tri.fv_range(f)) p.push_back(m.tri.point(vh));
    v += double(OpenMesh::dot(p[0], OpenMesh::cross(p[1], p[2]))) / 6.0;
  }
  return v;
}

}  // namespace

TEST_CASE("a swept cut has the paper's parameterization", "[geom][volume]") {
  geom::CutOptions o;
  o.pixel_size = 1.0 / 200;
  const geom::SweptCut c = geom::makeSweptCut({{0, 0.5}, {1, 0.5}}, {0, 0}, o);
  // Front view: depth runs over the box's z from the nearest corner (z = +0.5) away from the viewer.
  CHECK(c.size.width == 200);
  CHECK(c.size.height == int(std::ceil(geom::kCutScreenSide * 200 - 1e-9)));
  const cv::Vec3d p0 = c.point(0, 0), p1 = c.point(100, geom::kCutScreenSide * 100);
  CHECK(p0[2] == Approx(0.5));
  CHECK(p0[0] == Approx(-geom::kCutScreenSide / 2));
  CHECK(p1[0] == Approx(0).margin(1e-6));
  CHECK(p1[2] == Approx(0).margin(1e-9));
  CHECK(p1[1] == Approx(0).margin(1e-9));
  // A view from above: the sweep runs down (-Y).
  const geom::SweptCut top = geom::makeSweptCut({{0, 0.5}, {1, 0.5}}, {0, 90}, o);
  CHECK(top.point(0, 10)[1] == Approx(0.5));
  CHECK(top.point(200, 10)[1] == Approx(-0.5));
  // Bad strokes.
  CHECK_THROWS_AS(geom::makeSweptCut({{0.5, 0.5}}, {0, 0}, o), InvalidInput);
  CHECK_THROWS_AS(geom::makeSweptCut({{0.5, 0.5}, {0.5, 0.5}}, {0, 0}, o), InvalidInput);
  CHECK_THROWS_AS(geom::makeSweptCut({{0, 0}, {1, 1}, {1, 0}, {0, 1}}, {0, 0}, o), InvalidInput);  // crosses itself
  CHECK_THROWS_AS(geom::makeSweptCut({{0, 0}, {9, 1}}, {0, 0}, o), InvalidInput);
  o.pixel_size = 1.0 / 1000;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

TEST_CASE("cut labels match nested spheres", "[geom][volume]") {
  const io::Mesh outer = volume::ellipsoidMesh({0, 0, 0}, {0.45, 0.45, 0.45}, 48, 64);
  const io::Mesh inner = volume::ellipsoidMesh({0.05, 0, 0}, {0.2, 0.2, 0.2}, 32, 48);
  const geom::MeshInside in_outer(outer), in_inner(inner);
  geom::CutOptions o;
  o.pixel_size = 1.0 / 150;
  for (const geom::CutView view : {geom::CutView{0, 0}, geom::CutView{37, 23}, geom::CutView{-120, -60}}) {
    CAPTURE(view.yaw_deg, view.pitch_deg);
    const geom::SweptCut c = geom::makeSweptCut({{0.1, 0.3}, {0.5, 0.55}, {0.9, 0.5}}, view, o);
    const cv::Mat labels = geom::cutLabels(c, {&in_outer, &in_inner}, {0, 1});
    int wrong = 0, checked = 0, disagree = 0;
    for (int y = 0; y < labels.rows; ++y)
      for (int x = 0; x < labels.cols; ++x) {
        const cv::Vec3d p = c.point(x + 0.5, y + 0.5);
        const double ro = cv::norm(p), ri = cv::norm(p - cv::Vec3d(0.05, 0, 0));
        const int lab = labels.at<int>(y, x);
        // Per-pixel inside tests (CGAL Side_of_triangle_mesh) give the same labels as the row parity.
        const int direct = in_inner(p) ? 1 : in_outer(p) ? 0 : -1;
        disagree += direct != lab;
        if (std::abs(ro - 0.45) < 0.01 || std::abs(ri - 0.2) < 0.01) continue;  // the meshes' facets
        ++checked;
        const int want = ri < 0.2 ? 1 : ro < 0.45 ? 0 : -1;
        wrong += want != lab;
      }
    CAPTURE(checked, wrong, disagree);
    CHECK(checked > 1000);
    CHECK(wrong == 0);
    CHECK(double(disagree) <= double(labels.total()) / 2000);  // tolerance: pixels exactly on a facet
  }
}

TEST_CASE("splitting by a cut keeps half a sphere, capped with the cut's UVs", "[geom][volume]") {
  const io::Mesh sphere = volume::ellipsoidMesh({0, 0, 0}, {0.45, 0.45, 0.45}, 24, 32);
  geom::CutOptions o;
  o.pixel_size = 1.0 / 200;
  // A stroke straight down the middle of the front view: its left on screen is +X.
  const geom::SweptCut c = geom::makeSweptCut({{0.5, 0.05}, {0.5, 0.95}}, {0, 0}, o);
  const io::Mesh half = geom::splitByCut(sphere, c);
  CHECK(meshVolume(half) == Approx(meshVolume(sphere) / 2).epsilon(0.01));
  int cap = 0;
  for (auto v : half.tri.vertices()) CHECK(half.tri.point(v)[0] >= -1e-5f);
  for (auto f : half.tri.faces()) {
    if (half.partOf(f) != 1) continue;
    ++cap;
    for (auto h : half.tri.fh_range(f)) {
      const auto p = half.tri.point(half.tri.to_vertex_handle(h));
      CHECK(std::abs(p[0]) < 1e-5f);
      const auto uv = half.tri.texcoord2D(h);
      // u = depth from the nearest box corner (z = 0.5) over the width, v = 1 - arc / height.
      CHECK(uv[0] == Approx((0.5 - p[2]) / (c.size.width * o.pixel_size)).margin(1e-4));
      const double arc = (p[1] * -1.0) - (0.05 - 0.5) * geom::kCutScreenSide;  // screen y down = -Y
      CHECK(uv[1] == Approx(1.0 - arc / (c.size.height * o.pixel_size)).margin(1e-4));
    }
  }
  CHECK(cap > 10);
  CHECK(half.partCount() == 2);
}

}  // namespace retex::test
