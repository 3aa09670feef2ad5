#pragma once
// Multi-channel float OpenEXR files (through the OpenEXR library, not OpenCV).
//
// Reading accepts HALF, FLOAT and UINT channels (converted to float), scanline
// and tiled files (first part of a multi-part file). Writing uses FLOAT channels
// and ZIP compression. OpenEXR stores channels sorted by name, so a file written
// with {"R","G","B"} reads back as {"B","G","R"}: look channels up by name.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace retex::io {

namespace fs = std::filesystem;

// A float image with named channels.
struct ExrImage {
  cv::Mat pixels;                     // CV_32FC(n), n = channels.size() (any n >= 1), interleaved
  std::vector<std::string> channels;  // channel names, in the file header's order (sorted by name)

  // Index of the channel called `name` (exact match), or -1 if absent.
  int channelIndex(std::string_view name) const;
  // The channel called `name` as CV_32FC1; throws InvalidInput if absent.
  cv::Mat channel(std::string_view name) const;
  int width() const { return pixels.cols; }
  int height() const { return pixels.rows; }
};

// Reads every channel of an OpenEXR file. Throws InvalidInput for a missing,
// empty, non-EXR, truncated or corrupt file, and for subsampled channels.
ExrImage readExr(const fs::path& path);

// The same from OpenEXR bytes in memory (`subject` names them in errors).
ExrImage decodeExr(std::string_view bytes, const fs::path& subject);

// Writes `pixels` (CV_32FC(n); CV_64F / CV_16F are converted) as an OpenEXR file
// with FLOAT channels named `channel_names` (n names, unique, non-empty), ZIP
// compression, atomically. Throws InvalidArgument on mismatched or bad names.
void writeExr(const fs::path& path, const cv::Mat& pixels, const std::vector<std::string>& channel_names);

// Reads a float control map with exactly `expected_channels` channels (1..4) as
// CV_32FC(expected_channels):
//  - OpenEXR: the file must have that many channels. 1 channel may have any name
//    (OpenCV writes "Y"); 3/4 channels named R,G,B(,A) or X,Y,Z(,W) come back in
//    that order, other names in header order.
//  - other images: read with readImage (values in [0,1]); an RGB image whose three
//    channels are equal counts as one channel.
// Throws InvalidInput when the channel count does not match or a value is NaN/inf.
cv::Mat readFloatMap(const fs::path& path, int expected_channels);

// True when the file name ends in .exr (any case).
bool isExrPath(const fs::path& path);

}  // namespace retex::io
