// retex synth: texture synthesis from an exemplar.
//   --method quilt     image quilting (Efros & Freeman 2001), lib/synth/quilt.h
//   --method optimize  texture optimization (Kwatra et al. 2005), optionally region-guided, lib/synth/optimize.h
//   --method pixel     pixel-based multi-resolution synthesis (Wei & Levoy 2000 family), synth_pixel_cli.cpp
// All inputs are read and checked before any device work, and the output is written
// atomically, so bad input leaves nothing behind.
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <opencv2/core.hpp>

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
#include "synth/metrics.h"
#include "synth/optimize.h"
#include "synth/quilt.h"
#include "synth_cli.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

struct SynthFlags {
  std::string method = "quilt";  // --method: quilt | optimize | pixel
  std::string size;              // --size: output WxH
  // quilt
  int block = 0;                 // --block: block side (0 = auto)
  int overlap = 0;               // --overlap: overlap in pixels (0 = block / 6)
  float tolerance = 0.1f;        // --tolerance: candidate tolerance over the best error
  // optimize
  int patch = 7;                 // --patch: patch side, odd
  std::string source_guide;      // --source-guide: guide image of the exemplar
  std::string target_guide;      // --target-guide: guide image of the output
  float guide_weight = -1;       // --guide-weight: weight of the guides (< 0 = default)
  bool guide_weight_given = false;
  // all
  bool metrics = false;          // --metrics: compute the bidirectional patch distance and tiling share
};

// An image file given to `flag`, as RGB float; InvalidInput naming the flag when unreadable.
cv::Mat readInput(const std::string& path, const std::string& flag, int channels = 3) {
  RETEX_CHECK_INPUT(!path.empty(), flag, "a file is required");
  RETEX_CHECK_INPUT(fs::exists(path), flag, "no such file '{}'", path);
  io::ImageReadOptions ro;
  ro.channels = channels;
  ro.keep_alpha = false;
  cv::Mat img;
  try {
    img = io::readImage(path, ro);
  } catch (const InvalidInput& e) {
    throw InvalidInput(fmt::format("cannot read image '{}': {}", path, e.message()), flag);
  }
  RETEX_CHECK_INPUT(!img.empty() && img.cols > 0 && img.rows > 0, flag, "image '{}' is empty", path);
  return img;
}

void writeIntermediate(const fs::path& dir, const std::string& name, const cv::Mat& image) {
  io::writeImage(dir / name, image);
}

// The NNF as an EXR with channels x, y (source patch centre) and distance.
void writeNnf(const fs::path& path, const NnfMat& nnf) {
  if (nnf.match.empty()) return;
  cv::Mat xy;
  nnf.match.convertTo(xy, CV_32FC2);
  std::vector<cv::Mat> planes;
  cv::split(xy, planes);
  planes.push_back(nnf.distance);
  cv::Mat merged;
  cv::merge(planes, merged);
  io::writeExr(path, merged, {"x", "y", "distance"});
}

// Every flag given that the method does not use is an error naming it.
void rejectOtherMethodsFlags(const CLI::App& cmd, const std::string& method) {
  for (const char* flag : {"--block", "--overlap", "--tolerance"})
    rejectUnless(cmd, flag, method == "quilt", "--method quilt");
  for (const char* flag : {"--patch", "--source-guide", "--target-guide", "--guide-weight"})
    rejectUnless(cmd, flag, method == "optimize", "--method optimize");
  for (const char* flag : {"--levels", "--neighborhood", "--shape", "--passes", "--coherence-k", "--exemplar-control",
                           "--target-control", "--control-bins", "--orientation", "--sequential"})
    rejectUnless(cmd, flag, method == "pixel", "--method pixel");
  rejectUnless(cmd, "--guide-weight", given(cmd, "--source-guide") || given(cmd, "--target-guide"),
               "guided synthesis (--source-guide and --target-guide)");
  rejectUnless(cmd, "--control-bins", given(cmd, "--exemplar-control") || given(cmd, "--target-control"),
               "control maps (--exemplar-control and --target-control)");
}

void runSynth(const CLI::App& cmd, SynthRequest& req, SynthFlags& flags, PixelSynthFlags& pixel) {
  applyCommonFlags(req.common);
  Summary summary("synth");
  Stopwatch total;
  RETEX_CHECK_INPUT(flags.method == "quilt" || flags.method == "optimize" || flags.method == "pixel", "--method",
                    "method must be quilt, optimize or pixel, got '{}'", flags.method);
  rejectOtherMethodsFlags(cmd, flags.method);
  RETEX_CHECK_INPUT(!req.output.empty(), "-o", "an output file is required");
  RETEX_CHECK_INPUT(io::isImageExtension(req.output), "-o", "output must be an image file (.png, .jpg, .tif), got '{}'",
                    req.output);
  std::tie(req.width, req.height) = parseSizeFlag(flags.size, "--size");
  // A coarse bound of the working images per output pixel (float RGB planes, NNFs, votes,
  // pyramids; on a CPU device the device's buffers are host memory too), checked first.
  {
    const std::uint64_t per_pixel = flags.method == "quilt" ? 48 : flags.method == "pixel" ? 96 : 160;
    checkHostMemory(std::uint64_t(req.width) * std::uint64_t(req.height) * per_pixel,
                    fmt::format("synthesizing {}x{} ({})", req.width, req.height, flags.method), "--size");
  }
  {
    const std::vector<NamedPath> inputs{{req.exemplar, "--exemplar"},
                                        {flags.source_guide, "--source-guide"},
                                        {flags.target_guide, "--target-guide"},
                                        {pixel.exemplar_control, "--exemplar-control"},
                                        {pixel.target_control, "--target-control"},
                                        {pixel.orientation, "--orientation"}};
    checkOutputSparesInputs(req.output, "-o", inputs);
    checkOutputSparesInputs(req.keep_intermediates, "--keep-intermediates", inputs);
  }

  // Inputs before any device work.
  Stopwatch sw;
  const cv::Mat exemplar = readInput(req.exemplar, "--exemplar");
  cv::Mat source_guide, target_guide;
  if (flags.method == "optimize") {
    RETEX_CHECK_INPUT(flags.source_guide.empty() == flags.target_guide.empty(),
                      flags.source_guide.empty() ? "--source-guide" : "--target-guide",
                      "give both --source-guide and --target-guide, or neither");
    if (!flags.source_guide.empty()) {
      source_guide = readInput(flags.source_guide, "--source-guide");
      target_guide = readInput(flags.target_guide, "--target-guide");
      RETEX_CHECK_INPUT(source_guide.size() == exemplar.size(), "--source-guide",
                        "the source guide is {}x{}, the exemplar {}x{}: they must have the same size", source_guide.cols,
                        source_guide.rows, exemplar.cols, exemplar.rows);
      RETEX_CHECK_INPUT(target_guide.cols == req.width && target_guide.rows == req.height, "--target-guide",
                        "the target guide is {}x{}, the output {}x{}: they must have the same size", target_guide.cols,
                        target_guide.rows, req.width, req.height);
    }
    RETEX_CHECK_INPUT(!flags.guide_weight_given || flags.guide_weight >= 0, "--guide-weight",
                      "guide weight must be >= 0, got {}", flags.guide_weight);
  }
  summary.addTiming("read_inputs", sw.ms());
  const fs::path keep = req.keep_intermediates;
  if (!keep.empty()) ensureDirectory(keep);

  auto ctx = openContext(req.common);
  nlohmann::json& j = summary.json();
  j["exemplar"] = {{"file", req.exemplar}, {"width", exemplar.cols}, {"height", exemplar.rows}};
  j["width"] = req.width;
  j["height"] = req.height;
  j["method"] = flags.method;
  j["seed"] = req.common.seed;
  j["device"] = deviceJson(ctx->info());

  cv::Mat output;
  sw = Stopwatch();
  if (flags.method == "quilt") {
    QuiltOptions qo;
    qo.block_size = flags.block;
    qo.overlap = flags.overlap;
    qo.tolerance = flags.tolerance;
    qo.seed = req.common.seed;
    RETEX_CHECK_INPUT(flags.block >= 0, "--block", "block must be >= 0 (0 = auto), got {}", flags.block);
    RETEX_CHECK_INPUT(flags.overlap >= 0 && (flags.block == 0 || flags.overlap < flags.block), "--overlap",
                      "overlap must be in 0..block-1 (0 = block/6), got {}", flags.overlap);
    RETEX_CHECK_INPUT(flags.tolerance >= 0, "--tolerance", "tolerance must be >= 0, got {}", flags.tolerance);
    RETEX_CHECK_INPUT(flags.block == 0 || (flags.block <= exemplar.cols && flags.block <= exemplar.rows), "--block",
                      "block {} does not fit the {}x{} exemplar", flags.block, exemplar.cols, exemplar.rows);
    // Progress on stderr per placed block (only on a terminal, not with --quiet).
    ProgressFeed progress("quilt");
    qo.on_progress = std::ref(progress);
    const QuiltResult r = quilt(*ctx, exemplar, {req.width, req.height}, qo);
    progress.finish();
    output = r.image;
    j["block"] = r.geometry.block;
    j["overlap"] = r.geometry.overlap;
    j["blocks"] = r.blocks.size();
    j["tiling_share_exact"] = r.tilingShare(exemplar.size());
    if (!keep.empty()) {
      cv::Mat src;
      r.source.convertTo(src, CV_32FC2);
      std::vector<cv::Mat> p;
      cv::split(src, p);
      cv::Mat merged;
      cv::merge(p, merged);
      io::writeExr(keep / "source.exr", merged, {"x", "y"});
    }
  } else if (flags.method == "optimize") {
    OptimizeOptions oo;
    oo.patch_size = flags.patch;
    if (flags.guide_weight_given) oo.guide_weight = flags.guide_weight;
    RETEX_CHECK_INPUT(flags.patch >= 3 && flags.patch <= 15 && flags.patch % 2 == 1, "--patch",
                      "patch must be odd and in 3..15, got {}", flags.patch);
    RETEX_CHECK_INPUT(exemplar.cols >= flags.patch && exemplar.rows >= flags.patch, "--exemplar",
                      "the {}x{} exemplar is smaller than the {}-pixel patch", exemplar.cols, exemplar.rows, flags.patch);
    // Progress on stderr (only on a terminal, not with --quiet): quilt blocks, EM iterations.
    ProgressFeed progress("optimize");
    oo.on_progress = std::ref(progress);
    const OptimizeResult r =
        synthesizeTexture(*ctx, exemplar, {req.width, req.height}, oo, req.common.seed, source_guide, target_guide);
    progress.finish();
    output = r.image;
    j["patch"] = flags.patch;
    j["levels"] = r.scales.size();
    if (!keep.empty()) {
      for (size_t i = 0; i < r.scales.size(); ++i) writeIntermediate(keep, fmt::format("scale_{}.png", i), r.scales[i]);
      writeNnf(keep / "nnf.exr", r.nnf);
    }
  } else {
    j["pixel"] = runPixelSynth(*ctx, req, pixel, output);
  }
  summary.addTiming("synthesize", sw.ms());

  sw = Stopwatch();
  io::writeImage(req.output, output);
  summary.addTiming("write", sw.ms());
  if (flags.metrics) {
    sw = Stopwatch();
    const BdsResult b = bidirectionalSimilarity(*ctx, output, exemplar);
    j["metrics"] = {{"coherence", b.coherence},
                    {"completeness", b.completeness},
                    {"bds", b.bds},
                    {"tiling_share", b.tiling_share},
                    {"exact", b.exact}};
    summary.addTiming("metrics", sw.ms());
  }
  summary.addTiming("total", total.ms());
  j["output"] = req.output;
  if (req.common.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex synth: wrote {} ({}x{}, {} from {}x{})\n", req.output, req.width, req.height, flags.method,
               exemplar.cols, exemplar.rows);
}

}  // namespace

void addSynthCommand(CLI::App& app) {
  auto req = std::make_shared<SynthRequest>();
  auto flags = std::make_shared<SynthFlags>();
  auto pixel = std::make_shared<PixelSynthFlags>();
  CLI::App* cmd = app.add_subcommand("synth", "Synthesize a texture of any size from an exemplar")
                      ->footer(
                          "Examples:\n"
                          "  retex synth --exemplar wood.png --size 1024x1024 --method quilt -o wood_1k.png\n"
                          "  retex synth --exemplar moss.png --size 512x512 --method optimize --patch 7 -o moss.png\n"
                          "  retex synth --exemplar two.png --source-guide src_labels.png --target-guide tgt_labels.png \\\n"
                          "      --size 384x384 --method optimize -o guided.png\n"
                          "  retex synth --exemplar rings.png --size 300x300 --method pixel --levels 3 -o rings_out.png");
  addCommonFlags(cmd, req->common);
  cmd->add_option("--exemplar", req->exemplar, "Exemplar texture (PNG, JPEG, TIFF)")->required();
  cmd->add_option("--size", flags->size, "Output size WxH")->required();
  cmd->add_option("--method", flags->method, "quilt (default), optimize or pixel");
  cmd->add_option("-o,--output", req->output, "Output image (PNG)")->required();
  cmd->add_option("--keep-intermediates", req->keep_intermediates,
                  "Directory for per-scale results and the NNF / source map (EXR)");
  cmd->add_flag("--metrics", flags->metrics, "Also compute the bidirectional patch distance and tiling share");
  cmd->add_option("--block", flags->block, "quilt: block side in pixels (default: min(64, exemplar side / 2))");
  cmd->add_option("--overlap", flags->overlap, "quilt: overlap in pixels (default: block / 6)");
  cmd->add_option("--tolerance", flags->tolerance, "quilt: candidate tolerance over the best error (default 0.1)");
  cmd->add_option("--patch", flags->patch, "optimize: patch side, odd (default 7)");
  cmd->add_option("--source-guide", flags->source_guide, "optimize: guide image of the exemplar (e.g. region labels)");
  cmd->add_option("--target-guide", flags->target_guide, "optimize: guide image of the output, same size as it");
  CLI::Option* gw = cmd->add_option("--guide-weight", flags->guide_weight, "optimize: weight of the guides (default: region-faithful)");
  addPixelSynthOptions(*cmd, *pixel);
  cmd->callback([cmd, req, flags, pixel, gw] {
    flags->guide_weight_given = gw->count() > 0;
    runSynth(*cmd, *req, *flags, *pixel);
  });
}

}  // namespace retex::app
