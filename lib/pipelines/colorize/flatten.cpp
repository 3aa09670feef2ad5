#include "pipelines/colorize/flatten.h"

#include <cmath>
#include <vector>

#include <Eigen/Sparse>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/exr.h"

namespace retex::colorize {

void FlattenOptions::check() const {
  RETEX_CHECK_ARG(working_side >= 16 && working_side <= 2048, "working_side", "working_side must be in [16, 2048], got {}",
                  working_side);
  RETEX_CHECK_ARG(lambda > 0 && std::isfinite(lambda), "lambda", "lambda must be > 0, got {}", lambda);
  RETEX_CHECK_ARG(sigma_chroma > 0 && std::isfinite(sigma_chroma), "sigma_chroma", "sigma_chroma must be > 0, got {}", sigma_chroma);
  RETEX_CHECK_ARG(sigma_luminance > 0 && std::isfinite(sigma_luminance), "sigma_luminance",
                  "sigma_luminance must be > 0, got {}", sigma_luminance);
  RETEX_CHECK_ARG(rho > 0 && std::isfinite(rho), "rho", "rho must be > 0, got {}", rho);
  RETEX_CHECK_ARG(iterations >= 1 && iterations <= 1000, "iterations", "iterations must be in [1, 1000], got {}", iterations);
  RETEX_CHECK_ARG(max_shading > 1 && std::isfinite(max_shading), "max_shading", "max_shading must be > 1, got {}", max_shading);
  RETEX_CHECK_ARG(shading_sigma >= 0 && shading_sigma <= 100, "shading_sigma", "shading_sigma must be in [0, 100], got {}",
                  shading_sigma);
}

namespace {

float srgbToLinear(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

cv::Mat linearLuminance(const cv::Mat& rgb) {
  cv::Mat y(rgb.size(), CV_32FC1);
  for (int r = 0; r < rgb.rows; ++r)
    for (int c = 0; c < rgb.cols; ++c) {
      const cv::Vec3f p = rgb.at<cv::Vec3f>(r, c);
      y.at<float>(r, c) = 0.2126f * srgbToLinear(std::clamp(p[0], 0.f, 1.f)) +
                          0.7152f * srgbToLinear(std::clamp(p[1], 0.f, 1.f)) +
                          0.0722f * srgbToLinear(std::clamp(p[2], 0.f, 1.f));
    }
  return y;
}

}  // namespace

Flattening flattenImage(const cv::Mat& photo, const cv::Mat& mask, const FlattenOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(!photo.empty() && photo.type() == CV_32FC3, "photo", "photo must be a non-empty RGB float image");
  RETEX_CHECK_INPUT(!mask.empty() && mask.type() == CV_8UC1 && mask.size() == photo.size(), "mask",
                    "mask must be 8-bit one-channel of the photo's size");
  std::vector<cv::Point> pts;
  cv::findNonZero(mask, pts);
  RETEX_CHECK_INPUT(!pts.empty(), "mask", "mask is empty (no object)");
  const cv::Rect box = cv::boundingRect(pts);
  const double s = std::min(1.0, double(o.working_side) / std::max(box.width, box.height));
  const cv::Size ws(std::max(1, int(std::lround(box.width * s))), std::max(1, int(std::lround(box.height * s))));
  cv::Mat crop, cmask;
  cv::resize(photo(box), crop, ws, 0, 0, cv::INTER_AREA);
  cv::resize(mask(box), cmask, ws, 0, 0, cv::INTER_NEAREST);
  cmask = cmask != 0;
  cv::Mat lab;
  {
    cv::Mat c = crop.clone();
    cv::min(cv::max(c, 0.0), 1.0, c);
    cv::cvtColor(c, lab, cv::COLOR_RGB2Lab);
  }
  // Unknowns: the mask's pixels.
  cv::Mat index(ws, CV_32SC1, cv::Scalar(-1));
  std::vector<cv::Vec3d> cval;
  for (int y = 0; y < ws.height; ++y)
    for (int x = 0; x < ws.width; ++x)
      if (cmask.at<uchar>(y, x)) {
        index.at<int>(y, x) = int(cval.size());
        const cv::Vec3f p = lab.at<cv::Vec3f>(y, x);
        cval.emplace_back(p[0] / 100.0, p[1] / 100.0, p[2] / 100.0);
      }
  const int n = int(cval.size());
  struct Edge {
    int i, j;
    double w;
  };
  std::vector<Edge> edges;
  const int dx[4] = {1, 0, 1, -1}, dy[4] = {0, 1, 1, 1};
  for (int y = 0; y < ws.height; ++y)
    for (int x = 0; x < ws.width; ++x) {
      const int i = index.at<int>(y, x);
      if (i < 0) continue;
      for (int k = 0; k < 4; ++k) {
        const int xx = x + dx[k], yy = y + dy[k];
        if (xx < 0 || yy < 0 || xx >= ws.width || yy >= ws.height) continue;
        const int j = index.at<int>(yy, xx);
        if (j < 0) continue;
        const cv::Vec3d d = cval[size_t(i)] - cval[size_t(j)];
        const double w = std::exp(-(d[1] * d[1] + d[2] * d[2]) / (2 * o.sigma_chroma * o.sigma_chroma) -
                                  d[0] * d[0] / (2 * o.sigma_luminance * o.sigma_luminance)) /
                         (k >= 2 ? std::sqrt(2.0) : 1.0);
        edges.push_back({i, j, w});
      }
    }
  const int m = int(edges.size());
  std::vector<cv::Vec3d> sval = cval;
  if (m > 0) {
    // A = I + rho D^T D (D rows: e_i - e_j).
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(size_t(n) + 4 * size_t(m));
    for (int i = 0; i < n; ++i) trip.emplace_back(i, i, 1.0);
    for (const Edge& e : edges) {
      trip.emplace_back(e.i, e.i, o.rho);
      trip.emplace_back(e.j, e.j, o.rho);
      trip.emplace_back(e.i, e.j, -o.rho);
      trip.emplace_back(e.j, e.i, -o.rho);
    }
    Eigen::SparseMatrix<double> A(n, n);
    A.setFromTriplets(trip.begin(), trip.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
    RETEX_CHECK(ldlt.info() == Eigen::Success, "flattening: factorization failed");
    std::vector<cv::Vec3d> z(static_cast<size_t>(m)), u(static_cast<size_t>(m), cv::Vec3d(0, 0, 0));
    for (int e = 0; e < m; ++e) z[size_t(e)] = cval[size_t(edges[size_t(e)].i)] - cval[size_t(edges[size_t(e)].j)];
    Eigen::MatrixXd rhs(n, 3), sol;
    for (int it = 0; it < o.iterations; ++it) {
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) rhs(i, c) = cval[size_t(i)][c];
      for (int e = 0; e < m; ++e) {
        const cv::Vec3d v = o.rho * (z[size_t(e)] - u[size_t(e)]);
        for (int c = 0; c < 3; ++c) {
          rhs(edges[size_t(e)].i, c) += v[c];
          rhs(edges[size_t(e)].j, c) -= v[c];
        }
      }
      sol = ldlt.solve(rhs);
      for (int i = 0; i < n; ++i) sval[size_t(i)] = cv::Vec3d(sol(i, 0), sol(i, 1), sol(i, 2));
      for (int e = 0; e < m; ++e) {
        const Edge& ed = edges[size_t(e)];
        const double t = o.lambda * ed.w / o.rho;
        const cv::Vec3d v = sval[size_t(ed.i)] - sval[size_t(ed.j)] + u[size_t(e)];
        for (int c = 0; c < 3; ++c) z[size_t(e)][c] = v[c] > t ? v[c] - t : (v[c] < -t ? v[c] + t : 0.0);
        u[size_t(e)] += sval[size_t(ed.i)] - sval[size_t(ed.j)] - z[size_t(e)];
      }
    }
  }
  // Back to RGB at the working size, then up to the crop.
  cv::Mat flab(ws, CV_32FC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < ws.height; ++y)
    for (int x = 0; x < ws.width; ++x) {
      const int i = index.at<int>(y, x);
      const cv::Vec3d v = i >= 0 ? sval[size_t(i)] * 100.0 : cv::Vec3d(lab.at<cv::Vec3f>(y, x));
      flab.at<cv::Vec3f>(y, x) = cv::Vec3f(float(v[0]), float(v[1]), float(v[2]));
    }
  cv::Mat frgb, fup;
  cv::cvtColor(flab, frgb, cv::COLOR_Lab2RGB);
  cv::resize(frgb, fup, box.size(), 0, 0, cv::INTER_LINEAR);
  Flattening out;
  out.flat = photo.clone();
  fup.copyTo(out.flat(box), mask(box));
  out.luminance = linearLuminance(photo);
  // Shading ratio at the working size, smoothed inside the mask, up to the box.
  cv::Mat ratio(ws, CV_32FC1, cv::Scalar(0)), wmask(ws, CV_32FC1, cv::Scalar(0));
  {
    const cv::Mat yi = linearLuminance(crop), yf = linearLuminance(frgb);
    for (int y = 0; y < ws.height; ++y)
      for (int x = 0; x < ws.width; ++x)
        if (cmask.at<uchar>(y, x)) {
          ratio.at<float>(y, x) = yi.at<float>(y, x) / std::max(1e-4f, yf.at<float>(y, x));
          wmask.at<float>(y, x) = 1;
        }
    if (o.shading_sigma > 0) {
      cv::Mat num, den;
      cv::GaussianBlur(ratio, num, cv::Size(), o.shading_sigma, o.shading_sigma, cv::BORDER_CONSTANT);
      cv::GaussianBlur(wmask, den, cv::Size(), o.shading_sigma, o.shading_sigma, cv::BORDER_CONSTANT);
      ratio = num / cv::max(den, 1e-6);
    }
  }
  cv::Mat rup;
  cv::resize(ratio, rup, box.size(), 0, 0, cv::INTER_LINEAR);
  out.shading = cv::Mat(photo.size(), CV_32FC1, cv::Scalar(1));
  double sum = 0;
  for (const cv::Point& p : pts) {
    const float v = rup.at<float>(p - box.tl());
    out.shading.at<float>(p) = v;
    sum += v;
  }
  const float mean = float(sum / double(pts.size()));
  const float lo = float(1.0 / o.max_shading), hi = float(o.max_shading);
  for (const cv::Point& p : pts) out.shading.at<float>(p) = std::clamp(out.shading.at<float>(p) / mean, lo, hi);
  out.reflectance = photo.clone();
  for (const cv::Point& p : pts) {
    // Divide in linear RGB, back to sRGB.
    const float sh = out.shading.at<float>(p);
    cv::Vec3f& c = out.reflectance.at<cv::Vec3f>(p);
    for (int k = 0; k < 3; ++k) {
      const float lin = std::clamp(srgbToLinear(std::clamp(c[k], 0.f, 1.f)) / sh, 0.f, 1.f);
      c[k] = lin <= 0.0031308f ? 12.92f * lin : 1.055f * std::pow(lin, 1 / 2.4f) - 0.055f;
    }
  }
  return out;
}

void applyRegionShading(Flattening& f, const cv::Mat& photo, const cv::Mat& labels, int regions, double sigma_px,
                        double max_shading) {
  RETEX_CHECK_INPUT(photo.type() == CV_32FC3 && labels.type() == CV_32SC1 && labels.size() == photo.size() &&
                        f.flat.size() == photo.size() && f.shading.size() == photo.size(),
                    "mask", "region labels, photo and flattening must share one size");
  RETEX_CHECK_ARG(sigma_px >= 0 && max_shading > 1, "shading_sigma", "sigma must be >= 0 and max_shading > 1");
  const cv::Mat yi = linearLuminance(photo), yf = linearLuminance(f.flat);
  cv::Mat ratio(photo.size(), CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < ratio.rows; ++y)
    for (int x = 0; x < ratio.cols; ++x)
      if (labels.at<int>(y, x) >= 0) ratio.at<float>(y, x) = yi.at<float>(y, x) / std::max(1e-4f, yf.at<float>(y, x));
  const float lo = float(1.0 / max_shading), hi = float(max_shading);
  for (int r = 0; r < regions; ++r) {
    const cv::Mat in = labels == r;
    const int n = cv::countNonZero(in);
    if (n == 0) continue;
    cv::Mat w, num, den;
    in.convertTo(w, CV_32F, 1.0 / 255);
    cv::Mat rw = ratio.mul(w);
    if (sigma_px > 0) {
      cv::GaussianBlur(rw, num, cv::Size(), sigma_px, sigma_px, cv::BORDER_CONSTANT);
      cv::GaussianBlur(w, den, cv::Size(), sigma_px, sigma_px, cv::BORDER_CONSTANT);
    } else {
      num = rw, den = w;
    }
    double sum = 0;
    for (int y = 0; y < in.rows; ++y)
      for (int x = 0; x < in.cols; ++x)
        if (in.at<uchar>(y, x)) {
          const float v = num.at<float>(y, x) / std::max(1e-6f, den.at<float>(y, x));
          f.shading.at<float>(y, x) = v;
          sum += v;
        }
    const float mean = float(sum / n);
    for (int y = 0; y < in.rows; ++y)
      for (int x = 0; x < in.cols; ++x)
        if (in.at<uchar>(y, x))
          f.shading.at<float>(y, x) = std::clamp(f.shading.at<float>(y, x) / std::max(1e-6f, mean), lo, hi);
  }
  for (int y = 0; y < photo.rows; ++y)
    for (int x = 0; x < photo.cols; ++x) {
      if (labels.at<int>(y, x) < 0) continue;
      const float sh = f.shading.at<float>(y, x);
      const cv::Vec3f c = photo.at<cv::Vec3f>(y, x);
      cv::Vec3f& o = f.reflectance.at<cv::Vec3f>(y, x);
      for (int k = 0; k < 3; ++k) {
        const float lin = std::clamp(srgbToLinear(std::clamp(c[k], 0.f, 1.f)) / sh, 0.f, 1.f);
        o[k] = lin <= 0.0031308f ? 12.92f * lin : 1.055f * std::pow(lin, 1 / 2.4f) - 0.055f;
      }
    }
}

double shadingCorrelation(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  RETEX_CHECK(a.size() == b.size() && a.size() == mask.size() && a.type() == CV_32FC1 && b.type() == CV_32FC1,
              "shadingCorrelation: maps of different sizes or types");
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  size_t k = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.at<uchar>(y, x)) continue;
      const double u = a.at<float>(y, x), v = b.at<float>(y, x);
      if (!std::isfinite(u) || !std::isfinite(v)) continue;
      sa += u, sb += v, saa += u * u, sbb += v * v, sab += u * v, ++k;
    }
  if (k < 2) return 0;
  const double va = saa - sa * sa / double(k), vb = sbb - sb * sb / double(k);
  if (va <= 0 || vb <= 0) return 0;
  return (sab - sa * sb / double(k)) / std::sqrt(va * vb);
}

cv::Mat readShading(const std::filesystem::path& path) {
  const io::ExrImage e = io::readExr(path);
  cv::Mat out(e.pixels.size(), CV_32FC1, cv::Scalar(0));
  const int c = e.pixels.channels();
  const int use = std::min(c, 3);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const float* p = e.pixels.ptr<float>(y) + size_t(x) * size_t(c);
      float s = 0;
      for (int k = 0; k < use; ++k) s += p[k];
      out.at<float>(y, x) = s / float(use);
    }
  return out;
}

}  // namespace retex::colorize
