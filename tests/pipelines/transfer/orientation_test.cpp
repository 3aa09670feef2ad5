// Stage 7: the texture's rotation from the patches (orientation.h), per patch and end to
// end: stripes photographed on the chair run the same way on the transferred shape.
#include <catch2/catch.hpp>

#include <cmath>

#include <nlohmann/json.hpp>

#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/orientation.h"
#include "pipelines/transfer/pipeline.h"
#include "support/test_support.h"
#include "transfer_scene.h"

namespace retex::test {

namespace {

// A patch on a wall (normal -y, facing a camera on the -y side) whose image axes are the
// wall's axes rotated by `roll` degrees (a camera rolled about its axis).
geom::UvChartOptions chartsWithUp(const cv::Vec3d& up) {
  geom::UvChartOptions o;
  o.up = up;
  return o;
}

transfer::Patch wallPatch(double roll) {
  transfer::Patch p;
  const double r = roll * CV_PI / 180;
  const cv::Vec3d right(1, 0, 0), down(0, 0, -1);
  p.axis_x = std::cos(r) * right + std::sin(r) * down;
  p.axis_y = -std::sin(r) * right + std::cos(r) * down;
  p.area_world = 1;
  return p;
}

// Mean |difference| of atlas samples one texel apart along a 3D direction, over the faces
// of `part` whose normal is along `normal`: small along stripes, large across them.
double variationAlong(const io::Mesh& m, const cv::Mat& atlas, int part, const cv::Vec3d& normal, const cv::Vec3d& dir3,
                      double min_z = -1e30) {
  double sum = 0;
  int n = 0;
  for (auto f : m.tri.faces()) {
    if (m.partOf(f) != part) continue;
    std::vector<cv::Vec3d> p;
    std::vector<cv::Vec2d> t;
    for (auto h : f.halfedges()) {
      const auto q = m.tri.point(m.tri.to_vertex_handle(h));
      const auto uv = m.tri.texcoord2D(h);
      p.push_back({q[0], q[1], q[2]});
      t.push_back({uv[0] * atlas.cols - 0.5, (1 - uv[1]) * atlas.rows - 0.5});  // pixel coordinates
    }
    const cv::Vec3d e1 = p[1] - p[0], e2 = p[2] - p[0], nn = e1.cross(e2);
    if (cv::norm(nn) < 1e-12 || std::abs(nn.dot(normal)) / cv::norm(nn) < 0.99) continue;
    if ((p[0][2] + p[1][2] + p[2][2]) / 3 < min_z) continue;
    const cv::Matx22d G(e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2));
    const cv::Vec2d c = G.inv() * cv::Vec2d(dir3.dot(e1), dir3.dot(e2));
    cv::Vec2d d = c[0] * (t[1] - t[0]) + c[1] * (t[2] - t[0]);
    d /= cv::norm(d);
    for (double a = 0.15; a < 0.85; a += 0.1)
      for (double b = 0.15; a + b < 0.85; b += 0.1) {
        const cv::Vec2d q = t[0] + a * (t[1] - t[0]) + b * (t[2] - t[0]);
        for (int k = 0; k < 3; ++k) {
          const cv::Vec2d q0 = q + d * double(k), q1 = q + d * double(k + 1);
          auto at = [&](const cv::Vec2d& x) {
            const int ix = std::clamp(int(std::lround(x[0])), 0, atlas.cols - 1);
            const int iy = std::clamp(int(std::lround(x[1])), 0, atlas.rows - 1);
            const cv::Vec3f v = atlas.at<cv::Vec3f>(iy, ix);
            return (v[0] + v[1] + v[2]) / 3.0;
          };
          sum += std::abs(at(q1) - at(q0));
          ++n;
        }
      }
  }
  return n > 0 ? sum / n : 0;
}

// The small, fast transfer options both stripe tests run with.
transfer::TransferOptions stripeOptions() { return smallTransferOptions(36, 5); }

}  // namespace

TEST_CASE("orientation: a patch's texture rotation against the chart up", "[pipeline]") {
  // Unrolled camera: the texture's up is the wall's up, α = 0; rolled cameras give the roll
  // back with the sign that turns the texture to where the photo has it.
  CHECK(transfer::patchTextureRotationDeg(wallPatch(0), 0.0, chartsWithUp({0, 0, 1})) == Approx(0).margin(1e-9));
  CHECK(transfer::patchTextureRotationDeg(wallPatch(30), 0.0, chartsWithUp({0, 0, 1})) == Approx(-30).margin(1e-9));
  CHECK(transfer::patchTextureRotationDeg(wallPatch(-50), 0.0, chartsWithUp({0, 0, 1})) == Approx(50).margin(1e-9));
  // Registered onto the reference by a rotation θ (its texels -> the reference's), the
  // patch sees the reference's texture up turned by R(-θ): counter-clockwise on the wall.
  CHECK(transfer::patchTextureRotationDeg(wallPatch(0), 20 * CV_PI / 180, chartsWithUp({0, 0, 1})) == Approx(20).margin(1e-9));
  bool fwd = true;
  transfer::patchTextureRotationDeg(wallPatch(10), 0.0, chartsWithUp({0, 0, 1}), &fwd);
  CHECK_FALSE(fwd);
  transfer::patchTextureRotationDeg(wallPatch(10), 0.0, chartsWithUp({0, 1, 0}), &fwd);  // the wall is perpendicular to this up
  CHECK(fwd);
}

TEST_CASE("orientation: photographed stripes run the same way on the transferred chair", "[pipeline]") {
  // Stripes across texture rows (period 12 texels). On the chair's seat (UV = world x, y)
  // they run along world x; on the back's front (UV = world z, x) along world z.
  cv::Mat stripes(96, 96, CV_32FC3);
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 96; ++x) stripes.at<cv::Vec3f>(y, x) = (y / 6) % 2 ? cv::Vec3f(0.85f, 0.8f, 0.7f) : cv::Vec3f(0.15f, 0.2f, 0.3f);
  const TransferScene s = transferScene(256, false, stripes);
  auto& ctx = testContext();
  double ratio[2] = {0, 0};
  for (int enabled = 1; enabled >= 0; --enabled) {
    transfer::TransferOptions o = stripeOptions();
    o.orientation.enabled = enabled == 1;
    const fs::path out = freshTempDir(enabled ? "orient_on" : "orient_off") / "out";
    transfer::runTransfer(ctx, s.photo, s.mesh, &s.camera, o, out);
    const io::Mesh m = io::readMesh(out / "shape.obj");
    const cv::Mat atlas = io::readImage(out / "shape_seat.png", {3, false});
    const int seat = m.findPart("seat");
    REQUIRE(seat >= 0);
    const double along = variationAlong(m, atlas, seat, {0, 0, 1}, {1, 0, 0});
    const double across = variationAlong(m, atlas, seat, {0, 0, 1}, {0, 1, 0});
    CAPTURE(enabled, along, across);
    REQUIRE(across > 0);
    ratio[enabled] = along / across;
  }
  WARN("stripes on the seat: variation along / across = " << ratio[1] << " (orientation from the patches), "
                                                           << ratio[0] << " (mesh up only)");
  // Along the stripes the atlas varies less than across them; with the mesh's up alone the
  // stripes run obliquely (the rectified patches keep the camera's image axes).
  CHECK(ratio[1] < 1.0);
  CHECK(ratio[1] < 0.4 * ratio[0]);
}

TEST_CASE("orientation: a part wound inward gets mirrored charts, so its texture is not mirrored", "[pipeline]") {
  // Diagonal stripes (chiral: a mirror turns "/" into "\\"). On the seat's top (UV = world
  // x, y) they run along world (1, 1). S is the same chair with the seat wound inward.
  cv::Mat stripes(96, 96, CV_32FC3);
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 96; ++x)
      stripes.at<cv::Vec3f>(y, x) = ((x + 960 - y) / 6) % 2 ? cv::Vec3f(0.85f, 0.8f, 0.7f) : cv::Vec3f(0.15f, 0.2f, 0.3f);
  const TransferScene s = transferScene(256, false, stripes);
  const io::Mesh inward = chairMesh({"seat"});
  auto& ctx = testContext();
  const geom::RasterMaps maps = geom::rasterize(ctx, inward, s.camera);
  const std::vector<char> in = transfer::inwardWoundParts(inward, maps, s.camera);
  CHECK(in[size_t(inward.findPart("seat"))] == 1);
  CHECK(in[size_t(inward.findPart("back"))] == 0);
  CHECK(transfer::inwardWoundParts(s.mesh, geom::rasterize(ctx, s.mesh, s.camera), s.camera)[size_t(s.mesh.findPart("seat"))] == 0);
  double ratio[3] = {0, 0, 0};
  for (int run = 0; run < 3; ++run) {  // 0: S wound outward; 1: inward, flip on; 2: inward, flip off
    transfer::TransferOptions o = stripeOptions();
    o.right_direction = run != 2;
    const fs::path out = freshTempDir("mirror_" + std::to_string(run)) / "out";
    transfer::runTransfer(ctx, s.photo, run == 0 ? s.mesh : inward, &s.camera, o, out);
    const io::Mesh m = io::readMesh(out / "shape.obj");
    const cv::Mat atlas = io::readImage(out / "shape_seat.png", {3, false});
    const int seat = m.findPart("seat");
    REQUIRE(seat >= 0);
    // The seat's top only (the side the photo shows).
    const double along = variationAlong(m, atlas, seat, {0, 0, 1}, cv::Vec3d(1, 1, 0) / std::sqrt(2.0), 0.44);
    const double across = variationAlong(m, atlas, seat, {0, 0, 1}, cv::Vec3d(1, -1, 0) / std::sqrt(2.0), 0.44);
    CAPTURE(run, along, across);
    REQUIRE(across > 0);
    ratio[run] = along / across;
  }
  WARN("diagonal stripes on the seat top: variation along / across the true stripes = " << ratio[0]
       << " (S wound outward), " << ratio[1] << " (inward, right-direction flip), " << ratio[2] << " (inward, winding only)");
  CHECK(ratio[0] < 0.7);
  CHECK(ratio[1] < 0.7);
  CHECK(ratio[2] > 1.0 / 0.7);
}

}  // namespace retex::test
