// retex colorize: auto-colorization of a 3D model from one image (Liu et al. 2017;
// lib/pipelines/colorize/pipeline.h, docs/colorize.md).
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "mesh_flags.h"
#include "pipelines/colorize/pipeline.h"

namespace retex::app {

namespace {

struct ColorizeCommandOptions {
  std::string image;               // --image
  std::string shape;               // --shape
  std::string mask;                // --mask
  std::string camera;              // --camera
  std::string camera_image;        // --camera-image
  std::string segment = "auto";    // --segment
  std::string output;              // -o
  std::string keep_intermediates;  // --keep-intermediates
  std::string up = "auto";         // --up
  std::string descriptor = "lambert";  // --view-descriptor
  int view_size = 512;             // --view-size
  int atlas_size = 1024;           // --atlas-size
  int regions = 0;                 // --regions
};

std::string flagOf(const std::string& subject) {
  if (subject == "image") return "--image";
  if (subject == "mask") return "--mask";
  if (subject == "shape" || subject == "mesh") return "--shape";
  if (subject == "camera") return "--camera";
  if (subject == "output") return "-o";
  if (subject == "synthesis_size") return "--view-size";
  if (subject == "atlas_size") return "--atlas-size";
  if (subject == "regions") return "--regions";
  if (subject == "up") return "--up";
  return subject;
}

void runColorizeCommand(const CommonFlags& flags, const ColorizeCommandOptions& c) {
  applyCommonFlags(flags);
  RETEX_CHECK_INPUT(!c.output.empty(), "-o", "an output folder is required");
  const colorize::Segmentation segment = colorize::parseSegmentation(c.segment, "--segment");
  RETEX_CHECK_INPUT(c.descriptor == "silhouette_edges" || c.descriptor == "lambert" || c.descriptor == "lambert_edges",
                    "--view-descriptor", "must be silhouette_edges, lambert or lambert_edges, got '{}'", c.descriptor);
  RETEX_CHECK_INPUT(c.view_size >= 64 && c.view_size <= 4096, "--view-size", "must be 64..4096, got {}", c.view_size);
  RETEX_CHECK_INPUT(c.atlas_size >= 64 && c.atlas_size <= 8192, "--atlas-size", "must be 64..8192, got {}", c.atlas_size);
  RETEX_CHECK_INPUT(c.regions >= 0 && c.regions <= 32, "--regions", "must be 0..32, got {}", c.regions);
  RETEX_CHECK_INPUT(c.camera_image.empty() || !c.camera.empty(), "--camera-image", "--camera-image applies only to --camera");
  std::vector<NamedPath> inputs{{c.image, "--image"}, {c.shape, "--shape"}, {c.mask, "--mask"}};
  for (const NamedPath& p : cameraInputs(c.camera)) inputs.push_back(p);
  checkOutputSparesInputs(c.output, "-o", inputs);
  checkOutputSparesInputs(c.keep_intermediates, "--keep-intermediates", inputs);
  colorize::ColorizeOptions o;
  o.seed = flags.seed;
  o.segment = segment;
  o.sdf.seed = flags.seed;
  o.views.synthesis_size = c.view_size;
  o.projection.atlas_size = c.atlas_size;
  o.regions.regions = c.regions;
  o.view.descriptor = c.descriptor == "lambert"         ? vision::ViewDescriptor::lambert
                      : c.descriptor == "lambert_edges" ? vision::ViewDescriptor::lambert_edges
                                                        : vision::ViewDescriptor::silhouette_edges;
  o.inputs = {{"image", c.image}, {"shape", c.shape}, {"mask", c.mask.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.mask)},
              {"camera", c.camera.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.camera)}, {"segment", c.segment}};
  const cv::Mat photo = readFor("--image", [&] { return io::readImage(c.image); });
  RETEX_CHECK_INPUT(photo.channels() == 3 || photo.channels() == 4, "--image", "image must be RGB or RGBA, got {} channel(s)",
                    photo.channels());
  cv::Mat mask;
  if (!c.mask.empty()) mask = readFor("--mask", [&] { return io::readMask(c.mask); });
  const io::Mesh mesh = readFor("--shape", [&] { return io::readMesh(c.shape); });
  std::unique_ptr<geom::Camera> cam;
  if (!c.camera.empty()) cam = std::make_unique<geom::Camera>(loadCamera(c.camera, c.camera_image));
  const ResolvedUp up = resolveUp(c.up, mesh, c.shape);
  o.up = up.up;
  o.inputs["up_source"] = up.source;
  try {
    colorize::checkColorizeInputs(photo, mask, mesh, cam.get());
  } catch (const InvalidInput& e) {
    throw InvalidInput(e.message(), flagOf(e.subject()));
  }
  auto ctx = openContext(flags);
  colorize::ColorizeResult r;
  try {
    r = colorize::colorizeShape(*ctx, photo, mask, mesh, cam.get(), o);
    r.summary["device"] = deviceJson(ctx->info());
    colorize::writeColorizeOutputs(*ctx, r, o, c.output, c.keep_intermediates);
  } catch (const InvalidInput& e) {  // InvalidArgument (an options field) included
    throw InvalidInput(e.message(), flagOf(e.subject()));
  }
  up.report();
  if (flags.json)
    std::cout << r.summary.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex colorize: wrote {} ({} image regions, {} segments, {} views{})\n", c.output, r.regions.count,
               r.summary["segments"].size(), r.views.size(), r.camera_estimated ? ", camera estimated" : "");
}

}  // namespace

void addColorizeCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto options = std::make_shared<ColorizeCommandOptions>();
  CLI::App* cmd =
      app.add_subcommand("colorize", "Colorize a part-segmented 3D model from one photo of a similar object (Liu et al. 2017)")
          ->footer(
              "Example:\n  retex colorize --image chair.png --shape chair.obj -o out/colorized/\n"
              "  retex colorize --image cup.jpg --mask cup_mask.png --shape mug.obj --camera cam.json -o out/mug/\n"
              "  retex colorize --image chair.png --shape chair.obj --segment sdf -o out/sdf/\n"
              "Writes shape.glb, shape.obj (+ .mtl, atlas PNG), views/<view>.png, renders/estimated_view.png,\n"
              "renders/novel_view.png, segmentation.png, parts.png, summary.json (see docs/colorize.md).");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--image", options->image, "Photo of the object (background removed: alpha or plain; else give --mask)")
      ->required();
  cmd->add_option("--shape", options->shape, "The mesh to colorize (.obj .ply .off); its parts are the segments")->required();
  cmd->add_option("--mask", options->mask, "Object mask of the photo (non-zero = object), the photo's size");
  cmd->add_option("--camera", options->camera,
                  "Camera of the photo for the mesh: JSON, or a COLMAP text model (default: estimated by HOG over 60 views)");
  addCameraImageOption(cmd, options->camera_image);
  cmd->add_option("--segment", options->segment,
                  "Mesh segmentation: auto (default: parts when the mesh has several, else sdf), parts (the mesh's own), "
                  "sdf (shape diameter function, Shapira et al. 2008)");
  cmd->add_option("-o,--output", options->output, "Output folder")->required();
  cmd->add_option("--keep-intermediates", options->keep_intermediates,
                  "Also write the flattened image, shading, region field, patches and view guides here");
  addUpFlag(cmd, options->up, "the mesh's up (view search, back / top / bottom views, UV orientation)");
  cmd->add_option("--view-descriptor", options->descriptor,
                  "View estimation HOG pair: lambert (the paper's), silhouette_edges or lambert_edges (both cues); "
                  "default: docs/colorize.md");
  cmd->add_option("--view-size", options->view_size, "Side of each synthesized view in pixels (default 512)");
  cmd->add_option("--atlas-size", options->atlas_size, "Target side of the texture atlas (default 1024)");
  cmd->add_option("--regions", options->regions, "Number of image regions (default 0: automatic)");
  cmd->callback([flags, options] { runColorizeCommand(*flags, *options); });
}

}  // namespace retex::app
