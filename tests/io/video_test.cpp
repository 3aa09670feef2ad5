// lib/io/video.h: video files through the FFmpeg module, frame folders, MP4 and frame-folder
// writing, and every kind of bad input (fixtures are made here: a short MP4 written by the
// sink, then cut, overwritten or renamed).
#include <cmath>
#include <cstdint>
#include <random>
#include <set>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/image.h"
#include "io/video.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using retex::Error;
using retex::InvalidArgument;
using retex::InvalidInput;
using namespace retex::io;

namespace {

std::uint64_t frameHash(const cv::Mat& m) {
  std::uint64_t h = 1469598103934665603ull;
  for (int y = 0; y < m.rows; ++y) {
    const std::uint8_t* p = m.ptr<std::uint8_t>(y);
    for (size_t i = 0; i < size_t(m.cols) * m.elemSize(); ++i) h = (h ^ p[i]) * 1099511628211ull;
  }
  return h;
}

// Every frame's hash, in order (checking each frame's size and type on the way).
std::vector<std::uint64_t> readAllHashes(FrameSource& src) {
  std::vector<std::uint64_t> hashes;
  cv::Mat f;
  while (src.read(f)) {
    REQUIRE(f.type() == CV_8UC3);
    REQUIRE(f.cols == src.info().width);
    REQUIRE(f.rows == src.info().height);
    hashes.push_back(frameHash(f));
  }
  return hashes;
}

// Count, that consecutive frames are not all the same, determinism, and seeks.
// `seeks`: the frames to seek to (default: a spread forward and back); `twice`: decode it all
// a second time (determinism; the seeks compare with the first pass too).
void checkSource(const fs::path& path, int width, int height, int frames, double fps, const std::string& codec,
                 size_t min_distinct, std::vector<int> seeks = {}, bool twice = true) {
  CAPTURE(path.string());
  auto src = openFrameSource(path);
  const VideoInfo& info = src->info();
  CHECK(info.width == width);
  CHECK(info.height == height);
  CHECK(info.frame_count == frames);
  CHECK(info.fps == Approx(fps).epsilon(1e-3));
  CHECK(info.codec == codec);
  const auto hashes = readAllHashes(*src);
  REQUIRE(int(hashes.size()) == frames);
  const std::set<std::uint64_t> distinct(hashes.begin(), hashes.end());
  CHECK(distinct.size() >= min_distinct);  // the frames differ
  // Decoding again gives the same frames.
  auto again = openFrameSource(path);
  if (twice) CHECK(readAllHashes(*again) == hashes);
  // Seeks, forward and back, land on the frame a sequential read gave.
  if (seeks.empty()) seeks = {frames / 2, frames - 1, 1, 0, (2 * frames) / 3, frames / 3, frames / 3 + 2};
  for (int target : seeks) {
    CAPTURE(target);
    again->seek(target);
    cv::Mat f;
    REQUIRE(again->read(f));
    CHECK(frameHash(f) == hashes[size_t(target)]);
  }
  again->seek(frames - 1);
  cv::Mat f;
  CHECK(again->read(f));
  CHECK_FALSE(again->read(f));
  CHECK_THROWS_AS(again->seek(frames), InvalidArgument);
  CHECK_THROWS_AS(again->seek(-1), InvalidArgument);
}

// A smooth moving scene (gradients, a soft disc, slow stripes): what H.264 encodes well.
cv::Mat syntheticFrame(cv::Size size, int t) {
  cv::Mat f(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const double cx = size.width * (0.3 + 0.02 * t), cy = size.height * 0.5;
      const double d = std::hypot(x - cx, y - cy) / (0.25 * size.height);
      const double disc = 1.0 / (1.0 + std::pow(d, 4));
      const double stripes = 0.5 + 0.5 * std::sin((x + 2.0 * t) * 0.08 + y * 0.03);
      f.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<std::uint8_t>(40 + 150 * stripes * (1 - disc)),
                                        cv::saturate_cast<std::uint8_t>(60 + 1.2 * x * 160 / size.width),
                                        cv::saturate_cast<std::uint8_t>(50 + 180 * disc + 0.3 * y));
    }
  return f;
}

std::vector<cv::Mat> writeSyntheticMp4(const fs::path& path, cv::Size size, int frames, double fps) {
  VideoWriteOptions o;
  o.fps = fps;
  auto sink = openFrameSink(path, size, o);
  std::vector<cv::Mat> written;
  for (int t = 0; t < frames; ++t) {
    written.push_back(syntheticFrame(size, t));
    sink->write(written.back());
  }
  sink->close();
  return written;
}

// Opening or reading the whole of `path` throws InvalidInput naming `named` (default: `path`).
void requireBadInput(const fs::path& path, const std::string& why, const fs::path& named = {}) {
  CAPTURE(path.string(), why);
  const std::string name = (named.empty() ? path : named).filename().string();
  try {
    auto src = openFrameSource(path);
    cv::Mat f;
    while (src->read(f)) {
    }
    FAIL("no error for " << why);
  } catch (const InvalidInput& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(name) != std::string::npos);
  }
}

std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

TEST_CASE("video: the shared MP4, AVI and frame folders - count size fps frames differ deterministic seek",
          "[io][video][data]") {
  RETEX_REQUIRE_DATA(data, "video");
  const fs::path v = data / "video";
  checkSource(v / "imageio_realshort.mp4", 320, 240, 36, 45000.0 / 1499.0, "h264", 30);
  // 444 frames at 15 fps of which 68 are coded: the others are AVI drop frames (empty
  // chunks), which repeat the frame before them, as a player shows them.
  checkSource(v / "opencv_tree.avi", 320, 240, 444, 15.0, "cinepak", 68);
  checkSource(v / "visp_mbt_cube", 640, 480, 60, 25.0, "png", 60);
  checkSource(v / "dlib_bobot_frames", 320, 240, 151, 25.0, "jpeg", 140);
  auto cube = openFrameSource(v / "visp_mbt_cube");
  CHECK(cube->info().format == "frames");
  CHECK(openFrameSource(v / "imageio_realshort.mp4")->info().format == "mp4");
  CHECK(openFrameSource(v / "opencv_tree.avi")->info().format == "avi");
}

TEST_CASE("video: the shared 1280x720 4-4-4 MP4 (280 frames) and its seeks", "[io][video][data]") {
  RETEX_REQUIRE_DATA(data, "video/imageio_cockatoo.mp4");
  // One key frame (the first): every seek decodes from it, or on from the current frame.
  checkSource(data / "video" / "imageio_cockatoo.mp4", 1280, 720, 280, 20.0, "h264", 200, {150, 279, 3}, false);
  CHECK(openFrameSource(data / "video" / "imageio_cockatoo.mp4")->info().pix_fmt == "yuv444p");
}

TEST_CASE("video: frame folders are ordered by the number in the name and equal the files", "[io][video]") {
  const fs::path dir = retex::test::freshTempDir("video-folder-order");
  // Numbers 2, 10, 9 (numeric, not name order), a grey PNG, a JPEG, an unrelated file.
  cv::Mat a = syntheticFrame({33, 21}, 0), b = syntheticFrame({33, 21}, 5);
  cv::Mat rgb;
  cv::cvtColor(a, rgb, cv::COLOR_BGR2RGB);
  writeImage(dir / "shot_10.png", rgb);
  cv::Mat grey(21, 33, CV_8UC1);
  cv::randu(grey, 0, 256);
  writeImage(dir / "shot_9.png", grey);
  cv::cvtColor(b, rgb, cv::COLOR_BGR2RGB);
  writeImage(dir / "shot_2.png", rgb);
  retex::test::writeBytes(dir / "notes.txt", "not a frame");
  auto src = openFrameSource(dir);
  REQUIRE(src->info().frame_count == 3);
  CHECK(src->info().width == 33);
  CHECK(src->info().height == 21);
  cv::Mat f;
  REQUIRE(src->read(f));
  CHECK(cv::norm(f, b, cv::NORM_INF) == 0);  // shot_2
  REQUIRE(src->read(f));
  cv::Mat grey3;
  cv::cvtColor(grey, grey3, cv::COLOR_GRAY2BGR);
  CHECK(cv::norm(f, grey3, cv::NORM_INF) == 0);  // shot_9, grey expanded
  REQUIRE(src->read(f));
  CHECK(cv::norm(f, a, cv::NORM_INF) == 0);  // shot_10
  CHECK_FALSE(src->read(f));
  VideoReadOptions o;
  o.folder_fps = 12.5;
  CHECK(openFrameSource(dir, o)->info().fps == 12.5);
  o.folder_fps = 0;
  CHECK_THROWS_AS(openFrameSource(dir, o), InvalidArgument);
}

TEST_CASE("video: MP4 written then read back - PSNR count fps codec pix_fmt faststart", "[io][video]") {
  const fs::path dir = retex::test::freshTempDir("video-mp4-roundtrip");
  const fs::path path = dir / "out.mp4";
  const cv::Size size(96, 64);
  const auto written = writeSyntheticMp4(path, size, 20, 24.0);
  CHECK(entries(dir) == std::vector<std::string>{"out.mp4"});  // no temporary left
  // faststart: the index (moov) precedes the media data (mdat).
  const std::string bytes = retex::test::readBytes(path);
  REQUIRE(bytes.find("moov") != std::string::npos);
  CHECK(bytes.find("moov") < bytes.find("mdat"));
  auto src = openFrameSource(path);
  const VideoInfo& info = src->info();
  CHECK(info.width == size.width);
  CHECK(info.height == size.height);
  CHECK(info.frame_count == 20);
  CHECK(info.fps == Approx(24.0).epsilon(1e-6));
  CHECK(info.codec == "h264");
  CHECK(info.pix_fmt == "yuv420p");
  CHECK(info.format == "mp4");
  cv::Mat f;
  int n = 0;
  double worst = 1e9;
  while (src->read(f)) {
    REQUIRE(n < 20);
    const double psnr = cv::PSNR(f, written[size_t(n)]);
    worst = std::min(worst, psnr);
    ++n;
  }
  CHECK(n == 20);
  INFO("worst PSNR " << worst << " dB");
  CHECK(worst > 35.0);
  // Saturated flat colours come back within 3 levels: the BT.709 limited-range matrix the
  // writer tags is the one the reader applies (BT.601 would be off by ~10-20 levels).
  {
    const fs::path flat = dir / "flat.mp4";
    const std::vector<cv::Vec3b> colours = {{30, 120, 200}, {200, 40, 60}, {20, 220, 40}, {250, 250, 250}, {5, 5, 5}};
    auto sink = openFrameSink(flat, {64, 32});
    for (const cv::Vec3b& c : colours) sink->write(cv::Mat(32, 64, CV_8UC3, cv::Scalar(c[0], c[1], c[2])));
    sink->close();
    auto back = openFrameSource(flat);
    cv::Mat f;
    for (const cv::Vec3b& c : colours) {
      REQUIRE(back->read(f));
      const cv::Scalar m = cv::mean(f);
      CAPTURE(c, m);
      for (int k = 0; k < 3; ++k) CHECK(std::abs(m[k] - c[k]) < 3.0);
    }
  }
  // Key frames every 2 s (here 20 frames) and B-frames: seeks go through the demuxer.
  const fs::path keyed = dir / "keyed.mp4";
  writeSyntheticMp4(keyed, {64, 48}, 70, 10.0);
  checkSource(keyed, 64, 48, 70, 10.0, "h264", 60, {45, 20, 19, 69, 0, 41, 63, 21, 40, 39});
  // An NTSC rate is kept as 30000/1001.
  const fs::path ntsc = dir / "ntsc.mp4";
  writeSyntheticMp4(ntsc, {32, 32}, 3, 30000.0 / 1001.0);
  CHECK(openFrameSource(ntsc)->info().fps == Approx(29.97).epsilon(1e-4));
}

TEST_CASE("video: frame folder round trip is exact and replaces a previous folder", "[io][video]") {
  const fs::path dir = retex::test::freshTempDir("video-folder-roundtrip");
  const fs::path out = dir / "frames";
  const cv::Size size(37, 23);  // odd: folders have no 4:2:0 constraint
  std::vector<cv::Mat> written;
  std::mt19937 rng(7);
  for (int round = 0; round < 2; ++round) {
    written.clear();
    auto sink = openFrameSink(out, size);
    for (int t = 0; t < 4 - round; ++t) {
      cv::Mat f(size, CV_8UC3);
      cv::randu(f, 0, 256);
      written.push_back(f);
      sink->write(f);
    }
    sink->close();
  }
  CHECK(entries(dir) == std::vector<std::string>{"frames"});
  CHECK(entries(out) == std::vector<std::string>{"frame_000000.png", "frame_000001.png", "frame_000002.png"});
  auto src = openFrameSource(out);
  REQUIRE(src->info().frame_count == 3);
  cv::Mat f;
  for (const cv::Mat& w : written) {
    REQUIRE(src->read(f));
    CHECK(cv::norm(f, w, cv::NORM_INF) == 0);
  }
  CHECK_FALSE(src->read(f));
}

TEST_CASE("video: corrupt truncated empty and non-video files are InvalidInput naming the file", "[io][video]") {
  const fs::path dir = retex::test::freshTempDir("video-bad-files");
  const fs::path good = dir / "good.mp4";
  writeSyntheticMp4(good, {64, 48}, 30, 25.0);
  const std::string bytes = retex::test::readBytes(good);
  REQUIRE(bytes.size() > 2000);

  retex::test::writeBytes(dir / "empty.mp4", "");
  requireBadInput(dir / "empty.mp4", "empty file");

  retex::test::writeBytes(dir / "half.mp4", bytes.substr(0, bytes.size() / 2));
  requireBadInput(dir / "half.mp4", "the first half of an MP4");
  retex::test::writeBytes(dir / "tail.mp4", bytes.substr(bytes.size() / 2));
  requireBadInput(dir / "tail.mp4", "the second half of an MP4");

  // The frame data (after the index, which faststart puts first) overwritten with noise.
  std::string corrupt = bytes;
  std::mt19937 rng(3);
  const size_t mdat = bytes.find("mdat");
  REQUIRE(mdat != std::string::npos);
  for (size_t i = mdat + 8; i < corrupt.size(); ++i) corrupt[i] = char(rng() & 0xff);
  retex::test::writeBytes(dir / "noise.mp4", corrupt);
  requireBadInput(dir / "noise.mp4", "frame data replaced by noise");
  // The header overwritten.
  corrupt = bytes;
  for (size_t i = 0; i < 256; ++i) corrupt[i] = char(rng() & 0xff);
  retex::test::writeBytes(dir / "header.mp4", corrupt);
  requireBadInput(dir / "header.mp4", "header replaced by noise");

  retex::test::writeBytes(dir / "notes.txt", "this is a text file\nwith two lines\n");
  requireBadInput(dir / "notes.txt", "a text file");
  retex::test::writeBytes(dir / "text.mp4", "this is a text file named .mp4\n");
  requireBadInput(dir / "text.mp4", "a text file named .mp4");

  writeImage(dir / "image.png", syntheticFrame({16, 16}, 0));
  fs::rename(dir / "image.png", dir / "image.mp4");
  requireBadInput(dir / "image.mp4", "a PNG renamed .mp4");
  writeImage(dir / "image.jpg", syntheticFrame({16, 16}, 0));
  fs::rename(dir / "image.jpg", dir / "photo.avi");
  requireBadInput(dir / "photo.avi", "a JPEG renamed .avi");

  requireBadInput(dir / "missing.mp4", "a missing file");
}

TEST_CASE("video: bad frame folders are InvalidInput naming the folder or the frame", "[io][video]") {
  const fs::path root = retex::test::freshTempDir("video-bad-folders");
  const fs::path empty = root / "empty";
  fs::create_directories(empty);
  requireBadInput(empty, "an empty folder");
  const fs::path other = root / "no_frames";
  fs::create_directories(other);
  retex::test::writeBytes(other / "readme.txt", "no frames here");
  retex::test::writeBytes(other / "frame_0001.raw", "not an image extension");
  requireBadInput(other, "a folder with no image files");
  writeImage(other / "cover.png", syntheticFrame({8, 8}, 0));  // an image without a number
  requireBadInput(other, "an image without a frame number", other / "cover.png");

  const fs::path sizes = root / "sizes";
  fs::create_directories(sizes);
  writeImage(sizes / "f_000.png", syntheticFrame({16, 12}, 0));
  writeImage(sizes / "f_001.png", syntheticFrame({16, 12}, 1));
  writeImage(sizes / "f_002.png", syntheticFrame({18, 12}, 2));
  requireBadInput(sizes, "frames of different sizes", sizes / "f_002.png");

  const fs::path fake = root / "fake";
  fs::create_directories(fake);
  writeImage(fake / "f_000.png", syntheticFrame({16, 12}, 0));
  retex::test::writeBytes(fake / "f_001.png", "not a PNG at all, only text");
  requireBadInput(fake, "a text file named like a frame", fake / "f_001.png");
  const fs::path cut = root / "cut";
  fs::create_directories(cut);
  writeImage(cut / "f_000.png", syntheticFrame({16, 12}, 0));
  const std::string png = retex::test::readBytes(cut / "f_000.png");
  retex::test::writeBytes(cut / "f_001.png", png.substr(0, png.size() / 2));
  requireBadInput(cut, "a truncated PNG frame", cut / "f_001.png");

  const fs::path dup = root / "dup";
  fs::create_directories(dup);
  writeImage(dup / "f_1.png", syntheticFrame({16, 12}, 0));
  writeImage(dup / "g_01.png", syntheticFrame({16, 12}, 1));
  requireBadInput(dup, "two frames with the same number", dup / "g_01.png");
}

TEST_CASE("video: failed or abandoned writes leave nothing behind", "[io][video]") {
  const fs::path dir = retex::test::freshTempDir("video-failed-writes");
  CHECK_THROWS_AS(openFrameSink(dir / "odd.mp4", {33, 20}), InvalidArgument);
  CHECK_THROWS_AS(openFrameSink(dir / "zero.mp4", {0, 20}), InvalidArgument);
  CHECK_THROWS_AS(openFrameSink(dir / "clip.avi", {32, 20}), InvalidInput);
  VideoWriteOptions bad;
  bad.crf = 60;
  CHECK_THROWS_AS(openFrameSink(dir / "crf.mp4", {32, 20}, bad), InvalidArgument);
  bad = {};
  bad.preset = "warp";
  CHECK_THROWS_AS(openFrameSink(dir / "preset.mp4", {32, 20}, bad), InvalidArgument);
  {
    auto sink = openFrameSink(dir / "wrong.mp4", {32, 20});
    sink->write(syntheticFrame({32, 20}, 0));
    CHECK_THROWS_AS(sink->write(syntheticFrame({34, 20}, 0)), InvalidArgument);
    CHECK_THROWS_AS(sink->write(cv::Mat(20, 32, CV_32FC3, cv::Scalar::all(0))), InvalidArgument);
  }  // destroyed without close(): discarded
  {
    auto sink = openFrameSink(dir / "frames", {32, 20});
    sink->write(syntheticFrame({32, 20}, 0));
  }
  {
    auto sink = openFrameSink(dir / "nothing.mp4", {32, 20});
    CHECK_THROWS_AS(sink->close(), InvalidArgument);  // no frames
  }
  CHECK(entries(dir).empty());
  // A folder that holds something else is refused before any frame is written.
  fs::create_directories(dir / "taken");
  retex::test::writeBytes(dir / "taken" / "keep.txt", "mine");
  CHECK_THROWS_AS(openFrameSink(dir / "taken", {32, 20}), InvalidInput);
  CHECK(entries(dir / "taken") == std::vector<std::string>{"keep.txt"});
  // A previous MP4 is replaced only on close().
  writeSyntheticMp4(dir / "keep.mp4", {32, 20}, 4, 25.0);
  {
    auto sink = openFrameSink(dir / "keep.mp4", {32, 20});
    sink->write(syntheticFrame({32, 20}, 1));
  }
  CHECK(openFrameSource(dir / "keep.mp4")->info().frame_count == 4);
  CHECK(entries(dir) == std::vector<std::string>{"keep.mp4", "taken"});
}
