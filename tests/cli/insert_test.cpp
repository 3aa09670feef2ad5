// End-to-end tests of `retex insert`: --help, an insertion into a transfer run on the tiny
// generated chair scene (with --json and --keep-intermediates), and the bad inputs (exit 2,
// `error: ... (<flag>)`, nothing written).
#include <catch2/catch.hpp>

#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/insert.h"
#include "support/cl_support.h"
#include "support/test_support.h"
#include "transfer_scene.h"

namespace retex::test {

namespace {

const char* kFast = " --texture-size 128 --lights 36 --shadow-map-size 256 --patch-grid 20 --quiet";

// One transfer run (shared by the tests of this file): DIR/out, DIR/photo.png, DIR/box.obj,
// and a pixel of the chair's seat.
struct InsertScene {
  fs::path dir;
  cv::Point at;
};

const InsertScene& insertScene() {
  static const InsertScene scene = [] {
    InsertScene s;
    s.dir = writeTransferScene(freshTempDir("cli_insert"), 160);
    const CommandResult r = retexIn(s.dir, std::string("transfer --image photo.png --shape chair.obj --camera "
                                                       "camera.json -o out") + kFast);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const transfer::InsertSource src = transfer::loadInsertSource(s.dir / "out");
    s.at = transfer::upFacingPixel(testContext(), src.shape, src.camera, src.basis.up);
    io::writeMesh(s.dir / "box.obj", transfer::boxMesh(cv::Vec3d::all(0.06 * src.basis.rig.radius)));
    return s;
  }();
  return scene;
}

std::string atFlag(cv::Point p) { return " --at " + std::to_string(p.x) + "," + std::to_string(p.y); }

}  // namespace

TEST_CASE("cli insert: --help shows an example", "[cli]") {
  const CommandResult r = retex("insert --help");
  CHECK(r.exit_code == 0);
  CHECK(r.out.find("Example:") != std::string::npos);
  CHECK(r.out.find("--from-shape") != std::string::npos);
  CHECK(r.out.find("--keep-intermediates") != std::string::npos);
}

TEST_CASE("cli insert: a box on the chair, with intermediates and --json", "[cli]") {
  const InsertScene& s = insertScene();
  const CommandResult r = retexIn(s.dir, "insert --from out --image photo.png --object box.obj" + atFlag(s.at) +
                                             " --rotate 30 --scale 1.5 --keep-intermediates kept -o edited.png --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["object_pixels"].get<int>() > 20);
  CHECK(j["lights_rendered"].get<int>() > 0);
  CHECK(j["output"] == "edited.png");
  CHECK(j["exposure_rule"] == "white");
  CHECK(j["auto_exposure"].get<double>() > 0);
  CHECK(j["white_pixels"].get<int>() > 20);
  const cv::Mat edited = io::readImage(s.dir / "edited.png");
  const cv::Mat photo = io::readImage(s.dir / "photo.png");
  CHECK(edited.cols == photo.cols);
  CHECK(edited.rows == photo.rows);
  for (const char* f : {"I_S.exr", "I_S_star.exr", "C.exr"}) {
    INFO(f);
    CHECK(io::readExr(s.dir / "kept" / f).pixels.cols == photo.cols);
  }
  CHECK(hiddenFiles(s.dir).empty());
  // A texture through the box's UVs, and another transfer output as the object.
  io::writeImage(s.dir / "tex.png", cv::Mat(8, 8, CV_32FC3, cv::Scalar(0.2, 0.5, 0.8)));
  CHECK(retexIn(s.dir, "insert --from out --image photo.png --object box.obj --texture tex.png" + atFlag(s.at) +
                           " -o textured.png --quiet").exit_code == 0);
  const CommandResult fs_run = retexIn(s.dir, "insert --from out --image photo.png --from-shape out" + atFlag(s.at) +
                                                  " --scale 0.1 -o shape.png --json --quiet");
  INFO(fs_run.err);
  CHECK(fs_run.exit_code == 0);
  if (fs_run.exit_code == 0) CHECK(parseJson(fs_run.out)["textured"] == true);
}

TEST_CASE("cli insert: bad input is an error naming the flag, nothing is written", "[cli]") {
  const InsertScene& s = insertScene();
  const std::string base = "insert --from out --image photo.png ";
  // A point off the object (the photo's corner is background).
  requireBadInput(retexIn(s.dir, base + "--object box.obj --at 0,0 -o bad.png"), "--at", "not on the shape");
  requireBadInput(retexIn(s.dir, base + "--object box.obj --at 9999,3 -o bad.png"), "--at", "outside");
  requireBadInput(retexIn(s.dir, base + "--object box.obj --at a,b -o bad.png"), "--at", "not a number");
  // A mesh without faces.
  {
    std::ofstream(s.dir / "nofaces.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  }
  requireBadInput(retexIn(s.dir, base + "--object nofaces.obj" + atFlag(s.at) + " -o bad.png"), "--object", "faces");
  requireBadInput(retexIn(s.dir, base + "--object box.obj --scale 0" + atFlag(s.at) + " -o bad.png"), "--scale", "scale");
  requireBadInput(retexIn(s.dir, base + "--object box.obj --exposure-rule auto" + atFlag(s.at) + " -o bad.png"),
                  "--exposure-rule", "exposure rule");
  requireBadInput(retexIn(s.dir, base + "--object box.obj --white-reflectance 1.5" + atFlag(s.at) + " -o bad.png"),
                  "--white-reflectance", "white_reflectance");
  requireBadInput(retexIn(s.dir, base + "--object box.obj --from-shape out" + atFlag(s.at) + " -o bad.png"), "--from-shape",
                  "either");
  // A transfer folder without illumination, and an older one without the basis record.
  fs::create_directories(s.dir / "no_ill");
  for (const char* f : {"shape.obj", "shape.mtl", "camera.json"}) fs::copy_file(s.dir / "out" / f, s.dir / "no_ill" / f);
  requireBadInput(retexIn(s.dir, "insert --from no_ill --image photo.png --object box.obj" + atFlag(s.at) + " -o bad.png"),
                  "--from", "illumination.json");
  fs::create_directories(s.dir / "old");
  for (const char* f : {"shape.obj", "shape.mtl", "camera.json"}) fs::copy_file(s.dir / "out" / f, s.dir / "old" / f);
  {
    std::ifstream in(s.dir / "out" / "illumination.json");
    nlohmann::json ill = nlohmann::json::parse(in);
    ill.erase("basis");
    std::ofstream(s.dir / "old" / "illumination.json") << ill.dump();
  }
  requireBadInput(retexIn(s.dir, "insert --from old --image photo.png --object box.obj" + atFlag(s.at) + " -o bad.png"),
                  "--from", "older");
  // A photo of another size.
  io::writeImage(s.dir / "small.png", cv::Mat(20, 20, CV_32FC3, cv::Scalar::all(0.5)));
  requireBadInput(retexIn(s.dir, "insert --from out --image small.png --object box.obj --at 5,5 -o bad.png"), "--image",
                  "camera");
  CHECK(!fs::exists(s.dir / "bad.png"));
  CHECK(hiddenFiles(s.dir).empty());
}

}  // namespace retex::test
