// MeshData (indexed polygon soup) -> Mesh: validation, triangulation,
// non-manifold splitting, UVs and normals.
#include <array>
#include <cmath>
#include <mutex>

#include <OpenMesh/Core/System/omstream.hh>
#include <fmt/format.h>

#include "core/error.h"
#include "io/mesh.h"

namespace retex::io {

void MeshData::addFace(const std::vector<int>& vertices, int part_id, const std::vector<int>& uv_indices,
                       const std::vector<int>& normal_indices) {
  const size_t corners_before = corner_vertex.size();
  corner_vertex.insert(corner_vertex.end(), vertices.begin(), vertices.end());
  // The optional per-corner arrays are kept either empty or full-length.
  auto append = [&](std::vector<int>& dst, const std::vector<int>& src) {
    if (src.empty() && dst.empty()) return;
    dst.resize(corners_before, -1);
    if (src.empty()) {
      dst.resize(corners_before + vertices.size(), -1);
    } else {
      dst.insert(dst.end(), src.begin(), src.end());
      dst.resize(corners_before + vertices.size(), -1);
    }
  };
  append(corner_uv, uv_indices);
  append(corner_normal, normal_indices);
  if (part_id != 0 || !face_part.empty()) {
    face_part.resize(faceCount(), 0);
    face_part.push_back(part_id);
  }
  face_start.push_back(corner_vertex.size());
}

void MeshBuildOptions::check() const {}

namespace {

// OpenMesh prints "complex edge/vertex" for every rejected face; we count them
// instead. omerr() is process-global, so concurrent builders share one
// reference-counted silence and the last one out restores the stream.
class SilenceOpenMeshErrors {
 public:
  SilenceOpenMeshErrors() {
    std::lock_guard<std::mutex> lock(mutex());
    if (depth()++ == 0) {
      wasEnabled() = ::omerr().is_enabled();
      if (wasEnabled()) ::omerr().disable();
    }
  }
  ~SilenceOpenMeshErrors() {
    std::lock_guard<std::mutex> lock(mutex());
    if (--depth() == 0 && wasEnabled()) ::omerr().enable();
  }
  SilenceOpenMeshErrors(const SilenceOpenMeshErrors&) = delete;
  SilenceOpenMeshErrors& operator=(const SilenceOpenMeshErrors&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static int& depth() {
    static int d = 0;
    return d;
  }
  static bool& wasEnabled() {
    static bool e = false;
    return e;
  }
};

bool finite(const OpenMesh::Vec3f& p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

struct Corner {
  int vertex;
  int uv;
  int normal;
};

}  // namespace

Mesh buildMesh(const MeshData& data, const MeshBuildOptions& options, const std::string& subject) {
  options.check();
  const size_t n_faces = data.faceCount();
  const size_t n_corners = data.corner_vertex.size();
  const size_t n_vertices = data.positions.size();
  RETEX_CHECK(data.face_start.back() == n_corners, "MeshData: face_start does not match the corners");
  RETEX_CHECK(data.corner_uv.empty() || data.corner_uv.size() == n_corners,
              "MeshData: corner_uv must be empty or one per corner");
  RETEX_CHECK(data.corner_normal.empty() || data.corner_normal.size() == n_corners,
              "MeshData: corner_normal must be empty or one per corner");
  RETEX_CHECK(data.face_part.empty() || data.face_part.size() == n_faces,
              "MeshData: face_part must be empty or one per face");

  Mesh mesh;
  if (!data.part_names.empty()) {
    mesh.part_names = data.part_names;
    mesh.part_materials = data.part_materials;
    mesh.part_materials.resize(mesh.part_names.size());
  }
  for (size_t i = 0; i < mesh.part_names.size(); ++i) {
    if (mesh.part_names[i].empty()) mesh.part_names[i] = fmt::format("part{}", i);
  }
  mesh.stats.vertices_read = n_vertices;
  mesh.stats.faces_read = n_faces;
  if (n_faces == 0) throw InvalidInput("mesh has no faces", subject);

  // Validate everything before building.
  for (size_t i = 0; i < n_vertices; ++i) {
    RETEX_CHECK_INPUT(finite(data.positions[i]), subject, "vertex {} has a non-finite coordinate", i);
  }
  std::vector<char> used(n_vertices, options.drop_unused_vertices ? 0 : 1);
  for (size_t c = 0; c < n_corners; ++c) {
    const int v = data.corner_vertex[c];
    RETEX_CHECK_INPUT(v >= 0 && static_cast<size_t>(v) < n_vertices, subject,
                      "face corner references vertex {} but the mesh has {} vertices", v, n_vertices);
    used[static_cast<size_t>(v)] = 1;
    if (!data.corner_uv.empty()) {
      const int t = data.corner_uv[c];
      RETEX_CHECK_INPUT(t >= -1 && (t < 0 || static_cast<size_t>(t) < data.uvs.size()), subject,
                        "face corner references UV {} but there are {}", t, data.uvs.size());
    }
    if (!data.corner_normal.empty()) {
      const int n = data.corner_normal[c];
      RETEX_CHECK_INPUT(n >= -1 && (n < 0 || static_cast<size_t>(n) < data.normals.size()), subject,
                        "face corner references normal {} but there are {}", n, data.normals.size());
    }
  }
  for (size_t f = 0; f < data.face_part.size(); ++f) {
    const int p = data.face_part[f];
    RETEX_CHECK_INPUT(p >= 0 && p < mesh.partCount(), subject, "face {} has part id {} but there are {} parts",
                      f, p, mesh.partCount());
  }

  bool any_uv = false;
  for (int t : data.corner_uv) any_uv = any_uv || t >= 0;
  mesh.has_uvs = options.use_uvs && any_uv;
  bool all_normals = options.use_normals && !data.corner_normal.empty();
  for (int n : data.corner_normal) all_normals = all_normals && n >= 0;
  mesh.has_normals = all_normals;

  // Per-input-vertex normal: the average of its corners' normals.
  std::vector<OpenMesh::Vec3f> normal_sum;
  if (mesh.has_normals) {
    normal_sum.assign(n_vertices, OpenMesh::Vec3f(0, 0, 0));
    for (size_t c = 0; c < n_corners; ++c) {
      OpenMesh::Vec3f n = data.normals[static_cast<size_t>(data.corner_normal[c])];
      const float len = n.norm();
      if (len > 0 && std::isfinite(len)) normal_sum[static_cast<size_t>(data.corner_vertex[c])] += n / len;
    }
  }

  TriMesh& tri = mesh.tri;
  std::vector<TriMesh::VertexHandle> handle(n_vertices);
  std::vector<int> origin;  // input vertex of every mesh vertex
  origin.reserve(n_vertices);
  tri.reserve(n_vertices, n_corners, n_faces);
  for (size_t i = 0; i < n_vertices; ++i) {
    if (!used[i]) {
      ++mesh.stats.unused_vertices_dropped;
      continue;
    }
    handle[i] = tri.add_vertex(data.positions[i]);
    origin.push_back(static_cast<int>(i));
  }

  SilenceOpenMeshErrors quiet;
  std::vector<Corner> poly;
  for (size_t f = 0; f < n_faces; ++f) {
    poly.clear();
    for (size_t c = data.face_start[f]; c < data.face_start[f + 1]; ++c) {
      const Corner corner{data.corner_vertex[c], data.corner_uv.empty() ? -1 : data.corner_uv[c],
                          data.corner_normal.empty() ? -1 : data.corner_normal[c]};
      if (!poly.empty() && poly.back().vertex == corner.vertex) continue;  // repeated corner
      poly.push_back(corner);
    }
    while (poly.size() > 1 && poly.front().vertex == poly.back().vertex) poly.pop_back();
    if (poly.size() < 3) {
      ++mesh.stats.degenerate_faces_dropped;
      continue;
    }
    if (poly.size() > 3) ++mesh.stats.polygons_triangulated;
    const int part_id = data.face_part.empty() ? 0 : data.face_part[f];
    for (size_t k = 1; k + 1 < poly.size(); ++k) {
      const std::array<Corner, 3> t{poly[0], poly[k], poly[k + 1]};
      if (t[0].vertex == t[1].vertex || t[1].vertex == t[2].vertex || t[0].vertex == t[2].vertex) {
        ++mesh.stats.degenerate_faces_dropped;
        continue;
      }
      std::array<TriMesh::VertexHandle, 3> vh;
      for (int j = 0; j < 3; ++j) vh[j] = handle[static_cast<size_t>(t[j].vertex)];
      TriMesh::FaceHandle fh = tri.add_face(vh[0], vh[1], vh[2]);
      if (!fh.is_valid()) {
        if (!options.split_non_manifold) {
          throw InvalidInput(fmt::format("face {} is non-manifold (complex edge or vertex)", f), subject);
        }
        for (int j = 0; j < 3; ++j) {
          vh[j] = tri.add_vertex(data.positions[static_cast<size_t>(t[j].vertex)]);
          origin.push_back(t[j].vertex);
        }
        fh = tri.add_face(vh[0], vh[1], vh[2]);
        RETEX_CHECK(fh.is_valid(), "OpenMesh rejected an isolated triangle");
        ++mesh.stats.nonmanifold_faces_split;
        mesh.stats.vertices_duplicated += 3;
      }
      tri.property(mesh.part, fh) = part_id;
      for (auto h : tri.fh_range(fh)) {
        const auto to = tri.to_vertex_handle(h);
        int uv = -1, normal = -1;
        for (int j = 0; j < 3; ++j) {
          if (vh[j] == to) {
            uv = t[j].uv;
            normal = t[j].normal;
          }
        }
        if (mesh.has_normals) {
          // The file's corner normal, unit; zero when unusable (replaced below by the vertex's).
          OpenMesh::Vec3f n = data.normals[static_cast<size_t>(normal)];
          const float len = n.norm();
          tri.set_normal(h, len > 0 && std::isfinite(len) ? OpenMesh::Vec3f(n / len) : OpenMesh::Vec3f(0, 0, 0));
        }
        if (uv >= 0 && mesh.has_uvs) {
          tri.set_texcoord2D(h, data.uvs[static_cast<size_t>(uv)]);
        } else {
          tri.set_texcoord2D(h, OpenMesh::Vec2f(0, 0));
          if (mesh.has_uvs) ++mesh.stats.corners_without_uv;
        }
      }
    }
  }

  if (tri.n_faces() == 0) throw InvalidInput("mesh has no faces (all faces were degenerate)", subject);

  if (mesh.has_normals) {
    tri.update_face_normals();
    for (auto v : tri.vertices()) {
      OpenMesh::Vec3f n = normal_sum[static_cast<size_t>(origin[static_cast<size_t>(v.idx())])];
      const float len = n.norm();
      if (len > 0 && std::isfinite(len)) {
        tri.set_normal(v, n / len);
      } else {
        tri.set_normal(v, tri.calc_vertex_normal(v).normalize_cond());
      }
    }
    for (auto h : tri.halfedges()) {
      if (tri.is_boundary(h)) continue;
      if (!(tri.normal(h).norm() > 0)) tri.set_normal(h, tri.normal(tri.to_vertex_handle(h)));
    }
  } else {
    mesh.updateNormals(kDefaultCreaseAngleDeg);  // face, vertex and corner normals
  }
  return mesh;
}

}  // namespace retex::io
