#include "pipelines/volume/export.h"

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/export.h"
#include "io/io_util.h"

namespace retex::volume {

void writeCutMesh(const std::filesystem::path& path, const VolumeModelData& model, const VolumeCut& cut,
                  const cv::Mat& section) {
  RETEX_CHECK_ARG(section.size() == cut.cut.size, "section", "the section image must be of the cut's size");
  io::MeshData all;
  std::vector<io::Material> materials;
  all.uvs.clear();
  std::vector<std::string> names;
  for (std::size_t i = 0; i < model.regions.size(); ++i) {
    if (model.regions[i].depth != 0) continue;
    io::Mesh part;
    try {
      part = geom::splitByCut(model.regions[i].mesh, cut.cut);
    } catch (const InvalidInput&) {
      continue;  // this surface is wholly on the removed side
    }
    const int surface_id = int(names.size());
    names.push_back(model.spec.regions[i].name);
    io::Material m;
    m.name = model.spec.regions[i].name;
    const cv::Vec3f c = model.spec.regions[i].color;
    m.base_color = {c[0], c[1], c[2], 1.0f};
    materials.push_back(m);
    const int base = int(all.positions.size());
    for (auto v : part.tri.vertices()) all.positions.push_back(part.tri.point(v));
    for (auto f : part.tri.faces()) {
      std::vector<int> vs, uvs;
      for (auto h : part.tri.fh_range(f)) {
        vs.push_back(base + part.tri.to_vertex_handle(h).idx());
        uvs.push_back(int(all.uvs.size()));
        all.uvs.push_back(part.tri.texcoord2D(h));
      }
      all.addFace(vs, part.partOf(f) == 1 ? -1 : surface_id, uvs);
    }
  }
  RETEX_CHECK_INPUT(!names.empty(), "stroke",
                    "nothing of the model is on the kept side of the cut (the stroke's left on screen)");
  const int cut_id = int(names.size());
  names.push_back("cut");
  for (int& p : all.face_part)
    if (p < 0) p = cut_id;
  all.part_names = names;
  io::Material cm;
  cm.name = "cut";
  cv::Mat rgb;
  if (section.channels() == 4) {
    cv::cvtColor(section, rgb, cv::COLOR_RGBA2RGB);
  } else {
    rgb = section;
  }
  cm.texture = rgb;
  materials.push_back(cm);
  io::MeshBuildOptions bo;
  const io::Mesh mesh = io::buildMesh(all, bo, path.string());
  io::ExportOptions eo;
  const std::string ext = io::detail::lowerExtension(path);
  if (ext == ".obj") {
    io::exportObj(path, mesh, materials, eo);
  } else {
    RETEX_CHECK_INPUT(ext == ".glb", path.string(), "the cut mesh must be .glb or .obj, got '{}'", ext);
    io::exportGlb(path, mesh, materials, eo);
  }
}

}  // namespace retex::volume
