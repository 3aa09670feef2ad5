// Stage 6 (first half): trustable 20x20 cells of a group's largest patch.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/image.h"
#include "pipelines/transfer/trust.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

cv::Mat rotatedCrop(const cv::Mat& tex, cv::Point2d at, double degrees, int size, float gain) {
  const double r = degrees * CV_PI / 180, c = std::cos(r), s = std::sin(r), h = (size - 1) / 2.0;
  const cv::Matx23d m(c, -s, at.x - (c * h - s * h), s, c, at.y - (s * h + c * h));
  cv::Mat out;
  cv::warpAffine(tex, out, m, cv::Size(size, size), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  return out * gain;
}

}  // namespace

TEST_CASE("a highlight on the largest patch is marked untrusted, the rest trusted", "[pipeline][data]") {
  RETEX_REQUIRE_DATA(data, "textures/blender_archimesh_fabric_diffuse.png");
  const cv::Mat tex = io::readImage(data / "textures" / "blender_archimesh_fabric_diffuse.png", {.channels = 3});
  const cv::Point2d blob(60, 60);
  const double radius = 18;
  cv::Mat ref = rotatedCrop(tex, {250, 250}, 0, 160, 1.0f);
  for (int y = 0; y < ref.rows; ++y)
    for (int x = 0; x < ref.cols; ++x) {
      const double d2 = (x - blob.x) * (x - blob.x) + (y - blob.y) * (y - blob.y);
      ref.at<cv::Vec3f>(y, x) += cv::Vec3f::all(float(0.45 * std::exp(-d2 / (2 * radius * radius))));
    }
  const cv::Mat full(160, 160, CV_8UC1, cv::Scalar(255)), part(120, 120, CV_8UC1, cv::Scalar(255));
  std::vector<transfer::PreparedPatch> group;
  group.push_back(transfer::preparePatch(rotatedCrop(tex, {215, 215}, 0, 120, 0.8f), part));
  group.push_back(transfer::preparePatch(ref, full));  // the largest: the reference
  group.push_back(transfer::preparePatch(rotatedCrop(tex, {245, 205}, 20, 120, 1.1f), part));
  group.push_back(transfer::preparePatch(rotatedCrop(tex, {205, 245}, -35, 120, 0.9f), part));
  const transfer::TrustResult t = transfer::trustableRegions(group);
  REQUIRE(t.reference == 1);
  REQUIRE(t.registrations.size() == 3);
  for (const auto& r : t.registrations) CHECK(r.success);
  int near_total = 0, near_untrusted = 0, far_total = 0, far_trusted = 0;
  for (int cy = 0; cy < t.difference.rows; ++cy)
    for (int cx = 0; cx < t.difference.cols; ++cx) {
      const float d = t.difference.at<float>(cy, cx);
      if (!std::isfinite(d)) continue;  // uncovered
      const double dist = std::hypot(cx * 20 + 9.5 - blob.x, cy * 20 + 9.5 - blob.y);
      const bool trusted = t.trusted.at<uchar>(cy * 20 + 10, cx * 20 + 10) != 0;
      if (dist < radius) {
        ++near_total;
        near_untrusted += !trusted;
      } else if (dist > radius + 40) {
        ++far_total;
        far_trusted += trusted;
      }
    }
  CAPTURE(t.cells, t.trusted_cells, t.uncovered_cells, near_total, near_untrusted, far_total, far_trusted);
  REQUIRE(near_total >= 1);
  REQUIRE(far_total >= 4);
  CHECK(near_untrusted == near_total);
  CHECK(far_trusted >= 0.9 * far_total);
  CHECK(t.cells == 64);
}

TEST_CASE("a group of one patch trusts everything, bad options are rejected", "[pipeline]") {
  cv::Mat img(50, 50, CV_32FC3, cv::Scalar::all(0.5)), mask(50, 50, CV_8UC1, cv::Scalar(255));
  const transfer::TrustResult t = transfer::trustableRegions({transfer::preparePatch(img, mask)});
  CHECK(t.reference == 0);
  CHECK(cv::countNonZero(t.trusted) == 2500);
  CHECK(t.uncovered_cells == t.cells);
  transfer::TrustOptions strict;
  strict.uncovered_trusted = false;
  CHECK(cv::countNonZero(transfer::trustableRegions({transfer::preparePatch(img, mask)}, strict).trusted) == 0);
  CHECK_THROWS_AS(transfer::trustableRegions({}), InvalidInput);
  transfer::TrustOptions bad;
  bad.tolerance = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
}

}  // namespace retex::test
