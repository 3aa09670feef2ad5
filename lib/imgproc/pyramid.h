#pragma once
// Gaussian pyramids: the base of every multi-scale stage (synthesis, multigrid,
// flow). 5-tap binomial filter, reflect-101 borders, as cv::pyrDown / cv::pyrUp.
#include <vector>

#include "cl/device_image.h"

namespace retex {

struct PyramidOptions {
  int levels = 0;    // number of levels including the input; 0 = halve until min_size is reached
  int min_size = 8;  // with levels == 0: stop before the smaller side drops below this (pixels, >= 1)
  void check() const;
};

// Number of levels `options` gives for an image of `size`.
int pyramidLevelCount(cv::Size size, const PyramidOptions& options);
// Throws InvalidArgument unless each side of `dst` is within 1 of twice `src`'s.
void checkPyrUpSize(cv::Size src, cv::Size dst);
// Size of pyrDown's output: ((w + 1) / 2, (h + 1) / 2).
cv::Size pyrDownSize(cv::Size size);

// One reduction step on the device: blur with [1 4 6 4 1]/16 (both axes), keep even pixels.
// Runs as two separable launches (rows, then columns) through a temporary image.
cl::DeviceImage pyrDown(const cl::DeviceImage& src);
// One expansion step to `dst_size` (default 2x; each side within 1 of 2x the source).
cl::DeviceImage pyrUp(const cl::DeviceImage& src, cv::Size dst_size = {});
// Level 0 = the input (shared, not copied), level i+1 = pyrDown(level i).
std::vector<cl::DeviceImage> gaussianPyramid(const cl::DeviceImage& image, const PyramidOptions& options = {});

namespace ref {
// C++ twins of the kernels above (same definitions, on CV_32FC1..4 Mats).
cv::Mat pyrDown(const cv::Mat& src);
cv::Mat pyrUp(const cv::Mat& src, cv::Size dst_size = {});
std::vector<cv::Mat> gaussianPyramid(const cv::Mat& image, const PyramidOptions& options = {});
}  // namespace ref

}  // namespace retex
