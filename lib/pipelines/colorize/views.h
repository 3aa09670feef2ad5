#pragma once
// View-based colorization (Liu et al. 2017 §3.2): images of the mesh from six views, each
// synthesized from the photo's reflectance with the matched regions as guides.
//
// Views (all square, synthesis_size², the same framing: the bounding sphere grown by
// `margin` fits the fov): the estimated view (the direction the photo's camera sees the mesh
// from), the back view (that direction turned 180° about up), and four extra views — top,
// bottom and the two sides (±90° about up).
// Guides: each render pixel's segment -> its matched region (Correspondence), the background
// its own label K; the source (the photo's reflectance around the object, scaled so the object
// has the size it has in the estimated view) carries its region labels, its background K (and
// the object's rim of source_erode px, whose colours are mixed with the background's).
// The estimated view keeps the photo's reflectance where the photo sees the surface and agrees
// (photo_known: photoKnownMask, a depth test against the photo's raster) and is completed
// elsewhere as the extra views are (below); without photo_known it is synthesized whole, as
// the back view always is, by guided texture optimization (synthesizeTexture); a synthesized
// pixel is trusted when its final match lies in a source pixel of its own label. The extra views first take the colour of every pixel a done view sees well and
// trusts (visible there by depth, |cos| >= known_cos; the best such view); the rest of the
// object is completed by guided inpainting (lib/synth inpaint with InpaintGuides) from the
// view's own known pixels; when a hole region has fewer than min_known_pixels known pixels of
// its label in the view, the hole takes instead a guided synthesis (synthesizeTexture) of the
// whole view from the photo's reflectance (guided completion from the photo as source gave
// the background's colour on the chair test's bottom view).
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "geom/raster.h"
#include "io/mesh.h"
#include "synth/inpaint.h"
#include "synth/optimize.h"

namespace retex::colorize {

struct ViewSynthesisOptions {
  int synthesis_size = 512;       // side (px) of every view's synthesized image (64..4096)
  double fov_degrees = 30.0;      // field of view of the six views, (0, 170)
  double margin = 0.05;           // bounding sphere grown by this fraction fits the view (>= 0)
  double known_cos = 0.35;        // extra views: pixels a done view sees at |cos| >= this are known (0..1)
  int min_known_pixels = 200;     // extra views: fewer known pixels of a hole's region -> complete from the photo (>= 0)
  bool extra_views = true;        // synthesize the top, bottom and side views (false: estimated and back only)
  int source_erode = 2;           // source object pixels within this many px of the background count as background (their
                                  // colours mix in the background's), 0..16; per region at most as far as keeps source_keep of it
  double source_keep = 0.5;       // a region's rim erosion stops short of leaving it fewer than this share of its pixels (thin
                                  // wood frames keep their source pixels), [0, 1]
  bool photo_known = true;        // estimated view: pixels the photo sees and agrees on (photoKnownMask) keep the photo's
                                  // reflectance; only the rest is completed (false: the whole view synthesized, the paper's reading)
  int photo_margin = 1;           // photo px: photo-known pixels lie at least this far inside the silhouette and their region, 0..16
  bool periodic = true;           // completions start from the lattice shifts of a repeating surrounding (inpaint periodic_start)
  OptimizeOptions optimize;       // guided texture optimization (estimated and back views); guide_weight 3e4 per label step here
  InpaintOptions inpaint;         // guided completion (extra views); guide_weight 1e6 per label step here (see below)
  void check() const;             // throws InvalidArgument naming the field
  // The guide weights: a region label must win over colour. The weights here are per squared
  // one-label step; the synthesis sees the labels scaled to k/K (two labels one apart differ
  // by 1/K² squared), so synthesizeViews multiplies both by K². Two colours differ by up to
  // ~10^4 Lab² per pixel, so 3e4 per label step keeps every patch in its region (before the
  // K² scaling a K = 3 photo's label step weighed 3e4/9 ≈ 3300 per pixel, less than a
  // colour's: the chair test's back and bottom views took the background's white for the
  // seat). The completion starts from a smooth (Telea) guess that knows nothing of the
  // labels, so it keeps the larger weight (measured on the chair test before the scaling:
  // bottom view 1e6 all of the seat's colour, 3000 the wrong region's).
  ViewSynthesisOptions() {
    optimize.guide_weight = 3e4f;
    inpaint.guide_weight = 1e6f;
  }
};

// The photo pixels the estimated view may copy (CV_8UC1, photo size): object pixels whose
// image region equals the region their rendered segment was matched to (`segment_map` the
// proxy's segments rendered by the photo's camera, -1 background), at least `margin` px
// (chessboard) from any pixel that is not such a pixel of the same region (so away from the
// silhouette, from the region borders and from where the proxy's render and the photo disagree).
cv::Mat photoKnownMask(const cv::Mat& regions, const cv::Mat& segment_map, const std::vector<int>& segment_region, int margin);

// The photo's region labels with every region no segment was matched to ("unclaimed": a
// pattern's second colour, e.g. the grout between tiles, or a shadow) absorbed by the segment
// the pixel renders to (its pixels take that segment's region; left as they are where the
// proxy's render shows background): such a region is part of the texture of the component it
// lies in, so the source keeps the whole pattern under one label.
cv::Mat absorbUnclaimedRegions(const cv::Mat& regions, const cv::Mat& segment_map, const std::vector<int>& segment_region);

// The source labels with each region's rim (pixels within e px of the background, label K)
// set to K, e the largest erosion <= `erode` that keeps >= `keep` of the region's pixels.
cv::Mat erodeSourceLabels(const cv::Mat& labels, int K, int erode, double keep);

struct SynthesizedView {
  std::string name;        // "estimated", "back", "top", "bottom", "left", "right"
  geom::Camera camera;     // synthesis_size² camera
  geom::RasterMaps maps;   // its raster (face, depth, normals)
  cv::Mat guide;           // CV_32SC1 region label per pixel (K = background)
  cv::Mat image;           // CV_32FC3 RGB, the synthesized view
  cv::Mat known;           // CV_8UC1 pixels taken from the photo (estimated view) or from earlier views (extra views);
                           // empty for a view synthesized whole (the back view)
  cv::Mat trusted;         // CV_8UC1: object pixels whose colour came from a patch of their own region (the match's
                           // source label equals the guide; known pixels inherit their view's) - projection prefers these
  double guide_fidelity = 0;  // estimated / back: fraction of the object's pixels whose source patch has their label
};

// The six cameras (estimated, back, top, bottom, left, right) around the mesh.
std::vector<geom::Camera> colorizationCameras(const io::Mesh& mesh, const geom::Camera& estimated, const cv::Vec3d& up,
                                              const ViewSynthesisOptions& options);

// `reflectance` CV_32FC3 (photo size), `regions` CV_32SC1 photo labels (-1 background),
// `region_count` K, `segment_region` per segment id its region, `estimated` the photo's camera;
// `photo_known` (photoKnownMask, photo size) or empty: the photo pixels the estimated view keeps
// (with options.photo_known).
std::vector<SynthesizedView> synthesizeViews(cl::Context& ctx, const io::Mesh& mesh, const geom::Camera& estimated,
                                             const cv::Vec3d& up, const cv::Mat& reflectance, const cv::Mat& regions,
                                             int region_count, const std::vector<int>& segment_region,
                                             const ViewSynthesisOptions& options, std::uint64_t seed,
                                             const cv::Mat& photo_known = {});

}  // namespace retex::colorize
