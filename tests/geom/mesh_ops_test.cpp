// Mesh utilities: normalization transforms (and cameras mapped through them), part
// adjacency by positions, symmetric part groups.
#include <string>
#include <vector>

#include "core/error.h"
#include "geom/camera.h"
#include "geom/mesh_ops.h"
#include "io/mesh_io.h"
#include "mesh_fixtures.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

struct BoxSpec {
  cv::Vec3f lo, hi;
};

// One axis-aligned box per part (8 vertices each, separate shells), 12 triangles each.
io::Mesh boxesMesh(const std::vector<BoxSpec>& boxes) {
  io::MeshData d;
  d.part_names.clear();
  for (size_t b = 0; b < boxes.size(); ++b) {
    d.part_names.push_back("box" + std::to_string(b));
    const int base = int(d.positions.size());
    for (int i = 0; i < 8; ++i)
      d.positions.push_back({(i & 1) ? boxes[b].hi[0] : boxes[b].lo[0], (i & 2) ? boxes[b].hi[1] : boxes[b].lo[1],
                             (i & 4) ? boxes[b].hi[2] : boxes[b].lo[2]});
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
      d.addFace({base + q[0], base + q[1], base + q[2]}, int(b));
      d.addFace({base + q[0], base + q[2], base + q[3]}, int(b));
    }
  }
  return io::buildMesh(d, {}, "boxes");
}

cv::Vec3d transformed(const OpenMesh::Vec3f& p, const geom::Similarity& s) { return s.apply({p[0], p[1], p[2]}); }

}  // namespace

TEST_CASE("normalizeUnitBox and normalizeUnitDiameter return the transform and leave the mesh alone", "[geom]") {
  const io::Mesh mesh = boxesMesh({{{1, 0, 0}, {3, 1, 0.5f}}});
  const auto before = mesh.bounds();

  const geom::Similarity box = geom::normalizeUnitBox(mesh);
  const cv::Vec3d lo = transformed(before.first, box), hi = transformed(before.second, box);
  CHECK(hi[0] - lo[0] == Approx(1.0));
  CHECK(hi[1] - lo[1] == Approx(0.5));
  CHECK(cv::norm(0.5 * (lo + hi)) == Approx(0.0).margin(1e-12));

  const geom::Similarity dia = geom::normalizeUnitDiameter(mesh);
  const cv::Vec3d dlo = transformed(before.first, dia), dhi = transformed(before.second, dia);
  CHECK(cv::norm(dhi - dlo) == Approx(1.0));
  CHECK(cv::norm(0.5 * (dlo + dhi)) == Approx(0.0).margin(1e-12));

  // inverse() undoes it.
  const cv::Vec3d back = dia.inverse().apply(dhi);
  CHECK(cv::norm(back - cv::Vec3d(3, 1, 0.5)) < 1e-12);
  // The mesh itself is not moved.
  CHECK(mesh.bounds().first == before.first);
  CHECK(mesh.bounds().second == before.second);

  CHECK_THROWS_AS(geom::normalizeUnitBox(io::Mesh()), InvalidInput);
}

TEST_CASE("transformCamera sees the normalized mesh at the same pixels, depth scaled", "[geom]") {
  const io::Mesh mesh = boxesMesh({{{1, 0, 0}, {3, 1, 0.5f}}});
  const geom::Similarity s = geom::normalizeUnitDiameter(mesh);
  for (bool ortho : {false, true}) {
    CAPTURE(ortho);
    geom::Camera cam = geom::lookAt({6, 4, 5}, {2, 0.5, 0.25}, {0, 1, 0});
    cam.width = 640;
    cam.height = 480;
    cam.K = ortho ? cv::Matx33d(80, 0, 320, 0, 80, 240, 0, 0, 1) : cv::Matx33d(500, 0, 320, 0, 500, 240, 0, 0, 1);
    cam.orthographic = ortho;
    const geom::Camera cam2 = geom::transformCamera(cam, s);
    REQUIRE_NOTHROW(cam2.check());
    for (const auto v : mesh.tri.vertices()) {
      const auto& p = mesh.tri.point(v);
      const cv::Vec3d a = cam.project({p[0], p[1], p[2]});
      const cv::Vec3d b = cam2.project(transformed(p, s));
      CHECK(std::abs(a[0] - b[0]) < 1e-9);
      CHECK(std::abs(a[1] - b[1]) < 1e-9);
      CHECK(b[2] == Approx(a[2] * s.scale));
    }
  }
}

TEST_CASE("partAdjacency finds parts whose vertex positions coincide, across separate shells", "[geom]") {
  SECTION("cube sides (one part each, no shared vertices): each touches its 4 neighbours, not its opposite") {
    const io::Mesh cube = cubeMesh();
    const auto adj = geom::partAdjacency(cube);
    REQUIRE(adj.size() == 6);
    for (int p = 0; p < 6; ++p) {
      CAPTURE(p);
      const int opposite = p ^ 1;  // parts are +x, -x, +y, -y, +z, -z
      CHECK(adj[p].size() == 4);
      CHECK(std::find(adj[p].begin(), adj[p].end(), opposite) == adj[p].end());
      CHECK(std::find(adj[p].begin(), adj[p].end(), p) == adj[p].end());
    }
  }
  SECTION("stacked boxes touch, a distant one does not; epsilon is respected") {
    const io::Mesh m = boxesMesh({{{0, 0, 0}, {1, 1, 1}}, {{0, 1, 0}, {1, 2, 1}}, {{3, 0, 0}, {4, 1, 1}}});
    const auto adj = geom::partAdjacency(m);
    CHECK(adj[0] == std::vector<int>{1});
    CHECK(adj[1] == std::vector<int>{0});
    CHECK(adj[2].empty());
    // A gap of 0.01 (diagonal ~4.5): adjacent at epsilon 1e-2, not at the default 1e-4.
    const io::Mesh gap = boxesMesh({{{0, 0, 0}, {1, 1, 1}}, {{0, 1.01f, 0}, {1, 2, 1}}, {{3, 0, 0}, {4, 1, 1}}});
    CHECK(geom::partAdjacency(gap)[0].empty());
    geom::PartAdjacencyOptions wide;
    wide.epsilon = 1e-2;
    CHECK(geom::partAdjacency(gap, wide)[0] == std::vector<int>{1});
    wide.epsilon = 0;
    CHECK_THROWS_AS(wide.check(), InvalidArgument);
  }
}

TEST_CASE("symmetricPartGroups pairs mirrored parts across the best axis plane", "[geom]") {
  SECTION("two mirrored legs and a central seat") {
    const io::Mesh m = boxesMesh({{{-2, 0, 0}, {-1.5f, 3, 0.5f}},    // left leg
                                  {{-1, 3, -1}, {1, 3.5f, 1}},       // seat (centred in x)
                                  {{1.5f, 0, 0}, {2, 3, 0.5f}},      // right leg = mirror of the left in x
                                  {{-0.5f, 3.5f, 0.6f}, {0.5f, 5, 1}}});  // back, centred in x
    const geom::SymmetryGroups g = geom::symmetricPartGroups(m);
    CHECK(g.axis == 0);
    CHECK(g.plane == Approx(0.0));
    REQUIRE(g.groups.size() == 1);
    CHECK(g.groups[0] == std::vector<int>{0, 2});
    CHECK(g.self_symmetric == std::vector<int>{1, 3});
  }
  SECTION("an asymmetric pair forms no group") {
    // Same centres mirrored, but the second box is twice as long in y: extents differ.
    const io::Mesh m = boxesMesh({{{-2, 0, 0}, {-1, 1, 1}}, {{1, 0, 0}, {2, 2, 1}}, {{-0.2f, 2.5f, 0}, {0.9f, 3, 1}}});
    const geom::SymmetryGroups g = geom::symmetricPartGroups(m);
    CHECK(g.groups.empty());
  }
  SECTION("mirror across z is found when x is not symmetric") {
    const io::Mesh m = boxesMesh({{{0, 0, -3}, {1, 1, -2}}, {{0, 0, 2}, {1, 1, 3}}, {{0, 0, -1}, {4, 1, 1}}});
    const geom::SymmetryGroups g = geom::symmetricPartGroups(m);
    CHECK(g.axis == 2);
    REQUIRE(g.groups.size() == 1);
    CHECK(g.groups[0] == std::vector<int>{0, 1});
  }
}

TEST_CASE("part adjacency and symmetric groups on the PELLO chair", "[geom][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/morse_furniture/IKEA_chair_PELLO.obj");
  const io::Mesh mesh = io::readMesh(data / "meshes/morse_furniture/IKEA_chair_PELLO.obj");
  const auto adj = geom::partAdjacency(mesh);
  REQUIRE(int(adj.size()) == mesh.partCount());
  // Symmetric relation, no self loops.
  size_t edges = 0;
  for (int i = 0; i < mesh.partCount(); ++i)
    for (int j : adj[i]) {
      CHECK(j != i);
      CHECK(std::find(adj[j].begin(), adj[j].end(), i) != adj[j].end());
      ++edges;
    }
  const geom::SymmetryGroups g = geom::symmetricPartGroups(mesh);
  std::string text;
  for (const auto& group : g.groups) {
    text += "{";
    for (int p : group) {
      text += mesh.part_names[p];
      text += " ";
    }
    text += "} ";
  }
  WARN("PELLO: " << mesh.partCount() << " parts, " << edges / 2 << " adjacent pairs; symmetry axis " << g.axis
                 << ", groups: " << text << "; self-symmetric: " << g.self_symmetric.size());
  // A chair is left-right symmetric: some plane must pair up parts or map them onto themselves.
  CHECK(g.axis >= 0);
  CHECK(g.groups.size() + g.self_symmetric.size() > 0);
}

}  // namespace retex::test
