// Benchmarks for lib/geom: the rasterizer (kernel passes vs the C++ twin), the shading
// basis (100 lights with shadow maps) and textured rendering.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>

#include "bench.h"
#include "geom/raster.h"
#include "geom/shading.h"
#include "geom/textured.h"
#include "geom/views.h"
#include "geom/mesh_fixtures.h"
#include "io/mesh_io.h"

namespace retex::bench {

namespace {

// Device ms of every launch whose kernel name starts with one of `prefixes` made by `fn`.
double deviceMs(cl::Context& ctx, const std::vector<std::string>& prefixes, const std::function<void()>& fn) {
  auto& prof = ctx.profiler();
  const bool was = prof.enabled();
  prof.setEnabled(true);
  auto total = [&] {
    double ms = 0;
    for (const auto& [name, e] : prof.totals())
      for (const auto& p : prefixes)
        if (name.rfind(p, 0) == 0) ms += e.total_ms;
    return ms;
  };
  const double before = total();
  fn();
  ctx.finish();
  const double after = total();
  prof.setEnabled(was);
  return after - before;
}

// Device ms of every raster_* launch made by `fn`, from the Context's profiler.
double rasterDeviceMs(cl::Context& ctx, const std::function<void()>& fn) { return deviceMs(ctx, {"raster_"}, fn); }

double medianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

nlohmann::json rasterCase(const std::string& name, cl::Context& ctx, const io::Mesh& mesh, int n,
                          const BenchConfig& cfg, const geom::RasterOptions& ro = {}) {
  const auto corners = geom::flattenCorners(mesh);
  const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
  geom::ViewOptions vo;
  vo.width = vo.height = n;
  const geom::Camera cam = geom::viewCamera(mesh, 3, vo);
  (void)geom::rasterize(dmesh, cam, ro);  // warm-up: program build
  ctx.finish();
  std::vector<double> k;
  for (int i = 0; i < cfg.reps; ++i) k.push_back(rasterDeviceMs(ctx, [&] { (void)geom::rasterize(dmesh, cam, ro); }));
  const double tm = medianMs(cfg.twin_reps, [&] { (void)geom::ref::rasterize(corners, cam); });
  auto j = record(name, n, n, 1, ctx, medianOf(k), tm, 0, 0);
  j["triangles"] = mesh.faceCount();
  j["covered_pixels"] = geom::ref::rasterize(corners, cam).coveredPixels();
  j["int64_atomics"] = ro.int64_atomics;
  return j;
}

// The 100-light shading basis (shadow maps 1024²) of a mesh at n x n: device time of every
// raster_* and shade_* launch, wall time of the whole call, and the twin's wall time.
nlohmann::json shadingCase(const std::string& name, cl::Context& ctx, const io::Mesh& mesh, int n,
                           const BenchConfig& cfg) {
  const auto corners = geom::flattenCorners(mesh);
  const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
  geom::ViewOptions vo;
  vo.width = vo.height = n;
  const geom::Camera cam = geom::viewCamera(mesh, 3, vo);
  geom::ShadingOptions so;  // 100 directional lights, shadows, 1024² shadow maps
  (void)geom::renderShadingBasis(ctx, dmesh, cam, so);  // warm-up: program builds
  ctx.finish();
  std::vector<double> k, wall;
  geom::ShadingBasis basis;
  for (int i = 0; i < std::max(1, cfg.reps / 5); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    k.push_back(deviceMs(ctx, {"raster_", "shade_"}, [&] { basis = geom::renderShadingBasis(ctx, dmesh, cam, so); }));
    wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  const double tm = medianMs(1, [&] { (void)geom::ref::renderShadingBasis(corners, cam, so); });
  auto j = record(name, n, n, 1, ctx, medianOf(k), tm, 0, 0);
  j["triangles"] = mesh.faceCount();
  j["lights"] = so.lights;
  j["shadow_map_size"] = so.shadow_map_size;
  j["wall_ms"] = medianOf(wall);
  j["black_images"] = basis.blackCount();
  return j;
}

// Textured rendering (headlight) of a mesh with UVs at n x n with a 1024² texture.
nlohmann::json texturedCase(const std::string& name, cl::Context& ctx, const io::Mesh& mesh, int n,
                            const BenchConfig& cfg) {
  const auto corners = geom::flattenCorners(mesh);
  const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
  geom::ViewOptions vo;
  vo.width = vo.height = n;
  const geom::Camera cam = geom::viewCamera(mesh, 3, vo);
  cv::Mat tex(1024, 1024, CV_32FC3);
  cv::randu(tex, 0.0f, 1.0f);
  (void)geom::renderTextured(ctx, dmesh, cam, tex);
  ctx.finish();
  std::vector<double> k;
  for (int i = 0; i < cfg.reps; ++i)
    k.push_back(deviceMs(ctx, {"raster_", "textured_"}, [&] { (void)geom::renderTextured(ctx, dmesh, cam, tex); }));
  const double tm = medianMs(cfg.twin_reps, [&] { (void)geom::ref::renderTextured(corners, cam, tex); });
  auto j = record(name, n, n, 4, ctx, medianOf(k), tm, 0, 0);
  j["triangles"] = mesh.faceCount();
  return j;
}

std::optional<std::filesystem::path> benchDataDir() {
  if (const char* env = std::getenv("RETEX_DATA_DIR"); env && *env) return std::filesystem::path(env);
  std::filesystem::path p = std::filesystem::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data";
  if (std::filesystem::is_directory(p)) return p;
  return std::nullopt;
}

}  // namespace

// A 1M-triangle torus (500 x 1000 quads), built once for every case that uses it.
const io::Mesh& torus1m() {
  static const io::Mesh torus = test::sphereMesh(500, 1000, 1.0f, 0.35f);
  return torus;
}

std::vector<Case> geomCases() {
  std::vector<Case> cases;
  // A 1M-triangle torus (500 x 1000 quads), built once.
  cases.push_back({"raster_torus_1m", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     return rasterCase("raster_torus_1m", ctx, torus1m(), n, cfg);
                   }});
  // The same with the one-pass 64-bit atomic z-buffer (RasterOptions::int64_atomics), for comparison.
  cases.push_back({"raster_torus_1m_int64", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     geom::RasterOptions ro;
                     ro.int64_atomics = true;
                     return rasterCase("raster_torus_1m_int64", ctx, torus1m(), n, cfg, ro);
                   }});
  cases.push_back({"raster_real_mesh", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     const auto data = benchDataDir();
                     const auto path = data ? *data / "meshes/morse_furniture/IKEA_chair_PELLO.obj" : std::filesystem::path();
                     if (!data || !std::filesystem::exists(path))
                       return nlohmann::json{{"name", "raster_real_mesh"}, {"skipped", "shared data not found"}};
                     static const io::Mesh mesh = io::readMesh(path);
                     auto j = rasterCase("raster_real_mesh", ctx, mesh, n, cfg);
                     j["mesh"] = "IKEA_chair_PELLO.obj";
                     return j;
                   }});
  // Shading basis: 100 lights on a 100k-triangle torus (158 x 316 quads = 99,856 triangles).
  cases.push_back({"shading_basis_torus_100k", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     static const io::Mesh torus = test::sphereMesh(158, 316, 1.0f, 0.35f);
                     return shadingCase("shading_basis_torus_100k", ctx, torus, n, cfg);
                   }});
  cases.push_back({"textured_torus_100k", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     static const io::Mesh torus = test::sphereMesh(158, 316, 1.0f, 0.35f);
                     return texturedCase("textured_torus_100k", ctx, torus, n, cfg);
                   }});
  return cases;
}

}  // namespace retex::bench
