#include "io/image.h"

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "io/codecs.h"
#include "io/exr.h"
#include "io/io_util.h"

namespace retex::io {

void ImageReadOptions::check() const {
  RETEX_CHECK_ARG(channels == 0 || channels == 1 || channels == 3 || channels == 4, "channels",
                  "channels must be 0 (as stored), 1, 3 or 4, got {}", channels);
}

void ImageWriteOptions::check() const {
  RETEX_CHECK_ARG(jpeg_quality >= 1 && jpeg_quality <= 100, "jpeg_quality",
                  "jpeg_quality must be in 1..100, got {}", jpeg_quality);
  RETEX_CHECK_ARG(png_compression >= 0 && png_compression <= 9, "png_compression",
                  "png_compression must be in 0..9, got {}", png_compression);
}

bool isImageExtension(const fs::path& path) {
  const std::string ext = detail::lowerExtension(path);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" ||
         ext == ".exr";
}

namespace {

enum class Format { Png, Jpeg, Tiff, Exr, Other };

bool startsWith(std::string_view bytes, std::string_view magic) {
  return bytes.size() >= magic.size() && std::memcmp(bytes.data(), magic.data(), magic.size()) == 0;
}

Format sniff(std::string_view bytes) {
  using namespace std::string_view_literals;
  if (startsWith(bytes, "\x89PNG\r\n\x1a\n"sv)) return Format::Png;
  if (startsWith(bytes, "\xff\xd8\xff"sv)) return Format::Jpeg;
  if (startsWith(bytes, "II*\0"sv) || startsWith(bytes, "MM\0*"sv)) return Format::Tiff;
  if (startsWith(bytes, "\x76\x2f\x31\x01"sv)) return Format::Exr;
  return Format::Other;
}

// Decoders happily return a partial image for a cut-off file; catch the common
// cases by their end markers before decoding.
void checkComplete(std::string_view bytes, Format format, const fs::path& path) {
  if (format == Format::Png) {
    // The IEND chunk closes every complete PNG stream.
    RETEX_CHECK_INPUT(bytes.rfind("IEND") != std::string_view::npos, path.string(),
                      "truncated PNG file (no IEND chunk)");
  } else if (format == Format::Jpeg) {
    // The EOI marker (FF D9) ends the entropy-coded data; allow trailing metadata.
    const size_t window = std::min<size_t>(bytes.size(), 64 * 1024);
    std::string_view tail = bytes.substr(bytes.size() - window);
    RETEX_CHECK_INPUT(tail.rfind("\xff\xd9") != std::string_view::npos, path.string(),
                      "truncated JPEG file (no end-of-image marker)");
  }
}

cv::Mat fromExr(const fs::path& path) {
  ExrImage exr = readExr(path);
  const int r = exr.channelIndex("R"), g = exr.channelIndex("G"), b = exr.channelIndex("B");
  const int a = exr.channelIndex("A");
  std::vector<cv::Mat> planes;
  if (r >= 0 && g >= 0 && b >= 0) {
    planes = {exr.channel("R"), exr.channel("G"), exr.channel("B")};
    if (a >= 0) planes.push_back(exr.channel("A"));
  } else if (exr.channels.size() == 1) {
    planes = {exr.pixels};
  } else if (exr.channels.size() == 2 && a >= 0) {
    planes = {exr.channel(exr.channels[a == 0 ? 1 : 0]), exr.channel("A")};
  } else {
    std::string names;
    for (const auto& n : exr.channels) names += (names.empty() ? "" : ",") + n;
    throw InvalidInput(fmt::format("OpenEXR channels ({}) are not an image (expected R,G,B[,A] or one "
                                   "channel); read it with readExr",
                                   names),
                       path.string());
  }
  cv::Mat merged;
  cv::merge(planes, merged);
  return merged;
}

}  // namespace

namespace detail {

cv::Mat toFloatRgb(const cv::Mat& rgb) {
  cv::Mat out;
  switch (rgb.depth()) {
    case CV_8U: rgb.convertTo(out, CV_32F, 1.0 / 255.0); break;
    case CV_16U: rgb.convertTo(out, CV_32F, 1.0 / 65535.0); break;
    case CV_32F: out = rgb; break;
    case CV_64F:
    case CV_16F: rgb.convertTo(out, CV_32F); break;
    default: throw InvalidArgument(fmt::format("unsupported image depth {}", rgb.depth()), "image");
  }
  return out;
}

cv::Mat toEncodable(const cv::Mat& rgb, int depth) {
  cv::Mat scaled;
  const double max_out = depth == CV_16U ? 65535.0 : 255.0;
  double scale = 1.0;
  switch (rgb.depth()) {
    case CV_8U: scale = max_out / 255.0; break;
    case CV_16U: scale = max_out / 65535.0; break;
    case CV_32F:
    case CV_64F: scale = max_out; break;
    default: throw InvalidArgument(fmt::format("unsupported image depth {}", rgb.depth()), "image");
  }
  if (rgb.depth() == depth) return rgb;  // already encodable: no copy (a 16384^2 RGBA preview is 1 GiB)
  rgb.convertTo(scaled, depth, scale);  // saturating: clamps to [0, max]
  return scaled;
}

cv::Mat applyChannelOptions(const cv::Mat& rgb_in, const ImageReadOptions& options,
                            const fs::path& subject) {
  cv::Mat rgb = rgb_in;
  if (rgb.channels() == 2) {  // gray + alpha
    std::vector<cv::Mat> ga;
    cv::split(rgb, ga);
    if (options.keep_alpha) {
      cv::merge(std::vector<cv::Mat>{ga[0], ga[0], ga[0], ga[1]}, rgb);
    } else {
      rgb = ga[0];
    }
  }
  if (!options.keep_alpha && rgb.channels() == 4) cv::cvtColor(rgb, rgb, cv::COLOR_RGBA2RGB);
  const int n = rgb.channels();
  RETEX_CHECK_INPUT(n == 1 || n == 3 || n == 4, subject.string(),
                    "unsupported channel count {} (expected 1, 3 or 4)", n);
  const int want = options.channels;
  if (want == 0 || want == n) return rgb;
  cv::Mat out;
  if (want == 1) cv::cvtColor(rgb, out, n == 3 ? cv::COLOR_RGB2GRAY : cv::COLOR_RGBA2GRAY);
  if (want == 3) cv::cvtColor(rgb, out, n == 1 ? cv::COLOR_GRAY2RGB : cv::COLOR_RGBA2RGB);
  if (want == 4) cv::cvtColor(rgb, out, n == 1 ? cv::COLOR_GRAY2RGBA : cv::COLOR_RGB2RGBA);
  return out;
}

}  // namespace detail

cv::Mat decodeImage(std::string_view bytes, const fs::path& subject, const ImageReadOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!bytes.empty(), subject.string(), "empty image data");
  const Format format = sniff(bytes);
  checkComplete(bytes, format, subject);
  cv::Mat decoded;
  switch (format) {
    case Format::Png: decoded = detail::decodePng(bytes, subject); break;
    case Format::Jpeg: decoded = detail::decodeJpeg(bytes, subject); break;  // EXIF orientation applied
    case Format::Tiff: decoded = detail::decodeTiff(bytes, subject); break;
    case Format::Exr:
      throw InvalidInput("OpenEXR data can only be read from a file (readImage)", subject.string());
    case Format::Other: throw InvalidInput("not a recognised image file (PNG, JPEG, TIFF or OpenEXR)", subject.string());
  }
  RETEX_CHECK_INPUT(!decoded.empty(), subject.string(), "corrupt or unsupported image file");
  const int n = decoded.channels();
  RETEX_CHECK_INPUT(n >= 1 && n <= 4, subject.string(), "unsupported channel count {}", n);
  return detail::applyChannelOptions(detail::toFloatRgb(decoded), options, subject);
}

cv::Mat readImage(const fs::path& path, const ImageReadOptions& options) {
  options.check();
  const std::string bytes = detail::readInputFile(path);
  if (sniff(bytes) == Format::Exr) return detail::applyChannelOptions(fromExr(path), options, path);
  return decodeImage(bytes, path, options);
}

void writeImage(const fs::path& path, const cv::Mat& image, const ImageWriteOptions& options) {
  options.check();
  if (image.empty()) throw InvalidArgument("cannot write an empty image", path.string());
  const int n = image.channels();
  if (n != 1 && n != 3 && n != 4) {
    throw InvalidArgument(fmt::format("cannot write an image with {} channels (expected 1, 3 or 4)", n),
                          path.string());
  }
  const int depth = image.depth();
  if (depth != CV_8U && depth != CV_16U && depth != CV_32F && depth != CV_64F) {
    throw InvalidArgument(fmt::format("cannot write image depth {} (expected 8U, 16U or 32F)", depth),
                          path.string());
  }

  const std::string ext = detail::lowerExtension(path);
  if (ext == ".exr") {
    cv::Mat f;
    image.convertTo(f, CV_32F, depth == CV_8U ? 1.0 / 255 : depth == CV_16U ? 1.0 / 65535 : 1.0);
    static const std::vector<std::string> kNames[5] = {
        {}, {"Y"}, {}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
    writeExr(path, f, kNames[n]);
    return;
  }

  const bool jpeg = ext == ".jpg" || ext == ".jpeg";
  const bool tiff = ext == ".tif" || ext == ".tiff";
  if (ext != ".png" && !jpeg && !tiff) {
    throw InvalidInput(fmt::format("unsupported image extension '{}' (use .png, .jpg, .tif or .exr)",
                                   path.extension().string()),
                       path.string());
  }
  cv::Mat src = image;
  if (jpeg && n == 4) {
    log().warn("JPEG has no alpha channel; dropping it for {}", path.string());
    cv::cvtColor(image, src, cv::COLOR_RGBA2RGB);
  }
  const cv::Mat encodable = detail::toEncodable(src, !jpeg && options.sixteen_bit ? CV_16U : CV_8U);
  const std::string bytes = jpeg ? detail::encodeJpeg(encodable, options.jpeg_quality, path)
                            : tiff ? detail::encodeTiff(encodable, path)
                                   : detail::encodePng(encodable, options.png_compression, path);
  writeFileAtomic(path, bytes);
}

cv::Mat readMask(const fs::path& path) {
  const cv::Mat image = readImage(path);
  cv::Mat plane;
  if (image.channels() == 4) {
    cv::Mat alpha;
    cv::extractChannel(image, alpha, 3);
    double lo = 0, hi = 0;
    cv::minMaxLoc(alpha, &lo, &hi);
    if (lo != hi) {
      plane = alpha;
    } else {
      cv::cvtColor(image, plane, cv::COLOR_RGBA2GRAY);
    }
  } else if (image.channels() == 3) {
    cv::cvtColor(image, plane, cv::COLOR_RGB2GRAY);
  } else {
    plane = image;
  }
  cv::Mat mask = plane > 0.5f;  // CV_8UC1, 0 / 255; NaN compares false
  RETEX_CHECK_INPUT(cv::countNonZero(mask) > 0, path.string(), "mask is empty (no pixel above 0.5)");
  return mask;
}

}  // namespace retex::io
