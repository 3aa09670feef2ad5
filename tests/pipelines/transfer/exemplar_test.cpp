// Stage 6: the reference extended through S's flattening (exemplar.h) and the shading
// validation of the base texture (base_texture.h, slowVariation).
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "pipelines/transfer/base_texture.h"
#include "pipelines/transfer/exemplar.h"
#include "pipelines/transfer/illumination.h"
#include "pipelines/transfer/patches.h"
#include "pipelines/transfer/transfer_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("exemplar: a small patch on a cylinder is extended isometrically through the mesh", "[pipeline]") {
  // A cylinder (r = 0.5) textured by arc length: checks of 4/64 = 0.0625 world units. η = 5°
  // bounds every planar patch across the curvature; the extension follows the surface.
  const io::Mesh cyl = cylinderMesh(0.5f, 0.5f, 128);
  const geom::Camera cam = cylinderCamera();
  const geom::RasterMaps maps = geom::rasterize(testContext(), cyl, cam);
  const cv::Mat mask = maps.face >= 0;
  const cv::Mat photo = albedoFromUv(maps, checkerboard(32, 4), 64);
  const transfer::PatchSet set = transfer::extractPatches(photo, mask, maps, cam, {});
  const transfer::Patch* ref = nullptr;
  for (const auto& p : set.patches)
    if (p.part == 0 && (!ref || p.square.area() > ref->square.area())) ref = &p;
  REQUIRE(ref);
  const transfer::SurfaceView sv{&cyl, &maps, &cam, &photo, &mask, set.texels_per_unit};
  transfer::ExemplarOptions o;
  o.min_side = 1000;  // always extend here
  const transfer::ExtendedExemplar e = transfer::extendExemplar(*ref, sv, o);
  const double expected = 0.0625 * set.texels_per_unit;
  const double along_x = runLength(e.patch.image, e.patch.mask, true), along_y = runLength(e.patch.image, e.patch.mask, false);
  CAPTURE(e.reason, ref->image.size(), e.patch.image.size(), e.region_faces, e.chart_faces, expected, along_x, along_y);
  REQUIRE(e.used);
  CHECK(std::min(e.patch.image.cols, e.patch.image.rows) >= std::min(ref->image.cols, ref->image.rows) + o.min_gain);
  CHECK(cv::countNonZero(e.patch.mask) == int(e.patch.mask.total()));  // the crop is hole-free
  // Square checks of the true size along both axes, although the surface turns by far more
  // than η across the exemplar.
  CHECK(along_x == Approx(expected).epsilon(0.1));
  CHECK(along_y == Approx(expected).epsilon(0.1));
  // The extension continues the reference: its source map at the reference's seed pixel.
  CHECK(e.patch.axis_x == ref->axis_x);
  // Not extended when the reference is large enough, nor without a surface.
  transfer::ExemplarOptions big = o;
  big.min_side = 1;
  CHECK_FALSE(transfer::extendExemplar(*ref, sv, big).used);
  CHECK_FALSE(transfer::extendExemplar(*ref, {}, o).used);
  transfer::ExemplarOptions bad = o;
  bad.normal_degrees = 90;
  CHECK_THROWS_AS(transfer::extendExemplar(*ref, sv, bad), InvalidArgument);
}

TEST_CASE("exemplar: slow variation grows with a shading gradient left in", "[pipeline]") {
  const cv::Mat tex = checkerboard(96, 4);
  cv::Mat ramp(tex.size(), CV_32FC3);
  for (int y = 0; y < ramp.rows; ++y)
    for (int x = 0; x < ramp.cols; ++x) ramp.at<cv::Vec3f>(y, x) = cv::Vec3f::all(0.4f + 0.6f * x / ramp.cols);
  const cv::Mat lit = transfer::linearToSrgb(transfer::srgbToLinear(tex).mul(ramp));
  const cv::Mat valid(tex.size(), CV_8UC1, cv::Scalar(255));
  const double flat = transfer::slowVariation(tex, valid, 16), shaded = transfer::slowVariation(lit, valid, 16);
  CAPTURE(flat, shaded);
  CHECK(flat < 0.1);  // the texture itself leaves a little (truncated windows at the border)
  CHECK(shaded > 2.5 * flat);
  CHECK(shaded > 0.1);
  CHECK(transfer::slowVariation(tex, cv::Mat::zeros(tex.size(), CV_8UC1), 16) == 0);
}

}  // namespace retex::test
