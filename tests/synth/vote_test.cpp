#include "synth/vote.h"
#include "synth_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A random field into a source of `s` (centres in the centre range of patch p), random
// distances, some pixels unmatched.
NnfMat randomField(cv::Size target, cv::Size s, int p, std::uint64_t seed, double unmatched) {
  cv::RNG rng(seed);
  const int r = p / 2;
  NnfMat f;
  f.match.create(target, CV_32SC2);
  f.distance.create(target, CV_32FC1);
  for (int y = 0; y < target.height; ++y)
    for (int x = 0; x < target.width; ++x) {
      if (rng.uniform(0.0, 1.0) < unmatched) {
        f.match.at<cv::Vec2i>(y, x) = {-1, -1};
        f.distance.at<float>(y, x) = 0;
        continue;
      }
      f.match.at<cv::Vec2i>(y, x) = {rng.uniform(r, s.width - r), rng.uniform(r, s.height - r)};
      f.distance.at<float>(y, x) = rng.uniform(0.0f, 20000.0f);
    }
  return f;
}

}  // namespace

TEST_CASE("vote kernel matches its twin on odd sizes, patch sizes, channels, masks", "[kernel][synth]") {
  auto& ctx = testContext();
  for (cv::Size t : oddSizes())
    for (int p : {1, 3, 7}) {
      const int ch = (t.area() + p) % 4 + 1;
      const cv::Size s(std::max(p, 23), std::max(p, 19));
      CAPTURE(sizeLabel(t, ch), p, ctx.info().name);
      const cv::Mat src = randomImage(s, ch, 3 + p);
      const cv::Mat base = randomImage(t, ch, 5 + p);
      const NnfMat f = randomField(t, s, p, 7 + t.area(), 0.2);
      cv::Mat mask = randomImage(t, 1, 9) > 0.3f;
      for (bool masked : {false, true}) {
        VoteOptions o;
        o.patch_size = p;
        o.weight_power = masked ? 0.6f : 0.0f;
        CAPTURE(masked);
        const cl::DeviceImage ds = cl::DeviceImage::upload(ctx, src), db = cl::DeviceImage::upload(ctx, base);
        const Nnf df = Nnf::upload(ctx, f);
        cl::Buffer dm = uploadByteMask(ctx, mask);
        const cv::Mat k = vote(ds, df, o, &db, masked ? &dm : nullptr).download();
        const cv::Mat twin = ref::vote(src, f, o, base, masked ? mask : cv::Mat());
        REQUIRE(k.size() == t);
        CHECK(maxAbsDiff(k, twin) <= 1e-5);
      }
    }
}

TEST_CASE("vote of an identity field reproduces the source, patch 1 copies matches", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat src = randomImage({40, 30}, 3, 1);
  const int p = 7, r = 3;
  NnfMat f;
  f.match.create(src.size(), CV_32SC2);
  f.distance = cv::Mat::zeros(src.size(), CV_32FC1);
  for (int y = 0; y < src.rows; ++y)
    for (int x = 0; x < src.cols; ++x)
      f.match.at<cv::Vec2i>(y, x) = {std::clamp(x, r, src.cols - 1 - r), std::clamp(y, r, src.rows - 1 - r)};
  VoteOptions o;
  o.patch_size = p;
  const cv::Mat k = vote(cl::DeviceImage::upload(ctx, src), Nnf::upload(ctx, f), o).download();
  // Interior pixels: every covering patch puts the pixel itself there.
  const cv::Rect inner(2 * r, 2 * r, src.cols - 4 * r, src.rows - 4 * r);
  CHECK(maxAbsDiff(k(inner), src(inner)) <= 1e-6);
  o.patch_size = 1;
  const cv::Mat c = vote(cl::DeviceImage::upload(ctx, src), Nnf::upload(ctx, f), o).download();
  for (int y = 0; y < src.rows; y += 7)
    for (int x = 0; x < src.cols; x += 5) {
      const cv::Vec2i m = f.match.at<cv::Vec2i>(y, x);
      CHECK(c.at<cv::Vec3f>(y, x) == src.at<cv::Vec3f>(m[1], m[0]));
    }
}

TEST_CASE("vote weights favour the better patch, uncovered pixels keep the base", "[kernel][synth]") {
  auto& ctx = testContext();
  // Source: left half 0, right half 1. Target 1x3 with patch 3: the middle pixel gets
  // votes from 3 patches; a good (distance 0) patch pointing at 1 outweighs two bad ones at 0.
  cv::Mat src(9, 20, CV_32FC1, cv::Scalar(0));
  src(cv::Rect(10, 0, 10, 9)).setTo(1);
  NnfMat f;
  f.match = (cv::Mat_<cv::Vec2i>(1, 3) << cv::Vec2i(3, 4), cv::Vec2i(15, 4), cv::Vec2i(3, 4));
  f.distance = (cv::Mat_<float>(1, 3) << 1e6f, 0.0f, 1e6f);
  VoteOptions o;
  o.patch_size = 3;
  o.weight_power = 1.0f;
  const cv::Mat k = vote(cl::DeviceImage::upload(ctx, src), Nnf::upload(ctx, f), o).download();
  CHECK(k.at<float>(0, 1) > 0.9f);
  o.weight_power = 0.0f;
  const cv::Mat a = vote(cl::DeviceImage::upload(ctx, src), Nnf::upload(ctx, f), o).download();
  CHECK(a.at<float>(0, 1) == Approx(1.0 / 3.0).margin(1e-6));
  // No matched patch: base stays.
  f.match.setTo(cv::Scalar(-1, -1));
  cv::Mat base(1, 3, CV_32FC1, cv::Scalar(0.25));
  const cl::DeviceImage db = cl::DeviceImage::upload(ctx, base);
  const cv::Mat b = vote(cl::DeviceImage::upload(ctx, src), Nnf::upload(ctx, f), o, &db).download();
  CHECK(maxAbsDiff(b, base) == 0);
}

TEST_CASE("vote rejects bad options and mismatched inputs", "[synth]") {
  auto& ctx = testContext();
  VoteOptions o;
  o.patch_size = 4;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o.patch_size = 3;
  o.sigma2 = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  const cv::Mat src = randomImage({20, 20}, 3, 1);
  NnfMat f = randomField({10, 10}, src.size(), 7, 1, 0);
  const cl::DeviceImage wrong = cl::DeviceImage::upload(ctx, randomImage({11, 10}, 3, 2));
  CHECK_THROWS_AS(vote(cl::DeviceImage::upload(ctx, src), Nnf::upload(ctx, f), o, &wrong), InvalidInput);
}

}  // namespace retex::test
