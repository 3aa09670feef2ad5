// Bilateral trajectory smoothing, one pass (Guo et al. §4.1.2; Fleishman et al. 2003 on curves).
// The algorithm is stated in lib/video/trajectory.h; twin: lib/video/trajectory_ref.cpp.
//
// Layout (planar, made from the interleaved float2 rows by traj_planar): trajectory i is the
// x row at src + 2 i stride and the y row `stride` floats after it; frame t lives at column
// radius + t, and the columns around the clip are padding (zeros, or copies: only ever read
// masked), so the 2R+1 neighbour loads of every lane need no clamping and are plain vector
// loads (no deinterleaving shuffles). One work-item computes LANES consecutive
// frames t0 .. t0+LANES-1 of one trajectory as explicit vectors: every lane shares the
// trajectory's span, each neighbour u is one contiguous vector load, and the per-lane window
// clipping is a select (no branches in the loops). Lanes outside the span (or past the clip)
// store their input unchanged.
// LANES: 1, 4, 8 or 16. DEGREE: 1 (line) or 2 (quadratic) local motion.
// AUTO_SIGMA: 1 = sigma_r = range_param * the window's offset spread (per-axis RMS, from the
//             fit's moments, no extra pass), 0 = sigma_r = range_param (pixels).
// ONE_SIDED: 1 = the motion is a blend of the whole window's fit and its two halves' fits,
//            weighted by their residuals (keeps steps; three fits and their residuals per sample).
// Work-items whose LANES frames all have the whole window inside the span (the common case) run
// the same arithmetic without the masks (smooth_lanes with masked = 0).

#define RETEX_ABI_16_WIDE  // LANES 16: float16 arguments (common/abi.clh)
#include "common/abi.clh"

#ifndef LANES
#define LANES 16
#endif
#ifndef DEGREE
#define DEGREE 2
#endif
#ifndef AUTO_SIGMA
#define AUTO_SIGMA 1
#endif
#ifndef ONE_SIDED
#define ONE_SIDED 0
#endif

#if LANES == 1
typedef float vf;
typedef int vi;
#define LANE_IDS 0
#define CVT_F(v) convert_float(v)
#define CVT_I(v) convert_int(v)
#define AS_VF(v) as_float(v)
#define as_int_v(v) as_int(v)
#define VLOAD(p) (*(p))
#define VSTORE(v, p) (*(p) = (v))
#elif LANES == 4
typedef float4 vf;
typedef int4 vi;
#define LANE_IDS ((int4)(0, 1, 2, 3))
#define CVT_F(v) convert_float4(v)
#define CVT_I(v) convert_int4(v)
#define AS_VF(v) as_float4(v)
#define as_int_v(v) as_int4(v)
#define VLOAD(p) vload4(0, p)
#define VSTORE(v, p) vstore4(v, 0, p)
#elif LANES == 8
typedef float8 vf;
typedef int8 vi;
#define LANE_IDS ((int8)(0, 1, 2, 3, 4, 5, 6, 7))
#define CVT_F(v) convert_float8(v)
#define CVT_I(v) convert_int8(v)
#define AS_VF(v) as_float8(v)
#define as_int_v(v) as_int8(v)
#define VLOAD(p) vload8(0, p)
#define VSTORE(v, p) vstore8(v, 0, p)
#elif LANES == 16
typedef float16 vf;
typedef int16 vi;
#define LANE_IDS ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
#define CVT_F(v) convert_float16(v)
#define CVT_I(v) convert_int16(v)
#define AS_VF(v) as_float16(v)
#define as_int_v(v) as_int16(v)
#define VLOAD(p) vload16(0, p)
#define VSTORE(v, p) vstore16(v, 0, p)
#else
#error "LANES must be 1, 4, 8 or 16"
#endif

// 2^y for y in [-126, 0]: 2^n 2^f, n = round(y) (by the 1.5 * 2^23 shifter: exact in the
// default round-to-nearest mode; no fast-math option is set), f in [-0.5, 0.5], 2^f by Taylor
// to degree 5 in f ln 2 (relative error < 3e-6: weights, normalized afterwards).
inline vf exp2_v(vf y) {
  const vf shifted = y + 12582912.0f;  // n in the low mantissa bits
  const vf f = y - (shifted - 12582912.0f);
  const vf p = 1.0f + f * (0.69314718056f + f * (0.24022650695f + f * (0.05550410866f + f * (0.00961812911f + f * 0.00133335581f))));
  return p * AS_VF((as_int_v(shifted) << 23) + 0x3f800000);
}

#if ONE_SIDED
// Weighted least-squares motion over the per-lane window [a, b] (a <= 0 <= b), every neighbour
// masked: the same moments and cofactors as smooth_lanes' pass 1, for the one-sided fits.
inline void fit_window(__global const float* row, int stride, int R, vf cx, vf cy, vi a, vi b,
                       __constant float* spatial, vf* bx, vf* by, vf* cxq, vf* cyq) {
  vf s0 = 0.0f, s1 = 0.0f, s2 = 0.0f, s3 = 0.0f, s4 = 0.0f;
  vf t0x = 0.0f, t1x = 0.0f, t2x = 0.0f, t0y = 0.0f, t1y = 0.0f, t2y = 0.0f;
  for (int u = -R; u <= R; ++u) {
    const float fu = (float)u, fu2 = fu * fu;
    const vi m = ((vi)(u) >= a) & ((vi)(u) <= b);
    const vf w = select((vf)(0.0f), (vf)(spatial[R + u]), m);
    const vf wx = w * select((vf)(0.0f), VLOAD(row + u) - cx, m);
    const vf wy = w * select((vf)(0.0f), VLOAD(row + stride + u) - cy, m);
    s0 += w;
    s1 = fma(w, (vf)(fu), s1);
    s2 = fma(w, (vf)(fu2), s2);
    s3 = fma(w, (vf)(fu2 * fu), s3);
    s4 = fma(w, (vf)(fu2 * fu2), s4);
    t0x += wx;
    t0y += wy;
    t1x = fma((vf)(fu), wx, t1x);
    t1y = fma((vf)(fu), wy, t1y);
    t2x = fma((vf)(fu2), wx, t2x);
    t2y = fma((vf)(fu2), wy, t2y);
  }
  const vi n = b - a + 1;
  const vf det1 = s0 * s2 - s1 * s1;
  *bx = select((vf)(0.0f), (s0 * t1x - s1 * t0x) / det1, n >= 2);
  *by = select((vf)(0.0f), (s0 * t1y - s1 * t0y) / det1, n >= 2);
  *cxq = 0.0f;
  *cyq = 0.0f;
#if DEGREE == 2
  const vf c00 = s2 * s4 - s3 * s3, c01 = s2 * s3 - s1 * s4, c02 = s1 * s3 - s2 * s2;
  const vf c11 = s0 * s4 - s2 * s2, c12 = s1 * s2 - s0 * s3, c22 = s0 * s2 - s1 * s1;
  const vf inv = 1.0f / (s0 * c00 + s1 * c01 + s2 * c02);
  const vi quad = n >= 3;
  *bx = select(*bx, (c01 * t0x + c11 * t1x + c12 * t2x) * inv, quad);
  *by = select(*by, (c01 * t0y + c11 * t1y + c12 * t2y) * inv, quad);
  *cxq = select((vf)(0.0f), (c02 * t0x + c12 * t1x + c22 * t2x) * inv, quad);
  *cyq = select((vf)(0.0f), (c02 * t0y + c12 * t1y + c22 * t2y) * inv, quad);
#endif
}

// Spatially weighted mean |h|^2 over the neighbours (u != 0) of [a, b] from the motion (b, c);
// INFINITY where the window has no neighbour.
inline vf mean_offset2(__global const float* row, int stride, int R, vf cx, vf cy, vi a, vi b,
                       __constant float* spatial, vf bx, vf by, vf cxq, vf cyq) {
  vf sum = 0.0f, wsum = 0.0f;
  for (int u = -R; u <= R; ++u) {
    if (u == 0) continue;
    const float fu = (float)u, fu2 = fu * fu;
    const vi m = ((vi)(u) >= a) & ((vi)(u) <= b);
    const vf hx = VLOAD(row + u) - cx - fma(bx, (vf)(fu), cxq * fu2);
    const vf hy = VLOAD(row + stride + u) - cy - fma(by, (vf)(fu), cyq * fu2);
    const vf w = select((vf)(0.0f), (vf)(spatial[R + u]), m);
    sum += select((vf)(0.0f), w * fma(hx, hx, hy * hy), m);
    wsum += w;
  }
  return select((vf)(INFINITY), sum / wsum, wsum > 0.0f);
}
#endif

// The LANES samples at `row` (frame t = t0 + lane; lo/hi: the u range of each lane's window).
// masked = 0: every lane has the whole window [-R, R] (no selects). Writes LANES samples at out.
__attribute__((always_inline)) inline void smooth_lanes(__global const float* row, __global float* out, int stride,
                                                        int R, vi valid, vi lo, vi hi, __constant float* spatial,
                                                        float spatial_log2, float range_param, float blend_tau,
                                                        const int masked) {
  const vf cx = VLOAD(row), cy = VLOAD(row + stride);

#if ONE_SIDED
  // The whole window's fit and the fits of its left [lo, 0] and right [0, hi] halves, blended by
  // exp(-(r_k - r_min) / tau r_min) of their mean squared offsets r_k: near a step one half is
  // clean and takes over (the twin has the same blend).
  vf bk[3], byk[3], ck[3], cyk[3], rk[3];
  const vi zero = 0;
  fit_window(row, stride, R, cx, cy, lo, hi, spatial, &bk[0], &byk[0], &ck[0], &cyk[0]);
  fit_window(row, stride, R, cx, cy, lo, zero, spatial, &bk[1], &byk[1], &ck[1], &cyk[1]);
  fit_window(row, stride, R, cx, cy, zero, hi, spatial, &bk[2], &byk[2], &ck[2], &cyk[2]);
  rk[0] = mean_offset2(row, stride, R, cx, cy, lo, hi, spatial, bk[0], byk[0], ck[0], cyk[0]);
  rk[1] = mean_offset2(row, stride, R, cx, cy, lo, zero, spatial, bk[1], byk[1], ck[1], cyk[1]);
  rk[2] = mean_offset2(row, stride, R, cx, cy, zero, hi, spatial, bk[2], byk[2], ck[2], cyk[2]);
  const vf r_min = fmin(rk[0], fmin(rk[1], rk[2]));
  const vf inv_t = -1.44269504089f / (blend_tau * fmax(r_min, 1e-12f));
  vf asum = 0.0f, bx = 0.0f, by = 0.0f, cxq = 0.0f, cyq = 0.0f, r_blend = 0.0f;
  for (int j = 0; j < 3; ++j) {
    const vi finite = rk[j] < INFINITY;
    const vf al = select((vf)(0.0f), exp2_v(fmax((rk[j] - r_min) * inv_t, -126.0f)), finite);
    asum += al;
    bx = fma(al, bk[j], bx);
    by = fma(al, byk[j], by);
    cxq = fma(al, ck[j], cxq);
    cyq = fma(al, cyk[j], cyq);
    r_blend = fma(al, select((vf)(0.0f), rk[j], finite), r_blend);
  }
  const vf ainv = select((vf)(0.0f), 1.0f / asum, asum > 0.0f);
  bx *= ainv;
  by *= ainv;
  cxq *= ainv;
  cyq *= ainv;
#if AUTO_SIGMA
  const vf sigma2 = (range_param * range_param * 0.5f) * (r_blend * ainv);
#endif
#else
  // Pass 1: spatially weighted moments over the window, d_s = p_s - p_t:
  // S_k = sum ws u^k, T_k = sum ws u^k d_s, Q = sum ws |d_s|^2. The centre (d = 0) adds ws(0) to
  // S0; the loop takes the neighbours in pairs (+u, -u): two independent chains, shared scalars.
  vf s0 = spatial[R], s1 = 0.0f, s2 = 0.0f, s3 = 0.0f, s4 = 0.0f;
  float z0 = spatial[R], z2 = 0.0f, z4 = 0.0f;  // the same, unmasked: a symmetric window (S1 = S3 = 0)
  vf t0x = 0.0f, t1x = 0.0f, t2x = 0.0f, t0y = 0.0f, t1y = 0.0f, t2y = 0.0f, qa = 0.0f, qb = 0.0f;
  for (int u = 1; u <= R; ++u) {
    const float fu = (float)u, fu2 = fu * fu, ws = spatial[R + u];  // spatial is symmetric
    vf dxp = VLOAD(row + u) - cx, dyp = VLOAD(row + stride + u) - cy;
    vf dxm = VLOAD(row - u) - cx, dym = VLOAD(row + stride - u) - cy;
    vf wp = ws, wm = ws;
    if (masked) {
      const vi mp = (vi)(u) <= hi, mm = (vi)(-u) >= lo;
      wp = select((vf)(0.0f), wp, mp);
      wm = select((vf)(0.0f), wm, mm);
      dxp = select((vf)(0.0f), dxp, mp);
      dyp = select((vf)(0.0f), dyp, mp);
      dxm = select((vf)(0.0f), dxm, mm);
      dym = select((vf)(0.0f), dym, mm);
      const vf sw = wp + wm, dw = wp - wm;
      s0 += sw;
      s1 = fma(dw, (vf)(fu), s1);
      s2 = fma(sw, (vf)(fu2), s2);
      s3 = fma(dw, (vf)(fu2 * fu), s3);
      s4 = fma(sw, (vf)(fu2 * fu2), s4);
    } else {
      z0 = fma(2.0f, ws, z0);
      z2 = fma(2.0f * ws, fu2, z2);
      z4 = fma(2.0f * ws, fu2 * fu2, z4);
    }
    if (masked) {
      const vf wxp = wp * dxp, wyp = wp * dyp, wxm = wm * dxm, wym = wm * dym;
      const vf sx = wxp + wxm, sy = wyp + wym;
      t0x += sx;
      t0y += sy;
      t1x = fma((vf)(fu), wxp - wxm, t1x);
      t1y = fma((vf)(fu), wyp - wym, t1y);
      t2x = fma((vf)(fu2), sx, t2x);
      t2y = fma((vf)(fu2), sy, t2y);
      qa = fma(wxp, dxp, fma(wyp, dyp, qa));
      qb = fma(wxm, dxm, fma(wym, dym, qb));
    } else {  // the same sums with the (scalar) weight factored out of each pair
      const float wsu = ws * fu, wsu2 = wsu * fu;
      const vf sx = dxp + dxm, sy = dyp + dym;
      t0x = fma((vf)(ws), sx, t0x);
      t0y = fma((vf)(ws), sy, t0y);
      t1x = fma((vf)(wsu), dxp - dxm, t1x);
      t1y = fma((vf)(wsu), dyp - dym, t1y);
      t2x = fma((vf)(wsu2), sx, t2x);
      t2y = fma((vf)(wsu2), sy, t2y);
      qa = fma((vf)(ws), fma(dxp, dxp, dyp * dyp), qa);
      qb = fma((vf)(ws), fma(dxm, dxm, dym * dym), qb);
    }
  }
  const vf q = qa + qb;
  if (!masked) {
    s0 = z0;
    s1 = 0.0f;
    s2 = z2;
    s3 = 0.0f;
    s4 = z4;
  }
  // Local motion: weighted least squares d(u) = a + b u + c u^2 (degree lowered to the window's
  // samples - 1), by cofactors of [S0 S1 S2; S1 S2 S3; S2 S3 S4].
  const vi n = hi - lo + 1;  // samples in the window, the centre included
  const vf det1 = s0 * s2 - s1 * s1;
  vf bx = (s0 * t1x - s1 * t0x) / det1, by = (s0 * t1y - s1 * t0y) / det1;
  vf cxq = 0.0f, cyq = 0.0f;
  if (masked) {
    bx = select((vf)(0.0f), bx, n >= 2);
    by = select((vf)(0.0f), by, n >= 2);
  }
#if DEGREE == 2
  {
    const vf c00 = s2 * s4 - s3 * s3, c01 = s2 * s3 - s1 * s4, c02 = s1 * s3 - s2 * s2;
    const vf c11 = s0 * s4 - s2 * s2, c12 = s1 * s2 - s0 * s3, c22 = s0 * s2 - s1 * s1;
    const vf inv = 1.0f / (s0 * c00 + s1 * c01 + s2 * c02);
    const vf qbx = (c01 * t0x + c11 * t1x + c12 * t2x) * inv, qby = (c01 * t0y + c11 * t1y + c12 * t2y) * inv;
    cxq = (c02 * t0x + c12 * t1x + c22 * t2x) * inv;
    cyq = (c02 * t0y + c12 * t1y + c22 * t2y) * inv;
    if (masked) {
      const vi quad = n >= 3;
      bx = select(bx, qbx, quad);
      by = select(by, qby, quad);
      cxq = select((vf)(0.0f), cxq, quad);
      cyq = select((vf)(0.0f), cyq, quad);
    } else {
      bx = qbx;
      by = qby;
    }
  }
#endif

#if AUTO_SIGMA
  // sum_{s != t} ws |h_s|^2 = Q - 2 (b.T1 + c.T2) + |b|^2 S2 + 2 b.c S3 + |c|^2 S4 (the centre's
  // h is 0), over sum_{s != t} ws = S0 - 1; sigma_r^2 = range_param^2 * (that / 2) per axis.
  const vf bb = bx * bx + by * by, bc = bx * cxq + by * cyq, cc = cxq * cxq + cyq * cyq;
  const vf sum_h2 = q - 2.0f * (bx * t1x + by * t1y + cxq * t2x + cyq * t2y) + bb * s2 + 2.0f * bc * s3 + cc * s4;
  const vf sigma2 = (range_param * range_param * 0.5f) * fmax(sum_h2, 0.0f) / (s0 - 1.0f);
  // No minimum taken out here: the weighted mean exponent is 1 / range_param^2, so the nearest
  // neighbours' weights never underflow.
#endif
#endif  // ONE_SIDED
#if !AUTO_SIGMA
  // Pass 2 (fixed sigma_r): the smallest |h|^2, taken out of the exponents below (the same
  // normalized weights; without it a far outlier's weights would all underflow).
  vf min_r2 = INFINITY;
  for (int u = -R; u <= R; ++u) {
    if (u == 0) continue;
    vf x, y;
    x = VLOAD(row + u);
    y = VLOAD(row + stride + u);
    const float fu = (float)u, fu2 = fu * fu;
    const vf hx = x - cx - fma(bx, (vf)(fu), cxq * fu2), hy = y - cy - fma(by, (vf)(fu), cyq * fu2);
    const vf r2 = fma(hx, hx, hy * hy);
    if (masked) {
      const vi m = ((vi)(u) >= lo) & ((vi)(u) <= hi);
      min_r2 = select(min_r2, fmin(min_r2, r2), m);
    } else {
      min_r2 = fmin(min_r2, r2);
    }
  }
  const vf sigma2 = range_param * range_param;
#endif
  // The weight ws exp(-|h|^2 / 2 sigma_r^2) as one 2^y: y = log2(ws) + nk |h|^2 (+ the minimum's
  // share), nk = -log2(e) / (2 sigma_r^2), sigma_r^2 floored at 1e-20 (all offsets zero);
  // log2(ws) = u^2 * spatial_log2 (spatial_log2 = -log2(e) / (2 sigma_s^2)).
  const vf nk = -0.72134752044f / fmax(sigma2, 1e-20f);
#if !AUTO_SIGMA
  const vf base = -min_r2 * nk;
#endif

  // Pass 3: the bilateral mean of the offsets h_s = d_s - b u - c u^2, neighbours in pairs:
  // with e = p_t + c u^2 and l = b u, h(+u) = p(+u) - e - l, h(-u) = p(-u) - e + l.
  vf wa = 0.0f, wb = 0.0f, dxa = 0.0f, dxb = 0.0f, dya = 0.0f, dyb = 0.0f;
  for (int u = 1; u <= R; ++u) {
    const float fu = (float)u, fu2 = fu * fu, lws = fu2 * spatial_log2;
    const vf ex = fma(cxq, (vf)(fu2), cx), ey = fma(cyq, (vf)(fu2), cy), lx = bx * fu, ly = by * fu;
    const vf hxp = (VLOAD(row + u) - ex) - lx, hyp = (VLOAD(row + stride + u) - ey) - ly;
    const vf hxm = (VLOAD(row - u) - ex) + lx, hym = (VLOAD(row + stride - u) - ey) + ly;
    const vf r2p = fma(hxp, hxp, hyp * hyp), r2m = fma(hxm, hxm, hym * hym);
#if AUTO_SIGMA
    vf wp = exp2_v(fmax(fma(r2p, nk, (vf)(lws)), -126.0f));
    vf wm = exp2_v(fmax(fma(r2m, nk, (vf)(lws)), -126.0f));
#else
    vf wp = exp2_v(fmax(fma(r2p, nk, base + lws), -126.0f));
    vf wm = exp2_v(fmax(fma(r2m, nk, base + lws), -126.0f));
#endif
    if (masked) {
      wp = select((vf)(0.0f), wp, (vi)(u) <= hi);
      wm = select((vf)(0.0f), wm, (vi)(-u) >= lo);
    }
    wa += wp;
    wb += wm;
    dxa = fma(wp, hxp, dxa);
    dxb = fma(wm, hxm, dxb);
    dya = fma(wp, hyp, dya);
    dyb = fma(wm, hym, dyb);
  }
  const vf wsum = wa + wb, dxs = dxa + dxb, dys = dya + dyb;
  const vf inv_w = 1.0f / wsum;
  vf ox = fma(dxs, inv_w, cx), oy = fma(dys, inv_w, cy);
  if (masked) {
    const vi move = valid & (wsum > 0.0f);
    ox = select(cx, ox, move);
    oy = select(cy, oy, move);
  }
  VSTORE(ox, out);
  VSTORE(oy, out + stride);
}

__kernel void traj_smooth(__global const float* src, __global float* dst, int points, int segs, int stride,
                          int radius, __global const int* first_frame, __global const int* last_frame,
                          __constant float* spatial, float spatial_log2, float range_param,
                          float blend_tau) {
  const int gid = get_global_id(0);
  if (gid >= points * segs) return;
  const int i = gid / segs, t0 = (gid - i * segs) * LANES, R = radius;
  const size_t at = (size_t)i * 2 * stride + R + t0;  // float offset of x(i, t0)
  const int first = first_frame[i], last = last_frame[i];
  const vi t = t0 + LANE_IDS;
  const vi valid = (t >= first) & (t <= last);
  // Per lane, the neighbour offsets u allowed: the window clipped to the span.
  const vi lo = max(first - t, -R), hi = min(last - t, R);
  if (t0 + LANES - 1 < first || t0 > last) {  // no lane inside the span: copy through
    VSTORE(VLOAD(src + at), dst + at);
    VSTORE(VLOAD(src + at + stride), dst + at + stride);
  } else if (t0 - R >= first && t0 + LANES - 1 + R <= last)
    smooth_lanes(src + at, dst + at, stride, R, valid, lo, hi, spatial, spatial_log2, range_param, blend_tau, 0);
  else
    smooth_lanes(src + at, dst + at, stride, R, valid, lo, hi, spatial, spatial_log2, range_param, blend_tau, 1);
}

// Interleaved padded rows (x0 y0 x1 y1 ..., `stride` float2 per row) <-> the planar rows above
// (`stride` x then `stride` y per row); one work-item per 8 float2 of a row (stride is a
// multiple of 8).
__kernel void traj_planar(__global const float* interleaved, __global float* planar, int points, int stride) {
  const int c = get_global_id(0) * 8, i = get_global_id(1);
  if (c >= stride || i >= points) return;
  const size_t r = (size_t)i * 2 * stride;
  const float16 p = vload16(0, interleaved + r + 2 * c);
  vstore8(p.even, 0, planar + r + c);
  vstore8(p.odd, 0, planar + r + stride + c);
}

__kernel void traj_interleave(__global const float* planar, __global float* interleaved, int points, int stride) {
  const int c = get_global_id(0) * 8, i = get_global_id(1);
  if (c >= stride || i >= points) return;
  const size_t r = (size_t)i * 2 * stride;
  const float8 x = vload8(0, planar + r + c), y = vload8(0, planar + r + stride + c);
  vstore16(shuffle2(x, y, (uint16)(0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15)), 0, interleaved + r + 2 * c);
}
