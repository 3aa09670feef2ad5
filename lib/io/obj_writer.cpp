// Mesh -> Wavefront OBJ text.
#include <cstdint>
#include <cstring>
#include <iterator>
#include <unordered_map>

#include <fmt/format.h>

#include "io/io_util.h"
#include "io/mesh_io.h"
#include "io/obj_detail.h"

namespace retex::io {

namespace detail {

std::string objSafeName(const std::string& name, int part_id) {
  std::string out;
  for (char c : name) out += (c == '#' || c == '\n' || c == '\r' || c == '\t') ? '_' : c;
  std::string_view trimmed = trim(out);
  if (trimmed.empty()) return fmt::format("part{}", part_id);
  return std::string(trimmed);
}

std::string formatObjText(const Mesh& mesh, const ObjTextOptions& options) {
  const TriMesh& tri = mesh.tri;
  std::string out;
  out.reserve(tri.n_vertices() * 40 + tri.n_faces() * 40);
  auto it = std::back_inserter(out);
  fmt::format_to(it, "# retex OBJ: {} vertices, {} faces, {} parts\n", tri.n_vertices(), tri.n_faces(),
                 mesh.partCount());
  if (!options.mtllib.empty()) fmt::format_to(it, "mtllib {}\n", options.mtllib);
  for (auto v : tri.vertices()) {
    const auto& p = tri.point(v);
    fmt::format_to(it, "v {} {} {}\n", p[0], p[1], p[2]);
  }
  // The file's own normals, per corner (deduplicated); none when they were computed (an
  // importer then computes its own, as retex does: io/mesh.h).
  const bool normals = options.write_normals && mesh.has_normals;
  std::vector<int> vn_index;  // per halfedge
  if (normals) {
    vn_index.assign(tri.n_halfedges(), -1);
    std::unordered_map<std::string, int> unique;
    for (auto f : tri.faces()) {
      for (auto h : tri.fh_range(f)) {
        const auto& n = tri.normal(h);
        std::string key(12, '\0');
        std::memcpy(key.data(), &n[0], 12);
        auto [pos, inserted] = unique.emplace(key, static_cast<int>(unique.size()));
        if (inserted) fmt::format_to(it, "vn {} {} {}\n", n[0], n[1], n[2]);
        vn_index[static_cast<size_t>(h.idx())] = pos->second;
      }
    }
  }
  const bool uvs = options.write_uvs && mesh.has_uvs;
  std::vector<int> uv_index;  // per halfedge
  if (uvs) {
    uv_index.assign(tri.n_halfedges(), -1);
    std::unordered_map<std::uint64_t, int> unique;
    for (auto f : tri.faces()) {
      for (auto h : tri.fh_range(f)) {
        const auto& t = tri.texcoord2D(h);
        std::uint32_t bits[2];
        std::memcpy(&bits[0], &t[0], 4);
        std::memcpy(&bits[1], &t[1], 4);
        const std::uint64_t key = (std::uint64_t(bits[0]) << 32) | bits[1];
        auto [pos, inserted] = unique.emplace(key, static_cast<int>(unique.size()));
        if (inserted) fmt::format_to(it, "vt {} {}\n", t[0], t[1]);
        uv_index[static_cast<size_t>(h.idx())] = pos->second;
      }
    }
  }
  std::vector<std::vector<TriMesh::FaceHandle>> by_part(static_cast<size_t>(mesh.partCount()));
  for (auto f : tri.faces()) {
    const int p = mesh.partOf(f);
    if (p >= 0 && p < mesh.partCount()) by_part[static_cast<size_t>(p)].push_back(f);
  }
  for (size_t p = 0; p < by_part.size(); ++p) {
    if (by_part[p].empty()) continue;
    fmt::format_to(it, "g {}\n", objSafeName(mesh.part_names[p], static_cast<int>(p)));
    if (p < options.part_materials.size() && !options.part_materials[p].empty()) {
      fmt::format_to(it, "usemtl {}\n", options.part_materials[p]);
    }
    for (auto f : by_part[p]) {
      out += 'f';
      for (auto h : tri.fh_range(f)) {
        const int v = tri.to_vertex_handle(h).idx() + 1;
        if (uvs && normals) {
          fmt::format_to(it, " {}/{}/{}", v, uv_index[static_cast<size_t>(h.idx())] + 1,
                         vn_index[static_cast<size_t>(h.idx())] + 1);
        } else if (uvs) {
          fmt::format_to(it, " {}/{}", v, uv_index[static_cast<size_t>(h.idx())] + 1);
        } else if (normals) {
          fmt::format_to(it, " {}//{}", v, vn_index[static_cast<size_t>(h.idx())] + 1);
        } else {
          fmt::format_to(it, " {}", v);
        }
      }
      out += '\n';
    }
  }
  return out;
}

}  // namespace detail

std::string formatObj(const Mesh& mesh, const MeshWriteOptions& options) {
  detail::ObjTextOptions text;
  text.write_uvs = options.write_uvs;
  text.write_normals = options.write_normals;
  return detail::formatObjText(mesh, text);
}

}  // namespace retex::io
