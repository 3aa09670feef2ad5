// Gaussian pyramid steps with the 5-tap binomial filter [1 4 6 4 1]/16 and
// reflect-101 borders (the same definition as cv::pyrDown / cv::pyrUp).
// Twin: lib/imgproc/pyramid_ref.cpp.
#include "common/image.clh"

__constant float kTap[5] = {1.0f / 16, 4.0f / 16, 6.0f / 16, 4.0f / 16, 1.0f / 16};

// dst (dw x dh, dw = (sw+1)/2, dh = (sh+1)/2) = blur(src) sampled at even pixels.
__kernel void pyr_down(__global const float* src, int sw, int sh, __global float* dst, int dw, int dh) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= dw || y >= dh) return;
  // Border handling once per pixel (10 index computations), not once per tap (50).
  int xs[5], ys[5];
  for (int i = 0; i < 5; ++i) {
    xs[i] = reflect101(2 * x + i - 2, sw);
    ys[i] = reflect101(2 * y + i - 2, sh);
  }
  float4 acc = (float4)(0.0f);
  for (int j = 0; j < 5; ++j) {
    float4 row = (float4)(0.0f);
    for (int i = 0; i < 5; ++i) row += kTap[i] * load_px(src, sw, xs[i], ys[j]);
    acc += kTap[j] * row;
  }
  store_px(dst, dw, x, y, acc);
}

// dst (dw x dh, |dw - 2 sw| <= 1, |dh - 2 sh| <= 1) = 4 * blur(zero-interleaved src):
// output pixel x takes the source pixels k with 2k = x + i (i in -2..2), weight 2*kTap,
// k reflected (reflect-101) into the source.
__kernel void pyr_up(__global const float* src, int sw, int sh, __global float* dst, int dw, int dh) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= dw || y >= dh) return;
  float4 acc = (float4)(0.0f);
  for (int j = -2; j <= 2; ++j) {
    if (((y + j) & 1) != 0) continue;
    const int sy = reflect101((y + j) / 2, sh);  // y + j is even: exact division
    float4 row = (float4)(0.0f);
    for (int i = -2; i <= 2; ++i) {
      if (((x + i) & 1) != 0) continue;
      row += kTap[i + 2] * load_px(src, sw, reflect101((x + i) / 2, sw), sy);
    }
    acc += kTap[j + 2] * row;
  }
  store_px(dst, dw, x, y, 4.0f * acc);
}
