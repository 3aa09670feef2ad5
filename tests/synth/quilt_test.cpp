#include <chrono>
#include <functional>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "synth/metrics.h"
#include "synth/quilt.h"
#include "synth_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// Brute force: the cheapest top-to-bottom path moving at most one column per row.
double bruteForceCut(const cv::Mat& e, int y, int x) {
  const double here = e.at<float>(y, x);
  if (y + 1 == e.rows) return here;
  double best = 1e300;
  for (int nx = std::max(0, x - 1); nx <= std::min(e.cols - 1, x + 1); ++nx) best = std::min(best, bruteForceCut(e, y + 1, nx));
  return here + best;
}

// Kernel and twin quilts are the same: every block from the same exemplar position, the
// images bit-identical.
void checkSameQuilt(const QuiltResult& k, const QuiltResult& t) {
  REQUIRE(k.blocks.size() == t.blocks.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < k.blocks.size(); ++i)
    same += k.blocks[i].ex == t.blocks[i].ex && k.blocks[i].ey == t.blocks[i].ey;
  CHECK(same == k.blocks.size());
  CHECK(maxAbsDiff(k.image, t.image) == 0.0);
}

}  // namespace

TEST_CASE("quilt overlap SSD kernel matches its twin", "[kernel][synth]") {
  auto& ctx = testContext();
  struct Case {
    cv::Size exemplar;
    int block;
  };
  for (const Case& c : {Case{{17, 13}, 8}, Case{{64, 64}, 16}, Case{{131, 97}, 32}, Case{{9, 9}, 9}}) {
    const cv::Mat ex = generatedTexture(c.exemplar, 5);
    const cv::Mat target = generatedTexture({c.block, c.block}, 6);  // the output under the block
    const int ov = std::max(1, c.block / 6);
    for (auto [ol, ot] : {std::pair{ov, 0}, std::pair{0, ov}, std::pair{ov, ov}, std::pair{c.block, c.block}}) {
      CAPTURE(c.exemplar, c.block, ol, ot, ctx.info().name);
      const cv::Mat k = quiltErrorMap(ctx, ex, target, ol, ot), t = ref::quiltErrorMap(ex, target, ol, ot);
      REQUIRE(k.size() == cv::Size(c.exemplar.width - c.block + 1, c.exemplar.height - c.block + 1));
      REQUIRE(t.size() == k.size());
      double max_rel = 0;
      for (int y = 0; y < k.rows; ++y)
        for (int x = 0; x < k.cols; ++x)
          max_rel = std::max(max_rel, std::abs(double(k.at<float>(y, x)) - t.at<float>(y, x)) /
                                          std::max(1e-6, double(t.at<float>(y, x))));
      CHECK(max_rel <= 1e-5);
      // The twin is a real SSD: check one position against a direct sum.
      const int px = k.cols / 2, py = k.rows / 2;
      double direct = 0;
      for (int y = 0; y < c.block; ++y)
        for (int x = 0; x < c.block; ++x)
          if (y < ot || x < ol) {
            const cv::Vec3f a = ex.at<cv::Vec3f>(py + y, px + x), b = target.at<cv::Vec3f>(y, x);
            for (int ch = 0; ch < 3; ++ch) direct += double(a[ch] - b[ch]) * (a[ch] - b[ch]);
          }
      CHECK(std::abs(direct - t.at<float>(py, px)) <= 1e-4 * std::max(1.0, direct));
    }
  }
  // A block cut from the exemplar itself has error 0 at its own position and only there.
  const cv::Mat ex = generatedTexture({40, 30}, 7);
  const cv::Mat target = ex(cv::Rect(11, 5, 12, 12)).clone();
  const cv::Mat k = quiltErrorMap(ctx, ex, target, 2, 2);
  double mn;
  cv::Point at;
  cv::minMaxLoc(k, &mn, nullptr, &at);
  CHECK(mn == 0.0);
  CHECK(at == cv::Point(11, 5));
}

TEST_CASE("guided quilt overlap SSD kernel matches its twin", "[kernel][synth]") {
  auto& ctx = testContext();
  struct Case {
    cv::Size exemplar;
    int block, channels, cell;
    float margin;
  };
  // Odd sizes (runs of 16 positions that end inside a row), 1-4 guide channels, odd cells.
  for (const Case& c : {Case{{17, 13}, 8, 1, 1, -1.0f}, Case{{67, 41}, 16, 2, 3, 2.0f}, Case{{131, 97}, 32, 3, 4, 0.5f},
                        Case{{53, 29}, 11, 4, 2, 0.0f}, Case{{9, 9}, 9, 1, 9, 1.0f}}) {
    const cv::Mat ex = generatedTexture(c.exemplar, 5);
    const cv::Mat target = generatedTexture({c.block, c.block}, 6);
    const cv::Mat sguide = randomImage(c.exemplar, c.channels, 11), tblock = randomImage({c.block, c.block}, c.channels, 12);
    detail::QuiltGuideTerm g;
    g.channels = c.channels;
    g.cell = c.cell;
    g.ncell = c.block / c.cell;
    g.weight = 0.7f * float(c.cell * c.cell);
    g.skip_margin = c.margin;
    g.source_cells = detail::guideSourceCells(sguide, c.cell);
    g.target_cells = detail::guideTargetCells(tblock, c.cell, g.ncell);
    const int ov = std::max(1, c.block / 6);
    for (auto [ol, ot] : {std::pair{ov, 0}, std::pair{0, ov}, std::pair{ov, ov}}) {
      CAPTURE(c.exemplar, c.block, c.channels, c.cell, c.margin, ol, ot, ctx.info().name);
      cv::Mat kg, tg;
      const cv::Mat k = quiltErrorMap(ctx, ex, target, ol, ot, g, &kg), t = ref::quiltErrorMap(ex, target, ol, ot, g, &tg);
      REQUIRE(k.size() == cv::Size(c.exemplar.width - c.block + 1, c.exemplar.height - c.block + 1));
      REQUIRE(t.size() == k.size());
      REQUIRE(kg.size() == k.size());
      REQUIRE(tg.size() == k.size());
      CHECK(maxAbsDiff(kg, tg) == 0.0);  // same order of float operations
      const cv::Mat plain = ref::quiltErrorMap(ex, target, ol, ot);
      double lo;
      cv::minMaxLoc(tg, &lo, nullptr);
      std::size_t skipped = 0;
      double max_rel = 0;
      for (int y = 0; y < k.rows; ++y)
        for (int x = 0; x < k.cols; ++x) {
          const float kv = k.at<float>(y, x), tv = t.at<float>(y, x);
          const bool skip = c.margin >= 0 && tg.at<float>(y, x) > float(lo) + c.margin;
          if (skip) {  // no candidate, on both sides
            ++skipped;
            CHECK(kv == std::numeric_limits<float>::max());
            CHECK(tv == std::numeric_limits<float>::max());
            continue;
          }
          max_rel = std::max(max_rel, std::abs(double(kv) - tv) / std::max(1e-6, double(tv)));
          // The twin: the plain overlap SSD plus the guide part.
          CHECK(tv == plain.at<float>(y, x) + tg.at<float>(y, x));
        }
      CHECK(max_rel <= 1e-5);
      if (c.margin >= 0 && c.margin < 1.0f) CHECK(skipped > 0);
      // The guide part is weight x the cell-mean SSD: check one position directly.
      const int px = k.cols / 2, py = k.rows / 2;
      double direct = 0;
      std::vector<cv::Mat> sp, tp;
      cv::split(sguide, sp);
      cv::split(tblock, tp);
      for (int ch = 0; ch < c.channels; ++ch)
        for (int i = 0; i < g.ncell; ++i)
          for (int j = 0; j < g.ncell; ++j) {
            const cv::Rect cr(j * c.cell, i * c.cell, c.cell, c.cell);
            const double d = cv::mean(sp[std::size_t(ch)](cr + cv::Point(px, py)))[0] - cv::mean(tp[std::size_t(ch)](cr))[0];
            direct += d * d;
          }
      direct *= g.weight;
      CHECK(std::abs(direct - tg.at<float>(py, px)) <= 1e-4 * std::max(1.0, direct));
    }
  }
}

TEST_CASE("guided quilt: kernel and twin agree, and blocks follow the guides", "[kernel][synth]") {
  auto& ctx = testContext();
  // Source [A | B] of two generated textures, labels 0 | 1; target labels: a disk of 1 in 0.
  const cv::Mat a = generatedTexture({48, 40}, 21);
  cv::Mat b, ex;
  generatedTexture({48, 40}, 22).convertTo(b, CV_32F, 0.5, 0.4);
  cv::hconcat(a, b, ex);
  cv::Mat sl = cv::Mat::zeros(ex.size(), CV_32FC1);
  sl(cv::Rect(48, 0, 48, 40)).setTo(1.0f);
  const cv::Size size(93, 71);
  cv::Mat tl = cv::Mat::zeros(size, CV_32FC1);
  cv::circle(tl, {46, 35}, 25, cv::Scalar(1.0), cv::FILLED);
  QuiltOptions o;
  o.block_size = 12;
  o.seed = 5;
  QuiltGuides g;
  g.source = sl;
  g.target = tl;
  const QuiltResult k = quilt(ctx, ex, size, o, g), t = ref::quilt(ex, size, o, g);
  checkSameQuilt(k, t);
  // Region fidelity of the source map (pixels whose source label is their target label).
  auto fidelity = [&](const QuiltResult& q) {
    std::size_t n = 0;
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        const cv::Vec2i s = q.source.at<cv::Vec2i>(y, x);
        n += sl.at<float>(s[1], s[0]) == tl.at<float>(y, x);
      }
    return double(n) / double(size.area());
  };
  const double fid = fidelity(k), fid0 = fidelity(quilt(ctx, ex, size, o));
  CAPTURE(fid, fid0);
  WARN("guided quilt region fidelity " << fid << " (unguided " << fid0 << ")");
  CHECK(fid >= 0.9);
  CHECK(fid0 < 0.7);
  // Float guides: a horizontal ramp in both; each output column draws from about its own
  // source column fraction.
  cv::Mat sr(ex.size(), CV_32FC1), tr(size, CV_32FC1);
  for (int x = 0; x < ex.cols; ++x) sr.col(x).setTo(float(x) / (ex.cols - 1));
  for (int x = 0; x < size.width; ++x) tr.col(x).setTo(float(x) / (size.width - 1));
  g.source = sr;
  g.target = tr;
  const QuiltResult r = quilt(ctx, ex, size, o, g);
  double err = 0;
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      err += std::abs(sr.at<float>(0, r.source.at<cv::Vec2i>(y, x)[0]) - tr.at<float>(0, x));
  err /= double(size.area());
  CAPTURE(err);
  WARN("guided quilt, ramp guides: mean guide difference " << err);
  CHECK(err < 0.08);
  // Bad guides.
  g.target = cv::Mat::zeros(size.height, size.width + 1, CV_32FC1);
  CHECK_THROWS_AS(quilt(ctx, ex, size, o, g), InvalidInput);
  g.target = cv::Mat::zeros(size, CV_32FC2);
  CHECK_THROWS_AS(quilt(ctx, ex, size, o, g), InvalidInput);
  g.source = cv::Mat();
  CHECK_THROWS_AS(quilt(ctx, ex, size, o, g), InvalidInput);
}

TEST_CASE("quilt minimum-error cut is a valid minimum path", "[synth]") {
  cv::RNG rng(3);
  for (cv::Size s : {cv::Size{1, 1}, cv::Size{3, 6}, cv::Size{2, 7}, cv::Size{5, 8}, cv::Size{1, 4}}) {
    for (int trial = 0; trial < 20; ++trial) {
      cv::Mat e(s, CV_32FC1);
      rng.fill(e, cv::RNG::UNIFORM, 0.0, 1.0);
      if (trial % 2) e *= 4.0f;  // another scale
      const std::vector<int> path = minimumErrorCut(e);
      CAPTURE(s, trial);
      REQUIRE(int(path.size()) == e.rows);
      for (int y = 0; y < e.rows; ++y) {
        CHECK(path[std::size_t(y)] >= 0);
        CHECK(path[std::size_t(y)] < e.cols);
        if (y > 0) CHECK(std::abs(path[std::size_t(y)] - path[std::size_t(y) - 1]) <= 1);
      }
      double best = 1e300;
      for (int x = 0; x < e.cols; ++x) best = std::min(best, bruteForceCut(e, 0, x));
      CHECK(std::abs(cutCost(e, path) - best) <= 1e-6 * std::max(1.0, best));
    }
  }
  // A zero-cost valley is found exactly.
  cv::Mat e(6, 4, CV_32FC1, cv::Scalar(1.0f));
  const int valley[] = {3, 2, 2, 1, 0, 1};
  for (int y = 0; y < 6; ++y) e.at<float>(y, valley[y]) = 0.0f;
  const std::vector<int> path = minimumErrorCut(e);
  for (int y = 0; y < 6; ++y) CHECK(path[std::size_t(y)] == valley[y]);
}

TEST_CASE("quilt kernel and twin give the same quilt per seed", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({64, 48}, 8);
  QuiltOptions o;
  o.block_size = 16;
  o.overlap = 3;
  o.seed = 42;
  const QuiltResult k = quilt(ctx, ex, {101, 77}, o), t = ref::quilt(ex, {101, 77}, o);
  REQUIRE(k.image.size() == cv::Size(101, 77));
  checkSameQuilt(k, t);
  {  // Progress: one call per placed block, up to the total, and the same quilt.
    QuiltOptions po = o;
    std::vector<std::pair<std::size_t, std::size_t>> calls;
    po.on_progress = [&](std::size_t done, std::size_t total) { calls.push_back({done, total}); };
    const QuiltResult kp = quilt(ctx, ex, {101, 77}, po);
    CHECK(maxAbsDiff(k.image, kp.image) == 0.0);
    REQUIRE(calls.size() == k.blocks.size());
    for (std::size_t i = 0; i < calls.size(); ++i) CHECK(calls[i] == std::make_pair(i + 1, k.blocks.size()));
  }
  // Determinism: the same seed again gives the same quilt, another seed another one.
  const QuiltResult k2 = quilt(ctx, ex, {101, 77}, o);
  CHECK(maxAbsDiff(k.image, k2.image) == 0.0);
  o.seed = 43;
  const QuiltResult k3 = quilt(ctx, ex, {101, 77}, o);
  CHECK(maxAbsDiff(k.image, k3.image) > 0.1);
  // Every output pixel is an exemplar pixel, at the recorded source position.
  for (int y = 0; y < 77; y += 7)
    for (int x = 0; x < 101; x += 5) {
      const cv::Vec2i s = k.source.at<cv::Vec2i>(y, x);
      CHECK(k.image.at<cv::Vec3f>(y, x) == ex.at<cv::Vec3f>(s[1], s[0]));
    }
}

TEST_CASE("quilt output is not a tiling of a generated exemplar", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({96, 96}, 9);
  const QuiltResult r = quilt(ctx, ex, {192, 192});  // default options
  CAPTURE(r.geometry.block, r.geometry.overlap);
  CHECK(r.geometry.block == 48);  // half the exemplar side
  CHECK(r.geometry.overlap == 8);  // a sixth of the block
  const double share = r.tilingShare(ex.size());
  CAPTURE(share);
  CHECK(share < 0.3);
  CHECK(share > 0.0);
  // The metric's tiling share (nearest exemplar patch, 7x7 Lab) agrees: no tiling, and
  // the quilt is far closer to the exemplar than noise would be. (Over the whole output:
  // a 96² crop holds only a few 48² blocks, so one block and its continuation would
  // already be a third of it.)
  const BdsResult b = bidirectionalSimilarity(ctx, r.image, ex);
  CAPTURE(b.tiling_share, b.coherence, b.bds);
  CHECK(b.tiling_share < 0.3);
  CHECK(b.coherence < 5.0);
  // A plain tiling of the exemplar, measured the same way, is caught.
  QuiltResult tiled;
  tiled.source.create(192, 192, CV_32SC2);
  for (int y = 0; y < 192; ++y)
    for (int x = 0; x < 192; ++x) tiled.source.at<cv::Vec2i>(y, x) = {x % 96, y % 96};
  CHECK(tiled.tilingShare(ex.size()) == 1.0);
}

TEST_CASE("quilt reuses the whole exemplar and caps the share of one offset", "[synth]") {
  // Share of exemplar pixels that were copied into the output at least once.
  auto used = [](const QuiltResult& r, cv::Size ex) {
    cv::Mat hit = cv::Mat::zeros(ex, CV_8UC1);
    for (int y = 0; y < r.source.rows; ++y)
      for (int x = 0; x < r.source.cols; ++x) {
        const cv::Vec2i s = r.source.at<cv::Vec2i>(y, x);
        hit.at<uchar>(s[1], s[0]) = 1;
      }
    return double(cv::countNonZero(hit)) / double(ex.area());
  };
  const cv::Mat ex = generatedTexture({64, 64}, 5);
  double plain = 0, preferring = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    QuiltOptions o;
    o.seed = seed;
    preferring += used(ref::quilt(ex, {128, 128}, o), ex.size());
    o.prefer_unused = false;
    plain += used(ref::quilt(ex, {128, 128}, o), ex.size());
  }
  CAPTURE(plain / 3, preferring / 3);
  CHECK(preferring > 1.03 * plain);  // measured 0.80 vs 0.75
  // A periodic exemplar (a 16-pixel pattern repeated 4 x 4 times) matches itself
  // perfectly at many positions of one offset; the cap keeps any offset under 20%.
  const cv::Mat cell = generatedTexture({16, 16}, 6);
  cv::Mat periodic;
  cv::repeat(cell, 4, 4, periodic);
  const QuiltResult r = ref::quilt(periodic, {128, 128});
  CAPTURE(r.geometry.block);
  CHECK(r.tilingShare(periodic.size()) <= 0.2 + 1e-12);
}

TEST_CASE("quilt output is not a tiling of real textures", "[kernel][synth][data]") {
  RETEX_REQUIRE_DATA(data, "textures");
  auto& ctx = testContext();
  int n = 0;
  double worst = 0;
  std::string worst_name;
  for (const auto& [name, tex] : realTextures(data, 128)) {
    const QuiltResult r = quilt(ctx, tex, {2 * tex.cols, 2 * tex.rows});
    const double share = r.tilingShare(tex.size());
    CAPTURE(name, tex.size(), r.geometry.block, r.geometry.overlap, share);
    CHECK(share < 0.3);
    if (share > worst) {
      worst = share;
      worst_name = name;
    }
    ++n;
  }
  CHECK(n > 0);
  WARN(n << " real textures (short side 128, 2x output, default options): largest tiling share " << worst << " ("
         << worst_name << ")");
}

TEST_CASE("quilt produces a 4096 square output", "[kernel][synth][slow]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({64, 64}, 10);
  QuiltOptions o;
  o.block_size = 32;
  o.overlap = 5;
  const auto t0 = std::chrono::steady_clock::now();
  const QuiltResult r = quilt(ctx, ex, {4096, 4096}, o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WARN("quilt 4096x4096 from 64x64, block 32, overlap 5: " << s << " s on " << ctx.info().name);
  REQUIRE(r.image.size() == cv::Size(4096, 4096));
  CHECK(r.blocks.size() == std::size_t(152 * 152));
  // The last block reaches the corner: the corner pixel is an exemplar pixel.
  const cv::Vec2i c = r.source.at<cv::Vec2i>(4095, 4095);
  CHECK(r.image.at<cv::Vec3f>(4095, 4095) == ex.at<cv::Vec3f>(c[1], c[0]));
  CHECK(r.tilingShare(ex.size()) < 0.3);
  // Speed is measured in bench/ (retex-bench --filter quilt), not asserted here.
}

TEST_CASE("quilt options and inputs are checked", "[synth]") {
  QuiltOptions o;
  CHECK_NOTHROW(o.check());
  o.block_size = 1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.block_size = 8;
  o.overlap = 8;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.overlap = -1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.tolerance = -0.5f;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.error_floor = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.usage_slack = -1.0f;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.max_offset_share = 0.0f;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o.max_offset_share = 1.5f;
  CHECK_THROWS_AS(o.check(), InvalidArgument);

  const cv::Mat ex = generatedTexture({20, 16}, 11);
  QuiltOptions big;
  big.block_size = 17;  // larger than the exemplar's 16 rows
  CHECK_THROWS_AS(ref::quilt(ex, {40, 40}, big), InvalidInput);
  CHECK_THROWS_AS(quilt(testContext(), ex, {40, 40}, big), InvalidInput);
  QuiltOptions ov;
  ov.block_size = 8;
  ov.overlap = 9;
  CHECK_THROWS_AS(ref::quilt(ex, {40, 40}, ov), InvalidArgument);
  QuiltOptions auto_block;
  auto_block.overlap = 8;  // the auto block for a 16-pixel side is 8
  CHECK_THROWS_AS(ref::quilt(ex, {40, 40}, auto_block), InvalidArgument);
  CHECK_THROWS_AS(ref::quilt(ex, {0, 40}), InvalidInput);
  CHECK_THROWS_AS(ref::quilt(ex, {40, 0}), InvalidInput);
  CHECK_THROWS_AS(ref::quilt(ex, {40, 100000}), InvalidInput);
  CHECK_THROWS_AS(ref::quilt(cv::Mat(), {40, 40}), InvalidInput);
  CHECK_THROWS_AS(ref::quilt(randomImage({1, 5}, 3, 1), {40, 40}), InvalidInput);
  CHECK_THROWS_AS(ref::quilt(randomImage({20, 20}, 1, 1), {40, 40}), InvalidInput);
  // A 1x1 output and an output smaller than one block work.
  CHECK(ref::quilt(ex, {1, 1}).image.size() == cv::Size(1, 1));
  CHECK(ref::quilt(ex, {5, 3}).image.size() == cv::Size(5, 3));
}

}  // namespace retex::test
