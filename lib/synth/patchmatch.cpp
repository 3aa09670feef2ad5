#include "synth/patchmatch.h"

#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "imgproc/color.h"
#include "synth/patchmatch_detail.h"

namespace retex {

void PatchMatchOptions::check() const {
  RETEX_CHECK_ARG(patch_size >= 3 && patch_size <= 15 && patch_size % 2 == 1, "patch_size",
                  "patch_size must be odd and in [3, 15], got {}", patch_size);
  RETEX_CHECK_ARG(iterations >= 0 && iterations <= 1000, "iterations", "iterations must be in [0, 1000], got {}",
                  iterations);
  RETEX_CHECK_ARG(std::isfinite(guide_weight) && guide_weight >= 0.0f, "guide_weight",
                  "guide_weight must be finite and >= 0, got {}", guide_weight);
  RETEX_CHECK_ARG(max_jump >= 1 && max_jump <= (1 << 20) && (max_jump & (max_jump - 1)) == 0, "max_jump",
                  "max_jump must be a power of two >= 1, got {}", max_jump);
  RETEX_CHECK_ARG(search_radius >= 0, "search_radius", "search_radius must be >= 0, got {}", search_radius);
  RETEX_CHECK_ARG(local_radius >= 0, "local_radius", "local_radius must be >= 0, got {}", local_radius);
  RETEX_CHECK_ARG(wide_search_passes >= 0, "wide_search_passes", "wide_search_passes must be >= 0, got {}",
                  wide_search_passes);
}

namespace detail {

std::vector<float> descriptorWeights(int patch) {
  std::vector<float> w(std::size_t(2 * patch));
  const double n = patch;
  for (int k = 0; k < patch; ++k) {
    w[std::size_t(k)] = float(1.0 / std::sqrt(n));
    w[std::size_t(patch + k)] = float(std::sqrt(2.0 / n) * std::cos(M_PI * (2.0 * k + 1.0) / (2.0 * n)));
  }
  return w;
}

FeatureLayout checkProblem(const PatchProblem& p, const PatchMatchOptions& o) {
  RETEX_CHECK_INPUT(p.source.channels > 0 && p.target.channels > 0, "image", "PatchMatch needs a source and a target");
  RETEX_CHECK_INPUT(p.source.size.width >= o.patch_size && p.source.size.height >= o.patch_size, "source",
                    "source {}x{} is smaller than the {}x{} patch", p.source.size.width, p.source.size.height,
                    o.patch_size, o.patch_size);
  RETEX_CHECK_INPUT(p.source.channels == p.target.channels, "target",
                    "source and target channel counts differ ({} vs {})", p.source.channels, p.target.channels);
  FeatureLayout layout;
  if (o.convert_to_lab) {
    RETEX_CHECK_INPUT(p.source.channels == 3 || p.source.channels == 4, "source",
                      "Lab conversion needs 3 or 4 channels, got {}", p.source.channels);
    layout.colour = 3;
  } else {
    layout.colour = p.source.channels;
  }
  RETEX_CHECK_INPUT((p.source_guide.channels > 0) == (p.target_guide.channels > 0), "guide",
                    "give both a source and a target guide, or neither");
  if (p.source_guide.channels > 0) {
    RETEX_CHECK_INPUT(p.source_guide.size == p.source.size, "source_guide", "source guide {}x{} differs from source {}x{}",
                      p.source_guide.size.width, p.source_guide.size.height, p.source.size.width, p.source.size.height);
    RETEX_CHECK_INPUT(p.target_guide.size == p.target.size, "target_guide", "target guide {}x{} differs from target {}x{}",
                      p.target_guide.size.width, p.target_guide.size.height, p.target.size.width, p.target.size.height);
    RETEX_CHECK_INPUT(p.source_guide.channels == p.target_guide.channels, "target_guide",
                      "guide channel counts differ ({} vs {})", p.source_guide.channels, p.target_guide.channels);
    layout.guide = p.source_guide.channels;
  }
  const int total = layout.colour + layout.guide;
  RETEX_CHECK_INPUT(total <= 8, "guide", "colour + guide channels must be at most 8, got {}", total);
  layout.nf4 = (total + 3) / 4;
  if (p.source_mask.channels > 0)
    RETEX_CHECK_INPUT(p.source_mask.size == p.source.size && p.source_mask.channels == 1, "source_mask",
                      "source mask must be 1 channel of the source's size");
  if (p.target_mask.channels > 0)
    RETEX_CHECK_INPUT(p.target_mask.size == p.target.size && p.target_mask.channels == 1, "target_mask",
                      "target mask must be 1 channel of the target's size");
  return layout;
}

}  // namespace detail

std::vector<PatchMatchPass> patchMatchSchedule(const PatchMatchOptions& options, cv::Size source) {
  options.check();
  const int r0 = options.search_radius > 0 ? options.search_radius : std::max(source.width, source.height);
  int n_random = 0, n_local = 0;
  for (int r = r0; r >= 1; r /= 2) ++n_random;
  for (int r = options.local_radius; r >= 1; r /= 2) ++n_local;
  std::vector<PatchMatchPass> passes;
  for (int it = 0; it < options.iterations; ++it) {
    int pass = 0;
    for (int k = options.max_jump; k >= 1; k /= 2, ++pass) {
      const bool wide = options.wide_search_passes == 0 || pass < options.wide_search_passes;
      passes.push_back({k, r0, wide ? n_random : 0, options.local_radius, n_local, -1});
    }
  }
  for (std::size_t p = 0; p < passes.size(); ++p)
    for (std::size_t q = p; q-- > 0;)
      if (passes[q].jump == passes[p].jump) {
        passes[p].repeat_of = int(q);
        break;
      }
  return passes;
}

cv::Mat usableCentres(const cv::Mat& source_mask, cv::Size source, int patch_size) {
  const int r = patch_size / 2;
  cv::Mat usable = cv::Mat::zeros(source, CV_8UC1);
  if (source_mask.empty()) {
    if (source.width > 2 * r && source.height > 2 * r)
      usable(cv::Rect(r, r, source.width - 2 * r, source.height - 2 * r)).setTo(1);
    return usable;
  }
  // Summed-area table of unusable pixels: a patch is usable when its sum is 0.
  cv::Mat bad(source, CV_8UC1);
  for (int y = 0; y < source.height; ++y)
    for (int x = 0; x < source.width; ++x) bad.at<uchar>(y, x) = source_mask.at<float>(y, x) > 0.5f ? 0 : 1;
  cv::Mat sat;
  cv::integral(bad, sat, CV_32S);
  for (int y = r; y < source.height - r; ++y)
    for (int x = r; x < source.width - r; ++x) {
      const int s = sat.at<int>(y + r + 1, x + r + 1) - sat.at<int>(y - r, x + r + 1) - sat.at<int>(y + r + 1, x - r) +
                    sat.at<int>(y - r, x - r);
      usable.at<uchar>(y, x) = s == 0 ? 1 : 0;
    }
  return usable;
}

std::vector<int> usableCentreList(const cv::Mat& usable) {
  std::vector<int> list;
  for (int y = 0; y < usable.rows; ++y)
    for (int x = 0; x < usable.cols; ++x)
      if (usable.at<uchar>(y, x)) list.push_back(y * usable.cols + x);
  RETEX_CHECK_INPUT(!list.empty(), "source_mask", "the source mask leaves no usable patch");
  return list;
}

double NnfMat::meanDistance() const {
  double sum = 0;
  std::size_t n = 0;
  for (int y = 0; y < match.rows; ++y)
    for (int x = 0; x < match.cols; ++x)
      if (match.at<cv::Vec2i>(y, x)[0] >= 0) {
        sum += distance.at<float>(y, x);
        ++n;
      }
  return n ? sum / double(n) : 0.0;
}

double NnfMat::sameMatchFraction(const NnfMat& other) const {
  RETEX_CHECK(match.size() == other.match.size(), "sameMatchFraction: field sizes differ");
  std::size_t same = 0, n = 0;
  for (int y = 0; y < match.rows; ++y)
    for (int x = 0; x < match.cols; ++x) {
      const cv::Vec2i a = match.at<cv::Vec2i>(y, x), b = other.match.at<cv::Vec2i>(y, x);
      if (a[0] < 0) continue;
      ++n;
      same += a == b;
    }
  return n ? double(same) / double(n) : 1.0;
}

NnfMat Nnf::download() const {
  NnfMat m;
  m.match.create(height, width, CV_32SC2);
  match.read(m.match.data, std::size_t(width) * height * sizeof(cl_int2));
  m.distance = distance.download();
  return m;
}

Nnf Nnf::upload(cl::Context& ctx, const NnfMat& nnf) {
  RETEX_CHECK_INPUT(nnf.match.type() == CV_32SC2 && nnf.distance.type() == CV_32FC1 &&
                        nnf.match.size() == nnf.distance.size() && nnf.match.isContinuous(),
                    "nnf", "an NNF needs a continuous CV_32SC2 match and a CV_32FC1 distance of the same size");
  Nnf d;
  d.width = nnf.match.cols;
  d.height = nnf.match.rows;
  d.match = cl::Buffer(ctx, std::size_t(d.width) * d.height * sizeof(cl_int2));
  d.match.write(nnf.match.data, d.match.bytes());
  d.distance = cl::DeviceImage::upload(ctx, nnf.distance);
  return d;
}

namespace {

cl::Buffer uploadBytes(cl::Context& ctx, const void* data, std::size_t bytes) {
  cl::Buffer b(ctx, std::max<std::size_t>(bytes, 1));
  if (bytes) b.write(data, bytes);
  return b;
}

// Features of one image on the device (see kernels/synth/patchmatch.cl).
cl::Buffer deviceFeatures(const cl::DeviceImage& image, const cl::DeviceImage& guide, const PatchMatchOptions& options,
                          const detail::FeatureLayout& layout) {
  cl::Context& ctx = image.context();
  cl::DeviceImage colour = options.convert_to_lab ? convertColor(image, ColorConversion::RgbToLab) : image;
  cl::Buffer feat(ctx, image.pixels() * 8 * layout.nf4);  // half4 per float4 of features
  cl::Defines defs{{"CH", std::to_string(colour.channels())},
                   {"CC", std::to_string(layout.colour)},
                   {"GCH", std::to_string(layout.guide)},
                   {"NF4", std::to_string(layout.nf4)}};
  auto k = ctx.kernel("synth/patchmatch", "pm_pack", defs);
  const cl::Buffer& g = layout.guide > 0 ? guide.buffer() : colour.buffer();
  ctx.run(k, {std::size_t(image.width()), std::size_t(image.height())}, colour, g,
          std::sqrt(options.guide_weight), image.width(), image.height(), feat);
  return feat;
}

cv::Mat targetMaskBytes(const cv::Mat& mask) {
  cv::Mat m(mask.size(), CV_8UC1);
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) m.at<uchar>(y, x) = mask.at<float>(y, x) > 0.5f ? 1 : 0;
  return m;
}

// Patch descriptors of one image's features (pm_desc_rows + pm_desc_cols).
struct DeviceDescriptors {
  cl::Buffer desc, norm;
};

DeviceDescriptors deviceDescriptors(cl::Context& ctx, const cl::Buffer& feat, int w, int h, int patch, int nf4,
                                    const cl::Defines& defines) {
  const std::vector<float> wts = detail::descriptorWeights(patch);
  cl::Buffer wb(ctx, wts.size() * sizeof(float));
  wb.write(wts.data(), wb.bytes());
  const std::size_t n = std::size_t(w) * h;
  cl::Buffer tmp(ctx, n * nf4 * 3 * 16);
  DeviceDescriptors d{cl::Buffer(ctx, n * nf4 * 64), cl::Buffer(ctx, n * 8)};
  const cl::Range range{std::size_t(w), std::size_t(h)};
  auto rows = ctx.kernel("synth/patchmatch", "pm_desc_rows", defines);
  auto cols = ctx.kernel("synth/patchmatch", "pm_desc_cols", defines);
  ctx.run(rows, range, feat, w, h, wb, tmp);
  ctx.run(cols, range, tmp, w, h, wb, d.desc, d.norm);
  return d;
}

// Everything the field kernels need, on the device.
struct DeviceProblem {
  cl::Buffer sf, tf, tpad, usable, list, tmask;  // tpad: tf with a replicated border of patch_size / 2 (pm_pad)
  DeviceDescriptors sd, td;
  int n_valid = 0, use_tmask = 0;
  cl::Defines defines;
};

detail::FeatureLayout layoutOf(const cl::DeviceImage& source, const cl::DeviceImage& target,
                               const PatchMatchOptions& options, const PatchMatchInputs& inputs) {
  options.check();
  return detail::checkProblem(
      {detail::shapeOf(source), detail::shapeOf(target), detail::shapeOf(inputs.source_guide),
       detail::shapeOf(inputs.target_guide), detail::shapeOf(inputs.source_mask), detail::shapeOf(inputs.target_mask)},
      options);
}

// The source half of prepare(): features, usable centres (and their list).
void prepareSourceSide(DeviceProblem& p, const cl::DeviceImage& source, const PatchMatchOptions& options,
                       const PatchMatchInputs& inputs, const detail::FeatureLayout& layout, bool need_list) {
  cl::Context& ctx = source.context();
  p.sf = deviceFeatures(source, inputs.source_guide, options, layout);
  cv::Mat usable = usableCentres(inputs.source_mask.empty() ? cv::Mat() : inputs.source_mask.download(),
                                 source.size(), options.patch_size);
  std::vector<int> list = usableCentreList(usable);  // throws if none
  p.usable = uploadBytes(ctx, usable.data, usable.total());
  p.n_valid = int(list.size());
  if (need_list) p.list = uploadBytes(ctx, list.data(), list.size() * sizeof(int));
}

// The target half: features (padded), mask; defines.
void prepareTargetSide(DeviceProblem& p, const cl::DeviceImage& target, const PatchMatchOptions& options,
                       const PatchMatchInputs& inputs, const detail::FeatureLayout& layout) {
  cl::Context& ctx = target.context();
  p.tf = deviceFeatures(target, inputs.target_guide, options, layout);
  if (!inputs.target_mask.empty()) {
    cv::Mat t = targetMaskBytes(inputs.target_mask.download());
    p.tmask = uploadBytes(ctx, t.data, t.total());
    p.use_tmask = 1;
  } else {
    p.tmask = cl::Buffer(ctx, 1);
  }
  p.defines = {{"PATCH_SIZE", std::to_string(options.patch_size)},
               {"NF4", std::to_string(layout.nf4)},
               {"SMASK", inputs.source_mask.empty() ? "0" : "1"}};
  const int pr = options.patch_size / 2, pw = target.width() + 2 * pr, ph = target.height() + 2 * pr;
  p.tpad = cl::Buffer(ctx, std::size_t(pw) * ph * 16 * layout.nf4);
  auto pad = ctx.kernel("synth/patchmatch", "pm_pad", p.defines);
  ctx.run(pad, {std::size_t(pw), std::size_t(ph)}, p.tf, target.width(), target.height(), p.tpad);
}

// need_list: the usable-centre list (pm_init); descriptors: the lower-bound filter's (pm_exact).
DeviceProblem prepare(const cl::DeviceImage& source, const cl::DeviceImage& target, const PatchMatchOptions& options,
                      const PatchMatchInputs& inputs, bool need_list, bool descriptors) {
  const detail::FeatureLayout layout = layoutOf(source, target, options, inputs);
  cl::Context& ctx = source.context();
  DeviceProblem p;
  prepareSourceSide(p, source, options, inputs, layout, need_list);
  prepareTargetSide(p, target, options, inputs, layout);
  if (descriptors) {
    p.sd = deviceDescriptors(ctx, p.sf, source.width(), source.height(), options.patch_size, layout.nf4, p.defines);
    p.td = deviceDescriptors(ctx, p.tf, target.width(), target.height(), options.patch_size, layout.nf4, p.defines);
  }
  return p;
}

Nnf emptyField(cl::Context& ctx, int w, int h) {
  Nnf n;
  n.width = w;
  n.height = h;
  n.match = cl::Buffer(ctx, std::size_t(w) * h * sizeof(cl_int2));
  n.distance = cl::DeviceImage(ctx, w, h, 1);
  return n;
}

}  // namespace

namespace {

// The field passes on a prepared problem (pm_init, then the schedule's pm_pass launches).
Nnf runPatchMatch(DeviceProblem& p, cl::Context& ctx, cv::Size ssize, int tw, int th, const PatchMatchOptions& options,
                  Rng& rng, const Nnf* initial) {
  if (initial)
    RETEX_CHECK_INPUT(initial->width == tw && initial->height == th, "initial",
                      "initial field {}x{} differs from target {}x{}", initial->width, initial->height, tw, th);
  const std::uint32_t seed = rng.nextU32();
  const int sw = ssize.width, sh = ssize.height;
  const cl::Range range{std::size_t(tw), std::size_t(th)};
  Nnf a = emptyField(ctx, tw, th), b = emptyField(ctx, tw, th);
  cl::Buffer dummy;
  if (!initial) dummy = cl::Buffer(ctx, sizeof(cl_int2));
  auto init = ctx.kernel("synth/patchmatch", "pm_init", p.defines);
  ctx.run(init, range, p.tpad, tw, th, p.sf, sw, sh, p.usable, p.list, p.n_valid, p.tmask, p.use_tmask,
          initial ? initial->match : dummy, initial ? 1 : 0, a.match, a.distance, seed);
  auto pass = ctx.kernel("synth/patchmatch", "pm_pass", p.defines);
  // Per pixel 1 + the last pass that changed its match (0: unchanged since pm_init).
  cl::Buffer stamp_a(ctx, std::size_t(tw) * th * sizeof(cl_int)), stamp_b(ctx, stamp_a.bytes());
  stamp_a.fillZero();
  // Per pixel the 5x5 window of centres around its best already tested (pm_pass).
  cl::Buffer tested(ctx, std::size_t(tw) * th * sizeof(cl_uint));
  tested.fillZero();
  int index = 0;
  for (const PatchMatchPass& s : patchMatchSchedule(options, ssize)) {
    ctx.run(pass, range, p.tpad, tw, th, p.sf, sw, sh, p.usable, a.match, a.distance, b.match, b.distance, stamp_a,
            stamp_b, tested, s.jump, s.repeat_of, s.radius, s.n_random, s.local_radius, s.n_local, seed, index++);
    std::swap(a, b);
    std::swap(stamp_a, stamp_b);
  }
  return a;
}

}  // namespace

Nnf patchmatch(const cl::DeviceImage& source, const cl::DeviceImage& target, const PatchMatchOptions& options,
               Rng& rng, const PatchMatchInputs& inputs, const Nnf* initial) {
  DeviceProblem p = prepare(source, target, options, inputs, true, false);
  return runPatchMatch(p, source.context(), source.size(), target.width(), target.height(), options, rng, initial);
}

PatchMatchSource preparePatchMatchSource(const cl::DeviceImage& source, const PatchMatchOptions& options,
                                         const PatchMatchInputs& inputs) {
  // Validated against the source itself as the target (the target's own checks come per call).
  PatchMatchInputs src_only;
  src_only.source_guide = inputs.source_guide;
  src_only.target_guide = inputs.source_guide;
  src_only.source_mask = inputs.source_mask;
  const detail::FeatureLayout layout = layoutOf(source, source, options, src_only);
  DeviceProblem p;
  prepareSourceSide(p, source, options, inputs, layout, true);
  PatchMatchSource s;
  s.image = source;
  s.source_guide = inputs.source_guide;
  s.source_mask = inputs.source_mask;
  s.features = p.sf;
  s.usable = p.usable;
  s.list = p.list;
  s.n_valid = p.n_valid;
  s.patch_size = options.patch_size;
  s.convert_to_lab = options.convert_to_lab;
  s.guide_weight = options.guide_weight;
  return s;
}

Nnf patchmatch(const PatchMatchSource& source, const cl::DeviceImage& target, const PatchMatchOptions& options,
               Rng& rng, const PatchMatchInputs& inputs, const Nnf* initial) {
  RETEX_CHECK_ARG(options.patch_size == source.patch_size && options.convert_to_lab == source.convert_to_lab &&
                      options.guide_weight == source.guide_weight,
                  "options", "patchmatch: patch_size, convert_to_lab and guide_weight must be the prepared source's");
  PatchMatchInputs in = inputs;
  in.source_guide = source.source_guide;
  in.source_mask = source.source_mask;
  const detail::FeatureLayout layout = layoutOf(source.image, target, options, in);
  DeviceProblem p;
  p.sf = source.features;
  p.usable = source.usable;
  p.list = source.list;
  p.n_valid = source.n_valid;
  prepareTargetSide(p, target, options, in, layout);
  return runPatchMatch(p, target.context(), source.image.size(), target.width(), target.height(), options, rng,
                       initial);
}

Nnf exactNnf(const cl::DeviceImage& source, const cl::DeviceImage& target, const PatchMatchOptions& options,
             const PatchMatchInputs& inputs) {
  DeviceProblem p = prepare(source, target, options, inputs, false, true);
  cl::Context& ctx = source.context();
  const int tw = target.width(), th = target.height();
  Nnf out = emptyField(ctx, tw, th);
  auto k = ctx.kernel("synth/patchmatch", "pm_exact", p.defines);
  ctx.run(k, {std::size_t(tw), std::size_t(th)}, p.tpad, tw, th, p.sf, source.width(), source.height(), p.td.desc,
          p.td.norm, p.sd.desc, p.sd.norm, p.usable,
          p.tmask, p.use_tmask, out.match, out.distance);
  return out;
}

}  // namespace retex
