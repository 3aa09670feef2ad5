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
// Guided quilting (QuiltGuides: a source guide of the exemplar's size and a target guide
// of the output's, 1-4 float channels: label maps, region masks, any float field): each
// candidate's error also gets weight x the squared guide difference between the
// candidate's exemplar block and the output block, summed over a grid of cell x cell
// means (cell = max(1, block / 8): an 8 x 8 grid for the default cell) and scaled by
// cell², i.e. about the block's per-pixel guide SSD, so a block in target region k takes
// a block from source region k. The tolerance applies to the colour part only: the
// candidates are those with
//   error <= g* + (1 + tolerance) * max(o*, error_floor² * 3 * overlap pixels)
// where g* and o* are the guide and overlap parts of the best position (unguided: g* = 0,
// the rule above). The boundary cut adds weight x the per-pixel squared guide difference
// to the colour error, so the seam follows a guide edge inside the overlap.
//
// The output canvas covers whole blocks and is cropped to `size`; it lives on the host
// (4096² × 3 floats = 192 MiB), the exemplar on the device.
//
// retex::ref::quilt is the twin: the same driver with the SSD search in plain C++ (same
// summation order, -ffp-contract=off), so on the same seed both give the same quilt.
#include <cstddef>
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
  bool period_block = false;   // block_size 0: a regular exemplar (synth/period.h) gets a block of at least 1.25x its repeat
                               // extent, at most its shorter side; off by default: on the shared regular textures the size
                               // rule already keeps the grid and the larger block lost BDS (bench/README.md, issue 20 item 4)
  std::uint64_t seed = 1;      // seed of the first-block and candidate draws
  // Called after each block with the blocks placed and their total; empty = not called
  // (the CLI draws its progress line from it).
  std::function<void(std::size_t done, std::size_t total)> on_progress;
  void check() const;          // throws InvalidArgument naming the field
};

// The block size and overlap actually used for an exemplar (auto values resolved).
// Throws InvalidInput when the block does not fit in the exemplar.
struct QuiltGuides {
  cv::Mat source;          // exemplar size, 1-4 channels (any depth; 8/16-bit read as [0,1] floats)
  cv::Mat target;          // output size, the same channels
  float weight = 10.0f;    // weight of the squared guide difference per block pixel, >= 0
  int cell = 0;            // side of the cells whose means are compared; 0 = auto: max(1, block / 8)
  float skip = 0.25f;      // positions whose guide part exceeds the least one by skip x weight x block² (a quarter of
                           // the block mismatched by 1) are no candidates; their overlap SSD is skipped; < 0 = never
};

struct QuiltGeometry {
  int block = 0, overlap = 0;
  int step() const { return block - overlap; }
};
QuiltGeometry quiltGeometry(cv::Size exemplar, const QuiltOptions& options);
// `options` with the automatic block resolved for this exemplar's content: with block_size 0
// and period_block, when detectPeriod finds two lattice vectors (a 2-D repeating pattern),
// block_size = max(the size rule's block, ceil(1.25 x extent)), at most the exemplar's
// shorter side; otherwise `options` unchanged. Every quilt() entry point applies it.
QuiltOptions resolveQuiltBlock(const cv::Mat& exemplar, const QuiltOptions& options);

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
// Guided quilting (see above); InvalidInput names "source_guide" / "target_guide" for
// guides of the wrong size or channel count.
QuiltResult quilt(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options,
                  const QuiltGuides& guides);

// Overlap SSD map on the device: for each exemplar position (x, y) in
// [0, ew - block] × [0, eh - block], the SSD between exemplar block (x, y) and `target`
// (CV_32FC3, block × block: the output under the new block) over the left strip
// (overlap_left columns) and the top strip (overlap_top rows), corner counted once.
// Returns CV_32FC1 of (eh - block + 1) rows × (ew - block + 1) columns.
cv::Mat quiltErrorMap(cl::Context& ctx, const cv::Mat& exemplar, const cv::Mat& target, int overlap_left,
                      int overlap_top);

namespace detail {
// The guide term of one error map: guide cell means of every exemplar position and of the
// output block (prepared by guideSourceCells / guideTargetCells), compared cell by cell.
struct QuiltGuideTerm {
  cv::Mat source_cells;  // CV_32FC1, channels x eh rows of ew: mean of the cell x cell window at (x, y) (0 where it leaves)
  cv::Mat target_cells;  // CV_32FC1, channels x ncell rows of ncell: the output block's cell means
  int channels = 0, cell = 1, ncell = 0;
  float weight = 0;      // per cell: the guide weight x cell²
  // Positions whose guide part exceeds the least guide part over all positions by more than
  // this are no candidates (error FLT_MAX; the kernel skips their overlap SSD); < 0 = none.
  float skip_margin = -1;
};
// The skip threshold from a guide-part map: its minimum + margin (infinity for margin < 0).
float guideSkipThreshold(const cv::Mat& guide_part, float margin);
// Channel planes of a float guide stacked vertically, each the cell x cell window mean at
// every (x, y) whose window fits (0 elsewhere).
cv::Mat guideSourceCells(const cv::Mat& guide, int cell);
// The ncell x ncell cell means of `block` (CV_32FC(k), at least ncell * cell square),
// planes stacked.
cv::Mat guideTargetCells(const cv::Mat& block, int cell, int ncell);
}  // namespace detail

// Guided overlap error map: quiltErrorMap's SSD plus the guide term's weight x the sum
// over cells and channels of (source cell mean at (x + j cell, y + i cell) - target cell
// (i, j))². `guide_part` (if given) receives the guide term alone.
cv::Mat quiltErrorMap(cl::Context& ctx, const cv::Mat& exemplar, const cv::Mat& target, int overlap_left,
                      int overlap_top, const detail::QuiltGuideTerm& guide, cv::Mat* guide_part = nullptr);

// Minimum-error path through `error` (CV_32FC1, rows × cols) from the first row to the
// last, moving at most one column per row: returns the column for each row. Ties go to
// the leftmost column.
std::vector<int> minimumErrorCut(const cv::Mat& error);
// The path's cost (sum of error along it).
double cutCost(const cv::Mat& error, const std::vector<int>& path);

namespace ref {
cv::Mat quiltErrorMap(const cv::Mat& exemplar, const cv::Mat& target, int overlap_left, int overlap_top);
cv::Mat quiltErrorMap(const cv::Mat& exemplar, const cv::Mat& target, int overlap_left, int overlap_top,
                      const detail::QuiltGuideTerm& guide, cv::Mat* guide_part = nullptr);
QuiltResult quilt(const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options = {});
QuiltResult quilt(const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options, const QuiltGuides& guides);
}  // namespace ref

namespace detail {
// Error-map provider for the shared driver: (target block, overlap_left, overlap_top,
// target cells or empty, guide part out) -> map.
using QuiltErrorFn = std::function<cv::Mat(const cv::Mat&, int, int, const cv::Mat&, cv::Mat*)>;
// Guides as the driver uses them: float, checked against the exemplar and output sizes.
struct PreparedGuides {
  cv::Mat source, target;  // CV_32FC(k); target padded (replicated) to the block canvas
  cv::Mat source_cells;    // guideSourceCells(source, cell)
  int channels = 0, cell = 1, ncell = 0;
  float weight = 0;        // per cell (the guide weight x cell²), as QuiltGuideTerm::weight
  float pixel_weight = 0;  // the guide weight (the boundary cut's per-pixel term)
  float skip_margin = -1;  // QuiltGuideTerm::skip_margin: QuiltGuides::skip x weight x block²
};
PreparedGuides prepareGuides(const QuiltGuides& guides, cv::Size exemplar, cv::Size size, const QuiltGeometry& g);
// The quilting driver shared by the wrapper and the twin; `exemplar` is CV_32FC3;
// `guides` null for unguided quilting.
QuiltResult quiltWith(const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options, const QuiltErrorFn& error,
                      const PreparedGuides* guides = nullptr);
// Exemplar as contiguous CV_32FC3 (drops alpha); InvalidInput for other channel counts.
cv::Mat quiltExemplar(const cv::Mat& exemplar);
// The quiltErrorMap inputs check shared by wrapper and twin: `target` a square CV_32FC3
// block that fits in `ex`, overlaps in [0, block]; InvalidInput otherwise.
void checkQuiltTarget(const cv::Mat& ex, const cv::Mat& target, int overlap_left, int overlap_top);
// The guide term's check shared by wrapper and twin (sizes against ex and the block).
void checkQuiltGuideTerm(const cv::Mat& ex, int block, const QuiltGuideTerm& g);
}  // namespace detail

}  // namespace retex
