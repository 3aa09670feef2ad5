#pragma once
// PatchMatch nearest-neighbour fields (Barnes et al. 2009), in a parallel form that
// an OpenCL device runs pass by pass: random initialization, then per iteration
// jump-flood propagation passes (each pixel tries the matches of its 4 neighbours at
// distance k, shifted back by k, for k = max_jump, max_jump/2, ..., 1: 5 passes by
// default), each pass also doing a random search with halving radius around the
// pixel's current best: the first `wide_search_passes` passes of an iteration sample
// radius = source size, /2, ..., 1, then local_radius, /2, ..., 1; the later passes
// (short jumps, where neighbours mostly refine) only the local radii.
// Every pass reads the previous pass's field and writes a new one (Jacobi style),
// so the result does not depend on the order work-items run in. Candidates that cannot
// win are not tested (exact: the field is the one the full test would give): a repeat of
// an earlier proposal of the pass, a neighbour's proposal already tested in the last pass
// with the same jump (the neighbour has not changed since), a centre near the best that
// already lost against it (PatchMatchPass::repeat_of, kernels/synth/patchmatch.cl).
//
// Patch distance: SSD over a patch_size² patch of per-pixel features
//   [colour in CIELab (or the channels as given) ..., sqrt(guide_weight) * guide ...],
// i.e. SSD_colour + guide_weight * SSD_guide, each feature rounded to half precision
// (round to nearest even; relative 2^-11) before the SSD, on the device and in the twin. Source patches lie fully inside the
// source; target patches sample the target with clamped (replicated) coordinates, so
// every target pixel, also near the border and in a 1x1 target, gets a match.
//
//   Rng rng(seed);
//   Nnf nnf = patchmatch(source, target, PatchMatchOptions{}, rng);      // on source's device
//   NnfMat host = nnf.download();   // host.match(y, x) = source patch centre of target (x, y)
//
// retex::ref::patchmatch is the C++ twin (same passes, same hash-based random numbers:
// on the same features it gives the same field); retex::ref::exactNnf the brute force.
#include <cstdint>
#include <vector>

#include "cl/device_image.h"
#include "core/rng.h"

namespace retex {

struct PatchMatchOptions {
  int patch_size = 7;           // side of the square patch in pixels, odd, 3..15
  int iterations = 5;           // rounds of propagation + random search, >= 0
  float guide_weight = 1000.0f; // weight of the squared guide difference against the squared Lab difference, >= 0
  bool convert_to_lab = true;   // convert RGB (3/4 channels, sRGB [0,1]) to CIELab first; false: use the channels as given
  int max_jump = 16;            // propagation distances of an iteration: max_jump, max_jump/2, ..., 1 (power of two)
  int search_radius = 0;        // random search of every pass: radius, radius/2, ..., 1; 0 = max(source width, height)
  int local_radius = 4;         // then local refinement samples at local_radius, local_radius/2, ..., 1 (0 = none)
  int wide_search_passes = 2;   // passes per iteration (the first ones) that also do the wide random search; the others
                                // only propagate and refine locally; 0 = every pass (>= 0)
  void check() const;           // throws InvalidArgument naming the field
};

// The field on the host.
struct NnfMat {
  cv::Mat match;     // CV_32SC2: (x, y) centre of the matched source patch (absolute coordinates;
                     // the offset is match - (x, y)); (-1, -1) outside the target mask
  cv::Mat distance;  // CV_32FC1: patch SSD of the match; 0 outside the target mask
  // Mean distance over pixels inside the target mask (0 if there are none).
  double meanDistance() const;
  // Fraction of masked-in pixels whose match equals `other`'s (same size required).
  double sameMatchFraction(const NnfMat& other) const;
};

// The field on the device: match as int2 (x, y) per target pixel (row-major, same
// meaning as NnfMat::match), distance as a 1-channel image.
struct Nnf {
  cl::Buffer match;
  cl::DeviceImage distance;
  int width = 0, height = 0;
  NnfMat download() const;
  static Nnf upload(cl::Context& ctx, const NnfMat& nnf);
};

// Optional inputs (an empty image means "not given").
struct PatchMatchInputs {
  cl::DeviceImage source_guide;  // 1-4 channels, source size; needs target_guide with the same channels
  cl::DeviceImage target_guide;  // 1-4 channels, target size
  cl::DeviceImage source_mask;   // 1 channel, source size: > 0.5 = pixel usable; a patch is usable if all its pixels are
  cl::DeviceImage target_mask;   // 1 channel, target size: > 0.5 = pixel gets a match
};

// PatchMatch from every target pixel to a source patch. `initial` (target size), when
// given, replaces the random initialization where its matches are usable (clamped
// into the source's centre range). Draws one 32-bit seed from `rng`.
// Throws InvalidInput for a source smaller than the patch, mismatched guides or
// masks, or a source mask that leaves no usable patch.
Nnf patchmatch(const cl::DeviceImage& source, const cl::DeviceImage& target, const PatchMatchOptions& options,
               Rng& rng, const PatchMatchInputs& inputs = {}, const Nnf* initial = nullptr);

// The source side of PatchMatch prepared once for several calls that share it (the same
// source, source guide, source mask, patch_size, convert_to_lab and guide_weight; e.g. a
// completion's EM iterations at one level): its features (Lab conversion, packing) and usable
// centres. patchmatch(prepared, target, ...) then packs only the target and gives the same
// field as patchmatch(source, target, ...) with the same inputs. Throws like patchmatch.
struct PatchMatchSource {
  cl::DeviceImage image, source_guide, source_mask;  // as given
  cl::Buffer features, usable, list;                 // packed features, usable-centre bytes and list
  int n_valid = 0;                                   // usable centres
  int patch_size = 0;                                // the options it was prepared with
  bool convert_to_lab = true;
  float guide_weight = 0.0f;
};
PatchMatchSource preparePatchMatchSource(const cl::DeviceImage& source, const PatchMatchOptions& options,
                                         const PatchMatchInputs& inputs = {});
// inputs.source_guide / source_mask are ignored (the prepared ones are used); options must
// have the prepared patch_size, convert_to_lab and guide_weight (InvalidArgument "options").
Nnf patchmatch(const PatchMatchSource& source, const cl::DeviceImage& target, const PatchMatchOptions& options,
               Rng& rng, const PatchMatchInputs& inputs = {}, const Nnf* initial = nullptr);

// Exact nearest neighbours by brute force on the device (options.iterations and the
// search fields are unused): every usable source patch in row-major order, the first
// strict minimum wins. Cost: target pixels x source centres x patch².
Nnf exactNnf(const cl::DeviceImage& source, const cl::DeviceImage& target, const PatchMatchOptions& options,
             const PatchMatchInputs& inputs = {});

// --- shared by the wrapper and the twin ---

// One pass of the schedule: propagation distance (0 = none); random search: n_random
// samples from `radius` halving after each, then n_local from `local_radius` halving.
// repeat_of: index of the latest earlier pass with the same jump (-1: none); the pass
// skips proposals from neighbours whose match has not changed since that pass read it
// (they were tested then and cannot win now; exact).
struct PatchMatchPass {
  int jump = 0, radius = 0, n_random = 0, local_radius = 0, n_local = 0, repeat_of = -1;
};
// All passes of all iterations, in order.
std::vector<PatchMatchPass> patchMatchSchedule(const PatchMatchOptions& options, cv::Size source);
// Usable source patch centres (CV_8UC1, 1 = usable): inside the centre range and, with
// a mask (CV_32FC1, may be empty), every pixel of the patch > 0.5.
cv::Mat usableCentres(const cv::Mat& source_mask, cv::Size source, int patch_size);
// Row-major indices (y * width + x) of the usable centres.
std::vector<int> usableCentreList(const cv::Mat& usable);

namespace ref {

struct PatchMatchInputs {
  cv::Mat source_guide;  // CV_32FC(1-4), source size (empty = none)
  cv::Mat target_guide;  // CV_32FC(1-4), target size
  cv::Mat source_mask;   // CV_32FC1, source size
  cv::Mat target_mask;   // CV_32FC1, target size
};

// Per-pixel features (CV_32FC4 or CV_32FC8), as the kernels see them.
cv::Mat patchFeatures(const cv::Mat& image, const cv::Mat& guide, const PatchMatchOptions& options, int nf4);

// For tests that show the two skips are exact (the field is the same without them):
// schedule: the passes to run instead of patchMatchSchedule(options, source size), e.g.
// with every repeat_of = -1; skip_tested = false: centres near the best are tested again
// even when they already lost against the same best (the kernels always skip them).
NnfMat patchmatch(const cv::Mat& source, const cv::Mat& target, const PatchMatchOptions& options, Rng& rng,
                  const PatchMatchInputs& inputs = {}, const NnfMat* initial = nullptr,
                  const std::vector<PatchMatchPass>* schedule = nullptr, bool skip_tested = true);
NnfMat exactNnf(const cv::Mat& source, const cv::Mat& target, const PatchMatchOptions& options,
                const PatchMatchInputs& inputs = {});

}  // namespace ref

}  // namespace retex
