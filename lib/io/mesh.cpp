#include "io/mesh.h"

#include <algorithm>
#include <limits>

#include <fmt/format.h>

#include "core/error.h"

namespace retex::io {

namespace {
constexpr const char* kPartProperty = "retex:part";
}

std::string MeshStats::summary() const {
  std::string s = fmt::format("{} vertices, {} faces read", vertices_read, faces_read);
  auto add = [&s](size_t n, const char* what) {
    if (n) s += fmt::format("; {} {}", n, what);
  };
  add(polygons_triangulated, "polygons triangulated");
  add(degenerate_faces_dropped, "degenerate faces dropped");
  add(nonmanifold_faces_split, "non-manifold faces split off");
  add(vertices_duplicated, "vertices duplicated");
  add(unused_vertices_dropped, "unused vertices dropped");
  add(corners_without_uv, "corners without UV");
  return s;
}

Mesh::Mesh() : part_names{"default"}, part_materials{""} { bindPartProperty(); }

Mesh::Mesh(const Mesh& other)
    : tri(other.tri),
      part_names(other.part_names),
      part_materials(other.part_materials),
      has_uvs(other.has_uvs),
      has_normals(other.has_normals),
      stats(other.stats) {
  bindPartProperty();
}

Mesh& Mesh::operator=(const Mesh& other) {
  if (this == &other) return *this;
  tri = other.tri;
  part_names = other.part_names;
  part_materials = other.part_materials;
  has_uvs = other.has_uvs;
  has_normals = other.has_normals;
  stats = other.stats;
  bindPartProperty();
  return *this;
}

void Mesh::bindPartProperty() {
  // The copied TriMesh carries the property; find it by name so the handle
  // refers to this mesh's container, not to the source's.
  if (!tri.get_property_handle(part, kPartProperty)) tri.add_property(part, kPartProperty);
}

int Mesh::findPart(std::string_view name) const {
  for (size_t i = 0; i < part_names.size(); ++i) {
    if (part_names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int Mesh::addPart(std::string name, std::string material) {
  if (name.empty()) throw InvalidArgument("part name must not be empty", "name");
  part_materials.resize(part_names.size());
  part_names.push_back(std::move(name));
  part_materials.push_back(std::move(material));
  return static_cast<int>(part_names.size()) - 1;
}

std::vector<size_t> Mesh::partFaceCounts() const {
  std::vector<size_t> counts(part_names.size(), 0);
  for (auto f : tri.faces()) {
    const int p = partOf(f);
    if (p >= 0 && static_cast<size_t>(p) < counts.size()) ++counts[static_cast<size_t>(p)];
  }
  return counts;
}

std::pair<OpenMesh::Vec3f, OpenMesh::Vec3f> Mesh::bounds() const {
  if (tri.n_vertices() == 0) return {OpenMesh::Vec3f(0, 0, 0), OpenMesh::Vec3f(0, 0, 0)};
  const float inf = std::numeric_limits<float>::infinity();
  OpenMesh::Vec3f lo(inf, inf, inf), hi(-inf, -inf, -inf);
  for (auto v : tri.vertices()) {
    lo.minimize(tri.point(v));
    hi.maximize(tri.point(v));
  }
  return {lo, hi};
}

void Mesh::updateNormals() {
  tri.update_face_normals();
  if (!has_normals) tri.update_vertex_normals();
}

bool isManifold(const Mesh& mesh) {
  if (mesh.stats.nonmanifold_faces_split > 0) return false;
  for (auto v : mesh.tri.vertices()) {
    if (!mesh.tri.is_manifold(v)) return false;
  }
  return true;
}

std::string manifoldReport(const Mesh& mesh) {
  size_t bad_vertices = 0;
  int first_bad = -1;
  for (auto v : mesh.tri.vertices()) {
    if (!mesh.tri.is_manifold(v)) {
      if (first_bad < 0) first_bad = v.idx();
      ++bad_vertices;
    }
  }
  std::string report;
  if (bad_vertices) {
    report = fmt::format("{} non-manifold vertices (vertex {} joins several fans)", bad_vertices, first_bad);
  }
  if (mesh.stats.nonmanifold_faces_split) {
    if (!report.empty()) report += "; ";
    report += fmt::format("{} faces were split off at non-manifold edges or vertices when loading",
                          mesh.stats.nonmanifold_faces_split);
  }
  return report;
}

void requireManifold(const Mesh& mesh, const std::string& subject) {
  if (!isManifold(mesh)) throw InvalidInput("mesh is not manifold: " + manifoldReport(mesh), subject);
}

}  // namespace retex::io
