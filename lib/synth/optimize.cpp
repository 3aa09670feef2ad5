#include "synth/optimize.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "imgproc/pyramid.h"
#include "synth/backends.h"
#include "synth/quilt.h"

namespace retex {

void OptimizeOptions::check() const {
  RETEX_CHECK_ARG(patch_size >= 3 && patch_size <= 15 && patch_size % 2 == 1, "patch_size",
                  "patch_size must be odd and in [3, 15], got {}", patch_size);
  RETEX_CHECK_ARG(levels >= 0 && levels <= 16, "levels", "levels must be in [0, 16], got {}", levels);
  RETEX_CHECK_ARG(em_iterations >= 0 && em_iterations <= 100, "em_iterations",
                  "em_iterations must be in [0, 100], got {}", em_iterations);
  RETEX_CHECK_ARG(pm_iterations >= 0 && pm_iterations <= 100, "pm_iterations",
                  "pm_iterations must be in [0, 100], got {}", pm_iterations);
  RETEX_CHECK_ARG(quilt_init_iterations <= 100, "quilt_init_iterations",
                  "quilt_init_iterations must be at most 100, got {}", quilt_init_iterations);
  RETEX_CHECK_ARG(std::isfinite(quilt_guide_weight) && quilt_guide_weight >= 0, "quilt_guide_weight",
                  "quilt_guide_weight must be finite and >= 0, got {}", quilt_guide_weight);
  RETEX_CHECK_ARG(std::isfinite(guide_weight), "guide_weight", "guide_weight must be finite, got {}", guide_weight);
}

int autoLevels(cv::Size exemplar, int patch_size) {
  const int min_side = std::max(24, 3 * patch_size);
  int n = 1;
  cv::Size s = exemplar;
  while (n < 16) {
    const cv::Size next = pyrDownSize(s);
    if (std::min(next.width, next.height) < min_side) break;
    s = next;
    ++n;
  }
  return n;
}

NnfMat upsampleNnf(const NnfMat& coarse, cv::Size fine_target, cv::Size fine_source, int patch_size) {
  const int r = patch_size / 2;
  NnfMat f;
  f.match.create(fine_target, CV_32SC2);
  f.distance = cv::Mat::zeros(fine_target, CV_32FC1);
  const int cw = coarse.match.cols, chh = coarse.match.rows;
  for (int y = 0; y < fine_target.height; ++y)
    for (int x = 0; x < fine_target.width; ++x) {
      const int cx = std::min(x / 2, cw - 1), cy = std::min(y / 2, chh - 1);
      const cv::Vec2i m = coarse.match.at<cv::Vec2i>(cy, cx);
      if (m[0] < 0) {
        f.match.at<cv::Vec2i>(y, x) = {-1, -1};
        continue;
      }
      const int sx = std::clamp(2 * m[0] + (x - 2 * cx), r, fine_source.width - 1 - r);
      const int sy = std::clamp(2 * m[1] + (y - 2 * cy), r, fine_source.height - 1 - r);
      f.match.at<cv::Vec2i>(y, x) = {sx, sy};
    }
  return f;
}

namespace {

cv::Mat labelsAsInt(const cv::Mat& labels) {
  cv::Mat f = cl::toFloatMat(labels);
  if (labels.depth() == CV_8U) f *= 255.0;
  if (labels.depth() == CV_16U) f *= 65535.0;
  cv::Mat out(labels.size(), CV_32SC1);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) out.at<int>(y, x) = int(std::lround(f.ptr<float>(y)[x * f.channels()]));
  return out;
}

// Both guides scaled together per channel to [0, 1] (constant channels -> 0).
void normalizeGuides(cv::Mat& a, cv::Mat& b) {
  const int ch = a.channels();
  std::vector<cv::Mat> pa, pb;
  cv::split(a, pa);
  cv::split(b, pb);
  for (int c = 0; c < ch; ++c) {
    double lo1, hi1, lo2, hi2;
    cv::minMaxLoc(pa[c], &lo1, &hi1);
    cv::minMaxLoc(pb[c], &lo2, &hi2);
    const double lo = std::min(lo1, lo2), hi = std::max(hi1, hi2);
    const double s = hi > lo ? 1.0 / (hi - lo) : 0.0;
    pa[c].convertTo(pa[c], CV_32F, s, -lo * s);
    pb[c].convertTo(pb[c], CV_32F, s, -lo * s);
  }
  cv::merge(pa, a);
  cv::merge(pb, b);
}

cv::Mat resizedTo(const cv::Mat& m, cv::Size s) {
  if (m.size() == s) return m;
  cv::Mat out;
  cv::resize(m, out, s, 0, 0, cv::INTER_AREA);
  return out;
}

// Blocks of half the exemplar's shorter side (at least the patch), each at a random
// exemplar offset.
NnfMat blockCollage(cv::Size target, cv::Size source, int patch_size, Rng& rng) {
  const int r = patch_size / 2;
  const int b = std::max(patch_size, std::min(source.width, source.height) / 2);
  NnfMat f;
  f.match.create(target, CV_32SC2);
  f.distance = cv::Mat::zeros(target, CV_32FC1);
  for (int by = 0; by < target.height; by += b)
    for (int bx = 0; bx < target.width; bx += b) {
      const int ox = rng.uniformInt(r, std::max(r, source.width - r - b)),
                oy = rng.uniformInt(r, std::max(r, source.height - r - b));
      for (int y = by; y < std::min(by + b, target.height); ++y)
        for (int x = bx; x < std::min(bx + b, target.width); ++x)
          f.match.at<cv::Vec2i>(y, x) = {std::min(ox + x - bx, source.width - 1 - r),
                                         std::min(oy + y - by, source.height - 1 - r)};
    }
  return f;
}

}  // namespace

double guideFidelity(const NnfMat& nnf, const cv::Mat& source_labels, const cv::Mat& target_labels) {
  RETEX_CHECK_INPUT(target_labels.size() == nnf.match.size(), "target_labels", "target labels differ from the field");
  const cv::Mat s = labelsAsInt(source_labels), t = labelsAsInt(target_labels);
  std::size_t same = 0, n = 0;
  for (int y = 0; y < t.rows; ++y)
    for (int x = 0; x < t.cols; ++x) {
      const cv::Vec2i m = nnf.match.at<cv::Vec2i>(y, x);
      if (m[0] < 0) continue;
      ++n;
      same += s.at<int>(m[1], m[0]) == t.at<int>(y, x);
    }
  return n ? double(same) / double(n) : 1.0;
}

cv::Mat toRgb32(const cv::Mat& image, const char* subject) {
  RETEX_CHECK_INPUT(!image.empty(), subject, "image is empty");
  const int ch = image.channels();
  RETEX_CHECK_INPUT(ch == 1 || ch == 3 || ch == 4, subject, "image must have 1, 3 or 4 channels, got {}", ch);
  cv::Mat f = cl::toFloatMat(image);
  if (ch == 1) cv::cvtColor(f, f, cv::COLOR_GRAY2RGB);
  if (ch == 4) cv::cvtColor(f, f, cv::COLOR_RGBA2RGB);
  return f;
}

namespace {

using synth_detail::DeviceBackend;
using synth_detail::HostBackend;

// Checks the inputs; the exemplar as CV_32FC3 and the guides normalized (empty unless guided).
struct SynthesisInputs {
  cv::Mat exemplar, sguide, tguide;
  bool guided = false;
  int levels = 0;
};

SynthesisInputs prepareSynthesis(const cv::Mat& exemplar_in, cv::Size size, const OptimizeOptions& options,
                                 const cv::Mat& source_guide_in, const cv::Mat& target_guide_in) {
  SynthesisInputs si;
  options.check();
  const int p = options.patch_size;
  si.exemplar = toRgb32(exemplar_in, "exemplar");
  const cv::Mat& exemplar = si.exemplar;
  RETEX_CHECK_INPUT(exemplar.cols >= p && exemplar.rows >= p, "exemplar", "exemplar {}x{} is smaller than the {}x{} patch",
                    exemplar.cols, exemplar.rows, p, p);
  RETEX_CHECK_INPUT(size.width >= 1 && size.height >= 1 && size.width <= 16384 && size.height <= 16384, "size",
                    "output size must be between 1x1 and 16384x16384, got {}x{}", size.width, size.height);
  const bool guided = !source_guide_in.empty() || !target_guide_in.empty();
  si.guided = guided;
  cv::Mat& sguide = si.sguide;
  cv::Mat& tguide = si.tguide;
  if (guided) {
    RETEX_CHECK_INPUT(!source_guide_in.empty(), "source_guide", "a target guide needs a source guide");
    RETEX_CHECK_INPUT(!target_guide_in.empty(), "target_guide", "a source guide needs a target guide");
    RETEX_CHECK_INPUT(source_guide_in.size() == exemplar.size(), "source_guide",
                      "source guide {}x{} differs from the exemplar {}x{}", source_guide_in.cols, source_guide_in.rows,
                      exemplar.cols, exemplar.rows);
    RETEX_CHECK_INPUT(target_guide_in.size() == size, "target_guide", "target guide {}x{} differs from the output {}x{}",
                      target_guide_in.cols, target_guide_in.rows, size.width, size.height);
    RETEX_CHECK_INPUT(source_guide_in.channels() == target_guide_in.channels() && source_guide_in.channels() <= 4,
                      "target_guide", "guides must have the same 1-4 channels ({} vs {})", source_guide_in.channels(),
                      target_guide_in.channels());
    // Copies: toFloatMat shares a continuous CV_32F input, and normalizeGuides scales in place
    // (it rescaled the caller's guides, so a second call with the same guides saw them
    // pre-scaled: issue 23 found the colorization's back view matching the background).
    sguide = cl::toFloatMat(source_guide_in).clone();
    tguide = cl::toFloatMat(target_guide_in).clone();
    normalizeGuides(sguide, tguide);
  }
  si.levels = options.levels > 0 ? std::min(options.levels, autoLevels(exemplar.size(), p) + 8)
                                  : autoLevels(exemplar.size(), p);
  return si;
}

template <class Backend>
OptimizeResult synthesize(const Backend& B, const SynthesisInputs& si, cv::Size size, const OptimizeOptions& options,
                          std::uint64_t seed) {
  using Image = typename Backend::Image;
  using Field = typename Backend::Field;
  using Inputs = typename Backend::Inputs;
  const int p = options.patch_size;
  const cv::Mat& exemplar = si.exemplar;
  const cv::Mat &sguide = si.sguide, &tguide = si.tguide;
  const bool guided = si.guided;
  const int levels = si.levels;
  // Exemplar pyramid, output sizes, guides per level.
  std::vector<Image> ex{B.upload(exemplar)};
  std::vector<cv::Size> out_size{size};
  for (int l = 1; l < levels; ++l) {
    const cv::Size next = pyrDownSize(ex.back().size());
    if (std::min(next.width, next.height) < p) break;  // explicit levels: never below the patch
    ex.push_back(B.down(ex.back()));
    out_size.push_back(pyrDownSize(out_size.back()));
  }
  const int L = int(ex.size());

  const float gw = options.guide_weight < 0 ? kDefaultGuideWeight : options.guide_weight;
  Rng rng(seed);
  OptimizeResult result;
  Field nnf;
  Image image;
  VoteOptions vo;
  vo.patch_size = p;
  // Sharper than Kwatra's r = 0.8 (weight_power 0.6): close to picking the best patch
  // (a mean-shift-like mode); measured on real textures: lower BDS (docs/architecture.md).
  vo.weight_power = 3.0f;
  vo.sigma2 = 5.0f;
  // Start at the finest level from an image quilt (its source map is a coherent field;
  // guided: a guided quilt), then refine it by EM there.
  const int quilt_em = options.quilt_init_iterations;
  // The quilt's guide weight follows guide_weight (0 there: the quilt ignores the guides too).
  const float qgw = options.quilt_guide_weight * (gw / kDefaultGuideWeight);
  const auto report = [&](std::size_t done, std::size_t total) {
    if (options.on_progress) options.on_progress(done, total);
  };
  if (quilt_em >= 0) {
    QuiltOptions qo;
    qo.seed = seed;
    std::size_t quilt_blocks = 1;
    if (options.on_progress)
      qo.on_progress = [&](std::size_t done, std::size_t total) {
        quilt_blocks = total;
        report(done, total * std::size_t(1 + quilt_em));
      };
    QuiltResult q;
    Inputs in;
    if (guided) {
      // Guided quilt: the guide term keeps blocks of target region k from source region k.
      QuiltGuides qg;
      qg.source = sguide;
      qg.target = tguide;
      qg.weight = qgw;
      // Blocks of half the unguided size: they follow the guide's region edges closer.
      qo.block_size = std::min(std::min(exemplar.cols, exemplar.rows), std::max(8, quiltGeometry(exemplar.size(), qo).block / 2));
      q = B.quilt(exemplar, size, qo, &qg);
      in = B.guides(sguide, tguide);
    } else {
      q = B.quilt(exemplar, size, qo, nullptr);
    }
    NnfMat f;
    f.match.create(size, CV_32SC2);
    f.distance = cv::Mat::zeros(size, CV_32FC1);
    const int r = p / 2;
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        const cv::Vec2i m = q.source.at<cv::Vec2i>(y, x);
        f.match.at<cv::Vec2i>(y, x) = {std::clamp(m[0], r, exemplar.cols - 1 - r), std::clamp(m[1], r, exemplar.rows - 1 - r)};
      }
    image = B.upload(q.image);
    const Field init = B.field(f);
    PatchMatchOptions pm;
    pm.patch_size = p;
    pm.guide_weight = gw;
    pm.iterations = 0;
    nnf = B.match(ex[0], image, pm, rng, in, &init);
    for (int it = 0; it < quilt_em; ++it) {
      pm.iterations = options.pm_iterations > 0 ? options.pm_iterations : 1;
      pm.max_jump = 4;
      nnf = B.match(ex[0], image, pm, rng, in, &nnf);
      image = B.vote(ex[0], nnf, vo, &image);
      report(quilt_blocks * std::size_t(2 + it), quilt_blocks * std::size_t(1 + quilt_em));
    }
    result.scales.push_back(B.download(image));
    result.image = result.scales.back();
    result.nnf = B.fieldMat(nnf);
    return result;
  }
  // Coarse-to-fine: a step at level l weighs its output pixels (in 1024s, at least 1).
  const auto emIterations = [&](int l) {
    return options.em_iterations > 0 ? options.em_iterations : (l == L - 1 ? 5 : (l == 0 ? 2 : 3));
  };
  std::size_t total_units = 0, done_units = 0;
  const auto unit = [&](int l) { return std::max<std::size_t>(1, std::size_t(out_size[std::size_t(l)].area()) / 1024); };
  for (int l = 0; l < L; ++l) total_units += unit(l) * std::size_t(1 + emIterations(l));
  for (int l = L - 1; l >= 0; --l) {
    const Image& src = ex[l];
    const cv::Size ts = out_size[l];
    Inputs in;
    if (guided) in = B.guides(resizedTo(sguide, src.size()), resizedTo(tguide, ts));
    PatchMatchOptions pm;
    pm.patch_size = p;
    pm.guide_weight = gw;
    const bool coarsest = l == L - 1;
    if (coarsest) {
      // Start: a collage of exemplar blocks at random offsets (a piecewise coherent
      // field, each pixel copying its own match). Kwatra's start of random pixels
      // does not work with a PatchMatch E-step: noise matches the flattest patches
      // and the mean vote goes flat, and EM stays flat from there.
      const Image zero = B.zeros(ts);
      const Field init = B.field(blockCollage(ts, src.size(), p, rng));
      pm.iterations = 0;
      nnf = B.match(src, zero, pm, rng, Inputs{}, &init);
      VoteOptions copy = vo;
      copy.patch_size = 1;
      image = B.vote(src, nnf, copy, nullptr);
    } else {
      // The coarse result upsampled gives PatchMatch's distances a meaningful target;
      // the upsampled field (validated, distances computed) is voted into the first image.
      const Image up = B.up(image, ts);
      const Field init = B.field(upsampleNnf(B.fieldMat(nnf), ts, src.size(), p));
      pm.iterations = 0;
      nnf = B.match(src, up, pm, rng, in, &init);
      image = B.vote(src, nnf, vo, &up);
    }
    done_units += unit(l);
    report(done_units, total_units);
    // Automatic schedule: more EM iterations where they are cheap (coarse levels).
    const int em = emIterations(l);
    for (int it = 0; it < em; ++it) {
      const bool first = coarsest && it == 0;
      pm.iterations = options.pm_iterations > 0 ? options.pm_iterations : (first ? 3 : 1);
      pm.max_jump = first ? 16 : 4;
      nnf = B.match(src, image, pm, rng, in, &nnf);
      image = B.vote(src, nnf, vo, &image);
      done_units += unit(l);
      report(done_units, total_units);
    }
    result.scales.push_back(B.download(image));
  }
  result.image = result.scales.back();
  result.nnf = B.fieldMat(nnf);
  return result;
}

}  // namespace

OptimizeResult synthesizeTexture(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const OptimizeOptions& options,
                                 std::uint64_t seed, const cv::Mat& source_guide, const cv::Mat& target_guide) {
  return synthesize(DeviceBackend{ctx}, prepareSynthesis(exemplar, size, options, source_guide, target_guide), size,
                    options, seed);
}

namespace ref {
OptimizeResult synthesizeTexture(const cv::Mat& exemplar, cv::Size size, const OptimizeOptions& options,
                                 std::uint64_t seed, const cv::Mat& source_guide, const cv::Mat& target_guide) {
  return synthesize(HostBackend{}, prepareSynthesis(exemplar, size, options, source_guide, target_guide), size,
                    options, seed);
}
}  // namespace ref

}  // namespace retex
