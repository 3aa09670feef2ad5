// Benchmarks for lib/geom: the rasterizer (kernel passes vs the C++ twin).
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>

#include "bench.h"
#include "geom/raster.h"
#include "geom/views.h"
#include "geom/mesh_fixtures.h"
#include "io/mesh_io.h"

namespace retex::bench {

namespace {

// Device ms of every raster_* launch made by `fn`, from the Context's profiler.
double rasterDeviceMs(cl::Context& ctx, const std::function<void()>& fn) {
  auto& prof = ctx.profiler();
  const bool was = prof.enabled();
  prof.setEnabled(true);
  auto total = [&] {
    double ms = 0;
    for (const auto& [name, e] : prof.totals())
      if (name.rfind("raster_", 0) == 0) ms += e.total_ms;
    return ms;
  };
  const double before = total();
  fn();
  ctx.finish();
  const double after = total();
  prof.setEnabled(was);
  return after - before;
}

double medianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

nlohmann::json rasterCase(const std::string& name, cl::Context& ctx, const io::Mesh& mesh, int n,
                          const BenchConfig& cfg) {
  const auto corners = geom::flattenCorners(mesh);
  const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
  geom::ViewOptions vo;
  vo.width = vo.height = n;
  const geom::Camera cam = geom::viewCamera(mesh, 3, vo);
  (void)geom::rasterize(dmesh, cam);  // warm-up: program build
  ctx.finish();
  std::vector<double> k;
  for (int i = 0; i < cfg.reps; ++i) k.push_back(rasterDeviceMs(ctx, [&] { (void)geom::rasterize(dmesh, cam); }));
  const double tm = medianMs(cfg.twin_reps, [&] { (void)geom::ref::rasterize(corners, cam); });
  auto j = record(name, n, n, 1, ctx, medianOf(k), tm, 0, 0);
  j["triangles"] = mesh.faceCount();
  j["covered_pixels"] = geom::ref::rasterize(corners, cam).coveredPixels();
  return j;
}

std::optional<std::filesystem::path> benchDataDir() {
  if (const char* env = std::getenv("RETEX_DATA_DIR"); env && *env) return std::filesystem::path(env);
  std::filesystem::path p = std::filesystem::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data";
  if (std::filesystem::is_directory(p)) return p;
  return std::nullopt;
}

}  // namespace

std::vector<Case> geomCases() {
  std::vector<Case> cases;
  // A 1M-triangle torus (500 x 1000 quads), built once.
  cases.push_back({"raster_torus_1m", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     static const io::Mesh torus = test::sphereMesh(500, 1000, 1.0f, 0.35f);
                     return rasterCase("raster_torus_1m", ctx, torus, n, cfg);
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
  return cases;
}

}  // namespace retex::bench
