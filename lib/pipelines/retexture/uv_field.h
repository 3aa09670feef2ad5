#pragma once
// Stage 7: the per-pixel texture-coordinate field, saved, loaded and applied.
// A field is CV_32FC2 (u, v) in texture pixels before any texture scale: u grows to the
// right along image columns and v down along rows where the surface is unrotated; NaN
// outside the retextured region. On disk: an OpenEXR with FLOAT channels `u` and `v`.
#include <string>

#include <opencv2/core.hpp>

namespace retex::retexture {

void saveUvField(const std::string& path, const cv::Mat& field);

// Reads a field written by saveUvField; InvalidInput(subject) for a missing/corrupt file,
// missing u/v channels, another size than `size`, or no finite pixel.
cv::Mat loadUvField(const std::string& path, cv::Size size, const std::string& subject);

// Samples `texture` (CV_32FC3, tiled) at field / scale with bilinear interpolation, wrapping
// around its edges. Pixels with a NaN field come back 0 and unset in `valid` (CV_8UC1).
cv::Mat sampleTexture(const cv::Mat& texture, const cv::Mat& field, double scale, cv::Mat* valid = nullptr);

// Fraction of `roi` pixels where the field is finite.
double fieldCoverage(const cv::Mat& field, const cv::Mat& roi);

}  // namespace retex::retexture
