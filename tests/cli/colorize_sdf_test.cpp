// `retex colorize --segment sdf` end to end (issue 23 item 4): the generated chair segmented
// by its shape diameter function instead of its parts, and `auto` choosing sdf for a mesh
// without parts.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "colorize_scene.h"
#include "geom/camera.h"
#include "geom/sdf_segment.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("cli colorize: --segment sdf and auto without parts", "[cli]") {
  const fs::path dir = freshTempDir("cli_colorize_sdf");
  const ColorizeScene s = colorizeScene(96);
  io::writeImage(dir / "photo.png", s.photo);
  io::writeMesh(dir / "chair.obj", s.mesh);
  // The same chair with one part: `auto` must segment it by the SDF.
  io::writeMesh(dir / "plain.obj",
                geom::meshWithSegments(s.mesh, std::vector<int>(s.mesh.faceCount(), 0), 1, "whole"));
  geom::writeCamera(dir / "camera.json", s.camera);
  const std::string fast = " --camera camera.json --view-size 64 --atlas-size 128 --quiet --json";
  for (const char* args : {"--shape chair.obj --segment sdf -o sdf/", "--shape plain.obj -o auto/",
                           "--shape chair.obj -o parts/"}) {
    INFO(args);
    const CommandResult r = retexIn(dir, std::string("colorize --image photo.png ") + args + fast);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const nlohmann::json j = parseJson(r.out);
    const bool parts = std::string(args).find("parts/") != std::string::npos;
    CHECK(j["segmentation"] == (parts ? "parts" : "sdf"));
    CHECK(j.contains("sdf_segmentation") == !parts);
    if (parts) {
      CHECK(j["segments"].size() == size_t(s.mesh.partCount()));
      continue;
    }
    const nlohmann::json& sj = j["sdf_segmentation"];
    CHECK(sj["segments"].get<int>() >= 1);
    CHECK(sj["segments"].get<size_t>() == j["segments"].size());
    CHECK(sj["rays"].get<size_t>() == 30 * s.mesh.faceCount());
    CHECK(j["segments"][0]["name"] == "sdf_0");
    CHECK(j["timings_ms"].contains("segmentation"));
    const std::string out = std::string(args).find("auto/") != std::string::npos ? "auto" : "sdf";
    CHECK(fs::exists(dir / out / "parts.png"));
    CHECK(fs::exists(dir / out / "shape.glb"));
    CHECK(parseJson(readBytes(dir / out / "summary.json"))["segmentation"] == "sdf");
  }
}

TEST_CASE("cli colorize: an unknown --segment is bad input", "[cli]") {
  const fs::path dir = freshTempDir("cli_colorize_sdf_bad");
  const ColorizeScene s = colorizeScene(64);
  io::writeImage(dir / "photo.png", s.photo);
  io::writeMesh(dir / "chair.obj", s.mesh);
  const auto before = listDir(dir);
  const CommandResult r = retexIn(dir, "colorize --image photo.png --shape chair.obj --segment graph -o out --quiet");
  requireBadInput(r, "--segment", "auto, parts or sdf");
  CHECK(listDir(dir) == before);
}

}  // namespace retex::test
