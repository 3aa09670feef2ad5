#include "imgproc/pyramid.h"

#include <algorithm>
#include <string>

namespace retex {

void PyramidOptions::check() const {
  RETEX_CHECK_ARG(levels >= 0 && levels <= 32, "levels", "pyramid levels must be in [0, 32], got {}", levels);
  RETEX_CHECK_ARG(min_size >= 1, "min_size", "pyramid min_size must be >= 1, got {}", min_size);
}

cv::Size pyrDownSize(cv::Size s) { return {(s.width + 1) / 2, (s.height + 1) / 2}; }

int pyramidLevelCount(cv::Size size, const PyramidOptions& options) {
  options.check();
  if (options.levels > 0) return options.levels;
  int n = 1;
  cv::Size s = size;
  while (true) {
    cv::Size next = pyrDownSize(s);
    if (std::min(next.width, next.height) < options.min_size || next == s) break;
    s = next;
    ++n;
  }
  return n;
}

static cl::Defines channelDefines(const cl::DeviceImage& img) { return {{"CH", std::to_string(img.channels())}}; }

void checkPyrUpSize(cv::Size src, cv::Size dst) {
  RETEX_CHECK_ARG(std::abs(dst.width - 2 * src.width) <= 1 && std::abs(dst.height - 2 * src.height) <= 1 &&
                      dst.width > 0 && dst.height > 0,
                  "dst_size", "pyrUp target {}x{} must be within 1 pixel of twice {}x{}", dst.width, dst.height,
                  src.width, src.height);
}

cl::DeviceImage pyrDown(const cl::DeviceImage& src) {
  cl::Context& ctx = src.context();
  const cv::Size d = pyrDownSize(src.size());
  const int sw = src.width(), sh = src.height();
  cl::DeviceImage tmp(ctx, d.width, sh, src.channels());
  cl::DeviceImage dst(ctx, d.width, d.height, src.channels());
  auto rows = ctx.kernel("imgproc/pyramid", "pyr_down_rows", channelDefines(src));
  auto cols = ctx.kernel("imgproc/pyramid", "pyr_down_cols", channelDefines(src));
  ctx.run(rows, {size_t(d.width), size_t(sh)}, src, sw, sh, tmp, d.width);
  ctx.run(cols, {size_t(d.width), size_t(d.height)}, tmp, d.width, sh, dst, d.height);
  return dst;
}

cl::DeviceImage pyrUp(const cl::DeviceImage& src, cv::Size dst_size) {
  cl::Context& ctx = src.context();
  if (dst_size.area() == 0) dst_size = {2 * src.width(), 2 * src.height()};
  checkPyrUpSize(src.size(), dst_size);
  const int sw = src.width(), sh = src.height(), dw = dst_size.width, dh = dst_size.height;
  cl::DeviceImage tmp(ctx, dw, sh, src.channels());
  cl::DeviceImage dst(ctx, dw, dh, src.channels());
  auto rows = ctx.kernel("imgproc/pyramid", "pyr_up_rows", channelDefines(src));
  auto cols = ctx.kernel("imgproc/pyramid", "pyr_up_cols", channelDefines(src));
  ctx.run(rows, {size_t(dw), size_t(sh)}, src, sw, sh, tmp, dw);
  ctx.run(cols, {size_t(dw), size_t(dh)}, tmp, dw, sh, dst, dh);
  return dst;
}

std::vector<cl::DeviceImage> gaussianPyramid(const cl::DeviceImage& image, const PyramidOptions& options) {
  int n = pyramidLevelCount(image.size(), options);
  std::vector<cl::DeviceImage> levels{image};
  for (int i = 1; i < n; ++i) levels.push_back(pyrDown(levels.back()));
  return levels;
}

}  // namespace retex
