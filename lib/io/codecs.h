#pragma once
// Internal to lib/io: PNG (libpng), JPEG (libjpeg-turbo) and TIFF (libtiff) codecs on
// memory buffers. They replace OpenCV's imgcodecs, whose shared library pulls in GDAL and
// ~140 other libraries: loading them cost every `retex` process ~0.1 s before any work
// (measured: an OpenCL context alone 0.05 s, with imgcodecs loaded 0.15-0.19 s).
//
// Decoded images are in file order — 1 (gray), 2 (gray + alpha), 3 (RGB) or 4 (RGBA)
// channels, CV_8U or CV_16U (TIFF also CV_32F) — not OpenCV's BGR. Encoders take the
// same layout (1, 3 or 4 channels; JPEG 8-bit 1 or 3). Decoders throw InvalidInput naming
// `subject` for corrupt or unsupported data; encoders throw Error.
#include <filesystem>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

namespace retex::io::detail {

cv::Mat decodePng(std::string_view bytes, const std::filesystem::path& subject);
// Applies the EXIF orientation tag (APP1) when present.
cv::Mat decodeJpeg(std::string_view bytes, const std::filesystem::path& subject);
cv::Mat decodeTiff(std::string_view bytes, const std::filesystem::path& subject);

std::string encodePng(const cv::Mat& image, int compression, const std::filesystem::path& subject);
std::string encodeJpeg(const cv::Mat& image, int quality, const std::filesystem::path& subject);
std::string encodeTiff(const cv::Mat& image, const std::filesystem::path& subject);

// The orientation value (1-8) of an EXIF block ("Exif\0\0" + TIFF structure), 1 if absent.
int exifOrientation(std::string_view app1);
// Applies an EXIF orientation (1-8) to a decoded image.
cv::Mat orient(const cv::Mat& image, int orientation);

}  // namespace retex::io::detail
