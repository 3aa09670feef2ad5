// Pixel-based synthesis (lib/synth/pixel.h): kernel vs twin, determinism, progressive
// levels, quality against the sequential Wei-Levoy reference, control maps (layered
// textures) and orientation fields, option and input checks.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "support/test_support.h"
#include "synth/metrics.h"
#include "synth/pixel.h"
#include "synth_support.h"

namespace retex::test {

namespace {

double sameFraction(const cv::Mat& a, const cv::Mat& b) {
  REQUIRE(a.size() == b.size());
  std::size_t same = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) same += a.at<cv::Vec2i>(y, x) == b.at<cv::Vec2i>(y, x);
  return double(same) / double(a.total());
}

// Concentric rings: 4 bands by radius, each its own colour with some texture; the control
// map is the normalized radius.
constexpr int kBands = 4;
const cv::Vec3f kBandColour[kBands] = {{0.9f, 0.2f, 0.2f}, {0.2f, 0.8f, 0.2f}, {0.2f, 0.3f, 0.9f}, {0.9f, 0.9f, 0.3f}};

void ringsExemplar(int n, cv::Mat& image, cv::Mat& control) {
  image.create(n, n, CV_32FC3);
  control.create(n, n, CV_32FC1);
  const cv::Mat noise = randomImage({n, n}, 3, 77, -0.12f, 0.12f);
  const float c = 0.5f * float(n - 1), rmax = std::sqrt(2.0f) * c;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const float v = std::min(1.0f, std::hypot(float(x) - c, float(y) - c) / rmax);
      control.at<float>(y, x) = v;
      const int band = std::min(kBands - 1, int(v * kBands));
      const cv::Vec3f nz = noise.at<cv::Vec3f>(y, x);
      cv::Vec3f col;
      for (int k = 0; k < 3; ++k) col[k] = std::clamp(kBandColour[band][k] + nz[k], 0.0f, 1.0f);
      image.at<cv::Vec3f>(y, x) = col;
    }
}

int nearestBand(const cv::Vec3f& v) {
  int best = 0;
  double bd = 1e9;
  for (int b = 0; b < kBands; ++b) {
    const double d = cv::norm(v - kBandColour[b]);
    if (d < bd) {
      bd = d;
      best = b;
    }
  }
  return best;
}

// Vertical stripes (period 8) with a little noise.
cv::Mat stripes(int n) {
  cv::Mat m(n, n, CV_32FC3);
  const cv::Mat noise = randomImage({n, n}, 1, 5, -0.05f, 0.05f);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const float s = 0.5f + 0.4f * std::sin(2.0f * float(CV_PI) * float(x) / 8.0f) + noise.at<float>(y, x);
      m.at<cv::Vec3f>(y, x) = {s, s, s};
    }
  return m;
}

// Dominant gradient orientation (structure tensor, Gaussian sigma), radians in [0, pi).
cv::Mat structureOrientation(const cv::Mat& rgb, double sigma, cv::Mat* coherence = nullptr) {
  cv::Mat g, gx, gy;
  cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);
  cv::Sobel(g, gx, CV_32F, 1, 0, 3);
  cv::Sobel(g, gy, CV_32F, 0, 1, 3);
  cv::Mat jxx = gx.mul(gx), jyy = gy.mul(gy), jxy = gx.mul(gy);
  cv::GaussianBlur(jxx, jxx, {0, 0}, sigma);
  cv::GaussianBlur(jyy, jyy, {0, 0}, sigma);
  cv::GaussianBlur(jxy, jxy, {0, 0}, sigma);
  cv::Mat o(g.size(), CV_32FC1);
  if (coherence) coherence->create(g.size(), CV_32FC1);
  for (int y = 0; y < g.rows; ++y)
    for (int x = 0; x < g.cols; ++x) {
      const float a = jxx.at<float>(y, x), b = jyy.at<float>(y, x), c = jxy.at<float>(y, x);
      float t = 0.5f * std::atan2(2 * c, a - b);
      if (t < 0) t += float(CV_PI);
      o.at<float>(y, x) = t;
      if (coherence) coherence->at<float>(y, x) = std::sqrt((a - b) * (a - b) + 4 * c * c) / (a + b + 1e-9f);
    }
  return o;
}

double angleDiff(double a, double b) {  // orientations mod pi
  double d = std::fmod(std::abs(a - b), CV_PI);
  return std::min(d, CV_PI - d);
}

}  // namespace

TEST_CASE("pixel synthesis kernel matches its twin", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({40, 36}, 3);
  PixelSynthOptions o;
  for (const cv::Size s : oddSizes(false)) {
    CAPTURE(s.width, s.height, ctx.info().name);
    Rng a(11), b(11);
    const PixelSynthResult k = pixelSynth(ctx, ex, s, o, a), t = ref::pixelSynth(ex, s, o, b);
    REQUIRE(k.coords.size() == s);
    CHECK(sameFraction(k.coords, t.coords) == 1.0);  // tolerance: exact (same float ops, same hashes)
    CHECK(maxAbsDiff(k.image, t.image) == 0.0);
  }
}

TEST_CASE("pixel synthesis kernel matches its twin with control maps and orientation", "[kernel][synth]") {
  auto& ctx = testContext();
  cv::Mat ex, ctl;
  ringsExemplar(48, ex, ctl);
  PixelSynthOptions o;
  o.shape = PixelNeighborhood::Rect5x3;
  for (const cv::Size s : oddSizes(false)) {
    CAPTURE(s.width, s.height);
    PixelSynthInputs in;
    in.exemplar_control = ctl;
    in.target_control.create(s, CV_32FC1);
    in.orientation.create(s, CV_32FC1);
    for (int y = 0; y < s.height; ++y)
      for (int x = 0; x < s.width; ++x) {
        in.target_control.at<float>(y, x) = float(x + 0.5f) / float(s.width);
        in.orientation.at<float>(y, x) = 0.3f * float(y) / float(std::max(1, s.height - 1));
      }
    Rng a(5), b(5);
    const PixelSynthResult k = pixelSynth(ctx, ex, s, o, a, in), t = ref::pixelSynth(ex, s, o, b, in);
    // Tolerance: exact. The rotated frames are computed on the host once and both sides round
    // the same float products, so no pixel may differ.
    CHECK(sameFraction(k.coords, t.coords) == 1.0);
  }
}

TEST_CASE("pixel synthesis is deterministic per seed", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({48, 48}, 4);
  Rng a(1), b(1), c(2);
  const PixelSynthOptions o;
  const auto r1 = pixelSynth(ctx, ex, {70, 50}, o, a), r2 = pixelSynth(ctx, ex, {70, 50}, o, b),
             r3 = pixelSynth(ctx, ex, {70, 50}, o, c);
  CHECK(sameFraction(r1.coords, r2.coords) == 1.0);
  CHECK(sameFraction(r1.coords, r3.coords) < 0.5);
}

TEST_CASE("pixel synthesis reports every level, coarsest first", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({64, 64}, 6);
  PixelSynthOptions o;
  o.levels = 4;
  std::vector<int> seen;
  std::vector<cv::Size> sizes;
  Rng rng(3);
  const auto r = pixelSynth(ctx, ex, {101, 77}, o, rng, {}, [&](const PixelLevel& lv) {
    seen.push_back(lv.level);
    sizes.push_back(lv.image.size());
    CHECK(lv.coords.size() == lv.image.size());
  });
  CHECK(seen == std::vector<int>{3, 2, 1, 0});
  CHECK(sizes == std::vector<cv::Size>{{13, 10}, {26, 20}, {51, 39}, {101, 77}});
  CHECK(r.levels == 4);
}

TEST_CASE("parallel pixel synthesis is as good as sequential Wei-Levoy", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({48, 48}, 8);
  PixelSynthOptions o;
  Rng a(9), b(9);
  const auto t0 = std::chrono::steady_clock::now();
  const auto seq = ref::pixelSynthSequential(ex, {64, 64}, o, a);
  const double seq_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto par = pixelSynth(ctx, ex, {64, 64}, o, b);
  PixelSynthOptions lo = o;
  lo.shape = PixelNeighborhood::LShaped;
  Rng c(9);
  const auto seq_l = ref::pixelSynthSequential(ex, {64, 64}, lo, c);
  const cv::Mat noise = randomImage({64, 64}, 3, 1);
  const BdsResult bs = bidirectionalSimilarity(ctx, seq.image, ex), bp = bidirectionalSimilarity(ctx, par.image, ex),
                  bl = bidirectionalSimilarity(ctx, seq_l.image, ex), bn = bidirectionalSimilarity(ctx, noise, ex);
  WARN("BDS 64x64 from 48x48: parallel " << bp.bds << ", sequential square " << bs.bds << ", sequential L-shaped "
                                         << bl.bds << " (" << seq_s << " s), noise " << bn.bds);
  CHECK(bp.bds < 0.5 * bn.bds);
  CHECK(bs.bds < 0.5 * bn.bds);
  CHECK(bl.bds < 0.5 * bn.bds);
  CHECK(bp.bds < 1.1 * std::min(bs.bds, bl.bds));
  CHECK(bp.tiling_share < 0.3);
}

TEST_CASE("layered texture: bands follow the control map", "[kernel][synth]") {
  auto& ctx = testContext();
  cv::Mat ex, ctl;
  ringsExemplar(96, ex, ctl);
  const cv::Size s{200, 60};
  PixelSynthInputs in;
  in.exemplar_control = ctl;
  in.target_control.create(s, CV_32FC1);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) in.target_control.at<float>(y, x) = (float(x) + 0.5f) / float(s.width);
  for (const PixelNeighborhood shape : {PixelNeighborhood::Square, PixelNeighborhood::Rect5x3}) {
    PixelSynthOptions o;
    o.shape = shape;
    Rng rng(4);
    const auto r = pixelSynth(ctx, ex, s, o, rng, in);
    std::size_t right = 0;
    for (int y = 0; y < s.height; ++y)
      for (int x = 0; x < s.width; ++x) {
        const int want = std::min(kBands - 1, int(in.target_control.at<float>(y, x) * kBands));
        right += nearestBand(r.image.at<cv::Vec3f>(y, x)) == want;
      }
    const double share = double(right) / double(s.area());
    CAPTURE(pixelNeighborhoodName(shape), share);
    CHECK(share >= 0.9);
  }
  // The sequential reference too (pixels in order of control value).
  PixelSynthOptions o;
  Rng rng(4);
  PixelSynthInputs small;
  small.exemplar_control = ctl;
  cv::resize(in.target_control, small.target_control, {80, 24}, 0, 0, cv::INTER_AREA);
  const auto r = ref::pixelSynthSequential(ex, {80, 24}, o, rng, small);
  std::size_t right = 0;
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 80; ++x)
      right += nearestBand(r.image.at<cv::Vec3f>(y, x)) ==
               std::min(kBands - 1, int(small.target_control.at<float>(y, x) * kBands));
  CHECK(double(right) / (80.0 * 24.0) >= 0.9);
}

TEST_CASE("oriented texture: stripes follow the orientation field", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = stripes(64);
  const cv::Size s{160, 160};
  PixelSynthInputs in;
  in.orientation.create(s, CV_32FC1);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) in.orientation.at<float>(y, x) = 0.5f * float(CV_PI) * float(x) / float(s.width - 1);
  PixelSynthOptions o;
  Rng rng(2);
  const auto r = pixelSynth(ctx, ex, s, o, rng, in);
  const cv::Mat orient = structureOrientation(r.image, 4.0);
  // The exemplar's stripes vary along x (gradient angle 0); in the output the gradient turns with the field.
  std::size_t good = 0, n = 0;
  for (int y = 8; y < s.height - 8; ++y)
    for (int x = 8; x < s.width - 8; ++x) {
      good += angleDiff(orient.at<float>(y, x), in.orientation.at<float>(y, x)) <= 15.0 * CV_PI / 180.0;
      ++n;
    }
  const double share = double(good) / double(n);
  CAPTURE(share);
  CHECK(share >= 0.9);
  // A 2-channel direction field gives the same frames.
  cv::Mat dir(s, CV_32FC2);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const float a = in.orientation.at<float>(y, x);
      dir.at<cv::Vec2f>(y, x) = {2 * std::cos(a), 2 * std::sin(a)};
    }
  PixelSynthInputs in2;
  in2.orientation = dir;
  Rng rng2(2);
  const auto r2 = pixelSynth(ctx, ex, s, o, rng2, in2);
  CHECK(sameFraction(r.coords, r2.coords) > 0.95);
}

TEST_CASE("pixel synthesis options and inputs are checked", "[synth]") {
  PixelSynthOptions o;
  CHECK_NOTHROW(o.check());
  o.levels = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.neighborhood = 4;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.pca_dims = 5;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.k = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.jitter = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  CHECK(parsePixelNeighborhood("rect5x3") == PixelNeighborhood::Rect5x3);
  CHECK_THROWS_AS(parsePixelNeighborhood("round"), InvalidArgument);

  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({32, 32}, 1);
  Rng rng(1);
  PixelSynthOptions many;
  many.levels = 5;  // coarsest level 2x2 < 3x3
  CHECK_THROWS_AS(pixelSynth(ctx, ex, {40, 40}, many, rng), InvalidInput);
  CHECK_THROWS_AS(pixelSynth(ctx, cv::Mat(), {40, 40}, {}, rng), InvalidInput);
  CHECK_THROWS_AS(pixelSynth(ctx, ex, {0, 40}, {}, rng), InvalidInput);
  PixelSynthInputs only;
  only.exemplar_control = cv::Mat::zeros(32, 32, CV_32FC1);
  CHECK_THROWS_AS(pixelSynth(ctx, ex, {40, 40}, {}, rng, only), InvalidInput);
  PixelSynthInputs wrong;
  wrong.exemplar_control = cv::Mat::zeros(32, 32, CV_32FC1);
  wrong.target_control = cv::Mat::zeros(39, 40, CV_32FC1);
  CHECK_THROWS_AS(ref::pixelSynth(ex, {40, 40}, {}, rng, wrong), InvalidInput);
  PixelSynthInputs orient;
  orient.orientation = cv::Mat::zeros(40, 40, CV_32FC3);
  CHECK_THROWS_AS(pixelSynth(ctx, ex, {40, 40}, {}, rng, orient), InvalidInput);
}

TEST_CASE("pixel synthesis BDS figures on real textures", "[kernel][synth][data][slow]") {
  RETEX_REQUIRE_DATA(data, "textures");
  auto& ctx = testContext();
  double sum = 0, worst_share = 0;
  int n = 0;
  for (const auto& [name, tex] : realTextures(data, 128)) {
    Rng rng(1);
    const auto r = pixelSynth(ctx, tex, {2 * tex.cols, 2 * tex.rows}, PixelSynthOptions{}, rng);
    const BdsResult b = bidirectionalSimilarity(ctx, r.image, tex);
    CAPTURE(name, b.bds, b.tiling_share);
    CHECK(b.tiling_share < 0.3);
    sum += b.bds;
    worst_share = std::max(worst_share, b.tiling_share);
    ++n;
  }
  REQUIRE(n > 0);
  WARN(n << " real textures (short side 128, 2x output, default options): mean BDS " << sum / n
         << ", largest tiling share " << worst_share);
}

}  // namespace retex::test
