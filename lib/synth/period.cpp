#include "synth/period.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex {

void PeriodOptions::check() const {
  RETEX_CHECK_ARG(max_lag >= 0 && max_lag <= 4096, "max_lag", "max_lag must be in [0, 4096], got {}", max_lag);
  RETEX_CHECK_ARG(std::isfinite(threshold) && threshold > 0.0f && threshold <= 1.0f, "threshold",
                  "threshold must be in (0, 1], got {}", threshold);
  RETEX_CHECK_ARG(std::isfinite(valley) && valley > 0.0f && valley <= 1.0f, "valley", "valley must be in (0, 1], got {}",
                  valley);
  RETEX_CHECK_ARG(std::isfinite(min_overlap) && min_overlap > 0.0f && min_overlap <= 1.0f, "min_overlap",
                  "min_overlap must be in (0, 1], got {}", min_overlap);
}

float PeriodEstimate::extent() const {
  if (!periodic) return 0.0f;
  return std::max({std::abs(t1[0]), std::abs(t1[1]), std::abs(t2[0]), std::abs(t2[1])});
}

namespace {

cv::Mat luminance(const cv::Mat& image) {
  RETEX_CHECK_INPUT(!image.empty(), "image", "the image is empty");
  RETEX_CHECK_INPUT(image.channels() == 1 || image.channels() == 3 || image.channels() == 4, "image",
                    "the image must have 1, 3 or 4 channels, got {}", image.channels());
  cv::Mat f;
  const double scale = image.depth() == CV_8U ? 1.0 / 255.0 : image.depth() == CV_16U ? 1.0 / 65535.0 : 1.0;
  image.convertTo(f, CV_32F, scale);
  if (f.channels() == 1) return f;
  std::vector<cv::Mat> ch;
  cv::split(f, ch);
  return 0.299f * ch[0] + 0.587f * ch[1] + 0.114f * ch[2];  // RGB order (retex images are RGB)
}

int resolvedLag(const cv::Mat& image, const PeriodOptions& o) {
  const int half = std::min(image.cols, image.rows) / 2;
  return std::max(1, o.max_lag > 0 ? std::min(o.max_lag, std::max(image.cols, image.rows) - 1) : half);
}

// rho over lags [-R, R] x [-R, R], centre at (R, R).
cv::Mat rhoMap(const cv::Mat& image, const cv::Mat& valid_in, const PeriodOptions& o, int R) {
  const cv::Mat g = luminance(image);
  cv::Mat m;
  if (valid_in.empty()) {
    m = cv::Mat(g.size(), CV_32F, cv::Scalar(1));
  } else {
    RETEX_CHECK_INPUT(valid_in.type() == CV_8UC1 && valid_in.size() == g.size(), "valid",
                      "the valid mask must be 8-bit one-channel at the image's size");
    cv::Mat(valid_in != 0).convertTo(m, CV_32F, 1.0 / 255.0);
  }
  const double n = cv::sum(m)[0];
  RETEX_CHECK_INPUT(n >= 16, "valid", "fewer than 16 valid pixels ({})", n);
  const double mean = cv::sum(g.mul(m))[0] / n;
  cv::Mat f = (g - float(mean)).mul(m);
  const double var = cv::sum(f.mul(f))[0] / n;
  const int P = cv::getOptimalDFTSize(g.cols + R + 1), Q = cv::getOptimalDFTSize(g.rows + R + 1);
  auto corr = [&](const cv::Mat& a) {
    cv::Mat pad = cv::Mat::zeros(Q, P, CV_32F), spec, c;
    a.copyTo(pad(cv::Rect(0, 0, a.cols, a.rows)));
    cv::dft(pad, spec, cv::DFT_COMPLEX_OUTPUT);
    cv::mulSpectrums(spec, spec, spec, 0, true);
    cv::idft(spec, c, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
    return c;
  };
  const cv::Mat cf = corr(f), cm = corr(m);
  cv::Mat rho(2 * R + 1, 2 * R + 1, CV_32F, cv::Scalar(0));
  if (var <= 1e-12) return rho;
  for (int dy = -R; dy <= R; ++dy)
    for (int dx = -R; dx <= R; ++dx) {
      if (std::abs(dx) >= g.cols || std::abs(dy) >= g.rows) continue;
      const int ix = (dx % P + P) % P, iy = (dy % Q + Q) % Q;
      const double pairs = cm.at<float>(iy, ix);
      if (pairs < double(o.min_overlap) * n || pairs < 1) continue;
      rho.at<float>(dy + R, dx + R) = float(std::clamp(cf.at<float>(iy, ix) / (pairs * var), -1.0, 1.0));
    }
  return rho;
}

}  // namespace

cv::Mat autocorrelation(const cv::Mat& image, const cv::Mat& valid, const PeriodOptions& options) {
  options.check();
  return rhoMap(image, valid, options, resolvedLag(luminance(image), options));
}

PeriodEstimate detectPeriod(const cv::Mat& image, const cv::Mat& valid, const PeriodOptions& options) {
  options.check();
  const int R = resolvedLag(luminance(image), options);
  const cv::Mat rho = rhoMap(image, valid, options, R);
  auto at = [&](int dx, int dy) { return rho.at<float>(dy + R, dx + R); };
  struct Peak {
    int dx, dy;
    float r;
    double len;
  };
  std::vector<Peak> peaks;
  // A separate peak: rho dips by `valley` on the way from the centre to (dx, dy).
  auto separate = [&](int dx, int dy) {
    const float r = at(dx, dy);
    const int steps = int(std::ceil(std::hypot(dx, dy)));
    float lowest = r;
    for (int s = 1; s < steps; ++s) {
      const double t = double(s) / steps;
      lowest = std::min(lowest, at(int(std::lround(t * dx)), int(std::lround(t * dy))));
    }
    return lowest <= r - options.valley;
  };
  for (int dy = 0; dy <= R; ++dy)
    for (int dx = -R; dx <= R; ++dx) {
      if (dy == 0 && dx <= 0) continue;  // half-plane: rho(d) = rho(-d)
      const double len = std::hypot(dx, dy);
      if (len < 3.0 || len > R) continue;
      const float r = at(dx, dy);
      if (r < options.threshold) continue;
      bool peak = true;
      for (int ny = -1; ny <= 1 && peak; ++ny)
        for (int nx = -1; nx <= 1 && peak; ++nx) {
          if (nx == 0 && ny == 0) continue;
          const int qx = dx + nx, qy = dy + ny;
          if (std::abs(qx) > R || std::abs(qy) > R) continue;
          // Not below any neighbour (a ridge of equal values, as ideal stripes give, keeps
          // its lags as peaks; the shortest one is taken below).
          if (at(qx, qy) > r) peak = false;
        }
      if (!peak || !separate(dx, dy)) continue;
      peaks.push_back({dx, dy, r, len});
    }
  PeriodEstimate e;
  if (peaks.empty()) return e;
  std::sort(peaks.begin(), peaks.end(), [](const Peak& a, const Peak& b) {
    if (std::abs(a.len - b.len) > 1e-9) return a.len < b.len;
    if (a.r != b.r) return a.r > b.r;
    return a.dy != b.dy ? a.dy < b.dy : a.dx < b.dx;
  });
  cv::Point a(peaks[0].dx, peaks[0].dy), b(0, 0);
  bool second = false;
  for (std::size_t i = 1; i < peaks.size() && !second; ++i) {
    const cv::Point c(peaks[i].dx, peaks[i].dy);
    const double cross = std::abs(double(a.x) * c.y - double(a.y) * c.x) / (peaks[0].len * peaks[i].len);
    if (cross >= 0.5) {  // at least 30 degrees apart
      b = c;
      second = true;
    }
  }
  if (second) {
    // Gauss (Lagrange) reduction: the shortest basis of the same lattice.
    for (int guard = 0; guard < 64; ++guard) {
      if (b.dot(b) < a.dot(a)) std::swap(a, b);
      const double mu = double(a.dot(b)) / double(a.dot(a));
      const int k = int(std::lround(mu));
      if (k == 0) break;
      b -= k * a;
    }
    // The reduced vectors must be lattice peaks themselves (a ridge, e.g. stripes, has
    // "peaks" off its direction whose reduction is a lag along the ridge: no dip there).
    auto inRange = [&](const cv::Point& q) { return std::abs(q.x) <= R && std::abs(q.y) <= R && q.dot(q) >= 9; };
    if (!inRange(a) || !inRange(b) || at(a.x, a.y) < options.threshold || at(b.x, b.y) < options.threshold ||
        !separate(a.x, a.y) || !separate(b.x, b.y)) {
      a = cv::Point(peaks[0].dx, peaks[0].dy);
      second = false;
    }
  }
  auto canonical = [](cv::Point p) { return (p.y < 0 || (p.y == 0 && p.x < 0)) ? -p : p; };
  a = canonical(a);
  b = canonical(b);
  // Sub-pixel refinement: a parabola through the three samples on each axis.
  auto refine = [&](cv::Point p) {
    cv::Vec2f v(float(p.x), float(p.y));
    auto sample = [&](int x, int y) { return (std::abs(x) <= R && std::abs(y) <= R) ? at(x, y) : -2.0f; };
    const float c = sample(p.x, p.y);
    const float l = sample(p.x - 1, p.y), r = sample(p.x + 1, p.y), u = sample(p.x, p.y - 1), d = sample(p.x, p.y + 1);
    if (l > -2 && r > -2 && l + r - 2 * c < 0) v[0] += std::clamp(0.5f * (l - r) / (l + r - 2 * c), -0.5f, 0.5f);
    if (u > -2 && d > -2 && u + d - 2 * c < 0) v[1] += std::clamp(0.5f * (u - d) / (u + d - 2 * c), -0.5f, 0.5f);
    return v;
  };
  e.has_t1 = true;
  e.t1 = refine(a);
  e.rho1 = at(a.x, a.y);
  if (second) {
    e.periodic = true;
    e.t2 = refine(b);
    e.rho2 = at(b.x, b.y);
  }
  return e;
}

}  // namespace retex
