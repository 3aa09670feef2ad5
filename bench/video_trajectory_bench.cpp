// Bilateral trajectory smoothing (lib/video/trajectory.h): weights per second of the kernel
// and of its C++ twin, on the 10,000 trajectories x 600 frames (radius 15; random
// spans, and every span the whole clip) and on 100,000 x 100. No OpenCV (or other library) function does this: there is
// no third column.
//   retex-bench --filter trajectory --sizes 1 --reps 5 --twin-reps 1
#include <algorithm>
#include <chrono>

#include <sys/resource.h>

#include "bench.h"
#include "video/trajectory.h"
#include "video/trajectory_fixtures.h"

namespace retex::bench {

namespace {

// CPU time (user + system, ms) of this process's threads other than the calling one: the
// PoCL worker threads that run the kernels.
double cpuMs(int who) {
  rusage u{};
  getrusage(who, &u);
  return (double(u.ru_utime.tv_sec) + double(u.ru_stime.tv_sec)) * 1e3 +
         (double(u.ru_utime.tv_usec) + double(u.ru_stime.tv_usec)) * 1e-3;
}
double otherThreadsCpuMs() { return cpuMs(RUSAGE_SELF) - cpuMs(RUSAGE_THREAD); }

// The first n points of `tr`.
video::Trajectories firstPoints(const video::Trajectories& tr, int n) {
  video::Trajectories s(n, tr.frames);
  std::copy(tr.positions.begin(), tr.positions.begin() + std::ptrdiff_t(n) * tr.frames, s.positions.begin());
  std::copy(tr.first.begin(), tr.first.begin() + n, s.first.begin());
  std::copy(tr.last.begin(), tr.last.begin() + n, s.last.begin());
  return s;
}

nlohmann::json runCase(cl::Context& ctx, const std::string& name, int points, int frames, int radius,
                       const BenchConfig& cfg, int twin_points, bool random_spans = true, bool one_sided = false) {
  // Spans: a third of the points the whole clip, the others random (inserted and deleted); or
  // (random_spans = false) every point the whole clip.
  const auto fx = test::makeTrajectories(points, frames, 21, random_spans, 0.5f, 0.01f);
  video::TrajectorySmoothOptions o;
  o.radius = radius;
  o.one_sided = one_sided;
  const double weights = double(video::smoothingWeights(fx.noisy, o));
  // The passes alone, on device buffers filled once (like the other kernel benches); each rep
  // runs options.iterations passes on the previous rep's result (the same work).
  video::detail::TrajectorySmoother smoother(ctx, fx.noisy, o);
  for (auto& e : smoother.passes(o.iterations)) e.wait();  // build / cache load, first touch
  std::vector<double> k;
  double cpu_ms = 0;
  for (int r = 0; r < cfg.reps; ++r) {
    const double c0 = otherThreadsCpuMs();
    double ms = 0;
    for (auto& e : smoother.passes(o.iterations)) ms += cl::eventMs(e);
    cpu_ms += otherThreadsCpuMs() - c0;
    k.push_back(ms);
  }
  std::sort(k.begin(), k.end());
  const double kernel_ms = k[k.size() / 2];
  // CPU time of the device's threads per rep: on a loaded machine the device time includes
  // waiting for a core; weights per CPU second x cores is about what an idle machine gives.
  const double pass_cpu_ms = cpu_ms / cfg.reps;
  // The whole call: checks, allocation, upload, passes, download.
  const double call_ms =
      medianMs(std::max(1, cfg.reps / 2), [&] { (void)video::smoothTrajectories(ctx, fx.noisy, o); });
  // The twin on the first twin_points points, scaled to the whole set by the weight counts.
  const video::Trajectories sub = firstPoints(fx.noisy, twin_points);
  const double sub_weights = double(video::smoothingWeights(sub, o));
  const double twin_sub_ms = medianMs(cfg.twin_reps, [&] { (void)ref::smoothTrajectories(sub, o); });
  const double twin_ms = twin_sub_ms * weights / sub_weights;
  // Bytes: every pass reads and writes the clip once (the window's re-reads hit the cache).
  const double bytes = double(o.iterations) * points * frames * 2.0 * sizeof(cv::Vec2f);
  nlohmann::json j = record(name, frames, points, 2, ctx, kernel_ms, twin_ms, 0, bytes);
  j["points"] = points;
  j["frames"] = frames;
  j["radius"] = radius;
  j["iterations"] = o.iterations;
  j["lanes"] = smoother.lanes();
  j["weights"] = weights;
  j["kernel_weights_per_s"] = weights / (kernel_ms * 1e-3);
  j["twin_weights_per_s"] = sub_weights / (twin_sub_ms * 1e-3);
  j["twin_points"] = twin_points;
  j["random_spans"] = random_spans;
  j["one_sided"] = one_sided;
  j["call_ms"] = call_ms;
  j["kernel_cpu_ms"] = pass_cpu_ms;
  j["kernel_weights_per_cpu_s"] =
      weights / (pass_cpu_ms * 1e-3);  // whole smoothTrajectories call: checks, upload, passes, download
  j["opencv"] = "none (no OpenCV equivalent)";
  return j;
}

}  // namespace

std::vector<Case> trajectoryCases() {
  std::vector<Case> cases;
  cases.push_back({"video_trajectory_10000x600_r15", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     return runCase(ctx, "video_trajectory_10000x600_r15", 10000, 600, 15, cfg, 500);
                   }});
  cases.push_back({"video_trajectory_10000x600_r15_full_spans", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     return runCase(ctx, "video_trajectory_10000x600_r15_full_spans", 10000, 600, 15, cfg, 500, false);
                   }});
  cases.push_back({"video_trajectory_10000x600_r15_one_sided", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     return runCase(ctx, "video_trajectory_10000x600_r15_one_sided", 10000, 600, 15, cfg, 500, true,
                                    true);
                   }});
  cases.push_back({"video_trajectory_100000x100_r15", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     return runCase(ctx, "video_trajectory_100000x100_r15", 100000, 100, 15, cfg, 3000);
                   }});
  return cases;
}

}  // namespace retex::bench
