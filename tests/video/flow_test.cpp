#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "support/cl_support.h"
#include "support/test_support.h"
#include "video/flow.h"
#include "video/synthetic_flow.h"

namespace retex::test {

namespace {
std::vector<cv::Size> flowSizes() { return {{1, 1}, {2, 3}, {17, 9}, {33, 65}, {1, 29}, {517, 301}}; }

// A smooth random grey image in grey levels (random values blurred), so derivatives are O(1..10).
cv::Mat greyImage(cv::Size s, std::uint64_t seed) {
  cv::Mat g = randomImage(s, 1, seed, 0.0f, 255.0f);
  cv::GaussianBlur(g, g, cv::Size(), 1.5, 1.5, cv::BORDER_REPLICATE);
  return g;
}
cv::Mat randomFlow(cv::Size s, std::uint64_t seed, float mag) { return randomImage(s, 2, seed, -mag, mag); }

// Max |a - b| relative to max(1, max |b|) per channel.
double relDiff(const cv::Mat& a, const cv::Mat& b) {
  double m = 1.0;
  cv::minMaxLoc(cv::abs(b.reshape(1)), nullptr, &m);
  return maxAbsDiff(a, b) / std::max(1.0, m);
}
}  // namespace

TEST_CASE("flow derivatives kernel matches its twin on odd sizes", "[kernel][video]") {
  auto& ctx = testContext();
  for (cv::Size s : flowSizes()) {
    CAPTURE(sizeLabel(s, 1), ctx.info().name);
    cv::Mat g = greyImage(s, 3 + s.area());
    cv::Mat k = video::detail::derivs(ctx, g, 0.3f), t = ref::flowDerivs(g, 0.3f);
    REQUIRE(k.size() == s);
    CHECK(maxAbsDiff(k, t) <= 1e-3);  // grey levels: float rounding of the 5-point stencil
  }
}

TEST_CASE("flow warp kernel matches its twin on odd sizes, targets outside give zero terms", "[kernel][video]") {
  auto& ctx = testContext();
  for (cv::Size s : flowSizes()) {
    CAPTURE(sizeLabel(s, 2), ctx.info().name);
    cv::Mat d0 = ref::flowDerivs(greyImage(s, 5 + s.area()), 0.3f), d1 = ref::flowDerivs(greyImage(s, 9 + s.area()), 0.3f);
    cv::Mat f = randomFlow(s, 11, 4.0f);
    cv::Mat k = video::detail::warpTerms(ctx, d0, d1, f), t = ref::flowWarpTerms(d0, d1, f);
    REQUIRE(k.size() == s);
    CHECK(maxAbsDiff(k, t) <= 1e-3);
  }
  cv::Mat d = ref::flowDerivs(greyImage({8, 8}, 1), 0.3f);
  cv::Mat f(8, 8, CV_32FC2, cv::Scalar(-100, 0));
  cv::Mat t = ref::flowWarpTerms(d, d, f);
  CHECK(cv::norm(t.reshape(1), cv::NORM_INF) == 0.0);
}

TEST_CASE("flow coefficient kernel matches its twin on odd sizes", "[kernel][video]") {
  auto& ctx = testContext();
  video::FlowOptions o;
  o.edge_k = 0.3f;  // edge-aware weights on
  for (cv::Size s : flowSizes()) {
    CAPTURE(sizeLabel(s, 6), ctx.info().name);
    cv::Mat d0 = ref::flowDerivs(greyImage(s, 15 + s.area()), o.edge_k), d1 = ref::flowDerivs(greyImage(s, 19 + s.area()), o.edge_k);
    cv::Mat fw = randomFlow(s, 21, 2.0f), f = fw + randomFlow(s, 23, 0.3f);
    cv::Mat terms = ref::flowWarpTerms(d0, d1, fw);
    cv::Mat k = video::detail::coeffs(ctx, terms, d0, f, fw, o), t = ref::flowCoeffs(terms, d0, f, fw, o);
    REQUIRE(k.size() == s);
    CHECK(relDiff(k, t) <= 1e-4);  // relative to the largest coefficient
  }
}

TEST_CASE("fused flow warp + coefficient kernel matches its twin on odd sizes", "[kernel][video]") {
  auto& ctx = testContext();
  video::FlowOptions o;
  o.edge_k = 0.3f;
  for (cv::Size s : flowSizes()) {
    CAPTURE(sizeLabel(s, 6), ctx.info().name);
    cv::Mat d0 = ref::flowDerivs(greyImage(s, 25 + s.area()), o.edge_k), d1 = ref::flowDerivs(greyImage(s, 29 + s.area()), o.edge_k);
    cv::Mat f = randomFlow(s, 31, 4.0f);  // some targets leave the image
    cv::Mat k = video::detail::warpCoeffs(ctx, d0, d1, f, o), t = ref::flowWarpCoeffs(d0, d1, f, o);
    REQUIRE(k.size() == s);
    CHECK(relDiff(k, t) <= 1e-4);  // relative to the largest coefficient
  }
}

TEST_CASE("flow red-black SOR and block Jacobi kernels match their twins on odd sizes", "[kernel][video]") {
  auto& ctx = testContext();
  video::FlowOptions o;
  for (cv::Size s : flowSizes()) {
    CAPTURE(sizeLabel(s, 2), ctx.info().name);
    cv::Mat d0 = ref::flowDerivs(greyImage(s, 25 + s.area()), o.edge_k), d1 = ref::flowDerivs(greyImage(s, 29 + s.area()), o.edge_k);
    cv::Mat fw = randomFlow(s, 31, 2.0f);
    cv::Mat coef = ref::flowCoeffs(ref::flowWarpTerms(d0, d1, fw), d0, fw, fw, o);
    cv::Mat k = video::detail::sor(ctx, fw, coef, 3, 1.6f), t = ref::flowSor(fw, coef, 3, 1.6f);
    REQUIRE(k.size() == s);
    CHECK(maxAbsDiff(k, t) <= 1e-3);  // pixels, after 3 sweeps
    cv::Mat kj = video::detail::jacobi(ctx, fw, coef, 3, 0.9f), tj = ref::flowJacobi(fw, coef, 3, 0.9f);
    CHECK(maxAbsDiff(kj, tj) <= 1e-3);
  }
}

TEST_CASE("flow resize kernel matches its twin and scales the vectors", "[kernel][video]") {
  auto& ctx = testContext();
  for (cv::Size s : flowSizes()) {
    for (cv::Size d : {cv::Size(2 * s.width, 2 * s.height), cv::Size((s.width + 1) / 2, (s.height + 1) / 2),
                       cv::Size(7, 5)}) {
      CAPTURE(sizeLabel(s, 2), sizeLabel(d, 2), ctx.info().name);
      cv::Mat f = randomFlow(s, 41, 5.0f);
      const cv::Mat t = ref::flowResize(f, d);
      for (int layout = 0; layout < 4; ++layout) {  // source / destination buffer planar or interleaved
        CAPTURE(layout);
        cv::Mat k = video::detail::resizeFlow(ctx, f, d, layout & 1, layout & 2);
        REQUIRE(k.size() == d);
        CHECK(maxAbsDiff(k, t) <= 5e-4);  // pixels, vectors up to 10 px: float rounding of the bilinear blend
      }
    }
    // A same-size call is an exact layout conversion (flow() downloads its result through it).
    cv::Mat f = randomFlow(s, 43, 5.0f);
    CHECK(maxAbsDiff(video::detail::resizeFlow(ctx, f, s, false, true), f) == 0.0);
    CHECK(maxAbsDiff(video::detail::resizeFlow(ctx, f, s, true, false), f) == 0.0);
  }
  cv::Mat c(10, 20, CV_32FC2, cv::Scalar(1.5, -2.0));
  cv::Mat up = ref::flowResize(c, {40, 20});
  CHECK(up.at<cv::Vec2f>(7, 33)[0] == Approx(3.0f));
  CHECK(up.at<cv::Vec2f>(7, 33)[1] == Approx(-4.0f));
}

TEST_CASE("flow consistency kernel matches its twin on odd sizes", "[kernel][video]") {
  auto& ctx = testContext();
  for (cv::Size s : flowSizes()) {
    CAPTURE(sizeLabel(s, 1), ctx.info().name);
    cv::Mat f = randomFlow(s, 51, 1.5f), b = -f + randomFlow(s, 53, 0.5f);
    cv::Mat k = video::consistency(ctx, f, b), t = ref::flowConsistency(f, b);
    REQUIRE(k.size() == s);
    CHECK(maxAbsDiff(k, t) <= 1e-4);
  }
}

TEST_CASE("flow: whole refinement on the device matches the CPU twin", "[kernel][video]") {
  auto& ctx = testContext();
  video::FlowOptions o;
  o.init = video::FlowInit::Zero;
  o.levels = 0;
  o.edge_k = 0.3f;
  for (cv::Size s : {cv::Size(1, 1), cv::Size(17, 9), cv::Size(33, 65)}) for (int solver : {0, 1}) {
    o.solver = solver;
    CAPTURE(sizeLabel(s, 1), solver, ctx.info().name);
    cv::Mat a = greyImage(s, 61), b;
    cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 0.7, 0, 1, -0.4);
    cv::warpAffine(a, b, shift, s, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::Mat k = video::flow(ctx, a / 255.0f, b / 255.0f, o), t = ref::flow(a / 255.0f, b / 255.0f, o);
    REQUIRE(k.size() == s);
    CHECK(maxAbsDiff(k, t) <= 2e-3);  // pixels: float differences through the whole schedule
  }
  // 8-bit BGR frames with the DIS start (video::flow hands DIS the 8-bit grey directly, the
  // twin rounds its float grey), both level schedules (fine_sor_iterations != sor_iterations).
  video::FlowOptions d;
  for (cv::Size s : {cv::Size(33, 65), cv::Size(70, 41)}) {
    CAPTURE(sizeLabel(s, 3), ctx.info().name);
    cv::Mat a = greyImage(s, 67), b, a8, b8;
    cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 1.3, 0, 1, 0.6);
    cv::warpAffine(a, b, shift, s, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    a.convertTo(a8, CV_8U);
    b.convertTo(b8, CV_8U);
    cv::cvtColor(a8, a8, cv::COLOR_GRAY2BGR);
    cv::cvtColor(b8, b8, cv::COLOR_GRAY2BGR);
    cv::Mat k = video::flow(ctx, a8, b8, d), t = ref::flow(a8, b8, d);
    REQUIRE(k.size() == s);
    CHECK(maxAbsDiff(k, t) <= 2e-3);
  }
}

TEST_CASE("flow options: check() names the bad field, bad frames are rejected", "[video]") {
  auto& ctx = testContext();
  auto bad = [](auto mutate, const std::string& field) {
    video::FlowOptions o;
    mutate(o);
    try {
      o.check();
      FAIL("no error for " << field);
    } catch (const InvalidArgument& e) {
      CHECK(std::string(e.what()).find(field) != std::string::npos);
    }
  };
  bad([](auto& o) { o.dis_preset = 3; }, "dis_preset");
  bad([](auto& o) { o.large_dis_preset = -1; }, "large_dis_preset");
  bad([](auto& o) { o.large_flow = -1.0f; }, "large_flow");
  bad([](auto& o) { o.omega = 2.0f; }, "omega");
  bad([](auto& o) { o.epsilon = 0.0f; }, "epsilon");
  bad([](auto& o) { o.levels = -1; }, "levels");
  bad([](auto& o) { o.fixed_point = 0; }, "fixed_point");
  bad([](auto& o) { o.fine_sor_iterations = -1; }, "fine_sor_iterations");
  bad([](auto& o) { o.alpha = -1.0f; }, "alpha");
  video::ConsistencyOptions c;
  c.absolute = 0.0f;
  CHECK_THROWS_AS(c.check(), InvalidArgument);
  cv::Mat a(10, 12, CV_8UC3, cv::Scalar::all(100)), b(11, 12, CV_8UC3, cv::Scalar::all(100));
  CHECK_THROWS_AS(video::flow(ctx, a, b), InvalidInput);
  CHECK_THROWS_AS(video::flow(ctx, a, cv::Mat()), InvalidInput);
  CHECK_THROWS_AS(video::consistency(ctx, cv::Mat(4, 4, CV_32FC2), cv::Mat(4, 5, CV_32FC2)), InvalidInput);
}

TEST_CASE("flow: accuracy on a synthetic exact-warp pair of a real photo", "[video][data]") {
  RETEX_REQUIRE_DATA(data, "photos/mate_wood_plank.jpg");
  auto& ctx = testContext();
  cv::Mat photo = cv::imread((data / "photos/mate_wood_plank.jpg").string(), cv::IMREAD_COLOR);
  REQUIRE(!photo.empty());
  SyntheticFlowOptions so;
  so.size = {256, 160};
  so.max_flow = 6.0f;
  so.seed = 5;
  auto p = makeSyntheticFlowPair(photo, so);
  CAPTURE(ctx.info().name);
  cv::Mat zero = cv::Mat::zeros(p.truth.size(), CV_32FC2);
  const double epe0 = endPointError(zero, p.truth, p.valid);
  cv::Mat f = video::flow(ctx, p.frame0, p.frame1);
  const double epe = endPointError(f, p.truth, p.valid);
  const video::FlowOptions d;
  const double epe_init =
      endPointError(video::initialFlow(video::flowGrey(p.frame0, 0), video::flowGrey(p.frame1, 0), d), p.truth, p.valid);
  video::FlowOptions zo;
  zo.init = video::FlowInit::Zero;
  zo.levels = 0;
  const double epe_zero_init = endPointError(video::flow(ctx, p.frame0, p.frame1, zo), p.truth, p.valid);
  CAPTURE(epe0, epe_init, epe, epe_zero_init);
  CHECK(epe0 > 2.0);
  CHECK(epe < 0.25);
  CHECK(epe < 0.8 * epe_init);  // the refinement improves on the DIS field it starts from
  CHECK(epe_zero_init < 0.5);
}

TEST_CASE("flow consistency flags a synthetically occluded region", "[video]") {
  auto& ctx = testContext();
  // Forward: a 16x16 block moves 6 px right over a static background. Backward: zero,
  // except where the block lies in frame 1 (x in [26, 42)), which maps back 6 px left.
  // The background strip x in [36, 42) that the block covers in frame 1 has no match.
  const cv::Size s(64, 48);
  cv::Mat fwd = cv::Mat::zeros(s, CV_32FC2), bwd = cv::Mat::zeros(s, CV_32FC2);
  const cv::Rect block(20, 16, 16, 16);
  fwd(block).setTo(cv::Scalar(6, 0));
  bwd(block + cv::Point(6, 0)).setTo(cv::Scalar(-6, 0));
  cv::Mat conf = video::consistency(ctx, fwd, bwd);
  CAPTURE(ctx.info().name);
  // Those background pixels' zero forward flow meets the backward -6: occluded.
  const cv::Rect occluded(36, 16, 6, 16);
  CHECK(cv::mean(conf(occluded))[0] == Approx(0.0).margin(1e-6));
  // The block itself and the far background are consistent.
  CHECK(cv::mean(conf(block))[0] > 0.99);
  CHECK(cv::mean(conf(cv::Rect(0, 0, 16, 48)))[0] > 0.99);
}

}  // namespace retex::test
