#include <cmath>

#include "pipelines/colorize/cpd.h"

namespace retex::colorize::ref {

CpdEStep cpdEStep(const std::vector<cv::Vec2f>& x, const std::vector<cv::Vec2f>& y, float sigma2, float c) {
  const int n = int(x.size()), m = int(y.size());
  const float inv = 1.0f / (2.0f * sigma2);
  std::vector<float> den(static_cast<size_t>(n));
  CpdEStep out;
  out.pt1.resize(size_t(n));
  out.p1.resize(size_t(m));
  out.px.resize(size_t(m));
  for (int i = 0; i < n; ++i) {
    float s = 0.0f;
    for (int k = 0; k < m; ++k) {
      const float dx = x[size_t(i)][0] - y[size_t(k)][0], dy = x[size_t(i)][1] - y[size_t(k)][1];
      s += std::exp(-(dx * dx + dy * dy) * inv);
    }
    const float t = s + c;
    den[size_t(i)] = t;
    out.pt1[size_t(i)] = t > 0.0f ? s / t : 0.0f;
  }
  for (int j = 0; j < m; ++j) {
    float s = 0.0f, ax = 0.0f, ay = 0.0f;
    for (int k = 0; k < n; ++k) {
      const float dx = x[size_t(k)][0] - y[size_t(j)][0], dy = x[size_t(k)][1] - y[size_t(j)][1];
      const float p = den[size_t(k)] > 0.0f ? std::exp(-(dx * dx + dy * dy) * inv) / den[size_t(k)] : 0.0f;
      s += p;
      ax += p * x[size_t(k)][0];
      ay += p * x[size_t(k)][1];
    }
    out.p1[size_t(j)] = s;
    out.px[size_t(j)] = cv::Vec2f(ax, ay);
  }
  return out;
}

}  // namespace retex::colorize::ref
