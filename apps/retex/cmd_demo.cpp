// retex demo: the main job on the bundled sample (apps/retex/sample/pello_permissive).
// It runs the image kernels on the sample photo (Gaussian pyramid down/up, CIELab and
// YCbCr round trips, bilinear remapping), each checked against its C++ twin, then the
// pipelines (demo_pipelines.cpp: texture synthesis, completion, image retexturing, UV
// charts, textured rendering and export), then the main job (demo_transfer.cpp: photo ->
// shape texture transfer and propagation to a generated collection), and writes the
// outputs, previews and summary.json into ./out/demo (or -o DIR).
#include <cmath>
#include <cstdio>
#include <iostream>

#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "commands.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/summary.h"
#include "imgproc/color.h"
#include "imgproc/pyramid.h"
#include "imgproc/resample.h"
#include "io/image.h"
#include "demo_pipelines.h"
#include "sample.h"

namespace retex::app {

namespace {

struct DemoOptions {
  std::string out_dir = "out/demo";  // -o: where outputs and summary.json go (relative to the working directory)
};

double maxAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a.reshape(1), b.reshape(1), cv::NORM_INF);
}

cv::Mat decodeSample(const std::string& name) {
  const cv::Mat rgba = io::decodeImage(sample::file(name), "bundled sample " + name);
  RETEX_CHECK(rgba.channels() == 4, "bundled sample {} is not an RGBA image", name);
  return rgba;
}

// Levels side by side on a transparent strip, bottom-aligned (a classic pyramid preview).
cv::Mat pyramidStrip(const std::vector<cv::Mat>& levels) {
  int w = 0;
  for (const auto& l : levels) w += l.cols + 4;
  cv::Mat strip(levels[0].rows, w, levels[0].type(), cv::Scalar::all(0));
  int x = 0;
  for (const auto& l : levels) {
    l.copyTo(strip(cv::Rect(x, strip.rows - l.rows, l.cols, l.rows)));
    x += l.cols + 4;
  }
  return strip;
}

// map(x, y) = source pixel seen at (x, y) through a homography (the photo on a tilted plane).
cv::Mat perspectiveMap(cv::Size size) {
  const float w = static_cast<float>(size.width), h = static_cast<float>(size.height);
  std::vector<cv::Point2f> dst_quad{{0.18f * w, 0.08f * h}, {0.82f * w, 0.08f * h}, {w - 1, h - 1}, {0, h - 1}};
  std::vector<cv::Point2f> src_quad{{0, 0}, {w - 1, 0}, {w - 1, h - 1}, {0, h - 1}};
  cv::Matx33d H = cv::getPerspectiveTransform(dst_quad, src_quad);  // dst -> src
  cv::Mat map(size, CV_32FC2);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      cv::Vec3d p = H * cv::Vec3d(x, y, 1);
      map.at<cv::Vec2f>(y, x) = {float(p[0] / p[2]), float(p[1] / p[2])};
    }
  return map;
}

// A swirl around the centre: angle falls off with radius.
cv::Mat swirlMap(cv::Size size) {
  cv::Mat map(size, CV_32FC2);
  const double cx = size.width / 2.0, cy = size.height / 2.0, r0 = std::min(cx, cy);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      double dx = x - cx, dy = y - cy, r = std::hypot(dx, dy);
      double a = 2.0 * std::exp(-r / (0.5 * r0));
      double c = std::cos(a), s = std::sin(a);
      map.at<cv::Vec2f>(y, x) = {float(cx + c * dx - s * dy), float(cy + s * dx + c * dy)};
    }
  return map;
}

// Lab shown as colours: L/100, (a+128)/255, (b+128)/255.
cv::Mat labPreview(const cv::Mat& lab) {
  cv::Mat out = lab.clone();
  out.forEach<cv::Vec4f>([](cv::Vec4f& p, const int*) {
    p = {p[0] / 100.0f, (p[1] + 128.0f) / 255.0f, (p[2] + 128.0f) / 255.0f, p[3]};
  });
  return out;
}

void runDemo(const CommonFlags& flags, const DemoOptions& options) {
  applyCommonFlags(flags);
  const fs::path final_out = fs::absolute(options.out_dir);
  auto ctx = openContext(flags);  // before creating anything: a bad --device leaves no empty output dir
  // Everything is written into a hidden sibling and moved into place at the end, so an
  // interrupted or failed demo leaves no partial folder and a previous demo output intact.
  StagedDir staged(final_out, "-o");
  const fs::path out = staged.create();
  Summary summary("demo");
  summary.json()["device"] = deviceJson(ctx->info());
  summary.json()["inputs"] = {{"sample", "pello_permissive/photo.png (bundled, see apps/retex/sample/ATTRIBUTION.md)"}};
  summary.json()["options"] = {{"seed", flags.seed}, {"out_dir", final_out.string()}};
  log().info("demo on {} -> {}", ctx->info().label(), final_out.string());

  Progress progress("demo", 6);
  auto save = [&](const std::string& role, const std::string& file, const cv::Mat& img) {
    io::writeImage(out / file, img);
    summary.addOutput(role, file);
  };

  cv::Mat photo = decodeSample("pello_permissive/photo.png");
  save("input", "input.png", photo);
  cl::DeviceImage d_photo = cl::DeviceImage::upload(*ctx, photo);

  {  // Gaussian pyramid down and up.
    ScopedStage stage(summary, "pyramid");
    PyramidOptions po;
    po.min_size = 16;
    auto levels = gaussianPyramid(d_photo, po);
    cl::DeviceImage up = pyrUp(levels[1], photo.size());
    std::vector<cv::Mat> host;
    for (const auto& l : levels) host.push_back(l.download());
    auto twin = ref::gaussianPyramid(photo, po);
    double diff = 0;
    for (size_t i = 0; i < host.size(); ++i) diff = std::max(diff, maxAbsDiff(host[i], twin[i]));
    cv::Mat up_host = up.download();
    summary.addQuality("pyramid_levels", static_cast<double>(levels.size()));
    summary.addQuality("pyramid_kernel_vs_twin_max_abs", diff);
    summary.addQuality("pyr_up_kernel_vs_twin_max_abs", maxAbsDiff(up_host, ref::pyrUp(twin[1], photo.size())));
    summary.addQuality("pyr_down_up_psnr_db", cv::PSNR(up_host, photo, 1.0));
    save("pyramid", "pyramid.png", pyramidStrip(host));
    save("pyr_up", "pyr_up.png", up_host);
  }
  progress.advance();

  {  // Colour spaces.
    ScopedStage stage(summary, "color");
    cl::DeviceImage lab = convertColor(d_photo, ColorConversion::RgbToLab);
    cl::DeviceImage rgb_back = convertColor(lab, ColorConversion::LabToRgb);
    cl::DeviceImage ycc = convertColor(d_photo, ColorConversion::RgbToYCbCr);
    cl::DeviceImage ycc_back = convertColor(ycc, ColorConversion::YCbCrToRgb);
    cv::Mat lab_h = lab.download(), ycc_h = ycc.download();
    summary.addQuality("lab_kernel_vs_twin_max_abs", maxAbsDiff(lab_h, ref::convertColor(photo, ColorConversion::RgbToLab)));
    summary.addQuality("ycbcr_kernel_vs_twin_max_abs",
                       maxAbsDiff(ycc_h, ref::convertColor(photo, ColorConversion::RgbToYCbCr)));
    summary.addQuality("lab_roundtrip_max_abs", maxAbsDiff(rgb_back.download(), photo));
    summary.addQuality("ycbcr_roundtrip_max_abs", maxAbsDiff(ycc_back.download(), photo));
    save("lab", "lab.png", labPreview(lab_h));
    cv::Mat luma;
    cv::extractChannel(ycc_h, luma, 0);
    save("luma", "luma.png", luma);
  }
  progress.advance();

  {  // Bilinear resampling through coordinate maps.
    ScopedStage stage(summary, "remap");
    RemapOptions ro;  // constant border, transparent black
    double diff = 0;
    for (auto [name, map] : {std::pair{"perspective", perspectiveMap(photo.size())},
                             std::pair{"swirl", swirlMap(photo.size())}}) {
      cl::DeviceImage d_map = cl::DeviceImage::upload(*ctx, map);
      cv::Mat warped = remapBilinear(d_photo, d_map, ro).download();
      diff = std::max(diff, maxAbsDiff(warped, ref::remapBilinear(photo, map, ro)));
      save(std::string("remap_") + name, std::string("remap_") + name + ".png", warped);
    }
    summary.addQuality("remap_kernel_vs_twin_max_abs", diff);
  }
  progress.advance();
  runDemoPipelines(*ctx, photo, flags.seed, out, summary, save);
  runDemoVideo(*ctx, photo, flags.seed, out, summary, save);
  progress.advance();
  runDemoTransfer(*ctx, photo, flags.seed, out, final_out, summary);
  runDemoVolume(*ctx, flags.seed, out, summary);
  runDemoColorize(*ctx, photo, flags.seed, out, summary);
  runDemoInsert(*ctx, photo, out, summary);
  progress.advance();
  ctx->finish();
  summary.addOutput("summary", "summary.json");
  summary.write(out / "summary.json");
  staged.commit();
  progress.advance();
  progress.finish();

  if (flags.json) {
    std::cout << summary.json().dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  } else {
    const auto& q = summary.json()["quality"];
    std::printf("retex demo: wrote %zu files to %s\n", summary.json()["outputs"].size(), final_out.string().c_str());
    std::printf("  device: %s\n", ctx->info().label().c_str());
    for (auto it = summary.json()["timings_ms"].begin(); it != summary.json()["timings_ms"].end(); ++it)
      std::printf("  %-16s %8.1f ms\n", it.key().c_str(), it.value().get<double>());
    std::printf("  kernel vs twin (max abs): pyramid %.2g, lab %.2g, ycbcr %.2g, remap %.2g\n",
                q["pyramid_kernel_vs_twin_max_abs"].get<double>(), q["lab_kernel_vs_twin_max_abs"].get<double>(),
                q["ycbcr_kernel_vs_twin_max_abs"].get<double>(), q["remap_kernel_vs_twin_max_abs"].get<double>());
    std::printf("  quilt BDS %.2f, optimize BDS %.2f, inpaint PSNR %.1f dB, retexture coverage %.1f%%, %d UV charts\n",
                q["quilt_bds"].get<double>(), q["optimize_bds"].get<double>(), q["inpaint_psnr_db"].get<double>(),
                100 * q["retexture_field_coverage"].get<double>(), int(q["uv_charts"].get<double>()));
    std::printf("  transfer: %d patches, %d material groups, %.0f texels per unit; propagated to %d meshes "
                "(at most %.0f ms each)\n",
                int(q["transfer_patches"].get<double>()), int(q["transfer_material_groups"].get<double>()),
                q["transfer_texels_per_unit"].get<double>(), int(q["propagate_meshes"].get<double>()),
                summary.json()["propagate_max_ms_per_mesh"].get<double>());
    std::printf("  look at: transfer/renders/estimated_view.png transfer/shape.glb propagate/*/renders/novel_view.png\n"
                "           synth_quilt.png retexture.png inpaint.png render_novel_view.png\n");
    std::printf("  summary: %s\n", (final_out / "summary.json").string().c_str());
  }
}

}  // namespace

void addDemoCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto options = std::make_shared<DemoOptions>();
  CLI::App* cmd =
      app.add_subcommand("demo", "Run the main job on the bundled sample; writes outputs + summary.json")
          ->footer("Example:\n  retex demo               # writes ./out/demo/\n  retex demo -o /tmp/d --json");
  addCommonFlags(cmd, *flags);
  cmd->add_option("-o,--out", options->out_dir, "Output directory")->capture_default_str();
  cmd->callback([flags, options] { runDemo(*flags, *options); });
}

}  // namespace retex::app
