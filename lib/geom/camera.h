#pragma once
// Cameras: pinhole (K[R|t]) and orthographic, in the OpenCV convention.
//
//  - Camera axes: x right, y down, z forward. X_cam = R * X_world + t.
//  - Pixel (i, j) covers [i, i+1) x [j, j+1); its centre is (i + 0.5, j + 0.5).
//    So a principal point (cx, cy) = (W/2, H/2) is the image centre.
//  - Pinhole: (u, v) = (fx x/z + s y/z + cx, fy y/z + cy), s = K(0,1) (skew, usually 0).
//  - Orthographic: (u, v) = (fx x + s y + cx, fy y + cy): fx, fy are pixels per world unit.
//  - Depth is always the camera z (not the distance along the ray).
//
// JSON form (camera files, `retex render --camera`):
//   {"width": W, "height": H, "K": [[fx,0,cx],[0,fy,cy],[0,0,1]],
//    "R": [[..],[..],[..]], "t": [tx,ty,tz]}            (+ "orthographic": true)
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace retex::geom {

namespace fs = std::filesystem;

struct Camera {
  int width = 0, height = 0;             // image size in pixels (both > 0)
  cv::Matx33d K = cv::Matx33d::eye();    // intrinsics [[fx,s,cx],[0,fy,cy],[0,0,1]], fx, fy > 0
  cv::Matx33d R = cv::Matx33d::eye();    // world -> camera rotation (orthonormal, det +1)
  cv::Vec3d t{0, 0, 0};                  // world -> camera translation
  bool orthographic = false;             // true: parallel projection, fx, fy in pixels per world unit

  // World point -> camera coordinates.
  cv::Vec3d toCamera(const cv::Vec3d& world) const { return R * world + t; }
  // World point -> (u, v, depth): continuous pixel coordinates and camera z. For a
  // pinhole camera a point with z <= 0 gives non-finite or mirrored (u, v): check depth.
  cv::Vec3d project(const cv::Vec3d& world) const;
  // Pixel coordinates (u, v) and camera z `depth` -> world point (inverse of project).
  cv::Vec3d unproject(double u, double v, double depth) const;
  // The camera centre in world coordinates (-R^T t); for an orthographic camera, the
  // point of the image plane (z = 0) on the optical axis.
  cv::Vec3d center() const { return -(R.t() * t); }
  // Unit viewing direction (camera +z) in world coordinates.
  cv::Vec3d forward() const { return cv::Vec3d(R(2, 0), R(2, 1), R(2, 2)); }

  // Throws InvalidInput naming `subject` unless: size > 0, K finite with fx, fy > 0
  // and last row (0, 0, 1), K(1,0) = 0, R orthonormal (|R^T R - I| < 1e-4) with det +1, t finite.
  void check(const std::string& subject = "camera") const;
};

// A camera at `eye` looking at `target`; `up` (world) maps to the image's -y (up on
// screen). Throws InvalidArgument when eye == target or up is parallel to the view.
// K is left to the caller (identity here).
Camera lookAt(const cv::Vec3d& eye, const cv::Vec3d& target, const cv::Vec3d& up);

// JSON <-> Camera. cameraFromJson throws InvalidInput naming `subject` for missing
// or mistyped fields and for a camera that fails check().
Camera cameraFromJson(const nlohmann::json& j, const std::string& subject);
nlohmann::json cameraToJson(const Camera& camera);

// Reads a camera file (bad JSON, missing fields, bad values -> InvalidInput naming the file).
Camera readCamera(const fs::path& path);
// Writes a camera file atomically (check() first; 17 significant digits, so it round-trips).
void writeCamera(const fs::path& path, const Camera& camera);

}  // namespace retex::geom
