#pragma once
// The mesh's up direction when the user gives none (issue 19: one up axis everywhere).
//
// Mesh files do not say which way is up; in practice they are either +Z up (Blender, CAD,
// 3ds Max, the morse furniture) or +Y up (glTF, Maya/OBJ exports, ShapeNet, game assets).
// detectUp decides between those two from the shape's base, the rule every command uses
// when --up is absent (docs/cli.md "Up axis"):
//  - For a candidate up d, the base is the set of vertices within 2% of the extent along
//    d from the lowest one; its support polygon is their convex hull in the plane
//    perpendicular to d. support(d) = hull area / the bounding box's cross-section
//    (1 = the object rests on its whole footprint), and 0 when the area-weighted surface
//    centroid does not project inside the hull (it would fall over).
//  - The candidate with the larger support wins when it leads by more than `margin`;
//    otherwise (a table rests on its feet as well as on its top; a box on any face) the
//    result is ambiguous and the default +Z is used (warn the user, who can pass --up).
// The detection is deterministic and reads positions only.
#include <string>

#include <opencv2/core.hpp>

#include "io/mesh.h"

namespace retex::geom {

struct UpDetection {
  cv::Vec3d up{0, 0, 1};    // unit; +Z or +Y
  double support_z = 0;     // support(+Z) in [0, 1]
  double support_y = 0;     // support(+Y) in [0, 1]
  bool ambiguous = false;   // the two were within the margin: `up` is the default +Z
  std::string describe() const;  // "+Z (support +Z 0.88, +Y 0.01)" / "... ambiguous ..."
};

struct UpDetectOptions {
  double slab = 0.02;    // base slab thickness as a fraction of the extent along the candidate (0, 0.5)
  double margin = 0.1;   // support lead needed to decide, [0, 1)
  void check() const;    // throws InvalidArgument naming the field
};

// Throws InvalidInput("mesh has no faces") for an empty mesh.
UpDetection detectUp(const io::Mesh& mesh, const UpDetectOptions& options = {});

// support(d) as defined above for any unit direction d (exposed for tests and --json).
double supportRatio(const io::Mesh& mesh, const cv::Vec3d& d, double slab = 0.02);

// (The rotation that writes glTF +Y up from a mesh's up is io::rotationToYUp, io/export.h.)

}  // namespace retex::geom
