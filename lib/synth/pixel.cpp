// OpenCL wrapper of kernels/synth/pixel.cl: uploads the host plan (lib/synth/pixel_plan.cpp)
// once per level and runs the level loop (detail::runPixelSynth) with device passes.
#include <memory>
#include <string>

#include "core/error.h"

#include "cl/buffer.h"
#include "synth/pixel.h"

namespace retex {

namespace {

using detail::PixelLevelPlan;
using detail::PixelPlan;

template <typename T>
cl::Buffer upload(cl::Context& ctx, const std::vector<T>& v) {
  const std::size_t bytes = std::max<std::size_t>(16, v.size() * sizeof(T));
  cl::Buffer b(ctx, bytes, CL_MEM_READ_ONLY);
  if (!v.empty()) b.write(v.data(), v.size() * sizeof(T));
  return b;
}

struct DeviceLevel {
  cl::Buffer ex_lab, ex_feat, sim, ex_frame, tgt_frame, ex_bin, tgt_bin, bin_start, bin_pixels, offsets, proj, mean, tgt_mask;
  cl::Buffer s, tmp;
};

class DeviceBackend final : public detail::PixelBackend {
 public:
  DeviceBackend(cl::Context& ctx, const PixelPlan& plan, const cl::Defines& defines) : ctx_(ctx), plan_(plan) {
    k_init_ = ctx.kernel("synth/pixel", "pixel_init", defines);
    k_up_ = ctx.kernel("synth/pixel", "pixel_upsample", defines);
    k_corr_ = ctx.kernel("synth/pixel", "pixel_correct", defines);
    for (const PixelLevelPlan& L : plan.levels) {
      DeviceLevel d;
      d.ex_lab = upload(ctx, L.ex_lab);
      d.ex_feat = upload(ctx, L.ex_feat);
      d.sim = upload(ctx, L.sim);
      d.ex_frame = upload(ctx, L.ex_frame);
      d.tgt_frame = upload(ctx, L.tgt_frame);
      d.ex_bin = upload(ctx, L.ex_bin);
      d.tgt_bin = upload(ctx, L.tgt_bin);
      d.bin_start = upload(ctx, L.bin_start);
      d.bin_pixels = upload(ctx, L.bin_pixels);
      d.offsets = upload(ctx, L.offsets);
      d.proj = upload(ctx, L.projection);
      d.mean = upload(ctx, L.mean);
      d.tgt_mask = upload(ctx, L.tgt_mask);
      const std::size_t bytes = std::size_t(L.tgt_size.area()) * sizeof(cl_int2);
      d.s = cl::Buffer(ctx, bytes);
      d.tmp = cl::Buffer(ctx, bytes);
      levels_.push_back(std::move(d));
    }
  }

  void init(int level, std::uint32_t seed, int block) override {
    const PixelLevelPlan& L = plan_.levels[level];
    DeviceLevel& d = levels_[level];
    const int w = L.tgt_size.width, h = L.tgt_size.height;
    ctx_.run(k_init_, {std::size_t(w), std::size_t(h)}, d.s, w, h, L.ex_size.width, L.ex_size.height, L.margin,
             d.tgt_bin, d.bin_start, d.bin_pixels, block, cl_uint(seed), level);
  }

  void upsample(int level, std::uint32_t seed, float jitter) override {
    const PixelLevelPlan& L = plan_.levels[level];
    const PixelLevelPlan& P = plan_.levels[level + 1];
    DeviceLevel& d = levels_[level];
    DeviceLevel& pd = levels_[level + 1];
    const int w = L.tgt_size.width, h = L.tgt_size.height;
    ctx_.run(k_up_, {std::size_t(w), std::size_t(h)}, pd.s, P.tgt_size.width, d.s, w, h, L.ex_size.width,
             L.ex_size.height, L.margin, P.ex_size.width, pd.ex_frame, pd.tgt_frame, jitter, cl_uint(seed), level);
  }

  void correct(int level, int pass, int sub, int g, std::uint32_t seed, int n_random, float kappa_scale) override {
    const PixelLevelPlan& L = plan_.levels[level];
    DeviceLevel& d = levels_[level];
    const int w = L.tgt_size.width, h = L.tgt_size.height, ox0 = sub % g, oy0 = sub / g;
    if (ox0 >= w || oy0 >= h) return;
    d.tmp.copyFrom(d.s);
    const std::size_t gx = std::size_t((w - ox0 + g - 1) / g), gy = std::size_t((h - oy0 + g - 1) / g);
    ctx_.run(k_corr_, {gx, gy}, d.tmp, d.s, w, h, ox0, oy0, g, d.ex_lab, d.ex_feat, d.sim, plan_.k, L.ex_size.width,
             L.ex_size.height, L.margin, d.ex_frame, d.tgt_frame, d.ex_bin, d.tgt_bin, d.bin_start, d.bin_pixels,
             d.offsets, int(L.offsets.size()), d.proj, d.mean, kappa_scale, cl_uint(seed), level, pass, sub, n_random,
             d.tgt_mask);
  }

  cv::Mat coords(int level) override {
    const PixelLevelPlan& L = plan_.levels[level];
    cv::Mat m(L.tgt_size, CV_32SC2);
    levels_[level].s.read(m.data, m.total() * sizeof(cl_int2));
    return m;
  }

 private:
  cl::Context& ctx_;
  const PixelPlan& plan_;
  ::cl::Kernel k_init_, k_up_, k_corr_;
  std::vector<DeviceLevel> levels_;
};

cl::Defines pixelDefines(const PixelSynthOptions& options, const PixelPlan& plan) {
  return {{"DIMS", std::to_string(options.pca_dims)},
          {"FRAMES", plan.frames ? "1" : "0"},
          {"CONTROL", plan.control ? "1" : "0"},
          {"MASK", plan.masked ? "1" : "0"}};
}

}  // namespace

PixelSynthResult pixelSynth(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const PixelSynthOptions& options,
                            Rng& rng, const PixelSynthInputs& inputs, const PixelLevelCallback& on_level) {
  const PixelPlan plan = detail::buildPixelPlan(exemplar, size, options, inputs);
  const std::uint32_t seed = rng.nextU32();
  DeviceBackend backend(ctx, plan, pixelDefines(options, plan));
  return detail::runPixelSynth(plan, options, seed, backend, on_level);
}

struct PixelSynthRun::Impl {
  PixelPlan plan;
  PixelSynthOptions options;
  std::uint32_t seed = 0;
  std::unique_ptr<DeviceBackend> backend;
  int next = -1;
  PixelSynthResult result;
};

PixelSynthRun::PixelSynthRun(cl::Context& ctx, PixelPlan plan, const PixelSynthOptions& options, Rng& rng)
    : impl_(std::make_unique<Impl>()) {
  options.check();
  RETEX_CHECK_ARG(!plan.levels.empty() && int(plan.levels.size()) == options.levels &&
                      plan.levels[0].tgt_size.area() > 0,
                  "plan", "the plan must have options.levels levels and an attached target");
  impl_->plan = std::move(plan);
  impl_->options = options;
  impl_->seed = rng.nextU32();
  impl_->backend = std::make_unique<DeviceBackend>(ctx, impl_->plan, pixelDefines(options, impl_->plan));
  impl_->next = int(impl_->plan.levels.size()) - 1;
}

PixelSynthRun::~PixelSynthRun() = default;
PixelSynthRun::PixelSynthRun(PixelSynthRun&&) noexcept = default;
PixelSynthRun& PixelSynthRun::operator=(PixelSynthRun&&) noexcept = default;

int PixelSynthRun::levels() const { return int(impl_->plan.levels.size()); }
int PixelSynthRun::nextLevel() const { return impl_->next; }

PixelLevel PixelSynthRun::step() {
  Impl& m = *impl_;
  RETEX_CHECK_ARG(m.next >= 0, "step", "the synthesis is already finished");
  const int l = m.next--;
  detail::runPixelLevel(m.plan, m.options, m.seed, *m.backend, l);
  PixelLevel lv = detail::pixelLevelResult(m.plan, *m.backend, l);
  if (l == 0) {
    m.result.coords = lv.coords;
    m.result.image = lv.image;
    m.result.levels = levels();
  }
  return lv;
}

PixelSynthResult PixelSynthRun::result() const {
  RETEX_CHECK_ARG(impl_->next < 0, "step", "the synthesis has levels left to run");
  return impl_->result;
}

}  // namespace retex
