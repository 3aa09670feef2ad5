#pragma once
// Thin-plate radial-basis interpolation (Turk & O'Brien 1999, variational implicit
// surfaces; Owada et al. 2004 §4.2 / §4.3 use it for control maps and flow fields):
//   f(x) = sum_i w_i phi(|x - c_i|) + a_0 + a . x,
// phi(r) = r^2 log r in 2D, r^3 in 3D, fitted through scalar values at centres by one dense
// solve of [Phi + lambda I, P; P^T, 0] [w; a] = [f; 0] (Eigen, partial-pivot LU). Host code.
//
//   ThinPlateOptions o;
//   ThinPlate tp = fitThinPlate(points, values, 2, o);   // points: n x 2 (or x 3), row-major
//   double v = tp.eval({x, y});
#include <vector>

namespace retex::solve {

struct ThinPlateOptions {
  int max_points = 1500;     // centres kept (farthest-point subsample of larger inputs), 4..20000
  double regularization = 0; // lambda added to the kernel matrix diagonal (0 = exact interpolation), >= 0
  double merge_distance = 1e-9;  // points closer than this are one centre (their values averaged), >= 0
  void check() const;        // throws InvalidArgument naming the field
};

class ThinPlate {
 public:
  int dims() const { return dims_; }
  int centres() const { return int(weights_.size()); }
  // Value at x (dims() coordinates).
  double eval(const double* x) const;
  double eval(std::initializer_list<double> x) const { return eval(x.begin()); }
  // Values at n points (n x dims row-major), written to out[0..n).
  void evalMany(const double* points, std::size_t n, double* out) const;

 private:
  friend ThinPlate fitThinPlate(const std::vector<double>&, const std::vector<double>&, int, const ThinPlateOptions&);
  int dims_ = 0;
  std::vector<double> centres_;  // centres() x dims
  std::vector<double> weights_;  // one per centre
  std::vector<double> affine_;   // a_0, a_1..a_dims
};

// Fits the interpolant through values[i] at points[i * dims .. +dims). dims 2 or 3; needs
// at least dims + 1 distinct points not all on one line (2D) / plane (3D) when more than one
// distinct value is given (a constant fits anything). InvalidInput("points") for a size
// mismatch, non-finite input or fewer distinct points; Error when the system is singular.
ThinPlate fitThinPlate(const std::vector<double>& points, const std::vector<double>& values, int dims,
                       const ThinPlateOptions& options = {});

// The kernel phi(r) for `dims` (2: r^2 log r, 3: r^3).
double thinPlateKernel(double r, int dims);

}  // namespace retex::solve
