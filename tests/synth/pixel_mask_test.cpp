// Exemplar and target masks of pixel-based synthesis (lib/synth/pixel.h PixelSynthInputs):
// kernel vs twin with masks, masked pixels draw only from the exemplar mask, pixels outside
// the target mask are left out, and the mask inputs are checked.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "support/test_support.h"
#include "synth/pixel.h"
#include "synth_support.h"

namespace retex::test {

namespace {

// A disk covering most of the image, plus pixel (0, 0) so a 1x1 mask is not empty.
cv::Mat diskMask(cv::Size s) {
  cv::Mat m(s, CV_8UC1, cv::Scalar(0));
  cv::circle(m, {s.width / 2, s.height / 2}, std::max(1, std::min(s.width, s.height) * 2 / 5), cv::Scalar(255), -1);
  m.at<unsigned char>(0, 0) = 255;
  return m;
}

// Left half reddish texture, right half bluish.
cv::Mat twoHalves(cv::Size s) {
  cv::Mat t = generatedTexture(s, 9);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      cv::Vec3f& v = t.at<cv::Vec3f>(y, x);
      const float g = (v[0] + v[1] + v[2]) / 3.0f;
      v = x < s.width / 2 ? cv::Vec3f(0.6f + 0.4f * g, 0.1f * g, 0.1f * g) : cv::Vec3f(0.1f * g, 0.1f * g, 0.6f + 0.4f * g);
    }
  return t;
}

}  // namespace

TEST_CASE("pixel synthesis kernel matches its twin with exemplar and target masks", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = twoHalves({48, 40});
  cv::Mat emask(ex.size(), CV_8UC1, cv::Scalar(0));
  emask(cv::Rect(0, 0, 26, 40)).setTo(255);
  PixelSynthOptions o;
  for (const cv::Size s : oddSizes(false)) {
    CAPTURE(s.width, s.height, ctx.info().name);
    PixelSynthInputs in;
    in.exemplar_mask = emask;
    in.target_mask = diskMask(s);
    Rng a(3), b(3);
    const PixelSynthResult k = pixelSynth(ctx, ex, s, o, a, in), t = ref::pixelSynth(ex, s, o, b, in);
    // Tolerance: exact (same candidates, same hashes, same float operations).
    CHECK(maxAbsDiff(k.coords, t.coords) == 0.0);
    CHECK(maxAbsDiff(k.image, t.image) == 0.0);
    // Target mask only (no exemplar mask: the plain, uncontrolled variant plus MASK).
    PixelSynthInputs tm;
    tm.target_mask = in.target_mask;
    Rng c(4), d(4);
    const PixelSynthResult k2 = pixelSynth(ctx, ex, s, o, c, tm), t2 = ref::pixelSynth(ex, s, o, d, tm);
    CHECK(maxAbsDiff(k2.coords, t2.coords) == 0.0);
  }
}

TEST_CASE("masked pixel synthesis draws from the exemplar mask into the target mask", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = twoHalves({64, 64});
  cv::Mat emask(ex.size(), CV_8UC1, cv::Scalar(0));
  emask(cv::Rect(0, 0, 32, 64)).setTo(255);
  const cv::Size s(80, 72);
  PixelSynthInputs in;
  in.exemplar_mask = emask;
  in.target_mask = diskMask(s);
  Rng rng(21);
  const PixelSynthResult r = pixelSynth(ctx, ex, s, PixelSynthOptions{}, rng, in);
  int inside = 0, from_mask = 0, outside_marked = 0, outside = 0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const cv::Vec2i c = r.coords.at<cv::Vec2i>(y, x);
      if (in.target_mask.at<unsigned char>(y, x)) {
        ++inside;
        REQUIRE(c[0] >= 0);
        from_mask += emask.at<unsigned char>(c[1], c[0]) != 0;
      } else {
        ++outside;
        outside_marked += c[0] == -1 && c[1] == -1 && r.image.at<cv::Vec3f>(y, x) == cv::Vec3f(0, 0, 0);
      }
    }
  CAPTURE(inside, from_mask);
  CHECK(outside_marked == outside);
  // Upsampled coordinates near the mask's edge may cross it before a pass corrects them.
  CHECK(double(from_mask) / inside > 0.98);
  // Without the exemplar mask about half the pixels come from the right (blue) half.
  PixelSynthInputs no_ex;
  no_ex.target_mask = in.target_mask;
  Rng rng2(21);
  const PixelSynthResult u = pixelSynth(ctx, ex, s, PixelSynthOptions{}, rng2, no_ex);
  int left = 0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      if (in.target_mask.at<unsigned char>(y, x)) left += u.coords.at<cv::Vec2i>(y, x)[0] < 32;
  CHECK(double(left) / inside < 0.9);
}

TEST_CASE("pixel synthesis mask inputs are checked", "[synth]") {
  const cv::Mat ex = twoHalves({32, 32});
  PixelSynthOptions o;
  Rng rng(1);
  auto subject = [&](const PixelSynthInputs& in) {
    try {
      (void)ref::pixelSynth(ex, {16, 16}, o, rng, in);
    } catch (const InvalidInput& e) {
      return e.subject();
    }
    return std::string("accepted");
  };
  PixelSynthInputs a;
  a.exemplar_mask = cv::Mat(31, 32, CV_8UC1, cv::Scalar(255));
  CHECK(subject(a) == "exemplar_mask");
  PixelSynthInputs b;
  b.exemplar_mask = cv::Mat(32, 32, CV_32FC1, cv::Scalar(1));
  CHECK(subject(b) == "exemplar_mask");
  PixelSynthInputs c;
  c.exemplar_mask = cv::Mat(32, 32, CV_8UC1, cv::Scalar(0));
  CHECK(subject(c) == "exemplar_mask");  // leaves no valid pixel
  PixelSynthInputs d;
  d.target_mask = cv::Mat(16, 15, CV_8UC1, cv::Scalar(255));
  CHECK(subject(d) == "target_mask");
  PixelSynthInputs e;
  e.target_mask = cv::Mat(16, 16, CV_8UC1, cv::Scalar(0));
  CHECK(subject(e) == "target_mask");  // empty
  PixelSynthInputs f;
  f.target_mask = cv::Mat(16, 16, CV_8UC1, cv::Scalar(255));
  CHECK(subject(f) == "accepted");
  CHECK_THROWS_AS(ref::pixelSynthSequential(ex, {8, 8}, o, rng, f), InvalidInput);
}

}  // namespace retex::test
