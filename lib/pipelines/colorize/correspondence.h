#pragma once
// Region correspondence between the mesh's segments and the photo's regions (Liu et al. 2017
// §3.1): the render of the estimated view labels each pixel with its segment (Eq. 3: the
// rasterizer's part map), uniform samples are drawn on the render's and on the photo's object
// pixels, non-rigid CPD moves the render samples onto the photo samples, and each segment takes
// the region most of its moved samples land on (the nearest photo sample's region; Eq. 4,
// majority voting). Segments with the same region are one component from then on (the
// synthesis guides use the region label). A segment not seen in the estimated view takes the
// largest region.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "pipelines/colorize/cpd.h"

namespace retex::colorize {

struct CorrespondenceOptions {
  int max_render_samples = 500;   // M cap (the M-step solves an M x M system), 8..2000
  int max_image_samples = 1500;   // N cap, 8..20000
  bool nonrigid = true;           // false: no CPD (the estimated camera's render as it is)
  CpdOptions cpd;                 // Coherent Point Drift options
  void check() const;             // throws InvalidArgument naming the field
};

struct Correspondence {
  std::vector<int> segment_region;              // per segment id: the matched region
  std::vector<std::vector<int>> votes;          // per segment: votes per region
  int render_samples = 0, image_samples = 0;    // M, N
  double sigma2 = 0;                            // CPD's final variance (px²)
  int cpd_iterations = 0;
  double label_agreement = 0;                   // fraction of render samples whose vote equals their segment's label
};

// `segments` CV_32SC1 (segment id per render pixel, -1 background) and `regions` CV_32SC1 (photo
// region per pixel, -1 background) of the same size; `segment_count` / `region_count` bound
// the ids. InvalidInput ("mask") when either side has no pixel.
Correspondence matchRegions(cl::Context& ctx, const cv::Mat& segments, int segment_count, const cv::Mat& regions,
                            int region_count, const CorrespondenceOptions& options);

// Uniform grid samples of the pixels with a label >= 0, at most `cap` (the grid step grows until
// they fit): positions (pixel centres) and labels.
void gridSamples(const cv::Mat& labels, int cap, std::vector<cv::Vec2f>& points, std::vector<int>& point_labels);

}  // namespace retex::colorize
