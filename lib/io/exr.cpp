#include "io/exr.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <fstream>
#include <set>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIO.h>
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

}  // namespace

namespace {

// An OpenEXR input stream over bytes in memory (decodeExr).
class MemoryIStream : public Imf::IStream {
 public:
  MemoryIStream(std::string_view bytes, const std::string& name) : Imf::IStream(name.c_str()), bytes_(bytes) {}
  bool read(char c[], int n) override {
    if (n < 0 || static_cast<uint64_t>(n) > bytes_.size() - std::min<uint64_t>(pos_, bytes_.size()))
      throw std::runtime_error("unexpected end of OpenEXR data");
    std::memcpy(c, bytes_.data() + pos_, static_cast<size_t>(n));
    pos_ += static_cast<uint64_t>(n);
    return pos_ < bytes_.size();
  }
  uint64_t tellg() override { return pos_; }
  void seekg(uint64_t pos) override { pos_ = pos; }

 private:
  std::string_view bytes_;
  uint64_t pos_ = 0;
};

// Every channel of the first part of an open file (readExr / decodeExr).
ExrImage readPixels(Imf::InputFile& file, const std::string& subject) {
  ExrImage image;
  const Imf::Header& header = file.header();
  const Imath::Box2i dw = header.dataWindow();
  const int64_t width = int64_t(dw.max.x) - dw.min.x + 1;
  const int64_t height = int64_t(dw.max.y) - dw.min.y + 1;
  RETEX_CHECK_INPUT(width > 0 && height > 0, subject, "OpenEXR data window is empty");
  for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
    RETEX_CHECK_INPUT(it.channel().xSampling == 1 && it.channel().ySampling == 1, subject,
                      "OpenEXR channel '{}' is subsampled; not supported", it.name());
    image.channels.emplace_back(it.name());
  }
  const int64_t n = static_cast<int64_t>(image.channels.size());
  RETEX_CHECK_INPUT(n >= 1, subject, "OpenEXR file has no channels");
  RETEX_CHECK_INPUT(n <= CV_CN_MAX, subject, "OpenEXR file has {} channels (at most {})", n, CV_CN_MAX);
  RETEX_CHECK_INPUT(width <= (1 << 20) && height <= (1 << 20) && width * height * n <= (int64_t(1) << 31),
                    subject, "OpenEXR image too large ({}x{}x{})", width, height, n);
  RETEX_CHECK_INPUT(file.isComplete(), subject, "truncated OpenEXR file (pixel data missing)");
  // The float image, and readImage's conversions after it, must fit in memory.
  checkHostMemory(std::uint64_t(width) * std::uint64_t(height) * std::uint64_t(n) * 4 * 2,
                  fmt::format("decoding the {}x{} OpenEXR image", width, height), subject);

  image.pixels.create(static_cast<int>(height), static_cast<int>(width), CV_32FC(static_cast<int>(n)));
  Imf::FrameBuffer frame;
  const size_t x_stride = sizeof(float) * static_cast<size_t>(n);
  const size_t y_stride = image.pixels.step[0];
  for (int64_t c = 0; c < n; ++c) {
    float* base = image.pixels.ptr<float>() + c;
    frame.insert(image.channels[static_cast<size_t>(c)], Imf::Slice::Make(Imf::FLOAT, base, dw, x_stride, y_stride));
  }
  file.setFrameBuffer(frame);
  file.readPixels(dw.min.y, dw.max.y);
  return image;
}

// Walks the header attributes (name, type, size, value) before OpenEXR does: OpenEXR
// allocates an attribute's declared size before reading it, so a few bytes declaring a
// 2 GB attribute cost 2 GB. Each size must fit in the bytes present, and the first
// part's dataWindow x channels must not decode to more than kMaxExrRatio times the
// input (plus kExrSlackBytes): a tiny input must not allocate gigabytes of pixels.
// 4096:1 on float output covers ZIP (1032:1 on HALF data: 2064:1 as float), PIZ, RLE and
// B44; only a flat DWAA/DWAB image can compress further.
constexpr uint64_t kMaxExrRatio = 4096;  // float output bytes per input byte
constexpr uint64_t kExrSlackBytes = uint64_t(4) << 20;

void checkExrHeader(std::string_view bytes, const std::string& subject) {
  const uint8_t flags = bytes.size() > 5 ? static_cast<uint8_t>(bytes[5]) : 0;
  const bool multipart = (flags & 0x10) != 0;  // version field bit 12
  size_t pos = 8;
  auto cstring = [&](const char* what) {
    const size_t end = bytes.find('\0', pos);
    RETEX_CHECK_INPUT(end != std::string_view::npos, subject, "truncated OpenEXR header ({})", what);
    const std::string_view out = bytes.substr(pos, end - pos);
    pos = end + 1;
    return out;
  };
  int64_t width = 0, height = 0, channels = 0;
  for (int part = 0;; ++part) {
    RETEX_CHECK_INPUT(pos < bytes.size(), subject, "truncated OpenEXR header");
    if (bytes[pos] == '\0') {  // an empty header: the end of a multipart file's header list
      RETEX_CHECK_INPUT(part > 0, subject, "corrupt OpenEXR file: empty header");
      break;
    }
    while (true) {
      RETEX_CHECK_INPUT(pos < bytes.size(), subject, "truncated OpenEXR header");
      if (bytes[pos] == '\0') {
        ++pos;
        break;
      }
      const std::string_view name = cstring("attribute name");
      const std::string_view type = cstring("attribute type");
      RETEX_CHECK_INPUT(bytes.size() - pos >= 4, subject, "truncated OpenEXR header (attribute size)");
      int32_t size = 0;
      std::memcpy(&size, bytes.data() + pos, 4);  // little-endian, as the file
      pos += 4;
      RETEX_CHECK_INPUT(size >= 0 && uint64_t(size) <= bytes.size() - pos, subject,
                        "corrupt OpenEXR header: attribute '{}' declares {} bytes, {} present", name, size,
                        bytes.size() - pos);
      const std::string_view value = bytes.substr(pos, uint64_t(size));
      pos += uint64_t(size);
      if (part > 0) continue;
      if (name == "dataWindow" && type == "box2i" && value.size() == 16) {
        int32_t box[4];
        std::memcpy(box, value.data(), 16);
        width = int64_t(box[2]) - box[0] + 1;
        height = int64_t(box[3]) - box[1] + 1;
      } else if (name == "channels" && type == "chlist") {
        for (size_t at = 0; at < value.size() && value[at] != '\0'; ++channels) {
          const size_t end = value.find('\0', at);
          if (end == std::string_view::npos) break;
          at = end + 1 + 16;  // name, then pixel type, pLinear, reserved, xSampling, ySampling
        }
      }
    }
    if (!multipart) break;
  }
  RETEX_CHECK_INPUT(width <= (1 << 20) && height <= (1 << 20) && channels <= CV_CN_MAX, subject,
                    "OpenEXR image too large ({}x{}x{})", width, height, channels);
  if (width > 0 && height > 0) {
    const uint64_t decoded = uint64_t(width) * uint64_t(height) * uint64_t(channels) * sizeof(float);
    RETEX_CHECK_INPUT(decoded <= kExrSlackBytes + kMaxExrRatio * bytes.size(), subject,
                      "corrupt OpenEXR file: header declares {}x{}x{} pixels for {} bytes of data", width, height,
                      channels, bytes.size());
  }
}

}  // namespace

ExrImage readExr(const fs::path& path) {
  checkExrFile(path);
  return decodeExr(detail::readInputFile(path), path);
}

ExrImage decodeExr(std::string_view bytes, const fs::path& subject) {
  RETEX_CHECK_INPUT(!bytes.empty(), subject.string(), "empty OpenEXR data");
  RETEX_CHECK_INPUT(bytes.size() >= 8 && Imf::isImfMagic(bytes.data()), subject.string(),
                    "not an OpenEXR file (bad magic number)");
  checkExrHeader(bytes, subject.string());
  try {
    MemoryIStream stream(bytes, subject.string());
    Imf::InputFile file(stream);
    return readPixels(file, subject.string());
  } catch (const retex::Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InvalidInput(fmt::format("corrupt OpenEXR file: {}", e.what()), subject.string());
  }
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
