#include <opencv2/imgproc.hpp>

#include "imgproc/pyramid.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("pyrDown kernel matches its twin on odd sizes", "[kernel][imgproc]") {
  auto& ctx = testContext();
  for (cv::Size s : oddSizes())
    for (int ch : {1, 2, 3, 4}) {
      CAPTURE(sizeLabel(s, ch), ctx.info().name);
      cv::Mat img = randomImage(s, ch, 11 + s.area() + ch);
      cv::Mat k = pyrDown(cl::DeviceImage::upload(ctx, img)).download();
      cv::Mat t = ref::pyrDown(img);
      REQUIRE(k.size() == pyrDownSize(s));
      REQUIRE(k.size() == t.size());
      CHECK(maxAbsDiff(k, t) <= 1e-5);
    }
}

TEST_CASE("pyrUp kernel matches its twin on odd sizes, default and +-1 target sizes", "[kernel][imgproc]") {
  auto& ctx = testContext();
  for (cv::Size s : oddSizes())
    for (int ch : {1, 3, 4})
      for (cv::Size d : {cv::Size(2 * s.width, 2 * s.height), cv::Size(2 * s.width - 1, 2 * s.height + 1)}) {
        if (d.width < 1) continue;
        CAPTURE(sizeLabel(s, ch), d.width, d.height, ctx.info().name);
        cv::Mat img = randomImage(s, ch, 5 + s.area());
        cv::Mat k = pyrUp(cl::DeviceImage::upload(ctx, img), d).download();
        cv::Mat t = ref::pyrUp(img, d);
        REQUIRE(k.size() == d);
        CHECK(maxAbsDiff(k, t) <= 1e-5);
      }
}

TEST_CASE("pyrDown twin equals cv::pyrDown (same filter and borders)", "[imgproc]") {
  for (cv::Size s : {cv::Size(2, 2), cv::Size(17, 13), cv::Size(64, 48), cv::Size(101, 77)})
    for (int ch : {1, 3}) {
      CAPTURE(sizeLabel(s, ch));
      cv::Mat img = randomImage(s, ch, 3);
      cv::Mat cvout;
      cv::pyrDown(img, cvout);
      CHECK(maxAbsDiff(ref::pyrDown(img), cvout) <= 1e-5);
    }
}

TEST_CASE("pyrUp twin equals cv::pyrUp away from the right/bottom border", "[imgproc]") {
  // OpenCV's pyrUp uses its own rule on the last row/column; the interior must agree.
  cv::Mat img = randomImage({40, 30}, 3, 9);
  cv::Mat cvout;
  cv::pyrUp(img, cvout);
  cv::Mat ours = ref::pyrUp(img);
  cv::Rect inner(0, 0, cvout.cols - 2, cvout.rows - 2);
  CHECK(maxAbsDiff(ours(inner), cvout(inner)) <= 1e-5);
}

TEST_CASE("pyrDown and pyrUp keep a constant image constant", "[kernel][imgproc]") {
  auto& ctx = testContext();
  cv::Mat c(37, 23, CV_32FC3, cv::Scalar(0.25, 0.5, 0.75));
  cv::Mat down = pyrDown(cl::DeviceImage::upload(ctx, c)).download();
  cv::Mat up = pyrUp(cl::DeviceImage::upload(ctx, down), c.size()).download();
  cv::Mat expect_down(down.size(), CV_32FC3, cv::Scalar(0.25, 0.5, 0.75));
  CHECK(maxAbsDiff(down, expect_down) <= 1e-6);
  CHECK(maxAbsDiff(up, c) <= 1e-6);
}

TEST_CASE("gaussianPyramid level count, sizes and kernel-vs-twin levels", "[kernel][imgproc]") {
  auto& ctx = testContext();
  PyramidOptions po;
  po.min_size = 8;
  CHECK(pyramidLevelCount({512, 512}, po) == 7);  // 512 ... 8
  CHECK(pyramidLevelCount({5, 5}, po) == 1);
  po.levels = 3;
  CHECK(pyramidLevelCount({5, 5}, po) == 3);
  cv::Mat img = randomImage({301, 203}, 4, 77);
  po.levels = 0;
  auto levels = gaussianPyramid(cl::DeviceImage::upload(ctx, img), po);
  auto twin = ref::gaussianPyramid(img, po);
  REQUIRE(levels.size() == twin.size());
  for (size_t i = 0; i < levels.size(); ++i) {
    CAPTURE(i);
    CHECK(maxAbsDiff(levels[i].download(), twin[i]) <= 1e-5);
  }
  CHECK(levels.back().size() == cv::Size(19, 13));  // 203 -> 102 -> 51 -> 26 -> 13; the next (7) is < min_size
  PyramidOptions bad;
  bad.min_size = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  CHECK_THROWS_AS(pyrUp(levels[1], {5, 5}), InvalidArgument);
}

}  // namespace retex::test
