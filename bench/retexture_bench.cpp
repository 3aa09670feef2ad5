// Benchmarks for lib/pipelines/retexture: the whole image retexturing of an n x n photo
// (analytic folded sheet, shape-from-shading; `--sizes 1024` is the 1-Mpx case) with the
// Poisson refinement on lib/solve's OpenCL multigrid ("kernel") against the same pipeline
// with the Eigen direct solve ("twin"), and applying a texture to a saved UV field.
#include <chrono>
#include <filesystem>

#include "bench.h"
#include "pipelines/retexture/retexture.h"
#include "pipelines/retexture/scenes.h"  // tests/pipelines/retexture (analytic ground-truth scenes)

namespace retex::bench {

namespace {

namespace rt = retexture;

test::Scene benchScene(int n) {
  test::SceneSpec s = test::weaklyTextured(test::SceneSpec{});
  s.kind = test::SurfaceKind::Fold;
  s.width = s.height = n;
  s.wavelength = n / 3.0;
  s.amplitude = n / 20.0;
  s.roi_margin = n / 16.0;
  s.hole = true;
  return test::renderScene(s);
}

double wallMs(const std::function<void()>& fn) {
  const auto a = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
}

}  // namespace

std::vector<Case> retextureCases() {
  std::vector<Case> cases;
  cases.push_back({"retexture_image", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     const test::Scene sc = benchScene(n);
                     const cv::Mat tex = test::stripeTexture();
                     rt::RetextureOptions mg;
                     rt::RetextureOptions direct = mg;
                     direct.poisson.use_multigrid = false;
                     rt::UvFieldResult r;
                     (void)rt::computeUvField(ctx, sc.image, sc.roi, cv::Mat(), mg);  // warm-up: kernel builds
                     std::vector<double> t;
                     for (int i = 0; i < std::max(1, cfg.twin_reps); ++i)
                       t.push_back(wallMs([&] {
                         r = rt::computeUvField(ctx, sc.image, sc.roi, cv::Mat(), mg);
                         (void)rt::applyTexture(ctx, sc.image, r.field, tex, mg);
                       }));
                     std::sort(t.begin(), t.end());
                     rt::UvFieldResult rd;
                     const double twin = wallMs([&] {
                       rd = rt::computeUvField(ctx, sc.image, sc.roi, cv::Mat(), direct);
                       (void)rt::applyTexture(ctx, sc.image, rd.field, tex, direct);
                     });
                     auto j = record("retexture_image", n, n, 3, ctx, t[t.size() / 2], twin, 0, 0);
                     j["kernel"] = "whole pipeline, Poisson on " + r.poisson.solver;
                     j["twin"] = "whole pipeline, Poisson on " + rd.poisson.solver;
                     j["roi_pixels"] = cv::countNonZero(sc.roi);
                     j["mesh_vertices"] = r.mesh.vertices.size();
                     j["newton_steps"] = r.parameterize.iterations;
                     j["poisson_cycles"] = r.poisson.cycles;
                     j["poisson_relative_residual"] = r.poisson.relative_residual;
                     j["coverage"] = r.coverage;
                     j["stage_ms"] = r.timings_ms;
                     j["twin_stage_ms"] = rd.timings_ms;
                     return j;
                   }});
  cases.push_back({"retexture_apply_uv", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     const test::Scene sc = benchScene(n);
                     const cv::Mat tex = test::stripeTexture();
                     rt::RetextureOptions opt;
                     opt.texture_scale = 1.5;
                     const auto dir = std::filesystem::temp_directory_path() / "retex_bench_uv";
                     std::filesystem::create_directories(dir);
                     const std::string path = (dir / "uv.exr").string();
                     rt::saveUvField(path, sc.uv);  // the true field stands in for a computed one
                     (void)rt::applyTexture(ctx, sc.image, sc.uv, tex, opt);  // warm-up
                     cv::Mat field;
                     // At least once: the kernel needs the field (--twin-reps 0 still loads it).
                     const double load = medianMs(std::max(1, cfg.twin_reps), [&] { field = rt::loadUvField(path, sc.uv.size(), "--uv"); });
                     const double apply = medianMs(cfg.reps, [&] { (void)rt::applyTexture(ctx, sc.image, field, tex, opt); });
                     const double sample = medianMs(cfg.reps, [&] { (void)rt::sampleTexture(tex, field, 1.5); });
                     std::filesystem::remove_all(dir);
                     auto j = record("retexture_apply_uv", n, n, 3, ctx, apply, load + apply, 0, 0);
                     j["kernel"] = "applyTexture (sampling + YCbCr lighting transfer on the device)";
                     j["twin"] = "read the EXR field + applyTexture";
                     j["load_exr_ms"] = load;
                     j["sample_texture_ms"] = sample;
                     return j;
                   }});
  return cases;
}

}  // namespace retex::bench
