#pragma once
// Stage 2 (Guo et al. §3.1): the feature mesh of the ROI. Canny edge pixels inside the
// ROI (thinned to a minimum spacing) plus automatically added points that keep a maximum
// spacing, and the ROI boundary (outer contours and holes, at boundary pixel centres),
// triangulated by CGAL's 2D constrained Delaunay triangulation with the boundary as
// constraints. Only triangles inside the ROI are kept (nesting level of the constrained
// regions, and the centroid on a ROI pixel). Optional cut polylines (self-occlusion
// boundaries, §5.1) are inserted as further constraint edges that do not bound the ROI.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace retex::retexture {

struct MeshOptions {
  double max_spacing = 10.0;      // largest distance (pixels) between neighbouring mesh points, >= 2
  double feature_spacing = 4.0;   // smallest distance (pixels) between kept Canny points, >= 1
  double canny_low = 40.0;        // Canny hysteresis thresholds on 8-bit luminance (0..255)
  double canny_high = 120.0;
  double boundary_epsilon = 1.0;  // Douglas-Peucker tolerance (pixels) when simplifying the ROI contours, >= 0
  bool features = true;           // false: no Canny points, only the spacing grid and the boundary
  std::vector<std::vector<cv::Point2d>> cut_polylines;  // open polylines (image pixels, >= 2 points) made mesh edges, split to max_spacing
  std::vector<cv::Point2d> seed_points;  // extra vertices at exactly these positions (image pixels; e.g. the feature matches key frames share, §4); those outside the ROI are dropped
  void check() const;             // throws InvalidArgument naming the field
};

struct RoiMesh {
  std::vector<cv::Point2d> vertices;  // image positions (pixel centres at integer coordinates)
  std::vector<cv::Vec3i> triangles;   // vertex indices, all with the same (positive) signed area orientation
  std::vector<cv::Vec2i> edges;       // unique undirected edges (i < j)
  std::vector<unsigned char> boundary;  // per vertex: 1 on a ROI contour
  int feature_points = 0;             // how many vertices came from Canny edges
  std::vector<int> seed_vertices;     // per MeshOptions::seed_points: its vertex, or -1 (outside the ROI, or on no kept triangle)
  // Signed area of triangle t in image coordinates (> 0 for every triangle of a built mesh).
  double signedArea(int t) const;
};

// Meshes `roi` (CV_8UC1) of `image` (CV_32FC1/3/4). Throws InvalidInput(subject) when the
// ROI is too small to mesh (no triangle survives).
RoiMesh buildMesh(const cv::Mat& image, const cv::Mat& roi, const std::string& subject,
                  const MeshOptions& options = {});

// The image with the mesh drawn over it (edges green, feature points red, boundary blue), RGB float.
cv::Mat meshOverlay(const cv::Mat& image, const RoiMesh& mesh);

// Distance (pixels) from p to the nearest segment of `polyline`.
double distanceToPolyline(const cv::Point2d& p, const std::vector<cv::Point2d>& polyline);

// True when segment a-b lies on `polyline`: its ends and three inner points within `tolerance` pixels of it.
bool segmentOnPolyline(const cv::Point2d& a, const cv::Point2d& b, const std::vector<cv::Point2d>& polyline,
                       double tolerance = 1e-3);

// Signed area of triangle (a, b, c): ((b - a) x (c - a)) / 2.
inline double signedArea(const cv::Point2d& a, const cv::Point2d& b, const cv::Point2d& c) {
  return 0.5 * ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
}

}  // namespace retex::retexture
