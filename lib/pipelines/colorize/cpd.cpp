#include "pipelines/colorize/cpd.h"

#include <cmath>

#include <Eigen/Dense>

#include "cl/buffer.h"
#include "core/error.h"

namespace retex::colorize {

void CpdOptions::check() const {
  RETEX_CHECK_ARG(w >= 0 && w < 1, "w", "w must be in [0, 1), got {}", w);
  RETEX_CHECK_ARG(beta > 0 && std::isfinite(beta), "beta", "beta must be > 0, got {}", beta);
  RETEX_CHECK_ARG(lambda > 0 && std::isfinite(lambda), "lambda", "lambda must be > 0, got {}", lambda);
  RETEX_CHECK_ARG(max_iterations >= 1 && max_iterations <= 1000, "max_iterations", "max_iterations must be in [1, 1000], got {}",
                  max_iterations);
  RETEX_CHECK_ARG(tolerance >= 0 && std::isfinite(tolerance), "tolerance", "tolerance must be >= 0, got {}", tolerance);
}

CpdEStep cpdEStep(cl::Context& ctx, const std::vector<cv::Vec2f>& x, const std::vector<cv::Vec2f>& y, float sigma2, float c) {
  const int n = int(x.size()), m = int(y.size());
  RETEX_CHECK_INPUT(n > 0 && m > 0, "samples", "CPD needs points on both sides");
  cl::Buffer dx(ctx, sizeof(float) * 2 * size_t(n)), dy(ctx, sizeof(float) * 2 * size_t(m));
  dx.write(x.data(), dx.bytes());
  dy.write(y.data(), dy.bytes());
  cl::Buffer den(ctx, sizeof(float) * size_t(n)), pt1(ctx, sizeof(float) * size_t(n));
  cl::Buffer p1(ctx, sizeof(float) * size_t(m)), px(ctx, sizeof(float) * 2 * size_t(m));
  const float inv = 1.0f / (2.0f * sigma2);
  auto k1 = ctx.kernel("colorize/cpd", "cpd_denominators");
  ctx.run(k1, {size_t(n), 1}, dx, n, dy, m, inv, c, den, pt1);
  auto k2 = ctx.kernel("colorize/cpd", "cpd_posteriors");
  ctx.run(k2, {size_t(m), 1}, dx, n, dy, m, inv, den, p1, px);
  CpdEStep out;
  out.pt1.resize(size_t(n));
  out.p1.resize(size_t(m));
  out.px.resize(size_t(m));
  pt1.read(out.pt1.data(), pt1.bytes());
  p1.read(out.p1.data(), p1.bytes());
  px.read(out.px.data(), px.bytes());
  return out;
}

CpdResult cpdNonRigid(cl::Context& ctx, const std::vector<cv::Vec2f>& x_in, const std::vector<cv::Vec2f>& y_in,
                      const CpdOptions& o) {
  o.check();
  const int n = int(x_in.size()), m = int(y_in.size());
  RETEX_CHECK_INPUT(n > 0 && m > 0, "samples", "CPD needs points on both sides");
  // Normalize by x's centroid and RMS radius.
  cv::Vec2d c0(0, 0);
  for (const auto& p : x_in) c0 += cv::Vec2d(p[0], p[1]);
  c0 /= n;
  double r = 0;
  for (const auto& p : x_in) r += cv::norm(cv::Vec2d(p[0], p[1]) - c0, cv::NORM_L2SQR);
  r = std::sqrt(std::max(r / n, 1e-12));
  auto norm = [&](const std::vector<cv::Vec2f>& v) {
    Eigen::MatrixXd out(int(v.size()), 2);
    for (size_t i = 0; i < v.size(); ++i) out(int(i), 0) = (v[i][0] - c0[0]) / r, out(int(i), 1) = (v[i][1] - c0[1]) / r;
    return out;
  };
  const Eigen::MatrixXd X = norm(x_in), Y = norm(y_in);
  Eigen::MatrixXd G(m, m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) G(i, j) = std::exp(-(Y.row(i) - Y.row(j)).squaredNorm() / (2 * o.beta * o.beta));
  double sigma2 = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) sigma2 += (X.row(i) - Y.row(j)).squaredNorm();
  sigma2 /= double(2 * n) * m;
  Eigen::MatrixXd T = Y, W = Eigen::MatrixXd::Zero(m, 2);
  std::vector<cv::Vec2f> xf(static_cast<size_t>(n)), tf(static_cast<size_t>(m));
  for (int i = 0; i < n; ++i) xf[size_t(i)] = cv::Vec2f(float(X(i, 0)), float(X(i, 1)));
  CpdResult res;
  for (int it = 0; it < o.max_iterations; ++it) {
    res.iterations = it + 1;
    for (int j = 0; j < m; ++j) tf[size_t(j)] = cv::Vec2f(float(T(j, 0)), float(T(j, 1)));
    const double cval = 2 * CV_PI * sigma2 * o.w / (1 - o.w) * double(m) / n;
    const CpdEStep e = cpdEStep(ctx, xf, tf, float(sigma2), float(cval));
    Eigen::VectorXd P1(m);
    Eigen::MatrixXd PX(m, 2);
    double Np = 0;
    for (int j = 0; j < m; ++j) {
      P1(j) = e.p1[size_t(j)];
      PX(j, 0) = e.px[size_t(j)][0], PX(j, 1) = e.px[size_t(j)][1];
      Np += P1(j);
    }
    if (Np < 1e-9) break;
    Eigen::MatrixXd A = P1.asDiagonal() * G;
    A.diagonal().array() += o.lambda * sigma2;
    W = A.partialPivLu().solve(PX - P1.asDiagonal() * Y);
    T = Y + G * W;
    double xx = 0;
    for (int i = 0; i < n; ++i) xx += double(e.pt1[size_t(i)]) * X.row(i).squaredNorm();
    const double tr = (PX.array() * T.array()).sum();
    const double tt = (P1.array() * T.rowwise().squaredNorm().array()).sum();
    const double s_new = std::max((xx - 2 * tr + tt) / (Np * 2), 1e-8);
    const double change = std::abs(s_new - sigma2) / sigma2;
    sigma2 = s_new;
    if (change < o.tolerance) break;
  }
  res.sigma2 = sigma2 * r * r;
  res.moved.resize(size_t(m));
  for (int j = 0; j < m; ++j) res.moved[size_t(j)] = cv::Vec2f(float(T(j, 0) * r + c0[0]), float(T(j, 1) * r + c0[1]));
  return res;
}

}  // namespace retex::colorize
