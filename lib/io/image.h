#pragma once
// Image files <-> cv::Mat.
//
// The project's in-memory image convention: CV_32FC1 / CV_32FC3 / CV_32FC4,
// channel order **RGB(A)** (not OpenCV's BGR), values in [0, 1] (8-bit files
// are divided by 255, 16-bit files by 65535; OpenEXR values are kept as stored).
//
// Formats come from the file name's extension: .png .jpg/.jpeg .tif/.tiff .exr
// (PNG, JPEG and TIFF through libpng, libjpeg-turbo and libtiff in lib/io/codecs.h,
// OpenEXR through lib/io/exr.h; not OpenCV's imgcodecs). Every bad input throws
// retex::InvalidInput with the path as subject; every output is written atomically.
#include <filesystem>
#include <string_view>

#include <opencv2/core.hpp>

namespace retex::io {

namespace fs = std::filesystem;

struct ImageReadOptions {
  int channels = 0;         // channels of the result: 0 = as stored (gray 1, RGB 3, RGBA 4), or force 1, 3 or 4
  bool keep_alpha = true;   // false drops a stored alpha channel before `channels` applies (RGBA -> RGB, gray+A -> gray)
  void check() const;       // throws InvalidArgument naming the field
};

struct ImageWriteOptions {
  bool sixteen_bit = false;  // PNG / TIFF: 16 bits per channel instead of 8 (ignored for JPEG and EXR)
  int jpeg_quality = 95;     // JPEG quality, 1..100
  int png_compression = 3;   // PNG zlib level, 0 (none, fastest) .. 9 (smallest)
  void check() const;        // throws InvalidArgument naming the field
};

// Reads an image as CV_32FC(n), RGB(A) order, values in [0,1] (EXR: as stored).
// Gray files give 1 channel, gray+alpha gives 4 (RGBA) unless alpha is dropped.
// JPEG EXIF orientation is applied. Throws InvalidInput for a missing, empty,
// truncated, corrupt or unrecognised file, and for an unsupported channel layout.
cv::Mat readImage(const fs::path& path, const ImageReadOptions& options = {});

// The same from image bytes in memory (PNG, JPEG or TIFF; `subject` names them in errors).
cv::Mat decodeImage(std::string_view bytes, const fs::path& subject, const ImageReadOptions& options = {});

// Writes `image` (CV_32F in [0,1] — clamped — or CV_8U / CV_16U; 1, 3 or 4 channels,
// RGB(A) order) in the format given by the extension. Float data is quantized to
// 8 bits (16 with options.sixteen_bit for PNG/TIFF); 8/16-bit data is converted when
// the output depth differs. JPEG drops an alpha channel. .exr writes float channels
// Y / R,G,B / R,G,B,A unclamped. Unknown extension -> InvalidInput; empty image or
// unsupported type -> InvalidArgument. Written atomically (temp file + rename).
void writeImage(const fs::path& path, const cv::Mat& image, const ImageWriteOptions& options = {});

// Reads a binary mask: CV_8UC1 with values 0 / 255.
// A pixel is set where alpha > 0.5 if the image has a non-constant alpha channel,
// otherwise where its luminance (or single channel) > 0.5.
// Throws InvalidInput("mask is empty") when no pixel is set.
cv::Mat readMask(const fs::path& path);

// True when `path`'s extension is one writeImage/readImage understands.
bool isImageExtension(const fs::path& path);

namespace detail {
// Converts an RGB(A)-order float/8/16-bit image to the project convention
// (CV_32F, [0,1] for integer inputs); 2 channels = gray+alpha -> RGBA.
cv::Mat toFloatRgb(const cv::Mat& rgb);
// Float [0,1] (or 8/16-bit) RGB(A) image -> 8-bit (or 16-bit, `depth`) RGB(A) for the encoders (clamped).
cv::Mat toEncodable(const cv::Mat& rgb, int depth);
// Applies ImageReadOptions' channel rules to a float RGB(A) image.
cv::Mat applyChannelOptions(const cv::Mat& rgb, const ImageReadOptions& options, const fs::path& subject);
}  // namespace detail

}  // namespace retex::io
