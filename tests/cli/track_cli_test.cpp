// `retex track` end to end: a folder of frames of a texture moving by a known shift, the
// tracks it writes (positions, confidence, lost points), --viz, --json, and every bad input
// (exit 2, "error:", nothing written).
#include <fstream>

#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_support.h"
#include "io/image.h"
#include "io/points_json.h"

namespace retex::test {

namespace {

// `frames` frames of a smooth random texture, frame t shifted by t * (dx, dy) px
// (frame_t(x + t d) = frame_0(x)), as frame_000.png ... in `dir`.
void writeFrames(const fs::path& dir, int frames, cv::Size s, float dx, float dy) {
  fs::create_directories(dir);
  cv::Mat big(s.height + 80, s.width + 80, CV_32FC1);
  cv::RNG rng(5);
  rng.fill(big, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::GaussianBlur(big, big, cv::Size(), 1.5, 1.5, cv::BORDER_REFLECT_101);
  cv::normalize(big, big, 0.05, 0.95, cv::NORM_MINMAX);
  for (int t = 0; t < frames; ++t) {
    cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, t * dx - 40, 0, 1, t * dy - 40);
    cv::Mat f;
    cv::warpAffine(big, f, m, s, cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
    io::writeImage(dir / fmt::format("frame_{:03d}.png", t), f);
  }
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

}  // namespace

TEST_CASE("retex track follows points through a frame folder forward and backward from a key frame", "[cli][track]") {
  const fs::path dir = freshTempDir("track_cli");
  writeFrames(dir / "frames", 8, {96, 72}, 1.5f, -0.5f);
  writeText(dir / "points.json", R"({"points": [{"id": 4, "x": 40, "y": 30}, {"id": 9, "x": 60.5, "y": 40}, {"x": 30, "y": 50}]})");
  const CommandResult r = retexIn(dir, "track --video frames --points points.json --from-frame 3 -o tracks.json "
                                       "--viz viz --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = parseJson(r.out);
  CHECK(j["frames"] == 8);
  CHECK(j["key_frame"] == 3);
  CHECK(j["points"] == 3);
  CHECK(j["method"] == "retex");
  CHECK(j["valid_last_frame"] == 3);
  CHECK(j["valid_first_frame"] == 3);
  CHECK(j["mean_confidence"].get<double>() > 0.5);
  const io::Tracks t = io::parseTracks(readBytes(dir / "tracks.json"), "tracks.json");
  REQUIRE(t.frames == 8);
  CHECK(t.key_frame == 3);
  REQUIRE(t.ids.size() == 3);
  CHECK(t.ids[0] == 4);
  CHECK(t.ids[1] == 9);
  CHECK(t.ids[2] == 2);  // no id: its index
  const cv::Point2f start[3] = {{40, 30}, {60.5f, 40}, {30, 50}};
  for (int f = 0; f < 8; ++f)
    for (int p = 0; p < 3; ++p) {
      CAPTURE(f, p);
      const io::TrackSample& s = t.samples[size_t(f)][size_t(p)];
      REQUIRE(s.valid);
      CHECK(s.pos.x == Approx(start[p].x + 1.5f * (f - 3)).margin(0.2));
      CHECK(s.pos.y == Approx(start[p].y - 0.5f * (f - 3)).margin(0.2));
    }
  // --viz: one PNG per frame; DIS as the flow gives the same tracks to within a fraction of a pixel.
  int viz_frames = 0;
  for (const auto& e : fs::directory_iterator(dir / "viz")) viz_frames += e.path().extension() == ".png";
  CHECK(viz_frames == 8);
  const CommandResult d = retexIn(dir, "track --video frames --points points.json --from-frame 3 -o dis.json "
                                       "--method dis --quiet");
  INFO(d.err);
  REQUIRE(d.exit_code == 0);
  const io::Tracks td = io::parseTracks(readBytes(dir / "dis.json"), "dis.json");
  CHECK(std::abs(td.samples[7][0].pos.x - t.samples[7][0].pos.x) < 0.2);
  CHECK(hiddenFiles(dir).empty());

  const CommandResult h = retex("track --help");
  CHECK(h.exit_code == 0);
  for (const char* s : {"--video", "--points", "--from-frame", "--viz", "--method", "Example:"})
    CHECK(h.out.find(s) != std::string::npos);
}

TEST_CASE("retex track: bad input exits 2 naming the flag and writes nothing", "[cli][track]") {
  const fs::path dir = freshTempDir("track_cli_bad");
  writeFrames(dir / "frames", 4, {64, 48}, 1.0f, 0.0f);
  writeText(dir / "points.json", R"({"points": [[20, 20], [30, 25]]})");
  writeText(dir / "outside.json", R"({"points": [[20, 20], [64, 10]]})");
  writeText(dir / "empty_points.json", R"({"points": []})");
  writeText(dir / "broken.json", "{\"points\": [[1, 2], ");
  writeText(dir / "clip.mp4", "this is not a video");
  fs::create_directories(dir / "mixed");
  for (int t = 0; t < 3; ++t) fs::copy_file(dir / "frames" / fmt::format("frame_{:03d}.png", t), dir / "mixed" / fmt::format("f_{}.png", t));
  io::writeImage(dir / "mixed" / "f_3.png", cv::Mat(40, 50, CV_32FC1, cv::Scalar(0.5)));
  const auto before = listDir(dir);
  struct Case {
    std::string args, subject, needle;
  };
  const std::vector<Case> cases = {
      {"--video missing.mp4 --points points.json -o t.json", "--video", "missing.mp4"},
      {"--video clip.mp4 --points points.json -o t.json", "--video", "clip.mp4"},
      {"--video frames --points points.json --from-frame 4 -o t.json", "--from-frame", "out of range"},
      {"--video frames --points outside.json -o t.json", "--points", "outside"},
      {"--video frames --points empty_points.json -o t.json", "--points", "is empty"},
      {"--video frames --points broken.json -o t.json", "--points", "broken.json"},
      {"--video frames --points missing.json -o t.json", "--points", "missing.json"},
      {"--video frames --points points.json -o t.txt", "-o", ".json"},
      {"--video frames --points points.json --method pyrlk -o t.json", "--method", "retex or dis"},
      {"--video frames --points points.json --min-confidence 1.5 -o t.json", "--min-confidence", "[0, 1)"},
      {"--video mixed --points points.json -o t.json", "--video", "50x40"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const auto r = retexIn(dir, "track --quiet --viz viz_out " + c.args);
    requireBadInput(r, c.subject, c.needle);
    CHECK(listDir(dir) == before);
  }
}

}  // namespace retex::test
