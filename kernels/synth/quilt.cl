// Image quilting (Efros & Freeman 2001): the overlap SSD of one new block against every
// exemplar position, one work item per candidate position. Twin: ref::quiltErrorMap in
// lib/synth/quilt_ref.cpp (same order of float operations; no FMA contraction on either
// side, so both give identical maps).
//
// ex:  exemplar as 3 planes (R, G, B), each ew × eh floats, rows tightly packed.
// tgt: the output under the new block as 3 planes of block × block floats.
// err: one float per candidate position (x, y) in [0, nx) × [0, ny), nx = ew - block + 1.
// The overlap: the top `ov_top` rows (full block width), then the left `ov_left`
// columns of the remaining rows, so the L-shaped corner is counted once.
// Summation: each overlap row is taken 8 pixels at a time into 8-lane sums, one per
// channel and row parity (r0 r1 g0 g1 b0 b1), l8 = ((r0 + r1) + (g0 + g1)) + (b0 + b1); then at most one chunk of 4 (l4), of 2 (l2) and one pixel (tail);
// the result is ((hsum8(l8) + hsum4(l4)) + (l2.x + l2.y)) + tail. All sizes are arguments: one program serves every input.

#pragma OPENCL FP_CONTRACT OFF

inline float hsum4(float4 v) { return (v.x + v.z) + (v.y + v.w); }
inline float hsum8(float8 v) { return hsum4(v.lo + v.hi); }

__kernel void quilt_overlap_ssd(__global const float* ex, int ew, int eh, __global const float* tgt, int block,
                                int ov_left, int ov_top, __global float* err, int nx, int ny) {
  const int cx = get_global_id(0), cy = get_global_id(1);
  if (cx >= nx || cy >= ny) return;
  const size_t eplane = (size_t)ew * eh, tplane = (size_t)block * block;
  // Six independent 8-lane sums (channel × row parity) so the adds do not wait on each other.
  float8 r0 = (float8)(0.0f), r1 = r0, g0 = r0, g1 = r0, b0 = r0, b1 = r0;
  float4 l4 = (float4)(0.0f);
  float2 l2 = (float2)(0.0f);
  float tail = 0.0f;
  for (int y = 0; y < block; ++y) {
    const int w = y < ov_top ? block : ov_left;
    __global const float* e = ex + (size_t)(cy + y) * ew + cx;
    __global const float* t = tgt + (size_t)y * block;
    int j = 0;
    if (y & 1) {
      for (; j + 8 <= w; j += 8) {
        const float8 dr = vload8(0, e + j) - vload8(0, t + j);
        const float8 dg = vload8(0, e + eplane + j) - vload8(0, t + tplane + j);
        const float8 db = vload8(0, e + 2 * eplane + j) - vload8(0, t + 2 * tplane + j);
        r1 += dr * dr;
        g1 += dg * dg;
        b1 += db * db;
      }
    } else {
      for (; j + 8 <= w; j += 8) {
        const float8 dr = vload8(0, e + j) - vload8(0, t + j);
        const float8 dg = vload8(0, e + eplane + j) - vload8(0, t + tplane + j);
        const float8 db = vload8(0, e + 2 * eplane + j) - vload8(0, t + 2 * tplane + j);
        r0 += dr * dr;
        g0 += dg * dg;
        b0 += db * db;
      }
    }
    if (j + 4 <= w) {
      for (int c = 0; c < 3; ++c) {
        const float4 d = vload4(0, e + c * eplane + j) - vload4(0, t + c * tplane + j);
        l4 += d * d;
      }
      j += 4;
    }
    if (j + 2 <= w) {
      for (int c = 0; c < 3; ++c) {
        const float2 d = vload2(0, e + c * eplane + j) - vload2(0, t + c * tplane + j);
        l2 += d * d;
      }
      j += 2;
    }
    if (j < w)
      for (int c = 0; c < 3; ++c) {
        const float d = e[c * eplane + j] - t[c * tplane + j];
        tail += d * d;
      }
  }
  const float8 l8 = ((r0 + r1) + (g0 + g1)) + (b0 + b1);
  err[(size_t)cy * nx + cx] = ((hsum8(l8) + hsum4(l4)) + (l2.x + l2.y)) + tail;
}
