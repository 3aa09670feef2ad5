#pragma once
// Shading basis (Wang et al. 2016, §4.3): linear Lambertian shading images of a mesh seen
// by a camera, one per light, with cast shadows from shadow maps rendered by the same
// rasterizer (lib/geom/raster.h) and optional ambient occlusion.
//
// Rules (the kernels, kernels/geom/shade.cl, and the twin ref::renderShadingBasis share them):
//  - The camera view is rasterized once (attributes on). For a covered pixel, P is the world
//    point where the pixel-centre ray meets the winning triangle (from the depth map), N the
//    interpolated unit normal and F the unit face normal, both flipped (independently) to face
//    the camera: flipped when dot(X, V) < 0 with V = C - P for a pinhole camera (C its centre)
//    and V = -forward for an orthographic one. Real meshes have inconsistent winding, so the
//    side the camera sees is the lit side; a surface seen from the back is shaded as its front.
//  - Light k (directions from wangLightDirections): directional (light_distance = 0, the
//    default: the paper's lights are "far" point lights on a sphere around the object, and a
//    directional light is their limit) with L = dir_k, or a point light at
//    centre + light_distance * dir_k (centre = bounding-box centre, world units, must lie
//    outside the bounding sphere) with L = normalize(light - P).
//    shading = max(0, dot(N, L)) * visibility * ao.
//  - visibility (options.shadows): a shadow map of the mesh as seen from the light
//    (orthographic along -dir for a directional light, framing the bounding sphere; pinhole
//    from the light position framing the bounding sphere for a point light), depth only,
//    shadow_map_size². P projects to (u, v, z_l) in the light camera; the texel is
//    (floor(u), floor(v)); P is lit when z_l - bias <= map depth, with the slope-scaled bias
//        bias = texel_size * (shadow_bias + shadow_slope_bias * min(tan(theta), 10)),
//    theta = angle between F and L (|dot(F, L)|, floored at 1e-3), texel_size = 1 / f_l
//    (orthographic) or z_l / f_l (pinhole) in world units. Outside the map: lit.
//  - ao (options.ambient_occlusion): the cosine-weighted visible fraction over ao_directions
//    directions d (wangLightDirections(ao_directions), a uniform spiral over the sphere):
//    sum over d with dot(N, d) > 0 of dot(N, d) * visibility_d / sum of dot(N, d); 1 where
//    no direction faces N. Visibility as above with an orthographic shadow map per direction.
//  - Pixels the mesh does not cover are 0 in every image; coverage is 255 where covered.
//  - black[k]: every covered pixel of image k is 0 (e.g. a light exactly behind the visible
//    side, or fully shadowed); renderShadingBasis logs one warning listing the black lights.
#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "geom/raster.h"
#include "io/mesh.h"

namespace retex::geom {

namespace detail {
// The light setup shared by the wrapper and the twin.
struct LightRig {
  cv::Vec3d center;  // bounding-box centre of the mesh
  double radius = 0; // half the bounding-box diagonal
};
}  // namespace detail

// The n light directions of Wang et al. 2016 §4.3, unit vectors in mesh coordinates:
// k = 1..n, u = asin(1 - (2k-1)/n), v = u*sqrt(n*pi), dir = (cos u cos v, cos u sin v, sin u).
// n >= 1, otherwise InvalidArgument("lights").
std::vector<cv::Vec3f> wangLightDirections(int n = 100);

struct ShadingOptions {
  int lights = 100;                // number of basis lights (1..10000)
  float light_distance = 0;        // 0: directional lights (default); > 0: point lights at centre + distance*dir (world units, outside the bounding sphere)
  bool shadows = true;             // cast shadows from shadow maps rendered by the rasterizer
  bool ambient_occlusion = false;  // multiply every image by the ambient occlusion
  int shadow_map_size = 1024;      // shadow-map side in texels (16..8192)
  int ao_directions = 64;          // directions of the ambient-occlusion estimate (1..4096)
  float shadow_bias = 1.0f;        // constant shadow bias, in shadow-map texels (>= 0)
  float shadow_slope_bias = 1.5f;  // slope-scaled bias, texels per unit tan(theta) (>= 0)
  // Called with (done, total) after each light (and each ambient-occlusion direction) is
  // rendered: progress. May throw (Interrupted), which stops the basis.
  std::function<void(std::size_t done, std::size_t total)> on_progress;
  void check() const;              // throws InvalidArgument naming the field
};

struct ShadingBasis {
  std::vector<cv::Mat> images;       // one CV_32FC1 linear shading image per light, camera size; 0 where the mesh is not hit
  std::vector<cv::Vec3f> directions; // light direction (directional) or position (point light) per image, mesh coordinates
  std::vector<bool> black;           // image is fully black over the covered pixels (flagged, warned)
  cv::Mat coverage;                  // CV_8UC1, 255 where the mesh covers the pixel
  cv::Mat ambient_occlusion;         // CV_32FC1 ao factor when options.ambient_occlusion (else empty)
  // Number of images flagged black.
  int blackCount() const;
};

// Renders the basis on the mesh's device. The mesh is uploaded once (DeviceMesh) and each
// light costs one depth-only rasterization (the shadow map) and one shading pass.
// Throws InvalidArgument for bad options (or a point light inside the bounding sphere).
ShadingBasis renderShadingBasis(cl::Context& ctx, const DeviceMesh& mesh, const Camera& camera,
                                const ShadingOptions& options = {});
ShadingBasis renderShadingBasis(cl::Context& ctx, const io::Mesh& mesh, const Camera& camera,
                                const ShadingOptions& options = {});

// The paper's gamma conversion of a linear image: clamp to [0, 1], then x^(1/gamma)
// (gamma > 0). Any channel count, CV_32F in and out.
cv::Mat toGamma(const cv::Mat& linear, float gamma = 2.2f);

// The shading of a pixel under a uniform "sky" of the basis lights: 4/n * sum of the images,
// clamped to [0, 1] (the mean of max(0, cos) over the sphere is 1/4, so an unoccluded pixel
// gets about 1). CV_32FC1.
cv::Mat skyShading(const ShadingBasis& basis);

// Scene extension (object insertion, Wang et al. 2016 §7.1; lib/pipelines/transfer/insert.h):
// faces that the lights see but the camera does not, lights placed around another box, and a
// subset of the basis lights. The rules above hold with these changes:
//  - the camera view is rasterized from the visible mesh only; every shadow map (lights and
//    ambient-occlusion directions) from the visible mesh and `shadow_casters` together, so a
//    caster darkens the visible mesh without ever covering a pixel;
//  - point lights sit at light_rig.center + light_distance * dir_k (default: the visible
//    mesh's box, the rule above);
//  - every shadow map frames shadow_frame's sphere (default: the bounding box of the visible
//    mesh and the casters together; with no casters that is the rule above);
//  - only the lights listed in `lights` are rendered, in that order: basis.images[i] and
//    basis.directions[i] belong to light lights[i]; or, when point_lights is given, one
//    point light at each of those positions (the shadow camera as for a point light).
// With a default ShadingScene the result is the one of the overloads above, bit for bit.
struct ShadingScene {
  const MeshCorners* shadow_casters = nullptr;   // faces in every shadow map but never seen by the camera (null or empty: none)
  std::optional<detail::LightRig> light_rig;     // where the point lights are placed (default: the visible mesh's bounding box)
  std::optional<detail::LightRig> shadow_frame;  // the sphere the shadow maps frame (default: visible mesh + casters)
  std::vector<int> lights;                       // 0-based indices into wangLightDirections(options.lights), each once; empty = all
  std::vector<cv::Vec3f> point_lights;           // explicit point lights (world positions) rendered instead of the basis lights (then `lights`, light_rig and light_distance are unused); empty = the basis lights
  void check(int basis_lights) const;            // throws InvalidArgument naming the field
};

// The basis of `mesh` (visible) with the scene extension above.
ShadingBasis renderShadingBasis(cl::Context& ctx, const DeviceMesh& mesh, const Camera& camera,
                                const ShadingOptions& options, const ShadingScene& scene);

namespace detail {
LightRig lightRig(const std::vector<float>& positions);  // 9 floats per face, as MeshCorners
// The corners of `a` followed by those of `b` (parts, normals and UVs kept; has_uvs of both).
MeshCorners concatCorners(const MeshCorners& a, const MeshCorners& b);
// Shadow-map camera for a directional light `dir` (orthographic) or a point light at `pos`.
Camera directionalShadowCamera(const LightRig& rig, const cv::Vec3f& dir, int size);
Camera pointShadowCamera(const LightRig& rig, const cv::Vec3f& pos, int size);
// Sets basis.black from images and coverage and logs the warning.
void flagBlack(ShadingBasis& basis);
}  // namespace detail

namespace ref {
// C++ twin: ref::rasterize for the view and the shadow maps, then the same float32 shading.
ShadingBasis renderShadingBasis(const MeshCorners& corners, const Camera& camera, const ShadingOptions& options = {});
ShadingBasis renderShadingBasis(const io::Mesh& mesh, const Camera& camera, const ShadingOptions& options = {});
// The scene extension's twin.
ShadingBasis renderShadingBasis(const MeshCorners& corners, const Camera& camera, const ShadingOptions& options,
                                const ShadingScene& scene);
}  // namespace ref

}  // namespace retex::geom
