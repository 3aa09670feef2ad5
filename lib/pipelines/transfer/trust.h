#pragma once
// Stage 6, first half, of the photo -> shape transfer (Wang et al. 2016, §4.4): trustable
// regions of a material group's largest patch.
//
// Every other patch of the group is registered onto the largest one (registerPair); each
// successful registration is a vote on the reference's window x window (20x20) cells that
// its warped patch covers completely: with k the pair's shading ratio (the median over the
// covered cells of each cell's least-squares ratio <a, b> / <b, b>, so a highlight does not
// bias it), the cell's difference is  Σ|a - k b| / Σ|a|  (L1 over RGB; both sides blurred by
// compare_blur first: rectification and registration resample the patches, which alone
// differs by several percent on a high-contrast weave) and the
// vote says "agrees" when it is below `tolerance` (10%). A cell is trusted when the median
// difference of its votes is below tolerance; a cell no registered patch covers is trusted
// when uncovered_trusted (the reference is then its own evidence), and cells outside the
// reference's mask are never trusted. Untrusted cells are what the completion engine fills
// (highlights, occluders and distortions show as cells the other patches contradict).
#include <vector>

#include <opencv2/core.hpp>

#include "pipelines/transfer/register.h"

namespace retex::transfer {

struct TrustOptions {
  int window = 20;                  // cell side, texels (>= 2)
  double tolerance = 0.10;          // a vote agrees when the cell's relative L1 difference is below this (> 0)
  double compare_blur = 1.0;        // Gaussian sigma (texels) applied to both sides before comparing, [0, 20] (0 = none)
  bool uncovered_trusted = true;    // cells that no registered patch covers keep the reference's texels
  RegistrationOptions registration; // how the other patches are registered onto the reference
  void check() const;               // throws InvalidArgument naming the field
};

struct TrustResult {
  int reference = -1;                 // index of the reference (largest) patch
  cv::Mat trusted;                    // CV_8UC1 on the reference's texels: 255 trusted, 0 not (to be filled)
  cv::Mat difference;                 // CV_32FC1 per cell (rows x cols of cells): median difference, NaN uncovered
  std::vector<Registration> registrations;  // every other patch onto the reference (a = reference)
  int cells = 0, trusted_cells = 0, uncovered_cells = 0;
};

// `patches` are the group's prepared patches; the reference is the one with the largest
// mask area (first on ties) unless photo_pixels says otherwise. InvalidInput when the list
// is empty.
// `photo_pixels` (optional, one per patch): the photo pixels each patch was sampled from;
// when given, the reference is the patch with the most of them (the most photo evidence;
// a foreshortened patch, e.g. a seat seen at a grazing angle, has a large rectified area
// of upsampled, blurred texels), ties broken by the rectified area.
TrustResult trustableRegions(const std::vector<PreparedPatch>& patches, const TrustOptions& options = {},
                             const std::vector<double>& photo_pixels = {});

}  // namespace retex::transfer
