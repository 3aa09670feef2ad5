#pragma once
// Synthetic trajectories with known smooth truth, shared by tests/video/trajectory_test.cpp and
// bench/video_trajectory_bench.cpp.
#include <cmath>
#include <cstdint>
#include <limits>

#include <opencv2/core.hpp>

#include "video/trajectory.h"

namespace retex::test {

struct TrajectoryFixture {
  video::Trajectories truth;  // the smooth motion
  video::Trajectories noisy;  // truth + noise + outliers; NaN outside spans
};

// N trajectories over F frames: p(t) = p0 + v t + acc t^2 + A (cos, sin)(w t + phase) in a
// ~1000 px frame, plus Gaussian noise `noise` px and, with probability `outlier_rate` per
// sample, a jump of 10-30 px in one frame. With `random_spans`, a third of the points span the
// whole clip, the others start and end at random frames inside it (lengths 1 and 2 included).
inline TrajectoryFixture makeTrajectories(int N, int F, std::uint64_t seed, bool random_spans = true,
                                          float noise = 0.5f, float outlier_rate = 0.01f) {
  cv::RNG rng(seed);
  TrajectoryFixture fx{video::Trajectories(N, F), video::Trajectories(N, F)};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < N; ++i) {
    int a = 0, b = F - 1;
    if (random_spans && i % 3 != 0) {
      a = rng.uniform(0, F);
      const int kind = rng.uniform(0, 4);
      b = kind == 0 ? a : kind == 1 ? std::min(F - 1, a + 1) : rng.uniform(a, F);
    }
    fx.truth.first[std::size_t(i)] = fx.noisy.first[std::size_t(i)] = a;
    fx.truth.last[std::size_t(i)] = fx.noisy.last[std::size_t(i)] = b;
    const float x0 = rng.uniform(0.f, 1000.f), y0 = rng.uniform(0.f, 1000.f);
    const float vx = rng.uniform(-3.f, 3.f), vy = rng.uniform(-3.f, 3.f);
    const float ax = rng.uniform(-0.005f, 0.005f), ay = rng.uniform(-0.005f, 0.005f);
    const float amp = rng.uniform(0.f, 20.f), w = rng.uniform(0.01f, 0.05f), ph = rng.uniform(0.f, 6.28f);
    for (int t = 0; t < F; ++t) {
      const float ft = float(t);
      const cv::Vec2f p(x0 + vx * ft + ax * ft * ft + amp * std::cos(w * ft + ph),
                        y0 + vy * ft + ay * ft * ft + amp * std::sin(w * ft + ph));
      fx.truth.at(i, t) = p;
      cv::Vec2f q = p + cv::Vec2f(float(rng.gaussian(noise)), float(rng.gaussian(noise)));
      if (rng.uniform(0.f, 1.f) < outlier_rate) {
        const float len = rng.uniform(10.f, 30.f), ang = rng.uniform(0.f, 6.28f);
        q += cv::Vec2f(len * std::cos(ang), len * std::sin(ang));
      }
      fx.noisy.at(i, t) = (t >= a && t <= b) ? q : cv::Vec2f(nan, nan);
    }
  }
  return fx;
}

}  // namespace retex::test
