#include "io/exr.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfVersion.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/memory.h"
#include "io/image.h"
#include "io/io_util.h"

namespace retex::io {

int ExrImage::channelIndex(std::string_view name) const {
  for (size_t i = 0; i < channels.size(); ++i) {
    if (channels[i] == name) return static_cast<int>(i);
  }
  return -1;
}

cv::Mat ExrImage::channel(std::string_view name) const {
  const int index = channelIndex(name);
  if (index < 0) {
    std::string names;
    for (const auto& n : channels) names += (names.empty() ? "" : ",") + n;
    throw InvalidInput(fmt::format("OpenEXR image has no channel '{}' (channels: {})", name, names),
                       std::string(name));
  }
  cv::Mat out;
  cv::extractChannel(pixels, out, index);
  return out;
}

bool isExrPath(const fs::path& path) { return detail::lowerExtension(path) == ".exr"; }

namespace {

// Checks existence, emptiness and the magic number before OpenEXR sees the file.
void checkExrFile(const fs::path& path) {
  std::error_code ec;
  RETEX_CHECK_INPUT(fs::exists(path, ec), path.string(), "file does not exist");
  RETEX_CHECK_INPUT(!fs::is_directory(path, ec), path.string(), "expected a file, got a directory");
  const auto size = fs::file_size(path, ec);
  RETEX_CHECK_INPUT(!ec, path.string(), "cannot read file: {}", ec.message());
  RETEX_CHECK_INPUT(size > 0, path.string(), "file is empty");
  char magic[4] = {0, 0, 0, 0};
  std::ifstream in(path, std::ios::binary);
  RETEX_CHECK_INPUT(in.good(), path.string(), "cannot open file");
  in.read(magic, 4);
  RETEX_CHECK_INPUT(in.gcount() == 4 && Imf::isImfMagic(magic), path.string(),
                    "not an OpenEXR file (bad magic number)");
}

// A header that declares more pixels than the file can hold is a lie (a corrupt or edited
// header), refused before the frame buffer is allocated: the pixel data, at the best ratio
// its compression can reach, must fit in the file. Then the float image must fit in memory.
void checkDeclaredSize(const Imf::Header& header, int64_t width, int64_t height, const fs::path& path) {
  std::uint64_t bytes_per_pixel = 0, channels = 0;
  for (auto it = header.channels().begin(); it != header.channels().end(); ++it, ++channels)
    bytes_per_pixel += it.channel().type == Imf::HALF ? 2 : 4;
  const std::uint64_t raw = std::uint64_t(width) * std::uint64_t(height) * bytes_per_pixel;
  double ratio = 2048;  // ZIP / PIZ / PXR24 / B44 / DWA: deflate's limit is ~1032:1
  switch (header.compression()) {
    case Imf::NO_COMPRESSION: ratio = 1; break;
    case Imf::RLE_COMPRESSION: ratio = 64; break;  // runs of at most 128 bytes in 2
    default: break;
  }
  std::error_code ec;
  const std::uint64_t file_bytes = fs::file_size(path, ec);
  RETEX_CHECK_INPUT(ec || double(raw) <= double(file_bytes) * ratio + 4096, path.string(),
                    "OpenEXR header declares {}x{} pixels ({} of pixel data), more than a {}-byte file can hold",
                    width, height, formatBytes(raw), file_bytes);
  checkHostMemory(std::uint64_t(width) * std::uint64_t(height) * channels * 4 * 2,
                  fmt::format("decoding the {}x{} OpenEXR image", width, height), path.string());
}

}  // namespace

ExrImage readExr(const fs::path& path) {
  checkExrFile(path);
  ExrImage image;
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i dw = header.dataWindow();
    const int64_t width = int64_t(dw.max.x) - dw.min.x + 1;
    const int64_t height = int64_t(dw.max.y) - dw.min.y + 1;
    RETEX_CHECK_INPUT(width > 0 && height > 0, path.string(), "OpenEXR data window is empty");
    for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
      RETEX_CHECK_INPUT(it.channel().xSampling == 1 && it.channel().ySampling == 1, path.string(),
                        "OpenEXR channel '{}' is subsampled; not supported", it.name());
      image.channels.emplace_back(it.name());
    }
    const int64_t n = static_cast<int64_t>(image.channels.size());
    RETEX_CHECK_INPUT(n >= 1, path.string(), "OpenEXR file has no channels");
    RETEX_CHECK_INPUT(n <= CV_CN_MAX, path.string(), "OpenEXR file has {} channels (at most {})", n,
                      CV_CN_MAX);
    RETEX_CHECK_INPUT(width <= (1 << 20) && height <= (1 << 20) && width * height * n <= (int64_t(1) << 31),
                      path.string(), "OpenEXR image too large ({}x{}x{})", width, height, n);
    RETEX_CHECK_INPUT(file.isComplete(), path.string(), "truncated OpenEXR file (pixel data missing)");
    checkDeclaredSize(header, width, height, path);

    image.pixels.create(static_cast<int>(height), static_cast<int>(width), CV_32FC(static_cast<int>(n)));
    Imf::FrameBuffer frame;
    const size_t x_stride = sizeof(float) * static_cast<size_t>(n);
    const size_t y_stride = image.pixels.step[0];
    for (int64_t c = 0; c < n; ++c) {
      float* base = image.pixels.ptr<float>() + c;
      frame.insert(image.channels[static_cast<size_t>(c)],
                   Imf::Slice::Make(Imf::FLOAT, base, dw, x_stride, y_stride));
    }
    file.setFrameBuffer(frame);
    file.readPixels(dw.min.y, dw.max.y);
  } catch (const retex::Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InvalidInput(fmt::format("corrupt OpenEXR file: {}", e.what()), path.string());
  }
  return image;
}

void writeExr(const fs::path& path, const cv::Mat& pixels, const std::vector<std::string>& channel_names) {
  if (pixels.empty()) throw InvalidArgument("cannot write an empty image", path.string());
  const int n = pixels.channels();
  if (static_cast<size_t>(n) != channel_names.size()) {
    throw InvalidArgument(fmt::format("image has {} channels but {} channel names were given", n,
                                      channel_names.size()),
                          "channel_names");
  }
  std::set<std::string> unique;
  for (const auto& name : channel_names) {
    if (name.empty()) throw InvalidArgument("OpenEXR channel names must not be empty", "channel_names");
    if (!unique.insert(name).second) {
      throw InvalidArgument(fmt::format("duplicate OpenEXR channel name '{}'", name), "channel_names");
    }
  }
  cv::Mat data;
  if (pixels.depth() == CV_32F) {
    data = pixels.isContinuous() ? pixels : pixels.clone();
  } else if (pixels.depth() == CV_64F || pixels.depth() == CV_16F) {
    pixels.convertTo(data, CV_32F);
  } else {
    throw InvalidArgument("writeExr expects float pixels (CV_32F, CV_64F or CV_16F)", path.string());
  }

  AtomicFile out(path);
  try {
    Imf::Header header(data.cols, data.rows);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const auto& name : channel_names) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    Imf::FrameBuffer frame;
    const size_t x_stride = sizeof(float) * static_cast<size_t>(n);
    const size_t y_stride = data.step[0];
    for (int c = 0; c < n; ++c) {
      // OpenEXR's API takes a non-const pointer even for writing.
      char* base = const_cast<char*>(reinterpret_cast<const char*>(data.ptr<float>() + c));
      frame.insert(channel_names[static_cast<size_t>(c)], Imf::Slice(Imf::FLOAT, base, x_stride, y_stride));
    }
    Imf::OutputFile file(out.tempPath().c_str(), header);
    file.setFrameBuffer(frame);
    file.writePixels(data.rows);
  } catch (const std::exception& e) {
    throw Error(fmt::format("cannot write OpenEXR file: {}", e.what()), path.string());
  }
  out.commit();
}

namespace {

// Reorders a 3/4-channel EXR into a conventional order when the names allow it.
cv::Mat orderedChannels(const ExrImage& exr) {
  static const std::vector<std::vector<std::string>> kOrders = {
      {"R", "G", "B", "A"}, {"X", "Y", "Z", "W"}, {"x", "y", "z", "w"}, {"U", "V", "W"}, {"u", "v", "w"}};
  const size_t n = exr.channels.size();
  for (const auto& order : kOrders) {
    if (order.size() < n) continue;
    bool all = true;
    for (size_t i = 0; i < n && all; ++i) all = exr.channelIndex(order[i]) >= 0;
    if (!all) continue;
    std::vector<cv::Mat> planes;
    for (size_t i = 0; i < n; ++i) planes.push_back(exr.channel(order[i]));
    cv::Mat merged;
    cv::merge(planes, merged);
    return merged;
  }
  return exr.pixels;
}

}  // namespace

cv::Mat readFloatMap(const fs::path& path, int expected_channels) {
  if (expected_channels < 1 || expected_channels > 4) {
    throw InvalidArgument(fmt::format("expected_channels must be 1..4, got {}", expected_channels),
                          "expected_channels");
  }
  cv::Mat map;
  if (isExrPath(path)) {
    const ExrImage exr = readExr(path);
    const int n = static_cast<int>(exr.channels.size());
    if (n != expected_channels) {
      std::string names;
      for (const auto& c : exr.channels) names += (names.empty() ? "" : ",") + c;
      throw InvalidInput(fmt::format("expected a {}-channel float map, file has {} channel(s) ({})",
                                     expected_channels, n, names),
                         path.string());
    }
    map = n == 1 ? exr.pixels : orderedChannels(exr);
  } else {
    cv::Mat image = readImage(path);
    if (expected_channels == 1 && image.channels() == 3) {
      std::vector<cv::Mat> p;
      cv::split(image, p);
      if (cv::norm(p[0], p[1], cv::NORM_INF) == 0 && cv::norm(p[0], p[2], cv::NORM_INF) == 0) image = p[0];
    }
    RETEX_CHECK_INPUT(image.channels() == expected_channels, path.string(),
                      "expected a {}-channel map, image has {} channel(s)", expected_channels,
                      image.channels());
    map = image;
  }
  RETEX_CHECK_INPUT(cv::checkRange(map), path.string(),
                    "float map contains NaN or infinite values");
  return map;
}

}  // namespace retex::io
