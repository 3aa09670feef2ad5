#include "synth/metrics.h"

#include <cmath>
#include <map>

#include "synth/patchmatch.h"

namespace retex {

void BdsOptions::check() const {
  RETEX_CHECK_ARG(patch_size >= 3 && patch_size <= 15 && patch_size % 2 == 1, "patch_size",
                  "patch_size must be odd and in [3, 15], got {}", patch_size);
  RETEX_CHECK_ARG(std::isfinite(exact_max_pairs) && exact_max_pairs >= 0, "exact_max_pairs",
                  "exact_max_pairs must be finite and >= 0, got {}", exact_max_pairs);
  RETEX_CHECK_ARG(iterations >= 1 && iterations <= 1000, "iterations", "iterations must be in [1, 1000], got {}",
                  iterations);
}

namespace {

// 1 on centres whose patch lies inside an image of size s.
cv::Mat interiorMask(cv::Size s, int patch) {
  const int r = patch / 2;
  cv::Mat m = cv::Mat::zeros(s, CV_32FC1);
  m(cv::Rect(r, r, s.width - 2 * r, s.height - 2 * r)).setTo(1.0f);
  return m;
}

double centres(cv::Size s, int patch) { return double(s.width - patch + 1) * double(s.height - patch + 1); }

cv::Mat rgb(const cv::Mat& m) {
  cv::Mat f = cl::toFloatMat(m);
  RETEX_CHECK_INPUT(f.channels() == 3 || f.channels() == 4, "image", "BDS needs RGB(A) images, got {} channels",
                    f.channels());
  return f;
}

// Mean RMS distance over masked-in pixels, and (for the coherence field) the tiling share.
double meanRms(const NnfMat& f, int values) {
  double sum = 0;
  std::size_t n = 0;
  for (int y = 0; y < f.match.rows; ++y)
    for (int x = 0; x < f.match.cols; ++x)
      if (f.match.at<cv::Vec2i>(y, x)[0] >= 0) {
        sum += std::sqrt(std::max(0.0, double(f.distance.at<float>(y, x))) / values);
        ++n;
      }
  return n ? sum / double(n) : 0.0;
}

double tilingShare(const NnfMat& f, cv::Size exemplar) {
  std::map<std::pair<int, int>, std::size_t> count;
  std::size_t n = 0, top = 0;
  for (int y = 0; y < f.match.rows; ++y)
    for (int x = 0; x < f.match.cols; ++x) {
      const cv::Vec2i m = f.match.at<cv::Vec2i>(y, x);
      if (m[0] < 0) continue;
      const int ox = ((m[0] - x) % exemplar.width + exemplar.width) % exemplar.width;
      const int oy = ((m[1] - y) % exemplar.height + exemplar.height) % exemplar.height;
      top = std::max(top, ++count[{ox, oy}]);
      ++n;
    }
  return n ? double(top) / double(n) : 0.0;
}

BdsResult finish(const NnfMat& coherence, const NnfMat& completeness, cv::Size exemplar, int patch, bool exact) {
  const int values = patch * patch * 3;
  BdsResult r;
  r.coherence = meanRms(coherence, values);
  r.completeness = meanRms(completeness, values);
  r.bds = r.coherence + r.completeness;
  r.tiling_share = tilingShare(coherence, exemplar);
  r.exact = exact;
  return r;
}

void checkSizes(const cv::Mat& output, const cv::Mat& exemplar, int patch) {
  RETEX_CHECK_INPUT(!output.empty() && output.cols >= patch && output.rows >= patch, "output",
                    "output must be at least {}x{} for the BDS", patch, patch);
  RETEX_CHECK_INPUT(!exemplar.empty() && exemplar.cols >= patch && exemplar.rows >= patch, "exemplar",
                    "exemplar must be at least {}x{} for the BDS", patch, patch);
}

}  // namespace

BdsResult bidirectionalSimilarity(cl::Context& ctx, const cv::Mat& output, const cv::Mat& exemplar,
                                  const BdsOptions& options) {
  options.check();
  checkSizes(output, exemplar, options.patch_size);
  const cv::Mat out = rgb(output), ex = rgb(exemplar);
  PatchMatchOptions pm;
  pm.patch_size = options.patch_size;
  pm.iterations = options.iterations;
  const bool exact =
      centres(out.size(), pm.patch_size) * centres(ex.size(), pm.patch_size) <= options.exact_max_pairs;
  auto d_out = cl::DeviceImage::upload(ctx, out), d_ex = cl::DeviceImage::upload(ctx, ex);
  PatchMatchInputs to_ex, to_out;
  to_ex.target_mask = cl::DeviceImage::upload(ctx, interiorMask(out.size(), pm.patch_size));
  to_out.target_mask = cl::DeviceImage::upload(ctx, interiorMask(ex.size(), pm.patch_size));
  Rng rng(options.seed);
  NnfMat coh = (exact ? exactNnf(d_ex, d_out, pm, to_ex) : patchmatch(d_ex, d_out, pm, rng, to_ex)).download();
  NnfMat com = (exact ? exactNnf(d_out, d_ex, pm, to_out) : patchmatch(d_out, d_ex, pm, rng, to_out)).download();
  return finish(coh, com, ex.size(), pm.patch_size, exact);
}

namespace ref {

BdsResult bidirectionalSimilarity(const cv::Mat& output, const cv::Mat& exemplar, const BdsOptions& options) {
  options.check();
  checkSizes(output, exemplar, options.patch_size);
  const cv::Mat out = rgb(output), ex = rgb(exemplar);
  PatchMatchOptions pm;
  pm.patch_size = options.patch_size;
  PatchMatchInputs to_ex, to_out;
  to_ex.target_mask = interiorMask(out.size(), pm.patch_size);
  to_out.target_mask = interiorMask(ex.size(), pm.patch_size);
  NnfMat coh = exactNnf(ex, out, pm, to_ex), com = exactNnf(out, ex, pm, to_out);
  return finish(coh, com, ex.size(), pm.patch_size, true);
}

}  // namespace ref

}  // namespace retex
