#pragma once
// Small helpers of the UV charting (uv_charts.cpp), shared with its tests and bench:
// 2x2 Jacobians of triangle maps and a texel-centre triangle rasterizer.
#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/core.hpp>

namespace retex::geom::uv_detail {

// Singular values (s1 >= s2 >= 0) and determinant of J = [u1 u2] [x1 x2]^-1, the linear map
// taking a triangle's edge vectors x1, x2 (2D isometric frame) to u1, u2.
struct Sv {
  double s1 = 0, s2 = 0, det = 0;
};

inline cv::Matx22d jacobian(const cv::Vec2d& x1, const cv::Vec2d& x2, const cv::Vec2d& u1, const cv::Vec2d& u2) {
  const double dx = x1[0] * x2[1] - x2[0] * x1[1];
  if (dx == 0) return cv::Matx22d(0, 0, 0, 0);
  const cv::Matx22d U(u1[0], u2[0], u1[1], u2[1]);
  const cv::Matx22d Xi(x2[1] / dx, -x2[0] / dx, -x1[1] / dx, x1[0] / dx);
  return U * Xi;
}

inline Sv jacobianSv(const cv::Vec2d& x1, const cv::Vec2d& x2, const cv::Vec2d& u1, const cv::Vec2d& u2) {
  const cv::Matx22d J = jacobian(x1, x2, u1, u2);
  const double a = J(0, 0), b = J(0, 1), c = J(1, 0), d = J(1, 1);
  const double E = (a + d) / 2, F = (a - d) / 2, G = (c + b) / 2, H = (c - b) / 2;
  const double Q = std::sqrt(E * E + H * H), R = std::sqrt(F * F + G * G);
  return {Q + R, std::abs(Q - R), a * d - b * c};
}

// J v for the map above.
inline cv::Vec2d applyJacobian(const cv::Vec2d& x1, const cv::Vec2d& x2, const cv::Vec2d& u1, const cv::Vec2d& u2,
                               const cv::Vec2d& v) {
  return jacobian(x1, x2, u1, u2) * v;
}

// Calls fn(x, y) for every texel of a W x H grid whose centre (x + 0.5, y + 0.5) lies
// inside the triangle t (either orientation) at least `inset` (in grid units) from each
// edge line; inset 0 includes centres on an edge. Zero-area triangles cover nothing.
template <class Fn>
void forEachTexel(const std::array<cv::Vec2d, 3>& t, int W, int H, double inset, Fn&& fn) {
  const double area2 = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[2][0] - t[0][0]) * (t[1][1] - t[0][1]);
  if (!(area2 != 0) || !std::isfinite(area2)) return;
  const double sgn = area2 > 0 ? 1.0 : -1.0;
  double nx[3], ny[3], c[3];
  for (int e = 0; e < 3; ++e) {
    const cv::Vec2d a = t[e], b = t[(e + 1) % 3];
    const double len = std::hypot(b[0] - a[0], b[1] - a[1]);
    // inside: sgn * cross(b - a, p - a) / len >= inset
    nx[e] = -sgn * (b[1] - a[1]) / len;
    ny[e] = sgn * (b[0] - a[0]) / len;
    c[e] = -(nx[e] * a[0] + ny[e] * a[1]) - inset;
  }
  const double x0 = std::min({t[0][0], t[1][0], t[2][0]}), x1 = std::max({t[0][0], t[1][0], t[2][0]});
  const double y0 = std::min({t[0][1], t[1][1], t[2][1]}), y1 = std::max({t[0][1], t[1][1], t[2][1]});
  const int xa = std::max(0, int(std::floor(x0 - 0.5))), xb = std::min(W - 1, int(std::ceil(x1 - 0.5)));
  const int ya = std::max(0, int(std::floor(y0 - 0.5))), yb = std::min(H - 1, int(std::ceil(y1 - 0.5)));
  for (int y = ya; y <= yb; ++y) {
    const double py = y + 0.5;
    for (int x = xa; x <= xb; ++x) {
      const double px = x + 0.5;
      if (nx[0] * px + ny[0] * py + c[0] >= 0 && nx[1] * px + ny[1] * py + c[1] >= 0 &&
          nx[2] * px + ny[2] * py + c[2] >= 0)
        fn(x, y);
    }
  }
}

}  // namespace retex::geom::uv_detail
