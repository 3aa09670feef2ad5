// `retex retexture video` end to end: a frame folder of a moving textured sheet, two key frames
// with masks, the output video (frame folder), per-frame UV EXRs, the morph, the reused track,
// --json keys, and every bad input (exit 2, "error:", nothing written).
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/image.h"

namespace retex::test {

namespace {

// `frames` frames of a 128x96 clip: a blobby random sheet over a dark background, shifted by
// (t, t/2) px; the masks of frames 0 and frames-1 (the sheet, eroded 2 px).
void writeClip(const fs::path& dir, int frames) {
  fs::create_directories(dir / "frames");
  cv::RNG rng(3);
  cv::Mat sheet(56, 72, CV_32FC3), bg(96, 128, CV_32FC3);
  rng.fill(sheet, cv::RNG::UNIFORM, cv::Scalar::all(0.3), cv::Scalar::all(0.9));
  rng.fill(bg, cv::RNG::UNIFORM, cv::Scalar::all(0.0), cv::Scalar::all(0.25));
  cv::GaussianBlur(sheet, sheet, cv::Size(), 1.5);
  cv::GaussianBlur(bg, bg, cv::Size(), 1.5);
  for (int k = 0; k < 30; ++k)
    cv::circle(sheet, cv::Point(rng.uniform(0, 72), rng.uniform(0, 56)), rng.uniform(2, 4),
               cv::Scalar(rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)), cv::FILLED);
  for (int t = 0; t < frames; ++t) {
    const int x = 24 + t, y = 18 + t / 2;
    cv::Mat f = bg.clone();
    sheet.copyTo(f(cv::Rect(x, y, 72, 56)));
    io::writeImage(dir / "frames" / fmt::format("f_{:03d}.png", t), f);
    if (t == 0 || t == frames - 1) {
      cv::Mat m(96, 128, CV_8UC1, cv::Scalar(0));
      m(cv::Rect(x + 2, y + 2, 68, 52)).setTo(255);
      io::writeImage(dir / fmt::format("mask{}.png", t), m);
    }
  }
  cv::Mat tex(64, 64, CV_32FC3);
  rng.fill(tex, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(1));
  io::writeImage(dir / "texture.png", tex);
}

int pngCount(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().extension() == ".png";
  return n;
}

}  // namespace

TEST_CASE("retex retexture video retextures a clip from two key frames and reuses its track", "[cli][retexture][video]") {
  const fs::path dir = freshTempDir("retexture_video_cli");
  writeClip(dir, 8);
  const std::string base = "retexture video --video frames --key-frames 0,7 --mask-key 0:mask0.png --mask-key 7:mask7.png "
                           "--texture texture.png ";
  const CommandResult r = retexIn(dir, base + "--mesh-spacing 10 -o out --save-uv uv --morph 2:5 --keep-intermediates work --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = parseJson(r.out);
  CHECK(j["frames"] == 8);
  CHECK(j["key_frames"] == nlohmann::json::array({0, 7}));
  CHECK(j["track_reused"] == false);
  CHECK(j["flipped_frames"] == 0);
  CHECK(j["mean_coverage"].get<double>() > 0.25);
  CHECK(j["timings_ms"].contains("track"));
  CHECK(j["timings_ms"].contains("render"));
  CHECK(pngCount(dir / "out") == 8);
  CHECK(fs::exists(dir / "uv" / "uv_000007.exr"));
  CHECK(fs::exists(dir / "work" / "video_track.json"));
  CHECK(fs::exists(dir / "work" / "summary.json"));
  // Morph: frames before 2 are the input, frames from 5 on retextured.
  const cv::Mat in0 = io::readImage(dir / "frames" / "f_000.png"), out0 = io::readImage(dir / "out" / "frame_000000.png");
  CHECK(cv::norm(in0, out0, cv::NORM_INF) < 2.0 / 255);
  const cv::Mat in6 = io::readImage(dir / "frames" / "f_006.png"), out6 = io::readImage(dir / "out" / "frame_000006.png");
  CHECK(cv::norm(in6, out6, cv::NORM_L1) / double(in6.total()) > 0.01);
  // The field of frame 7 is finite on the sheet and NaN on the background.
  const io::ExrImage uv = io::readExr(dir / "uv" / "uv_000007.exr");
  CHECK(std::isfinite(uv.channel("u").at<float>(18 + 3 + 28, 24 + 7 + 36)));
  CHECK(std::isnan(uv.channel("u").at<float>(3, 3)));
  // A rerun with the same inputs reuses the track and writes the same frames.
  const CommandResult again = retexIn(dir, base + "--mesh-spacing 10 -o out2 --morph 2:5 --keep-intermediates work --json --quiet");
  INFO(again.err);
  REQUIRE(again.exit_code == 0);
  CHECK(parseJson(again.out)["track_reused"] == true);
  CHECK(cv::norm(io::readImage(dir / "out2" / "frame_000006.png"), out6, cv::NORM_INF) == 0);
  // A plane: --quad-key on the first key frame (the ROI is the quad).
  const CommandResult plane = retexIn(dir, "retexture video --video frames --key-frames 0 --quad-key 0:26,20,94,20,94,72,26,72 "
                                           "--texture texture.png -o plane --json --quiet");
  INFO(plane.err);
  REQUIRE(plane.exit_code == 0);
  CHECK(parseJson(plane.out)["plane"] == true);
  CHECK(pngCount(dir / "plane") == 8);
  // Other options: tracked again.
  const CommandResult other = retexIn(dir, base + "--mesh-spacing 14 -o out3 --keep-intermediates work --json --quiet");
  REQUIRE(other.exit_code == 0);
  CHECK(parseJson(other.out)["track_reused"] == false);
}

TEST_CASE("retex retexture video --visibility runs visibility shifting and reports it", "[cli][retexture][video]") {
  const fs::path dir = freshTempDir("retexture_video_visibility_cli");
  writeClip(dir, 8);
  const std::string base = "retexture video --video frames --key-frames 0 --mask-key 0:mask0.png --texture texture.png "
                           "--mesh-spacing 10 --json --quiet ";
  const CommandResult on = retexIn(dir, base + "--visibility -o on --keep-intermediates work");
  INFO(on.err);
  REQUIRE(on.exit_code == 0);
  const auto j = parseJson(on.out);
  CHECK(j["visibility"]["enabled"] == true);
  CHECK(j["visibility"]["deleted"].get<int>() >= 0);
  CHECK(j["flipped_frames"] == 0);
  CHECK(pngCount(dir / "on") == 8);
  // Without the flag: off, and the saved track (made with it) is not reused.
  const CommandResult off = retexIn(dir, base + "-o off --keep-intermediates work");
  REQUIRE(off.exit_code == 0);
  CHECK(parseJson(off.out)["visibility"]["enabled"] == false);
  CHECK(parseJson(off.out)["track_reused"] == false);
}

TEST_CASE("retex batch runs retexture video jobs and redoes one when a key frame's mask changes", "[cli][retexture][video]") {
  const fs::path dir = freshTempDir("retexture_video_batch");
  writeClip(dir, 4);
  writeBytes(dir / "m.json", R"({"retex_batch": 1, "jobs": [{"name": "clip", "command": "retexture video",
    "options": {"--video": "frames", "--key-frames": "0", "--mask-key": "0:mask0.png", "--texture": "texture.png"}}]})");
  const CommandResult a = retexIn(dir, "batch m.json -o runs --json --quiet");
  INFO(a.err);
  REQUIRE(a.exit_code == 0);
  CHECK(parseJson(a.out)["done"] == 1);
  CHECK(pngCount(dir / "runs" / "jobs" / "clip" / "frames") == 4);
  const CommandResult b = retexIn(dir, "batch m.json -o runs --json --quiet");
  REQUIRE(b.exit_code == 0);
  CHECK(parseJson(b.out)["skipped"] == 1);
  // The mask is an input (K:file): another mask's bytes redo the job.
  cv::Mat m = io::readImage(dir / "mask0.png");
  m(cv::Rect(0, 0, 30, 30)).setTo(0);
  io::writeImage(dir / "mask0.png", m);
  const CommandResult c = retexIn(dir, "batch m.json -o runs --json --quiet");
  REQUIRE(c.exit_code == 0);
  CHECK(parseJson(c.out)["skipped"] == 0);
  CHECK(parseJson(c.out)["done"] == 1);
  // A key-frame mask that does not exist is refused before anything runs.
  writeBytes(dir / "bad.json", R"({"retex_batch": 1, "jobs": [{"name": "clip", "command": "retexture video",
    "options": {"--video": "frames", "--key-frames": "0", "--mask-key": "0:absent.png", "--texture": "texture.png"}}]})");
  const CommandResult d = retexIn(dir, "batch bad.json -o runs2 --quiet");
  CHECK(d.exit_code == 2);
  CHECK(d.err.find("no such file 'absent.png'") != std::string::npos);
}

TEST_CASE("retex retexture video refuses bad input before writing anything", "[cli][retexture][video]") {
  const fs::path dir = freshTempDir("retexture_video_bad");
  writeClip(dir, 4);
  cv::Mat small(10, 10, CV_8UC1, cv::Scalar(255));
  io::writeImage(dir / "small.png", small);
  writeBytes(dir / "broken.mp4", "not a video at all");
  const std::string tail = " --texture texture.png -o out.mp4 --save-uv uv --keep-intermediates work --quiet";
  struct Case {
    std::string args, subject, needle;
  };
  const std::vector<Case> cases{
      {"--video missing.mp4 --key-frames 0 --mask-key 0:mask0.png", "--video", ""},
      {"--video broken.mp4 --key-frames 0 --mask-key 0:mask0.png", "--video", ""},
      {"--video frames --key-frames 0 --mask-key 0:small.png", "--mask-key", "but the image is 128x96"},
      {"--video frames --key-frames 0,9 --mask-key 0:mask0.png", "--key-frames", "out of range"},
      {"--video frames --key-frames 3,1 --mask-key 3:mask3.png", "--key-frames", "ascending"},
      {"--video frames --key-frames '' --mask-key 0:mask0.png", "--key-frames", ""},
      {"--video frames --key-frames 0,3 --mask-key 3:mask3.png", "--mask-key", "needs a ROI"},
      {"--video frames --key-frames 0 --mask-key 2:mask0.png", "--mask-key", "not one of the key frames"},
      {"--video frames --key-frames 0 --mask-key 0mask0.png", "--mask-key", "expected K:"},
      {"--video frames --key-frames 0,3 --auto-keys --mask-key 0:mask0.png", "--auto-keys", "one key frame"},
      {"--video frames --key-frames 0 --mask-key 0:mask0.png --max-interval 5", "--max-interval", ""},
      {"--video frames --key-frames 0 --mask-key 0:mask0.png --morph 5:2", "--morph", ""},
      {"--video frames --key-frames 0 --rect-key 0:1,2,3", "--rect-key", ""},
      {"--video frames --key-frames 0,3 --mask-key 0:mask0.png --quad-key 3:1,1,9,1,9,9,1,9", "--quad-key", "first key frame"},
      {"--video frames --key-frames 0 --quad-key 0:1,1,9,1", "--quad-key", ""},
      {"--video frames --key-frames 0 --mask-key 0:mask0.png --corrections missing.json", "--corrections", ""},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const CommandResult r = retexIn(dir, "retexture video " + c.args + tail);
    requireBadInput(r, c.subject, c.needle);
    CHECK_FALSE(fs::exists(dir / "out.mp4"));
    CHECK_FALSE(fs::exists(dir / "uv"));
    CHECK_FALSE(fs::exists(dir / "work"));
    CHECK(hiddenFiles(dir).empty());
  }
}

}  // namespace retex::test
