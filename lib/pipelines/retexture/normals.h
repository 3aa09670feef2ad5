#pragma once
// Stage 3: per-pixel unit normals of the ROI in the camera frame (x right, y down,
// z forward; a surface facing the camera has z < 0).
//  - shapeFromShading: the linear-time Lambertian estimate Textureshop (Fang & Hart 2004,
//    after Zelinka) uses and Guo et al. §3.2.1 adopt: the slant from the luminance
//    (cos θ = Y / Y_max, the brightest ROI pixel taken to face the light), the tilt from
//    the direction of the (smoothed) luminance gradient, the normal turned from the light
//    direction by θ towards -∇Y. One pass over the pixels. It assumes near-uniform albedo.
//  - readNormalMap: an EXR with channels X,Y,Z or R,G,B holding unit normals.
#include <string>

#include <opencv2/core.hpp>

namespace retex::retexture {

struct ShadingOptions {
  cv::Vec3d light{0, 0, -1};  // unit direction towards the light, camera frame (default: from the camera)
  double smooth_sigma = 2.0;  // Gaussian sigma (pixels) on the luminance before the gradient, >= 0
  double normal_sigma = 2.0;  // Gaussian sigma (pixels) on the normal field afterwards (within the ROI), >= 0
  double bright_percentile = 0.995;  // ROI luminance quantile taken as Y_max (albedo x light), 0.5..1
  double max_slant_deg = 80.0;        // slant is clamped to this (grazing pixels would give infinite stretch)
  void check() const;                 // throws InvalidArgument naming the field
};

// Normals (CV_32FC3) of `image`'s ROI pixels; (0, 0, -1) outside the ROI.
cv::Mat shapeFromShading(const cv::Mat& image, const cv::Mat& roi, const ShadingOptions& options = {});

// Reads a normal map EXR (channels X,Y,Z or R,G,B) of size `size`; vectors are
// renormalized and flipped to face the camera (z <= 0). Throws InvalidInput(subject) for
// a missing/corrupt file, other channels, another size, or a NaN/inf/zero vector inside `roi`.
cv::Mat readNormalMap(const std::string& path, cv::Size size, const cv::Mat& roi, const std::string& subject);

// Checks a normal field against `roi` (finite, non-zero inside) and renormalizes it in place.
void checkNormals(cv::Mat& normals, const cv::Mat& roi, const std::string& subject);

// Normals shown as colours ((n + 1) / 2), RGB float; gray outside the ROI.
cv::Mat normalPreview(const cv::Mat& normals, const cv::Mat& roi);

}  // namespace retex::retexture
