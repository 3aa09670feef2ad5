// Hardening (issue 18), end to end through the `retex` binary:
//  - no command overwrites or deletes one of its inputs (-o equal to an input, through a
//    link, or a folder holding one), and a folder output replaces only what it writes;
//  - SIGINT / SIGTERM stop a command at named points (RETEX_TEST_STOP_AT) with exit
//    130 / 143, no partial output, no temporaries, a previous output intact; a SIGKILL's
//    debris is removed by the next run; temporary names fit the file-name limit;
//  - memory is checked before it is spent (ulimit -v, RETEX_HOST_MEM_LIMIT,
//    RETEX_DEVICE_MEM_LIMIT), sizes from files obey the flags' limits;
//  - files that lie about their size are refused, names must be UTF-8, quoted file
//    contents are sanitized;
//  - device faults (RETEX_TEST_CL_FAULT) are clear runtime errors.
#include <catch2/catch.hpp>

#include <csignal>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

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

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif

const char* kFast = " --texture-size 128 --lights 36 --shadow-map-size 256 --patch-grid 20 --quiet";
const char* kTransfer = "transfer --image photo.png --shape chair.obj --camera camera.json";

const char* kCubeObj =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "g body\nf 1/1 4/4 3/3 2/2\nf 1/1 2/2 6/3 5/4\nf 2/1 3/2 7/3 6/4\nf 3/1 4/2 8/3 7/4\nf 4/1 1/2 5/3 8/4\n"
    "g lid\nf 5/1 6/2 7/3 8/4\n";

// A folder with small inputs of every kind: a 48x40 texture-like image, a mask with a hole,
// a cube with UVs.
fs::path writeInputs(const std::string& tag) {
  const fs::path dir = freshTempDir(tag);
  cv::Mat img(40, 48, CV_32FC3);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      img.at<cv::Vec3f>(y, x) = {float((x * 7 + y * 3) % 16) / 15.0f, float((x / 4 + y / 4) % 2), float(y) / 39.0f};
  io::writeImage(dir / "image.png", img);
  cv::Mat mask(40, 48, CV_32FC1, cv::Scalar(0));
  mask(cv::Rect(18, 14, 10, 10)).setTo(1.0f);
  io::writeImage(dir / "mask.png", mask);
  writeBytes(dir / "cube.obj", kCubeObj);
  return dir;
}

// The first line of stderr must say what happened and where; the input must be byte-identical.
void requireRefusedAndKept(const CommandResult& r, const fs::path& input, const std::string& bytes,
                           const std::string& flag) {
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 2);
  CHECK(startsWith(r.err, "error: "));
  CHECK(firstLine(r.err).find("(" + flag + ")") != std::string::npos);
  CHECK(readBytes(input) == bytes);
}

// CRC-32 (PNG chunks), to edit a header and keep the file otherwise valid.
std::uint32_t crc32(const std::string& bytes) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

// Runs `retex <args>` with environment assignments in front.
CommandResult retexEnvIn(const fs::path& dir, const std::string& assignments, const std::string& args) {
  return runCommand("cd " + quote(dir) + " && " + assignments + " " + quote(retexBinary()) + " " + args);
}

}  // namespace

// ---- 1. inputs are never lost ----

TEST_CASE("hardening: every command refuses an output that is one of its inputs", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_same");
  const std::string image = readBytes(dir / "image.png"), mask = readBytes(dir / "mask.png"),
                    cube = readBytes(dir / "cube.obj");
  SECTION("render -o = --texture") {
    requireRefusedAndKept(retexIn(dir, "render --mesh cube.obj --view 0 --texture image.png -o image.png --quiet"),
                          dir / "image.png", image, "-o");
  }
  SECTION("synth -o = --exemplar") {
    requireRefusedAndKept(retexIn(dir, "synth --exemplar image.png --size 32x32 -o image.png --quiet"),
                          dir / "image.png", image, "-o");
  }
  SECTION("inpaint -o = --image, and -o = --mask") {
    requireRefusedAndKept(retexIn(dir, "inpaint --image image.png --mask mask.png -o image.png --quiet"),
                          dir / "image.png", image, "-o");
    requireRefusedAndKept(retexIn(dir, "inpaint --image image.png --mask mask.png -o mask.png --quiet"),
                          dir / "mask.png", mask, "-o");
  }
  SECTION("inpaint --keep-intermediates = the folder of its inputs") {
    requireRefusedAndKept(retexIn(dir, "inpaint --image image.png --mask mask.png -o out.png --keep-intermediates . --quiet"),
                          dir / "image.png", image, "--keep-intermediates");
    CHECK_FALSE(fs::exists(dir / "out.png"));
  }
  SECTION("retexture image -o = --texture") {
    requireRefusedAndKept(
        retexIn(dir, "retexture image --image image.png --mask mask.png --texture image.png -o image.png --quiet"),
        dir / "image.png", image, "-o");
  }
  SECTION("uv -o = --mesh") {
    requireRefusedAndKept(retexIn(dir, "uv --mesh cube.obj -o cube.obj --quiet"), dir / "cube.obj", cube, "-o");
  }
  SECTION("convert through a symbolic link and through a hard link") {
    fs::create_symlink("image.png", dir / "link.png");
    fs::create_hard_link(dir / "image.png", dir / "hard.png");
    for (const char* out : {"link.png", "hard.png", "image.png"}) {
      INFO(out);
      const CommandResult r = retexIn(dir, std::string("convert image.png ") + out + " --quiet");
      CHECK(r.exit_code == 2);
      CHECK(r.err.find("is the input") != std::string::npos);
      CHECK(readBytes(dir / "image.png") == image);
    }
  }
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("hardening: convert into a folder names the problem", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_convert_dir");
  fs::create_directories(dir / "sub");
  const CommandResult r = retexIn(dir, "convert image.png sub --quiet");
  requireBadInput(r, "sub", "is a folder");
}

TEST_CASE("hardening: transfer and propagate refuse an output folder holding their inputs", "[cli][hardening]") {
  const fs::path dir = writeTransferScene(freshTempDir("hard_transfer_inputs"), 128);
  REQUIRE(retexIn(dir, std::string(kTransfer) + " -o prev" + kFast).exit_code == 0);
  // Inputs read from inside the previous output, written back over it.
  for (const char* f : {"photo.png", "chair.obj", "camera.json"})
    fs::copy_file(dir / f, dir / "prev" / f, fs::copy_options::overwrite_existing);
  const std::string photo = readBytes(dir / "prev" / "photo.png");
  const CommandResult r = retexIn(
      dir, std::string("transfer --image prev/photo.png --shape prev/chair.obj --camera prev/camera.json -o prev") + kFast);
  requireRefusedAndKept(r, dir / "prev" / "photo.png", photo, "-o");
  CHECK(r.err.find("holds the input --image") != std::string::npos);
  for (const char* f : {"photo.png", "chair.obj", "camera.json"}) CHECK(fs::exists(dir / "prev" / f));
  // The parent folder of the inputs is refused too (any depth).
  CHECK(retexIn(dir, std::string(kTransfer) + " -o ." + kFast).exit_code == 2);
  // propagate: -o equal to --from, or holding a mesh.
  const std::string summary = readBytes(dir / "prev" / "summary.json");
  requireRefusedAndKept(retexIn(dir, "propagate --from prev --shapes chair.obj -o prev --quiet"), dir / "prev" / "summary.json",
                        summary, "-o");
  CHECK(retexIn(dir, "propagate --from prev --shapes prev/chair.obj -o prev --quiet").exit_code == 2);
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("hardening: a folder output replaces only what it writes, --clean empties it", "[cli][hardening]") {
  const fs::path dir = writeTransferScene(freshTempDir("hard_merge"), 128);
  REQUIRE(retexIn(dir, std::string(kTransfer) + " -o out" + kFast).exit_code == 0);
  {
    io::Mesh m = io::readMesh(dir / "chair.obj");
    for (auto v : m.tri.vertices()) m.tri.set_point(v, m.tri.point(v) * 1.5f);
    io::writeMesh(dir / "big.obj", m);
    io::writeMesh(dir / "other.obj", m);
  }
  REQUIRE(retexIn(dir, "propagate --from out --shapes big.obj -o coll --quiet").exit_code == 0);
  const std::string big_summary = readBytes(dir / "coll" / "big" / "summary.json");
  // Adding a mesh keeps the other mesh's folder, and the listing names both.
  const CommandResult add = retexIn(dir, "propagate --from out --shapes other.obj -o coll --json --quiet");
  INFO(add.err);
  REQUIRE(add.exit_code == 0);
  CHECK(fs::exists(dir / "coll" / "big" / "shape.glb"));
  CHECK(readBytes(dir / "coll" / "big" / "summary.json") == big_summary);
  CHECK(fs::exists(dir / "coll" / "other" / "shape.glb"));
  const nlohmann::json listing = nlohmann::json::parse(readBytes(dir / "coll" / "summary.json"));
  REQUIRE(listing["meshes"].size() == 2);
  CHECK(listing["meshes"][0]["name"] == "big");
  CHECK(listing["meshes"][1]["name"] == "other");
  // Writing a mesh again lists it once.
  REQUIRE(retexIn(dir, "propagate --from out --shapes other.obj -o coll --quiet").exit_code == 0);
  CHECK(nlohmann::json::parse(readBytes(dir / "coll" / "summary.json"))["meshes"].size() == 2);
  // --clean: only this run's meshes remain.
  REQUIRE(retexIn(dir, "propagate --from out --shapes other.obj -o coll --clean --quiet").exit_code == 0);
  CHECK_FALSE(fs::exists(dir / "coll" / "big"));
  CHECK(fs::exists(dir / "coll" / "other" / "shape.glb"));
  CHECK(nlohmann::json::parse(readBytes(dir / "coll" / "summary.json"))["meshes"].size() == 1);
  // transfer into its previous output: a file of the user's stays unless --clean.
  writeBytes(dir / "out" / "notes.txt", "mine");
  REQUIRE(retexIn(dir, std::string(kTransfer) + " -o out" + kFast).exit_code == 0);
  CHECK(readBytes(dir / "out" / "notes.txt") == "mine");
  REQUIRE(retexIn(dir, std::string(kTransfer) + " -o out --clean" + kFast).exit_code == 0);
  CHECK_FALSE(fs::exists(dir / "out" / "notes.txt"));
  CHECK(fs::exists(dir / "out" / "summary.json"));
  CHECK(hiddenFiles(dir).empty());
}

// ---- 2. interruption ----

TEST_CASE("hardening: SIGINT and SIGTERM at each stage of transfer leave no trace and the previous output intact",
          "[cli][hardening]") {
  const fs::path dir = writeTransferScene(freshTempDir("hard_interrupt"), 128);
  REQUIRE(retexIn(dir, std::string(kTransfer) + " -o out" + kFast).exit_code == 0);
  const std::string before = readBytes(dir / "out" / "summary.json");
  struct Case {
    const char* point;
    const char* sig;
    int code;
  };
  for (const Case& c : {Case{"transfer.camera", "INT", 130}, Case{"transfer.patches", "INT", 130},
                        Case{"transfer.illumination", "TERM", 143}, Case{"transfer.write", "INT", 130},
                        Case{"transfer.total", "TERM", 143}}) {
    INFO(c.point << ":" << c.sig);
    const std::string stop = std::string("RETEX_TEST_STOP_AT=") + c.point + ":" + c.sig;
    const CommandResult r = retexEnvIn(dir, stop, std::string(kTransfer) + " -o out --keep-intermediates stages" + kFast);
    INFO(r.err);
    CHECK(r.exit_code == c.code);
    CHECK(r.err.find(std::string("error: interrupted by SIG") + c.sig) != std::string::npos);
    CHECK(readBytes(dir / "out" / "summary.json") == before);
    CHECK(hiddenFiles(dir).empty());
    // Into a new folder: nothing at all.
    const CommandResult n = retexEnvIn(dir, stop, std::string(kTransfer) + " -o fresh" + kFast);
    CHECK(n.exit_code == c.code);
    CHECK_FALSE(fs::exists(dir / "fresh"));
    CHECK(hiddenFiles(dir).empty());
  }
}

TEST_CASE("hardening: every long command stops at a named point with 130 / 143 and keeps a previous output",
          "[cli][hardening]") {
  const fs::path dir = writeTransferScene(writeInputs("hard_interrupt_all"), 128);
  REQUIRE(retexIn(dir, std::string(kTransfer) + " -o tout" + kFast).exit_code == 0);
  struct Case {
    std::string args, point, sig, output;
    int code;
  };
  const std::vector<Case> cases{
      {"render --mesh cube.obj --view 3 --lights 4", "render.shading_basis", "INT", "r.exr", 130},
      {"render --mesh cube.obj --view 3", "render.rasterize", "TERM", "r.png", 143},
      {"synth --exemplar image.png --size 64x64", "synth.synthesize", "INT", "s.png", 130},
      {"synth --exemplar image.png --size 64x64 --method optimize", "synth.read_inputs", "TERM", "s.png", 143},
      {"synth --exemplar image.png --size 48x48 --method pixel", "synth.synthesize", "INT", "s.png", 130},
      {"inpaint --image image.png --mask mask.png", "inpaint.inpaint", "INT", "i.png", 130},
      {"retexture image --image image.png --mask mask.png --texture image.png", "retexture_image.load", "TERM", "t.png",
       143},
      {"uv --mesh cube.obj", "uv.load_mesh", "INT", "u.obj", 130},
      {"propagate --from tout --shapes cube.obj", "propagate.match", "INT", "pout", 130},
      {"propagate --from tout --shapes cube.obj", "propagate.write", "TERM", "pout", 143},
  };
  for (const Case& c : cases) {
    INFO(c.args << " at " << c.point << ":" << c.sig);
    // Once into a fresh output: nothing appears.
    const std::string stop = "RETEX_TEST_STOP_AT=" + c.point + ":" + c.sig;
    const CommandResult r = retexEnvIn(dir, stop, c.args + " -o " + c.output + " --quiet");
    INFO(r.err);
    CHECK(r.exit_code == c.code);
    CHECK(r.err.find("error: interrupted by SIG" + c.sig) != std::string::npos);
    CHECK_FALSE(fs::exists(dir / c.output));
    CHECK(hiddenFiles(dir).empty());
    // Once over a previous output: it stays as it was.
    const CommandResult ok = retexIn(dir, c.args + " -o " + c.output + " --quiet");
    INFO(ok.err);
    REQUIRE(ok.exit_code == 0);
    const fs::path marker = fs::is_directory(dir / c.output) ? dir / c.output / "summary.json" : dir / c.output;
    const std::string before = readBytes(marker);
    CHECK(retexEnvIn(dir, stop, c.args + " -o " + c.output + " --quiet").exit_code == c.code);
    CHECK(readBytes(marker) == before);
    CHECK(hiddenFiles(dir).empty());
    fs::remove_all(dir / c.output);
  }
}

TEST_CASE("hardening: a SIGKILLed run's temporaries are removed by the next run", "[cli][hardening]") {
  const fs::path dir = writeTransferScene(freshTempDir("hard_kill"), 128);
  REQUIRE(retexIn(dir, std::string(kTransfer) + " -o out" + kFast).exit_code == 0);
  const std::string before = readBytes(dir / "out" / "summary.json");
  SECTION("killed while writing its staged folder") {
    const CommandResult r = retexEnvIn(dir, "RETEX_TEST_STOP_AT=transfer.write:KILL", std::string(kTransfer) + " -o out" + kFast);
    CHECK(r.exit_code == 128 + SIGKILL);
    CHECK_FALSE(hiddenFiles(dir).empty());  // the debris of a SIGKILL
    CHECK(readBytes(dir / "out" / "summary.json") == before);
  }
  SECTION("killed between moving the old entry aside and the new one in") {
    const CommandResult r =
        retexEnvIn(dir, "RETEX_TEST_STOP_AT=staged.commit:KILL", std::string(kTransfer) + " -o out" + kFast);
    CHECK(r.exit_code == 128 + SIGKILL);
    CHECK_FALSE(fs::exists(dir / "out" / "camera.json"));  // moved aside, first in name order
  }
  // Any later run in that folder sweeps the dead process's temporaries (and puts back an
  // entry caught half replaced).
  const CommandResult again = retexIn(dir, std::string(kTransfer) + " -o out" + kFast);
  INFO(again.err);
  CHECK(again.exit_code == 0);
  CHECK(hiddenFiles(dir).empty());
  CHECK(fs::exists(dir / "out" / "camera.json"));
}

TEST_CASE("hardening: stale temporaries of convert are swept, a live process's are kept", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_stale");
  // A PID that cannot be alive (above pid_max) and one that is (this test process).
  writeBytes(dir / ".out.png.tmp-999999999-0", std::string(1000, 'x'));
  const std::string live = ".out.png.tmp-" + std::to_string(::getpid()) + "-0";
  writeBytes(dir / live, "y");
  writeBytes(dir / ".notes.txt", "a hidden file of the user's");
  const CommandResult r = retexIn(dir, "convert image.png out.png --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_FALSE(fs::exists(dir / ".out.png.tmp-999999999-0"));
  CHECK(fs::exists(dir / live));
  CHECK(fs::exists(dir / ".notes.txt"));
}

TEST_CASE("hardening: an output name at the file-name limit works (the temporary name is shortened)",
          "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_long_name");
  const std::string name = std::string(251, 'n') + ".png";  // 255 bytes: the longest valid name
  const CommandResult r = retexIn(dir, "convert image.png " + name + " --quiet");
  INFO(r.err);
  CHECK(r.exit_code == 0);
  CHECK(fs::exists(dir / name));
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("hardening: a real SIGINT during a long synth stops it with 130 and no output", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_sigint");
  // Start a synth that takes seconds, interrupt it from outside after 1 s.
  const std::string cmd = "cd " + quote(dir) + " && (" + quote(retexBinary()) +
                          " synth --exemplar image.png --size 2048x2048 --method optimize -o big.png --quiet & pid=$!; "
                          "sleep 1; kill -INT $pid; wait $pid)";
  const CommandResult r = runCommand(cmd);
  INFO(r.err);
  CHECK(r.exit_code == 130);
  CHECK(startsWith(r.err, "error: interrupted by SIGINT"));
  CHECK_FALSE(fs::exists(dir / "big.png"));
  CHECK(hiddenFiles(dir).empty());
}

// ---- 3. memory ----

TEST_CASE("hardening: memory is checked before it is spent", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_memory");
  SECTION("a 16384^2 render under a 4 GiB address-space cap is a clear error, not an abort") {
    if (kAsan) {
      WARN("SKIPPED under AddressSanitizer: its shadow memory cannot live under ulimit -v");
      return;
    }
    const CommandResult r = runCommand("cd " + quote(dir) + " && ulimit -v 4194304 && " + quote(retexBinary()) +
                                       " render --mesh cube.obj --view 0 --size 16384x16384 --lights 8 -o big.exr --quiet");
    INFO(r.err);
    CHECK(r.exit_code == 1);
    CHECK(startsWith(r.err, "error: "));
    CHECK(r.err.find("memory") != std::string::npos);
    CHECK(r.err.find("available (ulimit -v)") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "big.exr"));
  }
  SECTION("--lights 10000 names the estimate and the limit") {
    const CommandResult r =
        retexEnvIn(dir, "RETEX_HOST_MEM_LIMIT=2G", "render --mesh cube.obj --view 0 --lights 10000 -o l.exr --quiet");
    INFO(r.err);
    CHECK(r.exit_code == 1);
    CHECK(r.err.find("10000 lights") != std::string::npos);
    CHECK(r.err.find("RETEX_HOST_MEM_LIMIT") != std::string::npos);
  }
  SECTION("an 8192^2 PNG render of a small mesh stays under 1 GB") {
    if (kAsan) {
      WARN("SKIPPED under AddressSanitizer: its quarantine and shadow inflate the resident size");
      return;
    }
    const CommandResult r = runCommand("cd " + quote(dir) + " && /usr/bin/time -f 'maxrss_kb=%M' " +
                                       quote(retexBinary()) + " render --mesh cube.obj --view 0 --size 8192x8192 -o big.png --quiet");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const size_t at = r.err.rfind("maxrss_kb=");
    REQUIRE(at != std::string::npos);
    const long kb = std::stol(r.err.substr(at + 10));
    CHECK(kb < 1000L * 1000);
    CHECK(io::readImage(dir / "big.png").cols == 8192);
  }
  SECTION("retexture image, uv, synth and inpaint estimate before they start") {
    for (const char* args : {"retexture image --image image.png --mask mask.png --texture image.png -o t.png",
                             "uv --mesh cube.obj -o u.obj --preview u.png", "synth --exemplar image.png --size 512x512 -o s.png",
                             "inpaint --image image.png --mask mask.png -o i.png"}) {
      INFO(args);
      const CommandResult r = retexEnvIn(dir, "RETEX_HOST_MEM_LIMIT=100K", std::string(args) + " --quiet");
      INFO(r.err);
      CHECK(r.exit_code == 1);
      CHECK(r.err.find("of host memory; 100.0 KiB available (RETEX_HOST_MEM_LIMIT)") != std::string::npos);
    }
    CHECK(hiddenFiles(dir).empty());
  }
  SECTION("an injected small device is refused with the size and the limit") {
    const CommandResult r = retexEnvIn(dir, "RETEX_DEVICE_MEM_LIMIT=1M",
                                       "render --mesh cube.obj --view 0 --size 1024x1024 -o d.png --quiet");
    INFO(r.err);
    CHECK(r.exit_code == 1);
    CHECK(r.err.find("device memory") != std::string::npos);
    CHECK(r.err.find("RETEX_DEVICE_MEM_LIMIT") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "d.png"));
  }
  SECTION("a camera file obeys the same size limit as --size") {
    geom::Camera cam = geom::lookAt({0, -3, 0.5}, {0.5, 0.5, 0.5}, {0, 0, 1});
    cam.width = cam.height = 1048576;
    cam.K = cv::Matx33d(1e6, 0, 524288, 0, 1e6, 524288, 0, 0, 1);
    nlohmann::json j = geom::cameraToJson(cam);
    writeBytes(dir / "huge.json", j.dump());
    const CommandResult r = retexIn(dir, "render --mesh cube.obj --camera huge.json -o h.png --quiet");
    requireBadInput(r, "huge.json", "16384");
  }
}

TEST_CASE("hardening: a PNG preview drawn in tiles is the image drawn whole", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_tiles");
  for (const char* extra : {"", " --texture image.png"}) {
    INFO(extra);
    const std::string args = std::string("render --mesh cube.obj --view 7 --size 101x67") + extra + " --quiet -o ";
    REQUIRE(retexIn(dir, args + "whole.png").exit_code == 0);
    REQUIRE(retexEnvIn(dir, "RETEX_RENDER_TILE=16", args + "tiles.png").exit_code == 0);
    const cv::Mat a = io::readImage(dir / "whole.png"), b = io::readImage(dir / "tiles.png");
    REQUIRE(a.size() == b.size());
    CHECK(cv::norm(a, b, cv::NORM_INF) == 0);
  }
}

// ---- 4. files that lie ----

TEST_CASE("hardening: headers that declare more than the file holds are refused", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_lie");
  SECTION("JPEG whose width was edited") {
    io::writeImage(dir / "small.jpg", io::readImage(dir / "image.png"));
    std::string b = readBytes(dir / "small.jpg");
    // SOF0 (FFC0): length(2) precision(1) height(2) width(2).
    const size_t sof = b.find("\xFF\xC0", 2);
    REQUIRE(sof != std::string::npos);
    b[sof + 7] = char(0xFF);
    b[sof + 8] = char(0xDC);  // width 65500
    writeBytes(dir / "lie.jpg", b);
    const CommandResult r = retexIn(dir, "convert lie.jpg out.png --quiet");
    requireBadInput(r, (dir / "lie.jpg").filename().string(), "JPEG");
    CHECK_FALSE(fs::exists(dir / "out.png"));
  }
  SECTION("EXR whose data window was widened to a million pixels") {
    cv::Mat img(16, 16, CV_32FC3, cv::Scalar(0.25, 0.5, 0.75));
    io::writeImage(dir / "small.exr", img);
    std::string b = readBytes(dir / "small.exr");
    // dataWindow: box2i xMin yMin xMax yMax after "dataWindow\0box2i\0" and a 4-byte size.
    const std::string key = std::string("dataWindow\0box2i\0", 17);
    const size_t at = b.find(key);
    REQUIRE(at != std::string::npos);
    const int32_t xmax = 1000000;
    std::memcpy(&b[at + key.size() + 4 + 8], &xmax, 4);
    writeBytes(dir / "lie.exr", b);
    const CommandResult r = retexIn(dir, "convert lie.exr out.png --quiet");
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK(startsWith(r.err, "error: "));
    CHECK_FALSE(fs::exists(dir / "out.png"));
  }
  SECTION("PNG whose size was edited") {
    std::string b = readBytes(dir / "image.png");
    // IHDR data starts at 16: width(4) height(4), big-endian.
    b[16] = 0x00;
    b[17] = 0x0F;  // width 983088 (libpng itself refuses more than 1,000,000)
    const std::uint32_t crc = crc32(b.substr(12, 17));  // "IHDR" + 13 data bytes
    for (int k = 0; k < 4; ++k) b[29 + size_t(k)] = char((crc >> (24 - 8 * k)) & 0xFF);
    writeBytes(dir / "lie.png", b);
    const CommandResult r = retexIn(dir, "convert lie.png out.png --quiet");
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK(startsWith(r.err, "error: "));
    CHECK(r.err.find("exceeds what the data can hold") != std::string::npos);  // the size check, not a CRC error
  }
}

TEST_CASE("hardening: names must be UTF-8 and quoted contents are sanitized", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_utf8");
  writeBytes(dir / "bad_name.obj", std::string("v 0 0 0\nv 1 0 0\nv 0 1 0\ng caf\xE9\nf 1 2 3\n"));
  const CommandResult r = retexIn(dir, "convert bad_name.obj out.glb --quiet");
  requireBadInput(r, "bad_name.obj", "not valid UTF-8");
  CHECK(r.err.find("caf\\xe9") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "out.glb"));
  // A token with a terminal escape and a very long one: escaped and cut.
  writeBytes(dir / "escape.obj", std::string("v 0 0 \x1b[31mred\nv 1 0 0\n"));
  const CommandResult e = retexIn(dir, "info escape.obj");
  CHECK(e.exit_code == 2);
  CHECK(e.err.find('\x1b') == std::string::npos);
  CHECK(e.err.find("\\x1b") != std::string::npos);
  writeBytes(dir / "long.obj", "v 0 0 " + std::string(5000, 'z') + "\n");
  const CommandResult l = retexIn(dir, "info long.obj");
  CHECK(l.exit_code == 2);
  CHECK(l.err.size() < 600);
}

// ---- 7. device faults ----

TEST_CASE("hardening: CL_OUT_OF_RESOURCES from a kernel launch is a clear runtime error", "[cli][hardening]") {
  const fs::path dir = writeInputs("hard_cl_fault");
  const CommandResult r = retexEnvIn(dir, "RETEX_TEST_CL_FAULT=clEnqueueNDRangeKernel:CL_OUT_OF_RESOURCES",
                                     "render --mesh cube.obj --view 0 -o f.png --quiet");
  INFO(r.err);
  CHECK(r.exit_code == 1);
  CHECK(startsWith(r.err, "error: "));
  CHECK(r.err.find("CL_OUT_OF_RESOURCES") != std::string::npos);
  CHECK(r.err.find("clEnqueueNDRangeKernel(") != std::string::npos);  // names the kernel
  CHECK_FALSE(fs::exists(dir / "f.png"));
  CHECK(hiddenFiles(dir).empty());
  // An allocation failure reported by the driver.
  const CommandResult a = retexEnvIn(dir, "RETEX_TEST_CL_FAULT=clCreateBuffer:CL_MEM_OBJECT_ALLOCATION_FAILURE",
                                     "render --mesh cube.obj --view 0 -o f.png --quiet");
  CHECK(a.exit_code == 1);
  CHECK(a.err.find("CL_MEM_OBJECT_ALLOCATION_FAILURE") != std::string::npos);
}

}  // namespace retex::test
