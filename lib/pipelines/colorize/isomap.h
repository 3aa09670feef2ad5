#pragma once
// ISOMAP (Tenenbaum et al. 2000) of the patch descriptors to one dimension (Liu et al. 2017
// §2.2), landmark ISOMAP (de Silva & Tenenbaum 2003) above a landmark count so a 1-Mpx image
// stays within the time goal: a symmetric k-nearest-neighbour graph (Euclidean descriptor
// distance; components joined by their closest pair), geodesic distances by Dijkstra from
// the landmarks (farthest-point choice from a seeded start), classical MDS of the landmarks
// (Eigen SelfAdjointEigenSolver, the top eigenvector) and the distance-based triangulation of
// every other point. The 1-D values are scaled to [0, 1].
#include <cstdint>
#include <vector>

namespace retex::colorize {

struct IsomapOptions {
  int neighbors = 8;        // k of the neighbour graph (1..256)
  int landmarks = 300;      // points used for MDS (all points when there are at most this many), 2..10000
  std::uint64_t seed = 0;   // start of the farthest-point landmark choice
  void check() const;       // throws InvalidArgument naming the field
};

// One value in [0, 1] per point (points: equal-length descriptors). 0 for every point when
// there are fewer than 2 or all coincide. InvalidInput ("descriptors") for unequal lengths.
std::vector<double> isomap1d(const std::vector<std::vector<float>>& points, const IsomapOptions& options);

}  // namespace retex::colorize
