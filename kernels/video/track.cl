// Point tracking: per-point inverse-compositional Lucas-Kanade alignment, one work-item
// per point. Twin: lib/video/track_ref.cpp (same formulas, same order of operations).
//
// Images are single-channel float, rows packed. A pyramid is packed in one buffer:
// level l starts at info[3l] floats and is info[3l+1] x info[3l+2] pixels; coordinates
// scale exactly by 1/2 per level (pyrDown keeps even pixels).
//
// Both kernels normalise gain and bias per iteration (one pass over the patch per
// iteration: the sums of the residual's terms are formed separately): the residual is
// e(u) = (I(W(u)) - mean_I) * (std_T / std_I) - (T(u) - mean_T), so a change of contrast
// or brightness of the patch does not move the solution; the final score is the normalised
// cross-correlation (NCC) of template and warped patch.
//
// status: 0 tracked, 1 outside the image, 2 flat patch (singular system),
//         3 diverged or non-finite input.

// Largest patch half-size the kernels hold (private arrays); TrackOptions::check enforces it.
#define TRACK_MAX_HALF_WIN 12
#define TRACK_MAX_GRID ((2 * TRACK_MAX_HALF_WIN + 3) * (2 * TRACK_MAX_HALF_WIN + 3))

#define ST_OK 0
#define ST_OUT 1
#define ST_FLAT 2
#define ST_DIVERGED 3

// Bilinear sample with replicated borders (coordinates clamped to the image).
inline float bil(__global const float* img, int w, int h, float x, float y) {
  x = clamp(x, 0.0f, (float)(w - 1));
  y = clamp(y, 0.0f, (float)(h - 1));
  const float fx = floor(x), fy = floor(y);
  const int x0 = (int)fx, y0 = (int)fy;
  const int x1 = min(x0 + 1, w - 1), y1 = min(y0 + 1, h - 1);
  const float ax = x - fx, ay = y - fy;
  __global const float* r0 = img + (size_t)y0 * w;
  __global const float* r1 = img + (size_t)y1 * w;
  const float top = r0[x0] + ax * (r0[x1] - r0[x0]);
  const float bot = r1[x0] + ax * (r1[x1] - r1[x0]);
  return top + ay * (bot - top);
}

// Pyramidal translation LK: for each point, the displacement that aligns the patch of
// image A around from[i] with image B, starting from guess[i] (level-0 pixels), coarse to fine.
__kernel void lk_translation(__global const float* pyr_a, __global const float* pyr_b, __global const int* info,
                             int levels, __global const float* from, __global const float* guess, int n,
                             int half_win, int iterations, float eps, float min_det,
                             __global float* out, __global float* out_ncc, __global int* out_status) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float fx = from[2 * i], fy = from[2 * i + 1];
  const float gx0 = guess[2 * i], gy0 = guess[2 * i + 1];
  const float npx = (float)((2 * half_win + 1) * (2 * half_win + 1));
  const int w0 = info[1], h0 = info[2];
  if (!(isfinite(fx) && isfinite(fy) && isfinite(gx0) && isfinite(gy0)) || fabs(gx0) > 1.0e6f ||
      fabs(gy0) > 1.0e6f || fabs(fx) > 1.0e6f || fabs(fy) > 1.0e6f) {
    out[2 * i] = NAN;
    out[2 * i + 1] = NAN;
    out_ncc[i] = 0.0f;
    out_status[i] = ST_DIVERGED;
    return;
  }
  float dx = gx0 - fx, dy = gy0 - fy;  // level-0 displacement
  int status = ST_OK;
  // Template of the current level on the grid u in [-r-1, r+1]^2 (one bilinear sample each;
  // gradients are central differences on it).
  float TT[TRACK_MAX_GRID];
  const int side = 2 * half_win + 3;
  for (int l = levels - 1; l >= 0; --l) {
    const float s = 1.0f / (float)(1 << l);
    __global const float* A = pyr_a + info[3 * l];
    __global const float* B = pyr_b + info[3 * l];
    const int w = info[3 * l + 1], h = info[3 * l + 2];
    const float ax = fx * s, ay = fy * s;
    float ldx = dx * s, ldy = dy * s;
    float hxx = 0.0f, hxy = 0.0f, hyy = 0.0f, st = 0.0f, stt = 0.0f;
    float sgx = 0.0f, sgy = 0.0f, stgx = 0.0f, stgy = 0.0f;
    for (int v = 0; v < side; ++v)
      for (int u = 0; u < side; ++u)
        TT[v * side + u] = bil(A, w, h, ax + (float)(u - half_win - 1), ay + (float)(v - half_win - 1));
    for (int v = -half_win; v <= half_win; ++v)
      for (int u = -half_win; u <= half_win; ++u) {
        const int c = (v + half_win + 1) * side + (u + half_win + 1);
        const float t = TT[c];
        const float gx = 0.5f * (TT[c + 1] - TT[c - 1]);
        const float gy = 0.5f * (TT[c + side] - TT[c - side]);
        hxx += gx * gx;
        hxy += gx * gy;
        hyy += gy * gy;
        st += t;
        stt += t * t;
        sgx += gx;
        sgy += gy;
        stgx += t * gx;
        stgy += t * gy;
      }
    const float det = hxx * hyy - hxy * hxy;
    if (!(det > min_det * npx * npx)) {
      if (l == 0) status = ST_FLAT;
      dx = ldx / s;
      dy = ldy / s;
      continue;
    }
    const float mt = st / npx;
    const float vt = fmax(stt / npx - mt * mt, 0.0f);
    // sum g (T - mean_T), constant over the iterations.
    const float cx = stgx - mt * sgx, cy = stgy - mt * sgy;
    for (int it = 0; it < iterations; ++it) {
      // One pass: with e = (q - mi) gain - (t - mt), sum g e = gain (sum g q - mi sum g) - c.
      float si = 0.0f, sii = 0.0f, sgxi = 0.0f, sgyi = 0.0f;
      for (int v = -half_win; v <= half_win; ++v)
        for (int u = -half_win; u <= half_win; ++u) {
          const int c = (v + half_win + 1) * side + (u + half_win + 1);
          const float q = bil(B, w, h, ax + ldx + (float)u, ay + ldy + (float)v);
          si += q;
          sii += q * q;
          sgxi += 0.5f * (TT[c + 1] - TT[c - 1]) * q;
          sgyi += 0.5f * (TT[c + side] - TT[c - side]) * q;
        }
      const float mi = si / npx;
      const float vi = fmax(sii / npx - mi * mi, 0.0f);
      const float gain = (vi > 1.0e-12f && vt > 1.0e-12f) ? sqrt(vt / vi) : 1.0f;
      const float bx = gain * (sgxi - mi * sgx) - cx;
      const float by = gain * (sgyi - mi * sgy) - cy;
      const float ux = (hyy * bx - hxy * by) / det;
      const float uy = (hxx * by - hxy * bx) / det;
      ldx -= ux;
      ldy -= uy;
      if (!(isfinite(ldx) && isfinite(ldy)) || fabs(ldx) > (float)(2 * (w + h)) || fabs(ldy) > (float)(2 * (w + h))) {
        status = ST_DIVERGED;
        break;
      }
      if (ux * ux + uy * uy < eps * eps) break;
    }
    dx = ldx / s;
    dy = ldy / s;
    if (status == ST_DIVERGED) break;
  }
  const float rx = fx + dx, ry = fy + dy;
  // NCC of the level-0 patches (TT holds level 0: the loop ends there unless it diverged).
  float ncc = 0.0f;
  if (status != ST_DIVERGED) {
    float st = 0.0f, si = 0.0f, stt = 0.0f, sii = 0.0f, sti = 0.0f;
    for (int v = -half_win; v <= half_win; ++v)
      for (int u = -half_win; u <= half_win; ++u) {
        const float t = TT[(v + half_win + 1) * side + (u + half_win + 1)];  // level 0's template
        const float q = bil(pyr_b, w0, h0, rx + (float)u, ry + (float)v);
        st += t;
        si += q;
        stt += t * t;
        sii += q * q;
        sti += t * q;
      }
    const float ct = stt - st * st / npx, ci = sii - si * si / npx, cti = sti - st * si / npx;
    ncc = (ct > 1.0e-12f && ci > 1.0e-12f) ? cti / sqrt(ct * ci) : 0.0f;
    if (!(rx >= 0.0f && ry >= 0.0f && rx <= (float)(w0 - 1) && ry <= (float)(h0 - 1))) status = ST_OUT;
  }
  out[2 * i] = status == ST_DIVERGED ? NAN : rx;
  out[2 * i + 1] = status == ST_DIVERGED ? NAN : ry;
  out_ncc[i] = ncc;
  out_status[i] = status;
}

// Affine LK against stored reference patches (drift-free refinement). Point i's patch is
// (2r+3)^2 floats at patches + i * (2r+3)^2 (one extra ring for the central differences),
// sampled on the integer grid u in [-r-1, r+1]^2 around the point in its reference frame.
// state (6 floats per point): a11 a12 a21 a22 tx ty, W(u) = A u + t in image pixels; on
// return the aligned state. Parameters are solved in patch-normalised coordinates u / r.
__kernel void lk_affine_ref(__global const float* img, int w, int h, __global const float* patches, int half_win,
                            __global float* state, int n, int iterations, float eps, float min_pivot,
                            __global float* out_ncc, __global int* out_status) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int side = 2 * half_win + 3;
  __global const float* P = patches + (size_t)i * side * side;
  __global float* S = state + 6 * i;
  const float inv_r = 1.0f / (float)max(half_win, 1);
  const float npx = (float)((2 * half_win + 1) * (2 * half_win + 1));
  float a11 = S[0], a12 = S[1], a21 = S[2], a22 = S[3], tx = S[4], ty = S[5];
  int status = ST_OK;
  if (!(isfinite(a11) && isfinite(a12) && isfinite(a21) && isfinite(a22) && isfinite(tx) && isfinite(ty)) ||
      fabs(tx) > 1.0e6f || fabs(ty) > 1.0e6f) {
    out_ncc[i] = 0.0f;
    out_status[i] = ST_DIVERGED;
    return;
  }
  // Hessian (upper triangle, row-major 6x6), template statistics, sum sd and sum sd t.
  float H[36];
  for (int k = 0; k < 36; ++k) H[k] = 0.0f;
  float ssd[6] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f}, stsd[6] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  float st = 0.0f, stt = 0.0f;
  for (int v = -half_win; v <= half_win; ++v)
    for (int u = -half_win; u <= half_win; ++u) {
      const int c = (v + half_win + 1) * side + (u + half_win + 1);
      const float t = P[c];
      const float gx = 0.5f * (P[c + 1] - P[c - 1]), gy = 0.5f * (P[c + side] - P[c - side]);
      const float xu = (float)u * inv_r, yv = (float)v * inv_r;
      const float sd[6] = {gx * xu, gx * yv, gy * xu, gy * yv, gx, gy};
      for (int a = 0; a < 6; ++a) {
        for (int b = a; b < 6; ++b) H[a * 6 + b] += sd[a] * sd[b];
        ssd[a] += sd[a];
        stsd[a] += t * sd[a];
      }
      st += t;
      stt += t * t;
    }
  // Cholesky H = L L^T (L in the lower triangle of H).
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < a; ++b) H[a * 6 + b] = H[b * 6 + a];
  for (int j = 0; j < 6 && status == ST_OK; ++j) {
    float d = H[j * 6 + j];
    for (int k = 0; k < j; ++k) d -= H[j * 6 + k] * H[j * 6 + k];
    if (!(d > min_pivot * npx)) {
      status = ST_FLAT;
      break;
    }
    d = sqrt(d);
    H[j * 6 + j] = d;
    for (int r = j + 1; r < 6; ++r) {
      float x = H[r * 6 + j];
      for (int k = 0; k < j; ++k) x -= H[r * 6 + k] * H[j * 6 + k];
      H[r * 6 + j] = x / d;
    }
  }
  const float mt = st / npx;
  const float vt = fmax(stt / npx - mt * mt, 0.0f);
  if (status == ST_OK) {
    for (int it = 0; it < iterations; ++it) {
      // One pass: sum sd e = gain (sum sd q - mi sum sd) - sum sd (t - mt).
      float si = 0.0f, sii = 0.0f;
      float b[6] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
      for (int v = -half_win; v <= half_win; ++v)
        for (int u = -half_win; u <= half_win; ++u) {
          const int c = (v + half_win + 1) * side + (u + half_win + 1);
          const float gx = 0.5f * (P[c + 1] - P[c - 1]), gy = 0.5f * (P[c + side] - P[c - side]);
          const float xu = (float)u * inv_r, yv = (float)v * inv_r;
          const float q = bil(img, w, h, a11 * u + a12 * v + tx, a21 * u + a22 * v + ty);
          si += q;
          sii += q * q;
          const float gxq = gx * q, gyq = gy * q;
          b[0] += gxq * xu;
          b[1] += gxq * yv;
          b[2] += gyq * xu;
          b[3] += gyq * yv;
          b[4] += gxq;
          b[5] += gyq;
        }
      const float mi = si / npx;
      const float vi = fmax(sii / npx - mi * mi, 0.0f);
      const float gain = (vi > 1.0e-12f && vt > 1.0e-12f) ? sqrt(vt / vi) : 1.0f;
      for (int a = 0; a < 6; ++a) b[a] = gain * (b[a] - mi * ssd[a]) - (stsd[a] - mt * ssd[a]);
      // Solve L L^T x = b.
      for (int j = 0; j < 6; ++j) {
        float x = b[j];
        for (int k = 0; k < j; ++k) x -= H[j * 6 + k] * b[k];
        b[j] = x / H[j * 6 + j];
      }
      for (int j = 5; j >= 0; --j) {
        float x = b[j];
        for (int k = j + 1; k < 6; ++k) x -= H[k * 6 + j] * b[k];
        b[j] = x / H[j * 6 + j];
      }
      // Increment warp D(u) = (I + dB) u + dt, dB in pixel units; W <- W o D^-1.
      const float d11 = 1.0f + b[0] * inv_r, d12 = b[1] * inv_r, d21 = b[2] * inv_r, d22 = 1.0f + b[3] * inv_r;
      const float ddet = d11 * d22 - d12 * d21;
      if (!(fabs(ddet) > 1.0e-6f)) {
        status = ST_DIVERGED;
        break;
      }
      const float i11 = d22 / ddet, i12 = -d12 / ddet, i21 = -d21 / ddet, i22 = d11 / ddet;
      const float n11 = a11 * i11 + a12 * i21, n12 = a11 * i12 + a12 * i22;
      const float n21 = a21 * i11 + a22 * i21, n22 = a21 * i12 + a22 * i22;
      const float ntx = tx - (n11 * b[4] + n12 * b[5]), nty = ty - (n21 * b[4] + n22 * b[5]);
      a11 = n11;
      a12 = n12;
      a21 = n21;
      a22 = n22;
      const float mx = ntx - tx, my = nty - ty;
      tx = ntx;
      ty = nty;
      const float adet = a11 * a22 - a12 * a21;
      if (!(isfinite(tx) && isfinite(ty) && adet > 0.25f && adet < 4.0f) || fabs(tx) > (float)(2 * (w + h)) ||
          fabs(ty) > (float)(2 * (w + h))) {
        status = ST_DIVERGED;
        break;
      }
      // Converged when the centre and the patch corners move by less than eps.
      const float corner = (fabs(b[0]) + fabs(b[1]) + fabs(b[2]) + fabs(b[3]));
      if (mx * mx + my * my < eps * eps && corner < eps) break;
    }
  }
  float ncc = 0.0f;
  if (status != ST_DIVERGED) {
    float si = 0.0f, sii = 0.0f, sti = 0.0f;
    float st2 = 0.0f, stt2 = 0.0f;
    for (int v = -half_win; v <= half_win; ++v)
      for (int u = -half_win; u <= half_win; ++u) {
        const float t = P[(v + half_win + 1) * side + (u + half_win + 1)];
        const float q = bil(img, w, h, a11 * u + a12 * v + tx, a21 * u + a22 * v + ty);
        st2 += t;
        stt2 += t * t;
        si += q;
        sii += q * q;
        sti += t * q;
      }
    const float ct = stt2 - st2 * st2 / npx, ci = sii - si * si / npx, cti = sti - st2 * si / npx;
    ncc = (ct > 1.0e-12f && ci > 1.0e-12f) ? cti / sqrt(ct * ci) : 0.0f;
    if (!(tx >= 0.0f && ty >= 0.0f && tx <= (float)(w - 1) && ty <= (float)(h - 1))) status = ST_OUT;
    S[0] = a11;
    S[1] = a12;
    S[2] = a21;
    S[3] = a22;
    S[4] = tx;
    S[5] = ty;
  }
  out_ncc[i] = ncc;
  out_status[i] = status;
}
