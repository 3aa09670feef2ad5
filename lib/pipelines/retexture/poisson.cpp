#include "pipelines/retexture/poisson.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#ifdef RETEX_HAVE_SOLVE
#include "solve/multigrid.h"
#endif

namespace retex::retexture {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
const int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
}  // namespace

void PoissonSolveOptions::check() const {
  RETEX_CHECK_ARG(tolerance > 0 && tolerance < 1, "tolerance", "tolerance must be in (0, 1), got {}", tolerance);
  RETEX_CHECK_ARG(max_cycles >= 1 && max_cycles <= 1000, "max_cycles", "max_cycles must be 1..1000, got {}",
                  max_cycles);
}

cv::Mat textureOffsets(const cv::Mat& normals, double max_slant_deg) {
  RETEX_CHECK(normals.type() == CV_32FC3, "textureOffsets: normals must be CV_32FC3");
  const double min_nz = std::cos(max_slant_deg * CV_PI / 180.0);
  cv::Mat out(normals.size(), CV_32FC3);
  for (int y = 0; y < normals.rows; ++y)
    for (int x = 0; x < normals.cols; ++x) {
      const cv::Vec3f n = normals.at<cv::Vec3f>(y, x);
      double nx = n[0], ny = n[1], nz = std::abs(double(n[2]));
      if (nz < min_nz) {  // clamp the slant, keep the tilt direction
        const double t = std::hypot(nx, ny), s = std::sqrt(1 - min_nz * min_nz);
        nx = t > 0 ? nx / t * s : 0;
        ny = t > 0 ? ny / t * s : 0;
        nz = min_nz;
      }
      const double k = 1.0 / (nz * (1.0 + nz));
      out.at<cv::Vec3f>(y, x) = cv::Vec3f(float(1 + nx * nx * k), float(nx * ny * k), float(1 + ny * ny * k));
    }
  return out;
}

cv::Mat interpolateMesh(const RoiMesh& mesh, const std::vector<cv::Point2d>& uv, cv::Size size) {
  cv::Mat out(size, CV_32FC2, cv::Scalar(kNaN, kNaN));
  for (const auto& t : mesh.triangles) {
    const cv::Point2d a = mesh.vertices[size_t(t[0])], b = mesh.vertices[size_t(t[1])], c = mesh.vertices[size_t(t[2])];
    const double area = signedArea(a, b, c);
    const int x0 = std::max(0, int(std::ceil(std::min({a.x, b.x, c.x}))));
    const int x1 = std::min(size.width - 1, int(std::floor(std::max({a.x, b.x, c.x}))));
    const int y0 = std::max(0, int(std::ceil(std::min({a.y, b.y, c.y}))));
    const int y1 = std::min(size.height - 1, int(std::floor(std::max({a.y, b.y, c.y}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const cv::Point2d p(x, y);
        const double wa = signedArea(p, b, c) / area, wb = signedArea(a, p, c) / area, wc = 1 - wa - wb;
        if (wa < -1e-9 || wb < -1e-9 || wc < -1e-9) continue;
        const cv::Point2d q = wa * uv[size_t(t[0])] + wb * uv[size_t(t[1])] + wc * uv[size_t(t[2])];
        out.at<cv::Vec2f>(y, x) = cv::Vec2f(float(q.x), float(q.y));
      }
  }
  return out;
}

UvProblem buildUvProblem(const cv::Mat& roi, const cv::Mat& offsets, const RoiMesh& mesh,
                         const std::vector<cv::Point2d>& uv) {
  RETEX_CHECK(roi.type() == CV_8UC1 && offsets.type() == CV_32FC3 && offsets.size() == roi.size(),
              "buildUvProblem: roi CV_8UC1 and offsets CV_32FC3 of one size required");
  RETEX_CHECK(uv.size() == mesh.vertices.size(), "buildUvProblem: {} uvs for {} vertices", uv.size(),
              mesh.vertices.size());
  const cv::Size size = roi.size();
  UvProblem p;
  cv::Mat fixed(size, CV_8UC1, cv::Scalar(0));
  cv::Mat value_u(size, CV_32FC1), value_v(size, CV_32FC1);
  // Initial guess: the mesh interpolation where a triangle covers the pixel, else (x, y).
  const cv::Mat interp = interpolateMesh(mesh, uv, size);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const cv::Vec2f q = interp.at<cv::Vec2f>(y, x);
      const bool ok = std::isfinite(q[0]);
      value_u.at<float>(y, x) = ok ? q[0] : float(x);
      value_v.at<float>(y, x) = ok ? q[1] : float(y);
    }
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const cv::Point2d v = mesh.vertices[i];
    if (v.x != std::round(v.x) || v.y != std::round(v.y)) continue;  // CGAL-made intersection points
    const int x = int(v.x), y = int(v.y);
    if (x < 0 || y < 0 || x >= size.width || y >= size.height || !roi.at<unsigned char>(y, x)) continue;
    fixed.at<unsigned char>(y, x) = 255;
    value_u.at<float>(y, x) = float(uv[i].x);
    value_v.at<float>(y, x) = float(uv[i].y);
  }
  // Domain: ROI components (4-connected, as the Laplacian) that hold a constraint.
  cv::Mat labels;
  const int count = cv::connectedComponents(roi, labels, 4, CV_32S);
  std::vector<char> constrained(size_t(count), 0);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      if (fixed.at<unsigned char>(y, x)) constrained[size_t(labels.at<int>(y, x))] = 1;
  cv::Mat domain(size, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      if (roi.at<unsigned char>(y, x) && constrained[size_t(labels.at<int>(y, x))]) domain.at<unsigned char>(y, x) = 255;
  cv::Mat rhs_u(size, CV_32FC1, cv::Scalar(0)), rhs_v(size, CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      if (!domain.at<unsigned char>(y, x)) continue;
      const cv::Vec3f fp = offsets.at<cv::Vec3f>(y, x);
      double bu = 0, bv = 0;
      for (int k = 0; k < 4; ++k) {
        const int qx = x + kDx[k], qy = y + kDy[k];
        if (qx < 0 || qy < 0 || qx >= size.width || qy >= size.height || !domain.at<unsigned char>(qy, qx)) continue;
        const cv::Vec3f f = 0.5f * (fp + offsets.at<cv::Vec3f>(qy, qx));
        // Expected u_q - u_p and v_q - v_p for the step (dx, dy): J (dx, dy).
        const double gu = f[0] * kDx[k] + f[1] * kDy[k], gv = f[1] * kDx[k] + f[2] * kDy[k];
        bu -= gu;
        bv -= gv;
      }
      rhs_u.at<float>(y, x) = float(bu);
      rhs_v.at<float>(y, x) = float(bv);
    }
  p.constraints = cv::countNonZero(fixed & domain);
  p.u = {domain, fixed, rhs_u, value_u};
  p.v = {domain, fixed, rhs_v, value_v};
  return p;
}

double relativeResidual(const ScalarPoisson& problem, const cv::Mat& x) {
  // |b - A x| over the free pixels, relative to the right-hand side the free unknowns see:
  // b plus the Dirichlet neighbours' values (the system with the fixed pixels eliminated).
  double rr = 0, bb = 0;
  const cv::Size size = problem.domain.size();
  for (int y = 0; y < size.height; ++y)
    for (int c = 0; c < size.width; ++c) {
      if (!problem.domain.at<unsigned char>(y, c) || problem.fixed.at<unsigned char>(y, c)) continue;
      double ax = 0, b = problem.rhs.at<float>(y, c);
      const double xp = x.at<float>(y, c);
      for (int k = 0; k < 4; ++k) {
        const int qx = c + kDx[k], qy = y + kDy[k];
        if (qx < 0 || qy < 0 || qx >= size.width || qy >= size.height || !problem.domain.at<unsigned char>(qy, qx))
          continue;
        ax += xp - x.at<float>(qy, qx);
        if (problem.fixed.at<unsigned char>(qy, qx)) b += problem.value.at<float>(qy, qx);
      }
      const double r = problem.rhs.at<float>(y, c) - ax;
      rr += r * r;
      bb += b * b;
    }
  return std::sqrt(rr / std::max(bb, 1e-300));
}

namespace {

// Eigen SimplicialLDLT of the shared matrix, one solve per problem (all with the same domain and fixed pixels).
std::vector<cv::Mat> solveDirect(const std::vector<const ScalarPoisson*>& problems) {
  const ScalarPoisson& first = *problems.front();
  const cv::Size size = first.domain.size();
  cv::Mat index(size, CV_32SC1, cv::Scalar(-1));
  int n = 0;
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      if (first.domain.at<unsigned char>(y, x) && !first.fixed.at<unsigned char>(y, x)) index.at<int>(y, x) = n++;
  std::vector<cv::Mat> out;
  for (const ScalarPoisson* p : problems) {
    cv::Mat o(size, CV_32FC1, cv::Scalar(kNaN));
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x)
        if (p->domain.at<unsigned char>(y, x) && p->fixed.at<unsigned char>(y, x)) o.at<float>(y, x) = p->value.at<float>(y, x);
    out.push_back(o);
  }
  if (n == 0) return out;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(size_t(n) * 5);
  Eigen::MatrixXd b(n, long(problems.size()));
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const int i = index.at<int>(y, x);
      if (i < 0) continue;
      double diag = 0;
      for (size_t k = 0; k < problems.size(); ++k) b(i, long(k)) = problems[k]->rhs.at<float>(y, x);
      for (int d = 0; d < 4; ++d) {
        const int qx = x + kDx[d], qy = y + kDy[d];
        if (qx < 0 || qy < 0 || qx >= size.width || qy >= size.height || !first.domain.at<unsigned char>(qy, qx))
          continue;
        diag += 1;
        const int j = index.at<int>(qy, qx);
        if (j >= 0)
          trip.emplace_back(i, j, -1.0);
        else  // a Dirichlet neighbour moves to the right-hand side
          for (size_t k = 0; k < problems.size(); ++k) b(i, long(k)) += problems[k]->value.at<float>(qy, qx);
      }
      trip.emplace_back(i, i, diag);
    }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  RETEX_CHECK(solver.info() == Eigen::Success, "Poisson direct solve: factorization failed ({} unknowns)", n);
  const Eigen::MatrixXd sol = solver.solve(b);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const int i = index.at<int>(y, x);
      if (i >= 0)
        for (size_t k = 0; k < problems.size(); ++k) out[k].at<float>(y, x) = float(sol(i, long(k)));
    }
  return out;
}

}  // namespace

cv::Mat solveScalarDirect(const ScalarPoisson& problem) { return solveDirect({&problem}).front(); }

cv::Mat solveUv(cl::Context& ctx, const UvProblem& problem, const PoissonSolveOptions& options,
                PoissonSolveReport* report) {
  options.check();
  const auto start = std::chrono::steady_clock::now();
  PoissonSolveReport rep;
  cv::Mat u, v;
#ifdef RETEX_HAVE_SOLVE
  if (options.use_multigrid) {
    solve::MultigridOptions mo;
    mo.tolerance = options.tolerance;
    mo.max_cycles = options.max_cycles;
    cl::BufferPool pool;  // the v solve reuses the u solve's device buffers (same domain size)
    auto run = [&](const ScalarPoisson& sp, cv::Mat& x) {
      solve::PoissonProblem pp;
      pp.domain = sp.domain;
      pp.fixed = sp.fixed;
      pp.rhs = sp.rhs;
      pp.value = sp.value;
      x = sp.value.clone();
      const solve::MultigridReport r = solve::solvePoisson(ctx, pp, x, mo, &pool);
      rep.cycles += r.cycles;
    };
    run(problem.u, u);
    run(problem.v, v);
    rep.solver = "multigrid";
  } else
#endif
  {
    (void)ctx;
    const std::vector<cv::Mat> uv = solveDirect({&problem.u, &problem.v});  // one factorization for both
    u = uv[0];
    v = uv[1];
    rep.solver = "eigen-ldlt";
  }
  rep.relative_residual = std::max(relativeResidual(problem.u, u), relativeResidual(problem.v, v));
  cv::Mat out;
  cv::merge(std::vector<cv::Mat>{u, v}, out);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x)
      if (!problem.u.domain.at<unsigned char>(y, x)) out.at<cv::Vec2f>(y, x) = cv::Vec2f(kNaN, kNaN);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (report) *report = rep;
  return out;
}

}  // namespace retex::retexture
