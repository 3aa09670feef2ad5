#pragma once
// A 2D float image on the device: width x height pixels of 1-4 interleaved float
// channels, rows tightly packed (index (y*width + x)*channels + c). Kernels get the
// channel count as the CH define and the size as arguments.
#include <opencv2/core.hpp>

#include "cl/buffer.h"

namespace retex::cl {

class DeviceImage {
 public:
  DeviceImage() = default;
  DeviceImage(Context& ctx, int width, int height, int channels);

  // Uploads a CV_8U / CV_16U (scaled to [0,1]) or CV_32F / CV_64F Mat of 1-4 channels.
  // Throws InvalidInput for an empty Mat or an unsupported channel count.
  static DeviceImage upload(Context& ctx, const cv::Mat& mat);
  void write(const cv::Mat& mat);  // same size and channels required; converts like upload
  cv::Mat download() const;        // CV_32FC(channels)

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  std::size_t pixels() const { return static_cast<std::size_t>(width_) * height_; }
  std::size_t bytes() const { return buffer_.bytes(); }
  bool empty() const { return buffer_.empty(); }
  cv::Size size() const { return {width_, height_}; }
  Buffer& buffer() { return buffer_; }
  const Buffer& buffer() const { return buffer_; }
  Context& context() const { return buffer_.context(); }

 private:
  Buffer buffer_;
  int width_ = 0, height_ = 0, channels_ = 0;
};

// Converts any supported Mat to contiguous CV_32FC(n) (8-bit /255, 16-bit /65535).
cv::Mat toFloatMat(const cv::Mat& mat);

}  // namespace retex::cl
