#pragma once
// Synthetic exact-warp flow pairs from a real image (shared by tests/video and bench/):
// a known smooth flow field f (a sum of low-frequency sinusoids, scaled to a chosen
// maximum magnitude), frame 1 made by exact inverse warping of frame 0
// (I1(x + f(x)) = I0(x): for each frame-1 pixel y the source g(y) solves g + f(g) = y by
// fixed-point iteration on the analytic field, then bicubic sampling), a photometric
// change on frame 1 (gain, offset), Gaussian noise on both frames, 8-bit BGR output.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace retex::test {

struct SyntheticFlowOptions {
  cv::Size size{1024, 436};  // frame size
  float max_flow = 9.0f;     // max |f| over the frame (pixels)
  float gain = 1.03f;        // frame 1 = gain * warped frame 0 + offset
  float offset = 2.0f;       // grey levels
  float noise_sigma = 2.0f;  // Gaussian noise on both frames (grey levels)
  std::uint64_t seed = 1;    // field and noise
};

struct SyntheticFlowPair {
  cv::Mat frame0, frame1;  // CV_8UC3 (or CV_8UC1 for a grey source)
  cv::Mat truth;           // CV_32FC2, flow from frame0 to frame1
  cv::Mat valid;           // CV_8UC1: 255 where x + f(x) lies inside frame 1 (EPE is measured there)
};

// Resizes (INTER_AREA) and centre-crops `image` to cover `size`.
inline cv::Mat coverCrop(const cv::Mat& image, cv::Size size) {
  const double s = std::max(double(size.width) / image.cols, double(size.height) / image.rows);
  cv::Mat r;
  cv::resize(image, r, cv::Size(std::max(size.width, int(std::ceil(image.cols * s))),
                                std::max(size.height, int(std::ceil(image.rows * s)))),
             0, 0, s < 1 ? cv::INTER_AREA : cv::INTER_CUBIC);
  const int x = (r.cols - size.width) / 2, y = (r.rows - size.height) / 2;
  return r(cv::Rect(x, y, size.width, size.height)).clone();
}

// The analytic smooth field: 3 sinusoids per component plus a linear part, seeded.
class SmoothField {
 public:
  SmoothField(cv::Size size, float max_flow, std::uint64_t seed) {
    cv::RNG rng(seed);
    for (auto& t : terms_) {
      t.fx = float(rng.uniform(0.3, 1.5) / size.width * 2 * CV_PI);
      t.fy = float(rng.uniform(0.3, 1.5) / size.height * 2 * CV_PI);
      t.phase = float(rng.uniform(0.0, 2 * CV_PI));
      t.au = float(rng.uniform(-1.0, 1.0));
      t.av = float(rng.uniform(-1.0, 1.0));
    }
    lu_ = {float(rng.uniform(-1.0, 1.0)), float(rng.uniform(-1.0, 1.0))};
    lv_ = {float(rng.uniform(-1.0, 1.0)), float(rng.uniform(-1.0, 1.0))};
    cx_ = size.width * 0.5f;
    cy_ = size.height * 0.5f;
    sx_ = 1.0f / size.width;
    sy_ = 1.0f / size.height;
    float m = 0;
    for (int y = 0; y < size.height; y += 4)
      for (int x = 0; x < size.width; x += 4) m = std::max(m, float(cv::norm(raw(float(x), float(y)))));
    scale_ = m > 0 ? max_flow / m : 0.0f;
  }
  cv::Vec2f operator()(float x, float y) const { return raw(x, y) * scale_; }

 private:
  cv::Vec2f raw(float x, float y) const {
    float u = lu_[0] * (x - cx_) * sx_ + lu_[1] * (y - cy_) * sy_;
    float v = lv_[0] * (x - cx_) * sx_ + lv_[1] * (y - cy_) * sy_;
    for (const auto& t : terms_) {
      const float s = std::sin(t.fx * x + t.fy * y + t.phase);
      u += t.au * s;
      v += t.av * std::cos(t.fx * x - t.fy * y + t.phase);
    }
    return {u, v};
  }
  struct Term {
    float fx, fy, phase, au, av;
  };
  Term terms_[3];
  cv::Vec2f lu_, lv_;
  float cx_, cy_, sx_, sy_, scale_ = 0;
};

inline SyntheticFlowPair makeSyntheticFlowPair(const cv::Mat& image, const SyntheticFlowOptions& o) {
  const cv::Mat src = coverCrop(image, o.size);
  const SmoothField field(o.size, o.max_flow, o.seed);
  SyntheticFlowPair p;
  p.truth.create(o.size, CV_32FC2);
  p.valid.create(o.size, CV_8UC1);
  cv::Mat map(o.size, CV_32FC2);
  for (int y = 0; y < o.size.height; ++y)
    for (int x = 0; x < o.size.width; ++x) {
      const cv::Vec2f f = field(float(x), float(y));
      p.truth.at<cv::Vec2f>(y, x) = f;
      const float tx = x + f[0], ty = y + f[1];
      p.valid.at<uchar>(y, x) = (tx >= 0 && ty >= 0 && tx <= o.size.width - 1 && ty <= o.size.height - 1) ? 255 : 0;
      // g + f(g) = (x, y), solved by fixed-point iteration (f is smooth: |grad f| << 1).
      cv::Vec2f g{float(x), float(y)};
      for (int it = 0; it < 40; ++it) {
        const cv::Vec2f next = cv::Vec2f(float(x), float(y)) - field(g[0], g[1]);
        const bool done = cv::norm(next - g) < 1e-4;
        g = next;
        if (done) break;
      }
      map.at<cv::Vec2f>(y, x) = g;
    }
  cv::Mat f0, warped;
  src.convertTo(f0, CV_32F);
  cv::remap(f0, warped, map, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  cv::Mat f1 = warped * o.gain + cv::Scalar::all(o.offset);
  cv::RNG rng(o.seed * 7919 + 17);
  cv::Mat n0(f0.size(), f0.type()), n1(f0.size(), f0.type());
  rng.fill(n0, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(o.noise_sigma));
  rng.fill(n1, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(o.noise_sigma));
  cv::Mat a = f0 + n0, b = f1 + n1;
  a.convertTo(p.frame0, CV_8U);
  b.convertTo(p.frame1, CV_8U);
  return p;
}

// Mean end-point error over `valid` (all pixels when empty) and the count used.
inline double endPointError(const cv::Mat& flow, const cv::Mat& truth, const cv::Mat& valid = {},
                            std::size_t* count = nullptr) {
  double sum = 0;
  std::size_t n = 0;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) {
      if (!valid.empty() && !valid.at<uchar>(y, x)) continue;
      const cv::Vec2f d = flow.at<cv::Vec2f>(y, x) - truth.at<cv::Vec2f>(y, x);
      sum += std::sqrt(double(d[0]) * d[0] + double(d[1]) * d[1]);
      ++n;
    }
  if (count) *count = n;
  return n ? sum / double(n) : 0.0;
}

}  // namespace retex::test
