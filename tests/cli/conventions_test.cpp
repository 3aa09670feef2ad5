// What users of neighbouring tools expect (issue 19), end to end through `retex`:
//  - one --up everywhere, detected from the mesh when absent; --view framed with it;
//  - glTF written +Y up (a Z-up chair stands in a glTF viewer);
//  - corner normals split at --crease-angle for meshes without normals.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <tuple>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"

namespace retex::test {

namespace {

fs::path sampleChair() { return sourceDir() / "apps" / "retex" / "sample" / "pello_permissive" / "proxy.obj"; }

// A box chair (four legs, seat, a backrest set in from the rear legs) stored Y-up: its
// height is along +y, written as OBJ. (The sample armchair turned to Y-up is a close call
// for the detector -- its back rests almost as well as its runners -- and is reported
// ambiguous; this one is clear-cut.)
fs::path writeYUpChair(const fs::path& dir) {
  io::MeshData d;
  const float l = 0.04f;
  const std::vector<std::pair<cv::Vec3f, cv::Vec3f>> boxes{
      {{-0.25f, -0.25f, 0}, {-0.25f + l, -0.25f + l, 0.45f}}, {{0.25f - l, -0.25f, 0}, {0.25f, -0.25f + l, 0.45f}},
      {{-0.25f, 0.25f - l, 0}, {-0.25f + l, 0.25f, 0.45f}},   {{0.25f - l, 0.25f - l, 0}, {0.25f, 0.25f, 0.45f}},
      {{-0.25f, -0.25f, 0.45f}, {0.25f, 0.25f, 0.5f}},         {{-0.25f, -0.2f, 0.5f}, {0.25f, -0.15f, 0.95f}}};
  for (const auto& [lo, hi] : boxes) {
    const int base = int(d.positions.size());
    for (int i = 0; i < 8; ++i) {
      const cv::Vec3f p(i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]);
      d.positions.push_back({p[0], p[2], -p[1]});  // Z-up design -> Y-up file
    }
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) d.addFace({base + q[0], base + q[1], base + q[2], base + q[3]});
  }
  io::writeMesh(dir / "chair_y.obj", io::buildMesh(d, {}, "chair"));
  return dir / "chair_y.obj";
}

// The JSON chunk of a .glb file.
nlohmann::json glbJson(const fs::path& path) {
  const std::string bytes = readBytes(path);
  REQUIRE(bytes.size() >= 20);
  REQUIRE(bytes.compare(0, 4, "glTF") == 0);
  std::uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  REQUIRE(bytes.size() >= 20 + size_t(length));
  return nlohmann::json::parse(bytes.substr(20, length));
}

// Per axis, the extent of POSITION over every primitive (from the accessors' min / max).
cv::Vec3d glbExtent(const nlohmann::json& g) {
  cv::Vec3d lo(1e30, 1e30, 1e30), hi(-1e30, -1e30, -1e30);
  for (const auto& prim : g["meshes"][0]["primitives"]) {
    const auto& acc = g["accessors"][prim["attributes"]["POSITION"].get<int>()];
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], acc["min"][k].get<double>());
      hi[k] = std::max(hi[k], acc["max"][k].get<double>());
    }
  }
  return hi - lo;
}

cv::Vec3d meshExtent(const fs::path& path) {
  const auto [lo, hi] = io::readMesh(path).bounds();
  return {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
}

cv::Matx33d rotationOf(const nlohmann::json& camera) {
  cv::Matx33d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = camera["R"][r][c].get<double>();
  return R;
}

}  // namespace

TEST_CASE("conventions: --view shows the detected up as up on screen, Z-up or Y-up", "[cli][conventions]") {
  const fs::path dir = freshTempDir("conv_views");
  const fs::path y_chair = writeYUpChair(dir);
  for (const auto& [mesh, up] : {std::pair{sampleChair(), cv::Vec3d(0, 0, 1)}, std::pair{y_chair, cv::Vec3d(0, 1, 0)}}) {
    for (int view = 0; view < 60; view += 7) {
      CAPTURE(mesh, view);
      const CommandResult r = retexIn(dir, "render --mesh " + quote(mesh) + " --view " + std::to_string(view) +
                                               " --size 64x64 -o v.png --json --quiet");
      INFO(r.err);
      REQUIRE(r.exit_code == 0);
      const nlohmann::json j = parseJson(r.out);
      CHECK(j["up_source"] == "detected");
      CHECK(cv::norm(cv::Vec3d(j["up"][0], j["up"][1], j["up"][2]) - up) < 1e-12);
      // Camera y points down: the mesh's up must have a negative y in camera coordinates.
      const cv::Vec3d up_cam = rotationOf(j["camera"]) * up;
      CHECK(up_cam[1] < -0.15);
    }
  }
  // --up wins over detection; an explicit --up with --camera does not apply.
  const CommandResult forced =
      retexIn(dir, "render --mesh " + quote(sampleChair()) + " --view 3 --size 32x32 --up 0,1,0 -o f.png --json --quiet");
  REQUIRE(forced.exit_code == 0);
  CHECK(parseJson(forced.out)["up_source"] == "--up");
  std::ofstream(dir / "cam.json") << parseJson(forced.out)["camera"].dump();
  const CommandResult bad = retexIn(dir, "render --mesh " + quote(sampleChair()) + " --camera cam.json --up z -o b.png");
  requireBadInput(bad, "--up", "applies only to --view");
  requireBadInput(retexIn(dir, "render --mesh " + quote(sampleChair()) + " --view 1 --up 1,2 -o b.png"), "--up", "x,y,z");
  requireBadInput(retexIn(dir, "render --mesh " + quote(sampleChair()) + " --view 1 --up 0,0,0 -o b.png"), "--up",
                  "must not be zero");
}

TEST_CASE("conventions: glTF is written +Y up, OBJ in the mesh's frame", "[cli][conventions]") {
  const fs::path dir = freshTempDir("conv_gltf");
  const cv::Vec3d e = meshExtent(sampleChair());  // Z-up: z is the chair's height
  const CommandResult r = retexIn(dir, "convert " + quote(sampleChair()) + " chair.glb --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(parseJson(r.out)["up_source"] == "detected");
  const cv::Vec3d g = glbExtent(glbJson(dir / "chair.glb"));
  CHECK(g[0] == Approx(e[0]).epsilon(1e-5));
  CHECK(g[1] == Approx(e[2]).epsilon(1e-5));  // the height is along glTF +Y
  CHECK(g[2] == Approx(e[1]).epsilon(1e-5));
  // --up y writes the coordinates as they are.
  REQUIRE(retexIn(dir, "convert " + quote(sampleChair()) + " as_is.glb --up +y --quiet").exit_code == 0);
  const cv::Vec3d a = glbExtent(glbJson(dir / "as_is.glb"));
  CHECK(a[1] == Approx(e[1]).epsilon(1e-5));
  // A Y-up mesh is detected as such and written as it is.
  const fs::path y_chair = writeYUpChair(dir);
  REQUIRE(retexIn(dir, "convert " + quote(y_chair) + " y.glb --quiet").exit_code == 0);
  CHECK(cv::norm(glbExtent(glbJson(dir / "y.glb")) - meshExtent(y_chair)) < 1e-5);
  // OBJ stays in the input's frame; --up does not apply to it.
  REQUIRE(retexIn(dir, "convert " + quote(sampleChair()) + " same.obj --quiet").exit_code == 0);
  CHECK(cv::norm(meshExtent(dir / "same.obj") - e) < 1e-5);
  requireBadInput(retexIn(dir, "convert " + quote(sampleChair()) + " c.ply --up z"), "--up", "applies only to a .glb");
  CHECK_FALSE(fs::exists(dir / "c.ply"));
}

TEST_CASE("conventions: uv and transfer take the detected up by default", "[cli][conventions]") {
  const fs::path dir = freshTempDir("conv_uv");
  const CommandResult r = retexIn(dir, "uv --mesh " + quote(sampleChair()) + " -o u.obj --atlas-size 256 --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["options"]["up_source"] == "detected");
  CHECK(j["options"]["up"] == nlohmann::json::array({0.0, 0.0, 1.0}));
  // Without --quiet the detection is reported.
  const CommandResult loud = retexIn(dir, "uv --mesh " + quote(sampleChair()) + " -o u2.obj --atlas-size 256");
  CHECK(loud.err.find("up direction +Z") != std::string::npos);
}

TEST_CASE("conventions: a cube without normals renders with flat faces, --crease-angle changes it",
          "[cli][conventions][normals]") {
  const fs::path dir = freshTempDir("conv_normals");
  // Unit cube [-1, 1]^3 without vn; camera 5 units in front of the +z face, looking at it.
  writeBytes(dir / "cube.obj",
             "v -1 -1 -1\nv 1 -1 -1\nv -1 1 -1\nv 1 1 -1\nv -1 -1 1\nv 1 -1 1\nv -1 1 1\nv 1 1 1\n"
             "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n");
  // Looking down -z from z = 5: camera x = world x, camera y = -world y, camera z = -world z.
  writeBytes(dir / "cam.json",
             R"({"width": 33, "height": 33, "K": [[40, 0, 16.5], [0, 40, 16.5], [0, 0, 1]],
                 "R": [[1, 0, 0], [0, -1, 0], [0, 0, -1]], "t": [0, 0, 5]})");
  auto normalZ = [&](const std::string& extra) {
    const CommandResult r =
        retexIn(dir, "render --mesh cube.obj --camera cam.json --aov normal -o n.exr --json --quiet" + extra);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const nlohmann::json j = parseJson(r.out);
    CHECK(j["mesh"]["normals"] == "crease");
    const io::ExrImage exr = io::readExr(dir / "n.exr");
    const cv::Mat nz = exr.channel("normal.Z");
    // The face's centre and a pixel near its left edge (the face spans pixels 7..26).
    return std::tuple{double(nz.at<float>(16, 16)), double(nz.at<float>(16, 8)),
                      j["mesh"]["crease_angle"].get<double>()};
  };
  const auto [flat, flat_edge, crease] = normalZ("");
  CHECK(std::abs(flat) == Approx(1).margin(1e-5));  // was 0.987 with averaged vertex normals
  CHECK(std::abs(flat_edge) == Approx(1).margin(1e-5));
  CHECK(crease == 30);
  const auto [smooth, smooth_edge, crease180] = normalZ(" --crease-angle 180");
  CHECK(std::abs(smooth_edge) < 0.95);  // smooth: the normal leans towards the edge
  CHECK(std::abs(smooth) == Approx(1).margin(1e-5));  // (at the centre the two diagonal corners cancel)
  CHECK(crease180 == 180);
  CHECK(crease180 == 180);
  requireBadInput(retexIn(dir, "render --mesh cube.obj --camera cam.json -o n.exr --crease-angle 200"),
                  "--crease-angle", "[0, 180]");
}

TEST_CASE("conventions: convert keeps an OBJ's materials and textures in glTF and says what it drops",
          "[cli][conventions][convert]") {
  const fs::path dir = freshTempDir("conv_convert_mtl");
  cv::Mat tex(8, 8, CV_32FC3, cv::Scalar(0.2, 0.4, 0.6));
  io::writeImage(dir / "tex.png", tex);
  writeBytes(dir / "m.mtl", "newmtl red\nKd 1 0 0\nKs 1 1 1\nnewmtl textured\nKd 0.8 0.8 0.8\nmap_Kd tex.png\n");
  writeBytes(dir / "m.obj",
             "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
             "g a\nusemtl red\nf 1/1 2/2 3/3\ng b\nusemtl textured\nf 2/2 4/1 3/3\n");
  const CommandResult r = retexIn(dir, "convert m.obj m.glb --up y --json");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["textured_parts"] == 1);
  CHECK(r.err.find("not carried over (Ks)") != std::string::npos);
  const nlohmann::json g = glbJson(dir / "m.glb");
  REQUIRE(g["materials"].size() == 2);
  CHECK(g["materials"][0]["name"] == "red");
  CHECK(g["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"][0] == 1.0);
  CHECK(g["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"][1] == 0.0);
  CHECK(g["materials"][1]["pbrMetallicRoughness"].contains("baseColorTexture"));
  CHECK(g["images"].size() == 1);
  // OFF cannot hold parts or UVs: said.
  const CommandResult off = retexIn(dir, "convert m.obj m.off");
  REQUIRE(off.exit_code == 0);
  CHECK(off.err.find("OFF holds no parts: the 2 parts become one") != std::string::npos);
  CHECK(off.err.find("OFF holds no UVs") != std::string::npos);
  // OBJ -> OBJ without --textured: the materials are not copied, and it says so.
  const CommandResult obj = retexIn(dir, "convert m.obj copy.obj");
  REQUIRE(obj.exit_code == 0);
  CHECK(obj.err.find("materials (mtllib) are not carried") != std::string::npos);
}

TEST_CASE("conventions: PNG <-> EXR converts between sRGB and linear light, HDR is clipped with a warning",
          "[cli][conventions][convert]") {
  const fs::path dir = freshTempDir("conv_convert_linear");
  cv::Mat img(2, 3, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  img.at<cv::Vec3f>(0, 0) = {0, 1, 0.04045f};
  io::writeImage(dir / "a.png", img);  // 8-bit: 0.5 -> 128/255
  const CommandResult r = retexIn(dir, "convert a.png a.exr --json --quiet");
  REQUIRE(r.exit_code == 0);
  CHECK(parseJson(r.out)["transfer"] == "srgb_to_linear");
  const cv::Mat lin = io::readImage(dir / "a.exr");
  const double v = 128.0 / 255.0;
  CHECK(lin.at<cv::Vec3f>(1, 1)[0] == Approx(std::pow((v + 0.055) / 1.055, 2.4)).margin(1e-4));  // 0.216
  CHECK(lin.at<cv::Vec3f>(0, 0)[1] == Approx(1).margin(1e-6));
  // And back: the 8-bit values round-trip exactly.
  REQUIRE(retexIn(dir, "convert a.exr b.png --quiet").exit_code == 0);
  CHECK(readBytes(dir / "b.png").size() > 0);
  cv::Mat a8, b8;
  io::readImage(dir / "a.png").convertTo(a8, CV_8U, 255);
  io::readImage(dir / "b.png").convertTo(b8, CV_8U, 255);
  CHECK(cv::norm(a8, b8, cv::NORM_INF) == 0);
  // --raw copies the values.
  REQUIRE(retexIn(dir, "convert a.png raw.exr --raw --quiet").exit_code == 0);
  CHECK(io::readImage(dir / "raw.exr").at<cv::Vec3f>(1, 1)[0] == Approx(v).margin(1e-6));
  // HDR -> PNG: clipped with a warning, or tone-mapped.
  cv::Mat hdr(2, 2, CV_32FC3, cv::Scalar(0.25, 0.25, 0.25));
  hdr.at<cv::Vec3f>(0, 0) = {4, 4, 4};
  io::writeImage(dir / "hdr.exr", hdr);
  const CommandResult clip = retexIn(dir, "convert hdr.exr hdr.png --json");
  REQUIRE(clip.exit_code == 0);
  CHECK(clip.err.find("above 1 (peak 4)") != std::string::npos);
  CHECK(parseJson(clip.out)["clipped_share"].get<double>() == Approx(0.25));
  const CommandResult tm = retexIn(dir, "convert hdr.exr tm.png --tonemap --json");
  REQUIRE(tm.exit_code == 0);
  CHECK(tm.err.find("above 1") == std::string::npos);
  const cv::Mat t = io::readImage(dir / "tm.png");
  CHECK(t.at<cv::Vec3f>(0, 0)[0] < 1.0f);
  CHECK(t.at<cv::Vec3f>(0, 0)[0] > t.at<cv::Vec3f>(1, 1)[0]);
  requireBadInput(retexIn(dir, "convert a.png c.png --tonemap"), "--tonemap", "applies only to EXR");
  requireBadInput(retexIn(dir, "convert m.obj c.ply --raw"), "--raw", "applies only to image");
}

}  // namespace retex::test
