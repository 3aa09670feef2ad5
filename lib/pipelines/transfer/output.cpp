#include "pipelines/transfer/output.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "core/log.h"

namespace retex::transfer {

geom::UvAtlas chartsThatFit(io::Mesh& mesh, geom::UvChartOptions options) {
  for (bool warned = false;;) {
    try {
      return geom::computeUvCharts(mesh, options);
    } catch (const InvalidArgument& e) {
      if (e.subject() != "texels_per_unit" || options.texels_per_unit < 1) throw;
      if (!warned)
        log().warn("UV atlas at {:.1f} texels per unit exceeds {} texels; lowering the density",
                   options.texels_per_unit, options.max_atlas_size);
      warned = true;
      options.texels_per_unit *= 0.5;
    }
  }
}

cv::Mat buildAtlas(const geom::UvAtlas& atlas, const std::vector<int>& group_of_part,
                   const std::vector<cv::Mat>& textures, int margin) {
  cv::Mat out(std::max(1, atlas.height), std::max(1, atlas.width), CV_32FC3, cv::Scalar::all(0.5));
  for (const geom::UvChart& c : atlas.charts) {
    const cv::Mat& tex = textures.at(size_t(group_of_part.at(size_t(c.part))));
    const int N = tex.cols, M = tex.rows;
    for (int y = std::max(0, c.y - margin); y < std::min(atlas.height, c.y + c.height + margin); ++y)
      for (int x = std::max(0, c.x - margin); x < std::min(atlas.width, c.x + c.width + margin); ++x) {
        int tx = (x - c.x) % N, ty = (y - c.y) % M;
        if (tx < 0) tx += N;
        if (ty < 0) ty += M;
        out.at<cv::Vec3f>(atlas.height - 1 - y, x) = tex.at<cv::Vec3f>(M - 1 - ty, tx);
      }
  }
  return out;
}

cv::Mat renderFactor(const cv::Mat& shading) {
  cv::Mat gray(shading.size(), CV_32FC1, cv::Scalar(0));
  double sum = 0, n = 0;
  for (int y = 0; y < shading.rows; ++y)
    for (int x = 0; x < shading.cols; ++x) {
      const cv::Vec3f s = shading.at<cv::Vec3f>(y, x);
      const float g = 0.2126f * s[0] + 0.7152f * s[1] + 0.0722f * s[2];
      if (std::isfinite(g) && g > 0) {
        gray.at<float>(y, x) = g;
        sum += g;
        n += 1;
      }
    }
  if (n > 0) gray *= 1.0 / (sum / n);
  cv::Mat f;
  cv::pow(cv::max(gray, 0.0), 1.0 / 2.2, f);
  return f;
}

nlohmann::json vec3Json(const cv::Vec3d& v) { return nlohmann::json::array({v[0], v[1], v[2]}); }

nlohmann::json deviceSummary(const cl::Context& ctx) {
  return {{"name", ctx.info().name}, {"platform", ctx.info().platform_name}, {"type", ctx.info().type}};
}

}  // namespace retex::transfer
