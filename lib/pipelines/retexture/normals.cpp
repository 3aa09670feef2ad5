#include "pipelines/retexture/normals.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/exr.h"

namespace retex::retexture {

void ShadingOptions::check() const {
  RETEX_CHECK_ARG(std::abs(cv::norm(light) - 1.0) < 1e-3 && light[2] < 0, "light",
                  "light must be a unit vector towards the camera side (z < 0), got ({}, {}, {})", light[0], light[1],
                  light[2]);
  RETEX_CHECK_ARG(smooth_sigma >= 0 && smooth_sigma <= 100, "smooth_sigma", "smooth_sigma must be 0..100, got {}",
                  smooth_sigma);
  RETEX_CHECK_ARG(normal_sigma >= 0 && normal_sigma <= 100, "normal_sigma", "normal_sigma must be 0..100, got {}",
                  normal_sigma);
  RETEX_CHECK_ARG(bright_percentile >= 0.5 && bright_percentile <= 1, "bright_percentile",
                  "bright_percentile must be 0.5..1, got {}", bright_percentile);
  RETEX_CHECK_ARG(max_slant_deg > 0 && max_slant_deg < 90, "max_slant_deg", "max_slant_deg must be in (0, 90), got {}",
                  max_slant_deg);
  RETEX_CHECK_ARG(max_light_slant_deg >= 0 && max_light_slant_deg <= 85, "max_light_slant_deg",
                  "max_light_slant_deg must be 0..85, got {}", max_light_slant_deg);
}

namespace {

cv::Mat luminance(const cv::Mat& image) {
  cv::Mat gray;
  if (image.channels() == 1)
    gray = image.clone();
  else if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
  else
    cv::cvtColor(image, gray, cv::COLOR_RGBA2GRAY);
  gray.convertTo(gray, CV_32F);
  return gray;
}

// Gaussian blur restricted to the ROI (normalized convolution: outside pixels do not bleed in).
cv::Mat maskedBlur(const cv::Mat& src, const cv::Mat& roi, double sigma) {
  if (sigma <= 0) return src.clone();
  cv::Mat w, num, den;
  roi.convertTo(w, CV_32F, 1.0 / 255.0);
  cv::Mat weighted;
  if (src.channels() == 1) {
    weighted = src.mul(w);
  } else {
    std::vector<cv::Mat> planes;
    cv::split(src, planes);
    for (auto& p : planes) p = p.mul(w);
    cv::merge(planes, weighted);
  }
  cv::GaussianBlur(weighted, num, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
  cv::GaussianBlur(w, den, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
  cv::max(den, 1e-6, den);
  if (src.channels() == 1) return num / den;
  std::vector<cv::Mat> planes;
  cv::split(num, planes);
  for (auto& p : planes) p /= den;
  cv::Mat out;
  cv::merge(planes, out);
  return out;
}

}  // namespace

namespace {

// What every light candidate shares: the smoothed luminance, its gradient and Y_max.
struct ShadingInput {
  cv::Mat y, gx, gy;
  double y_max = 1;
};

ShadingInput shadingInput(const cv::Mat& image, const cv::Mat& roi, const ShadingOptions& options) {
  ShadingInput in;
  in.y = maskedBlur(luminance(image), roi, options.smooth_sigma);
  std::vector<float> values;
  for (int r = 0; r < in.y.rows; ++r)
    for (int c = 0; c < in.y.cols; ++c)
      if (roi.at<unsigned char>(r, c)) values.push_back(in.y.at<float>(r, c));
  RETEX_CHECK(!values.empty(), "shapeFromShading: empty ROI");
  const size_t k = std::min(values.size() - 1, size_t(options.bright_percentile * double(values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + long(k), values.end());
  in.y_max = std::max(1e-6, double(values[k]));
  cv::Sobel(in.y, in.gx, CV_32F, 1, 0, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
  cv::Sobel(in.y, in.gy, CV_32F, 0, 1, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
  return in;
}

// The Textureshop normal of one pixel under light l.
cv::Vec3d pixelNormal(const ShadingInput& in, int r, int c, const cv::Vec3d& l, double max_slant) {
  const double cos_t = std::clamp(double(in.y.at<float>(r, c)) / in.y_max, 0.0, 1.0);
  const double theta = std::min(std::acos(cos_t), max_slant);
  // The normal turns away from the light towards where the luminance falls: -grad Y.
  cv::Vec3d d(-in.gx.at<float>(r, c), -in.gy.at<float>(r, c), 0.0);
  d -= d.dot(l) * l;  // component perpendicular to the light
  const double dn = cv::norm(d);
  if (dn <= 1e-9) return l;
  return std::cos(theta) * l + std::sin(theta) * (d / dn);
}

cv::Vec3d lightFrom(double slant_deg, double tilt_deg) {
  const double s = slant_deg * CV_PI / 180, t = tilt_deg * CV_PI / 180;
  return {std::sin(s) * std::cos(t), std::sin(s) * std::sin(t), -std::cos(s)};
}

cv::Vec3d estimateLightFrom(const ShadingInput& in, const cv::Mat& roi, const ShadingOptions& options) {
  // A subsample of the ROI (about 4 000 pixels) is plenty for a mean. What does not depend on
  // the light is computed once: the slant's cos/sin and the direction of -grad Y.
  struct Sample {
    double cos_t, sin_t, dx, dy;
  };
  std::vector<Sample> samples;
  const int count = cv::countNonZero(roi);
  const int stride = std::max(1, int(std::sqrt(double(count) / 4000.0)));
  const double max_slant = options.max_slant_deg * CV_PI / 180.0;
  for (int r = 0; r < roi.rows; r += stride)
    for (int c = 0; c < roi.cols; c += stride) {
      if (!roi.at<unsigned char>(r, c)) continue;
      const double theta = std::min(std::acos(std::clamp(double(in.y.at<float>(r, c)) / in.y_max, 0.0, 1.0)), max_slant);
      samples.push_back({std::cos(theta), std::sin(theta), -double(in.gx.at<float>(r, c)), -double(in.gy.at<float>(r, c))});
    }
  // |mean (n_x, n_y)| under light l: pixelNormal's arithmetic on the precomputed samples.
  auto cost = [&](const cv::Vec3d& l) {
    double sx = 0, sy = 0;
    for (const auto& s : samples) {
      const double dl = s.dx * l[0] + s.dy * l[1];
      const double px = s.dx - dl * l[0], py = s.dy - dl * l[1], pz = -dl * l[2];
      const double dn = std::sqrt(px * px + py * py + pz * pz);
      if (dn <= 1e-9) {
        sx += l[0];
        sy += l[1];
      } else {
        sx += s.cos_t * l[0] + s.sin_t * px / dn;
        sy += s.cos_t * l[1] + s.sin_t * py / dn;
      }
    }
    return std::hypot(sx, sy) / double(samples.size());
  };
  const double max_s = options.max_light_slant_deg;
  double best_s = 0, best_t = 0, best = cost(lightFrom(0, 0));
  auto consider = [&](double s, double t) {
    s = std::clamp(s, 0.0, max_s);
    const double c = cost(lightFrom(s, t));
    if (c < best) best = c, best_s = s, best_t = t;
  };
  for (double s = 5; s <= max_s + 1e-9; s += 5)
    for (double t = 0; t < 360; t += 15) consider(s, t);
  // Two finer grids around the best (tilt steps of about the same arc as the slant step).
  for (const double step : {1.0, 0.25}) {
    const double s0 = best_s, t0 = best_t;
    const double t_step = std::min(15.0, step / std::max(0.05, std::sin(s0 * CV_PI / 180)));
    for (int i = -5; i <= 5; ++i)
      for (int j = -5; j <= 5; ++j)
        if (i || j) consider(s0 + i * step, t0 + j * t_step);
  }
  return lightFrom(best_s, best_t);
}

}  // namespace

cv::Vec3d estimateLight(const cv::Mat& image, const cv::Mat& roi, const ShadingOptions& options) {
  options.check();
  RETEX_CHECK(roi.type() == CV_8UC1 && roi.size() == image.size(), "estimateLight: roi must be CV_8UC1 of the image size");
  return estimateLightFrom(shadingInput(image, roi, options), roi, options);
}

cv::Mat shapeFromShading(const cv::Mat& image, const cv::Mat& roi, const ShadingOptions& options, cv::Vec3d* light_used) {
  options.check();
  RETEX_CHECK(roi.type() == CV_8UC1 && roi.size() == image.size(), "shapeFromShading: roi must be CV_8UC1 of the image size");
  const ShadingInput in = shadingInput(image, roi, options);
  const cv::Vec3d l = options.estimate_light ? estimateLightFrom(in, roi, options) : options.light;
  if (light_used) *light_used = l;
  const double max_slant = options.max_slant_deg * CV_PI / 180.0;
  cv::Mat normals(image.size(), CV_32FC3, cv::Scalar(0, 0, -1));
  for (int r = 0; r < in.y.rows; ++r)
    for (int c = 0; c < in.y.cols; ++c) {
      if (!roi.at<unsigned char>(r, c)) continue;
      const cv::Vec3d n = pixelNormal(in, r, c, l, max_slant);
      normals.at<cv::Vec3f>(r, c) = cv::Vec3f(float(n[0]), float(n[1]), float(n[2]));
    }
  if (options.normal_sigma > 0) {
    // Smoothing the tilt: where the gradient is weak its direction is noise.
    cv::Mat smooth = maskedBlur(normals, roi, options.normal_sigma);
    for (int r = 0; r < in.y.rows; ++r)
      for (int c = 0; c < in.y.cols; ++c) {
        if (!roi.at<unsigned char>(r, c)) continue;
        cv::Vec3f n = smooth.at<cv::Vec3f>(r, c);
        const float len = float(cv::norm(n));
        normals.at<cv::Vec3f>(r, c) = len > 1e-6f ? n / len : cv::Vec3f(0, 0, -1);
      }
  }
  return normals;
}

void checkNormals(cv::Mat& normals, const cv::Mat& roi, const std::string& subject) {
  RETEX_CHECK_INPUT(normals.type() == CV_32FC3, subject, "normal map must have 3 float channels");
  RETEX_CHECK_INPUT(normals.size() == roi.size(), subject, "normal map is {}x{} but the image is {}x{}", normals.cols,
                    normals.rows, roi.cols, roi.rows);
  for (int r = 0; r < normals.rows; ++r)
    for (int c = 0; c < normals.cols; ++c) {
      cv::Vec3f& n = normals.at<cv::Vec3f>(r, c);
      const bool inside = roi.at<unsigned char>(r, c) != 0;
      const bool finite = std::isfinite(n[0]) && std::isfinite(n[1]) && std::isfinite(n[2]);
      const float len = finite ? float(cv::norm(n)) : 0.0f;
      if (!inside && (!finite || len <= 1e-6f)) {
        n = cv::Vec3f(0, 0, -1);  // outside the ROI anything unusable is replaced
        continue;
      }
      RETEX_CHECK_INPUT(finite, subject, "normal map has NaN/inf at pixel ({}, {}) inside the ROI", c, r);
      RETEX_CHECK_INPUT(len > 1e-6f, subject, "normal map has a zero vector at pixel ({}, {}) inside the ROI", c, r);
      n /= len;
      if (n[2] > 0) n = -n;  // the visible side faces the camera
    }
}

cv::Mat readNormalMap(const std::string& path, cv::Size size, const cv::Mat& roi, const std::string& subject) {
  const io::ExrImage exr = io::readExr(path);
  const char* sets[2][3] = {{"X", "Y", "Z"}, {"R", "G", "B"}};
  for (const auto& names : sets) {
    if (exr.channelIndex(names[0]) < 0 || exr.channelIndex(names[1]) < 0 || exr.channelIndex(names[2]) < 0) continue;
    RETEX_CHECK_INPUT(exr.width() == size.width && exr.height() == size.height, subject,
                      "normal map is {}x{} but the image is {}x{}", exr.width(), exr.height(), size.width, size.height);
    cv::Mat n;
    cv::merge(std::vector<cv::Mat>{exr.channel(names[0]), exr.channel(names[1]), exr.channel(names[2])}, n);
    checkNormals(n, roi, subject);
    return n;
  }
  std::string have;
  for (const auto& c : exr.channels) have += (have.empty() ? "" : ",") + c;
  throw InvalidInput(fmt::format("normal map needs channels X,Y,Z or R,G,B, has {}", have), subject);
}

cv::Mat normalPreview(const cv::Mat& normals, const cv::Mat& roi) {
  cv::Mat out(normals.size(), CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  for (int r = 0; r < normals.rows; ++r)
    for (int c = 0; c < normals.cols; ++c)
      if (roi.at<unsigned char>(r, c)) out.at<cv::Vec3f>(r, c) = (normals.at<cv::Vec3f>(r, c) + cv::Vec3f(1, 1, 1)) * 0.5f;
  return out;
}

}  // namespace retex::retexture
