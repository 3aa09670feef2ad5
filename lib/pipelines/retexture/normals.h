#pragma once
// Stage 3: per-pixel unit normals of the ROI in the camera frame (x right, y down,
// z forward; a surface facing the camera has z < 0).
//  - shapeFromShading: the linear-time Lambertian estimate Textureshop (Fang & Hart 2004,
//    after Zelinka) uses and Guo et al. §3.2.1 adopt: the slant from the luminance
//    (cos θ = Y / Y_max, the brightest ROI pixel taken to face the light), the tilt from
//    the direction of the (smoothed) luminance gradient, the normal turned from the light
//    direction by θ towards -∇Y. One pass over the pixels. It assumes near-uniform albedo.
//    The light: given, or estimated (estimateLight) as the direction for which the normals
//    this estimate produces face the camera on average over the ROI — the mean of n_x and
//    n_y vanishes. A surface seen as a whole from the front (a cylinder, a garment, a vase)
//    satisfies that; for a wrong light the whole normal field turns by the light's error
//    (on a cylinder exactly: n(φ) comes out as n(φ + β − α) for a true light at α and a
//    light assumed at β), so the mean moves off the view direction and the search finds α.
//  - readNormalMap: an EXR with channels X,Y,Z or R,G,B holding unit normals.
#include <string>

#include <opencv2/core.hpp>

namespace retex::retexture {

struct ShadingOptions {
  bool estimate_light = true;  // estimate the light from the image (estimateLight); false: use `light`
  cv::Vec3d light{0, 0, -1};  // unit direction towards the light, camera frame (used when estimate_light is false)
  double max_light_slant_deg = 75;  // estimated lights lie within this angle of the view direction, 0..85
  double smooth_sigma = 2.0;  // Gaussian sigma (pixels) on the luminance before the gradient, >= 0
  double normal_sigma = 2.0;  // Gaussian sigma (pixels) on the normal field afterwards (within the ROI), >= 0
  double bright_percentile = 0.995;  // ROI luminance quantile taken as Y_max (albedo x light), 0.5..1
  double max_slant_deg = 80.0;        // slant is clamped to this (grazing pixels would give infinite stretch)
  void check() const;                 // throws InvalidArgument naming the field
};

// Normals (CV_32FC3) of `image`'s ROI pixels; (0, 0, -1) outside the ROI. `light_used`
// (optional) receives the light direction, given or estimated.
cv::Mat shapeFromShading(const cv::Mat& image, const cv::Mat& roi, const ShadingOptions& options = {},
                         cv::Vec3d* light_used = nullptr);

// The light direction (unit, z < 0) for which shapeFromShading's normals face the camera on
// average over the ROI: a coarse search over the hemisphere of directions within
// max_light_slant_deg (5° slant × 15° tilt steps), refined twice on finer grids around the best.
cv::Vec3d estimateLight(const cv::Mat& image, const cv::Mat& roi, const ShadingOptions& options = {});

// Reads a normal map EXR (channels X,Y,Z or R,G,B) of size `size`; vectors are
// renormalized and flipped to face the camera (z <= 0). Throws InvalidInput(subject) for
// a missing/corrupt file, other channels, another size, or a NaN/inf/zero vector inside `roi`.
cv::Mat readNormalMap(const std::string& path, cv::Size size, const cv::Mat& roi, const std::string& subject);

// Checks a normal field against `roi` (finite, non-zero inside) and renormalizes it in place.
void checkNormals(cv::Mat& normals, const cv::Mat& roi, const std::string& subject);

// Normals shown as colours ((n + 1) / 2), RGB float; gray outside the ROI.
cv::Mat normalPreview(const cv::Mat& normals, const cv::Mat& roi);

}  // namespace retex::retexture
