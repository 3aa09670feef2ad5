// `retex synth --method pixel`: pixel-based multi-resolution synthesis (lib/synth/pixel.h).
// Inputs are read and checked before any synthesis, so bad input leaves nothing behind;
// the output (and each level under --keep-intermediates) is written atomically.
#include <filesystem>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/summary.h"
#include "io/exr.h"
#include "io/image.h"
#include "synth/pixel.h"
#include "synth_cli.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

// A control map (single-channel float EXR, any channel name, or grayscale image in [0,1]).
cv::Mat readControl(const std::string& path, const std::string& flag) {
  RETEX_CHECK_INPUT(fs::exists(path), flag, "no such file '{}'", path);
  try {
    return io::readFloatMap(path, 1);
  } catch (const InvalidInput& e) {
    throw InvalidInput(fmt::format("cannot read control map '{}': {}", path, e.message()), flag);
  }
}

// An orientation field: EXR with 1 channel (angle, radians) or 2 channels X, Y (direction).
cv::Mat readOrientation(const std::string& path) {
  const std::string flag = "--orientation";
  RETEX_CHECK_INPUT(fs::exists(path), flag, "no such file '{}'", path);
  RETEX_CHECK_INPUT(io::isExrPath(path), flag, "the orientation field must be an OpenEXR file, got '{}'", path);
  io::ExrImage exr;
  try {
    exr = io::readExr(path);
  } catch (const InvalidInput& e) {
    throw InvalidInput(fmt::format("cannot read orientation field '{}': {}", path, e.message()), flag);
  }
  cv::Mat field;
  if (exr.channels.size() == 1) {
    field = exr.pixels.clone();
  } else if (exr.channels.size() == 2 && exr.channelIndex("X") >= 0 && exr.channelIndex("Y") >= 0) {
    cv::merge(std::vector<cv::Mat>{exr.channel("X"), exr.channel("Y")}, field);
  } else {
    throw InvalidInput(fmt::format("orientation field '{}' must have 1 channel (angle in radians) or 2 channels X, Y; "
                                   "it has {}",
                                   path, exr.channels.size()),
                       flag);
  }
  RETEX_CHECK_INPUT(cv::checkRange(field), flag, "orientation field '{}' has NaN or infinite values", path);
  return field;
}

// Maps an options field to its flag for error messages.
std::string flagOf(const std::string& field) {
  if (field == "levels") return "--levels";
  if (field == "neighborhood") return "--neighborhood";
  if (field == "passes") return "--passes";
  if (field == "k") return "--coherence-k";
  if (field == "control_bins") return "--control-bins";
  return "--method pixel";
}

}  // namespace

void addPixelSynthOptions(CLI::App& synth, PixelSynthFlags& f) {
  synth.add_option("--levels", f.levels, "pixel: pyramid levels (default 3)");
  synth.add_option("--neighborhood", f.neighborhood, "pixel: neighbourhood side at the finer levels, odd (default 5)");
  synth.add_option("--shape", f.shape, "pixel: fine-level neighbourhood: square (default), lshaped, rect5x3");
  synth.add_option("--passes", f.passes, "pixel: correction passes per finer level (default 2)");
  synth.add_option("--coherence-k", f.coherence_k, "pixel: k-coherence candidates per exemplar pixel (default 4)");
  synth.add_option("--exemplar-control", f.exemplar_control,
                   "pixel: control map of the exemplar (1-channel float EXR or grayscale PNG, [0,1])");
  synth.add_option("--target-control", f.target_control, "pixel: control map of the output, output size");
  synth.add_option("--control-bins", f.control_bins, "pixel: bins of the control value (default 32)");
  synth.add_option("--orientation", f.orientation,
                   "pixel: orientation field of the output (EXR: 1 channel angle in radians, or channels X,Y)");
  synth.add_flag("--sequential", f.sequential, "pixel: exact sequential Wei-Levoy on the host (small sizes only)");
}

nlohmann::json runPixelSynth(cl::Context& ctx, const SynthRequest& req, const PixelSynthFlags& f, cv::Mat& output) {
  Stopwatch total;
  PixelSynthOptions o;
  o.levels = f.levels;
  o.neighborhood = f.neighborhood;
  o.passes = f.passes;
  o.k = f.coherence_k;
  o.control_bins = f.control_bins;
  try {
    o.shape = parsePixelNeighborhood(f.shape);
    o.check();
  } catch (const InvalidArgument& e) {
    throw InvalidInput(e.message(), e.subject() == "neighborhood shape" ? "--shape" : flagOf(e.subject()));
  }
  io::ImageReadOptions ro;
  ro.channels = 3;
  ro.keep_alpha = false;
  const cv::Mat exemplar = io::readImage(req.exemplar, ro);
  const cv::Size size{req.width, req.height};
  PixelSynthInputs in;
  RETEX_CHECK_INPUT(f.exemplar_control.empty() == f.target_control.empty(),
                    f.exemplar_control.empty() ? "--exemplar-control" : "--target-control",
                    "give both --exemplar-control and --target-control, or neither");
  if (!f.exemplar_control.empty()) {
    in.exemplar_control = readControl(f.exemplar_control, "--exemplar-control");
    in.target_control = readControl(f.target_control, "--target-control");
    RETEX_CHECK_INPUT(in.exemplar_control.size() == exemplar.size(), "--exemplar-control",
                      "the exemplar control map is {}x{}, the exemplar {}x{}: they must have the same size",
                      in.exemplar_control.cols, in.exemplar_control.rows, exemplar.cols, exemplar.rows);
    RETEX_CHECK_INPUT(in.target_control.size() == size, "--target-control",
                      "the target control map is {}x{}, the output {}x{}: they must have the same size",
                      in.target_control.cols, in.target_control.rows, size.width, size.height);
  }
  if (!f.orientation.empty()) {
    in.orientation = readOrientation(f.orientation);
    RETEX_CHECK_INPUT(in.orientation.size() == size, "--orientation",
                      "the orientation field is {}x{}, the output {}x{}: they must have the same size",
                      in.orientation.cols, in.orientation.rows, size.width, size.height);
  }
  RETEX_CHECK_INPUT(!f.sequential || double(size.area()) * double(exemplar.total()) <= 5.0e7, "--sequential",
                    "the exact sequential synthesis is for small sizes (output x exemplar pixels <= 5e7), got {}x{} "
                    "from {}x{}",
                    size.width, size.height, exemplar.cols, exemplar.rows);
  // Size checks that depend on the pyramid (exemplar too small for --levels) throw InvalidInput
  // from the library; name the flag.
  const fs::path keep = req.keep_intermediates;
  nlohmann::json j;
  j["levels"] = o.levels;
  j["neighborhood"] = o.neighborhood;
  j["coarse_neighborhood"] = o.coarse_neighborhood;
  j["shape"] = pixelNeighborhoodName(o.shape);
  j["passes"] = o.passes;
  j["coherence_k"] = o.k;
  j["control"] = !in.exemplar_control.empty();
  j["orientation"] = !in.orientation.empty();
  j["sequential"] = f.sequential;
  nlohmann::json level_json = nlohmann::json::array();
  Stopwatch sw;
  auto on_level = [&](const PixelLevel& lv) {
    level_json.push_back({{"level", lv.level},
                          {"width", lv.image.cols},
                          {"height", lv.image.rows},
                          {"exemplar_width", lv.exemplar_size.width},
                          {"exemplar_height", lv.exemplar_size.height},
                          {"ms", sw.ms()}});
    log().info("pixel synthesis: level {} ({}x{}) done after {:.0f} ms", lv.level, lv.image.cols, lv.image.rows,
               sw.ms());
    if (!keep.empty()) io::writeImage(keep / fmt::format("level_{}.png", lv.level), lv.image);
  };
  Rng rng(req.common.seed);
  PixelSynthResult r;
  try {
    if (f.sequential) {
      r = ref::pixelSynthSequential(exemplar, size, o, rng, in);
      on_level({0, r.coords, r.image, exemplar.size()});
    } else {
      r = pixelSynth(ctx, exemplar, size, o, rng, in, on_level);
    }
  } catch (const InvalidInput& e) {
    if (e.subject() == "exemplar") throw InvalidInput(e.message(), "--exemplar");
    throw;
  }
  j["synthesis_ms"] = sw.ms();
  j["per_level"] = level_json;
  output = r.image;
  j["total_ms"] = total.ms();
  return j;
}

}  // namespace retex::app
