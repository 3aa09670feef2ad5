#include <algorithm>
#include <cstdint>
#include <cstring>

#include "io/mesh_io.h"
#include "io_test_util.h"
#include "support/test_support.h"

using namespace retex;
using namespace retex::io;
using retex::test::cubeMesh;
using retex::test::freshTempDir;
using retex::test::readBytes;
using retex::test::writeBytes;

namespace {

std::vector<std::string> partsOfFaces(const Mesh& m) {
  std::vector<std::string> out;
  for (auto f : m.tri.faces()) out.push_back(m.part_names[static_cast<size_t>(m.partOf(f))]);
  return out;
}

void requireSameMesh(const Mesh& a, const Mesh& b) {
  REQUIRE(b.vertexCount() == a.vertexCount());
  REQUIRE(b.faceCount() == a.faceCount());
  CHECK(b.part_names == a.part_names);
  CHECK(partsOfFaces(b) == partsOfFaces(a));
  CHECK(b.has_uvs == a.has_uvs);
  for (auto v : a.tri.vertices()) CHECK(a.tri.point(v) == b.tri.point(b.tri.vertex_handle(v.idx())));
  for (auto f : a.tri.faces()) {
    auto ha = a.tri.fh_range(f).begin();
    auto hb = b.tri.fh_range(b.tri.face_handle(f.idx())).begin();
    for (int k = 0; k < 3; ++k, ++ha, ++hb) {
      CHECK(a.tri.to_vertex_handle(*ha).idx() == b.tri.to_vertex_handle(*hb).idx());
      if (a.has_uvs) CHECK(a.tri.texcoord2D(*ha) == b.tri.texcoord2D(*hb));
    }
  }
}

// Big-endian bytes of a value.
template <typename T>
void putBE(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

}  // namespace

TEST_CASE("PLY round trip (binary and ascii) keeps parts, names and per-corner UVs", "[io][ply]") {
  const auto dir = freshTempDir("ply_roundtrip");
  Mesh cube = cubeMesh();
  cube.part_names[1] = "the sides";  // names with spaces survive
  for (bool binary : {true, false}) {
    CAPTURE(binary);
    MeshWriteOptions opt;
    opt.ply_binary = binary;
    const fs::path p = dir / (binary ? "b.ply" : "a.ply");
    writeMesh(p, cube, opt);
    const std::string bytes = readBytes(p);
    CHECK(bytes.find(binary ? "binary_little_endian" : "format ascii") != std::string::npos);
    CHECK(bytes.find("comment part 1 the sides\n") != std::string::npos);
    CHECK(bytes.find("property list uchar float texcoord") != std::string::npos);  // seams: per-corner UVs
    requireSameMesh(cube, readMesh(p));
  }
}

TEST_CASE("PLY writes per-vertex UVs and normals when they are per vertex", "[io][ply]") {
  const auto dir = freshTempDir("ply_vertex_uv");
  MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  d.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  d.normals = {{0, 0, 1}};
  d.addFace({0, 1, 2, 3}, 0, {0, 1, 2, 3}, {0, 0, 0, 0});
  const Mesh m = buildMesh(d, {}, "quad");
  writeMesh(dir / "q.ply", m);
  const std::string bytes = readBytes(dir / "q.ply");
  CHECK(bytes.find("property float s") != std::string::npos);
  CHECK(bytes.find("property float nx") != std::string::npos);
  CHECK(bytes.find("texcoord") == std::string::npos);
  const Mesh b = readMesh(dir / "q.ply");
  requireSameMesh(m, b);
  CHECK(b.has_normals);
  CHECK(b.tri.normal(b.tri.vertex_handle(2)) == OpenMesh::Vec3f(0, 0, 1));
}

TEST_CASE("PLY: ascii file with uchar part, sparse ids and missing names", "[io][ply]") {
  const auto dir = freshTempDir("ply_ascii_parts");
  const std::string text =
      "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\ncomment part 5 Seat Cushion\r\n"
      "obj_info whatever\r\n"
      "element vertex 4\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\n"
      "property uchar red\r\nproperty float texture_u\r\nproperty float texture_v\r\n"
      "element face 2\r\nproperty list uchar uint vertex_index\r\nproperty uchar part\r\n"
      "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
      "end_header\r\n"
      "0 0 0 255 0 0\r\n1 0 0 255 1 0\r\n1 1 0 255 1 1\r\n0 1 0 255 0 1\r\n"
      "3 0 1 2 5\r\n3 0 2 3 2\r\n"
      "0 1\r\n";
  writeBytes(dir / "a.ply", text);
  const Mesh m = readMesh(dir / "a.ply");
  CHECK(m.faceCount() == 2);
  CHECK(m.part_names == std::vector<std::string>{"part2", "Seat Cushion"});
  CHECK(partsOfFaces(m) == std::vector<std::string>{"Seat Cushion", "part2"});
  REQUIRE(m.has_uvs);
  for (auto f : m.tri.faces()) {
    for (auto h : m.tri.fh_range(f)) {
      const auto& p = m.tri.point(m.tri.to_vertex_handle(h));
      CHECK(m.tri.texcoord2D(h) == OpenMesh::Vec2f(p[0], p[1]));  // u = x, v = y in this file
    }
  }
}

TEST_CASE("PLY: binary big endian with short part ids", "[io][ply]") {
  const auto dir = freshTempDir("ply_be");
  std::string bytes =
      "ply\nformat binary_big_endian 1.0\ncomment part 0 a\ncomment part 1 b\n"
      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nproperty short part\nend_header\n";
  const float verts[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (const auto& v : verts) {
    for (float c : v) putBE(bytes, c);
  }
  const int faces[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (int f = 0; f < 2; ++f) {
    bytes += char(3);
    for (int i : faces[f]) putBE<std::int32_t>(bytes, i);
    putBE<std::int16_t>(bytes, static_cast<std::int16_t>(1 - f));
  }
  writeBytes(dir / "be.ply", bytes);
  const Mesh m = readMesh(dir / "be.ply");
  CHECK(m.faceCount() == 2);
  CHECK(partsOfFaces(m) == std::vector<std::string>{"b", "a"});
  CHECK(m.tri.point(m.tri.vertex_handle(2)) == OpenMesh::Vec3f(1, 1, 0));

  // Truncated payloads: cut anywhere inside the data.
  const size_t header_end = bytes.find("end_header\n") + 11;
  for (size_t cut : {header_end, header_end + 5, bytes.size() - 1}) {
    CAPTURE(cut);
    writeBytes(dir / "trunc.ply", bytes.substr(0, cut));
    REQUIRE_INVALID_INPUT(readMesh(dir / "trunc.ply"), "truncated");
  }
}

TEST_CASE("PLY: bad files are InvalidInput", "[io][ply]") {
  const auto dir = freshTempDir("ply_bad");
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  auto read = [&](const std::string& name, const std::string& text) {
    writeBytes(dir / name, text);
    return readMesh(dir / name);
  };
  CHECK(read("ok.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").faceCount() == 1);
  REQUIRE_INVALID_INPUT(read("nan.ply", head + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"), "non-finite");
  REQUIRE_INVALID_INPUT(read("inf.ply", head + "0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n"), "non-finite");
  REQUIRE_INVALID_INPUT(read("idx.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"), "references vertex 3");
  REQUIRE_INVALID_INPUT(read("neg.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"), "references vertex");
  REQUIRE_INVALID_INPUT(read("two.ply", head + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n"), "at least 3");
  REQUIRE_INVALID_INPUT(read("word.ply", head + "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n"), "invalid number 'x'");
  REQUIRE_INVALID_INPUT(read("short.ply", head + "0 0 0\n1 0 0\n"), "truncated");
  REQUIRE_INVALID_INPUT(read("noend.ply", "ply\nformat ascii 1.0\nelement vertex 3\n"), "end_header");
  REQUIRE_INVALID_INPUT(read("magic.ply", "solid cube\nfacet\n"), "not a PLY file");
  REQUIRE_INVALID_INPUT(read("empty.ply", ""), "empty");
  REQUIRE_INVALID_INPUT(read("noface.ply",
                             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                             "property float z\nend_header\n0 0 0\n"),
                        "mesh has no faces");
  REQUIRE_INVALID_INPUT(read("fmt.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n"), "unknown PLY format");
  REQUIRE_INVALID_INPUT(read("type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n"),
                        "unknown PLY type");
  std::string garbage(500, '\0');
  for (size_t i = 0; i < garbage.size(); ++i) garbage[i] = char((i * 97 + 3) % 256);
  REQUIRE_INVALID_INPUT(read("garbage.ply", garbage), "not a PLY file");
  // A binary header declaring a huge vertex count is rejected before allocating.
  REQUIRE_INVALID_INPUT(read("huge.ply",
                             "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
                             "property float y\nproperty float z\nelement face 1\n"
                             "property list uchar int vertex_indices\nend_header\n\x01\x02"),
                        "truncated");
}

TEST_CASE("OFF: read polygons, round trip, and reject bad files", "[io][off]") {
  const auto dir = freshTempDir("off");
  writeBytes(dir / "q.off", "OFF\n# a quad and a triangle\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 0\n"
                            "4 0 1 2 3 255 0 0\n3 1 4 2\n");
  const Mesh m = readMesh(dir / "q.off");
  CHECK(m.faceCount() == 3);
  CHECK(m.stats.polygons_triangulated == 1);
  CHECK(m.partCount() == 1);
  writeMesh(dir / "out.off", m);
  const Mesh b = readMesh(dir / "out.off");
  CHECK(b.faceCount() == 3);
  for (auto v : m.tri.vertices()) CHECK(m.tri.point(v) == b.tri.point(b.tri.vertex_handle(v.idx())));

  writeBytes(dir / "st.off", "STNOFF 3 1 0\n0 0 0 0 0 1 0.25 0.5\n1 0 0 0 0 1 0.75 0.5\n0 1 0 0 0 1 0.25 1\n3 0 1 2\n");
  const Mesh st = readMesh(dir / "st.off");
  CHECK(st.has_uvs);
  CHECK(st.has_normals);

  auto bad = [&](const std::string& name, const std::string& text, const std::string& needle) {
    writeBytes(dir / name, text);
    REQUIRE_INVALID_INPUT(readMesh(dir / name), needle);
  };
  bad("nan.off", "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", "non-finite");
  bad("idx.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "references vertex 7");
  bad("trunc.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "truncated");
  bad("hdr.off", "PLY\n3 1 0\n", "not an OFF file");
  bad("empty.off", "", "empty");
  bad("nofaces.off", "OFF\n1 0 0\n0 0 0\n", "mesh has no faces");
  try {
    writeBytes(dir / "line.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 x\n3 0 1 2\n");
    readMesh(dir / "line.off");
    FAIL("expected InvalidInput");
  } catch (const InvalidInput& e) {
    CHECK(e.subject() == (dir / "line.off").string() + ":5");
  }
}

TEST_CASE("writeMesh rejects unknown extensions and writes atomically", "[io][mesh_io]") {
  const auto dir = freshTempDir("write_mesh");
  REQUIRE_INVALID_INPUT(writeMesh(dir / "a.stl", cubeMesh()), "unsupported mesh extension");
  REQUIRE_THROWS_AS(writeMesh(dir / "a.obj", Mesh()), InvalidArgument);
  CHECK(fs::is_empty(dir));
  writeMesh(dir / "sub" / "a.PLY", cubeMesh());  // extension case-insensitive, parent created
  CHECK(readMesh(dir / "sub" / "a.PLY").faceCount() == 12);
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir / "sub")) files += e.is_regular_file();
  CHECK(files == 1);
}
