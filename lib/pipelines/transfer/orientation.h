#pragma once
// Stage 7 of the photo -> shape transfer (Wang et al. 2016, §4.4): how each material
// group's texture is oriented against the mesh's up, from the patches' registrations.
//
// The base texture is the reference patch's rectified reflectance, so its up (image row 0
// at the top) is -axis_y of the reference patch in 3D. Every patch registered onto the
// reference (TrustResult::registrations, b onto a = reference, a rigid map b -> a with
// rotation θ) carries the same texture: its texture up in its own rectified frame is
// R(-θ)(0, -1) = (-sin θ, -cos θ), i.e. -sin θ axis_x - cos θ axis_y in 3D. On each such
// patch the direction the UV charts map to +v (the mesh's up projected into the patch
// plane, or the forward direction where the plane is within 15° of perpendicular to up, as
// geom::computeUvCharts does) is compared with that texture up: α_i = the signed angle from
// the chart direction to the texture up about the patch's camera-facing normal. Patches of
// the two kinds vote separately (on a seat the forward convention and the photo's "away
// from the camera" can differ by 180° while the back agrees with up): an area-weighted
// RANSAC over each kind's α_i (every α_i a hypothesis, inliers within inlier_deg = 20°,
// refined by the inliers' circular mean) gives the group's dominant rotation for faces
// that map up and for faces that map forward; the charts of the group's parts are turned
// by them (geom::UvChartOptions::part_rotation_deg / part_forward_rotation_deg), so the
// pattern runs on S the way it runs in the photo. A kind's rotation is used only when its
// inliers hold at least min_inlier_fraction of its area, else it is 0 (the mesh's
// convention). A kind without voters continues the other across a fold: the back's up runs
// on as "backwards" (-forward) on a seat, so it takes the other kind's rotation + 180°
// (source "continued").
//
// Not built: the paper's right-direction flip by registration score. Rectified patches have
// axis_x = image right and axis_y = image down, and charts keep a consistent winding, so the
// texture is not mirrored on charts whose faces are wound outward; a chart wound inward
// would show it mirrored.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "geom/uv_charts.h"
#include "pipelines/transfer/base_texture.h"
#include "pipelines/transfer/grouping.h"
#include "pipelines/transfer/patches.h"

namespace retex::transfer {

struct OrientationOptions {
  double inlier_deg = 20.0;          // RANSAC inlier angle (0, 90]
  double min_inlier_fraction = 0.5;  // inlier share of the voting area needed to use the patches' rotation, [0, 1]
  bool enabled = true;               // false: every group keeps α = 0 (the mesh's up)
  void check() const;                // throws InvalidArgument naming the field
};

struct KindRotation {
  double rotation_deg = 0;           // α: the texture's up lies this far counter-clockwise from the chart direction
  std::string source = "mesh";       // "patches" (α from the registrations), "continued" (from the other kind) or "mesh" (α = 0)
  int voters = 0, inliers = 0;
  double inlier_area_fraction = 0;
  std::vector<double> patch_rotation_deg;  // α_i of every voter of this kind
};

struct GroupOrientation {
  KindRotation up;                   // faces that map the projected up
  KindRotation forward;              // faces nearly perpendicular to up (they map forward)
  int voters = 0;                    // patches with a known rotation to the reference (the reference included)
};

// One patch's texture up in 3D: `theta` is the rotation (radians) of the registration of
// this patch onto the reference (0 for the reference itself).
cv::Vec3d patchTextureUp(const Patch& patch, double theta);

// α_i of one patch: the signed angle (degrees, counter-clockwise about the patch's
// camera-facing normal) from the direction the charts built with `charts` map to +v there
// (its up, or its forward on planes within up_fallback_deg of perpendicular to up) to the
// patch's texture up; `uses_forward` says which kind the patch is.
double patchTextureRotationDeg(const Patch& patch, double theta, const geom::UvChartOptions& charts,
                               bool* uses_forward = nullptr);

// `charts`: the options the group's UV charts are built with (their up, forward and
// fallback angle decide what each α is measured against).
GroupOrientation groupOrientation(const MaterialGroup& group, const std::vector<Patch>& patches,
                                  const BaseTexture& texture, const geom::UvChartOptions& charts,
                                  const OrientationOptions& options = {});

}  // namespace retex::transfer
