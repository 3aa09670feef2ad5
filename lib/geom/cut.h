#pragma once
// Cutting a model with a stroke swept along the view direction (Owada et al. 2004 §4):
//
//  * `SweptCut`: a freeform screen stroke swept orthographically along the view direction
//    makes the cut surface. Its parameterization is the paper's: image y runs along the
//    stroke from its start (arc length), image x along the sweep (depth) from the box corner
//    nearest the viewer, both in pixels of `pixel_size` model units.
//  * `cutLabels`: per-pixel region labels of the cross-section by point-in-mesh tests along
//    each image row (one line per row through the nested closed surfaces: sorted crossings,
//    parity; a row whose crossings are odd falls back to CGAL's Side_of_triangle_mesh per pixel).
//  * `splitByCut`: the model split by the cut surface: CGAL Polygon_mesh_processing::clip
//    with the swept surface closed against a large box into a prism (clip needs a closed
//    clipper), keeping the side on the stroke's left on screen, capped (clip_volume); the cap
//    faces get the cut parameterization as UVs.
//
// Coordinates: the model in the unit box (lib/geom/mesh_ops normalizeUnitBox: centred at
// the origin, longest side 1). The view: yaw about +Y, then pitch (> 0 looks from above);
// at yaw = pitch = 0 the viewer looks along -Z with screen right = +X, screen down = -Y.
// Screen coordinates are in [0, 1]^2 (x right, y down) over a square of side sqrt(3) centred
// on the box (any view of the box fits).
#include <vector>

#include <opencv2/core.hpp>

#include "io/mesh.h"

namespace retex::geom {

// The orthographic view of the unit box.
struct CutView {
  double yaw_deg = 0;    // rotation about +Y, degrees
  double pitch_deg = 0;  // elevation, degrees in [-90, 90]; > 0 looks from above
  cv::Vec3d right() const;    // screen +x in model coordinates
  cv::Vec3d down() const;     // screen +y in model coordinates
  cv::Vec3d forward() const;  // the view direction (into the screen)
};

struct CutOptions {
  double pixel_size = 1.0 / 256;  // cross-section pixel side in unit-box units, [1/400, 1/150]
  int max_side = 4096;            // refuse cross-sections with a side above this (pixels), 16..16384
  void check() const;             // throws InvalidArgument naming the field
};

// The screen side (model units) that the [0, 1] screen square spans: sqrt(3).
constexpr double kCutScreenSide = 1.7320508075688772;

struct SweptCut {
  CutView view;
  std::vector<cv::Vec2d> stroke;  // view-plane points (u, v) in model units (screen centre = 0)
  std::vector<double> arc;        // cumulative arc length at each stroke point (arc[0] = 0)
  double depth_near = 0;          // depth (forward . p) of the box corner nearest the viewer
  double depth_far = 0;           // of the farthest corner
  double pixel_size = 0;          // model units per pixel
  cv::Size size;                  // image size: width = sweep pixels, height = stroke pixels
  // Position on the stroke at arc length a (clamped), and its unit tangent.
  cv::Vec2d strokeAt(double a, cv::Vec2d* tangent = nullptr) const;
  // Model point at image position (x, y) in pixels (pixel centres at +0.5).
  cv::Vec3d point(double x, double y) const;
};

// The cut of a screen stroke (>= 2 points, [0,1]^2 screen coordinates, consecutive repeats
// dropped) in `view`. Throws InvalidInput("stroke") for fewer than 2 distinct points, points
// outside [-0.5, 1.5] or a stroke that crosses itself, InvalidInput("pixel_size") when the image
// would exceed max_side.
SweptCut makeSweptCut(const std::vector<cv::Vec2d>& screen_stroke, const CutView& view, const CutOptions& options);

// Inside test for a closed triangle mesh (CGAL Side_of_triangle_mesh over an AABB tree).
class MeshInside {
 public:
  explicit MeshInside(const io::Mesh& mesh);
  ~MeshInside();
  MeshInside(MeshInside&&) noexcept;
  MeshInside& operator=(MeshInside&&) noexcept;
  bool operator()(const cv::Vec3d& p) const;  // strictly inside or on the boundary
  // Sorted depths t at which the line o + t d crosses the surface (duplicates within 1e-9 merged).
  std::vector<double> crossings(const cv::Vec3d& o, const cv::Vec3d& d) const;

 private:
  struct Impl;
  Impl* impl_;
};

// Region label per pixel (CV_32SC1, -1 = outside every mesh): the region whose mesh contains
// the pixel's point and has the largest depth[] (nesting depth, so the innermost of nested
// surfaces wins). meshes[i] in unit-box coordinates, all closed.
cv::Mat cutLabels(const SweptCut& cut, const std::vector<const MeshInside*>& meshes, const std::vector<int>& depth);

// The part of `mesh` (closed, unit-box coordinates) on the stroke's left on screen,
// capped. Part 0 of the result = the mesh's surface (UVs (0, 0)), part 1 = the cap, with UVs
// of the cut parameterization (u = x / width, v = 1 - y / height: OBJ convention, so the
// cross-section image maps onto it). Throws Error when CGAL cannot clip (self-intersecting
// input), InvalidInput("stroke") when nothing of the mesh is on the kept side.
io::Mesh splitByCut(const io::Mesh& mesh, const SweptCut& cut);

}  // namespace retex::geom
