// Benchmarks for lib/imgproc: pyramid, remap, colour conversions.
#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "bench.h"
#include "imgproc/color.h"
#include "imgproc/pyramid.h"
#include "imgproc/resample.h"
#include "support/cl_support.h"

namespace retex::bench {

namespace {

constexpr int kChannels = 3;

// Median over `reps` of the summed device times of several launches (after one warm-up).
double medianKernelMsSum(int reps, const std::function<std::vector<::cl::Event>()>& launch) {
  for (auto& e : launch()) e.wait();
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    double sum = 0;
    for (auto& e : launch()) sum += cl::eventMs(e);
    t.push_back(sum);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Per-pixel kernels read the source and write the destination once.
double bytesOf(int w, int h, int in_ch, int out_w, int out_h, int out_ch) {
  return 4.0 * (double(w) * h * in_ch + double(out_w) * out_h * out_ch);
}

cv::Mat swirl(cv::Size s) {
  cv::Mat map(s, CV_32FC2);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      double dx = x - s.width / 2.0, dy = y - s.height / 2.0, a = 0.3 * std::exp(-std::hypot(dx, dy) / s.width);
      map.at<cv::Vec2f>(y, x) = {float(s.width / 2.0 + std::cos(a) * dx - std::sin(a) * dy),
                                 float(s.height / 2.0 + std::sin(a) * dx + std::cos(a) * dy)};
    }
  return map;
}

Case colorCase(const std::string& name, ColorConversion conv, int cv_code) {
  return {name, [=](cl::Context& ctx, int n, const BenchConfig& cfg) {
            cv::Mat img = test::randomImage({n, n}, kChannels, 1);
            if (conv == ColorConversion::LabToRgb) img = ref::convertColor(img, ColorConversion::RgbToLab);
            auto d = cl::DeviceImage::upload(ctx, img);
            cl::DeviceImage out(ctx, n, n, kChannels);
            auto k = ctx.kernel("imgproc/color", colorKernelName(conv), {{"CH", std::to_string(kChannels)}});
            double km = medianKernelMs(cfg.reps, [&] { return ctx.run(k, {size_t(n), size_t(n)}, d, out, n, n); });
            double tm = medianMs(cfg.twin_reps, [&] { (void)ref::convertColor(img, conv); });
            cv::Mat dst;
            double om = medianMs(cfg.twin_reps, [&] { cv::cvtColor(img, dst, cv_code); });
            return record(name, n, n, kChannels, ctx, km, tm, om, bytesOf(n, n, kChannels, n, n, kChannels));
          }};
}

}  // namespace

std::vector<Case> imgprocCases() {
  std::vector<Case> cases;
  cases.push_back({"pyr_down", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     cv::Mat img = test::randomImage({n, n}, kChannels, 1);
                     auto d = cl::DeviceImage::upload(ctx, img);
                     cv::Size o = pyrDownSize(img.size());
                     cl::DeviceImage tmp(ctx, o.width, n, kChannels), out(ctx, o.width, o.height, kChannels);
                     const cl::Defines defs{{"CH", std::to_string(kChannels)}};
                     auto rows = ctx.kernel("imgproc/pyramid", "pyr_down_rows", defs);
                     auto cols = ctx.kernel("imgproc/pyramid", "pyr_down_cols", defs);
                     double km = medianKernelMsSum(cfg.reps, [&] {
                       return std::vector<::cl::Event>{
                           ctx.run(rows, {size_t(o.width), size_t(n)}, d, n, n, tmp, o.width),
                           ctx.run(cols, {size_t(o.width), size_t(o.height)}, tmp, o.width, n, out, o.height)};
                     });
                     double tm = medianMs(cfg.twin_reps, [&] { (void)ref::pyrDown(img); });
                     cv::Mat dst;
                     double om = medianMs(cfg.twin_reps, [&] { cv::pyrDown(img, dst); });
                     // source and destination once; the row pass's temporary is written and read once more
                     return record("pyr_down", n, n, kChannels, ctx, km, tm, om,
                                   bytesOf(n, n, kChannels, o.width, o.height, kChannels) +
                                       2.0 * 4.0 * o.width * n * kChannels);
                   }});
  cases.push_back({"pyr_up", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     int s = n / 2;
                     cv::Mat img = test::randomImage({s, s}, kChannels, 1);
                     auto d = cl::DeviceImage::upload(ctx, img);
                     cl::DeviceImage tmp(ctx, n, s, kChannels), out(ctx, n, n, kChannels);
                     const cl::Defines defs{{"CH", std::to_string(kChannels)}};
                     auto rows = ctx.kernel("imgproc/pyramid", "pyr_up_rows", defs);
                     auto cols = ctx.kernel("imgproc/pyramid", "pyr_up_cols", defs);
                     double km = medianKernelMsSum(cfg.reps, [&] {
                       return std::vector<::cl::Event>{ctx.run(rows, {size_t(n), size_t(s)}, d, s, s, tmp, n),
                                                       ctx.run(cols, {size_t(n), size_t(n)}, tmp, n, s, out, n)};
                     });
                     double tm = medianMs(cfg.twin_reps, [&] { (void)ref::pyrUp(img); });
                     cv::Mat dst;
                     double om = medianMs(cfg.twin_reps, [&] { cv::pyrUp(img, dst); });
                     return record("pyr_up", n, n, kChannels, ctx, km, tm, om,
                                   bytesOf(s, s, kChannels, n, n, kChannels) + 2.0 * 4.0 * n * s * kChannels);
                   }});
  cases.push_back({"remap_bilinear", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     cv::Mat img = test::randomImage({n, n}, kChannels, 1);
                     cv::Mat map = swirl(img.size());
                     auto d = cl::DeviceImage::upload(ctx, img);
                     auto dm = cl::DeviceImage::upload(ctx, map);
                     cl::DeviceImage out(ctx, n, n, kChannels);
                     auto k = ctx.kernel("imgproc/resample", "remap_bilinear",
                                         {{"CH", std::to_string(kChannels)}, {"BORDER", "0"}});
                     cl_float4 border = {{0, 0, 0, 0}};
                     double km = medianKernelMs(cfg.reps, [&] {
                       return ctx.run(k, {size_t(n), size_t(n)}, d, n, n, dm, out, n, n, border);
                     });
                     double tm = medianMs(cfg.twin_reps, [&] { (void)ref::remapBilinear(img, map); });
                     cv::Mat dst;
                     double om = medianMs(cfg.twin_reps, [&] { cv::remap(img, dst, map, cv::noArray(), cv::INTER_LINEAR); });
                     // source + map + destination, each touched once
                     return record("remap_bilinear", n, n, kChannels, ctx, km, tm, om,
                                   bytesOf(n, n, kChannels, n, n, kChannels) + 8.0 * n * n);
                   }});
  cases.push_back(colorCase("rgb_to_lab", ColorConversion::RgbToLab, cv::COLOR_RGB2Lab));
  cases.push_back(colorCase("lab_to_rgb", ColorConversion::LabToRgb, cv::COLOR_Lab2RGB));
  cases.push_back(colorCase("rgb_to_ycbcr", ColorConversion::RgbToYCbCr, cv::COLOR_RGB2YCrCb));
  cases.push_back(colorCase("ycbcr_to_rgb", ColorConversion::YCbCrToRgb, cv::COLOR_YCrCb2RGB));
  return cases;
}

}  // namespace retex::bench
