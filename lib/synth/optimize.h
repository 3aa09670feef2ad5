#pragma once
// Texture optimization (Kwatra et al. 2005), multi-scale, with PatchMatch as the
// E-step and weighted voting (lib/synth/vote.h) as the M-step.
//
// Coarse to fine over a Gaussian pyramid of the exemplar (and the output size halved
// alongside): at the coarsest level the field starts random; at every finer level it
// starts as the coarse field upsampled (2 m + parity, see upsampleNnf) and is voted
// into a first image. Each EM iteration then runs PatchMatch from the current image
// to the exemplar level (started from the previous field: PatchMatch's `initial`) and
// votes the new field into the next image.
//
// Unguided synthesis by default (quilt_init_iterations >= 0) starts instead at full size
// from an image quilt (lib/synth/quilt.h, default options, same seed): its source map,
// clamped into the patch-centre range, is the first field and the quilt the first image;
// then quilt_init_iterations EM iterations (PatchMatch with jumps 4..1, then the vote).
// Measured with the anchor protocol (bench synth_anchor_optimize): mean BDS 1.09 against
// 2.11 for the coarse-to-fine start from a block collage, at a fifth of the time.
//
// Guided synthesis: source and target each carry a guide (1-4 channels, exemplar and
// output size: a label map, region masks, any float field). Both guides are scaled
// together, per channel, to [0, 1] (a label map with labels 0..K-1 becomes k/(K-1)), and
// downsampled (area) to every level; PatchMatch adds guide_weight × the squared guide
// difference to the Lab patch SSD, so target region k takes its patches from source
// region k (guideFidelity measures that). By default (quilt_init_iterations >= 0) guided
// synthesis also starts at full size, from a guided quilt (lib/synth/quilt.h: a guide
// term in every candidate's error, weight quilt_guide_weight × guide_weight / default,
// blocks of half the unguided quilt's size, min 8) with the guides scaled as above; then
// quilt_init_iterations EM iterations with the guides at full size. Measured (bench
// `guided`, 384² from [A | B] 384×192, 6 pairs × 2 seeds): mean region BDS 1.51 against
// 1.90 with 64-px blocks, 1.64 for the quilt alone, 1.49 with 2 EM iterations (+40% time);
// the coarse-to-fine start gave 1.87–2.74 on the first three pairs at about twice the time.
//
//   OptimizeResult r = synthesizeTexture(ctx, exemplar, {512, 512}, OptimizeOptions{}, seed);
//   OptimizeResult g = synthesizeTexture(ctx, exemplar, size, {}, seed, source_labels, target_labels);
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "cl/context.h"
#include "synth/patchmatch.h"
#include "synth/vote.h"

namespace retex {

// The weight used when OptimizeOptions::guide_weight < 0 (see docs/architecture.md for
// the fidelity it reaches).
constexpr float kDefaultGuideWeight = 3000.0f;

struct OptimizeOptions {
  int patch_size = 7;        // patch side, odd
  int levels = 0;            // pyramid levels; 0 = automatic from the exemplar size
  int em_iterations = 0;     // EM iterations per level; 0 = automatic schedule
  int pm_iterations = 0;     // PatchMatch iterations per EM step; 0 = automatic
  float guide_weight = -1;   // weight of guides; < 0 = default that reaches region fidelity >= 0.95
  int quilt_init_iterations = 1;  // start from an image quilt at full size (guided: a guided quilt) and run this many
                                  // EM iterations on it (0 = the quilt itself); < 0 = the coarse-to-fine start
  float quilt_guide_weight = 10.0f;  // guided quilt: weight of the squared (normalized) guide difference per block
                                     // pixel at the default guide_weight (it scales with guide_weight), >= 0
  // Called as the work goes on with the units done and their total; empty = not called.
  // Quilt start: one unit per quilt block, each EM iteration on it as much as the whole
  // quilt. Coarse-to-fine: a level's start and each EM iteration weighted by its pixels.
  std::function<void(std::size_t done, std::size_t total)> on_progress;
  void check() const;
};

struct OptimizeResult {
  cv::Mat image;                 // CV_32FC3 RGB
  NnfMat nnf;                    // final field (source patch centre per output pixel)
  std::vector<cv::Mat> scales;   // result per level, coarse to fine (for --keep-intermediates)
};

// Synthesizes an image of `size` (1x1 .. 16384x16384) from `exemplar` (RGB(A) or gray,
// float [0,1] or 8/16-bit; at least patch_size on each side). Guides: both or neither.
// Throws InvalidInput naming "exemplar", "size", "source_guide" or "target_guide".
OptimizeResult synthesizeTexture(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const OptimizeOptions& options,
                                 std::uint64_t seed, const cv::Mat& source_guide = {}, const cv::Mat& target_guide = {});

namespace ref {
// The C++ twin: the same driver on the host twins (ref::quilt, ref::patchmatch, ref::vote,
// ref::pyrDown / pyrUp), the same random numbers; the benchmarks' baseline.
OptimizeResult synthesizeTexture(const cv::Mat& exemplar, cv::Size size, const OptimizeOptions& options,
                                 std::uint64_t seed, const cv::Mat& source_guide = {}, const cv::Mat& target_guide = {});
}  // namespace ref

// --- shared with inpaint and the tests ---

// Levels the automatic schedule uses for an exemplar of `exemplar` size: halve while the
// next level's shorter side stays >= max(24, 3 * patch_size).
int autoLevels(cv::Size exemplar, int patch_size);
// The field of a target of `fine_target` size from a field of half the size: pixel (x, y)
// takes coarse pixel (x/2, y/2)'s match m as 2 m + (x mod 2, y mod 2), clamped into the
// centre range of a source of `fine_source` size; unmatched (-1) stays unmatched.
// Distances are 0 (recomputed by PatchMatch's initialization).
NnfMat upsampleNnf(const NnfMat& coarse, cv::Size fine_target, cv::Size fine_source, int patch_size);
// Fraction of target pixels whose match's source label equals the target label
// (labels: CV_8UC1 / CV_32SC1 / CV_32FC1 rounded; the field's match in source coordinates).
double guideFidelity(const NnfMat& nnf, const cv::Mat& source_labels, const cv::Mat& target_labels);
// An RGB(A)/gray image (any depth) as CV_32FC3 RGB; InvalidInput(subject) if empty.
cv::Mat toRgb32(const cv::Mat& image, const char* subject);

}  // namespace retex
