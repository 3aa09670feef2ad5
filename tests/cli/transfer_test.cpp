// End-to-end tests of `retex transfer`: --help, a run on a tiny generated chair scene
// (known camera), a shape without parts (one part, warning), and the bad inputs
// (exit 2, `error: ... (<flag>)`, nothing written).
#include <catch2/catch.hpp>

#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cli_support.h"
#include "geom/camera.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "support/test_support.h"
#include "transfer_scene.h"

namespace retex::test {

namespace {

const char* kFast = " --texture-size 128 --lights 36 --shadow-map-size 256 --patch-grid 20 --quiet";

}  // namespace

TEST_CASE("cli transfer: --help shows an example", "[cli]") {
  const CommandResult r = retex("transfer --help");
  CHECK(r.exit_code == 0);
  CHECK(r.out.find("Example:") != std::string::npos);
  CHECK(r.out.find("--image") != std::string::npos);
  CHECK(r.out.find("--keep-intermediates") != std::string::npos);
}

TEST_CASE("cli transfer: writes the output layout", "[cli]") {
  const fs::path dir = writeTransferScene(freshTempDir("cli_transfer"), 160);
  const CommandResult r = retexIn(dir, std::string("transfer --image photo.png --shape chair.obj --camera camera.json "
                                                   "--keep-intermediates stages -o out/ --json") + kFast);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["command"] == "transfer");
  CHECK(j["timings_ms"].contains("total"));
  CHECK(j["figures"]["patches"].get<int>() > 0);
  for (const char* f : {"shape.glb", "shape.obj", "shape.mtl", "textures/group_0.png", "textures/groups.json",
                        "illumination.json", "shading.exr", "camera.json", "renders/estimated_view.png",
                        "renders/novel_view.png", "summary.json"}) {
    INFO(f);
    CHECK(fs::exists(dir / "out" / f));
  }
  CHECK(fs::exists(dir / "stages" / "grouping.json"));
  CHECK(io::readImage(dir / "out" / "textures" / "group_0.png").cols == 128);
  CHECK(hiddenFiles(dir).empty());
  // A second run replaces the previous output.
  const CommandResult again = retexIn(dir, std::string("transfer --image photo.png --shape chair.obj --camera camera.json "
                                                       "-o out") + kFast);
  CHECK(again.exit_code == 0);
  CHECK(hiddenFiles(dir).empty());
  CHECK(fs::exists(dir / "out" / "summary.json"));
}

TEST_CASE("cli transfer: a shape without parts is one part, with a warning, camera estimated", "[cli]") {
  const fs::path dir = writeTransferScene(freshTempDir("cli_transfer_noparts"), 128);
  // The same chair as one OBJ without groups.
  {
    const io::Mesh m = io::readMesh(dir / "chair.obj");
    std::ofstream obj(dir / "plain.obj");
    for (auto v : m.tri.vertices()) {
      const auto p = m.tri.point(v);
      obj << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
    }
    for (auto f : m.tri.faces()) {
      obj << "f";
      for (auto v : m.tri.fv_range(f)) obj << " " << v.idx() + 1;
      obj << "\n";
    }
  }
  // No --camera: the view is estimated (HOG search over the 60 standard views).
  const CommandResult r = retexIn(dir, std::string("transfer --image photo.png --shape plain.obj -o out --json") + kFast);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.find("no part segmentation") != std::string::npos);
  std::ifstream in(dir / "out" / "textures" / "groups.json");
  const nlohmann::json g = nlohmann::json::parse(in);
  CHECK(g["groups"].size() == 1);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["camera_estimated"] == true);
  CHECK(j["view_estimation"]["silhouette_iou"].get<double>() > 0.6);
}

TEST_CASE("cli transfer: bad inputs are rejected and write nothing", "[cli]") {
  const fs::path dir = writeTransferScene(freshTempDir("cli_transfer_bad"), 128);
  const std::string base = " --shape chair.obj -o out" + std::string(kFast);
  SECTION("photo without alpha on a non-uniform background") {
    cv::Mat noisy(128, 128, CV_32FC3);
    cv::randu(noisy, 0, 1);
    io::writeImage(dir / "noisy.png", noisy);
    requireBadInput(retexIn(dir, "transfer --image noisy.png --camera camera.json" + base), "--image", "background");
  }
  SECTION("photo smaller than a patch") {
    io::writeImage(dir / "tiny.png", cv::Mat(12, 12, CV_32FC4, cv::Scalar(0.5, 0.5, 0.5, 1)));
    requireBadInput(retexIn(dir, "transfer --image tiny.png" + base), "--image", "smaller than one patch");
  }
  SECTION("camera that misses the object") {
    geom::Camera c = geom::readCamera(dir / "camera.json");
    c.t += cv::Vec3d(5, 0, 0);
    geom::writeCamera(dir / "away.json", c);
    requireBadInput(retexIn(dir, "transfer --image photo.png --camera away.json" + base), "--camera", "misses");
  }
  SECTION("bad texture size") {
    requireBadInput(retexIn(dir, "transfer --image photo.png --camera camera.json --shape chair.obj -o out "
                                 "--texture-size 8"),
                    "--texture-size", "16..16384");
  }
  CHECK(!fs::exists(dir / "out"));
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("cli transfer: --collection retrieves the most similar shape", "[cli]") {
  const fs::path dir = writeTransferScene(freshTempDir("cli_transfer_collection"), 128);
  fs::create_directories(dir / "shapes");
  fs::copy_file(dir / "chair.obj", dir / "shapes" / "chair.obj");
  {
    // A tall, thin tower and a flat slab: unlike the photographed chair.
    io::Mesh m = io::readMesh(dir / "chair.obj");
    io::Mesh tower = m, slab = m;
    for (auto v : tower.tri.vertices()) {
      const auto p = tower.tri.point(v);
      tower.tri.set_point(v, {p[0] * 0.3f, p[1] * 0.3f, p[2] * 2.5f});
    }
    for (auto v : slab.tri.vertices()) {
      const auto p = slab.tri.point(v);
      slab.tri.set_point(v, {p[0] * 2.0f, p[1] * 2.0f, p[2] * 0.15f});
    }
    io::writeMesh(dir / "shapes" / "a_tower.obj", tower);
    io::writeMesh(dir / "shapes" / "z_slab.obj", slab);
  }
  const CommandResult r =
      retexIn(dir, std::string("transfer --image photo.png --collection shapes -o out --json") + kFast);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["inputs"]["retrieval"]["chosen"].get<std::string>().find("chair.obj") != std::string::npos);
  CHECK(j["inputs"]["retrieval"]["candidates"].size() == 3);
  CHECK(fs::exists(dir / "out" / "shape.glb"));
  // Exactly one of --shape / --collection; a missing folder.
  requireBadInput(retexIn(dir, "transfer --image photo.png --shape chair.obj --collection shapes -o o2"),
                  "--collection", "either --shape");
  requireBadInput(retexIn(dir, "transfer --image photo.png -o o2"), "--shape", "either --shape");
  requireBadInput(retexIn(dir, "transfer --image photo.png --collection nowhere -o o2"), "--collection", "does not exist");
  CHECK_FALSE(fs::exists(dir / "o2"));
}

TEST_CASE("cli propagate: carries a transfer output to other meshes", "[cli]") {
  const fs::path dir = writeTransferScene(freshTempDir("cli_propagate"), 128);
  REQUIRE(retexIn(dir, std::string("transfer --image photo.png --shape chair.obj --camera camera.json -o out") + kFast)
              .exit_code == 0);
  // Two meshes of the "collection": the chair scaled, and the chair with other part names.
  {
    io::Mesh m = io::readMesh(dir / "chair.obj");
    for (auto v : m.tri.vertices()) m.tri.set_point(v, m.tri.point(v) * 1.5f);
    io::writeMesh(dir / "big.obj", m);
    for (auto& n : m.part_names) n = "piece_" + n;
    io::writeMesh(dir / "other.obj", m);
  }
  const CommandResult r = retexIn(dir, "propagate --from out --shapes big.obj other.obj -o coll --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  REQUIRE(j["meshes"].size() == 2);
  for (const char* name : {"big", "other"})
    for (const char* f : {"shape.glb", "shape.obj", "shape.mtl", "parts.json", "summary.json", "renders/estimated_view.png",
                          "renders/novel_view.png"}) {
      INFO(name << "/" << f);
      CHECK(fs::exists(dir / "coll" / name / f));
    }
  CHECK(j["meshes"][0]["parts"][0]["by"] == "name");
  CHECK(j["meshes"][1]["parts"][0]["by"] == "position");
  CHECK(j["meshes"][1]["parts"][0]["matched_part"] == j["meshes"][0]["parts"][0]["part"]);
  CHECK(hiddenFiles(dir).empty());
  // Plain output names where the results are.
  const CommandResult text = retexIn(dir, "propagate --from out --shapes big.obj -o coll --quiet");
  CHECK(text.exit_code == 0);
  CHECK(text.out.find("coll/big") != std::string::npos);
  CHECK(fs::exists(dir / "coll" / "other"));  // kept: a run adds to a previous output (--clean empties it)
}

TEST_CASE("cli propagate: bad inputs are rejected and write nothing", "[cli]") {
  const fs::path dir = writeTransferScene(freshTempDir("cli_propagate_bad"), 128);
  REQUIRE(retexIn(dir, std::string("transfer --image photo.png --shape chair.obj --camera camera.json -o out") + kFast)
              .exit_code == 0);
  fs::create_directories(dir / "sub");
  fs::copy_file(dir / "chair.obj", dir / "sub" / "chair.obj");
  SECTION("--from is not a transfer output") {
    requireBadInput(retexIn(dir, "propagate --from sub --shapes chair.obj -o coll"), "--from", "not a transfer output");
  }
  SECTION("a mesh file that does not exist") {
    const CommandResult r = retexIn(dir, "propagate --from out --shapes missing.obj -o coll");
    CHECK(r.exit_code == 2);
    CHECK(r.err.find("missing.obj") != std::string::npos);
  }
  SECTION("an empty mesh") {
    std::ofstream(dir / "empty.obj") << "# nothing\n";
    const CommandResult r = retexIn(dir, "propagate --from out --shapes empty.obj -o coll");
    CHECK(r.exit_code == 2);
    CHECK(r.err.find("error:") != std::string::npos);
  }
  SECTION("two meshes with the same stem") {
    requireBadInput(retexIn(dir, "propagate --from out --shapes chair.obj sub/chair.obj -o coll"), "--shapes",
                    "same folder");
  }
  SECTION("an output folder with other files") {
    fs::create_directories(dir / "coll");
    std::ofstream(dir / "coll" / "notes.txt") << "mine";
    requireBadInput(retexIn(dir, "propagate --from out --shapes chair.obj -o coll"), "-o", "not a previous output");
    CHECK(fs::exists(dir / "coll" / "notes.txt"));
    fs::remove_all(dir / "coll");
  }
  CHECK(!fs::exists(dir / "coll"));
  CHECK(hiddenFiles(dir).empty());
}

}  // namespace retex::test
