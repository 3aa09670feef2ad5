#pragma once
// The 60 standard viewpoints (Liu et al. 2017, Fig. 3): the vertices of a truncated
// icosahedron around the mesh, each a camera looking at the mesh's bounding-box centre.
//
// Order (view index 0-59), fixed: the vertices are the cyclic (= even) permutations of
//   group 0: (0, ±1, ±3φ)          indices  0-11
//   group 1: (±1, ±(2+φ), ±2φ)     indices 12-35
//   group 2: (±φ, ±2, ±φ³)         indices 36-59
// enumerated group by group; inside a group by cyclic shift k = 0, 1, 2 of the base
// triple (a, b, c) -> (a, b, c), (c, a, b), (b, c, a); inside a shift by sign pattern
// s = 0..7, bit i set = component i of the *base* triple negated (patterns that negate a
// zero are skipped). Normalized to unit length; view k's camera sits at
// centre + distance * direction(k).
//
// Up vector: the option `up` (default mesh +Y) maps to "up on screen". Where the view
// direction is within ~2.6° of ±up (|cos| > 0.999; no truncated-icosahedron vertex is,
// the closest is 11.6° from ±Y or ±Z) the coordinate axis least aligned with up stands in,
// so no look-at is degenerate.
#include <vector>

#include "geom/camera.h"
#include "io/mesh.h"

namespace retex::geom {

constexpr int kViewCount = 60;

struct ViewOptions {
  int width = 512;                // image width in pixels (> 0)
  int height = 512;               // image height in pixels (> 0)
  double fov_degrees = 30.0;      // pinhole: field of view across the smaller image side, in (0, 170)
  double margin = 0.1;            // the bounding sphere grown by this fraction just fits the smaller side (>= 0)
  bool orthographic = false;      // parallel projection instead of pinhole
  cv::Vec3d up{0, 1, 0};          // mesh direction shown as up on screen (non-zero)
  void check() const;             // throws InvalidArgument naming the field
};

// The 60 unit directions, in the order above.
std::vector<cv::Vec3d> truncatedIcosahedronDirections();

// Bounding sphere used for framing: centre = bounding-box centre, radius = half the
// box diagonal (it contains every vertex). Throws InvalidInput for an empty mesh or
// one with zero extent.
struct BoundingSphere {
  cv::Vec3d center;
  double radius = 0;
};
BoundingSphere boundingSphere(const io::Mesh& mesh);

// Camera of view `index` (0-59; otherwise InvalidArgument with subject "view"), in the
// mesh's own coordinates (the mesh is not moved). Pinhole: distance = r (1 + margin) /
// sin(half fov); orthographic: fx = fy = (min side / 2) / (r (1 + margin)), camera plane
// at 2 r (1 + margin) from the centre. cx, cy = the image centre.
Camera viewCamera(const io::Mesh& mesh, int index, const ViewOptions& options = {});
std::vector<Camera> viewCameras(const io::Mesh& mesh, const ViewOptions& options = {});

}  // namespace retex::geom
