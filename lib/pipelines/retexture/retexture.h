#pragma once
// Image retexturing (Guo et al., "Mesh-guided optimized retexturing for image and video",
// TVCG 2008, §3): ROI -> feature mesh -> normals -> stretch-based parameterization ->
// Poisson refinement -> per-pixel texture-coordinate field -> texture + lighting transfer.
// The field is texture-independent: compute it once, apply any texture (applyTexture).
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "pipelines/retexture/lighting.h"
#include "pipelines/retexture/mesh.h"
#include "pipelines/retexture/normals.h"
#include "pipelines/retexture/parameterize.h"
#include "pipelines/retexture/plane.h"
#include "pipelines/retexture/poisson.h"
#include "pipelines/retexture/roi.h"
#include "pipelines/retexture/uv_field.h"

namespace retex::retexture {

struct RetextureOptions {
  MeshOptions mesh;                // §3.1 mesh generation
  ShadingOptions shading;          // shape-from-shading (used when no normal map is given)
  ParameterizeOptions parameterize;  // §3.2 stretch-based parameterization
  PoissonSolveOptions poisson;     // §3.3 refinement solve
  bool refine = true;              // false: the field is the mesh interpolation only (no Poisson step)
  double texture_scale = 1.0;      // texture magnification: one texture pixel covers this many field units, > 0
  double luminance_mix = 0.9;      // m of §3.4: Y = (1 - m) Y_texture + m Y_image, 0..1
  std::optional<PlaneQuadOptions> quad;  // a rectangle on a planar surface: the field is its exact homography (plane.h)
  std::function<void()> on_stage;  // called after each stage of computeUvField (kUvFieldStages of them; progress)
  void check() const;              // throws InvalidArgument naming the field
};

// Stages computeUvField reports through on_stage: mesh, normals, parameterize and the
// Poisson setup + solve (refine) or the interpolation.
inline int uvFieldStages(bool refine) { return refine ? 5 : 4; }

struct UvFieldResult {
  cv::Mat field;                     // CV_32FC2 (u, v), NaN outside the solved domain
  cv::Mat normals;                   // CV_32FC3 normals used
  std::optional<cv::Vec3d> light;    // shape-from-shading's light direction (given or estimated); none with other normals
  RoiMesh mesh;                      // the feature mesh (split along the occlusion polylines, §5.1)
  std::vector<cv::Point2d> mesh_uv;  // parameterized node coordinates (texture pixels)
  ParameterizeReport parameterize;
  PoissonSolveReport poisson;
  int cut_edges = 0;                 // mesh edges on occlusion polylines
  int virtual_points = 0;            // vertices duplicated along them
  std::vector<int> occlusion_points;  // virtual points per occlusion (0: it cuts nothing)
  double coverage = 0;               // fraction of ROI pixels with a finite field
  std::optional<PlaneMapping> plane;  // with options.quad: the plane's homography, focal length, aspect
  std::map<std::string, double> timings_ms;  // per stage
};

// Computes the texture-coordinate field of `roi` (CV_8UC1) in `image` (CV_32FC3 RGB).
// `normals`: CV_32FC3 camera-frame unit normals, or empty for shape-from-shading.
// `roi_subject` names the ROI's flag/file in InvalidInput errors ("ROI too small to mesh").
// With options.parameterize.occlusions the polylines are also mesh constraints, the mesh is
// cut along them, and the Poisson domain loses the pixels right of each polyline that have
// a 4-neighbour on its left (they take the mesh interpolation), so the field jumps across them.
// With options.quad the surface is a plane: normals (when not given) are the plane's, the mesh
// nodes and every ROI pixel take the quad's homography (no stretch minimisation or Poisson
// step: the homography is exact), and r.plane reports it; quad and occlusions exclude each other.
UvFieldResult computeUvField(cl::Context& ctx, const cv::Mat& image, const cv::Mat& roi, const cv::Mat& normals,
                             const RetextureOptions& options, const std::string& roi_subject = "--mask");

// The same on a mesh the caller built (no buildMesh: e.g. a video key frame's tracked copy of
// another key frame's mesh, §4); every triangle must have a positive signed area. The stages
// after the mesh are computeUvField's (normals, parameterize with options.parameterize.pinned,
// Poisson refinement on `roi`); on_stage is called for them only (uvFieldStages - 1 times).
// Occlusions and quads need their own mesh stage: options with them are InvalidArgument here.
UvFieldResult computeUvFieldOnMesh(cl::Context& ctx, const cv::Mat& image, const cv::Mat& roi, const cv::Mat& normals,
                                   const RoiMesh& mesh, const RetextureOptions& options);

// The retextured photo: `texture` (CV_32FC3) sampled through `field` at 1/texture_scale,
// lighting transferred with luminance_mix, the photo unchanged where the field is NaN.
cv::Mat applyTexture(cl::Context& ctx, const cv::Mat& image, const cv::Mat& field, const cv::Mat& texture,
                     const RetextureOptions& options);

}  // namespace retex::retexture
