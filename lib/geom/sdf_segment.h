#pragma once
// Mesh segmentation from the shape diameter function (Shapira, Shamir & Cohen-Or 2008, §4),
// as CGAL's segmentation_from_sdf_values does it:
//  1. the SDF values (lib/geom/sdf.h, in [0, 1]) log-normalized: x = log(alpha v + 1) / log(alpha + 1);
//  2. soft clustering: a k-component 1-D Gaussian mixture fitted by EM, seeded by the best of
//     `kmeans_runs` k-means++ runs; the components sorted by mean; each face's posteriors p_l;
//  3. over the dual graph (faces sharing an edge, vertices welded by position: detail::weldedFaceEdges),
//     graph-cut smoothing by alpha-expansion (Boykov et al. 2001; the max-flow of
//     cv::detail::GCGraph) of the energy
//        E = sum_f -log(max(p_l(f), 5e-6)) + sum_{edges fg, l(f) != l(g)} w_fg,
//        w_fg = 100 lambda (-log(max(a_fg, 5e-6))),  a_fg = (1 - |theta_fg| / 180) (times convex_factor when convex),
//     theta_fg the signed dihedral angle of the edge in degrees (CGAL's approximate_dihedral_angle,
//     concave when positive): a flat edge (|theta| near 180) is dear to cut, a sharp concave one cheap;
//     started from each face's most likely component, sweeps over the labels until no move lowers E;
//  4. segments: the connected components of equal labels over the dual graph, numbered by
//     ascending mean SDF value (CGAL's order).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "cl/context.h"
#include "geom/sdf.h"
#include "io/mesh.h"

namespace retex::geom {

struct SdfSegmentOptions {
  SdfOptions sdf;               // the shape diameter
  int clusters = 5;             // Gaussian components k (CGAL's default 5), 1..32; at most the number of distinct values
  double log_alpha = 4;         // log-normalization alpha (Shapira et al.'s 4; CGAL uses 5), > 0
  int em_iterations = 100;      // most EM iterations, 1..10000
  double em_tolerance = 1e-5;   // EM stops when the log-likelihood gains less than this times its magnitude, >= 0
  int kmeans_runs = 5;          // k-means++ runs; the one with the least squared error seeds EM, 1..100
  double lambda = 0.26;         // smoothness weight (CGAL's default; edges cost 100 lambda -log a), >= 0
  double convex_factor = 0.08;  // factor on a convex edge's a (CGAL's 0.08: convex edges are dearer to cut), (0, 1]
  int max_sweeps = 10;          // most alpha-expansion sweeps over all labels, 1..100
  std::uint64_t seed = 0;       // k-means++ seeding
  void check() const;           // throws InvalidArgument naming the field
};

// A 1-D Gaussian mixture, components by ascending mean.
struct GaussianMixture1d {
  std::vector<double> mean, sigma, weight;  // per component
  double log_likelihood = 0;                // of the data at the end
  int iterations = 0;                       // EM iterations run
  // Posterior of each component for x (sums to 1).
  std::vector<double> posteriors(double x) const;
};

// Fits k components to x (k clamped to the distinct values, >= 1). Sigmas are floored at 1e-4.
GaussianMixture1d fitGaussianMixture1d(const std::vector<double>& x, int k, int iterations, double tolerance, int kmeans_runs,
                                       std::uint64_t seed);

// The dual graph with its smoothness weights (rule 3): pairs of faces sharing an edge.
struct FaceGraph {
  std::vector<std::pair<int, int>> edges;  // face pairs
  std::vector<double> weight;              // w_fg per pair
  std::vector<double> dihedral_deg;        // theta_fg per pair
};
FaceGraph sdfFaceGraph(const io::Mesh& mesh, double lambda, double convex_factor, bool weld = true);

// Alpha-expansion on a Potts energy: cost[f * k + l] the data cost of label l at node f,
// edges with their weights, labels the start (changed in place). Returns the final energy;
// `sweeps` the sweeps run.
double alphaExpansion(const std::vector<double>& cost, int k, const std::vector<std::pair<int, int>>& edges,
                      const std::vector<double>& weight, std::vector<int>& labels, int max_sweeps, int* sweeps = nullptr);
// The energy of a labelling.
double pottsEnergy(const std::vector<double>& cost, int k, const std::vector<std::pair<int, int>>& edges,
                   const std::vector<double>& weight, const std::vector<int>& labels);

struct SdfSegmentation {
  ShapeDiameter sdf;                // the SDF (values in [0, 1])
  std::vector<double> normalized;   // per face: the log-normalized value the mixture is fitted to
  GaussianMixture1d mixture;        // the soft clustering
  std::vector<int> cluster;         // per face: its component after the graph cut (0..k-1)
  std::vector<int> segment;         // per face: its segment (connected component), 0..segments-1
  int segments = 0;                 // number of segments
  double energy_initial = 0;        // E of the most-likely labelling
  double energy_final = 0;          // E after alpha-expansion
  int sweeps = 0;                   // alpha-expansion sweeps
  double sdf_ms = 0, cluster_ms = 0, cut_ms = 0;  // stage times
};

// The whole chain on the device (the SDF's rays; everything else on the host).
SdfSegmentation segmentBySdf(cl::Context& ctx, const io::Mesh& mesh, const SdfSegmentOptions& options = {});
// Steps 1-4 from SDF values already computed (sdf.values; e.g. the twin's, or CGAL's).
SdfSegmentation segmentFromSdf(const io::Mesh& mesh, ShapeDiameter sdf, const SdfSegmentOptions& options = {});

// A copy of `mesh` whose parts are the segments, named "<prefix><i>" (no materials).
io::Mesh meshWithSegments(const io::Mesh& mesh, const std::vector<int>& segment, int segments,
                          const std::string& prefix = "sdf_");

// Rand index of two labellings of the same items: the fraction of item pairs on which they
// agree (same / different label in both); 1 for a single item.
double randIndex(const std::vector<int>& a, const std::vector<int>& b);

}  // namespace retex::geom
