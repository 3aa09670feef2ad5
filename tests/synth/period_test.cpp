#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "synth/period.h"
#include "synth/quilt.h"
#include "synth_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A lattice of dark discs on a light ground with basis (a, b), plus a little noise.
cv::Mat latticeImage(cv::Size size, cv::Vec2d a, cv::Vec2d b, double radius, std::uint64_t seed) {
  cv::Mat img(size, CV_32FC3, cv::Scalar(0.85, 0.8, 0.75));
  for (int j = -40; j <= 40; ++j)
    for (int i = -40; i <= 40; ++i) {
      const cv::Point2d c = cv::Point2d(i * a[0] + j * b[0], i * a[1] + j * b[1]);
      if (c.x < -radius || c.y < -radius || c.x > size.width + radius || c.y > size.height + radius) continue;
      cv::circle(img, cv::Point(int(std::lround(c.x * 16)), int(std::lround(c.y * 16))), int(radius * 16),
                 cv::Scalar(0.1, 0.1, 0.12), cv::FILLED, cv::LINE_AA, 4);
    }
  cv::Mat noise = randomImage(size, 3, seed);
  return img + 0.05 * (noise - cv::Scalar::all(0.5));
}

// Lengths of a basis, shorter first.
std::pair<double, double> lengths(const PeriodEstimate& e) {
  const double a = cv::norm(e.t1), b = cv::norm(e.t2);
  return {std::min(a, b), std::max(a, b)};
}

}  // namespace

TEST_CASE("detectPeriod finds the lattice of square, oblique and masked patterns", "[synth]") {
  struct Case {
    cv::Size size;
    cv::Vec2d a, b;
  };
  for (const Case& c : {Case{{97, 83}, {13, 0}, {0, 13}}, Case{{160, 140}, {20, 7}, {-6, 18}}, Case{{1, 1}, {0, 0}, {0, 0}},
                        Case{{333, 300}, {31, 0}, {15.5, 27}}}) {
    CAPTURE(c.size.width, c.size.height, c.a[0], c.a[1], c.b[0], c.b[1]);
    if (c.size.area() < 16) {
      REQUIRE_THROWS_AS(detectPeriod(cv::Mat(c.size, CV_32FC3, cv::Scalar::all(0.5))), InvalidInput);
      continue;
    }
    const cv::Mat img = latticeImage(c.size, c.a, c.b, 3.0, 5);
    const PeriodEstimate e = detectPeriod(img);
    REQUIRE(e.periodic);
    CAPTURE(e.t1[0], e.t1[1], e.t2[0], e.t2[1], e.rho1, e.rho2);
    // The reduced basis spans the same lattice: its lengths are the true basis's (reduced) ones.
    const double la = cv::norm(c.a), lb = cv::norm(c.b);
    const auto [s, l] = lengths(e);
    CHECK(s == Approx(std::min(la, lb)).epsilon(0.05));
    CHECK(l == Approx(std::max(la, lb)).epsilon(0.05));
    CHECK(e.t1[1] > -0.5f);  // y >= 0 before the sub-pixel refinement
    CHECK(e.extent() > 0);
    // Half the image masked out: the same lattice from the valid half.
    cv::Mat valid = cv::Mat::zeros(c.size, CV_8UC1);
    valid(cv::Rect(0, 0, c.size.width, c.size.height / 2 + 8)).setTo(255);
    const PeriodEstimate m = detectPeriod(img, valid);
    REQUIRE(m.periodic);
    const auto [ms, ml] = lengths(m);
    CHECK(ms == Approx(s).epsilon(0.08));
    CHECK(ml == Approx(l).epsilon(0.08));
  }
}

TEST_CASE("detectPeriod finds no lattice in a stochastic texture and one vector in stripes", "[synth]") {
  const PeriodEstimate e = detectPeriod(randomImage({120, 100}, 3, 3));
  CHECK_FALSE(e.periodic);
  CHECK_FALSE(e.has_t1);
  CHECK(e.extent() == 0.0f);
  cv::Mat stripes(100, 120, CV_32FC3);
  for (int y = 0; y < stripes.rows; ++y)
    for (int x = 0; x < stripes.cols; ++x) stripes.at<cv::Vec3f>(y, x) = cv::Vec3f::all(0.5f + 0.4f * std::sin(2 * CV_PI * x / 11.0));
  const PeriodEstimate s = detectPeriod(stripes);
  REQUIRE(s.has_t1);
  CHECK_FALSE(s.periodic);
  CHECK(std::abs(s.t1[0]) == Approx(11.0).epsilon(0.05));
  CHECK(std::abs(s.t1[1]) < 0.6);
  // Bad input and options.
  CHECK_THROWS_AS(detectPeriod(cv::Mat()), InvalidInput);
  CHECK_THROWS_AS(detectPeriod(stripes, cv::Mat::zeros(10, 10, CV_8UC1)), InvalidInput);
  CHECK_THROWS_AS(detectPeriod(stripes, cv::Mat::zeros(stripes.size(), CV_8UC1)), InvalidInput);
  PeriodOptions bad;
  bad.threshold = 0;
  CHECK_THROWS_AS(detectPeriod(stripes, {}, bad), InvalidArgument);
  bad = {};
  bad.max_lag = -1;
  CHECK_THROWS_AS(detectPeriod(stripes, {}, bad), InvalidArgument);
  const cv::Mat rho = autocorrelation(stripes, {});
  REQUIRE(rho.rows == 2 * 50 + 1);
  CHECK(rho.at<float>(50, 50) == Approx(1.0f).margin(1e-3));
  CHECK(rho.at<float>(50, 50 + 11) > 0.8f);
}

TEST_CASE("quilt's automatic block covers a regular exemplar's period", "[synth]") {
  auto& ctx = testContext();
  // Period 41 px: the size rule alone gives min(64, max(8, 96 / 2)) = 48 < 1.25 x 41 (with period_block).
  const cv::Mat ex = latticeImage({96, 96}, {41, 0}, {0, 41}, 6.0, 2);
  QuiltOptions o;
  CHECK(resolveQuiltBlock(ex, o).block_size == 0);  // off by default
  o.period_block = true;
  const QuiltOptions r = resolveQuiltBlock(ex, o);
  CHECK(r.block_size >= 51);
  CHECK(r.block_size <= 53);
  QuiltOptions fixed;
  fixed.period_block = true;
  fixed.block_size = 20;
  CHECK(resolveQuiltBlock(ex, fixed).block_size == 20);
  CHECK(resolveQuiltBlock(randomImage({96, 96}, 3, 1), o).block_size == 0);
  const QuiltResult q = quilt(ctx, ex, {160, 160}, o);
  CHECK(q.geometry.block == r.block_size);
  // The output keeps the exemplar's grid.
  const PeriodEstimate e = detectPeriod(q.image);
  REQUIRE(e.periodic);
  const auto [s, l] = lengths(e);
  CHECK(s == Approx(41.0).epsilon(0.1));
  CHECK(l == Approx(41.0).epsilon(0.1));
}

}  // namespace retex::test
