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

cv::Mat shapeFromShading(const cv::Mat& image, const cv::Mat& roi, const ShadingOptions& options) {
  options.check();
  RETEX_CHECK(roi.type() == CV_8UC1 && roi.size() == image.size(), "shapeFromShading: roi must be CV_8UC1 of the image size");
  const cv::Mat y = maskedBlur(luminance(image), roi, options.smooth_sigma);
  std::vector<float> values;
  for (int r = 0; r < y.rows; ++r)
    for (int c = 0; c < y.cols; ++c)
      if (roi.at<unsigned char>(r, c)) values.push_back(y.at<float>(r, c));
  RETEX_CHECK(!values.empty(), "shapeFromShading: empty ROI");
  const size_t k = std::min(values.size() - 1, size_t(options.bright_percentile * double(values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + long(k), values.end());
  const double y_max = std::max(1e-6, double(values[k]));

  cv::Mat gx, gy;
  cv::Sobel(y, gx, CV_32F, 1, 0, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
  cv::Sobel(y, gy, CV_32F, 0, 1, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
  const cv::Vec3d l = options.light;
  const double max_slant = options.max_slant_deg * CV_PI / 180.0;
  cv::Mat normals(image.size(), CV_32FC3, cv::Scalar(0, 0, -1));
  for (int r = 0; r < y.rows; ++r)
    for (int c = 0; c < y.cols; ++c) {
      if (!roi.at<unsigned char>(r, c)) continue;
      const double cos_t = std::clamp(double(y.at<float>(r, c)) / y_max, 0.0, 1.0);
      const double theta = std::min(std::acos(cos_t), max_slant);
      // The normal turns away from the light towards where the luminance falls: -grad Y.
      cv::Vec3d d(-gx.at<float>(r, c), -gy.at<float>(r, c), 0.0);
      d -= d.dot(l) * l;  // component perpendicular to the light
      const double dn = cv::norm(d);
      cv::Vec3d n = l;
      if (dn > 1e-9) n = std::cos(theta) * l + std::sin(theta) * (d / dn);
      normals.at<cv::Vec3f>(r, c) = cv::Vec3f(float(n[0]), float(n[1]), float(n[2]));
    }
  if (options.normal_sigma > 0) {
    // Smoothing the tilt: where the gradient is weak its direction is noise.
    cv::Mat smooth = maskedBlur(normals, roi, options.normal_sigma);
    for (int r = 0; r < y.rows; ++r)
      for (int c = 0; c < y.cols; ++c) {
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
