// Completion that continues the pattern (issue 20): the demo's chair (bundled sample, no
// ../shared/data), the source mask, the hole's region, the periodic start.
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "synth/inpaint.h"
#include "inpaint_demo_case.h"
#include "synth_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

bool knownSame(const cv::Mat& result, const cv::Mat& original, const cv::Mat& mask) {
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x)
      if (!mask.at<uchar>(y, x) && result.at<cv::Vec3f>(y, x) != original.at<cv::Vec3f>(y, x)) return false;
  return true;
}

// A grid of dark diamonds (period 14 px, turned) on a light ground with a little noise.
cv::Mat diamondGrid(cv::Size size, std::uint64_t seed) {
  cv::Mat img(size, CV_32FC3);
  const cv::Mat noise = randomImage(size, 3, seed);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const double u = (0.94 * x + 0.34 * y) / 14.0, v = (-0.34 * x + 0.94 * y) / 14.0;
      const double du = std::abs(u - std::floor(u) - 0.5), dv = std::abs(v - std::floor(v) - 0.5);
      const float d = (du + dv < 0.22) ? 0.1f : 0.85f;
      const cv::Vec3f n = noise.at<cv::Vec3f>(y, x);
      img.at<cv::Vec3f>(y, x) = cv::Vec3f(d, d * 0.95f, d * 0.9f) + 0.04f * (n - cv::Vec3f::all(0.5f));
    }
  return img;
}

}  // namespace

TEST_CASE("inpaint continues the diamond grid of the demo's chair in phase", "[pipeline][synth]") {
  auto& ctx = testContext();
  const cv::Mat photo = demoPhoto(sourceDir());
  const cv::Mat hole = demoHole(photo.size());
  // The demo's options (apps/retex/demo_pipelines.cpp): the hole's own region and the periodic start.
  InpaintOptions o;
  o.source_region = true;
  o.periodic_start = true;
  for (std::uint64_t seed : {1u, 2u}) {
    const InpaintResult r = inpaint(ctx, photo, hole, o, seed);
    const DemoFillFigures f = demoFillFigures(r.image, photo, hole);
    CAPTURE(seed, f.psnr, f.far_share, f.dark_iou);
    CHECK(knownSame(r.image, photo, hole));
    CHECK(f.psnr >= 20.0);        // issue 20 item 1 (measured 21.4-22.7 dB over seeds 1-8; Telea 9.9)
    CHECK(f.far_share < 0.01);    // no colour the hole's surroundings lack (measured 0)
    CHECK(f.dark_iou > 0.55);     // the diamonds where they were (measured 0.63-0.8; the default options 0.45 on average)
  }
}

TEST_CASE("inpaint's periodic start keeps the phase of a regular grid", "[pipeline][synth]") {
  auto& ctx = testContext();
  const cv::Mat img = diamondGrid({101, 87}, 4);
  cv::Mat hole = cv::Mat::zeros(img.size(), CV_8UC1);
  cv::ellipse(hole, {50, 44}, {19, 13}, 20, 0, 360, cv::Scalar(255), cv::FILLED);
  InpaintOptions o;
  o.periodic_start = true;
  const InpaintResult r = inpaint(ctx, img, hole, o, 3);
  CHECK(knownSame(r.image, img, hole));
  const DemoFillFigures f = demoFillFigures(r.image, img, hole);
  CAPTURE(f.psnr, f.dark_iou);
  CHECK(f.psnr > 18.0);
  CHECK(f.dark_iou > 0.6);
  // The whole-pipeline twin runs the same periodic start (and the region, below).
  o.source_region = true;
  const InpaintResult k = inpaint(ctx, img, hole, o, 3), t = ref::inpaint(img, hole, o, 3);
  cv::Mat d;
  cv::absdiff(k.image, t.image, d);
  const double mean_hole_diff = cv::mean(d, hole)[0];
  CAPTURE(mean_hole_diff);
  CHECK(mean_hole_diff <= 1e-3);
}

TEST_CASE("inpaint copies only from the source mask", "[pipeline][synth]") {
  auto& ctx = testContext();
  const cv::Mat img = generatedTexture({73, 61}, 6);
  cv::Mat hole = cv::Mat::zeros(img.size(), CV_8UC1);
  hole(cv::Rect(40, 20, 18, 16)).setTo(255);
  cv::Mat allowed = cv::Mat::zeros(img.size(), CV_8UC1);
  allowed(cv::Rect(0, 0, 36, 61)).setTo(255);  // the left half only
  InpaintGuides g;
  g.source_mask = allowed;
  InpaintOptions o;
  for (bool relabel : {true, false}) {
    CAPTURE(relabel);
    o.relabel = relabel;
    const InpaintResult r = inpaint(ctx, img, hole, o, 2, {}, g);
    CHECK(knownSame(r.image, img, hole));
    for (int y = 0; y < hole.rows; ++y)
      for (int x = 0; x < hole.cols; ++x)
        if (hole.at<uchar>(y, x)) {
          const cv::Vec2i m = r.nnf.match.at<cv::Vec2i>(y, x);
          REQUIRE(m[0] >= 3);
          REQUIRE(m[0] + 3 < 36);  // the whole patch in the allowed part
        }
  }
  // Bad masks: wrong size or type, nothing copyable.
  g.source_mask = cv::Mat::zeros(10, 10, CV_8UC1);
  CHECK_THROWS_AS(inpaint(ctx, img, hole, o, 2, {}, g), InvalidInput);
  g.source_mask = cv::Mat(img.size(), CV_32FC1, cv::Scalar(1));
  CHECK_THROWS_AS(inpaint(ctx, img, hole, o, 2, {}, g), InvalidInput);
  g.source_mask = cv::Mat::zeros(img.size(), CV_8UC1);
  CHECK_THROWS_AS(inpaint(ctx, img, hole, o, 2, {}, g), InvalidInput);
  o.region_clusters = 1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o.region_clusters = 17;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

TEST_CASE("holeRegionMask keeps the texture around the hole and leaves out another one", "[synth]") {
  // Left: a grid; right: flat brown. The hole lies in the grid.
  cv::Mat img = diamondGrid({120, 80}, 2);
  img(cv::Rect(80, 0, 40, 80)).setTo(cv::Scalar(0.45, 0.3, 0.15));
  cv::Mat hole = cv::Mat::zeros(img.size(), CV_8UC1);
  hole(cv::Rect(25, 30, 20, 20)).setTo(255);
  const cv::Mat r = holeRegionMask(img, hole, 4, 1);
  REQUIRE(r.size() == img.size());
  REQUIRE(r.type() == CV_8UC1);
  CHECK(cv::countNonZero(r & hole) == 0);
  const double grid = cv::countNonZero(r(cv::Rect(0, 0, 70, 80))) / double(70 * 80 - 400);
  const double brown = cv::countNonZero(r(cv::Rect(90, 0, 30, 80))) / double(30 * 80);
  CAPTURE(grid, brown);
  CHECK(grid > 0.8);
  CHECK(brown < 0.05);
  CHECK_THROWS_AS(holeRegionMask(img, cv::Mat::zeros(img.size(), CV_8UC1), 4, 1), InvalidInput);
  CHECK_THROWS_AS(holeRegionMask(img, hole, 1, 1), InvalidArgument);
}

}  // namespace retex::test
