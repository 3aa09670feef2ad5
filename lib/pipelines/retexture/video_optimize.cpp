#include "pipelines/retexture/video_optimize.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <utility>

#include <fmt/format.h>

#include "core/error.h"
#include "core/rng.h"

namespace retex::retexture {

namespace {

constexpr double kPi = 3.14159265358979323846;

bool finite(const cv::Point2f& p) { return std::isfinite(p.x) && std::isfinite(p.y); }
double cross(const cv::Point2f& a, const cv::Point2f& b) { return double(a.x) * b.y - double(a.y) * b.x; }
double wrapAngle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

template <typename T>
T medianOf(std::vector<T> v) {
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(m), v.end());
  if (v.size() % 2) return v[m];
  const T hi = v[m];
  const T lo = *std::max_element(v.begin(), v.begin() + std::ptrdiff_t(m));
  return (lo + hi) / T(2);
}

// Component-wise median of 2D vectors.
cv::Point2f medianPoint(const std::vector<cv::Point2f>& v) {
  std::vector<float> xs(v.size()), ys(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) xs[k] = v[k].x, ys[k] = v[k].y;
  return {medianOf(xs), medianOf(ys)};
}

// Bilinear RGB sample of a CV_32FC3 image, replicated border.
cv::Vec3f sample(const cv::Mat& img, float x, float y) {
  const int w = img.cols, h = img.rows;
  x = std::min(std::max(x, 0.0f), float(w - 1));
  y = std::min(std::max(y, 0.0f), float(h - 1));
  const int x0 = std::min(int(x), w - 1), y0 = std::min(int(y), h - 1);
  const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const float fx = x - float(x0), fy = y - float(y0);
  const cv::Vec3f& a = img.at<cv::Vec3f>(y0, x0);
  const cv::Vec3f& b = img.at<cv::Vec3f>(y0, x1);
  const cv::Vec3f& c = img.at<cv::Vec3f>(y1, x0);
  const cv::Vec3f& d = img.at<cv::Vec3f>(y1, x1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}

// Least-squares 2x2 affine A with (dst_j - mean dst) ~ A (src_j - mean src); false when fewer
// than 3 pairs, the source offsets are (near) collinear, or A is implausible (det outside
// [0.05, 20]: a fit that folds or explodes the neighbourhood).
bool fitAffine(const std::vector<cv::Point2f>& src, const std::vector<cv::Point2f>& dst, cv::Matx22f& A,
               cv::Point2f& src_mean, cv::Point2f& dst_mean) {
  const std::size_t n = src.size();
  if (n < 3) return false;
  cv::Point2d ms(0, 0), md(0, 0);
  for (std::size_t k = 0; k < n; ++k) ms += cv::Point2d(src[k]), md += cv::Point2d(dst[k]);
  ms *= 1.0 / double(n);
  md *= 1.0 / double(n);
  double sxx = 0, sxy = 0, syy = 0, bxx = 0, bxy = 0, byx = 0, byy = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double sx = src[k].x - ms.x, sy = src[k].y - ms.y, dx = dst[k].x - md.x, dy = dst[k].y - md.y;
    sxx += sx * sx, sxy += sx * sy, syy += sy * sy;
    bxx += dx * sx, bxy += dx * sy, byx += dy * sx, byy += dy * sy;
  }
  const double det = sxx * syy - sxy * sxy;
  if (!(det > 1e-6 * (sxx + syy) * (sxx + syy)) || sxx + syy <= 0) return false;
  // A = B S^-1, S = [sxx sxy; sxy syy], B = [bxx bxy; byx byy].
  const double i00 = syy / det, i01 = -sxy / det, i11 = sxx / det;
  A = cv::Matx22f(float(bxx * i00 + bxy * i01), float(bxx * i01 + bxy * i11), float(byx * i00 + byy * i01),
                  float(byx * i01 + byy * i11));
  const double dA = double(A(0, 0)) * A(1, 1) - double(A(0, 1)) * A(1, 0);
  if (!(dA >= 0.05 && dA <= 20.0)) return false;
  src_mean = cv::Point2f(ms);
  dst_mean = cv::Point2f(md);
  return true;
}

// Per-triangle lists of the triangles around each vertex.
std::vector<std::vector<int>> incidentTriangles(int n, const std::vector<cv::Vec3i>& triangles) {
  std::vector<std::vector<int>> inc(std::size_t(std::max(0, n)));
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) inc[std::size_t(triangles[t][k])].push_back(int(t));
  return inc;
}

void checkTriangles(const std::vector<cv::Vec3i>& triangles, int n) {
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const cv::Vec3i& tr = triangles[t];
    for (int k = 0; k < 3; ++k)
      RETEX_CHECK_INPUT(tr[k] >= 0 && tr[k] < n, "triangles", "triangle {} has vertex {} of {} points", t, tr[k], n);
    RETEX_CHECK_INPUT(tr[0] != tr[1] && tr[1] != tr[2] && tr[0] != tr[2], "triangles",
                      "triangle {} repeats a vertex ({}, {}, {})", t, tr[0], tr[1], tr[2]);
  }
}

// Triangle t with vertex v first (cyclic rotation keeps the signed area).
std::pair<int, int> othersCyclic(const cv::Vec3i& tr, int v) {
  if (tr[0] == v) return {tr[1], tr[2]};
  if (tr[1] == v) return {tr[2], tr[0]};
  return {tr[0], tr[1]};
}

}  // namespace

// ------------------------------------------------------------------------------ helpers

namespace detail {

double colourCost(const cv::Mat& key_image, cv::Point2f key, const cv::Mat& image, cv::Point2f pos,
                  const cv::Matx22f& inv_affine, int half_size, float dark_floor) {
  const int side = 2 * half_size + 1;
  std::vector<cv::Vec3f> a(std::size_t(side * side)), b(a.size());
  double ma = 0, mb = 0;
  std::size_t k = 0;
  for (int dy = -half_size; dy <= half_size; ++dy)
    for (int dx = -half_size; dx <= half_size; ++dx, ++k) {
      const cv::Vec2f u{float(dx), float(dy)};
      const cv::Vec2f ku = inv_affine * u;
      a[k] = sample(image, pos.x + float(dx), pos.y + float(dy));
      b[k] = sample(key_image, key.x + ku[0], key.y + ku[1]);
      ma += double(a[k][0]) + a[k][1] + a[k][2];
      mb += double(b[k][0]) + b[k][1] + b[k][2];
    }
  const double count = 3.0 * double(a.size());
  ma = std::max(ma / count, double(dark_floor));
  mb = std::max(mb / count, double(dark_floor));
  double cost = 0;
  for (std::size_t j = 0; j < a.size(); ++j)
    for (int c = 0; c < 3; ++c) cost += std::fabs(double(a[j][c]) / ma - double(b[j][c]) / mb);
  return cost / count;
}

std::vector<std::vector<int>> vertexRings(int n, const std::vector<cv::Vec3i>& triangles) {
  std::vector<std::vector<int>> rings(std::size_t(std::max(0, n)));
  for (const cv::Vec3i& t : triangles)
    for (int k = 0; k < 3; ++k) {
      rings[std::size_t(t[k])].push_back(t[(k + 1) % 3]);
      rings[std::size_t(t[k])].push_back(t[(k + 2) % 3]);
    }
  for (auto& r : rings) {
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
  }
  return rings;
}

namespace {
// Reference area of every (triangle, frame): its area in the nearest key frame (the earlier on a
// tie) where its three vertices are valid; NaN without one.
struct ReferenceAreas {
  std::vector<std::vector<std::pair<int, double>>> per_triangle;  // (key frame, area)
  ReferenceAreas(const video::Trajectories& t, const std::vector<cv::Vec3i>& triangles, const std::vector<int>& keys) {
    per_triangle.resize(triangles.size());
    for (std::size_t k = 0; k < triangles.size(); ++k) {
      const cv::Vec3i& tr = triangles[k];
      for (int f : keys)
        if (t.valid(tr[0], f) && t.valid(tr[1], f) && t.valid(tr[2], f))
          per_triangle[k].push_back(
              {f, area(cv::Point2f(t.at(tr[0], f)), cv::Point2f(t.at(tr[1], f)), cv::Point2f(t.at(tr[2], f)))});
    }
  }
  double at(std::size_t tri, int frame) const {
    double best = std::numeric_limits<double>::quiet_NaN();
    int dist = std::numeric_limits<int>::max();
    for (const auto& [f, a] : per_triangle[tri])
      if (std::abs(f - frame) < dist) dist = std::abs(f - frame), best = a;
    return best;
  }
};

double flipThreshold(double ref, float ratio) { return std::isfinite(ref) ? double(ratio) * std::max(ref, 0.0) : 0.0; }
}  // namespace

int countFlips(const video::Trajectories& t, const std::vector<cv::Vec3i>& triangles, const std::vector<int>& keys,
               float min_area_ratio) {
  const ReferenceAreas ref(t, triangles, keys);
  int flips = 0;
  for (int f = 0; f < t.frames; ++f)
    for (std::size_t k = 0; k < triangles.size(); ++k) {
      const cv::Vec3i& tr = triangles[k];
      if (!(t.valid(tr[0], f) && t.valid(tr[1], f) && t.valid(tr[2], f))) continue;
      const double a = area(cv::Point2f(t.at(tr[0], f)), cv::Point2f(t.at(tr[1], f)), cv::Point2f(t.at(tr[2], f)));
      if (a <= flipThreshold(ref.at(k, f), min_area_ratio)) ++flips;
    }
  return flips;
}

}  // namespace detail

// ------------------------------------------------------------------- local optimization

void LocalOptimizeOptions::check() const {
  RETEX_CHECK_ARG(shape_threshold > 0 && std::isfinite(shape_threshold), "shape_threshold",
                  "shape_threshold must be > 0 pixels, got {}", shape_threshold);
  RETEX_CHECK_ARG(min_confidence >= 0 && min_confidence <= 1, "min_confidence", "min_confidence must be in [0, 1], got {}",
                  min_confidence);
  RETEX_CHECK_ARG(colour_half_size >= 1 && colour_half_size <= 15, "colour_half_size",
                  "colour_half_size must be 1..15, got {}", colour_half_size);
  RETEX_CHECK_ARG(colour_threshold > 0 && std::isfinite(colour_threshold), "colour_threshold",
                  "colour_threshold must be > 0, got {}", colour_threshold);
  RETEX_CHECK_ARG(colour_median_factor >= 1 && std::isfinite(colour_median_factor), "colour_median_factor",
                  "colour_median_factor must be >= 1, got {}", colour_median_factor);
  RETEX_CHECK_ARG(dark_floor > 0 && dark_floor <= 1, "dark_floor", "dark_floor must be in (0, 1], got {}", dark_floor);
  RETEX_CHECK_ARG(motion_threshold > 0 && std::isfinite(motion_threshold), "motion_threshold",
                  "motion_threshold must be > 0 px, got {}", motion_threshold);
  RETEX_CHECK_ARG(motion_relative >= 0 && std::isfinite(motion_relative), "motion_relative",
                  "motion_relative must be >= 0, got {}", motion_relative);
  RETEX_CHECK_ARG(rotation_threshold_deg > 0 && rotation_threshold_deg <= 180, "rotation_threshold_deg",
                  "rotation_threshold_deg must be in (0, 180], got {}", rotation_threshold_deg);
  RETEX_CHECK_ARG(min_area_ratio >= 0 && min_area_ratio < 1, "min_area_ratio", "min_area_ratio must be in [0, 1), got {}",
                  min_area_ratio);
  RETEX_CHECK_ARG(max_rings >= 1 && max_rings <= 16, "max_rings", "max_rings must be 1..16, got {}", max_rings);
  RETEX_CHECK_ARG(fallback_neighbours >= 0 && fallback_neighbours <= 1000, "fallback_neighbours",
                  "fallback_neighbours must be 0..1000, got {}", fallback_neighbours);
  RETEX_CHECK_ARG(min_distance > 0 && std::isfinite(min_distance), "min_distance", "min_distance must be > 0 px, got {}",
                  min_distance);
  RETEX_CHECK_ARG(repaired_confidence > 0 && repaired_confidence <= 1, "repaired_confidence",
                  "repaired_confidence must be in (0, 1], got {}", repaired_confidence);
  RETEX_CHECK_ARG(search_radius > 0 && search_radius <= 1000, "search_radius",
                  "search_radius must be in (0, 1000] px, got {}", search_radius);
  RETEX_CHECK_ARG(search_tries >= 1 && search_tries <= 100000, "search_tries", "search_tries must be 1..100000, got {}",
                  search_tries);
}

LocalOptimizeReport localOptimize(const cv::Mat& key_image, const std::vector<cv::Point2f>& key_pos,
                                  const std::vector<cv::Point2f>& prev_pos, const cv::Mat& image,
                                  std::vector<video::TrackedPoint>& points, const std::vector<cv::Vec3i>& triangles,
                                  const LocalOptimizeOptions& options, std::uint64_t seed) {
  options.check();
  const int n = int(points.size());
  const std::size_t un = points.size();
  RETEX_CHECK_INPUT(key_pos.size() == points.size(), "key_pos", "{} key-frame positions for {} points", key_pos.size(),
                    points.size());
  RETEX_CHECK_INPUT(prev_pos.size() == points.size(), "prev_pos", "{} previous positions for {} points",
                    prev_pos.size(), points.size());
  RETEX_CHECK_INPUT(!key_image.empty() && key_image.type() == CV_32FC3, "key_image", "key image must be CV_32FC3 RGB");
  RETEX_CHECK_INPUT(!image.empty() && image.type() == CV_32FC3, "image", "frame must be CV_32FC3 RGB");
  checkTriangles(triangles, n);

  LocalOptimizeReport rep;
  rep.flags.assign(un, 0);
  const auto rings = detail::vertexRings(n, triangles);
  const auto incident = incidentTriangles(n, triangles);
  std::vector<double> key_area(triangles.size());
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const cv::Vec3i& tr = triangles[t];
    key_area[t] = detail::area(key_pos[std::size_t(tr[0])], key_pos[std::size_t(tr[1])], key_pos[std::size_t(tr[2])]);
  }
  auto threshold = [&](std::size_t t) {
    return std::isfinite(key_area[t]) ? double(options.min_area_ratio) * std::max(key_area[t], 0.0) : 0.0;
  };

  std::vector<char> present(un), reliable(un);
  for (int i = 0; i < n; ++i) {
    const auto u = std::size_t(i);
    present[u] = finite(key_pos[u]) && finite(prev_pos[u]);
    const video::TrackedPoint& p = points[u];
    reliable[u] = present[u] && p.valid && finite(p.pos) && std::isfinite(p.confidence) &&
                  p.confidence >= options.min_confidence;
    if (present[u] && !reliable[u]) rep.flags[u] |= kFlagLowConfidence;
  }
  // Triangles that can be judged in this frame: all three vertices present with finite positions.
  auto positioned = [&](int v) { return present[std::size_t(v)] && finite(points[std::size_t(v)].pos); };
  auto triOk = [&](std::size_t t) {
    const cv::Vec3i& tr = triangles[t];
    return positioned(tr[0]) && positioned(tr[1]) && positioned(tr[2]);
  };
  auto curArea = [&](std::size_t t) {
    const cv::Vec3i& tr = triangles[t];
    return detail::area(points[std::size_t(tr[0])].pos, points[std::size_t(tr[1])].pos, points[std::size_t(tr[2])].pos);
  };
  for (std::size_t t = 0; t < triangles.size(); ++t)
    if (triOk(t) && curArea(t) <= threshold(t)) ++rep.flipped_before;

  // Local affine key -> current frame of each reliable point's reliable 1-ring (excluding the
  // point itself): the key patch's warp and the point's shape residual.
  std::vector<char> has_affine(un, 0);
  std::vector<cv::Matx22f> affine(un, cv::Matx22f::eye());
  std::vector<cv::Point2f> ring_key_mean(un), ring_cur_mean(un);
  std::vector<double> motion_dev(un, 0), shape_residual(un, 0);
  for (int i = 0; i < n; ++i) {
    const auto u = std::size_t(i);
    if (!reliable[u]) continue;
    std::vector<cv::Point2f> src, dst, motions, before;
    for (int j : rings[u]) {
      const auto w = std::size_t(j);
      if (!reliable[w]) continue;
      src.push_back(key_pos[w]);
      dst.push_back(points[w].pos);
      before.push_back(prev_pos[w]);
      motions.push_back(points[w].pos - prev_pos[w]);
    }
    if (fitAffine(src, dst, affine[u], ring_key_mean[u], ring_cur_mean[u])) {
      has_affine[u] = 1;
    } else {
      // A boundary or corner vertex (< 3 reliable neighbours, or collinear ones): the 2-ring.
      std::vector<cv::Point2f> src2, dst2;
      std::vector<int> seen{i};
      for (int j : rings[u])
        for (int k : rings[std::size_t(j)]) seen.push_back(k), seen.push_back(j);
      std::sort(seen.begin(), seen.end());
      seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
      for (int k : seen)
        if (k != i && reliable[std::size_t(k)]) src2.push_back(key_pos[std::size_t(k)]), dst2.push_back(points[std::size_t(k)].pos);
      if (fitAffine(src2, dst2, affine[u], ring_key_mean[u], ring_cur_mean[u])) has_affine[u] = 1;
      else affine[u] = cv::Matx22f::eye();
    }
    if (!motions.empty()) {
      // The ring's motion explains the point's when the median motion does (robust to one bad
      // neighbour) or the ring's previous -> current affine map does (a fast rotation or zoom,
      // where neighbours' motions differ by the angular velocity times the edge length).
      const cv::Point2f med = medianPoint(motions);
      const cv::Point2f m = points[u].pos - prev_pos[u];
      motion_dev[u] = cv::norm(m - med);
      cv::Matx22f step;
      cv::Point2f before_mean, after_mean;
      if (fitAffine(before, dst, step, before_mean, after_mean)) {
        const cv::Vec2f off = step * cv::Vec2f(prev_pos[u] - before_mean);
        motion_dev[u] = std::min(motion_dev[u], double(cv::norm(points[u].pos - (after_mean + cv::Point2f(off[0], off[1])))));
      }
      if (options.test_motion && motion_dev[u] > options.motion_threshold + options.motion_relative * cv::norm(med))
        rep.flags[u] |= kFlagMotion;
    }
    if (has_affine[u]) {
      const cv::Vec2f off = affine[u] * cv::Vec2f(key_pos[u] - ring_key_mean[u]);
      shape_residual[u] = cv::norm(points[u].pos - (ring_cur_mean[u] + cv::Point2f(off[0], off[1])));
      // Shape test: a point drifting slowly off its ring (each step within the motion test's
      // bound) ends far from where the ring's key -> frame affine map puts it.
      if (options.test_shape && shape_residual[u] > options.shape_threshold) rep.flags[u] |= kFlagShape;
    } else {
      shape_residual[u] = motion_dev[u];
    }
  }
  auto inverse = [&](std::size_t u) {
    const cv::Matx22f& A = affine[u];
    return has_affine[u] ? cv::Matx22f(A.inv()) : cv::Matx22f::eye();
  };

  // Colour test: gain-normalised patch difference against the key frame, above an absolute
  // threshold and a multiple of the frame's median.
  if (options.test_colour) {
    std::vector<double> cost(un, 0);
    std::vector<double> all;
    for (int i = 0; i < n; ++i) {
      const auto u = std::size_t(i);
      if (!reliable[u]) continue;
      cost[u] = detail::colourCost(key_image, key_pos[u], image, points[u].pos, inverse(u), options.colour_half_size,
                                   options.dark_floor);
      all.push_back(cost[u]);
    }
    const double med = all.empty() ? 0.0 : medianOf(all);
    for (int i = 0; i < n; ++i) {
      const auto u = std::size_t(i);
      if (reliable[u] && cost[u] > options.colour_threshold && cost[u] > options.colour_median_factor * med)
        rep.flags[u] |= kFlagColour;
    }
  }

  // Orientation test: a triangle of reliable vertices flipped against the key frame, or rotated
  // (polar angle of its key -> current affine map) more than the threshold away from the
  // frame's median rotation. Its vertex with the largest shape residual is blamed, unless one
  // of its vertices is already unstable (that explains it).
  if (options.test_orientation) {
    std::vector<std::size_t> judged;
    std::vector<double> angle(triangles.size(), 0);
    std::vector<char> flipped(triangles.size(), 0);
    double sc = 0, ss = 0;
    for (std::size_t t = 0; t < triangles.size(); ++t) {
      const cv::Vec3i& tr = triangles[t];
      const auto a = std::size_t(tr[0]), b = std::size_t(tr[1]), c = std::size_t(tr[2]);
      if (!(reliable[a] && reliable[b] && reliable[c]) || !(key_area[t] > 0)) continue;
      judged.push_back(t);
      flipped[t] = curArea(t) <= threshold(t);
      const cv::Point2f k1 = key_pos[b] - key_pos[a], k2 = key_pos[c] - key_pos[a];
      const cv::Point2f c1 = points[b].pos - points[a].pos, c2 = points[c].pos - points[a].pos;
      const cv::Matx22f K(k1.x, k2.x, k1.y, k2.y), C(c1.x, c2.x, c1.y, c2.y);
      const cv::Matx22f M = C * K.inv();
      angle[t] = std::atan2(double(M(1, 0)) - M(0, 1), double(M(0, 0)) + M(1, 1));
      sc += std::cos(angle[t]), ss += std::sin(angle[t]);
    }
    if (!judged.empty()) {
      const double phi = std::atan2(ss, sc);
      std::vector<double> rel;
      for (std::size_t t : judged) rel.push_back(wrapAngle(angle[t] - phi));
      const double median_angle = phi + medianOf(rel);
      const double limit = double(options.rotation_threshold_deg) * kPi / 180.0;
      const std::uint8_t explaining = kFlagColour | kFlagMotion | kFlagOrientation | kFlagLowConfidence | kFlagShape;
      for (std::size_t t : judged) {
        if (!flipped[t] && std::fabs(wrapAngle(angle[t] - median_angle)) <= limit) continue;
        const cv::Vec3i& tr = triangles[t];
        if ((rep.flags[std::size_t(tr[0])] | rep.flags[std::size_t(tr[1])] | rep.flags[std::size_t(tr[2])]) & explaining)
          continue;
        int blame = tr[0];
        for (int k = 1; k < 3; ++k)
          if (shape_residual[std::size_t(tr[k])] > shape_residual[std::size_t(blame)]) blame = tr[k];
        rep.flags[std::size_t(blame)] |= kFlagOrientation;
      }
    }
  }

  // Counts and the stable set.
  std::vector<char> stable(un, 0);
  for (int i = 0; i < n; ++i) {
    const auto u = std::size_t(i);
    const std::uint8_t f = rep.flags[u];
    rep.colour += (f & kFlagColour) != 0;
    rep.motion += (f & kFlagMotion) != 0;
    rep.orientation += (f & kFlagOrientation) != 0;
    rep.shape += (f & kFlagShape) != 0;
    rep.low_confidence += (f & kFlagLowConfidence) != 0;
    if (f) ++rep.unstable;
    stable[u] = present[u] && reliable[u] && f == 0;
  }

  // Re-estimation (Eqs. 21-22): p_i = p_i^prev + sum_j w_j (p_j - p_j^prev) / sum_j w_j,
  // w_j = sigma(j) / d(i, j), sigma(j) the stable source's tracker confidence, d the distance in
  // the previous frame. Sources: the stable points of the nearest ring (1..max_rings) holding
  // any, else the fallback_neighbours nearest stable points. Only stable points are sources,
  // so the result does not depend on the order.
  std::vector<int> all_stable;
  for (int i = 0; i < n; ++i)
    if (stable[std::size_t(i)]) all_stable.push_back(i);
  std::vector<cv::Point2f> new_pos(un);
  std::vector<float> new_conf(un);
  std::vector<char> repaired(un, 0);
  std::vector<int> mark(un, -1);
  for (int i = 0; i < n; ++i) {
    const auto u = std::size_t(i);
    if (!present[u] || rep.flags[u] == 0) continue;
    if (rep.flags[u] == kFlagShape && has_affine[u]) {
      // Only the shape test failed: the ring's affine prediction from the key frame (moving it
      // by the neighbours' motion would keep the drift it accumulated).
      const cv::Vec2f off = affine[u] * cv::Vec2f(key_pos[u] - ring_key_mean[u]);
      new_pos[u] = ring_cur_mean[u] + cv::Point2f(off[0], off[1]);
      new_conf[u] = options.repaired_confidence * std::max(0.05f, points[u].confidence);
      repaired[u] = 1;
      continue;
    }
    std::vector<int> sources;
    // Breadth-first rings.
    std::vector<int> frontier{i};
    mark[u] = i;
    for (int r = 1; r <= options.max_rings && sources.empty() && !frontier.empty(); ++r) {
      std::vector<int> next;
      for (int v : frontier)
        for (int w : rings[std::size_t(v)])
          if (mark[std::size_t(w)] != i) {
            mark[std::size_t(w)] = i;
            next.push_back(w);
            if (stable[std::size_t(w)]) sources.push_back(w);
          }
      frontier.swap(next);
    }
    if (sources.empty() && options.fallback_neighbours > 0 && !all_stable.empty()) {
      std::vector<std::pair<double, int>> by_distance;
      for (int j : all_stable) by_distance.push_back({cv::norm(prev_pos[std::size_t(j)] - prev_pos[u]), j});
      const std::size_t k = std::min<std::size_t>(by_distance.size(), std::size_t(options.fallback_neighbours));
      std::partial_sort(by_distance.begin(), by_distance.begin() + std::ptrdiff_t(k), by_distance.end());
      for (std::size_t q = 0; q < k; ++q) sources.push_back(by_distance[q].second);
    }
    if (sources.empty()) {
      rep.flags[u] |= kFlagUnresolved;
      ++rep.no_support;
      continue;
    }
    double sw = 0, swc = 0;
    cv::Point2d motion(0, 0);
    for (int j : sources) {
      const auto w = std::size_t(j);
      const double d = std::max(double(options.min_distance), cv::norm(prev_pos[w] - prev_pos[u]));
      const double sigma = std::max(1e-3, double(points[w].confidence));
      const double wt = sigma / d;
      motion += wt * cv::Point2d(points[w].pos - prev_pos[w]);
      sw += wt;
      swc += wt * sigma;
    }
    new_pos[u] = prev_pos[u] + cv::Point2f(motion * (1.0 / sw));
    new_conf[u] = float(double(options.repaired_confidence) * swc / sw);
    repaired[u] = 1;
  }
  for (int i = 0; i < n; ++i) {
    const auto u = std::size_t(i);
    if (!repaired[u]) continue;
    points[u].pos = new_pos[u];
    points[u].valid = true;
    points[u].confidence = new_conf[u];
    rep.flags[u] |= kFlagReestimated;
    ++rep.reestimated;
  }

  // Topology check and random search, in index order (a searched point's new position is seen
  // by the later ones). Candidates: uniform in the disc around the re-estimate, from the
  // point's own stream; the best has the fewest flipped incident triangles, then the largest
  // smallest area margin when some remain, else the lowest colour cost against the key frame.
  auto flipsAround = [&](int v, cv::Point2f p, double& worst_margin) {
    int flips = 0;
    worst_margin = std::numeric_limits<double>::infinity();
    for (int t : incident[std::size_t(v)]) {
      if (!triOk(std::size_t(t))) continue;
      const auto [a, b] = othersCyclic(triangles[std::size_t(t)], v);
      const double ar = detail::area(p, points[std::size_t(a)].pos, points[std::size_t(b)].pos);
      const double margin = ar - threshold(std::size_t(t));
      worst_margin = std::min(worst_margin, margin);
      if (margin <= 0) ++flips;
    }
    return flips;
  };
  for (int i = 0; i < n; ++i) {
    const auto u = std::size_t(i);
    if (!repaired[u]) continue;
    double margin = 0;
    if (flipsAround(i, points[u].pos, margin) == 0) continue;
    rep.flags[u] |= kFlagSearched;
    ++rep.searched;
    Rng rng = Rng(seed).fork(std::uint64_t(i));
    const cv::Point2f centre = points[u].pos;
    const cv::Matx22f inv = inverse(u);
    cv::Point2f best = centre;
    int best_flips = flipsAround(i, centre, margin);
    double best_margin = margin;
    double best_cost = std::numeric_limits<double>::infinity();
    for (int k = 0; k < options.search_tries; ++k) {
      const double r = double(options.search_radius) * std::sqrt(rng.uniformDouble());
      const double th = 2 * kPi * rng.uniformDouble();
      const cv::Point2f c = centre + cv::Point2f(float(r * std::cos(th)), float(r * std::sin(th)));
      const int flips = flipsAround(i, c, margin);
      if (flips > best_flips) continue;
      if (flips > 0) {
        if (flips < best_flips || margin > best_margin) best = c, best_flips = flips, best_margin = margin;
        continue;
      }
      const double cost =
          detail::colourCost(key_image, key_pos[u], image, c, inv, options.colour_half_size, options.dark_floor);
      if (best_flips > 0 || cost < best_cost) best = c, best_flips = 0, best_margin = margin, best_cost = cost;
    }
    points[u].pos = best;
  }
  for (int i = 0; i < n; ++i) {
    const auto u = std::size_t(i);
    if (!(rep.flags[u] & kFlagSearched)) continue;
    double margin = 0;
    if (flipsAround(i, points[u].pos, margin) > 0) {
      rep.flags[u] |= kFlagUnresolved;
      ++rep.unresolved_flips;
    }
  }
  for (std::size_t t = 0; t < triangles.size(); ++t)
    if (triOk(t) && curArea(t) <= threshold(t)) ++rep.flipped_after;
  return rep;
}

// ------------------------------------------------------------------ global optimization

void GlobalOptimizeOptions::check() const {
  smooth.check();
  RETEX_CHECK_ARG(min_sigma > 0 && std::isfinite(min_sigma), "min_sigma", "min_sigma must be > 0 px, got {}", min_sigma);
  RETEX_CHECK_ARG(min_area_ratio >= 0 && min_area_ratio < 1, "min_area_ratio", "min_area_ratio must be in [0, 1), got {}",
                  min_area_ratio);
  RETEX_CHECK_ARG(area_margin >= 1 && area_margin <= 100, "area_margin", "area_margin must be 1..100, got {}",
                  area_margin);
  RETEX_CHECK_ARG(grow_rounds >= 0 && grow_rounds <= 64, "grow_rounds", "grow_rounds must be 0..64, got {}", grow_rounds);
  RETEX_CHECK_ARG(perturb_iterations >= 1 && perturb_iterations <= 10000, "perturb_iterations",
                  "perturb_iterations must be 1..10000, got {}", perturb_iterations);
  RETEX_CHECK_ARG(perturb_tolerance > 0 && std::isfinite(perturb_tolerance), "perturb_tolerance",
                  "perturb_tolerance must be > 0 px, got {}", perturb_tolerance);
}

namespace {

// The no-flip constraint of one frame (docs/retexture.md): from a flip-free start Y for the
// moved set S, each vertex of S moves toward its Eq. 23 optimum X as far as its incident
// triangles stay above their thresholds (the signed area is affine in one vertex, so the
// largest step is closed-form), Gauss-Seidel sweeps until nothing moves.
class FrameFixer {
 public:
  FrameFixer(const std::vector<cv::Vec3i>& triangles, const std::vector<std::vector<int>>& rings,
             const std::vector<std::vector<int>>& incident, const GlobalOptimizeOptions& options)
      : triangles_(triangles), rings_(rings), incident_(incident), options_(options) {}

  // `valid`, `fixed`: per point in this frame; `x`: Eq. 23's optimum (in/out: the result);
  // `p`: the tracked (corrected) positions; `prev`: the previous processed frame's result and
  // its validity (empty when none); `thr`: per triangle flip threshold in this frame.
  // Returns the number of samples moved away from x.
  int fix(std::vector<cv::Point2f>& x, const std::vector<cv::Point2f>& p, const std::vector<char>& valid,
          const std::vector<char>& fixed, const std::vector<cv::Point2f>& prev, const std::vector<char>& prev_valid,
          const std::vector<double>& thr) {
    const std::size_t n = x.size();
    auto triValid = [&](std::size_t t) {
      const cv::Vec3i& tr = triangles_[t];
      return valid[std::size_t(tr[0])] && valid[std::size_t(tr[1])] && valid[std::size_t(tr[2])];
    };
    auto flippedIn = [&](const std::vector<cv::Point2f>& y, std::size_t t) {
      const cv::Vec3i& tr = triangles_[t];
      return detail::area(y[std::size_t(tr[0])], y[std::size_t(tr[1])], y[std::size_t(tr[2])]) <= thr[t];
    };
    auto movable = [&](int v) { return valid[std::size_t(v)] && !fixed[std::size_t(v)]; };
    std::vector<char> in_s(n, 0);
    std::vector<int> s;
    auto addToS = [&](int v) {
      if (movable(v) && !in_s[std::size_t(v)]) in_s[std::size_t(v)] = 1, s.push_back(v);
    };
    bool any = false;
    for (std::size_t t = 0; t < triangles_.size(); ++t)
      if (triValid(t) && flippedIn(x, t)) {
        any = true;
        for (int k = 0; k < 3; ++k) addToS(triangles_[t][k]);
      }
    if (!any || s.empty()) return 0;

    const bool have_prev = !prev.empty();
    // The previous frame's shape carried along by the motion of the unmoved neighbours (all
    // unmoved vertices when no neighbour is).
    auto globalMotion = [&](bool outside_s_only) {
      std::vector<cv::Point2f> m;
      for (std::size_t w = 0; w < n; ++w)
        if ((!outside_s_only || !in_s[w]) && valid[w] && prev_valid[w]) m.push_back(x[w] - prev[w]);
      return m.empty() ? cv::Point2f(0, 0) : medianPoint(m);
    };
    auto prevShape = [&](int v, const cv::Point2f& global) -> cv::Point2f {
      const auto u = std::size_t(v);
      if (!have_prev || !prev_valid[u]) return p[u];
      std::vector<cv::Point2f> m;
      for (int w : rings_[u])
        if (!in_s[std::size_t(w)] && valid[std::size_t(w)] && prev_valid[std::size_t(w)])
          m.push_back(x[std::size_t(w)] - prev[std::size_t(w)]);
      return prev[u] + (m.empty() ? global : medianPoint(m));
    };
    auto flipsAroundS = [&](const std::vector<cv::Point2f>& y) {
      std::set<std::size_t> bad;
      for (int v : s)
        for (int t : incident_[std::size_t(v)])
          if (triValid(std::size_t(t)) && flippedIn(y, std::size_t(t))) bad.insert(std::size_t(t));
      return bad;
    };

    std::vector<cv::Point2f> y;
    bool feasible = false;
    for (int round = 0; round <= options_.grow_rounds && !feasible; ++round) {
      for (int attempt = 0; attempt < 2 && !feasible; ++attempt) {
        if (attempt == 1 && !have_prev) break;
        y = x;
        const cv::Point2f global = attempt == 1 ? globalMotion(true) : cv::Point2f(0, 0);
        for (int v : s) y[std::size_t(v)] = attempt == 0 ? p[std::size_t(v)] : prevShape(v, global);
        feasible = flipsAroundS(y).empty();
      }
      if (feasible) break;
      // Grow S by one ring.
      const std::vector<int> current = s;
      for (int v : current)
        for (int w : rings_[std::size_t(v)]) addToS(w);
    }
    if (!feasible && have_prev) {
      // Whole mesh: the previous frame translated by the median motion (a translation keeps
      // every orientation).
      const cv::Point2f shift = globalMotion(false);
      for (std::size_t w = 0; w < n; ++w) addToS(int(w));
      y = x;
      for (int v : s) y[std::size_t(v)] = prev_valid[std::size_t(v)] ? prev[std::size_t(v)] + shift : p[std::size_t(v)];
    }
    std::sort(s.begin(), s.end());

    // Incremental perturbation toward x, keeping areas above the safe threshold (area_margin x
    // the flip threshold, + 1e-3 px^2): float rounding, the next frame's start (carried from
    // this one) and a change of reference key frame then stay clear of the flip threshold.
    std::vector<int> guarded;  // incident triangles above their safe threshold before a move
    std::vector<double> safe(thr.size());
    for (std::size_t t = 0; t < thr.size(); ++t) safe[t] = double(options_.area_margin) * thr[t] + 1e-3;
    for (int it = 0; it < options_.perturb_iterations; ++it) {
      double max_move = 0;
      for (int v : s) {
        const auto u = std::size_t(v);
        const cv::Point2f d = x[u] - y[u];
        const double len = cv::norm(d);
        if (len < 1e-9) continue;
        double alpha = 1.0;
        guarded.clear();
        for (int t : incident_[u]) {
          if (!triValid(std::size_t(t))) continue;
          const auto [a, b] = othersCyclic(triangles_[std::size_t(t)], v);
          const cv::Point2f& p1 = y[std::size_t(a)];
          const cv::Point2f& p2 = y[std::size_t(b)];
          const double a0 = detail::area(y[u], p1, p2);
          const double slope = 0.5 * cross(d, p1 - p2);  // d area / d alpha
          const double margin = a0 - safe[std::size_t(t)];
          if (margin > 0) {
            guarded.push_back(t);
            if (slope < 0) alpha = std::min(alpha, margin / -slope);
          } else if (slope <= 0) {
            alpha = 0;  // already flipped: only moves that open it up
          }
        }
        if (alpha < 1.0) alpha *= 0.99;  // stay strictly inside
        // The positions are float: verify the rounded move, halving it where rounding crossed.
        cv::Point2f moved_to = y[u];
        bool ok = false;
        for (int tries = 0; alpha > 0 && tries < 30 && !ok; ++tries) {
          moved_to = y[u] + cv::Point2f(float(alpha * d.x), float(alpha * d.y));
          ok = true;
          for (int t : guarded) {
            const auto [a, b] = othersCyclic(triangles_[std::size_t(t)], v);
            if (detail::area(moved_to, y[std::size_t(a)], y[std::size_t(b)]) <= safe[std::size_t(t)]) ok = false;
          }
          if (!ok) alpha *= 0.5;
        }
        if (!ok || moved_to == y[u]) continue;
        y[u] = moved_to;
        max_move = std::max(max_move, alpha * len);
      }
      if (max_move < double(options_.perturb_tolerance)) break;
    }
    int moved = 0;
    for (int v : s)
      if (cv::norm(y[std::size_t(v)] - x[std::size_t(v)]) > 1e-6) ++moved;
    x.swap(y);
    return moved;
  }

 private:
  const std::vector<cv::Vec3i>& triangles_;
  const std::vector<std::vector<int>>& rings_;
  const std::vector<std::vector<int>>& incident_;
  const GlobalOptimizeOptions& options_;
};

}  // namespace

video::Trajectories globalOptimize(cl::Context& ctx, const video::Trajectories& tracked,
                                   const std::vector<cv::Vec3i>& triangles, const std::vector<int>& key_frames,
                                   const std::vector<TrajectoryCorrection>& corrections,
                                   const GlobalOptimizeOptions& options, GlobalOptimizeReport* report) {
  options.check();
  tracked.check();
  const int n = tracked.points, frames = tracked.frames;
  const std::size_t un = std::size_t(std::max(0, n));
  checkTriangles(triangles, n);
  std::vector<int> keys = key_frames;
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  for (int k : keys)
    RETEX_CHECK_INPUT(k >= 0 && k < frames, "key_frames", "key frame {} is outside the clip's {} frames", k, frames);

  GlobalOptimizeReport rep;
  auto idx = [frames](int i, int t) { return std::size_t(i) * std::size_t(frames) + std::size_t(t); };
  std::vector<char> fixed(std::size_t(n) * std::size_t(frames), 0);
  for (int k : keys)
    for (int i = 0; i < n; ++i)
      if (tracked.valid(i, k)) fixed[idx(i, k)] = 1;

  // 1. Corrections: set the sample, fix it, and (propagate_corrections) spread its offset
  //    linearly toward the point's neighbouring anchors (key frames: offset 0; other
  //    corrections: theirs), held constant beyond the last anchor of the span.
  video::Trajectories p = tracked;
  std::map<int, std::map<int, cv::Point2f>> per_point;  // point -> frame -> corrected position
  for (std::size_t c = 0; c < corrections.size(); ++c) {
    const TrajectoryCorrection& k = corrections[c];
    RETEX_CHECK_INPUT(k.point >= 0 && k.point < n, "corrections", "correction {}: point {} of {} points", c, k.point, n);
    RETEX_CHECK_INPUT(k.frame >= 0 && k.frame < frames, "corrections", "correction {}: frame {} of {} frames", c, k.frame,
                      frames);
    RETEX_CHECK_INPUT(tracked.valid(k.point, k.frame), "corrections",
                      "correction {}: point {} is not tracked in frame {} (its span is {}..{})", c, k.point, k.frame,
                      tracked.first[std::size_t(k.point)], tracked.last[std::size_t(k.point)]);
    RETEX_CHECK_INPUT(finite(k.pos), "corrections", "correction {}: position is not finite", c);
    RETEX_CHECK_INPUT(per_point[k.point].emplace(k.frame, k.pos).second, "corrections",
                      "correction {}: point {} in frame {} is corrected twice", c, k.point, k.frame);
  }
  rep.corrections = int(corrections.size());
  for (const auto& [i, fr] : per_point) {
    const int a = tracked.first[std::size_t(i)], b = tracked.last[std::size_t(i)];
    std::map<int, cv::Point2f> anchors;  // frame -> offset
    for (int k : keys)
      if (k >= a && k <= b) anchors[k] = cv::Point2f(0, 0);
    for (const auto& [f, pos] : fr) anchors[f] = pos - cv::Point2f(tracked.at(i, f));
    for (int t = a; t <= b; ++t) {
      cv::Point2f off(0, 0);
      const auto hit = fr.find(t);
      if (hit != fr.end()) {
        off = hit->second - cv::Point2f(tracked.at(i, t));
      } else if (options.propagate_corrections) {
        auto next = anchors.lower_bound(t);
        if (next == anchors.end()) {
          off = std::prev(next)->second;
        } else if (next == anchors.begin()) {
          off = next->second;
        } else {
          const auto prevA = std::prev(next);
          const float w = float(t - prevA->first) / float(next->first - prevA->first);
          off = prevA->second * (1 - w) + next->second * w;
        }
      }
      if (off.x != 0 || off.y != 0) {
        p.at(i, t) += cv::Vec2f(off.x, off.y);
        ++rep.corrected_samples;
      }
    }
    for (const auto& [f, pos] : fr) {
      p.at(i, f) = cv::Vec2f(pos.x, pos.y);  // exactly the hand position
      fixed[idx(i, f)] = 1;
    }
  }
  rep.flipped_tracked = detail::countFlips(p, triangles, keys, options.min_area_ratio);

  // 2. Bilateral smoothing -> P~.
  const video::Trajectories smooth = video::smoothTrajectories(ctx, p, options.smooth);

  // 3. Eq. 23 per point and interval between key frames: X = (lambda P + P~) / (1 + lambda),
  //    lambda = exp(-|P - P~|^2 / (2 sigma_i^2)), sigma_i^2 = the mean of |P - P~|^2 over the
  //    point's free samples in the interval (at least min_sigma^2). Fixed samples: X = P.
  video::Trajectories x = p;
  double lambda_sum = 0;
  std::size_t lambda_count = 0;
  const int segments = int(keys.size()) + 1;
  for (int i = 0; i < n; ++i) {
    const int a = tracked.first[std::size_t(i)], b = tracked.last[std::size_t(i)];
    if (a > b) continue;
    std::vector<double> sum(std::size_t(segments), 0.0);
    std::vector<int> count(std::size_t(segments), 0);
    auto segment = [&](int t) { return int(std::upper_bound(keys.begin(), keys.end(), t) - keys.begin()); };
    for (int t = a; t <= b; ++t) {
      if (fixed[idx(i, t)]) continue;
      const cv::Vec2f o = p.at(i, t) - smooth.at(i, t);
      sum[std::size_t(segment(t))] += double(o.dot(o));
      ++count[std::size_t(segment(t))];
    }
    for (int t = a; t <= b; ++t) {
      if (fixed[idx(i, t)]) continue;
      const int sgi = segment(t);
      const double sigma2 = std::max(sum[std::size_t(sgi)] / std::max(1, count[std::size_t(sgi)]),
                                     double(options.min_sigma) * options.min_sigma);
      const cv::Vec2f o = p.at(i, t) - smooth.at(i, t);
      const double lambda = std::exp(-double(o.dot(o)) / (2.0 * sigma2));
      x.at(i, t) = (float(lambda) * p.at(i, t) + smooth.at(i, t)) / float(1.0 + lambda);
      lambda_sum += lambda;
      ++lambda_count;
    }
  }
  rep.mean_lambda = lambda_count ? lambda_sum / double(lambda_count) : 0.0;
  rep.flipped_before = detail::countFlips(x, triangles, keys, options.min_area_ratio);

  // 4. No-flip constraint, frame by frame outward from the key frames (the previous frame of
  //    each is the one nearer its key frame, already final).
  const auto rings = detail::vertexRings(n, triangles);
  const auto incident = incidentTriangles(n, triangles);
  FrameFixer fixer(triangles, rings, incident, options);
  std::vector<std::pair<int, int>> order;  // (frame, previous frame or -1)
  if (keys.empty()) {
    for (int t = 0; t < frames; ++t) order.push_back({t, t - 1});
  } else {
    for (int t = keys.front() - 1; t >= 0; --t) order.push_back({t, t + 1});
    for (std::size_t k = 0; k < keys.size(); ++k) {
      order.push_back({keys[k], -1});
      const int end = k + 1 < keys.size() ? keys[k + 1] : frames;
      for (int t = keys[k] + 1; t < end; ++t) order.push_back({t, t - 1});
    }
  }
  if (rep.flipped_before > 0) {
    const detail::ReferenceAreas ref(x, triangles, keys);
    std::vector<cv::Point2f> xf(un), pf(un), prev(un);
    std::vector<char> valid(un), fixf(un), prev_valid(un);
    std::vector<double> thr(triangles.size());
    for (const auto& [t, tp] : order) {
      for (int i = 0; i < n; ++i) {
        const auto u = std::size_t(i);
        valid[u] = x.valid(i, t);
        fixf[u] = valid[u] && fixed[idx(i, t)];
        xf[u] = valid[u] ? cv::Point2f(x.at(i, t)) : cv::Point2f(0, 0);
        pf[u] = valid[u] ? cv::Point2f(p.at(i, t)) : cv::Point2f(0, 0);
      }
      for (std::size_t k = 0; k < triangles.size(); ++k)
        thr[k] = std::isfinite(ref.at(k, t)) ? double(options.min_area_ratio) * std::max(ref.at(k, t), 0.0) : 0.0;
      std::vector<cv::Point2f> prev_arg;
      if (tp >= 0) {
        for (int i = 0; i < n; ++i) {
          const auto u = std::size_t(i);
          prev_valid[u] = x.valid(i, tp);
          prev[u] = prev_valid[u] ? cv::Point2f(x.at(i, tp)) : cv::Point2f(0, 0);
        }
        prev_arg = prev;
      }
      const int moved = fixer.fix(xf, pf, valid, fixf, prev_arg, prev_valid, thr);
      if (moved > 0) {
        ++rep.perturbed_frames;
        rep.perturbed_samples += moved;
        for (int i = 0; i < n; ++i)
          if (valid[std::size_t(i)]) x.at(i, t) = cv::Vec2f(xf[std::size_t(i)].x, xf[std::size_t(i)].y);
      }
    }
  }
  rep.flipped_after = detail::countFlips(x, triangles, keys, options.min_area_ratio);

  double shift_sum = 0;
  std::size_t shift_count = 0;
  for (int i = 0; i < n; ++i)
    for (int t = std::max(0, tracked.first[std::size_t(i)]); t <= tracked.last[std::size_t(i)]; ++t) {
      const double d = cv::norm(x.at(i, t) - tracked.at(i, t));
      shift_sum += d;
      ++shift_count;
      rep.max_shift_px = std::max(rep.max_shift_px, d);
    }
  rep.mean_shift_px = shift_count ? shift_sum / double(shift_count) : 0.0;
  if (report) *report = rep;
  return x;
}

}  // namespace retex::retexture
