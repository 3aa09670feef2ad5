// retex convert IN OUT: image -> image (.png .jpg .tif .exr), mesh -> mesh
// (.obj .ply .off), mesh -> textured export (.glb, or .obj + .mtl with --textured).
// Formats come from the extensions. Every output is written atomically by lib/io,
// so a failed conversion leaves no OUT behind.
#include <cctype>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "io/export.h"
#include "io/image.h"
#include "io/mesh_io.h"

namespace retex::app {

namespace {

struct ConvertOptions {
  std::string input, output;
  bool textured = false;     // --textured: .obj output goes through exportObj (OBJ + MTL)
  bool sixteen_bit = false;  // --16bit: PNG / TIFF output with 16 bits per channel
};

std::string lowerExtension(const fs::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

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

  nlohmann::json summary = {{"input", in.string()}, {"output", out.string()}};
  std::vector<std::string> written{out.string()};
  if (image_out) {
    const cv::Mat image = io::readImage(in);
    io::ImageWriteOptions wo;
    wo.sixteen_bit = options.sixteen_bit;
    io::writeImage(out, image, wo);
    summary["kind"] = "image";
    summary["width"] = image.cols;
    summary["height"] = image.rows;
    summary["channels"] = image.channels();
  } else {
    const io::Mesh mesh = io::readMesh(in);
    if (mesh_out) {
      io::writeMesh(out, mesh);
      summary["kind"] = "mesh";
    } else {
      const auto materials = io::defaultMaterials(mesh);
      if (out_ext == ".glb") {
        io::exportGlb(out, mesh, materials);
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
  cmd->callback([cmd, flags, options] { runConvert(*cmd, *flags, *options); });
}

}  // namespace retex::app
