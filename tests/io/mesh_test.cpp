#include <cmath>

#include "io/mesh.h"
#include "io/mesh_io.h"
#include "io_test_util.h"
#include "support/test_support.h"

using namespace retex;
using namespace retex::io;
using retex::test::cubeData;
using retex::test::cubeMesh;

namespace {

// The UV of vertex `v` in face `f` (through the halfedge pointing at v).
OpenMesh::Vec2f cornerUv(const Mesh& m, TriMesh::FaceHandle f, int v) {
  for (auto h : m.tri.fh_range(f)) {
    if (m.tri.to_vertex_handle(h).idx() == v) return m.tri.texcoord2D(h);
  }
  FAIL("vertex not in face");
  return {};
}

}  // namespace

TEST_CASE("buildMesh triangulates the cube with parts and per-corner UVs", "[io][mesh]") {
  const Mesh m = cubeMesh();
  CHECK(m.vertexCount() == 8);
  CHECK(m.faceCount() == 12);
  CHECK(m.partCount() == 2);
  CHECK(m.part_names == std::vector<std::string>{"caps", "sides"});
  CHECK(m.partFaceCounts() == std::vector<size_t>{4, 8});
  CHECK(m.stats.polygons_triangulated == 6);
  CHECK(m.stats.faces_read == 6);
  CHECK(m.stats.degenerate_faces_dropped == 0);
  CHECK(m.has_uvs);
  CHECK_FALSE(m.has_normals);
  CHECK(isManifold(m));
  CHECK(manifoldReport(m).empty());
  for (auto v : m.tri.vertices()) CHECK_FALSE(m.tri.is_boundary(v));  // closed surface
}

TEST_CASE("fan triangulation keeps the corner UVs of each quad", "[io][mesh]") {
  const Mesh m = cubeMesh();
  const MeshData d = cubeData();
  // The first quad {0,2,3,1} has UVs (u0,.2) (u1,.2) (u1,.8) (u0,.8): the first
  // triangle (0,2,3) must carry them at vertices 0, 2, 3.
  const auto f0 = m.tri.face_handle(0);
  CHECK(cornerUv(m, f0, 0) == d.uvs[0]);
  CHECK(cornerUv(m, f0, 2) == d.uvs[1]);
  CHECK(cornerUv(m, f0, 3) == d.uvs[2]);
  const auto f1 = m.tri.face_handle(1);
  CHECK(cornerUv(m, f1, 1) == d.uvs[3]);
  // Vertex 0 has different UVs in different faces (a seam).
  bool seam = false;
  for (auto f : m.tri.faces()) {
    for (auto h : m.tri.fh_range(f)) {
      if (m.tri.to_vertex_handle(h).idx() == 0 && m.tri.texcoord2D(h) != d.uvs[0]) seam = true;
    }
  }
  CHECK(seam);
}

TEST_CASE("computed normals are unit and point outwards", "[io][mesh]") {
  const Mesh m = cubeMesh();
  for (auto f : m.tri.faces()) {
    OpenMesh::Vec3f c(0, 0, 0);
    for (auto v : m.tri.fv_range(f)) c += m.tri.point(v);
    c /= 3.0f;
    const OpenMesh::Vec3f out = c - OpenMesh::Vec3f(0.5f, 0.5f, 0.5f);
    CHECK(OpenMesh::dot(m.tri.normal(f), out) > 0);
    CHECK(m.tri.normal(f).norm() == Approx(1.0f));
  }
  for (auto v : m.tri.vertices()) CHECK(m.tri.normal(v).norm() == Approx(1.0f));
}

TEST_CASE("Mesh copies re-bind the part property", "[io][mesh]") {
  const Mesh a = cubeMesh();
  Mesh b = a;
  REQUIRE(b.faceCount() == a.faceCount());
  b.setPart(b.tri.face_handle(0), 1);
  CHECK(a.partOf(a.tri.face_handle(0)) == 0);  // the copy is deep
  CHECK(b.partOf(b.tri.face_handle(0)) == 1);

  // Assigning into a mesh that carries other face properties: the handle must
  // name the assigned mesh's part property, not a stale index.
  Mesh c;
  OpenMesh::FPropHandleT<float> extra;
  c.tri.add_property(extra, "extra");
  c = a;
  for (auto f : a.tri.faces()) CHECK(c.partOf(c.tri.face_handle(f.idx())) == a.partOf(f));
  Mesh d(c);
  for (auto f : a.tri.faces()) CHECK(d.partOf(d.tri.face_handle(f.idx())) == a.partOf(f));
  CHECK(d.part_names == a.part_names);
  CHECK(d.has_uvs);
}

TEST_CASE("default Mesh has one part and addPart/findPart work", "[io][mesh]") {
  Mesh m;
  CHECK(m.partCount() == 1);
  CHECK(m.part_names[0] == "default");
  CHECK(m.addPart("seat", "Wood") == 1);
  CHECK(m.findPart("seat") == 1);
  CHECK(m.findPart("nope") == -1);
  CHECK(m.part_materials.size() == 2);
  REQUIRE_THROWS_AS(m.addPart(""), InvalidArgument);
}

TEST_CASE("degenerate faces are dropped and counted", "[io][mesh]") {
  MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  d.addFace({0, 1, 2});
  d.addFace({1, 3, 2});
  d.addFace({1, 1, 3});        // repeated vertex
  d.addFace({1, 3, 3, 1});     // collapses to an edge
  d.addFace({3, 2, 3, 1});     // non-consecutive repeat: both fan triangles degenerate
  const Mesh m = buildMesh(d, {}, "t");
  CHECK(m.faceCount() == 2);
  CHECK(m.stats.degenerate_faces_dropped == 4);
}

TEST_CASE("non-manifold faces are split off and reported", "[io][mesh]") {
  // Three triangles on one edge (0,1): the third makes a complex edge.
  MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  d.addFace({0, 1, 2});
  d.addFace({1, 0, 3});
  d.addFace({0, 1, 4});
  const Mesh m = buildMesh(d, {}, "fin.obj");
  CHECK(m.faceCount() == 3);
  CHECK(m.stats.nonmanifold_faces_split == 1);
  CHECK(m.stats.vertices_duplicated == 3);
  CHECK(m.vertexCount() == 8);
  CHECK_FALSE(isManifold(m));
  CHECK(manifoldReport(m).find("split off") != std::string::npos);
  REQUIRE_INVALID_INPUT(requireManifold(m, "fin.obj"), "not manifold");

  MeshBuildOptions strict;
  strict.split_non_manifold = false;
  REQUIRE_INVALID_INPUT(buildMesh(d, strict, "fin.obj"), "non-manifold");
}

TEST_CASE("a bow-tie vertex is non-manifold", "[io][mesh]") {
  MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
  d.addFace({0, 1, 2});
  d.addFace({0, 3, 4});
  const Mesh m = buildMesh(d, {}, "bowtie");
  CHECK(m.faceCount() == 2);
  CHECK_FALSE(isManifold(m));
  CHECK(manifoldReport(m).find("non-manifold vertices") != std::string::npos);
}

TEST_CASE("buildMesh rejects bad data", "[io][mesh]") {
  MeshData empty;
  empty.positions = {{0, 0, 0}};
  REQUIRE_INVALID_INPUT(buildMesh(empty, {}, "e"), "mesh has no faces");

  MeshData nan = cubeData();
  nan.positions[3][1] = std::nanf("");
  REQUIRE_INVALID_INPUT(buildMesh(nan, {}, "n"), "non-finite");

  MeshData idx = cubeData();
  idx.corner_vertex[5] = 8;
  REQUIRE_INVALID_INPUT(buildMesh(idx, {}, "i"), "references vertex 8");

  MeshData part = cubeData();
  part.face_part[2] = 7;
  REQUIRE_INVALID_INPUT(buildMesh(part, {}, "p"), "part id 7");

  MeshData all_degenerate;
  all_degenerate.positions = {{0, 0, 0}, {1, 0, 0}};
  all_degenerate.addFace({0, 1, 1});
  REQUIRE_INVALID_INPUT(buildMesh(all_degenerate, {}, "d"), "mesh has no faces");
}

TEST_CASE("unused vertices are dropped unless asked to keep them", "[io][mesh]") {
  MeshData d = cubeData();
  d.positions.emplace_back(5, 5, 5);
  const Mesh m = buildMesh(d, {}, "u");
  CHECK(m.vertexCount() == 8);
  CHECK(m.stats.unused_vertices_dropped == 1);
  MeshBuildOptions keep;
  keep.drop_unused_vertices = false;
  CHECK(buildMesh(d, keep, "u").vertexCount() == 9);
  const auto [lo, hi] = m.bounds();
  CHECK(lo == OpenMesh::Vec3f(0, 0, 0));
  CHECK(hi == OpenMesh::Vec3f(1, 1, 1));
}

namespace {
// Two triangles whose corner normals differ at the shared vertices 1 and 2 (one unnormalised).
Mesh twoTrianglesWithNormals() {
  MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  d.normals = {{0, 0, 2}, {0, 0.6f, 0.8f}};
  d.addFace({0, 1, 2}, 0, {}, {0, 0, 0});
  d.addFace({1, 3, 2}, 0, {}, {1, 0, 1});
  return buildMesh(d, {}, "n");
}
}  // namespace

TEST_CASE("input normals are averaged per vertex and normalised", "[io][mesh]") {
  const Mesh m = twoTrianglesWithNormals();
  REQUIRE(m.has_normals);
  CHECK(m.tri.normal(m.tri.vertex_handle(0)) == OpenMesh::Vec3f(0, 0, 1));
  const auto n1 = m.tri.normal(m.tri.vertex_handle(1));  // (0,0,1) + (0,.6,.8), normalised
  CHECK(n1.norm() == Approx(1.0f));
  CHECK(n1[1] > 0.1f);
  CHECK(m.tri.normal(m.tri.vertex_handle(3)) == OpenMesh::Vec3f(0, 0, 1));
  CHECK(m.tri.normal(m.tri.vertex_handle(2)) == m.tri.normal(m.tri.vertex_handle(1)));
  CHECK(m.tri.normal(m.tri.vertex_handle(2))[1] == Approx(0.6f / std::sqrt(0.36f + 1.8f * 1.8f)));
}

// ---- corner normals (issue 19, item 3) ----

TEST_CASE("input normals are kept per corner", "[io][mesh][normals]") {
  const Mesh m = twoTrianglesWithNormals();
  REQUIRE(m.has_normals);
  for (auto f : m.tri.faces()) {
    const bool second = f.idx() == 1;
    for (auto h : m.tri.fh_range(f)) {
      const int v = m.tri.to_vertex_handle(h).idx();
      const OpenMesh::Vec3f expect = (second && v != 3) ? OpenMesh::Vec3f(0, 0.6f, 0.8f) : OpenMesh::Vec3f(0, 0, 1);
      CAPTURE(f.idx(), v);
      CHECK((m.cornerNormal(h) - expect).norm() < 1e-6f);
    }
  }
}

TEST_CASE("a mesh without normals gets corner normals split at 30 degrees, without new vertices",
          "[io][mesh][normals]") {
  const Mesh cube = cubeMesh(false);
  REQUIRE_FALSE(cube.has_normals);
  CHECK(cube.crease_angle_deg == kDefaultCreaseAngleDeg);
  CHECK(cube.vertexCount() == 8);
  CHECK(isManifold(cube));
  for (auto f : cube.tri.faces())
    for (auto h : cube.tri.fh_range(f)) {
      const auto n = cube.cornerNormal(h), fn = cube.tri.normal(f);
      CHECK((n | fn) == Approx(1).margin(1e-6));  // every corner of a face: exactly the face normal
    }
  // Vertex normals stay OpenMesh's average (e.g. for PLY output).
  const auto vn = cube.tri.normal(cube.tri.vertex_handle(0));
  CHECK(std::abs(vn[0]) == Approx(1 / std::sqrt(3.0f)).margin(1e-5));

  // updateNormals follows the same rule, at any crease; 180 = smooth, recorded.
  Mesh smooth = cube;
  smooth.updateNormals(180);
  CHECK(smooth.crease_angle_deg == 180);
  for (auto f : smooth.tri.faces())
    for (auto h : smooth.tri.fh_range(f)) CHECK((smooth.cornerNormal(h) | smooth.tri.normal(f)) < 0.99f);
  // Moving the geometry and updating keeps faces flat.
  Mesh moved = cube;
  for (auto v : moved.tri.vertices()) moved.tri.set_point(v, moved.tri.point(v) * 2.0f + OpenMesh::Vec3f(0, 0, 3));
  moved.updateNormals();
  for (auto f : moved.tri.faces())
    for (auto h : moved.tri.fh_range(f)) CHECK((moved.cornerNormal(h) | moved.tri.normal(f)) == Approx(1).margin(1e-6));
  CHECK_THROWS_AS(creaseNormals(cube, -1), InvalidArgument);
}

TEST_CASE("real furniture without vn: corner normals split at creases, the mesh unchanged", "[io][mesh][normals][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/morse_furniture/IKEA_low_table_LACK_1.obj");
  for (const char* name : {"IKEA_low_table_LACK_1.obj", "IKEA_chair_PELLO.obj"}) {
    CAPTURE(name);
    const fs::path path = data / "meshes/morse_furniture" / name;
    const Mesh m = readMesh(path);
    REQUIRE_FALSE(m.has_normals);
    // No vertex duplicated for the normals: only the loader's own accounting.
    CHECK(m.vertexCount() ==
          m.stats.vertices_read - m.stats.unused_vertices_dropped + m.stats.vertices_duplicated);
    size_t corners = 0, flat = 0;
    double worst = 1;
    for (auto f : m.tri.faces())
      for (auto h : m.tri.fh_range(f)) {
        const auto n = m.cornerNormal(h);
        CHECK(n.norm() == Approx(1).margin(1e-4));
        const double c = n | m.tri.normal(f);
        worst = std::min(worst, c);
        ++corners;
        if (c > 1 - 1e-6) ++flat;
      }
    // Box furniture (the LACK table): most corners lie on flat faces and get exactly the
    // face normal; on the bent-wood PELLO too no corner normal leans far into its face.
    INFO(flat << " of " << corners << " corners flat; worst cos " << worst);
    if (std::string(name).find("LACK") != std::string::npos) CHECK(double(flat) / double(corners) > 0.5);
    CHECK(worst > std::cos(60 * 3.14159265 / 180));
  }
}
