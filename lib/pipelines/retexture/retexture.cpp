#include "pipelines/retexture/retexture.h"

#include <chrono>

#include "core/error.h"

namespace retex::retexture {

void RetextureOptions::check() const {
  mesh.check();
  shading.check();
  parameterize.check();
  poisson.check();
  RETEX_CHECK_ARG(texture_scale > 0 && texture_scale <= 1000, "texture_scale", "texture scale must be in (0, 1000], got {}",
                  texture_scale);
  RETEX_CHECK_ARG(luminance_mix >= 0 && luminance_mix <= 1, "luminance_mix", "luminance mix must be in [0, 1], got {}",
                  luminance_mix);
}

namespace {
struct Clock {
  std::chrono::steady_clock::time_point t = std::chrono::steady_clock::now();
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - t).count();
    t = now;
    return ms;
  }
};
}  // namespace

UvFieldResult computeUvField(cl::Context& ctx, const cv::Mat& image, const cv::Mat& roi, const cv::Mat& normals,
                             const RetextureOptions& options, const std::string& roi_subject) {
  options.check();
  RETEX_CHECK(image.type() == CV_32FC3, "computeUvField: image must be CV_32FC3");
  RETEX_CHECK(roi.type() == CV_8UC1 && roi.size() == image.size(), "computeUvField: roi must be CV_8UC1 of the image size");
  UvFieldResult r;
  Clock clock;
  r.mesh = buildMesh(image, roi, roi_subject, options.mesh);
  r.timings_ms["mesh"] = clock.lap();
  if (normals.empty()) {
    r.normals = shapeFromShading(image, roi, options.shading);
  } else {
    RETEX_CHECK(normals.type() == CV_32FC3 && normals.size() == image.size(),
                "computeUvField: normals must be CV_32FC3 of the image size");
    r.normals = normals.clone();
  }
  r.timings_ms["normals"] = clock.lap();
  const std::vector<double> lengths = edgeLengths(r.mesh, r.normals, options.parameterize);
  r.mesh_uv = parameterize(r.mesh, lengths, options.parameterize, &r.parameterize);
  r.timings_ms["parameterize"] = clock.lap();
  if (options.refine) {
    const cv::Mat offsets = textureOffsets(r.normals, options.parameterize.max_slant_deg);
    const UvProblem problem = buildUvProblem(roi, offsets, r.mesh, r.mesh_uv);
    r.timings_ms["poisson_setup"] = clock.lap();
    r.field = solveUv(ctx, problem, options.poisson, &r.poisson);
    r.timings_ms["poisson_solve"] = clock.lap();
  } else {
    r.field = interpolateMesh(r.mesh, r.mesh_uv, image.size());
    r.poisson.solver = "none";
    r.timings_ms["interpolate"] = clock.lap();
  }
  r.coverage = fieldCoverage(r.field, roi);
  return r;
}

cv::Mat applyTexture(cl::Context& ctx, const cv::Mat& image, const cv::Mat& field, const cv::Mat& texture,
                     const RetextureOptions& options) {
  options.check();
  RETEX_CHECK(field.size() == image.size(), "applyTexture: field and image differ in size");
  cv::Mat valid;
  const cv::Mat textured = sampleTexture(texture, field, options.texture_scale, &valid);
  return transferLighting(ctx, image, textured, valid, options.luminance_mix);
}

}  // namespace retex::retexture
