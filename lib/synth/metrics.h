#pragma once
// Quality figures of synthesized textures.
//
// Bidirectional similarity (Simakov et al. 2008) between an output and its exemplar,
// with patch_size² patches (7×7 by default) in CIELab (OpenCV's float Lab, L in 0-100):
//   patch distance = RMS over the patch's patch_size² × 3 values (147 for 7×7),
//   coherence      = mean over output patches of the distance to the nearest exemplar patch,
//   completeness   = mean over exemplar patches of the distance to the nearest output patch,
//   BDS            = coherence + completeness.
// Only patches lying fully inside their image count (centres in [r, size-1-r]).
// Tiling share = fraction of output patches whose nearest exemplar patch lies at the
// single most common offset (exemplar centre - output centre) modulo the exemplar size.
// An exact copy has tiling share 1 (all at offset 0), a plain tiling close to 1 (only
// patches straddling the tile seams match elsewhere).
//
// Nearest neighbours: exact (brute force, kernel pm_exact) when
// output centres × exemplar centres ≤ exact_max_pairs in both directions; otherwise
// PatchMatch with `iterations` iterations. Measured: on two 96² crops of a generated
// texture, 16 iterations give a BDS 1.0% above the exact one (21.96 vs 22.18;
// tests/synth/metrics_test.cpp checks <= 2%). The brute force runs at about 6e7 pairs/s on
// the 2-core PoCL CPU device; the default threshold (1e8 pairs per direction, about two
// 100² images) keeps it near 2 s per direction.
#include <cstdint>

#include "cl/context.h"
#include <opencv2/core.hpp>

namespace retex {

struct BdsOptions {
  int patch_size = 7;                       // side of the square patches, odd, 3..15
  double exact_max_pairs = 1.0e8;           // brute force up to this many (output × exemplar) patch pairs, >= 0
  int iterations = 16;                      // PatchMatch iterations above that, >= 1
  std::uint64_t seed = 1;                   // PatchMatch seed
  void check() const;                       // throws InvalidArgument naming the field
};

struct BdsResult {
  double coherence = 0;     // mean RMS distance of output patches to their nearest exemplar patch
  double completeness = 0;  // mean RMS distance of exemplar patches to their nearest output patch
  double bds = 0;           // coherence + completeness
  double tiling_share = 0;  // share of output patches at the most common offset mod the exemplar size, (0, 1]
  bool exact = true;        // both directions were brute force
};

// On ctx's device. `output` and `exemplar`: RGB(A) images (float [0,1] or 8/16-bit), each
// at least patch_size in both dimensions; throws InvalidInput otherwise.
BdsResult bidirectionalSimilarity(cl::Context& ctx, const cv::Mat& output, const cv::Mat& exemplar,
                                  const BdsOptions& options = {});

namespace ref {
// Always brute force, on the host (the oracle; slow beyond ~128²).
BdsResult bidirectionalSimilarity(const cv::Mat& output, const cv::Mat& exemplar, const BdsOptions& options = {});
}  // namespace ref

}  // namespace retex
