// lib/vision/object_mask: the object mask of a photo from alpha or a uniform background.
#include <catch2/catch.hpp>

#include "core/error.h"
#include "geom/scene_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"
#include "vision/object_mask.h"

namespace retex::test {

namespace {

// The test chair seen by sceneCamera(size): a checker of two browns by UV under Lambert
// light, alpha = coverage (CV_32FC4).
cv::Mat chairPhoto(int size) {
  const geom::RasterMaps maps = geom::rasterize(testContext(), chairMesh(), sceneCamera(size));
  cv::Vec3f light(0.3f, -0.5f, 0.8f);
  light /= float(cv::norm(light));
  const cv::Mat shade = lambert(maps, light, 0.3f);
  cv::Mat photo(maps.depth.size(), CV_32FC4, cv::Scalar::all(0));
  for (int y = 0; y < photo.rows; ++y)
    for (int x = 0; x < photo.cols; ++x) {
      if (maps.face.at<int>(y, x) < 0) continue;
      const cv::Vec2f uv = maps.uv.at<cv::Vec2f>(y, x);
      const bool dark = (int(std::floor(uv[0] * 12)) + int(std::floor(uv[1] * 12))) % 2 != 0;
      const cv::Vec3f c = (dark ? cv::Vec3f(0.38f, 0.26f, 0.15f) : cv::Vec3f(0.62f, 0.45f, 0.28f)) * shade.at<float>(y, x);
      photo.at<cv::Vec4f>(y, x) = {c[0], c[1], c[2], 1.0f};
    }
  return photo;
}

}  // namespace

TEST_CASE("object mask from alpha or a uniform background", "[pipeline]") {
  const cv::Mat photo = chairPhoto(128);
  const cv::Mat a = vision::objectMask(photo);
  std::vector<cv::Mat> ch;
  cv::split(photo, ch);
  const cv::Mat truth = ch[3] > 0.5f;
  CHECK(cv::countNonZero(a != truth) == 0);
  // The same photo composited on white, without alpha.
  cv::Mat rgb(photo.size(), CV_32FC3);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      const cv::Vec4f p = photo.at<cv::Vec4f>(y, x);
      rgb.at<cv::Vec3f>(y, x) = p[3] > 0.5f ? cv::Vec3f(p[0], p[1], p[2]) : cv::Vec3f(1, 1, 1);
    }
  const cv::Mat b = vision::objectMask(rgb);
  const double iou = double(cv::countNonZero(b & truth)) / cv::countNonZero(b | truth);
  CAPTURE(iou);
  CHECK(iou > 0.9);
}

TEST_CASE("object mask rejects a photo without alpha on a cluttered background", "[pipeline]") {
  cv::Mat noise(64, 64, CV_32FC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(1));
  CHECK_THROWS_AS(vision::objectMask(noise), InvalidInput);
  CHECK_THROWS_AS(vision::objectMask(cv::Mat(64, 64, CV_32FC3, cv::Scalar::all(0.5))), InvalidInput);  // empty mask
  CHECK_THROWS_AS(vision::objectMask(cv::Mat(8, 8, CV_32FC1, cv::Scalar(0))), InvalidInput);
}

}  // namespace retex::test
