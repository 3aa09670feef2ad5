#pragma once
// COLMAP's text model (cameras.txt, images.txt) as a source of cameras.
//
// cameras.txt: one camera per line, `CAMERA_ID MODEL WIDTH HEIGHT PARAMS...`; images.txt:
// two lines per image, `IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME` and its 2D points
// (`X Y POINT3D_ID` triples, possibly an empty line). Lines starting with '#' are comments.
// COLMAP's camera convention is the project's (camera.h): x right, y down, z forward,
// X_cam = R * X_world + t with R the rotation of the unit quaternion (QW, QX, QY, QZ), and
// the centre of the top-left pixel at (0.5, 0.5), so (cx, cy) carry over unchanged.
//
// Models: SIMPLE_PINHOLE (f, cx, cy), PINHOLE (fx, fy, cx, cy), and the radial / OpenCV
// models whose leading parameters are the same pinhole: SIMPLE_RADIAL (f, cx, cy, k),
// RADIAL (f, cx, cy, k1, k2), OPENCV (fx, fy, cx, cy, k1, k2, p1, p2), FULL_OPENCV
// (fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6). The retex camera has no distortion:
// non-zero distortion coefficients are ignored with a warning (the pinhole part is kept).
// Fisheye and other models (SIMPLE_RADIAL_FISHEYE, RADIAL_FISHEYE, OPENCV_FISHEYE, FOV,
// THIN_PRISM_FISHEYE) are refused: a pinhole is no approximation of them.
//
// Every malformed line (wrong token count, a non-number, a duplicate id, an unknown
// camera id, a missing 2D-points line at the end: a truncated file) throws InvalidInput
// naming the file, with the line number in the message.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "geom/camera.h"

namespace retex::geom {

namespace fs = std::filesystem;

struct ColmapCamera {
  long id = 0;                  // CAMERA_ID
  std::string model;            // e.g. "PINHOLE"
  int width = 0, height = 0;    // image size in pixels (1..16384)
  std::vector<double> params;   // the model's parameters, as many as it has
};

struct ColmapImage {
  long id = 0;                  // IMAGE_ID
  cv::Vec4d q{1, 0, 0, 0};      // world -> camera rotation, unit quaternion (w, x, y, z) as written
  cv::Vec3d t{0, 0, 0};         // world -> camera translation
  long camera_id = 0;           // CAMERA_ID of its camera in cameras.txt
  std::string name;             // image file name relative to COLMAP's image folder
};

// cameras.txt text -> cameras by id. `subject`: the file (error messages).
std::map<long, ColmapCamera> parseColmapCameras(std::string_view text, const std::string& subject);
// images.txt text -> images in file order. `subject`: the file (error messages).
std::vector<ColmapImage> parseColmapImages(std::string_view text, const std::string& subject);
// The retex camera of one image (K from its camera's model, R from the normalized
// quaternion, t). A distortion is warned about (not applied); a fisheye model, an unknown
// camera id or a zero quaternion throw InvalidInput naming `subject`.
Camera colmapCamera(const std::map<long, ColmapCamera>& cameras, const ColmapImage& image, const std::string& subject);

// Where a model is and which image to take.
struct ColmapSource {
  fs::path cameras;  // .../cameras.txt
  fs::path images;   // .../images.txt
  std::string image; // the image's NAME (or its file name without folders); "" = the only image
};

// `spec` as a --camera argument names a COLMAP text model when, after an optional
// "#NAME" suffix is taken off (unless the whole spec is an existing file), it is a
// folder (holding cameras.txt and images.txt) or a file ending in .txt (images.txt, or
// cameras.txt, with the other beside it); nullopt otherwise (a camera JSON file).
// `image` (from --camera-image) is used when there is no "#NAME" suffix; both is an
// InvalidInput naming `flag`.
std::optional<ColmapSource> colmapSource(const std::string& spec, const std::string& image, const std::string& flag);

// Reads both files and returns the camera of the chosen image. InvalidInput naming the
// file for a missing / corrupt / truncated file, and naming images.txt when the image is
// not in the model or when the model holds several images and none was chosen (the
// message lists some names).
Camera readColmapCamera(const ColmapSource& source);

}  // namespace retex::geom
