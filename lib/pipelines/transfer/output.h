#pragma once
// Pieces shared by `retex transfer` (pipeline.h) and `retex propagate` (propagate.h):
// the staged output folder, the per-part UV charts at a texel density that fits the atlas
// limit, the texture atlas filled from the material groups' base textures, and the
// textured exports and renders.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "core/fs.h"
#include "geom/camera.h"
#include "geom/uv_charts.h"
#include "io/mesh.h"

namespace retex::transfer {

namespace fs = std::filesystem;

// The staged output folder lives in lib/core (core/fs.h).


// geom::computeUvCharts at `texels_per_unit`; when the atlas would exceed the size limit
// the density is halved (with a warning) until it fits.
geom::UvAtlas chartsThatFit(io::Mesh& mesh, geom::UvChartOptions options);

// The atlas image: every chart's rectangle (plus `margin`) filled from the base texture
// of its part's group (`group_of_part[part]` indexes `textures`), wrapping, with the
// chart's +v along the texture's up (row 0 at the top). RGB CV_32FC3.
cv::Mat buildAtlas(const geom::UvAtlas& atlas, const std::vector<int>& group_of_part,
                   const std::vector<cv::Mat>& textures, int margin);

// Linear RGB shading -> the factor the textured renderer applies to the sRGB atlas
// (luminance, mean 1 over covered pixels, gamma 1/2.2). CV_32FC1.
cv::Mat renderFactor(const cv::Mat& shading);

// Writes dir/shape.obj (+ shape.mtl and the atlas PNG per part material; the mesh's frame) and
// dir/shape.glb (turned so that `up`, the mesh's up, is glTF's +Y).
void exportTexturedShape(const fs::path& dir, const io::Mesh& uv_mesh, const cv::Mat& atlas_image,
                         const cv::Vec3d& up);

// A camera for `mesh` that sees it from the side `reference` saw `reference_mesh` from:
// the same intrinsics and orientation, the eye at the same direction from the bounding-
// sphere centre and at a distance scaled by the two radii (so the mesh fills the frame as
// the reference did).
geom::Camera reframedCamera(const geom::Camera& reference, const io::Mesh& reference_mesh, const io::Mesh& mesh);

// The novel view both outputs render: turntable frame 3 of 8, 20° above the horizontal,
// around `up`, at width x height.
geom::Camera novelViewCamera(const io::Mesh& mesh, int width, int height, const cv::Vec3d& up);

// [x, y, z] for summaries, and the device a run used ({name, platform, type}).
nlohmann::json vec3Json(const cv::Vec3d& v);
nlohmann::json deviceSummary(const cl::Context& ctx);

}  // namespace retex::transfer
