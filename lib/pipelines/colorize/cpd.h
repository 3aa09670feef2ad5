#pragma once
// Non-rigid Coherent Point Drift (Myronenko & Song 2010, Fig. 4), 2-D: moves the render's
// samples Y (M points, the GMM centroids) onto the photo's samples X (N points). The O(MN)
// E-step runs as an OpenCL kernel (kernels/colorize/cpd.cl; twin ref::cpdEStep); the M-step
// solves (diag(P1) G + lambda sigma2 I) W = PX - diag(P1) Y, an M x M dense system (Eigen
// partial-pivot LU), so M is capped by the caller (CorrespondenceOptions::max_render_samples).
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"

namespace retex::colorize {

struct CpdOptions {
  double w = 0.1;            // outlier weight of the uniform component, [0, 1)
  double beta = 2.0;         // width of the Gaussian kernel G of the displacement field (units of the normalized points), > 0
  double lambda = 3.0;       // smoothness weight of the displacement field, > 0
  int max_iterations = 60;   // EM iterations (1..1000)
  double tolerance = 1e-5;   // stop when the relative change of sigma2 is below this (>= 0)
  void check() const;        // throws InvalidArgument naming the field
};

// The E-step's sums (float32, as the kernel computes them).
struct CpdEStep {
  std::vector<float> p1;        // M: sum_n P_mn
  std::vector<float> pt1;       // N: sum_m P_mn
  std::vector<cv::Vec2f> px;    // M: sum_n P_mn x_n
};

// E-step on the device: x N points, y M points, sigma2 > 0, the uniform term c.
CpdEStep cpdEStep(cl::Context& ctx, const std::vector<cv::Vec2f>& x, const std::vector<cv::Vec2f>& y, float sigma2, float c);

struct CpdResult {
  std::vector<cv::Vec2f> moved;  // Y + G W, M points
  double sigma2 = 0;             // final variance
  int iterations = 0;            // EM iterations run
};

// Registers y onto x (both non-empty; InvalidInput "samples" otherwise). The points are
// normalized together (x's centroid and RMS radius) inside; the result is in the input frame.
CpdResult cpdNonRigid(cl::Context& ctx, const std::vector<cv::Vec2f>& x, const std::vector<cv::Vec2f>& y,
                      const CpdOptions& options);

namespace ref {
// Twin of cpdEStep: the same sums in the same order, float32.
CpdEStep cpdEStep(const std::vector<cv::Vec2f>& x, const std::vector<cv::Vec2f>& y, float sigma2, float c);
}  // namespace ref

}  // namespace retex::colorize
