#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfTiledOutputFile.h>
#include <Imath/half.h>
#include <opencv2/core.hpp>

#include "io/exr.h"
#include "io/image.h"
#include "io_test_util.h"
#include "support/test_support.h"

using namespace retex;
using namespace retex::io;
using retex::test::freshTempDir;
using retex::test::readBytes;
using retex::test::writeBytes;

namespace {

cv::Mat randomFloat(int rows, int cols, int channels, float lo = -10.0f, float hi = 10.0f) {
  cv::Mat m(rows, cols, CV_32FC(channels));
  cv::randu(m, lo, hi);
  return m;
}

}  // namespace

TEST_CASE("writeExr/readExr round-trip names and values by name", "[io][exr]") {
  const auto dir = freshTempDir("io_exr_roundtrip");
  const std::vector<std::string> names = {"depth", "normal.X", "normal.Y", "normal.Z", "Y"};
  const cv::Mat pixels = randomFloat(9, 13, 5);
  writeExr(dir / "m.exr", pixels, names);
  const ExrImage exr = readExr(dir / "m.exr");
  REQUIRE(exr.channels.size() == names.size());
  REQUIRE(exr.pixels.type() == CV_32FC(5));
  CHECK(exr.width() == 13);
  CHECK(exr.height() == 9);
  // The header sorts names; every name and its plane survive.
  CHECK(std::is_sorted(exr.channels.begin(), exr.channels.end()));
  for (size_t c = 0; c < names.size(); ++c) {
    CAPTURE(names[c]);
    REQUIRE(exr.channelIndex(names[c]) >= 0);
    cv::Mat expected;
    cv::extractChannel(pixels, expected, static_cast<int>(c));
    CHECK(cv::norm(exr.channel(names[c]), expected, cv::NORM_INF) == 0.0);
  }
  CHECK(exr.channelIndex("nope") == -1);
  REQUIRE_INVALID_INPUT(exr.channel("nope"), "no channel 'nope'");
}

TEST_CASE("writeExr supports many channels and rejects bad names", "[io][exr]") {
  const auto dir = freshTempDir("io_exr_names");
  std::vector<std::string> names;
  for (int i = 0; i < 7; ++i) names.push_back(fmt::format("c{}", i));
  const cv::Mat pixels = randomFloat(3, 4, 7);
  writeExr(dir / "seven.exr", pixels, names);
  CHECK(readExr(dir / "seven.exr").pixels.channels() == 7);

  REQUIRE_THROWS_AS(writeExr(dir / "a.exr", pixels, {"a", "b"}), InvalidArgument);
  std::vector<std::string> dup = names;
  dup[3] = "c0";
  REQUIRE_THROWS_AS(writeExr(dir / "a.exr", pixels, dup), InvalidArgument);
  std::vector<std::string> empty_name = names;
  empty_name[0] = "";
  REQUIRE_THROWS_AS(writeExr(dir / "a.exr", pixels, empty_name), InvalidArgument);
  REQUIRE_THROWS_AS(writeExr(dir / "a.exr", cv::Mat(), {}), InvalidArgument);
  REQUIRE_THROWS_AS(writeExr(dir / "a.exr", cv::Mat(2, 2, CV_8UC1), {"Y"}), InvalidArgument);
  CHECK_FALSE(fs::exists(dir / "a.exr"));
}

TEST_CASE("readExr converts HALF and UINT channels and reads tiled files", "[io][exr]") {
  const auto dir = freshTempDir("io_exr_types");
  const int w = 5, h = 4;
  std::vector<half> hv(w * h);
  std::vector<unsigned> uv(w * h);
  for (int i = 0; i < w * h; ++i) {
    hv[i] = half(0.25f * float(i));
    uv[i] = unsigned(1000 + i);
  }
  {
    Imf::Header header(w, h);
    header.channels().insert("H", Imf::Channel(Imf::HALF));
    header.channels().insert("U", Imf::Channel(Imf::UINT));
    Imf::FrameBuffer fb;
    fb.insert("H", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(hv.data()), sizeof(half), sizeof(half) * w));
    fb.insert("U", Imf::Slice(Imf::UINT, reinterpret_cast<char*>(uv.data()), sizeof(unsigned), sizeof(unsigned) * w));
    Imf::OutputFile out((dir / "types.exr").c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(h);
  }
  const ExrImage exr = readExr(dir / "types.exr");
  REQUIRE(exr.channels == std::vector<std::string>{"H", "U"});
  CHECK(exr.channel("H").at<float>(3, 4) == Approx(0.25 * 19));
  CHECK(exr.channel("U").at<float>(2, 1) == Approx(1000 + 11));

  {
    Imf::Header header(w, h);
    header.setTileDescription(Imf::TileDescription(2, 2, Imf::ONE_LEVEL));
    header.channels().insert("Z", Imf::Channel(Imf::HALF));
    Imf::FrameBuffer fb;
    fb.insert("Z", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(hv.data()), sizeof(half), sizeof(half) * w));
    Imf::TiledOutputFile out((dir / "tiled.exr").c_str(), header);
    out.setFrameBuffer(fb);
    out.writeTiles(0, out.numXTiles() - 1, 0, out.numYTiles() - 1);
  }
  const ExrImage tiled = readExr(dir / "tiled.exr");
  REQUIRE(tiled.pixels.type() == CV_32FC1);
  CHECK(tiled.pixels.at<float>(1, 2) == Approx(0.25 * 7));
}

TEST_CASE("readExr honours a data window that does not start at 0", "[io][exr]") {
  const auto dir = freshTempDir("io_exr_window");
  const Imath::Box2i display(Imath::V2i(0, 0), Imath::V2i(99, 99));
  const Imath::Box2i data(Imath::V2i(10, 20), Imath::V2i(12, 21));  // 3 x 2
  std::vector<float> v = {1, 2, 3, 4, 5, 6};
  {
    Imf::Header header(display, data);
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    Imf::FrameBuffer fb;
    fb.insert("Y", Imf::Slice::Make(Imf::FLOAT, v.data(), data));
    Imf::OutputFile out((dir / "win.exr").c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(2);
  }
  const ExrImage exr = readExr(dir / "win.exr");
  REQUIRE(exr.width() == 3);
  REQUIRE(exr.height() == 2);
  CHECK(exr.pixels.at<float>(1, 2) == 6.0f);
  CHECK(exr.pixels.at<float>(0, 0) == 1.0f);
}

TEST_CASE("readExr rejects bad files with InvalidInput", "[io][exr]") {
  const auto dir = freshTempDir("io_exr_bad");
  writeExr(dir / "good.exr", randomFloat(64, 64, 3), {"R", "G", "B"});
  const std::string bytes = readBytes(dir / "good.exr");
  REQUIRE_INVALID_INPUT(readExr(dir / "missing.exr"), "does not exist");
  REQUIRE_INVALID_INPUT(readExr(dir), "directory");
  writeBytes(dir / "empty.exr", "");
  REQUIRE_INVALID_INPUT(readExr(dir / "empty.exr"), "empty");
  writeBytes(dir / "text.exr", "hello, not an exr file");
  REQUIRE_INVALID_INPUT(readExr(dir / "text.exr"), "not an OpenEXR file");
  for (size_t cut : {size_t(20), bytes.size() / 3, bytes.size() - 10}) {
    CAPTURE(cut);
    writeBytes(dir / "trunc.exr", bytes.substr(0, cut));
    REQUIRE_THROWS_AS(readExr(dir / "trunc.exr"), InvalidInput);
    REQUIRE_THROWS_AS(readImage(dir / "trunc.exr"), InvalidInput);
  }
  // Corrupt compressed payload (header intact).
  std::string corrupt = bytes;
  for (size_t i = corrupt.size() / 2; i < corrupt.size(); ++i) corrupt[i] = char(corrupt[i] ^ 0x5c);
  writeBytes(dir / "corrupt.exr", corrupt);
  REQUIRE_THROWS_AS(readExr(dir / "corrupt.exr"), InvalidInput);
}

TEST_CASE("readFloatMap accepts one channel of any name, gray PNGs, and checks counts", "[io][exr]") {
  const auto dir = freshTempDir("io_floatmap");
  const cv::Mat y = randomFloat(6, 8, 1, 0.0f, 3.0f);
  writeExr(dir / "y.exr", y, {"Y"});  // what OpenCV writes for one channel
  writeExr(dir / "w.exr", y, {"weight"});
  for (const char* name : {"y.exr", "w.exr"}) {
    const cv::Mat m = readFloatMap(dir / name, 1);
    REQUIRE(m.type() == CV_32FC1);
    CHECK(cv::norm(m, y, cv::NORM_INF) == 0.0);
  }
  REQUIRE_INVALID_INPUT(readFloatMap(dir / "y.exr", 3), "expected a 3-channel");

  const cv::Mat rgb = randomFloat(6, 8, 3);
  writeExr(dir / "rgb.exr", rgb, {"R", "G", "B"});
  const cv::Mat m3 = readFloatMap(dir / "rgb.exr", 3);
  CHECK(cv::norm(m3, rgb, cv::NORM_INF) == 0.0);  // R,G,B order restored from sorted B,G,R

  cv::Mat gray8(6, 8, CV_8UC1, cv::Scalar(255));
  gray8.at<uchar>(2, 3) = 0;
  writeImage(dir / "g.png", gray8);
  const cv::Mat g = readFloatMap(dir / "g.png", 1);
  REQUIRE(g.type() == CV_32FC1);
  CHECK(g.at<float>(2, 3) == 0.0f);
  CHECK(g.at<float>(0, 0) == 1.0f);
  // Gray stored as RGB counts as one channel; real colour does not.
  writeImage(dir / "g3.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar(9, 9, 9)));
  CHECK(readFloatMap(dir / "g3.png", 1).channels() == 1);
  writeImage(dir / "c3.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar(9, 200, 9)));
  REQUIRE_INVALID_INPUT(readFloatMap(dir / "c3.png", 1), "expected a 1-channel");

  cv::Mat bad = y.clone();
  bad.at<float>(1, 1) = std::numeric_limits<float>::quiet_NaN();
  writeExr(dir / "nan.exr", bad, {"Y"});
  REQUIRE_INVALID_INPUT(readFloatMap(dir / "nan.exr", 1), "NaN");
  REQUIRE_THROWS_AS(readFloatMap(dir / "y.exr", 0), InvalidArgument);
}

TEST_CASE("real OpenEXR environment maps load", "[io][exr][data]") {
  RETEX_REQUIRE_DATA(data, "lighting");
  size_t loaded = 0;
  for (const auto& e : fs::directory_iterator(data / "lighting")) {
    if (e.path().extension() != ".exr") continue;
    const ExrImage exr = readExr(e.path());
    CHECK(exr.width() > 0);
    CHECK(exr.channelIndex("R") >= 0);
    const cv::Mat rgb = readImage(e.path());
    CHECK(rgb.channels() >= 3);
    ++loaded;
  }
  CHECK(loaded > 0);
}
