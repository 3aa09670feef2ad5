#include "video/trajectory.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "cl/buffer.h"
#include "core/error.h"

namespace retex::video {

Trajectories::Trajectories(int n, int f)
    : points(n),
      frames(f),
      positions(std::size_t(std::max(0, n)) * std::size_t(std::max(0, f))),
      first(std::size_t(std::max(0, n)), 0),
      last(std::size_t(std::max(0, n)), f - 1) {}

void Trajectories::check() const {
  RETEX_CHECK_INPUT(points >= 0 && frames >= 0, "positions", "trajectories of {} points x {} frames", points, frames);
  RETEX_CHECK_INPUT(positions.size() == std::size_t(points) * std::size_t(frames), "positions",
                    "{} positions for {} points x {} frames", positions.size(), points, frames);
  RETEX_CHECK_INPUT(first.size() == std::size_t(points), "first", "{} span starts for {} points", first.size(), points);
  RETEX_CHECK_INPUT(last.size() == std::size_t(points), "last", "{} span ends for {} points", last.size(), points);
  for (int i = 0; i < points; ++i) {
    const int a = first[std::size_t(i)], b = last[std::size_t(i)];
    if (a > b) continue;  // never valid
    RETEX_CHECK_INPUT(a >= 0, "first", "point {} starts at frame {}", i, a);
    RETEX_CHECK_INPUT(b < frames, "last", "point {} ends at frame {} of a {}-frame clip", i, b, frames);
    for (int t = a; t <= b; ++t) {
      const cv::Vec2f& p = at(i, t);
      RETEX_CHECK_INPUT(std::isfinite(p[0]) && std::isfinite(p[1]), "positions",
                        "point {} frame {} is not finite inside its span", i, t);
    }
  }
}

void TrajectorySmoothOptions::check() const {
  RETEX_CHECK_ARG(radius >= 1 && radius <= 1024, "radius", "radius must be in [1, 1024] frames, got {}", radius);
  if (sigma_s)
    RETEX_CHECK_ARG(
        std::isfinite(*sigma_s) && *sigma_s >= 0.5f, "sigma_s",
        "sigma_s must be >= 0.5 frames (or auto; narrower leaves the motion fit under 3 weighted samples), got {}",
        *sigma_s);
  if (sigma_r)
    RETEX_CHECK_ARG(std::isfinite(*sigma_r) && *sigma_r > 0, "sigma_r", "sigma_r must be > 0 pixels (or auto), got {}",
                    *sigma_r);
  RETEX_CHECK_ARG(range_scale >= 0.25f && range_scale <= 100.0f, "range_scale",
                  "range_scale must be in [0.25, 100], got {}", range_scale);
  RETEX_CHECK_ARG(degree == 1 || degree == 2, "degree", "degree must be 1 (line) or 2 (quadratic), got {}", degree);
  RETEX_CHECK_ARG(iterations >= 1 && iterations <= 1000, "iterations", "iterations must be in [1, 1000], got {}",
                  iterations);
  RETEX_CHECK_ARG(blend_tau >= 0.1f && blend_tau <= 100.0f, "blend_tau", "blend_tau must be in [0.1, 100], got {}",
                  blend_tau);
}

std::uint64_t smoothingWeights(const Trajectories& tr, const TrajectorySmoothOptions& o) {
  std::uint64_t per_pass = 0;
  for (int i = 0; i < tr.points; ++i) {
    const int a = tr.first[std::size_t(i)], b = tr.last[std::size_t(i)];
    for (int t = a; t <= b; ++t) per_pass += std::uint64_t(std::min(b, t + o.radius) - std::max(a, t - o.radius));
  }
  return per_pass * std::uint64_t(o.iterations);
}

namespace detail {

int trajectoryLanes(const cl::Context& ctx, int lanes) {
  if (lanes != 0) {
    RETEX_CHECK_ARG(lanes == 1 || lanes == 4 || lanes == 8 || lanes == 16, "lanes",
                    "lanes must be 1, 4, 8 or 16, got {}", lanes);
    return lanes;
  }
  if (ctx.info().type != "CPU") return 1;
  // A CPU: as many frames per work-item as the device's preferred float vector (PoCL: 16 with
  // AVX-512, 8 with AVX2 / AVX, 4 with SSE), so the vectors map onto whole registers.
  const auto width = ctx.info().device.getInfo<CL_DEVICE_PREFERRED_VECTOR_WIDTH_FLOAT>();
  return width >= 16 ? 16 : width >= 8 ? 8 : 4;
}

namespace {
std::array<::cl::size_type, 3> rectOrigin(int radius) { return {std::size_t(radius) * sizeof(cl_float2), 0, 0}; }
std::array<::cl::size_type, 3> rectRegion(const Trajectories& t) {
  return {std::size_t(t.frames) * sizeof(cl_float2), std::size_t(t.points), 1};
}
}  // namespace

TrajectorySmoother::TrajectorySmoother(cl::Context& ctx, const Trajectories& in, const TrajectorySmoothOptions& o,
                                       int lanes)
    : ctx_(&ctx), options_(o) {
  o.check();
  in.check();
  shape_.points = in.points;
  shape_.frames = in.frames;
  shape_.first = in.first;
  shape_.last = in.last;
  const int N = in.points, F = in.frames, R = o.radius;
  if (N == 0 || F == 0) return;
  lanes_ = trajectoryLanes(ctx, lanes);
  segs_ = (F + lanes_ - 1) / lanes_;
  // Row: R columns of padding, the clip, the last segment's tail, R columns; rounded to 8 float2.
  stride_ = (std::size_t(segs_) * lanes_ + 2 * std::size_t(R) + 7) / 8 * 8;
  RETEX_CHECK_INPUT(std::size_t(N) * segs_ <= std::size_t(std::numeric_limits<int>::max()) &&
                        std::size_t(N) * stride_ <= std::size_t(std::numeric_limits<int>::max()),
                    "positions", "{} trajectories x {} frames is too many for one launch", N, F);
  const std::size_t row_bytes = stride_ * sizeof(cl_float2), bytes = row_bytes * std::size_t(N);
  for (auto& r : rows_) {
    r = cl::Buffer(ctx, bytes);
    r.fillZero();  // the padding columns: never used unmasked, but defined
  }
  // The interleaved rows into rows_[1], then planar (the kernel's layout) into rows_[0].
  const std::array<::cl::size_type, 3> zero{0, 0, 0};
  cl::check(ctx.queue().enqueueWriteBufferRect(rows_[1].get(), CL_TRUE, rectOrigin(R), zero, rectRegion(in), row_bytes,
                                               0, std::size_t(F) * sizeof(cl_float2), 0, in.positions.data()),
            "clEnqueueWriteBufferRect");
  auto planar = ctx.kernel("video/trajectory", "traj_planar");
  ctx.run(planar, {stride_ / 8, std::size_t(N)}, rows_[1], rows_[0], N, int(stride_));
  // Spans; an empty one as (0, -1) so the kernel's first - t never overflows.
  std::vector<int> first(in.first), last(in.last);
  for (std::size_t i = 0; i < first.size(); ++i)
    if (first[i] > last[i]) first[i] = 0, last[i] = -1;
  first_ = cl::Buffer(ctx, first.size() * sizeof(int), CL_MEM_READ_ONLY);
  last_ = cl::Buffer(ctx, last.size() * sizeof(int), CL_MEM_READ_ONLY);
  first_.write(first.data(), first.size() * sizeof(int));
  last_.write(last.data(), last.size() * sizeof(int));
  const double sigma_s = o.sigmaS();
  std::vector<float> spatial(std::size_t(2 * R + 1));
  for (int u = -R; u <= R; ++u)
    spatial[std::size_t(u + R)] = float(std::exp(-double(u) * u / (2.0 * sigma_s * sigma_s)));
  spatial_ = cl::Buffer(ctx, spatial.size() * sizeof(float), CL_MEM_READ_ONLY);
  spatial_.write(spatial.data(), spatial.size() * sizeof(float));
  kernel_ = ctx.kernel("video/trajectory", "traj_smooth",
                       {{"LANES", std::to_string(lanes_)},
                        {"DEGREE", std::to_string(o.degree)},
                        {"AUTO_SIGMA", o.sigma_r ? "0" : "1"},
                        {"ONE_SIDED", o.one_sided ? "1" : "0"}});
}

std::vector<::cl::Event> TrajectorySmoother::passes(int count) {
  std::vector<::cl::Event> events;
  if (shape_.points == 0 || shape_.frames == 0) return events;
  const float range_param = options_.sigma_r ? *options_.sigma_r : options_.range_scale;
  const double sigma_s = options_.sigmaS();
  const float spatial_log2 = float(-1.4426950408889634 / (2.0 * sigma_s * sigma_s));  // log2(ws(u)) / u^2
  for (int it = 0; it < count; ++it) {
    events.push_back(ctx_->run(kernel_, {std::size_t(shape_.points) * segs_}, rows_[current_], rows_[1 - current_],
                               shape_.points, segs_, int(stride_), options_.radius, first_, last_, spatial_,
                               spatial_log2, range_param, options_.blend_tau));
    current_ = 1 - current_;
  }
  return events;
}

Trajectories TrajectorySmoother::download() {
  Trajectories out(shape_.points, shape_.frames);
  out.first = shape_.first;
  out.last = shape_.last;
  if (shape_.points == 0 || shape_.frames == 0) return out;
  // Interleaved again into the other buffer (scratch: the next pass overwrites it).
  auto interleave = ctx_->kernel("video/trajectory", "traj_interleave");
  ctx_->run(interleave, {stride_ / 8, std::size_t(shape_.points)}, rows_[current_], rows_[1 - current_], shape_.points,
            int(stride_));
  const std::array<::cl::size_type, 3> zero{0, 0, 0};
  cl::check(
      ctx_->queue().enqueueReadBufferRect(rows_[1 - current_].get(), CL_TRUE, rectOrigin(options_.radius), zero,
                                          rectRegion(shape_), stride_ * sizeof(cl_float2), 0,
                                          std::size_t(shape_.frames) * sizeof(cl_float2), 0, out.positions.data()),
      "clEnqueueReadBufferRect");
  return out;
}

}  // namespace detail

Trajectories smoothTrajectories(cl::Context& ctx, const Trajectories& trajectories,
                                const TrajectorySmoothOptions& options) {
  detail::TrajectorySmoother smoother(ctx, trajectories, options);
  smoother.passes(options.iterations);
  return smoother.download();
}

}  // namespace retex::video
