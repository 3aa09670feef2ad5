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
// the upsampled coarse result).
// Voting (Wexler et al. 2007 §3.2): each overlapping patch votes with
//   w = exp(-dist / 2 sigma²) * gamma^-depth
// dist its patch SSD, sigma² a percentile of the field's distances (weight_percentile;
// a lower one, fine_weight_percentile, at the finest level: closer to the best patch's
// value, less averaging blur), depth the distance of its centre into the hole (patches
// near the known boundary dominate; structure grows inward). Weights:
// kernels/synth/inpaint.cl (twin ref::completionWeights), sums: vote.cl's em_vote.
// Levels (automatic): down to a coarsest shorter side >= 24 while known patches are left,
// and no level whose hole is thinner than min_coarse_depth px (a hole a few pixels wide
// at the coarsest level starts the pyramid from a blurrier guess).
// Finest level, last step (self-completion): a shift-map style relabelling of the field
// (Pritch et al. 2009, labels = the field's dominant offsets as in He & Sun 2012):
// alpha-expansion graph cuts (Boykov-Kolmogorov max-flow, synth/maxflow.h; each move only over the
// pixels that can change, later cycles only near the last changes) choose per hole pixel one offset
// among its own and the `relabel_labels` most frequent ones, trading closeness to the EM
// result against Kwatra-style seam costs between differing neighbour offsets and against
// known neighbours (relabel_lambda); each hole pixel then copies its label, so the fill is
// made of coherent pieces of known texture. Without relabel (or with a source_image):
// optional final_copy (each hole pixel copies its own match's centre). Then the Poisson
// seam blend, whose offset fades with the depth into the hole (blend_falloff) so the
// interior stays an exact copy of known texture.
// The result's known pixels are copied from the input: exactly as they were.
// Continuing a pattern (issue 20, options off by default, see bench/README.md): a source
// mask (InpaintGuides::source_mask), the hole's own region (source_region, holeRegionMask),
// a coarse start at the surroundings' lattice shifts (periodic_start, synth/period.h) that
// the finest relabelling also gets as labels, and annealed vote weights (anneal).
//
//   cv::Mat mask = (hole_u8 > 0);                   // CV_8UC1, nonzero = fill
//   InpaintResult r = inpaint(ctx, image, mask, InpaintOptions{}, seed);
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "cl/buffer.h"
#include "cl/context.h"
#include "synth/patchmatch.h"

namespace retex {

struct InpaintOptions {
  int patch_size = 7;       // patch side, odd, 3..15
  int levels = 0;           // pyramid levels; 0 = automatic (coarsest shorter side >= 24 and known patches left)
  int em_iterations = 0;    // EM iterations per level; 0 = automatic schedule (coarsest 8, others 5)
  int pm_iterations = 0;    // PatchMatch iterations per EM step; 0 = automatic
  float weight_percentile = 0.75f;       // vote weight exp(-d / 2 sigma²): sigma² = this quantile of the patch distances, (0, 1]
  float fine_weight_percentile = 0.1f;   // the same at the finest level (sharper), (0, 1]
  float confidence_gamma = 1.1f;         // Wexler's confidence gamma^-depth of a patch centred depth px into the hole, [1, 10] (1 = off)
  float min_coarse_depth = 6.0f;  // automatic levels: none whose hole is thinner (largest distance into it, px) than this; 0 = off
  bool relabel = true;      // finest level, self-completion: shift-map style relabelling of the field (alpha-expansion), then copy
  int relabel_labels = 32;  // labels of the relabelling: the field's most frequent offsets, >= 1
  int relabel_cycles = 2;   // alpha-expansion cycles over the labels (stops early when none improves), >= 1; a third
                            // changed the 16 bench cases by < 0.001 in every figure (bench/README.md)
  int relabel_band = 16;    // cycles after the first: a label's expansion only over hole pixels within this many px of those
                            // whose offset changed since its previous expansion (none: skipped); 0 = the whole hole, >= 0
  float relabel_lambda = 100.0f;  // weight of the seam costs against the stay-near-the-EM-result term, >= 0
  bool final_copy = true;   // without relabel: copy each hole pixel's own match after the last vote (sharper, less coherent)
  bool blend = true;        // Poisson (membrane) seam blending of the colour offset at the hole boundary, inside the hole
  float blend_falloff = 3.0f;  // the blended offset fades as exp(-depth² / 2 falloff²) into the hole, px; 0 = no fading
  float guide_weight = 3000.0f;  // with InpaintGuides: PatchMatch's weight of the squared guide difference (synthesizeTexture's default), >= 0
  bool source_region = false;  // self-completion: copy only from the hole's own region (holeRegionMask), when it leaves enough patches
  int region_clusters = 6;     // source_region: k-means clusters of the local colour/texture statistics, 2..16
  bool periodic_start = false; // coarsest level: when the hole's surroundings repeat (detectPeriod), start from copies shifted by
                               // lattice vectors (period and phase), chosen by the relabelling; the finest relabelling gets them too
  bool anneal = false;      // Wexler 2007's annealing: the vote quantile falls from weight_percentile to fine_weight_percentile
                            // step by step over the whole schedule (instead of jumping at the finest level)
  // Called after every step (a level's start, each EM iteration, the relabelling) with the
  // work done and the total, in units that weigh each step by its level's pixels (the
  // relabelling as three finest-level iterations); empty = not called. The CLI draws its
  // progress line from it.
  std::function<void(std::size_t done, std::size_t total)> on_progress;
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

// Guided completion (issue 23: the colorization's extra views): PatchMatch adds
// options.guide_weight x the squared guide difference to the patch SSD at every level, so a
// hole pixel of guide value g takes patches whose source pixels have guide values near g.
// `target`: CV_32FC(1-4), image size, values as given (scale them to about [0, 1], e.g. a
// label map k / (K - 1)); `source`: the same channels at source_image's size (required with a
// source_image; ignored without one, where the image's own guide is the source's). Each
// level's guides are the area-downsampled guides. Both empty = the unguided completion.
// `source_mask` (CV_8UC1; the image's size in self-completion, source_image's otherwise):
// nonzero = may be copied; a patch is a source only when all its pixels may be (and, in
// self-completion, are known). Empty = every known pixel (every source pixel).
struct InpaintGuides {
  cv::Mat target;  // guide of the image (and of its known part, the source in self-completion)
  cv::Mat source;  // guide of source_image (only with a source_image)
  cv::Mat source_mask;  // which pixels may be copied (see above); empty = all
};
InpaintResult inpaint(cl::Context& ctx, const cv::Mat& image, const cv::Mat& mask, const InpaintOptions& options,
                      std::uint64_t seed, const cv::Mat& source_image, const InpaintGuides& guides);

namespace ref {
// The whole-pipeline twin: the same driver (levels, random numbers, EM schedule, relabelling,
// blend) on the host twins of every kernel (ref::patchmatch, ref::vote, ref::voteWeighted,
// ref::completionWeights, ref pyramids); the benchmarks' baseline. One thread, slow.
InpaintResult inpaint(const cv::Mat& image, const cv::Mat& mask, const InpaintOptions& options, std::uint64_t seed,
                      const cv::Mat& source_image = {});
InpaintResult inpaint(const cv::Mat& image, const cv::Mat& mask, const InpaintOptions& options, std::uint64_t seed,
                      const cv::Mat& source_image, const InpaintGuides& guides);
// Twin of the completion weights kernel (kernels/synth/inpaint.cl): per target pixel
// exp(max(-dist / (2 sigma2) - depth * ln gamma, -80)), 0 where unmatched. `depth`
// CV_32FC1 of the field's size (distance into the hole, 0 on known pixels).
cv::Mat completionWeights(const NnfMat& nnf, const cv::Mat& depth, float sigma2, float gamma);
}  // namespace ref

// The hole's own region (InpaintOptions::source_region): the known pixels that belong to
// the texture regions around the hole. On a copy at most 256 px on the longer side, each
// known pixel gets the local mean Lab colour and the local standard deviation of L
// (normalized Gaussian windows over known pixels only, sigma 3 px); k-means (k-means++,
// `clusters`, cv::RNG seeded by `seed`) clusters them; the clusters that hold at least 10%
// of the ring of known pixels around the hole (as wide as the hole's largest depth, at
// least 4 px) are the hole's; their pixels in connected components that touch the ring
// form the region. Returns CV_8UC1 at the image's size, 255 = region (known pixels only).
// `image` RGB(A) float/8/16-bit, `hole` CV_8UC1 nonzero = hole.
cv::Mat holeRegionMask(const cv::Mat& image, const cv::Mat& hole, int clusters, std::uint64_t seed);

// Device version of ref::completionWeights: one float per target pixel, for voteWeighted.
cl::Buffer completionWeights(const Nnf& nnf, const cl::DeviceImage& depth, float sigma2, float gamma);

// sigma² for a field: the `quantile` (0, 1] of the distances of the matched pixels
// (at least 1e-3; 1 when none is matched).
float distanceQuantile(const NnfMat& nnf, float quantile);

// Quality figures of a completion against the original (tests and bench):
struct InpaintQuality {
  double psnr = 0;           // PSNR inside the hole (RGB in [0,1], peak 1)
  double coherence = 0;      // mean RMS Lab distance (7x7, 147 values) of hole-centred patches to the nearest patch fully in the known region
  double coherence_seam = 0;      // the same over the hole-centred patches that contain known pixels (straddling the boundary)
  double coherence_interior = 0;  // the same over those fully inside the hole
  double sharpness = 0;      // mean gradient magnitude inside the hole / outside
  bool known_unchanged = false;  // every known pixel bit-identical
};
InpaintQuality inpaintQuality(cl::Context& ctx, const cv::Mat& result, const cv::Mat& original, const cv::Mat& mask);

}  // namespace retex
