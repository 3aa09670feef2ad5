#pragma once
// Stage 6, before the reflectance, of the photo -> shape transfer: is the exemplar texture?
//
// A base texture is quilted from one exemplar (the reference patch or its extension through
// the mesh, exemplar.h), so whatever is in the exemplar repeats over the whole shape: a gap
// between a cushion and an arm, an occluding edge, a cast-shadow edge becomes short dark
// dashes everywhere. The paper's planar patches avoid most of it; a proxy that misfits the
// photo by a few pixels, and the extension's larger region, do not. So every exemplar is
// checked before it is used:
//
//  1. Discontinuities of S (discontinuityMap, on the photo grid): 4-neighbour pixels whose
//     depths differ by more than depth_jump of the nearer one (an occluding edge, a gap),
//     whose face normals differ by more than crease_degrees (a fold), whose parts differ,
//     S's silhouette and the photo's object outline; dilated by margin_px.
//  2. A texel is near a discontinuity when any of the four photo pixels its bilinear sample
//     reads lies in that map (through the patch's source map).
//  3. Homogeneity (mean_tolerance > 0): the local mean luminance of the exemplar's linear
//     texels (normalized Gaussian, σ = shorter side / 8) against its median; texels whose
//     local mean lies below (1 - tol) or above (1 + tol) × the median are not stationary
//     (a cast shadow, a dark gap the proxy does not model, a highlight).
//  4. The exemplar is cropped to the largest clean rectangle (largestKnownRect) when its
//     shorter side keeps at least min_keep of the exemplar's and min_side texels; otherwise
//     the contaminated texels become holes, filled by the completion like untrusted cells.
// groups.json records what was found and done ("stationarity").
#include <string>

#include <opencv2/core.hpp>

#include "geom/raster.h"
#include "pipelines/transfer/patches.h"

namespace retex::transfer {

struct StationarityOptions {
  bool enabled = true;          // false: exemplars are used as they come (the old rule)
  int margin_px = 3;            // texels reading photo pixels within this of a discontinuity of S are not texture (>= 0)
  double depth_jump = 0.02;     // neighbouring depths differing by more than this fraction of the nearer are a depth discontinuity (> 0)
  double crease_degrees = 40;   // neighbouring face normals differing by more than this are a fold, (0, 180]
  double mean_tolerance = 0.5;  // local-mean luminance outside [1 - tol, 1 + tol] x the median is not stationary, [0, 1); 0 = off
  double min_keep = 0.6;        // crop when the clean rectangle's shorter side keeps this fraction of the exemplar's, (0, 1]
  int min_side = 24;            // ... and at least this many texels (>= 1); else contaminated texels become holes
  void check() const;           // throws InvalidArgument naming the field
};

// CV_8UC1 on the photo grid, 255 within margin_px of a discontinuity of S (rule 1).
// `maps` S rasterized with attributes at the photo's size, `mask` the photo's object mask.
cv::Mat discontinuityMap(const geom::RasterMaps& maps, const cv::Mat& mask, const StationarityOptions& options = {});

struct StationarityCheck {
  cv::Mat contaminated;         // CV_8UC1 in the exemplar's texel grid, 255 where not texture (inside its mask)
  int near_discontinuity = 0;   // texels of the mask near a discontinuity (rule 2)
  int inhomogeneous = 0;        // texels of the mask failing the homogeneity test (rule 3), not near a discontinuity
  int texels = 0;               // texels in the exemplar's mask
  cv::Rect crop;                // the clean rectangle (the whole exemplar when clean)
  std::string action;           // "clean", "cropped" or "holes"
};

// Rules 2-4 on a rectified exemplar (image, mask, source map into the photo).
StationarityCheck checkStationarity(const Patch& exemplar, const cv::Mat& discontinuities,
                                    const StationarityOptions& options = {});

// The patch restricted to `rect` of its texel grid (image, mask, source; origin moved).
Patch cropPatch(const Patch& patch, const cv::Rect& rect, double texels_per_unit);

}  // namespace retex::transfer
