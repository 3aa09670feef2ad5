#include <set>

#include "io/mesh_io.h"
#include "io_test_util.h"
#include "support/test_support.h"

using namespace retex;
using namespace retex::io;
using retex::test::cubeMesh;
using retex::test::freshTempDir;
using retex::test::writeBytes;

namespace {

fs::path writeObj(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  writeBytes(p, text);
  return p;
}

std::vector<std::string> partsOfFaces(const Mesh& m) {
  std::vector<std::string> out;
  for (auto f : m.tri.faces()) out.push_back(m.part_names[static_cast<size_t>(m.partOf(f))]);
  return out;
}

// Expects readMesh to fail with InvalidInput whose subject is "<path>:<line>".
void expectLineError(const fs::path& path, int line, const std::string& needle) {
  try {
    readMesh(path);
    FAIL("expected InvalidInput for " << path);
  } catch (const InvalidInput& e) {
    INFO(e.what());
    CHECK(e.subject() == path.string() + ":" + std::to_string(line));
    CHECK(std::string(e.what()).find(needle) != std::string::npos);
  }
}

const char* kQuadObj =
    "# two quads, two groups\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "vn 0 0 1\n"
    "g left\nusemtl Red\n"
    "f 1/1/1 2/2/1 3/3/1 4/4/1\n"
    "g right side\n"
    "f 2/1/1 5/2/1 6/3/1 3/4/1\n";

}  // namespace

TEST_CASE("OBJ: groups become parts, v/vt/vn corners fill UVs and normals", "[io][obj]") {
  const auto dir = freshTempDir("obj_basic");
  const Mesh m = readMesh(writeObj(dir, "q.obj", kQuadObj));
  CHECK(m.faceCount() == 4);
  CHECK(m.stats.polygons_triangulated == 2);
  CHECK(m.part_names == std::vector<std::string>{"left", "right side"});
  CHECK(m.part_materials == std::vector<std::string>{"Red", "Red"});  // usemtl state carries on
  CHECK(m.partFaceCounts() == std::vector<size_t>{2, 2});
  REQUIRE(m.has_uvs);
  REQUIRE(m.has_normals);
  for (auto v : m.tri.vertices()) CHECK(m.tri.normal(v) == OpenMesh::Vec3f(0, 0, 1));
  // Vertex 2 (index 1) has UV (1,0) in the left quad and (0,0) in the right one.
  std::set<std::pair<float, float>> uvs_of_v1;
  for (auto f : m.tri.faces()) {
    for (auto h : m.tri.fh_range(f)) {
      if (m.tri.to_vertex_handle(h).idx() == 1) uvs_of_v1.insert({m.tri.texcoord2D(h)[0], m.tri.texcoord2D(h)[1]});
    }
  }
  CHECK(uvs_of_v1 == std::set<std::pair<float, float>>{{1.f, 0.f}, {0.f, 0.f}});
}

TEST_CASE("OBJ: o names parts only without g, default part only when used", "[io][obj]") {
  const auto dir = freshTempDir("obj_groups");
  const std::string verts = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 2 0\n";
  {
    const Mesh m = readMesh(writeObj(dir, "a.obj", verts + "f 1 2 3\no Chair\nf 2 4 3\ng seat\nf 4 5 3\n"));
    CHECK(m.part_names == std::vector<std::string>{"default", "Chair", "seat"});
    CHECK(partsOfFaces(m) == std::vector<std::string>{"default", "Chair", "seat"});
  }
  {
    const Mesh m = readMesh(writeObj(dir, "b.obj", verts + "o Obj\ng grp\nf 1 2 3\ng\nf 2 4 3\ng grp\nf 4 5 3\n"));
    CHECK(m.part_names == std::vector<std::string>{"grp", "default"});
    CHECK(partsOfFaces(m) == std::vector<std::string>{"grp", "default", "grp"});
  }
  {
    // A new `o` ends the previous object's group.
    const Mesh m = readMesh(writeObj(dir, "c.obj", verts + "o A\ng a1\nf 1 2 3\no B\nf 2 4 3\n"));
    CHECK(m.part_names == std::vector<std::string>{"a1", "B"});
  }
}

TEST_CASE("OBJ: negative indices, v//vn, w and colours, comments, CRLF, continuation", "[io][obj]") {
  const auto dir = freshTempDir("obj_syntax");
  const std::string text =
      "# comment line\r\n"
      "\r\n"
      "v 0 0 0 1.0\r\n"                 // with w
      "v 1 0 0 0.5 0.5 0.5\r\n"         // with colour
      "v +1 1 0   # inline comment\r\n"
      "vn 0 0 1\r\n"
      "f -3//-1 -2//-1 \\\r\n"
      "  -1//-1\r\n"
      "v 0 1 0\r\n"
      "f 1 3 4\r\n"
      "s off\r\nmtllib x.mtl\r\nl 1 2\r\n";
  const Mesh m = readMesh(writeObj(dir, "s.obj", text));
  CHECK(m.faceCount() == 2);
  CHECK(m.vertexCount() == 4);
  CHECK_FALSE(m.has_normals);  // only some corners had normals
  CHECK_FALSE(m.has_uvs);
  const auto f0 = m.tri.face_handle(0);
  std::vector<int> vs;
  for (auto v : m.tri.fv_range(f0)) vs.push_back(v.idx());
  std::sort(vs.begin(), vs.end());
  CHECK(vs == std::vector<int>{0, 1, 2});
}

TEST_CASE("OBJ: NaN / inf / malformed numbers are rejected with file:line", "[io][obj]") {
  const auto dir = freshTempDir("obj_bad_numbers");
  const std::string head = "v 0 0 0\nv 1 0 0\n";
  expectLineError(writeObj(dir, "nan.obj", head + "v nan 0 0\nf 1 2 3\n"), 3, "non-finite");
  expectLineError(writeObj(dir, "inf.obj", head + "v 0 inf 0\nf 1 2 3\n"), 3, "non-finite");
  expectLineError(writeObj(dir, "inf2.obj", head + "v 0 0 -infinity\nf 1 2 3\n"), 3, "non-finite");
  expectLineError(writeObj(dir, "big.obj", head + "v 0 0 1e99\nf 1 2 3\n"), 3, "invalid number");
  expectLineError(writeObj(dir, "junk.obj", head + "v 0 1.0abc 0\nf 1 2 3\n"), 3, "invalid number '1.0abc'");
  expectLineError(writeObj(dir, "short.obj", head + "v 0 1\nf 1 2 3\n"), 3, "3 coordinates");
  expectLineError(writeObj(dir, "vt.obj", head + "v 0 1 0\nvt 0.5 nan\nf 1 2 3\n"), 4, "non-finite");
  expectLineError(writeObj(dir, "vn.obj", head + "v 0 1 0\nvn 0 1\nf 1 2 3\n"), 4, "normal needs 3");
}

TEST_CASE("OBJ: bad face indices are rejected with file:line", "[io][obj]") {
  const auto dir = freshTempDir("obj_bad_indices");
  const std::string head = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  expectLineError(writeObj(dir, "range.obj", head + "f 1 2 3\nf 1 2 4\n"), 5, "out of range");
  expectLineError(writeObj(dir, "zero.obj", head + "f 0 1 2\n"), 4, "index 0");
  expectLineError(writeObj(dir, "rel.obj", head + "f -1 -2 -4\n"), 4, "relative");
  expectLineError(writeObj(dir, "text.obj", head + "f 1 a 3\n"), 4, "invalid vertex index");
  expectLineError(writeObj(dir, "two.obj", head + "f 1 2\n"), 4, "at least 3");
  expectLineError(writeObj(dir, "uv.obj", head + "vt 0 0\nf 1/1 2/2 3/1\n"), 5, "texture coordinate index 2");
  expectLineError(writeObj(dir, "slash.obj", head + "f 1/ 2/1/1/1 3\n"), 4, "invalid face corner");
  expectLineError(writeObj(dir, "cont.obj", head + "f 1 \\\n2 9\n"), 4, "out of range");
}

TEST_CASE("OBJ: empty, missing, garbage and faceless files are InvalidInput", "[io][obj]") {
  const auto dir = freshTempDir("obj_bad_files");
  REQUIRE_INVALID_INPUT(readMesh(dir / "missing.obj"), "does not exist");
  REQUIRE_INVALID_INPUT(readMesh(writeObj(dir, "empty.obj", "")), "empty");
  std::string garbage(300, '\0');
  for (size_t i = 0; i < garbage.size(); ++i) garbage[i] = char((i * 131 + 7) % 256);
  REQUIRE_INVALID_INPUT(readMesh(writeObj(dir, "garbage.obj", garbage)), "binary");
  REQUIRE_INVALID_INPUT(readMesh(writeObj(dir, "prose.obj", "hello world\nthis is text\n")), "mesh has no faces");
  REQUIRE_INVALID_INPUT(readMesh(writeObj(dir, "points.obj", "v 0 0 0\nv 1 0 0\n")), "mesh has no faces");
  REQUIRE_INVALID_INPUT(readMesh(writeObj(dir, "mesh.stl", "solid x\n")), "unsupported mesh extension");
  REQUIRE_INVALID_INPUT(readMesh(dir), "directory");
}

TEST_CASE("OBJ: writeMesh/readMesh round trip keeps parts, UVs and normals", "[io][obj]") {
  const auto dir = freshTempDir("obj_roundtrip");
  const Mesh a = readMesh(writeObj(dir, "q.obj", kQuadObj));
  writeMesh(dir / "out.obj", a);
  const Mesh b = readMesh(dir / "out.obj");
  REQUIRE(b.faceCount() == a.faceCount());
  REQUIRE(b.vertexCount() == a.vertexCount());
  CHECK(b.part_names == a.part_names);
  CHECK(partsOfFaces(b) == partsOfFaces(a));
  CHECK(b.has_uvs);
  CHECK(b.has_normals);
  for (auto f : a.tri.faces()) {
    auto ha = a.tri.fh_range(f).begin();
    auto hb = b.tri.fh_range(b.tri.face_handle(f.idx())).begin();
    for (int k = 0; k < 3; ++k, ++ha, ++hb) {
      CHECK(a.tri.to_vertex_handle(*ha).idx() == b.tri.to_vertex_handle(*hb).idx());
      CHECK(a.tri.texcoord2D(*ha) == b.tri.texcoord2D(*hb));
    }
  }
  for (auto v : a.tri.vertices()) CHECK(a.tri.point(v) == b.tri.point(b.tri.vertex_handle(v.idx())));

  // The generated cube (two parts, UV seams, no file normals).
  const Mesh cube = cubeMesh();
  writeMesh(dir / "cube.obj", cube);
  const Mesh c = readMesh(dir / "cube.obj");
  CHECK(c.part_names == cube.part_names);
  CHECK(c.partFaceCounts() == cube.partFaceCounts());
  CHECK_FALSE(c.has_normals);
  MeshWriteOptions no_uv;
  no_uv.write_uvs = false;
  writeMesh(dir / "cube_nouv.obj", cube, no_uv);
  CHECK_FALSE(readMesh(dir / "cube_nouv.obj").has_uvs);
}

TEST_CASE("OBJ: IKEA PELLO chair keeps its material groups as parts", "[io][obj][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/morse_furniture/IKEA_chair_PELLO.obj");
  const Mesh m = readMesh(data / "meshes/morse_furniture/IKEA_chair_PELLO.obj");
  CHECK(m.partCount() >= 2);
  CHECK(m.findPart("ShinyWoodMat") >= 0);
  CHECK(m.findPart("LightGrayMat") >= 0);
  for (size_t n : m.partFaceCounts()) CHECK(n > 0);
  CHECK(m.stats.faces_read == 1440);
  CHECK_FALSE(m.has_uvs);
}

TEST_CASE("OBJ: assimp spider has 19 named parts and UVs", "[io][obj][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/assimp/spider.obj");
  const Mesh m = readMesh(data / "meshes/assimp/spider.obj");
  CHECK(m.partCount() == 19);
  CHECK(m.findPart("HLeib01") == 0);
  CHECK(m.findPart("Kopf") >= 0);
  CHECK(m.part_materials[static_cast<size_t>(m.findPart("OK"))] == "Skin");
  CHECK(m.has_uvs);
  CHECK(m.stats.corners_without_uv == 0);
  CHECK(m.stats.faces_read == 1368);
}

TEST_CASE("OBJ: MuJoCo mug has UVs and normals", "[io][obj][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/mujoco_mug/mug.obj");
  const Mesh m = readMesh(data / "meshes/mujoco_mug/mug.obj");
  CHECK(m.has_uvs);
  CHECK(m.has_normals);
  CHECK(m.faceCount() + m.stats.degenerate_faces_dropped == 24544);
  for (auto f : m.tri.faces()) {
    for (auto h : m.tri.fh_range(f)) {
      const auto t = m.tri.texcoord2D(h);
      REQUIRE(std::isfinite(t[0]));
      REQUIRE(std::isfinite(t[1]));
    }
  }
}

TEST_CASE("OBJ: every shared-data mesh loads", "[io][obj][data]") {
  RETEX_REQUIRE_DATA(data, "meshes");
  size_t loaded = 0;
  for (const auto& e : fs::recursive_directory_iterator(data / "meshes")) {
    if (e.path().extension() != ".obj") continue;
    CAPTURE(e.path());
    const Mesh m = readMesh(e.path());
    CHECK(m.faceCount() > 0);
    ++loaded;
  }
  CHECK(loaded >= 10);
}
