// Shape diameter function and its segmentation (lib/geom/sdf, sdf_segment): the kernel path
// against the twin, the values on a generated dumbbell, the building blocks (robust mean,
// mixture, alpha-expansion, Rand index), and the agreement with CGAL 5.5's sdf_values and
// segmentation_from_sdf_values (the reference) on the dumbbell and meshes of ../shared/data.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>

#include "core/error.h"
#include "core/rng.h"
#include "geom/sdf.h"
#include "geom/sdf_segment.h"
#include "io/mesh_io.h"
#include "sdf_cgal.h"
#include "mesh_fixtures.h"
#include "sdf_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Faces of the dumbbell whose centroid z lies in [lo, hi].
std::vector<int> facesInZ(const io::Mesh& m, double lo, double hi) {
  std::vector<int> out;
  for (auto f : m.tri.faces()) {
    double z = 0;
    for (auto v : m.tri.fv_range(f)) z += m.tri.point(v)[2] / 3.0;
    if (z >= lo && z <= hi) out.push_back(f.idx());
  }
  return out;
}

std::vector<double> toDouble(const std::vector<float>& v) { return {v.begin(), v.end()}; }

}  // namespace

TEST_CASE("sdf: device rays match the twin", "[kernel][geom]") {
  cl::Context& ctx = testContext();
  // Face counts: 1 triangle (no hit: every face missing), an odd count, a larger mesh.
  io::MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  d.addFace({0, 1, 2});
  const io::Mesh single = io::buildMesh(d, {}, "one");
  for (const io::Mesh* m : {&single}) {
    const geom::ShapeDiameter k = geom::shapeDiameter(ctx, *m), r = geom::ref::shapeDiameter(*m);
    CHECK(k.missing == 1);
    CHECK(r.missing == 1);
    CHECK(k.values == std::vector<float>{0.0f});
  }
  for (int rings : {9, 40}) {
    const io::Mesh m = dumbbellMesh(rings, rings / 2 + 1);
    geom::SdfOptions o;
    o.rays = rings == 9 ? 7 : 30;
    o.max_rays_per_launch = 1024;  // several launches
    const geom::ShapeDiameter k = geom::shapeDiameter(ctx, m, o), r = geom::ref::shapeDiameter(m, o);
    CAPTURE(m.faceCount(), o.rays, ctx.info().label());
    REQUIRE(k.raw.size() == m.faceCount());
    CHECK(k.rays_cast == r.rays_cast);
    CHECK(k.missing == r.missing);
    // Tolerance: the hits agree to 1e-5 relative (raycast test), the statistics are the same code.
    double worst = 0;
    for (size_t f = 0; f < k.raw.size(); ++f)
      worst = std::max(worst, std::abs(double(k.raw[f]) - r.raw[f]) / std::max(1e-3, double(r.raw[f])));
    for (size_t f = 0; f < k.values.size(); ++f) worst = std::max(worst, std::abs(double(k.values[f]) - r.values[f]));
    CAPTURE(worst);
    CHECK(worst < 1e-4);
  }
}

TEST_CASE("sdf: the dumbbell's balls are thicker than its bar", "[geom]") {
  const io::Mesh m = dumbbellMesh(48, 24, 0.3);
  const geom::ShapeDiameter s = geom::ref::shapeDiameter(m);
  std::vector<double> ball, bar;
  for (int f : facesInZ(m, 0.7, 1.3)) ball.push_back(s.raw[size_t(f)]);
  for (int f : facesInZ(m, 2.5, 3.5)) bar.push_back(s.raw[size_t(f)]);
  CAPTURE(median(ball), median(bar), s.missing);
  // A sphere of radius 1: a ray at angle t to the inward normal crosses 2 cos t, over a 120°
  // cone between 1 and 2; the bar (radius 0.3) well under 1.
  CHECK(median(ball) > 1.2);
  CHECK(median(ball) < 2.0);
  CHECK(median(bar) < 0.8);
  CHECK(median(bar) > 0.3);
  CHECK(s.missing == 0);
  for (float v : s.values) CHECK((v >= 0 && v <= 1));
}

TEST_CASE("sdf: robust mean drops outliers and weights by inverse angle", "[geom]") {
  // Median 1; the 10 is beyond one deviation and dropped.
  CHECK(geom::detail::robustSdf({1, 1, 1, 1, 10}, {1, 1, 1, 1, 1}, 1.0) == Approx(1.0));
  // Weights: 1 with weight 2, 2 with weight 1 -> (2 + 2) / 3.
  CHECK(geom::detail::robustSdf({1, 2}, {2, 1}, 5.0) == Approx(4.0 / 3.0));
  // CGAL's rule: median 2, MAD 1; 6 lies beyond 1.5 MAD.
  CHECK(geom::detail::robustSdf({1, 2, 3, 6}, {1, 1, 1, 1}, 1.0, true) == Approx(2.0));
  CHECK(geom::detail::robustSdf({}, {}, 1.0) == -1);
  CHECK(geom::detail::robustSdf({3}, {0.2}, 1.0) == 3);
  std::vector<double> dirs, theta, weight;
  for (auto sampling : {geom::SdfSampling::paper, geom::SdfSampling::cgal}) {
    geom::SdfOptions o;
    o.sampling = sampling;
    geom::detail::sdfCone(o, dirs, theta, weight);
    REQUIRE(theta.size() == 30);
    for (size_t i = 0; i < theta.size(); ++i) {
      const double z = dirs[i * 3 + 2];
      CHECK(std::acos(z) == Approx(theta[i]).margin(1e-7));  // the stated angle is the ray's
      CHECK(theta[i] <= 60.0 * CV_PI / 180 + 1e-9);            // inside the 120° cone
      CHECK(weight[i] == Approx(sampling == geom::SdfSampling::paper ? 1 / theta[i] : 1.0));
    }
  }
}

TEST_CASE("sdf: mixture, alpha-expansion and Rand index", "[geom]") {
  // Two separated clusters.
  Rng rng(3);
  std::vector<double> x;
  for (int i = 0; i < 400; ++i) x.push_back(0.2 + 0.02 * rng.normal());
  for (int i = 0; i < 200; ++i) x.push_back(0.7 + 0.05 * rng.normal());
  const geom::GaussianMixture1d g = geom::fitGaussianMixture1d(x, 2, 200, 1e-8, 3, 1);
  REQUIRE(g.mean.size() == 2);
  CHECK(g.mean[0] == Approx(0.2).margin(0.01));
  CHECK(g.mean[1] == Approx(0.7).margin(0.02));
  CHECK(g.weight[0] == Approx(2.0 / 3.0).margin(0.02));
  CHECK(g.sigma[1] == Approx(0.05).margin(0.01));
  // k above the distinct values is clamped.
  CHECK(geom::fitGaussianMixture1d({1, 1, 2}, 5, 10, 0, 1, 0).mean.size() == 2);
  // Alpha-expansion against exhaustive search on small random Potts problems: never above
  // twice the optimum (Boykov et al.'s bound) and never above the start.
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 6, k = 3;
    std::vector<double> cost(static_cast<size_t>(n * k));
    for (double& c : cost) c = rng.uniformDouble() * 4;
    std::vector<std::pair<int, int>> edges;
    std::vector<double> w;
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b)
        if (rng.uniformDouble() < 0.5) edges.emplace_back(a, b), w.push_back(rng.uniformDouble() * 3);
    double best = 1e300;
    std::vector<int> lab(static_cast<size_t>(n));
    for (int code = 0; code < 729; ++code) {
      for (int i = 0, c = code; i < n; ++i, c /= 3) lab[size_t(i)] = c % 3;
      best = std::min(best, geom::pottsEnergy(cost, k, edges, w, lab));
    }
    std::vector<int> start(size_t(n), 0);
    const double e0 = geom::pottsEnergy(cost, k, edges, w, start);
    const double e = geom::alphaExpansion(cost, k, edges, w, start, 10);
    CAPTURE(trial, best, e, e0);
    CHECK(e == Approx(geom::pottsEnergy(cost, k, edges, w, start)));
    CHECK(e <= e0 + 1e-12);
    CHECK(e >= best - 1e-9);
    CHECK(e <= 2 * best + 1e-9);
  }
  CHECK(geom::randIndex({0, 0, 1, 1}, {5, 5, 7, 7}) == 1.0);
  CHECK(geom::randIndex({0, 0, 1, 1}, {0, 1, 0, 1}) == Approx(2.0 / 6.0));
  CHECK(geom::randIndex({3}, {4}) == 1.0);
}

TEST_CASE("sdf: the dual graph welds vertices by position", "[geom]") {
  // cubeMesh has 4 vertices per side: its sides share no vertex, yet they are neighbours.
  const io::Mesh cube = cubeMesh(0.5f);
  const auto edges = geom::detail::weldedFaceEdges(cube);
  CHECK(edges.size() == 18);  // 12 cube edges + 6 diagonals
  for (int v : geom::detail::faceNeighbours(cube)) CHECK(v >= 0);
  const geom::FaceGraph g = geom::sdfFaceGraph(cube, 0.26, 0.08);
  int convex90 = 0, flat = 0;
  for (double t : g.dihedral_deg) {
    if (std::abs(t + 90) < 1e-3) ++convex90;  // CGAL's sign: negative = convex
    if (std::abs(std::abs(t) - 180) < 1e-3) ++flat;
  }
  CHECK(convex90 == 12);
  CHECK(flat == 6);
  // A flat edge is dearer to cut than a convex right angle: -log(5e-6) vs -log(0.5 * 0.08), times 26.
  for (size_t i = 0; i < g.weight.size(); ++i)
    CHECK(g.weight[i] == Approx(26 * -std::log(std::abs(g.dihedral_deg[i]) > 179 ? 5e-6 : 0.04)).epsilon(1e-6));
}

TEST_CASE("sdf: segmentation splits the dumbbell into balls and bar", "[geom]") {
  cl::Context& ctx = testContext();
  const io::Mesh m = dumbbellMesh(48, 24, 0.3);
  const geom::SdfSegmentation s = geom::segmentBySdf(ctx, m);
  const std::vector<int> b1 = facesInZ(m, 0.6, 1.4), b2 = facesInZ(m, 4.6, 5.4), bar = facesInZ(m, 2.5, 3.5);
  auto majority = [&](const std::vector<int>& faces) {
    std::map<int, int> votes;
    for (int f : faces) ++votes[s.segment[size_t(f)]];
    return std::max_element(votes.begin(), votes.end(), [](auto& a, auto& b) { return a.second < b.second; })->first;
  };
  CAPTURE(s.segments, s.mixture.mean.size(), s.energy_initial, s.energy_final, s.sweeps);
  CHECK(s.segments >= 3);
  CHECK(s.energy_final <= s.energy_initial);
  const int s1 = majority(b1), s2 = majority(b2), sb = majority(bar);
  CHECK(s1 != s2);
  CHECK(s1 != sb);
  CHECK(s2 != sb);
  // The parts of the segmented mesh are the segments.
  const io::Mesh p = geom::meshWithSegments(m, s.segment, s.segments);
  CHECK(p.partCount() == s.segments);
  CHECK(p.part_names[0] == "sdf_0");
  for (auto f : p.tri.faces()) CHECK(p.partOf(f) == s.segment[size_t(f.idx())]);
}

TEST_CASE("sdf: bad options and inputs", "[geom]") {
  geom::SdfOptions o;
  o.cone_angle_deg = 180;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("cone_angle_deg"));
  o = {};
  o.rays = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("rays"));
  o = {};
  o.outlier_deviations = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("outlier_deviations"));
  geom::SdfSegmentOptions so;
  so.clusters = 0;
  CHECK_THROWS_WITH(so.check(), Catch::Contains("clusters"));
  so = {};
  so.lambda = -1;
  CHECK_THROWS_WITH(so.check(), Catch::Contains("lambda"));
  so = {};
  so.convex_factor = 0;
  CHECK_THROWS_WITH(so.check(), Catch::Contains("convex_factor"));
  so = {};
  so.log_alpha = 0;
  CHECK_THROWS_WITH(so.check(), Catch::Contains("log_alpha"));
  CHECK_THROWS_AS(geom::ref::shapeDiameter(io::Mesh{}), InvalidInput);
  CHECK_THROWS_WITH(geom::segmentBySdf(testContext(), io::Mesh{}), Catch::Contains("no faces"));
}

// The reference: CGAL 5.5 with the same cone, ray count, clusters and lambda.
TEST_CASE("sdf: agreement with CGAL's sdf_values and segmentation_from_sdf_values", "[geom][cgal]") {
  cl::Context& ctx = testContext();
  struct Sample {
    std::string name;
    io::Mesh mesh;
  };
  std::vector<Sample> meshes;
  meshes.push_back({"dumbbell", dumbbellMesh(48, 24, 0.3)});
  if (auto data = dataDir(); data && std::filesystem::exists(*data / "meshes")) {
    for (const char* rel : {"meshes/morse_cups/Cup_Blue.obj", "meshes/morse_furniture/IKEA_chair_PELLO.obj",
                            "meshes/assimp/spider.obj"})
      if (std::filesystem::exists(*data / rel)) meshes.push_back({rel, io::readMesh(*data / rel)});
  } else {
    WARN("SKIPPED (data meshes): shared data not found (meshes); set RETEX_DATA_DIR or place ../shared/data");
  }
  for (const Sample& s : meshes) {
    const geom::SdfSegmentOptions o;
    const geom::SdfSegmentation ours = geom::segmentBySdf(ctx, s.mesh, o);
    const CgalSdf ref = cgalSdfSegmentation(s.mesh, o.sdf.cone_angle_deg, o.sdf.rays, o.clusters, o.lambda);
    CAPTURE(s.name, s.mesh.faceCount(), ref.ok);
    if (!ref.ok) {
      WARN("CGAL could not take " << s.name << " as a Surface_mesh");
      continue;
    }
    const double r = pearson(toDouble(ours.sdf.values), ref.values);
    // CGAL's cone sampling, weights and outlier rule (SdfSampling::cgal, SdfOutliers::mad).
    geom::SdfOptions cg = o.sdf;
    cg.sampling = geom::SdfSampling::cgal;
    cg.outliers = geom::SdfOutliers::mad;
    const double r_cgal_rules = pearson(toDouble(geom::shapeDiameter(ctx, s.mesh, cg).values), ref.values);
    // Our segmentation of CGAL's own SDF values isolates the clustering + cut from the rays.
    geom::ShapeDiameter theirs;
    theirs.values.assign(ref.values.begin(), ref.values.end());
    const geom::SdfSegmentation on_cgal_sdf = geom::segmentFromSdf(s.mesh, theirs, o);
    const double ri = geom::randIndex(ours.segment, ref.segment);
    const double ri_same_sdf = geom::randIndex(on_cgal_sdf.segment, ref.segment);
    CAPTURE(r, r_cgal_rules, ri, ri_same_sdf, ours.segments, ref.segments, on_cgal_sdf.segments);
    WARN(s.name << ": SDF Pearson " << r << " (CGAL's sampling and outlier rule " << r_cgal_rules << "), Rand index " << ri
                << " (on CGAL's SDF " << ri_same_sdf << "), segments " << ours.segments << " vs CGAL " << ref.segments);
    // Bounds (measured: docs/colorize.md, bench/README.md): the paper's sampling, weights and
    // outlier rule correlate at 0.77 (the cup) to 0.997; with CGAL's rules at 0.97 or more;
    // the segmentations agree on most face pairs (0.88 to 1).
    CHECK(r >= 0.75);
    CHECK(r_cgal_rules >= 0.95);
    CHECK(ri >= 0.8);
    CHECK(ri_same_sdf >= 0.8);
    // On the mesh's own connectivity (CGAL's graph) instead of position-welded vertices.
    geom::SdfSegmentOptions un = o;
    un.sdf.weld_vertices = false;
    const double ri_unwelded = geom::randIndex(geom::segmentBySdf(ctx, s.mesh, un).segment, ref.segment);
    CAPTURE(ri_unwelded);
    CHECK(ri_unwelded >= 0.8);
  }
}

}  // namespace retex::test
