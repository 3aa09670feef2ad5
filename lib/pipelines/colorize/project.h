#pragma once
// Projection of the synthesized views back onto the mesh (Liu et al. 2017 §3.2): every face
// goes to the view that sees it best (score = sum over its visible pixels of |cos| between its
// normal and the view ray, i.e. projected area x obliqueness), the mesh gets per-part UV
// charts (geom::computeUvCharts), and each atlas texel of a face takes the colour of the
// face's point in the best view where that point is visible (depth test) and trusted (the next
// best view otherwise; the best visible view when none trusts it); views marked `first` (the
// photo, where it is known) are tried before the ranking. Texels of faces no view sees take the nearest seen colour (dilation in the
// atlas), as do the chart margins.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include "geom/uv_charts.h"
#include "io/mesh.h"

namespace retex::colorize {

// One view to project: its camera, raster (face, depth, normal) and image.
struct ProjectionView {
  geom::Camera camera;
  const geom::RasterMaps* maps = nullptr;
  cv::Mat image;  // CV_32FC3, camera size
  cv::Mat trusted;  // CV_8UC1 or empty: pixels to use (a texel whose point falls on an untrusted pixel tries the next view)
  bool first = false;  // tried before the ranked views where it sees the texel's point on a trusted pixel (the photo itself)
};

struct ProjectionOptions {
  int atlas_size = 1024;         // target atlas side (UvChartOptions::auto_atlas_size), 64..8192
  double depth_tolerance = 0.01; // visibility: |depth - z| at most this x the bounding-sphere radius (> 0)
  int fill_iterations = 64;      // dilation rounds filling unseen texels and margins (0..4096)
  void check() const;            // throws InvalidArgument naming the field
};

struct Projection {
  io::Mesh uv_mesh;               // the mesh with the atlas UVs
  geom::UvAtlas atlas;            // the charts
  cv::Mat texture;                // CV_32FC3 RGB atlas (row 0 = v 1)
  cv::Mat texel_view;             // CV_32SC1: view each texel came from, -1 unseen / outside
  cv::Mat texel_face;             // CV_32SC1: face of each texel, -1 outside every chart
  std::vector<int> face_view;     // best view per face, -1 unseen
  std::vector<double> view_face_share;  // per view: fraction of the faces assigned to it
  double unseen_faces = 0;        // fraction of faces no view sees
};

// Per face: the views ordered by score (a view that does not see the face is left out).
std::vector<std::vector<int>> rankViews(const io::Mesh& mesh, const std::vector<ProjectionView>& views);

Projection projectViews(const io::Mesh& mesh, const std::vector<ProjectionView>& views, const cv::Vec3d& up,
                        const ProjectionOptions& options);

// Fills the pixels of `image` where `known` is 0 with the mean of their known 8-neighbours,
// round by round (`rounds` times, or until none is left): the nearest seen colour.
void dilateFill(cv::Mat& image, cv::Mat& known, int rounds);

}  // namespace retex::colorize
