#pragma once
// Auto-colorization of a 3D model from one image (Liu et al. 2017), the whole chain, one
// function per stage in its own file:
//   1. the object mask (given, or vision::objectMask) and the camera (given, or
//      vision::estimateView, §2.1);
//   2. shading removal by L1 flattening (flatten.h, §2.2);
//   3. quad-tree patches and colour histograms (quadtree.h), ISOMAP to 1-D (isomap.h), the
//      smoothing of Eq. 2 and clustering into regions (regions.h), at analysis_side;
//   4. the mesh's segments (its parts, or the SDF segmentation of segment.h, made right after
//      the mask), region correspondence by CPD and voting
//      (correspondence.h, §3.1);
//   5. six guided views (views.h, §3.2), projected back onto per-part UV charts (project.h),
//      seams levelled (seams.h).
// docs/colorize.md lists every option with its default and why.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "io/mesh.h"
#include "pipelines/colorize/correspondence.h"
#include "pipelines/colorize/flatten.h"
#include "pipelines/colorize/isomap.h"
#include "pipelines/colorize/project.h"
#include "pipelines/colorize/quadtree.h"
#include "pipelines/colorize/regions.h"
#include "pipelines/colorize/seams.h"
#include "pipelines/colorize/segment.h"
#include "pipelines/colorize/views.h"
#include "vision/view.h"

namespace retex::colorize {

namespace fs = std::filesystem;

struct ColorizeOptions {
  cv::Vec3d up{0, 0, 1};                  // the mesh's up (also the view estimation's), non-zero
  vision::ViewEstimationOptions view;     // view estimation (its `up` is replaced by `up`); descriptor lambert here (measured better)
  ColorizeOptions() { view.descriptor = vision::ViewDescriptor::lambert; }
  bool second_opinion = true;             // estimated camera: also estimate with silhouette_edges; when the two differ by more
                                          // than second_opinion_degrees (a front/back confusion), keep the better silhouette IoU
  double second_opinion_degrees = 90;     // ... that angle, [0, 180]
  double background_tolerance = 0.08;     // objectMask's tolerance when no mask is given, (0, 1)
  int analysis_side = 256;                // longer side (px) of the object box during image analysis (32..2048)
  Segmentation segment = Segmentation::automatic;  // mesh segments: its parts when it has several, else sdf (segment.h)
  geom::SdfSegmentOptions sdf;            // the SDF segmentation (Shapira et al. 2008) when sdf is used
  FlattenOptions flatten;                 // shading removal
  bool region_shading = false;            // after the regions: the shading smoothed and normalized per region (applyRegionShading;
                                          // measured worse in ΔE00 on the ground-truth scenes, docs/colorize.md)
  bool synthesize_from_reflectance = true;  // the views take their texture from the reflectance (false: the photo as it is)
  bool absorb_unclaimed = true;           // image regions no segment was matched to join the segment they lie in, for the views
                                          // (absorbUnclaimedRegions: a pattern's second colour stays in its texture)
  bool project_photo = true;              // with views.photo_known: the photo's known pixels go onto the texels they see directly
                                          // (the photo's resolution), before the six views
  QuadTreeOptions quadtree;               // patches
  IsomapOptions isomap;                   // 1-D embedding
  RegionOptions regions;                  // Eq. 2 and clustering
  CorrespondenceOptions correspondence;   // CPD + voting
  ViewSynthesisOptions views;             // view synthesis
  ProjectionOptions projection;           // back-projection and atlas
  SeamOptions seams;                      // seam levelling
  std::uint64_t seed = 0;                 // every random choice
  nlohmann::json inputs;                  // recorded in summary.json as given
  void check() const;                     // throws InvalidArgument naming the field
};

struct ColorizeResult {
  cv::Mat mask;                       // CV_8UC1 photo object mask
  geom::Camera camera;                // the photo's camera (given or estimated)
  bool camera_estimated = false;
  vision::ViewEstimate view_estimate; // when estimated
  Flattening flattening;
  std::vector<Patch> patches;         // at the analysis size
  double analysis_scale = 1;          // analysis pixels per photo pixel
  ImageRegions regions;               // at the photo's size (field and labels)
  cv::Mat segment_map;                // CV_32SC1 the estimated view's segments (photo size)
  cv::Mat photo_known;                // CV_8UC1 the photo pixels the views keep (photoKnownMask, photo size)
  MeshSegments segments;              // the mesh segments used (parts, or the SDF segmentation)
  Correspondence correspondence;
  std::vector<SynthesizedView> views;
  Projection projection;              // uv mesh, atlas, texture
  SeamReport seams;
  nlohmann::json summary;             // summary.json contents (timings_ms per stage)
};

// Runs the chain. `photo` RGB(A) float/8-bit; `mask` CV_8UC1 of its size or empty (alpha, else
// a plain background); `camera` or nullptr (estimated). InvalidInput naming "image", "mask",
// "shape" or "camera" for bad inputs (no object, mesh without faces, size mismatches).
ColorizeResult colorizeShape(cl::Context& ctx, const cv::Mat& photo, const cv::Mat& mask, const io::Mesh& mesh,
                             const geom::Camera* camera, const ColorizeOptions& options);

// Checks what runColorize checks before any work (sizes, faces, camera size): InvalidInput.
void checkColorizeInputs(const cv::Mat& photo, const cv::Mat& mask, const io::Mesh& mesh, const geom::Camera* camera);

// Writes the outputs into `out_dir` (staged: all or nothing): shape.glb, shape.obj + MTL + PNG
// atlas, views/<name>.png, renders/estimated_view.png, renders/novel_view.png,
// segmentation.png, parts.png, summary.json; with `keep_dir` also the intermediates there
// (flattened image, shading, reflectance, region field, patches, view guides). The outputs
// are listed in result.summary["outputs"].
void writeColorizeOutputs(cl::Context& ctx, ColorizeResult& result, const ColorizeOptions& options,
                          const fs::path& out_dir, const fs::path& keep_dir = {});

// The naive baseline of the figures: the photo projected onto the mesh from `camera` (visible
// faces), every other texel the nearest seen colour.
Projection naiveProjection(cl::Context& ctx, const io::Mesh& mesh, const cv::Mat& photo, const geom::Camera& camera,
                           const cv::Vec3d& up, const ProjectionOptions& options);

}  // namespace retex::colorize
