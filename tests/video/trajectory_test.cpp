// Bilateral trajectory smoothing (lib/video/trajectory): kernel vs twin, and the properties
// that make it a smoother of trajectories rather than of positions.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "core/error.h"
#include "support/cl_support.h"
#include "video/trajectory.h"
#include "video/trajectory_fixtures.h"

namespace retex::test {

namespace {

using video::Trajectories;
using video::TrajectorySmoothOptions;

// Largest |kernel - twin| over the samples inside spans; outside them both must return the
// input bit for bit (NaN there in the fixtures).
double maxSpanDiff(const Trajectories& in, const Trajectories& a, const Trajectories& b) {
  REQUIRE(a.positions.size() == in.positions.size());
  REQUIRE(b.positions.size() == in.positions.size());
  double d = 0;
  for (int i = 0; i < in.points; ++i)
    for (int t = 0; t < in.frames; ++t) {
      if (in.valid(i, t)) {
        d = std::max(d, double(cv::norm(a.at(i, t) - b.at(i, t), cv::NORM_INF)));
      } else {
        CHECK(std::memcmp(&a.at(i, t), &in.at(i, t), sizeof(cv::Vec2f)) == 0);
        CHECK(std::memcmp(&b.at(i, t), &in.at(i, t), sizeof(cv::Vec2f)) == 0);
      }
    }
  return d;
}

// RMS distance to the truth over the samples inside spans.
double rmsError(const Trajectories& p, const Trajectories& truth) {
  double s = 0;
  std::size_t n = 0;
  for (int i = 0; i < p.points; ++i)
    for (int t = p.first[std::size_t(i)]; t <= p.last[std::size_t(i)]; ++t, ++n) {
      const cv::Vec2f d = p.at(i, t) - truth.at(i, t);
      s += double(d.dot(d));
    }
  return std::sqrt(s / double(std::max<std::size_t>(1, n)));
}

}  // namespace

// Tolerance: the kernel is float32 (moments in closed form, a polynomial exp2), the twin
// double; on positions of ~1000 px with offsets of a few px the passes agree to ~1e-4 px.
constexpr double kTol = 2e-3;

TEST_CASE("smoothTrajectories kernel matches its twin on odd counts, short and partial spans", "[kernel][video]") {
  auto& ctx = testContext();
  struct Shape {
    int n, f, radius;
  };
  // 1 point x 1 frame; 1 point; 7 x 13; a window larger than the clip; 1000+ points.
  const Shape shapes[] = {{1, 1, 15}, {1, 40, 3}, {7, 13, 4}, {5, 9, 20}, {1003, 37, 15}};
  for (const Shape& s : shapes)
    for (int degree : {1, 2})
      for (bool auto_sigma : {true, false}) {
        CAPTURE(s.n, s.f, s.radius, degree, auto_sigma, ctx.info().name);
        const auto fx = makeTrajectories(s.n, s.f, std::uint64_t(s.n * 131 + s.f), true);
        TrajectorySmoothOptions o;
        o.radius = s.radius;
        o.degree = degree;
        o.iterations = 2;
        if (!auto_sigma) o.sigma_r = 1.5f;
        const Trajectories k = video::smoothTrajectories(ctx, fx.noisy, o);
        const Trajectories t = ref::smoothTrajectories(fx.noisy, o);
        REQUIRE(k.points == s.n);
        REQUIRE(k.frames == s.f);
        CHECK(k.first == fx.noisy.first);
        CHECK(k.last == fx.noisy.last);
        CHECK(maxSpanDiff(fx.noisy, k, t) <= kTol);
      }
}

TEST_CASE("smoothTrajectories with one-sided fits: kernel matches its twin", "[kernel][video]") {
  auto& ctx = testContext();
  struct Shape {
    int n, f, radius;
  };
  const Shape shapes[] = {{1, 1, 15}, {7, 13, 4}, {5, 9, 20}, {401, 37, 15}};
  for (const Shape& s : shapes)
    for (bool auto_sigma : {true, false}) {
      CAPTURE(s.n, s.f, s.radius, auto_sigma, ctx.info().name);
      const auto fx = makeTrajectories(s.n, s.f, std::uint64_t(s.n * 7 + s.f), true);
      TrajectorySmoothOptions o;
      o.radius = s.radius;
      o.one_sided = true;
      o.iterations = 2;
      if (!auto_sigma) o.sigma_r = 1.5f;
      CHECK(maxSpanDiff(fx.noisy, video::smoothTrajectories(ctx, fx.noisy, o), ref::smoothTrajectories(fx.noisy, o)) <=
            kTol);
    }
}

TEST_CASE("smoothTrajectories: every lane width of the kernel gives the twin's result", "[kernel][video]") {
  auto& ctx = testContext();
  const auto fx = makeTrajectories(29, 53, 5, true, 1.0f, 0.03f);
  TrajectorySmoothOptions o;
  o.radius = 7;
  o.sigma_s = 4.0f;
  const Trajectories t = ref::smoothTrajectories(fx.noisy, o);
  for (int lanes : {1, 4, 8, 16}) {
    CAPTURE(lanes, ctx.info().name);
    video::detail::TrajectorySmoother smoother(ctx, fx.noisy, o, lanes);
    REQUIRE(smoother.lanes() == lanes);
    smoother.passes(o.iterations);
    const Trajectories k = smoother.download();
    CHECK(maxSpanDiff(fx.noisy, k, t) <= kTol);
  }
}

TEST_CASE("smoothTrajectories removes a one-frame jump and keeps steady and curved motion", "[kernel][video]") {
  auto& ctx = testContext();
  const int F = 61;
  Trajectories truth(4, F);
  for (int t = 0; t < F; ++t) {
    const float ft = float(t);
    truth.at(0, t) = {120.0f + 2.5f * ft, 340.0f - 1.25f * ft};  // steady (jump added below)
    truth.at(1, t) = {500.0f - 3.0f * ft, 80.0f + 0.75f * ft};   // steady
    // Circles of radius 40 px turning 0.02 and 0.05 rad per frame (34 and 86 degrees per window).
    truth.at(2, t) = {300.0f + 40.0f * std::cos(0.02f * ft), 300.0f + 40.0f * std::sin(0.02f * ft)};
    truth.at(3, t) = {600.0f + 40.0f * std::cos(0.05f * ft), 300.0f + 40.0f * std::sin(0.05f * ft)};
  }
  Trajectories in = truth;
  in.at(0, 30) += cv::Vec2f(12.0f, -16.0f);  // a 20 px jump in one frame
  for (bool kernel : {true, false})
    for (bool one_sided : {false, true}) {
      TrajectorySmoothOptions o;  // defaults: radius 15, auto sigmas, quadratic, 3 passes
      o.one_sided = one_sided;
      CAPTURE(kernel, one_sided, ctx.info().name);
      const Trajectories out = kernel ? video::smoothTrajectories(ctx, in, o) : ref::smoothTrajectories(in, o);
      const double residual = cv::norm(out.at(0, 30) - truth.at(0, 30));
      double others = 0, steady = 0, curved = 0, tight = 0;
      for (int t = 0; t < F; ++t) {
        if (t != 30) others = std::max(others, double(cv::norm(out.at(0, t) - truth.at(0, t))));
        steady = std::max(steady, double(cv::norm(out.at(1, t) - truth.at(1, t))));
        curved = std::max(curved, double(cv::norm(out.at(2, t) - truth.at(2, t))));
        tight = std::max(tight, double(cv::norm(out.at(3, t) - truth.at(3, t))));
      }
      CAPTURE(residual, others, steady, curved, tight);
      // Measured centred / one_sided: jump left 0.58 / 0.012 px, neighbours 0.57 / 0.0001 px,
      // curves 0.012 / 0.0067 and 0.18 / 0.10 px.
      CHECK(residual < 0.04 * 20.0);  // the jump: < 4% of it is left
      CHECK(others < 0.04 * 20.0);    // its neighbours' motion fits saw it: moved < 4% of it
      CHECK(steady < 1e-3);           // a fixed point (float rounding of ~500 px positions)
      CHECK(curved < 0.02);           // 34 degrees per window: kept (worst at the span ends)
      CHECK(tight < 0.25);  // 86 degrees per window: the quadratic fit misses the cubic term at the ends (0.18 px)
    }
}

TEST_CASE("smoothTrajectories keeps a step with one-sided fits and ramps it without", "[kernel][video]") {
  auto& ctx = testContext();
  const int F = 61;
  Trajectories truth(2, F);
  cv::RNG rng(11);
  for (int t = 0; t < F; ++t) {
    const float ft = float(t);
    truth.at(0, t) = {120.0f + 2.5f * ft, 340.0f - 1.25f * ft};
    truth.at(1, t) = {520.0f - 1.5f * ft, 140.0f + 2.0f * ft};
    if (t >= 30) truth.at(0, t) += cv::Vec2f(12.0f, -16.0f), truth.at(1, t) += cv::Vec2f(-12.0f, -16.0f);
  }
  Trajectories noisy = truth;
  for (int t = 0; t < F; ++t)
    noisy.at(1, t) += cv::Vec2f(float(rng.gaussian(0.5)), float(rng.gaussian(0.5)));  // 20 px steps
  TrajectorySmoothOptions o;
  o.one_sided = true;
  for (bool kernel : {true, false}) {
    CAPTURE(kernel, ctx.info().name);
    const Trajectories sharp = kernel ? video::smoothTrajectories(ctx, noisy, o) : ref::smoothTrajectories(noisy, o);
    const Trajectories ramp = kernel ? video::smoothTrajectories(ctx, noisy) : ref::smoothTrajectories(noisy);
    double clean = 0, noisy_step = 0, ramped = 0;
    for (int t = 0; t < F; ++t) {
      clean = std::max(clean, double(cv::norm(sharp.at(0, t) - truth.at(0, t))));
      noisy_step = std::max(noisy_step, double(cv::norm(sharp.at(1, t) - truth.at(1, t))));
      ramped = std::max(ramped, double(cv::norm(ramp.at(0, t) - truth.at(0, t))));
    }
    CAPTURE(clean, noisy_step, ramped);
    CHECK(clean < 0.01);      // noise-free: the step stays sharp
    CHECK(noisy_step < 2.0);  // 0.5 px noise: within a few sigma of the truth at the step (1.34 px)
    CHECK(ramped > 5.0);      // the default (centred fit) ramps it: documented limitation
  }
}

TEST_CASE("smoothTrajectories reduces noise on smooth trajectories", "[kernel][video]") {
  auto& ctx = testContext();
  const auto fx = makeTrajectories(200, 120, 9, false, 1.0f, 0.0f);
  const double before = rmsError(fx.noisy, fx.truth);
  TrajectorySmoothOptions o;
  const double after_k = rmsError(video::smoothTrajectories(ctx, fx.noisy, o), fx.truth);
  const double after_t = rmsError(ref::smoothTrajectories(fx.noisy, o), fx.truth);
  o.one_sided = true;
  const double one_sided = rmsError(video::smoothTrajectories(ctx, fx.noisy, o), fx.truth);
  CAPTURE(before, after_k, after_t, one_sided, ctx.info().name);
  CHECK(before / after_k > 3.0);  // measured 3.34
  CHECK(before / after_t > 3.0);
  CHECK(before / one_sided > 2.0);
}

TEST_CASE("smoothTrajectories: a span of one or two frames and samples outside spans are left alone",
          "[kernel][video]") {
  auto& ctx = testContext();
  Trajectories in(3, 10);
  cv::RNG rng(4);
  for (auto& p : in.positions) p = {rng.uniform(0.f, 100.f), rng.uniform(0.f, 100.f)};
  in.first = {4, 7, 2};
  in.last = {4, 8, 1};  // one frame, two frames, never valid
  for (bool kernel : {true, false}) {
    CAPTURE(kernel);
    const Trajectories out = kernel ? video::smoothTrajectories(ctx, in) : ref::smoothTrajectories(in);
    for (std::size_t j = 0; j < in.positions.size(); ++j)
      CHECK(std::abs(out.positions[j][0] - in.positions[j][0]) < 1e-4f);
  }
}

TEST_CASE("smoothTrajectories of no points or no frames returns the empty set", "[kernel][video]") {
  auto& ctx = testContext();
  for (const Trajectories& in : {Trajectories(0, 0), Trajectories(0, 12), Trajectories(3, 0)}) {
    CAPTURE(in.points, in.frames);
    const Trajectories k = video::smoothTrajectories(ctx, in), t = ref::smoothTrajectories(in);
    CHECK(k.points == in.points);
    CHECK(k.frames == in.frames);
    CHECK(k.positions.empty());
    CHECK(t.positions.empty());
    CHECK(k.first == in.first);
    CHECK(video::smoothingWeights(in, {}) == 0u);
  }
}

TEST_CASE("smoothingWeights counts the (sample, neighbour) pairs of every pass", "[video]") {
  Trajectories tr(2, 5);
  tr.first = {0, 3};
  tr.last = {4, 3};
  TrajectorySmoothOptions o;
  o.radius = 1;
  o.iterations = 3;
  // point 0: frames 0 and 4 have one neighbour, 1..3 two; point 1: one frame, none.
  CHECK(video::smoothingWeights(tr, o) == 3u * 8u);
  o.radius = 10;
  o.iterations = 1;
  CHECK(video::smoothingWeights(tr, o) == 5u * 4u);
}

TEST_CASE("smoothTrajectories rejects bad options and bad trajectories naming the field", "[video]") {
  auto& ctx = testContext();
  const Trajectories ok(2, 4);
  auto expectField = [&](const TrajectorySmoothOptions& o, const std::string& field) {
    CAPTURE(field);
    try {
      (void)video::smoothTrajectories(ctx, ok, o);
      FAIL("accepted");
    } catch (const InvalidArgument& e) {
      CHECK(e.subject() == field);
    }
    CHECK_THROWS_AS(ref::smoothTrajectories(ok, o), InvalidArgument);
  };
  TrajectorySmoothOptions o;
  o.radius = 0;
  expectField(o, "radius");
  o = {};
  o.sigma_s = 0.0f;
  expectField(o, "sigma_s");
  o = {};
  o.sigma_s = std::numeric_limits<float>::quiet_NaN();
  expectField(o, "sigma_s");
  o = {};
  o.sigma_r = -1.0f;
  expectField(o, "sigma_r");
  o = {};
  o.range_scale = 0.1f;
  expectField(o, "range_scale");
  o = {};
  o.degree = 3;
  expectField(o, "degree");
  o = {};
  o.iterations = 0;
  expectField(o, "iterations");
  o = {};
  o.blend_tau = 0.0f;
  expectField(o, "blend_tau");

  auto expectInput = [&](const Trajectories& t, const std::string& field) {
    CAPTURE(field);
    try {
      (void)video::smoothTrajectories(ctx, t);
      FAIL("accepted");
    } catch (const InvalidInput& e) {
      CHECK(e.subject() == field);
    }
    CHECK_THROWS_AS(ref::smoothTrajectories(t), InvalidInput);
  };
  Trajectories bad = ok;
  bad.positions.pop_back();
  expectInput(bad, "positions");
  bad = ok;
  bad.first[1] = -1;
  expectInput(bad, "first");
  bad = ok;
  bad.last[0] = 4;
  expectInput(bad, "last");
  bad = ok;
  bad.at(1, 2)[1] = std::numeric_limits<float>::infinity();
  expectInput(bad, "positions");
  bad = ok;
  bad.last.push_back(0);
  expectInput(bad, "last");
}

}  // namespace retex::test
