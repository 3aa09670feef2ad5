#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "imgproc/resample.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {
// Random coordinates covering the image and a margin outside it, with some NaNs.
cv::Mat randomMap(cv::Size dst, cv::Size src, std::uint64_t seed) {
  cv::Mat map(dst, CV_32FC2);
  cv::RNG rng(seed);
  for (int y = 0; y < dst.height; ++y)
    for (int x = 0; x < dst.width; ++x) {
      float mx = rng.uniform(-3.0f, src.width + 3.0f), my = rng.uniform(-3.0f, src.height + 3.0f);
      if (rng.uniform(0, 50) == 0) mx = std::numeric_limits<float>::quiet_NaN();
      map.at<cv::Vec2f>(y, x) = {mx, my};
    }
  return map;
}
}  // namespace

TEST_CASE("remapBilinear kernel matches its twin for every border mode on odd sizes", "[kernel][imgproc]") {
  auto& ctx = testContext();
  for (cv::Size s : oddSizes())
    for (int ch : {1, 3, 4})
      for (Border b : {Border::Constant, Border::Replicate, Border::Reflect101}) {
        CAPTURE(sizeLabel(s, ch), static_cast<int>(b), ctx.info().name);
        cv::Mat img = randomImage(s, ch, 100 + ch);
        cv::Size dsize(std::max(1, s.height), std::max(1, s.width));  // transposed size: map size != source size
        cv::Mat map = randomMap(dsize, s, 7 + s.area());
        RemapOptions ro;
        ro.border = b;
        ro.border_value = cv::Scalar(0.1, 0.2, 0.3, 0.4);
        cv::Mat k = remapBilinear(cl::DeviceImage::upload(ctx, img), cl::DeviceImage::upload(ctx, map), ro).download();
        cv::Mat t = ref::remapBilinear(img, map, ro);
        REQUIRE(k.size() == dsize);
        REQUIRE(k.channels() == ch);
        CHECK(maxAbsDiff(k, t) <= 1e-5);
      }
}

TEST_CASE("remapBilinear: identity, half-pixel shift and non-finite coordinates", "[kernel][imgproc]") {
  auto& ctx = testContext();
  cv::Mat img = randomImage({19, 11}, 3, 1);
  cv::Mat id(img.size(), CV_32FC2), half(img.size(), CV_32FC2);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      id.at<cv::Vec2f>(y, x) = {float(x), float(y)};
      half.at<cv::Vec2f>(y, x) = {x + 0.5f, float(y)};
    }
  half.at<cv::Vec2f>(3, 4) = {std::numeric_limits<float>::infinity(), 2.0f};
  auto d_img = cl::DeviceImage::upload(ctx, img);
  CHECK(maxAbsDiff(remapBilinear(d_img, cl::DeviceImage::upload(ctx, id)).download(), img) <= 1e-6);
  RemapOptions ro;
  ro.border = Border::Replicate;
  ro.border_value = cv::Scalar(9, 9, 9);
  cv::Mat h = remapBilinear(d_img, cl::DeviceImage::upload(ctx, half), ro).download();
  cv::Vec3f expect = 0.5f * (img.at<cv::Vec3f>(5, 2) + img.at<cv::Vec3f>(5, 3));
  CHECK(cv::norm(h.at<cv::Vec3f>(5, 2) - expect) < 1e-6);
  CHECK(h.at<cv::Vec3f>(3, 4) == cv::Vec3f(9, 9, 9));  // inf coordinate -> border value even when replicating
  CHECK(h.at<cv::Vec3f>(0, 18) == img.at<cv::Vec3f>(0, 18));  // replicate at the right edge
}

TEST_CASE("remapBilinear twin agrees with cv::remap (which quantizes to 1/32 pixel)", "[imgproc]") {
  cv::Mat img(64, 64, CV_32FC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      img.at<cv::Vec3f>(y, x) = {0.5f + 0.5f * std::sin(x * 0.2f), 0.5f + 0.5f * std::cos(y * 0.15f),
                                 float(x + y) / 128.0f};
  cv::Mat map = randomMap({50, 40}, img.size(), 3);
  for (auto [ours, theirs] : {std::pair{Border::Constant, cv::BORDER_CONSTANT},
                              std::pair{Border::Replicate, cv::BORDER_REPLICATE},
                              std::pair{Border::Reflect101, cv::BORDER_REFLECT_101}}) {
    cv::Mat m = map.clone();
    m.forEach<cv::Vec2f>([](cv::Vec2f& p, const int*) {
      if (!std::isfinite(p[0])) p[0] = 5.0f;  // OpenCV has no "no sample" marker
    });
    RemapOptions ro;
    ro.border = ours;
    cv::Mat cvout;
    cv::remap(img, cvout, m, cv::noArray(), cv::INTER_LINEAR, theirs, cv::Scalar::all(0));
    CAPTURE(static_cast<int>(ours));
    CHECK(maxAbsDiff(ref::remapBilinear(img, m, ro), cvout) <= 0.02);
  }
}

TEST_CASE("remapBilinear rejects a map without 2 channels", "[kernel][imgproc]") {
  auto& ctx = testContext();
  auto img = cl::DeviceImage::upload(ctx, randomImage({4, 4}, 1, 1));
  CHECK_THROWS_AS(remapBilinear(img, img), InvalidInput);
}

}  // namespace retex::test
