#include "pipelines/volume/model.h"

#include <algorithm>

#include <fmt/format.h>

#include "core/error.h"
#include "core/fs.h"
#include "io/image.h"
#include "io/mesh_io.h"

namespace retex::volume {

int VolumeModelData::findRegion(const std::string& name) const {
  for (std::size_t i = 0; i < spec.regions.size(); ++i)
    if (spec.regions[i].name == name) return int(i);
  return -1;
}

namespace {

bool closedSurface(const io::Mesh& m, std::string* why) {
  for (auto h : m.tri.halfedges())
    if (m.tri.is_boundary(h)) {
      *why = "it has boundary edges (an open surface)";
      return false;
    }
  if (!io::isManifold(m)) {
    *why = io::manifoldReport(m);
    return false;
  }
  return true;
}

}  // namespace

VolumeModelData loadVolumeModel(const fs::path& file) {
  return loadVolumeModel(io::parseVolumeModel(readFile(file), file.string()), file);
}

VolumeModelData loadVolumeModel(const io::VolumeModel& spec, const fs::path& file) {
  const std::string subject = file.string();
  VolumeModelData d;
  d.file = file;
  d.spec = spec;
  const fs::path dir = file.parent_path();
  const std::vector<int> depth = io::volumeRegionDepths(d.spec);
  std::vector<io::Mesh> meshes;
  cv::Vec3d lo(1e300, 1e300, 1e300), hi(-1e300, -1e300, -1e300);
  for (std::size_t i = 0; i < d.spec.regions.size(); ++i) {
    const io::VolumeRegion& r = d.spec.regions[i];
    const fs::path mp = dir / r.mesh;
    RETEX_CHECK_INPUT(fs::exists(mp), subject, "region '{}': mesh file '{}' does not exist", r.name, mp.string());
    io::MeshReadOptions ro;
    ro.read_uvs = false;
    io::Mesh m = io::readMesh(mp, ro);
    std::string why;
    RETEX_CHECK_INPUT(closedSurface(m, &why), subject, "region '{}': mesh '{}' is not a closed surface: {}", r.name,
                      mp.string(), why);
    const auto [a, b] = m.bounds();
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], double(a[k]));
      hi[k] = std::max(hi[k], double(b[k]));
    }
    meshes.push_back(std::move(m));
  }
  const double side = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  RETEX_CHECK_INPUT(side > 0, subject, "the model's meshes have an empty bounding box");
  d.to_unit.scale = 1.0 / side;
  d.to_unit.translation = -0.5 * (lo + hi) / side;
  for (std::size_t i = 0; i < d.spec.regions.size(); ++i) {
    const io::VolumeRegion& r = d.spec.regions[i];
    LoadedRegion g;
    g.depth = depth[i];
    g.mesh = std::move(meshes[i]);
    for (auto v : g.mesh.tri.vertices()) {
      const auto& p = g.mesh.tri.point(v);
      const cv::Vec3d q = d.to_unit.apply({p[0], p[1], p[2]});
      g.mesh.tri.set_point(v, OpenMesh::Vec3f(float(q[0]), float(q[1]), float(q[2])));
    }
    g.mesh.updateNormals();
    const fs::path ip = dir / r.image;
    RETEX_CHECK_INPUT(fs::exists(ip), subject, "region '{}': image file '{}' does not exist", r.name, ip.string());
    io::ImageReadOptions iro;
    iro.channels = 3;
    cv::Mat img = io::readImage(ip, iro);
    if (img.type() != CV_32FC3) img.convertTo(img, CV_32FC3, img.depth() == CV_8U ? 1.0 / 255 : img.depth() == CV_16U ? 1.0 / 65535 : 1.0);
    g.image = img;
    g.rect = r.rect.width > 0 ? r.rect : cv::Rect(0, 0, img.cols, img.rows);
    RETEX_CHECK_INPUT((g.rect & cv::Rect(0, 0, img.cols, img.rows)) == g.rect, subject,
                      "region '{}': rect {}x{}+{}+{} is outside the {}x{} image '{}'", r.name, g.rect.width, g.rect.height,
                      g.rect.x, g.rect.y, img.cols, img.rows, ip.string());
    RETEX_CHECK_INPUT(g.rect.width >= 16 && g.rect.height >= 16, subject,
                      "region '{}': the reference rectangle must be at least 16x16 pixels", r.name);
    for (const auto* s : {&r.stroke0, &r.stroke1})
      for (const cv::Point2f& p : *s)
        RETEX_CHECK_INPUT(p.x >= 0 && p.y >= 0 && p.x <= img.cols && p.y <= img.rows, subject,
                          "region '{}': a bound stroke point ({}, {}) is outside the image", r.name, p.x, p.y);
    g.inside = std::make_unique<geom::MeshInside>(g.mesh);
    d.regions.push_back(std::move(g));
  }
  // Bounds on a surface region: the part must exist.
  for (const io::VolumeRegion& r : d.spec.regions)
    for (const io::VolumeBound* b : {&r.bound0, &r.bound1})
      if (!b->surface.empty() && !b->part.empty())
        RETEX_CHECK_INPUT(d.regions[std::size_t(d.findRegion(b->surface))].mesh.findPart(b->part) >= 0, subject,
                          "region '{}': the bound surface '{}' has no part '{}'", r.name, b->surface, b->part);
  // Nesting: every vertex of a region (up to 256 spread over the mesh) inside its parent.
  for (std::size_t i = 0; i < d.spec.regions.size(); ++i) {
    const io::VolumeRegion& r = d.spec.regions[i];
    if (r.parent.empty()) continue;
    const LoadedRegion& parent = d.regions[std::size_t(d.findRegion(r.parent))];
    const io::TriMesh& tri = d.regions[i].mesh.tri;
    const std::size_t n = tri.n_vertices(), step = std::max<std::size_t>(1, n / 256);
    for (std::size_t v = 0; v < n; v += step) {
      const auto& p = tri.point(io::TriMesh::VertexHandle(int(v)));
      RETEX_CHECK_INPUT((*parent.inside)({p[0], p[1], p[2]}), subject,
                        "region '{}' is not inside its parent '{}' (vertex {} is outside)", r.name, r.parent, v);
    }
  }
  return d;
}

void saveVolumeModel(const fs::path& file, const io::VolumeModel& model) {
  const std::string text = io::formatVolumeModel(model);
  (void)io::parseVolumeModel(text, file.string());
  writeFileAtomic(file, text);
}

}  // namespace retex::volume
