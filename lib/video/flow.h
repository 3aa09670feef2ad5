#pragma once
// Dense optical flow: a coarse-to-fine variational refinement in OpenCL (Brox et al. 2004
// energy: Charbonnier data term on brightness and gradient constancy, edge-aware
// Charbonnier smoothness, warping at each level, lagged-nonlinearity fixed point with
// red-black SOR), initialised from OpenCV's DIS field (CPU) or from zero at the coarsest
// level of a full pyramid. Forward-backward consistency gives an occlusion / confidence map.
//
//   auto ctx = retex::cl::Context::create();
//   cv::Mat f = retex::video::flow(*ctx, frame0, frame1);   // CV_32FC2 (u, v): frame0(x) ~ frame1(x + f(x))
//   cv::Mat b = retex::video::flow(*ctx, frame1, frame0);
//   cv::Mat conf = retex::video::consistency(*ctx, f, b);   // CV_32FC1 in [0, 1], 0 = occluded
//
// Kernels: kernels/video/flow.cl; twins: lib/video/flow_ref.cpp (retex::ref::).
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "cl/device_image.h"

namespace retex::video {

enum class FlowInit {
  Dis = 0,   // OpenCV DIS field (CPU) at full resolution, resized to the coarsest refinement level
  Zero = 1,  // zero flow at the coarsest level of a full pyramid (classic coarse-to-fine)
};

struct FlowOptions {
  FlowInit init = FlowInit::Dis;  // initial field (see FlowInit)
  int dis_preset = 1;             // cv::DISOpticalFlow preset for FlowInit::Dis: 0 ultrafast, 1 fast, 2 medium
  float large_flow = 24.0f;       // FlowInit::Dis: mean |DIS field| above this (px) reruns DIS with large_dis_preset; 0 = off
  int large_dis_preset = 2;       // the DIS preset for large motion (see large_flow); <= dis_preset = off
  int levels = 2;                 // refinement levels (finest = full size, each coarser one half); 0 = down to min_size
  int min_size = 16;              // with levels == 0: coarsest level's smaller side stays >= this (pixels)
  int warps = 1;                  // outer warps (re-linearizations) on the finest level
  int fixed_point = 1;            // lagged-nonlinearity weight updates per warp
  int solver = 0;                 // inner linear solver: 0 red-black SOR, 1 block Jacobi (2x2 per pixel)
  int sor_iterations = 8;         // inner solver sweeps per weight update on the levels below the finest
  int fine_sor_iterations = 4;    // inner solver sweeps per weight update on the finest (full-size) level (4x dearer each)
  int coarse_factor = 2;          // levels other than the finest run warps * coarse_factor warps (4x cheaper each)
  float omega = 1.8f;             // SOR over-relaxation factor, in (0, 2)
  float jacobi_omega = 1.0f;      // Jacobi damping factor, in (0, 1]
  float alpha = 30.0f;            // smoothness weight
  float delta = 1.0f;             // brightness-constancy weight (on the local-mean-normalised frames)
  float gamma = 20.0f;            // gradient-constancy weight (invariant to an additive offset)
  float epsilon = 0.5f;           // Charbonnier epsilon of the data terms (grey levels)
  float epsilon_smooth = 0.01f;   // Charbonnier epsilon of the smoothness term (pixels per pixel)
  float edge_k = 0.0f;            // edge-aware smoothness: weight exp(-edge_k * sqrt(|grad I0|)), 0 = off (see docs/video.md)
  float presmooth_sigma = 0.8f;   // Gaussian blur of the grey frames before the refinement (pixels; 0 = none)
  float normalize_sigma = 4.0f;   // local mean normalisation: subtract a Gaussian mean of this sigma (3 box passes; pixels; 0 = off)
  void check() const;
};

// Flow from I0 to I1 (8-bit or float, BGR or grey, same size): CV_32FC2 (u, v) in pixels,
// I0(x, y) ~ I1(x + u, y + v). Throws InvalidInput for empty frames or different sizes.
cv::Mat flow(cl::Context& ctx, const cv::Mat& I0, const cv::Mat& I1, const FlowOptions& options = {});

// The initial field `flow` starts from (FlowInit::Dis: DIS at full size; Zero: zeros).
// grey0/grey1: flowGrey frames, or 8-bit grey (used as they are).
cv::Mat initialFlow(const cv::Mat& grey0, const cv::Mat& grey1, const FlowOptions& options);

// Grey float frame in grey levels (0..255): BGR -> grey, blurred by presmooth_sigma.
cv::Mat flowGrey(const cv::Mat& frame, float presmooth_sigma);
// The refinement's input from a flowGrey frame: presmoothed, local mean removed (options).
cv::Mat flowPrepare(const cv::Mat& grey, const FlowOptions& options);

struct ConsistencyOptions {
  float relative = 0.01f;  // |f + b|^2 may reach relative * (|f|^2 + |b|^2) + absolute (Sundaram et al. 2010)
  float absolute = 0.5f;   // absolute part of that bound (pixels^2), > 0
  void check() const;
};

// Forward-backward consistency: CV_32FC1 confidence max(0, 1 - |f + b(x+f)|^2 / bound) in [0, 1];
// 0 marks occluded / inconsistent pixels and those whose forward target leaves the image.
cv::Mat consistency(cl::Context& ctx, const cv::Mat& forward, const cv::Mat& backward,
                    const ConsistencyOptions& options = {});

// The Middlebury colour coding of a flow field (Baker et al. 2011; 55-colour wheel RY 15,
// YG 6, GC 4, CB 11, BM 13, MR 6): hue = direction, saturation = |f| / max_magnitude
// (<= 0: the field's largest finite magnitude), beyond 1 darkened by 0.75. CV_8UC3 BGR;
// unknown vectors (non-finite or |component| > 1e9, Middlebury's convention) are black.
cv::Mat flowToColor(const cv::Mat& flow, float max_magnitude = 0.0f);

// Building blocks (device), exposed for the kernel-vs-twin tests. Buffers are raw float
// arrays with the planes of kernels/video/flow.cl, held interleaved in CV_32FC(n) Mats on the host.
namespace detail {
cv::Mat derivs(cl::Context& ctx, const cv::Mat& grey, float edge_k);  // CV_32FC1 -> CV_32FC(7)
cv::Mat warpTerms(cl::Context& ctx, const cv::Mat& d0, const cv::Mat& d1, const cv::Mat& flow);  // -> CV_32FC(8)
cv::Mat coeffs(cl::Context& ctx, const cv::Mat& terms, const cv::Mat& d0, const cv::Mat& flow, const cv::Mat& warp_flow,
               const FlowOptions& options);  // -> CV_32FC(6)
// warpTerms + coeffs with warp_flow = flow, fused in one kernel (the schedule's first fixed-point step).
cv::Mat warpCoeffs(cl::Context& ctx, const cv::Mat& d0, const cv::Mat& d1, const cv::Mat& flow,
                   const FlowOptions& options);  // -> CV_32FC(6)
cv::Mat sor(cl::Context& ctx, const cv::Mat& flow, const cv::Mat& coef, int sweeps, float omega);  // red+black sweeps
cv::Mat jacobi(cl::Context& ctx, const cv::Mat& flow, const cv::Mat& coef, int sweeps, float omega);
// *_interleaved: the device buffer on that side holds (u, v) pairs instead of planes (flow() uploads
// the initial field that way).
cv::Mat resizeFlow(cl::Context& ctx, const cv::Mat& flow, cv::Size size, bool src_interleaved = false,
                   bool dst_interleaved = false);
}  // namespace detail

}  // namespace retex::video

namespace retex::ref {
// C++ twins (same definitions as the kernels).
cv::Mat flowDerivs(const cv::Mat& grey, float edge_k);
cv::Mat flowWarpTerms(const cv::Mat& d0, const cv::Mat& d1, const cv::Mat& flow);
cv::Mat flowCoeffs(const cv::Mat& terms, const cv::Mat& d0, const cv::Mat& flow, const cv::Mat& warp_flow,
                   const video::FlowOptions& options);
cv::Mat flowWarpCoeffs(const cv::Mat& d0, const cv::Mat& d1, const cv::Mat& flow, const video::FlowOptions& options);
cv::Mat flowSor(const cv::Mat& flow, const cv::Mat& coef, int sweeps, float omega);
cv::Mat flowJacobi(const cv::Mat& flow, const cv::Mat& coef, int sweeps, float omega);
cv::Mat flowResize(const cv::Mat& flow, cv::Size size);
// The whole refinement on the CPU (same schedule as video::flow).
cv::Mat flow(const cv::Mat& I0, const cv::Mat& I1, const video::FlowOptions& options = {});
cv::Mat flowConsistency(const cv::Mat& forward, const cv::Mat& backward, const video::ConsistencyOptions& options = {});
}  // namespace retex::ref
