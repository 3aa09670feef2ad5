#include "pipelines/transfer/stationarity.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "pipelines/transfer/exemplar.h"
#include "pipelines/transfer/illumination.h"

namespace retex::transfer {

void StationarityOptions::check() const {
  RETEX_CHECK_ARG(margin_px >= 0 && margin_px <= 256, "margin_px", "must be 0..256, got {}", margin_px);
  RETEX_CHECK_ARG(depth_jump > 0 && std::isfinite(depth_jump), "depth_jump", "must be > 0, got {}", depth_jump);
  RETEX_CHECK_ARG(crease_degrees > 0 && crease_degrees <= 180, "crease_degrees", "must be in (0, 180], got {}",
                  crease_degrees);
  RETEX_CHECK_ARG(mean_tolerance >= 0 && mean_tolerance < 1, "mean_tolerance", "must be in [0, 1), got {}",
                  mean_tolerance);
  RETEX_CHECK_ARG(min_keep > 0 && min_keep <= 1, "min_keep", "must be in (0, 1], got {}", min_keep);
  RETEX_CHECK_ARG(min_side >= 1, "min_side", "must be >= 1, got {}", min_side);
}

cv::Mat discontinuityMap(const geom::RasterMaps& maps, const cv::Mat& mask, const StationarityOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(!maps.depth.empty() && maps.face.size() == maps.depth.size() && mask.size() == maps.depth.size() &&
                        mask.type() == CV_8UC1,
                    "maps", "the raster maps and the mask must have the photo's size");
  RETEX_CHECK_INPUT(!maps.face_normal.empty(), "maps", "the raster maps need attributes (face normals)");
  const int W = maps.depth.cols, H = maps.depth.rows;
  const double cos_crease = std::cos(o.crease_degrees * CV_PI / 180.0);
  cv::Mat edge(H, W, CV_8UC1, cv::Scalar(0));
  auto covered = [&](int x, int y) { return maps.face.at<int>(y, x) >= 0; };
  auto differ = [&](int x0, int y0, int x1, int y1) {
    const bool c0 = covered(x0, y0), c1 = covered(x1, y1);
    if (c0 != c1) return true;                                              // S's silhouette
    if ((mask.at<uchar>(y0, x0) != 0) != (mask.at<uchar>(y1, x1) != 0)) return true;  // the photo's outline
    if (!c0) return false;
    if (maps.part.at<int>(y0, x0) != maps.part.at<int>(y1, x1)) return true;
    const float d0 = maps.depth.at<float>(y0, x0), d1 = maps.depth.at<float>(y1, x1);
    if (std::abs(d0 - d1) > o.depth_jump * std::min(d0, d1)) return true;
    const cv::Vec3f n0 = maps.face_normal.at<cv::Vec3f>(y0, x0), n1 = maps.face_normal.at<cv::Vec3f>(y1, x1);
    // Face normals are not oriented consistently in real meshes: compare up to sign.
    return std::abs(n0.dot(n1)) < cos_crease;
  };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      if (x + 1 < W && differ(x, y, x + 1, y)) edge.at<uchar>(y, x) = edge.at<uchar>(y, x + 1) = 255;
      if (y + 1 < H && differ(x, y, x, y + 1)) edge.at<uchar>(y, x) = edge.at<uchar>(y + 1, x) = 255;
    }
  if (o.margin_px > 0)
    cv::dilate(edge, edge, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * o.margin_px + 1, 2 * o.margin_px + 1}));
  return edge;
}

StationarityCheck checkStationarity(const Patch& ex, const cv::Mat& disc, const StationarityOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(!ex.image.empty() && ex.mask.size() == ex.image.size() && ex.source.size() == ex.image.size(),
                    "exemplar", "the exemplar is not a rectified patch");
  RETEX_CHECK_INPUT(disc.type() == CV_8UC1 && !disc.empty(), "discontinuities", "needs a CV_8UC1 map");
  StationarityCheck out;
  out.contaminated = cv::Mat(ex.image.size(), CV_8UC1, cv::Scalar(0));
  out.texels = cv::countNonZero(ex.mask);
  out.crop = cv::Rect(0, 0, ex.image.cols, ex.image.rows);
  const cv::Rect frame(0, 0, disc.cols, disc.rows);
  for (int y = 0; y < ex.image.rows; ++y)
    for (int x = 0; x < ex.image.cols; ++x) {
      if (!ex.mask.at<uchar>(y, x)) continue;
      const cv::Vec2f s = ex.source.at<cv::Vec2f>(y, x);
      if (!(s[0] >= 0 && s[1] >= 0)) continue;
      const int x0 = int(std::floor(s[0])), y0 = int(std::floor(s[1]));
      bool near = false;
      for (int dy = 0; dy <= 1 && !near; ++dy)
        for (int dx = 0; dx <= 1 && !near; ++dx) {
          const cv::Point p(x0 + dx, y0 + dy);
          near = frame.contains(p) && disc.at<uchar>(p) != 0;
        }
      if (near) {
        out.contaminated.at<uchar>(y, x) = 255;
        ++out.near_discontinuity;
      }
    }
  if (o.mean_tolerance > 0 && out.texels > 0) {
    std::vector<cv::Mat> ch;
    cv::split(srgbToLinear(ex.image), ch);
    const cv::Mat lum = 0.2126 * ch[0] + 0.7152 * ch[1] + 0.0722 * ch[2];
    cv::Mat w;
    ex.mask.convertTo(w, CV_32F, 1.0 / 255.0);
    const double sigma = std::max(1.5, std::min(ex.image.cols, ex.image.rows) / 8.0);
    cv::Mat num, den;
    cv::GaussianBlur(lum.mul(w), num, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
    cv::GaussianBlur(w, den, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
    std::vector<float> means;
    cv::Mat local(lum.size(), CV_32F, cv::Scalar(0));
    for (int y = 0; y < lum.rows; ++y)
      for (int x = 0; x < lum.cols; ++x)
        if (ex.mask.at<uchar>(y, x) && den.at<float>(y, x) > 1e-6f) {
          local.at<float>(y, x) = num.at<float>(y, x) / den.at<float>(y, x);
          means.push_back(local.at<float>(y, x));
        }
    if (!means.empty()) {
      std::nth_element(means.begin(), means.begin() + long(means.size() / 2), means.end());
      const double med = means[means.size() / 2];
      for (int y = 0; y < lum.rows; ++y)
        for (int x = 0; x < lum.cols; ++x) {
          if (!ex.mask.at<uchar>(y, x) || out.contaminated.at<uchar>(y, x)) continue;
          const double v = local.at<float>(y, x);
          if (v < (1 - o.mean_tolerance) * med || v > (1 + o.mean_tolerance) * med) {
            out.contaminated.at<uchar>(y, x) = 255;
            ++out.inhomogeneous;
          }
        }
    }
  }
  if (out.near_discontinuity + out.inhomogeneous == 0) {
    out.action = "clean";
    return out;
  }
  const cv::Mat clean = ex.mask & (out.contaminated == 0);
  const cv::Rect r = largestKnownRect(clean, {0.5 * ex.image.cols, 0.5 * ex.image.rows});
  const int shorter = std::min(ex.image.cols, ex.image.rows);
  if (r.area() > 0 && std::min(r.width, r.height) >= std::max(double(o.min_side), o.min_keep * shorter)) {
    out.crop = r;
    out.action = "cropped";
  } else {
    out.action = "holes";
  }
  return out;
}

Patch cropPatch(const Patch& p, const cv::Rect& r, double texels_per_unit) {
  RETEX_CHECK_INPUT(r.area() > 0 && (r & cv::Rect(0, 0, p.image.cols, p.image.rows)) == r, "exemplar",
                    "crop outside the patch");
  Patch out = p;
  out.image = p.image(r).clone();
  out.mask = p.mask(r).clone();
  out.source = p.source(r).clone();
  if (texels_per_unit > 0) out.origin = p.origin + cv::Point2d(r.x / texels_per_unit, r.y / texels_per_unit);
  return out;
}

}  // namespace retex::transfer
