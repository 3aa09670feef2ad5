#include "pipelines/retexture/video_visibility.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::retexture {

namespace {

double cross(cv::Point2f a, cv::Point2f b, cv::Point2f c) {
  return double(b.x - a.x) * double(c.y - a.y) - double(b.y - a.y) * double(c.x - a.x);
}

// Calls f(x, y) for every pixel centre inside triangle (a, b, c) (either orientation,
// degenerate ones skipped), clipped to `size`.
template <typename F>
void forPixels(cv::Point2f a, cv::Point2f b, cv::Point2f c, cv::Size size, F&& f) {
  const double area = cross(a, b, c);
  if (!(std::abs(area) > 1e-12)) return;
  const int x0 = std::max(0, int(std::ceil(std::min({a.x, b.x, c.x}) - 1e-6f)));
  const int x1 = std::min(size.width - 1, int(std::floor(std::max({a.x, b.x, c.x}) + 1e-6f)));
  const int y0 = std::max(0, int(std::ceil(std::min({a.y, b.y, c.y}) - 1e-6f)));
  const int y1 = std::min(size.height - 1, int(std::floor(std::max({a.y, b.y, c.y}) + 1e-6f)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const cv::Point2f q{float(x), float(y)};
      const double l0 = cross(b, c, q) / area, l1 = cross(c, a, q) / area, l2 = 1.0 - l0 - l1;
      if (l0 < -1e-9 || l1 < -1e-9 || l2 < -1e-9) continue;
      f(x, y);
    }
}

}  // namespace

void VisibilityOptions::check() const {
  RETEX_CHECK_ARG(band_rings >= 1 && band_rings <= 16, "visibility.band_rings", "must be 1..16, got {}", band_rings);
  RETEX_CHECK_ARG(occupancy_change > 0 && occupancy_change < 1, "visibility.occupancy_change",
                  "must be in (0, 1), got {}", occupancy_change);
  RETEX_CHECK_ARG(mask_change >= 0 && mask_change <= 1, "visibility.mask_change", "must be in [0, 1], got {}",
                  mask_change);
  RETEX_CHECK_ARG(min_pixels >= 1, "visibility.min_pixels", "must be >= 1, got {}", min_pixels);
  RETEX_CHECK_ARG(grabcut_iterations >= 1 && grabcut_iterations <= 20, "visibility.grabcut_iterations",
                  "must be 1..20, got {}", grabcut_iterations);
  RETEX_CHECK_ARG(crop_margin >= 1, "visibility.crop_margin", "must be >= 1 pixel, got {}", crop_margin);
  RETEX_CHECK_ARG(learn_margin >= 1, "visibility.learn_margin", "must be >= 1 pixel, got {}", learn_margin);
  RETEX_CHECK_ARG(match_half >= 2 && match_half <= 32, "visibility.match_half", "must be 2..32, got {}", match_half);
  RETEX_CHECK_ARG(match_radius >= 0 && match_radius <= 64, "visibility.match_radius", "must be 0..64, got {}",
                  match_radius);
  RETEX_CHECK_ARG(min_ncc >= -1 && min_ncc <= 1, "visibility.min_ncc", "must be in [-1, 1], got {}", min_ncc);
  RETEX_CHECK_ARG(max_area_ratio > 1, "visibility.max_area_ratio", "must be > 1, got {}", max_area_ratio);
  RETEX_CHECK_ARG(hidden_rings >= 0 && hidden_rings <= 16, "visibility.hidden_rings", "must be 0..16, got {}",
                  hidden_rings);
  RETEX_CHECK_ARG(ring_points >= 3 && ring_points <= 64, "visibility.ring_points", "must be 3..64, got {}",
                  ring_points);
  RETEX_CHECK_ARG(min_area_ratio >= 0 && min_area_ratio < 1, "visibility.min_area_ratio", "must be in [0, 1), got {}",
                  min_area_ratio);
}

cv::Mat visibilityTrimap(const std::vector<cv::Vec3i>& triangles, const std::vector<cv::Point2f>& p, cv::Size size,
                         int band_rings, bool mirrored, cv::Rect* band,
                         const std::vector<std::array<cv::Point2f, 3>>* hidden) {
  cv::Mat labels(size, CV_8UC1, cv::Scalar(cv::GC_BGD));
  std::vector<size_t> live;
  for (size_t t = 0; t < triangles.size(); ++t) {
    const auto& tr = triangles[t];
    if (cross(p[size_t(tr[0])], p[size_t(tr[1])], p[size_t(tr[2])]) > 1e-9) live.push_back(t);
  }
  // Boundary edges: used by one live triangle; their vertices are ring 0.
  std::map<std::pair<int, int>, int> edge_count;
  for (size_t t : live)
    for (int k = 0; k < 3; ++k) {
      const int a = triangles[t][k], b = triangles[t][(k + 1) % 3];
      ++edge_count[{std::min(a, b), std::max(a, b)}];
    }
  int n = 0;
  for (size_t t : live)
    for (int k = 0; k < 3; ++k) n = std::max(n, triangles[t][k] + 1);
  std::vector<int> ring(size_t(n), -1);
  for (const auto& [e, c] : edge_count)
    if (c == 1) ring[size_t(e.first)] = ring[size_t(e.second)] = 0;
  // Ring r + 1: vertices sharing a live triangle with a ring-r vertex; a band triangle has a
  // vertex of ring < band_rings (ring 0 alone: the triangles touching the boundary).
  for (int r = 0; r + 1 < band_rings; ++r)
    for (size_t t : live) {
      const auto& tr = triangles[t];
      bool touches = false;
      for (int k = 0; k < 3; ++k) touches = touches || ring[size_t(tr[k])] == r;
      if (touches)
        for (int k = 0; k < 3; ++k)
          if (ring[size_t(tr[k])] < 0) ring[size_t(tr[k])] = r + 1;
    }
  auto inBand = [&](size_t t) {
    for (int k = 0; k < 3; ++k) {
      const int r = ring[size_t(triangles[t][k])];
      if (r >= 0 && r < band_rings) return true;
    }
    return false;
  };
  int x0 = size.width, y0 = size.height, x1 = -1, y1 = -1;
  auto grow = [&](int x, int y) {
    x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
  };
  // Mirrored triangles first (background side), then the mesh over them.
  if (mirrored)
    for (size_t t : live) {
      const auto& tr = triangles[t];
      for (int k = 0; k < 3; ++k) {
        const int a = tr[k], b = tr[(k + 1) % 3], c = tr[(k + 2) % 3];
        if (edge_count[{std::min(a, b), std::max(a, b)}] != 1) continue;
        const cv::Point2f pa = p[size_t(a)], pb = p[size_t(b)], pc = p[size_t(c)];
        const cv::Point2f d = pb - pa;
        const double len2 = double(d.x) * d.x + double(d.y) * d.y;
        if (!(len2 > 1e-12)) continue;
        const double s = (double(pc.x - pa.x) * d.x + double(pc.y - pa.y) * d.y) / len2;
        const cv::Point2f foot(float(pa.x + s * d.x), float(pa.y + s * d.y));
        const cv::Point2f mirror = 2.0f * foot - pc;
        forPixels(pa, pb, mirror, size, [&](int x, int y) {
          labels.at<unsigned char>(y, x) = cv::GC_PR_BGD;
          grow(x, y);
        });
      }
    }
  if (hidden)
    for (const auto& h : *hidden)
      forPixels(h[0], h[1], h[2], size, [&](int x, int y) {
        labels.at<unsigned char>(y, x) = cv::GC_PR_BGD;
        grow(x, y);
      });
  for (size_t t : live) {
    const auto& tr = triangles[t];
    const bool unknown = inBand(t);
    forPixels(p[size_t(tr[0])], p[size_t(tr[1])], p[size_t(tr[2])], size, [&](int x, int y) {
      unsigned char& l = labels.at<unsigned char>(y, x);
      if (unknown) {
        if (l != cv::GC_FGD) l = cv::GC_PR_FGD;
        grow(x, y);
      } else {
        l = cv::GC_FGD;
      }
    });
  }
  if (band) *band = x1 >= x0 ? cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1) : cv::Rect();
  return labels;
}

void VisibilityModel::learn(const cv::Mat& bgr8, const cv::Mat& trimap, int iterations, std::uint64_t seed, int margin) {
  RETEX_CHECK_INPUT(bgr8.type() == CV_8UC3 && trimap.type() == CV_8UC1 && bgr8.size() == trimap.size(), "visibility",
                    "GrabCut needs an 8-bit BGR frame and a trimap of its size");
  const int fg = cv::countNonZero(trimap == cv::GC_FGD) + cv::countNonZero(trimap == cv::GC_PR_FGD);
  const int bg = cv::countNonZero(trimap == cv::GC_BGD) + cv::countNonZero(trimap == cv::GC_PR_BGD);
  RETEX_CHECK_INPUT(fg > 0 && bg > 0, "visibility", "the key frame's trimap needs foreground and background pixels ({} / {})",
                    fg, bg);
  cv::Rect crop(0, 0, bgr8.cols, bgr8.rows);
  const cv::Mat unknown = (trimap == cv::GC_PR_FGD) | (trimap == cv::GC_PR_BGD);
  if (cv::countNonZero(unknown) > 0) {
    const cv::Rect box = cv::boundingRect(unknown);
    crop = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) & crop;
  }
  cv::Mat mask = trimap(crop).clone();
  const int cfg = cv::countNonZero(mask == cv::GC_FGD) + cv::countNonZero(mask == cv::GC_PR_FGD);
  if (cfg == 0 || cfg == mask.rows * mask.cols) {  // the crop lost one class: the whole frame
    crop = cv::Rect(0, 0, bgr8.cols, bgr8.rows);
    mask = trimap.clone();
  }
  cv::setRNGSeed(int(seed & 0x7fffffff));
  bgd_.release();
  fgd_.release();
  cv::grabCut(bgr8(crop), mask, cv::Rect(), bgd_, fgd_, iterations, cv::GC_INIT_WITH_MASK);
}

cv::Mat VisibilityModel::label(const cv::Mat& bgr8, const cv::Mat& trimap, int margin) const {
  RETEX_CHECK(learned(), "VisibilityModel::label before learn");
  RETEX_CHECK_INPUT(bgr8.type() == CV_8UC3 && trimap.type() == CV_8UC1 && bgr8.size() == trimap.size(), "visibility",
                    "GrabCut needs an 8-bit BGR frame and a trimap of its size");
  cv::Mat fg = (trimap == cv::GC_FGD) | (trimap == cv::GC_PR_FGD);
  const cv::Mat unknown = (trimap == cv::GC_PR_FGD) | (trimap == cv::GC_PR_BGD);
  if (cv::countNonZero(unknown) == 0) return fg;
  const cv::Rect box = cv::boundingRect(unknown);
  const cv::Rect crop = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) &
                        cv::Rect(0, 0, bgr8.cols, bgr8.rows);
  cv::Mat mask = trimap(crop).clone();
  cv::Mat bgd = bgd_.clone(), fgd = fgd_.clone();  // frozen: grabCut reads them only
  cv::grabCut(bgr8(crop), mask, cv::Rect(), bgd, fgd, 1, cv::GC_EVAL_FREEZE_MODEL);
  const cv::Mat sub = (mask == cv::GC_FGD) | (mask == cv::GC_PR_FGD);
  sub.copyTo(fg(crop));
  return fg;
}

double triangleOccupancy(const cv::Mat& foreground, cv::Point2f a, cv::Point2f b, cv::Point2f c, int* pixels) {
  int n = 0, on = 0;
  forPixels(a, b, c, foreground.size(), [&](int x, int y) {
    ++n;
    on += foreground.at<unsigned char>(y, x) != 0;
  });
  if (pixels) *pixels = n;
  return n > 0 ? double(on) / n : 0.0;
}

bool fitAffine(const std::vector<cv::Point2f>& src, const std::vector<cv::Point2f>& dst, const std::vector<int>& idx,
               cv::Matx23d& affine) {
  if (idx.size() < 3) return false;
  cv::Point2d ms(0, 0), md(0, 0);
  for (int i : idx) {
    ms += cv::Point2d(src[size_t(i)]);
    md += cv::Point2d(dst[size_t(i)]);
  }
  ms *= 1.0 / double(idx.size());
  md *= 1.0 / double(idx.size());
  cv::Matx22d ss = cv::Matx22d::zeros(), ds = cv::Matx22d::zeros();
  for (int i : idx) {
    const cv::Point2d s = cv::Point2d(src[size_t(i)]) - ms, d = cv::Point2d(dst[size_t(i)]) - md;
    ss += cv::Matx22d(s.x * s.x, s.x * s.y, s.y * s.x, s.y * s.y);
    ds += cv::Matx22d(d.x * s.x, d.x * s.y, d.y * s.x, d.y * s.y);
  }
  // Eigenvalues of the symmetric ss: collinear points leave one (nearly) zero.
  const double tr = ss(0, 0) + ss(1, 1), det = ss(0, 0) * ss(1, 1) - ss(0, 1) * ss(1, 0);
  const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
  const double lmax = tr / 2 + disc, lmin = tr / 2 - disc;
  if (!(lmax > 0) || !(lmin > 1e-6 * lmax)) return false;
  const cv::Matx22d m = ds * ss.inv();
  const cv::Point2d off = md - cv::Point2d(m(0, 0) * ms.x + m(0, 1) * ms.y, m(1, 0) * ms.x + m(1, 1) * ms.y);
  affine = cv::Matx23d(m(0, 0), m(0, 1), off.x, m(1, 0), m(1, 1), off.y);
  return true;
}

double matchWarpedPatch(const cv::Mat& key_grey, cv::Point2f key_pos, const cv::Matx23d& affine, const cv::Mat& grey,
                        cv::Point2f predicted, int half, int radius, cv::Point2f& found) {
  found = predicted;
  const int side = 2 * half + 1, win = side + 2 * radius;
  const int cx = int(std::lround(predicted.x)), cy = int(std::lround(predicted.y));
  const cv::Rect search(cx - half - radius, cy - half - radius, win, win);
  if ((search & cv::Rect(0, 0, grey.cols, grey.rows)) != search) return -1;
  // The key material around key_pos as the frame shows it (the affine map's linear part):
  // patch(u, v) = key(key_pos + L^-1 ((u, v) - (half, half))), i.e. patch = L (key - key_pos) + half.
  const cv::Matx22d l(affine(0, 0), affine(0, 1), affine(1, 0), affine(1, 1));
  const double det = cv::determinant(l);
  if (!(std::abs(det) > 1e-6)) return -1;
  const double reach = (half + 2) * std::sqrt(2.0) / std::sqrt(std::abs(det)) * 2;
  if (key_pos.x - reach < 0 || key_pos.y - reach < 0 || key_pos.x + reach > key_grey.cols - 1 ||
      key_pos.y + reach > key_grey.rows - 1)
    return -1;
  const cv::Matx23d m(l(0, 0), l(0, 1), half - (l(0, 0) * key_pos.x + l(0, 1) * key_pos.y),  //
                      l(1, 0), l(1, 1), half - (l(1, 0) * key_pos.x + l(1, 1) * key_pos.y));
  cv::Mat patch;
  cv::warpAffine(key_grey, patch, cv::Mat(m), cv::Size(side, side), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::Mat score;
  cv::matchTemplate(grey(search), patch, score, cv::TM_CCOEFF_NORMED);
  double best = 0;
  cv::Point at;
  cv::minMaxLoc(score, nullptr, &best, nullptr, &at);
  if (!std::isfinite(best)) return -1;
  auto refine = [&](float lo, float c, float hi) {
    const float d = lo - 2 * c + hi;
    return std::abs(d) > 1e-6f ? std::clamp(0.5f * (lo - hi) / d, -0.5f, 0.5f) : 0.0f;
  };
  float dx = 0, dy = 0;
  if (at.x > 0 && at.x + 1 < score.cols)
    dx = refine(score.at<float>(at.y, at.x - 1), score.at<float>(at.y, at.x), score.at<float>(at.y, at.x + 1));
  if (at.y > 0 && at.y + 1 < score.rows)
    dy = refine(score.at<float>(at.y - 1, at.x), score.at<float>(at.y, at.x), score.at<float>(at.y + 1, at.x));
  // The patch's centre (key_pos's material) over frame pixel (cx - radius + at.x, cy - radius + at.y).
  found = cv::Point2f(float(cx - radius + at.x) + dx, float(cy - radius + at.y) + dy);
  return best;
}

std::vector<int> nearestPoints(const std::vector<cv::Point2f>& points, const std::vector<int>& candidates, cv::Point2f p,
                               int count) {
  std::vector<std::pair<double, int>> d;
  d.reserve(candidates.size());
  for (int i : candidates) {
    const cv::Point2f q = points[size_t(i)];
    d.emplace_back(double(q.x - p.x) * (q.x - p.x) + double(q.y - p.y) * (q.y - p.y), i);
  }
  const size_t k = std::min(d.size(), size_t(std::max(0, count)));
  std::partial_sort(d.begin(), d.begin() + std::ptrdiff_t(k), d.end());
  std::vector<int> out;
  for (size_t i = 0; i < k; ++i) out.push_back(d[i].second);
  return out;
}

}  // namespace retex::retexture
