// Variational dense-flow refinement (Brox et al. 2004 energy, lagged-nonlinearity
// fixed point + red-black SOR), one pyramid level at a time. Images are float grey
// in grey levels (0..255). Every multi-channel buffer is PLANAR (channel k of pixel p at
// k * w * h + p), so that neighbouring work-items load neighbouring floats (PoCL
// vectorizes across work-items). Planes:
//   flow   (2): u, v
//   derivs (7): I, Ix, Iy, Ixx, Ixy, Iyy, g (edge weight)     (flow_derivs)
//   terms  (8): Ix, Iy, Iz, Ixx, Ixy, Iyy, Ixz, Iyz; all zero where the target leaves the image
//   coef   (6): A11, A12, A22, b1, b2, s                        (flow_coeffs)
// Sizes are kernel arguments. Twin: lib/video/flow_ref.cpp.
#define PL(buf, k) buf[(size_t)(k) * n + p]
// Pixels per work-item (row segments; see flow_sor). The host's kSegment in lib/video/flow.cpp.
#define FLOW_SEGMENT 128

inline int clampi(int i, int n) { return clamp(i, 0, n - 1); }

inline float img_at(__global const float* I, int w, int h, int x, int y) {
  return I[(size_t)clampi(y, h) * w + clampi(x, w)];
}

// First derivatives with the 5-point stencil (-1 8 0 -8 1)/12, second derivatives with
// 3-point central differences; replicated borders. Plane 6: the edge-aware smoothness
// factor g = exp(-edge_k * |grad I|^(1/2)).
__kernel void flow_derivs(__global const float* restrict I, int w, int h, float edge_k, __global float* restrict out) {
  const int seg = get_global_id(0), y = get_global_id(1);
  const int xs = seg * FLOW_SEGMENT;
  if (xs >= w || y >= h) return;
  const int xe = min(xs + FLOW_SEGMENT, w);
  const size_t n = (size_t)w * h;
  // Clamped rows (replicated borders), hoisted out of the loop.
  __global const float* rm2 = I + (size_t)clampi(y - 2, h) * w;
  __global const float* rm1 = I + (size_t)clampi(y - 1, h) * w;
  __global const float* r0 = I + (size_t)y * w;
  __global const float* rp1 = I + (size_t)clampi(y + 1, h) * w;
  __global const float* rp2 = I + (size_t)clampi(y + 2, h) * w;
  // Interior columns [2, w - 3] need no clamping: their loop reads contiguous floats (PoCL's
  // loop vectorizer turns it into vector loads); the border columns take the clamped loop.
  const int ia = max(xs, 2), ib = min(xe, w - 2);
  for (int x = xs; x < xe; ++x) {
    if (x == ia && ia < ib) x = ib;  // interior done below
    if (x >= xe) break;
    const size_t p = (size_t)y * w + x;
    const int xm2 = max(x - 2, 0), xm1 = max(x - 1, 0), xp1 = min(x + 1, w - 1), xp2 = min(x + 2, w - 1);
    const float c = r0[x];
    const float ix = (r0[xm2] - 8.0f * r0[xm1] + 8.0f * r0[xp1] - r0[xp2]) * (1.0f / 12.0f);
    const float iy = (rm2[x] - 8.0f * rm1[x] + 8.0f * rp1[x] - rp2[x]) * (1.0f / 12.0f);
    PL(out, 0) = c;
    PL(out, 1) = ix;
    PL(out, 2) = iy;
    PL(out, 3) = r0[xp1] - 2.0f * c + r0[xm1];
    PL(out, 4) = 0.25f * (rp1[xp1] - rp1[xm1] - rm1[xp1] + rm1[xm1]);
    PL(out, 5) = rp1[x] - 2.0f * c + rm1[x];
    PL(out, 6) = edge_k > 0.0f ? exp(-edge_k * sqrt(sqrt(ix * ix + iy * iy))) : 1.0f;
  }
  __global float* restrict o0 = out + (size_t)y * w;
  __global float* restrict o1 = o0 + n;
  __global float* restrict o2 = o1 + n;
  __global float* restrict o3 = o2 + n;
  __global float* restrict o4 = o3 + n;
  __global float* restrict o5 = o4 + n;
  __global float* restrict o6 = o5 + n;
  for (int x = ia; x < ib; ++x) {
    const float c = r0[x];
    const float ix = (r0[x - 2] - 8.0f * r0[x - 1] + 8.0f * r0[x + 1] - r0[x + 2]) * (1.0f / 12.0f);
    const float iy = (rm2[x] - 8.0f * rm1[x] + 8.0f * rp1[x] - rp2[x]) * (1.0f / 12.0f);
    o0[x] = c;
    o1[x] = ix;
    o2[x] = iy;
    o3[x] = r0[x + 1] - 2.0f * c + r0[x - 1];
    o4[x] = 0.25f * (rp1[x + 1] - rp1[x - 1] - rm1[x + 1] + rm1[x - 1]);
    o5[x] = rp1[x] - 2.0f * c + rm1[x];
  }
  if (edge_k > 0.0f) {
    for (int x = ia; x < ib; ++x) o6[x] = exp(-edge_k * sqrt(sqrt(o1[x] * o1[x] + o2[x] * o2[x])));
  } else {
    for (int x = ia; x < ib; ++x) o6[x] = 1.0f;
  }
}

// Samples frame 1's derivatives at x + flow (bilinear) and forms the linearized data
// terms: spatial derivatives averaged over both frames, temporal differences of
// brightness (Iz) and gradient (Ixz, Iyz). A pixel whose target leaves the image gets
// zero terms (only the smoothness acts there).
__kernel void flow_warp(__global const float* restrict d0, __global const float* restrict d1, int w, int h,
                        __global const float* restrict flow, __global float* restrict terms) {
  const int seg = get_global_id(0), y = get_global_id(1);
  const int xs = seg * FLOW_SEGMENT;
  if (xs >= w || y >= h) return;
  const int xe = min(xs + FLOW_SEGMENT, w);
  for (int x = xs; x < xe; ++x) {
    const size_t n = (size_t)w * h, p = (size_t)y * w + x;
    const float sx = x + PL(flow, 0), sy = y + PL(flow, 1);
    const bool inside = sx >= 0.0f && sy >= 0.0f && sx <= (float)(w - 1) && sy <= (float)(h - 1);
    const float cx = inside ? sx : 0.0f, cy = inside ? sy : 0.0f;
    const int x0 = min((int)cx, max(w - 2, 0)), y0 = min((int)cy, max(h - 2, 0));
    const int x1 = min(x0 + 1, w - 1), y1 = min(y0 + 1, h - 1);
    const float ax = cx - x0, ay = cy - y0;
    const float w00 = (1.0f - ax) * (1.0f - ay), w10 = ax * (1.0f - ay), w01 = (1.0f - ax) * ay, w11 = ax * ay;
    const size_t q00 = (size_t)y0 * w + x0, q10 = (size_t)y0 * w + x1, q01 = (size_t)y1 * w + x0,
                 q11 = (size_t)y1 * w + x1;
    float s[6];
    for (int k = 0; k < 6; ++k) {
      __global const float* d = d1 + (size_t)k * n;
      s[k] = w00 * d[q00] + w10 * d[q10] + w01 * d[q01] + w11 * d[q11];
    }
    const float m = inside ? 1.0f : 0.0f;
    PL(terms, 0) = m * 0.5f * (PL(d0, 1) + s[1]);
    PL(terms, 1) = m * 0.5f * (PL(d0, 2) + s[2]);
    PL(terms, 2) = m * (s[0] - PL(d0, 0));
    PL(terms, 3) = m * 0.5f * (PL(d0, 3) + s[3]);
    PL(terms, 4) = m * 0.5f * (PL(d0, 4) + s[4]);
    PL(terms, 5) = m * 0.5f * (PL(d0, 5) + s[5]);
    PL(terms, 6) = m * (s[1] - PL(d0, 1));
    PL(terms, 7) = m * (s[2] - PL(d0, 2));
  }
}

// One lagged-nonlinearity step: Charbonnier weights of the brightness and gradient
// residuals at the current flow (linearized around the warp flow fw) give the 2x2
// data system A [u v]' + b; the smoothness weight s = alpha * g / sqrt(|grad u|^2 +
// |grad v|^2 + eps_s^2), g the edge-aware factor of derivs plane 6.
__kernel void flow_coeffs(__global const float* terms, __global const float* d0, __global const float* flow,
                          __global const float* fw, int w, int h, float delta, float gamma, float alpha,
                          float eps, float eps_s, __global float* coef) {
  const int seg = get_global_id(0), y = get_global_id(1);
  const int xs = seg * FLOW_SEGMENT;
  if (xs >= w || y >= h) return;
  const int xe = min(xs + FLOW_SEGMENT, w);
  for (int x = xs; x < xe; ++x) {
    const size_t n = (size_t)w * h, p = (size_t)y * w + x;
    const float ix = PL(terms, 0), iy = PL(terms, 1), iz = PL(terms, 2), ixx = PL(terms, 3), ixy = PL(terms, 4),
                iyy = PL(terms, 5), ixz = PL(terms, 6), iyz = PL(terms, 7);
    const float uw = PL(fw, 0), vw = PL(fw, 1);
    const float u = PL(flow, 0), v = PL(flow, 1);
    const float du = u - uw, dv = v - vw;
    const float rb = iz + ix * du + iy * dv;
    const float rgx = ixz + ixx * du + ixy * dv, rgy = iyz + ixy * du + iyy * dv;
    const float pb = delta * rsqrt(rb * rb + eps * eps);
    const float pg = gamma * rsqrt(rgx * rgx + rgy * rgy + eps * eps);
    const float cb = iz - ix * uw - iy * vw;
    const float cgx = ixz - ixx * uw - ixy * vw, cgy = iyz - ixy * uw - iyy * vw;
    // Smoothness: forward differences (zero past the last row/column).
    const size_t px = (x + 1 < w) ? p + 1 : p, py = (y + 1 < h) ? p + w : p;
    const float ux = flow[px] - u, vx = flow[n + px] - v;
    const float uy = flow[py] - u, vy = flow[n + py] - v;
    PL(coef, 0) = pb * ix * ix + pg * (ixx * ixx + ixy * ixy);
    PL(coef, 1) = pb * ix * iy + pg * (ixx * ixy + ixy * iyy);
    PL(coef, 2) = pb * iy * iy + pg * (ixy * ixy + iyy * iyy);
    PL(coef, 3) = pb * ix * cb + pg * (ixx * cgx + ixy * cgy);
    PL(coef, 4) = pb * iy * cb + pg * (ixy * cgx + iyy * cgy);
    PL(coef, 5) = alpha * PL(d0, 6) * rsqrt(ux * ux + vx * vx + uy * uy + vy * vy + eps_s * eps_s);
  }
}

// flow_warp and flow_coeffs fused for the first lagged-nonlinearity step of a warp
// (current flow == warp flow, so du = dv = 0): one pass over the pixels that samples
// frame 1's derivatives at x + flow and writes the 6 coefficient planes directly (no
// terms buffer, no copy of the warp flow). Same values as flow_warp then flow_coeffs
// with fw = flow. Twin: ref::flowWarpCoeffs.
__kernel void flow_warp_coeffs(__global const float* restrict d0, __global const float* restrict d1, int w, int h,
                               __global const float* restrict flow, float delta, float gamma, float alpha, float eps,
                               float eps_s, __global float* restrict coef) {
  const int seg = get_global_id(0), y = get_global_id(1);
  const int xs = seg * FLOW_SEGMENT;
  if (xs >= w || y >= h) return;
  const int xe = min(xs + FLOW_SEGMENT, w);
  for (int x = xs; x < xe; ++x) {
    const size_t n = (size_t)w * h, p = (size_t)y * w + x;
    const float u = PL(flow, 0), v = PL(flow, 1);
    const float sx = x + u, sy = y + v;
    const bool inside = sx >= 0.0f && sy >= 0.0f && sx <= (float)(w - 1) && sy <= (float)(h - 1);
    const float cx = inside ? sx : 0.0f, cy = inside ? sy : 0.0f;
    const int x0 = min((int)cx, max(w - 2, 0)), y0 = min((int)cy, max(h - 2, 0));
    const int x1 = min(x0 + 1, w - 1), y1 = min(y0 + 1, h - 1);
    const float ax = cx - x0, ay = cy - y0;
    const float w00 = (1.0f - ax) * (1.0f - ay), w10 = ax * (1.0f - ay), w01 = (1.0f - ax) * ay, w11 = ax * ay;
    const size_t q00 = (size_t)y0 * w + x0, q10 = (size_t)y0 * w + x1, q01 = (size_t)y1 * w + x0,
                 q11 = (size_t)y1 * w + x1;
#define FLOW_TAP(k) (w00 * d1[(k) * n + q00] + w10 * d1[(k) * n + q10] + w01 * d1[(k) * n + q01] + w11 * d1[(k) * n + q11])
    const float s[6] = {FLOW_TAP(0), FLOW_TAP(1), FLOW_TAP(2), FLOW_TAP(3), FLOW_TAP(4), FLOW_TAP(5)};
#undef FLOW_TAP
    const float m = inside ? 1.0f : 0.0f;
    const float ix = m * 0.5f * (PL(d0, 1) + s[1]);
    const float iy = m * 0.5f * (PL(d0, 2) + s[2]);
    const float iz = m * (s[0] - PL(d0, 0));
    const float ixx = m * 0.5f * (PL(d0, 3) + s[3]);
    const float ixy = m * 0.5f * (PL(d0, 4) + s[4]);
    const float iyy = m * 0.5f * (PL(d0, 5) + s[5]);
    const float ixz = m * (s[1] - PL(d0, 1));
    const float iyz = m * (s[2] - PL(d0, 2));
    const float pb = delta * rsqrt(iz * iz + eps * eps);
    const float pg = gamma * rsqrt(ixz * ixz + iyz * iyz + eps * eps);
    const float cb = iz - ix * u - iy * v;
    const float cgx = ixz - ixx * u - ixy * v, cgy = iyz - ixy * u - iyy * v;
    const size_t px = (x + 1 < w) ? p + 1 : p, py = (y + 1 < h) ? p + w : p;
    const float ux = flow[px] - u, vx = flow[n + px] - v;
    const float uy = flow[py] - u, vy = flow[n + py] - v;
    PL(coef, 0) = pb * ix * ix + pg * (ixx * ixx + ixy * ixy);
    PL(coef, 1) = pb * ix * iy + pg * (ixx * ixy + ixy * iyy);
    PL(coef, 2) = pb * iy * iy + pg * (ixy * ixy + iyy * iyy);
    PL(coef, 3) = pb * ix * cb + pg * (ixx * cgx + ixy * cgy);
    PL(coef, 4) = pb * iy * cb + pg * (ixy * cgx + iyy * cgy);
    PL(coef, 5) = alpha * PL(d0, 6) * rsqrt(ux * ux + vx * vx + uy * uy + vy * vy + eps_s * eps_s);
  }
}

// One red-black SOR half sweep of (A + L_s) [u v]' = -b over the pixels with
// (x + y) % 2 == color; L_s is the 4-neighbour Laplacian with edge weights
// (s_p + s_q) / 2 (no flux across the image border). Launch shape: one work-item per
// row segment of FLOW_SEGMENT pixels (global (ceil(w / FLOW_SEGMENT), h)), a loop over
// the segment with unconditional (clamped) loads and selects, which PoCL vectorizes
// (one work-item per pixel did not, see docs/kernels.md's multigrid notes).
__kernel void flow_sor(__global float* restrict flow, __global const float* restrict coef, int w, int h, int color, float omega) {
  const int seg = get_global_id(0), y = get_global_id(1);
  const int xs = seg * FLOW_SEGMENT;
  if (xs >= w || y >= h) return;
  const int xe = min(xs + FLOW_SEGMENT, w);
  const size_t n = (size_t)w * h, row = (size_t)y * w;
  __global const float* s = coef + 5 * n;
  __global float* fu = flow;
  __global float* fv = flow + n;
  const size_t up = y > 0 ? row - w : row, dn = y + 1 < h ? row + w : row;
  const float wu = y > 0 ? 1.0f : 0.0f, wd = y + 1 < h ? 1.0f : 0.0f;
  for (int x = xs + ((xs + y + color) & 1); x < xe; x += 2) {
    const size_t p = row + x;
    const int xl = max(x - 1, 0), xr = min(x + 1, w - 1);
    const float ml = x > 0 ? 1.0f : 0.0f, mr = x + 1 < w ? 1.0f : 0.0f;
    const float sp = s[p];
    const float kl = ml * 0.5f * (sp + s[row + xl]);
    const float kr = mr * 0.5f * (sp + s[row + xr]);
    const float ku = wu * 0.5f * (sp + s[up + x]);
    const float kd = wd * 0.5f * (sp + s[dn + x]);
    const float sw = kl + kr + ku + kd;
    const float su = kl * fu[row + xl] + kr * fu[row + xr] + ku * fu[up + x] + kd * fu[dn + x];
    const float sv = kl * fv[row + xl] + kr * fv[row + xr] + ku * fv[up + x] + kd * fv[dn + x];
    float u = fu[p], v = fv[p];
    const float c0 = coef[p], c1 = coef[n + p], c2 = coef[2 * n + p], c3 = coef[3 * n + p], c4 = coef[4 * n + p];
    const float d1 = c0 + sw, d2 = c2 + sw;
    u = d1 > 0.0f ? (1.0f - omega) * u + omega * (su - c3 - c1 * v) / d1 : u;
    v = d2 > 0.0f ? (1.0f - omega) * v + omega * (sv - c4 - c1 * u) / d2 : v;
    fu[p] = u;
    fv[p] = v;
  }
}

// Bilinear resize of a flow field to dw x dh (pixel centres aligned), vectors scaled by
// the size ratio. src_interleaved / dst_interleaved: that buffer holds (u, v) pairs per
// pixel (a host CV_32FC2 Mat's layout) instead of planes, so that the host uploads and
// downloads fields without splitting or merging them (a same-size call is an exact
// layout conversion: weights 1 and 0, scale 1). Row segments of FLOW_SEGMENT destination
// pixels per work-item.
__kernel void flow_resize(__global const float* restrict src, int sw, int sh, int src_interleaved,
                          __global float* restrict dst, int dw, int dh, int dst_interleaved) {
  const int seg = get_global_id(0), y = get_global_id(1);
  const int xs = seg * FLOW_SEGMENT;
  if (xs >= dw || y >= dh) return;
  const int xe = min(xs + FLOW_SEGMENT, dw);
  const size_t sn = (size_t)sw * sh, dn = (size_t)dw * dh;
  // Element (channel c, pixel i): interleaved 2 i + c, planar c n + i.
  const size_t sstep = src_interleaved ? 2 : 1, soff = src_interleaved ? 1 : sn;
  const size_t dstep = dst_interleaved ? 2 : 1, doff = dst_interleaved ? 1 : dn;
  const float rx = (float)sw / (float)dw, ry = (float)sh / (float)dh;
  for (int x = xs; x < xe; ++x) {
    const float fx = clamp((x + 0.5f) * rx - 0.5f, 0.0f, (float)(sw - 1));
    const float fy = clamp((y + 0.5f) * ry - 0.5f, 0.0f, (float)(sh - 1));
    const int x0 = (int)fx, y0 = (int)fy;
    const int x1 = min(x0 + 1, sw - 1), y1 = min(y0 + 1, sh - 1);
    const float ax = fx - x0, ay = fy - y0;
    const size_t a = ((size_t)y0 * sw + x0) * sstep, b = ((size_t)y0 * sw + x1) * sstep;
    const size_t c = ((size_t)y1 * sw + x0) * sstep, d = ((size_t)y1 * sw + x1) * sstep;
    const float u = (1.0f - ay) * ((1.0f - ax) * src[a] + ax * src[b]) + ay * ((1.0f - ax) * src[c] + ax * src[d]);
    const float v = (1.0f - ay) * ((1.0f - ax) * src[soff + a] + ax * src[soff + b]) +
                    ay * ((1.0f - ax) * src[soff + c] + ax * src[soff + d]);
    const size_t o = ((size_t)y * dw + x) * dstep;
    dst[o] = u / rx;
    dst[doff + o] = v / ry;
  }
}

// Forward-backward check (Sundaram et al. 2010): with f the forward flow at x and b the
// backward flow sampled (bilinear) at x + f, e = |f + b|^2 must stay below
// rel * (|f|^2 + |b|^2) + abs. Confidence = max(0, 1 - e / threshold); 0 also where
// x + f leaves the image. Flows planar.
__kernel void flow_consistency(__global const float* fwd, __global const float* bwd, int w, int h, float rel,
                               float abs_, __global float* conf) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t n = (size_t)w * h, p = (size_t)y * w + x;
  const float fu = fwd[p], fv = fwd[n + p];
  const float sx = x + fu, sy = y + fv;
  if (!(sx >= 0.0f && sy >= 0.0f && sx <= (float)(w - 1) && sy <= (float)(h - 1))) {
    conf[p] = 0.0f;
    return;
  }
  const int x0 = min((int)sx, max(w - 2, 0)), y0 = min((int)sy, max(h - 2, 0));
  const int x1 = min(x0 + 1, w - 1), y1 = min(y0 + 1, h - 1);
  const float ax = sx - x0, ay = sy - y0;
  const size_t a = (size_t)y0 * w + x0, b = (size_t)y0 * w + x1;
  const size_t c = (size_t)y1 * w + x0, d = (size_t)y1 * w + x1;
  const float bu = (1.0f - ay) * ((1.0f - ax) * bwd[a] + ax * bwd[b]) + ay * ((1.0f - ax) * bwd[c] + ax * bwd[d]);
  const float bv = (1.0f - ay) * ((1.0f - ax) * bwd[n + a] + ax * bwd[n + b]) +
                   ay * ((1.0f - ax) * bwd[n + c] + ax * bwd[n + d]);
  const float eu = fu + bu, ev = fv + bv;
  const float e = eu * eu + ev * ev;
  const float thr = rel * (fu * fu + fv * fv + bu * bu + bv * bv) + abs_;
  conf[p] = max(0.0f, 1.0f - e / thr);
}

// One Jacobi sweep of the same system as flow_sor (all pixels at once, from `src` into
// `dst`), the 2x2 block of each pixel solved exactly, damped by omega in (0, 1]. Row
// segments as flow_sor; the loop is contiguous.
__kernel void flow_jacobi(__global const float* src, __global float* dst, __global const float* coef, int w, int h,
                          float omega) {
  const int seg = get_global_id(0), y = get_global_id(1);
  const int xs = seg * FLOW_SEGMENT;
  if (xs >= w || y >= h) return;
  const int xe = min(xs + FLOW_SEGMENT, w);
  const size_t n = (size_t)w * h, row = (size_t)y * w;
  __global const float* s = coef + 5 * n;
  __global const float* fu = src;
  __global const float* fv = src + n;
  const size_t up = y > 0 ? row - w : row, dn = y + 1 < h ? row + w : row;
  const float wu = y > 0 ? 1.0f : 0.0f, wd = y + 1 < h ? 1.0f : 0.0f;
  for (int x = xs; x < xe; ++x) {
    const size_t p = row + x;
    const int xl = max(x - 1, 0), xr = min(x + 1, w - 1);
    const float ml = x > 0 ? 1.0f : 0.0f, mr = x + 1 < w ? 1.0f : 0.0f;
    const float sp = s[p];
    const float kl = ml * 0.5f * (sp + s[row + xl]);
    const float kr = mr * 0.5f * (sp + s[row + xr]);
    const float ku = wu * 0.5f * (sp + s[up + x]);
    const float kd = wd * 0.5f * (sp + s[dn + x]);
    const float sw = kl + kr + ku + kd;
    const float su = kl * fu[row + xl] + kr * fu[row + xr] + ku * fu[up + x] + kd * fu[dn + x];
    const float sv = kl * fv[row + xl] + kr * fv[row + xr] + ku * fv[up + x] + kd * fv[dn + x];
    const float u0 = fu[p], v0 = fv[p];
    const float a11 = coef[p] + sw, a12 = coef[n + p], a22 = coef[2 * n + p] + sw;
    const float r1 = su - coef[3 * n + p], r2 = sv - coef[4 * n + p];
    const float det = a11 * a22 - a12 * a12;
    const bool ok = det > 1e-20f;
    const float inv = ok ? 1.0f / det : 0.0f;
    dst[p] = ok ? (1.0f - omega) * u0 + omega * (a22 * r1 - a12 * r2) * inv : u0;
    dst[n + p] = ok ? (1.0f - omega) * v0 + omega * (a11 * r2 - a12 * r1) * inv : v0;
  }
}
