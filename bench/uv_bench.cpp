// Benchmarks for lib/geom's UV charting (host code, no kernel): wall time per stage
// (segment, parameterize, orient, pack, write) on ~100k-triangle meshes, median of
// --twin-reps runs, at an automatic texel scale whose atlas is about n texels wide.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>

#include "bench.h"
#include "core/summary.h"
#include "geom/mesh_fixtures.h"
#include "geom/uv_charts.h"
#include "io/mesh_io.h"

namespace retex::bench {

namespace {

// One midpoint subdivision (every triangle into four), parts kept.
io::Mesh subdivide(const io::Mesh& mesh) {
  io::MeshData d;
  d.part_names = mesh.part_names;
  const auto& tri = mesh.tri;
  for (auto v : tri.vertices()) d.positions.push_back(tri.point(v));
  std::map<std::pair<int, int>, int> mid;
  auto midpoint = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    const int id = int(d.positions.size());
    d.positions.push_back((d.positions[size_t(a)] + d.positions[size_t(b)]) * 0.5f);
    mid.emplace(key, id);
    return id;
  };
  for (auto f : tri.faces()) {
    int v[3], k = 0;
    for (auto h : tri.fh_range(f)) v[k++] = tri.to_vertex_handle(h).idx();
    const int ab = midpoint(v[0], v[1]), bc = midpoint(v[1], v[2]), ca = midpoint(v[2], v[0]);
    const int part = mesh.partOf(f);
    d.addFace({v[0], ab, ca}, part);
    d.addFace({ab, v[1], bc}, part);
    d.addFace({ca, bc, v[2]}, part);
    d.addFace({ab, bc, ca}, part);
  }
  return io::buildMesh(d, {}, "subdivided");
}

nlohmann::json uvCase(const std::string& name, const io::Mesh& mesh, int n, const BenchConfig& cfg) {
  geom::UvChartOptions o;
  o.auto_atlas_size = std::clamp(n, 16, 16384);
  std::map<std::string, std::vector<double>> stages;
  std::vector<double> total;
  geom::UvAtlas atlas;
  for (int r = 0; r < std::max(1, cfg.twin_reps); ++r) {
    io::Mesh m = mesh;
    Stopwatch sw;
    atlas = geom::computeUvCharts(m, o);
    total.push_back(sw.ms());
    for (const auto& [stage, ms] : atlas.timings_ms) stages[stage].push_back(ms);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  nlohmann::json st;
  for (const auto& [stage, v] : stages) st[stage] = median(v);
  return {{"name", name},
          {"device", "host"},
          {"atlas_target", n},
          {"triangles", mesh.faceCount()},
          {"charts", atlas.charts.size()},
          {"atlas_width", atlas.width},
          {"atlas_height", atlas.height},
          {"fill", atlas.fill},
          {"mean_angle_distortion", atlas.meanAngleDistortion()},
          {"mean_area_distortion", atlas.meanAreaDistortion()},
          {"flipped_faces", atlas.flippedFaces()},
          {"total_ms", median(total)},
          {"stage_ms", st}};
}

std::optional<std::filesystem::path> dataDir() {
  if (const char* env = std::getenv("RETEX_DATA_DIR"); env && *env) return std::filesystem::path(env);
  std::filesystem::path p = std::filesystem::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data";
  if (std::filesystem::is_directory(p)) return p;
  return std::nullopt;
}

}  // namespace

std::vector<Case> uvCases() {
  std::vector<Case> cases;
  // A torus of 158 x 316 quads: 99,856 triangles.
  cases.push_back({"uv_torus_100k", [](cl::Context&, int n, const BenchConfig& cfg) {
                     static const io::Mesh torus = test::sphereMesh(158, 316, 1.0f, 0.35f);
                     return uvCase("uv_torus_100k", torus, n, cfg);
                   }});
  // The PELLO chair (1,440 triangles) subdivided three times: 92,160 triangles.
  cases.push_back({"uv_chair_subdiv_92k", [](cl::Context&, int n, const BenchConfig& cfg) {
                     const auto data = dataDir();
                     const auto path =
                         data ? *data / "meshes/morse_furniture/IKEA_chair_PELLO.obj" : std::filesystem::path();
                     if (!data || !std::filesystem::exists(path))
                       return nlohmann::json{{"name", "uv_chair_subdiv_92k"}, {"skipped", "shared data not found"}};
                     static const io::Mesh mesh = subdivide(subdivide(subdivide(io::readMesh(path))));
                     return uvCase("uv_chair_subdiv_92k", mesh, n, cfg);
                   }});
  return cases;
}

}  // namespace retex::bench
