#pragma once
// Benchmark harness: each case prints one JSON object per line with the kernel's
// median device time, the C++ twin's median time, the matching OpenCV call's time,
// their ratios, and bytes moved -> GB/s for memory-bound kernels.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cl/context.h"

namespace retex::bench {

struct BenchConfig {
  int reps = 10;             // kernel repetitions (median reported)
  int twin_reps = 3;         // twin / OpenCV repetitions
  std::vector<int> sizes{512, 2048};  // square image sides
  std::string filter;        // run only cases whose name contains this
};

struct Case {
  std::string name;
  // Runs the case at side `n`, returns the JSON record.
  std::function<nlohmann::json(cl::Context&, int n, const BenchConfig&)> run;
};

// Median of repeated timings (ms) of `fn`.
double medianMs(int reps, const std::function<void()>& fn);
// Median device time (ms) of the kernel launches `launch` returns.
double medianKernelMs(int reps, const std::function<::cl::Event()>& launch);
// The standard record: name, size, device, kernel/twin/opencv ms, ratios, GB/s.
nlohmann::json record(const std::string& name, int w, int h, int channels, const cl::Context& ctx, double kernel_ms,
                      double twin_ms, double opencv_ms, double bytes_moved);

std::vector<Case> imgprocCases();
std::vector<Case> geomCases();
std::vector<Case> uvCases();
std::vector<Case> synthCases();
std::vector<Case> solveCases();
std::vector<Case> retextureCases();  // bench/retexture_bench.cpp
std::vector<Case> emCases();  // bench/em_bench.cpp
std::vector<Case> transferCases();  // bench/transfer_bench.cpp
std::vector<Case> pixelCases();  // bench/pixel_bench.cpp
std::vector<Case> flowCases();  // bench/video_flow_bench.cpp
std::vector<Case> videoTrackCases();  // bench/video_track_bench.cpp
std::vector<Case> trajectoryCases();  // bench/video_trajectory_bench.cpp
std::vector<Case> patchmatchBarnesCases();  // bench/patchmatch_barnes_bench.cpp
std::vector<Case> videoOptimizeCases();  // bench/retexture_video_optimize_bench.cpp
std::vector<Case> retextureVideoCases();  // bench/retexture_video_bench.cpp
std::vector<Case> volumeCases();  // bench/volume_bench.cpp
std::vector<Case> colorizeCases();  // bench/colorize_bench.cpp
std::vector<Case> sdfCases();  // bench/sdf_bench.cpp

}  // namespace retex::bench
