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
  exemplar.check();
  stationarity.check();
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

double slowVariation(const cv::Mat& srgb, const cv::Mat& valid, double sigma) {
  RETEX_CHECK_INPUT(srgb.type() == CV_32FC3 && valid.size() == srgb.size() && valid.type() == CV_8UC1, "reflectance",
                    "needs a CV_32FC3 image and a CV_8UC1 mask of its size");
  if (cv::countNonZero(valid) == 0) return 0;
  std::vector<cv::Mat> ch;
  cv::split(srgbToLinear(srgb), ch);
  const cv::Mat lum = 0.2126 * ch[0] + 0.7152 * ch[1] + 0.0722 * ch[2];
  cv::Mat m;
  valid.convertTo(m, CV_32F, 1.0 / 255.0);
  cv::Mat num, den;
  cv::GaussianBlur(lum.mul(m), num, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
  cv::GaussianBlur(m, den, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
  double sum = 0, sum2 = 0, n = 0;
  for (int y = 0; y < lum.rows; ++y)
    for (int x = 0; x < lum.cols; ++x) {
      if (!valid.at<uchar>(y, x) || !(den.at<float>(y, x) > 1e-6f)) continue;
      const double v = double(num.at<float>(y, x)) / double(den.at<float>(y, x));
      sum += v;
      sum2 += v * v;
      n += 1;
    }
  if (n == 0 || !(sum > 0)) return 0;
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean)) / mean;
}

BaseTexture buildBaseTexture(cl::Context& ctx, const MaterialGroup& group, const std::vector<Patch>& patches,
                             const std::vector<PreparedPatch>& prepared, const cv::Mat& shading,
                             const BaseTextureOptions& options, std::uint64_t seed,
                             const SurfaceView& surface) {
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
  const Patch* src = &patches[size_t(out.reference_patch)];
  cv::Mat trusted = out.trust.trusted;
  if (options.exemplar.enabled && surface.valid()) {
    out.extension = extendExemplar(*src, surface, options.exemplar);
    if (out.extension.used) {
      // The group's patches registered onto the extension: its trustable cells.
      std::vector<PreparedPatch> ext_members{preparePatch(out.extension.patch.image, out.extension.patch.mask,
                                                          options.trust.registration)};
      std::vector<double> ext_pixels{HUGE_VAL};
      for (size_t i = 0; i < members.size(); ++i) {
        ext_members.push_back(members[i]);
        ext_pixels.push_back(photo_pixels[i]);
      }
      out.extension_trust = trustableRegions(ext_members, options.trust, ext_pixels);
      trusted = out.extension_trust.trusted;
      src = &out.extension.patch;
    }
  }
  Patch cleaned;
  if (options.stationarity.enabled && surface.valid()) {
    const cv::Mat disc = surface.discontinuities ? *surface.discontinuities
                                                 : discontinuityMap(*surface.maps, *surface.mask, options.stationarity);
    out.stationarity = checkStationarity(*src, disc, options.stationarity);
    out.stationarity_checked = true;
    out.exemplar_before_check = src->image.size();
    if (out.stationarity.action == "cropped") {
      const cv::Rect r = out.stationarity.crop;
      cleaned = cropPatch(*src, r, surface.texels_per_unit);
      trusted = trusted(r).clone();
      out.stationarity.contaminated = out.stationarity.contaminated(r).clone();
      src = &cleaned;
    }
  }
  const Patch& ref = *src;
  cv::Mat valid;
  out.reflectance = patchReflectance(ref, shading, options.min_shading, valid);
  if (!options.correct_illumination) {
    out.reflectance = ref.image.clone();  // naive baseline: same holes, raw texels
    out.shading_divided = false;
  } else if (options.validate_shading) {
    // I = R S with R stationary: dividing by a right S flattens the exemplar's slow
    // variation; one that makes it vary more than the photo itself is contradicted here.
    const double sigma = std::max(2.0, std::min(ref.image.cols, ref.image.rows) / 6.0);
    out.nonstationarity_corrected = slowVariation(out.reflectance, valid, sigma);
    out.nonstationarity_photo = slowVariation(ref.image, valid, sigma);
    if (out.nonstationarity_corrected > out.nonstationarity_photo) {
      log().warn("material group with parts starting at {}: dividing by the estimated shading makes the exemplar less "
                 "stationary ({:.3f} against the photo's {:.3f}); the photo's texels are used",
                 group.parts.empty() ? -1 : group.parts[0], out.nonstationarity_corrected, out.nonstationarity_photo);
      out.reflectance = ref.image.clone();
      out.shading_divided = false;
    }
  }
  cv::Mat known = valid & trusted;
  if (out.stationarity_checked && out.stationarity.action == "holes") known &= out.stationarity.contaminated == 0;
  out.hole = known == 0;
  out.exemplar_source = ref.source.clone();
  out.exemplar_known = known.clone();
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
