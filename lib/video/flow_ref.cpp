// C++ twins of kernels/video/flow.cl (same definitions, plain loops) and the whole
// refinement on the CPU with video::flow's schedule.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "imgproc/pyramid.h"
#include "video/flow.h"

namespace retex::ref {

namespace {
inline int clampi(int i, int n) { return std::clamp(i, 0, n - 1); }
inline float at(const cv::Mat& I, int x, int y) { return I.at<float>(clampi(y, I.rows), clampi(x, I.cols)); }
inline const float* px(const cv::Mat& m, int x, int y) { return m.ptr<float>(y) + size_t(x) * m.channels(); }
inline float* pxw(cv::Mat& m, int x, int y) { return m.ptr<float>(y) + size_t(x) * m.channels(); }
inline float rsq(float v) { return 1.0f / std::sqrt(v); }
}  // namespace

cv::Mat flowDerivs(const cv::Mat& I, float edge_k) {
  const int w = I.cols, h = I.rows;
  cv::Mat out(I.size(), CV_32FC(7));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float c = at(I, x, y);
      float* o = pxw(out, x, y);
      o[0] = c;
      o[1] = (at(I, x - 2, y) - 8.0f * at(I, x - 1, y) + 8.0f * at(I, x + 1, y) - at(I, x + 2, y)) * (1.0f / 12.0f);
      o[2] = (at(I, x, y - 2) - 8.0f * at(I, x, y - 1) + 8.0f * at(I, x, y + 1) - at(I, x, y + 2)) * (1.0f / 12.0f);
      o[3] = at(I, x + 1, y) - 2.0f * c + at(I, x - 1, y);
      o[4] = 0.25f * (at(I, x + 1, y + 1) - at(I, x - 1, y + 1) - at(I, x + 1, y - 1) + at(I, x - 1, y - 1));
      o[5] = at(I, x, y + 1) - 2.0f * c + at(I, x, y - 1);
      o[6] = edge_k > 0.0f ? std::exp(-edge_k * std::sqrt(std::sqrt(o[1] * o[1] + o[2] * o[2]))) : 1.0f;
    }
  return out;
}

cv::Mat flowWarpTerms(const cv::Mat& d0, const cv::Mat& d1, const cv::Mat& flow) {
  const int w = d0.cols, h = d0.rows;
  cv::Mat terms(d0.size(), CV_32FC(8));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
      const float sx = x + f[0], sy = y + f[1];
      float* t = pxw(terms, x, y);
      if (!(sx >= 0.0f && sy >= 0.0f && sx <= float(w - 1) && sy <= float(h - 1))) {
        std::fill(t, t + 8, 0.0f);
        continue;
      }
      const int x0 = std::min(int(sx), std::max(w - 2, 0)), y0 = std::min(int(sy), std::max(h - 2, 0));
      const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
      const float ax = sx - x0, ay = sy - y0;
      const float w00 = (1 - ax) * (1 - ay), w10 = ax * (1 - ay), w01 = (1 - ax) * ay, w11 = ax * ay;
      float s[6];
      for (int k = 0; k < 6; ++k)
        s[k] = w00 * px(d1, x0, y0)[k] + w10 * px(d1, x1, y0)[k] + w01 * px(d1, x0, y1)[k] + w11 * px(d1, x1, y1)[k];
      const float* a = px(d0, x, y);
      t[0] = 0.5f * (a[1] + s[1]);
      t[1] = 0.5f * (a[2] + s[2]);
      t[2] = s[0] - a[0];
      t[3] = 0.5f * (a[3] + s[3]);
      t[4] = 0.5f * (a[4] + s[4]);
      t[5] = 0.5f * (a[5] + s[5]);
      t[6] = s[1] - a[1];
      t[7] = s[2] - a[2];
    }
  return terms;
}

cv::Mat flowCoeffs(const cv::Mat& terms, const cv::Mat& d0, const cv::Mat& flow, const cv::Mat& warp_flow,
                   const video::FlowOptions& o) {
  const int w = terms.cols, h = terms.rows;
  cv::Mat coef(terms.size(), CV_32FC(6));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float* t = px(terms, x, y);
      const float ix = t[0], iy = t[1], iz = t[2], ixx = t[3], ixy = t[4], iyy = t[5], ixz = t[6], iyz = t[7];
      const cv::Vec2f fw = warp_flow.at<cv::Vec2f>(y, x), f = flow.at<cv::Vec2f>(y, x);
      const float du = f[0] - fw[0], dv = f[1] - fw[1];
      const float rb = iz + ix * du + iy * dv;
      const float rgx = ixz + ixx * du + ixy * dv, rgy = iyz + ixy * du + iyy * dv;
      const float pb = o.delta * rsq(rb * rb + o.epsilon * o.epsilon);
      const float pg = o.gamma * rsq(rgx * rgx + rgy * rgy + o.epsilon * o.epsilon);
      const float cb = iz - ix * fw[0] - iy * fw[1];
      const float cgx = ixz - ixx * fw[0] - ixy * fw[1], cgy = iyz - ixy * fw[0] - iyy * fw[1];
      const cv::Vec2f fx = flow.at<cv::Vec2f>(y, std::min(x + 1, w - 1)) - f;
      const cv::Vec2f fy = flow.at<cv::Vec2f>(std::min(y + 1, h - 1), x) - f;
      const float g = px(d0, x, y)[6];
      float* c = pxw(coef, x, y);
      c[0] = pb * ix * ix + pg * (ixx * ixx + ixy * ixy);
      c[1] = pb * ix * iy + pg * (ixx * ixy + ixy * iyy);
      c[2] = pb * iy * iy + pg * (ixy * ixy + iyy * iyy);
      c[3] = pb * ix * cb + pg * (ixx * cgx + ixy * cgy);
      c[4] = pb * iy * cb + pg * (ixy * cgx + iyy * cgy);
      c[5] = o.alpha * g *
             rsq(fx[0] * fx[0] + fx[1] * fx[1] + fy[0] * fy[0] + fy[1] * fy[1] + o.epsilon_smooth * o.epsilon_smooth);
    }
  return coef;
}

cv::Mat flowWarpCoeffs(const cv::Mat& d0, const cv::Mat& d1, const cv::Mat& flow, const video::FlowOptions& options) {
  return flowCoeffs(flowWarpTerms(d0, d1, flow), d0, flow, flow, options);
}

cv::Mat flowSor(const cv::Mat& flow_in, const cv::Mat& coef, int sweeps, float omega) {
  cv::Mat flow = flow_in.clone();
  const int w = flow.cols, h = flow.rows;
  auto s = [&](int x, int y) { return px(coef, x, y)[5]; };
  for (int it = 0; it < sweeps; ++it)
    for (int color = 0; color < 2; ++color)
      for (int y = 0; y < h; ++y)
        for (int x = (y + color) & 1; x < w; x += 2) {
          const float* c = px(coef, x, y);
          const float sp = c[5];
          float sw = 0, su = 0, sv = 0;
          auto add = [&](int qx, int qy) {
            const float k = 0.5f * (sp + s(qx, qy));
            const cv::Vec2f q = flow.at<cv::Vec2f>(qy, qx);
            sw += k;
            su += k * q[0];
            sv += k * q[1];
          };
          if (x > 0) add(x - 1, y);
          if (x + 1 < w) add(x + 1, y);
          if (y > 0) add(x, y - 1);
          if (y + 1 < h) add(x, y + 1);
          cv::Vec2f& f = flow.at<cv::Vec2f>(y, x);
          float u = f[0], v = f[1];
          const float d1 = c[0] + sw, d2 = c[2] + sw;
          if (d1 > 0) u = (1 - omega) * u + omega * (su - c[3] - c[1] * v) / d1;
          if (d2 > 0) v = (1 - omega) * v + omega * (sv - c[4] - c[1] * u) / d2;
          f = {u, v};
        }
  return flow;
}

cv::Mat flowJacobi(const cv::Mat& flow_in, const cv::Mat& coef, int sweeps, float omega) {
  cv::Mat src = flow_in.clone(), dst(flow_in.size(), CV_32FC2);
  const int w = src.cols, h = src.rows;
  auto s = [&](int x, int y) { return px(coef, x, y)[5]; };
  for (int it = 0; it < sweeps; ++it) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const float* c = px(coef, x, y);
        const float sp = c[5];
        const float kl = x > 0 ? 0.5f * (sp + s(x - 1, y)) : 0.0f;
        const float kr = x + 1 < w ? 0.5f * (sp + s(x + 1, y)) : 0.0f;
        const float ku = y > 0 ? 0.5f * (sp + s(x, y - 1)) : 0.0f;
        const float kd = y + 1 < h ? 0.5f * (sp + s(x, y + 1)) : 0.0f;
        const cv::Vec2f l = src.at<cv::Vec2f>(y, std::max(x - 1, 0)), r = src.at<cv::Vec2f>(y, std::min(x + 1, w - 1));
        const cv::Vec2f u = src.at<cv::Vec2f>(std::max(y - 1, 0), x), d = src.at<cv::Vec2f>(std::min(y + 1, h - 1), x);
        const float sw = kl + kr + ku + kd;
        const float su = kl * l[0] + kr * r[0] + ku * u[0] + kd * d[0];
        const float sv = kl * l[1] + kr * r[1] + ku * u[1] + kd * d[1];
        const cv::Vec2f f0 = src.at<cv::Vec2f>(y, x);
        const float a11 = c[0] + sw, a12 = c[1], a22 = c[2] + sw;
        const float r1 = su - c[3], r2 = sv - c[4];
        const float det = a11 * a22 - a12 * a12;
        cv::Vec2f f = f0;
        if (det > 1e-20f) {
          f[0] = (1 - omega) * f0[0] + omega * (a22 * r1 - a12 * r2) / det;
          f[1] = (1 - omega) * f0[1] + omega * (a11 * r2 - a12 * r1) / det;
        }
        dst.at<cv::Vec2f>(y, x) = f;
      }
    std::swap(src, dst);
  }
  return src;
}

cv::Mat flowResize(const cv::Mat& src, cv::Size d) {
  const int sw = src.cols, sh = src.rows;
  cv::Mat dst(d, CV_32FC2);
  const float rx = float(sw) / float(d.width), ry = float(sh) / float(d.height);
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      const float fx = std::clamp((x + 0.5f) * rx - 0.5f, 0.0f, float(sw - 1));
      const float fy = std::clamp((y + 0.5f) * ry - 0.5f, 0.0f, float(sh - 1));
      const int x0 = int(fx), y0 = int(fy), x1 = std::min(x0 + 1, sw - 1), y1 = std::min(y0 + 1, sh - 1);
      const float ax = fx - x0, ay = fy - y0;
      const cv::Vec2f a = src.at<cv::Vec2f>(y0, x0), b = src.at<cv::Vec2f>(y0, x1);
      const cv::Vec2f c = src.at<cv::Vec2f>(y1, x0), e = src.at<cv::Vec2f>(y1, x1);
      const cv::Vec2f v = (1 - ay) * ((1 - ax) * a + ax * b) + ay * ((1 - ax) * c + ax * e);
      dst.at<cv::Vec2f>(y, x) = {v[0] / rx, v[1] / ry};
    }
  return dst;
}

cv::Mat flow(const cv::Mat& I0, const cv::Mat& I1, const video::FlowOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!I0.empty() && !I1.empty(), "frames", "empty frame");
  RETEX_CHECK_INPUT(I0.size() == I1.size(), "frames", "frames differ in size: {}x{} and {}x{}", I0.cols, I0.rows,
                    I1.cols, I1.rows);
  const cv::Mat raw0 = video::flowGrey(I0, 0.0f), raw1 = video::flowGrey(I1, 0.0f);
  const cv::Mat init = video::initialFlow(raw0, raw1, options);
  const cv::Mat g0 = video::flowPrepare(raw0, options), g1 = video::flowPrepare(raw1, options);
  PyramidOptions po;
  po.levels = options.levels;
  po.min_size = options.min_size;
  const int n = pyramidLevelCount(g0.size(), po);
  auto p0 = gaussianPyramid(g0, PyramidOptions{n, 1});
  auto p1 = gaussianPyramid(g1, PyramidOptions{n, 1});
  cv::Mat f = flowResize(init, p0.back().size());
  for (int level = n - 1; level >= 0; --level) {
    if (f.size() != p0[level].size()) f = flowResize(f, p0[level].size());
    const cv::Mat d0 = flowDerivs(p0[level], options.edge_k), d1 = flowDerivs(p1[level], options.edge_k);
    const int warps = level == 0 ? options.warps : options.warps * options.coarse_factor;
    const int sweeps = level == 0 ? options.fine_sor_iterations : options.sor_iterations;
    for (int k = 0; k < warps; ++k) {
      const cv::Mat fw = f.clone();
      const cv::Mat terms = flowWarpTerms(d0, d1, fw);
      for (int j = 0; j < options.fixed_point; ++j)
      {
        const cv::Mat coef = flowCoeffs(terms, d0, f, fw, options);
        f = options.solver == 0 ? flowSor(f, coef, sweeps, options.omega)
                                : flowJacobi(f, coef, sweeps, options.jacobi_omega);
      }
    }
  }
  return f;
}

cv::Mat flowConsistency(const cv::Mat& fwd, const cv::Mat& bwd, const video::ConsistencyOptions& o) {
  o.check();
  const int w = fwd.cols, h = fwd.rows;
  cv::Mat conf(fwd.size(), CV_32FC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const cv::Vec2f f = fwd.at<cv::Vec2f>(y, x);
      const float sx = x + f[0], sy = y + f[1];
      if (!(sx >= 0.0f && sy >= 0.0f && sx <= float(w - 1) && sy <= float(h - 1))) {
        conf.at<float>(y, x) = 0.0f;
        continue;
      }
      const int x0 = std::min(int(sx), std::max(w - 2, 0)), y0 = std::min(int(sy), std::max(h - 2, 0));
      const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
      const float ax = sx - x0, ay = sy - y0;
      const cv::Vec2f a = bwd.at<cv::Vec2f>(y0, x0), b = bwd.at<cv::Vec2f>(y0, x1);
      const cv::Vec2f c = bwd.at<cv::Vec2f>(y1, x0), d = bwd.at<cv::Vec2f>(y1, x1);
      const cv::Vec2f bv = (1 - ay) * ((1 - ax) * a + ax * b) + ay * ((1 - ax) * c + ax * d);
      const cv::Vec2f e = f + bv;
      const float err = e.dot(e);
      const float thr = o.relative * (f.dot(f) + bv.dot(bv)) + o.absolute;
      conf.at<float>(y, x) = std::max(0.0f, 1.0f - err / thr);
    }
  return conf;
}

}  // namespace retex::ref
