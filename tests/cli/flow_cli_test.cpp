// `retex flow` end to end: .flo and EXR outputs, the colour wheel, the backward check,
// and every bad input (exit 2, "error:", nothing written).
#include <opencv2/imgproc.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/flo.h"
#include "io/image.h"

namespace retex::test {

namespace {
// A smooth textured frame and the same shifted by (dx, dy) px (frame1(x + d) = frame0(x)).
void writePair(const fs::path& dir, cv::Size s, float dx, float dy) {
  cv::Mat a(s, CV_32FC1);
  cv::RNG rng(3);
  rng.fill(a, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::GaussianBlur(a, a, cv::Size(), 2.0, 2.0, cv::BORDER_REFLECT_101);
  cv::normalize(a, a, 0.05, 0.95, cv::NORM_MINMAX);
  cv::Mat b;
  cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::warpAffine(a, b, m, s, cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  io::writeImage(dir / "a.png", a);
  io::writeImage(dir / "b.png", b);
}
}  // namespace

TEST_CASE("retex flow writes .flo and EXR flow, the colour wheel and the backward check", "[cli][flow]") {
  const fs::path dir = freshTempDir("flow_cli");
  writePair(dir, {96, 64}, 2.0f, -1.0f);
  const CommandResult r =
      retexIn(dir, "flow --from a.png --to b.png -o f.flo --viz viz.png --backward-check occ.png --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = parseJson(r.out);
  CHECK(j["method"] == "retex");
  CHECK(j["width"] == 96);
  const cv::Mat f = io::readFlo(dir / "f.flo");
  REQUIRE(f.size() == cv::Size(96, 64));
  const cv::Scalar mean = cv::mean(f(cv::Rect(16, 16, 64, 32)));
  CHECK(mean[0] == Approx(2.0).margin(0.15));
  CHECK(mean[1] == Approx(-1.0).margin(0.15));
  const cv::Mat viz = io::readImage(dir / "viz.png");
  CHECK(viz.size() == f.size());
  CHECK(viz.channels() == 3);
  const cv::Mat occ = io::readImage(dir / "occ.png");
  CHECK(occ.size() == f.size());
  CHECK(cv::mean(occ(cv::Rect(16, 16, 64, 32)))[0] > 0.8);  // a pure shift is consistent inside
  CHECK(hiddenFiles(dir).empty());

  const CommandResult e = retexIn(dir, "flow --from a.png --to b.png -o f.exr --method dis --quiet");
  INFO(e.err);
  REQUIRE(e.exit_code == 0);
  const io::ExrImage x = io::readExr(dir / "f.exr");
  CHECK(x.channelIndex("u") >= 0);
  CHECK(x.channelIndex("v") >= 0);
  const cv::Mat g = io::readFlowExr(dir / "f.exr");
  CHECK(cv::mean(g(cv::Rect(16, 16, 64, 32)))[0] == Approx(2.0).margin(0.3));

  const CommandResult h = retex("flow --help");
  CHECK(h.exit_code == 0);
  CHECK(h.out.find("Example:") != std::string::npos);
}

TEST_CASE("retex flow: bad inputs exit 2 with error: and write nothing", "[cli][flow]") {
  const fs::path dir = freshTempDir("flow_cli_bad");
  writePair(dir, {40, 30}, 1.0f, 0.0f);
  cv::Mat big(31, 40, CV_8UC1, cv::Scalar(100));
  io::writeImage(dir / "big.png", big);
  writeBytes(dir / "junk.png", "not a png at all");
  const auto before = listDir(dir);
  requireBadInput(retexIn(dir, "flow --from a.png --to big.png -o f.flo --viz v.png"), "big.png", "differs in size");
  requireBadInput(retexIn(dir, "flow --from a.png --to missing.png -o f.flo"), "missing.png", "does not exist");
  requireBadInput(retexIn(dir, "flow --from junk.png --to b.png -o f.flo"), "junk.png", "");
  requireBadInput(retexIn(dir, "flow --from a.png --to b.png -o f.txt"), "-o", "extension");
  requireBadInput(retexIn(dir, "flow --from a.png --to b.png -o f.flo --viz v.jpg"), "--viz", ".png");
  requireBadInput(retexIn(dir, "flow --from a.png --to b.png -o f.flo --backward-check c.exr"), "--backward-check",
                  ".png");
  requireBadInput(retexIn(dir, "flow --from a.png --to b.png -o f.flo --method farneback"), "--method", "unknown");
  requireBadInput(retexIn(dir, "flow --from a.png --to b.png -o a.png.flo --viz a.png"), "--viz", "");
  CHECK(listDir(dir) == before);
}

}  // namespace retex::test
