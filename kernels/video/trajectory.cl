// Bilateral trajectory smoothing, one pass (Guo et al. §4.1.2; Fleishman et al. 2003 on curves).
// The algorithm is stated in lib/video/trajectory.h; twin: lib/video/trajectory_ref.cpp.
//
// Layout: trajectory i is row i of `stride` float2 (x, y); frame t lives at column radius + t,
// and the columns around the clip are padding (zeros, or copies: only ever read masked), so the
// 2R+1 neighbour loads of every lane need no clamping. One work-item computes LANES consecutive
// frames t0 .. t0+LANES-1 of one trajectory as explicit vectors: every lane shares the
// trajectory's span, each neighbour u is one contiguous vector load, and the per-lane window
// clipping is a select (no branches in the loops). Lanes outside the span (or past the clip)
// store their input unchanged.
// LANES: 1, 4, 8 or 16. DEGREE: 1 (line) or 2 (quadratic) local motion.
// AUTO_SIGMA: 1 = sigma_r = range_param * spatially weighted mean |h| / sqrt(pi/2) per window,
//             0 = sigma_r = range_param (pixels).

#ifndef LANES
#define LANES 16
#endif
#ifndef DEGREE
#define DEGREE 2
#endif
#ifndef AUTO_SIGMA
#define AUTO_SIGMA 1
#endif

#if LANES == 1
typedef float vf;
typedef int vi;
#define LANE_IDS 0
#define CVT_F(v) convert_float(v)
#define CVT_I(v) convert_int(v)
#define AS_VF(v) as_float(v)
inline void load_xy(__global const float* p, vf* x, vf* y) {
  const float2 a = vload2(0, p);
  *x = a.x;
  *y = a.y;
}
inline void store_xy(__global float* p, vf x, vf y) { vstore2((float2)(x, y), 0, p); }
#elif LANES == 4
typedef float4 vf;
typedef int4 vi;
#define LANE_IDS ((int4)(0, 1, 2, 3))
#define CVT_F(v) convert_float4(v)
#define CVT_I(v) convert_int4(v)
#define AS_VF(v) as_float4(v)
inline void load_xy(__global const float* p, vf* x, vf* y) {
  const float8 a = vload8(0, p);
  *x = a.even;
  *y = a.odd;
}
inline void store_xy(__global float* p, vf x, vf y) { vstore8(shuffle2(x, y, (uint8)(0, 4, 1, 5, 2, 6, 3, 7)), 0, p); }
#elif LANES == 8
typedef float8 vf;
typedef int8 vi;
#define LANE_IDS ((int8)(0, 1, 2, 3, 4, 5, 6, 7))
#define CVT_F(v) convert_float8(v)
#define CVT_I(v) convert_int8(v)
#define AS_VF(v) as_float8(v)
inline void load_xy(__global const float* p, vf* x, vf* y) {
  const float16 a = vload16(0, p);
  *x = a.even;
  *y = a.odd;
}
inline void store_xy(__global float* p, vf x, vf y) {
  vstore16(shuffle2(x, y, (uint16)(0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15)), 0, p);
}
#elif LANES == 16
typedef float16 vf;
typedef int16 vi;
#define LANE_IDS ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
#define CVT_F(v) convert_float16(v)
#define CVT_I(v) convert_int16(v)
#define AS_VF(v) as_float16(v)
inline void load_xy(__global const float* p, vf* x, vf* y) {
  const float16 a = vload16(0, p), b = vload16(1, p);
  *x = (float16)(a.even, b.even);
  *y = (float16)(a.odd, b.odd);
}
inline void store_xy(__global float* p, vf x, vf y) {
  vstore16(shuffle2(x, y, (uint16)(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23)), 0, p);
  vstore16(shuffle2(x, y, (uint16)(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31)), 1, p);
}
#else
#error "LANES must be 1, 4, 8 or 16"
#endif

// 2^y for y in [-126, 0]: 2^n e^(f ln 2), f in [-0.5, 0.5], Taylor to degree 7 (common/math.clh's
// rt_exp2, on vectors).
inline vf exp2_v(vf y) {
  const vi ni = CVT_I(y + 128.5f) - 128;  // round to nearest (truncation of a positive value)
  const vf t = (y - CVT_F(ni)) * 0.69314718056f;
  const vf p = 1.0f + t * (1.0f + t * (0.5f + t * (1.0f / 6.0f + t * (1.0f / 24.0f + t * (1.0f / 120.0f + t * (1.0f / 720.0f + t * (1.0f / 5040.0f)))))));
  return p * AS_VF((ni + 127) << 23);
}

__kernel void traj_smooth(__global const float* src, __global float* dst, int points, int segs, int stride,
                          int radius, __global const int* first_frame, __global const int* last_frame,
                          __constant float* spatial, float range_param) {
  const int gid = get_global_id(0);
  if (gid >= points * segs) return;
  const int i = gid / segs, t0 = (gid - i * segs) * LANES, R = radius;
  const size_t at = ((size_t)i * stride + R + t0) * 2;  // float offset of (i, t0)
  __global const float* row = src + at;
  const int first = first_frame[i], last = last_frame[i];
  const vi t = t0 + LANE_IDS;
  const vi valid = (t >= first) & (t <= last);
  // Per lane, the neighbour offsets u allowed: the window clipped to the span.
  const vi lo = max(first - t, -R), hi = min(last - t, R);
  vf cx, cy;
  load_xy(row, &cx, &cy);

  // Pass 1: weighted moments S_k = sum ws u^k and T_k = sum ws u^k d_s, d_s = p_s - p_t, over
  // the window (least squares weighted by the spatial Gaussian).
  vf s0 = 0.0f, s1 = 0.0f, s2 = 0.0f, s3 = 0.0f, s4 = 0.0f;
  vf t0x = 0.0f, t1x = 0.0f, t2x = 0.0f, t0y = 0.0f, t1y = 0.0f, t2y = 0.0f;
  for (int u = -R; u <= R; ++u) {
    vf x, y;
    load_xy(row + 2 * u, &x, &y);
    const vi m = ((vi)(u) >= lo) & ((vi)(u) <= hi);
    const vf w = select((vf)(0.0f), (vf)(spatial[u + R]), m);
    const vf dx = select((vf)(0.0f), x - cx, m) * w, dy = select((vf)(0.0f), y - cy, m) * w;
    const float fu = (float)u, fu2 = fu * fu;
    s0 += w;
    s1 = fma(w, (vf)(fu), s1);
    s2 = fma(w, (vf)(fu2), s2);
    s3 = fma(w, (vf)(fu2 * fu), s3);
    s4 = fma(w, (vf)(fu2 * fu2), s4);
    t0x += dx;
    t0y += dy;
    t1x = fma((vf)(fu), dx, t1x);
    t1y = fma((vf)(fu), dy, t1y);
    t2x = fma((vf)(fu2), dx, t2x);
    t2y = fma((vf)(fu2), dy, t2y);
  }
  const vi n = hi - lo + 1;  // samples in the window, the centre included
  const vf det1 = s0 * s2 - s1 * s1;
  vf bx = (s0 * t1x - s1 * t0x) / det1, by = (s0 * t1y - s1 * t0y) / det1;
  bx = select((vf)(0.0f), bx, n >= 2);
  by = select((vf)(0.0f), by, n >= 2);
  vf cxq = 0.0f, cyq = 0.0f;
#if DEGREE == 2
  {
    const vf c00 = s2 * s4 - s3 * s3, c01 = s2 * s3 - s1 * s4, c02 = s1 * s3 - s2 * s2;
    const vf c11 = s0 * s4 - s2 * s2, c12 = s1 * s2 - s0 * s3, c22 = s0 * s2 - s1 * s1;
    const vf inv = 1.0f / (s0 * c00 + s1 * c01 + s2 * c02);
    const vi quad = n >= 3;
    bx = select(bx, (c01 * t0x + c11 * t1x + c12 * t2x) * inv, quad);
    by = select(by, (c01 * t0y + c11 * t1y + c12 * t2y) * inv, quad);
    cxq = select((vf)(0.0f), (c02 * t0x + c12 * t1x + c22 * t2x) * inv, quad);
    cyq = select((vf)(0.0f), (c02 * t0y + c12 * t1y + c22 * t2y) * inv, quad);
  }
#endif

  // Pass 2: the offsets' spread (spatially weighted mean |h|) and their smallest |h|^2.
  vf min_r2 = INFINITY;
#if AUTO_SIGMA
  vf sum_abs = 0.0f, sum_ws = 0.0f;
#endif
  for (int u = -R; u <= R; ++u) {
    if (u == 0) continue;
    vf x, y;
    load_xy(row + 2 * u, &x, &y);
    const vi m = ((vi)(u) >= lo) & ((vi)(u) <= hi);
    const float fu = (float)u, fu2 = fu * fu;
    const vf hx = x - cx - fma(bx, (vf)(fu), cxq * fu2), hy = y - cy - fma(by, (vf)(fu), cyq * fu2);
    const vf r2 = fma(hx, hx, hy * hy);
    min_r2 = select(min_r2, fmin(min_r2, r2), m);
#if AUTO_SIGMA
    const float ws = spatial[u + R];
    sum_abs += select((vf)(0.0f), ws * sqrt(r2), m);
    sum_ws += select((vf)(0.0f), (vf)(ws), m);
#endif
  }
#if AUTO_SIGMA
  const vf sigma_r = range_param * (sum_abs / sum_ws) * (1.0f / 1.2533141373155003f);
#else
  const vf sigma_r = range_param;
#endif
  // log2(e) / (2 sigma_r^2), sigma_r^2 floored at 1e-20 (all offsets zero).
  const vf k = 0.72134752044f / fmax(sigma_r * sigma_r, 1e-20f);

  // Pass 3: the bilateral mean of the offsets (the common factor exp(-min|h|^2 / 2 sigma_r^2)
  // taken out: same normalized weights, no underflow).
  vf wsum = 0.0f, dxs = 0.0f, dys = 0.0f;
  for (int u = -R; u <= R; ++u) {
    if (u == 0) continue;
    vf x, y;
    load_xy(row + 2 * u, &x, &y);
    const vi m = ((vi)(u) >= lo) & ((vi)(u) <= hi);
    const float fu = (float)u, fu2 = fu * fu;
    const vf hx = x - cx - fma(bx, (vf)(fu), cxq * fu2), hy = y - cy - fma(by, (vf)(fu), cyq * fu2);
    const vf r2 = fma(hx, hx, hy * hy);
    const vf e = exp2_v(clamp((min_r2 - r2) * k, -126.0f, 0.0f));
    const vf w = select((vf)(0.0f), spatial[u + R] * e, m);
    wsum += w;
    dxs = fma(w, hx, dxs);
    dys = fma(w, hy, dys);
  }
  const vi move = valid & (wsum > 0.0f);
  const vf inv_w = 1.0f / wsum;
  store_xy(dst + at, select(cx, fma(dxs, inv_w, cx), move), select(cy, fma(dys, inv_w, cy), move));
}
