#pragma once
// From patch values to image regions (Liu et al. 2017 §2.2): the graph smoothing of Eq. 2
// and clustering.
//
// Eq. 2, as read here: f minimizes
//     sum_i w_i (f_i - g_i)^2 + gamma * sum_{i~j} w_ij (f_i - f_j)^2
// over the object's pixels; g_i = the ISOMAP value of the quad-tree patch holding pixel i;
// w_i = data_weight on pixels inside a patch, 0 elsewhere (pixels of the dropped border / detail
// cells take their value from their neighbours); w_ij = 1 for 4-adjacent object pixels of the
// same region, read as: the flattened image differs between them by at most edge_threshold
// (CIELab ΔE), else 0 (the smoothing does not cross colour edges). A tiny ridge (1e-6) keeps
// pixel islands without data solvable. Solved by Eigen's SimplicialLDLT.
// Clustering: optimal 1-D k-means of f (dynamic programming over a 256-bin histogram); the
// region count is `regions`, or (0) the smallest k whose within-cluster sum of squares is at
// most split_fraction of the total (k <= max_regions); then connected components smaller
// than min_region_fraction of the object take the label their boundary touches most.
#include <vector>

#include <opencv2/core.hpp>

#include "pipelines/colorize/quadtree.h"

namespace retex::colorize {

struct RegionOptions {
  double gamma = 4.0;                 // weight of the smoothness term of Eq. 2 (> 0)
  double data_weight = 1.0;           // w_i on patch pixels (> 0)
  double edge_threshold = 12.0;       // neighbours farther apart than this CIELab ΔE in the flattened image are not linked (> 0)
  int regions = 0;                    // number of regions; 0 = automatic (split_fraction), 1..32
  int max_regions = 6;                // upper bound of the automatic count (1..32)
  double split_fraction = 0.08;       // automatic count: smallest k with within-SS <= this fraction of the total SS, (0, 1)
  double min_region_fraction = 0.01;  // components below this fraction of the object's pixels are merged, [0, 0.5]
  void check() const;                 // throws InvalidArgument naming the field
};

struct ImageRegions {
  cv::Mat field;                    // CV_32FC1: the smoothed 1-D value f (0 outside the object)
  cv::Mat labels;                   // CV_32SC1: region 0..count-1, -1 outside the object
  int count = 0;                    // number of region labels
  std::vector<cv::Vec3f> mean_rgb;  // per region: mean colour of `image`
  std::vector<double> area;         // per region: pixel fraction of the object
};

// `flat` CV_32FC3 (the flattened image), `mask` CV_8UC1, `patches` and `values` (one per
// patch, the ISOMAP output). InvalidInput for mismatched sizes or an empty mask.
ImageRegions segmentRegions(const cv::Mat& flat, const cv::Mat& mask, const std::vector<Patch>& patches,
                            const std::vector<double>& values, const RegionOptions& options);

// Optimal 1-D k-means of `values` (weights equal) into k clusters: the k - 1 thresholds
// (ascending) between clusters and the within-cluster sum of squares. Exposed for tests.
std::vector<double> kmeans1d(const std::vector<double>& values, int k, double* within_ss = nullptr);

// A colour image of a label map (one colour per label, black at -1), CV_32FC3 RGB.
cv::Mat labelImage(const cv::Mat& labels);

}  // namespace retex::colorize
