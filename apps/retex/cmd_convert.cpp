// retex convert IN OUT: image -> image (.png .jpg .tif .exr), mesh -> mesh
// (.obj .ply .off), mesh -> textured export (.glb, or .obj + .mtl with --textured).
// Formats come from the extensions. Every output is written atomically by lib/io,
// so a failed conversion leaves no OUT behind.
#include <algorithm>
#include <cctype>
#include <cmath>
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
#include "io/export.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "imgproc/color.h"
#include "io/mtl.h"

namespace retex::app {

namespace {

struct ConvertOptions {
  std::string input, output;
  bool textured = false;     // --textured: .obj output goes through exportObj (OBJ + MTL)
  bool sixteen_bit = false;  // --16bit: PNG / TIFF output with 16 bits per channel
  std::string up = "auto";   // --up: the mesh's up, written as glTF +Y in a .glb (auto: detected)
  bool up_given = false;
  bool raw = false;          // --raw: image values as they are (no sRGB <-> linear conversion)
  bool tonemap = false;      // --tonemap: HDR -> 8/16-bit through Reinhard x / (1 + x) instead of clipping
};


// sRGB <-> linear light on the colour channels (alpha, the 2nd of gray+alpha or the 4th, is linear already).
cv::Mat convertTransfer(const cv::Mat& image, bool to_linear) {
  cv::Mat out = image.clone();
  const int n = out.channels(), colour = n == 4 ? 3 : n == 2 ? 1 : n;
  for (int y = 0; y < out.rows; ++y) {
    float* row = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x)
      for (int c = 0; c < colour; ++c) {
        float& v = row[x * n + c];
        if (!std::isfinite(v)) continue;
        v = to_linear ? srgbDecode(v) : srgbEncode(v);
      }
  }
  return out;
}

std::string lowerExtension(const fs::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

bool isExr(const fs::path& p) { return lowerExtension(p) == ".exr"; }

std::string extensionOf(const fs::path& p) {
  std::string ext = lowerExtension(p);
  return ext.empty() ? "(no extension)" : ext;
}

void runConvert(const CLI::App& cmd, const CommonFlags& flags, const ConvertOptions& options) {
  applyCommonFlags(flags);
  const fs::path in = options.input, out = options.output;
  const bool in_image = io::isImageExtension(in), in_mesh = io::isMeshExtension(in);
  const std::string out_ext = lowerExtension(out);
  if (!in_image && !in_mesh) {
    throw InvalidInput(fmt::format("unsupported input file type '{}' (images: .png .jpg .tif .exr; "
                                   "meshes: .obj .ply .off)",
                                   in.extension().string()),
                       in.string());
  }
  std::error_code ec;
  RETEX_CHECK_INPUT(!fs::is_directory(out, ec), out.string(),
                    "the output is a folder; give a file name, e.g. '{}'", (out / in.filename()).string());
  const bool image_out = in_image && io::isImageExtension(out);
  const bool mesh_out = in_mesh && io::isMeshExtension(out) && !(options.textured && out_ext == ".obj");
  const bool export_out = in_mesh && (out_ext == ".glb" || (options.textured && out_ext == ".obj"));
  if (!image_out && !mesh_out && !export_out) {
    throw InvalidInput(fmt::format("cannot convert {} to {}", extensionOf(in), extensionOf(out)), out.string());
  }
  checkOutputSparesInputs(out, out.string(), {{in, "file"}});
  // Flags given that do not apply to this pair of formats.
  rejectUnless(cmd, "--16bit", image_out && (out_ext == ".png" || out_ext == ".tif" || out_ext == ".tiff"),
               "a .png or .tif image output");
  rejectUnless(cmd, "--textured", in_mesh && out_ext == ".obj", "a mesh converted to .obj");
  rejectUnless(cmd, "--up", out_ext == ".glb", "a .glb output (glTF is +Y up; other formats keep the input's frame)");

  nlohmann::json summary = {{"input", in.string()}, {"output", out.string()}};
  std::vector<std::string> written{out.string()};
  RETEX_CHECK_INPUT(!(options.raw && !image_out), "--raw", "--raw applies only to image conversions");
  RETEX_CHECK_INPUT(!(options.tonemap && !(image_out && isExr(in) && !isExr(out))), "--tonemap",
                    "--tonemap applies only to EXR -> PNG / JPEG / TIFF");
  RETEX_CHECK_INPUT(!(options.raw && options.tonemap), "--tonemap", "--tonemap applies only without --raw");
  if (image_out) {
    cv::Mat image = io::readImage(in);
    // PNG / JPEG / TIFF hold sRGB-encoded values, EXR linear light (as Blender, ImageMagick
    // and OpenEXR's tools read them): convert between the two unless --raw.
    std::string transfer = "none";
    if (!options.raw && isExr(in) != isExr(out)) {
      if (isExr(out)) {
        image = convertTransfer(image, true);
        transfer = "srgb_to_linear";
      } else {
        const int n = image.channels(), colour = n == 4 ? 3 : n == 2 ? 1 : n;
        size_t above = 0, total = 0;
        double peak = 0;
        for (int y = 0; y < image.rows; ++y) {
          float* row = image.ptr<float>(y);
          for (int x = 0; x < image.cols; ++x)
            for (int c = 0; c < colour; ++c) {
              float& v = row[x * n + c];
              ++total;
              if (std::isfinite(v) && v > 1) {
                ++above;
                peak = std::max(peak, double(v));
              }
              if (options.tonemap && std::isfinite(v) && v > 0) v = v / (1 + v);
            }
        }
        if (above > 0 && !options.tonemap)
          log().warn("{:.2f}% of the values are above 1 (peak {:.3g}): clipped in {} (--tonemap compresses them)",
                     100.0 * double(above) / double(total), peak, out.string());
        image = convertTransfer(image, false);
        transfer = options.tonemap ? "reinhard_then_linear_to_srgb" : "linear_to_srgb";
        summary["clipped_share"] = options.tonemap ? 0.0 : double(above) / double(std::max<size_t>(total, 1));
      }
    }
    summary["transfer"] = transfer;
    io::ImageWriteOptions wo;
    wo.sixteen_bit = options.sixteen_bit;
    io::writeImage(out, image, wo);
    summary["kind"] = "image";
    summary["width"] = image.cols;
    summary["height"] = image.rows;
    summary["channels"] = image.channels();
  } else {
    const io::Mesh mesh = io::readMesh(in);
    // What the output cannot hold is said, not silently dropped.
    std::vector<std::string> notes;
    if (out_ext == ".off") {
      if (mesh.partCount() > 1) notes.push_back(fmt::format("OFF holds no parts: the {} parts become one", mesh.partCount()));
      if (mesh.has_uvs) notes.push_back("OFF holds no UVs: they are dropped");
      if (mesh.has_normals) notes.push_back("OFF holds no normals: they are dropped");
    }
    if (out_ext == ".ply" && mesh.has_normals) {
      bool per_corner = false;
      for (auto h : mesh.tri.halfedges())
        if (!mesh.tri.is_boundary(h) && (mesh.tri.normal(h) - mesh.tri.normal(mesh.tri.to_vertex_handle(h))).norm() > 1e-6f)
          per_corner = true;
      if (per_corner) notes.push_back("PLY holds one normal per vertex: the file's corner normals are averaged");
    }
    if (mesh_out && lowerExtension(in) == ".obj" && !io::objMaterialLibraries(readFile(in)).empty())
      notes.push_back(fmt::format("the materials (mtllib) are not carried into {}: convert to .glb, or .obj with "
                                  "--textured", out_ext));
    if (mesh_out) {
      io::writeMesh(out, mesh);
      summary["kind"] = "mesh";
    } else {
      // A textured OBJ keeps its materials (Kd, d, map_Kd) in the export.
      auto materials = lowerExtension(in) == ".obj" ? io::objMaterials(in, mesh, notes) : io::defaultMaterials(mesh);
      int textured = 0;
      for (const auto& m : materials) textured += m.texture.empty() ? 0 : 1;
      summary["textured_parts"] = textured;
      if (out_ext == ".glb") {
        const ResolvedUp up = resolveUp(options.up, mesh, in.string());
        io::ExportOptions eo;
        eo.up = up.up;
        io::exportGlb(out, mesh, materials, eo);
        summary.update(up.json());
        up.report();
      } else {
        io::exportObj(out, mesh, materials);
        written.push_back((out.parent_path() / (out.stem().string() + ".mtl")).string());
      }
      summary["kind"] = "textured_mesh";
    }
    summary["vertices"] = mesh.vertexCount();
    summary["faces"] = mesh.faceCount();
    summary["parts"] = mesh.part_names;
    summary["has_uvs"] = mesh.has_uvs;
    for (const std::string& n : notes) log().warn("{} ({})", n, in.string());
    summary["dropped"] = notes;
  }
  summary["written"] = written;
  log().info("converted {} -> {}", in.string(), out.string());
  if (flags.json)
    std::cout << summary.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    for (const auto& w : written) fmt::print("retex convert: wrote {}\n", w);
}

}  // namespace

void addConvertCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto options = std::make_shared<ConvertOptions>();
  CLI::App* cmd =
      app.add_subcommand("convert", "Convert an image or mesh to another format (by extension)")
          ->footer("Example:\n  retex convert normals.exr normals.png\n  retex convert chair.obj chair.ply\n"
                   "  retex convert chair.obj chair.glb\n  retex convert chair.ply out/chair.obj --textured");
  addCommonFlags(cmd, *flags);
  cmd->add_option("input", options->input, "Input image (.png .jpg .tif .exr) or mesh (.obj .ply .off)")->required();
  cmd->add_option("output", options->output, "Output file; images -> images, meshes -> .obj .ply .off .glb")
      ->required();
  cmd->add_flag("--textured", options->textured, "Mesh to .obj: write OBJ + MTL (materials per part)");
  cmd->add_flag("--16bit", options->sixteen_bit, "PNG / TIFF output: 16 bits per channel");
  addUpFlag(cmd, options->up, "A .glb is written turned so that it is glTF's +Y");
  cmd->add_flag("--raw", options->raw, "Images: copy the values as they are (no sRGB <-> linear conversion with EXR)");
  cmd->add_flag("--tonemap", options->tonemap, "EXR -> PNG/JPEG/TIFF: compress values above 1 (Reinhard) instead of clipping");
  cmd->callback([cmd, flags, options] { runConvert(*cmd, *flags, *options); });
}

}  // namespace retex::app
