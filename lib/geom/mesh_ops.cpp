#include "geom/mesh_ops.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>

#include "core/error.h"
#include "geom/views.h"

namespace retex::geom {

namespace {

cv::Vec3d toVec(const OpenMesh::Vec3f& p) { return {p[0], p[1], p[2]}; }

struct Box {
  cv::Vec3d lo, hi;
  cv::Vec3d center() const { return 0.5 * (lo + hi); }
  cv::Vec3d extent() const { return hi - lo; }
};

Box meshBox(const io::Mesh& mesh) {
  RETEX_CHECK_INPUT(mesh.vertexCount() > 0, "mesh", "mesh has no vertices");
  const auto [lo, hi] = mesh.bounds();
  Box b{toVec(lo), toVec(hi)};
  const cv::Vec3d e = b.extent();
  RETEX_CHECK_INPUT(std::max({e[0], e[1], e[2]}) > 0 && std::isfinite(cv::norm(e)), "mesh",
                    "mesh has zero or non-finite extent");
  return b;
}

// Union-find over part ids.
int findRoot(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

Similarity normalizeUnitBox(const io::Mesh& mesh) {
  const Box b = meshBox(mesh);
  const cv::Vec3d e = b.extent();
  Similarity s;
  s.scale = 1.0 / std::max({e[0], e[1], e[2]});
  s.translation = -s.scale * b.center();
  return s;
}

Similarity normalizeUnitDiameter(const io::Mesh& mesh) {
  const Box b = meshBox(mesh);
  Similarity s;
  s.scale = 1.0 / cv::norm(b.extent());
  s.translation = -s.scale * b.center();
  return s;
}

Camera transformCamera(const Camera& camera, const Similarity& s) {
  RETEX_CHECK_ARG(s.scale > 0 && std::isfinite(s.scale), "scale", "similarity scale must be > 0, got {}", s.scale);
  Camera c = camera;
  c.t = s.scale * camera.t - camera.R * s.translation;
  if (camera.orthographic) {
    c.K(0, 0) /= s.scale;
    c.K(0, 1) /= s.scale;
    c.K(1, 1) /= s.scale;
  }
  return c;
}

void PartAdjacencyOptions::check() const {
  RETEX_CHECK_ARG(epsilon > 0 && std::isfinite(epsilon), "epsilon", "epsilon must be > 0, got {}", epsilon);
}

std::vector<std::vector<int>> partAdjacency(const io::Mesh& mesh, const PartAdjacencyOptions& options) {
  options.check();
  const int parts = mesh.partCount();
  std::vector<std::vector<int>> adjacency(parts);
  if (mesh.faceCount() == 0) return adjacency;
  const Box box = meshBox(mesh);
  const double eps = options.epsilon * cv::norm(box.extent());

  // Unique (vertex, part) pairs: a vertex shared by faces of two parts makes them adjacent too.
  struct Entry {
    cv::Vec3d p;
    int part;
  };
  std::vector<Entry> entries;
  {
    std::vector<std::vector<int>> seen(mesh.vertexCount());
    for (const auto f : mesh.tri.faces()) {
      const int part = mesh.partOf(f);
      for (const auto v : f.vertices()) {
        auto& s = seen[v.idx()];
        if (std::find(s.begin(), s.end(), part) != s.end()) continue;
        s.push_back(part);
        entries.push_back({toVec(mesh.tri.point(v)), part});
      }
    }
  }
  // Uniform grid of cell size eps; neighbours are in the 27 surrounding cells.
  auto cellOf = [&](const cv::Vec3d& p) {
    return std::array<std::int64_t, 3>{std::int64_t(std::floor((p[0] - box.lo[0]) / eps)),
                                       std::int64_t(std::floor((p[1] - box.lo[1]) / eps)),
                                       std::int64_t(std::floor((p[2] - box.lo[2]) / eps))};
  };
  auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return std::uint64_t(x) * 0x9E3779B97F4A7C15ull ^ std::uint64_t(y) * 0xC2B2AE3D27D4EB4Full ^
           std::uint64_t(z) * 0x165667B19E3779F9ull;
  };
  std::unordered_multimap<std::uint64_t, int> grid;
  grid.reserve(entries.size());
  for (int i = 0; i < int(entries.size()); ++i) {
    const auto c = cellOf(entries[i].p);
    grid.emplace(key(c[0], c[1], c[2]), i);
  }
  std::vector<std::vector<char>> touch(parts, std::vector<char>(parts, 0));
  for (const auto& e : entries) {
    const auto c = cellOf(e.p);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto range = grid.equal_range(key(c[0] + dx, c[1] + dy, c[2] + dz));
          for (auto it = range.first; it != range.second; ++it) {
            const Entry& o = entries[it->second];
            if (o.part == e.part || touch[e.part][o.part]) continue;
            if (cv::norm(o.p - e.p) <= eps) touch[e.part][o.part] = touch[o.part][e.part] = 1;
          }
        }
  }
  for (int i = 0; i < parts; ++i)
    for (int j = 0; j < parts; ++j)
      if (touch[i][j]) adjacency[i].push_back(j);
  return adjacency;
}

void SymmetryOptions::check() const {
  RETEX_CHECK_ARG(tolerance > 0 && std::isfinite(tolerance), "tolerance", "tolerance must be > 0, got {}", tolerance);
  RETEX_CHECK_ARG(area_tolerance >= 0 && std::isfinite(area_tolerance), "area_tolerance",
                  "area_tolerance must be >= 0, got {}", area_tolerance);
}

SymmetryGroups symmetricPartGroups(const io::Mesh& mesh, const SymmetryOptions& options) {
  options.check();
  const Box box = meshBox(mesh);
  const double tol = options.tolerance * cv::norm(box.extent());
  const int parts = mesh.partCount();

  // Per-part bbox and surface area.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Box> pbox(parts, Box{{inf, inf, inf}, {-inf, -inf, -inf}});
  std::vector<double> area(parts, 0.0);
  std::vector<char> present(parts, 0);
  for (const auto f : mesh.tri.faces()) {
    const int part = mesh.partOf(f);
    present[part] = 1;
    std::array<cv::Vec3d, 3> p;
    int k = 0;
    for (const auto v : f.vertices()) {
      p[k] = toVec(mesh.tri.point(v));
      for (int a = 0; a < 3; ++a) {
        pbox[part].lo[a] = std::min(pbox[part].lo[a], p[k][a]);
        pbox[part].hi[a] = std::max(pbox[part].hi[a], p[k][a]);
      }
      if (++k == 3) break;
    }
    area[part] += 0.5 * cv::norm((p[1] - p[0]).cross(p[2] - p[0]));
  }

  auto mirrors = [&](int i, int j, int axis, double plane, double* error) {
    cv::Vec3d c = pbox[i].center();
    c[axis] = 2 * plane - c[axis];
    const double dc = cv::norm(c - pbox[j].center());
    const double de = cv::norm(pbox[i].extent() - pbox[j].extent());
    const double amax = std::max(area[i], area[j]);
    const bool area_ok = amax == 0 || std::abs(area[i] - area[j]) <= options.area_tolerance * amax;
    if (error) *error = dc;
    return dc <= tol && de <= tol && area_ok;
  };

  SymmetryGroups best;
  int best_matched = 0, best_paired = 0;
  double best_error = inf;
  for (int axis = 0; axis < 3; ++axis) {
    const double plane = box.center()[axis];
    int matched = 0, paired = 0;
    double total_error = 0;
    for (int i = 0; i < parts; ++i) {
      if (!present[i]) continue;
      double best_e = inf;
      bool has_partner = false;
      for (int j = 0; j < parts; ++j) {
        double e = 0;
        if (present[j] && mirrors(i, j, axis, plane, &e)) {
          best_e = std::min(best_e, e);
          has_partner = has_partner || j != i;
        }
      }
      if (best_e < inf) {
        ++matched;
        paired += has_partner ? 1 : 0;
        total_error += best_e;
      }
    }
    const bool better = matched > best_matched || (matched == best_matched && paired > best_paired) ||
                        (matched == best_matched && paired == best_paired && matched > 0 && total_error < best_error);
    if (better) {
      best_matched = matched;
      best_paired = paired;
      best_error = total_error;
      best.axis = axis;
      best.plane = plane;
    }
  }
  if (best.axis < 0) return best;

  std::vector<int> parent(parts);
  std::iota(parent.begin(), parent.end(), 0);
  for (int i = 0; i < parts; ++i) {
    if (!present[i]) continue;
    if (mirrors(i, i, best.axis, best.plane, nullptr)) best.self_symmetric.push_back(i);
    for (int j = i + 1; j < parts; ++j)
      if (present[j] && mirrors(i, j, best.axis, best.plane, nullptr))
        parent[findRoot(parent, j)] = findRoot(parent, i);
  }
  std::vector<std::vector<int>> by_root(parts);
  for (int i = 0; i < parts; ++i)
    if (present[i]) by_root[findRoot(parent, i)].push_back(i);
  for (auto& g : by_root)
    if (g.size() >= 2) best.groups.push_back(g);
  std::sort(best.groups.begin(), best.groups.end());
  return best;
}

}  // namespace retex::geom
