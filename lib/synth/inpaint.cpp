#include "synth/inpaint.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "core/error.h"
#include "imgproc/pyramid.h"
#include "synth/optimize.h"
#include "synth/vote.h"

namespace retex {

void InpaintOptions::check() const {
  RETEX_CHECK_ARG(patch_size >= 3 && patch_size <= 15 && patch_size % 2 == 1, "patch_size",
                  "patch_size must be odd and in [3, 15], got {}", patch_size);
  RETEX_CHECK_ARG(levels >= 0 && levels <= 16, "levels", "levels must be in [0, 16], got {}", levels);
  RETEX_CHECK_ARG(em_iterations >= 0 && em_iterations <= 100, "em_iterations",
                  "em_iterations must be in [0, 100], got {}", em_iterations);
  RETEX_CHECK_ARG(pm_iterations >= 0 && pm_iterations <= 100, "pm_iterations",
                  "pm_iterations must be in [0, 100], got {}", pm_iterations);
  RETEX_CHECK_ARG(weight_percentile > 0.0f && weight_percentile <= 1.0f, "weight_percentile",
                  "weight_percentile must be in (0, 1], got {}", weight_percentile);
  RETEX_CHECK_ARG(fine_weight_percentile > 0.0f && fine_weight_percentile <= 1.0f, "fine_weight_percentile",
                  "fine_weight_percentile must be in (0, 1], got {}", fine_weight_percentile);
  RETEX_CHECK_ARG(std::isfinite(confidence_gamma) && confidence_gamma >= 1.0f && confidence_gamma <= 10.0f,
                  "confidence_gamma", "confidence_gamma must be in [1, 10], got {}", confidence_gamma);
  RETEX_CHECK_ARG(std::isfinite(blend_falloff) && blend_falloff >= 0.0f, "blend_falloff",
                  "blend_falloff must be finite and >= 0, got {}", blend_falloff);
}

namespace {

cv::Mat holeF(const cv::Mat& hole) {
  cv::Mat f;
  hole.convertTo(f, CV_32F, 1.0 / 255.0);
  return f;
}

cv::Mat knownF(const cv::Mat& hole) {
  cv::Mat f;
  cv::Mat known = hole == 0;
  known.convertTo(f, CV_32F, 1.0 / 255.0);
  return f;
}

int usableCount(const cv::Mat& hole, int p) { return cv::countNonZero(usableCentres(knownF(hole), hole.size(), p)); }

// Poisson (membrane) blending of the seam: the colour offset between the known ring
// around the hole and the synthesis' own continuation there is interpolated
// harmonically into the hole (Laplace equation, Dirichlet on the ring) and added.
// Only hole pixels change. Solved by red-black SOR from a coarse-to-fine initial guess.
void blendSeam(cv::Mat& image, const cv::Mat& continuation, const cv::Mat& hole, float falloff) {
  cv::Mat ring;
  cv::dilate(hole, ring, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  ring = ring & (hole == 0);
  cv::Mat offset(image.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (ring.at<uchar>(y, x)) offset.at<cv::Vec3f>(y, x) = image.at<cv::Vec3f>(y, x) - continuation.at<cv::Vec3f>(y, x);
  // Initial guess: normalized blur of the ring offsets at a few scales (fills smoothly).
  cv::Mat w, ringf;
  ring.convertTo(ringf, CV_32F, 1.0 / 255.0);
  cv::Mat guess = offset.clone();
  {
    cv::Mat num, den;
    const double sigma = std::max(2.0, std::sqrt(double(cv::countNonZero(hole))) / 4.0);
    cv::GaussianBlur(offset, num, {0, 0}, sigma);
    cv::GaussianBlur(ringf, den, {0, 0}, sigma);
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x)
        if (hole.at<uchar>(y, x)) {
          const float d = den.at<float>(y, x);
          guess.at<cv::Vec3f>(y, x) = d > 1e-8f ? num.at<cv::Vec3f>(y, x) / d : cv::Vec3f(0, 0, 0);
        }
  }
  // Red-black SOR on the hole pixels (neighbours outside the image are skipped:
  // Neumann at the image border).
  std::vector<cv::Point> pts;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (hole.at<uchar>(y, x)) pts.push_back({x, y});
  const int iters = 300;
  const float omega = 1.9f;
  for (int it = 0; it < iters; ++it)
    for (int colour = 0; colour < 2; ++colour)
      for (const cv::Point& p : pts) {
        if (((p.x + p.y) & 1) != colour) continue;
        cv::Vec3f sum(0, 0, 0);
        int n = 0;
        const int dx[4] = {-1, 1, 0, 0}, dy[4] = {0, 0, -1, 1};
        for (int k = 0; k < 4; ++k) {
          const int qx = p.x + dx[k], qy = p.y + dy[k];
          if (qx < 0 || qy < 0 || qx >= image.cols || qy >= image.rows) continue;
          sum += guess.at<cv::Vec3f>(qy, qx);
          ++n;
        }
        if (n == 0) continue;
        cv::Vec3f& g = guess.at<cv::Vec3f>(p.y, p.x);
        g += omega * (sum / float(n) - g);
      }
  // The offset fades with the depth into the hole: it hides the seam at the boundary and
  // leaves the interior an exact copy of known texture (a smooth offset there makes its
  // patches differ from every known one).
  cv::Mat depth;
  cv::distanceTransform(hole, depth, cv::DIST_L2, 3);
  for (const cv::Point& p : pts) {
    const float d = depth.at<float>(p.y, p.x);
    const float f = falloff > 0 ? std::exp(-d * d / (2 * falloff * falloff)) : 1.0f;
    image.at<cv::Vec3f>(p.y, p.x) += f * guess.at<cv::Vec3f>(p.y, p.x);
  }
}

}  // namespace

InpaintResult inpaint(cl::Context& ctx, const cv::Mat& image_in, const cv::Mat& mask, const InpaintOptions& options,
                      std::uint64_t seed, const cv::Mat& source_in) {
  options.check();
  const int p = options.patch_size;
  const cv::Mat image = toRgb32(image_in, "image");
  RETEX_CHECK_INPUT(!mask.empty() && mask.type() == CV_8UC1, "mask", "mask must be a non-empty 8-bit one-channel image");
  RETEX_CHECK_INPUT(mask.size() == image.size(), "mask", "mask {}x{} differs from the image {}x{}", mask.cols, mask.rows,
                    image.cols, image.rows);
  RETEX_CHECK_INPUT(image.cols >= p && image.rows >= p, "image", "image {}x{} is smaller than the {}x{} patch",
                    image.cols, image.rows, p, p);
  const cv::Mat hole0 = (mask != 0);
  RETEX_CHECK_INPUT(cv::countNonZero(hole0) > 0, "mask", "mask is empty (nothing to fill)");
  const bool self = source_in.empty();
  cv::Mat source;
  if (self) {
    RETEX_CHECK_INPUT(usableCount(hole0, p) > 0, "mask", "the mask leaves no {}x{} patch fully in the known region", p, p);
  } else {
    source = toRgb32(source_in, "source_image");
    RETEX_CHECK_INPUT(source.cols >= p && source.rows >= p, "source_image", "source image {}x{} is smaller than the {}x{} patch",
                      source.cols, source.rows, p, p);
  }

  // Pyramids: image (hole zeroed), hole, source.
  std::vector<cv::Mat> img{image.clone()}, hole{hole0}, src{source};
  img[0].setTo(cv::Scalar::all(0), hole0);
  const int max_levels = options.levels > 0 ? options.levels : 16;
  const int min_side = options.levels > 0 ? p : std::max(24, 3 * p);
  while (int(img.size()) < max_levels) {
    const cv::Size next = pyrDownSize(img.back().size());
    if (std::min(next.width, next.height) < min_side) break;
    cv::Mat nh = ref::pyrDown(holeF(hole.back())) > 1e-6f;
    if (self && usableCount(nh, p) < std::max(64, int(nh.total() / 50))) break;
    cv::Mat ns;
    if (!self) {
      const cv::Size s2 = pyrDownSize(src.back().size());
      if (std::min(s2.width, s2.height) < p) break;
      cv::pyrDown(src.back(), ns);
    }
    cv::Mat ni;
    cv::pyrDown(img.back(), ni);
    ni.setTo(cv::Scalar::all(0), nh);
    img.push_back(ni);
    hole.push_back(nh);
    src.push_back(ns);
  }
  const int L = int(img.size());

  Rng rng(seed);
  InpaintResult result;
  Nnf nnf;
  cv::Mat current;  // filled image at the current level
  const cv::Mat dil_kernel = cv::getStructuringElement(cv::MORPH_RECT, {p, p});
  for (int l = L - 1; l >= 0; --l) {
    const cv::Size ts = img[l].size();
    cv::Mat band;
    cv::dilate(hole[l], band, dil_kernel);
    PatchMatchInputs in;
    in.target_mask = cl::DeviceImage::upload(ctx, holeF(band));
    const cl::DeviceImage dsrc = cl::DeviceImage::upload(ctx, self ? img[l] : src[l]);
    if (self) in.source_mask = cl::DeviceImage::upload(ctx, knownF(hole[l]));
    const cl::Buffer vmask = uploadByteMask(ctx, hole[l]);
    // Depth of every pixel into the hole (0 on known pixels): Wexler's confidence.
    cv::Mat depth;
    cv::distanceTransform(hole[l], depth, cv::DIST_L2, 3);
    const cl::DeviceImage ddepth = cl::DeviceImage::upload(ctx, depth);
    const float quantile = l == 0 ? options.fine_weight_percentile : options.weight_percentile;
    // One M-step: the completion weights of the current field, then the vote (hole pixels only).
    auto mstep = [&](const cl::DeviceImage& base) {
      const float sigma2 = distanceQuantile(nnf.download(), quantile);
      const cl::Buffer w = completionWeights(nnf, ddepth, sigma2, options.confidence_gamma);
      return voteWeighted(dsrc, nnf, w, p, &base, &vmask);
    };
    PatchMatchOptions pm;
    pm.patch_size = p;
    const bool coarsest = l == L - 1;
    cl::DeviceImage dimg;
    if (coarsest) {
      // A smooth first guess of the hole (Telea), 8-bit at the coarsest level only.
      cv::Mat u8, filled, back;
      img[l].convertTo(u8, CV_8UC3, 255.0);
      cv::inpaint(u8, hole[l], filled, 3, cv::INPAINT_TELEA);
      filled.convertTo(back, CV_32FC3, 1.0 / 255.0);
      current = img[l].clone();
      back.copyTo(current, hole[l]);
      dimg = cl::DeviceImage::upload(ctx, current);
      // Matches of the smooth guess, each hole pixel copying its own match: a start
      // with texture (a mean vote of them stays smooth, and EM keeps it smooth).
      pm.iterations = 5;
      nnf = patchmatch(dsrc, dimg, pm, rng, in);
      VoteOptions copy;
      copy.patch_size = 1;
      dimg = vote(dsrc, nnf, copy, &dimg, &vmask);
    } else {
      cv::Mat up;
      cv::pyrUp(current, up, ts);
      current = img[l].clone();
      up.copyTo(current, hole[l]);
      const cl::DeviceImage dup = cl::DeviceImage::upload(ctx, current);
      NnfMat coarse_nnf = nnf.download();
      const Nnf init = Nnf::upload(ctx, upsampleNnf(coarse_nnf, ts, dsrc.size(), p));
      pm.iterations = 0;
      nnf = patchmatch(dsrc, dup, pm, rng, in, &init);
      dimg = mstep(dup);
    }
    const int em = options.em_iterations > 0 ? options.em_iterations : (coarsest ? 8 : 5);
    for (int it = 0; it < em; ++it) {
      pm.iterations = options.pm_iterations > 0 ? options.pm_iterations : 2;
      pm.max_jump = 8;
      nnf = patchmatch(dsrc, dimg, pm, rng, in, &nnf);
      dimg = mstep(dimg);
    }
    if (l == 0) {
      cv::Mat continuation;
      if (options.blend) {
        // The synthesis' continuation onto the known ring (all votes, no mask).
        cv::Mat ring;
        cv::dilate(hole[l], ring, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
        const cl::Buffer rmask = uploadByteMask(ctx, ring);
        const float sigma2 = distanceQuantile(nnf.download(), quantile);
        const cl::Buffer w = completionWeights(nnf, ddepth, sigma2, options.confidence_gamma);
        continuation = voteWeighted(dsrc, nnf, w, p, &dimg, &rmask).download();
      }
      if (options.final_copy) {
        VoteOptions copy;
        copy.patch_size = 1;
        dimg = vote(dsrc, nnf, copy, &dimg, &vmask);
      }
      current = dimg.download();
      if (options.blend) {
        blendSeam(current, continuation, hole[l], options.blend_falloff);
        // The added offset can overshoot the colour range where the continuation and the
        // ring disagree strongly; images are [0, 1] (known pixels are restored below).
        cv::max(current, 0.0, current);
        cv::min(current, 1.0, current);
      }
    } else {
      current = dimg.download();
    }
    result.scales.push_back(current.clone());
  }
  result.image = current;
  image.copyTo(result.image, hole0 == 0);  // known pixels exactly as given
  result.scales.back() = result.image.clone();
  result.nnf = nnf.download();
  return result;
}

float distanceQuantile(const NnfMat& nnf, float quantile) {
  RETEX_CHECK_ARG(quantile > 0.0f && quantile <= 1.0f, "quantile", "quantile must be in (0, 1], got {}", quantile);
  std::vector<float> d;
  d.reserve(nnf.match.total());
  for (int y = 0; y < nnf.match.rows; ++y)
    for (int x = 0; x < nnf.match.cols; ++x)
      if (nnf.match.at<cv::Vec2i>(y, x)[0] >= 0) d.push_back(nnf.distance.at<float>(y, x));
  if (d.empty()) return 1.0f;
  const std::size_t k = std::min(d.size() - 1, std::size_t(double(quantile) * double(d.size())));
  std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(k), d.end());
  return std::max(1e-3f, d[k]);
}

cl::Buffer completionWeights(const Nnf& nnf, const cl::DeviceImage& depth, float sigma2, float gamma) {
  RETEX_CHECK_INPUT(nnf.width > 0 && nnf.height > 0, "nnf", "weights need a non-empty field");
  RETEX_CHECK_INPUT(depth.width() == nnf.width && depth.height() == nnf.height && depth.channels() == 1, "depth",
                    "depth {}x{}x{} differs from the field {}x{}", depth.width(), depth.height(), depth.channels(),
                    nnf.width, nnf.height);
  RETEX_CHECK_ARG(std::isfinite(sigma2) && sigma2 > 0.0f, "sigma2", "sigma2 must be finite and > 0, got {}", sigma2);
  RETEX_CHECK_ARG(std::isfinite(gamma) && gamma >= 1.0f, "gamma", "gamma must be finite and >= 1, got {}", gamma);
  cl::Context& ctx = depth.context();
  const int n = nnf.width * nnf.height;
  cl::Buffer w(ctx, std::size_t(n) * sizeof(float));
  auto k = ctx.kernel("synth/inpaint", "inpaint_weights", {});
  ctx.run(k, {std::size_t(n), 1}, nnf.match, nnf.distance, depth, n, 1.0f / (2.0f * sigma2), std::log(gamma), w);
  return w;
}

InpaintQuality inpaintQuality(cl::Context& ctx, const cv::Mat& result_in, const cv::Mat& original_in, const cv::Mat& mask) {
  const cv::Mat result = toRgb32(result_in, "result"), original = toRgb32(original_in, "original");
  RETEX_CHECK_INPUT(result.size() == original.size() && mask.size() == result.size() && mask.type() == CV_8UC1, "mask",
                    "result, original and mask must have the same size");
  const cv::Mat hole = mask != 0;
  InpaintQuality q;
  // PSNR inside the hole.
  double se = 0;
  std::size_t n = 0;
  bool same = true;
  for (int y = 0; y < result.rows; ++y)
    for (int x = 0; x < result.cols; ++x) {
      const cv::Vec3f a = result.at<cv::Vec3f>(y, x), b = original.at<cv::Vec3f>(y, x);
      if (hole.at<uchar>(y, x)) {
        for (int c = 0; c < 3; ++c) se += double(a[c] - b[c]) * (a[c] - b[c]);
        n += 3;
      } else if (a != b) {
        same = false;
      }
    }
  q.known_unchanged = same;
  const double mse = n ? se / double(n) : 0.0;
  q.psnr = mse > 0 ? 10.0 * std::log10(1.0 / mse) : 99.0;
  // Sharpness: mean Sobel gradient magnitude of the luminance inside / outside.
  cv::Mat gray, gx, gy, mag;
  cv::cvtColor(result, gray, cv::COLOR_RGB2GRAY);
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, mag);
  const double in = cv::mean(mag, hole)[0], out = cv::mean(mag, hole == 0)[0];
  q.sharpness = out > 0 ? in / out : 0.0;
  // Coherence: hole-centred patches (fully inside the image) to patches fully in the known region.
  const int p = 7, r = p / 2;
  cv::Mat centres = cv::Mat::zeros(hole.size(), CV_8UC1);
  if (hole.cols > 2 * r && hole.rows > 2 * r)
    hole(cv::Rect(r, r, hole.cols - 2 * r, hole.rows - 2 * r)).copyTo(centres(cv::Rect(r, r, hole.cols - 2 * r, hole.rows - 2 * r)));
  PatchMatchOptions pm;
  pm.patch_size = p;
  pm.iterations = 16;
  PatchMatchInputs pin;
  pin.source_mask = cl::DeviceImage::upload(ctx, knownF(hole));
  pin.target_mask = cl::DeviceImage::upload(ctx, holeF(centres));
  const cl::DeviceImage d = cl::DeviceImage::upload(ctx, result);
  const double pairs = double(cv::countNonZero(centres)) * double(cv::countNonZero(usableCentres(knownF(hole), hole.size(), p)));
  Rng rng(1);
  const NnfMat f = (pairs <= 1e8 ? exactNnf(d, d, pm, pin) : patchmatch(d, d, pm, rng, pin)).download();
  double sum = 0;
  std::size_t m = 0;
  for (int y = 0; y < f.match.rows; ++y)
    for (int x = 0; x < f.match.cols; ++x)
      if (f.match.at<cv::Vec2i>(y, x)[0] >= 0) {
        sum += std::sqrt(double(f.distance.at<float>(y, x)) / double(p * p * 3));
        ++m;
      }
  q.coherence = m ? sum / double(m) : 0.0;
  return q;
}

}  // namespace retex
