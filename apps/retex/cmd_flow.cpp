// retex flow: dense optical flow between two frames (lib/video/flow.h): the OpenCL
// variational refinement (--method retex, DIS-initialised) or OpenCV's DIS alone
// (--method dis), written as Middlebury .flo or OpenEXR (channels u, v), with an optional
// Middlebury colour-wheel visualization and a forward-backward confidence map.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/summary.h"
#include "io/exr.h"
#include "io/flo.h"
#include "io/image.h"
#include "io/io_util.h"
#include "video/flow.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

struct FlowFlags {
  std::string from;            // --from: frame 0
  std::string to;              // --to: frame 1
  std::string output;          // -o: .flo or .exr
  std::string viz;             // --viz: colour-wheel PNG (optional)
  std::string backward_check;  // --backward-check: confidence PNG (optional)
  std::string method = "retex";  // --method retex|dis
  float viz_max = 0.0f;        // --viz-max: magnitude of full saturation (0 = the field's max)
};

cv::Mat computeFlow(cl::Context& ctx, const std::string& method, const cv::Mat& a, const cv::Mat& b,
                    const video::FlowOptions& o) {
  if (method == "retex") return video::flow(ctx, a, b, o);
  const cv::Mat ga = video::flowGrey(a, 0.0f), gb = video::flowGrey(b, 0.0f);
  video::FlowOptions d = o;
  d.init = video::FlowInit::Dis;
  return video::initialFlow(ga, gb, d);
}

void runFlow(const CommonFlags& common, FlowFlags& f) {
  applyCommonFlags(common);
  const std::string ext = io::detail::lowerExtension(f.output);
  RETEX_CHECK_INPUT(ext == ".flo" || ext == ".exr", "-o", "unknown flow output extension '{}' (use .flo or .exr)",
                    fs::path(f.output).extension().string());
  RETEX_CHECK_INPUT(f.method == "retex" || f.method == "dis", "--method", "unknown method '{}' (retex or dis)",
                    f.method);
  if (!f.viz.empty())
    RETEX_CHECK_INPUT(io::detail::lowerExtension(f.viz) == ".png", "--viz", "the visualization is a .png, got '{}'",
                      f.viz);
  if (!f.backward_check.empty())
    RETEX_CHECK_INPUT(io::detail::lowerExtension(f.backward_check) == ".png", "--backward-check",
                      "the confidence map is a .png, got '{}'", f.backward_check);
  RETEX_CHECK_INPUT(std::isfinite(f.viz_max) && f.viz_max >= 0.0f, "--viz-max", "must be >= 0, got {}", f.viz_max);
  const std::vector<NamedPath> inputs{{f.from, "--from"}, {f.to, "--to"}};
  checkOutputSparesInputs(f.output, "-o", inputs);
  if (!f.viz.empty()) checkOutputSparesInputs(f.viz, "--viz", inputs);
  if (!f.backward_check.empty()) checkOutputSparesInputs(f.backward_check, "--backward-check", inputs);

  Summary summary("flow");
  Stopwatch total, sw;
  io::ImageReadOptions ro;
  ro.channels = 1;  // the flow works on grey frames
  const cv::Mat a = io::readImage(f.from, ro);
  const cv::Mat b = io::readImage(f.to, ro);
  RETEX_CHECK_INPUT(a.size() == b.size(), f.to, "frame {}x{} differs in size from --from's {}x{} (--to)", b.cols,
                    b.rows, a.cols, a.rows);
  summary.addTiming("read", sw.ms());

  auto ctx = openContext(common);
  const video::FlowOptions o;
  sw.reset();
  log().info("flow {}x{} ({})", a.cols, a.rows, f.method);
  const cv::Mat fwd = computeFlow(*ctx, f.method, a, b, o);
  summary.addTiming("flow", sw.ms());
  cv::Mat conf;
  if (!f.backward_check.empty()) {
    sw.reset();
    log().info("backward flow and forward-backward check");
    const cv::Mat bwd = computeFlow(*ctx, f.method, b, a, o);
    conf = video::consistency(*ctx, fwd, bwd);
    summary.addTiming("backward_check", sw.ms());
  }

  sw.reset();
  if (ext == ".flo")
    io::writeFlo(f.output, fwd);
  else
    io::writeFlowExr(f.output, fwd);
  summary.addOutput("flow", f.output);
  if (!f.viz.empty()) {
    cv::Mat bgr = video::flowToColor(fwd, f.viz_max), rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);  // writeImage takes RGB order
    io::writeImage(f.viz, rgb);
    summary.addOutput("viz", f.viz);
  }
  double occluded_share = 0;
  if (!conf.empty()) {
    cv::Mat c8;
    conf.convertTo(c8, CV_8U, 255.0);
    io::writeImage(f.backward_check, c8);
    summary.addOutput("backward_check", f.backward_check);
    occluded_share = double(cv::countNonZero(conf <= 0.0f)) / double(conf.total());
  }
  summary.addTiming("write", sw.ms());
  summary.addTiming("total", total.ms());

  double max_mag = 0, mean_mag = 0;
  for (int y = 0; y < fwd.rows; ++y)
    for (int x = 0; x < fwd.cols; ++x) {
      const cv::Vec2f v = fwd.at<cv::Vec2f>(y, x);
      const double m = std::hypot(double(v[0]), double(v[1]));
      max_mag = std::max(max_mag, m);
      mean_mag += m;
    }
  mean_mag /= double(fwd.total());

  auto& j = summary.json();
  j["from"] = f.from;
  j["to"] = f.to;
  j["method"] = f.method;
  j["width"] = a.cols;
  j["height"] = a.rows;
  j["mean_magnitude"] = mean_mag;
  j["max_magnitude"] = max_mag;
  if (!conf.empty()) j["occluded_share"] = occluded_share;
  j["seed"] = common.seed;
  j["device"] = deviceJson(ctx->info());
  j["output"] = f.output;
  log().info("wrote {} ({}x{}, mean |f| {:.2f} px, max {:.2f} px)", f.output, a.cols, a.rows, mean_mag, max_mag);
  if (common.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex flow: wrote {} ({}x{}, mean |f| {:.2f} px, max {:.2f} px)\n", f.output, a.cols, a.rows, mean_mag,
               max_mag);
}

}  // namespace

void addFlowCommand(CLI::App& app) {
  auto common = std::make_shared<CommonFlags>();
  auto f = std::make_shared<FlowFlags>();
  CLI::App* cmd = app.add_subcommand("flow", "Dense optical flow between two frames (OpenCL variational refinement)")
                      ->footer(
                          "Example:\n  retex flow --from frame0.png --to frame1.png -o flow.flo --viz flow.png\n"
                          "  retex flow --from a.png --to b.png -o flow.exr --backward-check confidence.png");
  addCommonFlags(cmd, *common);
  cmd->add_option("--from", f->from, "Frame 0 (PNG/JPEG/TIFF/EXR)")->required();
  cmd->add_option("--to", f->to, "Frame 1, same size")->required();
  cmd->add_option("-o,--output", f->output, "Flow from frame 0 to frame 1: .flo (Middlebury) or .exr (channels u, v)")
      ->required();
  cmd->add_option("--viz", f->viz, "Also write the Middlebury colour-wheel visualization (.png)");
  cmd->add_option("--viz-max", f->viz_max, "Flow magnitude of full saturation in --viz (default 0 = the field's max)");
  cmd->add_option("--method", f->method, "retex (DIS + OpenCL refinement, default) or dis (OpenCV DIS fast only)");
  cmd->add_option("--backward-check", f->backward_check,
                  "Also compute the backward flow and write the forward-backward confidence (.png, 0 = occluded)");
  cmd->callback([common, f] { runFlow(*common, *f); });
}

}  // namespace retex::app
