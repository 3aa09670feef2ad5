// Stage 6: the exemplar is checked to be texture (stationarity.h).
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "pipelines/transfer/stationarity.h"

namespace retex::test {

namespace {

// 64 x 48 raster maps of a plane at depth 2 whose columns x >= 40 jump to depth 2.5 (an
// occluding edge), all one part, normal +z; the mask covers everything.
geom::RasterMaps steppedMaps() {
  geom::RasterMaps m;
  m.depth = cv::Mat(48, 64, CV_32F, cv::Scalar(2.0f));
  m.depth.colRange(40, 64).setTo(2.5f);
  m.face = cv::Mat(48, 64, CV_32S, cv::Scalar(0));
  m.part = cv::Mat(48, 64, CV_32S, cv::Scalar(0));
  m.face_normal = cv::Mat(48, 64, CV_32FC3, cv::Scalar(0, 0, 1));
  return m;
}

// A patch whose texel (x, y) reads photo pixel (x + 4, y + 4): a `w` x `h` checker of
// period 6 (stationary) with an optional dark band over texel columns [band, band + 10).
transfer::Patch checkerPatch(int w, int h, int band = -1) {
  transfer::Patch p;
  p.image = cv::Mat(h, w, CV_32FC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float v = ((x / 3 + y / 3) % 2) ? 0.8f : 0.4f;
      const float k = band >= 0 && x >= band && x < band + 10 ? 0.15f : 1.0f;
      p.image.at<cv::Vec3f>(y, x) = cv::Vec3f::all(v * k);
    }
  p.mask = cv::Mat(h, w, CV_8UC1, cv::Scalar(255));
  p.source = cv::Mat(h, w, CV_32FC2);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) p.source.at<cv::Vec2f>(y, x) = {float(x + 4), float(y + 4)};
  return p;
}

}  // namespace

TEST_CASE("stationarity: texels near a depth step are cut off, a clean exemplar is kept", "[pipeline]") {
  const geom::RasterMaps maps = steppedMaps();
  const cv::Mat mask(48, 64, CV_8UC1, cv::Scalar(255));
  transfer::StationarityOptions o;
  o.mean_tolerance = 0;  // only the discontinuities
  const cv::Mat disc = transfer::discontinuityMap(maps, mask, o);
  // The step lies between columns 39 and 40; with a 3 px margin columns 36..43 are marked
  // (and the photo's border, where the mask ends).
  CHECK(disc.at<uchar>(20, 39) == 255);
  CHECK(disc.at<uchar>(20, 42) == 255);
  CHECK(disc.at<uchar>(20, 20) == 0);
  CHECK(disc.at<uchar>(20, 34) == 0);

  // A 30 x 30 exemplar reading columns 4..33: clean.
  const transfer::StationarityCheck clean = transfer::checkStationarity(checkerPatch(30, 30), disc, o);
  CHECK(clean.action == "clean");
  CHECK(clean.near_discontinuity == 0);

  // A 44 x 30 exemplar reading columns 4..47 crosses the step: cropped to the columns left of
  // it (texels 0..31, photo 4..35), or kept whole where the crop would be too small.
  const transfer::Patch wide = checkerPatch(44, 30);
  const transfer::StationarityCheck c = transfer::checkStationarity(wide, disc, o);
  CHECK(c.near_discontinuity > 0);
  REQUIRE(c.action == "cropped");
  CHECK(c.crop.x + c.crop.width <= 32);
  CHECK(std::min(c.crop.width, c.crop.height) >= 24);
  const transfer::Patch cropped = transfer::cropPatch(wide, c.crop, 10.0);
  CHECK(cropped.image.size() == c.crop.size());
  CHECK(cropped.source.at<cv::Vec2f>(0, 0)[0] == Approx(4 + c.crop.x));
  CHECK(cropped.origin.x == Approx(c.crop.x / 10.0));
  // No texel of the crop reads a marked pixel.
  const transfer::StationarityCheck again = transfer::checkStationarity(cropped, disc, o);
  CHECK(again.action == "clean");

  // Too little left after a crop: the contaminated texels become holes.
  o.min_side = 40;
  const transfer::StationarityCheck h = transfer::checkStationarity(wide, disc, o);
  CHECK(h.action == "holes");
  CHECK(cv::countNonZero(h.contaminated) == h.near_discontinuity);
}

TEST_CASE("stationarity: a dark band (a gap, a cast shadow) fails the homogeneity test", "[pipeline]") {
  const geom::RasterMaps maps = steppedMaps();
  const cv::Mat mask(48, 64, CV_8UC1, cv::Scalar(255));
  transfer::StationarityOptions o;
  const cv::Mat disc = transfer::discontinuityMap(maps, mask, o);
  const transfer::StationarityCheck plain = transfer::checkStationarity(checkerPatch(30, 30), disc, o);
  CHECK(plain.inhomogeneous == 0);  // a stationary checker passes
  const transfer::StationarityCheck band = transfer::checkStationarity(checkerPatch(30, 30, 20), disc, o);
  CHECK(band.inhomogeneous > 0);
  CHECK(band.action != "clean");
  // The texels well left of the band are not flagged.
  CHECK(band.contaminated.at<uchar>(15, 2) == 0);
  CHECK(band.contaminated.at<uchar>(15, 26) == 255);
}

TEST_CASE("stationarity: options and inputs are checked", "[pipeline]") {
  transfer::StationarityOptions o;
  o.depth_jump = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.mean_tolerance = 1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.crease_degrees = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  geom::RasterMaps m = steppedMaps();
  m.face_normal = cv::Mat();
  CHECK_THROWS_AS(transfer::discontinuityMap(m, cv::Mat(48, 64, CV_8UC1, cv::Scalar(255))), InvalidInput);
  CHECK_THROWS_AS(transfer::discontinuityMap(steppedMaps(), cv::Mat(10, 10, CV_8UC1)), InvalidInput);
  CHECK_THROWS_AS(transfer::checkStationarity(transfer::Patch{}, cv::Mat(48, 64, CV_8UC1, cv::Scalar(0))), InvalidInput);
}

}  // namespace retex::test
