// retex render: rasterize a mesh from a camera file or one of the 60 standard views,
// to a shaded preview PNG or a multi-channel EXR of per-pixel maps (AOVs).
//
// PNG: Lambert shading with a headlight along the camera's viewing direction,
// |dot(n, view)| with the interpolated normal (winding is often inconsistent), each
// part tinted by a fixed palette, alpha 1 where the mesh covers the pixel, 0 elsewhere.
// EXR: channels depth (camera z, +inf where nothing is hit), normal.X/Y/Z (interpolated,
// mesh coordinates), part, face (-1 where nothing is hit), u, v (0 where nothing is hit,
// and everywhere for a mesh without UVs, with a warning), plus alpha (1 hit / 0 miss).
//
// --texture T: the mesh's UVs look up the atlas T (bilinear, lib/geom/textured.h). PNG: the
// textured preview (headlight, or the shading basis with --lights); EXR: adds R, G, B.
// --lights N: the shading basis of N lights (Wang et al. §4.3, lib/geom/shading.h, cast
// shadows unless --no-shadows). PNG: the preview lit by the basis as a uniform sky
// (skyShading), gamma-encoded (colour * sky^(1/2.2), which is the correct result for a
// gamma-2.2 colour); EXR: adds one linear channel per light, shading.000 ... (and ao).
//
// Bad meshes: empty or non-finite coordinates -> exit 2 from the loader; non-manifold,
// degenerate (dropped at load, or zero area: not drawn) faces, and missing parts (no part
// groups, or parts without faces) -> a warning each, and the mesh is rendered as it is.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <iterator>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/interrupt.h"
#include "core/log.h"
#include "core/memory.h"
#include "core/progress.h"
#include "core/summary.h"
#include "geom/camera.h"
#include "geom/raster.h"
#include "geom/shading.h"
#include "geom/textured.h"
#include "geom/views.h"
#include "mesh_flags.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kAllAovs = {"depth", "normal", "part", "face", "uv"};

struct RenderOptions {
  std::string mesh;            // --mesh: input mesh (.obj .ply .off)
  std::string camera;          // --camera: camera JSON file or COLMAP model (exclusive with --view)
  std::string camera_image;    // --camera-image: the image of a COLMAP --camera
  int view = 0;                // --view: standard view index 0..59
  bool view_given = false;     // --view was on the command line
  std::string size;            // --size: "WxH" (empty: the camera's size, or 512x512 for --view)
  bool orthographic = false;   // --orthographic: parallel projection for --view
  std::string output;          // -o: output .png (shaded preview) or .exr (AOV channels)
  std::string aov;             // --aov: comma list of depth,normal,part,face,uv for .exr (empty: all)
  std::string texture;         // --texture: texture atlas image for the mesh's UVs (empty: none)
  int lights = 0;              // --lights: number of shading-basis lights (0: no basis)
  bool lights_given = false;   // --lights was on the command line
  bool no_shadows = false;     // --no-shadows: shading basis without cast shadows
  bool ambient_occlusion = false;  // --ambient-occlusion: multiply the basis by ambient occlusion
  std::string up = "auto";     // --up: the mesh's up, shown up on screen in --view (auto: detected)
  bool up_given = false;       // --up was on the command line
  double crease_angle = io::kDefaultCreaseAngleDeg;  // --crease-angle: corner normals of meshes without normals
  // Throws InvalidInput naming the flag for missing / conflicting / malformed values.
  void check() const;
};

bool isPng(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e == ".png";
}

// "WxH" -> (W, H), each in 1..16384; otherwise InvalidInput naming --size.
std::pair<int, int> parseSize(const std::string& text) { return parseSizeFlag(text, "--size"); }

// The --aov list as a set of names from kAllAovs (empty text: all of them).
std::set<std::string> parseAovs(const std::string& text) {
  if (text.empty()) return {kAllAovs.begin(), kAllAovs.end()};
  std::set<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    RETEX_CHECK_INPUT(std::find(kAllAovs.begin(), kAllAovs.end(), item) != kAllAovs.end(), "--aov",
                      "unknown AOV '{}' (known: depth, normal, part, face, uv)", item);
    out.insert(item);
  }
  RETEX_CHECK_INPUT(!out.empty(), "--aov", "no AOV named");
  return out;
}

void RenderOptions::check() const {
  RETEX_CHECK_INPUT(!mesh.empty(), "--mesh", "a mesh is required");
  RETEX_CHECK_INPUT(!output.empty(), "-o", "an output file is required");
  RETEX_CHECK_INPUT(camera.empty() == view_given, "--camera", "give exactly one of --camera and --view");
  RETEX_CHECK_INPUT(!(up_given && !camera.empty()), "--up",
                    "--up applies only to --view (a camera file fixes the orientation itself)");
  if (view_given)
    RETEX_CHECK_INPUT(view >= 0 && view < geom::kViewCount, "--view", "view must be 0..{}, got {}",
                      geom::kViewCount - 1, view);
  const fs::path out(output);
  RETEX_CHECK_INPUT(isPng(out) || io::isExrPath(out), "-o", "output must be .png (preview) or .exr (AOVs)");
  if (!size.empty()) parseSize(size);
  parseAovs(aov);
  if (lights_given)
    RETEX_CHECK_INPUT(lights >= 1 && lights <= 10000, "--lights", "lights must be in 1..10000, got {}", lights);
}

// Flags given that do not apply to the render asked for (a camera file says "orthographic"
// itself; AOVs are EXR channels; shadows and ambient occlusion belong to the shading basis).
void rejectUnusedFlags(const CLI::App& cmd, const RenderOptions& o) {
  rejectUnless(cmd, "--camera-image", !o.camera.empty(), "--camera");
  rejectUnless(cmd, "--orthographic", o.camera.empty(), "--view (a camera file says \"orthographic\": true itself)");
  rejectUnless(cmd, "--aov", io::isExrPath(o.output), "an .exr output");
  rejectUnless(cmd, "--no-shadows", o.lights_given, "--lights N");
  rejectUnless(cmd, "--ambient-occlusion", o.lights_given, "--lights N");
}

// Warnings for meshes that render with a defined but possibly unexpected result.
void warnAboutMesh(const io::Mesh& mesh, const std::string& path) {
  if (!io::isManifold(mesh))
    log().warn("mesh is not manifold ({}); rendering it as is ({})", io::manifoldReport(mesh), path);
  if (mesh.stats.degenerate_faces_dropped > 0)
    log().warn("{} degenerate faces (repeated vertices) were dropped at load ({})",
               mesh.stats.degenerate_faces_dropped, path);
  size_t zero_area = 0;
  for (auto f : mesh.tri.faces()) {
    auto h = mesh.tri.halfedge_handle(f);
    const auto a = mesh.tri.point(mesh.tri.to_vertex_handle(h));
    h = mesh.tri.next_halfedge_handle(h);
    const auto b = mesh.tri.point(mesh.tri.to_vertex_handle(h));
    h = mesh.tri.next_halfedge_handle(h);
    const auto c = mesh.tri.point(mesh.tri.to_vertex_handle(h));
    zero_area += ((b - a) % (c - a)).sqrnorm() == 0.0f;
  }
  if (zero_area > 0) log().warn("{} faces have zero area and are not drawn ({})", zero_area, path);
  if (mesh.partCount() == 1 && mesh.part_names[0] == "default")
    log().warn("mesh has no part groups: every face is part 0 \"default\" ({})", path);
  std::vector<std::string> empty;
  const auto counts = mesh.partFaceCounts();
  for (size_t i = 0; i < counts.size(); ++i)
    if (counts[i] == 0) empty.push_back(mesh.part_names[i]);
  if (!empty.empty())
    log().warn("{} parts have no faces and do not appear ({}): {}", empty.size(), path, fmt::join(empty, ", "));
}

// The camera scaled to a new image size (K rows scaled by the size ratios).
geom::Camera resized(geom::Camera cam, int width, int height) {
  const double sx = double(width) / cam.width, sy = double(height) / cam.height;
  for (int c = 0; c < 3; ++c) {
    cam.K(0, c) *= sx;
    cam.K(1, c) *= sy;
  }
  cam.width = width;
  cam.height = height;
  return cam;
}

// Host bytes per pixel of downloaded raster maps (depth, normal, part, face, uv) and their
// device twins.
constexpr std::uint64_t kMapBytesPerPixel = 2 * (4 + 12 + 4 + 4 + 8);

// Side of the tiles a PNG preview is drawn in (RETEX_RENDER_TILE for tests, else 1024:
// a tile's maps, host and device, are then ~100 MB).
int tileSide() {
  if (const char* env = std::getenv("RETEX_RENDER_TILE"); env && *env) return std::max(1, std::atoi(env));
  return 1024;
}

// The part [x0, x0+w) x [y0, y0+h) of `cam`'s image as a camera of its own (the principal
// point shifted): its pixels are exactly those of the full image.
geom::Camera tileCamera(geom::Camera cam, int x0, int y0, int w, int h) {
  cam.K(0, 2) -= x0;
  cam.K(1, 2) -= y0;
  cam.width = w;
  cam.height = h;
  return cam;
}

// A fixed palette of distinguishable tints (RGB in [0,1]) for part ids.
cv::Vec3f partColor(int part) {
  static const cv::Vec3f kPalette[] = {{0.90f, 0.60f, 0.35f}, {0.45f, 0.65f, 0.90f}, {0.55f, 0.85f, 0.45f},
                                       {0.90f, 0.45f, 0.55f}, {0.75f, 0.60f, 0.90f}, {0.95f, 0.85f, 0.40f},
                                       {0.40f, 0.85f, 0.80f}, {0.80f, 0.80f, 0.80f}};
  const int n = int(std::size(kPalette));
  return kPalette[((part % n) + n) % n];
}

// Part-tinted preview: headlight |dot(n, view)|, or `sky` (gamma-encoded basis shading) when given.
cv::Mat shadedPreview(const geom::RasterMaps& maps, const geom::Camera& cam, const cv::Mat& sky = cv::Mat()) {
  const cv::Vec3f view(cv::Vec3d(cam.forward()));
  cv::Mat rgba(maps.depth.size(), CV_32FC4, cv::Scalar(0, 0, 0, 0));
  for (int y = 0; y < rgba.rows; ++y)
    for (int x = 0; x < rgba.cols; ++x) {
      const int part = maps.part.at<int>(y, x);
      if (maps.face.at<int>(y, x) < 0) continue;
      const cv::Vec3f n = maps.normal.at<cv::Vec3f>(y, x);
      const float shade =
          sky.empty() ? 0.15f + 0.85f * std::min(1.0f, std::abs(n.dot(view))) : sky.at<float>(y, x);
      const cv::Vec3f c = partColor(part) * shade;
      rgba.at<cv::Vec4f>(y, x) = {c[0], c[1], c[2], 1.0f};
    }
  return rgba;
}

// The AOV channels (plus alpha) as one CV_32FC(n) image and its channel names.
// `extra` planes (CV_32FC1, named by extra_names) go after the AOVs, before alpha.
std::pair<cv::Mat, std::vector<std::string>> aovImage(const geom::RasterMaps& maps, const std::set<std::string>& aovs,
                                                      const std::vector<cv::Mat>& extra = {},
                                                      const std::vector<std::string>& extra_names = {}) {
  std::vector<cv::Mat> planes;
  std::vector<std::string> names;
  auto add = [&](const std::string& name, const cv::Mat& plane) {
    names.push_back(name);
    planes.push_back(plane);
  };
  cv::Mat alpha;
  cv::Mat(maps.face >= 0).convertTo(alpha, CV_32F, 1.0 / 255.0);
  if (aovs.count("depth")) add("depth", maps.depth);
  if (aovs.count("normal")) {
    std::vector<cv::Mat> n;
    cv::split(maps.normal, n);
    add("normal.X", n[0]);
    add("normal.Y", n[1]);
    add("normal.Z", n[2]);
  }
  cv::Mat tmp;
  if (aovs.count("part")) {
    maps.part.convertTo(tmp, CV_32F);
    add("part", tmp.clone());
  }
  if (aovs.count("face")) {
    maps.face.convertTo(tmp, CV_32F);
    add("face", tmp.clone());
  }
  if (aovs.count("uv")) {
    if (maps.uv.empty()) {
      add("u", cv::Mat::zeros(maps.depth.size(), CV_32F));
      add("v", cv::Mat::zeros(maps.depth.size(), CV_32F));
    } else {
      std::vector<cv::Mat> uv;
      cv::split(maps.uv, uv);
      add("u", uv[0]);
      add("v", uv[1]);
    }
  }
  for (int i = 0; i < int(extra.size()); ++i) add(extra_names[size_t(i)], extra[size_t(i)]);
  add("alpha", alpha);
  cv::Mat merged;
  cv::merge(planes, merged);
  return {merged, names};
}

void runRender(const CLI::App& cmd, const CommonFlags& flags, const RenderOptions& options) {
  applyCommonFlags(flags);
  options.check();
  rejectUnusedFlags(cmd, options);
  const fs::path out(options.output);
  const std::set<std::string> aovs = parseAovs(options.aov);
  Summary summary("render");
  Stopwatch total;

  // Inputs first (bad input before any device work or output); none may be overwritten.
  {
    std::vector<NamedPath> inputs{{options.mesh, "--mesh"}, {options.texture, "--texture"}};
    for (const NamedPath& p : cameraInputs(options.camera)) inputs.push_back(p);
    checkOutputSparesInputs(out, "-o", inputs);
  }
  Stopwatch sw;
  io::Mesh mesh = io::readMesh(options.mesh);
  applyCreaseAngle(mesh, options.crease_angle);
  summary.addTiming("load_mesh", sw.ms());
  cv::Mat texture;
  if (!options.texture.empty()) {
    RETEX_CHECK_INPUT(mesh.has_uvs, options.mesh, "mesh has no UVs, so --texture cannot be applied");
    texture = geom::textureRgba(io::readImage(options.texture));
  }
  warnAboutMesh(mesh, options.mesh);
  const bool png = isPng(out);
  if (!png && aovs.count("uv") && !mesh.has_uvs)
    log().warn("mesh has no UVs: channels u and v are written as 0 ({})", options.mesh);

  geom::Camera cam;
  ResolvedUp up;  // --view only
  if (!options.camera.empty()) {
    cam = loadCamera(options.camera, options.camera_image);
    if (!options.size.empty()) {
      const auto [w, h] = parseSize(options.size);
      cam = resized(cam, w, h);
    }
  } else {
    geom::ViewOptions vo;
    if (!options.size.empty()) std::tie(vo.width, vo.height) = parseSize(options.size);
    vo.orthographic = options.orthographic;
    up = resolveUp(options.up, mesh, options.mesh);
    vo.up = up.up;
    cam = geom::viewCamera(mesh, options.view, vo);
  }
  cam.check("camera");

  // Memory before any is spent. A PNG without --lights is drawn in tiles of at most
  // tileSide()^2 pixels into an 8-bit image, so its memory is the output's 4 bytes per
  // pixel plus one tile's maps; EXR channels and shading bases hold whole images.
  const std::uint64_t npix = std::uint64_t(cam.width) * std::uint64_t(cam.height);
  double coverage = 0;
  const bool tiled = png && options.lights == 0;
  const int tile = tileSide();
  {
    std::uint64_t bytes = 0;
    std::string what;
    if (tiled) {
      const std::uint64_t tpix = std::min<std::uint64_t>(npix, std::uint64_t(tile) * std::uint64_t(tile));
      bytes = npix * 4 * 2 + tpix * (kMapBytesPerPixel + 2 * 16);
      what = fmt::format("the {}x{} preview", cam.width, cam.height);
    } else {
      const std::uint64_t exr_channels = 9 + (texture.empty() ? 0 : 3) + std::uint64_t(options.lights) +
                                         (options.ambient_occlusion ? 1 : 0);
      bytes = npix * (kMapBytesPerPixel + 2 * 16 + std::uint64_t(options.lights) * 4 * 2 +
                      (png ? 0 : exr_channels * 4 * 3));
      what = fmt::format("rendering {}x{}{}", cam.width, cam.height,
                         options.lights > 0 ? fmt::format(" with {} lights", options.lights) : std::string());
    }
    checkHostMemory(bytes, what, options.camera.empty() || !options.size.empty() ? "--size" : "--camera");
  }

  auto ctx = openContext(flags);
  sw = Stopwatch();
  const geom::DeviceMesh dmesh = geom::DeviceMesh::upload(*ctx, mesh);
  std::vector<std::string> channels;
  geom::ShadingBasis basis;
  if (tiled) {
    cv::Mat image(cam.height, cam.width, CV_8UC4);
    std::uint64_t covered = 0;
    double textured_ms = 0;
    for (int y0 = 0; y0 < cam.height; y0 += tile)
      for (int x0 = 0; x0 < cam.width; x0 += tile) {
        const geom::Camera tc = tileCamera(cam, x0, y0, std::min(tile, cam.width - x0), std::min(tile, cam.height - y0));
        const geom::RasterMaps maps = geom::rasterize(dmesh, tc).download();
        covered += std::uint64_t(maps.coveredPixels());
        cv::Mat rgba;
        if (texture.empty()) {
          rgba = shadedPreview(maps, tc);
        } else {
          Stopwatch ts;
          rgba = geom::renderTextured(*ctx, dmesh, tc, texture, geom::TexturedOptions());
          textured_ms += ts.ms();
        }
        rgba.convertTo(image(cv::Rect(x0, y0, tc.width, tc.height)), CV_8U, 255.0);  // as writeImage would
        checkInterrupt();
      }
    summary.addTiming("rasterize", sw.ms() - textured_ms);
    if (!texture.empty()) summary.addTiming("textured", textured_ms);
    coverage = double(covered) / double(npix);
    sw = Stopwatch();
    io::writeImage(out, image);
  } else {
    const geom::RasterMaps maps = geom::rasterize(dmesh, cam).download();
    summary.addTiming("rasterize", sw.ms());
    coverage = double(maps.coveredPixels()) / double(npix);

    cv::Mat sky;  // gamma-encoded uniform-sky shading of the basis (PNG)
    if (options.lights > 0) {
      sw = Stopwatch();
      geom::ShadingOptions so;
      so.lights = options.lights;
      so.shadows = !options.no_shadows;
      so.ambient_occlusion = options.ambient_occlusion;
      // Progress on stderr (a terminal only, not with --quiet): lights (and AO directions) rendered.
      ProgressFeed progress("render");
      so.on_progress = std::ref(progress);
      basis = geom::renderShadingBasis(*ctx, dmesh, cam, so);
      progress.finish();
      sky = geom::toGamma(geom::skyShading(basis));
      summary.addTiming("shading_basis", sw.ms());
    }
    cv::Mat textured;
    if (!texture.empty()) {
      sw = Stopwatch();
      geom::TexturedOptions to;
      if (png && !sky.empty()) {
        to.shading = geom::TexturedShading::image;
        to.shading_image = sky;
      }
      textured = geom::renderTextured(*ctx, dmesh, cam, texture, to);
      summary.addTiming("textured", sw.ms());
    }

    sw = Stopwatch();
    if (png) {
      io::writeImage(out, textured.empty() ? shadedPreview(maps, cam, sky) : textured);
    } else {
      std::vector<cv::Mat> extra;
      std::vector<std::string> extra_names;
      if (!textured.empty()) {
        std::vector<cv::Mat> rgba;
        cv::split(textured, rgba);
        for (int c = 0; c < 3; ++c) {
          extra.push_back(rgba[size_t(c)]);
          extra_names.push_back(std::string(1, "RGB"[c]));
        }
      }
      for (size_t i = 0; i < basis.images.size(); ++i) {
        extra.push_back(basis.images[i]);
        extra_names.push_back(fmt::format("shading.{:03d}", i));
      }
      if (!basis.ambient_occlusion.empty()) {
        extra.push_back(basis.ambient_occlusion);
        extra_names.push_back("ao");
      }
      auto [pixels, names] = aovImage(maps, aovs, extra, extra_names);
      io::writeExr(out, pixels, names);
      channels = names;
    }
  }
  summary.addTiming("write", sw.ms());
  summary.addTiming("total", total.ms());
  // A render that misses the mesh is written (it is what the camera sees) but warned about.
  if (coverage == 0)
    log().warn("the mesh covers no pixel of the image: the camera looks away from it or the mesh is behind the "
               "camera ({})",
               options.camera.empty() ? "--view" : "--camera");

  auto& j = summary.json();
  j["mesh"] = {{"file", options.mesh},
               {"faces", mesh.faceCount()},
               {"vertices", mesh.vertexCount()},
               {"parts", mesh.part_names},
               {"has_uvs", mesh.has_uvs},
               {"manifold", io::isManifold(mesh)},
               {"normals", mesh.has_normals ? "file" : "crease"},
               {"crease_angle", mesh.crease_angle_deg}};
  if (options.view_given) j.update(up.json());
  j["camera"] = geom::cameraToJson(cam);
  if (options.view_given) j["view"] = options.view;
  j["width"] = cam.width;
  j["height"] = cam.height;
  j["coverage"] = coverage;
  j["device"] = deviceJson(ctx->info());
  j["output"] = out.string();
  if (!png) j["channels"] = channels;
  if (!options.texture.empty()) j["texture"] = options.texture;
  if (options.lights > 0) {
    j["lights"] = options.lights;
    std::vector<int> black;
    for (size_t i = 0; i < basis.black.size(); ++i)
      if (basis.black[i]) black.push_back(int(i));
    j["black_lights"] = black;
    j["shadows"] = !options.no_shadows;
    j["ambient_occlusion"] = options.ambient_occlusion;
  }
  up.report();
  log().info("rendered {} ({}x{}, coverage {:.1f}%)", out.string(), cam.width, cam.height, 100 * coverage);
  if (flags.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex render: wrote {} ({}x{}, coverage {:.1f}%)\n", out.string(), cam.width, cam.height,
               100 * coverage);
}

}  // namespace

void addRenderCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto options = std::make_shared<RenderOptions>();
  CLI::App* cmd =
      app.add_subcommand("render", "Render a mesh to a shaded preview PNG or an EXR of depth/normal/part/face/uv maps")
          ->footer(
              "Example:\n  retex render --mesh chair.obj --view 7 -o chair_v7.png\n"
              "  retex render --mesh chair.obj --camera camera.json -o maps.exr --aov depth,normal,part\n"
              "  retex render --mesh chair.obj --view 0 --size 1024x768 --orthographic -o ortho.exr\n"
              "  retex render --mesh chair_uv.obj --view 7 --texture atlas.png --lights 100 -o textured.png\n"
              "  retex render --mesh chair.obj --view 7 --lights 100 -o basis.exr --aov depth,normal");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--mesh", options->mesh, "Input mesh (.obj .ply .off)")->required();
  cmd->add_option("--camera", options->camera,
                  "Camera JSON file (K, R, t, width, height), or a COLMAP text model (sparse/ folder or images.txt)");
  addCameraImageOption(cmd, options->camera_image);
  CLI::Option* view = cmd->add_option("--view", options->view, "Standard view 0..59 (truncated icosahedron around the mesh)");
  cmd->add_option("--size", options->size, "Image size WxH (default: the camera's, or 512x512 for --view)");
  cmd->add_flag("--orthographic", options->orthographic, "With --view: parallel projection");
  cmd->add_option("-o,--output", options->output, "Output .png (shaded preview) or .exr (AOV channels)")
      ->required();
  cmd->add_option("--aov", options->aov, "EXR channels: comma list of depth,normal,part,face,uv (default all)");
  cmd->add_option("--texture", options->texture, "Texture atlas (PNG...) for the mesh's UVs: textured preview / R,G,B channels");
  CLI::Option* lights = cmd->add_option("--lights", options->lights,
                  "Shading basis of N lights (Wang et al.): PNG lit by all of them, EXR channels shading.000...");
  cmd->add_flag("--no-shadows", options->no_shadows, "With --lights: no cast shadows");
  cmd->add_flag("--ambient-occlusion", options->ambient_occlusion, "With --lights: multiply by ambient occlusion (EXR adds ao)");
  addUpFlag(cmd, options->up, "With --view: shown up on screen");
  addCreaseFlag(cmd, options->crease_angle);
  cmd->callback([cmd, flags, options, view, lights] {
    options->view_given = view->count() > 0;
    options->lights_given = lights->count() > 0;
    options->up_given = cmd->get_option("--up")->count() > 0;
    runRender(*cmd, *flags, *options);
  });
}

}  // namespace retex::app
