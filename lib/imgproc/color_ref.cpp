// C++ twin of kernels/imgproc/color.cl (same constants, float arithmetic).
#include <algorithm>
#include <cmath>

#include "imgproc/color.h"

namespace retex::ref {

namespace {
constexpr float kXn = 0.950456f, kZn = 1.088754f, kEps = 0.008856451679f, kKappa = 7.787037037f;

float toLinear(float c, bool linear) { return linear ? c : srgbDecode(c); }
float toSrgb(float c, bool linear) { return linear ? c : srgbEncode(c); }
float labF(float t) { return t > kEps ? std::cbrt(t) : kKappa * t + 4.0f / 29.0f; }
float labFinv(float f) { return f > 6.0f / 29.0f ? f * f * f : (f - 4.0f / 29.0f) / kKappa; }

void convertPixel(const float* in, float* out, ColorConversion conv, bool linear) {
  switch (conv) {
    case ColorConversion::RgbToLab: {
      const float r = toLinear(in[0], linear), g = toLinear(in[1], linear), b = toLinear(in[2], linear);
      const float X = (0.412453f * r + 0.357580f * g + 0.180423f * b) / kXn;
      const float Y = 0.212671f * r + 0.715160f * g + 0.072169f * b;
      const float Z = (0.019334f * r + 0.119193f * g + 0.950227f * b) / kZn;
      const float fx = labF(X), fy = labF(Y), fz = labF(Z);
      out[0] = 116.0f * fy - 16.0f;
      out[1] = 500.0f * (fx - fy);
      out[2] = 200.0f * (fy - fz);
      break;
    }
    case ColorConversion::LabToRgb: {
      const float fy = (in[0] + 16.0f) / 116.0f, fx = fy + in[1] / 500.0f, fz = fy - in[2] / 200.0f;
      const float X = labFinv(fx) * kXn, Y = labFinv(fy), Z = labFinv(fz) * kZn;
      const float r = 3.240479f * X - 1.537150f * Y - 0.498535f * Z;
      const float g = -0.969256f * X + 1.875992f * Y + 0.041556f * Z;
      const float b = 0.055648f * X - 0.204043f * Y + 1.057311f * Z;
      out[0] = toSrgb(std::clamp(r, 0.0f, 1.0f), linear);
      out[1] = toSrgb(std::clamp(g, 0.0f, 1.0f), linear);
      out[2] = toSrgb(std::clamp(b, 0.0f, 1.0f), linear);
      break;
    }
    case ColorConversion::RgbToYCbCr: {
      const float Y = 0.299f * in[0] + 0.587f * in[1] + 0.114f * in[2];
      out[0] = Y;
      out[1] = 0.5f + (in[2] - Y) / 1.772f;
      out[2] = 0.5f + (in[0] - Y) / 1.402f;
      break;
    }
    case ColorConversion::YCbCrToRgb: {
      const float Y = in[0], cb = in[1] - 0.5f, cr = in[2] - 0.5f;
      const float r = Y + 1.402f * cr, b = Y + 1.772f * cb;
      out[0] = r;
      out[1] = (Y - 0.299f * r - 0.114f * b) / 0.587f;
      out[2] = b;
      break;
    }
  }
}
}  // namespace

cv::Mat convertColor(const cv::Mat& src, ColorConversion conversion, const ColorOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!src.empty() && src.depth() == CV_32F && (src.channels() == 3 || src.channels() == 4), "image",
                    "colour conversion needs a CV_32F image with 3 or 4 channels");
  const int ch = src.channels();
  cv::Mat dst(src.size(), src.type());
  for (int y = 0; y < src.rows; ++y) {
    const float* in = src.ptr<float>(y);
    float* out = dst.ptr<float>(y);
    for (int x = 0; x < src.cols; ++x, in += ch, out += ch) {
      convertPixel(in, out, conversion, options.linear_rgb);
      if (ch == 4) out[3] = in[3];
    }
  }
  return dst;
}

}  // namespace retex::ref
