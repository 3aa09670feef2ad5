#include "io/mesh.h"

#include <algorithm>
#include <cmath>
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
      crease_angle_deg(other.crease_angle_deg),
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
  crease_angle_deg = other.crease_angle_deg;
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

void Mesh::updateNormals(double crease_deg) {
  tri.update_face_normals();
  if (has_normals) return;
  tri.update_vertex_normals();
  const std::vector<OpenMesh::Vec3f> n = creaseNormals(*this, crease_deg);
  for (auto h : tri.halfedges()) tri.set_normal(h, n[size_t(h.idx())]);
  crease_angle_deg = crease_deg;
}

std::vector<OpenMesh::Vec3f> creaseNormals(const Mesh& mesh, double crease_deg) {
  RETEX_CHECK_ARG(std::isfinite(crease_deg) && crease_deg >= 0, "crease_angle",
                  "crease angle must be >= 0 degrees, got {}", crease_deg);
  const TriMesh& tri = mesh.tri;
  using HH = TriMesh::HalfedgeHandle;
  constexpr double kPi = 3.14159265358979323846;
  const double cos_crease = std::cos(std::min(crease_deg, 180.0) * kPi / 180.0);
  auto faceNormal = [&](TriMesh::FaceHandle f) {
    const OpenMesh::Vec3f n = tri.normal(f);
    return OpenMesh::Vec3d(n[0], n[1], n[2]);
  };
  // An edge is sharp when it is a boundary or its faces' normals differ by more than the crease.
  auto sharp = [&](HH h) {
    const HH o = tri.opposite_halfedge_handle(h);
    if (tri.is_boundary(h) || tri.is_boundary(o)) return true;
    if (crease_deg >= 180) return false;
    return (faceNormal(tri.face_handle(h)) | faceNormal(tri.face_handle(o))) < cos_crease;
  };
  // Corner angle at the vertex h points to, in h's face.
  auto cornerAngle = [&](HH h) {
    const auto p = tri.point(tri.to_vertex_handle(h));
    const auto a = tri.point(tri.from_vertex_handle(h)) - p;
    const auto b = tri.point(tri.to_vertex_handle(tri.next_halfedge_handle(h))) - p;
    const double la = a.norm(), lb = b.norm();
    if (!(la > 0 && lb > 0)) return 0.0;
    return std::acos(std::clamp(double(a | b) / (la * lb), -1.0, 1.0));
  };
  std::vector<OpenMesh::Vec3f> out(tri.n_halfedges(), OpenMesh::Vec3f(0, 0, 0));
  const size_t valence_guard = 4096;
  for (auto f : tri.faces()) {
    for (HH h : tri.fh_range(f)) {
      // h points into the corner's vertex v. Walk the fan both ways from f: across
      // next(h) (the edge leaving v in f) and across h itself, stopping at sharp edges.
      OpenMesh::Vec3d sum = cornerAngle(h) * faceNormal(f);
      HH a = h;
      bool closed = false;
      for (size_t k = 0; k < valence_guard; ++k) {
        const HH e = tri.next_halfedge_handle(a);
        if (sharp(e)) break;
        a = tri.opposite_halfedge_handle(e);  // into v, in the next face
        if (a == h) {
          closed = true;  // the whole fan is one smooth wedge
          break;
        }
        sum += cornerAngle(a) * faceNormal(tri.face_handle(a));
      }
      if (!closed) {
        HH b = h;
        for (size_t k = 0; k < valence_guard; ++k) {
          if (sharp(b)) break;
          b = tri.prev_halfedge_handle(tri.opposite_halfedge_handle(b));  // into v, in the previous face
          if (b == h || b == a) break;
          sum += cornerAngle(b) * faceNormal(tri.face_handle(b));
        }
      }
      const double len = sum.norm();
      const OpenMesh::Vec3d n = len > 0 && std::isfinite(len) ? sum / len : faceNormal(f);
      out[size_t(h.idx())] = OpenMesh::Vec3f(float(n[0]), float(n[1]), float(n[2]));
    }
  }
  return out;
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
