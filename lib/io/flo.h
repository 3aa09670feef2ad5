#pragma once
// Middlebury .flo optical-flow files: "PIEH" (float 202021.25, little-endian), int32 width,
// int32 height, then width*height (u, v) float32 pairs, row-major.
#include <filesystem>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

namespace retex::io {

namespace fs = std::filesystem;

// Largest side and pixel count a .flo may declare (larger is rejected as corrupt).
inline constexpr int kFloMaxSide = 1 << 15;
inline constexpr long long kFloMaxPixels = 1LL << 28;

// Reads a .flo file as CV_32FC2. Throws InvalidInput for a missing or empty file, a bad
// magic, a non-positive or absurd size, or a file shorter (or longer) than its size says.
cv::Mat readFlo(const fs::path& path);
// The same from bytes in memory (`subject` names them in errors).
cv::Mat decodeFlo(std::string_view bytes, const std::string& subject);
// Encodes CV_32FC2 (CV_64FC2 converted) as .flo bytes; writeFlo writes them atomically.
std::string encodeFlo(const cv::Mat& flow);
void writeFlo(const fs::path& path, const cv::Mat& flow);

// Flow as OpenEXR with FLOAT channels "u" and "v" (lib/io/exr); readFlowExr reads them by name.
void writeFlowExr(const fs::path& path, const cv::Mat& flow);
cv::Mat readFlowExr(const fs::path& path);

}  // namespace retex::io
