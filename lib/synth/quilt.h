#pragma once
// Image quilting (Efros & Freeman 2001): square blocks placed in raster order on a grid
// with step block_size - overlap. For each block after the first the overlap error
// (SSD over the already-written overlap: the left strip, the top strip, or both = the
// L shape, counted once) is computed for EVERY exemplar position by the kernel
// (kernels/synth/quilt.cl, one work item per candidate position); the host takes the best
// error e* and picks uniformly (retex::Rng) among the row-major list of candidates with
//   error <= (1 + tolerance) * max(e*, error_floor² * 3 * overlap pixels).
// Two refinements of the draw (both keep the paper's candidate set as the pool):
//  - prefer_unused: among the candidates, only those whose exemplar block has been copied
//    least so far (the sum of per-pixel use counts over the block, within usage_slack ×
//    block² of the least) are drawn from, so the output reuses the whole exemplar instead
//    of the same well-matching regions (its completeness, the reverse half of the
//    bidirectional distance, improves most; measured in docs/architecture.md);
//  - max_offset_share: a position whose exemplar offset (source − output, modulo the
//    exemplar size) would then hold more than this share of the output pixels is left out
//    (if that leaves no candidate, the best remaining position is taken), so periodic
//    exemplars, whose good matches repeat at one offset, cannot turn into a tiling.
// The block is then pasted behind a minimum-error boundary cut found by dynamic
// programming: a top-to-bottom path through the left overlap's per-pixel error, a
// left-to-right path through the top overlap's; in the L case a pixel takes the new block
// only where it lies on the new side of both cuts (the two cuts combined).
//
// Colour: the SSD is over RGB in [0,1] (the exemplar's channels as floats), not Lab:
// quilting only ranks candidates against each other, and RGB avoids a conversion of the
// exemplar and of every overlap.
//
// error_floor: with tolerance relative to e* alone, an overlap that continues the
// exemplar exactly (e* = 0) admits only the exact continuation, so rows of blocks copy
// whole exemplar strips (verbatim tiling). The floor (RMS per value) lets any candidate
// whose overlap matches that well compete; 0 gives the paper's rule.
//
// The output canvas covers whole blocks and is cropped to `size`; it lives on the host
// (4096² × 3 floats = 192 MiB), the exemplar on the device.
//
// retex::ref::quilt is the twin: the same driver with the SSD search in plain C++ (same
// summation order, -ffp-contract=off), so on the same seed both give the same quilt.
#include <cstdint>
#include <functional>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"

namespace retex {

struct QuiltOptions {
  int block_size = 0;          // block side in pixels, >= 2; 0 = auto: min(64, max(8, exemplar min side / 2)), at most the min side
  int overlap = 0;             // overlap of neighbouring blocks in pixels, 1..block_size-1; 0 = auto: max(1, block / 6)
  float tolerance = 0.1f;      // candidates with error <= (1 + tolerance) * best are drawn uniformly, >= 0
  float error_floor = 0.02f;   // RMS error per value (RGB in [0,1]) always accepted as a candidate, >= 0 (0 = paper's rule)
  bool prefer_unused = true;   // draw only among the candidates whose exemplar block was copied least so far
  float usage_slack = 0.1f;    // ... within this many uses per block pixel of the least used candidate, >= 0
  float max_offset_share = 0.2f;  // largest share of output pixels at one exemplar offset (mod its size), in (0, 1]
  std::uint64_t seed = 1;      // seed of the first-block and candidate draws
  void check() const;          // throws InvalidArgument naming the field
};

// The block size and overlap actually used for an exemplar (auto values resolved).
// Throws InvalidInput when the block does not fit in the exemplar.
struct QuiltGeometry {
  int block = 0, overlap = 0;
  int step() const { return block - overlap; }
};
QuiltGeometry quiltGeometry(cv::Size exemplar, const QuiltOptions& options);

struct QuiltBlock {
  int x = 0, y = 0;    // top-left corner in the output canvas
  int ex = 0, ey = 0;  // top-left corner of the chosen exemplar block
};

struct QuiltResult {
  cv::Mat image;                   // CV_32FC3, the requested size, RGB in [0,1]
  cv::Mat source;                  // CV_32SC2, same size: exemplar (x, y) each output pixel was copied from
  std::vector<QuiltBlock> blocks;  // in placement order
  QuiltGeometry geometry;
  // Share of output pixels at the single most common offset (source - position) modulo
  // the exemplar size: 1 for a plain tiling.
  double tilingShare(cv::Size exemplar) const;
};

// Quilt an output of `size` (each side 1..16384) from `exemplar` (RGB or RGBA; float [0,1]
// or 8/16-bit) on ctx's device. Throws InvalidInput for an empty or too small exemplar,
// a bad size, or a block that does not fit.
QuiltResult quilt(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options = {});

// Overlap SSD map on the device: for each exemplar position (x, y) in
// [0, ew - block] × [0, eh - block], the SSD between exemplar block (x, y) and `target`
// (CV_32FC3, block × block: the output under the new block) over the left strip
// (overlap_left columns) and the top strip (overlap_top rows), corner counted once.
// Returns CV_32FC1 of (eh - block + 1) rows × (ew - block + 1) columns.
cv::Mat quiltErrorMap(cl::Context& ctx, const cv::Mat& exemplar, const cv::Mat& target, int overlap_left,
                      int overlap_top);

// Minimum-error path through `error` (CV_32FC1, rows × cols) from the first row to the
// last, moving at most one column per row: returns the column for each row. Ties go to
// the leftmost column.
std::vector<int> minimumErrorCut(const cv::Mat& error);
// The path's cost (sum of error along it).
double cutCost(const cv::Mat& error, const std::vector<int>& path);

namespace ref {
cv::Mat quiltErrorMap(const cv::Mat& exemplar, const cv::Mat& target, int overlap_left, int overlap_top);
QuiltResult quilt(const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options = {});
}  // namespace ref

namespace detail {
// Error-map provider for the shared driver: (target block, overlap_left, overlap_top) -> map.
using QuiltErrorFn = std::function<cv::Mat(const cv::Mat&, int, int)>;
// The quilting driver shared by the wrapper and the twin; `exemplar` is CV_32FC3.
QuiltResult quiltWith(const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options, const QuiltErrorFn& error);
// Exemplar as contiguous CV_32FC3 (drops alpha); InvalidInput for other channel counts.
cv::Mat quiltExemplar(const cv::Mat& exemplar);
// The quiltErrorMap inputs check shared by wrapper and twin: `target` a square CV_32FC3
// block that fits in `ex`, overlaps in [0, block]; InvalidInput otherwise.
void checkQuiltTarget(const cv::Mat& ex, const cv::Mat& target, int overlap_left, int overlap_top);
}  // namespace detail

}  // namespace retex
