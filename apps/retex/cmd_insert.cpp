// retex insert: object insertion with the illumination a `retex transfer` estimated
// (Wang et al. 2016 §7.1; lib/pipelines/transfer/insert.h).
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/summary.h"
#include "core/parse.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "io/mtl.h"
#include "pipelines/transfer/insert.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

struct InsertCommandOptions {
  std::string from;                // --from: the transfer output
  std::string image;               // --image: the photo
  std::string object;              // --object: the mesh E
  std::string texture;             // --texture: E's texture (through its UVs)
  std::string from_shape;          // --from-shape: another transfer output as E (its shape and atlas)
  std::string at;                  // --at x,y
  double scale = 1;                // --scale
  double rotate = 0;               // --rotate (degrees)
  std::string lights;              // --lights: explicit point lights (JSON) instead of the estimate
  std::string ambient = "0,0,0";   // --ambient r,g,b
  std::string color = "0.6,0.6,0.6"; // --color r,g,b (no texture)
  double exposure = 1;             // --exposure
  std::string exposure_rule = "white"; // --exposure-rule white|fixed
  double white_reflectance = 0.7;  // --white-reflectance
  std::string output;              // -o
  std::string keep_intermediates;  // --keep-intermediates
};

// "a,b" or "a,b,c" -> numbers (n of them), else InvalidInput naming `flag`.
std::vector<double> parseNumbers(const std::string& text, size_t n, const std::string& flag) {
  std::string bad;
  const std::optional<std::vector<double>> v = parseNumberList(text, &bad);
  RETEX_CHECK_INPUT(v.has_value(), flag, "'{}' is not a number", bad);
  for (double x : *v) RETEX_CHECK_INPUT(std::isfinite(x), flag, "'{}' is not finite", x);
  RETEX_CHECK_INPUT(v->size() == n, flag, "expected {} comma-separated numbers, got '{}'", n, text);
  return *v;
}

std::string flagOf(const std::string& subject) {
  if (subject == "at") return "--at";
  if (subject == "image") return "--image";
  if (subject == "object") return "--object";
  if (subject == "texture") return "--texture";
  if (subject == "scale") return "--scale";
  if (subject == "rotate_deg") return "--rotate";
  if (subject == "ambient") return "--ambient";
  if (subject == "color") return "--color";
  if (subject == "exposure") return "--exposure";
  if (subject == "exposure_rule") return "--exposure-rule";
  if (subject == "white_reflectance") return "--white-reflectance";
  if (subject == "lights") return "--lights";
  if (subject == "from") return "--from";
  return subject;
}

// The atlas of a transfer output's shape.obj: the texture of its first material.
cv::Mat atlasOf(const fs::path& obj, const io::Mesh& mesh) {
  std::vector<std::string> notes;
  const std::vector<io::Material> mats = io::objMaterials(obj, mesh, notes);
  for (const io::Material& m : mats)
    if (!m.texture.empty()) return m.texture;
  throw InvalidInput(fmt::format("'{}' has no texture (not a textured transfer output)", obj.string()), "--from-shape");
}

void runInsertCommand(const CommonFlags& flags, const InsertCommandOptions& c) {
  applyCommonFlags(flags);
  RETEX_CHECK_INPUT(!c.output.empty(), "-o", "an output image is required");
  RETEX_CHECK_INPUT(io::isImageExtension(c.output), "-o", "'{}' is not an image file name (.png .jpg .tif .exr)", c.output);
  RETEX_CHECK_INPUT(c.object.empty() != c.from_shape.empty(), c.object.empty() ? "--object" : "--from-shape",
                    "give either --object M.obj or --from-shape DIR (another transfer output)");
  RETEX_CHECK_INPUT(c.texture.empty() || c.from_shape.empty(), "--texture", "--texture applies only to --object");
  const std::vector<double> at = parseNumbers(c.at, 2, "--at");
  const std::vector<double> ambient = parseNumbers(c.ambient, 3, "--ambient");
  const std::vector<double> color = parseNumbers(c.color, 3, "--color");
  transfer::InsertOptions o;
  o.at = {at[0], at[1]};
  o.scale = c.scale;
  o.rotate_deg = c.rotate;
  o.ambient = cv::Vec3f(float(ambient[0]), float(ambient[1]), float(ambient[2]));
  o.color = cv::Vec3f(float(color[0]), float(color[1]), float(color[2]));
  o.exposure = c.exposure;
  RETEX_CHECK_INPUT(c.exposure_rule == "white" || c.exposure_rule == "fixed", "--exposure-rule",
                    "'{}' is not an exposure rule (white, fixed)", c.exposure_rule);
  o.exposure_rule = c.exposure_rule == "white" ? transfer::InsertOptions::ExposureRule::white
                                               : transfer::InsertOptions::ExposureRule::fixed;
  o.white_reflectance = c.white_reflectance;
  o.keep_intermediates = c.keep_intermediates;
  try {
    o.check();
  } catch (const InvalidArgument& e) {
    throw InvalidInput(e.message(), flagOf(e.subject()));
  }
  std::vector<NamedPath> inputs{{c.from, "--from"}, {c.image, "--image"}, {c.object, "--object"},
                                {c.texture, "--texture"}, {c.from_shape, "--from-shape"}, {c.lights, "--lights"}};
  checkOutputSparesInputs(c.output, "-o", inputs);
  checkOutputSparesInputs(c.keep_intermediates, "--keep-intermediates", inputs);

  // Everything is read and checked before anything is computed or written.
  Progress progress("insert", 3);
  transfer::InsertSource src;
  try {
    src = transfer::loadInsertSource(c.from);
  } catch (const InvalidInput& e) {
    throw InvalidInput(e.message(), "--from");
  }
  const cv::Mat photo = readFor("--image", [&] { return io::readImage(c.image); });
  const fs::path object_path = c.object.empty() ? fs::path(c.from_shape) / "shape.obj" : fs::path(c.object);
  const std::string object_flag = c.object.empty() ? "--from-shape" : "--object";
  const io::Mesh object = readFor(object_flag, [&] { return io::readMesh(object_path); });
  RETEX_CHECK_INPUT(object.faceCount() > 0, object_flag, "the object mesh has no faces ({})", object_path.string());
  cv::Mat texture;
  if (!c.texture.empty()) texture = readFor("--texture", [&] { return io::readImage(c.texture); });
  if (!c.from_shape.empty()) texture = readFor("--from-shape", [&] { return atlasOf(object_path, object); });
  std::unique_ptr<transfer::InsertLights> lights;
  if (!c.lights.empty()) {
    const nlohmann::json lj = readFor("--lights", [&] {
      try {
        return nlohmann::json::parse(readFile(c.lights));
      } catch (const nlohmann::json::exception& e) {
        throw InvalidInput(fmt::format("'{}' is not valid JSON: {}", c.lights, e.what()), "--lights");
      }
    });
    lights = std::make_unique<transfer::InsertLights>(
        transfer::readPointLights(lj, src.basis.rig.center, "--lights"));
  }
  progress.advance();
  auto ctx = openContext(flags);
  Stopwatch sw;
  transfer::InsertResult r;
  try {
    r = transfer::insertObject(*ctx, src, photo, object, texture, o, lights.get());
  } catch (const InvalidInput& e) {  // InvalidArgument (an options field) included
    throw InvalidInput(e.message(), flagOf(e.subject()));
  }
  progress.advance();
  const double ms = sw.ms();
  io::writeImage(c.output, r.edited);
  progress.advance();
  progress.finish();
  nlohmann::json j = r.summary;
  j["output"] = c.output;
  j["from"] = c.from;
  j["object"] = object_path.string();
  j["textured"] = !texture.empty();
  j["ms"] = ms;
  j["device"] = deviceJson(ctx->info());
  if (flags.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex insert: wrote {} (object on ({:.3f}, {:.3f}, {:.3f}), {} lights, {} object pixels, {} shadow "
               "pixels)\n",
               c.output, r.hit[0], r.hit[1], r.hit[2], r.lights_rendered, j["object_pixels"].get<int>(), r.shadow_pixels);
}

}  // namespace

void addInsertCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto options = std::make_shared<InsertCommandOptions>();
  CLI::App* cmd =
      app.add_subcommand("insert",
                         "Insert an object into the photo of a `retex transfer` run, lit and shadowed by the "
                         "illumination the transfer estimated (Wang et al. 2016 §7.1)")
          ->footer(
              "Example:\n  retex insert --from out/chair/ --image chair_photo.png --object box.obj --at 320,300 \\\n"
              "      --scale 0.5 --rotate 30 -o edited.png\n"
              "  retex insert --from out/chair/ --image chair_photo.png --from-shape out/cup/ --at 320,300 -o edited.png\n"
              "The object stands on the transfer's shape at the pixel --at (its lowest point along the transfer's up\n"
              "on the hit point), casts its shadow onto the photo (the ratio of the shape's shading with and without\n"
              "it, in linear light) and is shaded by the same lights (see docs/transfer.md, Object insertion).");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--from", options->from, "Output folder of `retex transfer` (shape.obj, camera.json, illumination.json)")
      ->required();
  cmd->add_option("--image", options->image, "The photo the transfer ran on (its camera's size)")->required();
  cmd->add_option("--object", options->object, "The object to insert (.obj .ply .off), in the shape's units and up");
  cmd->add_option("--texture", options->texture, "The object's texture, mapped through its UVs (default: --color)");
  cmd->add_option("--from-shape", options->from_shape,
                  "Instead of --object: another transfer output; its textured shape is inserted");
  cmd->add_option("--at", options->at, "Photo pixel x,y on the shape where the object stands")->required();
  cmd->add_option("--scale", options->scale, "Uniform scale of the object (default 1)");
  cmd->add_option("--rotate", options->rotate, "Turn of the object about the up direction, degrees (default 0)");
  cmd->add_option("--lights", options->lights,
                  "Point lights to use instead of the estimate: JSON {\"lights\": [{\"position\": [x,y,z], \"rgb\": "
                  "[r,g,b]} or \"watts\": W, ...]}");
  cmd->add_option("--ambient", options->ambient, "Uniform light added to every shading, linear r,g,b (default 0,0,0)");
  cmd->add_option("--color", options->color, "The object's albedo without a texture, sRGB r,g,b (default 0.6,0.6,0.6)");
  cmd->add_option("--exposure", options->exposure, "Factor of the object's rendered colour (default 1)");
  cmd->add_option("--exposure-rule", options->exposure_rule,
                  "With the estimated lights: white = the object's colour on the photo's exposure by the white-patch "
                  "rule (the shape's brightest reflectance is --white-reflectance), fixed = --exposure alone "
                  "(default white; explicit --lights are absolute: fixed)");
  cmd->add_option("--white-reflectance", options->white_reflectance,
                  "The reflectance of the shape's brighter pixels (95th percentile) for --exposure-rule white, (0, 1] "
                  "(default 0.7)");
  cmd->add_option("-o,--output", options->output, "The edited photo (.png .jpg .tif .exr)")->required();
  cmd->add_option("--keep-intermediates", options->keep_intermediates,
                  "Folder for I_S.exr, I_S_star.exr, C.exr (the ratio), object.exr and object_mask.png");
  cmd->callback([flags, options] { runInsertCommand(*flags, *options); });
}

}  // namespace retex::app
