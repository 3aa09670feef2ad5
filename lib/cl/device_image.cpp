#include "cl/device_image.h"

namespace retex::cl {

cv::Mat toFloatMat(const cv::Mat& mat) {
  RETEX_CHECK_INPUT(!mat.empty(), "image", "image is empty");
  int ch = mat.channels();
  RETEX_CHECK_INPUT(ch >= 1 && ch <= 4, "image", "images must have 1-4 channels, got {}", ch);
  cv::Mat out;
  switch (mat.depth()) {
    case CV_8U: mat.convertTo(out, CV_32F, 1.0 / 255.0); break;
    case CV_16U: mat.convertTo(out, CV_32F, 1.0 / 65535.0); break;
    case CV_32F: out = mat.isContinuous() ? mat : mat.clone(); break;
    default: mat.convertTo(out, CV_32F); break;
  }
  if (!out.isContinuous()) out = out.clone();
  return out;
}

DeviceImage::DeviceImage(Context& ctx, int width, int height, int channels)
    : width_(width), height_(height), channels_(channels) {
  RETEX_CHECK_INPUT(width > 0 && height > 0, "image", "image size must be positive, got {}x{}", width, height);
  RETEX_CHECK_INPUT(channels >= 1 && channels <= 4, "image", "images must have 1-4 channels, got {}", channels);
  buffer_ = Buffer(ctx, static_cast<std::size_t>(width) * height * channels * sizeof(float));
}

DeviceImage DeviceImage::upload(Context& ctx, const cv::Mat& mat) {
  cv::Mat f = toFloatMat(mat);
  DeviceImage img(ctx, f.cols, f.rows, f.channels());
  img.buffer_.write(f.data, img.bytes());
  return img;
}

void DeviceImage::write(const cv::Mat& mat) {
  cv::Mat f = toFloatMat(mat);
  RETEX_CHECK(f.cols == width_ && f.rows == height_ && f.channels() == channels_,
              "DeviceImage::write: {}x{}x{} into {}x{}x{}", f.cols, f.rows, f.channels(), width_, height_, channels_);
  buffer_.write(f.data, bytes());
}

cv::Mat DeviceImage::download() const {
  cv::Mat out(height_, width_, CV_32FC(channels_));
  buffer_.read(out.data, bytes());
  return out;
}

}  // namespace retex::cl
