// Gaussian pyramid steps with the 5-tap binomial filter [1 4 6 4 1]/16 and
// reflect-101 borders (the same definition as cv::pyrDown / cv::pyrUp).
// Each step is separable and runs as two launches, rows then columns, through a
// temporary image: 10 taps per output pixel instead of 25, and the same sums in
// the same order as the 2D definition in the twin (results are bit-identical).
// Twin: lib/imgproc/pyramid_ref.cpp.
#include "common/image.clh"

__constant float kTap[5] = {1.0f / 16, 4.0f / 16, 6.0f / 16, 4.0f / 16, 1.0f / 16};

// Reduce, pass 1: tmp (dw x sh) = row blur of src (sw x sh) at even columns, dw = (sw + 1) / 2.
__kernel void pyr_down_rows(__global const float* src, int sw, int sh, __global float* tmp, int dw) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= dw || y >= sh) return;
  float4 acc = (float4)(0.0f);
  for (int i = 0; i < 5; ++i) acc += kTap[i] * load_px(src, sw, reflect101(2 * x + i - 2, sw), y);
  store_px(tmp, dw, x, y, acc);
}

// Reduce, pass 2: dst (dw x dh) = column blur of tmp (dw x sh) at even rows, dh = (sh + 1) / 2.
__kernel void pyr_down_cols(__global const float* tmp, int dw, int sh, __global float* dst, int dh) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= dw || y >= dh) return;
  float4 acc = (float4)(0.0f);
  for (int j = 0; j < 5; ++j) acc += kTap[j] * load_px(tmp, dw, x, reflect101(2 * y + j - 2, sh));
  store_px(dst, dw, x, y, acc);
}

// Expand = 4 * blur(zero-interleaved src): output pixel x takes the source pixels k
// with 2k = x + i (i in -2..2), weight 2 * kTap per axis, k reflected into the source.
// Pass 1: tmp (dw x sh), |dw - 2 sw| <= 1.
__kernel void pyr_up_rows(__global const float* src, int sw, int sh, __global float* tmp, int dw) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= dw || y >= sh) return;
  float4 acc = (float4)(0.0f);
  for (int i = -2; i <= 2; ++i) {
    if (((x + i) & 1) != 0) continue;
    acc += kTap[i + 2] * load_px(src, sw, reflect101((x + i) / 2, sw), y);  // x + i even: exact division
  }
  store_px(tmp, dw, x, y, 2.0f * acc);
}

// Pass 2: dst (dw x dh), |dh - 2 sh| <= 1.
__kernel void pyr_up_cols(__global const float* tmp, int dw, int sh, __global float* dst, int dh) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= dw || y >= dh) return;
  float4 acc = (float4)(0.0f);
  for (int j = -2; j <= 2; ++j) {
    if (((y + j) & 1) != 0) continue;
    acc += kTap[j + 2] * load_px(tmp, dw, x, reflect101((y + j) / 2, sh));
  }
  store_px(dst, dw, x, y, 2.0f * acc);
}
