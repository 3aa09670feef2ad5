// Coherent Point Drift: the E-step kernel against its twin (1 x 1, sizes not divisible by the
// work-group size, a large one) and the non-rigid registration of a known smooth warp.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/rng.h"
#include "pipelines/colorize/cpd.h"
#include "support/cl_support.h"

namespace retex::test {

namespace {

std::vector<cv::Vec2f> randomPoints(int n, std::uint64_t seed, float scale) {
  Rng rng(seed);
  std::vector<cv::Vec2f> p(static_cast<size_t>(n));
  for (auto& v : p) v = cv::Vec2f(rng.uniform() * scale, rng.uniform() * scale);
  return p;
}

}  // namespace

TEST_CASE("colorize: CPD E-step kernel matches its twin", "[kernel]") {
  cl::Context& ctx = testContext();
  // (N, M): 1 x 1, odd sizes off the work-group multiple, and a large case.
  const std::pair<int, int> sizes[] = {{1, 1}, {37, 129}, {255, 3}, {2000, 1500}};
  for (auto [n, m] : sizes) {
    const auto x = randomPoints(n, 11 + std::uint64_t(n), 10.f), y = randomPoints(m, 23 + std::uint64_t(m), 10.f);
    const float sigma2 = 4.0f, c = 0.05f;
    const colorize::CpdEStep k = colorize::cpdEStep(ctx, x, y, sigma2, c);
    const colorize::CpdEStep r = colorize::ref::cpdEStep(x, y, sigma2, c);
    CAPTURE(n, m, ctx.info().label());
    REQUIRE(k.p1.size() == size_t(m));
    REQUIRE(k.pt1.size() == size_t(n));
    // Tolerance: float32 sums of up to 2000 exp terms in the same order; exp differs by a few ulp.
    double worst = 0;
    for (int j = 0; j < m; ++j) {
      worst = std::max(worst, std::abs(double(k.p1[size_t(j)]) - r.p1[size_t(j)]) / (1e-6 + std::abs(r.p1[size_t(j)])));
      for (int d = 0; d < 2; ++d)
        worst = std::max(worst, std::abs(double(k.px[size_t(j)][d]) - r.px[size_t(j)][d]) / (1e-5 + std::abs(r.px[size_t(j)][d])));
    }
    for (int i = 0; i < n; ++i) worst = std::max(worst, std::abs(double(k.pt1[size_t(i)]) - r.pt1[size_t(i)]));
    CAPTURE(worst);
    CHECK(worst < 1e-4);
  }
}

TEST_CASE("colorize: CPD E-step sums are posteriors", "[colorize]") {
  // Without outliers (c = 0) every image point's posteriors sum to 1.
  const auto x = randomPoints(50, 1, 5.f), y = randomPoints(40, 2, 5.f);
  const colorize::CpdEStep r = colorize::ref::cpdEStep(x, y, 2.0f, 0.0f);
  double total = 0;
  for (float v : r.p1) total += v;
  CHECK(total == Approx(50.0).epsilon(1e-4));
  for (float v : r.pt1) CHECK(v == Approx(1.0f).epsilon(1e-5));
}

TEST_CASE("colorize: non-rigid CPD undoes a smooth warp", "[colorize]") {
  cl::Context& ctx = testContext();
  // A grid (the photo's samples) and the same grid bent and shifted (the render's samples).
  std::vector<cv::Vec2f> x, y;
  for (int j = 0; j < 14; ++j)
    for (int i = 0; i < 14; ++i) {
      const float u = float(i) * 4, v = float(j) * 4;
      x.emplace_back(u, v);
      y.emplace_back(u + 3.0f + 2.0f * std::sin(v / 15.0f), v - 2.0f + 1.5f * std::cos(u / 20.0f));
    }
  double before = 0, after = 0;
  const colorize::CpdResult r = colorize::cpdNonRigid(ctx, x, y, {});
  for (size_t k = 0; k < x.size(); ++k) {
    before += cv::norm(y[k] - x[k]);
    after += cv::norm(r.moved[k] - x[k]);
  }
  before /= double(x.size());
  after /= double(x.size());
  CAPTURE(before, after, r.iterations, r.sigma2);
  CHECK(after < 0.25 * before);
}

TEST_CASE("colorize: CPD options name the bad field", "[colorize]") {
  colorize::CpdOptions o;
  o.w = 1.0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("w must"));
  o = {};
  o.beta = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("beta"));
  CHECK_THROWS(colorize::cpdNonRigid(testContext(), {}, {{0, 0}}, {}));
}

}  // namespace retex::test
