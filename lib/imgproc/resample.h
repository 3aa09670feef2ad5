#pragma once
// Bilinear resampling by a coordinate map: the base of texture mapping.
// map: CV_32FC2 (device: 2 channels), map(x, y) = (sx, sy) in source pixels with
// pixel centres at integer coordinates (cv::remap's convention). A NaN/inf entry
// means "no sample here" and yields the border value whatever the border mode.
#include "cl/device_image.h"

namespace retex {

enum class Border { Constant = 0, Replicate = 1, Reflect101 = 2 };

struct RemapOptions {
  Border border = Border::Constant;     // what lies outside the source image
  cv::Scalar border_value{0, 0, 0, 0};  // value for Border::Constant and for non-finite map entries
  void check() const;
};

// dst has the map's size and the source's channel count.
cl::DeviceImage remapBilinear(const cl::DeviceImage& src, const cl::DeviceImage& map, const RemapOptions& options = {});

namespace ref {
cv::Mat remapBilinear(const cv::Mat& src, const cv::Mat& map, const RemapOptions& options = {});
}  // namespace ref

}  // namespace retex
