#include "video/flow.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "cl/buffer.h"
#include "core/error.h"
#include "imgproc/pyramid.h"

namespace retex::video {

void FlowOptions::check() const {
  RETEX_CHECK_ARG(static_cast<int>(init) == 0 || static_cast<int>(init) == 1, "init", "unknown flow init {}",
                  static_cast<int>(init));
  RETEX_CHECK_ARG(dis_preset >= 0 && dis_preset <= 2, "dis_preset", "DIS preset must be 0, 1 or 2, got {}",
                  dis_preset);
  RETEX_CHECK_ARG(large_dis_preset >= 0 && large_dis_preset <= 2, "large_dis_preset",
                  "large_dis_preset must be 0, 1 or 2, got {}", large_dis_preset);
  RETEX_CHECK_ARG(std::isfinite(large_flow) && large_flow >= 0.0f, "large_flow", "large_flow must be >= 0, got {}",
                  large_flow);
  RETEX_CHECK_ARG(levels >= 0 && levels <= 16, "levels", "levels must be in [0, 16], got {}", levels);
  RETEX_CHECK_ARG(min_size >= 1, "min_size", "min_size must be >= 1, got {}", min_size);
  RETEX_CHECK_ARG(warps >= 0 && warps <= 100, "warps", "warps must be in [0, 100], got {}", warps);
  RETEX_CHECK_ARG(fixed_point >= 1 && fixed_point <= 100, "fixed_point", "fixed_point must be in [1, 100], got {}",
                  fixed_point);
  RETEX_CHECK_ARG(sor_iterations >= 0 && sor_iterations <= 1000, "sor_iterations",
                  "sor_iterations must be in [0, 1000], got {}", sor_iterations);
  RETEX_CHECK_ARG(fine_sor_iterations >= 0 && fine_sor_iterations <= 1000, "fine_sor_iterations",
                  "fine_sor_iterations must be in [0, 1000], got {}", fine_sor_iterations);
  RETEX_CHECK_ARG(coarse_factor >= 1 && coarse_factor <= 16, "coarse_factor",
                  "coarse_factor must be in [1, 16], got {}", coarse_factor);
  RETEX_CHECK_ARG(omega > 0.0f && omega < 2.0f, "omega", "omega must be in (0, 2), got {}", omega);
  RETEX_CHECK_ARG(solver == 0 || solver == 1, "solver", "solver must be 0 (SOR) or 1 (Jacobi), got {}", solver);
  RETEX_CHECK_ARG(jacobi_omega > 0.0f && jacobi_omega <= 1.0f, "jacobi_omega", "jacobi_omega must be in (0, 1], got {}",
                  jacobi_omega);
  RETEX_CHECK_ARG(std::isfinite(alpha) && alpha >= 0.0f, "alpha", "alpha must be >= 0, got {}", alpha);
  RETEX_CHECK_ARG(std::isfinite(delta) && delta >= 0.0f, "delta", "delta must be >= 0, got {}", delta);
  RETEX_CHECK_ARG(std::isfinite(gamma) && gamma >= 0.0f, "gamma", "gamma must be >= 0, got {}", gamma);
  RETEX_CHECK_ARG(std::isfinite(epsilon) && epsilon > 0.0f, "epsilon", "epsilon must be > 0, got {}", epsilon);
  RETEX_CHECK_ARG(std::isfinite(epsilon_smooth) && epsilon_smooth > 0.0f, "epsilon_smooth",
                  "epsilon_smooth must be > 0, got {}", epsilon_smooth);
  RETEX_CHECK_ARG(std::isfinite(edge_k) && edge_k >= 0.0f, "edge_k", "edge_k must be >= 0, got {}", edge_k);
  RETEX_CHECK_ARG(std::isfinite(normalize_sigma) && normalize_sigma >= 0.0f && normalize_sigma <= 100.0f,
                  "normalize_sigma", "normalize_sigma must be in [0, 100], got {}", normalize_sigma);
  RETEX_CHECK_ARG(std::isfinite(presmooth_sigma) && presmooth_sigma >= 0.0f && presmooth_sigma <= 20.0f,
                  "presmooth_sigma", "presmooth_sigma must be in [0, 20], got {}", presmooth_sigma);
}

void ConsistencyOptions::check() const {
  RETEX_CHECK_ARG(std::isfinite(relative) && relative >= 0.0f, "relative", "relative must be >= 0, got {}",
                  relative);
  RETEX_CHECK_ARG(std::isfinite(absolute) && absolute > 0.0f, "absolute", "absolute must be > 0, got {}", absolute);
}

namespace {
// 8-bit grey of an 8-bit frame (1, 3 or 4 channels).
cv::Mat grey8(const cv::Mat& frame) {
  const int ch = frame.channels();
  if (ch == 1) return frame;
  cv::Mat g8;
  cv::cvtColor(frame, g8, ch == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  return g8;
}
}  // namespace

cv::Mat flowGrey(const cv::Mat& frame, float presmooth_sigma) {
  RETEX_CHECK_INPUT(!frame.empty(), "frame", "empty frame");
  const int ch = frame.channels();
  RETEX_CHECK_INPUT(ch == 1 || ch == 3 || ch == 4, "frame", "a frame has 1, 3 or 4 channels, got {}", ch);
  cv::Mat grey;
  if (frame.depth() == CV_8U) {
    grey8(frame).convertTo(grey, CV_32F);
  } else {
    cv::Mat f = cl::toFloatMat(frame);  // [0, 1]
    if (ch == 1)
      grey = f;
    else
      cv::cvtColor(f, grey, ch == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    grey = grey * 255.0f;
  }
  if (presmooth_sigma > 0.0f) cv::GaussianBlur(grey, grey, cv::Size(), presmooth_sigma, presmooth_sigma, cv::BORDER_REPLICATE);
  return grey;
}

cv::Mat flowPrepare(const cv::Mat& grey, const FlowOptions& options) {
  cv::Mat g;
  if (options.presmooth_sigma > 0.0f)
    cv::GaussianBlur(grey, g, cv::Size(), options.presmooth_sigma, options.presmooth_sigma, cv::BORDER_REPLICATE);
  else
    g = grey.clone();
  if (options.normalize_sigma > 0.0f) {
    // Gaussian local mean approximated by three box passes of odd width k (variance 3 (k^2 - 1) / 12
    // closest to sigma^2; O(1) per pixel, 4x faster than the 33-tap Gaussian at sigma 4).
    const float s2 = options.normalize_sigma * options.normalize_sigma;
    const int k = std::max(1, 2 * static_cast<int>(std::lround((std::sqrt(4.0f * s2 + 1.0f) - 1.0f) / 2.0f)) + 1);
    cv::Mat mean;
    cv::blur(g, mean, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REPLICATE);
    for (int pass = 1; pass < 3; ++pass) cv::blur(mean, mean, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REPLICATE);
    g = g - mean + 128.0f;  // local mean removed (an offset or slow illumination change cancels)
  }
  return g;
}

cv::Mat initialFlow(const cv::Mat& grey0, const cv::Mat& grey1, const FlowOptions& options) {
  cv::Mat f = cv::Mat::zeros(grey0.size(), CV_32FC2);
  // DIS needs room for its patches and at least one pyramid level: tiny frames start from zero.
  if (options.init == FlowInit::Zero || std::min(grey0.cols, grey0.rows) < 16) return f;
  cv::Mat a = grey0, b = grey1;  // DIS takes 8-bit grey
  if (a.depth() != CV_8U) grey0.convertTo(a, CV_8U);
  if (b.depth() != CV_8U) grey1.convertTo(b, CV_8U);
  auto dis = cv::DISOpticalFlow::create(options.dis_preset);
  // An empty output: given a preallocated (zero) field, OpenCV 4.6's DIS gives a different,
  // worse result (aloe, DIS medium: 27.7 px instead of 24.9 px EPE).
  cv::Mat out;
  dis->calc(a, b, out);
  // Large motion (mean |f| above large_flow): DIS medium's finer patches and more iterations
  // find displacements of ~100 px far better than fast does (aloe 24.9 vs 32.2 px EPE), and
  // the refinement cannot recover them at two levels.
  if (options.large_flow > 0.0f && options.large_dis_preset > options.dis_preset) {
    double sum = 0.0;  // mean |f|, one pass over the interleaved field
    for (int y = 0; y < out.rows; ++y) {
      const float* row = out.ptr<float>(y);
      float rs = 0.0f;
      for (int x = 0; x < 2 * out.cols; x += 2) rs += std::sqrt(row[x] * row[x] + row[x + 1] * row[x + 1]);
      sum += rs;
    }
    if (sum / double(out.total()) > options.large_flow) {
      out.release();
      cv::DISOpticalFlow::create(options.large_dis_preset)->calc(a, b, out);
    }
  }
  return out;
}

namespace {

int levelCount(cv::Size size, const FlowOptions& o) {
  PyramidOptions po;
  po.levels = o.levels;
  po.min_size = o.min_size;
  return pyramidLevelCount(size, po);
}

// Interleaved CV_32FC(n) on the host <-> planar buffers on the device (kernels/video/flow.cl).
cl::Buffer upload(cl::Context& ctx, const cv::Mat& m) {
  std::vector<cv::Mat> planes;
  cv::split(m, planes);
  const std::size_t plane = m.total() * sizeof(float);
  cl::Buffer b(ctx, plane * planes.size());
  for (std::size_t k = 0; k < planes.size(); ++k) {
    cv::Mat c = planes[k].isContinuous() ? planes[k] : planes[k].clone();
    b.write(c.data, plane, k * plane);
  }
  return b;
}

cv::Mat download(const cl::Buffer& b, cv::Size size, int channels) {
  std::vector<cv::Mat> planes(channels);
  const std::size_t plane = std::size_t(size.area()) * sizeof(float);
  for (int k = 0; k < channels; ++k) {
    planes[k].create(size, CV_32FC1);
    b.read(planes[k].data, plane, k * plane);
  }
  cv::Mat m;
  cv::merge(planes, m);
  return m;
}

// A CV_32FC2 field as it is in host memory (pairs), and back.
cl::Buffer uploadInterleaved(cl::Context& ctx, const cv::Mat& m) {
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  cl::Buffer b(ctx, c.total() * c.elemSize());
  b.write(c.data, c.total() * c.elemSize());
  return b;
}

cv::Mat downloadInterleaved(const cl::Buffer& b, cv::Size size) {
  cv::Mat m(size, CV_32FC2);
  b.read(m.data, m.total() * m.elemSize());
  return m;
}

size_t gs(int n) { return static_cast<size_t>(std::max(n, 1)); }
constexpr int kSegment = 128;  // FLOW_SEGMENT in kernels/video/flow.cl: pixels per work-item (row segments)
size_t segments(int w) { return gs((w + kSegment - 1) / kSegment); }

// Device state of one refinement.
struct Solver {
  cl::Context& ctx;
  const FlowOptions& o;
  ::cl::Kernel k_derivs, k_warp, k_coeffs, k_warp_coeffs, k_sor, k_jacobi, k_resize;
  explicit Solver(cl::Context& c, const FlowOptions& opt)
      : ctx(c),
        o(opt),
        k_derivs(c.kernel("video/flow", "flow_derivs")),
        k_warp(c.kernel("video/flow", "flow_warp")),
        k_coeffs(c.kernel("video/flow", "flow_coeffs")),
        k_warp_coeffs(c.kernel("video/flow", "flow_warp_coeffs")),
        k_sor(c.kernel("video/flow", "flow_sor")),
        k_jacobi(c.kernel("video/flow", "flow_jacobi")),
        k_resize(c.kernel("video/flow", "flow_resize")) {}

  cl::Buffer derivs(const cl::Buffer& grey, int w, int h) {
    cl::Buffer d(ctx, size_t(w) * h * 7 * sizeof(float));
    ctx.run(k_derivs, {segments(w), gs(h)}, grey, w, h, o.edge_k, d);
    return d;
  }
  void warp(const cl::Buffer& d0, const cl::Buffer& d1, int w, int h, const cl::Buffer& flow, cl::Buffer& terms) {
    ctx.run(k_warp, {segments(w), gs(h)}, d0, d1, w, h, flow, terms);
  }
  void coeffs(const cl::Buffer& terms, const cl::Buffer& d0, const cl::Buffer& flow, const cl::Buffer& fw, int w,
              int h, cl::Buffer& coef) {
    ctx.run(k_coeffs, {segments(w), gs(h)}, terms, d0, flow, fw, w, h, o.delta, o.gamma, o.alpha, o.epsilon,
            o.epsilon_smooth, coef);
  }
  // flow_warp + flow_coeffs with fw = flow in one pass (the first fixed-point step of a warp).
  void warpCoeffs(const cl::Buffer& d0, const cl::Buffer& d1, const cl::Buffer& flow, int w, int h, cl::Buffer& coef) {
    ctx.run(k_warp_coeffs, {segments(w), gs(h)}, d0, d1, w, h, flow, o.delta, o.gamma, o.alpha, o.epsilon,
            o.epsilon_smooth, coef);
  }
  void sor(cl::Buffer& flow, const cl::Buffer& coef, int w, int h, int sweeps, float omega) {
    const size_t segs = segments(w);
    for (int i = 0; i < sweeps; ++i)
      for (int color = 0; color < 2; ++color) ctx.run(k_sor, {segs, gs(h)}, flow, coef, w, h, color, omega);
  }
  // Jacobi sweeps ping-pong between flow and tmp; the result ends in flow.
  void jacobi(cl::Buffer& flow, cl::Buffer& tmp, const cl::Buffer& coef, int w, int h, int sweeps, float omega) {
    for (int i = 0; i < sweeps; ++i) {
      ctx.run(k_jacobi, {segments(w), gs(h)}, flow, tmp, coef, w, h, omega);
      std::swap(flow, tmp);
    }
  }
  void solve(cl::Buffer& flow, cl::Buffer& tmp, const cl::Buffer& coef, int w, int h, int sweeps) {
    if (o.solver == 0)
      sor(flow, coef, w, h, sweeps, o.omega);
    else
      jacobi(flow, tmp, coef, w, h, sweeps, o.jacobi_omega);
  }
  // Bilinear resize; *_interleaved: that buffer holds (u, v) pairs (CV_32FC2 layout) instead of planes.
  cl::Buffer resize(const cl::Buffer& src, cv::Size s, cv::Size d, bool src_interleaved = false,
                    bool dst_interleaved = false) {
    cl::Buffer dst(ctx, size_t(d.area()) * 2 * sizeof(float));
    ctx.run(k_resize, {segments(d.width), gs(d.height)}, src, s.width, s.height, int(src_interleaved), dst, d.width,
            d.height, int(dst_interleaved));
    return dst;
  }
};

}  // namespace

namespace detail {

cv::Mat derivs(cl::Context& ctx, const cv::Mat& grey, float edge_k) {
  FlowOptions o;
  o.edge_k = edge_k;
  Solver s(ctx, o);
  return download(s.derivs(upload(ctx, grey), grey.cols, grey.rows), grey.size(), 7);
}

cv::Mat warpTerms(cl::Context& ctx, const cv::Mat& d0, const cv::Mat& d1, const cv::Mat& flow) {
  FlowOptions o;
  Solver s(ctx, o);
  cl::Buffer t(ctx, d0.total() * 8 * sizeof(float));
  s.warp(upload(ctx, d0), upload(ctx, d1), d0.cols, d0.rows, upload(ctx, flow), t);
  return download(t, d0.size(), 8);
}

cv::Mat coeffs(cl::Context& ctx, const cv::Mat& terms, const cv::Mat& d0, const cv::Mat& flow,
               const cv::Mat& warp_flow, const FlowOptions& options) {
  options.check();
  Solver s(ctx, options);
  cl::Buffer c(ctx, terms.total() * 6 * sizeof(float));
  s.coeffs(upload(ctx, terms), upload(ctx, d0), upload(ctx, flow), upload(ctx, warp_flow), terms.cols, terms.rows, c);
  return download(c, terms.size(), 6);
}

cv::Mat warpCoeffs(cl::Context& ctx, const cv::Mat& d0, const cv::Mat& d1, const cv::Mat& flow,
                   const FlowOptions& options) {
  options.check();
  Solver s(ctx, options);
  cl::Buffer c(ctx, d0.total() * 6 * sizeof(float));
  s.warpCoeffs(upload(ctx, d0), upload(ctx, d1), upload(ctx, flow), d0.cols, d0.rows, c);
  return download(c, d0.size(), 6);
}

cv::Mat sor(cl::Context& ctx, const cv::Mat& flow, const cv::Mat& coef, int sweeps, float omega) {
  FlowOptions o;
  Solver s(ctx, o);
  cl::Buffer f = upload(ctx, flow);
  s.sor(f, upload(ctx, coef), flow.cols, flow.rows, sweeps, omega);
  return download(f, flow.size(), 2);
}

cv::Mat jacobi(cl::Context& ctx, const cv::Mat& flow, const cv::Mat& coef, int sweeps, float omega) {
  FlowOptions o;
  Solver s(ctx, o);
  cl::Buffer f = upload(ctx, flow), t(ctx, flow.total() * 2 * sizeof(float));
  s.jacobi(f, t, upload(ctx, coef), flow.cols, flow.rows, sweeps, omega);
  return download(f, flow.size(), 2);
}

cv::Mat resizeFlow(cl::Context& ctx, const cv::Mat& flow, cv::Size size, bool src_interleaved, bool dst_interleaved) {
  FlowOptions o;
  Solver s(ctx, o);
  const cl::Buffer src = src_interleaved ? uploadInterleaved(ctx, flow) : upload(ctx, flow);
  const cl::Buffer dst = s.resize(src, flow.size(), size, src_interleaved, dst_interleaved);
  return dst_interleaved ? downloadInterleaved(dst, size) : download(dst, size, 2);
}

}  // namespace detail

cv::Mat flow(cl::Context& ctx, const cv::Mat& I0, const cv::Mat& I1, const FlowOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!I0.empty() && !I1.empty(), "frames", "empty frame");
  RETEX_CHECK_INPUT(I0.size() == I1.size(), "frames", "frames differ in size: {}x{} and {}x{}", I0.cols, I0.rows,
                    I1.cols, I1.rows);
  const bool prof = std::getenv("RETEX_FLOW_PROFILE") != nullptr;
  auto t0 = std::chrono::steady_clock::now();
  auto tick = [&](const char* what) {
    if (!prof) return;
    ctx.finish();
    const auto t = std::chrono::steady_clock::now();
    std::fprintf(stderr, "flow profile %-12s %7.2f ms\n", what, std::chrono::duration<double, std::milli>(t - t0).count());
    t0 = t;
  };
  // Grey levels as floats for the refinement; DIS takes the 8-bit grey of 8-bit frames as it is
  // (the same values initialFlow would round the float grey to).
  cv::Mat raw0, raw1, dis0, dis1;
  if (I0.depth() == CV_8U && I1.depth() == CV_8U && I0.channels() == I1.channels() &&
      (I0.channels() == 1 || I0.channels() == 3 || I0.channels() == 4)) {
    dis0 = grey8(I0);
    dis1 = grey8(I1);
    dis0.convertTo(raw0, CV_32F);
    dis1.convertTo(raw1, CV_32F);
  } else {
    raw0 = dis0 = flowGrey(I0, 0.0f);
    raw1 = dis1 = flowGrey(I1, 0.0f);
  }
  tick("grey");
  // Both frames at once, one task each (a nested parallel_for_ inside a filter runs serially).
  cv::Mat g0, g1;
  cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) (i == 0 ? g0 : g1) = video::flowPrepare(i == 0 ? raw0 : raw1, options);
  });
  tick("prepare");
  const int n = levelCount(g0.size(), options);
  auto u0 = cl::DeviceImage::upload(ctx, g0);
  auto u1 = cl::DeviceImage::upload(ctx, g1);
  tick("upload");
  auto p0 = gaussianPyramid(u0, PyramidOptions{n, 1});
  auto p1 = gaussianPyramid(u1, PyramidOptions{n, 1});
  tick("pyramid");
  Solver s(ctx, options);
  // Derivatives of every level enqueued before the DIS start: the device computes them while
  // the host runs DIS (launches are asynchronous).
  std::vector<cl::Buffer> d0s, d1s;
  for (int level = 0; level < n; ++level) {
    d0s.push_back(s.derivs(p0[level].buffer(), p0[level].width(), p0[level].height()));
    d1s.push_back(s.derivs(p1[level].buffer(), p1[level].width(), p1[level].height()));
  }
  tick("pyr+derivs");
  const cv::Mat init = initialFlow(dis0, dis1, options);
  tick("dis");
  cv::Size size = p0.back().size();
  cl::Buffer f = s.resize(uploadInterleaved(ctx, init), init.size(), size, true, false);
  tick("init up");
  for (int level = n - 1; level >= 0; --level) {
    const int w = p0[level].width(), h = p0[level].height();
    if (cv::Size(w, h) != size) {
      f = s.resize(f, size, {w, h});
      size = {w, h};
    }
    const cl::Buffer& d0 = d0s[level];
    const cl::Buffer& d1 = d1s[level];
    cl::Buffer coef(ctx, size_t(w) * h * 6 * sizeof(float));
    cl::Buffer tmp(ctx, size_t(options.solver == 1 ? w : 1) * (options.solver == 1 ? h : 1) * 2 * sizeof(float));
    const int warps = level == 0 ? options.warps : options.warps * options.coarse_factor;
    const int sweeps = level == 0 ? options.fine_sor_iterations : options.sor_iterations;
    if (options.fixed_point == 1) {  // fused warp + coefficients: one pass, no terms buffer
      for (int k = 0; k < warps; ++k) {
        s.warpCoeffs(d0, d1, f, w, h, coef);
        s.solve(f, tmp, coef, w, h, sweeps);
      }
    } else {
      cl::Buffer terms(ctx, size_t(w) * h * 8 * sizeof(float)), fw(ctx, size_t(w) * h * 2 * sizeof(float));
      for (int k = 0; k < warps; ++k) {
        fw.copyFrom(f);
        s.warp(d0, d1, w, h, fw, terms);
        for (int j = 0; j < options.fixed_point; ++j) {
          s.coeffs(terms, d0, f, fw, w, h, coef);
          s.solve(f, tmp, coef, w, h, sweeps);
        }
      }
    }
    tick(level == 0 ? "level 0" : "level >0");
  }
  cv::Mat out = download(f, size, 2);
  tick("download");
  return out;
}

namespace {
bool knownVector(const cv::Vec2f& f) {
  return std::isfinite(f[0]) && std::isfinite(f[1]) && std::abs(f[0]) <= 1e9f && std::abs(f[1]) <= 1e9f;
}
}  // namespace

cv::Mat flowToColor(const cv::Mat& flow, float max_magnitude) {
  RETEX_CHECK_INPUT(!flow.empty() && flow.type() == CV_32FC2, "flow", "a flow field is CV_32FC2");
  // Middlebury's colour wheel (colorcode.cpp, makecolorwheel), RGB.
  static const std::vector<cv::Vec3f> wheel = [] {
    std::vector<cv::Vec3f> w;
    const int RY = 15, YG = 6, GC = 4, CB = 11, BM = 13, MR = 6;
    for (int i = 0; i < RY; ++i) w.push_back({255.0f, std::floor(255.0f * i / RY), 0.0f});
    for (int i = 0; i < YG; ++i) w.push_back({255.0f - std::floor(255.0f * i / YG), 255.0f, 0.0f});
    for (int i = 0; i < GC; ++i) w.push_back({0.0f, 255.0f, std::floor(255.0f * i / GC)});
    for (int i = 0; i < CB; ++i) w.push_back({0.0f, 255.0f - std::floor(255.0f * i / CB), 255.0f});
    for (int i = 0; i < BM; ++i) w.push_back({std::floor(255.0f * i / BM), 0.0f, 255.0f});
    for (int i = 0; i < MR; ++i) w.push_back({255.0f, 0.0f, 255.0f - std::floor(255.0f * i / MR)});
    return w;
  }();
  const int ncols = static_cast<int>(wheel.size());  // 55
  float maxrad = max_magnitude;
  if (!(maxrad > 0.0f)) {
    maxrad = 0.0f;
    for (int y = 0; y < flow.rows; ++y)
      for (int x = 0; x < flow.cols; ++x) {
        const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
        if (knownVector(f)) maxrad = std::max(maxrad, std::hypot(f[0], f[1]));
      }
    if (maxrad <= 0.0f) maxrad = 1.0f;
  }
  cv::Mat out(flow.size(), CV_8UC3, cv::Scalar::all(0));
  for (int y = 0; y < flow.rows; ++y)
    for (int x = 0; x < flow.cols; ++x) {
      const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
      if (!knownVector(f)) continue;
      const float fx = f[0] / maxrad, fy = f[1] / maxrad;
      const float rad = std::sqrt(fx * fx + fy * fy);
      const float a = std::atan2(-fy, -fx) / float(CV_PI);
      const float fk = (a + 1.0f) / 2.0f * float(ncols - 1);
      const int k0 = std::clamp(static_cast<int>(fk), 0, ncols - 1);
      const int k1 = (k0 + 1) % ncols;
      const float t = fk - float(k0);
      cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
      for (int b = 0; b < 3; ++b) {
        float col = ((1.0f - t) * wheel[k0][b] + t * wheel[k1][b]) / 255.0f;
        col = rad <= 1.0f ? 1.0f - rad * (1.0f - col) : col * 0.75f;
        o[2 - b] = static_cast<uchar>(255.0f * col);  // RGB wheel -> BGR pixel
      }
    }
  return out;
}

cv::Mat consistency(cl::Context& ctx, const cv::Mat& forward, const cv::Mat& backward,
                    const ConsistencyOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!forward.empty() && forward.type() == CV_32FC2, "forward", "a flow field is CV_32FC2");
  RETEX_CHECK_INPUT(!backward.empty() && backward.type() == CV_32FC2, "backward", "a flow field is CV_32FC2");
  RETEX_CHECK_INPUT(forward.size() == backward.size(), "backward", "forward and backward flows differ in size");
  const int w = forward.cols, h = forward.rows;
  cl::Buffer conf(ctx, size_t(w) * h * sizeof(float));
  auto k = ctx.kernel("video/flow", "flow_consistency");
  ctx.run(k, {gs(w), gs(h)}, upload(ctx, forward), upload(ctx, backward), w, h, options.relative, options.absolute,
          conf);
  return download(conf, forward.size(), 1);
}

}  // namespace retex::video
