#pragma once
// Geometric multigrid for the masked 5-point Poisson problem (Guo et al. §3.3 Poisson
// refinement, and any gradient-domain solve): OpenCL cycles in float32 inside a
// mixed-precision residual/correction loop, its C++ twin, an Eigen direct solve and the
// residual used by tests and benchmarks.
//
// The problem. For every unknown pixel p (in the domain, not fixed):
//   sum over 4-neighbours q of p that are in the domain of (x_p - x_q) = b_p
// (5-point graph Laplacian restricted to the domain: Neumann at the domain boundary;
// domains may be non-rectangular, have holes, several components, touch the image border).
// Fixed pixels are Dirichlet: they keep value(p). Pixels outside the domain are NaN in x.
//
// Singular components. A 4-connected component of the domain without any fixed pixel
// (pure Neumann, defined up to a constant) gets its first pixel in raster order pinned:
// it becomes a Dirichlet pixel keeping value(p) (its initial guess, 0 when value is empty).
// solvePoisson, ref::solvePoisson, solvePoissonDirect and relativeResidual all apply this
// same rule, so they solve and measure the same system. When the component's right-hand
// side sums to zero (a compatible Neumann problem) the result is the exact solution with
// that pixel's value fixing the constant; otherwise every equation but the pinned one holds.
//
// The algorithm (docs/kernels.md, solve/): cell-centred coarsening by 2x2 (a coarse cell is
// an unknown if any child is), coarse operators by finite-volume rediscretization of the fine
// masked operator (edge weights = half the sum of the fine edge weights crossing the coarse
// face; Dirichlet couplings summed the same way), red-black Gauss-Seidel smoothing, full
// weighting restriction (the transpose of the prolongation), bilinear prolongation
// renormalized over the unknown coarse cells, a sparse Cholesky (Eigen SimplicialLDLT) solve
// of the coarsest level, V- or F-cycles. With mixed_precision the iterate x is kept as a
// float-float pair (about 48 significant bits) and the residual b - A x is evaluated in that
// precision each cycle; the cycle then solves A e = r in float32 and x += e.
#include <vector>

#include <opencv2/core.hpp>

#include "cl/buffer.h"
#include "cl/context.h"

namespace retex::solve {

struct PoissonProblem {
  cv::Mat domain;  // CV_8UC1, nonzero = inside the domain
  cv::Mat fixed;   // CV_8UC1 or empty; nonzero = Dirichlet pixel (must be inside the domain)
  cv::Mat rhs;     // CV_32FC1 b, or empty = 0
  cv::Mat value;   // CV_32FC1: Dirichlet values at fixed pixels, initial guess elsewhere; empty = 0
  void check() const;  // InvalidArgument naming the field: sizes, types, empty domain, fixed outside domain
  cv::Size size() const { return domain.size(); }
};

struct MultigridOptions {
  enum class Cycle { V, F };
  Cycle cycle = Cycle::V;               // V: one coarse correction per level; F: an F- then a V-cycle below
  int pre_smooth = 2, post_smooth = 2;  // red-black Gauss-Seidel sweeps before / after the coarse correction (0..20)
  int max_cycles = 50;                  // upper bound on cycles (1..1000)
  // Stop when ||b - A x||_2 / ||b - A x0||_2 <= tolerance; the 2-norm runs over the unknown
  // pixels (domain minus fixed minus pinned), x0 = the initial guess `value`. 0 < tolerance < 1.
  double tolerance = 1e-6;
  bool mixed_precision = true;  // float32 cycles inside a float-float (kernel) / double (twin) residual loop
  // Krylov acceleration: the cycle preconditions a flexible conjugate-gradient iteration (one
  // cycle per iteration). Stabilizes the cycle where the coarse operators represent isolated
  // Dirichlet points poorly (docs/kernels.md); off = the plain stationary cycle.
  bool krylov = true;
  // With krylov: the float-float (twin: double) residual b - A x is evaluated on every this many
  // cycles, on the last allowed cycle and whenever the recursive residual reaches the tolerance
  // (so the reported residual is always a true one); the cycles between update r -= alpha A p in
  // float32 (A p is the CG step's q). 1 = the true residual every cycle. 1..1000.
  int true_residual_every = 4;
  int coarsest_cells = 4096;
  // One pass per red-black sweep (local-memory tile with a 2-cell halo) instead of two
  // half-sweep passes: half the traffic, but on PoCL CPU devices work-group barriers make it
  // several times slower, so it is off by default (results are identical either way).
  bool fused_sweeps = false;
  bool double_output = false;   // x comes back CV_64FC1 (the full-precision iterate) instead of CV_32FC1    // coarsen while a level has more cells than this (>= 1); the last level is solved directly
  void check() const;
};

struct MultigridReport {
  int cycles = 0;                  // cycles run
  double relative_residual = 0;    // ||b - A x|| / ||b - A x0|| after the last cycle (1 before any)
  std::vector<double> history;     // relative residual after each cycle
  int levels = 0;                  // grid levels including the finest
  double seconds = 0;              // wall time of the whole call (level masks, transfers, cycles)
  double bytes_moved = 0;          // modelled device memory traffic of all cycles (see docs/kernels.md), for GB/s
  double setup_seconds = 0;        // part of `seconds` spent building the level masks and the coarsest factorization
  int unknowns = 0;                // unknown pixels of the finest level (after pinning)
  int pinned = 0;                  // pixels pinned for singular components
};

// Solves on ctx's device. `x` becomes CV_32FC1 (CV_64FC1 with double_output) of the problem's size: the solution on the
// domain (fixed pixels keep value), NaN outside. Throws InvalidArgument on bad input.
// `pool` (optional): the solve takes its device buffers from it and gives them back at the end,
// so repeated solves of one size (u and v, frames) skip the allocation and first-touch page
// faults (~50 bytes per pixel); the result is the same with or without it.
MultigridReport solvePoisson(cl::Context& ctx, const PoissonProblem& problem, cv::Mat& x,
                             const MultigridOptions& options = {}, cl::BufferPool* pool = nullptr);

namespace ref {
// C++ twin: the same levels, smoother, transfers, coarse solve and cycles, on the host
// (the outer residual/correction loop in double).
MultigridReport solvePoisson(const PoissonProblem& problem, cv::Mat& x, const MultigridOptions& options = {});
}  // namespace ref

// Reference direct solve (Eigen SimplicialLDLT on the unknowns, in double), CV_32FC1 with NaN
// outside the domain. For tests and benchmarks (memory grows like n log n).
cv::Mat solvePoissonDirect(const PoissonProblem& problem);
// Reference iterative solve for benchmarks: Eigen ConjugateGradient with an IncompleteCholesky
// preconditioner, in double, from x0 = value, to ||b - A x|| / ||b|| <= tolerance (Eigen's
// criterion; with x0 = 0 at the free pixels this is the same ratio as MultigridOptions').
struct EigenCGReport {
  int iterations = 0;
  double error = 0;                                               // Eigen's final relative residual
  double assemble_seconds = 0, setup_seconds = 0, solve_seconds = 0;  // matrix, preconditioner, iterations
};
cv::Mat solvePoissonEigenCG(const PoissonProblem& problem, double tolerance, EigenCGReport* report = nullptr);
// ||b - A x||_2 / ||b - A x0||_2 over the unknown pixels, in double (0 when x is exact,
// +inf when only the initial residual is 0). x and x0 are CV_32FC1 or CV_64FC1 (x0 empty = 0).
double relativeResidual(const PoissonProblem& problem, const cv::Mat& x, const cv::Mat& x0);

}  // namespace retex::solve
