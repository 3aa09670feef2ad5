// Damaged inputs must end in retex::InvalidInput (or load), never in a crash,
// an abort or another exception type.
#include <random>

#include "io/exr.h"
#include "io/image.h"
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

// Runs `read` on truncations and byte-flipped copies of `good`; returns how many were rejected.
template <typename Read>
size_t damageAndRead(const fs::path& dir, const std::string& name, const std::string& good, Read read) {
  std::mt19937 rng(1234);
  size_t rejected = 0;
  auto attempt = [&](const std::string& bytes, const std::string& what) {
    writeBytes(dir / name, bytes);
    INFO(name << ": " << what);
    try {
      read(dir / name);
    } catch (const InvalidInput&) {
      ++rejected;
    } catch (const std::exception& e) {
      FAIL("unexpected exception type: " << e.what());
    }
  };
  for (int k = 1; k <= 24; ++k) {
    const size_t cut = good.size() * static_cast<size_t>(k) / 25;
    attempt(good.substr(0, cut), "cut at " + std::to_string(cut));
  }
  for (int k = 0; k < 40; ++k) {
    std::string bad = good;
    const int flips = 1 + static_cast<int>(rng() % 8);
    for (int i = 0; i < flips; ++i) bad[rng() % bad.size()] = static_cast<char>(rng() % 256);
    attempt(bad, "random flips, round " + std::to_string(k));
  }
  return rejected;
}

}  // namespace

TEST_CASE("damaged mesh files are rejected cleanly", "[io][robustness]") {
  const auto dir = freshTempDir("robust_mesh");
  const Mesh cube = cubeMesh();
  for (const char* name : {"c.obj", "c.ply", "c.off"}) {
    writeMesh(dir / name, cube);
    const std::string good = readBytes(dir / name);
    const size_t rejected = damageAndRead(dir, std::string("bad_") + name, good, [](const fs::path& p) { readMesh(p); });
    CHECK(rejected > 10);  // most truncations must be noticed
  }
  MeshWriteOptions ascii;
  ascii.ply_binary = false;
  writeMesh(dir / "a.ply", cube, ascii);
  CHECK(damageAndRead(dir, "bad_a.ply", readBytes(dir / "a.ply"), [](const fs::path& p) { readMesh(p); }) > 10);
}

TEST_CASE("damaged image and EXR files are rejected cleanly", "[io][robustness]") {
  const auto dir = freshTempDir("robust_image");
  cv::Mat img(24, 32, CV_32FC3);
  cv::randu(img, 0.0f, 1.0f);
  for (const char* name : {"i.png", "i.jpg", "i.tif", "i.exr"}) {
    writeImage(dir / name, img);
    const std::string good = readBytes(dir / name);
    const size_t rejected =
        damageAndRead(dir, std::string("bad_") + name, good, [](const fs::path& p) { readImage(p); });
    CAPTURE(name);
    CHECK(rejected >= 24);  // every truncation is noticed
  }
  writeExr(dir / "m.exr", img, {"a", "b", "c"});
  CHECK(damageAndRead(dir, "bad_m.exr", readBytes(dir / "m.exr"), [](const fs::path& p) { readExr(p); }) >= 24);
}
