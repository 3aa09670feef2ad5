#include "synth/vote.h"

#include <cmath>
#include <string>

namespace retex {

void VoteOptions::check() const {
  RETEX_CHECK_ARG(patch_size >= 1 && patch_size <= 31 && patch_size % 2 == 1, "patch_size",
                  "vote patch_size must be odd and in [1, 31], got {}", patch_size);
  RETEX_CHECK_ARG(std::isfinite(weight_power) && weight_power >= 0.0f, "weight_power",
                  "weight_power must be finite and >= 0, got {}", weight_power);
  RETEX_CHECK_ARG(std::isfinite(sigma2) && sigma2 > 0.0f, "sigma2", "sigma2 must be finite and > 0, got {}", sigma2);
}

cl::Buffer uploadByteMask(cl::Context& ctx, const cv::Mat& mask) {
  RETEX_CHECK_INPUT(mask.type() == CV_8UC1 && !mask.empty(), "mask", "a vote mask must be a non-empty CV_8UC1 image");
  cv::Mat m = (mask != 0) / 255;
  cl::Buffer b(ctx, m.total());
  b.write(m.data, m.total());
  return b;
}

cl::DeviceImage vote(const cl::DeviceImage& source, const Nnf& nnf, const VoteOptions& options,
                     const cl::DeviceImage* base, const cl::Buffer* vote_mask) {
  options.check();
  RETEX_CHECK_INPUT(!source.empty() && source.channels() >= 1 && source.channels() <= 4, "source",
                    "vote needs a 1-4 channel source");
  RETEX_CHECK_INPUT(nnf.width > 0 && nnf.height > 0, "nnf", "vote needs a non-empty field");
  cl::Context& ctx = source.context();
  const int tw = nnf.width, th = nnf.height, ch = source.channels();
  const cl::Defines defs{{"CH", std::to_string(ch)}};
  auto kw = ctx.kernel("synth/vote", "em_weights", defs);
  const float scale = 1.0f / (float(options.patch_size * options.patch_size) * options.sigma2);
  const int n = tw * th;
  cl::Buffer weight(ctx, std::size_t(n) * sizeof(float));
  ctx.run(kw, {std::size_t(n), 1}, nnf.match, nnf.distance, n, options.weight_power, scale, weight);
  return voteWeighted(source, nnf, weight, options.patch_size, base, vote_mask);
}

cl::DeviceImage voteWeighted(const cl::DeviceImage& source, const Nnf& nnf, const cl::Buffer& weight, int patch_size,
                             const cl::DeviceImage* base, const cl::Buffer* vote_mask) {
  RETEX_CHECK_ARG(patch_size >= 1 && patch_size <= 31 && patch_size % 2 == 1, "patch_size",
                  "vote patch_size must be odd and in [1, 31], got {}", patch_size);
  RETEX_CHECK_INPUT(!source.empty() && source.channels() >= 1 && source.channels() <= 4, "source",
                    "vote needs a 1-4 channel source");
  RETEX_CHECK_INPUT(nnf.width > 0 && nnf.height > 0, "nnf", "vote needs a non-empty field");
  cl::Context& ctx = source.context();
  const int tw = nnf.width, th = nnf.height, ch = source.channels();
  RETEX_CHECK_INPUT(weight.bytes() >= std::size_t(tw) * th * sizeof(float), "weights", "vote weights smaller than the field");
  cl::DeviceImage zero;
  if (base) {
    RETEX_CHECK_INPUT(base->width() == tw && base->height() == th && base->channels() == ch, "base",
                      "vote base {}x{}x{} differs from the field {}x{} with {} channels", base->width(), base->height(),
                      base->channels(), tw, th, ch);
  } else {
    zero = cl::DeviceImage(ctx, tw, th, ch);
    zero.buffer().fillZero();
  }
  if (vote_mask)
    RETEX_CHECK_INPUT(vote_mask->bytes() >= std::size_t(tw) * th, "vote_mask", "vote mask smaller than the field");
  cl::Buffer dummy;
  if (!vote_mask) dummy = cl::Buffer(ctx, 1);
  cl::DeviceImage out(ctx, tw, th, ch);
  const cl::Defines defs{{"CH", std::to_string(ch)}};
  auto k = ctx.kernel("synth/vote", "em_vote", defs);
  ctx.run(k, {std::size_t(tw), std::size_t(th)}, source, source.width(), source.height(), nnf.match, weight, tw, th,
          patch_size, vote_mask ? *vote_mask : dummy, vote_mask ? 1 : 0, base ? *base : zero, out);
  return out;
}

}  // namespace retex
