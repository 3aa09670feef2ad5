// Per-pixel colour conversions on CH = 3 or 4 channel images (a 4th channel, alpha,
// passes through). RGB is sRGB-encoded in [0, 1] unless LINEAR_RGB is defined.
//   CIELab: D65 white, L in [0, 100], a/b about [-128, 127] (cv::COLOR_RGB2Lab for float).
//   YCbCr: ITU-R BT.601 full range as in JPEG/JFIF, all three in [0, 1] (Cb, Cr centred at 0.5),
//          channel order Y, Cb, Cr (OpenCV's COLOR_RGB2YCrCb stores Y, Cr, Cb).
// Twin: lib/imgproc/color_ref.cpp.
#include "common/image.clh"
#include "common/math.clh"

#define LAB_XN 0.950456f
#define LAB_ZN 1.088754f
#define LAB_EPS 0.008856451679f  /* (6/29)^3 */
#define LAB_KAPPA 7.787037037f   /* (29/6)^2 / 3 */

inline float srgb_to_linear(float c) {
#ifdef LINEAR_RGB
  return c;
#else
  return c <= 0.04045f ? c / 12.92f : rt_powr((c + 0.055f) / 1.055f, 2.4f);
#endif
}

inline float linear_to_srgb(float c) {
#ifdef LINEAR_RGB
  return c;
#else
  return c <= 0.0031308f ? 12.92f * c : 1.055f * rt_powr(c, 1.0f / 2.4f) - 0.055f;
#endif
}

inline float lab_f(float t) { return t > LAB_EPS ? rt_cbrt(t) : LAB_KAPPA * t + 4.0f / 29.0f; }
inline float lab_finv(float f) { return f > 6.0f / 29.0f ? f * f * f : (f - 4.0f / 29.0f) / LAB_KAPPA; }

__kernel void rgb_to_lab(__global const float* src, __global float* dst, int w, int h) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  float4 p = load_px(src, w, x, y);
  const float r = srgb_to_linear(p.x), g = srgb_to_linear(p.y), b = srgb_to_linear(p.z);
  const float X = (0.412453f * r + 0.357580f * g + 0.180423f * b) / LAB_XN;
  const float Y = 0.212671f * r + 0.715160f * g + 0.072169f * b;
  const float Z = (0.019334f * r + 0.119193f * g + 0.950227f * b) / LAB_ZN;
  const float fx = lab_f(X), fy = lab_f(Y), fz = lab_f(Z);
  p.x = 116.0f * fy - 16.0f;
  p.y = 500.0f * (fx - fy);
  p.z = 200.0f * (fy - fz);
  store_px(dst, w, x, y, p);
}

__kernel void lab_to_rgb(__global const float* src, __global float* dst, int w, int h) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  float4 p = load_px(src, w, x, y);
  const float fy = (p.x + 16.0f) / 116.0f;
  const float fx = fy + p.y / 500.0f, fz = fy - p.z / 200.0f;
  const float X = lab_finv(fx) * LAB_XN, Y = lab_finv(fy), Z = lab_finv(fz) * LAB_ZN;
  const float r = 3.240479f * X - 1.537150f * Y - 0.498535f * Z;
  const float g = -0.969256f * X + 1.875992f * Y + 0.041556f * Z;
  const float b = 0.055648f * X - 0.204043f * Y + 1.057311f * Z;
  p.x = linear_to_srgb(clamp(r, 0.0f, 1.0f));
  p.y = linear_to_srgb(clamp(g, 0.0f, 1.0f));
  p.z = linear_to_srgb(clamp(b, 0.0f, 1.0f));
  store_px(dst, w, x, y, p);
}

__kernel void rgb_to_ycbcr(__global const float* src, __global float* dst, int w, int h) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  float4 p = load_px(src, w, x, y);
  const float Y = 0.299f * p.x + 0.587f * p.y + 0.114f * p.z;
  const float cb = 0.5f + (p.z - Y) / 1.772f;
  const float cr = 0.5f + (p.x - Y) / 1.402f;
  p.x = Y;
  p.y = cb;
  p.z = cr;
  store_px(dst, w, x, y, p);
}

__kernel void ycbcr_to_rgb(__global const float* src, __global float* dst, int w, int h) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  float4 p = load_px(src, w, x, y);
  const float Y = p.x, cb = p.y - 0.5f, cr = p.z - 0.5f;
  const float r = Y + 1.402f * cr;
  const float b = Y + 1.772f * cb;
  const float g = (Y - 0.299f * r - 0.114f * b) / 0.587f;
  p.x = r;
  p.y = g;
  p.z = b;
  store_px(dst, w, x, y, p);
}
