// Coherent Point Drift E-step (Myronenko & Song 2010), 2-D points, O(M N) in two passes with
// no atomics (each work item sums in a fixed order, so the twin reproduces it):
//   cpd_denominators: per image point n, den_n = sum_m exp(-|x_n - y_m|^2 / 2 sigma2) + c
//                     and Pt1_n = 1 - c / den_n;
//   cpd_posteriors:   per render point m, P1_m = sum_n k_mn / den_n, PX_m = sum_n k_mn / den_n x_n.
// x: N float2, y: M float2 (the current transformed points). Twin: lib/pipelines/colorize/cpd_ref.cpp.

__kernel void cpd_denominators(__global const float2* x, int n, __global const float2* y, int m, float inv_2s2, float c,
                               __global float* den, __global float* pt1) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float2 xi = x[i];
  float s = 0.0f;
  for (int k = 0; k < m; ++k) {
    const float2 d = xi - y[k];
    s += exp(-(d.x * d.x + d.y * d.y) * inv_2s2);
  }
  const float t = s + c;
  den[i] = t;
  pt1[i] = t > 0.0f ? s / t : 0.0f;
}

__kernel void cpd_posteriors(__global const float2* x, int n, __global const float2* y, int m, float inv_2s2,
                             __global const float* den, __global float* p1, __global float2* px) {
  const int j = get_global_id(0);
  if (j >= m) return;
  const float2 yj = y[j];
  float s = 0.0f;
  float2 acc = (float2)(0.0f, 0.0f);
  for (int k = 0; k < n; ++k) {
    const float2 d = x[k] - yj;
    const float p = den[k] > 0.0f ? exp(-(d.x * d.x + d.y * d.y) * inv_2s2) / den[k] : 0.0f;
    s += p;
    acc += p * x[k];
  }
  p1[j] = s;
  px[j] = acc;
}
