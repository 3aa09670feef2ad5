// End-to-end tests of `retex synth` (--method quilt and optimize; --method pixel has its
// own file): outputs, summaries, intermediates, determinism, and every bad-input case
// (exit 2, one `error:` line naming the flag, nothing written).
#include <string>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/image.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A small structured exemplar written to `dir`.
fs::path writeExemplar(const fs::path& dir, cv::Size size, const std::string& name = "ex.png") {
  cv::Mat img = randomImage(size, 3, 7);
  cv::Mat smooth;
  cv::blur(img, smooth, {3, 3});
  const fs::path p = dir / name;
  io::writeImage(p, smooth);
  return p;
}

// A two-region label image (left / right halves, or top / bottom), RGB.
fs::path writeLabels(const fs::path& dir, cv::Size size, bool vertical_split, const std::string& name) {
  cv::Mat g(size, CV_32FC3, cv::Scalar(0, 0, 0));
  if (vertical_split)
    g(cv::Rect(size.width / 2, 0, size.width - size.width / 2, size.height)).setTo(cv::Scalar(1, 1, 1));
  else
    g(cv::Rect(0, size.height / 2, size.width, size.height - size.height / 2)).setTo(cv::Scalar(1, 1, 1));
  const fs::path p = dir / name;
  io::writeImage(p, g);
  return p;
}

}  // namespace

TEST_CASE("retex synth quilts an exemplar with a JSON summary and intermediates", "[cli][synth]") {
  const fs::path dir = freshTempDir("cli_synth_quilt");
  const fs::path ex = writeExemplar(dir, {64, 48});
  const fs::path out = dir / "out.png", keep = dir / "keep";
  const CommandResult r = retex(fmt::format("synth --exemplar {} --size 150x100 --method quilt --block 24 --seed 3 "
                                            "--metrics --json --keep-intermediates {} -o {}",
                                            quote(ex), quote(keep), quote(out)));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = parseJson(r.out);
  CHECK(j["method"] == "quilt");
  CHECK(j["block"] == 24);
  CHECK(j["overlap"] == 4);  // block / 6
  CHECK(j["metrics"]["bds"].get<double>() > 0);
  CHECK(j["metrics"]["tiling_share"].get<double>() < 0.3);
  const cv::Mat img = io::readImage(out);
  CHECK(img.cols == 150);
  CHECK(img.rows == 100);
  const io::ExrImage src = io::readExr(keep / "source.exr");
  CHECK(src.channels == std::vector<std::string>{"x", "y"});
  CHECK(hiddenFiles(dir).empty());
  // Same seed, same output; another seed, another one.
  const fs::path again = dir / "again.png", other = dir / "other.png";
  REQUIRE(retex(fmt::format("synth --exemplar {} --size 150x100 --block 24 --seed 3 --quiet -o {}", quote(ex),
                            quote(again)))
              .exit_code == 0);
  REQUIRE(retex(fmt::format("synth --exemplar {} --size 150x100 --block 24 --seed 4 --quiet -o {}", quote(ex),
                            quote(other)))
              .exit_code == 0);
  CHECK(cv::norm(io::readImage(again), img, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(io::readImage(other), img, cv::NORM_INF) > 0.0);
  // On a terminal (util-linux `script` gives one) the blocks show as a progress line.
  if (runCommand("command -v script").exit_code != 0) {
    WARN("SKIPPED the progress check: util-linux `script` not installed");
    return;
  }
  const CommandResult tty = runCommand("script -qec " +
                                       quote(fmt::format("{} synth --exemplar {} --size 150x100 --block 24 -o {}",
                                                         quote(retexBinary()), quote(ex), quote(dir / "tty.png"))) +
                                       " /dev/null");
  REQUIRE(tty.exit_code == 0);
  CHECK(tty.out.find("\rquilt [") != std::string::npos);
  CHECK(r.err.find('\r') == std::string::npos);  // stderr a file: none
  const CommandResult tty_opt = runCommand(
      "script -qec " +
      quote(fmt::format("{} synth --exemplar {} --size 150x100 --method optimize -o {}", quote(retexBinary()),
                        quote(ex), quote(dir / "tty_opt.png"))) +
      " /dev/null");
  REQUIRE(tty_opt.exit_code == 0);
  CHECK(tty_opt.out.find("\roptimize [") != std::string::npos);
}

TEST_CASE("retex synth optimizes, unguided and region-guided", "[cli][synth]") {
  const fs::path dir = freshTempDir("cli_synth_optimize");
  const fs::path ex = writeExemplar(dir, {48, 48});
  const fs::path out = dir / "opt.png", keep = dir / "keep";
  CommandResult r = retex(fmt::format("synth --exemplar {} --size 64x56 --method optimize --patch 5 --json "
                                      "--keep-intermediates {} -o {}",
                                      quote(ex), quote(keep), quote(out)));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(parseJson(r.out)["method"] == "optimize");
  CHECK(io::readImage(out).size() == cv::Size(64, 56));
  CHECK(fs::exists(keep / "nnf.exr"));
  CHECK(fs::exists(keep / "scale_0.png"));
  const fs::path sg = writeLabels(dir, {48, 48}, true, "sg.png"), tg = writeLabels(dir, {64, 56}, false, "tg.png");
  const fs::path guided = dir / "guided.png";
  r = retex(fmt::format("synth --exemplar {} --size 64x56 --method optimize --source-guide {} --target-guide {} "
                        "--quiet -o {}",
                        quote(ex), quote(sg), quote(tg), quote(guided)));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(io::readImage(guided).size() == cv::Size(64, 56));
}

TEST_CASE("retex synth rejects bad input and writes nothing", "[cli][synth]") {
  const fs::path dir = freshTempDir("cli_synth_bad");
  const fs::path ex = writeExemplar(dir, {40, 30}), tiny = writeExemplar(dir, {4, 4}, "tiny.png");
  const fs::path sg = writeLabels(dir, {40, 30}, true, "sg.png"), tg = writeLabels(dir, {20, 20}, true, "tg.png");
  const fs::path junk = dir / "junk.png";
  writeBytes(junk, "not a png");
  const std::set<std::string> before = listDir(dir);
  const std::string o = "-o " + quote(dir / "out.png");
  const std::string e = "--exemplar " + quote(ex);
  requireBadInput(retex(fmt::format("synth --exemplar {} --size 64x64 {}", quote(dir / "missing.png"), o)),
                  "--exemplar", "no such file");
  requireBadInput(retex(fmt::format("synth --exemplar {} --size 64x64 {}", quote(junk), o)), "--exemplar", "read");
  requireBadInput(retex(fmt::format("synth {} --size 0x64 {}", e, o)), "--size", "between");
  requireBadInput(retex(fmt::format("synth {} --size 99999x64 {}", e, o)), "--size", "between");
  requireBadInput(retex(fmt::format("synth {} --size 64 {}", e, o)), "--size", "WxH");
  requireBadInput(retex(fmt::format("synth {} --size 64x64 --method magic {}", e, o)), "--method", "quilt");
  requireBadInput(retex(fmt::format("synth {} --size 64x64 --block 64 {}", e, o)), "--block", "does not fit");
  requireBadInput(retex(fmt::format("synth {} --size 64x64 --block 16 --overlap 16 {}", e, o)), "--overlap",
                  "overlap");
  requireBadInput(retex(fmt::format("synth --exemplar {} --size 64x64 --method optimize --patch 7 {}", quote(tiny), o)),
                  "--exemplar", "smaller than");
  requireBadInput(retex(fmt::format("synth {} --size 64x64 --method optimize --patch 4 {}", e, o)), "--patch", "odd");
  requireBadInput(retex(fmt::format("synth {} --size 64x64 --method optimize --source-guide {} --target-guide {} {}", e,
                                    quote(sg), quote(tg), o)),
                  "--target-guide", "same size");
  requireBadInput(retex(fmt::format("synth {} --size 20x20 --method optimize --source-guide {} --target-guide {} {}", e,
                                    quote(tg), quote(tg), o)),
                  "--source-guide", "same size");
  requireBadInput(retex(fmt::format("synth {} --size 40x30 --method optimize --source-guide {} {}", e, quote(sg), o)),
                  "--target-guide", "both");
  requireBadInput(retex(fmt::format("synth {} --size 40x30 --method quilt --source-guide {} --target-guide {} {}", e,
                                    quote(sg), quote(sg), o)),
                  "--source-guide", "optimize");
  requireBadInput(retex(fmt::format("synth {} --size 40x30 --method optimize --source-guide {} --target-guide {} "
                                    "--guide-weight -1 {}",
                                    e, quote(sg), quote(sg), o)),
                  "--guide-weight", ">= 0");
  requireBadInput(retex(fmt::format("synth {} --size 64x64 -o {}", e, quote(dir / "out.txt"))), "-o", "image");
  CHECK(listDir(dir) == before);
}

TEST_CASE("retex synth --help shows an example", "[cli][synth]") {
  const CommandResult r = retex("synth --help");
  CHECK(r.exit_code == 0);
  CHECK(r.out.find("Example") != std::string::npos);
  CHECK(r.out.find("--method") != std::string::npos);
}

}  // namespace retex::test
