#pragma once
// Planes in perspective (issue 22 item 13): a quad on a planar surface -> the texture-coordinate
// field as an exact homography.
//
// Shape from shading cannot see a plane's tilt (a uniformly lit plane has uniform shading), and
// the stretch-based parameterization measures edge lengths orthographically, so a receding
// plane gets the new texture without foreshortening. A user who marks four corners of a
// rectangle on the surface (`--quad`) gives the projective frame of the plane. The mapping from
// image pixels to surface coordinates of a plane seen by a pinhole camera is a homography, so
// the field is that homography evaluated at every ROI pixel — exact, with nothing left for the
// parameterization or the Poisson step to improve (either would only add the orthographic
// approximation's error back). The mesh nodes take the same coordinates (previews, and the
// seeds a video tracker carries from frame to frame).
//
// The quad fixes the homography up to the rectangle's aspect ratio (width : height on the
// surface), which the image alone does not give unless the camera is known:
//  - camera: square pixels, principal point at the image centre c, focal length f;
//  - the quad's two vanishing points v1 (of edges 0-1 and 3-2) and v2 (of edges 0-3 and 1-2)
//    see orthogonal directions, so with both finite (K⁻¹v1)·(K⁻¹v2) = 0 gives
//    f² = -(v1 - c)·(v2 - c) (the classic calibration from a rectangle); when this is not
//    positive or a vanishing point is at infinity (an edge pair is parallel in the image), f
//    is not observable and `default_focal_factor` × max(width, height) is used (a normal lens);
//    `focal` overrides both;
//  - the plane's normal is n = Kᵀ l with l = v1 × v2 the vanishing line (a fronto-parallel
//    plane when both are at infinity); the corners back-projected onto n·X = 1 give the
//    rectangle's sides on the surface, and aspect = mean(width) / mean(height) unless `aspect`
//    is given.
// The texture unit follows the rest of the pipeline (orthographic at the quad's centre): at the
// corners' centroid the least-stretched image direction maps one image pixel to one texture
// pixel; receding directions get more texture pixels per image pixel. Texture u runs along
// corner 0 -> 1, v along corner 0 -> 3, the origin at corner 0 (top-left, top-right,
// bottom-right, bottom-left of the texture).
#include <array>
#include <string>

#include <opencv2/core.hpp>

namespace retex::retexture {

struct PlaneQuadOptions {
  std::array<cv::Point2d, 4> corners{};  // image pixels: texture top-left, top-right, bottom-right, bottom-left
  double aspect = 0;                     // rectangle width / height on the surface; 0 = from the view
  double focal = 0;                      // camera focal length in pixels; 0 = from the vanishing points or the default
  double default_focal_factor = 1.2;     // f = this × max(image width, height) when f is not observable, > 0
  void check() const;                    // throws InvalidArgument naming the field
};

struct PlaneMapping {
  cv::Matx33d homography;       // image pixel (x, y, 1) -> texture pixel (u w, v w, w), w > 0 on the plane's visible side
  double focal = 0;             // focal length used (pixels)
  std::string focal_source;     // "given", "vanishing points" or "default"
  double aspect = 0;            // rectangle width / height used
  std::string aspect_source;    // "given" or "view"
  cv::Vec3d normal;             // camera-frame unit plane normal facing the camera (z < 0; x right, y down)
  double tilt_deg = 0;          // angle between the normal and the optical axis
  cv::Size2d texture_size;      // the rectangle's size in texture pixels
};

// The plane through the quad. `image_size` gives the principal point (its centre) and the default
// focal length. Bad corners (not convex, or degenerate) raise
// InvalidInput with `subject` (the flag).
PlaneMapping planeFromQuad(const PlaneQuadOptions& options, cv::Size image_size, const std::string& subject);

// Texture coordinates of image pixel p (NaN beyond the plane's horizon).
cv::Point2d planeUv(const PlaneMapping& plane, const cv::Point2d& p);

// The CV_32FC2 field of `roi` (CV_8UC1): planeUv at every ROI pixel, NaN elsewhere.
cv::Mat planeField(const PlaneMapping& plane, const cv::Mat& roi);

// The filled quad as a CV_8UC1 mask of `size` (the ROI when no mask is given).
cv::Mat quadMask(const std::array<cv::Point2d, 4>& corners, cv::Size size);

// "x1,y1,x2,y2,x3,y3,x4,y4" -> the four corners (InvalidInput naming `subject` otherwise).
std::array<cv::Point2d, 4> parseQuad(const std::string& text, const std::string& subject);

}  // namespace retex::retexture
