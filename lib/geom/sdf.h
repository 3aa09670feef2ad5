#pragma once
// Shape diameter function per face (Shapira, Shamir & Cohen-Or 2008, §3), its rays cast on
// the device by lib/geom/raycast.h (twin: ref::shapeDiameter, the same with ref::castRays).
//
// Rules:
//  - Face f: centroid c, unit normal n from its vertex order (outward for a consistently
//    oriented mesh). `rays` directions in the cone of opening `cone_angle_deg` around -n:
//    sample i of a Vogel spiral over the unit disk, r_i = sqrt((i + 0.5) / rays) (sampling
//    paper; cgal: r_i = i / rays as CGAL's default sampler), phi_i = i * pi * (3 - sqrt 5), direction = normalize(cos(h) (-n) + sin(h) r_i
//    (cos phi_i b1 + sin phi_i b2)) with h half the opening and (b1, b2) a basis of the
//    face plane; its angle to the axis is theta_i = atan(r_i tan h).
//  - Each ray starts at c, ignores f, counts hits at 1e-5 * diagonal < t < diagonal (the
//    bounding-box diagonal, CGAL's segment length), closest hit only. A hit is kept only when
//    the hit face's normal n_h points along the ray (dot(d, n_h) > 0: the ray leaves the
//    volume there, the paper's check that the far side faces the other way; CGAL's test);
//    otherwise the ray is dropped.
//  - Outliers (the paper): of the kept distances, only those within outlier_deviations
//    standard deviations of their median stay (all when the deviation is 0); the SDF is
//    their mean weighted by 1 / theta_i (the paper's inverse-angle weights; sampling cgal:
//    weights 1; outliers mad: CGAL's rule, within 1.5 median absolute deviations).
//  - A face with no kept ray (or a degenerate face) is missing: it takes the mean of its
//    edge neighbours' values (neighbours: detail::faceNeighbours, vertices welded by position), repeated outwards; faces no value reaches take the minimum.
//  - smooth: the bilateral filter CGAL's sdf_values post-processing applies, over the dual
//    graph: the neighbours within w = floor(sqrt(F / 2000)) + 1 edge-rings, spatial weight
//    exp(-ring^2 / (2 (w/2)^2)), range weight exp(-dv^2 / (2 s^2)) with s = 1.5 times the RMS
//    deviation of the neighbourhood from the face's value (no change when that is 0).
//  - values: the (smoothed) SDF scaled linearly to [0, 1] by its minimum and maximum (all 0
//    when they are equal).
#include <cstddef>
#include <vector>

#include "cl/context.h"
#include "geom/raycast.h"
#include "io/mesh.h"

namespace retex::geom {

// How the cone is sampled and the rays weighted.
enum class SdfSampling {
  paper,  // uniform over the disk (r_i = sqrt((i + 0.5) / rays)), weights 1 / theta_i (Shapira et al.)
  cgal,   // CGAL's Vogel disk biased to the axis (r_i = i / rays, the axis ray first), weights 1
};
// Which distances of a face count.
enum class SdfOutliers {
  deviation,  // within outlier_deviations standard deviations of the median (Shapira et al.)
  mad,        // within 1.5 median absolute deviations of the median (CGAL)
};

struct SdfOptions {
  double cone_angle_deg = 120;    // opening angle of each face's cone of rays (the paper's 120), (0, 180)
  int rays = 30;                  // rays per face (the paper's ~30), 1..1024
  double outlier_deviations = 1;  // keep the distances within this many standard deviations of the median (the paper's 1), > 0
  SdfSampling sampling = SdfSampling::paper;     // cone sampling and ray weights (paper: the default)
  SdfOutliers outliers = SdfOutliers::deviation; // outlier rule (deviation: the paper's, the default)
  bool weld_vertices = true;      // faces meet across vertices at equal positions (seams, split shells; false: the mesh's own connectivity, as CGAL)
  bool smooth = true;             // bilateral smoothing over the dual graph (CGAL's post-processing; improves the agreement, docs/colorize.md)
  size_t max_rays_per_launch = size_t(1) << 21;  // rays per kernel launch (memory bound), >= 1024
  BvhOptions bvh;                 // the hierarchy the rays traverse
  void check() const;             // throws InvalidArgument naming the field
};

struct ShapeDiameter {
  std::vector<float> raw;     // per face: the SDF in mesh units (missing faces filled), before smoothing
  std::vector<float> values;  // per face: smoothed (when smooth), scaled to [0, 1]
  int missing = 0;            // faces with no kept ray (filled from their neighbours)
  double value_min = 0;       // minimum of the (smoothed) SDF before scaling, mesh units
  double value_max = 0;       // its maximum
  size_t rays_cast = 0;       // rays traced
  double cast_ms = 0;         // time of the ray casting (device kernel with its transfers, or the twin)
  double kernel_ms = 0;       // device time of the ray-casting kernels (profiling events; 0 for the twin)
  double total_ms = 0;        // whole computation
};

// The SDF of every face of `mesh` (InvalidInput "mesh" without faces).
ShapeDiameter shapeDiameter(cl::Context& ctx, const io::Mesh& mesh, const SdfOptions& options = {});

// Building blocks (shared by the kernel path and the twin; tested on their own).
namespace detail {
// The cone's unit directions in the local frame (axis +z): (sin h r_i cos phi_i, sin h r_i sin phi_i, cos h) normalized,
// theta_i and the ray weights.
void sdfCone(const SdfOptions& options, std::vector<double>& local_dirs /*3 per ray*/, std::vector<double>& theta,
             std::vector<double>& weight);
// The SDF of one face from its kept distances and their angles (outlier removal, inverse-angle
// mean). Empty: -1.
// weights: per distance (1 / theta_i, or 1); mad: CGAL's rule instead of the deviation one.
double robustSdf(std::vector<double> dist, const std::vector<double>& weights, double deviations, bool mad = false);
// The dual graph's edges: pairs of faces sharing an edge, vertices welded by exact position
// (so shells split at UV / normal seams, or sides of a box with their own vertices, still
// join). a, b: the edge's vertices as f1 runs them (b -> a), c: f1's third vertex, d: f2's.
struct FaceEdge {
  int f1, f2;
  int a, b, c, d;  // vertex indices of the mesh
};
std::vector<FaceEdge> weldedFaceEdges(const io::Mesh& mesh, bool weld = true);  // weld false: the mesh's own edges
// Neighbours of every face across its three edges over weldedFaceEdges (-1: boundary; the
// first when more than one face shares the edge), 3 per face.
std::vector<int> faceNeighbours(const io::Mesh& mesh, bool weld = true);
// CGAL's bilateral filter over the dual graph (rule above).
std::vector<float> bilateralFaces(const std::vector<int>& neighbours, const std::vector<float>& values);
}  // namespace detail

namespace ref {
// Twin: the same with ref::castRays.
ShapeDiameter shapeDiameter(const io::Mesh& mesh, const SdfOptions& options = {});
}  // namespace ref

}  // namespace retex::geom
