// Bilinear resampling of src at the coordinates of a map: dst(x, y) = src(map(x, y)),
// map holding (sx, sy) per pixel in src pixel units with pixel centres at integers
// (cv::remap's convention). A non-finite coordinate marks "no sample": border value.
// BORDER: 0 constant (value `border`), 1 replicate, 2 reflect-101.
// Twin: lib/imgproc/resample_ref.cpp.
#include "common/image.clh"

#ifndef BORDER
#define BORDER 0
#endif

inline float4 fetch(__global const float* src, int sw, int sh, int x, int y, float4 border) {
#if BORDER == 0
  if (x < 0 || y < 0 || x >= sw || y >= sh) return border;
#elif BORDER == 1
  x = clamp_index(x, sw);
  y = clamp_index(y, sh);
#else
  x = reflect101(x, sw);
  y = reflect101(y, sh);
#endif
  return load_px(src, sw, x, y);
}

__kernel void remap_bilinear(__global const float* src, int sw, int sh, __global const float* map,
                             __global float* dst, int dw, int dh, float4 border) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= dw || y >= dh) return;
  const size_t m = ((size_t)y * dw + x) * 2;
  const float mx = map[m], my = map[m + 1];
  float4 v = border;
  // Coordinates far outside the image behave as outside (and avoid int overflow).
  if (isfinite(mx) && isfinite(my) && fabs(mx) < 1.0e7f && fabs(my) < 1.0e7f) {
    const float fx0 = floor(mx), fy0 = floor(my);
    const int x0 = (int)fx0, y0 = (int)fy0;
    const float ax = mx - fx0, ay = my - fy0;
    const float4 p00 = fetch(src, sw, sh, x0, y0, border), p10 = fetch(src, sw, sh, x0 + 1, y0, border);
    const float4 p01 = fetch(src, sw, sh, x0, y0 + 1, border), p11 = fetch(src, sw, sh, x0 + 1, y0 + 1, border);
    v = (p00 * (1.0f - ax) + p10 * ax) * (1.0f - ay) + (p01 * (1.0f - ax) + p11 * ax) * ay;
  }
  store_px(dst, dw, x, y, v);
}
