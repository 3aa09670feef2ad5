// Pixel-based synthesis (lib/synth/pixel.h): the two sizes, isotropic and with a
// control map, kernel (whole pixelSynth call, wall time) vs the C++ twin, and the BDS
// quality figures on the real textures (2x upscale, default options).
//   retex-bench --filter pixel --sizes 1 --reps 1 --twin-reps 1
#include <chrono>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "bench.h"
#include "synth/metrics.h"
#include "synth/pixel.h"
#include "synth/synth_support.h"

namespace retex::bench {

namespace {

double wallMs(const std::function<void()>& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Radial control map of an n x n exemplar and a linear ramp for the target.
void controls(int n, cv::Size target, PixelSynthInputs& in) {
  in.exemplar_control.create(n, n, CV_32FC1);
  const float c = 0.5f * float(n - 1);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      in.exemplar_control.at<float>(y, x) = std::min(1.0f, std::hypot(float(x) - c, float(y) - c) / (1.4143f * c));
  in.target_control.create(target, CV_32FC1);
  for (int y = 0; y < target.height; ++y)
    for (int x = 0; x < target.width; ++x)
      in.target_control.at<float>(y, x) = float(x) / float(std::max(1, target.width - 1));
}

nlohmann::json runCase(cl::Context& ctx, const std::string& name, int out, int ex_side, bool control,
                       const BenchConfig& cfg, int twin_side) {
  const cv::Mat ex = test::generatedTexture({ex_side, ex_side}, 1);
  PixelSynthInputs in;
  if (control) controls(ex_side, {out, out}, in);
  const PixelSynthOptions o;
  {
    Rng warm(1);  // program build / cache load
    pixelSynth(ctx, ex, {out, out}, o, warm, in);
  }
  const double kernel_ms = medianMs(cfg.reps, [&] {
    Rng rng(1);
    pixelSynth(ctx, ex, {out, out}, o, rng, in);
  });
  // The twin at twin_side (scaled by the pixel ratio when smaller than the output).
  PixelSynthInputs tin;
  if (control) controls(ex_side, {twin_side, twin_side}, tin);
  const double twin_raw = medianMs(cfg.twin_reps, [&] {
    Rng rng(1);
    ref::pixelSynth(ex, {twin_side, twin_side}, o, rng, tin);
  });
  const double scale = double(out) * out / (double(twin_side) * twin_side);
  nlohmann::json j = record(name, out, out, 3, ctx, kernel_ms, twin_raw * scale, 0, 0);
  j["exemplar"] = ex_side;
  j["control"] = control;
  j["twin_size"] = twin_side;
  j["twin_ms_scaled_by"] = scale;
  return j;
}

}  // namespace

std::vector<Case> pixelCases() {
  std::vector<Case> cases;
  cases.push_back({"pixel_300_from_128", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     return runCase(ctx, "pixel_300_from_128", 300, 128, false, cfg, 300);
                   }});
  cases.push_back({"pixel_300_from_128_control", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     return runCase(ctx, "pixel_300_from_128_control", 300, 128, true, cfg, 300);
                   }});
  cases.push_back({"pixel_1024_from_256", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     return runCase(ctx, "pixel_1024_from_256", 1024, 256, false, cfg, 512);
                   }});
  cases.push_back({"pixel_1024_from_256_control", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     return runCase(ctx, "pixel_1024_from_256_control", 1024, 256, true, cfg, 512);
                   }});
  // Quality: BDS of a 2x upscale of every real texture at short side n (sizes = 96, 128, 192).
  cases.push_back({"pixel_quality", [](cl::Context& ctx, int n, const BenchConfig&) -> nlohmann::json {
                     const std::filesystem::path data = std::filesystem::path(RETEX_BENCH_SOURCE_DIR) / ".." / "shared" / "data";
                     if (!std::filesystem::exists(data / "textures")) return nullptr;
                     double sum = 0, worst_share = 0, ms = 0;
                     int count = 0;
                     nlohmann::json per = nlohmann::json::object();
                     for (const auto& [name, tex] : test::realTextures(data, n)) {
                       Rng rng(1);
                       PixelSynthResult r;
                       ms += wallMs([&] { r = pixelSynth(ctx, tex, {2 * tex.cols, 2 * tex.rows}, {}, rng); });
                       const BdsResult b = bidirectionalSimilarity(ctx, r.image, tex);
                       per[name] = {{"bds", b.bds}, {"tiling_share", b.tiling_share}};
                       sum += b.bds;
                       worst_share = std::max(worst_share, b.tiling_share);
                       ++count;
                     }
                     if (count == 0) return nullptr;
                     return nlohmann::json{{"name", "pixel_quality"},
                                           {"short_side", n},
                                           {"textures", count},
                                           {"device", ctx.info().name},
                                           {"mean_bds", sum / count},
                                           {"max_tiling_share", worst_share},
                                           {"mean_synth_ms", ms / count},
                                           {"per_texture", per}};
                   }});
  return cases;
}

}  // namespace retex::bench
