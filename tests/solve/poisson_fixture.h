#pragma once
// Shared Poisson fixture for tests/solve and bench/solve_bench.cpp.
#include <algorithm>
#include <cstdint>

#include <opencv2/imgproc.hpp>

#include "solve/multigrid.h"

namespace retex::test {

// An irregular problem: 30 round holes, a slit from the top border, the domain touching the
// image border, scattered Dirichlet points (density fixed_density) holding a tilted plane plus
// noise (coordinate-like values up to ~1.3 n), and a small random right-hand side.
inline solve::PoissonProblem irregularPoissonProblem(cv::Size s, std::uint64_t seed, double fixed_density = 1.0 / 400) {
  solve::PoissonProblem p;
  cv::RNG rng(seed);
  p.domain = cv::Mat(s, CV_8UC1, cv::Scalar(255));
  const int n = std::max(s.width, s.height);
  for (int i = 0; i < 30; ++i)
    cv::circle(p.domain, {rng.uniform(0, s.width), rng.uniform(0, s.height)}, std::max(1, rng.uniform(n / 80, n / 15 + 2)),
               0, -1);
  if (s.width > 8 && s.height > 8) cv::rectangle(p.domain, {s.width / 3, 0}, {s.width / 3 + 2, s.height * 2 / 3}, 0, -1);
  if (cv::countNonZero(p.domain) == 0) p.domain.at<std::uint8_t>(0, 0) = 255;
  p.fixed = cv::Mat::zeros(s, CV_8UC1);
  p.value = cv::Mat::zeros(s, CV_32FC1);
  const int count = std::max(1, int(s.area() * fixed_density));
  for (int i = 0; i < count; ++i) {
    int x = rng.uniform(0, s.width), y = rng.uniform(0, s.height);
    if (!p.domain.at<std::uint8_t>(y, x)) continue;
    p.fixed.at<std::uint8_t>(y, x) = 1;
    p.value.at<float>(y, x) = float(x + 0.3 * y + rng.uniform(-2.0, 2.0));
  }
  p.rhs = cv::Mat(s, CV_32FC1);
  rng.fill(p.rhs, cv::RNG::UNIFORM, -0.05, 0.05);
  return p;
}

}  // namespace retex::test
