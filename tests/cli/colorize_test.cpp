// End-to-end tests of `retex colorize`: --help, a run on the generated two-colour chair
// (known camera), and the bad inputs (exit 2, `error: ... (<flag>)`, nothing written).
#include <catch2/catch.hpp>

#include <fstream>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "colorize_scene.h"
#include "geom/camera.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

const char* kFast = " --view-size 96 --atlas-size 128 --quiet";

fs::path writeColorizeScene(const fs::path& dir, int size) {
  const ColorizeScene s = colorizeScene(size);
  io::writeImage(dir / "photo.png", s.photo);
  io::writeMesh(dir / "chair.obj", s.mesh);
  geom::writeCamera(dir / "camera.json", s.camera);
  return dir;
}

}  // namespace

TEST_CASE("cli colorize: --help shows an example", "[cli]") {
  const CommandResult r = retex("colorize --help");
  CHECK(r.exit_code == 0);
  CHECK(r.out.find("Example:") != std::string::npos);
  CHECK(r.out.find("--segment") != std::string::npos);
}

TEST_CASE("cli colorize: writes the output layout", "[cli]") {
  const fs::path dir = writeColorizeScene(freshTempDir("cli_colorize"), 128);
  const CommandResult r =
      retexIn(dir, std::string("colorize --image photo.png --shape chair.obj --camera camera.json -o out/ --json") + kFast);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["command"] == "colorize");
  CHECK(j["timings_ms"].contains("total"));
  CHECK(j["image_analysis"]["regions"].get<int>() >= 2);
  for (const char* f : {"shape.glb", "shape.obj", "shape.mtl", "views/estimated.png", "views/back.png", "views/left.png",
                        "renders/estimated_view.png", "renders/novel_view.png", "segmentation.png", "parts.png",
                        "summary.json"}) {
    INFO(f);
    CHECK(fs::exists(dir / "out" / f));
  }
  CHECK(io::readImage(dir / "out" / "views" / "estimated.png").cols == 96);
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("cli colorize: bad inputs exit 2 and write nothing", "[cli]") {
  const fs::path dir = writeColorizeScene(freshTempDir("cli_colorize_bad"), 64);
  // A plain image: no object.
  io::writeImage(dir / "plain.png", cv::Mat(64, 64, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5)));
  // A mask of another size, an empty mask.
  io::writeImage(dir / "small_mask.png", cv::Mat(32, 32, CV_32FC1, cv::Scalar(1)));
  io::writeImage(dir / "empty_mask.png", cv::Mat(64, 64, CV_32FC1, cv::Scalar(0)));
  // A mesh without faces.
  {
    std::ofstream f(dir / "nofaces.obj");
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  }
  const auto before = listDir(dir);
  struct Case {
    std::string args, subject, needle;
  };
  const std::vector<Case> cases = {
      {"--image plain.png --shape chair.obj --camera camera.json", "--image", "object"},
      {"--image photo.png --mask small_mask.png --shape chair.obj --camera camera.json", "--mask", "mask"},
      {"--image photo.png --mask empty_mask.png --shape chair.obj --camera camera.json", "--mask", "empty"},
      {"--image photo.png --shape nofaces.obj --camera camera.json", "--shape", "face"},
      {"--image missing.png --shape chair.obj", "--image", "missing.png"},
      {"--image photo.png --shape chair.obj --segment foo", "--segment", "foo"},
      {"--image photo.png --shape chair.obj --regions 99", "--regions", "0..32"},
      {"--image photo.png --shape chair.obj --view-descriptor foo", "--view-descriptor", "lambert"},
  };
  for (const Case& c : cases) {
    INFO(c.args);
    const CommandResult r = retexIn(dir, "colorize " + c.args + " -o out" + kFast);
    requireBadInput(r, c.subject, c.needle);
    CHECK(listDir(dir) == before);
  }
}

}  // namespace retex::test
