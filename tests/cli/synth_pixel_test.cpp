// End-to-end tests of `retex synth --method pixel`: isotropic, layered (control maps as
// EXR and PNG), oriented (1- and 2-channel EXR), intermediates, determinism, bad inputs.
#include <cmath>
#include <string>

#include <opencv2/core.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/image.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A 64x64 structured texture (blobs + stripes) and a radial control map.
void writeInputs(const fs::path& dir) {
  cv::Mat ex(64, 64, CV_32FC3), ctl(64, 64, CV_32FC1);
  cv::RNG rng(3);
  cv::Mat noise(64, 64, CV_32FC3);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 0.2);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const float r = std::hypot(x - 31.5f, y - 31.5f) / 44.6f;
      ctl.at<float>(y, x) = std::min(1.0f, r);
      const float s = 0.5f + 0.3f * std::sin(0.6f * x + 0.3f * y);
      const cv::Vec3f n = noise.at<cv::Vec3f>(y, x);
      ex.at<cv::Vec3f>(y, x) = {s * r + n[0], 0.6f * s + n[1], 1.0f - r + n[2]};
    }
  io::writeImage(dir / "ex.png", ex);
  io::writeImage(dir / "ex_ctl.exr", ctl);  // OpenCV-style single channel "Y"
  io::writeImage(dir / "ex_ctl.png", ctl);
  cv::Mat tctl(50, 90, CV_32FC1), angle(50, 90, CV_32FC1), dir2(50, 90, CV_32FC2);
  for (int y = 0; y < 50; ++y)
    for (int x = 0; x < 90; ++x) {
      tctl.at<float>(y, x) = float(x) / 89.0f;
      const float a = 1.57f * float(x) / 89.0f;
      angle.at<float>(y, x) = a;
      dir2.at<cv::Vec2f>(y, x) = {std::cos(a), std::sin(a)};
    }
  io::writeExr(dir / "t_ctl.exr", tctl, {"depth"});
  io::writeExr(dir / "angle.exr", angle, {"angle"});
  io::writeExr(dir / "dir.exr", dir2, {"X", "Y"});
  io::writeExr(dir / "three.exr", cv::Mat(50, 90, CV_32FC3, cv::Scalar(0, 0, 0)), {"R", "G", "B"});
}

}  // namespace

TEST_CASE("retex synth --method pixel writes the output and each level", "[cli]") {
  const fs::path dir = freshTempDir("synth_pixel_ok");
  writeInputs(dir);
  const auto r = retexIn(dir, "synth --method pixel --exemplar ex.png --size 90x50 --levels 3 --neighborhood 5 "
                              "--keep-intermediates inter --seed 4 --json -o out.png");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = parseJson(r.out);
  CHECK(j["pixel"]["levels"] == 3);
  CHECK(j["pixel"]["per_level"].size() == 3);
  const cv::Mat out = io::readImage(dir / "out.png");
  CHECK(out.size() == cv::Size(90, 50));
  for (const char* f : {"level_2.png", "level_1.png", "level_0.png"}) CHECK(fs::exists(dir / "inter" / f));
  CHECK(io::readImage(dir / "inter" / "level_2.png").size() == cv::Size(23, 13));
  CHECK(hiddenFiles(dir).empty());
  // Deterministic per --seed.
  const auto r2 = retexIn(dir, "synth --method pixel --exemplar ex.png --size 90x50 --seed 4 --quiet -o out2.png");
  REQUIRE(r2.exit_code == 0);
  CHECK(cv::norm(io::readImage(dir / "out.png"), io::readImage(dir / "out2.png"), cv::NORM_INF) == 0.0);
}

TEST_CASE("retex synth --method pixel with control maps and orientation fields", "[cli]") {
  const fs::path dir = freshTempDir("synth_pixel_ctl");
  writeInputs(dir);
  for (const std::string ctl : {"ex_ctl.exr", "ex_ctl.png"}) {
    CAPTURE(ctl);
    const auto r = retexIn(dir, "synth --method pixel --exemplar ex.png --size 90x50 --exemplar-control " + ctl +
                                    " --target-control t_ctl.exr --shape rect5x3 --json -o layered.png");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(parseJson(r.out)["pixel"]["control"] == true);
  }
  for (const std::string o : {"angle.exr", "dir.exr"}) {
    CAPTURE(o);
    const auto r = retexIn(dir, "synth --method pixel --exemplar ex.png --size 90x50 --orientation " + o +
                                    " --json -o oriented.png");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(parseJson(r.out)["pixel"]["orientation"] == true);
  }
  const auto s = retexIn(dir, "synth --method pixel --exemplar ex.png --size 24x20 --sequential --shape lshaped -o seq.png");
  INFO(s.err);
  CHECK(s.exit_code == 0);
  CHECK(io::readImage(dir / "seq.png").size() == cv::Size(24, 20));
}

TEST_CASE("retex synth --method pixel rejects bad input and writes nothing", "[cli]") {
  const fs::path dir = freshTempDir("synth_pixel_bad");
  writeInputs(dir);
  const auto before = listDir(dir);
  const std::string base = "synth --method pixel --exemplar ex.png -o out.png ";
  struct Bad {
    std::string args, subject, needle;
  };
  const std::vector<Bad> cases{
      {"--levels 0", "--levels", "levels"},
      {"--levels 7", "--exemplar", "too small"},
      {"--neighborhood 4", "--neighborhood", "odd"},
      {"--shape round", "--shape", "round"},
      {"--coherence-k 0", "--coherence-k", "k must"},
      {"--exemplar-control ex_ctl.exr", "--target-control", "both"},
      {"--exemplar-control missing.exr --target-control t_ctl.exr", "--exemplar-control", "no such file"},
      {"--exemplar-control t_ctl.exr --target-control t_ctl.exr", "--exemplar-control", "same size"},
      {"--exemplar-control ex_ctl.exr --target-control ex_ctl.exr", "--target-control", "same size"},
      {"--exemplar-control ex_ctl.exr --target-control three.exr", "--target-control", "channel"},
      {"--orientation ex_ctl.png", "--orientation", "OpenEXR"},
      {"--orientation three.exr", "--orientation", "1 channel"},
      {"--orientation ex_ctl.exr", "--orientation", "same size"},
      {"--size 400x400 --sequential", "--sequential", "small sizes"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const std::string size = c.args.find("--size") == std::string::npos ? " --size 90x50" : "";
    requireBadInput(retexIn(dir, base + c.args + size), c.subject, c.needle);
    CHECK(listDir(dir) == before);
  }
}

}  // namespace retex::test
