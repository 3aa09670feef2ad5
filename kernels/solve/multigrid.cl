// Geometric multigrid for the masked 5-point Poisson problem (lib/solve/multigrid.h).
// Twin: lib/solve/multigrid_ref.cpp (same float operations in the same order).
//
// Level 0 (fine) stores one code byte per cell: bits N S W E = that neighbour is in the
// domain (free or fixed), bit 4 = the cell is free (an unknown). Coarse levels store
// float4 (wE, wS, diag, d): east / south face weights and the diagonal. Transfer bytes
// (bits 0-1: kind 0 outside, 1 free, 2 fixed; bits 4-6: which coarse side cells of the
// bilinear stencil are in the domain) drive the transfers. Corrections are 0 at non-free cells.
#pragma OPENCL FP_CONTRACT OFF

#define KN 1
#define KS 2
#define KW 4
#define KE 8
#define KFREE 16

inline int popcount4(uint c) { return (int)((c & 1u) + ((c >> 1) & 1u) + ((c >> 2) & 1u) + ((c >> 3) & 1u)); }

// Neighbour sums with clamped indices and 0/1 weights: every load is in bounds and
// contiguous across work-items (PoCL vectorizes them); absent neighbours add 0.
inline float fine_sum(__global const float* v, int w, size_t i, uint c) {
  const size_t iN = (c & KN) ? i - w : i, iS = (c & KS) ? i + w : i;
  const size_t iW = (c & KW) ? i - 1 : i, iE = (c & KE) ? i + 1 : i;
  float s = 0.0f;
  s += (float)(c & 1u) * v[iN];
  s += (float)((c >> 1) & 1u) * v[iS];
  s += (float)((c >> 2) & 1u) * v[iW];
  s += (float)((c >> 3) & 1u) * v[iE];
  return s;
}

inline float coarse_sum(__global const float4* coef, __global const float* v, int w, int h, int x, int y, size_t i) {
  const size_t iN = y > 0 ? i - w : i, iS = y + 1 < h ? i + w : i;
  const size_t iW = x > 0 ? i - 1 : i, iE = x + 1 < w ? i + 1 : i;
  const float4 k = coef[i];
  const float wN = y > 0 ? coef[iN].y : 0.0f, wS = y + 1 < h ? k.y : 0.0f;
  const float wW = x > 0 ? coef[iW].x : 0.0f, wE = x + 1 < w ? k.x : 0.0f;
  float s = 0.0f;
  s += wN * v[iN];
  s += wS * v[iS];
  s += wW * v[iW];
  s += wE * v[iE];
  return s;
}

// Red (color 0, (x + y) even) or black half-sweep, in place (a cell of one colour reads only
// cells of the other). With zero_guess the iterate is taken as 0 and every cell not updated is
// written 0 (this replaces clearing the correction before the first sweep).
__kernel void mg_smooth_fine(__global const uchar* code, __global float* v, __global const float* b, int w, int h,
                             int color, int zero_guess) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const uint c = code[i];
  if (((x + y) & 1) != color || !(c & KFREE)) {
    if (zero_guess) v[i] = 0.0f;
    return;
  }
  const float s = zero_guess ? 0.0f : fine_sum(v, w, i, c);
  v[i] = (b[i] + s) / (float)popcount4(c);
}

__kernel void mg_smooth_coarse(__global const float4* coef, __global float* v, __global const float* b, int w,
                               int h, int color, int zero_guess) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const float diag = coef[i].z;
  if (((x + y) & 1) != color || !(diag > 0.0f)) {
    if (zero_guess) v[i] = 0.0f;
    return;
  }
  const float s = zero_guess ? 0.0f : coarse_sum(coef, v, w, h, x, y, i);
  v[i] = (b[i] + s) / diag;
}

// One full red-black sweep in a single pass (the two half-sweeps above, same arithmetic):
// each work-group loads its tile of the old iterate with a 2-cell halo into local memory,
// updates the red cells of the tile and a 1-cell halo there, then the black cells of the tile,
// and writes the tile to vout (ping-pong: vout != vin, so neighbouring groups read old values).
// `tile` holds (lx + 4) * (ly + 4) floats. COARSE selects the float4-coefficient operator.
#define SWEEP_BODY(OPERATOR_SUM, DIAG, FREE)                                                        \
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
    tile[t] = (b[i] + (OPERATOR_SUM)) / (DIAG);                                                    \
  }                                                                                                \
  barrier(CLK_LOCAL_MEM_FENCE);                                                                    \
  {                                                                                                \
    const int x = get_global_id(0), y = get_global_id(1);                                          \
    if (x < w && y < h) {                                                                          \
      const size_t i = (size_t)y * w + x;                                                          \
      const int t = (get_local_id(1) + 2) * tw + get_local_id(0) + 2;                              \
      float out = tile[t];                                                                         \
      if (((x + y) & 1) == 1 && (FREE)) out = (b[i] + (OPERATOR_SUM)) / (DIAG);                    \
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

inline float coarse_tile_sum(__global const float4* coef, __local const float* tile, int t, int tw, int w, int h,
                             int x, int y, size_t i) {
  const float4 k = coef[i];
  const float wN = y > 0 ? coef[i - w].y : 0.0f, wS = y + 1 < h ? k.y : 0.0f;
  const float wW = x > 0 ? coef[i - 1].x : 0.0f, wE = x + 1 < w ? k.x : 0.0f;
  float s = 0.0f;
  s += wN * tile[t - tw];
  s += wS * tile[t + tw];
  s += wW * tile[t - 1];
  s += wE * tile[t + 1];
  return s;
}

__kernel void mg_sweep_fine(__global const uchar* code, __global const float* vin, __global float* vout,
                            __global const float* b, int w, int h, int zero_guess, __local float* tile) {
  SWEEP_BODY(fine_tile_sum(tile, t, tw, code[i]), (float)popcount4(code[i]), code[i] & KFREE)
}

__kernel void mg_sweep_coarse(__global const float4* coef, __global const float* vin, __global float* vout,
                              __global const float* b, int w, int h, int zero_guess, __local float* tile) {
  SWEEP_BODY(coarse_tile_sum(coef, tile, t, tw, w, h, x, y, i), coef[i].z, coef[i].z > 0.0f)
}

// Normalization of a fine cell's bilinear stencil from its transfer byte (bits 4, 5, 6).
inline float transfer_norm(uint t) {
  return (float)(9 + 3 * (int)((t >> 4) & 1u) + 3 * (int)((t >> 5) & 1u) + (int)((t >> 6) & 1u));
}

// r = b - A v at free cells, 0 elsewhere; with scaled != 0, r / transfer_norm(tcode) (the
// first step of the restriction, fused here).
__kernel void mg_residual_fine(__global const uchar* code, __global const float* v, __global const float* b,
                               __global float* r, int w, int h, __global const uchar* tcode, int scaled) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const uint c = code[i];
  if (!(c & KFREE)) {
    r[i] = 0.0f;
    return;
  }
  const float s = fine_sum(v, w, i, c);
  const float res = b[i] - ((float)popcount4(c) * v[i] - s);
  r[i] = scaled ? res / transfer_norm(tcode[i]) : res;
}

__kernel void mg_residual_coarse(__global const float4* coef, __global const float* v, __global const float* b,
                                 __global float* r, int w, int h, __global const uchar* tcode, int scaled) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const float diag = coef[i].z;
  if (!(diag > 0.0f)) {
    r[i] = 0.0f;
    return;
  }
  const float s = coarse_sum(coef, v, w, h, x, y, i);
  const float res = b[i] - (diag * v[i] - s);
  r[i] = scaled ? res / transfer_norm(tcode[i]) : res;
}

__constant float kW1[4] = {1.0f, 3.0f, 3.0f, 1.0f};

// Full weighting bc = P^T r from the scaled residual sc (0 at non-free fine cells): the fixed
// tensor stencil (1 3 3 1) x (1 3 3 1) over the 4x4 fine cells around coarse cell (cx, cy).
__kernel void mg_restrict(__global const float* sc, int fw, int fh, __global const uchar* ckind, __global float* bc,
                          int cw, int ch) {
  const int cx = get_global_id(0), cy = get_global_id(1);
  if (cx >= cw || cy >= ch) return;
  // rows / columns outside the fine grid read a clamped cell with weight 0 (adds exactly 0)
  float acc = 0.0f;
  if ((ckind[(size_t)cy * cw + cx] & 3u) == 1u) {
    int fxs[4];
    float wx[4];
    for (int i = 0; i < 4; ++i) {
      const int fx = 2 * cx - 1 + i;
      const int in = fx >= 0 && fx < fw;
      fxs[i] = in ? fx : 2 * cx;
      wx[i] = in ? kW1[i] : 0.0f;
    }
    for (int j = 0; j < 4; ++j) {
      const int fy = 2 * cy - 1 + j;
      const int in = fy >= 0 && fy < fh;
      __global const float* row_p = sc + (size_t)(in ? fy : 2 * cy) * fw;
      float row = 0.0f;
      row += wx[0] * row_p[fxs[0]];
      row += wx[1] * row_p[fxs[1]];
      row += wx[2] * row_p[fxs[2]];
      row += wx[3] * row_p[fxs[3]];
      acc += (in ? kW1[j] : 0.0f) * row;
    }
  }
  bc[(size_t)cy * cw + cx] = acc;
}

// vf += P ec at free fine cells: bilinear (9, 3, 3, 1) over the in-domain coarse cells
// (transfer byte bits), renormalized; corrections are 0 at non-free coarse cells.
__kernel void mg_prolong(__global const float* ec, int cw, int ch, __global const uchar* tf, __global float* vf, int fw,
                         int fh) {
  const int fx = get_global_id(0), fy = get_global_id(1);
  if (fx >= fw || fy >= fh) return;
  const size_t i = (size_t)fy * fw + fx;
  const uint t = tf[i];
  if ((t & 3u) != 1u) return;
  const int px = fx >> 1, py = fy >> 1;
  const int ax = (t >> 4) & 1u, ay = (t >> 5) & 1u, axy = (t >> 6) & 1u;
  const int sx = ax ? ((fx & 1) ? px + 1 : px - 1) : px, sy = ay ? ((fy & 1) ? py + 1 : py - 1) : py;
  const int dx = axy ? ((fx & 1) ? px + 1 : px - 1) : px, dy = axy ? ((fy & 1) ? py + 1 : py - 1) : py;
  const float ex = ax ? ec[(size_t)py * cw + sx] : 0.0f;
  const float ey = ay ? ec[(size_t)sy * cw + px] : 0.0f;
  const float exy = axy ? ec[(size_t)dy * cw + dx] : 0.0f;
  const float num = ((9.0f * ec[(size_t)py * cw + px] + 3.0f * ex) + 3.0f * ey) + exy;
  vf[i] += num / transfer_norm(t);
}

// ---- outer loop: float-float iterate (xh + xl) ---------------------------------------
inline float2 two_sum(float a, float b) {
  const float s = a + b;
  const float bb = s - a;
  const float e = (a - (s - bb)) + (b - bb);
  return (float2)(s, e);
}

// r = b - A x for the original problem (fixed cells hold their values in xh, xl = 0), in
// float-float when mixed (else float), rounded to float.
__kernel void mg_outer_residual(__global const uchar* code, __global const float* xh, __global const float* xl,
                                __global const float* b, __global float* r, int w, int h, int mixed) {
  const int x = get_global_id(0), y = get_global_id(1);
  float res = 0.0f;
  if (x < w && y < h) {
    const size_t i = (size_t)y * w + x;
    const uint c = code[i];
    if (c & KFREE) {
      if (mixed) {
        // sum over in-domain neighbours of (x_p - x_q), each difference exact as (s, e); an
        // absent neighbour is replaced by the cell itself, whose difference is exactly 0
        float S = 0.0f, E = 0.0f;
        const float ph = xh[i], pl = xl[i];
        // int offsets from the cell (0 = the cell itself) keep the loads vectorizable
        const int o0 = (c & KN) ? -w : 0, o1 = (c & KS) ? w : 0, o2 = (c & KW) ? -1 : 0, o3 = (c & KE) ? 1 : 0;
        __global const float* hp = xh + i;
        __global const float* lp = xl + i;
#define RETEX_FF_TERM(o)                        \
  {                                             \
    const float2 d = two_sum(ph, -hp[o]);       \
    const float2 t = two_sum(S, d.x);           \
    S = t.x;                                    \
    E += t.y + d.y + (pl - lp[o]);              \
  }
        RETEX_FF_TERM(o0)
        RETEX_FF_TERM(o1)
        RETEX_FF_TERM(o2)
        RETEX_FF_TERM(o3)
#undef RETEX_FF_TERM
        const float2 u = two_sum(b[i], -S);
        res = u.x + (u.y - E);
      } else {
        const float s = fine_sum(xh, w, i, c);
        res = b[i] - ((float)popcount4(c) * xh[i] - s);
      }
    }
    r[i] = res;
  }
}

// x += alpha * e at free cells (float-float when mixed).
__kernel void mg_outer_correct(__global const uchar* code, __global float* xh, __global float* xl,
                               __global const float* e, float alpha, int n, int mixed) {
  const int i = get_global_id(0);
  if (i >= n || !(code[i] & KFREE)) return;
  const float d = alpha * e[i];
  if (mixed) {
    const float2 s = two_sum(xh[i], d);
    const float lo = s.y + xl[i];
    const float hi = s.x + lo;
    xh[i] = hi;
    xl[i] = lo - (hi - s.x);
  } else {
    xh[i] += d;
  }
}

// partial[k] = (sum a*b, sum a*c) over elements [k * chunk, (k + 1) * chunk) (c may equal b),
// summed serially by one work-item: no work-group barriers (PoCL runs barrier kernels far
// slower than plain ones). The host sums the partials in double.
__kernel void mg_dot2(__global const float* a, __global const float* b, __global const float* c, int n, int chunk,
                      __global float2* partial) {
  const int k = get_global_id(0);
  const int lo = k * chunk;
  if (lo >= n) return;
  const int hi = min(n, lo + chunk);
  float2 acc = (float2)(0.0f);
  for (int i = lo; i < hi; ++i) acc += (float2)(a[i] * b[i], a[i] * c[i]);
  partial[k] = acc;
}

// Conjugate-gradient direction and its operator product in one pass: p' = z + beta * p and
// q = A p', evaluated from p' at the five stencil cells (both written; mg_dot2 then forms
// p'.q and p'.r).
__kernel void mg_krylov_apply(__global const uchar* code, __global const float* z, __global const float* p,
                              __global float* pout, __global float* q, float beta, int w, int h) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const uint c = code[i];
  if (!(c & KFREE)) {
    pout[i] = 0.0f;
    q[i] = 0.0f;
    return;
  }
  const size_t iN = (c & KN) ? i - w : i, iS = (c & KS) ? i + w : i;
  const size_t iW = (c & KW) ? i - 1 : i, iE = (c & KE) ? i + 1 : i;
  // fixed neighbours have z = p = 0, so p' = 0 there as well
  const float pc = z[i] + beta * p[i];
  float s = 0.0f;
  s += (float)(c & 1u) * (z[iN] + beta * p[iN]);
  s += (float)((c >> 1) & 1u) * (z[iS] + beta * p[iS]);
  s += (float)((c >> 2) & 1u) * (z[iW] + beta * p[iW]);
  s += (float)((c >> 3) & 1u) * (z[iE] + beta * p[iE]);
  pout[i] = pc;
  q[i] = (float)popcount4(c) * pc - s;
}
