// retex retexture image: replace the texture of a photo region so that it follows the
// unknown surface and keeps the photo's shading (Guo et al. 2008, §3).
//
//   ROI (--mask, or --rect through GrabCut) -> CGAL constrained Delaunay feature mesh ->
//   normals (--normals EXR, else shape-from-shading) -> stretch-based parameterization
//   (Newton) -> Poisson refinement (per-pixel texture coordinates) -> texture sampled
//   through the field, lighting transferred in YCbCr (--luminance-mix).
// --save-uv writes the texture-independent field; --uv applies a texture to a saved one
// without recomputing anything.
#include <filesystem>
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
#include "core/parse.h"
#include "io/exr.h"
#include "io/image.h"
#include "pipelines/retexture/retexture.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;
namespace rt = retexture;

struct RetextureImageOptions {
  std::string image;         // --image: the photo
  std::string mask;          // --mask: ROI mask image (same size as the photo)
  std::string rect;          // --rect: x,y,w,h rectangle turned into a mask by GrabCut
  std::string scribbles;     // --scribbles: RGB image, red strokes = object, blue = background (GrabCut)
  std::string texture;       // --texture: the new texture (tiled)
  std::string normals;       // --normals: camera-frame normal map EXR (X,Y,Z or R,G,B); else shape-from-shading
  double texture_scale = 1;  // --texture-scale: texture magnification
  double luminance_mix = 0.9;  // --luminance-mix: m of Y = (1-m) Y_texture + m Y_image
  std::string save_uv;       // --save-uv: write the texture-coordinate field (EXR u, v)
  std::string uv;            // --uv: apply the texture to a saved field instead of computing one
  std::string keep;          // --keep-intermediates: directory for the intermediates
  double mesh_spacing = 10;  // --mesh-spacing: largest distance between mesh points (pixels)
  std::string light;         // --light: x,y,z direction towards the light for shape-from-shading
  std::vector<std::string> occlusions;  // --occlusion: x1,y1,x2,y2,...:distance self-occlusion boundaries (§5.1)
  std::string quad;          // --quad: x1,y1,...,x4,y4 corners of a rectangle on a planar surface
  std::string quad_aspect;   // --quad-aspect: the rectangle's width/height on the surface (W:H or a number)
  double focal = 0;          // --focal: camera focal length in pixels (0 = estimated)
  std::string output;        // -o: output image
  void check() const;
};

void RetextureImageOptions::check() const {
  RETEX_CHECK_INPUT(!image.empty(), "--image", "an input image is required");
  RETEX_CHECK_INPUT(!texture.empty(), "--texture", "a texture is required");
  RETEX_CHECK_INPUT(!output.empty(), "-o", "an output file is required");
  RETEX_CHECK_INPUT(io::isImageExtension(output) && !io::isExrPath(output), "-o",
                    "output must be .png, .jpg or .tif");
  RETEX_CHECK_INPUT(save_uv.empty() || uv.empty(), "--save-uv", "give at most one of --save-uv and --uv");
  RETEX_CHECK_INPUT(int(!mask.empty()) + int(!rect.empty()) + int(!scribbles.empty()) <= 1, "--mask",
                    "give at most one of --mask, --rect and --scribbles");
  if (uv.empty())
    RETEX_CHECK_INPUT(!mask.empty() || !rect.empty() || !scribbles.empty() || !quad.empty(), "--mask",
                      "give --mask, --rect, --scribbles or --quad (or --uv)");
  RETEX_CHECK_INPUT(quad.empty() || occlusions.empty(), "--quad",
                    "--quad (a plane) and --occlusion (a surface folding over itself) exclude each other");
  RETEX_CHECK_INPUT(focal == 0 || (focal > 0 && focal < 1e7), "--focal", "focal length must be in (0, 1e7) pixels, got {}",
                    focal);
  RETEX_CHECK_INPUT(save_uv.empty() || io::isExrPath(save_uv), "--save-uv", "the UV field must be an .exr file");
  RETEX_CHECK_INPUT(texture_scale > 0 && texture_scale <= 1000, "--texture-scale",
                    "texture scale must be in (0, 1000], got {}", texture_scale);
  RETEX_CHECK_INPUT(luminance_mix >= 0 && luminance_mix <= 1, "--luminance-mix",
                    "luminance mix must be in [0, 1], got {}", luminance_mix);
  RETEX_CHECK_INPUT(mesh_spacing >= 2 && mesh_spacing <= 1000, "--mesh-spacing",
                    "mesh spacing must be 2..1000 pixels, got {}", mesh_spacing);
}

// Flags given that do not apply: with --uv nothing is recomputed (no mesh, normals or
// solve); --light steers shape-from-shading, which a normal map replaces.
void rejectUnusedFlags(const CLI::App& cmd, const RetextureImageOptions& o) {
  for (const char* flag : {"--normals", "--occlusion", "--mesh-spacing", "--light"})
    rejectUnless(cmd, flag, o.uv.empty(), "a computed UV field (without --uv)");
  for (const char* flag : {"--quad", "--quad-aspect", "--focal"})
    rejectUnless(cmd, flag, o.uv.empty(), "a computed UV field (without --uv)");
  rejectUnless(cmd, "--light", o.normals.empty(), "shape-from-shading (without --normals)");
  rejectUnless(cmd, "--light", o.quad.empty(), "shape-from-shading (a --quad gives the plane's normal)");
  for (const char* flag : {"--quad-aspect", "--focal"}) rejectUnless(cmd, flag, !o.quad.empty(), "--quad");
}

// "W:H" or a number -> width / height (> 0).
double parseAspect(const std::string& text) {
  const std::string form = "quad aspect must be W:H or a positive number (the rectangle's width / height on the surface)";
  auto number = [&](const std::string& item) {
    const std::optional<double> v = parseNumber(item);
    RETEX_CHECK_INPUT(v && std::isfinite(*v) && *v > 0, "--quad-aspect", "{}, got '{}'", form, text);
    return *v;
  };
  const size_t colon = text.find(':');
  const double a = colon == std::string::npos ? number(text) : number(text.substr(0, colon)) / number(text.substr(colon + 1));
  RETEX_CHECK_INPUT(a > 1e-3 && a < 1e3, "--quad-aspect", "quad aspect must be in (0.001, 1000), got '{}'", text);
  return a;
}

// "x1,y1,x2,y2,...:distance" -> a polyline in image pixels and its virtual distance (§5.1).
rt::Occlusion parseOcclusion(const std::string& text) {
  const std::string form = "occlusion must be x1,y1,x2,y2[,...]:distance";
  const size_t colon = text.rfind(':');
  RETEX_CHECK_INPUT(colon != std::string::npos, "--occlusion", "{} (a polyline, ':', the hidden length), got '{}'", form,
                    text);
  auto number = [&](const std::string& item) {
    const std::optional<double> v = parseNumber(item);
    RETEX_CHECK_INPUT(v && std::isfinite(*v), "--occlusion", "{}, got '{}'", form, text);
    return *v;
  };
  rt::Occlusion o;
  const std::optional<std::vector<double>> list = parseNumberList(text.substr(0, colon));
  RETEX_CHECK_INPUT(list.has_value(), "--occlusion", "{}, got '{}'", form, text);
  const std::vector<double>& v = *list;
  for (double x : v) RETEX_CHECK_INPUT(std::isfinite(x), "--occlusion", "{}, got '{}'", form, text);
  RETEX_CHECK_INPUT(v.size() >= 4 && v.size() % 2 == 0, "--occlusion",
                    "{}: at least two points, an even count of coordinates, got '{}'", form, text);
  for (size_t i = 0; i < v.size(); i += 2) {
    RETEX_CHECK_INPUT(std::abs(v[i]) < 1e6 && std::abs(v[i + 1]) < 1e6, "--occlusion",
                      "occlusion point ({}, {}) is out of range", v[i], v[i + 1]);
    o.polyline.emplace_back(v[i], v[i + 1]);
  }
  double length = 0;
  for (size_t i = 1; i < o.polyline.size(); ++i) length += cv::norm(o.polyline[i] - o.polyline[i - 1]);
  RETEX_CHECK_INPUT(length > 0, "--occlusion", "the occlusion polyline has zero length, got '{}'", text);
  o.virtual_distance = number(text.substr(colon + 1));
  RETEX_CHECK_INPUT(o.virtual_distance > 0 && o.virtual_distance < 1e6, "--occlusion",
                    "the virtual distance (hidden length, pixels) must be in (0, 1e6), got '{}'", text.substr(colon + 1));
  return o;
}

cv::Vec3d parseLight(const std::string& text) {
  const std::optional<std::vector<double>> v = parseNumberList(text);
  RETEX_CHECK_INPUT(v && v->size() == 3, "--light", "light must be x,y,z, got '{}'", text);
  cv::Vec3d l((*v)[0], (*v)[1], (*v)[2]);
  RETEX_CHECK_INPUT(cv::norm(l) > 1e-9 && std::isfinite(cv::norm(l)), "--light", "light must be a non-zero vector");
  l /= cv::norm(l);
  RETEX_CHECK_INPUT(l[2] < 0, "--light", "light must come from the camera side (z < 0, camera frame), got '{}'", text);
  return l;
}

cv::Mat maskFromField(const cv::Mat& field) {
  cv::Mat m(field.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < field.rows; ++y)
    for (int x = 0; x < field.cols; ++x) {
      const cv::Vec2f p = field.at<cv::Vec2f>(y, x);
      if (std::isfinite(p[0]) && std::isfinite(p[1])) m.at<unsigned char>(y, x) = 255;
    }
  return m;
}

void runRetextureImage(const CLI::App& cmd, const CommonFlags& flags, const RetextureImageOptions& o) {
  applyCommonFlags(flags);
  o.check();
  rejectUnusedFlags(cmd, o);
  {
    const std::vector<NamedPath> inputs{{o.image, "--image"},         {o.mask, "--mask"},     {o.scribbles, "--scribbles"},
                                        {o.texture, "--texture"},     {o.normals, "--normals"}, {o.uv, "--uv"}};
    checkOutputSparesInputs(o.output, "-o", inputs);
    checkOutputSparesInputs(o.save_uv, "--save-uv", inputs);
    checkOutputSparesInputs(o.keep, "--keep-intermediates", inputs);
  }
  Summary summary("retexture image");
  Stopwatch total, sw;

  // Every input is read and checked before any device work or output.
  io::ImageReadOptions rgb;
  rgb.channels = 3;
  rgb.keep_alpha = false;
  const cv::Mat image = readFor("--image", [&] { return io::readImage(o.image, rgb); });
  // A coarse bound of the stages' working images per photo pixel (ROI, normals, the u and v
  // fields and their multigrid levels, shading, the output), checked before any of them.
  checkHostMemory(std::uint64_t(image.total()) * 160,
                  fmt::format("retexturing the {}x{} photo", image.cols, image.rows), "--image");
  const cv::Mat texture = readFor("--texture", [&] { return io::readImage(o.texture, rgb); });
  rt::RetextureOptions opt;
  opt.texture_scale = o.texture_scale;
  opt.luminance_mix = o.luminance_mix;
  opt.mesh.max_spacing = o.mesh_spacing;
  opt.mesh.feature_spacing = std::min(opt.mesh.feature_spacing, o.mesh_spacing);
  if (!o.light.empty()) {
    opt.shading.light = parseLight(o.light);
    opt.shading.estimate_light = false;
  }
  for (const auto& text : o.occlusions) opt.parameterize.occlusions.push_back(parseOcclusion(text));
  if (!o.quad.empty()) {
    rt::PlaneQuadOptions q;
    q.corners = rt::parseQuad(o.quad, "--quad");
    if (!o.quad_aspect.empty()) q.aspect = parseAspect(o.quad_aspect);
    q.focal = o.focal;
    (void)rt::planeFromQuad(q, image.size(), "--quad");  // bad corners fail here, before any work
    opt.quad = q;
  }
  opt.check();

  cv::Mat roi, field, normals;
  std::uint64_t seed = flags.seed;
  if (!o.mask.empty()) {
    const cv::Mat m = readFor("--mask", [&] { return io::readImage(o.mask); });
    roi = rt::roiFromMask(maskPlane(m), image.size(), "--mask");
  } else if (!o.rect.empty()) {
    const cv::Rect r = rt::parseRect(o.rect, "--rect");
    roi = rt::roiFromRect(image, r, seed, "--rect");
  } else if (!o.scribbles.empty()) {
    const cv::Mat s = readFor("--scribbles", [&] { return io::readImage(o.scribbles, rgb); });
    roi = rt::roiFromScribbles(image, s, seed, "--scribbles");
  } else if (opt.quad) {
    roi = rt::quadMask(opt.quad->corners, image.size());
  }
  if (!o.uv.empty()) {
    field = readFor("--uv", [&] { return rt::loadUvField(o.uv, image.size(), "--uv"); });
    if (!roi.empty()) field.setTo(cv::Scalar(NAN, NAN), ~roi);
  }
  if (!o.normals.empty()) normals = readFor("--normals", [&] { return rt::readNormalMap(o.normals, image.size(), roi, "--normals"); });
  summary.addTiming("load", sw.ms());

  // Each occlusion polyline must pass through the region (sampled every half pixel).
  for (size_t k = 0; k < opt.parameterize.occlusions.size() && !roi.empty(); ++k) {
    const auto& line = opt.parameterize.occlusions[k].polyline;
    bool inside = false;
    for (size_t i = 0; i + 1 < line.size() && !inside; ++i) {
      const int steps = std::max(1, int(std::ceil(2 * cv::norm(line[i + 1] - line[i]))));
      for (int s = 0; s <= steps && !inside; ++s) {
        const cv::Point2d p = line[i] + (line[i + 1] - line[i]) * (double(s) / steps);
        const int x = int(std::lround(p.x)), y = int(std::lround(p.y));
        inside = x >= 0 && y >= 0 && x < roi.cols && y < roi.rows && roi.at<unsigned char>(y, x) != 0;
      }
    }
    RETEX_CHECK_INPUT(inside, "--occlusion", "occlusion '{}' does not cut the region: it never enters the ROI",
                      o.occlusions[k]);
  }

  auto ctx = openContext(flags);
  nlohmann::json& j = summary.json();
  rt::UvFieldResult result;
  const bool compute = o.uv.empty();
  // Progress on stderr (a terminal only, not with --quiet): the field's stages, then
  // applying the texture and writing.
  Progress progress("retexture", (compute ? size_t(rt::uvFieldStages(opt.refine)) : 0) + 2);
  opt.on_stage = [&progress] { progress.advance(); };
  if (compute) {
    const std::string subject = !o.mask.empty()   ? "--mask"
                                : !o.rect.empty() ? "--rect"
                                : !o.scribbles.empty() ? "--scribbles"
                                                       : "--quad";
    result = rt::computeUvField(*ctx, image, roi, normals, opt, subject);
    for (size_t k = 0; k < o.occlusions.size(); ++k)
      RETEX_CHECK_INPUT(result.occlusion_points[k] > 0, "--occlusion",
                        "occlusion '{}' does not cut the region: no mesh edge on it inside the ROI", o.occlusions[k]);
    field = result.field;
    for (const auto& [stage, ms] : result.timings_ms) summary.addTiming(stage, ms);
    j["mesh"] = {{"vertices", result.mesh.vertices.size()},
                 {"triangles", result.mesh.triangles.size()},
                 {"feature_points", result.mesh.feature_points}};
    j["normals"] = !o.normals.empty() ? o.normals : result.plane ? "plane" : "shape-from-shading";
    if (result.light)
      j["light"] = {{"direction", {(*result.light)[0], (*result.light)[1], (*result.light)[2]}},
                    {"source", o.light.empty() ? "estimated" : "given"}};
    if (result.plane) {
      const rt::PlaneMapping& p = *result.plane;
      j["plane"] = {{"focal", p.focal},
                    {"focal_source", p.focal_source},
                    {"aspect", p.aspect},
                    {"aspect_source", p.aspect_source},
                    {"tilt_deg", p.tilt_deg},
                    {"normal", {p.normal[0], p.normal[1], p.normal[2]}},
                    {"texture_size", {p.texture_size.width, p.texture_size.height}}};
    }
    j["parameterize"] = {{"newton_steps", result.parameterize.iterations},
                         {"initial_energy", result.parameterize.initial_energy},
                         {"energy", result.parameterize.energy},
                         {"flipped_triangles", result.parameterize.flipped},
                         {"mean_relative_stretch", result.parameterize.mean_relative_stretch},
                         {"occlusions", o.occlusions.size()},
                         {"cut_edges", result.cut_edges},
                         {"virtual_points", result.virtual_points},
                         {"mean_virtual_gap", result.parameterize.mean_virtual_gap}};
    j["poisson"] = {{"solver", result.poisson.solver},
                    {"cycles", result.poisson.cycles},
                    {"relative_residual", result.poisson.relative_residual}};
    summary.addQuality("coverage", result.coverage);
  }
  sw.reset();
  const cv::Mat out = rt::applyTexture(*ctx, image, field, texture, opt);
  summary.addTiming("apply_texture", sw.ms());
  progress.advance();

  // Outputs, each written atomically.
  sw.reset();
  io::writeImage(o.output, out);
  summary.addOutput("image", o.output);
  if (!o.save_uv.empty()) {
    rt::saveUvField(o.save_uv, field);
    summary.addOutput("uv", o.save_uv);
  }
  progress.advance();
  progress.finish();
  if (!o.keep.empty()) {
    const fs::path dir(o.keep);
    ensureDirectory(dir);
    const cv::Mat valid = roi.empty() ? maskFromField(field) : roi;
    io::writeImage(dir / "roi.png", valid);
    rt::saveUvField((dir / "uv.exr").string(), field);
    if (compute) {
      io::writeImage(dir / "mesh_overlay.png", rt::meshOverlay(image, result.mesh));
      io::writeImage(dir / "mesh_texture_space.png",
                     rt::textureSpacePreview(result.mesh, result.mesh_uv, cv::Size(std::max(256, image.cols),
                                                                                   std::max(256, image.rows))));
      io::writeExr(dir / "normals.exr", result.normals, {"X", "Y", "Z"});
      io::writeImage(dir / "normals.png", rt::normalPreview(result.normals, roi));
    }
    summary.addTiming("write", sw.ms());
    summary.addTiming("total", total.ms());
    summary.write(dir / "summary.json");
  } else {
    summary.addTiming("write", sw.ms());
    summary.addTiming("total", total.ms());
  }
  j["image"] = o.image;
  j["texture"] = o.texture;
  j["width"] = image.cols;
  j["height"] = image.rows;
  j["texture_scale"] = o.texture_scale;
  j["luminance_mix"] = o.luminance_mix;
  j["uv_source"] = compute ? "computed" : o.uv;
  j["device"] = deviceJson(ctx->info());
  j["output"] = o.output;
  if (flags.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex retexture image: wrote {} ({}x{}{})\n", o.output, image.cols, image.rows,
               compute ? fmt::format(", {} mesh vertices, coverage {:.1f}%", result.mesh.vertices.size(),
                                     100 * result.coverage)
                       : std::string(", texture applied to a saved UV field"));
}

}  // namespace

void addRetextureCommand(CLI::App& app) {
  CLI::App* group = app.add_subcommand("retexture", "Replace the texture of a photo region (Guo et al. 2008)");
  group->require_subcommand(1);
  auto flags = std::make_shared<CommonFlags>();
  auto o = std::make_shared<RetextureImageOptions>();
  CLI::App* cmd =
      group->add_subcommand("image", "Retexture a region of one image, following its surface and keeping its shading")
          ->footer(
              "Example:\n"
              "  retex retexture image --image photo.png --mask sofa.png --texture fabric.png -o out.png\n"
              "  retex retexture image --image photo.png --rect 40,30,200,160 --texture t.png --save-uv uv.exr -o a.png\n"
              "  retex retexture image --image photo.png --uv uv.exr --texture other.png --texture-scale 2 -o b.png\n"
              "  retex retexture image --image photo.png --mask m.png --normals n.exr --texture t.png "
              "--keep-intermediates work -o c.png\n"
              "  retex retexture image --image curtain.png --mask m.png --occlusion 120,0,118,90,124,200:40 "
              "--texture t.png -o d.png\n"
              "  retex retexture image --image floor.jpg --quad 210,300,620,290,790,470,90,500 --texture tiles.png "
              "-o e.png");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--image", o->image, "Input photo (.png .jpg .tif .exr)")->required();
  cmd->add_option("--mask", o->mask, "Region of interest: mask image of the photo's size (nonzero / alpha = inside)");
  cmd->add_option("--rect", o->rect, "Region of interest: x,y,w,h rectangle around the object (GrabCut)");
  cmd->add_option("--scribbles", o->scribbles,
                  "Region of interest: RGB image of the photo's size, red strokes on the object, blue on the background "
                  "(GrabCut)");
  cmd->add_option("--texture", o->texture, "The new texture (tiled over the surface)")->required();
  cmd->add_option("--normals", o->normals,
                  "Normal map EXR (channels X,Y,Z or R,G,B; camera frame x right, y down, z forward, z < 0 facing the "
                  "camera); default: shape-from-shading");
  cmd->add_option("--texture-scale", o->texture_scale, "Texture magnification (2 = textons twice as large)")->capture_default_str();
  cmd->add_option("--luminance-mix", o->luminance_mix, "m in Y = (1-m) Y_texture + m Y_image")->capture_default_str();
  cmd->add_option("--save-uv", o->save_uv, "Write the texture-coordinate field (EXR channels u, v; NaN outside)");
  cmd->add_option("--uv", o->uv, "Apply the texture to a saved field (no mesh, normals or solve)");
  cmd->add_option("--keep-intermediates", o->keep,
                  "Directory for roi.png, mesh_overlay.png, mesh_texture_space.png, normals.exr/.png, uv.exr, summary.json");
  cmd->add_option("--mesh-spacing", o->mesh_spacing, "Largest distance between mesh points (pixels)")->capture_default_str();
  cmd->add_option("--light", o->light, "Shape-from-shading light direction x,y,z (camera frame, towards the light); default: estimated from the "
                  "photo (the direction under which the region's normals face the camera on average)");
  cmd->add_option("--occlusion", o->occlusions,
                  "Self-occlusion boundary x1,y1,x2,y2[,...]:distance (image pixels; distance = the surface length "
                  "hidden behind it): the texture jumps by that much across it (Guo et al. §5.1); repeatable")
      ->allow_extra_args(false);  // one polyline per --occlusion
  cmd->add_option("--quad", o->quad,
                  "x1,y1,...,x4,y4: corners of a rectangle on a planar surface (the texture's top-left, top-right, "
                  "bottom-right, bottom-left): the texture follows the plane's perspective exactly (a homography); the "
                  "ROI is the quad unless --mask/--rect/--scribbles gives it");
  cmd->add_option("--quad-aspect", o->quad_aspect,
                  "The quad's width:height on the surface (e.g. 4:3); default: from the view's vanishing points");
  cmd->add_option("--focal", o->focal,
                  "Camera focal length in pixels for --quad; default: from the quad's vanishing points, else 1.2 x the "
                  "image's larger side");
  cmd->add_option("-o,--output", o->output, "Output image (.png .jpg .tif)")->required();
  cmd->callback([cmd, flags, o] { runRetextureImage(*cmd, *flags, *o); });
  addRetextureVideoCommand(*group);
}

}  // namespace retex::app
