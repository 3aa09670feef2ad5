#pragma once
// Pieces shared by `retex transfer` (pipeline.h) and `retex propagate` (propagate.h):
// the per-part UV charts at a texel density that fits the atlas limit, the texture atlas
// filled from the material groups' base textures, and the summary helpers. (Their staged
// output folder is lib/core's StagedDir; the textured export and the novel-view /
// reframed cameras are lib/geom's, geom/textured_shape.h.)
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "geom/uv_charts.h"
#include "io/mesh.h"

namespace retex::transfer {

namespace fs = std::filesystem;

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

// [x, y, z] for summaries, and the device a run used ({name, platform, type}).
nlohmann::json vec3Json(const cv::Vec3d& v);
nlohmann::json deviceSummary(const cl::Context& ctx);

}  // namespace retex::transfer
