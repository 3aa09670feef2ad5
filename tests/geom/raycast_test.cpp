// Ray casting (lib/geom/raycast): the kernel against its twin (1 ray, counts off the
// work-group size, a large batch), the BVH against brute force, misses, `ignore`, a single
// triangle and the empty mesh.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/rng.h"
#include "geom/raycast.h"
#include "mesh_fixtures.h"
#include "sdf_fixtures.h"
#include "support/cl_support.h"

namespace retex::test {

namespace {

std::vector<geom::Ray> randomRays(int n, std::uint64_t seed, float spread) {
  Rng rng(seed);
  std::vector<geom::Ray> rays(static_cast<size_t>(n));
  for (auto& r : rays) {
    for (int j = 0; j < 3; ++j) r.origin[j] = (rng.uniform() * 2 - 1) * spread;
    double d[3], len = 0;
    do {
      len = 0;
      for (double& v : d) v = rng.normal(), len += v * v;
    } while (len < 1e-6);
    for (int j = 0; j < 3; ++j) r.dir[j] = float(d[j] / std::sqrt(len));
    r.tmin = 0;
    r.tmax = 100;
  }
  return rays;
}

// Brute force in double: the closest t of any face (not `ignore`), Moller-Trumbore.
geom::RayHit bruteForce(const std::vector<float>& pos, const geom::Ray& r, int ignore) {
  geom::RayHit best;
  double bt = r.tmax;
  for (size_t f = 0; f < pos.size() / 9; ++f) {
    if (int(f) == ignore) continue;
    const float* p = &pos[f * 9];
    cv::Vec3d v0(p[0], p[1], p[2]), e1(p[3] - p[0], p[4] - p[1], p[5] - p[2]), e2(p[6] - p[0], p[7] - p[1], p[8] - p[2]);
    cv::Vec3d o(r.origin[0], r.origin[1], r.origin[2]), d(r.dir[0], r.dir[1], r.dir[2]);
    const cv::Vec3d pv = d.cross(e2);
    const double det = e1.dot(pv);
    if (det == 0) continue;
    const cv::Vec3d s = o - v0;
    const double u = s.dot(pv) / det;
    if (u < 0 || u > 1) continue;
    const cv::Vec3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double t = e2.dot(q) / det;
    if (t > r.tmin && t < bt) bt = t, best = {float(t), int(f)};
  }
  return best;
}

std::vector<float> positionsOf(const io::Mesh& m) {
  std::vector<float> p;
  for (auto f : m.tri.faces())
    for (auto v : m.tri.fv_range(f)) {
      const auto& q = m.tri.point(v);
      p.insert(p.end(), {q[0], q[1], q[2]});
    }
  return p;
}

}  // namespace

TEST_CASE("raycast: kernel matches its twin", "[kernel][geom]") {
  cl::Context& ctx = testContext();
  const io::Mesh soup = triangleSoup(3000, 5, 0.15f);
  const geom::Bvh bvh = geom::buildBvh(soup);
  geom::RayCaster caster(ctx, bvh);
  // 1 ray, counts not divisible by the work-group size, and a large batch.
  for (int n : {1, 7, 257, 1001, 65537}) {
    const auto rays = randomRays(n, 100 + std::uint64_t(n), 1.2f);
    std::vector<int> ignore(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) ignore[size_t(i)] = i % 3 == 0 ? i % 3000 : -1;
    for (bool with_ignore : {false, true}) {
      const auto& ig = with_ignore ? ignore : std::vector<int>{};
      const auto k = caster.cast(rays, ig);
      const auto r = geom::ref::castRays(bvh, rays, ig);
      CAPTURE(n, with_ignore, ctx.info().label());
      REQUIRE(k.size() == size_t(n));
      // Tolerance: the same float32 operations in the same order (no fma on either side),
      // so hits agree exactly but for division rounding (OpenCL allows 2.5 ulp): t within
      // 1e-5 relative; a different face only on a tie (equal t to that tolerance).
      int hit = 0, bad = 0;
      for (int i = 0; i < n; ++i) {
        const auto& a = k[size_t(i)];
        const auto& b = r[size_t(i)];
        hit += b.face >= 0;
        const bool ok = (a.face < 0 && b.face < 0 && a.t == -1 && b.t == -1) ||
                        (a.face >= 0 && b.face >= 0 && std::abs(a.t - b.t) <= 1e-5f * std::max(1.0f, b.t));
        if (!ok) ++bad;
      }
      CAPTURE(hit, bad);
      CHECK(bad == 0);
      if (n > 1000) CHECK(hit > n / 10);  // the batch exercises hits, not only misses
    }
  }
}

TEST_CASE("raycast: the BVH finds the brute-force closest hit", "[geom]") {
  const io::Mesh mesh = dumbbellMesh(40, 20);
  const std::vector<float> pos = positionsOf(mesh);
  for (int leaf : {1, 4, 16}) {
    geom::BvhOptions bo;
    bo.leaf_size = leaf;
    const geom::Bvh bvh = geom::buildBvh(pos, bo);
    // Every face exactly once, within the depth bound.
    std::vector<int> seen(pos.size() / 9, 0);
    for (int f : bvh.face) ++seen[size_t(f)];
    CHECK(std::count(seen.begin(), seen.end(), 1) == long(seen.size()));
    CHECK(bvh.depth <= geom::kBvhMaxDepth);
    auto rays = randomRays(3000, 7, 2.0f);
    for (auto& r : rays) r.origin[2] = r.origin[2] * 1.5f + 3.0f;  // around the dumbbell (z in [0, 6])
    const auto hits = geom::ref::castRays(bvh, rays);
    int bad = 0, hit = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
      const geom::RayHit b = bruteForce(pos, rays[i], -1);
      hit += b.face >= 0;
      if ((b.face < 0) != (hits[i].face < 0) || (b.face >= 0 && std::abs(b.t - hits[i].t) > 1e-4f * std::max(1.0f, b.t))) ++bad;
    }
    CAPTURE(leaf, bvh.nodes.size(), bvh.depth, hit, bad);
    // Tolerance: float32 against double; a ray grazing a shared edge may differ: at most 0.1%.
    CHECK(bad <= 3);
    CHECK(hit > 300);
  }
}

TEST_CASE("raycast: misses, ignore and the ray interval", "[kernel][geom]") {
  cl::Context& ctx = testContext();
  const io::Mesh cube = cubeMesh(0.5f);
  const geom::Bvh bvh = geom::buildBvh(cube);
  geom::RayCaster caster(ctx, bvh);
  // From the centre along +x: the +x side at t = 0.5; pointing away from outside: a miss;
  // tmax short of the side: a miss; from outside through the cube: the near side at t = 1.5.
  std::vector<geom::Ray> rays = {{{0, 0.1f, 0.2f}, 0, {1, 0, 0}, 10},
                                 {{3, 0, 0}, 0, {1, 0, 0}, 10},
                                 {{0, 0.1f, 0.2f}, 0, {1, 0, 0}, 0.4f},
                                 {{-2, 0.1f, 0.2f}, 0, {1, 0, 0}, 10},
                                 {{0, 0.1f, 0.2f}, 0.6f, {1, 0, 0}, 10}};
  for (int pass = 0; pass < 2; ++pass) {
    const auto h = pass == 0 ? caster.cast(rays) : geom::ref::castRays(bvh, rays);
    CAPTURE(pass);
    CHECK(h[0].t == Approx(0.5f).margin(1e-6));
    CHECK(cube.partOf(io::TriMesh::FaceHandle(h[0].face)) == cube.findPart("+x"));
    CHECK(h[1].face == -1);
    CHECK(h[1].t == -1);
    CHECK(h[2].face == -1);
    CHECK(h[3].t == Approx(1.5f).margin(1e-6));
    CHECK(cube.partOf(io::TriMesh::FaceHandle(h[3].face)) == cube.findPart("-x"));
    CHECK(h[4].face == -1);  // tmin beyond the only side ahead
    // Ignoring the face hit: the ray goes on to the next (none ahead from inside: a miss).
    std::vector<int> ig(rays.size(), -1);
    ig[3] = h[3].face;
    const auto g = pass == 0 ? caster.cast(rays, ig) : geom::ref::castRays(bvh, rays, ig);
    CHECK(g[3].t == Approx(2.5f).margin(1e-6));
    CHECK(cube.partOf(io::TriMesh::FaceHandle(g[3].face)) == cube.findPart("+x"));
  }
  CHECK(caster.cast({}).empty());
  CHECK_THROWS_AS(caster.cast(rays, {1, 2}), InvalidArgument);
}

TEST_CASE("raycast: one triangle, degenerate and empty meshes", "[kernel][geom]") {
  cl::Context& ctx = testContext();
  const std::vector<float> one = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const geom::Bvh bvh = geom::buildBvh(one);
  CHECK(bvh.nodes.size() == 1);
  CHECK(bvh.depth == 1);
  geom::RayCaster caster(ctx, bvh);
  const std::vector<geom::Ray> rays = {{{0.2f, 0.2f, 1}, 0, {0, 0, -1}, 5}, {{0.2f, 0.2f, -1}, 0, {0, 0, 1}, 5},
                                       {{0.8f, 0.8f, 1}, 0, {0, 0, -1}, 5}, {{0.2f, 0.2f, 1}, 0, {1, 0, 0}, 5}};
  for (const auto& h : {caster.cast(rays), geom::ref::castRays(bvh, rays)}) {
    CHECK(h[0].face == 0);
    CHECK(h[0].t == Approx(1.0f));
    CHECK(h[1].face == 0);  // both sides count
    CHECK(h[2].face == -1); // outside the triangle
    CHECK(h[3].face == -1); // parallel
  }
  // A zero-area triangle is built but never hit.
  const std::vector<float> flat = {0, 0, 0, 1, 0, 0, 2, 0, 0};
  const geom::Bvh fb = geom::buildBvh(flat);
  CHECK(geom::ref::castRays(fb, {{{0.5f, 0, 1}, 0, {0, 0, -1}, 5}})[0].face == -1);
  CHECK(geom::RayCaster(ctx, fb).cast({{{0.5f, 0, 1}, 0, {0, 0, -1}, 5}})[0].face == -1);
  // Empty and malformed inputs: clear errors.
  CHECK_THROWS_WITH(geom::buildBvh(std::vector<float>{}), Catch::Contains("no faces"));
  CHECK_THROWS_AS(geom::buildBvh(std::vector<float>{}), InvalidInput);
  CHECK_THROWS_AS(geom::buildBvh(std::vector<float>{0, 0, 0, 1}), InvalidInput);
  CHECK_THROWS_AS(geom::buildBvh(io::Mesh{}), InvalidInput);
  std::vector<float> nan = one;
  nan[4] = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(geom::buildBvh(nan), InvalidInput);
  geom::BvhOptions bo;
  bo.leaf_size = 0;
  CHECK_THROWS_WITH(bo.check(), Catch::Contains("leaf_size"));
  bo = {};
  bo.bins = 1;
  CHECK_THROWS_WITH(bo.check(), Catch::Contains("bins"));
}

}  // namespace retex::test
