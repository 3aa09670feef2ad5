#pragma once
// Stage 5 (Guo et al. §3.3): Poisson refinement of the per-pixel texture coordinates.
//
// The normal n at a pixel gives the local metric of the surface, G = I + g gᵀ with
// g = -(n_x, n_y) / n_z (orthographic), and the unrotated (symmetric) Jacobian of the
// texture coordinates, J = G^{1/2} = I + n_xy n_xyᵀ / (|n_z| (1 + |n_z|)): the Textureshop
// offsets f_ux = ∂u/∂x = 1 + n_x² / (|n_z|(1+|n_z|)), f_uv = ∂u/∂y = ∂v/∂x = n_x n_y / (|n_z|(1+|n_z|)),
// f_vy = ∂v/∂y = 1 + n_y² / (|n_z|(1+|n_z|)). u and v are each the least-squares fit of
// their expected 4-neighbour differences (the offsets averaged over the two pixels), i.e.
// the Poisson equation Σ_{q ∈ N4(p) ∩ Ω} (x_p - x_q) = b_p, b_p = -Σ_q g_pq, with the mesh
// nodes' parameterized coordinates as Dirichlet values at their pixels. Ω is the ROI minus
// the 4-connected components that hold no mesh node (no constraint: left NaN).
// The two systems (u and v, same matrix) are solved by lib/solve's OpenCL multigrid when
// it is built in (RETEX_HAVE_SOLVE), otherwise by an Eigen sparse Cholesky factorization.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "pipelines/retexture/mesh.h"

namespace retex::retexture {

// (f_ux, f_uv, f_vy) per pixel (CV_32FC3); slant clamped to max_slant_deg.
cv::Mat textureOffsets(const cv::Mat& normals, double max_slant_deg = 80.0);

// One scalar Poisson problem on a masked domain (the same layout as solve::PoissonProblem).
struct ScalarPoisson {
  cv::Mat domain;  // CV_8UC1, nonzero inside
  cv::Mat fixed;   // CV_8UC1, nonzero = Dirichlet pixel
  cv::Mat rhs;     // CV_32FC1 b
  cv::Mat value;   // CV_32FC1 Dirichlet values at fixed pixels, initial guess elsewhere
};

struct UvProblem {
  ScalarPoisson u, v;  // share domain and fixed
  int constraints = 0;  // Dirichlet pixels (mesh nodes)
};

// The mesh's texture coordinates interpolated linearly over its triangles (CV_32FC2,
// NaN where no triangle covers a pixel centre).
cv::Mat interpolateMesh(const RoiMesh& mesh, const std::vector<cv::Point2d>& uv, cv::Size size);

// Builds both systems from the ROI, the offsets and the parameterized mesh.
UvProblem buildUvProblem(const cv::Mat& roi, const cv::Mat& offsets, const RoiMesh& mesh,
                         const std::vector<cv::Point2d>& uv);

struct PoissonSolveOptions {
  bool use_multigrid = true;   // lib/solve's OpenCL multigrid when built in; false (or not built): Eigen direct
  double tolerance = 1e-6;     // multigrid relative residual
  int max_cycles = 50;         // multigrid V-cycles
  void check() const;          // throws InvalidArgument naming the field
};

struct PoissonSolveReport {
  std::string solver;        // "multigrid" or "eigen-ldlt"
  int cycles = 0;            // multigrid cycles (u + v)
  double relative_residual = 0;  // worst of u and v: |b - A x| / |b| over the free pixels
  double seconds = 0;
};

// Relative residual of x on the free pixels: |b - A x| / |b_eff|, b_eff = b plus the values of
// Dirichlet neighbours (the right-hand side once the fixed pixels are eliminated).
double relativeResidual(const ScalarPoisson& problem, const cv::Mat& x);

// Eigen sparse direct solve (SimplicialLDLT) of one problem: CV_32FC1, NaN outside the domain.
cv::Mat solveScalarDirect(const ScalarPoisson& problem);

// Solves u and v: CV_32FC2 field, NaN outside the domain.
cv::Mat solveUv(cl::Context& ctx, const UvProblem& problem, const PoissonSolveOptions& options = {},
                PoissonSolveReport* report = nullptr);

}  // namespace retex::retexture
