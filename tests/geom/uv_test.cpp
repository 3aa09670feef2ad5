// Tests of the per-part UV charts (lib/geom/uv_charts.h): developable meshes (plane, open
// cylinder, box) are unfolded without distortion, up maps to +v, the texel scale holds,
// charts do not overlap and keep their margin, UVs stay in [0, 1]; degenerate faces, empty
// parts, inconsistent winding and non-manifold edges have their defined behaviour; a real
// mesh gets bounded distortion and no flips.
#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>

#include "core/error.h"
#include "geom/uv_charts.h"
#include "io/export.h"
#include "io/mesh_io.h"
#include "mesh_fixtures.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

constexpr double kPi = 3.14159265358979323846;
using V2 = cv::Vec2d;
using V3 = cv::Vec3d;

// A w x h plane in the xy plane (normal +z) of nx x ny quads; `flip_every` > 0 reverses the
// winding of every flip_every-th triangle (inconsistent winding).
io::Mesh planeMesh(double w, double h, int nx, int ny, int flip_every = 0) {
  io::MeshData d;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) d.positions.push_back(OpenMesh::Vec3f(float(w * i / nx), float(h * j / ny), 0.f));
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  int t = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      for (std::vector<int> f : {std::vector<int>{id(i, j), id(i + 1, j), id(i + 1, j + 1)},
                                 std::vector<int>{id(i, j), id(i + 1, j + 1), id(i, j + 1)}}) {
        if (flip_every > 0 && ++t % flip_every == 0) std::swap(f[1], f[2]);
        d.addFace(f);
      }
  return io::buildMesh(d, {}, "plane");
}

// Open cylinder around the y axis: radius r, height h, `seg` segments, `rings` rings.
io::Mesh cylinderMesh(double r, double h, int seg, int rings) {
  io::MeshData d;
  for (int j = 0; j <= rings; ++j)
    for (int i = 0; i < seg; ++i) {
      const double a = 2 * kPi * i / seg;
      d.positions.push_back(OpenMesh::Vec3f(float(r * std::cos(a)), float(h * j / rings), float(r * std::sin(a))));
    }
  auto id = [&](int i, int j) { return j * seg + (i % seg); };
  for (int j = 0; j < rings; ++j)
    for (int i = 0; i < seg; ++i) {
      d.addFace({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      d.addFace({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
    }
  return io::buildMesh(d, {}, "cylinder");
}

// Closed box [0,sx]x[0,sy]x[0,sz], one part, shared corner vertices, n x n quads per side.
io::Mesh boxMesh(double sx, double sy, double sz, int n) {
  io::MeshData d;
  const double size[3] = {sx, sy, sz};
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      const int base = int(d.positions.size());
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
          OpenMesh::Vec3f p(0, 0, 0);
          p[axis] = float(side * size[axis]);
          p[u] = float(size[u] * i / n);
          p[v] = float(size[v] * j / n);
          d.positions.push_back(p);
        }
      auto id = [&](int i, int j) { return base + j * (n + 1) + i; };
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          std::vector<int> a{id(i, j), id(i + 1, j), id(i + 1, j + 1)}, b{id(i, j), id(i + 1, j + 1), id(i, j + 1)};
          if (side == 0) {  // outward winding
            std::swap(a[1], a[2]);
            std::swap(b[1], b[2]);
          }
          d.addFace(a);
          d.addFace(b);
        }
    }
  // Duplicate positions on the shared edges are welded by position inside computeUvCharts;
  // here they stay separate vertices (as a loader would give for a box exported per side).
  return io::buildMesh(d, {}, "box");
}

struct FaceUv {
  std::array<V3, 3> p;
  std::array<V2, 3> uv;  // in [0, 1]
};

std::vector<FaceUv> faceUvs(const io::Mesh& mesh) {
  std::vector<FaceUv> out;
  for (auto f : mesh.tri.faces()) {
    FaceUv fu;
    int k = 0;
    for (auto h : mesh.tri.fh_range(f)) {
      const auto& x = mesh.tri.point(mesh.tri.to_vertex_handle(h));
      const auto& t = mesh.tri.texcoord2D(h);
      fu.p[k] = V3(x[0], x[1], x[2]);
      fu.uv[k] = V2(t[0], t[1]);
      ++k;
    }
    out.push_back(fu);
  }
  return out;
}

// Maps a 3D direction lying in the face plane through the face's 3D -> texel map.
V2 mapDirection(const FaceUv& f, const V3& dir, int W, int H) {
  const V3 e1 = f.p[1] - f.p[0], e2 = f.p[2] - f.p[0];
  // Solve dir = a e1 + b e2 (least squares in 3D), then d = a t1 + b t2.
  const double g11 = e1.dot(e1), g12 = e1.dot(e2), g22 = e2.dot(e2);
  const double r1 = dir.dot(e1), r2 = dir.dot(e2), det = g11 * g22 - g12 * g12;
  const double a = (r1 * g22 - r2 * g12) / det, b = (g11 * r2 - g12 * r1) / det;
  const V2 t1((f.uv[1][0] - f.uv[0][0]) * W, (f.uv[1][1] - f.uv[0][1]) * H);
  const V2 t2((f.uv[2][0] - f.uv[0][0]) * W, (f.uv[2][1] - f.uv[0][1]) * H);
  return a * t1 + b * t2;
}

// Signed angle (degrees, counter-clockwise positive as atan2(x, y)) from +v to `dir` projected
// into the face plane and mapped to texels.
double mappedAngleDeg(const FaceUv& f, const V3& dir, int W, int H) {
  V3 n = (f.p[1] - f.p[0]).cross(f.p[2] - f.p[0]);
  n /= cv::norm(n);
  const V2 d = mapDirection(f, dir - dir.dot(n) * n, W, H);
  return std::atan2(d[0], d[1]) * 180 / kPi;
}

double faceArea3d(const FaceUv& f) { return 0.5 * cv::norm((f.p[1] - f.p[0]).cross(f.p[2] - f.p[0])); }
double faceAreaTexels(const FaceUv& f, int W, int H) {
  const V2 a((f.uv[1][0] - f.uv[0][0]) * W, (f.uv[1][1] - f.uv[0][1]) * H);
  const V2 b((f.uv[2][0] - f.uv[0][0]) * W, (f.uv[2][1] - f.uv[0][1]) * H);
  return 0.5 * std::abs(a[0] * b[1] - a[1] * b[0]);
}

// Independent overlap / margin check: rasterizes every UV triangle at one sample per texel
// (the centre shifted by a small odd offset, so samples do not fall on the axis-aligned and
// diagonal edges of generated meshes; strictly inside by 1e-7) into a W x H grid of chart ids. Returns the number
// of texels covered twice, and of texels closer than margin + 1 (Chebyshev) to another chart.
struct Coverage {
  size_t overlaps = 0, margin_violations = 0, covered = 0;
};

Coverage rasterizeAtlas(const io::Mesh& mesh, const geom::UvAtlas& atlas, int margin) {
  const int W = atlas.width, H = atlas.height;
  cv::Mat1i owner(H, W, -1);
  Coverage cov;
  int fi = 0;
  for (const FaceUv& f : faceUvs(mesh)) {
    const int chart = atlas.face_chart[size_t(fi++)];
    V2 t[3];
    for (int k = 0; k < 3; ++k) t[k] = V2(f.uv[k][0] * W, f.uv[k][1] * H);
    const double area2 = (t[1] - t[0])[0] * (t[2] - t[0])[1] - (t[1] - t[0])[1] * (t[2] - t[0])[0];
    if (std::abs(area2) < 1e-12) continue;
    const int x0 = std::max(0, int(std::floor(std::min({t[0][0], t[1][0], t[2][0]}))));
    const int x1 = std::min(W - 1, int(std::ceil(std::max({t[0][0], t[1][0], t[2][0]}))));
    const int y0 = std::max(0, int(std::floor(std::min({t[0][1], t[1][1], t[2][1]}))));
    const int y1 = std::min(H - 1, int(std::ceil(std::max({t[0][1], t[1][1], t[2][1]}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const V2 p(x + 0.5137, y + 0.4729);
        bool inside = true;
        for (int e = 0; e < 3 && inside; ++e) {
          const V2 a = t[e], b = t[(e + 1) % 3];
          const double cr = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
          inside = (area2 > 0 ? cr : -cr) / cv::norm(b - a) > 1e-7;
        }
        if (!inside) continue;
        if (owner(y, x) >= 0) ++cov.overlaps;
        owner(y, x) = chart;
        ++cov.covered;
      }
  }
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int c = owner(y, x);
      if (c < 0) continue;
      bool bad = false;
      for (int dy = -margin; dy <= margin && !bad; ++dy)
        for (int dx = -margin; dx <= margin && !bad; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
          bad = owner(yy, xx) >= 0 && owner(yy, xx) != c;
        }
      if (bad) ++cov.margin_violations;
    }
  return cov;
}

// The checks every result must pass: UVs in [0,1], every non-degenerate face in a chart,
// no flips, texel area matches 3D area x tpu^2, no overlap, margin kept.
void checkAtlas(const io::Mesh& mesh, const geom::UvAtlas& atlas, int margin, double area_rel_tol,
                double min_fill = 0.2) {
  REQUIRE(mesh.has_uvs);
  REQUIRE(atlas.width > 0);
  REQUIRE(atlas.height > 0);
  CAPTURE(atlas.width, atlas.height, atlas.charts.size(), atlas.texels_per_unit);
  size_t out_of_range = 0, flipped = 0, uncharted = 0;
  double a3 = 0, at = 0;
  const auto dist = geom::faceDistortions(mesh, atlas.width, atlas.height, atlas.texels_per_unit);
  int fi = 0;
  for (const FaceUv& f : faceUvs(mesh)) {
    for (const V2& q : f.uv)
      if (!(q[0] >= 0 && q[0] <= 1 && q[1] >= 0 && q[1] <= 1)) ++out_of_range;
    if (atlas.face_chart[size_t(fi)] < 0) {
      ++uncharted;
    } else {
      if (dist[size_t(fi)].sign * atlas.face_orientation[size_t(fi)] <= 0) ++flipped;
      a3 += faceArea3d(f);
      at += faceAreaTexels(f, atlas.width, atlas.height);
    }
    ++fi;
  }
  CHECK(out_of_range == 0);
  CHECK(flipped == 0);
  CHECK(uncharted == atlas.degenerate_faces);
  CHECK(atlas.flippedFaces() == 0);
  const double tpu = atlas.texels_per_unit;
  CHECK(at == Approx(a3 * tpu * tpu).epsilon(area_rel_tol));  // texel scale
  double chart_sum = 0;
  for (const auto& c : atlas.charts) chart_sum += c.area_uv;
  CHECK(chart_sum == Approx(at).epsilon(1e-4));
  const Coverage cov = rasterizeAtlas(mesh, atlas, margin);
  CHECK(cov.overlaps == 0);
  CHECK(cov.margin_violations == 0);
  if (min_fill > 0) CHECK(double(cov.covered) == Approx(at).epsilon(0.1));  // rasterized area agrees (few, large charts)
  CHECK(atlas.fill > min_fill);
  CHECK(atlas.fill <= 1.0);
}

// Largest angle (degrees) between the mapped direction and +v over faces with
// |n . up| <= cos(fallback) (using up) or the others (using forward), area-weighted fraction
// of faces within `tol`.
double maxUpError(const io::Mesh& mesh, const geom::UvAtlas& atlas, const V3& up, const V3& forward,
                  double fallback_deg = 15) {
  double worst = 0;
  for (const FaceUv& f : faceUvs(mesh)) {
    V3 n = (f.p[1] - f.p[0]).cross(f.p[2] - f.p[0]);
    if (cv::norm(n) == 0) continue;
    n /= cv::norm(n);
    const V3 dir = std::abs(n.dot(up)) > std::cos(fallback_deg * kPi / 180) ? forward : up;
    worst = std::max(worst, std::abs(mappedAngleDeg(f, dir, atlas.width, atlas.height)));
  }
  return worst;
}

}  // namespace

TEST_CASE("uv charts: a plane is one undistorted chart with up along +v", "[uv]") {
  io::Mesh mesh = planeMesh(2.0, 1.0, 20, 10);
  geom::UvChartOptions o;
  o.texels_per_unit = 100;
  o.margin = 3;
  const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
  REQUIRE(atlas.charts.size() == 1);
  const auto& c = atlas.charts[0];
  CHECK(c.faces == 400);
  CHECK(c.angle_distortion < 1e-4);
  CHECK(c.area_distortion < 1e-4);
  CHECK(c.stretch_max < 1.0 + 1e-3);
  CHECK(c.area_3d == Approx(2.0).epsilon(1e-6));
  CHECK(c.area_uv == Approx(2.0 * 100 * 100).epsilon(1e-6));
  // 200 x 100 texels of chart + 3 texels margin each side.
  CHECK(c.width == 200);
  CHECK(c.height == 100);
  CHECK(atlas.width == 206);
  CHECK(atlas.height == 106);
  CHECK(atlas.degenerate_faces == 0);
  CHECK(atlas.empty_parts.empty());
  checkAtlas(mesh, atlas, o.margin, 1e-4);
  CHECK(maxUpError(mesh, atlas, o.up, o.forwardDirection()) < 0.5);
  for (const char* stage : {"segment", "parameterize", "orient", "pack", "write"}) CHECK(atlas.timings_ms.count(stage));
}

TEST_CASE("uv charts: a per-part texture rotation turns +v against the mapped up", "[uv]") {
  for (double alpha : {30.0, -75.0}) {
    io::Mesh mesh = planeMesh(2.0, 1.0, 20, 10);
    geom::UvChartOptions o;
    o.texels_per_unit = 50;
    o.part_rotation_deg = {alpha};
    const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
    REQUIRE(atlas.charts.size() == 1);
    checkAtlas(mesh, atlas, o.margin, 1e-4);
    // The mapped up lies alpha clockwise from +v (so +v is alpha counter-clockwise from it).
    double lo = 1e9, hi = -1e9;
    for (const FaceUv& f : faceUvs(mesh)) {
      const double a = mappedAngleDeg(f, o.up, atlas.width, atlas.height);
      lo = std::min(lo, a);
      hi = std::max(hi, a);
    }
    CAPTURE(alpha, lo, hi);
    CHECK(lo > alpha - 0.5);
    CHECK(hi < alpha + 0.5);
  }
  geom::UvChartOptions bad;
  bad.part_rotation_deg = {std::nan("")};
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
}

TEST_CASE("uv charts: a mirrored part reverses its UVs' handedness and keeps +v against the mapped up", "[uv]") {
  for (double alpha : {0.0, 30.0}) {
    io::Mesh mesh = planeMesh(2.0, 1.0, 20, 10);
    geom::UvChartOptions o;
    o.texels_per_unit = 50;
    o.part_rotation_deg = {alpha};
    o.part_mirror = {1};
    const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
    REQUIRE(atlas.charts.size() == 1);
    CHECK(atlas.charts[0].mirrored);
    CHECK(atlas.charts[0].flipped == 0);
    CHECK(atlas.charts[0].angle_distortion < 1e-4);
    double lo = 1e9, hi = -1e9;
    int reversed = 0, faces = 0;
    for (const FaceUv& f : faceUvs(mesh)) {
      // Seen from the side opposite the winding, the mapped up lies alpha clockwise from +v
      // (mirrored: the angle measured from the winding side is -(-alpha)).
      const double a = mappedAngleDeg(f, o.up, atlas.width, atlas.height);
      lo = std::min(lo, a);
      hi = std::max(hi, a);
      const V2 e1 = f.uv[1] - f.uv[0], e2 = f.uv[2] - f.uv[0];
      reversed += e1[0] * e2[1] - e1[1] * e2[0] < 0;
      ++faces;
    }
    CAPTURE(alpha, lo, hi);
    CHECK(reversed == faces);  // every triangle wound the other way in UV
    CHECK(lo > alpha - 0.5);
    CHECK(hi < alpha + 0.5);
  }
}

TEST_CASE("uv charts: an open cylinder unfolds without distortion, its axis along +v", "[uv]") {
  io::Mesh mesh = cylinderMesh(0.5, 1.5, 48, 6);
  geom::UvChartOptions o;
  o.texels_per_unit = 64;
  const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
  INFO("charts " << atlas.charts.size());
  // 66 degrees around a seed normal covers at most 132 degrees of the 360: at least 3 charts.
  CHECK(atlas.charts.size() >= 3);
  CHECK(atlas.charts.size() <= 6);
  for (const auto& c : atlas.charts) {
    CAPTURE(c.faces, c.angle_distortion, c.area_distortion, c.splits);
    CHECK(c.angle_distortion < 1e-3);  // developable: ARAP reaches the isometry
    CHECK(c.angle_distortion_max < 5e-3);
    CHECK(c.area_distortion < 1e-3);
    CHECK(c.up_error_deg < 1.0);
    CHECK(c.inlier_area_fraction > 0.99);
  }
  checkAtlas(mesh, atlas, o.margin, 1e-3);
  CHECK(maxUpError(mesh, atlas, o.up, o.forwardDirection()) < 5.0);
}

TEST_CASE("uv charts: a box splits into its six sides, up to +v, forward on top and bottom", "[uv]") {
  io::Mesh mesh = boxMesh(1.0, 0.6, 0.8, 4);
  geom::UvChartOptions o;
  o.texels_per_unit = 80;
  o.margin = 2;
  const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
  REQUIRE(atlas.charts.size() == 6);
  for (const auto& c : atlas.charts) {
    CAPTURE(c.faces, c.angle_distortion, c.area_distortion);
    CHECK(c.faces == 32);
    CHECK(c.angle_distortion < 1e-4);
    CHECK(c.area_distortion < 1e-4);
    CHECK(c.up_error_deg < 0.5);
  }
  checkAtlas(mesh, atlas, o.margin, 1e-4);
  CHECK(maxUpError(mesh, atlas, o.up, o.forwardDirection()) < 5.0);
  // A different up (z) and forward (x): still aligned.
  io::Mesh m2 = boxMesh(1.0, 0.6, 0.8, 4);
  o.up = {0, 0, 1};
  o.forward = {1, 0, 0};
  const geom::UvAtlas a2 = geom::computeUvCharts(m2, o);
  CHECK(a2.charts.size() == 6);
  CHECK(maxUpError(m2, a2, o.up, o.forwardDirection()) < 5.0);
}

TEST_CASE("uv charts: the 24-vertex cube fixture with one part per side", "[uv]") {
  io::Mesh mesh = cubeMesh(0.5f);
  geom::UvChartOptions o;
  o.texels_per_unit = 50;
  const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
  CHECK(atlas.charts.size() == 6);
  std::set<int> parts;
  for (const auto& c : atlas.charts) parts.insert(c.part);
  CHECK(parts.size() == 6);
  checkAtlas(mesh, atlas, o.margin, 1e-4);
  CHECK(maxUpError(mesh, atlas, o.up, o.forwardDirection()) < 5.0);
}

TEST_CASE("uv charts: inconsistent winding is made consistent inside a chart", "[uv]") {
  io::Mesh mesh = planeMesh(1.0, 1.0, 12, 12, 5);
  geom::UvChartOptions o;
  o.texels_per_unit = 64;
  const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
  CHECK(atlas.charts.size() == 1);
  size_t reversed = 0;
  for (signed char s : atlas.face_orientation) reversed += s < 0;
  CHECK(reversed > 0);  // some faces had to be reversed
  CHECK(atlas.charts[0].angle_distortion < 1e-4);
  checkAtlas(mesh, atlas, o.margin, 1e-4);
  CHECK(maxUpError(mesh, atlas, o.up, o.forwardDirection()) < 1.0);
}

TEST_CASE("uv charts: degenerate faces collapse to a point, empty parts are listed", "[uv]") {
  io::MeshData d;
  d.part_names = {"quad", "nothing", "sliver"};
  d.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 0, 0}, {3, 0, 0}, {4, 0, 0}};
  d.addFace({0, 1, 2}, 0);
  d.addFace({0, 2, 3}, 0);
  d.addFace({4, 5, 6}, 2);  // collinear: zero area
  io::Mesh mesh = io::buildMesh(d, {}, "degenerate");
  geom::UvChartOptions o;
  o.texels_per_unit = 32;
  const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
  CHECK(atlas.degenerate_faces == 1);
  CHECK(atlas.empty_parts == std::vector<int>{1});
  CHECK(atlas.charts.size() == 1);
  CHECK(atlas.face_chart[2] == -1);
  const auto uvs = faceUvs(mesh);
  CHECK(uvs[2].uv[0] == uvs[2].uv[1]);
  CHECK(uvs[2].uv[1] == uvs[2].uv[2]);
  checkAtlas(mesh, atlas, o.margin, 1e-4);
}

TEST_CASE("uv charts: non-manifold edges are chart boundaries", "[uv]") {
  // Three triangles on one edge (a fin): three charts, none distorted.
  io::MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  d.addFace({0, 1, 2});
  d.addFace({1, 0, 3});
  d.addFace({0, 1, 4});
  io::Mesh mesh = io::buildMesh(d, {}, "fin");
  geom::UvChartOptions o;
  o.texels_per_unit = 40;
  const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
  CHECK(atlas.charts.size() == 3);
  checkAtlas(mesh, atlas, o.margin, 1e-4);
}

TEST_CASE("uv charts: a sphere and a torus get bounded distortion and no overlap", "[uv]") {
  for (float tube : {0.0f, 0.35f}) {
    CAPTURE(tube);
    io::Mesh mesh = sphereMesh(24, 48, 1.0f, tube);
    geom::UvChartOptions o;
    o.texels_per_unit = 48;
    const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
    CHECK(atlas.charts.size() >= 2);
    for (const auto& c : atlas.charts) {
      CAPTURE(c.faces, c.angle_distortion, c.area_distortion);
      CHECK(c.angle_distortion <= o.max_angle_distortion);
      CHECK(c.area_distortion <= o.max_area_distortion);
    }
    CHECK(atlas.meanAngleDistortion() < 0.1);
    checkAtlas(mesh, atlas, o.margin, 1e-3);
  }
}

TEST_CASE("uv charts: automatic texel scale, determinism and the atlas size limit", "[uv]") {
  geom::UvChartOptions o;  // texels_per_unit = 0: atlas about auto_atlas_size wide
  o.auto_atlas_size = 256;
  io::Mesh a = cylinderMesh(0.5, 1.5, 32, 4), b = cylinderMesh(0.5, 1.5, 32, 4);
  const geom::UvAtlas ra = geom::computeUvCharts(a, o), rb = geom::computeUvCharts(b, o);
  CHECK(ra.texels_per_unit > 0);
  CHECK(std::max(ra.width, ra.height) >= 0.9 * 256);
  CHECK(std::max(ra.width, ra.height) <= 1.05 * 256);
  CHECK(ra.width == rb.width);
  CHECK(ra.height == rb.height);
  const auto ua = faceUvs(a), ub = faceUvs(b);
  bool same = true;
  for (size_t i = 0; i < ua.size(); ++i) same = same && ua[i].uv == ub[i].uv;
  CHECK(same);

  io::Mesh c = cylinderMesh(0.5, 1.5, 32, 4);
  o.texels_per_unit = 1e6;
  try {
    geom::computeUvCharts(c, o);
    FAIL("expected InvalidArgument");
  } catch (const InvalidArgument& e) {
    CHECK(e.subject() == "texels_per_unit");
  }
}

TEST_CASE("uv charts: bad options and meshes are rejected", "[uv]") {
  io::Mesh empty;
  CHECK_THROWS_AS(geom::computeUvCharts(empty), InvalidInput);
  auto rejects = [](auto set, const std::string& field) {
    geom::UvChartOptions o;
    set(o);
    try {
      o.check();
      FAIL("expected InvalidArgument for " << field);
    } catch (const InvalidArgument& e) {
      CHECK(e.subject() == field);
    }
  };
  rejects([](auto& o) { o.texels_per_unit = -1; }, "texels_per_unit");
  rejects([](auto& o) { o.texels_per_unit = std::nan(""); }, "texels_per_unit");
  rejects([](auto& o) { o.up = {0, 0, 0}; }, "up");
  rejects([](auto& o) { o.up = {0, std::nan(""), 0}; }, "up");
  rejects([](auto& o) { o.forward = {0, 2, 0}; }, "forward");
  rejects([](auto& o) { o.forward = {0, 0, std::nan("")}; }, "forward");
  {
    geom::UvChartOptions o;  // automatic forward: +z, or -y for a z up
    CHECK(o.forwardDirection() == cv::Vec3d(0, 0, 1));
    o.up = {0, 0, 2};
    CHECK(o.forwardDirection() == cv::Vec3d(0, -1, 0));
    CHECK_NOTHROW(o.check());
  }
  rejects([](auto& o) { o.angle_limit_deg = 0; }, "angle_limit_deg");
  rejects([](auto& o) { o.angle_limit_deg = 90; }, "angle_limit_deg");
  rejects([](auto& o) { o.margin = -1; }, "margin");
  rejects([](auto& o) { o.ransac_inlier_deg = 0; }, "ransac_inlier_deg");
  // A mesh whose positions became non-finite after loading.
  io::Mesh m = planeMesh(1, 1, 2, 2);
  m.tri.set_point(*m.tri.vertices_begin(), OpenMesh::Vec3f(std::nanf(""), 0, 0));
  CHECK_THROWS_AS(geom::computeUvCharts(m), InvalidInput);
}

TEST_CASE("uv charts on real meshes: every face gets UVs, bounded distortion, no flips", "[uv][data]") {
  RETEX_REQUIRE_DATA(data, "meshes");
  for (const char* name : {"morse_furniture/IKEA_chair_PELLO.obj", "morse_cups/Cup_Blue.obj",
                           "minetest_homedecor/homedecor_office_chair_upscale.obj", "assimp/spider.obj"}) {
    CAPTURE(name);
    const fs::path path = data / "meshes" / name;
    if (!fs::exists(path)) {
      WARN("missing " << path);
      continue;
    }
    io::Mesh mesh = io::readMesh(path);
    geom::UvChartOptions o;
    o.auto_atlas_size = 1024;
    const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
    CAPTURE(mesh.faceCount(), atlas.charts.size(), atlas.degenerate_faces, atlas.meanAngleDistortion(),
            atlas.meanAreaDistortion(), atlas.fill);
    for (const auto& c : atlas.charts) {
      CHECK(c.angle_distortion <= o.max_angle_distortion);
      CHECK(c.area_distortion <= o.max_area_distortion);
      CHECK(c.flipped == 0);
    }
    CHECK(atlas.degenerate_faces < mesh.faceCount() / 20 + 1);
    CHECK(std::max(atlas.width, atlas.height) >= 0.9 * 1024);  // the automatic texel scale hits the target
    CHECK(std::max(atlas.width, atlas.height) <= 1.05 * 1024);
    checkAtlas(mesh, atlas, o.margin, 1e-3, 0.0);  // many small charts: margins dominate the fill
  }
}

TEST_CASE("uv charts: RANSAC aligns the larger area of a folded chart, not the average", "[uv]") {
  // A 2 x 2 sheet in the plane z = 0, folded by 75 degrees about the line through
  // (0.4 b) along a = (1,1,0)/sqrt2 (b = (-1,1,0)/sqrt2): 70% of the area stays flat (A), 30%
  // rises (B). One chart (angle limit 80). Unfolded, up = +y maps to directions 30.5 degrees
  // apart in A and B (more than the 20-degree inlier threshold): RANSAC must align A exactly
  // (a plain area-weighted mean would leave A about 9 degrees off).
  const double s2 = std::sqrt(0.5), fold = 75 * kPi / 180, b0 = 0.4;
  const V3 a(s2, s2, 0), b(-s2, s2, 0), z(0, 0, 1);
  io::MeshData d;
  const int n = 20;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double al = -1 + 2.0 * i / n, be = -1 + 2.0 * j / n;
      const V3 p = be <= b0 + 1e-9 ? al * a + be * b
                                   : al * a + (b0 + (be - b0) * std::cos(fold)) * b + (be - b0) * std::sin(fold) * z;
      d.positions.push_back(OpenMesh::Vec3f(float(p[0]), float(p[1]), float(p[2])));
    }
  auto id = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      d.addFace({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      d.addFace({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  io::Mesh mesh = io::buildMesh(d, {}, "fold");
  geom::UvChartOptions o;
  o.angle_limit_deg = 80;
  o.texels_per_unit = 50;
  const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
  REQUIRE(atlas.charts.size() == 1);
  CHECK(atlas.charts[0].angle_distortion < 1e-3);
  CHECK(atlas.charts[0].inlier_area_fraction == Approx(0.7).margin(0.01));
  double worst_a = 0, min_b = 180;
  for (const FaceUv& f : faceUvs(mesh)) {
    V3 nrm = (f.p[1] - f.p[0]).cross(f.p[2] - f.p[0]);
    nrm /= cv::norm(nrm);
    const double err = std::abs(mappedAngleDeg(f, V3(0, 1, 0), atlas.width, atlas.height));
    if (std::abs(nrm[2]) > 0.999)
      worst_a = std::max(worst_a, err);
    else
      min_b = std::min(min_b, err);
  }
  CHECK(worst_a < 1.0);
  CHECK(min_b > 25.0);
  checkAtlas(mesh, atlas, o.margin, 1e-3);
}

TEST_CASE("uv charts: the projection initialization also unfolds developable meshes exactly", "[uv]") {
  for (int which = 0; which < 2; ++which) {
    CAPTURE(which);
    io::Mesh mesh = which == 0 ? cylinderMesh(0.5, 1.5, 48, 6) : boxMesh(1.0, 0.6, 0.8, 4);
    geom::UvChartOptions o;
    o.init = geom::UvChartOptions::Init::projection;
    o.texels_per_unit = 64;
    const geom::UvAtlas atlas = geom::computeUvCharts(mesh, o);
    for (const auto& c : atlas.charts) {
      CAPTURE(c.faces, c.angle_distortion, c.area_distortion);
      CHECK(c.angle_distortion < 1e-3);
      CHECK(c.area_distortion < 1e-3);
    }
    checkAtlas(mesh, atlas, o.margin, 1e-3);
    CHECK(maxUpError(mesh, atlas, o.up, o.forwardDirection()) < 5.0);
  }
}

TEST_CASE("uv charts: the OBJ and GLB exporters carry the chart UVs", "[uv]") {
  io::Mesh mesh = boxMesh(1.0, 0.6, 0.8, 2);
  geom::UvChartOptions o;
  o.texels_per_unit = 32;
  (void)geom::computeUvCharts(mesh, o);
  const fs::path dir = freshTempDir("uv_export");
  io::exportObj(dir / "box.obj", mesh, io::defaultMaterials(mesh));
  const io::Mesh back = io::readMesh(dir / "box.obj");
  REQUIRE(back.has_uvs);
  REQUIRE(back.faceCount() == mesh.faceCount());
  const auto a = faceUvs(mesh), b = faceUvs(back);
  double worst = 0;
  size_t matched = 0;
  for (size_t f = 0; f < a.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      // Same face order; corners may start at another vertex: match by position.
      for (int l = 0; l < 3; ++l)
        if (cv::norm(a[f].p[k] - b[f].p[l]) < 1e-6) {
          worst = std::max(worst, cv::norm(a[f].uv[k] - b[f].uv[l]));
          ++matched;
        }
    }
  CHECK(matched == 3 * a.size());
  CHECK(worst < 1e-5);
  io::exportGlb(dir / "box.glb", mesh, io::defaultMaterials(mesh));
  CHECK(readBytes(dir / "box.glb").find("TEXCOORD_0") != std::string::npos);
}

}  // namespace retex::test
