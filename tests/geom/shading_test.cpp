// Shading basis: Wang et al.'s light directions, kernel vs twin on odd sizes, and analytic
// scenes (a plane gives n·l, a box casts its shadow where geometry says, ambient occlusion).
#include <cmath>
#include <limits>

#include "core/error.h"
#include "geom/shading.h"
#include "geom/views.h"
#include "mesh_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A square wall in the plane x = 0 (|y|, |z| <= 1, part 0, winding `flip`ped on request)
// and, unless `box` is false, a box x in [0.5, 1], |y|, |z| <= 0.25 in front of it (part 1).
io::Mesh wallAndBox(bool box = true, bool flip = false) {
  io::MeshData d;
  d.part_names = {"wall", "box"};
  d.positions = {{0, -1, -1}, {0, 1, -1}, {0, 1, 1}, {0, -1, 1}};
  d.addFace(flip ? std::vector<int>{0, 3, 2, 1} : std::vector<int>{0, 1, 2, 3}, 0);
  if (box) {
    for (int i = 0; i < 8; ++i)
      d.positions.push_back({i & 1 ? 1.0f : 0.5f, i & 2 ? 0.25f : -0.25f, i & 4 ? 0.25f : -0.25f});
    const int q[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
    for (const auto& f : q) d.addFace({4 + f[0], 4 + f[1], 4 + f[2], 4 + f[3]}, 1);
  }
  return io::buildMesh(d, {}, "wall");
}

// Orthographic camera at 3 * normalize(dir) looking at the origin, 100 px per unit.
geom::Camera orthoCamera(cv::Vec3d dir, int w, int h) {
  geom::Camera c = geom::lookAt(3 * cv::normalize(dir), {0, 0, 0}, {0, 1, 0});
  c.width = w;
  c.height = h;
  c.orthographic = true;
  c.K = cv::Matx33d(100, 0, w / 2.0, 0, 100, h / 2.0, 0, 0, 1);
  return c;
}

// Does the segment p -> p + t * d (t in [0, tmax]) pass through the box?
bool hitsBox(cv::Vec3d p, cv::Vec3d d, double tmax) {
  const cv::Vec3d lo(0.5, -0.25, -0.25), hi(1, 0.25, 0.25);
  double t0 = 1e-9, t1 = tmax;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (p[a] < lo[a] || p[a] > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - p[a]) / d[a], tb = (hi[a] - p[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

void compareBases(const geom::ShadingBasis& k, const geom::ShadingBasis& t) {
  REQUIRE(k.images.size() == t.images.size());
  CHECK(cv::countNonZero(k.coverage != t.coverage) == 0);
  CHECK(k.black == t.black);
  for (size_t i = 0; i < k.images.size(); ++i) {
    CAPTURE(i);
    CHECK(cv::norm(k.directions[i] - t.directions[i]) == 0.0);
    // Same float32 operations on both sides: equal to 1e-5 except on at most 0.1% of the
    // pixels (a shadow test that an ulp of depth decides the other way).
    const cv::Mat diff = cv::abs(k.images[i] - t.images[i]) > 1e-5f;
    CHECK(cv::countNonZero(diff) <= int(0.001 * double(diff.total())));
  }
  CHECK(k.ambient_occlusion.empty() == t.ambient_occlusion.empty());
  if (!k.ambient_occlusion.empty()) {
    const cv::Mat diff = cv::abs(k.ambient_occlusion - t.ambient_occlusion) > 1e-5f;
    CHECK(cv::countNonZero(diff) <= int(0.001 * double(diff.total())));
  }
}

}  // namespace

TEST_CASE("Wang light directions follow the spiral of §4.3", "[geom]") {
  const auto d = geom::wangLightDirections(100);
  REQUIRE(d.size() == 100);
  cv::Vec3d mean(0, 0, 0);
  for (int k = 1; k <= 100; ++k) {
    const cv::Vec3f v = d[size_t(k - 1)];
    CHECK(cv::norm(v) == Approx(1).margin(1e-6));
    const double u = std::asin(1 - (2.0 * k - 1) / 100), w = u * std::sqrt(100 * 3.14159265358979323846);
    CHECK(v[0] == Approx(std::cos(u) * std::cos(w)).margin(1e-6));
    CHECK(v[1] == Approx(std::cos(u) * std::sin(w)).margin(1e-6));
    CHECK(v[2] == Approx(std::sin(u)).margin(1e-6));
    mean += cv::Vec3d(v);
  }
  CHECK(cv::norm(mean / 100.0) < 0.05);  // spread over the whole sphere
  CHECK(geom::wangLightDirections(1)[0] == cv::Vec3f(1, 0, 0));  // u = asin(0) = 0, v = 0
  CHECK_THROWS_AS(geom::wangLightDirections(0), InvalidArgument);
}

TEST_CASE("Shading kernels match their twin on odd sizes", "[kernel][geom]") {
  auto& ctx = testContext();
  const io::Mesh scene = wallAndBox();
  const io::Mesh soup = triangleSoup(300, 5);
  struct Variant {
    const char* name;
    geom::ShadingOptions o;
  };
  std::vector<Variant> variants(3);
  variants[0].name = "directional, shadows";
  variants[0].o.lights = 5;
  variants[0].o.shadow_map_size = 257;
  variants[1].name = "point lights, shadows";
  variants[1].o.lights = 3;
  variants[1].o.light_distance = 4;
  variants[1].o.shadow_map_size = 131;
  variants[2].name = "ambient occlusion, no shadows";
  variants[2].o.lights = 2;
  variants[2].o.shadows = false;
  variants[2].o.ambient_occlusion = true;
  variants[2].o.ao_directions = 6;
  variants[2].o.shadow_map_size = 97;
  for (const io::Mesh* mesh : {&scene, &soup}) {
    const auto corners = geom::flattenCorners(*mesh);
    const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
    int view = 0;
    for (cv::Size s : {cv::Size(1, 1), cv::Size(17, 13), cv::Size(33, 1), cv::Size(1, 29), cv::Size(257, 131),
                       cv::Size(640, 480)})
      for (const Variant& v : variants) {
        geom::ViewOptions vo;
        vo.width = s.width;
        vo.height = s.height;
        vo.orthographic = (view % 2) == 1;
        const geom::Camera cam = geom::viewCamera(*mesh, (view * 7) % 60, vo);
        ++view;
        CAPTURE(mesh->faceCount(), s.width, s.height, v.name, vo.orthographic, ctx.info().name);
        const auto k = geom::renderShadingBasis(ctx, dmesh, cam, v.o);
        const auto t = geom::ref::renderShadingBasis(corners, cam, v.o);
        compareBases(k, t);
      }
  }
}

TEST_CASE("A plane under each of the 100 lights has shading max(0, n·l), either winding", "[kernel][geom]") {
  auto& ctx = testContext();
  for (bool flip : {false, true}) {
    const io::Mesh wall = wallAndBox(false, flip);
    const geom::Camera cam = orthoCamera({1, 0.4, 0.3}, 181, 173);  // sees the +x side
    geom::ShadingOptions o;
    o.shadow_map_size = 512;
    const auto dirs = geom::wangLightDirections(o.lights);
    for (int which = 0; which < 2; ++which) {
      CAPTURE(flip, which);
      const auto b = which == 0 ? geom::renderShadingBasis(ctx, wall, cam, o) : geom::ref::renderShadingBasis(wall, cam, o);
      REQUIRE(b.images.size() == 100);
      const int covered = cv::countNonZero(b.coverage);
      CHECK(covered > 10000);
      int wrong = 0, black = 0;
      for (size_t i = 0; i < 100; ++i) {
        const float expect = std::max(0.0f, dirs[i][0]);  // n = +x, towards the camera
        cv::Mat err = cv::abs(b.images[i] - expect) > 1e-5f;
        err &= b.coverage;
        wrong += cv::countNonZero(err);
        black += expect == 0.0f;
        CHECK(b.black[i] == (expect == 0.0f));
        CHECK(cv::countNonZero(b.images[i] != 0.0f & ~b.coverage) == 0);
      }
      CHECK(wrong == 0);  // no shadow acne: the slope-scaled bias holds on the plane
      CHECK(b.blackCount() == black);
      CHECK(black > 35);  // about half of the spiral lies behind the plane
      CHECK(black < 65);
    }
  }
}

TEST_CASE("A box casts its shadow on a wall where geometry says", "[kernel][geom]") {
  auto& ctx = testContext();
  const io::Mesh scene = wallAndBox();
  const geom::Camera cam = orthoCamera({1, 0.55, 0.7}, 263, 241);
  for (float distance : {0.0f, 5.0f}) {
    geom::ShadingOptions o;
    o.lights = 1;  // the direction (1, 0, 0)
    o.light_distance = distance;
    for (int which = 0; which < 2; ++which) {
      CAPTURE(distance, which);
      const auto b = which == 0 ? geom::renderShadingBasis(ctx, scene, cam, o) : geom::ref::renderShadingBasis(scene, cam, o);
      const auto maps = geom::ref::rasterize(scene, cam);
      const cv::Vec3d light = distance > 0 ? cv::Vec3d(0.5 + distance, 0, 0) : cv::Vec3d(1, 0, 0);  // bbox centre (0.5, 0, 0)
      int shadowed = 0, lit = 0, wrong = 0;
      for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) {
          if (maps.part.at<int>(y, x) != 0) continue;  // wall pixels only
          const cv::Vec3d p = cam.unproject(x + 0.5, y + 0.5, maps.depth.at<float>(y, x));
          auto inShadow = [&](cv::Vec3d q) {
            const cv::Vec3d d = distance > 0 ? light - q : light;
            return hitsBox(q, d, distance > 0 ? 1.0 : 1e9);
          };
          // Skip pixels within 0.02 (about 7 shadow-map texels) of the shadow's outline.
          const bool s = inShadow(p);
          bool clear = true;
          for (cv::Vec3d e : {cv::Vec3d(0, 0.02, 0), cv::Vec3d(0, -0.02, 0), cv::Vec3d(0, 0, 0.02), cv::Vec3d(0, 0, -0.02)})
            clear &= inShadow(p + e) == s;
          if (!clear) continue;
          const cv::Vec3d l = distance > 0 ? cv::normalize(light - p) : light;
          const float expect = s ? 0.0f : float(l[0]);
          wrong += std::abs(b.images[0].at<float>(y, x) - expect) > 1e-4f;
          (s ? shadowed : lit)++;
        }
      CAPTURE(shadowed, lit);
      CHECK(wrong == 0);
      CHECK(shadowed > 300);
      CHECK(lit > 3000);
      // Without shadows the same pixels are all lit.
      o.shadows = false;
      const auto u = geom::ref::renderShadingBasis(scene, cam, o);
      o.shadows = true;
      cv::Mat darker = (b.images[0] < u.images[0] - 1e-3f) & (maps.part == 0);
      CHECK(cv::countNonZero(darker) >= shadowed);
    }
  }
}

TEST_CASE("Ambient occlusion darkens the wall behind the box and leaves a lone plane open", "[kernel][geom]") {
  auto& ctx = testContext();
  geom::ShadingOptions o;
  o.lights = 1;
  o.shadows = false;
  o.ambient_occlusion = true;
  o.shadow_map_size = 512;
  // Seen from above the box (the ray from the wall's centre towards the camera passes over it).
  const geom::Camera cam = orthoCamera({1, 1.2, 0.3}, 301, 301);
  const auto open = geom::renderShadingBasis(ctx, wallAndBox(false), cam, o);
  double lo = 0;
  cv::minMaxLoc(open.ambient_occlusion, &lo, nullptr, nullptr, nullptr, open.coverage);
  CHECK(lo > 0.97);
  const io::Mesh scene = wallAndBox();
  const auto b = geom::renderShadingBasis(ctx, scene, cam, o);
  const auto maps = geom::ref::rasterize(scene, cam);
  // AO on the wall at (0, y, z): a wall point straight behind the box sees it within about
  // 27° of its normal (cosine-weighted fraction sin² 27° = 0.2 blocked); a corner is open.
  double behind = -1, corner = -1;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      if (maps.part.at<int>(y, x) != 0) continue;
      const cv::Vec3d p = cam.unproject(x + 0.5, y + 0.5, maps.depth.at<float>(y, x));
      const double ao = b.ambient_occlusion.at<float>(y, x);
      CHECK(b.images[0].at<float>(y, x) == Approx(ao * 1.0).margin(1e-5));  // n·l = 1 for the light (1, 0, 0)
      if (std::abs(p[1]) < 0.05 && std::abs(p[2]) < 0.05) behind = std::max(behind, ao);
      if (p[1] < -0.85 && p[2] < -0.85) corner = std::max(corner, ao);
    }
  CAPTURE(behind, corner);
  REQUIRE(behind >= 0);
  REQUIRE(corner >= 0);
  CHECK(behind < 0.9);
  CHECK(corner > 0.93);
}

TEST_CASE("Shading options, gamma and sky shading", "[geom]") {
  geom::ShadingOptions o;
  o.lights = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.shadow_map_size = 8;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.light_distance = -1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.light_distance = 0.5f;  // inside the bounding sphere of the wall (radius about 1.5)
  o.lights = 1;
  const geom::Camera cam = orthoCamera({1, 0.3, 0.2}, 16, 16);
  CHECK_THROWS_AS(geom::ref::renderShadingBasis(wallAndBox(), cam, o), InvalidArgument);

  cv::Mat lin = (cv::Mat_<float>(1, 4) << -1.0f, 0.0f, 0.5f, 2.0f);
  const cv::Mat g = geom::toGamma(lin);
  CHECK(g.at<float>(0, 0) == 0.0f);
  CHECK(g.at<float>(0, 1) == 0.0f);
  CHECK(g.at<float>(0, 2) == Approx(std::pow(0.5, 1 / 2.2)).epsilon(1e-6));
  CHECK(g.at<float>(0, 3) == 1.0f);
  CHECK_THROWS_AS(geom::toGamma(lin, 0), InvalidArgument);

  // Sky shading of an unoccluded plane under 100 lights: 4/n * sum max(0, cos) is about 1.
  geom::ShadingOptions so;
  so.shadows = false;
  const auto b = geom::ref::renderShadingBasis(wallAndBox(false), cam, so);
  const cv::Mat sky = geom::skyShading(b);
  double lo = 0, hi = 0;
  cv::minMaxLoc(sky, &lo, &hi, nullptr, nullptr, b.coverage);
  CHECK(lo > 0.9);
  CHECK(hi <= 1.0);
}

namespace {
// The faces of `c` whose part is `part`, as corners.
geom::MeshCorners cornersOfPart(const geom::MeshCorners& c, int part) {
  geom::MeshCorners out;
  out.has_uvs = c.has_uvs;
  for (size_t f = 0; f < c.faces(); ++f) {
    if (c.parts[f] != part) continue;
    out.positions.insert(out.positions.end(), c.positions.begin() + long(9 * f), c.positions.begin() + long(9 * f + 9));
    out.normals.insert(out.normals.end(), c.normals.begin() + long(9 * f), c.normals.begin() + long(9 * f + 9));
    out.uvs.insert(out.uvs.end(), c.uvs.begin() + long(6 * f), c.uvs.begin() + long(6 * f + 6));
    out.parts.push_back(c.parts[f]);
  }
  return out;
}
}  // namespace

TEST_CASE("Shading scene: a shadow caster darkens the wall like the whole scene but is never seen", "[kernel][geom]") {
  auto& ctx = testContext();
  const auto full = geom::flattenCorners(wallAndBox());
  const auto wall = cornersOfPart(full, 0), box = cornersOfPart(full, 1);
  const geom::Camera cam = orthoCamera({1, 0.55, 0.7}, 263, 241);
  for (float distance : {0.0f, 5.0f}) {
    geom::ShadingOptions o;
    o.lights = 9;
    o.light_distance = distance;
    o.shadow_map_size = 512;
    o.ambient_occlusion = true;
    o.ao_directions = 8;
    geom::ShadingScene scene;
    scene.shadow_casters = &box;
    scene.light_rig = geom::detail::lightRig(full.positions);  // lights where the whole scene put them
    scene.lights = {0, 3, 8};
    CAPTURE(distance, ctx.info().name);
    const auto dwall = geom::DeviceMesh::upload(ctx, wall);
    const auto k = geom::renderShadingBasis(ctx, dwall, cam, o, scene);
    const auto t = geom::ref::renderShadingBasis(wall, cam, o, scene);
    compareBases(k, t);
    const auto whole = geom::ref::renderShadingBasis(full, cam, o);
    const auto maps = geom::ref::rasterize(full, cam);
    const auto wall_only = geom::ref::rasterize(wall, cam);
    // Coverage: the wall's own, box pixels included (the box is not seen).
    CHECK(cv::countNonZero(k.coverage != (wall_only.face >= 0)) == 0);
    CHECK(cv::countNonZero(k.coverage & (maps.part == 1)) > 1000);
    REQUIRE(k.images.size() == 3);
    const cv::Mat wall_px = maps.part == 0;  // the wall where the whole scene shows it
    for (size_t i = 0; i < 3; ++i) {
      CAPTURE(i);
      // Same shadow maps (same frame, same faces), same wall points: the same shading.
      cv::Mat diff = (cv::abs(k.images[i] - whole.images[size_t(scene.lights[i])]) > 1e-5f) & wall_px;
      CHECK(cv::countNonZero(diff) <= int(0.001 * double(diff.total())));
      CHECK(cv::norm(k.directions[i] - whole.directions[size_t(scene.lights[i])]) == 0.0);
    }
    cv::Mat ao_diff = (cv::abs(k.ambient_occlusion - whole.ambient_occlusion) > 1e-5f) & wall_px;
    CHECK(cv::countNonZero(ao_diff) <= int(0.001 * double(ao_diff.total())));
    // Without the caster the wall is brighter somewhere (the box's shadow and occlusion).
    geom::ShadingScene bare = scene;
    bare.shadow_casters = nullptr;
    bare.shadow_frame = geom::detail::lightRig(full.positions);
    const auto open = geom::ref::renderShadingBasis(wall, cam, o, bare);
    int darker = 0;
    for (size_t i = 0; i < 3; ++i) darker += cv::countNonZero((k.images[i] < open.images[i] - 1e-3f) & k.coverage);
    CHECK(darker > 300);
    CHECK(cv::countNonZero((k.images[0] > open.images[0] + 1e-5f) & k.coverage) == 0);  // a caster never brightens
  }
}

TEST_CASE("Shading scene kernels match their twin on odd sizes, and a default scene is the plain basis", "[kernel][geom]") {
  auto& ctx = testContext();
  const io::Mesh soup = triangleSoup(300, 5);
  const auto corners = geom::flattenCorners(soup);
  const auto casters = geom::flattenCorners(triangleSoup(40, 9));
  const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
  int view = 0;
  for (cv::Size s : {cv::Size(1, 1), cv::Size(17, 13), cv::Size(33, 1), cv::Size(257, 131), cv::Size(640, 480)}) {
    geom::ViewOptions vo;
    vo.width = s.width;
    vo.height = s.height;
    vo.orthographic = (view % 2) == 1;
    const geom::Camera cam = geom::viewCamera(soup, (view * 11) % 60, vo);
    ++view;
    geom::ShadingOptions o;
    o.lights = 6;
    o.light_distance = 6;
    o.shadow_map_size = 131;
    o.ambient_occlusion = view % 2 == 0;
    o.ao_directions = 4;
    CAPTURE(s.width, s.height, vo.orthographic, ctx.info().name);
    const auto plain = geom::renderShadingBasis(ctx, dmesh, cam, o);
    const auto dflt = geom::renderShadingBasis(ctx, dmesh, cam, o, geom::ShadingScene{});
    REQUIRE(plain.images.size() == dflt.images.size());
    for (size_t i = 0; i < plain.images.size(); ++i) CHECK(cv::norm(plain.images[i], dflt.images[i], cv::NORM_INF) == 0.0);
    geom::ShadingScene scene;
    scene.shadow_casters = &casters;
    scene.lights = {5, 1};
    compareBases(geom::renderShadingBasis(ctx, dmesh, cam, o, scene), geom::ref::renderShadingBasis(corners, cam, o, scene));
    geom::ShadingScene pts;
    pts.shadow_casters = &casters;
    pts.point_lights = {cv::Vec3f(7, 1, 2), cv::Vec3f(-2, 8, 1)};
    const auto kp = geom::renderShadingBasis(ctx, dmesh, cam, o, pts);
    CHECK(kp.images.size() == 2);
    compareBases(kp, geom::ref::renderShadingBasis(corners, cam, o, pts));
  }
  geom::ShadingScene bad;
  bad.lights = {6};
  CHECK_THROWS_AS(bad.check(6), InvalidArgument);
  bad.lights = {1, 1};
  CHECK_THROWS_AS(bad.check(6), InvalidArgument);
  bad.lights = {};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  bad.point_lights.assign(1, cv::Vec3f(nan, 1.0f, 1.0f));
  CHECK_THROWS_AS(bad.check(6), InvalidArgument);
}

}  // namespace retex::test
