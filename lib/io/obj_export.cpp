// Textured OBJ export (OBJ + MTL + PNG), plus helpers shared with the glTF exporter.
#include <cctype>
#include <cmath>
#include <iterator>
#include <set>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "io/codecs.h"
#include "io/export.h"
#include "io/image.h"
#include "io/obj_detail.h"

namespace retex::io {

void ExportOptions::check() const {
  RETEX_CHECK_ARG(png_compression >= 0 && png_compression <= 9, "png_compression",
                  "png_compression must be in 0..9, got {}", png_compression);
  RETEX_CHECK_ARG(std::isfinite(cv::norm(up)) && cv::norm(up) > 0, "up", "up direction must be non-zero and finite");
}

cv::Matx33d rotationToYUp(const cv::Vec3d& up_in) {
  const double n = cv::norm(up_in);
  RETEX_CHECK_ARG(n > 0 && std::isfinite(n), "up", "up direction must be non-zero and finite");
  const cv::Vec3d u = up_in / n, y(0, 1, 0);
  const double c = u.dot(y);
  if (c > 1 - 1e-12) return cv::Matx33d::eye();
  if (c < -1 + 1e-12) return cv::Matx33d(1, 0, 0, 0, -1, 0, 0, 0, -1);  // half turn about X
  // Rodrigues about k = u x y / |u x y| by acos(c): R = I + sin K + (1 - cos) K^2.
  const cv::Vec3d axis = u.cross(y);
  const double s = cv::norm(axis);
  const cv::Vec3d k = axis / s;
  const cv::Matx33d K(0, -k[2], k[1], k[2], 0, -k[0], -k[1], k[0], 0);
  return cv::Matx33d::eye() + s * K + (1 - c) * (K * K);
}

std::vector<Material> defaultMaterials(const Mesh& mesh) {
  std::vector<Material> materials(static_cast<size_t>(mesh.partCount()));
  for (size_t i = 0; i < materials.size(); ++i) materials[i].name = mesh.part_names[i];
  return materials;
}

namespace detail {

std::vector<std::string> exportMaterialNames(const Mesh& mesh, const std::vector<Material>& materials) {
  std::vector<std::string> names;
  std::set<std::string> used;
  for (size_t i = 0; i < materials.size(); ++i) {
    std::string base = materials[i].name.empty() && i < mesh.part_names.size() ? mesh.part_names[i]
                                                                                : materials[i].name;
    for (char& c : base) {
      const auto u = static_cast<unsigned char>(c);
      if (std::isspace(u) || c == '#' || c == '/' || c == '\\' || std::iscntrl(u)) c = '_';
    }
    if (base.empty()) base = fmt::format("material{}", i);
    std::string name = base;
    for (int k = 2; used.count(name); ++k) name = fmt::format("{}_{}", base, k);
    used.insert(name);
    names.push_back(name);
  }
  return names;
}

void checkExportInputs(const Mesh& mesh, const std::vector<Material>& materials, const fs::path& path) {
  if (mesh.faceCount() == 0) throw InvalidArgument("cannot export a mesh with no faces", path.string());
  if (materials.size() != static_cast<size_t>(mesh.partCount())) {
    throw InvalidArgument(fmt::format("{} materials given for a mesh with {} parts (need one per part)",
                                      materials.size(), mesh.partCount()),
                          "materials");
  }
  for (size_t i = 0; i < materials.size(); ++i) {
    const cv::Mat& t = materials[i].texture;
    if (t.empty()) continue;
    const int n = t.channels(), d = t.depth();
    if ((n != 1 && n != 3 && n != 4) || (d != CV_8U && d != CV_16U && d != CV_32F)) {
      throw InvalidArgument(fmt::format("texture of material {} must be 1/3/4 channels of 8U, 16U or 32F", i),
                            "materials");
    }
  }
}

std::string texturePng(const cv::Mat& texture, int compression, const fs::path& path) {
  cv::Mat rgb = texture;
  if (rgb.channels() == 1) cv::cvtColor(texture, rgb, cv::COLOR_GRAY2RGB);
  return encodePng(toEncodable(rgb, CV_8U), compression, path);
}

}  // namespace detail

void exportObj(const fs::path& obj_path, const Mesh& mesh, const std::vector<Material>& materials,
               const ExportOptions& options) {
  options.check();
  detail::checkExportInputs(mesh, materials, obj_path);
  const std::vector<std::string> names = detail::exportMaterialNames(mesh, materials);
  const fs::path dir = obj_path.parent_path();
  const std::string stem = obj_path.stem().string();
  const std::string mtl_name = stem + ".mtl";

  std::string mtl = fmt::format("# retex MTL: {} materials\n", materials.size());
  auto it = std::back_inserter(mtl);
  for (size_t i = 0; i < materials.size(); ++i) {
    const Material& m = materials[i];
    const cv::Vec4f& c = m.base_color;
    fmt::format_to(it, "\nnewmtl {}\nKa 0 0 0\nKd {} {} {}\nKs 0 0 0\nd {}\nillum 1\n", names[i], c[0], c[1], c[2],
                   c[3]);
    if (!m.texture.empty()) {
      const std::string png = fmt::format("{}_{}.png", stem, names[i]);
      writeFileAtomic(dir / png, detail::texturePng(m.texture, options.png_compression, dir / png));
      fmt::format_to(it, "map_Kd {}\n", png);
    }
  }
  writeFileAtomic(dir / mtl_name, mtl);

  detail::ObjTextOptions text;
  text.write_normals = options.write_normals;
  text.write_uvs = true;
  text.mtllib = mtl_name;
  text.part_materials = names;
  writeFileAtomic(obj_path, detail::formatObjText(mesh, text));
}

}  // namespace retex::io
