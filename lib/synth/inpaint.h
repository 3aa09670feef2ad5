#pragma once
// Hole filling / completion (Wexler et al. 2007, in the spirit of Image Melding,
// Darabi et al. 2012): multi-scale PatchMatch + voting restricted to the hole.
//
// Pyramid: the image and the hole are halved together; a coarse pixel belongs to the
// hole when any fine hole pixel is in its 5x5 reduction filter, so known coarse pixels
// are exact reductions of known fine pixels (hole pixels never see the original content).
// Source patches: those lying fully in the known region (PatchMatch's source mask) of
// the same level (or every patch of `source_image`'s level). Target: every pixel whose
// patch overlaps the hole (hole dilated by the patch radius) gets a match; voting
// writes hole pixels only, known pixels keep their values at every level.
// Coarsest level: hole initialized by OpenCV's Telea inpainting (a smooth guess only),
// then EM iterations; each finer level starts from the upsampled field (voted over
// the upsampled coarse result). Finest level, last step (final_copy): each hole pixel
// copies the source pixel of its own match instead of the mean of the votes (Wexler
// et al. use the mode at the finest scale for the same reason: the mean blurs).
// The result's known pixels are copied from the input: exactly as they were.
//
//   cv::Mat mask = (hole_u8 > 0);                   // CV_8UC1, nonzero = fill
//   InpaintResult r = inpaint(ctx, image, mask, InpaintOptions{}, seed);
#include <cstdint>
#include <vector>

#include "cl/context.h"
#include "synth/patchmatch.h"

namespace retex {

struct InpaintOptions {
  int patch_size = 7;       // patch side, odd, 3..15
  int levels = 0;           // pyramid levels; 0 = automatic (coarsest shorter side >= 24 and known patches left)
  int em_iterations = 0;    // EM iterations per level; 0 = automatic schedule
  int pm_iterations = 0;    // PatchMatch iterations per EM step; 0 = automatic
  bool final_copy = true;   // finest level: copy each hole pixel's own match (sharp) after the last vote
  bool blend = true;        // Poisson (membrane) seam blending of the colour offset at the hole boundary, inside the hole
  void check() const;       // throws InvalidArgument naming the field
};

struct InpaintResult {
  cv::Mat image;                // CV_32FC3 RGB, known pixels equal to the input's
  std::vector<cv::Mat> scales;  // the filled image per level, coarse to fine
  NnfMat nnf;                   // final field (image size; (-1, -1) away from the hole)
};

// Fills the pixels where `mask` (CV_8UC1, image size) is nonzero from the known part
// of `image` (RGB(A)/gray, float [0,1] or 8/16-bit), or from `source_image` if given.
// Throws InvalidInput: "image"/"mask"/"source_image" (empty, size mismatch, empty hole,
// no known patch left).
InpaintResult inpaint(cl::Context& ctx, const cv::Mat& image, const cv::Mat& mask, const InpaintOptions& options,
                      std::uint64_t seed, const cv::Mat& source_image = {});

// Quality figures of a completion against the original (tests and bench):
struct InpaintQuality {
  double psnr = 0;           // PSNR inside the hole (RGB in [0,1], peak 1)
  double coherence = 0;      // mean RMS Lab distance (7x7, 147 values) of hole-centred patches to the nearest patch fully in the known region
  double sharpness = 0;      // mean gradient magnitude inside the hole / outside
  bool known_unchanged = false;  // every known pixel bit-identical
};
InpaintQuality inpaintQuality(cl::Context& ctx, const cv::Mat& result, const cv::Mat& original, const cv::Mat& mask);

}  // namespace retex
