// Shape diameter function and its segmentation (lib/geom/sdf, sdf_segment; issue 23 item 4)
// side by side with CGAL 5.5's sdf_values and segmentation_from_sdf_values (the reference):
// time of the SDF by the ray-casting kernel, by its C++ twin and by CGAL; the agreement of the
// SDF values (Pearson, with and without the bilateral smoothing) and of the segmentations
// (Rand index); one line per mesh (a generated dumbbell and meshes of ../shared/data).
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>

#include "bench.h"
#include "geom/sdf.h"
#include "geom/sdf_segment.h"
#include "geom/sdf_cgal.h"
#include "geom/sdf_fixtures.h"
#include "io/mesh_io.h"

namespace retex::bench {

namespace {

namespace fs = std::filesystem;

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

std::vector<double> toDouble(const std::vector<float>& v) { return {v.begin(), v.end()}; }

nlohmann::json runMesh(cl::Context& ctx, const std::string& name, const io::Mesh& mesh, const BenchConfig& cfg) {
  nlohmann::json j;
  j["name"] = "sdf_" + name;
  j["faces"] = mesh.faceCount();
  j["device"] = ctx.info().name;
  geom::SdfSegmentOptions o;
  // The kernel path: the median of reps (the first run also builds the program).
  (void)geom::shapeDiameter(ctx, mesh, o.sdf);
  std::vector<double> total, cast, kern;
  geom::ShapeDiameter k;
  for (int r = 0; r < std::max(1, std::min(cfg.reps, 5)); ++r) {
    k = geom::shapeDiameter(ctx, mesh, o.sdf);
    total.push_back(k.total_ms);
    cast.push_back(k.cast_ms);
    kern.push_back(k.kernel_ms);
  }
  std::sort(kern.begin(), kern.end());
  j["kernel_ms"] = kern[kern.size() / 2];
  std::sort(total.begin(), total.end());
  std::sort(cast.begin(), cast.end());
  j["rays"] = k.rays_cast;
  j["kernel_sdf_ms"] = total[total.size() / 2];
  j["kernel_cast_ms"] = cast[cast.size() / 2];
  j["mrays_per_s_kernel"] = double(k.rays_cast) / (kern[kern.size() / 2] * 1e3);
  j["missing_faces"] = k.missing;
  if (cfg.twin_reps > 0) {
    const geom::ShapeDiameter t = geom::ref::shapeDiameter(mesh, o.sdf);
    j["twin_sdf_ms"] = t.total_ms;
    j["twin_cast_ms"] = t.cast_ms;
    double worst = 0;
    for (size_t f = 0; f < t.values.size(); ++f) worst = std::max(worst, std::abs(double(t.values[f]) - k.values[f]));
    j["kernel_vs_twin_max_abs"] = worst;
  } else {
    j["twin_sdf_ms"] = nullptr;
    j["twin_cast_ms"] = nullptr;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const geom::SdfSegmentation seg = geom::segmentFromSdf(mesh, k, o);
  j["segment_ms"] = msSince(t0);
  j["segments"] = seg.segments;
  const test::CgalSdf c = test::cgalSdfSegmentation(mesh, o.sdf.cone_angle_deg, o.sdf.rays, o.clusters, o.lambda);
  if (!c.ok) {
    j["cgal"] = "mesh not accepted by CGAL::Surface_mesh";
    return j;
  }
  j["cgal_sdf_ms"] = c.sdf_ms;
  j["cgal_segment_ms"] = c.segment_ms;
  j["cgal_segments"] = c.segments;
  j["pearson_sdf"] = test::pearson(toDouble(k.values), c.values);
  // The variants: without smoothing; CGAL's sampling and weights; and CGAL's outlier rule too.
  geom::SdfOptions v = o.sdf;
  v.smooth = false;
  j["pearson_sdf_unsmoothed"] = test::pearson(toDouble(geom::shapeDiameter(ctx, mesh, v).values), c.values);
  v = o.sdf;
  v.sampling = geom::SdfSampling::cgal;
  j["pearson_sdf_cgal_sampling"] = test::pearson(toDouble(geom::shapeDiameter(ctx, mesh, v).values), c.values);
  v.outliers = geom::SdfOutliers::mad;
  j["pearson_sdf_cgal_sampling_mad"] = test::pearson(toDouble(geom::shapeDiameter(ctx, mesh, v).values), c.values);
  v.smooth = false;
  j["pearson_sdf_cgal_sampling_mad_unsmoothed"] = test::pearson(toDouble(geom::shapeDiameter(ctx, mesh, v).values), c.values);
  j["rand_index"] = geom::randIndex(seg.segment, c.segment);
  geom::ShapeDiameter theirs;
  theirs.values.assign(c.values.begin(), c.values.end());
  j["rand_index_on_cgal_sdf"] = geom::randIndex(geom::segmentFromSdf(mesh, theirs, o).segment, c.segment);
  // The mesh's own connectivity (no welding), as CGAL's graph.
  geom::SdfSegmentOptions un = o;
  un.sdf.weld_vertices = false;
  const geom::SdfSegmentation us = geom::segmentBySdf(ctx, mesh, un);
  j["segments_unwelded"] = us.segments;
  j["rand_index_unwelded"] = geom::randIndex(us.segment, c.segment);
  j["pearson_sdf_unwelded"] = test::pearson(toDouble(us.sdf.values), c.values);
  j["speedup_vs_cgal"] = c.sdf_ms / total[total.size() / 2];
  return j;
}

}  // namespace

std::vector<Case> sdfCases() {
  std::vector<Case> cases;
  cases.push_back({"sdf_dumbbell", [](cl::Context& ctx, int n, const BenchConfig& cfg) -> nlohmann::json {
                     if (!cfg.sizes.empty() && n != cfg.sizes.front()) return nullptr;
                     return runMesh(ctx, "dumbbell", test::dumbbellMesh(96, 48), cfg);
                   }});
  for (const char* rel : {"morse_cups/Cup_Blue.obj", "morse_furniture/IKEA_chair_PELLO.obj", "assimp/spider.obj",
                          "morse_furniture/Stool.obj", "mujoco_mug/mug.obj"}) {
    const std::string name = fs::path(rel).stem().string();
    cases.push_back({"sdf_" + name, [rel, name](cl::Context& ctx, int n, const BenchConfig& cfg) -> nlohmann::json {
                       if (!cfg.sizes.empty() && n != cfg.sizes.front()) return nullptr;
                       const char* env = std::getenv("RETEX_DATA_DIR");
                       const fs::path data =
                           env ? fs::path(env) : fs::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data";
                       if (!fs::exists(data / "meshes" / rel)) return nullptr;
                       return runMesh(ctx, name, io::readMesh(data / "meshes" / rel), cfg);
                     }});
  }
  return cases;
}

}  // namespace retex::bench
