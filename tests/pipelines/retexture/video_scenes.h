#pragma once
// The analytic retexturing scenes of scenes.h animated (issue 22 item 8): a folded sheet
// (SurfaceKind::Fold) whose image-plane rotation and fold depth vary smoothly with t. The
// surface's arc-length texture coordinates are its material coordinates: (u, v) = (s_t(x'), y')
// in the rotated frame, s_t the arc length from x' = 0 of the fold at frame t (the same
// 1/8-pixel trapezoid table renderScene uses, inverted exactly on its linear pieces), so a
// deeper fold draws the sheet towards the centre line. Every frame is renderScene's render
// (true UV per pixel, shading by the scene's light); the maps key -> t and t -> key follow
// from (u, v) exactly. Visible = inside the scene's ROI at t (the fold has no
// self-occlusion; the ROI is the image inset by roi_margin). The key ROI is by default the
// part of the key frame's ROI whose points stay in view throughout (persistent_roi). Header-only; used by
// tests/pipelines/retexture/video_eval_test.cpp and bench/retexture_video_bench.cpp
// (which has tests/ on its include path).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipelines/retexture/scenes.h"
#include "pipelines/retexture/video_eval.h"

namespace retex::test {

struct AnalyticSequenceOptions {
  SceneSpec scene = [] {
    SceneSpec s;
    s.kind = SurfaceKind::Fold;
    s.rotation_deg = 10;
    s.amplitude = 12;
    s.wavelength = 110;
    s.light = cv::normalize(cv::Vec3d(0.35, -0.25, -1));
    s.ambient = 0.25;
    return s;
  }();                          // the scene at frame 0 (kind must be Fold)
  int frames = 100;             // number of frames
  double rotation_amp_deg = 8;  // rotation(t) = scene.rotation_deg + this * sin(2 pi t / 100)
  double depth_variation = 0.3; // amplitude(t) = scene.amplitude * (1 + this * sin(2 pi t / 70))
  bool persistent_roi = true;   // key ROI = the scene's key-frame ROI points that stay inside its ROI in every frame, inset by roi_inset (else the whole key-frame ROI: points leave it)
  double roi_inset = 6;         // persistent_roi: inset (pixels) so that the ROI's border points see the surface around them
  double noise_sigma = 1.0;     // sensor noise (8-bit levels)
  std::uint64_t seed = 1;       // noise
};

// albedo(u, v) from a CV_32FC3 RGB photo in [0, 1] (bilinear, wrapped), u = v = 0 at its centre.
inline Albedo photoAlbedo(const cv::Mat& rgb) {
  return [rgb](double u, double v) {
    const double x = u + rgb.cols / 2.0, y = v + rgb.rows / 2.0;
    const double fx = std::floor(x), fy = std::floor(y);
    const float ax = float(x - fx), ay = float(y - fy);
    auto wrap = [](long i, int n) { return int(((i % n) + n) % n); };
    const int x0 = wrap(long(fx), rgb.cols), x1 = wrap(long(fx) + 1, rgb.cols);
    const int y0 = wrap(long(fy), rgb.rows), y1 = wrap(long(fy) + 1, rgb.rows);
    return (1 - ay) * ((1 - ax) * rgb.at<cv::Vec3f>(y0, x0) + ax * rgb.at<cv::Vec3f>(y0, x1)) +
           ay * ((1 - ax) * rgb.at<cv::Vec3f>(y1, x0) + ax * rgb.at<cv::Vec3f>(y1, x1));
  };
}

namespace detail {
// The fold's arc-length table exactly as renderScene builds it (step 1/8 px, origin at index half).
struct ArcTable {
  std::vector<double> s;
  int half = 0;
  explicit ArcTable(const SceneSpec& sp) {
    half = 8 * (sp.width + sp.height);
    s.resize(size_t(2 * half + 1));
    const double k = 2 * CV_PI / sp.wavelength;
    auto ds = [&](double x) { const double sl = sp.amplitude * k * std::cos(k * x); return std::sqrt(1 + sl * sl); };
    s[size_t(half)] = 0;
    for (int i = half + 1; i <= 2 * half; ++i) {
      const double x = (i - half) / 8.0;
      s[size_t(i)] = s[size_t(i) - 1] + (ds(x - 0.125) + ds(x)) / 2 * 0.125;
    }
    for (int i = half - 1; i >= 0; --i) {
      const double x = (i - half) / 8.0;
      s[size_t(i)] = s[size_t(i) + 1] - (ds(x + 0.125) + ds(x)) / 2 * 0.125;
    }
  }
  // u at rotated x' (renderScene's lookup).
  double arc(double xr) const {
    const double pos = xr * 8 + double(s.size() / 2);
    const int i = std::clamp(int(pos), 0, int(s.size()) - 2);
    const double t = pos - i;
    return s[size_t(i)] * (1 - t) + s[size_t(i) + 1] * t;
  }
  // x' with arc(x') = u (exact inverse on the table's linear pieces).
  double inv(double u) const {
    const auto it = std::upper_bound(s.begin(), s.end(), u);
    const int i = std::clamp(int(it - s.begin()) - 1, 0, int(s.size()) - 2);
    const double t = (u - s[size_t(i)]) / (s[size_t(i) + 1] - s[size_t(i)]);
    return (i + t - double(s.size() / 2)) / 8.0;
  }
};
}  // namespace detail

// The animated fold; `albedo` as in renderScene (default: its checkerboard).
inline retexture::VideoGroundTruth makeAnalyticSequence(const AnalyticSequenceOptions& o, const Albedo& albedo = {}) {
  const int F = o.frames, W = o.scene.width, H = o.scene.height;
  // Shared by the exact maps the sequence keeps (one copy of the tables).
  auto specs_p = std::make_shared<std::vector<SceneSpec>>();
  auto tables_p = std::make_shared<std::vector<detail::ArcTable>>();
  for (int t = 0; t < F; ++t) {
    SceneSpec s = o.scene;
    s.rotation_deg = o.scene.rotation_deg + o.rotation_amp_deg * std::sin(2 * CV_PI * t / 100.0);
    s.amplitude = o.scene.amplitude * (1 + o.depth_variation * std::sin(2 * CV_PI * t / 70.0));
    specs_p->push_back(s);
    tables_p->emplace_back(s);
  }
  const std::vector<SceneSpec>& specs = *specs_p;
  const double cx = (W - 1) / 2.0, cy = (H - 1) / 2.0;
  // Frame t: image position -> material (u, v) and back.
  auto toMaterial = [specs_p, tables_p, cx, cy](int t, cv::Point2d q) {
    const double a = (*specs_p)[size_t(t)].rotation_deg * CV_PI / 180, ca = std::cos(a), sa = std::sin(a);
    const double dx = q.x - cx, dy = q.y - cy;
    const double xr = ca * dx + sa * dy, yr = -sa * dx + ca * dy;
    return cv::Point2d((*tables_p)[size_t(t)].arc(xr), yr);
  };
  auto toImage = [specs_p, tables_p, cx, cy](int t, cv::Point2d uv) {
    const double a = (*specs_p)[size_t(t)].rotation_deg * CV_PI / 180, ca = std::cos(a), sa = std::sin(a);
    const double xr = (*tables_p)[size_t(t)].inv(uv.x), yr = uv.y;
    return cv::Point2d(cx + ca * xr - sa * yr, cy + sa * xr + ca * yr);
  };
  const double m = o.scene.roi_margin;
  auto inRoiBox = [=](cv::Point2d q) { return q.x >= m && q.y >= m && q.x <= W - 1 - m && q.y <= H - 1 - m; };

  retexture::VideoGroundTruth seq;
  seq.name = "analytic_fold";
  seq.forward_point = [=](int t, cv::Point2d key, cv::Point2d& at) {
    if (t < 0 || t >= F) return false;
    at = toImage(t, toMaterial(0, key));
    return true;
  };
  seq.inverse_point = [=](int t, cv::Point2d q, cv::Point2d& key) {
    if (t < 0 || t >= F || !inRoiBox(q)) return false;
    key = toImage(0, toMaterial(t, q));
    return true;
  };
  cv::RNG rng(o.seed * 104729 + 3);
  for (int t = 0; t < F; ++t) {
    const Scene sc = renderScene(specs[size_t(t)], albedo);
    if (t == 0) {
      seq.key_roi = sc.roi.clone();
      seq.key_uv = sc.uv.clone();
    }
    cv::Mat bgr;
    cv::cvtColor(sc.image, bgr, cv::COLOR_RGB2BGR);
    bgr *= 255.0;
    if (o.noise_sigma > 0) {
      cv::Mat noise(bgr.size(), CV_32FC3);
      rng.fill(noise, cv::RNG::NORMAL, 0, o.noise_sigma);
      bgr += noise;
    }
    cv::Mat frame;
    bgr.convertTo(frame, CV_8UC3);
    seq.frames.push_back(frame);
    cv::Mat fwd(H, W, CV_32FC2), inv(H, W, CV_32FC2, cv::Scalar(NAN, NAN));
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const cv::Point2d q = toImage(t, toMaterial(0, {double(x), double(y)}));
        fwd.at<cv::Vec2f>(y, x) = cv::Vec2f(float(q.x), float(q.y));
        if (!sc.roi.at<unsigned char>(y, x)) continue;
        const cv::Point2d k = toImage(0, toMaterial(t, {double(x), double(y)}));
        inv.at<cv::Vec2f>(y, x) = cv::Vec2f(float(k.x), float(k.y));
      }
    seq.forward.push_back(fwd);
    seq.inverse.push_back(inv);
  }
  if (o.persistent_roi) {
    cv::Mat keep = seq.key_roi.clone();
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int t = 0; t < F && keep.at<unsigned char>(y, x); ++t) {
          const cv::Vec2f q = seq.forward[size_t(t)].at<cv::Vec2f>(y, x);
          if (!inRoiBox({q[0], q[1]})) keep.at<unsigned char>(y, x) = 0;
        }
    const int r = int(std::ceil(o.roi_inset));
    if (r > 0) cv::erode(keep, keep, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1}));
    seq.key_roi = keep;
  }
  // Outside the ROI box a material point is not rendered as surface: not visible.
  retexture::fillVisibility(seq, [=](int, cv::Point2d q) { return !inRoiBox(q); });
  return seq;
}

}  // namespace retex::test
