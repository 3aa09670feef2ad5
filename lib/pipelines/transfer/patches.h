#pragma once
// Stage 2 of the photo -> shape transfer (Wang et al. 2016, §4.1): geometry-guided patch
// extraction and rectification.
//
// Seeds: a grid x grid lattice over the bounding box of the photo's object mask; a seed
// must lie on the object and on S's render. From each seed a square grows one pixel ring
// at a time while every pixel of the new ring
//   - is inside the photo mask and covered by S, on the seed's part,
//   - has a normal within η (normal_degrees) of the seed's normal, and
//   - lies within ξ (depth_fraction) of the seed's tangent plane: |(X - X_seed)·n_seed| <=
//     ξ · depth_seed, X the pixel's surface point. (ξ is a fraction of the seed's depth;
//     measured from the seed's plane rather than as raw depth spread, so a slanted
//     plane is one patch while a depth jump or a fold ends it.)
// Squares of more than min_area pixels are kept, largest first; one whose square overlaps
// already kept squares by more than max_overlap of its area is dropped (deduplication,
// the first pruning step for registration, see docs/transfer.md).
//
// Rectification: the square's four corners are intersected with S (each corner ray meets
// the plane of the surface at the nearest covered pixel), giving a 3D quad split into two
// triangles (TL, TR, BR) and (TL, BR, BL). Triangle 1 is laid into the plane with TL at
// the origin and TR on +x, triangle 2 is unfolded about the shared edge TL-BR, so both
// keep their 3D edge lengths. The rectified texel grid has the same density
// (texels_per_unit texels per world unit) for every patch, so texel scale is known and
// equal across patches. Each texel is mapped back to the photo perspective-correctly
// (barycentric point of its triangle in 3D, projected by the camera) and sampled bilinearly.
#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "geom/camera.h"
#include "geom/raster.h"

namespace retex::transfer {

struct PatchOptions {
  int grid = 50;                 // seeds per side of the lattice over the mask's bounding box (>= 1)
  double normal_degrees = 5.0;   // η: largest normal deviation from the seed's normal, degrees, (0, 90)
  double depth_fraction = 0.03;  // ξ: largest distance from the seed's tangent plane as a fraction of the seed's depth, > 0
  int min_area = 400;            // squares of more than this many pixels are kept (>= 1)
  int max_side = 255;            // squares stop growing at this side (px, >= 3)
  double max_overlap = 0.5;      // drop a square overlapping kept (larger) ones by more than this fraction of its area, (0, 1]
  double texels_per_unit = 0;    // rectified texel density (texels per world unit); 0 = the median photo density of the patches
  int max_rectified_side = 512;  // rectified patches larger than this are rejected as too oblique (>= 8)
  void check() const;            // throws InvalidArgument naming the field
};

struct Patch {
  cv::Rect square;                   // the grown square in the photo
  cv::Point seed;                    // its seed pixel
  int part = -1;                     // S's part under every pixel of the square
  cv::Vec3d normal;                  // the seed's unit normal (mesh coordinates)
  std::array<cv::Vec3d, 4> corners;  // 3D corners TL, TR, BR, BL (mesh coordinates)
  std::array<cv::Point2d, 4> unfolded; // the same corners in the rectified plane (world units, TL at the origin)
  cv::Vec3d axis_x, axis_y;          // mesh-space directions of the rectified +x, +y (in triangle 1's plane)
  double area_world = 0;             // area of the two triangles (world units²)
  cv::Point2d origin;                // plane coordinates (world units) of the rectified image's texel (0, 0) corner
  cv::Mat image;                     // rectified CV_32FC3 (photo's values)
  cv::Mat mask;                      // CV_8UC1, 255 where the texel lies in a triangle and maps onto the object
  cv::Mat source;                    // CV_32FC2: photo coordinates (cv::remap convention) of each texel; -1 outside
};

struct PatchSet {
  std::vector<Patch> patches;     // kept patches, largest square first
  double texels_per_unit = 0;     // density of every rectified patch
  int seeds = 0;                  // seeds on the object and on S
  int grown = 0;                  // squares over min_area before deduplication
};

// `photo` CV_32FC3 RGB (the values that get rectified), `mask` CV_8UC1 object mask,
// `maps` S rasterized by `camera` at the photo's size (with attributes).
// InvalidInput when sizes disagree or the maps lack normals.
PatchSet extractPatches(const cv::Mat& photo, const cv::Mat& mask, const geom::RasterMaps& maps,
                        const geom::Camera& camera, const PatchOptions& options = {});

// Rectifies one square (the corner and sampling rules above) at `texels_per_unit`.
// Returns false (patch unchanged) when a corner misses S or the result would exceed
// max_side texels per side.
bool rectifyPatch(Patch& patch, const cv::Mat& photo, const cv::Mat& mask, const geom::RasterMaps& maps,
                  const geom::Camera& camera, double texels_per_unit, int max_side);

// Photo texel density of a square: sqrt(pixels / 3D area of its two triangles).
double photoDensity(const Patch& patch);

}  // namespace retex::transfer
