// Image quilting (Efros & Freeman 2001): the overlap SSD of one new block against every
// exemplar position. Twin: ref::quiltErrorMap in lib/synth/quilt_ref.cpp (same order of
// float operations; no FMA contraction on either side, so both give identical maps).
//
// ex:  exemplar as 3 planes (R, G, B), each ew × eh floats, rows tightly packed, followed
//      by at least 16 floats of padding (the last lanes of a run may read past a row).
// tgt: the output under the new block as 3 planes of block × block floats.
// err: one float per candidate position (x, y) in [0, nx) × [0, ny), nx = ew - block + 1.
// The overlap: the top `ov_top` rows (full block width), then the left `ov_left`
// columns of the remaining rows, so the L-shaped corner is counted once.
//
// One work item computes a run of 16 consecutive positions (cx0 .. cx0 + 15) of one row
// cy: for every overlap pixel it loads 16 consecutive exemplar values per channel (one
// vector load) against one broadcast target value, so a value costs a load, a subtract, a
// multiply and an add in 16-wide vectors. Each lane (position) keeps six partial sums,
// one per channel and column parity (r0 r1 g0 g1 b0 b1, even / odd j within a row), each
// summed in row-major overlap order; the SSD is ((r0 + r1) + (g0 + g1)) + (b0 + b1).
//
// Guide term (gch > 0 guide channels; gch = 0: none, the guide buffers are not read):
// gsrc holds gch planes of ew × eh floats (+16 floats of padding), each the mean of the
// guide over the cell × cell window at (x, y); gtgt the output block's ncell × ncell
// cell means per channel. Each lane sums (gsrc[c][cy + i cell][cx + j cell] - gtgt[c][i][j])²
// over c, then i, then j into one float g; err = ssd + g * gw and gerr = g * gw (gw: the
// guide weight × cell², so the term approximates the block's per-pixel guide SSD).
// guide_only = 1: only gerr is written (err untouched, no overlap SSD). Otherwise a
// position whose guide part exceeds gskip gets err = FLT_MAX (no candidate), and a run
// of 16 positions that all exceed it skips the overlap SSD.
// All sizes are arguments: one program serves every input.

#include "common/abi.clh"

#pragma OPENCL FP_CONTRACT OFF

// 16-lane loads and stores as two 8-lane halves (and the comparisons below per half): a
// float16 passed to or returned from a builtin (vload16, vstore16, isgreater, select, all)
// makes clang warn on x86 without AVX-512 that such a vector argument changes the ABI
// (-Wpsabi, "19 warnings generated." on every AVX2 machine); a float8 fits an AVX register.
// The values are the same, so the twin still matches bit for bit.
#define LOAD16(p) ((float16)(vload8(0, (p)), vload8(0, (p) + 8)))
#define STORE16(v, p)           \
  do {                          \
    vstore8((v).lo, 0, (p));     \
    vstore8((v).hi, 0, (p) + 8); \
  } while (0)

__kernel void quilt_overlap_ssd(__global const float* ex, int ew, int eh, __global const float* tgt, int block,
                                int ov_left, int ov_top, __global float* err, int nx, int ny,
                                __global const float* gsrc, __global const float* gtgt, int gch, int cell, int ncell,
                                float gw, __global float* gerr, int guide_only, float gskip) {
  const int cx0 = get_global_id(0) * 16, cy = get_global_id(1);
  if (cx0 >= nx || cy >= ny) return;
  const size_t eplane = (size_t)ew * eh, tplane = (size_t)block * block;
  float16 gp = (float16)(0.0f);
  if (gch > 0) {
    float16 g = (float16)(0.0f);
    for (int c = 0; c < gch; ++c)
      for (int i = 0; i < ncell; ++i) {
        __global const float* e = gsrc + (size_t)c * eplane + (size_t)(cy + i * cell) * ew + cx0;
        __global const float* t = gtgt + (size_t)(c * ncell + i) * ncell;
        for (int j = 0; j < ncell; ++j) {
          const float16 d = LOAD16(e + j * cell) - t[j];
          g += d * d;
        }
      }
    gp = g * gw;
  }
  __global float* out = err + (size_t)cy * nx + cx0;
  __global float* gout = gerr + (size_t)cy * nx + cx0;
  const int lanes = min(16, nx - cx0);
  if (gch > 0 && guide_only) {
    if (lanes == 16) {
      STORE16(gp, gout);
    } else {
      float u[16];
      STORE16(gp, u);
      for (int l = 0; l < lanes; ++l) gout[l] = u[l];
    }
    return;
  }
  const int16 skip = gch > 0 ? (int16)(isgreater(gp.lo, (float8)(gskip)), isgreater(gp.hi, (float8)(gskip)))
                             : (int16)(0);
  float16 r0 = (float16)(0.0f), r1 = r0, g0 = r0, g1 = r0, b0 = r0, b1 = r0;
  const int nrows = all(skip.lo) && all(skip.hi) ? 0 : block;
  for (int y = 0; y < nrows; ++y) {
    const int w = y < ov_top ? block : ov_left;
    __global const float* e = ex + (size_t)(cy + y) * ew + cx0;
    __global const float* t = tgt + (size_t)y * block;
    int j = 0;
    for (; j + 2 <= w; j += 2) {
      float16 d = LOAD16(e + j) - t[j];
      r0 += d * d;
      d = LOAD16(e + eplane + j) - t[tplane + j];
      g0 += d * d;
      d = LOAD16(e + 2 * eplane + j) - t[2 * tplane + j];
      b0 += d * d;
      d = LOAD16(e + j + 1) - t[j + 1];
      r1 += d * d;
      d = LOAD16(e + eplane + j + 1) - t[tplane + j + 1];
      g1 += d * d;
      d = LOAD16(e + 2 * eplane + j + 1) - t[2 * tplane + j + 1];
      b1 += d * d;
    }
    if (j < w) {
      float16 d = LOAD16(e + j) - t[j];
      r0 += d * d;
      d = LOAD16(e + eplane + j) - t[tplane + j];
      g0 += d * d;
      d = LOAD16(e + 2 * eplane + j) - t[2 * tplane + j];
      b0 += d * d;
    }
  }
  float16 s = ((r0 + r1) + (g0 + g1)) + (b0 + b1);
  if (gch > 0) {
    const float16 sg = s + gp;
    s = (float16)(select(sg.lo, (float8)(FLT_MAX), skip.lo), select(sg.hi, (float8)(FLT_MAX), skip.hi));
  }
  if (lanes == 16) {
    STORE16(s, out);
    if (gch > 0) STORE16(gp, gout);
  } else {
    float v[16], u[16];
    STORE16(s, v);
    STORE16(gp, u);
    for (int l = 0; l < lanes; ++l) out[l] = v[l];
    if (gch > 0)
      for (int l = 0; l < lanes; ++l) gout[l] = u[l];
  }
}
