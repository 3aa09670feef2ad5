// retex info FILE...: what each file is. Images: size, channels, per-channel
// min/max; meshes: vertices, faces, parts, UVs/normals, bounds, manifoldness and
// what loading did. Any unreadable file is bad input (exit 2, the file named).
#include <cmath>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "geom/up_axis.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "io/video.h"

namespace retex::app {

namespace {

// Min / max over the finite values of each channel, and how many values are not finite.
nlohmann::json channelStats(const cv::Mat& pixels, const std::vector<std::string>& names) {
  const int n = pixels.channels();
  std::vector<double> lo(n, std::numeric_limits<double>::infinity());
  std::vector<double> hi(n, -std::numeric_limits<double>::infinity());
  std::vector<size_t> non_finite(n, 0);
  for (int y = 0; y < pixels.rows; ++y) {
    const float* row = pixels.ptr<float>(y);
    for (int x = 0; x < pixels.cols; ++x)
      for (int c = 0; c < n; ++c) {
        const double v = row[x * n + c];
        if (!std::isfinite(v)) {
          ++non_finite[c];
          continue;
        }
        lo[c] = std::min(lo[c], v);
        hi[c] = std::max(hi[c], v);
      }
  }
  nlohmann::json out = nlohmann::json::array();
  for (int c = 0; c < n; ++c) {
    nlohmann::json ch = {{"name", names[c]}, {"non_finite", non_finite[c]}};
    ch["min"] = std::isfinite(lo[c]) ? nlohmann::json(lo[c]) : nlohmann::json(nullptr);
    ch["max"] = std::isfinite(hi[c]) ? nlohmann::json(hi[c]) : nlohmann::json(nullptr);
    out.push_back(ch);
  }
  return out;
}

nlohmann::json imageInfo(const fs::path& path) {
  cv::Mat pixels;
  std::vector<std::string> names;
  std::string format;
  if (io::isExrPath(path)) {
    io::ExrImage exr = io::readExr(path);
    pixels = exr.pixels;
    names = exr.channels;
    format = "exr";
  } else {
    pixels = io::readImage(path);
    static const std::vector<std::string> kNames[5] = {{}, {"Y"}, {}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
    names = kNames[pixels.channels()];
    format = path.extension().string().substr(1);
  }
  return {{"file", path.string()},
          {"kind", "image"},
          {"format", format},
          {"width", pixels.cols},
          {"height", pixels.rows},
          {"channels", channelStats(pixels, names)}};
}

nlohmann::json vec3Json(const OpenMesh::Vec3f& v) { return {v[0], v[1], v[2]}; }

nlohmann::json meshInfo(const fs::path& path) {
  const io::Mesh mesh = io::readMesh(path);
  const auto counts = mesh.partFaceCounts();
  nlohmann::json parts = nlohmann::json::array();
  for (int i = 0; i < mesh.partCount(); ++i)
    parts.push_back({{"name", mesh.part_names[i]}, {"material", mesh.part_materials[i]}, {"faces", counts[i]}});
  const auto [lo, hi] = mesh.bounds();
  const auto& s = mesh.stats;
  // The up direction the mesh commands would take with --up auto (geom/up_axis.h).
  const geom::UpDetection up = geom::detectUp(mesh);
  return {{"file", path.string()},
          {"kind", "mesh"},
          {"format", path.extension().string().substr(1)},
          {"vertices", mesh.vertexCount()},
          {"faces", mesh.faceCount()},
          {"parts", parts},
          {"has_uvs", mesh.has_uvs},
          {"has_normals", mesh.has_normals},
          {"up", {{"detected", up.up[2] > 0.5 ? "+z" : "+y"},
                  {"support_z", up.support_z},
                  {"support_y", up.support_y},
                  {"ambiguous", up.ambiguous}}},
          {"bounds", {{"min", vec3Json(lo)}, {"max", vec3Json(hi)}}},
          {"manifold", io::isManifold(mesh)},
          {"manifold_report", io::manifoldReport(mesh)},
          {"load", {{"summary", s.summary()},
                    {"vertices_read", s.vertices_read},
                    {"faces_read", s.faces_read},
                    {"polygons_triangulated", s.polygons_triangulated},
                    {"degenerate_faces_dropped", s.degenerate_faces_dropped},
                    {"nonmanifold_faces_split", s.nonmanifold_faces_split},
                    {"vertices_duplicated", s.vertices_duplicated},
                    {"unused_vertices_dropped", s.unused_vertices_dropped},
                    {"corners_without_uv", s.corners_without_uv}}}};
}

// A video file or a folder of frames (io/video.h): size, frame count, rate, codec.
nlohmann::json videoInfo(const fs::path& path) {
  const auto source = io::openFrameSource(path);
  const io::VideoInfo& v = source->info();
  return {{"file", path.string()},  {"kind", "video"},        {"format", v.format},
          {"width", v.width},       {"height", v.height},     {"frame_count", v.frame_count},
          {"fps", v.fps},           {"codec", v.codec},       {"pix_fmt", v.pix_fmt},
          {"duration_s", v.duration_s}};
}

nlohmann::json fileInfo(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec) || io::isVideoExtension(path)) return videoInfo(path);
  if (io::isImageExtension(path)) return imageInfo(path);
  if (io::isMeshExtension(path)) return meshInfo(path);
  throw InvalidInput(fmt::format("unsupported file type '{}' (images: .png .jpg .tif .exr; meshes: .obj .ply .off; "
                                 "videos: .mp4 .mov .mkv .avi ... or a folder of frames)",
                                 path.extension().string()),
                     path.string());
}

std::string fmtValue(const nlohmann::json& v) { return v.is_null() ? "-" : fmt::format("{:.6g}", v.get<double>()); }

void printInfo(const nlohmann::json& j) {
  fmt::print("{}: {}\n", j["file"].get<std::string>(), j["kind"].get<std::string>());
  if (j["kind"] == "image") {
    fmt::print("  {} x {}, {} channels ({})\n", j["width"].get<int>(), j["height"].get<int>(),
               j["channels"].size(), j["format"].get<std::string>());
    for (const auto& c : j["channels"]) {
      fmt::print("  {:<6} min {:<12} max {}", c["name"].get<std::string>(), fmtValue(c["min"]), fmtValue(c["max"]));
      if (c["non_finite"].get<size_t>() > 0) fmt::print("  ({} non-finite)", c["non_finite"].get<size_t>());
      fmt::print("\n");
    }
    return;
  }
  if (j["kind"] == "video") {
    fmt::print("  {} x {}, {} frames at {:.6g} fps ({:.6g} s), {} {} ({})\n", j["width"].get<int>(),
               j["height"].get<int>(), j["frame_count"].get<int>(), j["fps"].get<double>(),
               j["duration_s"].get<double>(), j["codec"].get<std::string>(), j["pix_fmt"].get<std::string>(),
               j["format"].get<std::string>());
    return;
  }
  fmt::print("  {} vertices, {} faces, {} parts; UVs {}, normals {}\n", j["vertices"].get<size_t>(),
             j["faces"].get<size_t>(), j["parts"].size(), j["has_uvs"].get<bool>() ? "yes" : "no",
             j["has_normals"].get<bool>() ? "from file" : "split at 30 degrees");
  const auto& up = j["up"];
  fmt::print("  up {} for --up auto (support +Z {:.2f}, +Y {:.2f}{})\n", up["detected"].get<std::string>(),
             up["support_z"].get<double>(), up["support_y"].get<double>(),
             up["ambiguous"].get<bool>() ? "; ambiguous: +Z is the default" : "");
  for (const auto& p : j["parts"]) {
    fmt::print("  part {:<16} {} faces", p["name"].get<std::string>(), p["faces"].get<size_t>());
    if (!p["material"].get<std::string>().empty()) fmt::print(" (usemtl {})", p["material"].get<std::string>());
    fmt::print("\n");
  }
  const auto& b = j["bounds"];
  fmt::print("  bounds [{:.6g}, {:.6g}, {:.6g}] .. [{:.6g}, {:.6g}, {:.6g}]\n", b["min"][0].get<double>(),
             b["min"][1].get<double>(), b["min"][2].get<double>(), b["max"][0].get<double>(),
             b["max"][1].get<double>(), b["max"][2].get<double>());
  if (j["manifold"].get<bool>())
    fmt::print("  manifold\n");
  else
    fmt::print("  not manifold: {}\n", j["manifold_report"].get<std::string>());
  fmt::print("  load: {}\n", j["load"]["summary"].get<std::string>());
}

}  // namespace

void addInfoCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto files = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app.add_subcommand("info", "Describe image, mesh and video files (size, channels, parts, bounds, frames, ...)")
                      ->footer("Example:\n  retex info photo.png normals.exr chair.obj\n  retex info chair.obj --json\n"
                               "  retex info clip.mp4 frames_dir/");
  addCommonFlags(cmd, *flags);
  cmd->add_option("files", *files,
                 "Images (.png .jpg .tif .exr), meshes (.obj .ply .off), videos (.mp4 .mov .mkv .avi ...) or "
                 "folders of numbered frames")
      ->required();
  cmd->callback([flags, files] {
    applyCommonFlags(*flags);
    nlohmann::json all = nlohmann::json::array();
    for (const auto& f : *files) {
      nlohmann::json j = fileInfo(f);
      if (!flags->json) printInfo(j);
      all.push_back(std::move(j));
    }
    if (flags->json) std::cout << nlohmann::json{{"files", all}}.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  });
}

}  // namespace retex::app
