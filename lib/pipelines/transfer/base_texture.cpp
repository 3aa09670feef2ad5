#include "pipelines/transfer/base_texture.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/log.h"
#include "pipelines/transfer/illumination.h"

namespace retex::transfer {

void BaseTextureOptions::check() const {
  RETEX_CHECK_ARG(size >= 16 && size <= 16384, "size", "base texture size must be 16..16384, got {}", size);
  RETEX_CHECK_ARG(min_shading > 0 && std::isfinite(min_shading), "min_shading", "must be > 0, got {}", min_shading);
  trust.check();
  inpaint.check();
  quilt.check();
}

cv::Mat patchReflectance(const Patch& patch, const cv::Mat& shading, double min_shading, cv::Mat& valid) {
  RETEX_CHECK_INPUT(!patch.image.empty() && patch.source.size() == patch.image.size(), "patch",
                    "patch is not rectified");
  RETEX_CHECK_INPUT(shading.type() == CV_32FC3, "shading", "shading must be CV_32FC3");
  cv::Mat map = patch.source.clone();
  cv::Mat s;
  cv::remap(shading, s, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar::all(std::numeric_limits<double>::quiet_NaN()));
  const cv::Mat lin = srgbToLinear(patch.image);
  // Mean shading over the usable texels (per channel).
  cv::Vec3d sum(0, 0, 0);
  double n = 0;
  valid = cv::Mat(patch.image.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < s.rows; ++y)
    for (int x = 0; x < s.cols; ++x) {
      if (!patch.mask.at<uchar>(y, x)) continue;
      const cv::Vec3f v = s.at<cv::Vec3f>(y, x);
      if (!(std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]))) continue;
      if (std::min({v[0], v[1], v[2]}) <= 0) continue;
      sum += cv::Vec3d(v[0], v[1], v[2]);
      n += 1;
    }
  cv::Mat r(patch.image.size(), CV_32FC3, cv::Scalar::all(0));
  if (n == 0) return r;
  const cv::Vec3d mean = sum / n;
  for (int y = 0; y < s.rows; ++y)
    for (int x = 0; x < s.cols; ++x) {
      if (!patch.mask.at<uchar>(y, x)) continue;
      const cv::Vec3f v = s.at<cv::Vec3f>(y, x);
      bool ok = true;
      cv::Vec3f out;
      for (int c = 0; c < 3; ++c) {
        const double sn = double(v[c]) / mean[c];
        if (!std::isfinite(sn) || sn < min_shading) {
          ok = false;
          break;
        }
        out[c] = float(std::clamp(double(lin.at<cv::Vec3f>(y, x)[c]) / sn, 0.0, 1.0));
      }
      if (!ok) continue;
      r.at<cv::Vec3f>(y, x) = out;
      valid.at<uchar>(y, x) = 255;
    }
  return linearToSrgb(r);
}

BaseTexture buildBaseTexture(cl::Context& ctx, const MaterialGroup& group, const std::vector<Patch>& patches,
                             const std::vector<PreparedPatch>& prepared, const cv::Mat& shading,
                             const BaseTextureOptions& options, std::uint64_t seed) {
  options.check();
  RETEX_CHECK_INPUT(patches.size() == prepared.size(), "patches", "patches and prepared patches differ in count");
  BaseTexture out;
  const cv::Size size(options.size, options.size);
  if (group.plain || group.patches.empty()) {
    out.plain = true;
    out.plain_color = group.plain_color;
    out.texture = cv::Mat(size, CV_32FC3, cv::Scalar(group.plain_color[0], group.plain_color[1], group.plain_color[2]));
    return out;
  }
  std::vector<PreparedPatch> members;
  std::vector<double> photo_pixels;
  for (int i : group.patches) {
    RETEX_CHECK_INPUT(i >= 0 && i < int(patches.size()), "group", "patch index {} out of range", i);
    members.push_back(prepared[size_t(i)]);
    photo_pixels.push_back(double(patches[size_t(i)].square.area()));
  }
  out.trust = trustableRegions(members, options.trust, photo_pixels);
  out.reference_patch = group.patches[size_t(out.trust.reference)];
  const Patch& ref = patches[size_t(out.reference_patch)];
  cv::Mat valid;
  out.reflectance = patchReflectance(ref, shading, options.min_shading, valid);
  if (!options.correct_illumination) out.reflectance = ref.image.clone();  // naive baseline: same holes, raw texels
  cv::Mat known = valid & out.trust.trusted;
  out.hole = known == 0;
  const int holes = cv::countNonZero(out.hole);
  out.hole_fraction = double(holes) / double(out.hole.total());
  out.exemplar = out.reflectance.clone();
  if (holes == int(out.hole.total())) {
    // Nothing usable: the photo's own texels of the patch stand in (shading left in).
    log().warn("material group with parts starting at {}: no trusted texel with usable shading; using the raw patch",
               group.parts.empty() ? -1 : group.parts[0]);
    out.exemplar = ref.image.clone();
    out.inpaint_fallback = true;
  } else if (holes > 0) {
    try {
      out.exemplar = inpaint(ctx, out.reflectance, out.hole, options.inpaint, seed).image;
    } catch (const InvalidInput& e) {
      log().warn("hole filling of a base texture fell back to the mean colour: {}", e.message());
      const cv::Scalar m = cv::mean(out.reflectance, known);
      out.exemplar.setTo(m, out.hole);
      out.inpaint_fallback = true;
    }
  }
  QuiltOptions q = options.quilt;
  q.seed = seed;
  const QuiltResult qr = quilt(ctx, out.exemplar, size, q);
  out.texture = qr.image;
  out.tiling_share = qr.tilingShare(out.exemplar.size());
  return out;
}

}  // namespace retex::transfer
