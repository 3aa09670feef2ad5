// Geometric multigrid for the masked 5-point Poisson problem (lib/solve/multigrid.h).
// Twin: lib/solve/multigrid_ref.cpp (same float operations in the same order).
//
// Level 0 (fine) stores one code byte per cell: bits N S W E = that neighbour is in the
// domain (free or fixed), bit 4 = the cell is free (an unknown). Coarse levels store
// float4 (wE, wS, diag, d): east / south face weights and the diagonal; kind bytes
// (0 outside, 1 free, 2 fixed) drive the transfers. Corrections are 0 at non-free cells.
#pragma OPENCL FP_CONTRACT OFF

#define KN 1
#define KS 2
#define KW 4
#define KE 8
#define KFREE 16

inline int popcount4(uint c) { return (int)((c & 1u) + ((c >> 1) & 1u) + ((c >> 2) & 1u) + ((c >> 3) & 1u)); }

inline float fine_sum(__global const uchar* code, __global const float* v, int w, int x, int y, uint c) {
  const size_t i = (size_t)y * w + x;
  float s = 0.0f;
  if (c & KN) s += v[i - w];
  if (c & KS) s += v[i + w];
  if (c & KW) s += v[i - 1];
  if (c & KE) s += v[i + 1];
  return s;
}

inline float coarse_sum(__global const float4* coef, __global const float* v, int w, int h, int x, int y) {
  const size_t i = (size_t)y * w + x;
  const float4 k = coef[i];
  float s = 0.0f;
  if (y > 0) s += coef[i - w].y * v[i - w];
  if (y + 1 < h) s += k.y * v[i + w];
  if (x > 0) s += coef[i - 1].x * v[i - 1];
  if (x + 1 < w) s += k.x * v[i + 1];
  return s;
}

// Red (color 0, (x + y) even) or black half-sweep, in place. The launch covers ((w + 1) / 2, h):
// work-item gx owns the pair of cells (2gx, 2gx + 1) and updates the one of `color`;
// with zero_guess the iterate is taken as 0 and the other cell of the pair is written 0.
__kernel void mg_smooth_fine(__global const uchar* code, __global float* v, __global const float* b, int w, int h,
                             int color, int zero_guess) {
  const int gx = get_global_id(0), y = get_global_id(1);
  if (2 * gx >= w || y >= h) return;
  const int x = 2 * gx + ((color + y) & 1);
  const int other = x ^ 1;
  if (zero_guess && other < w) v[(size_t)y * w + other] = 0.0f;
  if (x >= w) return;
  const size_t i = (size_t)y * w + x;
  const uint c = code[i];
  if (!(c & KFREE)) {
    if (zero_guess) v[i] = 0.0f;
    return;
  }
  const float s = zero_guess ? 0.0f : fine_sum(code, v, w, x, y, c);
  v[i] = (b[i] + s) / (float)popcount4(c);
}

__kernel void mg_smooth_coarse(__global const float4* coef, __global float* v, __global const float* b, int w,
                               int h, int color, int zero_guess) {
  const int gx = get_global_id(0), y = get_global_id(1);
  if (2 * gx >= w || y >= h) return;
  const int x = 2 * gx + ((color + y) & 1);
  const int other = x ^ 1;
  if (zero_guess && other < w) v[(size_t)y * w + other] = 0.0f;
  if (x >= w) return;
  const size_t i = (size_t)y * w + x;
  const float diag = coef[i].z;
  if (!(diag > 0.0f)) {
    if (zero_guess) v[i] = 0.0f;
    return;
  }
  const float s = zero_guess ? 0.0f : coarse_sum(coef, v, w, h, x, y);
  v[i] = (b[i] + s) / diag;
}

// r = b - A v at free cells, 0 elsewhere.
__kernel void mg_residual_fine(__global const uchar* code, __global const float* v, __global const float* b,
                               __global float* r, int w, int h) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const uint c = code[i];
  if (!(c & KFREE)) {
    r[i] = 0.0f;
    return;
  }
  const float s = fine_sum(code, v, w, x, y, c);
  r[i] = b[i] - ((float)popcount4(c) * v[i] - s);
}

__kernel void mg_residual_coarse(__global const float4* coef, __global const float* v, __global const float* b,
                                 __global float* r, int w, int h) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const float diag = coef[i].z;
  if (!(diag > 0.0f)) {
    r[i] = 0.0f;
    return;
  }
  const float s = coarse_sum(coef, v, w, h, x, y);
  r[i] = b[i] - (diag * v[i] - s);
}

inline int in_domain(__global const uchar* kind, int w, int h, int x, int y) {
  return x >= 0 && y >= 0 && x < w && y < h && kind[(size_t)y * w + x] != 0;
}

// Full weighting bc = P^T r: coarse cell (cx, cy) gathers the free fine cells of its 4x4
// neighbourhood with their bilinear weights (9, 3, 3, 1) / (sum over in-domain coarse cells).
__kernel void mg_restrict(__global const float* r, __global const uchar* fkind, int fw, int fh,
                          __global const uchar* ckind, __global float* bc, int cw, int ch) {
  const int cx = get_global_id(0), cy = get_global_id(1);
  if (cx >= cw || cy >= ch) return;
  float acc = 0.0f;
  if (ckind[(size_t)cy * cw + cx] == 1) {
    for (int fy = 2 * cy - 1; fy <= 2 * cy + 2; ++fy)
      for (int fx = 2 * cx - 1; fx <= 2 * cx + 2; ++fx) {
        if (fx < 0 || fy < 0 || fx >= fw || fy >= fh || fkind[(size_t)fy * fw + fx] != 1) continue;
        const int px = fx >> 1, py = fy >> 1;
        const int sx = (fx & 1) ? px + 1 : px - 1, sy = (fy & 1) ? py + 1 : py - 1;
        const int norm = 9 + (in_domain(ckind, cw, ch, sx, py) ? 3 : 0) + (in_domain(ckind, cw, ch, px, sy) ? 3 : 0) +
                         (in_domain(ckind, cw, ch, sx, sy) ? 1 : 0);
        const int wt = (cx == px ? 3 : 1) * (cy == py ? 3 : 1);
        acc += ((float)wt / (float)norm) * r[(size_t)fy * fw + fx];
      }
  }
  bc[(size_t)cy * cw + cx] = acc;
}

// vf += P ec at free fine cells (bilinear, renormalized over the in-domain coarse cells).
__kernel void mg_prolong(__global const float* ec, __global const uchar* ckind, int cw, int ch,
                         __global const uchar* fkind, __global float* vf, int fw, int fh) {
  const int fx = get_global_id(0), fy = get_global_id(1);
  if (fx >= fw || fy >= fh) return;
  const size_t i = (size_t)fy * fw + fx;
  if (fkind[i] != 1) return;
  const int px = fx >> 1, py = fy >> 1;
  const int sx = (fx & 1) ? px + 1 : px - 1, sy = (fy & 1) ? py + 1 : py - 1;
  float num = 9.0f * ec[(size_t)py * cw + px];
  int norm = 9;
  if (in_domain(ckind, cw, ch, sx, py)) {
    num += 3.0f * ec[(size_t)py * cw + sx];
    norm += 3;
  }
  if (in_domain(ckind, cw, ch, px, sy)) {
    num += 3.0f * ec[(size_t)sy * cw + px];
    norm += 3;
  }
  if (in_domain(ckind, cw, ch, sx, sy)) {
    num += ec[(size_t)sy * cw + sx];
    norm += 1;
  }
  vf[i] += num / (float)norm;
}

// ---- outer loop: float-float iterate (xh + xl) ---------------------------------------
inline float2 two_sum(float a, float b) {
  const float s = a + b;
  const float bb = s - a;
  const float e = (a - (s - bb)) + (b - bb);
  return (float2)(s, e);
}

// r = b - A x for the original problem (fixed cells hold their values in xh, xl = 0), in
// float-float when mixed (else float), rounded to float; partial[group] = sum of r^2.
__kernel void mg_outer_residual(__global const uchar* code, __global const float* xh, __global const float* xl,
                                __global const float* b, __global float* r, int w, int h, int mixed,
                                __local float* scratch, __global float* partial) {
  const int x = get_global_id(0), y = get_global_id(1);
  const int lid = get_local_id(1) * get_local_size(0) + get_local_id(0);
  float res = 0.0f;
  if (x < w && y < h) {
    const size_t i = (size_t)y * w + x;
    const uint c = code[i];
    if (c & KFREE) {
      if (mixed) {
        // sum over in-domain neighbours of (x_p - x_q), each difference exact as (s, e)
        float S = 0.0f, E = 0.0f;
        const float ph = xh[i], pl = xl[i];
        size_t q[4];
        int n = 0;
        if (c & KN) q[n++] = i - w;
        if (c & KS) q[n++] = i + w;
        if (c & KW) q[n++] = i - 1;
        if (c & KE) q[n++] = i + 1;
        for (int k = 0; k < n; ++k) {
          const float2 d = two_sum(ph, -xh[q[k]]);
          const float2 t = two_sum(S, d.x);
          S = t.x;
          E += t.y + d.y + (pl - xl[q[k]]);
        }
        const float2 u = two_sum(b[i], -S);
        res = u.x + (u.y - E);
      } else {
        const float s = fine_sum(code, xh, w, x, y, c);
        res = b[i] - ((float)popcount4(c) * xh[i] - s);
      }
    }
    r[i] = res;
  }
  scratch[lid] = res * res;
  barrier(CLK_LOCAL_MEM_FENCE);
  const int n = get_local_size(0) * get_local_size(1);
  for (int s = n / 2; s > 0; s >>= 1) {
    if (lid < s) scratch[lid] += scratch[lid + s];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lid == 0) partial[get_group_id(1) * get_num_groups(0) + get_group_id(0)] = scratch[0];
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

// partial[group] = (sum a*b, sum a*c) over the group's elements (c may equal b).
__kernel void mg_dot2(__global const float* a, __global const float* b, __global const float* c, int n,
                      __local float2* scratch, __global float2* partial) {
  const int i = get_global_id(0), lid = get_local_id(0);
  float2 v = (float2)(0.0f);
  if (i < n) v = (float2)(a[i] * b[i], a[i] * c[i]);
  scratch[lid] = v;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int s = get_local_size(0) / 2; s > 0; s >>= 1) {
    if (lid < s) scratch[lid] += scratch[lid + s];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lid == 0) partial[get_group_id(0)] = scratch[0];
}

// p = z + beta * p.
__kernel void mg_axpy(__global const float* z, __global float* p, float beta, int n) {
  const int i = get_global_id(0);
  if (i < n) p[i] = z[i] + beta * p[i];
}
