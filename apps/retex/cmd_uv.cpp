// retex uv: per-part UV charts with texel scale and up-direction alignment
// (lib/geom/uv_charts.h), written as per-corner UVs into an OBJ / PLY / GLB, with an
// optional preview PNG of the layout. Runs on the host (no OpenCL device is opened).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli_common.h"
#include "mesh_flags.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/memory.h"
#include "core/summary.h"
#include "core/parse.h"
#include "geom/uv_charts.h"
#include "io/export.h"
#include "io/image.h"
#include "io/mesh_io.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

struct UvCommandOptions {
  std::string mesh;             // --mesh: input mesh (.obj .ply .off)
  std::string output;           // -o: output mesh with UVs (.obj .ply .glb)
  double texels_per_unit = 0;   // --texels-per-unit: texels per unit surface length (0: automatic)
  int atlas_size = 1024;        // --atlas-size: target atlas side when --texels-per-unit is 0
  std::string up = "auto";      // --up: 3D direction mapped to +v (auto: detected from the mesh)
  std::string forward;          // --forward: used on faces nearly perpendicular to up (empty: automatic)
  double angle_limit = 66;      // --angle-limit: chart growth angle limit in degrees
  int margin = 2;               // --margin: texels between charts
  std::string preview;          // --preview: optional PNG of the UV layout
  int preview_size = 1024;      // --preview-size: longest side of the preview in pixels
};

std::string lowerExt(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

// "x,y,z" -> a finite non-zero vector, else InvalidInput naming `flag`.
cv::Vec3d parseVec3(const std::string& text, const std::string& flag) {
  const std::optional<std::vector<double>> list = parseNumberList(text);
  RETEX_CHECK_INPUT(list.has_value(), flag, "expected three finite numbers x,y,z, got '{}'", text);
  const std::vector<double>& v = *list;
  for (double x : v) RETEX_CHECK_INPUT(std::isfinite(x), flag, "expected three finite numbers x,y,z, got '{}'", text);
  RETEX_CHECK_INPUT(v.size() == 3, flag, "expected three numbers x,y,z, got '{}'", text);
  const cv::Vec3d r(v[0], v[1], v[2]);
  RETEX_CHECK_INPUT(cv::norm(r) > 1e-12, flag, "direction must not be zero, got '{}'", text);
  return r;
}

// The flag behind an options field (for errors from UvChartOptions::check / computeUvCharts).
std::string flagOf(const std::string& field) {
  if (field == "texels_per_unit") return "--texels-per-unit";
  if (field == "auto_atlas_size") return "--atlas-size";
  if (field == "up") return "--up";
  if (field == "forward") return "--forward";
  if (field == "angle_limit_deg") return "--angle-limit";
  if (field == "margin") return "--margin";
  return field;
}

geom::UvChartOptions chartOptions(const UvCommandOptions& c, std::uint64_t seed) {
  RETEX_CHECK_INPUT(!c.mesh.empty(), "--mesh", "a mesh is required");
  RETEX_CHECK_INPUT(!c.output.empty(), "-o", "an output file is required");
  const std::string ext = lowerExt(c.output);
  RETEX_CHECK_INPUT(ext == ".obj" || ext == ".ply" || ext == ".glb", "-o", "output must be .obj, .ply or .glb, got '{}'",
                    c.output);
  if (!c.preview.empty())
    RETEX_CHECK_INPUT(lowerExt(c.preview) == ".png", "--preview", "preview must be a .png, got '{}'", c.preview);
  RETEX_CHECK_INPUT(c.preview_size >= 16 && c.preview_size <= 8192, "--preview-size", "must be 16..8192, got {}",
                    c.preview_size);
  RETEX_CHECK_INPUT(std::isfinite(c.texels_per_unit) && c.texels_per_unit >= 0, "--texels-per-unit",
                    "texels per unit must be > 0 (or 0 for automatic), got {}", c.texels_per_unit);
  geom::UvChartOptions o;
  o.texels_per_unit = c.texels_per_unit;
  o.auto_atlas_size = c.atlas_size;
  if (c.up != "auto") o.up = parseUpDirection(c.up);  // else resolved once the mesh is read
  if (!c.forward.empty()) o.forward = parseVec3(c.forward, "--forward");
  o.angle_limit_deg = c.angle_limit;
  o.margin = c.margin;
  o.seed = seed;
  try {
    o.check();
  } catch (const InvalidArgument& e) {
    throw InvalidInput(e.message(), flagOf(e.subject()));
  }
  return o;
}

nlohmann::json chartJson(const geom::UvChart& c, const io::Mesh& mesh) {
  return {{"part", c.part},
          {"part_name", mesh.part_names[size_t(c.part)]},
          {"faces", c.faces},
          {"area_3d", c.area_3d},
          {"area_uv_texels", c.area_uv},
          {"angle_distortion", c.angle_distortion},
          {"angle_distortion_max", c.angle_distortion_max},
          {"area_distortion", c.area_distortion},
          {"area_distortion_max", c.area_distortion_max},
          {"stretch_max", c.stretch_max},
          {"flipped", c.flipped},
          {"rotation_deg", c.rotation_deg},
          {"up_error_deg", c.up_error_deg},
          {"inlier_area_fraction", c.inlier_area_fraction},
          {"splits", c.splits},
          {"rect", {c.x, c.y, c.width, c.height}}};
}

void runUv(const CLI::App& cmd, const CommonFlags& flags, const UvCommandOptions& options) {
  applyCommonFlags(flags);
  // Flags given that do not apply: the atlas size is the target only of the automatic texel
  // scale; the preview size only sizes a preview.
  rejectUnless(cmd, "--atlas-size", options.texels_per_unit == 0, "--texels-per-unit 0 (the automatic texel scale)");
  rejectUnless(cmd, "--preview-size", !options.preview.empty(), "--preview");
  geom::UvChartOptions co = chartOptions(options, flags.seed);
  checkOutputSparesInputs(options.output, "-o", {{options.mesh, "--mesh"}});
  checkOutputSparesInputs(options.preview, "--preview", {{options.mesh, "--mesh"}});
  Summary summary("uv");
  Stopwatch total, sw;
  io::Mesh mesh = io::readMesh(options.mesh);
  const ResolvedUp up = resolveUp(options.up, mesh, options.mesh);
  co.up = up.up;
  // The preview (RGBA float, then 8-bit) is the largest image uv makes; the charts scale
  // with the mesh, which is already in memory.
  if (!options.preview.empty())
    checkHostMemory(std::uint64_t(options.preview_size) * std::uint64_t(options.preview_size) * 20,
                    fmt::format("the {}^2 UV layout preview", options.preview_size), "--preview-size");
  summary.addTiming("load_mesh", sw.ms());
  if (!io::isManifold(mesh))
    log().warn("mesh is not manifold ({}); non-manifold edges become chart boundaries ({})", io::manifoldReport(mesh),
               options.mesh);
  if (mesh.has_uvs) log().info("replacing the mesh's UVs ({})", options.mesh);

  geom::UvAtlas atlas;
  try {
    atlas = geom::computeUvCharts(mesh, co);
  } catch (const InvalidArgument& e) {
    throw InvalidInput(e.message(), flagOf(e.subject()));
  } catch (const InvalidInput& e) {
    throw InvalidInput(e.message(), e.subject() == "mesh" ? options.mesh : e.subject());
  }
  for (const auto& [stage, ms] : atlas.timings_ms) summary.addTiming(stage, ms);
  if (atlas.degenerate_faces > 0)
    log().warn("{} degenerate (zero-area) faces get a single-point UV ({})", atlas.degenerate_faces, options.mesh);
  for (int p : atlas.empty_parts)
    log().warn("part '{}' has no faces: no charts ({})", mesh.part_names[size_t(p)], options.mesh);

  sw.reset();
  const fs::path out(options.output);
  if (lowerExt(out) == ".glb") {
    io::ExportOptions eo;
    eo.up = up.up;  // glTF is written +Y up
    io::exportGlb(out, mesh, io::defaultMaterials(mesh), eo);
  } else {
    io::writeMesh(out, mesh);
  }
  if (!options.preview.empty()) io::writeImage(options.preview, geom::uvLayoutImage(mesh, atlas, options.preview_size));
  summary.addTiming("write", sw.ms());
  summary.addTiming("total", total.ms());
  up.report();

  auto& j = summary.json();
  j["mesh"] = {{"file", options.mesh},
               {"faces", mesh.faceCount()},
               {"vertices", mesh.vertexCount()},
               {"parts", mesh.part_names},
               {"manifold", io::isManifold(mesh)}};
  j["options"] = {{"texels_per_unit", options.texels_per_unit},
                  {"atlas_size", options.atlas_size},
                  {"up", {co.up[0], co.up[1], co.up[2]}},
                  {"up_source", up.source},
                  {"forward", {co.forwardDirection()[0], co.forwardDirection()[1], co.forwardDirection()[2]}},
                  {"angle_limit_deg", co.angle_limit_deg},
                  {"margin", co.margin},
                  {"seed", flags.seed}};
  j["atlas"] = {{"width", atlas.width},
                {"height", atlas.height},
                {"texels_per_unit", atlas.texels_per_unit},
                {"fill", atlas.fill},
                {"charts", atlas.charts.size()},
                {"mean_angle_distortion", atlas.meanAngleDistortion()},
                {"mean_area_distortion", atlas.meanAreaDistortion()},
                {"flipped_faces", atlas.flippedFaces()},
                {"degenerate_faces", atlas.degenerate_faces},
                {"empty_parts", atlas.empty_parts}};
  nlohmann::json charts = nlohmann::json::array();
  for (const auto& c : atlas.charts) charts.push_back(chartJson(c, mesh));
  j["charts"] = charts;
  j["output"] = out.string();
  if (!options.preview.empty()) j["preview"] = options.preview;
  log().info("uv: {} charts, atlas {}x{} texels at {:.4g} texels/unit", atlas.charts.size(), atlas.width, atlas.height,
             atlas.texels_per_unit);
  if (flags.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex uv: wrote {} ({} charts, atlas {}x{} texels at {:.4g} texels/unit, mean angle distortion {:.4f}, "
               "mean area distortion {:.4f})\n",
               out.string(), atlas.charts.size(), atlas.width, atlas.height, atlas.texels_per_unit,
               atlas.meanAngleDistortion(), atlas.meanAreaDistortion());
}

}  // namespace

void addUvCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto options = std::make_shared<UvCommandOptions>();
  CLI::App* cmd =
      app.add_subcommand("uv", "Per-part UV charts with texel scale and up-direction alignment, packed into one atlas")
          ->footer(
              "The atlas is W x H texels (printed, and in --json); a texture of that size has\n"
              "--texels-per-unit pixels per unit of surface length. Runs on the host (--device is unused).\n"
              "Example:\n  retex uv --mesh chair.obj --texels-per-unit 512 --up +y -o chair_uv.obj --preview layout.png\n"
              "  retex uv --mesh cup.ply --atlas-size 2048 --angle-limit 45 --margin 4 -o cup_uv.glb --json");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--mesh", options->mesh, "Input mesh (.obj .ply .off)")->required();
  cmd->add_option("-o,--output", options->output, "Output mesh with UVs (.obj .ply .glb)")->required();
  cmd->add_option("--texels-per-unit", options->texels_per_unit,
                  "Texels per unit of surface length (default 0: chosen so the atlas is about --atlas-size wide)");
  cmd->add_option("--atlas-size", options->atlas_size, "Target atlas side in texels when --texels-per-unit is 0 (16..16384)")
      ->capture_default_str();
  addUpFlag(cmd, options->up, "Mapped to +v (texture up) on every chart; the .glb is written with it as glTF +Y");
  cmd->add_option("--forward", options->forward,
                  "Direction x,y,z used where a face is nearly perpendicular to up (default +z, or -y when up is z)");
  cmd->add_option("--angle-limit", options->angle_limit, "Chart angle limit in degrees (1..89)")->capture_default_str();
  cmd->add_option("--margin", options->margin, "Empty texels between charts and to the border (0..64)")
      ->capture_default_str();
  cmd->add_option("--preview", options->preview, "Write a PNG of the UV layout");
  cmd->add_option("--preview-size", options->preview_size, "Longest side of the preview in pixels")
      ->capture_default_str();
  cmd->callback([cmd, flags, options] { runUv(*cmd, *flags, *options); });
}

}  // namespace retex::app
