#include "pipelines/colorize/quadtree.h"

#include <cmath>
#include <functional>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::colorize {

void QuadTreeOptions::check() const {
  RETEX_CHECK_ARG(variance_threshold >= 0 && std::isfinite(variance_threshold), "variance_threshold",
                  "variance_threshold must be >= 0, got {}", variance_threshold);
  RETEX_CHECK_ARG(min_patch >= 1 && min_patch <= 4096, "min_patch", "min_patch must be in [1, 4096], got {}", min_patch);
  RETEX_CHECK_ARG(max_patch >= min_patch && max_patch <= 16384, "max_patch", "max_patch must be in [min_patch, 16384], got {}",
                  max_patch);
  RETEX_CHECK_ARG(min_coverage > 0 && min_coverage <= 1, "min_coverage", "min_coverage must be in (0, 1], got {}", min_coverage);
  RETEX_CHECK_ARG(bins_l >= 1 && bins_l <= 64, "bins_l", "bins_l must be in [1, 64], got {}", bins_l);
  RETEX_CHECK_ARG(bins_ab >= 1 && bins_ab <= 64, "bins_ab", "bins_ab must be in [1, 64], got {}", bins_ab);
}

namespace {

void softBin(std::vector<float>& h, int offset, int bins, double v, double lo, double hi) {
  const double t = std::clamp((v - lo) / (hi - lo) * bins - 0.5, 0.0, double(bins - 1));
  const int b0 = int(std::floor(t));
  const int b1 = std::min(bins - 1, b0 + 1);
  const float f = float(t - b0);
  h[size_t(offset + b0)] += 1.f - f;
  h[size_t(offset + b1)] += f;
}

}  // namespace

std::vector<Patch> quadTreePatches(const cv::Mat& image, const cv::Mat& mask, const QuadTreeOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(!image.empty() && image.type() == CV_32FC3, "image", "image must be RGB float");
  RETEX_CHECK_INPUT(mask.type() == CV_8UC1 && mask.size() == image.size(), "mask", "mask must be 8-bit of the image's size");
  std::vector<cv::Point> pts;
  cv::findNonZero(mask, pts);
  RETEX_CHECK_INPUT(!pts.empty(), "mask", "mask is empty (no object)");
  const cv::Rect box = cv::boundingRect(pts);
  cv::Mat lab, clamped;
  cv::min(cv::max(image, 0.0), 1.0, clamped);
  cv::cvtColor(clamped, lab, cv::COLOR_RGB2Lab);
  const cv::Rect frame(0, 0, image.cols, image.rows);
  std::vector<Patch> out;
  std::function<void(int, int, int)> visit = [&](int x0, int y0, int side) {
    const cv::Rect cell = cv::Rect(x0, y0, side, side) & frame;
    if (cell.area() == 0) return;
    double n = 0, s[3] = {0, 0, 0}, ss[3] = {0, 0, 0};
    for (int y = cell.y; y < cell.br().y; ++y)
      for (int x = cell.x; x < cell.br().x; ++x) {
        if (!mask.at<uchar>(y, x)) continue;
        const cv::Vec3f p = lab.at<cv::Vec3f>(y, x);
        n += 1;
        for (int c = 0; c < 3; ++c) s[c] += p[c], ss[c] += double(p[c]) * p[c];
      }
    if (n == 0) return;
    const double coverage = n / double(side) / double(side);
    double var = 0;
    for (int c = 0; c < 3; ++c) var += std::max(0.0, ss[c] / n - (s[c] / n) * (s[c] / n)) / 3.0;
    const bool leaf = coverage >= o.min_coverage && var <= o.variance_threshold && side <= o.max_patch;
    if (leaf) {
      Patch p;
      p.rect = cell;
      p.histogram.assign(size_t(o.bins_l + 2 * o.bins_ab), 0.f);
      for (int y = cell.y; y < cell.br().y; ++y)
        for (int x = cell.x; x < cell.br().x; ++x) {
          if (!mask.at<uchar>(y, x)) continue;
          const cv::Vec3f v = lab.at<cv::Vec3f>(y, x);
          softBin(p.histogram, 0, o.bins_l, v[0], 0, 100);
          softBin(p.histogram, o.bins_l, o.bins_ab, v[1], -80, 80);
          softBin(p.histogram, o.bins_l + o.bins_ab, o.bins_ab, v[2], -80, 80);
        }
      for (float& h : p.histogram) h /= float(n);
      out.push_back(std::move(p));
      return;
    }
    if (side <= o.min_patch) return;
    const int half = (side + 1) / 2;
    visit(x0, y0, half);
    visit(x0 + half, y0, half);
    visit(x0, y0 + half, half);
    visit(x0 + half, y0 + half, half);
  };
  visit(box.x, box.y, std::max(box.width, box.height));
  return out;
}

}  // namespace retex::colorize
