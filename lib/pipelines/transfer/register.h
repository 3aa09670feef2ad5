#pragma once
// Stage 3 of the photo -> shape transfer (Wang et al. 2016, §4.1): correspondences between
// rectified patches.
//
// Per patch: the grey image, contrast-normalized inside the mask (mean 0.5, std
// contrast_std); OpenCV SIFT keypoints and descriptors on it (inside the mask), and
// G = Canny edges blurred by a 15x15 Gaussian (scaled so an isolated edge line peaks at 1).
//
// registerPair(a, b): every SIFT feature of b is matched to its `matches_per_feature` (20)
// nearest features of a; each match fixes a rigid transform T (rotation = difference of the
// keypoint angles, translation from the keypoint positions; rectified patches share one
// texel scale, so no scale) that maps b's texels into a. Candidates are voted into
// (angle, translation) bins and at most `max_trials` bins, most votes first, are evaluated:
//   E_r(T) = RMS over the overlap of (G(a) - G(T(b))) + λ · A,   λ = -0.1,
// with A = overlap pixels / pixels of the smaller patch. The lowest-E_r candidate is
// refined by a least-squares rigid fit to the matches it agrees with (within
// inlier_px) and kept if that lowers E_r.
// Success test: the overlap is cut into window x window (6x6) cells; in each the best
// shading ratio k = <a, b> / <b, b> (least squares, RGB) is found and the cell agrees when
// |a - k b| / |a| < window_tolerance. The pair succeeds when A >= min_overlap and at least
// min_success_fraction of the cells agree.
//
// registerPatches prunes the pairs (docs/transfer.md): (1) patches are deduplicated by
// overlap when extracted (PatchOptions::max_overlap); (2) every descriptor of every patch
// votes, through one FLANN k-d tree over all descriptors, for the patches holding its
// `votes_per_feature` nearest descriptors; a pair is registered only when each of the two
// patches is among the other's `max_partners` most-voted patches (mutual votes); (3) at
// most max_trials transforms are evaluated per pair.
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

namespace retex::transfer {

struct RegistrationOptions {
  int sift_features = 300;            // most SIFT features kept per patch (>= 1)
  int matches_per_feature = 20;       // nearest features of the other patch tried per feature (>= 1)
  double lambda = -0.1;               // weight of the overlap fraction A in E_r (finite)
  int edge_blur = 15;                 // Gaussian kernel side of G (odd, >= 1)
  double contrast_std = 0.16;         // grey patches are normalized to this standard deviation (of [0, 1]) before SIFT / Canny, (0, 0.5]
  double min_std = 0.01;              // ... dividing by at least this std (caps the gain on flat patches), > 0
  double canny_low = 40, canny_high = 100; // Canny hysteresis thresholds on the normalized 8-bit grey patch (0 <= low <= high)
  int window = 6;                     // success-test cell side, texels (>= 2)
  double window_tolerance = 0.1;      // cell agrees when |a - k b| / |a| is below this (> 0)
  double min_success_fraction = 0.6;  // fraction of agreeing cells for success, (0, 1]
  double min_overlap = 0.2;           // overlap fraction A needed for success, (0, 1]
  int max_trials = 60;                // transform candidates (vote bins) evaluated per pair (>= 1)
  double bin_degrees = 10.0;          // rotation bin width of the candidate votes (> 0)
  double bin_px = 4.0;                // translation bin width of the candidate votes, texels (> 0)
  double inlier_px = 3.0;             // matches within this of the best T refine it (> 0)
  int max_partners = 8;               // pruning: partners per patch by descriptor votes (>= 1)
  int votes_per_feature = 4;          // pruning: nearest descriptors each descriptor votes for (>= 1)
  void check() const;                 // throws InvalidArgument naming the field
};

// A patch ready for registration (features computed once).
struct PreparedPatch {
  cv::Mat image;                       // CV_32FC3 rectified texels
  cv::Mat mask;                        // CV_8UC1 valid texels
  cv::Mat edges;                       // G: CV_32FC1 blurred Canny edges (0 outside the mask)
  std::vector<cv::KeyPoint> keypoints; // SIFT keypoints inside the mask
  cv::Mat descriptors;                 // CV_32F, one row per keypoint
  int area = 0;                        // mask pixels
};
PreparedPatch preparePatch(const cv::Mat& image, const cv::Mat& mask, const RegistrationOptions& options = {});

struct Registration {
  int a = -1, b = -1;                  // b registered onto a (indices into registerPatches' input)
  cv::Matx23d transform = cv::Matx23d(1, 0, 0, 0, 1, 0); // b's texel coordinates -> a's (rigid)
  double angle_degrees = 0;            // rotation of the transform, (-180, 180]
  double energy = 0;                   // E_r of the transform (+inf: no candidate overlapped)
  double overlap = 0;                  // A: overlap / smaller patch
  double shading_ratio = 0;            // k over the whole overlap: a ≈ k T(b)
  double agreeing = 0;                 // fraction of agreeing 6x6 cells
  int trials = 0;                      // candidates evaluated
  bool success = false;
};

// Registers b onto a (the rules above). Patches without features give energy +inf, no success.
Registration registerPair(const PreparedPatch& a, const PreparedPatch& b, const RegistrationOptions& options = {});

// Warps b's image and mask into a's frame by `transform` (bilinear / nearest).
void warpInto(const PreparedPatch& a, const PreparedPatch& b, const cv::Matx23d& transform, cv::Mat& image,
              cv::Mat& mask);

struct RegistrationGraph {
  std::vector<Registration> pairs;  // every registered pair (a < b), successful or not
  int candidate_pairs = 0;          // n (n - 1) / 2
  int tried_pairs = 0;              // pairs left after the vote pruning
  int successes = 0;
};

// Registers the pruned pairs of `patches` (b onto a, a < b).
RegistrationGraph registerPatches(const std::vector<PreparedPatch>& patches, const RegistrationOptions& options = {});

}  // namespace retex::transfer
