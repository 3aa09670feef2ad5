// retex transfer: texture transfer from a photo of an object (background removed) to a
// similar part-segmented shape (Wang et al. 2016 §4; lib/pipelines/transfer/pipeline.h).
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "mesh_flags.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/pipeline.h"
#include "pipelines/transfer/propagate.h"
#include "vision/object_mask.h"
#include "vision/view.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

struct TransferCommandOptions {
  std::string image;               // --image
  std::string shape;               // --shape
  std::string collection;          // --collection (instead of --shape: retrieve S)
  std::string camera;              // --camera: camera JSON or COLMAP model
  std::string camera_image;        // --camera-image: the image of a COLMAP --camera
  std::string output;              // -o
  int texture_size = 2048;         // --texture-size
  std::string keep_intermediates;  // --keep-intermediates
  std::string up = "auto";         // --up (auto: detected from S, or from the collection's first mesh)
  int lights = 100;                // --lights
  int patch_grid = 50;             // --patch-grid
  int shadow_map_size = 1024;      // --shadow-map-size
  bool clean = false;              // --clean
};

std::string flagOf(const std::string& subject) {
  if (subject == "image" || subject == "mask") return "--image";
  if (subject == "shape" || subject == "mesh") return "--shape";
  if (subject == "collection") return "--collection";
  if (subject == "camera") return "--camera";
  if (subject == "output") return "-o";
  if (subject == "texture_size" || subject == "size") return "--texture-size";
  if (subject == "lights") return "--lights";
  if (subject == "grid") return "--patch-grid";
  if (subject == "shadow_map_size") return "--shadow-map-size";
  if (subject == "up") return "--up";
  return subject;
}

void runTransferCommand(const CommonFlags& flags, const TransferCommandOptions& c) {
  applyCommonFlags(flags);
  RETEX_CHECK_INPUT(!c.output.empty(), "-o", "an output folder is required");
  RETEX_CHECK_INPUT(c.texture_size >= 16 && c.texture_size <= 16384, "--texture-size", "must be 16..16384, got {}",
                    c.texture_size);
  RETEX_CHECK_INPUT(c.lights >= 1 && c.lights <= 10000, "--lights", "must be 1..10000, got {}", c.lights);
  RETEX_CHECK_INPUT(c.patch_grid >= 1 && c.patch_grid <= 1000, "--patch-grid", "must be 1..1000, got {}", c.patch_grid);
  transfer::TransferOptions o;
  o.texture_size = c.texture_size;
  if (c.up != "auto") o.up = o.view.up = parseUpDirection(c.up);  // else detected below
  o.seed = flags.seed;
  o.shading.lights = c.lights;
  o.patches.grid = c.patch_grid;
  o.shading.shadow_map_size = c.shadow_map_size;
  o.keep_intermediates = c.keep_intermediates;
  o.clean_output = c.clean;
  // Nothing it reads may be overwritten or deleted by what it writes.
  RETEX_CHECK_INPUT(c.camera_image.empty() || !c.camera.empty(), "--camera-image",
                    "--camera-image applies only to --camera");
  std::vector<NamedPath> inputs{{c.image, "--image"}, {c.shape, "--shape"}, {c.collection, "--collection"}};
  for (const NamedPath& p : cameraInputs(c.camera)) inputs.push_back(p);
  checkOutputSparesInputs(c.output, "-o", inputs);
  checkOutputSparesInputs(c.keep_intermediates, "--keep-intermediates", inputs);
  o.inputs = {{"image", c.image}, {"shape", c.shape}, {"camera", c.camera.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.camera)}};
  o.inputs["up_source"] = c.up == "auto" ? "detected" : "--up";

  const cv::Mat photo = io::readImage(c.image);
  RETEX_CHECK_INPUT(photo.channels() == 3 || photo.channels() == 4, "--image", "photo must be RGB or RGBA, got {} channel(s)",
                    photo.channels());
  RETEX_CHECK_INPUT(c.shape.empty() != c.collection.empty(), c.shape.empty() ? "--shape" : "--collection",
                    "give either --shape S or --collection DIR (the most similar shape is retrieved)");
  std::unique_ptr<geom::Camera> cam;
  if (!c.camera.empty()) cam = std::make_unique<geom::Camera>(loadCamera(c.camera, c.camera_image));
  auto ctx = openContext(flags);
  std::string shape_path = c.shape;
  ResolvedUp detected_up;  // reported once the transfer has succeeded
  if (!c.collection.empty()) {
    // Wang et al. Fig. 4: the collection's shape whose best standard view is closest to the photo.
    cv::Mat mask;
    try {
      mask = vision::objectMask(photo, o.background_tolerance);
    } catch (const InvalidInput& e) {
      throw InvalidInput(e.message(), "--image");
    }
    cv::Mat rgb = photo;
    if (photo.channels() == 4) cv::cvtColor(photo, rgb, cv::COLOR_RGBA2RGB);
    if (c.up == "auto") {
      // A collection is co-aligned: its first mesh (sorted by name) tells its up.
      std::vector<fs::path> files;
      try {
        files = vision::collectionMeshes(c.collection);
      } catch (const InvalidInput& e) {
        throw InvalidInput(e.message(), "--collection");
      }
      detected_up = resolveUp(c.up, io::readMesh(files.front()), files.front().string());
      o.up = o.view.up = detected_up.up;
    }
    vision::RetrievalResult rr;
    try {
      rr = vision::retrieveShapeFromFolder(*ctx, c.collection, mask, rgb, o.view);
    } catch (const InvalidInput& e) {
      throw InvalidInput(e.message(), e.subject() == c.collection || e.subject() == "collection" ? "--collection" : e.subject());
    }
    shape_path = rr.meshes[size_t(rr.best)].string();
    nlohmann::json cands = nlohmann::json::array();
    for (size_t i = 0; i < rr.meshes.size(); ++i)
      cands.push_back({{"mesh", rr.meshes[i].string()}, {"distance", rr.distances[i]}, {"best_view", rr.best_views[i]}});
    o.inputs["collection"] = c.collection;
    o.inputs["retrieval"] = {{"chosen", shape_path}, {"candidates", cands}};
    log().info("retrieved {} from {} ({} shapes)", shape_path, c.collection, rr.meshes.size());
  }
  o.inputs["shape"] = shape_path;
  const io::Mesh mesh = io::readMesh(shape_path);
  if (c.up == "auto" && c.collection.empty()) {
    detected_up = resolveUp(c.up, mesh, shape_path);
    o.up = o.view.up = detected_up.up;
  }
  transfer::TransferResult r;
  try {
    r = transfer::runTransfer(*ctx, photo, mesh, cam.get(), o, c.output);
  } catch (const InvalidInput& e) {  // InvalidArgument (an options field) included
    throw InvalidInput(e.message(), flagOf(e.subject()));
  }
  nlohmann::json j = r.summary;
  j["device"] = deviceJson(ctx->info());
  detected_up.report();
  if (flags.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex transfer: wrote {} ({} patches, {} material groups, {:.1f} texels per unit{})\n", c.output,
               r.patches, r.groups, r.texels_per_unit, r.camera_estimated ? ", camera estimated" : "");
}

struct PropagateCommandOptions {
  std::string from;                 // --from
  std::vector<std::string> shapes;  // --shapes
  std::string output;               // -o
  bool absolute_scale = false;      // --absolute-scale
  bool clean = false;               // --clean
};

void runPropagateCommand(const CommonFlags& flags, const PropagateCommandOptions& c) {
  applyCommonFlags(flags);
  RETEX_CHECK_INPUT(!c.output.empty(), "-o", "an output folder is required");
  RETEX_CHECK_INPUT(!c.shapes.empty(), "--shapes", "at least one mesh is required");
  std::vector<NamedPath> inputs{{c.from, "--from"}};
  for (const std::string& s : c.shapes) inputs.push_back({s, "--shapes"});
  checkOutputSparesInputs(c.output, "-o", inputs);
  transfer::TransferOutput from;
  try {
    from = transfer::loadTransferOutput(c.from);
  } catch (const InvalidInput& e) {
    throw InvalidInput(e.message(), "--from");
  }
  // Every mesh is read (and checked) before anything is computed or written.
  std::vector<io::Mesh> meshes;
  meshes.reserve(c.shapes.size());
  for (const std::string& path : c.shapes) meshes.push_back(io::readMesh(path));  // InvalidInput(path) for a mesh without faces
  std::vector<transfer::NamedMesh> named;
  for (size_t i = 0; i < meshes.size(); ++i)
    named.push_back({fs::path(c.shapes[i]).stem().string(), c.shapes[i], &meshes[i]});
  transfer::PropagateOptions o;
  o.absolute_scale = c.absolute_scale;
  o.clean_output = c.clean;
  o.seed = flags.seed;
  auto ctx = openContext(flags);
  nlohmann::json j;
  try {
    j = transfer::runPropagate(*ctx, from, named, o, c.output);
  } catch (const InvalidInput& e) {
    throw InvalidInput(e.message(), e.subject() == "output" ? "-o" : e.subject() == "shapes" ? "--shapes" : e.subject());
  }
  j["device"] = deviceJson(ctx->info());
  if (flags.json) {
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    return;
  }
  for (const auto& m : j["meshes"]) {
    std::string parts;
    for (const auto& p : m["parts"])
      parts += fmt::format("{}{}->group {} ({})", parts.empty() ? "" : ", ", p["part"].get<std::string>(),
                           p["group"].get<int>(), p["by"].get<std::string>());
    fmt::print("retex propagate: {} -> {}/{} [{}] in {:.0f} ms\n", m["source"].get<std::string>(), c.output,
               m["folder"].get<std::string>(), parts, m["total_ms"].get<double>());
  }
}

}  // namespace

void addPropagateCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto options = std::make_shared<PropagateCommandOptions>();
  CLI::App* cmd =
      app.add_subcommand("propagate",
                         "Carry the textures of a `retex transfer` output over to other meshes of a co-aligned "
                         "collection (Wang et al. 2016 §5)")
          ->footer(
              "Example:\n  retex propagate --from out/chair/ --shapes chairs/a.obj chairs/b.obj -o out/collection/\n"
              "Writes OUT/<mesh stem>/ with shape.glb, shape.obj (+ .mtl, atlas PNG), parts.json (the material\n"
              "group of each part, matched by name or else by position and size), camera.json,\n"
              "renders/estimated_view.png, renders/novel_view.png and summary.json; OUT/summary.json lists all.");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--from", options->from, "Output folder of `retex transfer`")->required();
  cmd->add_option("--shapes", options->shapes, "Meshes of the collection (.obj .ply .off), co-aligned with the shape")
      ->required();
  cmd->add_option("-o,--output", options->output, "Output folder (one subfolder per mesh)")->required();
  cmd->add_flag("--absolute-scale", options->absolute_scale,
                "Keep the shape's texels per unit (default: scaled by the object size ratio)");
  cmd->add_flag("--clean", options->clean,
                "Empty a previous output folder first (default: add to it; other meshes' folders stay)");
  cmd->callback([flags, options] { runPropagateCommand(*flags, *options); });
}

void addTransferCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto options = std::make_shared<TransferCommandOptions>();
  CLI::App* cmd =
      app.add_subcommand("transfer",
                         "Transfer the textures of a photographed object onto a similar part-segmented shape "
                         "(Wang et al. 2016)")
          ->footer(
              "Example:\n  retex transfer --image chair_photo.png --shape chair.obj -o out/chair/\n"
              "  retex transfer --image photo.png --collection chairs/ -o out/chair/\n"
              "  retex transfer --image photo.png --shape S.obj --camera camera.json --texture-size 1024 \\\n"
              "      --keep-intermediates out/stages/ -o out/chair/\n"
              "Writes shape.glb, shape.obj (+ .mtl, atlas PNG), textures/group_<k>.png, textures/groups.json,\n"
              "illumination.json, shading.exr, camera.json, renders/estimated_view.png, renders/novel_view.png,\n"
              "summary.json (see docs/transfer.md).");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--image", options->image, "Photo of the object with the background removed (alpha, or a uniform background)")
      ->required();
  cmd->add_option("--shape", options->shape, "Part-segmented shape S similar to the object (.obj .ply .off)");
  cmd->add_option("--collection", options->collection,
                  "Instead of --shape: a folder of shapes; the one most similar to the photo (HOG over the 60 "
                  "views) is used");
  cmd->add_option("--camera", options->camera,
                  "Camera of the photo for S: JSON, or a COLMAP text model (sparse/ folder or images.txt) "
                  "(default: estimated by a HOG view search)");
  addCameraImageOption(cmd, options->camera_image);
  cmd->add_option("-o,--output", options->output, "Output folder")->required();
  cmd->add_option("--texture-size", options->texture_size, "Side of each material group's base texture (default 2048)");
  cmd->add_option("--keep-intermediates", options->keep_intermediates, "Folder for every stage's intermediate results");
  addUpFlag(cmd, options->up, "UV up (texture up on vertical faces), the view search's screen up, glTF +Y");
  cmd->add_option("--lights", options->lights, "Lights of the shading basis (default 100)");
  cmd->add_option("--patch-grid", options->patch_grid, "Seeds per side of the patch grid (default 50)");
  cmd->add_option("--shadow-map-size", options->shadow_map_size, "Shadow-map side of the shading basis (default 1024)");
  cmd->add_flag("--clean", options->clean,
                "Empty a previous output folder first (default: its files are replaced by this run's, others stay)");
  cmd->callback([flags, options] { runTransferCommand(*flags, *options); });
}

}  // namespace retex::app
