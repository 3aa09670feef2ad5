#pragma once
// OpenCL helpers for kernel tests: one shared Context per test process (device from
// RETEX_DEVICE or auto), random images, and the odd sizes every kernel is tested on.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "cl/device_image.h"

namespace retex::test {

// The process-wide test context (never destroyed: avoids tear-down order issues with the ICD).
inline cl::Context& testContext() {
  static auto* holder = new std::shared_ptr<cl::Context>(cl::Context::create());
  return **holder;
}

// Uniform random CV_32FC(channels) image in [lo, hi), deterministic per seed.
inline cv::Mat randomImage(cv::Size size, int channels, std::uint64_t seed, float lo = 0.0f, float hi = 1.0f) {
  cv::Mat m(size, CV_32FC(channels));
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, lo, hi);
  return m;
}

// 1x1, thin strips, sizes that do not divide any work-group size, and one large size.
inline std::vector<cv::Size> oddSizes(bool include_large = true) {
  std::vector<cv::Size> s{{1, 1}, {2, 3}, {17, 13}, {33, 1}, {1, 29}, {257, 131}};
  if (include_large) s.push_back({1031, 777});
  return s;
}

inline double maxAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a.reshape(1), b.reshape(1), cv::NORM_INF);
}

inline std::string sizeLabel(cv::Size s, int channels) {
  return std::to_string(s.width) + "x" + std::to_string(s.height) + "x" + std::to_string(channels);
}

}  // namespace retex::test
