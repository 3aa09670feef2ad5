// End-to-end tests of `retex uv`: UVs written to OBJ / PLY / GLB that re-import with the
// reported atlas and texel scale, the preview PNG, --help, and bad inputs (exit 2, nothing written).
#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cli_support.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A closed 2 x 1 x 1 box with two groups (body: four sides, lid: the top), one shared
// vertex set (the sides are welded), quads fan-triangulated on load.
const char* kUvBoxObj =
    "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nv 0 0 1\nv 2 0 1\nv 2 1 1\nv 0 1 1\n"
    "g body\n"
    "f 1 4 3 2\nf 1 2 6 5\nf 2 3 7 6\nf 4 1 5 8\nf 5 6 7 8\n"
    "g lid\n"
    "f 3 4 8 7\n";

double uvArea(const io::Mesh& m, int W, int H) {
  double a = 0;
  for (auto f : m.tri.faces()) {
    std::vector<cv::Vec2d> t;
    for (auto h : m.tri.fh_range(f)) t.push_back({m.tri.texcoord2D(h)[0] * W, m.tri.texcoord2D(h)[1] * H});
    a += 0.5 * std::abs((t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[2][0] - t[0][0]) * (t[1][1] - t[0][1]));
  }
  return a;
}

}  // namespace

TEST_CASE("uv writes a mesh with UVs that re-imports with the reported texel scale", "[cli][uv]") {
  const fs::path dir = freshTempDir("uv_ok");
  writeBytes(dir / "box.obj", kUvBoxObj);
  auto r = retexIn(dir, "uv --mesh box.obj --texels-per-unit 40 --up 0,0,1 --margin 3 -o box_uv.obj "
                        "--preview layout.png --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  const int W = j["atlas"]["width"], H = j["atlas"]["height"];
  CHECK(j["atlas"]["texels_per_unit"] == 40.0);
  CHECK(j["atlas"]["flipped_faces"] == 0);
  CHECK(j["atlas"]["mean_angle_distortion"].get<double>() < 1e-4);
  CHECK(j["atlas"]["mean_area_distortion"].get<double>() < 1e-4);
  CHECK(j["charts"].size() == 6);  // six sides (the lid is its own part)
  for (const auto& c : j["charts"]) {
    CHECK(c["angle_distortion"].get<double>() < 1e-4);
    CHECK(c["flipped"] == 0);
    CHECK(c["rect"].size() == 4);
  }
  CHECK(j["timings_ms"].contains("parameterize"));
  CHECK(j["timings_ms"].contains("pack"));

  const io::Mesh m = io::readMesh(dir / "box_uv.obj");
  REQUIRE(m.has_uvs);
  CHECK(m.faceCount() == 12);
  CHECK(m.part_names == std::vector<std::string>{"body", "lid"});
  bool in_range = true;
  for (auto h : m.tri.halfedges())
    if (!m.tri.is_boundary(h)) {
      const auto t = m.tri.texcoord2D(h);
      in_range = in_range && t[0] >= 0 && t[0] <= 1 && t[1] >= 0 && t[1] <= 1;
    }
  CHECK(in_range);
  // Box area 2*(2*1) + 4*(2*1)... = 2*(2 + 2 + 1) = 10 units^2 -> 10 * 40^2 texels^2.
  CHECK(uvArea(m, W, H) == Approx(10.0 * 40 * 40).epsilon(1e-3));

  const cv::Mat preview = io::readImage(dir / "layout.png");
  CHECK(preview.cols == W);  // atlas below 1024: preview at one pixel per texel
  CHECK(preview.rows == H);

  // PLY and GLB outputs; the text summary names the atlas.
  auto ply = retexIn(dir, "uv --mesh box.obj --angle-limit 45 -o box_uv.ply");
  INFO(ply.err);
  REQUIRE(ply.exit_code == 0);
  CHECK(ply.out.find("atlas") != std::string::npos);
  CHECK(io::readMesh(dir / "box_uv.ply").has_uvs);
  auto glb = retexIn(dir, "uv --mesh box.obj --atlas-size 256 -o box_uv.glb --quiet");
  REQUIRE(glb.exit_code == 0);
  CHECK(fs::file_size(dir / "box_uv.glb") > 100);
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("uv --help shows the flags and an example", "[cli][uv]") {
  auto r = retex("uv --help");
  REQUIRE(r.exit_code == 0);
  for (const char* s : {"--texels-per-unit", "--up", "--angle-limit", "--margin", "--preview", "Example"})
    CHECK(r.out.find(s) != std::string::npos);
}

TEST_CASE("uv rejects bad meshes and flags with exit 2 and writes nothing", "[cli][uv]") {
  const fs::path dir = freshTempDir("uv_bad");
  writeBytes(dir / "box.obj", kUvBoxObj);
  writeBytes(dir / "nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  writeBytes(dir / "inf.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n");
  writeBytes(dir / "empty.obj", "# nothing\n");
  writeBytes(dir / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");  // only a zero-area face
  const auto before = listDir(dir);
  struct Case {
    std::string args, subject, needle;
  };
  const std::vector<Case> cases = {
      {"--mesh empty.obj -o out.obj", "empty.obj", "no"},
      {"--mesh missing.obj -o out.obj", "missing.obj", ""},
      {"--mesh nan.obj -o out.obj", "nan.obj", "non-finite"},
      {"--mesh inf.obj -o out.obj", "inf.obj", "non-finite"},
      {"--mesh flat.obj -o out.obj", "flat.obj", "non-zero area"},
      {"--mesh box.obj --up 0,0,0 -o out.obj", "--up", "zero"},
      {"--mesh box.obj --up 0,1 -o out.obj", "--up", "three"},
      {"--mesh box.obj --up 0,x,1 -o out.obj", "--up", "x,y,z"},
      {"--mesh box.obj --up 0,nan,1 -o out.obj", "--up", "finite"},
      {"--mesh box.obj --up 0,0,1 --forward 0,0,2 -o out.obj", "--forward", "parallel"},
      {"--mesh box.obj --texels-per-unit -5 -o out.obj", "--texels-per-unit", "> 0"},
      {"--mesh box.obj --texels-per-unit=-0.5 -o out.obj", "--texels-per-unit", "> 0"},
      {"--mesh box.obj --texels-per-unit 1e9 -o out.obj", "--texels-per-unit", "max_atlas_size"},
      {"--mesh box.obj --angle-limit 95 -o out.obj", "--angle-limit", "1..89"},
      {"--mesh box.obj --margin 100 -o out.obj", "--margin", "0..64"},
      {"--mesh box.obj --atlas-size 4 -o out.obj", "--atlas-size", "16..16384"},
      {"--mesh box.obj -o out.png", "-o", ".obj"},
      {"--mesh box.obj -o out.obj --preview layout.jpg", "--preview", ".png"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    requireBadInput(retexIn(dir, "uv " + c.args), c.subject, c.needle);
    CHECK(listDir(dir) == before);
  }
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("uv warns on a non-manifold mesh and degenerate faces, and still writes UVs", "[cli][uv]") {
  const fs::path dir = freshTempDir("uv_warn");
  // Three triangles on one edge (non-manifold) plus a zero-area face.
  writeBytes(dir / "fin.obj",
             "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 3 0 0\nv 4 0 0\nv 5 0 0\n"
             "g fin\nf 1 2 3\nf 2 1 4\nf 1 2 5\nf 6 7 8\n");
  auto r = retexIn(dir, "uv --mesh fin.obj -o fin_uv.obj --json");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.find("not manifold") != std::string::npos);
  CHECK(r.err.find("degenerate") != std::string::npos);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["atlas"]["degenerate_faces"] == 1);
  CHECK(j["charts"].size() == 3);
  CHECK(io::readMesh(dir / "fin_uv.obj").has_uvs);
}

}  // namespace retex::test
