// retex-bench: kernel vs C++ twin vs OpenCV, one JSON object per line on stdout.
//   retex-bench [--device SPEC] [--filter NAME] [--sizes 512,2048] [--reps 10]
#include <algorithm>
#include <chrono>
#include <iostream>
#include <limits>

#include <CLI/CLI.hpp>

#include "bench.h"
#include "core/error.h"

namespace retex::bench {

// reps <= 0 (--twin-reps 0): not measured, NaN (null in the JSON), fn not called.
double medianMs(int reps, const std::function<void()>& fn) {
  if (reps <= 0) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    auto a = std::chrono::steady_clock::now();
    fn();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

double medianKernelMs(int reps, const std::function<::cl::Event()>& launch) {
  if (reps <= 0) return std::numeric_limits<double>::quiet_NaN();
  launch().wait();  // warm-up (program build, first-touch allocation)
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) t.push_back(cl::eventMs(launch()));
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

nlohmann::json record(const std::string& name, int w, int h, int channels, const cl::Context& ctx, double kernel_ms,
                      double twin_ms, double opencv_ms, double bytes_moved) {
  nlohmann::json j{{"name", name},
                   {"width", w},
                   {"height", h},
                   {"channels", channels},
                   {"device", ctx.info().name},
                   {"device_type", ctx.info().type},
                   {"kernel_ms", kernel_ms},
                   {"twin_ms", twin_ms},
                   {"twin_over_kernel", twin_ms / kernel_ms}};
  if (opencv_ms > 0) {
    j["opencv_ms"] = opencv_ms;
    j["opencv_over_kernel"] = opencv_ms / kernel_ms;
  }
  if (bytes_moved > 0) {
    j["bytes_moved"] = bytes_moved;
    j["kernel_gb_per_s"] = bytes_moved / (kernel_ms * 1e-3) / 1e9;
  }
  return j;
}

}  // namespace retex::bench

int main(int argc, char** argv) {
  using namespace retex::bench;
  CLI::App app{"retex-bench: OpenCL kernels vs their C++ twins vs OpenCV (JSON lines)"};
  BenchConfig cfg;
  std::string device;
  app.add_option("--device", device, "OpenCL device (auto|cpu|gpu|P:D|substring)");
  app.add_option("--filter", cfg.filter, "Only cases whose name contains this");
  app.add_option("--sizes", cfg.sizes, "Square image sides")->delimiter(',');
  app.add_option("--reps", cfg.reps, "Kernel repetitions (median)")->check(CLI::PositiveNumber);
  app.add_option("--twin-reps", cfg.twin_reps, "Twin/OpenCV repetitions (median; 0 = twins not run: their times and figures are null)")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    auto ctx = retex::cl::Context::create(device, "--device");
    std::vector<Case> cases = imgprocCases();
    for (auto& c : geomCases()) cases.push_back(std::move(c));
    for (auto& c : uvCases()) cases.push_back(std::move(c));
    for (auto& c : synthCases()) cases.push_back(std::move(c));
    for (auto& c : solveCases()) cases.push_back(std::move(c));
    for (auto& c : retextureCases()) cases.push_back(std::move(c));
    for (auto& c : emCases()) cases.push_back(std::move(c));
    for (auto& c : transferCases()) cases.push_back(std::move(c));
    for (auto& c : pixelCases()) cases.push_back(std::move(c));
    for (auto& c : flowCases()) cases.push_back(std::move(c));
    for (auto& c : videoTrackCases()) cases.push_back(std::move(c));
    for (auto& c : trajectoryCases()) cases.push_back(std::move(c));
    for (auto& c : patchmatchBarnesCases()) cases.push_back(std::move(c));
    for (auto& c : videoOptimizeCases()) cases.push_back(std::move(c));
    for (auto& c : retextureVideoCases()) cases.push_back(std::move(c));
    for (auto& c : volumeCases()) cases.push_back(std::move(c));
    for (auto& c : colorizeCases()) cases.push_back(std::move(c));
    for (auto& c : sdfCases()) cases.push_back(std::move(c));
    for (const auto& c : cases) {
      if (!cfg.filter.empty() && c.name.find(cfg.filter) == std::string::npos) continue;
      for (int n : cfg.sizes)
        if (const nlohmann::json j = c.run(*ctx, n, cfg); !j.is_null()) std::cout << j.dump() << std::endl;
    }
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return retex::exitCodeFor(e);
  }
  return 0;
}
