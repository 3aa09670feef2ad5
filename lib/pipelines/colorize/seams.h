#pragma once
// Seam levelling between views in the atlas (the paper leaves seams as future work): an
// additive colour correction g per channel, harmonic inside each view's texels, that meets the
// average of both sides at every seam (a texel with a 4-neighbour from another view gets
// g = (mean colour of those neighbours - its colour) / 2, Dirichlet), Neumann at chart
// borders; solved on lib/solve's multigrid (solvePoisson, Laplace with the seam texels fixed).
// Only texels of one chart meet (the margin separates charts), so seams along chart borders
// are not levelled.
#include <opencv2/core.hpp>

#include "cl/context.h"

namespace retex::colorize {

struct SeamOptions {
  bool enabled = true;      // level the seams (false: leave the atlas as projected)
  int max_cycles = 30;      // multigrid cycles per channel (1..1000)
  void check() const;       // throws InvalidArgument naming the field
};

struct SeamReport {
  int seam_texels = 0;          // texels on a view boundary
  double mean_jump_before = 0;  // mean |colour difference| across view boundaries (RGB, L1 / 3)
  double mean_jump_after = 0;   // the same after levelling
};

// `texture` CV_32FC3 (levelled in place), `texel_view` CV_32SC1 (-1 = no view; such texels are
// not changed).
SeamReport levelSeams(cl::Context& ctx, cv::Mat& texture, const cv::Mat& texel_view, const SeamOptions& options);

}  // namespace retex::colorize
