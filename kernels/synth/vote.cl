// Voting (M-step of texture optimization, Kwatra et al. 2005; Wexler et al. 2007):
// every output pixel p becomes the weighted average of the source pixels that the
// overlapping patches of the NNF put at p. A target patch centred at q = p - d
// (d in [-R, R]^2, q inside the target and matched) with source centre m(q) votes
// for source pixel m(q) + d with the robust weight of its patch
//   w(q) = (1 + dist(q) * dist_scale) ^ (-weight_power)
// (Kwatra's |z - x|^(r-2) with r = 0.8 is weight_power = 0.6 on the squared distance,
// offset by 1 so a perfect match does not take all the weight; 0 = plain average).
// em_weights computes w once per patch, em_vote sums. Pixels outside the vote mask,
// and pixels no matched patch covers, keep `base`.
// Summation order: dy outer, dx inner, both from -R to R (the twin does the same).
// Twin: lib/synth/vote_ref.cpp.
//
// Defines: CH (channels of source / base / out, 1..4).

#pragma OPENCL FP_CONTRACT OFF

#ifndef CH
#define CH 3
#endif

#if CH == 1
#define VT float
#define VLOAD(p) ((p)[0])
#define VSTORE(v, p) ((p)[0] = (v))
#elif CH == 2
#define VT float2
#define VLOAD(p) vload2(0, p)
#define VSTORE(v, p) vstore2(v, 0, p)
#elif CH == 3
#define VT float3
#define VLOAD(p) vload3(0, p)
#define VSTORE(v, p) vstore3(v, 0, p)
#else
#define VT float4
#define VLOAD(p) vload4(0, p)
#define VSTORE(v, p) vstore4(v, 0, p)
#endif

// w[i] = weight of target pixel i's patch, 0 where unmatched.
__kernel void em_weights(__global const int2* match, __global const float* dist, int n, float weight_power,
                         float dist_scale, __global float* w) {
  const int i = get_global_id(0);
  if (i >= n) return;
  if (match[i].x < 0) {
    w[i] = 0.0f;
    return;
  }
  w[i] = weight_power == 0.0f ? 1.0f : pow(1.0f + dist[i] * dist_scale, -weight_power);
}

__kernel void em_vote(__global const float* src, int sw, int sh, __global const int2* match,
                      __global const float* weight, int tw, int th, int patch_size, __global const uchar* vmask,
                      int use_vmask, __global const float* base, __global float* out) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= tw || y >= th) return;
  const size_t i = (size_t)y * tw + x;
  if (use_vmask && vmask[i] == 0) {
    VSTORE(VLOAD(base + i * CH), out + i * CH);
    return;
  }
  const int r = patch_size / 2;
  VT acc = (VT)(0.0f);
  float wsum = 0.0f;
  for (int dy = -r; dy <= r; ++dy) {
    const int qy = y - dy;
    if (qy < 0 || qy >= th) continue;
    for (int dx = -r; dx <= r; ++dx) {
      const int qx = x - dx;
      if (qx < 0 || qx >= tw) continue;
      const size_t q = (size_t)qy * tw + qx;
      const float w = weight[q];
      if (w == 0.0f) continue;
      const int2 m = match[q];
      const int sx = m.x + dx, sy = m.y + dy;
      if (sx < 0 || sy < 0 || sx >= sw || sy >= sh) continue;
      acc += w * VLOAD(src + ((size_t)sy * sw + sx) * CH);
      wsum += w;
    }
  }
  VSTORE(wsum > 0.0f ? acc / wsum : VLOAD(base + i * CH), out + i * CH);
}
