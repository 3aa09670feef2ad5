// retex volume: volumetric illustration after Owada et al. 2004 (lib/pipelines/volume,
// docs/volume.md). `volume cut` cuts a model file with a stroke swept along the view
// direction and synthesizes the cross-section; `volume example` writes a generated example
// model.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/interrupt.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/summary.h"
#include "core/parse.h"
#include "io/image.h"
#include "io/io_util.h"
#include "pipelines/volume/cut_request.h"
#include "pipelines/volume/examples.h"
#include "pipelines/volume/export.h"
#include "pipelines/volume/model.h"
#include "pipelines/volume/section.h"
#include "pipelines/volume/server.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

struct VolumeCutFlags {
  std::string model;       // positional: model.json
  std::string stroke;      // --stroke x0,y0,x1,y1,...
  std::string view = "0,0";  // --view yaw,pitch (degrees)
  std::string output;      // -o cut.png
  std::string mesh_out;    // --mesh-out cut.glb
  std::string labels_out;  // --labels-out labels.png
  std::string pixel_size = "1/256";  // --pixel-size
  int levels = 3;          // --levels
};

std::vector<double> parseNumbers(const std::string& text, const std::string& flag) {
  std::string bad;
  const auto v = parseNumberList(text, &bad);
  RETEX_CHECK_INPUT(v.has_value() && !v->empty(), flag, "'{}' is not a number", v ? text : bad);
  for (double d : *v) RETEX_CHECK_INPUT(std::isfinite(d), flag, "'{}' is not a number", d);
  return *v;
}

double parsePixelSize(const std::string& text) {
  const std::size_t slash = text.find('/');
  if (slash == std::string::npos) return parseNumbers(text, "--pixel-size").at(0);
  const double a = parseNumbers(text.substr(0, slash), "--pixel-size").at(0),
               b = parseNumbers(text.substr(slash + 1), "--pixel-size").at(0);
  RETEX_CHECK_INPUT(b != 0, "--pixel-size", "division by zero in '{}'", text);
  return a / b;
}

void runVolumeCut(const CommonFlags& common, VolumeCutFlags& f) {
  applyCommonFlags(common);
  Stopwatch total, sw;
  RETEX_CHECK_INPUT(!f.output.empty(), "-o", "an output image is required");
  RETEX_CHECK_INPUT(io::isImageExtension(f.output), "-o", "unknown output image extension '{}'",
                    fs::path(f.output).extension().string());
  if (!f.mesh_out.empty()) {
    const std::string ext = io::detail::lowerExtension(f.mesh_out);
    RETEX_CHECK_INPUT(ext == ".glb" || ext == ".obj", "--mesh-out", "the cut mesh must be .glb or .obj, got '{}'", ext);
  }
  if (!f.labels_out.empty())
    RETEX_CHECK_INPUT(io::isImageExtension(f.labels_out), "--labels-out", "unknown output image extension '{}'",
                      fs::path(f.labels_out).extension().string());
  const std::vector<double> s = parseNumbers(f.stroke, "--stroke");
  RETEX_CHECK_INPUT(s.size() >= 4 && s.size() % 2 == 0, "--stroke",
                    "the stroke needs x,y pairs (at least 2 points), got {} numbers", s.size());
  std::vector<cv::Vec2d> stroke;
  for (std::size_t i = 0; i < s.size(); i += 2) stroke.push_back({s[i], s[i + 1]});
  const std::vector<double> v = parseNumbers(f.view, "--view");
  RETEX_CHECK_INPUT(v.size() == 2, "--view", "the view is yaw,pitch in degrees, got {} numbers", v.size());
  RETEX_CHECK_INPUT(std::abs(v[1]) <= 90, "--view", "the pitch must be in [-90, 90], got {}", v[1]);
  volume::CutRequest req;  // the same request `retex volume serve` runs for a stroke in the browser
  req.stroke = stroke;
  req.view = geom::CutView{v[0], v[1]};
  req.cut.pixel_size = parsePixelSize(f.pixel_size);
  try {
    req.cut.check();
  } catch (const InvalidArgument& e) {
    throw InvalidInput(e.message(), "--pixel-size");
  }
  req.levels = f.levels;
  req.seed = common.seed;
  try {
    req.check();
    req.sectionOptions().check();
  } catch (const InvalidArgument& e) {
    throw InvalidInput(e.message(), "--levels");
  }
  const geom::CutOptions& co = req.cut;
  {
    std::vector<NamedPath> inputs{{f.model, "model"}};
    checkOutputSparesInputs(f.output, "-o", inputs);
    if (!f.mesh_out.empty()) checkOutputSparesInputs(f.mesh_out, "--mesh-out", inputs);
    if (!f.labels_out.empty()) checkOutputSparesInputs(f.labels_out, "--labels-out", inputs);
  }
  RETEX_CHECK_INPUT(fs::is_regular_file(f.model), f.model, "the model file does not exist");
  Summary summary("volume_cut");
  const volume::VolumeModelData model = volume::loadVolumeModel(f.model);
  summary.addTiming("load", sw.ms());
  sw.reset();
  volume::VolumeCut cut;
  try {
    cut = volume::cutRequest(model, req);
  } catch (const InvalidInput& e) {
    throw InvalidInput(e.message(), e.subject() == "stroke" ? "--stroke" : e.subject() == "pixel_size" ? "--pixel-size"
                                                                                                        : e.subject());
  }
  summary.addTiming("cut", sw.ms());
  auto ctx = openContext(common);
  sw.reset();
  Progress progress("volume cut", model.regions.size());
  const volume::SectionResult r =
      volume::synthesizeRequest(*ctx, model, cut, req, [&](int, const cv::Mat&) { progress.advance(); });
  progress.finish();
  summary.addTiming("synthesize", sw.ms());
  sw.reset();
  if (!f.mesh_out.empty()) {  // first: a stroke that keeps nothing of the model is bad input, before any output
    try {
      volume::writeCutMesh(f.mesh_out, model, cut, r.image);
    } catch (const InvalidInput& e) {
      throw InvalidInput(e.message(), e.subject() == "stroke" ? "--stroke" : e.subject());
    }
    summary.addOutput("mesh", f.mesh_out);
  }
  io::writeImage(f.output, r.image);
  summary.addOutput("cross_section", f.output);
  if (!f.labels_out.empty()) {
    cv::Mat lab(cut.labels.size(), CV_8UC1);
    for (int y = 0; y < lab.rows; ++y)
      for (int x = 0; x < lab.cols; ++x) lab.at<unsigned char>(y, x) = (unsigned char)(cut.labels.at<int>(y, x) + 1);
    io::writeImage(f.labels_out, lab);
    summary.addOutput("labels", f.labels_out);
  }
  summary.addTiming("write", sw.ms());
  summary.addTiming("total", total.ms());
  auto& j = summary.json();
  j["model"] = f.model;
  j["width"] = cut.cut.size.width;
  j["height"] = cut.cut.size.height;
  j["pixel_size"] = co.pixel_size;
  j["view"] = {v[0], v[1]};
  nlohmann::json names = nlohmann::json::array();
  for (int i : r.regions_drawn) names.push_back(model.spec.regions[std::size_t(i)].name);
  j["regions"] = names;
  j["coverage"] = double(cv::countNonZero(cut.labels >= 0)) / double(cut.labels.total());
  j["seed"] = common.seed;
  j["device"] = deviceJson(ctx->info());
  j["output"] = f.output;
  if (!f.mesh_out.empty()) j["mesh_output"] = f.mesh_out;
  log().info("cut {} -> {} ({}x{}, {} regions)", f.model, f.output, cut.cut.size.width, cut.cut.size.height,
             r.regions_drawn.size());
  if (common.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex volume cut: wrote {} ({}x{}, {} regions)\n", f.output, cut.cut.size.width, cut.cut.size.height,
               r.regions_drawn.size());
}

struct VolumeExampleFlags {
  std::string name;  // positional: fruit | log | muscle
  std::string dir;   // -o DIR
  int side = 128;    // --side
};

void runVolumeExample(const CommonFlags& common, const VolumeExampleFlags& f) {
  applyCommonFlags(common);
  RETEX_CHECK_INPUT(f.name == "fruit" || f.name == "log" || f.name == "muscle", "NAME",
                    "unknown example '{}' (fruit, log, muscle)", f.name);
  RETEX_CHECK_INPUT(f.side >= 64 && f.side <= 1024, "--side", "the image side must be in [64, 1024], got {}", f.side);
  RETEX_CHECK_INPUT(!fs::exists(f.dir) || fs::is_directory(f.dir), "-o", "'{}' exists and is not a directory", f.dir);
  const fs::path file = volume::writeExampleModel(f.name, f.dir, f.side, common.seed ? common.seed : 1);
  if (common.json) {
    const nlohmann::json j = {{"example", f.name}, {"model", file.string()}};
    std::cout << j.dump(2) << "\n";
  } else {
    fmt::print("retex volume example: wrote {}\n", file.string());
  }
}

struct VolumeServeFlags {
  std::string model;                 // positional: model.json
  int port = 0;                      // --port (0 = a free port)
  std::string dir;                   // --dir (default: the model file's folder)
  std::string pixel_size = "1/256";  // --pixel-size
  int levels = 3;                    // --levels
  std::string three_dir = "/usr/share/javascript/three";  // --three-dir
  double stop_after = 0;             // --stop-after seconds (0 = until SIGINT / SIGTERM)
};

void runVolumeServe(const CommonFlags& common, const VolumeServeFlags& f) {
  applyCommonFlags(common);
  RETEX_CHECK_INPUT(fs::is_regular_file(f.model), f.model, "the model file does not exist");
  RETEX_CHECK_INPUT(f.dir.empty() || fs::is_directory(f.dir), "--dir", "'{}' is not a directory", f.dir);
  RETEX_CHECK_INPUT(std::isfinite(f.stop_after) && f.stop_after >= 0, "--stop-after",
                    "the time must be >= 0 seconds, got {}", f.stop_after);
  volume::ServerOptions so;
  so.port = f.port;
  so.dir = f.dir;
  so.three_dir = f.three_dir;
  so.pixel_size = parsePixelSize(f.pixel_size);
  so.levels = f.levels;
  so.seed = common.seed;
  try {
    so.check();
  } catch (const InvalidArgument& e) {
    const std::string flag = e.subject() == "port" ? "--port" : e.subject() == "levels" ? "--levels" : "--pixel-size";
    throw InvalidInput(e.message(), flag);
  }
  auto ctx = openContext(common);
  volume::VolumeServer server(*ctx, f.model, so);
  server.start();
  if (common.json) {
    const nlohmann::json j = {{"url", server.url()}, {"port", server.port()}, {"model", f.model},
                              {"dir", f.dir.empty() ? fs::path(f.model).parent_path().string() : f.dir},
                              {"seed", common.seed}, {"device", deviceJson(ctx->info())}};
    std::cout << j.dump() << std::endl;
  } else {
    std::cout << "retex volume serve: " << server.url() << " (Ctrl-C to stop)" << std::endl;
  }
  std::fflush(stdout);
  const auto t0 = std::chrono::steady_clock::now();
  // SIGINT / SIGTERM (core/interrupt.h: taken by its watcher thread) stop the server cleanly.
  while (interruptSignal() == 0 &&
         (f.stop_after <= 0 || std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < f.stop_after))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  server.stop();
  log().info("volume serve: stopped");
}

}  // namespace

void addVolumeCommand(CLI::App& app) {
  CLI::App* group =
      app.add_subcommand("volume", "Volumetric illustration: cut 3D models with internal textures (Owada et al. 2004)");
  group->require_subcommand(1);
  {
    auto common = std::make_shared<CommonFlags>();
    auto f = std::make_shared<VolumeCutFlags>();
    CLI::App* cmd =
        group->add_subcommand("cut", "Cut a model with a stroke swept along the view direction; synthesize the cross-section")
            ->footer("Example:\n  retex volume example fruit -o fruit\n"
                     "  retex volume cut fruit/model.json --stroke 0.2,0.5,0.8,0.5 --view 30,20 -o cut.png "
                     "--mesh-out cut.glb");
    addCommonFlags(cmd, *common);
    cmd->add_option("model", f->model, "Model file (docs/volume.md)")->required();
    cmd->add_option("--stroke", f->stroke,
                    "Screen stroke x0,y0,x1,y1,...: [0,1]^2 coordinates of the view (x right, y down), >= 2 points")
        ->required();
    cmd->add_option("--view", f->view, "yaw,pitch in degrees (default 0,0: looking along -Z; pitch > 0 from above)");
    cmd->add_option("-o,--output", f->output, "Cross-section image (RGBA: alpha 0 outside the model)")->required();
    cmd->add_option("--mesh-out", f->mesh_out, "The cut model (.glb or .obj), the cap textured with the cross-section");
    cmd->add_option("--labels-out", f->labels_out, "Region labels (8-bit: 0 outside, region index + 1)");
    cmd->add_option("--pixel-size", f->pixel_size, "Cross-section pixel, fraction of the unit box: 1/400..1/150 (default 1/256)");
    cmd->add_option("--levels", f->levels, "Pixel-synthesis pyramid levels of isotropic and layered regions (default 3; oriented regions use 4)");
    cmd->callback([common, f] { runVolumeCut(*common, *f); });
  }
  {
    auto common = std::make_shared<CommonFlags>();
    auto f = std::make_shared<VolumeExampleFlags>();
    CLI::App* cmd = group->add_subcommand("example", "Write a generated example model (fruit, log, muscle)")
                        ->footer("Example:\n  retex volume example log -o log && ls log");
    addCommonFlags(cmd, *common);
    cmd->add_option("name", f->name, "fruit | log | muscle")->required();
    cmd->add_option("-o,--output", f->dir, "Folder to write model.json, meshes and images into")->required();
    cmd->add_option("--side", f->side, "Reference image side in pixels, 64..1024 (default 128)");
    cmd->callback([common, f] { runVolumeExample(*common, *f); });
  }
  {
    auto common = std::make_shared<CommonFlags>();
    auto f = std::make_shared<VolumeServeFlags>();
    CLI::App* cmd =
        group->add_subcommand("serve", "Serve the browser interface (loopback only): rotate, cut, edit regions, save")
            ->footer("Example:\n  retex volume example fruit -o fruit\n"
                     "  retex volume serve fruit/model.json --port 8350 --seed 1   # then open the printed URL");
    addCommonFlags(cmd, *common);
    cmd->add_option("model", f->model, "Model file (docs/volume.md)")->required();
    cmd->add_option("--port", f->port, "Port on 127.0.0.1 (default 0: a free port; the URL is printed)");
    cmd->add_option("--dir", f->dir, "Folder the server reads files from and saves into (default: the model's folder)");
    cmd->add_option("--pixel-size", f->pixel_size, "Cross-section pixel, fraction of the unit box: 1/400..1/150 (default 1/256)");
    cmd->add_option("--levels", f->levels, "Pixel-synthesis pyramid levels of isotropic and layered regions (default 3; oriented regions use 4)");
    cmd->add_option("--three-dir", f->three_dir, "three.js folder (default /usr/share/javascript/three, Debian libjs-three)");
    cmd->add_option("--stop-after", f->stop_after, "Stop after this many seconds (default 0: until Ctrl-C / SIGTERM)");
    cmd->callback([common, f] { runVolumeServe(*common, *f); });
  }
}

}  // namespace retex::app
