#include "solve/thin_plate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "core/error.h"

namespace retex::solve {

void ThinPlateOptions::check() const {
  RETEX_CHECK_ARG(max_points >= 4 && max_points <= 20000, "max_points", "max_points must be in [4, 20000], got {}",
                  max_points);
  RETEX_CHECK_ARG(std::isfinite(regularization) && regularization >= 0, "regularization",
                  "regularization must be finite and >= 0, got {}", regularization);
  RETEX_CHECK_ARG(std::isfinite(merge_distance) && merge_distance >= 0, "merge_distance",
                  "merge_distance must be finite and >= 0, got {}", merge_distance);
}

double thinPlateKernel(double r, int dims) {
  if (dims == 2) return r > 0 ? r * r * std::log(r) : 0.0;
  return r * r * r;
}

double ThinPlate::eval(const double* x) const {
  double v = affine_[0];
  for (int d = 0; d < dims_; ++d) v += affine_[std::size_t(d) + 1] * x[d];
  for (std::size_t i = 0; i < weights_.size(); ++i) {
    double r2 = 0;
    for (int d = 0; d < dims_; ++d) {
      const double t = x[d] - centres_[i * dims_ + d];
      r2 += t * t;
    }
    v += weights_[i] * thinPlateKernel(std::sqrt(r2), dims_);
  }
  return v;
}

void ThinPlate::evalMany(const double* points, std::size_t n, double* out) const {
  for (std::size_t i = 0; i < n; ++i) out[i] = eval(points + i * dims_);
}

ThinPlate fitThinPlate(const std::vector<double>& points, const std::vector<double>& values, int dims,
                       const ThinPlateOptions& o) {
  o.check();
  RETEX_CHECK_ARG(dims == 2 || dims == 3, "dims", "dims must be 2 or 3, got {}", dims);
  RETEX_CHECK_INPUT(points.size() == values.size() * std::size_t(dims), "points",
                    "{} coordinates for {} values in {}D", points.size(), values.size(), dims);
  RETEX_CHECK_INPUT(!values.empty(), "points", "no points to interpolate");
  for (double v : points) RETEX_CHECK_INPUT(std::isfinite(v), "points", "a point coordinate is not finite");
  for (double v : values) RETEX_CHECK_INPUT(std::isfinite(v), "points", "a value is not finite");
  // Merge coincident points (grid hash of the merge distance), averaging their values.
  std::vector<double> pts;
  std::vector<double> vals;
  {
    const double cell = std::max(o.merge_distance, 1e-300);
    std::map<std::vector<long long>, std::size_t> seen;
    std::vector<int> count;
    for (std::size_t i = 0; i < values.size(); ++i) {
      std::vector<long long> key(static_cast<std::size_t>(dims));
      for (int d = 0; d < dims; ++d) key[std::size_t(d)] = (long long)std::llround(points[i * dims + d] / cell);
      auto [it, fresh] = seen.emplace(key, vals.size());
      if (fresh) {
        for (int d = 0; d < dims; ++d) pts.push_back(points[i * dims + d]);
        vals.push_back(values[i]);
        count.push_back(1);
      } else {
        vals[it->second] += values[i];
        ++count[it->second];
      }
    }
    for (std::size_t i = 0; i < vals.size(); ++i) vals[i] /= count[i];
  }
  ThinPlate tp;
  tp.dims_ = dims;
  tp.affine_.assign(std::size_t(dims) + 1, 0.0);
  const auto [mn, mx] = std::minmax_element(vals.begin(), vals.end());
  if (*mx - *mn <= 1e-12 * std::max(1.0, std::abs(*mx))) {  // a constant
    tp.affine_[0] = *mn;
    return tp;
  }
  // Farthest-point subsample to max_points centres (deterministic: starts at the first point).
  std::size_t n = vals.size();
  if (int(n) > o.max_points) {
    std::vector<double> dist(n, std::numeric_limits<double>::max());
    std::vector<std::size_t> keep;
    std::size_t cur = 0;
    for (int k = 0; k < o.max_points; ++k) {
      keep.push_back(cur);
      std::size_t far = 0;
      double fd = -1;
      for (std::size_t i = 0; i < n; ++i) {
        double d2 = 0;
        for (int d = 0; d < dims; ++d) {
          const double t = pts[i * dims + d] - pts[cur * dims + d];
          d2 += t * t;
        }
        dist[i] = std::min(dist[i], d2);
        if (dist[i] > fd) {
          fd = dist[i];
          far = i;
        }
      }
      cur = far;
    }
    std::sort(keep.begin(), keep.end());
    std::vector<double> p2, v2;
    for (std::size_t i : keep) {
      for (int d = 0; d < dims; ++d) p2.push_back(pts[i * dims + d]);
      v2.push_back(vals[i]);
    }
    pts.swap(p2);
    vals.swap(v2);
    n = vals.size();
  }
  RETEX_CHECK_INPUT(int(n) >= dims + 1, "points", "{} distinct points are too few for a {}D thin-plate fit", n, dims);
  const int m = int(n) + dims + 1;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(m);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      double r2 = 0;
      for (int d = 0; d < dims; ++d) {
        const double t = pts[i * dims + d] - pts[j * dims + d];
        r2 += t * t;
      }
      A(long(i), long(j)) = thinPlateKernel(std::sqrt(r2), dims);
    }
    A(long(i), long(i)) += o.regularization;
    A(long(i), long(n)) = A(long(n), long(i)) = 1.0;
    for (int d = 0; d < dims; ++d) A(long(i), long(n) + 1 + d) = A(long(n) + 1 + d, long(i)) = pts[i * dims + d];
    b(long(i)) = vals[i];
  }
  {  // The affine part needs the points to span the space (not all on one line / plane).
    Eigen::MatrixXd P = A.block(0, long(n), long(n), dims + 1);
    for (int d = 1; d <= dims; ++d) P.col(d).array() -= P.col(d).mean();
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(P);
    qr.setThreshold(1e-9);
    RETEX_CHECK(qr.rank() == dims + 1, "the thin-plate points lie on one {}: the affine part is undetermined",
                dims == 2 ? "line" : "plane");
  }
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(A);
  const Eigen::VectorXd x = lu.solve(b);
  const double res = (A * x - b).norm(), scale = std::max(1.0, b.norm());
  RETEX_CHECK(x.allFinite() && res <= 1e-6 * scale,
              "the thin-plate system is singular (points on one {}; residual {})", dims == 2 ? "line" : "plane", res);
  tp.centres_ = pts;
  tp.weights_.assign(x.data(), x.data() + n);
  for (int d = 0; d <= dims; ++d) tp.affine_[std::size_t(d)] = x(long(n) + d);
  return tp;
}

}  // namespace retex::solve
