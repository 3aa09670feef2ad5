#pragma once
// Mesh utilities on io::Mesh: normalization transforms, part adjacency, symmetric parts.
//
// Normalization is for internal use only (Owada et al. work in a unit bounding box, Wang
// et al. in a unit diameter): the functions return the similarity transform and never
// move the mesh, because a mesh whose camera is given must stay where the camera sees it.
// A caller that wants to work in normalized coordinates maps points with
// Similarity::apply and cameras with transformCamera (the transformed camera sees the
// transformed mesh exactly as the original camera sees the original mesh: same pixels,
// depth scaled by `scale`), and maps results back with inverse().
#include <vector>

#include <opencv2/core.hpp>

#include "geom/camera.h"
#include "io/mesh.h"

namespace retex::geom {

// x' = scale * x + translation (uniform scale, no rotation).
struct Similarity {
  double scale = 1.0;              // uniform scale factor (> 0)
  cv::Vec3d translation{0, 0, 0};  // applied after scaling
  cv::Vec3d apply(const cv::Vec3d& x) const { return scale * x + translation; }
  Similarity inverse() const { return {1.0 / scale, -translation / scale}; }
};

// Maps the mesh's bounding box to one centred at the origin whose longest side is 1.
// Throws InvalidInput for an empty mesh or one with zero extent.
Similarity normalizeUnitBox(const io::Mesh& mesh);
// Maps the mesh's bounding-box centre to the origin and its bounding-box diagonal to 1
// (unit diameter of the bounding sphere used by views.h). Same errors.
Similarity normalizeUnitDiameter(const io::Mesh& mesh);

// The camera that sees s(mesh) as `camera` sees mesh: R unchanged, t' = s t - R T; a
// pinhole K is unchanged (camera coordinates scale by s, depth too); an orthographic
// camera's fx, fy (and skew) are divided by s.
Camera transformCamera(const Camera& camera, const Similarity& s);

struct PartAdjacencyOptions {
  double epsilon = 1e-4;  // two vertex positions closer than epsilon * bbox diagonal count as shared (> 0)
  void check() const;     // throws InvalidArgument naming the field
};

// For each part id, the sorted ids of the other parts it touches: a vertex of one lies
// within epsilon of a vertex of the other. Positions, not topology: mesh parts are often
// separate shells whose seams only coincide geometrically. (A vertex of one part lying on
// the interior of another part's face is not detected.) Parts without faces touch nothing.
std::vector<std::vector<int>> partAdjacency(const io::Mesh& mesh, const PartAdjacencyOptions& options = {});

struct SymmetryOptions {
  double tolerance = 0.02;       // part bbox centres / extents must agree within this fraction of the mesh bbox diagonal (> 0)
  double area_tolerance = 0.1;   // mirrored parts' surface areas must agree within this relative difference (>= 0)
  void check() const;            // throws InvalidArgument naming the field
};

struct SymmetryGroups {
  int axis = -1;                        // normal axis (0 x, 1 y, 2 z) of the chosen plane; -1 when no part has a mirror partner
  double plane = 0.0;                   // the plane is coordinate[axis] = plane (the mesh bbox centre)
  std::vector<std::vector<int>> groups; // parts that mirror each other, each sorted, size >= 2, sorted by first id
  std::vector<int> self_symmetric;      // parts that are their own mirror image across the plane
};

// Groups parts that are reflections of each other across the best of the three
// axis-aligned planes through the mesh's bbox centre. A part's signature is its bbox
// (centre and extent) and surface area; part j mirrors part i when j's bbox centre is
// within tolerance of i's reflected centre, the extents agree within tolerance and the
// areas within area_tolerance. The best plane matches the most parts (a part matching
// itself counts); ties go to the plane with more parts that have a partner other than
// themselves (a flat mesh is trivially symmetric across its thin axis, which pairs
// nothing), then to the smaller summed centre error, then to the lower axis.
SymmetryGroups symmetricPartGroups(const io::Mesh& mesh, const SymmetryOptions& options = {});

}  // namespace retex::geom
