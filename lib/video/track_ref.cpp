// C++ twins of kernels/video/track.cl (same formulas and order of operations).
#include <cmath>
#include <limits>

#include "core/error.h"
#include "video/track.h"

namespace retex::ref {

namespace {

using video::LkStatus;

struct Img {
  const float* p;
  int w, h;
};

Img view(const cv::Mat& m) {
  RETEX_CHECK(m.type() == CV_32FC1 && m.isContinuous(), "track twin: a pyramid level must be continuous CV_32FC1");
  return {m.ptr<float>(), m.cols, m.rows};
}

inline float bil(const Img& im, float x, float y) {
  x = std::clamp(x, 0.0f, static_cast<float>(im.w - 1));
  y = std::clamp(y, 0.0f, static_cast<float>(im.h - 1));
  const float fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const int x1 = std::min(x0 + 1, im.w - 1), y1 = std::min(y0 + 1, im.h - 1);
  const float ax = x - fx, ay = y - fy;
  const float* r0 = im.p + static_cast<size_t>(y0) * im.w;
  const float* r1 = im.p + static_cast<size_t>(y1) * im.w;
  const float top = r0[x0] + ax * (r0[x1] - r0[x0]);
  const float bot = r1[x0] + ax * (r1[x1] - r1[x0]);
  return top + ay * (bot - top);
}

bool finiteAll(std::initializer_list<float> v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

video::LkResult lkTranslation(const std::vector<cv::Mat>& pa, const std::vector<cv::Mat>& pb,
                              const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& guess,
                              const video::TrackOptions& options) {
  options.check();
  RETEX_CHECK(from.size() == guess.size(), "lkTranslation: {} points but {} guesses", from.size(), guess.size());
  RETEX_CHECK(!pa.empty() && pa.size() == pb.size(), "lkTranslation: pyramids of {} and {} levels", pa.size(),
              pb.size());
  const int levels = static_cast<int>(pa.size());
  const int hw = options.half_window;
  const float npx = static_cast<float>((2 * hw + 1) * (2 * hw + 1));
  const float eps = options.epsilon;
  const size_t n = from.size();
  video::LkResult res;
  res.pos.resize(n);
  res.ncc.resize(n);
  res.status.resize(n);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Img a0 = view(pa[0]), b0 = view(pb[0]);
  const int side = 2 * hw + 3;
  std::vector<float> TT(static_cast<size_t>(side) * side);  // template of a level on the grid [-r-1, r+1]^2
  for (size_t i = 0; i < n; ++i) {
    const float fx = from[i].x, fy = from[i].y, gx0 = guess[i].x, gy0 = guess[i].y;
    if (!finiteAll({fx, fy, gx0, gy0}) || std::fabs(gx0) > 1.0e6f || std::fabs(gy0) > 1.0e6f ||
        std::fabs(fx) > 1.0e6f || std::fabs(fy) > 1.0e6f) {
      res.pos[i] = {nan, nan};
      res.ncc[i] = 0.0f;
      res.status[i] = LkStatus::Diverged;
      continue;
    }
    float dx = gx0 - fx, dy = gy0 - fy;
    LkStatus status = LkStatus::Tracked;
    for (int l = levels - 1; l >= 0; --l) {
      const float s = 1.0f / static_cast<float>(1 << l);
      const Img A = view(pa[l]), B = view(pb[l]);
      const int w = A.w, h = A.h;
      const float ax = fx * s, ay = fy * s;
      float ldx = dx * s, ldy = dy * s;
      float hxx = 0, hxy = 0, hyy = 0, st = 0, stt = 0;
      float sgx = 0, sgy = 0, stgx = 0, stgy = 0;
      for (int v = 0; v < side; ++v)
        for (int u = 0; u < side; ++u)
          TT[v * side + u] = bil(A, ax + static_cast<float>(u - hw - 1), ay + static_cast<float>(v - hw - 1));
      for (int v = -hw; v <= hw; ++v)
        for (int u = -hw; u <= hw; ++u) {
          const int c = (v + hw + 1) * side + (u + hw + 1);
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
      if (!(det > options.min_det * npx * npx)) {
        if (l == 0) status = LkStatus::Flat;
        dx = ldx / s;
        dy = ldy / s;
        continue;
      }
      const float mt = st / npx;
      const float vt = std::fmax(stt / npx - mt * mt, 0.0f);
      const float cx = stgx - mt * sgx, cy = stgy - mt * sgy;
      for (int it = 0; it < options.iterations; ++it) {
        float si = 0, sii = 0, sgxi = 0, sgyi = 0;
        for (int v = -hw; v <= hw; ++v)
          for (int u = -hw; u <= hw; ++u) {
            const int c = (v + hw + 1) * side + (u + hw + 1);
            const float q = bil(B, ax + ldx + static_cast<float>(u), ay + ldy + static_cast<float>(v));
            si += q;
            sii += q * q;
            sgxi += 0.5f * (TT[c + 1] - TT[c - 1]) * q;
            sgyi += 0.5f * (TT[c + side] - TT[c - side]) * q;
          }
        const float mi = si / npx;
        const float vi = std::fmax(sii / npx - mi * mi, 0.0f);
        const float gain = (vi > 1.0e-12f && vt > 1.0e-12f) ? std::sqrt(vt / vi) : 1.0f;
        const float bx = gain * (sgxi - mi * sgx) - cx;
        const float by = gain * (sgyi - mi * sgy) - cy;
        const float ux = (hyy * bx - hxy * by) / det;
        const float uy = (hxx * by - hxy * bx) / det;
        ldx -= ux;
        ldy -= uy;
        if (!(std::isfinite(ldx) && std::isfinite(ldy)) || std::fabs(ldx) > static_cast<float>(2 * (w + h)) ||
            std::fabs(ldy) > static_cast<float>(2 * (w + h))) {
          status = LkStatus::Diverged;
          break;
        }
        if (ux * ux + uy * uy < eps * eps) break;
      }
      dx = ldx / s;
      dy = ldy / s;
      if (status == LkStatus::Diverged) break;
    }
    const float rx = fx + dx, ry = fy + dy;
    float ncc = 0.0f;
    if (status != LkStatus::Diverged) {
      float st = 0, si = 0, stt = 0, sii = 0, sti = 0;
      for (int v = -hw; v <= hw; ++v)
        for (int u = -hw; u <= hw; ++u) {
          const float t = TT[(v + hw + 1) * side + (u + hw + 1)];  // level 0's template
          const float q = bil(b0, rx + static_cast<float>(u), ry + static_cast<float>(v));
          st += t;
          si += q;
          stt += t * t;
          sii += q * q;
          sti += t * q;
        }
      const float ct = stt - st * st / npx, ci = sii - si * si / npx, cti = sti - st * si / npx;
      ncc = (ct > 1.0e-12f && ci > 1.0e-12f) ? cti / std::sqrt(ct * ci) : 0.0f;
      if (!(rx >= 0.0f && ry >= 0.0f && rx <= static_cast<float>(a0.w - 1) && ry <= static_cast<float>(a0.h - 1)))
        status = LkStatus::Outside;
    }
    res.pos[i] = status == LkStatus::Diverged ? cv::Point2f(nan, nan) : cv::Point2f(rx, ry);
    res.ncc[i] = ncc;
    res.status[i] = status;
  }
  return res;
}

video::LkResult lkAffineReference(const cv::Mat& image, const std::vector<float>& patches,
                                  std::vector<cv::Vec6f>& state, const video::TrackOptions& options) {
  options.check();
  const int hw = options.affine_half_window;
  const int side = 2 * hw + 3;
  const size_t n = state.size();
  RETEX_CHECK(patches.size() == n * side * side, "lkAffineReference: {} patch floats for {} points", patches.size(),
              n);
  const Img img = view(image);
  const int w = img.w, h = img.h;
  const float inv_r = 1.0f / static_cast<float>(std::max(hw, 1));
  const float npx = static_cast<float>((2 * hw + 1) * (2 * hw + 1));
  const float eps = options.epsilon;
  video::LkResult res;
  res.pos.resize(n);
  res.ncc.resize(n);
  res.status.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const float* P = patches.data() + i * side * side;
    cv::Vec6f& S = state[i];
    float a11 = S[0], a12 = S[1], a21 = S[2], a22 = S[3], tx = S[4], ty = S[5];
    LkStatus status = LkStatus::Tracked;
    if (!finiteAll({a11, a12, a21, a22, tx, ty}) || std::fabs(tx) > 1.0e6f || std::fabs(ty) > 1.0e6f) {
      res.ncc[i] = 0.0f;
      res.status[i] = LkStatus::Diverged;
      res.pos[i] = {tx, ty};
      continue;
    }
    float H[36] = {};
    float ssd[6] = {}, stsd[6] = {};
    float st = 0, stt = 0;
    for (int v = -hw; v <= hw; ++v)
      for (int u = -hw; u <= hw; ++u) {
        const int c = (v + hw + 1) * side + (u + hw + 1);
        const float t = P[c];
        const float gx = 0.5f * (P[c + 1] - P[c - 1]), gy = 0.5f * (P[c + side] - P[c - side]);
        const float xu = static_cast<float>(u) * inv_r, yv = static_cast<float>(v) * inv_r;
        const float sd[6] = {gx * xu, gx * yv, gy * xu, gy * yv, gx, gy};
        for (int a = 0; a < 6; ++a) {
          for (int b = a; b < 6; ++b) H[a * 6 + b] += sd[a] * sd[b];
          ssd[a] += sd[a];
          stsd[a] += t * sd[a];
        }
        st += t;
        stt += t * t;
      }
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b < a; ++b) H[a * 6 + b] = H[b * 6 + a];
    for (int j = 0; j < 6 && status == LkStatus::Tracked; ++j) {
      float d = H[j * 6 + j];
      for (int k = 0; k < j; ++k) d -= H[j * 6 + k] * H[j * 6 + k];
      if (!(d > options.min_pivot * npx)) {
        status = LkStatus::Flat;
        break;
      }
      d = std::sqrt(d);
      H[j * 6 + j] = d;
      for (int r = j + 1; r < 6; ++r) {
        float x = H[r * 6 + j];
        for (int k = 0; k < j; ++k) x -= H[r * 6 + k] * H[j * 6 + k];
        H[r * 6 + j] = x / d;
      }
    }
    const float mt = st / npx;
    const float vt = std::fmax(stt / npx - mt * mt, 0.0f);
    auto warped = [&](int u, int v) {
      const float fu = static_cast<float>(u), fv = static_cast<float>(v);
      return bil(img, a11 * fu + a12 * fv + tx, a21 * fu + a22 * fv + ty);
    };
    if (status == LkStatus::Tracked) {
      for (int it = 0; it < options.iterations; ++it) {
        float si = 0, sii = 0;
        float b[6] = {};
        for (int v = -hw; v <= hw; ++v)
          for (int u = -hw; u <= hw; ++u) {
            const int c = (v + hw + 1) * side + (u + hw + 1);
            const float gx = 0.5f * (P[c + 1] - P[c - 1]), gy = 0.5f * (P[c + side] - P[c - side]);
            const float xu = static_cast<float>(u) * inv_r, yv = static_cast<float>(v) * inv_r;
            const float q = warped(u, v);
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
        const float vi = std::fmax(sii / npx - mi * mi, 0.0f);
        const float gain = (vi > 1.0e-12f && vt > 1.0e-12f) ? std::sqrt(vt / vi) : 1.0f;
        for (int a = 0; a < 6; ++a) b[a] = gain * (b[a] - mi * ssd[a]) - (stsd[a] - mt * ssd[a]);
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
        const float d11 = 1.0f + b[0] * inv_r, d12 = b[1] * inv_r, d21 = b[2] * inv_r, d22 = 1.0f + b[3] * inv_r;
        const float ddet = d11 * d22 - d12 * d21;
        if (!(std::fabs(ddet) > 1.0e-6f)) {
          status = LkStatus::Diverged;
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
        if (!(std::isfinite(tx) && std::isfinite(ty) && adet > 0.25f && adet < 4.0f) ||
            std::fabs(tx) > static_cast<float>(2 * (w + h)) || std::fabs(ty) > static_cast<float>(2 * (w + h))) {
          status = LkStatus::Diverged;
          break;
        }
        const float corner = std::fabs(b[0]) + std::fabs(b[1]) + std::fabs(b[2]) + std::fabs(b[3]);
        if (mx * mx + my * my < eps * eps && corner < eps) break;
      }
    }
    float ncc = 0.0f;
    if (status != LkStatus::Diverged) {
      float si = 0, sii = 0, sti = 0, st2 = 0, stt2 = 0;
      for (int v = -hw; v <= hw; ++v)
        for (int u = -hw; u <= hw; ++u) {
          const float t = P[(v + hw + 1) * side + (u + hw + 1)];
          const float q = warped(u, v);
          st2 += t;
          stt2 += t * t;
          si += q;
          sii += q * q;
          sti += t * q;
        }
      const float ct = stt2 - st2 * st2 / npx, ci = sii - si * si / npx, cti = sti - st2 * si / npx;
      ncc = (ct > 1.0e-12f && ci > 1.0e-12f) ? cti / std::sqrt(ct * ci) : 0.0f;
      if (!(tx >= 0.0f && ty >= 0.0f && tx <= static_cast<float>(w - 1) && ty <= static_cast<float>(h - 1)))
        status = LkStatus::Outside;
      S = cv::Vec6f(a11, a12, a21, a22, tx, ty);
    }
    res.pos[i] = {S[4], S[5]};
    res.ncc[i] = ncc;
    res.status[i] = status;
  }
  return res;
}

}  // namespace retex::ref
