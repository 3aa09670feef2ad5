// C++ twin of kernels/imgproc/pyramid.cl: the same definitions, one pixel at a time.
#include "imgproc/border.h"
#include "imgproc/pyramid.h"

namespace retex {
namespace ref {

namespace {
constexpr float kTap[5] = {1.0f / 16, 4.0f / 16, 6.0f / 16, 4.0f / 16, 1.0f / 16};

void requireFloat(const cv::Mat& m) {
  RETEX_CHECK_INPUT(!m.empty() && m.depth() == CV_32F && m.channels() <= 4, "image",
                    "expected a non-empty CV_32F image with 1-4 channels");
}
}  // namespace

cv::Mat pyrDown(const cv::Mat& src) {
  requireFloat(src);
  const int ch = src.channels(), sw = src.cols, sh = src.rows;
  cv::Size d = pyrDownSize(src.size());
  cv::Mat dst(d, src.type());
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      float acc[4] = {0, 0, 0, 0};
      for (int j = -2; j <= 2; ++j) {
        const float* row = src.ptr<float>(reflect101(2 * y + j, sh));
        float r[4] = {0, 0, 0, 0};
        for (int i = -2; i <= 2; ++i) {
          const float* p = row + reflect101(2 * x + i, sw) * ch;
          for (int c = 0; c < ch; ++c) r[c] += kTap[i + 2] * p[c];
        }
        for (int c = 0; c < ch; ++c) acc[c] += kTap[j + 2] * r[c];
      }
      float* out = dst.ptr<float>(y) + x * ch;
      for (int c = 0; c < ch; ++c) out[c] = acc[c];
    }
  return dst;
}

cv::Mat pyrUp(const cv::Mat& src, cv::Size dst_size) {
  requireFloat(src);
  if (dst_size.area() == 0) dst_size = {2 * src.cols, 2 * src.rows};
  checkPyrUpSize(src.size(), dst_size);
  const int ch = src.channels(), sw = src.cols, sh = src.rows;
  cv::Mat dst(dst_size, src.type());
  for (int y = 0; y < dst_size.height; ++y)
    for (int x = 0; x < dst_size.width; ++x) {
      float acc[4] = {0, 0, 0, 0};
      for (int j = -2; j <= 2; ++j) {
        if ((y + j) & 1) continue;
        const float* row = src.ptr<float>(reflect101((y + j) / 2, sh));
        float r[4] = {0, 0, 0, 0};
        for (int i = -2; i <= 2; ++i) {
          if ((x + i) & 1) continue;
          const float* p = row + reflect101((x + i) / 2, sw) * ch;
          for (int c = 0; c < ch; ++c) r[c] += kTap[i + 2] * p[c];
        }
        for (int c = 0; c < ch; ++c) acc[c] += kTap[j + 2] * r[c];
      }
      float* out = dst.ptr<float>(y) + x * ch;
      for (int c = 0; c < ch; ++c) out[c] = 4.0f * acc[c];
    }
  return dst;
}

std::vector<cv::Mat> gaussianPyramid(const cv::Mat& image, const PyramidOptions& options) {
  int n = pyramidLevelCount(image.size(), options);
  std::vector<cv::Mat> levels{image};
  for (int i = 1; i < n; ++i) levels.push_back(pyrDown(levels.back()));
  return levels;
}

}  // namespace ref
}  // namespace retex
