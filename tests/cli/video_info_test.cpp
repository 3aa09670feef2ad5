// `retex info` on videos and frame folders, end to end: the listing, --json, bad input
// (exit 2 naming the file) and the FFmpeg module missing (exit 1; frame folders still work).
#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "cli_support.h"
#include "io/image.h"
#include "io/video.h"

using namespace retex::test;
namespace io = retex::io;

namespace {

fs::path writeClip(const fs::path& dir) {
  const fs::path clip = dir / "clip.mp4";
  auto sink = io::openFrameSink(clip, {64, 48}, io::VideoWriteOptions{});
  for (int t = 0; t < 6; ++t) sink->write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(20 * t, 100, 200 - 20 * t)));
  sink->close();
  return clip;
}

}  // namespace

TEST_CASE("retex info: a video and a frame folder, listing and --json", "[cli][video]") {
  const fs::path dir = freshTempDir("cli-video-info");
  writeClip(dir);
  fs::create_directories(dir / "frames");
  for (int i = 0; i < 3; ++i)
    io::writeImage(dir / "frames" / fmt::format("f{}.png", i), cv::Mat(10, 14, CV_8UC1, cv::Scalar(i)));
  const CommandResult text = retexIn(dir, "info clip.mp4 frames");
  INFO(text.err);
  REQUIRE(text.exit_code == 0);
  CHECK(text.out.find("clip.mp4: video") != std::string::npos);
  CHECK(text.out.find("64 x 48, 6 frames at 25 fps") != std::string::npos);
  CHECK(text.out.find("h264 yuv420p (mp4)") != std::string::npos);
  CHECK(text.out.find("14 x 10, 3 frames at 25 fps") != std::string::npos);
  const CommandResult js = retexIn(dir, "info clip.mp4 frames --json");
  REQUIRE(js.exit_code == 0);
  const auto j = parseJson(js.out);
  REQUIRE(j["files"].size() == 2);
  const auto& v = j["files"][0];
  CHECK(v["kind"] == "video");
  CHECK(v["width"] == 64);
  CHECK(v["height"] == 48);
  CHECK(v["frame_count"] == 6);
  CHECK(v["fps"].get<double>() == Approx(25));
  CHECK(v["codec"] == "h264");
  CHECK(v["pix_fmt"] == "yuv420p");
  CHECK(v["format"] == "mp4");
  CHECK(j["files"][1]["format"] == "frames");
  CHECK(j["files"][1]["codec"] == "png");
}

TEST_CASE("retex info: a broken video is exit 2 naming it, a missing module exit 1", "[cli][video]") {
  const fs::path dir = freshTempDir("cli-video-bad");
  const fs::path clip = writeClip(dir);
  const std::string bytes = readBytes(clip);
  writeBytes(dir / "half.mp4", bytes.substr(0, bytes.size() / 2));
  const CommandResult half = retexIn(dir, "info half.mp4");
  CHECK(half.exit_code == 2);
  CHECK(startsWith(half.err, "error: "));
  CHECK(half.err.find("half.mp4") != std::string::npos);
  writeBytes(dir / "notes.mp4", "just text\n");
  const CommandResult text = retexIn(dir, "info notes.mp4");
  CHECK(text.exit_code == 2);
  CHECK(text.err.find("notes.mp4") != std::string::npos);

  // Without the module: video files fail at run time (exit 1) saying so; folders still work.
  const std::string no_module =
      fmt::format("cd {} && RETEX_VIDEO_MODULE=/nonexistent/retex_video_ffmpeg.so {}", quote(dir), quote(retexBinary()));
  const CommandResult missing = runCommand(no_module + " info clip.mp4");
  INFO(missing.err);
  CHECK(missing.exit_code == 1);
  CHECK(startsWith(missing.err, "error: "));
  CHECK(missing.err.find("retex_video_ffmpeg.so") != std::string::npos);
  CHECK(missing.err.find("RETEX_VIDEO_MODULE") != std::string::npos);
  fs::create_directories(dir / "frames");
  io::writeImage(dir / "frames" / "f1.png", cv::Mat(8, 8, CV_8UC1, cv::Scalar(3)));
  const CommandResult folder = runCommand(no_module + " info frames");
  INFO(folder.err);
  CHECK(folder.exit_code == 0);
}
