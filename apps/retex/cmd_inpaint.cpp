// retex inpaint: fill the white part of a mask from the rest of the image (or from
// another image) by multi-scale PatchMatch completion (lib/synth/inpaint.h). Known
// pixels are written exactly as read; blending happens inside the mask only.
#include <algorithm>
#include <filesystem>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/memory.h"
#include "core/progress.h"
#include "core/summary.h"
#include "io/exr.h"
#include "io/image.h"
#include "synth/inpaint.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

struct InpaintFlags {
  std::string image;               // --image
  std::string mask;                // --mask (white = fill)
  std::string source;              // --source: fill from this image instead (optional)
  std::string output;              // -o
  std::string keep_intermediates;  // --keep-intermediates DIR
  std::string source_mask;         // --source-mask (white = may be copied)
  InpaintOptions options;          // --patch --levels --em-iterations --pm-iterations
  bool no_blend = false;           // --no-blend
};

void runInpaint(const CommonFlags& common, InpaintFlags& f) {
  applyCommonFlags(common);
  RETEX_CHECK_INPUT(!f.output.empty(), "-o", "an output file is required");
  RETEX_CHECK_INPUT(io::isImageExtension(f.output), "-o", "unknown output image extension '{}'",
                    fs::path(f.output).extension().string());
  if (!f.keep_intermediates.empty())
    RETEX_CHECK_INPUT(!fs::exists(f.keep_intermediates) || fs::is_directory(f.keep_intermediates),
                      "--keep-intermediates", "'{}' exists and is not a directory", f.keep_intermediates);
  {
    const std::vector<NamedPath> inputs{
        {f.image, "--image"}, {f.mask, "--mask"}, {f.source, "--source"}, {f.source_mask, "--source-mask"}};
    checkOutputSparesInputs(f.output, "-o", inputs);
    checkOutputSparesInputs(f.keep_intermediates, "--keep-intermediates", inputs);
  }
  InpaintOptions o = f.options;
  o.blend = !f.no_blend;
  try {
    o.check();
  } catch (const InvalidArgument& e) {
    std::string flag = e.subject() == "patch_size" ? "patch" : e.subject();
    std::replace(flag.begin(), flag.end(), '_', '-');
    throw InvalidInput(e.message(), "--" + flag);
  }
  Summary summary("inpaint");
  Stopwatch total, sw;
  io::ImageReadOptions ro;
  ro.channels = 3;
  const cv::Mat image = io::readImage(f.image, ro);
  // A coarse bound of the completion's working images per pixel (pyramids, NNFs, votes, blend).
  checkHostMemory(std::uint64_t(image.total()) * 160, fmt::format("completing the {}x{} image", image.cols, image.rows),
                  "--image");
  const cv::Mat mask = io::readMask(f.mask);  // InvalidInput naming the file when empty or unreadable
  RETEX_CHECK_INPUT(mask.size() == image.size(), f.mask, "mask {}x{} differs from the image {}x{} (--mask)", mask.cols,
                    mask.rows, image.cols, image.rows);
  cv::Mat source;
  if (!f.source.empty()) source = io::readImage(f.source, ro);
  InpaintGuides guides;
  if (!f.source_mask.empty()) {
    guides.source_mask = io::readMask(f.source_mask);
    const cv::Size want = source.empty() ? image.size() : source.size();
    RETEX_CHECK_INPUT(guides.source_mask.size() == want, f.source_mask, "source mask {}x{} differs from the {} {}x{} (--source-mask)",
                      guides.source_mask.cols, guides.source_mask.rows, source.empty() ? "image" : "source", want.width,
                      want.height);
  }
  summary.addTiming("read", sw.ms());
  const double hole_share = double(cv::countNonZero(mask)) / double(mask.total());

  auto ctx = openContext(common);
  sw.reset();
  InpaintResult r;
  // Progress on stderr (only on a terminal, not with --quiet): levels and EM iterations
  // weighted by their pixels, then the relabelling.
  ProgressFeed progress("inpaint");
  o.on_progress = std::ref(progress);
  try {
    r = inpaint(*ctx, image, mask, o, common.seed, source, guides);
    progress.finish();
  } catch (const InvalidInput& e) {
    // Name the flag of the input the library rejected.
    const std::string s = e.subject();
    const std::string flag = s == "mask"           ? f.mask
                             : s == "source_image" ? f.source
                             : s == "source_mask"  ? f.source_mask
                             : s == "image"        ? f.image
                                                   : s;
    throw InvalidInput(e.message(), flag);
  }
  summary.addTiming("inpaint", sw.ms());

  sw.reset();
  if (!f.keep_intermediates.empty()) {
    const fs::path dir(f.keep_intermediates);
    fs::create_directories(dir);
    for (std::size_t i = 0; i < r.scales.size(); ++i) {
      const fs::path p = dir / fmt::format("scale_{}.exr", i);  // 0 = coarsest
      io::writeImage(p, r.scales[i]);
      summary.addOutput(fmt::format("scale_{}", i), p);
    }
    std::vector<cv::Mat> planes(3);
    cv::Mat m2[2];
    cv::split(r.nnf.match, m2);
    m2[0].convertTo(planes[0], CV_32F);
    m2[1].convertTo(planes[1], CV_32F);
    planes[2] = r.nnf.distance;
    cv::Mat nnf;
    cv::merge(planes, nnf);
    io::writeExr(dir / "nnf.exr", nnf, {"match.x", "match.y", "distance"});
    summary.addOutput("nnf", dir / "nnf.exr");
  }
  io::writeImage(f.output, r.image);
  summary.addTiming("write", sw.ms());
  summary.addTiming("total", total.ms());

  auto& j = summary.json();
  j["image"] = f.image;
  j["mask"] = f.mask;
  if (!f.source.empty()) j["source"] = f.source;
  j["width"] = image.cols;
  j["height"] = image.rows;
  j["hole_share"] = hole_share;
  j["levels"] = r.scales.size();
  j["patch_size"] = o.patch_size;
  j["seed"] = common.seed;
  j["device"] = deviceJson(ctx->info());
  j["output"] = f.output;
  log().info("inpainted {} ({}x{}, hole {:.1f}%, {} levels)", f.output, image.cols, image.rows, 100 * hole_share,
             r.scales.size());
  if (common.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex inpaint: wrote {} ({}x{}, hole {:.1f}%)\n", f.output, image.cols, image.rows, 100 * hole_share);
}

}  // namespace

void addInpaintCommand(CLI::App& app) {
  auto common = std::make_shared<CommonFlags>();
  auto f = std::make_shared<InpaintFlags>();
  CLI::App* cmd =
      app.add_subcommand("inpaint", "Fill the white part of a mask from the rest of the image (PatchMatch completion)")
          ->footer(
              "Example:\n  retex inpaint --image photo.png --mask hole.png -o filled.png\n"
              "  retex inpaint --image photo.png --mask hole.png --source other.png -o filled.png "
              "--keep-intermediates steps/\n"
              "  retex inpaint --image chair.png --mask hole.png --source-region --periodic-start -o filled.png");
  addCommonFlags(cmd, *common);
  cmd->add_option("--image", f->image, "Input image (PNG/JPEG/TIFF/EXR)")->required();
  cmd->add_option("--mask", f->mask, "Mask of the same size: white (> 0.5, or alpha) = fill")->required();
  cmd->add_option("--source", f->source, "Take the patches from this image instead of the known part of --image");
  cmd->add_option("-o,--output", f->output, "Output image (known pixels as read)")->required();
  cmd->add_option("--patch", f->options.patch_size, "Patch side, odd, 3..15 (default 7)");
  cmd->add_option("--levels", f->options.levels, "Pyramid levels (default 0 = automatic)");
  cmd->add_option("--em-iterations", f->options.em_iterations, "EM iterations per level (default 0 = automatic)");
  cmd->add_option("--pm-iterations", f->options.pm_iterations, "PatchMatch iterations per EM step (default 0 = automatic)");
  cmd->add_flag("--no-blend", f->no_blend, "No Poisson blending of the seam inside the hole");
  cmd->add_option("--source-mask", f->source_mask,
                  "Only copy from the white part of this mask (image size; --source's size with --source)");
  cmd->add_flag("--source-region", f->options.source_region,
                "Copy only from the hole's own texture region (colour/texture clustering around the hole)");
  cmd->add_flag("--periodic-start", f->options.periodic_start,
                "Regular pattern around the hole: start from copies at its period and phase");
  cmd->add_option("--keep-intermediates", f->keep_intermediates,
                  "Write the filled image per level (scale_0.exr = coarsest) and the final NNF (nnf.exr) here");
  cmd->callback([common, f] { runInpaint(*common, *f); });
}

}  // namespace retex::app
