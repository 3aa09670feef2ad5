#include "pipelines/retexture/parameterize.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::retexture {

void ParameterizeOptions::check() const {
  RETEX_CHECK_ARG(max_slant_deg > 0 && max_slant_deg < 90, "max_slant_deg", "max_slant_deg must be in (0, 90), got {}",
                  max_slant_deg);
  RETEX_CHECK_ARG(flip_weight >= 1, "flip_weight", "flip_weight must be >= 1, got {}", flip_weight);
  RETEX_CHECK_ARG(max_iterations >= 1 && max_iterations <= 10000, "max_iterations",
                  "max_iterations must be 1..10000, got {}", max_iterations);
  RETEX_CHECK_ARG(tolerance >= 0 && tolerance < 1, "tolerance", "tolerance must be in [0, 1), got {}", tolerance);
  RETEX_CHECK_ARG(key_power > 0, "key_power", "key_power must be > 0, got {}", key_power);
  for (const auto& k : key_vectors)
    RETEX_CHECK_ARG(k.scale > 0 && std::isfinite(k.scale), "key_vectors", "key vector scale must be > 0, got {}",
                    k.scale);
}

namespace {

cv::Vec3f normalAt(const cv::Mat& normals, double x, double y) {
  const int ix = std::clamp(int(std::lround(x)), 0, normals.cols - 1);
  const int iy = std::clamp(int(std::lround(y)), 0, normals.rows - 1);
  return normals.at<cv::Vec3f>(iy, ix);
}

double keyScale(const std::vector<KeyVector>& keys, double power, cv::Point2d p) {
  if (keys.empty()) return 1.0;
  double num = 0, den = 0;
  for (const auto& k : keys) {
    const double d = cv::norm(p - k.position);
    if (d < 1e-9) return k.scale;
    const double w = std::pow(d, -power);
    num += w * k.scale;
    den += w;
  }
  return num / den;
}

}  // namespace

std::vector<double> edgeLengths(const RoiMesh& mesh, const cv::Mat& normals, const ParameterizeOptions& options) {
  options.check();
  RETEX_CHECK(normals.type() == CV_32FC3, "edgeLengths: normals must be CV_32FC3");
  const double min_nz = std::cos(options.max_slant_deg * CV_PI / 180.0);
  std::vector<double> lengths;
  lengths.reserve(mesh.edges.size());
  for (const auto& e : mesh.edges) {
    const cv::Point2d a = mesh.vertices[size_t(e[0])], b = mesh.vertices[size_t(e[1])];
    const double d = cv::norm(b - a);
    const cv::Point2d t = (b - a) / d;
    const int steps = std::max(1, int(std::ceil(d)));
    double l = 0;
    for (int s = 0; s < steps; ++s) {
      const cv::Point2d p = a + (b - a) * ((s + 0.5) / steps);  // midpoint rule
      const cv::Vec3f n = normalAt(normals, p.x, p.y);
      const double nz = std::max(min_nz, std::abs(double(n[2])));
      const double slope = (double(n[0]) * t.x + double(n[1]) * t.y) / nz;  // g·t = -(n·t)/n_z, sign irrelevant
      l += (d / steps) * std::sqrt(1.0 + slope * slope);
    }
    l *= keyScale(options.key_vectors, options.key_power, 0.5 * (a + b));
    lengths.push_back(l);
  }
  return lengths;
}

double StretchEnergy::value(const Eigen::VectorXd& x, Eigen::VectorXd* grad) const {
  if (grad) grad->setZero(x.size());
  double e = 0;
  for (size_t k = 0; k < edges.size(); ++k) {
    const int i = edges[k][0], j = edges[k][1];
    const double dx = x[2 * i] - x[2 * j], dy = x[2 * i + 1] - x[2 * j + 1];
    const double l2 = lengths[k] * lengths[k];
    const double r = dx * dx + dy * dy - l2;
    e += weights[k] * r * r / l2;
    if (grad) {
      const double c = 4.0 * weights[k] * r / l2;  // the residual to the first power
      (*grad)[2 * i] += c * dx;
      (*grad)[2 * i + 1] += c * dy;
      (*grad)[2 * j] -= c * dx;
      (*grad)[2 * j + 1] -= c * dy;
    }
  }
  return e;
}

namespace {

double texArea(const Eigen::VectorXd& x, const cv::Vec3i& t) {
  auto p = [&](int i) { return cv::Point2d(x[2 * i], x[2 * i + 1]); };
  return signedArea(p(t[0]), p(t[1]), p(t[2]));
}

}  // namespace

int flippedTriangles(const RoiMesh& mesh, const Eigen::VectorXd& x) {
  int n = 0;
  for (const auto& t : mesh.triangles)
    if (texArea(x, t) <= 0) ++n;
  return n;
}

std::vector<double> flipWeights(const RoiMesh& mesh, const Eigen::VectorXd& x, double flip_weight) {
  std::vector<double> w(mesh.edges.size(), 1.0);
  bool any = false;
  for (const auto& t : mesh.triangles)
    if (texArea(x, t) <= 0) any = true;
  if (!any) return w;
  // An edge (i, j) is next to a flipped triangle when both ends belong to one.
  std::vector<std::vector<int>> tri_of(mesh.vertices.size());
  for (size_t ti = 0; ti < mesh.triangles.size(); ++ti)
    if (texArea(x, mesh.triangles[ti]) <= 0)
      for (int k = 0; k < 3; ++k) tri_of[size_t(mesh.triangles[ti][k])].push_back(int(ti));
  for (size_t k = 0; k < mesh.edges.size(); ++k) {
    const auto& a = tri_of[size_t(mesh.edges[k][0])];
    const auto& b = tri_of[size_t(mesh.edges[k][1])];
    for (int t : a)
      if (std::find(b.begin(), b.end(), t) != b.end()) {
        w[k] = flip_weight;
        break;
      }
  }
  return w;
}

std::vector<cv::Point2d> alignRigid(const std::vector<cv::Point2d>& from, const std::vector<cv::Point2d>& to) {
  RETEX_CHECK(from.size() == to.size() && !from.empty(), "alignRigid: point sets differ in size");
  cv::Point2d cf(0, 0), ct(0, 0);
  for (size_t i = 0; i < from.size(); ++i) {
    cf += from[i];
    ct += to[i];
  }
  cf /= double(from.size());
  ct /= double(to.size());
  double sxx = 0, sxy = 0;  // sum of dot and cross products of the centred sets
  for (size_t i = 0; i < from.size(); ++i) {
    const cv::Point2d a = from[i] - cf, b = to[i] - ct;
    sxx += a.x * b.x + a.y * b.y;
    sxy += a.x * b.y - a.y * b.x;
  }
  const double angle = std::atan2(sxy, sxx), c = std::cos(angle), s = std::sin(angle);
  std::vector<cv::Point2d> out(from.size());
  for (size_t i = 0; i < from.size(); ++i) {
    const cv::Point2d a = from[i] - cf;
    out[i] = cv::Point2d(c * a.x - s * a.y, s * a.x + c * a.y) + ct;
  }
  return out;
}

std::vector<cv::Point2d> parameterize(const RoiMesh& mesh, const std::vector<double>& lengths,
                                      const ParameterizeOptions& options, ParameterizeReport* report) {
  options.check();
  RETEX_CHECK(lengths.size() == mesh.edges.size(), "parameterize: {} lengths for {} edges", lengths.size(),
              mesh.edges.size());
  const int n = int(mesh.vertices.size());
  Eigen::VectorXd x(2 * n);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = mesh.vertices[size_t(i)].x;
    x[2 * i + 1] = mesh.vertices[size_t(i)].y;
  }
  StretchEnergy energy{mesh.edges, lengths, {}};
  for (double l : lengths) RETEX_CHECK(l > 0 && std::isfinite(l), "parameterize: edge length {} is not positive", l);
  energy.weights = flipWeights(mesh, x, options.flip_weight);
  ParameterizeReport rep;
  Eigen::VectorXd grad;
  double e = energy.value(x, &grad);
  rep.initial_energy = e;
  double lambda = 1e-6;  // Levenberg-Marquardt damping, relative to the mean Hessian diagonal
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analyzed = false;
  for (int it = 0; it < options.max_iterations; ++it) {
    // Hessian with the r·I term clipped at r >= 0 (positive semi-definite).
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(mesh.edges.size() * 16 + size_t(2 * n));
    double diag_sum = 0;
    for (size_t k = 0; k < mesh.edges.size(); ++k) {
      const int i = mesh.edges[k][0], j = mesh.edges[k][1];
      const double dx = x[2 * i] - x[2 * j], dy = x[2 * i + 1] - x[2 * j + 1];
      const double l2 = lengths[k] * lengths[k];
      const double r = std::max(0.0, dx * dx + dy * dy - l2);
      const double c = 4.0 * energy.weights[k] / l2;
      const double h[2][2] = {{c * (r + 2 * dx * dx), c * 2 * dx * dy}, {c * 2 * dx * dy, c * (r + 2 * dy * dy)}};
      diag_sum += 2 * (h[0][0] + h[1][1]);
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) {
          trip.emplace_back(2 * i + a, 2 * i + b, h[a][b]);
          trip.emplace_back(2 * j + a, 2 * j + b, h[a][b]);
          trip.emplace_back(2 * i + a, 2 * j + b, -h[a][b]);
          trip.emplace_back(2 * j + a, 2 * i + b, -h[a][b]);
        }
    }
    const double diag_mean = std::max(1e-12, diag_sum / (2 * n));
    bool accepted = false;
    for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
      std::vector<Eigen::Triplet<double>> t2 = trip;
      for (int i = 0; i < 2 * n; ++i) t2.emplace_back(i, i, lambda * diag_mean);
      Eigen::SparseMatrix<double> H(2 * n, 2 * n);
      H.setFromTriplets(t2.begin(), t2.end());
      if (!analyzed) {
        solver.analyzePattern(H);
        analyzed = true;
      }
      solver.factorize(H);
      if (solver.info() != Eigen::Success) {
        lambda *= 10;
        continue;
      }
      const Eigen::VectorXd step = solver.solve(-grad);
      // Backtracking line search: sufficient decrease, no flipped triangle.
      double alpha = 1.0;
      const double slope = grad.dot(step);
      for (int ls = 0; ls < 20; ++ls, alpha *= 0.5) {
        const Eigen::VectorXd xn = x + alpha * step;
        if (flippedTriangles(mesh, xn) > 0) continue;
        const double en = energy.value(xn);
        if (en <= e + 1e-4 * alpha * slope) {
          const double decrease = (e - en) / std::max(e, 1e-300);
          x = xn;
          energy.weights = flipWeights(mesh, x, options.flip_weight);
          e = energy.value(x, &grad);
          accepted = true;
          lambda = std::max(1e-9, lambda * (alpha == 1.0 ? 0.3 : 1.0));
          rep.iterations = it + 1;
          if (decrease < options.tolerance) it = options.max_iterations;  // converged
          break;
        }
      }
      if (!accepted) lambda *= 10;
    }
    if (!accepted) break;  // no descent step exists at this damping: a (local) minimum
  }
  rep.energy = e;
  rep.flipped = flippedTriangles(mesh, x);
  double stretch = 0;
  for (size_t k = 0; k < mesh.edges.size(); ++k) {
    const int i = mesh.edges[k][0], j = mesh.edges[k][1];
    stretch += std::abs(std::hypot(x[2 * i] - x[2 * j], x[2 * i + 1] - x[2 * j + 1]) / lengths[k] - 1.0);
  }
  rep.mean_relative_stretch = stretch / double(std::max<size_t>(1, mesh.edges.size()));
  if (report) *report = rep;
  std::vector<cv::Point2d> uv(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) uv[size_t(i)] = {x[2 * i], x[2 * i + 1]};
  return alignRigid(uv, mesh.vertices);
}

cv::Mat textureSpacePreview(const RoiMesh& mesh, const std::vector<cv::Point2d>& uv, cv::Size size) {
  cv::Mat out(size, CV_32FC3, cv::Scalar(0, 0, 0));
  if (uv.empty()) return out;
  double x0 = uv[0].x, x1 = x0, y0 = uv[0].y, y1 = y0;
  for (const auto& p : uv) {
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  const double margin = 8;
  const double s = std::min((size.width - 2 * margin) / std::max(1e-9, x1 - x0),
                            (size.height - 2 * margin) / std::max(1e-9, y1 - y0));
  auto map = [&](const cv::Point2d& p) { return cv::Point2d(margin + (p.x - x0) * s, margin + (p.y - y0) * s); };
  for (const auto& e : mesh.edges)
    cv::line(out, map(uv[size_t(e[0])]), map(uv[size_t(e[1])]), cv::Scalar(1, 1, 1), 1, cv::LINE_AA);
  return out;
}

}  // namespace retex::retexture
