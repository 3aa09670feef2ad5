#include <cmath>
#include <limits>

#include "core/error.h"
#include "geom/raster.h"
#include "geom/views.h"
#include "io/mesh_io.h"
#include "mesh_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// Kernel vs twin: identical face ids except on a tiny fraction of pixels (exact
// depth ties or centres exactly on an edge, where a device whose division rounds
// differently may decide the other way; on PoCL both round alike and the maps are
// identical), depth within 1e-4 relative and the attributes within 1e-4 where the faces agree.
void compareWithTwin(cl::Context& ctx, const geom::DeviceMesh& dmesh, const geom::MeshCorners& corners,
                     const geom::Camera& cam, const geom::RasterOptions& ro = {}) {
  CAPTURE(cam.width, cam.height, cam.orthographic, ctx.info().name);
  const geom::RasterMaps k = geom::rasterize(dmesh, cam, ro).download();
  const geom::RasterMaps t = geom::ref::rasterize(corners, cam, ro);
  REQUIRE(k.face.size() == cv::Size(cam.width, cam.height));
  size_t differ = 0, covered = 0, bad_depth = 0, bad_attr = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const int fk = k.face.at<int>(y, x), ft = t.face.at<int>(y, x);
      covered += ft >= 0;
      if (fk != ft) {
        ++differ;
        continue;
      }
      const float dk = k.depth.at<float>(y, x), dt = t.depth.at<float>(y, x);
      if (ft < 0) {
        bad_depth += !(std::isinf(dk) && dk > 0) || k.part.at<int>(y, x) != -1;
        continue;
      }
      bad_depth += !(std::abs(dk - dt) <= 1e-4f * std::abs(dt)) || k.part.at<int>(y, x) != t.part.at<int>(y, x);
      if (!ro.attributes) continue;
      double e = cv::norm(k.bary.at<cv::Vec2f>(y, x) - t.bary.at<cv::Vec2f>(y, x), cv::NORM_INF);
      e = std::max(e, cv::norm(k.normal.at<cv::Vec3f>(y, x) - t.normal.at<cv::Vec3f>(y, x), cv::NORM_INF));
      e = std::max(e, cv::norm(k.face_normal.at<cv::Vec3f>(y, x) - t.face_normal.at<cv::Vec3f>(y, x), cv::NORM_INF));
      if (corners.has_uvs) e = std::max(e, cv::norm(k.uv.at<cv::Vec2f>(y, x) - t.uv.at<cv::Vec2f>(y, x), cv::NORM_INF));
      bad_attr += !(e <= 1e-4);
    }
  CAPTURE(differ, covered, bad_depth, bad_attr);
  CHECK(double(differ) <= 0.001 * double(k.face.total()));
  CHECK(bad_depth == 0);
  CHECK(bad_attr == 0);
  CHECK(k.uv.empty() == (!corners.has_uvs || !ro.attributes));
}

geom::Camera viewOf(const io::Mesh& mesh, int index, int w, int h, bool ortho) {
  geom::ViewOptions o;
  o.width = w;
  o.height = h;
  o.orthographic = ortho;
  return geom::viewCamera(mesh, index, o);
}

// A camera looking down world -z from (0, 0, z), y up on screen.
geom::Camera axisCamera(int side, double f, double z, bool ortho) {
  geom::Camera c = geom::lookAt({0, 0, z}, {0, 0, 0}, {0, 1, 0});
  c.width = c.height = side;
  c.K = cv::Matx33d(f, 0, side / 2.0, 0, f, side / 2.0, 0, 0, 1);
  c.orthographic = ortho;
  return c;
}

}  // namespace

TEST_CASE("Rasterizer kernel matches its twin on a cube and a triangle soup", "[kernel][geom]") {
  auto& ctx = testContext();
  const io::Mesh cube = cubeMesh(0.5f, {0.2f, -0.1f, 0.3f});
  const io::Mesh soup = triangleSoup(400, 17);
  for (const io::Mesh* mesh : {&cube, &soup}) {
    const auto corners = geom::flattenCorners(*mesh);
    const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
    for (cv::Size s : {cv::Size(1, 1), cv::Size(17, 13), cv::Size(257, 131), cv::Size(1031, 777)})
      for (bool ortho : {false, true})
        for (int view : {0, 23, 51}) {
          CAPTURE(mesh->faceCount(), s.width, s.height, view);
          compareWithTwin(ctx, dmesh, corners, viewOf(*mesh, view, s.width, s.height, ortho));
        }
  }
}

TEST_CASE("Rasterizer's one-pass 64-bit and two-pass 32-bit z-buffers give identical maps", "[kernel][geom]") {
  auto& ctx = testContext();
  const io::Mesh soup = triangleSoup(500, 23);
  const auto corners = geom::flattenCorners(soup);
  const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
  geom::RasterOptions one, two;
  one.int64_atomics = true;  // used where the device has 64-bit atomics (else two passes as well)
  two.int64_atomics = false;
  for (cv::Size s : {cv::Size(1, 1), cv::Size(33, 1), cv::Size(1, 29), cv::Size(257, 131)})
    for (bool ortho : {false, true}) {
      CAPTURE(s.width, s.height, ortho);
      const geom::Camera cam = viewOf(soup, 9, s.width, s.height, ortho);
      compareWithTwin(ctx, dmesh, corners, cam, one);
      compareWithTwin(ctx, dmesh, corners, cam, two);
      const auto a = geom::rasterize(dmesh, cam, one).download(), b = geom::rasterize(dmesh, cam, two).download();
      CHECK(cv::countNonZero(a.face != b.face) == 0);
      CHECK(cv::countNonZero(a.depth != b.depth) == 0);  // +inf == +inf where empty
    }
}

TEST_CASE("Rasterizer kernel matches its twin with the near plane cutting through the mesh", "[kernel][geom]") {
  auto& ctx = testContext();
  const io::Mesh soup = triangleSoup(600, 3, 0.8f);
  const auto corners = geom::flattenCorners(soup);
  const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
  for (bool ortho : {false, true}) {
    geom::Camera c = geom::lookAt({0.1, 0.2, 0.05}, {1, 0.3, -0.4}, {0, 1, 0});  // inside the soup
    c.width = 301;
    c.height = 199;
    c.K = ortho ? cv::Matx33d(100, 0, 150.5, 0, 100, 99.5, 0, 0, 1) : cv::Matx33d(150, 0, 150.5, 0, 150, 99.5, 0, 0, 1);
    c.orthographic = ortho;
    const auto t = geom::ref::rasterize(corners, c);
    CHECK(t.coveredPixels() > 1000);
    double lo = std::numeric_limits<double>::infinity();
    cv::minMaxLoc(t.depth, &lo);
    CHECK(lo >= 1e-4);  // nothing in front of the near plane
    compareWithTwin(ctx, dmesh, corners, c);
  }
}

TEST_CASE("Rasterizer kernel matches its twin on real meshes", "[kernel][geom][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/morse_furniture/IKEA_chair_PELLO.obj");
  auto& ctx = testContext();
  for (const char* name : {"meshes/morse_furniture/IKEA_chair_PELLO.obj", "meshes/mujoco_mug/mug.obj"}) {
    if (!fs::exists(data / name)) continue;
    CAPTURE(name);
    const io::Mesh mesh = io::readMesh(data / name);
    const auto corners = geom::flattenCorners(mesh);
    const auto dmesh = geom::DeviceMesh::upload(ctx, corners);  // uploaded once for every view
    for (int view : {0, 19, 44})
      for (bool ortho : {false, true}) {
        CAPTURE(view);
        const auto cam = viewOf(mesh, view, 320, 240, ortho);
        compareWithTwin(ctx, dmesh, corners, cam);
        CHECK(geom::ref::rasterize(corners, cam).coveredPixels() > 2000);
      }
  }
}

TEST_CASE("A unit cube seen along an axis has the expected depth and normal maps", "[kernel][geom]") {
  auto& ctx = testContext();
  const io::Mesh cube = cubeMesh(0.5f);
  const int side = 64;
  // Orthographic, 40 px per unit: the front face z = +0.5 covers pixels 12..51 exactly
  // (centres 12.5..51.5; the edges at 12 and 52 fall between centres), at depth 5 - 0.5.
  // Pinhole f = 100 at distance 5: the front face's edges project to 32 +- 100 * 0.5 / 4.5
  // = 32 +- 11.11, so pixels 21..42; the side faces project inside it, behind it.
  struct Expect {
    bool ortho;
    double f;
    int lo, hi;
  };
  for (const Expect e : {Expect{true, 40, 12, 51}, Expect{false, 100, 21, 42}}) {
    CAPTURE(e.ortho);
    const geom::Camera cam = axisCamera(side, e.f, 5.0, e.ortho);
    for (int which = 0; which < 2; ++which) {
      const geom::RasterMaps m = which == 0 ? geom::rasterize(ctx, cube, cam) : geom::ref::rasterize(cube, cam);
      CAPTURE(which);
      int wrong = 0;
      for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x) {
          const bool inside = x >= e.lo && x <= e.hi && y >= e.lo && y <= e.hi;
          if (!inside) {
            wrong += m.face.at<int>(y, x) != -1 || !std::isinf(m.depth.at<float>(y, x));
            continue;
          }
          wrong += m.part.at<int>(y, x) != 4;  // "+z"
          wrong += std::abs(m.depth.at<float>(y, x) - 4.5f) > 1e-6f;
          wrong += cv::norm(m.normal.at<cv::Vec3f>(y, x) - cv::Vec3f(0, 0, 1)) > 1e-6;
          wrong += cv::norm(m.face_normal.at<cv::Vec3f>(y, x) - cv::Vec3f(0, 0, 1)) > 1e-6;
          // UV of the +z side: u along +x, v along +y (up on screen = decreasing row).
          const cv::Vec2f uv = m.uv.at<cv::Vec2f>(y, x);
          const double u = e.ortho ? (x + 0.5 - 32) / 40 + 0.5 : ((x + 0.5 - 32) / 100 * 4.5) + 0.5;
          const double v = e.ortho ? -(y + 0.5 - 32) / 40 + 0.5 : -((y + 0.5 - 32) / 100 * 4.5) + 0.5;
          wrong += std::abs(uv[0] - u) > 1e-5 || std::abs(uv[1] - v) > 1e-5;
        }
      CHECK(wrong == 0);
      CHECK(m.coveredPixels() == size_t(e.hi - e.lo + 1) * (e.hi - e.lo + 1));
    }
  }
}

TEST_CASE("A floor triangle crossing the near plane is clipped, with exact perspective depth", "[kernel][geom]") {
  auto& ctx = testContext();
  // Camera at the origin looking down +z (R = I); the floor y = 1 is below the horizon.
  io::MeshData d;
  d.positions = {{-10, 1, -5}, {10, 1, -5}, {0, 1, 20}};
  d.addFace({0, 1, 2});
  const io::Mesh floor = io::buildMesh(d, {}, "floor");
  geom::Camera cam;
  cam.width = 96;
  cam.height = 64;
  cam.K = cv::Matx33d(50, 0, 48, 0, 50, 32, 0, 0, 1);
  for (int which = 0; which < 2; ++which) {
    CAPTURE(which);
    const geom::RasterMaps m = which == 0 ? geom::rasterize(ctx, floor, cam) : geom::ref::rasterize(floor, cam);
    int wrong = 0, hits = 0;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const float z = m.depth.at<float>(y, x);
        if (y < 32) {  // above the horizon: nothing
          wrong += m.face.at<int>(y, x) != -1;
          continue;
        }
        if (m.face.at<int>(y, x) != 0) continue;
        ++hits;
        const double yn = (y + 0.5 - 32) / 50, expect = 1 / yn;  // the ray t (xn, yn, 1) meets y = 1 at t = 1 / yn
        wrong += std::abs(z - expect) > 1e-4 * expect;
      }
    CHECK(wrong == 0);
    CHECK(hits > 1500);  // the floor fills most of the lower half
    CHECK(m.face.at<int>(63, 48) == 0);  // straight below, close to the camera: a clipped-away vertex's region
  }
}

TEST_CASE("Rasterizer leaves no cracks between adjacent triangles", "[kernel][geom]") {
  auto& ctx = testContext();
  // A jittered 40x30 grid of triangles (with some flipped windings) covering more than the image.
  io::MeshData d;
  cv::RNG rng(9);
  const int gx = 40, gy = 30;
  for (int j = 0; j <= gy; ++j)
    for (int i = 0; i <= gx; ++i) {
      const bool border = i == 0 || j == 0 || i == gx || j == gy;
      const float jx = border ? 0.f : rng.uniform(-0.3f, 0.3f), jy = border ? 0.f : rng.uniform(-0.3f, 0.3f);
      d.positions.push_back({(i + jx) / gx * 2.2f - 1.1f, (j + jy) / gy * 2.2f - 1.1f, rng.uniform(-0.05f, 0.05f)});
    }
  auto id = [&](int i, int j) { return j * (gx + 1) + i; };
  for (int j = 0; j < gy; ++j)
    for (int i = 0; i < gx; ++i) {
      std::vector<int> a{id(i, j), id(i + 1, j), id(i + 1, j + 1)}, b{id(i, j), id(i + 1, j + 1), id(i, j + 1)};
      if ((i + j) % 3 == 0) std::swap(a[1], a[2]);
      d.addFace(a);
      d.addFace(b);
    }
  io::MeshBuildOptions bo;
  const io::Mesh grid = io::buildMesh(d, bo, "grid");
  for (bool ortho : {true, false}) {
    const geom::Camera cam = axisCamera(200, ortho ? 100.0 : 480.0, 5.0, ortho);
    const auto k = geom::rasterize(ctx, grid, cam);
    const auto t = geom::ref::rasterize(grid, cam);
    CAPTURE(ortho);
    CHECK(k.coveredPixels() == 200u * 200u);
    CHECK(t.coveredPixels() == 200u * 200u);
    CHECK(cv::countNonZero(k.face != t.face) == 0);
  }
}

TEST_CASE("Rasterizer handles a 4096x4096 image (depth only)", "[kernel][geom][slow]") {
  auto& ctx = testContext();
  const io::Mesh sphere = sphereMesh(24, 48);
  const auto corners = geom::flattenCorners(sphere);
  const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
  geom::RasterOptions ro;
  ro.attributes = false;
  const auto cam = viewOf(sphere, 5, 4096, 4096, false);
  compareWithTwin(ctx, dmesh, corners, cam, ro);
  const auto k = geom::rasterize(dmesh, cam, ro).download();
  CHECK(k.bary.empty());
  // The sphere's bounding sphere (radius sqrt(3)) fills the frame with a 10% margin: the
  // unit sphere covers about pi (1 / (sqrt 3 * 1.1))^2 / 4 of the image.
  const double frac = double(k.coveredPixels()) / (4096.0 * 4096.0);
  CHECK(frac > 0.18);
  CHECK(frac < 0.24);
}

TEST_CASE("RasterOptions and inputs are checked", "[geom]") {
  geom::RasterOptions ro;
  ro.near_plane = 0;
  CHECK_THROWS_AS(ro.check(), InvalidArgument);
  ro.near_plane = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(ro.check(), InvalidArgument);
  geom::Camera bad = axisCamera(8, 10, 5, false);
  bad.width = 0;
  CHECK_THROWS_AS(geom::ref::rasterize(cubeMesh(), bad), InvalidInput);
  CHECK_THROWS_AS(geom::flattenCorners(io::Mesh{}), InvalidInput);
}

}  // namespace retex::test

namespace retex::test {

namespace {

// A closed cylinder sharing its vertices: `segments` side quads (z in [0, 1], radius 1)
// and two fan caps around centre vertices.
io::Mesh closedCylinder(int segments) {
  io::MeshData d;
  const double pi = 3.14159265358979323846;
  for (int z = 0; z <= 1; ++z)
    for (int s = 0; s < segments; ++s)
      d.positions.push_back({float(std::cos(2 * pi * s / segments)), float(std::sin(2 * pi * s / segments)), float(z)});
  const int bottom = int(d.positions.size()), top = bottom + 1;
  d.positions.push_back({0, 0, 0});
  d.positions.push_back({0, 0, 1});
  for (int s = 0; s < segments; ++s) {
    const int a = s, b = (s + 1) % segments, c = segments + b, e = segments + s;
    d.addFace({a, b, c});
    d.addFace({a, c, e});
    d.addFace({bottom, b, a});
    d.addFace({top, e, c});
  }
  return io::buildMesh(d, {}, "cylinder");
}

// An 8-vertex closed cube [-1, 1]^3, outward winding.
io::Mesh closedCube() {
  io::MeshData d;
  for (int i = 0; i < 8; ++i) d.positions.push_back({i & 1 ? 1.f : -1.f, i & 2 ? 1.f : -1.f, i & 4 ? 1.f : -1.f});
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    d.addFace({q[0], q[1], q[2]});
    d.addFace({q[0], q[2], q[3]});
  }
  return io::buildMesh(d, {}, "cube8");
}

cv::Vec3f cornerNormal(const std::vector<float>& n, size_t face, int corner) {
  return {n[9 * face + 3 * size_t(corner)], n[9 * face + 3 * size_t(corner) + 1], n[9 * face + 3 * size_t(corner) + 2]};
}

}  // namespace

TEST_CASE("crease-angle corner normals: exact on a cube, smooth sides and sharp caps on a cylinder", "[geom]") {
  const io::Mesh cube = closedCube();
  REQUIRE(io::isManifold(cube));
  const geom::MeshCorners flat = geom::flattenCorners(cube, 30);
  const geom::MeshCorners old = geom::flattenCorners(cube, geom::kVertexNormals);
  // The mesh's own corner normals (no file normals: split at 30° on load) are the same.
  CHECK(geom::flattenCorners(cube).normals == flat.normals);
  CHECK(cube.vertexCount() == 8);
  size_t f = 0;
  double worst_old = 1;
  for (auto fh : cube.tri.faces()) {
    const auto fn = cube.tri.normal(fh);
    for (int c = 0; c < 3; ++c) {
      const cv::Vec3f n = cornerNormal(flat.normals, f, c);
      CAPTURE(f, c, n);
      CHECK(n.dot(cv::Vec3f(fn[0], fn[1], fn[2])) == Approx(1).margin(1e-6));
      const cv::Vec3f o = cornerNormal(old.normals, f, c);
      worst_old = std::min(worst_old, double(o.dot(cv::Vec3f(fn[0], fn[1], fn[2]))));
    }
    ++f;
  }
  CHECK(worst_old < 0.8);  // the averaged vertex normals are far from the faces'
  // 180°: one smooth wedge per vertex, the same normal at every corner of a vertex.
  const std::vector<float> smooth = geom::creaseCornerNormals(cube, 180);
  CHECK(cornerNormal(smooth, 0, 0).dot(cornerNormal(flat.normals, 0, 0)) < 0.99);

  const io::Mesh cyl = closedCylinder(24);  // 15° between side faces
  REQUIRE(io::isManifold(cyl));
  const std::vector<float> n = geom::creaseCornerNormals(cyl, 30);
  const std::vector<float> pos = geom::flattenCorners(cyl).positions;
  f = 0;
  for (auto fh : cyl.tri.faces()) {
    const auto fn = cyl.tri.normal(fh);
    for (int c = 0; c < 3; ++c) {
      const cv::Vec3f cn = cornerNormal(n, f, c);
      CAPTURE(f, c, cn);
      CHECK(cv::norm(cn) == Approx(1).margin(1e-5));
      if (std::abs(fn[2]) > 0.99) {
        CHECK(std::abs(cn[2]) == Approx(1).margin(1e-5));  // caps: flat
      } else {
        // Sides: smooth, so the corner's normal is radial at its vertex (the mean of the
        // two side quads there), not the face normal; no cap mixed in.
        cv::Vec3f radial(pos[9 * f + 3 * size_t(c)], pos[9 * f + 3 * size_t(c) + 1], 0);
        radial /= float(cv::norm(radial));
        CHECK(std::abs(cn[2]) < 1e-5);
        CHECK(cn.dot(radial) == Approx(1).margin(1e-4));
      }
    }
    ++f;
  }
  CHECK_THROWS_AS(geom::creaseCornerNormals(cyl, -1), InvalidArgument);
}

}  // namespace retex::test
