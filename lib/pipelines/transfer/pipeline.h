#pragma once
// The whole photo -> shape transfer (Wang et al. 2016 §4) for one photo, chaining the
// stages of this module (docs/transfer.md):
//   vision::objectMask (alpha, or a uniform background) -> camera (given, or vision::estimateView) ->
//   geom::rasterize -> extractPatches -> preparePatch -> registerPatches -> groupMaterials ->
//   geom::renderShadingBasis -> pairsFromRegistrations -> estimateIllumination ->
//   per group: trustableRegions + buildBaseTexture (inpaint, quilt) ->
//   per group: groupOrientation (texture up from the registered patches, RANSAC) ->
//   geom::computeUvCharts (texels_per_unit = the rectification density, each part's group up) ->
//   atlas (each chart filled from its group's base texture, wrapping) -> export + renders.
//
// Output layout (issue 7, item 9), written into a temporary sibling of out_dir that is
// renamed onto out_dir at the end (a failed run leaves no partial out_dir):
//   shape.glb, shape.obj + shape.mtl + shape_<part>.png (the atlas, one copy per part:
//   io::exportObj writes one PNG per part material), textures/group_<k>.png,
//   textures/groups.json, illumination.json, shading.exr (R,G,B, NaN off S), camera.json,
//   renders/estimated_view.png, renders/novel_view.png, summary.json.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "geom/raster.h"
#include "geom/shading.h"
#include "io/mesh.h"
#include "pipelines/transfer/base_texture.h"
#include "pipelines/transfer/grouping.h"
#include "pipelines/transfer/illumination.h"
#include "pipelines/transfer/orientation.h"
#include "pipelines/transfer/patches.h"
#include "pipelines/transfer/register.h"
#include "vision/view.h"

namespace retex::transfer {

namespace fs = std::filesystem;

struct TransferOptions {
  int texture_size = 2048;          // side of every base texture (16..16384)
  cv::Vec3d up{0, 0, 1};            // mesh up direction: UV charts map it to +v (and the view search shows it up)
  double min_camera_overlap = 0.05; // the camera must put S on at least this fraction of the photo's object pixels
  double background_tolerance = 0.08; // uniform-background mask: border pixels within this (max |ΔRGB|) of their median are background
  std::uint64_t seed = 0;
  vision::ViewEstimationOptions view;
  PatchOptions patches;
  RegistrationOptions registration;
  GroupingOptions grouping;
  geom::ShadingOptions shading;     // the basis (its light_distance, when 0, is replaced by light_distance_radii)
  double light_distance_radii = 4;  // basis lights are point lights this many bounding radii (half S's bounding-box diagonal) from its centre; 0 = directional (the paper's "far" lights). Measured, docs/transfer.md
  // Normals of the shading basis (S has none of its own in OBJ files without vn): "auto"
  // renders the basis with flat and with crease-angle normals (once when they coincide) and keeps the one whose
  // illumination energy is lower; "flat", "crease" (split at crease_angle_deg), "vertex"
  // (OpenMesh's vertex normals, the old rule).
  std::string basis_normals = "auto";
  double crease_angle_deg = 30;     // crease of S's corner normals for the raster maps (patches) and the "crease" basis (degrees, [0, 180]); -1: OpenMesh's vertex normals everywhere (the old rule)
  IlluminationOptions illumination;
  BaseTextureOptions base;          // base.size is replaced by texture_size
  OrientationOptions orientation;   // each group's texture up from its registered patches (else `up`)
  bool right_direction = true;      // mirror the charts of parts seen wound inward (inwardWoundParts); false: the winding decides
  std::string keep_intermediates;   // "" = none; else a folder for every stage's intermediate
  bool clean_output = false;        // a previous output folder is emptied, not merged into (StagedDir)
  nlohmann::json inputs;            // recorded in summary.json as "inputs" (file names)
  void check() const;               // throws InvalidArgument naming the field
};

// Per part of `mesh`: 1 when most of its pixels in `maps` (S rendered by `cam`) lie on
// faces whose winding normal points away from the camera (the part is wound inward, so a
// chart seen from its winding side is seen from inside), else 0 (also for unseen parts).
std::vector<char> inwardWoundParts(const io::Mesh& mesh, const geom::RasterMaps& maps, const geom::Camera& cam);

struct TransferResult {
  geom::Camera camera;
  bool camera_estimated = false;
  int patches = 0, groups = 0, registrations = 0, successes = 0;
  double texels_per_unit = 0;
  nlohmann::json summary;           // the summary.json written
};

// `photo`: RGB or RGBA float image in [0, 1] (sRGB); `camera`: the photo's camera or null
// (estimated). InvalidInput with subjects "image", "shape", "camera", "output" for bad
// input, before anything is written.
TransferResult runTransfer(cl::Context& ctx, const cv::Mat& photo, const io::Mesh& mesh, const geom::Camera* camera,
                           const TransferOptions& options, const fs::path& out_dir);

}  // namespace retex::transfer
