// Benchmarks for lib/synth: PatchMatch (n² target from an n² source, 7×7, 5 iterations);
// quilting (n² output from a 256² exemplar, 64-px blocks, overlap 10).
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <optional>

#include <fmt/format.h>
#include <ctime>
#include <sys/resource.h>

#include "bench.h"
#include "io/image.h"
#include "synth/metrics.h"
#include "synth/patchmatch.h"
#include "synth/quilt.h"
#include "synth/synth_support.h"  // tests/synth/synth_support.h

namespace retex::bench {

namespace {

constexpr int kTwinSide = 192;  // the single-threaded twin runs at most at this size; its time is scaled

// Wall time of one whole patchmatch() call (Lab conversion, feature packing, usable-centre
// map, init and all passes), device finished.
double patchmatchMs(cl::Context& ctx, const cv::Mat& source, const cv::Mat& target, const PatchMatchOptions& o,
                    int reps, double* mean_distance, double* cpu_ms = nullptr) {
  const auto ds = cl::DeviceImage::upload(ctx, source), dt = cl::DeviceImage::upload(ctx, target);
  Rng warm(1);
  (void)patchmatch(ds, dt, o, warm);  // program builds
  ctx.finish();
  Nnf last;
  const std::clock_t c0 = std::clock();
  const double ms = medianMs(reps, [&] {
    Rng rng(1);
    last = patchmatch(ds, dt, o, rng);
    ctx.finish();
  });
  if (mean_distance) *mean_distance = last.download().meanDistance();
  if (cpu_ms) *cpu_ms = 1000.0 * double(std::clock() - c0) / CLOCKS_PER_SEC / reps;
  return ms;
}

// Path of the `retex` binary next to this bench (build/apps/retex/retex).
std::filesystem::path retexBinary() {
  return std::filesystem::canonical("/proc/self/exe").parent_path().parent_path() / "apps" / "retex" / "retex";
}

// The anchor protocol: each real texture in <data>/textures scaled (area) so its
// shorter side is 96, 128 or 192 px (cycling) and cropped to at most 192 px, then
// `retex synth` run as a whole process for a 2x output, with default settings, after one
// warm-up run (kernel cache); time = wall time of the process (and its CPU time, user +
// sys, from the children's rusage: less sensitive to a busy machine); quality = the
// bidirectional patch distance (7x7, CIELab RMS) of the output against the exemplar
// (the float exemplar, before its 8-bit PNG, as the protocol's reference).
// RETEX_ANCHOR_ARGS (optional) is appended to every command line (for parameter studies;
// the anchors themselves are judged with default settings).
double childCpuMs() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return 1e3 * (double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec));
}

nlohmann::json anchorRun(cl::Context& ctx, const std::string& method) {
  std::filesystem::path data_dir = std::getenv("RETEX_DATA_DIR") ? std::getenv("RETEX_DATA_DIR")
                                                                   : RETEX_BENCH_SOURCE_DIR "/../shared/data";
  const std::optional<std::filesystem::path> data =
      std::filesystem::is_directory(data_dir / "textures") ? std::optional(data_dir) : std::nullopt;
  if (!data) return {{"name", "synth_anchor_" + method}, {"skipped", "no ../shared/data"}};
  const auto dir = std::filesystem::temp_directory_path() / ("retex-anchor-" + method);
  std::filesystem::create_directories(dir);
  const int sides[3] = {96, 128, 192};
  nlohmann::json per = nlohmann::json::array();
  const char* extra_env = std::getenv("RETEX_ANCHOR_ARGS");
  const std::string extra = extra_env ? extra_env : "";
  double sum_ms = 0, sum_cpu = 0, sum_bds = 0, sum_coh = 0, sum_comp = 0, max_tiling = 0;
  int k = 0;
  std::vector<std::pair<std::string, cv::Mat>> textures;
  for (int side : sides)
    for (auto& t : test::realTextures(*data, side)) textures.push_back(std::move(t));
  for (std::size_t i = 0; i < textures.size(); ++i) {
    if (int(i / (textures.size() / 3)) != int(i % 3)) continue;  // each texture once, at cycling sides
    const cv::Mat ex = textures[i].second(cv::Rect(0, 0, std::min(192, textures[i].second.cols),
                                                    std::min(192, textures[i].second.rows)))
                           .clone();
    const auto ex_path = dir / ("ex" + std::to_string(k) + ".png"), out = dir / ("out" + std::to_string(k) + ".png");
    io::writeImage(ex_path, ex);
    const std::string cmd = fmt::format("'{}' synth --quiet --method {} --exemplar '{}' --size {}x{} -o '{}' {} > /dev/null",
                                        retexBinary().string(), method, ex_path.string(), 2 * ex.cols, 2 * ex.rows,
                                        out.string(), extra);
    if (k == 0 && std::system(cmd.c_str()) != 0) return {{"name", "synth_anchor_" + method}, {"error", cmd}};  // warm-up
    const double cpu0 = childCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    const int rc = std::system(cmd.c_str());
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = childCpuMs() - cpu0;
    if (rc != 0) return {{"name", "synth_anchor_" + method}, {"error", cmd}};
    const BdsResult b = bidirectionalSimilarity(ctx, io::readImage(out, {3, false}), ex);
    per.push_back({{"texture", textures[i].first},
                   {"exemplar", std::to_string(ex.cols) + "x" + std::to_string(ex.rows)},
                   {"process_ms", ms},
                   {"process_cpu_ms", cpu},
                   {"bds", b.bds},
                   {"coherence", b.coherence},
                   {"completeness", b.completeness},
                   {"tiling_share", b.tiling_share}});
    sum_ms += ms;
    sum_cpu += cpu;
    sum_bds += b.bds;
    sum_coh += b.coherence;
    sum_comp += b.completeness;
    max_tiling = std::max(max_tiling, b.tiling_share);
    ++k;
  }
  return {{"name", "synth_anchor_" + method},
          {"device", ctx.info().name},
          {"textures", k},
          {"extra_args", extra},
          {"mean_process_ms", sum_ms / std::max(k, 1)},
          {"mean_process_cpu_ms", sum_cpu / std::max(k, 1)},
          {"mean_bds", sum_bds / std::max(k, 1)},
          {"mean_coherence", sum_coh / std::max(k, 1)},
          {"mean_completeness", sum_comp / std::max(k, 1)},
          {"max_tiling_share", max_tiling},
          {"anchors", "IPOL quilting 1.9 s / BDS 1.45; Resynthesizer 1.4 s / BDS 1.36 (target: BDS below both, time <= 1/3 of 1.4 s)"},
          {"per_texture", per}};
}

}  // namespace

std::vector<Case> synthCases() {
  std::vector<Case> cases;
  cases.push_back({"patchmatch", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     const cv::Mat tex = test::generatedTexture({2 * n, n}, 1);
                     const cv::Mat source = tex(cv::Rect(0, 0, n, n)).clone(), target = tex(cv::Rect(n, 0, n, n)).clone();
                     PatchMatchOptions o;  // 7x7, 5 iterations, Lab
                     double kernel_mean = 0, cpu_ms = 0;
                     const double km = patchmatchMs(ctx, source, target, o, std::min(cfg.reps, 3), &kernel_mean, &cpu_ms);
                     // Twin at a smaller size, scaled by target pixels (cost is linear in them, and
                     // grows only with log2 of the source side through the random-search radii).
                     const int t = std::min(n, kTwinSide);
                     const cv::Mat ts = source(cv::Rect(0, 0, t, t)).clone(), tt = target(cv::Rect(0, 0, t, t)).clone();
                     NnfMat twin_field;
                     const double tm_small = medianMs(cfg.twin_reps, [&] {
                       Rng rng(1);
                       twin_field = ref::patchmatch(ts, tt, o, rng);
                     });
                     const double scale = double(n) * n / (double(t) * t);
                     double small_kernel_mean = 0;
                     (void)patchmatchMs(ctx, ts, tt, o, 1, &small_kernel_mean);
                     auto j = record("patchmatch", n, n, 3, ctx, km, tm_small * scale, 0, 0);
                     j["patch_size"] = o.patch_size;
                     j["kernel_cpu_ms"] = cpu_ms;  // process CPU time (all threads) per call: robust to a busy machine
                     j["iterations"] = o.iterations;
                     j["timing"] = "kernel_ms: wall time of the whole patchmatch() call (Lab, packing, all passes)";
                     j["twin_size"] = t;
                     j["twin_ms_measured"] = tm_small;
                     j["twin_ms_scaled_by"] = scale;
                     j["mean_distance_kernel"] = kernel_mean;
                     j["mean_distance_kernel_at_twin_size"] = small_kernel_mean;
                     if (cfg.twin_reps > 0)
                       j["mean_distance_twin_at_twin_size"] = twin_field.meanDistance();
                     else
                       j["mean_distance_twin_at_twin_size"] = nullptr;  // twin not run
                     return j;
                   }});
  cases.push_back({"quilt", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     const cv::Mat ex = test::generatedTexture({256, 256}, 2);
                     QuiltOptions o;
                     o.block_size = 64;
                     o.overlap = 10;
                     (void)quilt(ctx, ex, {128, 128}, o);  // program build
                     QuiltResult last;
                     const std::clock_t c0 = std::clock();
                     const int reps = std::min(cfg.reps, 3);
                     const double km = medianMs(reps, [&] { last = quilt(ctx, ex, {n, n}, o); });
                     const double cpu_ms = 1000.0 * double(std::clock() - c0) / CLOCKS_PER_SEC / reps;
                     // Twin: the same driver with the C++ SSD; its cost is linear in the blocks, so it
                     // runs at a smaller size and is scaled by the block count.
                     const int t = std::min(n, 512);
                     QuiltResult twin;
                     const double tm_small = medianMs(cfg.twin_reps, [&] { twin = ref::quilt(ex, {t, t}, o); });
                     QuiltResult small_kernel = quilt(ctx, ex, {t, t}, o);
                     const double scale = double(last.blocks.size()) / double(small_kernel.blocks.size());
                     auto j = record("quilt", n, n, 3, ctx, km, tm_small * scale, 0, 0);
                     j["exemplar"] = 256;
                     j["kernel_cpu_ms"] = cpu_ms;  // process CPU time (all threads) per call: robust to a busy machine
                     j["block_size"] = o.block_size;
                     j["overlap"] = o.overlap;
                     j["blocks"] = last.blocks.size();
                     j["timing"] = "kernel_ms: wall time of the whole quilt() call (all SSD launches, cuts, pastes on the host)";
                     j["twin_size"] = t;
                     j["twin_ms_measured"] = tm_small;
                     j["twin_ms_scaled_by"] = scale;
                     if (cfg.twin_reps > 0)
                       j["twin_same_as_kernel_at_twin_size"] = cv::norm(twin.image, small_kernel.image, cv::NORM_INF) == 0.0;
                     else
                       j["twin_same_as_kernel_at_twin_size"] = nullptr;  // twin not run
                     j["tiling_share"] = last.tilingShare(ex.size());
                     return j;
                   }});
  // The anchor comparison of issue 3 item 7 (sizes are fixed by the protocol: run once).
  for (const std::string method : {"quilt", "optimize"})
    cases.push_back({"synth_anchor_" + method, [method](cl::Context& ctx, int n, const BenchConfig& cfg) {
                       if (!cfg.sizes.empty() && n != cfg.sizes.front()) return nlohmann::json{};
                       return anchorRun(ctx, method);
                     }});
  return cases;
}

}  // namespace retex::bench
