// C++ twin of kernels/imgproc/resample.cl.
#include <cmath>

#include "imgproc/border.h"
#include "imgproc/resample.h"

namespace retex::ref {

cv::Mat remapBilinear(const cv::Mat& src, const cv::Mat& map, const RemapOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!src.empty() && src.depth() == CV_32F && src.channels() <= 4, "image",
                    "expected a non-empty CV_32F image with 1-4 channels");
  RETEX_CHECK_INPUT(!map.empty() && map.type() == CV_32FC2, "map", "a coordinate map is CV_32FC2");
  const int ch = src.channels(), sw = src.cols, sh = src.rows;
  const Border border = options.border;
  float bv[4];
  for (int c = 0; c < 4; ++c) bv[c] = static_cast<float>(options.border_value[c]);
  auto fetch = [&](int x, int y) -> const float* {
    switch (border) {
      case Border::Constant:
        if (x < 0 || y < 0 || x >= sw || y >= sh) return bv;
        break;
      case Border::Replicate:
        x = clampIndex(x, sw);
        y = clampIndex(y, sh);
        break;
      case Border::Reflect101:
        x = reflect101(x, sw);
        y = reflect101(y, sh);
        break;
    }
    return src.ptr<float>(y) + x * ch;
  };
  cv::Mat dst(map.size(), src.type());
  for (int y = 0; y < map.rows; ++y)
    for (int x = 0; x < map.cols; ++x) {
      const float mx = map.at<cv::Vec2f>(y, x)[0], my = map.at<cv::Vec2f>(y, x)[1];
      float* out = dst.ptr<float>(y) + x * ch;
      if (!(std::isfinite(mx) && std::isfinite(my) && std::fabs(mx) < 1.0e7f && std::fabs(my) < 1.0e7f)) {
        for (int c = 0; c < ch; ++c) out[c] = bv[c];
        continue;
      }
      const float fx0 = std::floor(mx), fy0 = std::floor(my);
      const int x0 = static_cast<int>(fx0), y0 = static_cast<int>(fy0);
      const float ax = mx - fx0, ay = my - fy0;
      const float *p00 = fetch(x0, y0), *p10 = fetch(x0 + 1, y0), *p01 = fetch(x0, y0 + 1),
                  *p11 = fetch(x0 + 1, y0 + 1);
      for (int c = 0; c < ch; ++c)
        out[c] = (p00[c] * (1.0f - ax) + p10[c] * ax) * (1.0f - ay) + (p01[c] * (1.0f - ax) + p11[c] * ax) * ay;
    }
  return dst;
}

}  // namespace retex::ref
