// C++ twin of kernels/video/trajectory.cl: the plain statement of bilateral trajectory
// smoothing (see lib/video/trajectory.h), in double, one sample at a time.
#include <algorithm>
#include <cmath>
#include <limits>

#include "video/trajectory.h"

namespace retex::ref {

namespace {

using video::Trajectories;
using video::TrajectorySmoothOptions;

constexpr double kMinSigma2 = 1e-20;  // floor of sigma_r^2 (all offsets zero)

struct Motion {
  double bx = 0, by = 0;  // velocity, pixels per frame
  double cx = 0, cy = 0;  // acceleration / 2, pixels per frame^2
};

// Least squares d(u) = a + b u + c u^2 over the window [lo, hi] of frame t, weighted by the
// spatial Gaussian, with d_s = p_s - p_t and u = s - t; the degree drops to (samples - 1) on
// short windows.
Motion localMotion(const cv::Vec2f* row, int t, int lo, int hi, int degree, const double* spatial) {
  const int deg = std::min(degree, hi - lo);
  Motion m;
  if (deg <= 0) return m;
  double S[5] = {0, 0, 0, 0, 0}, Tx[3] = {0, 0, 0}, Ty[3] = {0, 0, 0};
  for (int s = lo; s <= hi; ++s) {
    const double u = s - t, dx = double(row[s][0]) - row[t][0], dy = double(row[s][1]) - row[t][1];
    const double w = spatial[s - t], wu = w * u, wu2 = wu * u;
    S[0] += w;
    S[1] += wu;
    S[2] += wu2;
    S[3] += wu2 * u;
    S[4] += wu2 * u * u;
    Tx[0] += w * dx;
    Tx[1] += wu * dx;
    Tx[2] += wu2 * dx;
    Ty[0] += w * dy;
    Ty[1] += wu * dy;
    Ty[2] += wu2 * dy;
  }
  if (deg == 1) {
    const double det = S[0] * S[2] - S[1] * S[1];
    m.bx = (S[0] * Tx[1] - S[1] * Tx[0]) / det;
    m.by = (S[0] * Ty[1] - S[1] * Ty[0]) / det;
    return m;
  }
  // [S0 S1 S2; S1 S2 S3; S2 S3 S4] (a, b, c) = (T0, T1, T2) by cofactors (symmetric matrix).
  const double c00 = S[2] * S[4] - S[3] * S[3], c01 = S[2] * S[3] - S[1] * S[4], c02 = S[1] * S[3] - S[2] * S[2];
  const double c11 = S[0] * S[4] - S[2] * S[2], c12 = S[1] * S[2] - S[0] * S[3], c22 = S[0] * S[2] - S[1] * S[1];
  const double det = S[0] * c00 + S[1] * c01 + S[2] * c02;
  m.bx = (c01 * Tx[0] + c11 * Tx[1] + c12 * Tx[2]) / det;
  m.by = (c01 * Ty[0] + c11 * Ty[1] + c12 * Ty[2]) / det;
  m.cx = (c02 * Tx[0] + c12 * Tx[1] + c22 * Tx[2]) / det;
  m.cy = (c02 * Ty[0] + c12 * Ty[1] + c22 * Ty[2]) / det;
  return m;
}

// Spatially weighted mean |h|^2 over the neighbours s != t of [lo, hi] from the motion m through
// p_t; +inf when the window has no neighbour.
double meanOffset2(const cv::Vec2f* row, int t, int lo, int hi, const Motion& m, const double* spatial) {
  double sum = 0, wsum = 0;
  for (int s = lo; s <= hi; ++s) {
    if (s == t) continue;
    const double u = s - t;
    const double hx = double(row[s][0]) - row[t][0] - (m.bx * u + m.cx * u * u);
    const double hy = double(row[s][1]) - row[t][1] - (m.by * u + m.cy * u * u);
    sum += spatial[s - t] * (hx * hx + hy * hy);
    wsum += spatial[s - t];
  }
  return wsum > 0 ? sum / wsum : std::numeric_limits<double>::infinity();
}

// one_sided: the fits of the whole window and of its halves [lo, t], [t, hi], blended by
// exp(-(r_k - r_min) / (tau r_min)) of their mean squared offsets r_k; `r` gets the blend's r.
Motion blendedMotion(const cv::Vec2f* row, int t, int lo, int hi, const TrajectorySmoothOptions& o,
                     const double* spatial, double& r) {
  const Motion mk[3] = {localMotion(row, t, lo, hi, o.degree, spatial), localMotion(row, t, lo, t, o.degree, spatial),
                        localMotion(row, t, t, hi, o.degree, spatial)};
  const double rk[3] = {meanOffset2(row, t, lo, hi, mk[0], spatial), meanOffset2(row, t, lo, t, mk[1], spatial),
                        meanOffset2(row, t, t, hi, mk[2], spatial)};
  const double r_min = std::min({rk[0], rk[1], rk[2]});
  Motion m;
  double asum = 0;
  r = 0;
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(rk[k])) continue;
    const double a = std::exp(-(rk[k] - r_min) / (double(o.blend_tau) * std::max(r_min, 1e-12)));
    asum += a;
    m.bx += a * mk[k].bx;
    m.by += a * mk[k].by;
    m.cx += a * mk[k].cx;
    m.cy += a * mk[k].cy;
    r += a * rk[k];
  }
  if (asum > 0) {
    m.bx /= asum, m.by /= asum, m.cx /= asum, m.cy /= asum;
    r /= asum;
  }
  return m;
}

// One pass over one trajectory row: src -> dst for frames [first, last].
void smoothRow(const cv::Vec2f* src, cv::Vec2f* dst, int first, int last, const TrajectorySmoothOptions& o,
               const std::vector<double>& spatial) {
  const int R = o.radius;
  std::vector<double> hx(std::size_t(2 * R + 1)), hy(hx.size()), r2(hx.size());  // offsets, by u + R
  for (int t = first; t <= last; ++t) {
    const int lo = std::max(first, t - R), hi = std::min(last, t + R);
    double r_blend = 0;
    const Motion m = o.one_sided ? blendedMotion(src, t, lo, hi, o, &spatial[std::size_t(R)], r_blend)
                                 : localMotion(src, t, lo, hi, o.degree, &spatial[std::size_t(R)]);
    // Offsets of the neighbours from the local motion through p_t, their spread (spatially
    // weighted mean |h|^2) and their smallest |h|^2.
    double sum_h2 = 0, sum_ws = 0, min_r2 = std::numeric_limits<double>::infinity();
    for (int s = lo; s <= hi; ++s) {
      if (s == t) continue;
      const double u = s - t;
      const std::size_t k = std::size_t(s - t + R);
      hx[k] = double(src[s][0]) - src[t][0] - (m.bx * u + m.cx * u * u);
      hy[k] = double(src[s][1]) - src[t][1] - (m.by * u + m.cy * u * u);
      r2[k] = hx[k] * hx[k] + hy[k] * hy[k];
      sum_h2 += spatial[k] * r2[k];
      sum_ws += spatial[k];
      min_r2 = std::min(min_r2, r2[k]);
    }
    double sigma_r = o.sigma_r ? double(*o.sigma_r) : 0.0;
    // Auto: range_scale x the offsets' per-axis standard deviation (Fleishman's choice).
    // (one_sided: of the blended fits' own windows, so that a step's far side does not count.)
    if (!o.sigma_r && sum_ws > 0) sigma_r = o.range_scale * std::sqrt(0.5 * (o.one_sided ? r_blend : sum_h2 / sum_ws));
    const double sigma2 = std::max(sigma_r * sigma_r, kMinSigma2);
    // Bilateral mean of the offsets. exp(-(|h|^2 - min|h|^2) / 2 sigma_r^2): the common factor
    // exp(-min|h|^2 / 2 sigma_r^2) cancels in the normalization and would only underflow.
    double wsum = 0, dx = 0, dy = 0;
    for (int s = lo; s <= hi; ++s) {
      if (s == t) continue;
      const std::size_t k = std::size_t(s - t + R);
      const double w = spatial[k] * std::exp(-(r2[k] - min_r2) / (2.0 * sigma2));
      wsum += w;
      dx += w * hx[k];
      dy += w * hy[k];
    }
    dst[t] = src[t];
    if (wsum > 0) dst[t] = cv::Vec2f(float(src[t][0] + dx / wsum), float(src[t][1] + dy / wsum));
  }
}

}  // namespace

Trajectories smoothTrajectories(const Trajectories& trajectories, const TrajectorySmoothOptions& options) {
  options.check();
  trajectories.check();
  const int R = options.radius;
  const double sigma_s = options.sigmaS();
  std::vector<double> spatial(std::size_t(2 * R + 1));
  for (int u = -R; u <= R; ++u) spatial[std::size_t(u + R)] = std::exp(-double(u) * u / (2.0 * sigma_s * sigma_s));
  Trajectories cur = trajectories, next = trajectories;
  const int F = trajectories.frames;
  for (int it = 0; it < options.iterations; ++it) {
    for (int i = 0; i < trajectories.points; ++i) {
      const int first = std::max(0, trajectories.first[std::size_t(i)]);
      const int last = std::min(F - 1, trajectories.last[std::size_t(i)]);
      if (first > last) continue;  // never valid (and no row at all when F == 0)
      smoothRow(cur.positions.data() + std::size_t(i) * F, next.positions.data() + std::size_t(i) * F, first, last,
                options, spatial);
    }
    std::swap(cur, next);
  }
  return cur;
}

}  // namespace retex::ref
