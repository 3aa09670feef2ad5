// Geometric multigrid for the masked 5-point Poisson problem (lib/solve/multigrid.h).
// Twin: lib/solve/multigrid_ref.cpp (same float operations in the same order).
//
// Level 0 (fine) stores one code byte per cell: bits N S W E = that neighbour is in the
// domain (free or fixed), bit 4 = the cell is free (an unknown), bits 5-7 = the number of
// in-domain neighbours (free cells only). Coarse levels store four
// float planes (wE, wS, diag, 1 / diag): east / south face weights, the diagonal (residuals)
// and its reciprocal (smoothers); a kernel reads three of them. Transfer bytes
// (bits 0-1: kind 0 outside, 1 free, 2 fixed; bits 4-6: which coarse side cells of the
// bilinear stencil are in the domain) drive the transfers. Corrections are 0 at non-free cells.
#include "common/abi.clh"

#pragma OPENCL FP_CONTRACT OFF

#define KN 1
#define KS 2
#define KW 4
#define KE 8
#define KFREE 16
#define KCOUNT_SHIFT 5

inline int popcount4(uint c) { return (int)((c & 1u) + ((c >> 1) & 1u) + ((c >> 2) & 1u) + ((c >> 3) & 1u)); }
// The fine smoother multiplies by the reciprocal of the neighbour count (1..4 at free cells)
// instead of dividing by it (a division per cell was a large part of a half-sweep on the CPU
// device); 1/3 is the float nearest to it, as in the twin.
inline float inv_count(int n) { return n == 1 ? 1.0f : n == 2 ? 0.5f : n == 3 ? (1.0f / 3.0f) : 0.25f; }
inline float8 inv_count8(int8 n) {
  return select(select(select((float8)(0.25f), (float8)(1.0f / 3.0f), n == (int8)(3)), (float8)(0.5f), n == (int8)(2)),
                (float8)(1.0f), n == (int8)(1));
}

// (sum a*b, sum a*c) over one row of n floats (c may equal b), in 8 float lanes (explicit
// float8: the compiler does not reorder a scalar float sum into vector lanes).
inline float2 row_dot2(__global const float* a, __global const float* b, __global const float* c, int n) {
  float8 ab = (float8)(0.0f), ac = (float8)(0.0f);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const float8 va = vload8(0, a + i);
    ab += va * vload8(0, b + i);
    ac += va * vload8(0, c + i);
  }
  float2 acc = (float2)(((ab.s0 + ab.s1) + (ab.s2 + ab.s3)) + ((ab.s4 + ab.s5) + (ab.s6 + ab.s7)),
                        ((ac.s0 + ac.s1) + (ac.s2 + ac.s3)) + ((ac.s4 + ac.s5) + (ac.s6 + ac.s7)));
  for (; i < n; ++i) acc += (float2)(a[i] * b[i], a[i] * c[i]);
  return acc;
}

// ---- row-segment launch -----------------------------------------------------------
// The per-cell kernels below run one work-item per row segment of `seg` cells (global size
// (ceil(w / seg), h)) and loop over the segment: PoCL's CPU device vectorizes such
// contiguous inner loops (8 floats per instruction), where one work-item per cell ran about
// 10x slower (docs/kernels.md). Rows above / below are clamped row pointers (their weights are
// 0 at the grid border); the first and last cell of a row are peeled so that the inner loop
// has no index clamping. The body (the macro's argument) sees x, xw / xe (west / east index, clamped) and hw / he (1 when
// that neighbour is inside the grid, else 0).
#define SEG_BEGIN                                           \
  const int y = get_global_id(1);                           \
  const int x0 = get_global_id(0) * seg;                    \
  if (y >= h || x0 >= w) return;                            \
  const int x1 = min(w, x0 + seg);                          \
  const size_t r0 = (size_t)y * w;                          \
  const size_t rN = y > 0 ? r0 - w : r0, rS = y + 1 < h ? r0 + w : r0;

#define ROW_LOOP(...)                                                         \
  {                                                                           \
    int x = x0;                                                               \
    if (x == 0) {                                                             \
      const int xw = 0, xe = w > 1 ? 1 : 0;                                   \
      const int hw = 0, he = w > 1;                                           \
      __VA_ARGS__;                                                                   \
      ++x;                                                                    \
    }                                                                         \
    const int xb = min(x1, w - 1);                                            \
    for (; x < xb; ++x) {                                                     \
      const int xw = x - 1, xe = x + 1;                                       \
      const int hw = 1, he = 1;                                               \
      __VA_ARGS__;                                                                   \
    }                                                                         \
    if (x < x1) {                                                             \
      const int xw = x - 1, xe = x;                                           \
      const int hw = 1, he = 0;                                               \
      __VA_ARGS__;                                                                   \
    }                                                                         \
  }

// Fine operator at cell x of the row: neighbour sum (0/1 weights from the code bits; absent
// neighbours read a clamped cell with weight 0, which adds exactly 0).
#define FINE_SUM(v, c)                                          \
  ((((0.0f + (float)((c) & 1u) * (v)[rN + x]) + (float)(((c) >> 1) & 1u) * (v)[rS + x]) + \
    (float)(((c) >> 2) & 1u) * (v)[r0 + xw]) + (float)(((c) >> 3) & 1u) * (v)[r0 + xe])

// Coarse operator: weights wN (south weight of the cell above), wS, wW (east weight of the
// cell to the west), wE; 0 outside the grid (weights are >= 0 and finite: w * 1 = w, w * 0 = +0,
// the same sums as selecting them).
#define COARSE_SUM(v)                                                                    \
  ((((0.0f + (mN * cS[rN + x]) * (v)[rN + x]) + (mS * cS[r0 + x]) * (v)[rS + x]) +        \
    ((float)hw * cE[r0 + xw]) * (v)[r0 + xw]) +                                          \
   ((float)he * cE[r0 + x]) * (v)[r0 + xe])
// The coarse operator's four planes of w * h floats: east weight, south weight, diagonal and
// its reciprocal (0 where the diagonal is 0: cells that are not free), which the smoothers
// multiply by instead of dividing by the diagonal.
#define COARSE_PLANES                                              \
  __global const float* restrict cE = coef;                        \
  __global const float* restrict cS = coef + (size_t)w * h;        \
  __global const float* restrict cD = coef + 2 * (size_t)w * h;    \
  __global const float* restrict cI = coef + 3 * (size_t)w * h;
// Row masks of the coarse operator (1 where the row above / below is inside the grid). Every
// load above is unconditional (clamped, weight 0): conditional loads keep the compiler from
// vectorizing the loop.
#define COARSE_ROW_MASKS                                          \
  const float mN = y > 0 ? 1.0f : 0.0f, mS = y + 1 < h ? 1.0f : 0.0f; \
  COARSE_PLANES

// Red (color 0, (x + y) even) or black half-sweep from vin into vout (ping-pong: cells not
// updated are copied). The result equals the in-place half-sweep (a cell of one colour reads
// only cells of the other). With zero_guess the iterate is taken as 0 (vin is not read) and
// every cell not updated is written 0 (this replaces clearing the correction first).
__kernel void mg_smooth_fine(__global const uchar* restrict code, __global const float* restrict vin,
                             __global float* restrict vout, __global const float* restrict b, int w, int h, int color,
                             int zero_guess, int seg) {
  SEG_BEGIN
  if (zero_guess) {
    ROW_LOOP({
      const uint c = code[r0 + x];
      const float nv = b[r0 + x] * inv_count(popcount4(c));
      vout[r0 + x] = (((x + y) & 1) == color && (c & KFREE)) ? nv : 0.0f;
    })
  } else {
    ROW_LOOP({
      const uint c = code[r0 + x];
      const float nv = (b[r0 + x] + FINE_SUM(vin, c)) * inv_count(popcount4(c));
      const float old = vin[r0 + x];
      vout[r0 + x] = (((x + y) & 1) == color && (c & KFREE)) ? nv : old;
    })
  }
}

__kernel void mg_smooth_coarse(__global const float* restrict coef, __global const float* restrict vin,
                               __global float* restrict vout, __global const float* restrict b, int w, int h,
                               int color, int zero_guess, int seg) {
  SEG_BEGIN
  COARSE_ROW_MASKS
  if (zero_guess) {
    ROW_LOOP({
      const float inv = cI[r0 + x];
      const float nv = b[r0 + x] * inv;
      vout[r0 + x] = (((x + y) & 1) == color && inv > 0.0f) ? nv : 0.0f;
    })
  } else {
    ROW_LOOP({
      const float inv = cI[r0 + x];
      const float nv = (b[r0 + x] + COARSE_SUM(vin)) * inv;
      const float old = vin[r0 + x];
      vout[r0 + x] = (((x + y) & 1) == color && inv > 0.0f) ? nv : old;
    })
  }
}

// ---- smoothing passes: row pipelines without barriers -----------------------------------
// One pass runs up to `sweeps` red-black sweeps of a level (optionally after adding the
// prolonged coarse correction) as a pipeline of row stages: stage s produces row r from rows
// r - 1, r, r + 1 of stage s - 1 (stage 0 reads vin). Each stage holds its last three rows in a
// ring (global scratch per band that stays in cache); only the last stage writes vout. One
// work-item per band of `band` rows, full row width; each stage also recomputes the halo rows
// the next stages need (S - 1 - s rows on each side of the band for stage s of S), so bands are
// independent (no barriers, no races). Every row function reads one set of arrays and writes
// another; the arithmetic per cell is that of mg_smooth_* / mg_prolong, so a pass equals the
// separate launches (and the twin).

// Half-sweep of colour `color` (0 red: (x + yy) even) of fine row yy from the source rows up /
// mid / dn (clamped at the grid border: the code bits give them weight 0) into dst; with
// zero_guess the source is 0 (not read) and cells not updated are written 0.
inline void half_row_fine(__global const uchar* restrict code, __global const float* restrict b,
                          __global const float* restrict up, __global const float* restrict mid,
                          __global const float* restrict dn, __global float* restrict dst, int w, int yy,
                          int color, int zero_guess) {
  const size_t r0 = (size_t)yy * w;
  __global const uchar* restrict cr = code + r0;
  __global const float* restrict br = b + r0;
  const int par = (yy + color) & 1;  // cell x is updated when (x + par) is even
  if (zero_guess) {  // explicit float8 (the compiler did not vectorize the plain loop)
    int x = 0;
    const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7);
    const int8 upd_colour = ((lane + (int8)(par)) & 1) == (int8)(0);
    for (; x + 8 <= w; x += 8) {
      const uint8 c = convert_uint8(vload8(0, cr + x));
      const float8 nv = vload8(0, br + x) * inv_count8(convert_int8(c >> KCOUNT_SHIFT));
      const int8 upd = upd_colour & ((c & (uint8)(KFREE)) != (uint8)(0u));
      vstore8(select((float8)(0.0f), nv, upd), 0, dst + x);
    }
    for (; x < w; ++x) {
      const uint c = cr[x];
      const float nv = br[x] * inv_count(popcount4(c));
      dst[x] = (((x + par) & 1) == 0 && (c & KFREE)) ? nv : 0.0f;
    }
    return;
  }
#define HALF_CELL(xw, xe)                                                                                \
  {                                                                                                      \
    const uint c = cr[x];                                                                                \
    const float s = (((0.0f + (float)(c & 1u) * up[x]) + (float)((c >> 1) & 1u) * dn[x]) +               \
                     (float)((c >> 2) & 1u) * mid[xw]) + (float)((c >> 3) & 1u) * mid[xe];               \
    const float nv = (br[x] + s) * inv_count(popcount4(c));                                              \
    const float old = mid[x];                                                                            \
    dst[x] = (((x + par) & 1) == 0 && (c & KFREE)) ? nv : old;                                           \
  }
  int x = 0;
  {
    HALF_CELL(0, w > 1 ? 1 : 0)
  }
  // interior in explicit float8 (the compiler does not vectorize this loop by itself): x odd
  // at the start, so the colour pattern of the 8 lanes is the same at every step
  x = 1;
  {
    const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7);
    const int8 upd_colour = ((lane + (int8)(x + par)) & 1) == (int8)(0);
    if (up != mid && dn != mid) {
      // an interior row: the correction is exactly 0 at every cell that is not free (outside
      // the domain or fixed), so the unmasked neighbour sum adds the same floats as the masked one
      for (; x + 8 < w; x += 8) {
        const uint8 c = convert_uint8(vload8(0, cr + x));
        const float8 s = (((0.0f + vload8(0, up + x)) + vload8(0, dn + x)) + vload8(0, mid + x - 1)) +
                         vload8(0, mid + x + 1);
        const float8 nv = (vload8(0, br + x) + s) * inv_count8(convert_int8(c >> KCOUNT_SHIFT));
        const int8 upd = upd_colour & ((c & (uint8)(KFREE)) != (uint8)(0u));
        vstore8(select(vload8(0, mid + x), nv, upd), 0, dst + x);
      }
    } else {
      // the first or last row of the grid: the row beyond is the row itself, masked by the code
      for (; x + 8 < w; x += 8) {
        const uint8 c = convert_uint8(vload8(0, cr + x));
        const float8 s = (((0.0f + convert_float8(c & 1u) * vload8(0, up + x)) +
                           convert_float8((c >> 1) & 1u) * vload8(0, dn + x)) +
                          convert_float8((c >> 2) & 1u) * vload8(0, mid + x - 1)) +
                         convert_float8((c >> 3) & 1u) * vload8(0, mid + x + 1);
        const float8 nv = (vload8(0, br + x) + s) * inv_count8(convert_int8(c >> KCOUNT_SHIFT));
        const int8 upd = upd_colour & ((c & (uint8)(KFREE)) != (uint8)(0u));
        vstore8(select(vload8(0, mid + x), nv, upd), 0, dst + x);
      }
    }
  }
  for (; x < w - 1; ++x) HALF_CELL(x - 1, x + 1)
  if (w > 1) {
    x = w - 1;
    HALF_CELL(x - 1, x)
  }
#undef HALF_CELL
}

// The same for a coarse row (coefficient planes wE, wS, 1 / diag; mN / mS: the row above / below exists).
inline void half_row_coarse(__global const float* restrict coef, __global const float* restrict b,
                            __global const float* restrict up, __global const float* restrict mid,
                            __global const float* restrict dn, __global float* restrict dst, int w, int h,
                            int yy, int color, int zero_guess) {
  const int y = yy;
  const size_t r0 = (size_t)yy * w;
  const size_t rN = yy > 0 ? r0 - w : r0;
  COARSE_ROW_MASKS
  __global const float* restrict br = b + r0;
  const int par = (yy + color) & 1;
  if (zero_guess) {  // explicit float8 (the compiler did not vectorize the plain loop)
    int x = 0;
    const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7);
    const int8 upd_colour = ((lane + (int8)(par)) & 1) == (int8)(0);
    for (; x + 8 <= w; x += 8) {
      const float8 inv = vload8(0, cI + r0 + x);
      const float8 nv = vload8(0, br + x) * inv;
      vstore8(select((float8)(0.0f), nv, upd_colour & (inv > (float8)(0.0f))), 0, dst + x);
    }
    for (; x < w; ++x) {
      const float inv = cI[r0 + x];
      const float nv = br[x] * inv;
      dst[x] = (((x + par) & 1) == 0 && inv > 0.0f) ? nv : 0.0f;
    }
    return;
  }
#define HALF_CELL_C(xw, xe, hw, he)                                                                   \
  {                                                                                                   \
    const float inv = cI[r0 + x];                                                                     \
    const float s = ((((0.0f + (mN * cS[rN + x]) * up[x]) + (mS * cS[r0 + x]) * dn[x]) +              \
                      ((float)(hw) * cE[r0 + (xw)]) * mid[xw]) +                                      \
                     ((float)(he) * cE[r0 + x]) * mid[xe]);                                           \
    const float nv = (br[x] + s) * inv;                                                               \
    const float old = mid[x];                                                                         \
    dst[x] = (((x + par) & 1) == 0 && inv > 0.0f) ? nv : old;                                         \
  }
  int x = 0;
  {
    HALF_CELL_C(0, w > 1 ? 1 : 0, 0, w > 1)
  }
  x = 1;
  {
    const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7);
    const int8 upd_colour = ((lane + (int8)(x + par)) & 1) == (int8)(0);
    for (; x + 8 < w; x += 8) {
      const float8 inv = vload8(0, cI + r0 + x);
      const float8 s = ((((0.0f + (mN * vload8(0, cS + rN + x)) * vload8(0, up + x)) +
                          (mS * vload8(0, cS + r0 + x)) * vload8(0, dn + x)) +
                         (1.0f * vload8(0, cE + r0 + x - 1)) * vload8(0, mid + x - 1)) +
                        (1.0f * vload8(0, cE + r0 + x)) * vload8(0, mid + x + 1));
      const float8 nv = (vload8(0, br + x) + s) * inv;
      const int8 upd = upd_colour & (inv > (float8)(0.0f));
      vstore8(select(vload8(0, mid + x), nv, upd), 0, dst + x);
    }
  }
  for (; x < w - 1; ++x) HALF_CELL_C(x - 1, x + 1, 1, 1)
  if (w > 1) {
    x = w - 1;
    HALF_CELL_C(x - 1, x, 1, 0)
  }
#undef HALF_CELL_C
}

// Normalization of a fine cell's bilinear stencil from its transfer byte: 9 for the parent
// unless the cell is detached (bit 3), 3 / 3 / 1 for the x side, y side and diagonal (bits 4-6).
// An empty stencil (a group without a coarse cell) gives 1: nothing is added or restricted.
inline float transfer_norm(uint t) {
  return (float)max(1, 9 * (int)(((t >> 3) & 1u) ^ 1u) + 3 * (int)((t >> 4) & 1u) + 3 * (int)((t >> 5) & 1u) +
                           (int)((t >> 6) & 1u));
}

// Cells x0 .. x1 - 1 of row y: dst = vin + P ec at free cells (bilinear (9, 3, 3, 1) over the
// in-domain coarse cells, from the transfer bytes tf of the row, renormalized), vin elsewhere.
// dst may be vin (in place). Corrections are 0 at non-free coarse cells; absent sides (bit 0)
// read a clamped cell with weight 0: 0 * e adds exactly 0 (e finite), the same sums as skipping them.
inline void prolong_row(__global const float* restrict ec, int cw, int ch, __global const uchar* restrict tf,
                        __global const float* vin, __global float* dst, int y, int x0, int x1) {
  const int py = y >> 1, sy = (y & 1) ? py + 1 : py - 1;
  __global const float* ep = ec + (size_t)py * cw;
  __global const float* es = ec + (size_t)(sy >= 0 && sy < ch ? sy : py) * cw;
#define PROLONG_CELL(SX)                                                                  \
  {                                                                                       \
    const uint t = tf[x];                                                                 \
    const int px = x >> 1, sx = (SX);                                                     \
    const float ap = (float)(((t >> 3) & 1u) ^ 1u), ax = (float)((t >> 4) & 1u), ay = (float)((t >> 5) & 1u); \
    const float axy = (float)((t >> 6) & 1u);                                             \
    const float num = ((9.0f * (ap * ep[px]) + 3.0f * (ax * ep[sx])) + 3.0f * (ay * es[px])) + axy * es[sx]; \
    const float add = num / transfer_norm(t);                                             \
    const float old = vin[x];                                                             \
    dst[x] = (t & 3u) == 1u ? old + add : old;                                            \
  }
  // side column px -+ 1 (even / odd x), clamped to px where it leaves the coarse grid (its
  // bit is 0 there). Interior: 8 fine cells (4 coarse columns) per step in explicit float8
  // (parent and side values are shuffles of 8 consecutive coarse cells); the rest cell by cell.
  int x = x0;
  for (; x < x1 && (x < 2 || (x >> 1) + 1 >= cw); ++x) {
    const int px = x >> 1, s = (x & 1) ? px + 1 : px - 1;
    PROLONG_CELL(s >= 0 && s < cw ? s : px)
  }
  if (!(x & 1)) {
    const uint8 pmask = (uint8)(1, 1, 2, 2, 3, 3, 4, 4), smask = (uint8)(0, 2, 1, 3, 2, 4, 3, 5);
    for (; x + 8 <= x1 && (x >> 1) + 6 < cw; x += 8) {
      const int px = x >> 1;
      const float8 E = vload8(0, ep + px - 1), S = vload8(0, es + px - 1);
      const float8 pe = shuffle(E, pmask), se = shuffle(E, smask), ps = shuffle(S, pmask), ss = shuffle(S, smask);
      const uint8 t = convert_uint8(vload8(0, tf + x));
      const float8 ap = convert_float8(((t >> 3) & 1u) ^ 1u), ax = convert_float8((t >> 4) & 1u),
                   ay = convert_float8((t >> 5) & 1u), axy = convert_float8((t >> 6) & 1u);
      const float8 num = ((9.0f * (ap * pe) + 3.0f * (ax * se)) + 3.0f * (ay * ps)) + axy * ss;
      const float8 nrm = fmax((float8)(1.0f), ((9.0f * ap + 3.0f * ax) + 3.0f * ay) + axy);
      const float8 old = vload8(0, vin + x);
      const int8 fr = convert_int8((t & 3u) == (uint8)(1u));
      vstore8(select(old, old + num / nrm, fr), 0, dst + x);
    }
  }
  for (; x < x1; ++x) {
    const int px = x >> 1, s = (x & 1) ? px + 1 : px - 1;
    PROLONG_CELL(s >= 0 && s < cw ? s : px)
  }
#undef PROLONG_CELL
}

// The pass: with prolong, stage 0 is vin + P ec (ec: the coarse correction, cw x ch; tf: this
// level's transfer bytes); then 2 * sweeps half-sweeps red, black, red, ... (the first from 0
// with zero_guess). ring: 3 * (stages - 1) * w floats per band. With dots (the fine level's last
// pass of a cycle, whose output is the preconditioned residual z and whose b is the residual r
// the cycle was given): partial[y] = (z.r, z.rold) over each output row, formed while it is in cache.
#define SMOOTH_ROWS_BODY(HALF_ROW)                                                                         \
  const int k = get_global_id(0);                                                                          \
  const int y0 = k * band;                                                                                 \
  if (y0 >= h) return;                                                                                     \
  const int y1 = min(h, y0 + band);                                                                        \
  const int S = 2 * sweeps + prolong;                                                                      \
  __global float* restrict rg = ring + (size_t)k * 3 * (S - 1) * w;                                        \
  for (int j = y0 - (S - 1); j <= y1 - 1 + (S - 1); ++j) {                                                 \
    for (int s = 0; s < S; ++s) {                                                                          \
      const int r = j - s, ext = S - 1 - s;                                                                \
      if (r < max(0, y0 - ext) || r > min(h - 1, y1 - 1 + ext)) continue;                                  \
      __global float* dst = s == S - 1 ? vout + (size_t)r * w : rg + ((size_t)s * 3 + r % 3) * w;          \
      if (prolong && s == 0) {                                                                             \
        prolong_row(ec, cw, ch, tf + (size_t)r * w, vin + (size_t)r * w, dst, r, 0, w);                    \
        continue;                                                                                          \
      }                                                                                                    \
      const int ru = max(r - 1, 0), rd = min(r + 1, h - 1);                                                \
      /* the source: vin (row index) or the previous stage's ring (slot row % 3) */                       \
      __global const float* src = s == 0 ? vin : rg + (size_t)(s - 1) * 3 * w;                            \
      __global const float* up = s == 0 ? src + (size_t)ru * w : src + (size_t)(ru % 3) * w;              \
      __global const float* mid = s == 0 ? src + (size_t)r * w : src + (size_t)(r % 3) * w;               \
      __global const float* dn = s == 0 ? src + (size_t)rd * w : src + (size_t)(rd % 3) * w;              \
      const int hs = s - prolong;                                                                          \
      HALF_ROW(up, mid, dn, dst, r, hs & 1, zero_guess && hs == 0);                                        \
    }                                                                                                      \
    const int ro = j - (S - 1);                                                                            \
    if (dots && ro >= y0 && ro < y1) {                                                                     \
      const size_t o = (size_t)ro * w;                                                                     \
      partial[ro] = row_dot2(vout + o, b + o, rold + o, w);                                                \
    }                                                                                                      \
  }

__kernel void mg_smooth_rows_fine(__global const uchar* restrict code, __global const float* restrict vin,
                                  __global float* restrict vout, __global const float* restrict b, int w, int h,
                                  int zero_guess, int sweeps, int prolong, __global const float* restrict ec, int cw,
                                  int ch, __global const uchar* restrict tf, int band, __global float* restrict ring,
                                  __global const float* restrict rold, __global float2* restrict partial, int dots) {
#define HALF_ROW_FINE(up, mid, dn, dst, r, color, zg) half_row_fine(code, b, up, mid, dn, dst, w, r, color, zg)
  SMOOTH_ROWS_BODY(HALF_ROW_FINE)
#undef HALF_ROW_FINE
}

__kernel void mg_smooth_rows_coarse(__global const float* restrict coef, __global const float* restrict vin,
                                    __global float* restrict vout, __global const float* restrict b, int w, int h,
                                    int zero_guess, int sweeps, int prolong, __global const float* restrict ec,
                                    int cw, int ch, __global const uchar* restrict tf, int band,
                                    __global float* restrict ring, __global const float* restrict rold,
                                    __global float2* restrict partial, int dots) {
#define HALF_ROW_COARSE(up, mid, dn, dst, r, color, zg) half_row_coarse(coef, b, up, mid, dn, dst, w, h, r, color, zg)
  SMOOTH_ROWS_BODY(HALF_ROW_COARSE)
#undef HALF_ROW_COARSE
}

// One full red-black sweep in a single pass (the two half-sweeps above, same arithmetic):
// each work-group loads its tile of the old iterate with a 2-cell halo into local memory,
// updates the red cells of the tile and a 1-cell halo there, then the black cells of the tile,
// and writes the tile to vout (ping-pong: vout != vin, so neighbouring groups read old values).
// `tile` holds (lx + 4) * (ly + 4) floats. COARSE selects the coefficient-plane operator.
#define SWEEP_BODY(OPERATOR_SUM, SCALE, FREE)                                                        \
  const int lx = get_local_size(0), ly = get_local_size(1);                                        \
  const int ox = get_group_id(0) * lx - 2, oy = get_group_id(1) * ly - 2;                          \
  const int tw = lx + 4, th = ly + 4, nt = lx * ly;                                                \
  const int lid = get_local_id(1) * lx + get_local_id(0);                                          \
  for (int k = lid; k < tw * th; k += nt) {                                                        \
    const int gx = ox + k % tw, gy = oy + k / tw;                                                  \
    tile[k] = (!zero_guess && gx >= 0 && gy >= 0 && gx < w && gy < h) ? vin[(size_t)gy * w + gx] : 0.0f; \
  }                                                                                                \
  barrier(CLK_LOCAL_MEM_FENCE);                                                                    \
  for (int k = lid; k < (tw - 2) * (th - 2); k += nt) {                                            \
    const int tx = 1 + k % (tw - 2), ty = 1 + k / (tw - 2);                                        \
    const int x = ox + tx, y = oy + ty;                                                            \
    if (x < 0 || y < 0 || x >= w || y >= h || ((x + y) & 1) != 0) continue;                        \
    const size_t i = (size_t)y * w + x;                                                            \
    const int t = ty * tw + tx;                                                                    \
    if (!(FREE)) continue;                                                                         \
    tile[t] = SCALE(b[i] + (OPERATOR_SUM));                                                        \
  }                                                                                                \
  barrier(CLK_LOCAL_MEM_FENCE);                                                                    \
  {                                                                                                \
    const int x = get_global_id(0), y = get_global_id(1);                                          \
    if (x < w && y < h) {                                                                          \
      const size_t i = (size_t)y * w + x;                                                          \
      const int t = (get_local_id(1) + 2) * tw + get_local_id(0) + 2;                              \
      float out = tile[t];                                                                         \
      if (((x + y) & 1) == 1 && (FREE)) out = SCALE(b[i] + (OPERATOR_SUM));                        \
      vout[i] = out;                                                                               \
    }                                                                                              \
  }

inline float fine_tile_sum(__local const float* tile, int t, int tw, uint c) {
  float s = 0.0f;
  s += (float)(c & 1u) * tile[t - tw];
  s += (float)((c >> 1) & 1u) * tile[t + tw];
  s += (float)((c >> 2) & 1u) * tile[t - 1];
  s += (float)((c >> 3) & 1u) * tile[t + 1];
  return s;
}

inline float coarse_tile_sum(__global const float* cE, __global const float* cS, __local const float* tile, int t,
                             int tw, int w, int h, int x, int y, size_t i) {
  const float wN = y > 0 ? cS[i - w] : 0.0f, wS = y + 1 < h ? cS[i] : 0.0f;
  const float wW = x > 0 ? cE[i - 1] : 0.0f, wE = x + 1 < w ? cE[i] : 0.0f;
  float s = 0.0f;
  s += wN * tile[t - tw];
  s += wS * tile[t + tw];
  s += wW * tile[t - 1];
  s += wE * tile[t + 1];
  return s;
}

__kernel void mg_sweep_fine(__global const uchar* code, __global const float* vin, __global float* vout,
                            __global const float* b, int w, int h, int zero_guess, __local float* tile) {
#define FINE_SCALE(v) ((v) * inv_count(popcount4(code[i])))
  SWEEP_BODY(fine_tile_sum(tile, t, tw, code[i]), FINE_SCALE, code[i] & KFREE)
#undef FINE_SCALE
}

__kernel void mg_sweep_coarse(__global const float* coef, __global const float* vin, __global float* vout,
                              __global const float* b, int w, int h, int zero_guess, __local float* tile) {
  COARSE_PLANES
#define COARSE_SCALE(v) ((v) * cI[i])
  SWEEP_BODY(coarse_tile_sum(cE, cS, tile, t, tw, w, h, x, y, i), COARSE_SCALE, cI[i] > 0.0f)
#undef COARSE_SCALE
}

// r = b - A v at free cells, 0 elsewhere; with scaled != 0, r / transfer_norm(tcode) (the
// first step of the restriction, fused here).
// Cells x0 .. x1 - 1 of row y: dst = b - A v at free cells, 0 elsewhere (dst: the row's
// output); with scaled, divided by transfer_norm(tcode) (the first step of the restriction).
inline void residual_row_fine(__global const uchar* restrict code, __global const float* restrict v,
                              __global const float* restrict b, __global const uchar* restrict tcode,
                              __global float* restrict dst, int w, int h, int y, int x0, int x1, int scaled) {
  const size_t r0 = (size_t)y * w;
  const size_t rN = y > 0 ? r0 - w : r0, rS = y + 1 < h ? r0 + w : r0;
  ROW_LOOP({
    const uint c = code[r0 + x];
    const float res = b[r0 + x] - ((float)popcount4(c) * v[r0 + x] - FINE_SUM(v, c));
    const float tn = transfer_norm(tcode[r0 + x]);
    const float out = scaled ? res / tn : res;
    dst[x] = (c & KFREE) ? out : 0.0f;
  })
}

inline void residual_row_coarse(__global const float* restrict coef, __global const float* restrict v,
                                __global const float* restrict b, __global const uchar* restrict tcode,
                                __global float* restrict dst, int w, int h, int y, int x0, int x1, int scaled) {
  const size_t r0 = (size_t)y * w;
  const size_t rN = y > 0 ? r0 - w : r0, rS = y + 1 < h ? r0 + w : r0;
  COARSE_ROW_MASKS
  ROW_LOOP({
    const float diag = cD[r0 + x];
    const float res = b[r0 + x] - (diag * v[r0 + x] - COARSE_SUM(v));
    const float tn = transfer_norm(tcode[r0 + x]);
    const float out = scaled ? res / tn : res;
    dst[x] = diag > 0.0f ? out : 0.0f;
  })
}

__kernel void mg_residual_fine(__global const uchar* restrict code, __global const float* restrict v,
                               __global const float* restrict b, __global float* restrict r, int w, int h,
                               __global const uchar* restrict tcode, int scaled, int seg) {
  SEG_BEGIN
  residual_row_fine(code, v, b, tcode, r + r0, w, h, y, x0, x1, scaled);
}

__kernel void mg_residual_coarse(__global const float* restrict coef, __global const float* restrict v,
                                 __global const float* restrict b, __global float* restrict r, int w, int h,
                                 __global const uchar* restrict tcode, int scaled, int seg) {
  SEG_BEGIN
  residual_row_coarse(coef, v, b, tcode, r + r0, w, h, y, x0, x1, scaled);
}

// Whether a fine cell with transfer byte t has a coarse cell in the stencil slot (parent column
// pc, parent row pr): the parent (bit 3 clear), the x side (bit 4), the y side (5), the diagonal (6).
inline float stencil_slot(uint t, int pc, int pr) {
  const uint bit = pc && pr ? (((t >> 3) & 1u) ^ 1u) : pr ? ((t >> 4) & 1u) : pc ? ((t >> 5) & 1u) : ((t >> 6) & 1u);
  return (float)bit;
}
// One fine row's (1 3 3 1) sum for coarse column x with each cell's stencil mask (pr: the row is
// one of the two middle rows of the window); columns off the fine grid are skipped.
inline float restrict_masked_row(__global const float* q, __global const uchar* t, int pr, int fw, int x) {
  float row = 0.0f;
  for (int i = 0; i < 4; ++i) {
    const int fx = 2 * x - 1 + i;
    if (fx < 0 || fx >= fw) continue;
    const int pc = i == 1 || i == 2;
    row += ((pc ? 3.0f : 1.0f) * stencil_slot(t[fx], pc, pr)) * q[fx];
  }
  return row;
}

// Full weighting bc = P^T r from the scaled residual (0 at non-free fine cells): the fixed
// tensor stencil (1 3 3 1) x (1 3 3 1) over the 4x4 fine cells around coarse cell (cx, cy).
// restrict_row: cells x0 .. x1 - 1 of coarse row y (out, ck: that row of bc and of the coarse
// transfer bytes) from the fine rows 2y - 1 .. 2y + 2 (q0..q3, weights wy0..wy3; a row outside
// the fine grid is given as row 2y with weight 0, which adds exactly 0); fw: fine width.
inline void restrict_row(__global const float* q0, __global const float* q1, __global const float* q2,
                         __global const float* q3, float wy0, float wy1, float wy2, float wy3,
                         __global const uchar* restrict ck, __global float* restrict out, int fw, int x0, int x1,
                         __global const uchar* t0, __global const uchar* t1, __global const uchar* t2,
                         __global const uchar* t3) {
#define RESTRICT_ROW(q, fxa, fxb, fxc, fxd, wa, wd) \
  ((((0.0f + (wa) * (q)[fxa]) + 3.0f * (q)[fxb]) + 3.0f * (q)[fxc]) + (wd) * (q)[fxd])
#define RESTRICT_CELL(fxa, fxb, fxc, fxd, wa, wd)                                                                \
  {                                                                                                                \
    float acc = 0.0f;                                                                                              \
    acc += wy0 * RESTRICT_ROW(q0, fxa, fxb, fxc, fxd, wa, wd);                                                     \
    acc += wy1 * RESTRICT_ROW(q1, fxa, fxb, fxc, fxd, wa, wd);                                                     \
    acc += wy2 * RESTRICT_ROW(q2, fxa, fxb, fxc, fxd, wa, wd);                                                     \
    acc += wy3 * RESTRICT_ROW(q3, fxa, fxb, fxc, fxd, wa, wd);                                                     \
    out[x] = (ck[x] & 3u) == 1u ? acc : 0.0f;                                                                      \
  }
  int x = x0;
  // columns 2x - 1 .. 2x + 2; the first (x = 0) and the ones reaching past the fine grid are
  // clamped to column 2x with weight 0 (a coarse column always has fine column 2x)
#define RESTRICT_EDGE_CELL                                                                                         \
  {                                                                                                                \
    const int fa = x > 0 ? 2 * x - 1 : 2 * x, fc = 2 * x + 1 < fw ? 2 * x + 1 : 2 * x;                             \
    const int fd = 2 * x + 2 < fw ? 2 * x + 2 : 2 * x;                                                             \
    const float wa = x > 0 ? 1.0f : 0.0f, wc = 2 * x + 1 < fw ? 3.0f : 0.0f, wd = 2 * x + 2 < fw ? 1.0f : 0.0f;    \
    float acc = 0.0f;                                                                                              \
    acc += wy0 * ((((0.0f + wa * q0[fa]) + 3.0f * q0[2 * x]) + wc * q0[fc]) + wd * q0[fd]);                        \
    acc += wy1 * ((((0.0f + wa * q1[fa]) + 3.0f * q1[2 * x]) + wc * q1[fc]) + wd * q1[fd]);                        \
    acc += wy2 * ((((0.0f + wa * q2[fa]) + 3.0f * q2[2 * x]) + wc * q2[fc]) + wd * q2[fd]);                        \
    acc += wy3 * ((((0.0f + wa * q3[fa]) + 3.0f * q3[2 * x]) + wc * q3[fc]) + wd * q3[fd]);                        \
    out[x] = (ck[x] & 3u) == 1u ? acc : 0.0f;                                                                      \
  }
  for (; x < x1 && (x == 0 || 2 * x + 2 >= fw); ++x) RESTRICT_EDGE_CELL
  const int xb = min(x1, (fw - 2) / 2);  // 2x + 2 <= fw - 1
  for (; x < xb; ++x) RESTRICT_CELL(2 * x - 1, 2 * x, 2 * x + 1, 2 * x + 2, 1.0f, 1.0f)
  for (; x < x1; ++x) RESTRICT_EDGE_CELL
#undef RESTRICT_EDGE_CELL
#undef RESTRICT_CELL
#undef RESTRICT_ROW
  // Cells whose window holds a fine cell that leaves them out of its stencil (bit 2 of the
  // coarse transfer byte, rare: thin obstacles, detached groups): each fine cell's weight is
  // kept only where its transfer byte t0..t3 has this cell in the matching stencil slot.
  for (x = x0; x < x1; ++x) {
    if (!(ck[x] & 4u)) continue;
    float acc = 0.0f;
    acc += wy0 * restrict_masked_row(q0, t0, 0, fw, x);
    acc += wy1 * restrict_masked_row(q1, t1, 1, fw, x);
    acc += wy2 * restrict_masked_row(q2, t2, 1, fw, x);
    acc += wy3 * restrict_masked_row(q3, t3, 0, fw, x);
    out[x] = acc;
  }
}

// Row segments of the coarse grid (w, h = coarse size) from the scaled residual sc.
__kernel void mg_restrict(__global const float* restrict sc, int fw, int fh, __global const uchar* restrict tf,
                          __global const uchar* restrict ckind, __global float* restrict bc, int w, int h, int seg) {
  SEG_BEGIN
  __global const float* rows[4];
  __global const uchar* trows[4];
  float wy[4];
  for (int j = 0; j < 4; ++j) {
    const int fy = 2 * y - 1 + j;
    const int in = fy >= 0 && fy < fh;
    rows[j] = sc + (size_t)(in ? fy : 2 * y) * fw;
    trows[j] = tf + (size_t)(in ? fy : 2 * y) * fw;
    wy[j] = in ? (j == 0 || j == 3 ? 1.0f : 3.0f) : 0.0f;
  }
  restrict_row(rows[0], rows[1], rows[2], rows[3], wy[0], wy[1], wy[2], wy[3], ckind + r0, bc + r0, fw, x0, x1,
               trows[0], trows[1], trows[2], trows[3]);
}

// The residual and the restriction in one pass: one work-item per band of `band` coarse rows
// (w, h: the fine level; cw, ch: the coarse one); the scaled residual rows 2y - 1 .. 2y + 2 a
// coarse row y needs are kept in a ring of 4 rows (ring: 4 * w floats per band; the first row
// of a band is recomputed by the band above).
#define RESIDUAL_RESTRICT_BODY(RES_ROW)                                                               \
  const int k = get_global_id(0);                                                                     \
  const int cy0 = k * band;                                                                           \
  if (cy0 >= ch) return;                                                                              \
  const int cy1 = min(ch, cy0 + band);                                                                \
  __global float* restrict rg = ring + (size_t)k * 4 * w;                                             \
  int next = max(0, 2 * cy0 - 1); /* the next fine row to evaluate */                                 \
  for (int cy = cy0; cy < cy1; ++cy) {                                                                \
    for (; next <= min(h - 1, 2 * cy + 2); ++next) RES_ROW(rg + (size_t)(next % 4) * w, next);        \
    __global const float* q[4];                                                                       \
    __global const uchar* tq[4];                                                                      \
    float wy[4];                                                                                      \
    for (int j = 0; j < 4; ++j) {                                                                     \
      const int fy = 2 * cy - 1 + j;                                                                  \
      const int in = fy >= 0 && fy < h;                                                               \
      q[j] = rg + (size_t)((in ? fy : 2 * cy) % 4) * w;                                               \
      tq[j] = tcode + (size_t)(in ? fy : 2 * cy) * w;                                                 \
      wy[j] = in ? (j == 0 || j == 3 ? 1.0f : 3.0f) : 0.0f;                                           \
    }                                                                                                 \
    const size_t c0 = (size_t)cy * cw;                                                                \
    restrict_row(q[0], q[1], q[2], q[3], wy[0], wy[1], wy[2], wy[3], ckind + c0, bc + c0, w, 0, cw,   \
                 tq[0], tq[1], tq[2], tq[3]);                                                         \
  }

__kernel void mg_residual_restrict_fine(__global const uchar* restrict code, __global const float* restrict v,
                                        __global const float* restrict b, int w, int h,
                                        __global const uchar* restrict tcode, __global const uchar* restrict ckind,
                                        __global float* restrict bc, int cw, int ch, int band,
                                        __global float* restrict ring) {
#define RES_ROW_FINE(dst, fy) residual_row_fine(code, v, b, tcode, dst, w, h, fy, 0, w, 1)
  RESIDUAL_RESTRICT_BODY(RES_ROW_FINE)
#undef RES_ROW_FINE
}

__kernel void mg_residual_restrict_coarse(__global const float* restrict coef, __global const float* restrict v,
                                          __global const float* restrict b, int w, int h,
                                          __global const uchar* restrict tcode, __global const uchar* restrict ckind,
                                          __global float* restrict bc, int cw, int ch, int band,
                                          __global float* restrict ring) {
#define RES_ROW_COARSE(dst, fy) residual_row_coarse(coef, v, b, tcode, dst, w, h, fy, 0, w, 1)
  RESIDUAL_RESTRICT_BODY(RES_ROW_COARSE)
#undef RES_ROW_COARSE
}

// vf += P ec at free fine cells (prolong_row, in place). Row segments of the fine grid (w, h =
// fine size). Used where no smoothing pass follows (post_smooth = 0, fused_sweeps).
__kernel void mg_prolong(__global const float* restrict ec, int cw, int ch, __global const uchar* restrict tf,
                         __global float* vf, int w, int h, int seg) {
  SEG_BEGIN
  prolong_row(ec, cw, ch, tf + r0, vf + r0, vf + r0, y, x0, x1);
}

// ---- outer loop: float-float iterate (xh + xl) ---------------------------------------
// The outer-loop kernels run one work-item per band of `band` rows (global size ceil(h / band))
// and write one float2 partial sum per row (the host adds them in double), so the dot products
// and norms the loop needs come out of the passes that produce their operands.
inline float2 two_sum(float a, float b) {
  const float s = a + b;
  const float bb = s - a;
  const float e = (a - (s - bb)) + (b - bb);
  return (float2)(s, e);
}

#define BAND_BEGIN                     \
  const int k = get_global_id(0);      \
  const int yb0 = k * band;            \
  if (yb0 >= h) return;                \
  const int yb1 = min(h, yb0 + band);

#define ROW_POINTERS(yy)                 \
  const size_t r0 = (size_t)(yy) * w;    \
  const size_t rN = (yy) > 0 ? r0 - w : r0, rS = (yy) + 1 < h ? r0 + w : r0;

#define RETEX_FF_TERM(bit, idx)                                 \
  {                                                             \
    const float lh = xh[idx], ll = xl[idx];                     \
    const float qh = (c & (bit)) ? lh : ph;                     \
    const float ql = (c & (bit)) ? ll : pl;                     \
    const float2 d = two_sum(ph, -qh);                          \
    const float2 t = two_sum(S, d.x);                           \
    S = t.x;                                                    \
    E += t.y + d.y + (pl - ql);                                 \
  }

// r = b - A x for the original problem (fixed cells hold their values in xh, xl = 0), in
// float-float when mixed (else float), rounded to float; partial[y].x = the row's sum of r^2.
__kernel void mg_outer_residual(__global const uchar* restrict code, __global const float* restrict xh,
                                __global const float* restrict xl, __global const float* restrict b,
                                __global float* restrict r, int w, int h, int mixed, int band,
                                __global float2* restrict partial) {
  BAND_BEGIN
  for (int y = yb0; y < yb1; ++y) {
    ROW_POINTERS(y)
    const int x0 = 0, x1 = w;
    if (mixed) {
      // sum over in-domain neighbours of (x_p - x_q), each difference exact as (s, e); an
      // absent neighbour is replaced by the cell itself, whose difference is exactly 0
#define FF_CELL(xw, xe)                                 \
  {                                                     \
    const uint c = code[r0 + x];                        \
    float S = 0.0f, E = 0.0f;                           \
    const float ph = xh[r0 + x], pl = xl[r0 + x];       \
    RETEX_FF_TERM(KN, rN + x)                           \
    RETEX_FF_TERM(KS, rS + x)                           \
    RETEX_FF_TERM(KW, r0 + (xw))                        \
    RETEX_FF_TERM(KE, r0 + (xe))                        \
    const float2 u = two_sum(b[r0 + x], -S);            \
    r[r0 + x] = (c & KFREE) ? u.x + (u.y - E) : 0.0f;   \
  }
      int x = 0;
      FF_CELL(0, w > 1 ? 1 : 0)
      // interior in explicit float8 (the same operations lane by lane; the compiler does not
      // vectorize the scalar loop)
      for (x = 1; x + 8 < w; x += 8) {
        const uint8 c = convert_uint8(vload8(0, code + r0 + x));
        const float8 ph = vload8(0, xh + r0 + x), pl = vload8(0, xl + r0 + x);
        float8 S = (float8)(0.0f), E = (float8)(0.0f);
#define FF_TERM8(bit, idx)                                                      \
  {                                                                             \
    const int8 m = (c & (uint8)(bit)) != (uint8)(0u);                           \
    const float8 qh = select(ph, vload8(0, xh + (idx)), m);                     \
    const float8 ql = select(pl, vload8(0, xl + (idx)), m);                     \
    const float8 dx = ph - qh;                                                  \
    const float8 dbb = dx - ph;                                                 \
    const float8 dy = (ph - (dx - dbb)) + (-qh - dbb);                          \
    const float8 tx = S + dx;                                                   \
    const float8 tbb = tx - S;                                                  \
    const float8 ty = (S - (tx - tbb)) + (dx - tbb);                            \
    S = tx;                                                                     \
    E += ty + dy + (pl - ql);                                                   \
  }
        FF_TERM8(KN, rN + x)
        FF_TERM8(KS, rS + x)
        FF_TERM8(KW, r0 + x - 1)
        FF_TERM8(KE, r0 + x + 1)
#undef FF_TERM8
        const float8 bv = vload8(0, b + r0 + x);
        const float8 ux = bv + -S;
        const float8 ubb = ux - bv;
        const float8 uy = (bv - (ux - ubb)) + (-S - ubb);
        const int8 fr = (c & (uint8)(KFREE)) != (uint8)(0u);
        vstore8(select((float8)(0.0f), ux + (uy - E), fr), 0, r + r0 + x);
      }
      for (; x < w - 1; ++x) FF_CELL(x - 1, x + 1)
      if (w > 1) {
        x = w - 1;
        FF_CELL(x - 1, x)
      }
#undef FF_CELL
    } else {
      ROW_LOOP({
        const uint c = code[r0 + x];
        const float res = b[r0 + x] - ((float)popcount4(c) * xh[r0 + x] - FINE_SUM(xh, c));
        r[r0 + x] = (c & KFREE) ? res : 0.0f;
      })
    }
    partial[y] = row_dot2(r + r0, r + r0, r + r0, w);
  }
}

// Conjugate-gradient direction: p' = z + beta * p at free cells (0 elsewhere; z = p = 0 at cells
// that are not free) into pout, and partial[y] = (p'.A p', p'.r) over the row. A p' is evaluated
// from p' at the five stencil cells into `scratch` (one row per band, stays in cache; the update
// pass evaluates it again rather than storing it).
__kernel void mg_cg_direction(__global const uchar* restrict code, __global const float* restrict z,
                              __global const float* restrict p, __global float* restrict pout,
                              __global const float* restrict r, float beta, int w, int h, int band,
                              __global float* restrict scratch, __global float2* restrict partial) {
  BAND_BEGIN
  __global float* restrict qs = scratch + (size_t)k * w;
  for (int y = yb0; y < yb1; ++y) {
    ROW_POINTERS(y)
    const int x0 = 0, x1 = w;
    ROW_LOOP({
      const uint c = code[r0 + x];
      const float pc = z[r0 + x] + beta * p[r0 + x];
      float s = 0.0f;
      s += (float)(c & 1u) * (z[rN + x] + beta * p[rN + x]);
      s += (float)((c >> 1) & 1u) * (z[rS + x] + beta * p[rS + x]);
      s += (float)((c >> 2) & 1u) * (z[r0 + xw] + beta * p[r0 + xw]);
      s += (float)((c >> 3) & 1u) * (z[r0 + xe] + beta * p[r0 + xe]);
      const int fr = (c & KFREE) != 0;
      pout[r0 + x] = fr ? pc : 0.0f;
      qs[x] = fr ? (float)popcount4(c) * pc - s : 0.0f;
    })
    partial[y] = row_dot2(pout + r0, qs, r + r0, w);
  }
}

// The step: x += alpha * p at free cells (float-float when mixed). With update_r, also the
// recursive residual rout = rin - alpha * A p (A p from p at the five stencil cells, the same
// floats mg_cg_direction formed; 0 at cells that are not free), which replaces the float-float
// residual on most cycles, and partial[y].x = the row's sum of rout^2.
__kernel void mg_cg_update(__global const uchar* restrict code, __global float* restrict xh,
                           __global float* restrict xl, __global const float* restrict pd, float alpha, int w,
                           int h, int mixed, __global const float* restrict rin, __global float* restrict rout,
                           int update_r, int band, __global float2* restrict partial) {
  BAND_BEGIN
  for (int y = yb0; y < yb1; ++y) {
    ROW_POINTERS(y)
    if (mixed) {
      for (int x = 0; x < w; ++x) {
        const int fr = (code[r0 + x] & KFREE) != 0;
        const float oh = xh[r0 + x], ol = xl[r0 + x];
        const float d = alpha * pd[r0 + x];
        const float2 s = two_sum(oh, d);
        const float l = s.y + ol;
        const float hv = s.x + l;
        const float lv = l - (hv - s.x);
        xh[r0 + x] = fr ? hv : oh;
        xl[r0 + x] = fr ? lv : ol;
      }
    } else {
      for (int x = 0; x < w; ++x) {
        const float oh = xh[r0 + x];
        const float nv = oh + alpha * pd[r0 + x];
        xh[r0 + x] = (code[r0 + x] & KFREE) ? nv : oh;
      }
    }
    if (!update_r) continue;
    const int x0 = 0, x1 = w;
    ROW_LOOP({
      const uint c = code[r0 + x];
      float s = 0.0f;
      s += (float)(c & 1u) * pd[rN + x];
      s += (float)((c >> 1) & 1u) * pd[rS + x];
      s += (float)((c >> 2) & 1u) * pd[r0 + xw];
      s += (float)((c >> 3) & 1u) * pd[r0 + xe];
      const float q = (float)popcount4(c) * pd[r0 + x] - s;
      const float nr = rin[r0 + x] - alpha * q;
      rout[r0 + x] = (c & KFREE) ? nr : 0.0f;
    })
    partial[y] = row_dot2(rout + r0, rout + r0, rout + r0, w);
  }
}

// partial[k] = (sum a*b, sum a*c) over elements [k * chunk, (k + 1) * chunk) (c may equal b),
// summed by one work-item in 8 float lanes (no work-group barriers: PoCL runs barrier kernels
// far slower than plain ones). chunk is a multiple of 8. The host sums the partials in double.
// Used where no producing pass can form the dot products (post_smooth = 0, fused_sweeps).
__kernel void mg_dot2(__global const float* restrict a, __global const float* restrict b,
                      __global const float* restrict c, int n, int chunk, __global float2* restrict partial) {
  const int k = get_global_id(0);
  const int lo = k * chunk;
  if (lo >= n) return;
  partial[k] = row_dot2(a + lo, b + lo, c + lo, min(n, lo + chunk) - lo);
}
