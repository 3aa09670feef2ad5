// Variational dense-flow refinement (Brox et al. 2004 energy, lagged-nonlinearity
// fixed point + red-black SOR), one pyramid level at a time. Images are float grey
// in grey levels (0..255); flows are interleaved (u, v). Layouts (floats per pixel):
//   derivs (6): I, Ix, Iy, Ixx, Ixy, Iyy                       (flow_derivs)
//   terms  (8): Ix, Iy, Iz, Ixx, Ixy, Iyy, Ixz, Iyz, for valid=0 all zero (flow_warp)
//   coef   (6): A11, A12, A22, b1, b2, s                        (flow_coeffs)
// Sizes are kernel arguments. Twin: lib/video/flow_ref.cpp.

inline int clampi(int i, int n) { return clamp(i, 0, n - 1); }

inline float img_at(__global const float* I, int w, int h, int x, int y) {
  return I[(size_t)clampi(y, h) * w + clampi(x, w)];
}

// First derivatives with the 5-point stencil (-1 8 0 -8 1)/12, second derivatives with
// 3-point central differences; replicated borders.
__kernel void flow_derivs(__global const float* I, int w, int h, __global float* out) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const float c = img_at(I, w, h, x, y);
  const float xm2 = img_at(I, w, h, x - 2, y), xm1 = img_at(I, w, h, x - 1, y);
  const float xp1 = img_at(I, w, h, x + 1, y), xp2 = img_at(I, w, h, x + 2, y);
  const float ym2 = img_at(I, w, h, x, y - 2), ym1 = img_at(I, w, h, x, y - 1);
  const float yp1 = img_at(I, w, h, x, y + 1), yp2 = img_at(I, w, h, x, y + 2);
  const float ix = (xm2 - 8.0f * xm1 + 8.0f * xp1 - xp2) * (1.0f / 12.0f);
  const float iy = (ym2 - 8.0f * ym1 + 8.0f * yp1 - yp2) * (1.0f / 12.0f);
  const float ixx = xp1 - 2.0f * c + xm1;
  const float iyy = yp1 - 2.0f * c + ym1;
  const float ixy = 0.25f * (img_at(I, w, h, x + 1, y + 1) - img_at(I, w, h, x - 1, y + 1) -
                             img_at(I, w, h, x + 1, y - 1) + img_at(I, w, h, x - 1, y - 1));
  __global float* o = out + ((size_t)y * w + x) * 6;
  o[0] = c;
  o[1] = ix;
  o[2] = iy;
  o[3] = ixx;
  o[4] = ixy;
  o[5] = iyy;
}

// Samples frame 1's derivatives at x + flow (bilinear) and forms the linearized data
// terms: spatial derivatives averaged over both frames, temporal differences of
// brightness (Iz) and gradient (Ixz, Iyz). A pixel whose target leaves the image gets
// zero terms (only the smoothness acts there).
__kernel void flow_warp(__global const float* d0, __global const float* d1, int w, int h,
                        __global const float* flow, __global float* terms) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t p = (size_t)y * w + x;
  const float sx = x + flow[2 * p], sy = y + flow[2 * p + 1];
  __global float* t = terms + p * 8;
  if (!(sx >= 0.0f && sy >= 0.0f && sx <= (float)(w - 1) && sy <= (float)(h - 1))) {
    for (int k = 0; k < 8; ++k) t[k] = 0.0f;
    return;
  }
  const int x0 = min((int)sx, max(w - 2, 0)), y0 = min((int)sy, max(h - 2, 0));
  const int x1 = min(x0 + 1, w - 1), y1 = min(y0 + 1, h - 1);
  const float ax = sx - x0, ay = sy - y0;
  const float w00 = (1.0f - ax) * (1.0f - ay), w10 = ax * (1.0f - ay), w01 = (1.0f - ax) * ay, w11 = ax * ay;
  __global const float* q00 = d1 + ((size_t)y0 * w + x0) * 6;
  __global const float* q10 = d1 + ((size_t)y0 * w + x1) * 6;
  __global const float* q01 = d1 + ((size_t)y1 * w + x0) * 6;
  __global const float* q11 = d1 + ((size_t)y1 * w + x1) * 6;
  float s[6];
  for (int k = 0; k < 6; ++k) s[k] = w00 * q00[k] + w10 * q10[k] + w01 * q01[k] + w11 * q11[k];
  __global const float* a = d0 + p * 6;
  t[0] = 0.5f * (a[1] + s[1]);
  t[1] = 0.5f * (a[2] + s[2]);
  t[2] = s[0] - a[0];
  t[3] = 0.5f * (a[3] + s[3]);
  t[4] = 0.5f * (a[4] + s[4]);
  t[5] = 0.5f * (a[5] + s[5]);
  t[6] = s[1] - a[1];
  t[7] = s[2] - a[2];
}

// One lagged-nonlinearity step: Charbonnier weights of the brightness and gradient
// residuals at the current flow (linearized around the warp flow fw) give the 2x2
// data system A [u v]' + b; the smoothness weight s = alpha * g / sqrt(|grad u|^2 +
// |grad v|^2 + eps_s^2), g = exp(-edge_k * sqrt(|grad I0|)) the edge-aware factor.
__kernel void flow_coeffs(__global const float* terms, __global const float* d0, __global const float* flow,
                          __global const float* fw, int w, int h, float delta, float gamma, float alpha,
                          float eps, float eps_s, float edge_k, __global float* coef) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t p = (size_t)y * w + x;
  __global const float* t = terms + p * 8;
  const float ix = t[0], iy = t[1], iz = t[2], ixx = t[3], ixy = t[4], iyy = t[5], ixz = t[6], iyz = t[7];
  const float uw = fw[2 * p], vw = fw[2 * p + 1];
  const float u = flow[2 * p], v = flow[2 * p + 1];
  const float du = u - uw, dv = v - vw;
  const float rb = iz + ix * du + iy * dv;
  const float rgx = ixz + ixx * du + ixy * dv, rgy = iyz + ixy * du + iyy * dv;
  const float pb = delta * rsqrt(rb * rb + eps * eps);
  const float pg = gamma * rsqrt(rgx * rgx + rgy * rgy + eps * eps);
  const float cb = iz - ix * uw - iy * vw;
  const float cgx = ixz - ixx * uw - ixy * vw, cgy = iyz - ixy * uw - iyy * vw;
  // Smoothness: forward differences (zero past the last row/column).
  const size_t px = (x + 1 < w) ? p + 1 : p, py = (y + 1 < h) ? p + w : p;
  const float ux = flow[2 * px] - u, vx = flow[2 * px + 1] - v;
  const float uy = flow[2 * py] - u, vy = flow[2 * py + 1] - v;
  const float gx = d0[p * 6 + 1], gy = d0[p * 6 + 2];
  const float g = exp(-edge_k * sqrt(sqrt(gx * gx + gy * gy)));
  __global float* c = coef + p * 6;
  c[0] = pb * ix * ix + pg * (ixx * ixx + ixy * ixy);
  c[1] = pb * ix * iy + pg * (ixx * ixy + ixy * iyy);
  c[2] = pb * iy * iy + pg * (ixy * ixy + iyy * iyy);
  c[3] = pb * ix * cb + pg * (ixx * cgx + ixy * cgy);
  c[4] = pb * iy * cb + pg * (ixy * cgx + iyy * cgy);
  c[5] = alpha * g * rsqrt(ux * ux + vx * vx + uy * uy + vy * vy + eps_s * eps_s);
}

// One red-black SOR half sweep of (A + L_s) [u v]' = -b over the pixels with
// (x + y) % 2 == color; L_s is the 4-neighbour Laplacian with edge weights
// (s_p + s_q) / 2 (no flux across the image border).
__kernel void flow_sor(__global float* flow, __global const float* coef, int w, int h, int color, float omega) {
  const int hx = get_global_id(0), y = get_global_id(1);
  const int x = 2 * hx + ((y + color) & 1);
  if (x >= w || y >= h) return;
  const size_t p = (size_t)y * w + x;
  __global const float* c = coef + p * 6;
  const float sp = c[5];
  float sw = 0.0f, su = 0.0f, sv = 0.0f;
  if (x > 0) {
    const float k = 0.5f * (sp + coef[(p - 1) * 6 + 5]);
    sw += k; su += k * flow[2 * (p - 1)]; sv += k * flow[2 * (p - 1) + 1];
  }
  if (x + 1 < w) {
    const float k = 0.5f * (sp + coef[(p + 1) * 6 + 5]);
    sw += k; su += k * flow[2 * (p + 1)]; sv += k * flow[2 * (p + 1) + 1];
  }
  if (y > 0) {
    const float k = 0.5f * (sp + coef[(p - w) * 6 + 5]);
    sw += k; su += k * flow[2 * (p - w)]; sv += k * flow[2 * (p - w) + 1];
  }
  if (y + 1 < h) {
    const float k = 0.5f * (sp + coef[(p + w) * 6 + 5]);
    sw += k; su += k * flow[2 * (p + w)]; sv += k * flow[2 * (p + w) + 1];
  }
  float u = flow[2 * p], v = flow[2 * p + 1];
  const float d1 = c[0] + sw, d2 = c[2] + sw;
  if (d1 > 0.0f) u = (1.0f - omega) * u + omega * (su - c[3] - c[1] * v) / d1;
  if (d2 > 0.0f) v = (1.0f - omega) * v + omega * (sv - c[4] - c[1] * u) / d2;
  flow[2 * p] = u;
  flow[2 * p + 1] = v;
}

// Bilinear resize of a flow field to dw x dh (pixel centres aligned), vectors scaled
// by the size ratio.
__kernel void flow_resize(__global const float* src, int sw, int sh, __global float* dst, int dw, int dh) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= dw || y >= dh) return;
  const float rx = (float)sw / (float)dw, ry = (float)sh / (float)dh;
  const float fx = clamp((x + 0.5f) * rx - 0.5f, 0.0f, (float)(sw - 1));
  const float fy = clamp((y + 0.5f) * ry - 0.5f, 0.0f, (float)(sh - 1));
  const int x0 = (int)fx, y0 = (int)fy;
  const int x1 = min(x0 + 1, sw - 1), y1 = min(y0 + 1, sh - 1);
  const float ax = fx - x0, ay = fy - y0;
  const size_t a = ((size_t)y0 * sw + x0) * 2, b = ((size_t)y0 * sw + x1) * 2;
  const size_t c = ((size_t)y1 * sw + x0) * 2, d = ((size_t)y1 * sw + x1) * 2;
  const float u = (1.0f - ay) * ((1.0f - ax) * src[a] + ax * src[b]) + ay * ((1.0f - ax) * src[c] + ax * src[d]);
  const float v = (1.0f - ay) * ((1.0f - ax) * src[a + 1] + ax * src[b + 1]) +
                  ay * ((1.0f - ax) * src[c + 1] + ax * src[d + 1]);
  const size_t o = ((size_t)y * dw + x) * 2;
  dst[o] = u / rx;
  dst[o + 1] = v / ry;
}

// Forward-backward check (Sundaram et al. 2010): with f the forward flow at x and b the
// backward flow sampled (bilinear) at x + f, e = |f + b|^2 must stay below
// rel * (|f|^2 + |b|^2) + abs. Confidence = max(0, 1 - e / threshold); 0 also where
// x + f leaves the image.
__kernel void flow_consistency(__global const float* fwd, __global const float* bwd, int w, int h, float rel,
                               float abs_, __global float* conf) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t p = (size_t)y * w + x;
  const float fu = fwd[2 * p], fv = fwd[2 * p + 1];
  const float sx = x + fu, sy = y + fv;
  if (!(sx >= 0.0f && sy >= 0.0f && sx <= (float)(w - 1) && sy <= (float)(h - 1))) {
    conf[p] = 0.0f;
    return;
  }
  const int x0 = min((int)sx, max(w - 2, 0)), y0 = min((int)sy, max(h - 2, 0));
  const int x1 = min(x0 + 1, w - 1), y1 = min(y0 + 1, h - 1);
  const float ax = sx - x0, ay = sy - y0;
  const size_t a = ((size_t)y0 * w + x0) * 2, b = ((size_t)y0 * w + x1) * 2;
  const size_t c = ((size_t)y1 * w + x0) * 2, d = ((size_t)y1 * w + x1) * 2;
  const float bu = (1.0f - ay) * ((1.0f - ax) * bwd[a] + ax * bwd[b]) + ay * ((1.0f - ax) * bwd[c] + ax * bwd[d]);
  const float bv = (1.0f - ay) * ((1.0f - ax) * bwd[a + 1] + ax * bwd[b + 1]) +
                   ay * ((1.0f - ax) * bwd[c + 1] + ax * bwd[d + 1]);
  const float eu = fu + bu, ev = fv + bv;
  const float e = eu * eu + ev * ev;
  const float thr = rel * (fu * fu + fv * fv + bu * bu + bv * bv) + abs_;
  conf[p] = max(0.0f, 1.0f - e / thr);
}
