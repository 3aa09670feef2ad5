#pragma once
// Stage 6, between trust and quilting, of the photo -> shape transfer (Wang et al. 2016,
// §4.4): a larger exemplar for a material group whose planar patches are small.
//
// The paper rectifies planar patches only (η = 5°, ξ = 3%), so on a surface curved both
// ways (a sling backrest) every patch is small: on the ground-truth `red_chair` the largest
// is 33² photo pixels, about 1.5 periods of the burlap, and the quilt of such an exemplar
// cannot reproduce the texture's scale or lattice direction (docs/transfer.md). Planarity
// is what makes the two-triangle rectification exact; it is not needed when the surface is
// flattened by a near-isometric parameterization of S itself. So when the reference patch's
// shorter rectified side is below min_side texels:
//
//  1. Region: the faces of the reference's part whose centroid lies within the radius of an
//     exemplar_side² square (times 1.5, plus one edge length) of the reference's seed point
//     and whose normal is within normal_degrees of the seed's normal (same sign, so the
//     far side of a thin part is left out).
//  2. Flattening: geom::computeUvCharts on those faces (LSCM start, ARAP refinement, scaled
//     to the group's texel density, i.e. the patches' texels_per_unit), with the distortion
//     bounds max_distortion: a region that flattens worse is cut, and only the chart holding
//     the seed is used.
//  3. Frame: the exemplar's texel (x, y) maps to the chart point T_seed + R (x - E/2, y - E/2),
//     R the orthogonal polar factor of the chart's Jacobian at the seed face expressed in the
//     reference patch's (axis_x, axis_y). So the exemplar continues the reference patch's
//     rectified image (same axes, same density) and its up is still -axis_y of the reference
//     (what groupOrientation assumes).
//  4. Sampling: each texel's chart point -> its triangle (barycentric) -> 3D point -> photo
//     pixel by the camera (bilinear). A texel is kept when the pixel lies part_margin_px
//     inside the part's region of the photo (S's part map on the object mask, eroded: S is a
//     proxy, near a part's outline the photo may show its neighbour), S is visible there at
//     the point's depth (within depth_tolerance · depth), the face is seen at less than
//     max_view_degrees from its normal, and the photo resolves the texel at least
//     min_resolution x as finely as the reference (smaller singular value of texel -> pixel).
//  5. Crop: the largest hole-free square of kept texels (nearest the seed on ties), widened
//     side by side while hole-free up to an aspect of 2. The extension is used when its
//     shorter side exceeds the reference's by at least min_gain texels.
//
// Returns a Patch like a rectified one (image, mask, source map into the photo), so the
// illumination correction and the hole filling treat it exactly as a reference patch.
#include <opencv2/core.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include "io/mesh.h"
#include "pipelines/transfer/patches.h"

namespace retex::transfer {

struct ExemplarOptions {
  bool enabled = true;            // false: the reference patch is always the exemplar (the paper's rule)
  int min_side = 64;              // extend when the reference's shorter rectified side is below this (texels, >= 1)
  int exemplar_side = 128;        // side of the square sampled around the seed before cropping (texels, 16..1024)
  double normal_degrees = 30.0;   // region faces: normal within this of the seed's normal, (0, 90)
  double max_distortion = 0.05;   // computeUvCharts' angle and area distortion bounds for the flattening (> 0)
  double depth_tolerance = 0.02;  // a texel is visible when S's depth at its pixel is within this fraction of its depth (> 0)
  double max_view_degrees = 75.0; // faces seen more obliquely than this are not sampled, (0, 90)
  int part_margin_px = 5;         // sampled pixels must lie this far inside the part's region of the photo (S's part map on the object mask), >= 0
  double min_resolution = 0.9;    // texels the photo resolves less finely than this x the reference (smaller singular value of texel -> pixel) are dropped, >= 0 (0 = off)
  int min_gain = 8;               // use the extension only when its shorter side exceeds the reference's by this (texels, >= 0)
  void check() const;             // throws InvalidArgument naming the field
};

// What the base-texture stage needs to sample S's surface from the photo.
struct SurfaceView {
  const io::Mesh* mesh = nullptr;          // S
  const geom::RasterMaps* maps = nullptr;  // S rasterized under `camera` at the photo's size
  const geom::Camera* camera = nullptr;
  const cv::Mat* photo = nullptr;          // CV_32FC3, the values patches were rectified from
  const cv::Mat* mask = nullptr;           // CV_8UC1 object mask
  double texels_per_unit = 0;              // the patches' rectification density
  const cv::Mat* discontinuities = nullptr; // stationarity.h's discontinuityMap of maps / mask, shared by the groups (null: computed where needed)
  bool valid() const { return mesh && maps && camera && photo && mask && texels_per_unit > 0; }
};

struct ExtendedExemplar {
  bool used = false;            // the extension replaced the reference patch
  Patch patch;                  // image / mask / source of the crop (axes and density of the reference)
  int region_faces = 0;         // faces selected around the seed
  int chart_faces = 0;          // faces in the seed's chart
  double chart_angle_distortion = 0, chart_area_distortion = 0;  // of that chart
  cv::Size sampled;             // exemplar_side² before cropping
  int kept_texels = 0;          // texels of the square that sample the photo
  double reference_resolution = 0;  // median smaller singular value of the reference's texel -> photo map (pixels per texel)
  std::string reason;           // why it was not used (empty when used)
};

// The largest square of `known` (CV_8UC1) without a zero texel, nearest `centre` among the
// largest, then widened one row / column at a time while hole-free, up to an aspect of 2.
// Empty when `known` has no non-zero texel.
cv::Rect largestKnownRect(const cv::Mat& known, cv::Point2d centre);

// The extension of `reference` (a rectified patch of `surface`'s photo) through the mesh.
ExtendedExemplar extendExemplar(const Patch& reference, const SurfaceView& surface,
                                const ExemplarOptions& options = {});

}  // namespace retex::transfer
