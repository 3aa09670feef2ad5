#pragma once
// Ground truth for point tracking (tests/video/track_test.cpp and bench/video_track_bench.cpp):
// a frame sequence made by exactly warping a real texture with a known smooth,
// time-varying deformation. Frame t samples the texture at G_t(x) for each pixel x
// (bilinear, in double), G_t = rotation about the frame centre + translation + a
// low-frequency sinusoidal bend, all changing with t; then Gaussian noise and rounding to
// 8 bits. The texture point seen at p in frame t0 is at G_t^-1(G_t0(p)) in frame t
// (solved by Newton's method): the true track. Per-frame motion is about 1-4 px at 320x240
// (amplitudes scale with the width; `speed` multiplies it).
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace retex::test {

struct SyntheticSequence {
  cv::Mat texture;               // CV_64FC1 grey, 0..255, sampled with reflect-101 borders
  cv::Size size;                 // frame size
  std::vector<cv::Mat> frames;   // CV_8UC1
  double scale = 1.0;            // motion amplitudes scale with the frame width / 320
  double speed = 1.0;            // time runs this much faster (per-frame motion x speed)

  // G_t(x): texture coordinates seen at frame pixel x in frame t.
  cv::Point2d texCoord(int t, cv::Point2d x) const {
    const double pi = 3.14159265358979323846, td = t * speed;
    const double cx = 0.5 * (size.width - 1), cy = 0.5 * (size.height - 1);
    const double th = 0.12 * std::sin(2 * pi * td / 90.0);
    const double tx = scale * 50.0 * std::sin(2 * pi * td / 110.0), ty = scale * 35.0 * std::sin(2 * pi * td / 75.0 + 0.7);
    const double bx = scale * 4.0 * std::sin(2 * pi * td / 60.0 + 0.3), by = scale * 3.0 * std::cos(2 * pi * td / 70.0);
    const double lx = scale * 160.0, ly = scale * 130.0;
    const double dx = x.x - cx, dy = x.y - cy;
    const double c = std::cos(th), s = std::sin(th);
    const double ox = 0.5 * (texture.cols - 1), oy = 0.5 * (texture.rows - 1);
    return {ox + c * dx - s * dy + tx + bx * std::sin(2 * pi * x.y / ly + 0.05 * td),
            oy + s * dx + c * dy + ty + by * std::sin(2 * pi * x.x / lx + 0.04 * td)};
  }

  // Position in frame t of the texture point seen at p in frame t0.
  cv::Point2d truePosition(int t, cv::Point2d p, int t0 = 0) const {
    const cv::Point2d u0 = texCoord(t0, p);
    cv::Point2d x = p;
    for (int it = 0; it < 30; ++it) {
      const cv::Point2d r = texCoord(t, x) - u0;
      const double h = 1e-3;
      const cv::Point2d jx = (texCoord(t, x + cv::Point2d(h, 0)) - texCoord(t, x - cv::Point2d(h, 0))) / (2 * h);
      const cv::Point2d jy = (texCoord(t, x + cv::Point2d(0, h)) - texCoord(t, x - cv::Point2d(0, h))) / (2 * h);
      const double det = jx.x * jy.y - jy.x * jx.y;
      const cv::Point2d step((jy.y * r.x - jy.x * r.y) / det, (-jx.y * r.x + jx.x * r.y) / det);
      x -= step;
      if (step.dot(step) < 1e-20) break;
    }
    return x;
  }

  double sample(cv::Point2d u) const {
    const double fx = std::floor(u.x), fy = std::floor(u.y);
    const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
    const double ax = u.x - fx, ay = u.y - fy;
    auto at = [&](int x, int y) {
      x = cv::borderInterpolate(x, texture.cols, cv::BORDER_REFLECT_101);
      y = cv::borderInterpolate(y, texture.rows, cv::BORDER_REFLECT_101);
      return texture.at<double>(y, x);
    };
    return (at(x0, y0) * (1 - ax) + at(x0 + 1, y0) * ax) * (1 - ay) + (at(x0, y0 + 1) * (1 - ax) + at(x0 + 1, y0 + 1) * ax) * ay;
  }

  cv::Mat render(int t, double noise_sigma, cv::RNG& rng) const {
    cv::Mat f(size, CV_8UC1);
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        const double v = sample(texCoord(t, {double(x), double(y)})) + rng.gaussian(noise_sigma);
        f.at<uchar>(y, x) = cv::saturate_cast<uchar>(v);
      }
    return f;
  }
};

// `texture`: any 8-bit image (converted to grey, lightly smoothed against aliasing).
// `speed` > 1 compresses time: the same deformation path, speed times the motion per frame.
inline SyntheticSequence makeSyntheticSequence(const cv::Mat& texture, cv::Size size, int frames,
                                               double noise_sigma = 1.0, std::uint64_t seed = 1, double speed = 1.0) {
  SyntheticSequence s;
  cv::Mat g = texture;
  if (g.channels() == 3) cv::cvtColor(g, g, cv::COLOR_BGR2GRAY);
  if (g.channels() == 4) cv::cvtColor(g, g, cv::COLOR_BGRA2GRAY);
  g.convertTo(s.texture, CV_64F);
  cv::GaussianBlur(s.texture, s.texture, {0, 0}, 0.7);
  s.size = size;
  s.scale = size.width / 320.0;
  s.speed = speed;
  cv::RNG rng(seed);
  for (int t = 0; t < frames; ++t) s.frames.push_back(s.render(t, noise_sigma, rng));
  return s;
}

// A grid of points (mesh vertices) in frame 0 with `margin` pixels to the border.
inline std::vector<cv::Point2f> gridPoints(cv::Size size, int nx, int ny, float margin) {
  std::vector<cv::Point2f> p;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      p.push_back({margin + (size.width - 1 - 2 * margin) * (nx > 1 ? float(i) / (nx - 1) : 0.5f) + 0.37f * (j % 2),
                   margin + (size.height - 1 - 2 * margin) * (ny > 1 ? float(j) / (ny - 1) : 0.5f) + 0.21f * (i % 3)});
  return p;
}

// Tracks a point set by chaining OpenCV's pyramidal LK (21x21, maxLevel 3 = 4 levels)
// frame to frame; lost[i] set when a step's status is 0 (the point keeps its position).
inline std::vector<std::vector<cv::Point2f>> chainPyrLK(const std::vector<cv::Mat>& frames,
                                                        const std::vector<cv::Point2f>& p0, std::vector<bool>& lost) {
  std::vector<std::vector<cv::Point2f>> out{p0};
  lost.assign(p0.size(), false);
  for (size_t t = 1; t < frames.size(); ++t) {
    std::vector<cv::Point2f> next;
    std::vector<uchar> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(frames[t - 1], frames[t], out.back(), next, status, err, cv::Size(21, 21), 3);
    for (size_t i = 0; i < next.size(); ++i)
      if (!status[i]) {
        lost[i] = true;
        next[i] = out.back()[i];
      }
    out.push_back(next);
  }
  return out;
}

// Chains DIS-medium fields: p <- p + bilinear sample of flow(t, t+1) at p.
inline std::vector<std::vector<cv::Point2f>> chainDIS(const std::vector<cv::Mat>& frames,
                                                      const std::vector<cv::Point2f>& p0) {
  auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
  std::vector<std::vector<cv::Point2f>> out{p0};
  for (size_t t = 1; t < frames.size(); ++t) {
    cv::Mat flow;
    dis->calc(frames[t - 1], frames[t], flow);
    std::vector<cv::Point2f> next = out.back();
    for (auto& p : next) {
      const float x = std::clamp(p.x, 0.0f, float(flow.cols - 1)), y = std::clamp(p.y, 0.0f, float(flow.rows - 1));
      const int x0 = int(x), y0 = int(y), x1 = std::min(x0 + 1, flow.cols - 1), y1 = std::min(y0 + 1, flow.rows - 1);
      const float ax = x - x0, ay = y - y0;
      const cv::Vec2f v = (flow.at<cv::Vec2f>(y0, x0) * (1 - ax) + flow.at<cv::Vec2f>(y0, x1) * ax) * (1 - ay) +
                          (flow.at<cv::Vec2f>(y1, x0) * (1 - ax) + flow.at<cv::Vec2f>(y1, x1) * ax) * ay;
      p += cv::Point2f(v[0], v[1]);
    }
    out.push_back(next);
  }
  return out;
}

}  // namespace retex::test
