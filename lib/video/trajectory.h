#pragma once
// Bilateral trajectory smoothing (Guo et al. §4.1.2): bilateral mesh denoising
// [Fleishman et al. 2003; Jones et al. 2003] generalized to curves p_i(t).
//
// For each valid sample p_t of a trajectory, with the window W_t = [t - R, t + R] clipped to
// the trajectory's validity span and u = s - t:
//   local motion: the least-squares polynomial (degree 2, or 1; lower when W_t holds fewer
//     samples) through the samples of W_t, weighted by the spatial Gaussian below, gives
//     velocity b and acceleration c; the motion through p_t is m_t(s) = p_t + b u + c u^2
//     (Fleishman's tangent plane through the vertex);
//   offsets:      h_s = p_s - m_t(s) for s in W_t, s != t (h_s = 0 for steady / uniformly
//     accelerated motion, so such a point is a fixed point, not pulled back);
//   weights:      w(s) = exp(-u^2 / 2 sigma_s^2) * exp(-|h_s|^2 / 2 sigma_r^2);
//   update:       p_t <- p_t + sum_s w(s) h_s / sum_s w(s).
// sigma_r is by default set per window from the spread of its offsets, as Fleishman sets it to
// their standard deviation: sigma_r = range_scale * sqrt(mean_s |h_s|^2 / 2) (spatially weighted
// mean over s != t; per axis). Iterations repeat the whole step (Jacobi: every sample of one
// pass reads the previous pass). Samples outside a span are never read
// and come back unchanged. docs/video.md "Bilateral trajectory smoothing" has the reasons.
// retex::ref::smoothTrajectories is the C++ twin (lib/video/trajectory_ref.cpp).
#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/buffer.h"
#include "cl/context.h"

namespace retex::video {

// N trajectories over F frames. Positions are point-major: trajectory i is the contiguous row
// positions[i * frames + t], t = 0..F-1, so the window of a sample (its 2R+1 temporal
// neighbours) is one contiguous run of memory, consecutive samples of a kernel's vector lanes
// are consecutive addresses (coalesced on a GPU, one vector load on a CPU), and all lanes share
// one validity span.
struct Trajectories {
  int points = 0;                    // N, number of trajectories
  int frames = 0;                    // F, number of frames of the clip
  std::vector<cv::Vec2f> positions;  // N*F (x, y) in pixels, point-major; outside a span: anything (ignored)
  std::vector<int> first;            // per point: first valid frame (inclusive)
  std::vector<int> last;             // per point: last valid frame (inclusive); first > last = never valid

  Trajectories() = default;
  // N x F positions (0, 0), every span the whole clip.
  Trajectories(int points, int frames);
  cv::Vec2f& at(int point, int frame) { return positions[std::size_t(point) * frames + frame]; }
  const cv::Vec2f& at(int point, int frame) const { return positions[std::size_t(point) * frames + frame]; }
  bool valid(int point, int frame) const { return frame >= first[point] && frame <= last[point]; }
  // Sizes agree, spans within [0, frames - 1] (or empty), positions inside spans finite.
  // Throws InvalidInput naming the field ("positions", "first", "last").
  void check() const;
};

struct TrajectorySmoothOptions {
  int radius = 15;               // window half-width R in frames (>= 1): neighbours t-R..t+R, clipped to the span
  std::optional<float> sigma_s;  // spatial sigma over the frame distance, frames (>= 0.5); empty: auto = radius / 2
  std::optional<float> sigma_r;  // range sigma over the offsets, pixels (> 0); empty: auto per window from their spread
  float range_scale = 1.0f;      // auto sigma_r = range_scale * the window's offset std. deviation ([0.25, 100])
  int degree = 2;                // local-motion fit: 1 line (velocity), 2 quadratic (velocity + acceleration)
  int iterations = 3;            // smoothing passes, each on the previous pass's result (>= 1)
  bool one_sided = false;        // blend the window's fit with its two halves' fits by residual (keeps steps)
  float blend_tau = 2.0f;        // one_sided: fit k weighs exp(-(r_k - r_min) / (blend_tau r_min)) ([0.1, 100])
  float sigmaS() const { return sigma_s ? *sigma_s : 0.5f * float(radius); }  // the sigma_s used
  // Throws InvalidArgument naming the field.
  void check() const;
};

// The bench's unit of work: (sample, neighbour) range-weight evaluations of all passes, i.e.
// iterations * sum over valid samples t of (|W_t| - 1).
std::uint64_t smoothingWeights(const Trajectories& trajectories, const TrajectorySmoothOptions& options);

// Smooths every trajectory on ctx's device. Result has the input's sizes and spans.
Trajectories smoothTrajectories(cl::Context& ctx, const Trajectories& trajectories,
                                const TrajectorySmoothOptions& options = {});

namespace detail {
// Lanes (consecutive frames) per work-item of the kernel: 16 on a CPU device (one AVX-512
// register, two AVX2 ones), 1 elsewhere (a GPU: one sample per work-item). `lanes` 0 = that
// default; tests force 1, 4, 8 and 16.
int trajectoryLanes(const cl::Context& ctx, int lanes = 0);

// The device side of one smoothing (smoothTrajectories = construct, passes(iterations),
// download): padded planar rows (trajectory.cl's layout, converted from and to the interleaved
// positions on the device) in two ping-pong buffers, spans, the spatial weights. The bench
// times passes() alone.
class TrajectorySmoother {
 public:
  TrajectorySmoother(cl::Context& ctx, const Trajectories& trajectories, const TrajectorySmoothOptions& options,
                     int lanes = 0);
  // Runs `count` passes, each on the previous pass's result; returns their events.
  std::vector<::cl::Event> passes(int count);
  // The current positions (the input's spans; samples outside them as given).
  Trajectories download();
  int lanes() const { return lanes_; }

 private:
  cl::Context* ctx_;
  Trajectories shape_;  // sizes and spans (positions empty)
  TrajectorySmoothOptions options_;
  int lanes_ = 0, segs_ = 0;
  std::size_t stride_ = 0;  // float2 per padded row
  cl::Buffer rows_[2], first_, last_, spatial_;
  int current_ = 0;  // rows_[current_] holds the latest positions
  ::cl::Kernel kernel_;
};
}  // namespace detail

}  // namespace retex::video

namespace retex::ref {
// The C++ twin of video::smoothTrajectories (same meaning, double arithmetic).
video::Trajectories smoothTrajectories(const video::Trajectories& trajectories,
                                       const video::TrajectorySmoothOptions& options = {});
}  // namespace retex::ref
