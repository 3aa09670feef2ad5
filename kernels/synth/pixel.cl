// Parallel pixel-based synthesis (Lefebvre & Hoppe 2005 with k-coherence, Tong et al. 2002).
// Twin: lib/synth/pixel_ref.cpp (same candidates in the same order, same hash-based random
// numbers, same float operations in the same order; contraction into fma is off on both).
//
// State: S, one int2 exemplar coordinate (x, y) per target pixel, rows tightly packed.
// Exemplar arrays are indexed by the linear pixel index e = y * ew + x:
//   ex_lab   float4 CIELab (w unused)      ex_feat  DIMS floats: PCA-projected neighbourhood
//   sim      k ints: similarity set         ex_frame float2 (cos, sin) of the exemplar frame
//   ex_bin   int control bin
// Target arrays: tgt_frame float2 (cos, sin), tgt_bin int (mapped to a non-empty bin).
// Valid exemplar centres: [m, ew-1-m] x [m, eh-1-m].
// Neighbourhood: n offsets (float2, canonical frame), projection (3n x DIMS, row 3j+c),
// mean (3n).
//
// Defines: DIMS (4, 8, 12, 16), FRAMES (0/1: rotated frames), CONTROL (0/1: control bins),
// MASK (0/1: target mask tgt_mask, 1 = synthesize: pixels outside are not corrected and are
// not read: a neighbourhood sample outside the mask is taken at its mirror image through the
// centre pixel when that is inside, else at the centre; coherence candidates come only from
// neighbours inside).
#include "common/random.clh"

#pragma OPENCL FP_CONTRACT OFF

#ifndef DIMS
#define DIMS 8
#endif
#ifndef FRAMES
#define FRAMES 0
#endif
#ifndef CONTROL
#define CONTROL 0
#endif
#ifndef MASK
#define MASK 0
#endif

inline uint pixel_draw(int level, int pass, int sub, int draw) {
  return ((uint)level << 24) ^ ((uint)pass << 16) ^ ((uint)sub << 8) ^ (uint)draw;
}

inline int round_i(float v) { return (int)floor(v + 0.5f); }

// Coarsest level: random valid (bin-matching) exemplar pixels.
__kernel void pixel_init(__global int2* s, int w, int h, int ew, int eh, int m, __global const int* tgt_bin,
                         __global const int* bin_start, __global const int* bin_pixels, int block, uint seed, int level) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const uint h0 = rt_hash4(seed, (uint)x, (uint)y, pixel_draw(level, 255, 255, 0));
  const uint h1 = rt_hash4(seed, (uint)x, (uint)y, pixel_draw(level, 255, 255, 1));
  int ex, ey;
#if CONTROL
  const int b = tgt_bin[y * w + x];
  const int start = bin_start[b], count = bin_start[b + 1] - start;
  const int e = bin_pixels[start + (int)rt_below(h0, (uint)count)];
  ex = e % ew;
  ey = e / ew;
#else
  if (block > 0) {
    // Blocks of `block` pixels copied from random exemplar offsets (coherent start).
    const int bx = x / block, by = y / block;
    const uint g0 = rt_hash4(seed, (uint)bx, (uint)by, pixel_draw(level, 255, 254, 0));
    const uint g1 = rt_hash4(seed, (uint)bx, (uint)by, pixel_draw(level, 255, 254, 1));
    const int tw = min(block, ew - 2 * m), th = min(block, eh - 2 * m);
    ex = min(m + (int)rt_below(g0, (uint)(ew - 2 * m - tw + 1)) + (x - bx * block), ew - 1 - m);
    ey = min(m + (int)rt_below(g1, (uint)(eh - 2 * m - th + 1)) + (y - by * block), eh - 1 - m);
  } else {
    ex = m + (int)rt_below(h0, (uint)(ew - 2 * m));
    ey = m + (int)rt_below(h1, (uint)(eh - 2 * m));
  }
#endif
  s[y * w + x] = (int2)(ex, ey);
}

// Coordinate upsampling from the parent level plus jitter.
__kernel void pixel_upsample(__global const int2* parent, int pw_t, __global int2* s, int w, int h, int ew, int eh,
                             int m, int pew, __global const float2* pex_frame, __global const float2* ptgt_frame,
                             float jitter, uint seed, int level) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const int px = x / 2, py = y / 2;
  const int2 sp = parent[py * pw_t + px];
  int ex, ey;
#if FRAMES
  const float2 e = pex_frame[sp.y * pew + sp.x];
  const float2 t = ptgt_frame[py * pw_t + px];
  const float c = e.x * t.x + e.y * t.y, sn = e.y * t.x - e.x * t.y;
  const float ox = (float)(x - 2 * px) - 0.5f, oy = (float)(y - 2 * py) - 0.5f;
  const float rx = c * ox - sn * oy, ry = sn * ox + c * oy;
  ex = (int)floor((float)(2 * sp.x) + 0.5f + rx);
  ey = (int)floor((float)(2 * sp.y) + 0.5f + ry);
#else
  ex = 2 * sp.x + (x - 2 * px);
  ey = 2 * sp.y + (y - 2 * py);
#endif
  if (jitter > 0.0f) {
    const uint h0 = rt_hash4(seed, (uint)x, (uint)y, pixel_draw(level, 254, 0, 0));
    const uint h1 = rt_hash4(seed, (uint)x, (uint)y, pixel_draw(level, 254, 0, 1));
    const float u0 = (float)(h0 >> 8) * (1.0f / 16777216.0f), u1 = (float)(h1 >> 8) * (1.0f / 16777216.0f);
    ex += round_i(jitter * (2.0f * u0 - 1.0f));
    ey += round_i(jitter * (2.0f * u1 - 1.0f));
  }
  s[y * w + x] = (int2)(clamp(ex, m, ew - 1 - m), clamp(ey, m, eh - 1 - m));
}

// One correction sub-pass: the pixels (ox0 + i * g, oy0 + j * g) take their best candidate.
// `in` is the state before the sub-pass, `out` the state being written (same content elsewhere).
__kernel void pixel_correct(__global const int2* in, __global int2* out, int w, int h, int ox0, int oy0, int g,
                            __global const float4* ex_lab, __global const float* ex_feat, __global const int* sim,
                            int k, int ew, int eh, int m, __global const float2* ex_frame,
                            __global const float2* tgt_frame, __global const int* ex_bin, __global const int* tgt_bin,
                            __global const int* bin_start, __global const int* bin_pixels,
                            __global const float2* offsets, int n, __global const float* proj,
                            __global const float* mean, float kappa_scale, uint seed, int level, int pass, int sub,
                            int n_random, __global const int* tgt_mask) {
  const int x = ox0 + (int)get_global_id(0) * g, y = oy0 + (int)get_global_id(1) * g;
  if (x >= w || y >= h) return;
  const int p = y * w + x;
#if MASK
  if (!tgt_mask[p]) return;
#endif
#if FRAMES
  const float2 fr = tgt_frame[p];
  const float fc = fr.x, fs = fr.y;
#endif
  float acc[DIMS];
  for (int d = 0; d < DIMS; ++d) acc[d] = 0.0f;
  for (int j = 0; j < n; ++j) {
    const float2 o = offsets[j];
    int qx, qy;
#if FRAMES
    const float rx = fc * o.x - fs * o.y, ry = fs * o.x + fc * o.y;
    qx = x + round_i(rx);
    qy = y + round_i(ry);
#else
    qx = x + (int)o.x;
    qy = y + (int)o.y;
#endif
    qx = clamp(qx, 0, w - 1);
    qy = clamp(qy, 0, h - 1);
#if MASK
    if (!tgt_mask[qy * w + qx]) {
      const int mx = clamp(2 * x - qx, 0, w - 1), my = clamp(2 * y - qy, 0, h - 1);
      const int inside = tgt_mask[my * w + mx];
      qx = inside ? mx : x;
      qy = inside ? my : y;
    }
#endif
    const int2 sq = in[qy * w + qx];
    const float4 lab = ex_lab[sq.y * ew + sq.x];
    const float v0 = lab.x - mean[3 * j], v1 = lab.y - mean[3 * j + 1], v2 = lab.z - mean[3 * j + 2];
    __global const float* p0 = proj + (3 * j) * DIMS;
    for (int d = 0; d < DIMS; ++d) acc[d] += p0[d] * v0;
    for (int d = 0; d < DIMS; ++d) acc[d] += p0[DIMS + d] * v1;
    for (int d = 0; d < DIMS; ++d) acc[d] += p0[2 * DIMS + d] * v2;
  }
#if CONTROL
  const int tbin = tgt_bin[p];
#endif
  int best = -1;
  float best_d = INFINITY;
#if CONTROL
#define PIXEL_EVAL(cand_expr, scale)                          \
  {                                                           \
    const int cand = (cand_expr);                             \
    if (ex_bin[cand] == tbin) {                               \
      __global const float* f = ex_feat + cand * DIMS;        \
      float dist = 0.0f;                                      \
      for (int d = 0; d < DIMS; ++d) {                        \
        const float t = acc[d] - f[d];                        \
        dist += t * t;                                        \
      }                                                       \
      dist *= (scale);                                        \
      if (dist < best_d) {                                    \
        best_d = dist;                                        \
        best = cand;                                          \
      }                                                       \
    }                                                         \
  }
#else
#define PIXEL_EVAL(cand_expr, scale)                          \
  {                                                           \
    const int cand = (cand_expr);                             \
    __global const float* f = ex_feat + cand * DIMS;          \
    float dist = 0.0f;                                        \
    for (int d = 0; d < DIMS; ++d) {                          \
      const float t = acc[d] - f[d];                          \
      dist += t * t;                                          \
    }                                                         \
    dist *= (scale);                                          \
    if (dist < best_d) {                                      \
      best_d = dist;                                          \
      best = cand;                                            \
    }                                                         \
  }
#endif
  const int2 cur = in[p];
  PIXEL_EVAL(cur.y * ew + cur.x, 1.0f);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      if (dx == 0 && dy == 0) continue;
      const int qx = x + dx, qy = y + dy;
      if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
#if MASK
      if (!tgt_mask[qy * w + qx]) continue;
#endif
      const int2 sq = in[qy * w + qx];
      int cx, cy;
#if FRAMES
      const float2 e = ex_frame[sq.y * ew + sq.x];
      const float2 t = tgt_frame[qy * w + qx];
      const float c = e.x * t.x + e.y * t.y, sn = e.y * t.x - e.x * t.y;
      const float rx = c * (float)dx - sn * (float)dy, ry = sn * (float)dx + c * (float)dy;
      cx = sq.x - round_i(rx);
      cy = sq.y - round_i(ry);
#else
      cx = sq.x - dx;
      cy = sq.y - dy;
#endif
      cx = clamp(cx, m, ew - 1 - m);
      cy = clamp(cy, m, eh - 1 - m);
      __global const int* set = sim + (cy * ew + cx) * k;
      PIXEL_EVAL(set[0], 1.0f);
      for (int j = 1; j < k; ++j) PIXEL_EVAL(set[j], kappa_scale);
    }
  for (int r = 0; r < n_random; ++r) {
    const uint h0 = rt_hash4(seed, (uint)x, (uint)y, pixel_draw(level, pass, sub, 2 * r));
#if CONTROL
    const int start = bin_start[tbin], count = bin_start[tbin + 1] - start;
    PIXEL_EVAL(bin_pixels[start + (int)rt_below(h0, (uint)count)], kappa_scale);
#else
    const uint h1 = rt_hash4(seed, (uint)x, (uint)y, pixel_draw(level, pass, sub, 2 * r + 1));
    const int cx = m + (int)rt_below(h0, (uint)(ew - 2 * m)), cy = m + (int)rt_below(h1, (uint)(eh - 2 * m));
    PIXEL_EVAL(cy * ew + cx, kappa_scale);
#endif
  }
  if (best >= 0) out[p] = (int2)(best % ew, best / ew);
}
