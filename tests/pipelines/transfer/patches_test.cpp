// Stage 2: geometry-guided patch extraction and rectification.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "geom/views.h"
#include "pipelines/transfer/patches.h"
#include "pipelines/transfer/transfer_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

struct Scene {
  geom::Camera camera;
  geom::RasterMaps maps;
  cv::Mat photo, mask;
};

Scene sceneOf(const io::Mesh& mesh, const geom::Camera& camera, const cv::Mat& texture, double texels_per_uv) {
  Scene s;
  s.camera = camera;
  s.maps = geom::rasterize(testContext(), mesh, camera);
  s.mask = s.maps.face >= 0;
  s.photo = albedoFromUv(s.maps, texture, texels_per_uv);
  return s;
}

geom::Camera viewOf(const io::Mesh& mesh, int index, int size) {
  geom::ViewOptions vo;
  vo.width = vo.height = size;
  vo.up = {0, 0, 1};
  return geom::viewCamera(mesh, index, vo);
}

// Largest minus smallest angle (degrees) between the face normals inside a square.
double normalSpread(const geom::RasterMaps& maps, const cv::Rect& r, const cv::Vec3d& ref) {
  double worst = 0;
  for (int y = r.y; y < r.br().y; ++y)
    for (int x = r.x; x < r.br().x; ++x) {
      const cv::Vec3f n = maps.normal.at<cv::Vec3f>(y, x);
      worst = std::max(worst, std::acos(std::clamp(double(n.dot(cv::Vec3f(ref))), -1.0, 1.0)) * 180 / CV_PI);
    }
  return worst;
}

}  // namespace

TEST_CASE("patches on a box lie on single faces", "[pipeline]") {
  // One part for the whole box: only the normal / plane criteria keep patches on one side.
  const io::Mesh box = boxesMesh({{"box", {-0.5f, -0.4f, -0.3f}, {0.5f, 0.4f, 0.3f}}});
  const Scene s = sceneOf(box, viewOf(box, 45, 256), checkerboard(32, 4), 64);
  const transfer::PatchSet set = transfer::extractPatches(s.photo, s.mask, s.maps, s.camera);
  CAPTURE(set.seeds, set.grown, set.patches.size(), set.texels_per_unit);
  REQUIRE(set.patches.size() >= 3);
  std::set<int> faces_hit;
  for (const transfer::Patch& p : set.patches) {
    CHECK(p.square.area() > 400);
    // Every pixel of the square shows the same box side (two triangles = one side).
    std::set<int> sides;
    for (int y = p.square.y; y < p.square.br().y; ++y)
      for (int x = p.square.x; x < p.square.br().x; ++x) sides.insert(s.maps.face.at<int>(y, x) / 2);
    CHECK(sides.size() == 1);
    faces_hit.insert(*sides.begin());
    CHECK(normalSpread(s.maps, p.square, p.normal) < 1.0);
    CHECK(p.image.rows > 0);
    // The rectified mask covers the unfolded quad: its area at the patch set's texel density.
    CHECK(cv::countNonZero(p.mask) == Approx(p.area_world * set.texels_per_unit * set.texels_per_unit).epsilon(0.1));
  }
  CHECK(faces_hit.size() == 3);  // a corner view shows three sides, each gets patches
}

TEST_CASE("patches on a cylinder respect the normal threshold", "[pipeline]") {
  const io::Mesh cyl = cylinderMesh(0.5f, 0.5f, 128);
  const geom::Camera cam = cylinderCamera();
  const Scene s = sceneOf(cyl, cam, checkerboard(32, 4), 64);
  transfer::PatchOptions opt;
  const transfer::PatchSet set = transfer::extractPatches(s.photo, s.mask, s.maps, s.camera, opt);
  REQUIRE(!set.patches.empty());
  int side = 0;
  for (const transfer::Patch& p : set.patches) {
    CHECK(normalSpread(s.maps, p.square, p.normal) <= opt.normal_degrees + 0.01);
    side += p.part == 0;
  }
  CAPTURE(set.patches.size(), side);
  CHECK(side > 0);
  // A stricter η gives smaller squares on the curved side.
  transfer::PatchOptions strict = opt;
  strict.normal_degrees = 2.0;
  strict.min_area = 25;
  const transfer::PatchSet tight = transfer::extractPatches(s.photo, s.mask, s.maps, s.camera, strict);
  int max_loose = 0, max_tight = 0;
  for (const auto& p : set.patches) max_loose = std::max(max_loose, p.part == 0 ? p.square.width : 0);
  for (const auto& p : tight.patches) max_tight = std::max(max_tight, p.part == 0 ? p.square.width : 0);
  CHECK(max_tight < max_loose);
}

TEST_CASE("rectified patches of an oblique checkerboard plane have square checks", "[pipeline]") {
  io::MeshData d;
  d.part_names = {"plane"};
  for (auto [x, y] : {std::pair{-1.f, -1.f}, {1.f, -1.f}, {1.f, 1.f}, {-1.f, 1.f}}) {
    d.positions.push_back({x, y, 0});
    d.uvs.push_back({x, y});
  }
  d.addFace({0, 1, 2}, 0, {0, 1, 2});
  d.addFace({0, 2, 3}, 0, {0, 2, 3});
  const io::Mesh plane = io::buildMesh(d, {}, "plane");
  // Seen 60 degrees off its normal: checks are foreshortened 2:1 in the photo.
  const double el = 60 * CV_PI / 180, dist = 3.5;
  geom::Camera cam = geom::lookAt({0, -dist * std::sin(el), dist * std::cos(el)}, {0, 0, 0}, {0, 1, 0});
  cam.width = cam.height = 320;
  const double f = 160 / std::tan(20 * CV_PI / 180);
  cam.K = cv::Matx33d(f, 0, 160, 0, f, 160, 0, 0, 1);
  const Scene s = sceneOf(plane, cam, checkerboard(64, 8), 64);  // check = 8/64 = 0.125 world units
  transfer::PatchOptions opt;
  opt.texels_per_unit = 160;  // 20 texels per check
  const transfer::PatchSet set = transfer::extractPatches(s.photo, s.mask, s.maps, s.camera, opt);
  REQUIRE(!set.patches.empty());
  CHECK(set.texels_per_unit == 160);
  const transfer::Patch& p = set.patches.front();
  // Mean run length of the thresholded checks along rows and along columns.
  const double along_x = runLength(p.image, p.mask, true), along_y = runLength(p.image, p.mask, false);
  CAPTURE(p.square, p.image.size(), along_x, along_y);
  CHECK(along_x == Approx(20).epsilon(0.1));
  CHECK(along_y == Approx(20).epsilon(0.1));
  // The photo itself is foreshortened (this is what rectification undoes).
  CHECK(p.square.width > 21);
}

TEST_CASE("patch extraction rejects mismatched inputs", "[pipeline]") {
  transfer::PatchOptions bad;
  bad.normal_degrees = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  const io::Mesh box = boxesMesh({{"box", {-0.5f, -0.4f, -0.3f}, {0.5f, 0.4f, 0.3f}}});
  const Scene s = sceneOf(box, viewOf(box, 45, 64), checkerboard(32, 4), 64);
  cv::Mat small(32, 32, CV_32FC3, cv::Scalar::all(0.5));
  CHECK_THROWS_AS(transfer::extractPatches(small, s.mask, s.maps, s.camera), InvalidInput);
}

}  // namespace retex::test
