#pragma once
// Stage 4 (Guo et al. §3.2): the stretch-based parameterization of the feature mesh.
//
// 3D edge lengths (§3.2.1): for an image edge of length d and direction t, the surface
// normal N projected onto the plane through the viewing ray V and the edge gives
// l = d / (V·N') = d·sqrt(1 + (g·t)²) with g = -(n_x, n_y) / n_z (orthographic view).
// The normal varies along an edge, so l is integrated along it in steps of at most a pixel.
//
// Energy (Eq. 8): E(u) = Σ_edges w_ij (|u_i - u_j|² - l_ij²)² / l_ij², with the
// orientation-flip weights of Eq. (7): w_ij = 1, or `flip_weight` when a triangle next to
// the edge is flipped in the current texture layout (re-evaluated at each Newton step).
// Its true gradient is ∂E/∂u_i = Σ_j 4 w_ij (|u_i - u_j|² - l_ij²)(u_i - u_j) / l_ij²: the
// residual to the first power (Eqs. 5-6 as printed square it).
//
// Minimized by Newton's method: per step one sparse solve (Eigen SimplicialLDLT) of the
// Hessian with its indefinite part clipped (r = |d|² - l² replaced by max(r, 0) in the
// r·I term, which keeps it positive semi-definite) plus Levenberg-Marquardt damping, then
// a backtracking line search that accepts only energy decreases with no flipped triangle.
// Starting from the image layout (no flips), the result has none either.
//
// Option (§5.1, Eq. 25): texton key vectors — key points with a scale factor; each edge's
// length is multiplied by the inverse-distance-weighted scale at its midpoint, so the
// texture's texton size varies progressively over the surface.
//
// Option (§5.1): self-occlusion by virtual points with a virtual distance. Where the surface
// folds over itself, the image regions on the two sides of an occluding boundary are not
// adjacent on the surface: a strip of it is hidden. The user draws the boundary (a polyline
// in image pixels, `Occlusion`) and gives the hidden length (the virtual distance). The mesh
// stage inserts the polyline as constraint edges (MeshOptions::cut_polylines); cutOcclusions
// splits the mesh along them: each vertex on the cut is accompanied by a virtual point, the
// original keeping the triangles on the side where (b - a) x (p - a) > 0 for the polyline
// segment a -> b (on screen, y down: right of the direction of travel), the virtual point
// those on the other side. A virtual edge between the two gets the virtual distance as its
// target length, and two virtual diagonals per cut edge (a', b) and (a, b') get
// sqrt(D² + l_ab²), so the hidden strip is a rectangle of width D (without them the two sides
// could shear along the cut). The virtual edges enter the stretch energy like mesh edges (weight 1); the
// Newton solve is unchanged, and flips are still checked on the real triangles only: the
// texture-space mesh has a gap of width D along the cut (Guo et al. Fig. 12b) and no flipped
// triangle.
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pipelines/retexture/mesh.h"

namespace retex::retexture {

struct KeyVector {
  cv::Point2d position;  // image position (pixels)
  double scale = 1.0;    // texture-space length factor there (> 0): 2 = textons half as large
};

// A self-occlusion boundary (§5.1) and the surface length hidden behind it.
struct Occlusion {
  std::vector<cv::Point2d> polyline;  // occluding boundary in image pixels, >= 2 points (may run outside the ROI)
  double virtual_distance = 0;        // hidden surface length across it (texture pixels before key scales), > 0
};

// A mesh vertex whose texture coordinates are given (video key frames share vertices, §4).
struct PinnedVertex {
  int vertex = 0;    // index into RoiMesh::vertices
  cv::Point2d uv;    // its texture coordinates (texture pixels)
};

struct ParameterizeOptions {
  double max_slant_deg = 80.0;      // normals are clamped to this slant in the length integral (0..89)
  double flip_weight = 10.0;        // w_ij of an edge next to a flipped triangle (Eq. 7), >= 1
  int max_iterations = 60;          // Newton steps, >= 1
  double tolerance = 1e-10;         // stop when the relative energy decrease of a step is below this
  std::vector<KeyVector> key_vectors;  // texton scale key vectors (empty: scale 1 everywhere)
  double key_power = 2.0;           // inverse-distance weight exponent for the key vectors, > 0
  std::vector<Occlusion> occlusions;  // self-occlusion boundaries with virtual distances (§5.1); empty: none
  std::vector<PinnedVertex> pinned;   // vertices held at given coordinates (no final rigid alignment then); empty: none
  void check() const;               // throws InvalidArgument naming the field
};

// 3D length of every mesh edge (mesh.edges order) from the normal field (CV_32FC3).
std::vector<double> edgeLengths(const RoiMesh& mesh, const cv::Mat& normals, const ParameterizeOptions& options = {});

// The stretch energy of Eq. (8) on a fixed set of edges, weights and lengths.
struct StretchEnergy {
  std::vector<cv::Vec2i> edges;
  std::vector<double> lengths;  // l_ij > 0
  std::vector<double> weights;  // w_ij
  // E at x = (u_0, v_0, u_1, v_1, ...); gradient into `grad` when non-null.
  double value(const Eigen::VectorXd& x, Eigen::VectorXd* grad = nullptr) const;
};

// Eq. (7): per-edge weights for layout x (flip_weight next to a triangle whose signed
// area has the opposite sign to the image triangle's).
std::vector<double> flipWeights(const RoiMesh& mesh, const Eigen::VectorXd& x, double flip_weight);

// Number of triangles whose texture-space signed area is <= 0 (image triangles are all > 0).
int flippedTriangles(const RoiMesh& mesh, const Eigen::VectorXd& x);

// Energy terms that are not mesh edges: the virtual edges of the occlusion cut (§5.1).
struct VirtualEdges {
  std::vector<cv::Vec2i> pairs;          // vertex indices (first: the original's side of the cut, second: the virtual's)
  std::vector<double> lengths;           // target lengths, > 0
  std::vector<cv::Point2d> directions;   // unit image direction from the first to the second's side
};

// The mesh split along the occlusion polylines (§5.1).
struct OcclusionCut {
  RoiMesh mesh;                     // vertices on a cut duplicated: the copy keeps the triangles right of it
  std::vector<double> lengths;      // 3D length of every edge of `mesh` (the input mesh's lengths, carried over)
  VirtualEdges virtual_edges;       // original-virtual point pairs (the virtual distance) and the diagonals
  std::vector<int> source;          // per vertex of `mesh`: its vertex in the input mesh
  int cut_edges = 0;                // mesh edges found on the polylines
  int virtual_points = 0;           // duplicated vertices
  std::vector<int> occlusion_points;  // virtual points per entry of options.occlusions (0: it cuts nothing)
};

// Splits `mesh` along options.occlusions (mesh edges lying on a polyline, as MeshOptions::
// cut_polylines inserts them). A cut vertex whose triangles stay connected around it (the end
// of a polyline inside the ROI) is not duplicated. With no occlusions the mesh is returned as is.
OcclusionCut cutOcclusions(const RoiMesh& mesh, const std::vector<double>& lengths, const ParameterizeOptions& options);

struct ParameterizeReport {
  int iterations = 0;
  double initial_energy = 0, energy = 0;
  int flipped = 0;                   // flipped triangles of the result (0 unless something is wrong)
  double mean_relative_stretch = 0;  // mean |  |u_i - u_j| / l_ij - 1 | over edges
  int virtual_pairs = 0;             // original-virtual point pairs (§5.1)
  double mean_virtual_gap = 0;       // mean texture distance of those pairs (the opened gap)
};

// Texture coordinates of the mesh vertices (texture pixels), aligned to the image by the
// best rotation + translation (so u follows image columns and v rows where unrotated).
// With options.pinned the pinned vertices keep their given coordinates exactly and the others
// are solved around them: the start is the image layout moved by the least-squares similarity
// from the pinned vertices' image positions onto their coordinates, the Newton steps leave the
// pinned coordinates fixed, no step may add a flipped triangle, and nothing is re-aligned.
// `virtual_edges` (from cutOcclusions) add energy terms; their second vertices start a
// fraction of a pixel away along `directions` (a pair at one point has no gradient).
std::vector<cv::Point2d> parameterize(const RoiMesh& mesh, const std::vector<double>& lengths,
                                      const ParameterizeOptions& options = {}, ParameterizeReport* report = nullptr,
                                      const VirtualEdges& virtual_edges = {});

// Best rotation + translation (no scale) taking `from` onto `to` (least squares), applied to `from`.
std::vector<cv::Point2d> alignRigid(const std::vector<cv::Point2d>& from, const std::vector<cv::Point2d>& to);

// The parameterized mesh drawn in texture space (white edges on black), `size` pixels,
// fitted with a margin; RGB float.
cv::Mat textureSpacePreview(const RoiMesh& mesh, const std::vector<cv::Point2d>& uv, cv::Size size);

}  // namespace retex::retexture
