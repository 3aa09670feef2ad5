#include "pipelines/colorize/correspondence.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace retex::colorize {

void CorrespondenceOptions::check() const {
  RETEX_CHECK_ARG(max_render_samples >= 8 && max_render_samples <= 2000, "max_render_samples",
                  "max_render_samples must be in [8, 2000], got {}", max_render_samples);
  RETEX_CHECK_ARG(max_image_samples >= 8 && max_image_samples <= 20000, "max_image_samples",
                  "max_image_samples must be in [8, 20000], got {}", max_image_samples);
  cpd.check();
}

void gridSamples(const cv::Mat& labels, int cap, std::vector<cv::Vec2f>& points, std::vector<int>& point_labels) {
  points.clear();
  point_labels.clear();
  const int area = cv::countNonZero(labels >= 0);
  if (area == 0) return;
  int step = std::max(1, int(std::floor(std::sqrt(double(area) / cap))));
  for (;; ++step) {
    points.clear();
    point_labels.clear();
    for (int y = step / 2; y < labels.rows; y += step)
      for (int x = step / 2; x < labels.cols; x += step) {
        const int l = labels.at<int>(y, x);
        if (l < 0) continue;
        points.emplace_back(float(x) + 0.5f, float(y) + 0.5f);
        point_labels.push_back(l);
      }
    if (int(points.size()) <= cap) return;
  }
}

Correspondence matchRegions(cl::Context& ctx, const cv::Mat& segments, int segment_count, const cv::Mat& regions,
                            int region_count, const CorrespondenceOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(segments.type() == CV_32SC1 && regions.type() == CV_32SC1 && segments.size() == regions.size(), "mask",
                    "segment and region maps must be int32 of one size");
  RETEX_CHECK_INPUT(segment_count >= 1 && region_count >= 1, "mask", "no segments or no regions");
  std::vector<cv::Vec2f> y, x;
  std::vector<int> ylab, xlab;
  gridSamples(segments, o.max_render_samples, y, ylab);
  gridSamples(regions, o.max_image_samples, x, xlab);
  RETEX_CHECK_INPUT(!y.empty(), "mask", "the estimated view shows no part of the mesh");
  RETEX_CHECK_INPUT(!x.empty(), "mask", "the photo has no object pixels");
  Correspondence out;
  out.render_samples = int(y.size());
  out.image_samples = int(x.size());
  std::vector<cv::Vec2f> moved = y;
  if (o.nonrigid) {
    const CpdResult r = cpdNonRigid(ctx, x, y, o.cpd);
    moved = r.moved;
    out.sigma2 = r.sigma2;
    out.cpd_iterations = r.iterations;
  }
  out.votes.assign(size_t(segment_count), std::vector<int>(size_t(region_count), 0));
  std::vector<int> vote_of(y.size(), 0);
  for (size_t m = 0; m < moved.size(); ++m) {
    double best = std::numeric_limits<double>::infinity();
    int bl = 0;
    for (size_t n = 0; n < x.size(); ++n) {
      const double d = cv::norm(moved[m] - x[n], cv::NORM_L2SQR);
      if (d < best) best = d, bl = xlab[n];
    }
    vote_of[m] = bl;
    const int s = ylab[m];
    if (s >= 0 && s < segment_count && bl >= 0 && bl < region_count) ++out.votes[size_t(s)][size_t(bl)];
  }
  // The largest region (by image samples) for unseen segments.
  std::vector<int> region_size(static_cast<size_t>(region_count), 0);
  for (int l : xlab)
    if (l >= 0 && l < region_count) ++region_size[size_t(l)];
  const int largest = int(std::max_element(region_size.begin(), region_size.end()) - region_size.begin());
  out.segment_region.assign(size_t(segment_count), largest);
  for (int s = 0; s < segment_count; ++s) {
    const auto& v = out.votes[size_t(s)];
    const auto it = std::max_element(v.begin(), v.end());
    if (*it > 0) out.segment_region[size_t(s)] = int(it - v.begin());
  }
  int agree = 0;
  for (size_t m = 0; m < y.size(); ++m) agree += vote_of[m] == out.segment_region[size_t(ylab[m])];
  out.label_agreement = double(agree) / double(y.size());
  return out;
}

}  // namespace retex::colorize
