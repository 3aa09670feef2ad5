#pragma once
// Quad-tree decomposition of the (flattened) photo into homogeneous patches and their colour
// histograms (Liu et al. 2017 §2.2).
//
// The object's bounding box, grown to a square, is split recursively: a cell is a leaf patch
// when its mask coverage is at least min_coverage and the mean per-channel CIELab variance of
// its object pixels is at most variance_threshold (and it is no larger than max_patch); a
// cell is split while it is larger than min_patch; cells of min_patch that fail are dropped
// (object borders, fine detail: their pixels get values from the smoothing of Eq. 2).
// Descriptor of a patch: soft-binned (linear between bin centres) histograms of L (bins_l
// over [0, 100]) and of a and b (bins_ab each over [-80, 80]) of its object pixels, each
// normalized to sum 1, concatenated.
#include <vector>

#include <opencv2/core.hpp>

namespace retex::colorize {

struct QuadTreeOptions {
  double variance_threshold = 40.0;  // leaf when the mean Lab variance (Lab units²) is at most this (>= 0)
  int min_patch = 4;                 // smallest cell side (px of the analysed image), >= 1
  int max_patch = 64;                // cells larger than this are always split (>= min_patch)
  double min_coverage = 0.9;         // a leaf needs this fraction of object pixels, (0, 1]
  int bins_l = 8;                    // histogram bins of L (1..64)
  int bins_ab = 12;                  // histogram bins of a and of b each (1..64)
  void check() const;                // throws InvalidArgument naming the field
};

struct Patch {
  cv::Rect rect;                 // cell in image pixels (clipped to the image)
  std::vector<float> histogram;  // bins_l + 2 bins_ab values
};

// `image` CV_32FC3 RGB [0, 1], `mask` CV_8UC1 of its size. InvalidInput ("mask") when empty.
std::vector<Patch> quadTreePatches(const cv::Mat& image, const cv::Mat& mask, const QuadTreeOptions& options);

}  // namespace retex::colorize
