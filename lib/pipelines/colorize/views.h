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
// has the size it has in the estimated view) carries its region labels, its background K.
// The estimated and the back view are synthesized by guided texture optimization
// (synthesizeTexture). The extra views first take the colour of every pixel a done view sees
// well (visible there by depth, |cos| >= known_cos; the best such view); the rest of the
// object is completed by guided inpainting (lib/synth inpaint with InpaintGuides) from the
// view's own known pixels, or from the photo's reflectance when a hole region has fewer
// than min_known_pixels known pixels of its label in the view.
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
  OptimizeOptions optimize;       // guided texture optimization (estimated and back views)
  InpaintOptions inpaint;         // guided completion (extra views)
  void check() const;             // throws InvalidArgument naming the field
};

struct SynthesizedView {
  std::string name;        // "estimated", "back", "top", "bottom", "left", "right"
  geom::Camera camera;     // synthesis_size² camera
  geom::RasterMaps maps;   // its raster (face, depth, normals)
  cv::Mat guide;           // CV_32SC1 region label per pixel (K = background)
  cv::Mat image;           // CV_32FC3 RGB, the synthesized view
  cv::Mat known;           // extra views: CV_8UC1 pixels taken from earlier views (empty for the first two)
  double guide_fidelity = 0;  // estimated / back: fraction of pixels whose source patch has their label
};

// The six cameras (estimated, back, top, bottom, left, right) around the mesh.
std::vector<geom::Camera> colorizationCameras(const io::Mesh& mesh, const geom::Camera& estimated, const cv::Vec3d& up,
                                              const ViewSynthesisOptions& options);

// `reflectance` CV_32FC3 (photo size), `regions` CV_32SC1 photo labels (-1 background),
// `region_count` K, `segment_region` per segment id its region, `estimated` the photo's camera.
std::vector<SynthesizedView> synthesizeViews(cl::Context& ctx, const io::Mesh& mesh, const geom::Camera& estimated,
                                             const cv::Vec3d& up, const cv::Mat& reflectance, const cv::Mat& regions,
                                             int region_count, const std::vector<int>& segment_region,
                                             const ViewSynthesisOptions& options, std::uint64_t seed);

}  // namespace retex::colorize
