#include <opencv2/imgproc.hpp>

#include "synth/metrics.h"
#include "synth/optimize.h"
#include "synth_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// Two-region problem: source = [A | B] side by side, target labels = a disk of 1 (B) in 0 (A).
struct TwoRegions {
  cv::Mat source, source_labels, target_labels;
};

TwoRegions twoRegions(const cv::Mat& a, const cv::Mat& b, cv::Size target) {
  TwoRegions t;
  cv::hconcat(a, b, t.source);
  t.source_labels = cv::Mat::zeros(t.source.size(), CV_8UC1);
  t.source_labels(cv::Rect(a.cols, 0, b.cols, b.rows)).setTo(1);
  t.target_labels = cv::Mat::zeros(target, CV_8UC1);
  cv::circle(t.target_labels, {target.width / 2, target.height / 2}, std::min(target.width, target.height) * 3 / 10,
             cv::Scalar(1), cv::FILLED);
  return t;
}

// The default options (quilt start) and the coarse-to-fine start.
std::vector<OptimizeOptions> bothStarts() {
  OptimizeOptions coarse_to_fine;
  coarse_to_fine.quilt_init_iterations = -1;
  return {OptimizeOptions{}, coarse_to_fine};
}

}  // namespace

TEST_CASE("upsampleNnf doubles matches with parity and clamps into the centre range", "[synth]") {
  NnfMat c;
  c.match = (cv::Mat_<cv::Vec2i>(1, 2) << cv::Vec2i(3, 3), cv::Vec2i(-1, -1));
  c.distance = cv::Mat::zeros(1, 2, CV_32FC1);
  const NnfMat f = upsampleNnf(c, {4, 2}, {8, 8}, 3);
  CHECK(f.match.at<cv::Vec2i>(0, 0) == cv::Vec2i(6, 6));
  CHECK(f.match.at<cv::Vec2i>(1, 1) == cv::Vec2i(6, 6));  // 7 clamped to sw - 1 - r = 6
  CHECK(f.match.at<cv::Vec2i>(0, 2)[0] == -1);
  CHECK(f.match.at<cv::Vec2i>(1, 3)[0] == -1);
  CHECK(autoLevels({96, 96}, 7) == 3);   // 96, 48, 24
  CHECK(autoLevels({192, 96}, 7) == 3);  // shorter side 96, 48, 24
  CHECK(autoLevels({20, 20}, 7) == 1);
}

TEST_CASE("synthesizeTexture: sizes, range, levels, determinism per seed", "[pipeline][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({64, 64}, 3);
  for (const OptimizeOptions& o : bothStarts())
  for (cv::Size s : {cv::Size(1, 1), cv::Size(33, 1), cv::Size(17, 13), cv::Size(100, 70)}) {
    CAPTURE(s, o.quilt_init_iterations);
    const OptimizeResult r = synthesizeTexture(ctx, ex, s, o, 5);
    REQUIRE(r.image.size() == s);
    REQUIRE(r.image.type() == CV_32FC3);
    REQUIRE(r.nnf.match.size() == s);
    // The quilt start works at full size only; the coarse-to-fine start on every level.
    CHECK(int(r.scales.size()) == (o.quilt_init_iterations >= 0 ? 1 : autoLevels(ex.size(), 7)));
    double lo, hi;
    cv::minMaxLoc(r.image.reshape(1), &lo, &hi);
    CHECK(lo >= 0.0);
    CHECK(hi <= 1.0);
    // Every match is a usable source centre.
    for (int y = 0; y < s.height; ++y)
      for (int x = 0; x < s.width; ++x) {
        const cv::Vec2i m = r.nnf.match.at<cv::Vec2i>(y, x);
        CHECK((m[0] >= 3 && m[1] >= 3 && m[0] <= 60 && m[1] <= 60));
      }
  }
  const OptimizeResult a = synthesizeTexture(ctx, ex, {80, 80}, {}, 11), b = synthesizeTexture(ctx, ex, {80, 80}, {}, 11),
                       c = synthesizeTexture(ctx, ex, {80, 80}, {}, 12);
  CHECK(maxAbsDiff(a.image, b.image) == 0);
  CHECK(maxAbsDiff(a.image, c.image) > 0.01);
}

TEST_CASE("synthesizeTexture matches its host twin (quilt start, coarse-to-fine, guided) on odd sizes", "[pipeline][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({48, 40}, 21);
  for (const OptimizeOptions& o : bothStarts())
    for (cv::Size s : {cv::Size(1, 1), cv::Size(37, 23), cv::Size(70, 61)}) {
      CAPTURE(s, o.quilt_init_iterations);
      const OptimizeResult k = synthesizeTexture(ctx, ex, s, o, 7), t = ref::synthesizeTexture(ex, s, o, 7);
      REQUIRE(t.image.size() == s);
      REQUIRE(t.scales.size() == k.scales.size());
      // The same algorithm and random numbers: the fields agree but for float-rounding ties
      // (measured: all matches equal, images within 3e-8), which EM could carry to neighbours.
      const double same = double(cv::countNonZero(cv::Mat(k.nnf.match.reshape(1) == t.nnf.match.reshape(1)))) /
                          double(2 * s.area());
      cv::Mat d;
      cv::absdiff(k.image, t.image, d);
      CAPTURE(same, cv::mean(d)[0]);
      CHECK(same >= 0.98);
      CHECK(cv::mean(d.reshape(1))[0] <= 1e-3);
    }
  const TwoRegions g = twoRegions(generatedTexture({32, 32}, 4), generatedTexture({32, 32}, 5), {45, 39});
  const OptimizeResult k = synthesizeTexture(ctx, g.source, {45, 39}, {}, 3, g.source_labels, g.target_labels);
  const OptimizeResult t = ref::synthesizeTexture(g.source, {45, 39}, {}, 3, g.source_labels, g.target_labels);
  CHECK(guideFidelity(t.nnf, g.source_labels, g.target_labels) >= 0.95);
  cv::Mat d;
  cv::absdiff(k.image, t.image, d);
  CHECK(cv::mean(d.reshape(1))[0] <= 1e-3);
}

TEST_CASE("synthesizeTexture reports its progress up to the total and is unchanged by it", "[pipeline][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({48, 40}, 6);
  for (const int start : {1, 0, -1}) {  // quilt + 1 EM iteration, the quilt alone, coarse-to-fine
    CAPTURE(start);
    OptimizeOptions o;
    o.quilt_init_iterations = start;
    const OptimizeResult plain = synthesizeTexture(ctx, ex, {61, 53}, o, 5);
    std::vector<std::pair<std::size_t, std::size_t>> calls;
    o.on_progress = [&](std::size_t done, std::size_t total) { calls.push_back({done, total}); };
    const OptimizeResult r = synthesizeTexture(ctx, ex, {61, 53}, o, 5);
    CHECK(maxAbsDiff(r.image, plain.image) == 0);
    REQUIRE(calls.size() >= 2);
    for (std::size_t i = 0; i < calls.size(); ++i) {
      CHECK(calls[i].second == calls[0].second);
      if (i > 0) CHECK(calls[i].first > calls[i - 1].first);
    }
    CHECK(calls.back().first == calls.back().second);
  }
}

TEST_CASE("synthesizeTexture output is far closer to the exemplar than its shuffled pixels", "[pipeline][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({64, 64}, 9);
  const cv::Mat out = synthesizeTexture(ctx, ex, {96, 96}, {}, 3).image;
  // The same pixel values in random order: right colours, no structure.
  cv::Mat shuffled = out.reshape(3, 1).clone();
  cv::RNG rng(5);
  for (int i = shuffled.cols - 1; i > 0; --i) std::swap(shuffled.at<cv::Vec3f>(0, i), shuffled.at<cv::Vec3f>(0, rng.uniform(0, i + 1)));
  shuffled = shuffled.reshape(3, 96);
  const double bds = bidirectionalSimilarity(ctx, out, ex).bds, base = bidirectionalSimilarity(ctx, shuffled, ex).bds;
  CAPTURE(bds, base);
  CHECK(bds < 0.6 * base);
}

TEST_CASE("synthesizeTexture rejects bad inputs", "[synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({32, 32}, 1);
  CHECK_THROWS_AS(synthesizeTexture(ctx, cv::Mat(), {10, 10}, {}, 1), InvalidInput);
  CHECK_THROWS_AS(synthesizeTexture(ctx, ex(cv::Rect(0, 0, 6, 20)).clone(), {10, 10}, {}, 1), InvalidInput);
  CHECK_THROWS_AS(synthesizeTexture(ctx, ex, {0, 10}, {}, 1), InvalidInput);
  CHECK_THROWS_AS(synthesizeTexture(ctx, ex, {20000, 10}, {}, 1), InvalidInput);
  const cv::Mat g1 = cv::Mat::zeros(32, 32, CV_8UC1), g2 = cv::Mat::zeros(10, 10, CV_8UC1);
  CHECK_THROWS_AS(synthesizeTexture(ctx, ex, {10, 10}, {}, 1, g1), InvalidInput);
  CHECK_THROWS_AS(synthesizeTexture(ctx, ex, {10, 10}, {}, 1, g1, cv::Mat::zeros(11, 10, CV_8UC1)), InvalidInput);
  CHECK_THROWS_AS(synthesizeTexture(ctx, ex, {10, 10}, {}, 1, cv::Mat::zeros(31, 32, CV_8UC1), g2), InvalidInput);
  OptimizeOptions o;
  o.patch_size = 8;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

TEST_CASE("guided synthesis keeps regions apart on generated textures", "[pipeline][synth]") {
  auto& ctx = testContext();
  // Two textures of similar structure, tinted apart only moderately (the guide must decide).
  cv::Mat a = generatedTexture({64, 64}, 4), b = generatedTexture({64, 64}, 5);
  b.convertTo(b, CV_32F, 0.8, 0.1);
  const TwoRegions t = twoRegions(a, b, {128, 128});
  const OptimizeResult r = synthesizeTexture(ctx, t.source, {128, 128}, {}, 2, t.source_labels, t.target_labels);
  const double fid = guideFidelity(r.nnf, t.source_labels, t.target_labels);
  CAPTURE(fid);
  CHECK(fid >= 0.95);
  // Tiny exemplars (smaller than the guided quilt's 8-px minimum block) still work.
  const cv::Mat tiny = generatedTexture({7, 7}, 6), tl = cv::Mat::zeros(9, 11, CV_8UC1);
  cv::Mat sl = cv::Mat::zeros(7, 7, CV_8UC1);
  sl.colRange(3, 7).setTo(1);
  const OptimizeResult small = synthesizeTexture(ctx, tiny, {11, 9}, {}, 2, sl, tl);
  CHECK(small.image.size() == cv::Size(11, 9));
  // Without the guide weight the regions are not respected.
  OptimizeOptions o;
  o.guide_weight = 0;
  const OptimizeResult u = synthesizeTexture(ctx, t.source, {128, 128}, o, 2, t.source_labels, t.target_labels);
  const double fid0 = guideFidelity(u.nnf, t.source_labels, t.target_labels);
  CAPTURE(fid0);
  CHECK(fid0 < 0.9);
}

TEST_CASE("guided synthesis 384x384 from a 384x192 two-texture source reaches fidelity 0.95", "[pipeline][synth][data]") {
  RETEX_REQUIRE_DATA(data, "textures");
  auto& ctx = testContext();
  const auto tex = realTextures(data, 192);
  auto pick = [&](const std::string& name) {
    for (const auto& [n, m] : tex)
      if (n == name) return m(cv::Rect(0, 0, 192, 192)).clone();
    return cv::Mat();
  };
  for (auto [na, nb] : {std::pair<std::string, std::string>{"gimp_brick.png", "gimp_marble1.png"},
                        {"gimp_bark.png", "gimp_granite1.png"}}) {
    const cv::Mat a = pick(na), b = pick(nb);
    REQUIRE(!a.empty());
    REQUIRE(!b.empty());
    const TwoRegions t = twoRegions(a, b, {384, 384});
    const OptimizeResult r = synthesizeTexture(ctx, t.source, {384, 384}, {}, 1, t.source_labels, t.target_labels);
    const double fid = guideFidelity(r.nnf, t.source_labels, t.target_labels);
    CAPTURE(na, nb, fid);
    CHECK(fid >= 0.95);
    WARN("guided 384x384 from " << na << " | " << nb << ": region fidelity " << fid);
  }
}

TEST_CASE("optimize on 2x upscales of real textures: bidirectional distance", "[pipeline][synth][data]") {
  RETEX_REQUIRE_DATA(data, "textures");
  auto& ctx = testContext();
  double sum = 0, worst_share = 0;
  int n = 0;
  for (const auto& [name, tex] : realTextures(data, 96)) {
    if (n >= 6) break;  // the bench measures all of them (retex-bench --filter optimize_quality)
    const OptimizeResult r = synthesizeTexture(ctx, tex, {2 * tex.cols, 2 * tex.rows}, {}, 1);
    const BdsResult b = bidirectionalSimilarity(ctx, r.image, tex);
    CAPTURE(name, b.bds, b.tiling_share);
    CHECK(b.tiling_share < 0.3);
    sum += b.bds;
    worst_share = std::max(worst_share, b.tiling_share);
    ++n;
  }
  REQUIRE(n > 0);
  WARN(n << " real textures (short side 96, 2x output, default options): mean BDS " << sum / n
         << ", largest tiling share " << worst_share);
  // A guard against regressions (measured 3.0 on these six); the anchor (1.36) is
  // not reached: see bench/README.md.
  CHECK(sum / n < 3.5);
}

}  // namespace retex::test
