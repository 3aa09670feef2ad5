// End-to-end tests of `retex inpaint`: a fill with intermediates, --help, and bad inputs
// (exit 2, "error: ... (<file or flag>)", nothing written).
#include <opencv2/imgproc.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/image.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A 64x48 structured test image (8-bit values, so the PNG round trip is exact) and a
// blob mask touching the right border.
void writeInputs(const fs::path& dir) {
  cv::Mat img(48, 64, CV_8UC3);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      img.at<cv::Vec3b>(y, x) = {uchar((x * 37 + y * 11) % 200 + 20), uchar(128 + 100 * std::sin(0.5 * x)),
                                 uchar((y * 23) % 180 + 40)};
  io::writeImage(dir / "image.png", img);
  cv::Mat mask = cv::Mat::zeros(48, 64, CV_8UC1);
  cv::circle(mask, {52, 24}, 9, cv::Scalar(255), cv::FILLED);
  mask(cv::Rect(56, 10, 8, 6)).setTo(255);
  io::writeImage(dir / "mask.png", mask);
  io::writeImage(dir / "empty_mask.png", cv::Mat::zeros(48, 64, CV_8UC1));
  io::writeImage(dir / "small_mask.png", cv::Mat(47, 64, CV_8UC1, cv::Scalar(255)));
  cv::Mat left = cv::Mat::zeros(48, 64, CV_8UC1);
  left(cv::Rect(0, 0, 36, 48)).setTo(255);
  io::writeImage(dir / "left_mask.png", left);
  writeBytes(dir / "broken.png", "not a png");
}

}  // namespace

TEST_CASE("retex inpaint draws progress on a terminal only", "[cli]") {
  const fs::path dir = freshTempDir("inpaint_progress");
  writeInputs(dir);
  const CommandResult plain = retexIn(dir, "inpaint --image image.png --mask mask.png -o a.png");
  INFO(plain.err);
  REQUIRE(plain.exit_code == 0);
  CHECK(plain.err.find('\r') == std::string::npos);  // stderr is a file: no progress line
  if (runCommand("command -v script").exit_code != 0) {
    WARN("SKIPPED the TTY half: util-linux `script` not installed");
    return;
  }
  const std::string cmd = retexBinary().string() + " inpaint --image image.png --mask mask.png -o ";
  const CommandResult tty = runCommand("cd " + quote(dir) + " && script -qec " + quote(cmd + "b.png") + " /dev/null");
  REQUIRE(tty.exit_code == 0);
  CHECK(tty.out.find("\rinpaint [") != std::string::npos);
  const CommandResult quiet =
      runCommand("cd " + quote(dir) + " && script -qec " + quote(cmd + "c.png --quiet") + " /dev/null");
  REQUIRE(quiet.exit_code == 0);
  CHECK(quiet.out.find("\rinpaint [") == std::string::npos);
  CHECK(fs::exists(dir / "c.png"));
}

TEST_CASE("retex inpaint fills the mask and keeps every other pixel", "[cli]") {
  const fs::path dir = freshTempDir("inpaint_ok");
  writeInputs(dir);
  const CommandResult r = retexIn(dir, "inpaint --image image.png --mask mask.png -o out.png --seed 3 --json "
                                       "--keep-intermediates steps");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = parseJson(r.out);
  CHECK(j["width"] == 64);
  CHECK(j["height"] == 48);
  CHECK(j["hole_share"].get<double>() > 0.05);
  io::ImageReadOptions ro;
  ro.channels = 3;
  const cv::Mat in = io::readImage(dir / "image.png", ro), out = io::readImage(dir / "out.png", ro);
  const cv::Mat mask = io::readMask(dir / "mask.png");
  REQUIRE(out.size() == in.size());
  int changed_known = 0, changed_hole = 0;
  for (int y = 0; y < in.rows; ++y)
    for (int x = 0; x < in.cols; ++x) {
      const bool diff = in.at<cv::Vec3f>(y, x) != out.at<cv::Vec3f>(y, x);
      (mask.at<uchar>(y, x) ? changed_hole : changed_known) += diff;
    }
  CHECK(changed_known == 0);
  CHECK(changed_hole > 0);
  // Intermediates: one EXR per level and the NNF.
  CHECK(fs::exists(dir / "steps" / "scale_0.exr"));
  const io::ExrImage nnf = io::readExr(dir / "steps" / "nnf.exr");
  CHECK(nnf.width() == 64);
  CHECK(nnf.channelIndex("match.x") >= 0);
  CHECK(nnf.channelIndex("distance") >= 0);
  CHECK(hiddenFiles(dir).empty());
  // Same seed, same output.
  const CommandResult again = retexIn(dir, "inpaint --image image.png --mask mask.png -o out2.png --seed 3 --quiet");
  REQUIRE(again.exit_code == 0);
  CHECK(readBytes(dir / "out.png") == readBytes(dir / "out2.png"));
}

TEST_CASE("retex inpaint --source-mask copies from the allowed part only", "[cli]") {
  const fs::path dir = freshTempDir("inpaint_source_mask");
  writeInputs(dir);
  const CommandResult r = retexIn(dir, "inpaint --image image.png --mask mask.png --source-mask left_mask.png "
                                       "--source-region --periodic-start -o out.png --keep-intermediates steps --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const io::ExrImage nnf = io::readExr(dir / "steps" / "nnf.exr");
  const cv::Mat mx = nnf.channel("match.x");
  const cv::Mat mask = io::readMask(dir / "mask.png");
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x)
      if (mask.at<uchar>(y, x)) {
        const float sx = mx.at<float>(y, x);
        REQUIRE(sx >= 3);
        REQUIRE(sx + 3 < 36);  // the whole 7x7 patch in the white part of the source mask
      }
}

TEST_CASE("retex inpaint --help shows an example", "[cli]") {
  const CommandResult r = retex("inpaint --help");
  CHECK(r.exit_code == 0);
  CHECK(r.out.find("Example:") != std::string::npos);
  CHECK(r.out.find("--mask") != std::string::npos);
  CHECK(r.out.find("--keep-intermediates") != std::string::npos);
}

TEST_CASE("retex inpaint rejects bad input with exit 2 and writes nothing", "[cli]") {
  const fs::path dir = freshTempDir("inpaint_bad");
  writeInputs(dir);
  const auto before = listDir(dir);
  auto run = [&](const std::string& args) { return retexIn(dir, "inpaint " + args + " -o out.png --keep-intermediates k"); };
  requireBadInput(run("--image image.png --mask small_mask.png"), "small_mask.png", "differs from the image");
  requireBadInput(run("--image image.png --mask empty_mask.png"), "empty_mask.png", "empty");
  requireBadInput(run("--image broken.png --mask mask.png"), "broken.png", "");
  requireBadInput(run("--image missing.png --mask mask.png"), "missing.png", "");
  requireBadInput(run("--image image.png --mask broken.png"), "broken.png", "");
  requireBadInput(run("--image image.png --mask mask.png --source missing.png"), "missing.png", "");
  requireBadInput(run("--image image.png --mask mask.png --patch 4"), "--patch", "odd");
  requireBadInput(run("--image image.png --mask mask.png --source-mask small_mask.png"), "small_mask.png", "differs");
  requireBadInput(run("--image image.png --mask mask.png --source-mask empty_mask.png"), "empty_mask.png", "");
  requireBadInput(run("--image image.png --mask mask.png --source-mask missing.png"), "missing.png", "");
  const CommandResult ext = retexIn(dir, "inpaint --image image.png --mask mask.png -o out.xyz");
  requireBadInput(ext, "-o", "extension");
  CHECK(listDir(dir) == before);
}

}  // namespace retex::test
