// `retex volume cut` / `retex volume example` end to end: a cut with its image, labels and
// mesh outputs, determinism per seed, and every bad-input case (exit 2, error naming the
// flag or file, no output written).
#include <catch2/catch.hpp>

#include <fstream>

#include "cli_support.h"
#include "core/fs.h"
#include "io/image.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("retex volume cut writes the cross-section, labels and cut mesh", "[cli][volume]") {
  const fs::path dir = freshTempDir("cli_volume");
  const CommandResult ex = retexIn(dir, "volume example fruit -o fruit --side 64 --quiet");
  INFO(ex.err);
  REQUIRE(ex.exit_code == 0);
  REQUIRE(fs::exists(dir / "fruit" / "model.json"));
  const std::string args =
      "volume cut fruit/model.json --stroke 0.1,0.45,0.5,0.55,0.9,0.5 --view 30,20 --pixel-size 1/150 --seed 3 --json ";
  const CommandResult r = retexIn(dir, args + "-o cut.png --labels-out labels.png --mesh-out cut.glb");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["regions"].size() == 3);
  CHECK(j["coverage"].get<double>() > 0.2);
  const cv::Mat img = io::readImage(dir / "cut.png");
  CHECK(img.channels() == 4);
  CHECK(img.cols == j["width"].get<int>());
  CHECK(img.rows == j["height"].get<int>());
  CHECK(fs::file_size(dir / "cut.glb") > 1000);
  const cv::Mat labels = io::readImage(dir / "labels.png");
  CHECK(labels.size() == img.size());
  // The same seed gives the same image.
  REQUIRE(retexIn(dir, args + "-o again.png --quiet").exit_code == 0);
  CHECK(readBytes(dir / "cut.png") == readBytes(dir / "again.png"));
  CHECK(retexIn(dir, "volume cut --help").out.find("Example") != std::string::npos);
}

TEST_CASE("retex volume cut rejects bad input", "[cli][volume]") {
  const fs::path dir = freshTempDir("cli_volume_bad");
  REQUIRE(retexIn(dir, "volume example fruit -o fruit --side 64 --quiet").exit_code == 0);
  const std::string ok = "volume cut fruit/model.json --view 0,0 ";
  requireBadInput(retexIn(dir, ok + "--stroke 0.1,0.5 -o c.png"), "--stroke", "at least 2 points");
  requireBadInput(retexIn(dir, ok + "--stroke 0.1,0.5,0.9 -o c.png"), "--stroke", "pairs");
  requireBadInput(retexIn(dir, ok + "--stroke 0.1,x,0.9,0.5 -o c.png"), "--stroke", "not a number");
  requireBadInput(retexIn(dir, ok + "--stroke 0,0,1,1,1,0,0,1 -o c.png"), "--stroke", "crosses itself");
  requireBadInput(retexIn(dir, ok + "--stroke 0.5,0.5,0.5,0.5 -o c.png"), "--stroke", "distinct");
  requireBadInput(retexIn(dir, "volume cut fruit/model.json --view 0 --stroke 0,0.5,1,0.5 -o c.png"), "--view", "yaw,pitch");
  requireBadInput(retexIn(dir, "volume cut fruit/model.json --view 0,95 --stroke 0,0.5,1,0.5 -o c.png"), "--view", "pitch");
  requireBadInput(retexIn(dir, ok + "--stroke 0,0.5,1,0.5 --pixel-size 1/1000 -o c.png"), "--pixel-size", "pixel_size");
  requireBadInput(retexIn(dir, ok + "--stroke 0,0.5,1,0.5 --pixel-size 1/0 -o c.png"), "--pixel-size", "zero");
  requireBadInput(retexIn(dir, ok + "--stroke 0,0.5,1,0.5 -o c.xyz"), "-o", "extension");
  requireBadInput(retexIn(dir, ok + "--stroke 0,0.5,1,0.5 -o c.png --mesh-out c.stl"), "--mesh-out", ".glb");
  requireBadInput(retexIn(dir, ok + "--stroke 0,0.5,1,0.5 -o c.png --levels 0"), "--levels", "levels");
  requireBadInput(retexIn(dir, "volume cut none.json --view 0,0 --stroke 0,0.5,1,0.5 -o c.png"), "none.json", "does not exist");
  // Broken model files: bad JSON, a missing image, an open surface, a region outside its parent.
  writeFileAtomic(dir / "bad.json", "{\"format\": ");
  requireBadInput(retexIn(dir, "volume cut bad.json --view 0,0 --stroke 0,0.5,1,0.5 -o c.png"), "bad.json", "JSON");
  std::string model = readBytes(dir / "fruit" / "model.json");
  const std::string fine = model;
  model.replace(model.find("flesh.png"), 9, "gone.png");
  writeFileAtomic(dir / "fruit" / "missing.json", model);
  requireBadInput(retexIn(dir, "volume cut fruit/missing.json --view 0,0 --stroke 0,0.5,1,0.5 -o c.png"),
                  "fruit/missing.json", "does not exist");
  {
    std::ofstream open(dir / "fruit" / "open.obj");
    open << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\n";  // a tetrahedron less one face
  }
  model = fine;
  model.replace(model.find("core.obj"), 8, "open.obj");
  writeFileAtomic(dir / "fruit" / "open.json", model);
  requireBadInput(retexIn(dir, "volume cut fruit/open.json --view 0,0 --stroke 0,0.5,1,0.5 -o c.png"), "fruit/open.json",
                  "closed surface");
  model = fine;
  model.replace(model.find("core.obj"), 8, "skin.obj");  // the core as large as the skin: outside the flesh
  writeFileAtomic(dir / "fruit" / "outside.json", model);
  requireBadInput(retexIn(dir, "volume cut fruit/outside.json --view 0,0 --stroke 0,0.5,1,0.5 -o c.png"),
                  "fruit/outside.json", "not inside its parent");
  // A stroke whose kept side (its left on screen) holds nothing of the model, with --mesh-out.
  requireBadInput(retexIn(dir, ok + "--stroke 0,0.05,0.05,0 -o c.png --mesh-out c.glb"), "--stroke", "kept side");
  CHECK_FALSE(fs::exists(dir / "c.png"));
  CHECK_FALSE(fs::exists(dir / "c.glb"));
  CHECK(hiddenFiles(dir).empty());
  requireBadInput(retexIn(dir, "volume example plum -o p"), "NAME", "unknown example");
}

}  // namespace retex::test
