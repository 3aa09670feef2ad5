#include "geom/raycast.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"

namespace retex::geom {

void BvhOptions::check() const {
  RETEX_CHECK_ARG(leaf_size >= 1 && leaf_size <= 64, "leaf_size", "leaf_size must be in [1, 64], got {}", leaf_size);
  RETEX_CHECK_ARG(bins >= 2 && bins <= 256, "bins", "bins must be in [2, 256], got {}", bins);
}

namespace {

struct Box {
  std::array<float, 3> lo{std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                          std::numeric_limits<float>::infinity()};
  std::array<float, 3> hi{-std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                          -std::numeric_limits<float>::infinity()};
  void grow(const Box& b) {
    for (int j = 0; j < 3; ++j) lo[j] = std::min(lo[j], b.lo[j]), hi[j] = std::max(hi[j], b.hi[j]);
  }
  void grow(const float* p) {
    for (int j = 0; j < 3; ++j) lo[j] = std::min(lo[j], p[j]), hi[j] = std::max(hi[j], p[j]);
  }
  bool empty() const { return lo[0] > hi[0]; }
  double area() const {
    if (empty()) return 0;
    const double x = hi[0] - lo[0], y = hi[1] - lo[1], z = hi[2] - lo[2];
    return 2 * (x * y + y * z + z * x);
  }
};

struct Builder {
  const std::vector<float>& pos;
  const BvhOptions& o;
  std::vector<Box> box;                 // per face
  std::vector<std::array<float, 3>> c;  // centroid per face
  std::vector<std::int32_t> order;      // face order being partitioned
  std::vector<BvhNode> nodes;
  int depth = 0;

  BvhNode leaf(const Box& b, int begin, int end) const {
    BvhNode n{};
    for (int j = 0; j < 3; ++j) n.lo[j] = b.lo[j], n.hi[j] = b.hi[j];
    n.first = begin;
    n.count = end - begin;
    return n;
  }

  // Builds the subtree of order[begin, end) at nodes.size(); returns its index.
  int build(int begin, int end, int level) {
    depth = std::max(depth, level);
    Box b, cb;
    for (int i = begin; i < end; ++i) {
      b.grow(box[size_t(order[size_t(i)])]);
      cb.grow(c[size_t(order[size_t(i)])].data());
    }
    const int index = int(nodes.size());
    const int count = end - begin;
    nodes.push_back(leaf(b, begin, end));
    if (count <= o.leaf_size || level >= kBvhMaxDepth) return index;
    // Binned SAH over the centroid bounds: the cheapest plane of every axis.
    const int nb = o.bins;
    double best_cost = std::numeric_limits<double>::infinity();
    int best_axis = -1, best_split = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const float extent = cb.hi[size_t(axis)] - cb.lo[size_t(axis)];
      if (!(extent > 0)) continue;
      std::vector<Box> bb(static_cast<size_t>(nb));
      std::vector<int> bc(size_t(nb), 0);
      for (int i = begin; i < end; ++i) {
        const int f = order[size_t(i)];
        const int k = std::min(nb - 1, int(double(c[size_t(f)][size_t(axis)] - cb.lo[size_t(axis)]) / extent * nb));
        bb[size_t(k)].grow(box[size_t(f)]);
        ++bc[size_t(k)];
      }
      std::vector<double> right_area(size_t(nb), 0);
      std::vector<int> right_count(size_t(nb), 0);
      Box acc;
      int cnt = 0;
      for (int k = nb - 1; k > 0; --k) {
        acc.grow(bb[size_t(k)]);
        cnt += bc[size_t(k)];
        right_area[size_t(k)] = acc.area();
        right_count[size_t(k)] = cnt;
      }
      Box left;
      int lc = 0;
      for (int k = 1; k < nb; ++k) {  // split: bins [0, k) left, [k, nb) right
        left.grow(bb[size_t(k - 1)]);
        lc += bc[size_t(k - 1)];
        if (lc == 0 || right_count[size_t(k)] == 0) continue;
        const double cost = left.area() * lc + right_area[size_t(k)] * right_count[size_t(k)];
        if (cost < best_cost) best_cost = cost, best_axis = axis, best_split = k;
      }
    }
    int mid;
    if (best_axis < 0) {
      // Every centroid in one point: split the range in half.
      mid = begin + count / 2;
    } else {
      // A leaf when splitting costs more than intersecting every triangle (traversal cost 1).
      if (count <= 2 * o.leaf_size && b.area() + best_cost >= b.area() * count) return index;
      const int axis = best_axis;
      const float lo = cb.lo[size_t(axis)], extent = cb.hi[size_t(axis)] - lo;
      auto it = std::stable_partition(order.begin() + begin, order.begin() + end, [&](std::int32_t f) {
        return std::min(nb - 1, int(double(c[size_t(f)][size_t(axis)] - lo) / extent * nb)) < best_split;
      });
      mid = int(it - order.begin());
    }
    nodes[size_t(index)].count = 0;
    build(begin, mid, level + 1);
    const int right = build(mid, end, level + 1);
    nodes[size_t(index)].first = right;
    return index;
  }
};

}  // namespace

Bvh buildBvh(const std::vector<float>& positions, const BvhOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!positions.empty(), "mesh", "mesh has no faces (nothing to cast rays against)");
  RETEX_CHECK_INPUT(positions.size() % 9 == 0, "mesh", "{} position floats is not 9 per face", positions.size());
  RETEX_CHECK_INPUT(positions.size() / 9 < size_t(1) << 30, "mesh", "mesh has too many faces ({})", positions.size() / 9);
  for (float v : positions) RETEX_CHECK_INPUT(std::isfinite(v), "mesh", "mesh has a non-finite vertex position");
  const int n = int(positions.size() / 9);
  Builder b{positions, options, {}, {}, {}, {}, 0};
  b.box.resize(size_t(n));
  b.c.resize(size_t(n));
  b.order.resize(size_t(n));
  Box all;
  for (int f = 0; f < n; ++f) {
    const float* p = &positions[size_t(f) * 9];
    for (int k = 0; k < 3; ++k) b.box[size_t(f)].grow(p + 3 * k);
    for (int j = 0; j < 3; ++j) b.c[size_t(f)][size_t(j)] = (p[j] + p[3 + j] + p[6 + j]) / 3.0f;
    b.order[size_t(f)] = f;
    all.grow(b.box[size_t(f)]);
  }
  b.nodes.reserve(size_t(2 * n));
  b.build(0, n, 1);
  Bvh out;
  out.nodes = std::move(b.nodes);
  out.depth = b.depth;
  out.face = b.order;
  out.triangles.resize(size_t(n) * 12);
  for (int k = 0; k < n; ++k) {
    const float* p = &positions[size_t(out.face[size_t(k)]) * 9];
    float* t = &out.triangles[size_t(k) * 12];
    for (int j = 0; j < 3; ++j) {
      t[j] = p[j];
      t[4 + j] = p[3 + j] - p[j];
      t[8 + j] = p[6 + j] - p[j];
    }
    t[3] = t[7] = t[11] = 0;
  }
  const double dx = all.hi[0] - all.lo[0], dy = all.hi[1] - all.lo[1], dz = all.hi[2] - all.lo[2];
  out.diagonal = float(std::sqrt(dx * dx + dy * dy + dz * dz));
  return out;
}

Bvh buildBvh(const io::Mesh& mesh, const BvhOptions& options) {
  RETEX_CHECK_INPUT(mesh.faceCount() > 0, "mesh", "mesh has no faces (nothing to cast rays against)");
  std::vector<float> p;
  p.reserve(mesh.faceCount() * 9);
  for (auto f : mesh.tri.faces())
    for (auto v : mesh.tri.fv_range(f)) {
      const auto& q = mesh.tri.point(v);
      p.insert(p.end(), {q[0], q[1], q[2]});
    }
  return buildBvh(p, options);
}

RayCaster::RayCaster(cl::Context& ctx, const Bvh& bvh) : ctx_(ctx), faces_(bvh.faces()) {
  RETEX_CHECK_INPUT(faces_ > 0 && !bvh.nodes.empty(), "mesh", "the BVH has no faces");
  RETEX_CHECK_ARG(bvh.depth <= kBvhMaxDepth, "depth", "BVH depth {} exceeds {}", bvh.depth, kBvhMaxDepth);
  nodes_ = cl::Buffer(ctx, bvh.nodes.size() * sizeof(BvhNode));
  nodes_.write(bvh.nodes.data(), nodes_.bytes());
  tris_ = cl::Buffer(ctx, bvh.triangles.size() * sizeof(float));
  tris_.write(bvh.triangles.data(), tris_.bytes());
  face_ = cl::Buffer(ctx, bvh.face.size() * sizeof(std::int32_t));
  face_.write(bvh.face.data(), face_.bytes());
}

std::vector<RayHit> RayCaster::cast(const std::vector<Ray>& rays, const std::vector<int>& ignore) {
  RETEX_CHECK_ARG(ignore.empty() || ignore.size() == rays.size(), "ignore", "ignore has {} entries for {} rays", ignore.size(),
                  rays.size());
  RETEX_CHECK_ARG(rays.size() < size_t(1) << 31, "rays", "too many rays ({})", rays.size());
  std::vector<RayHit> out(rays.size());
  if (rays.empty()) return out;
  const int n = int(rays.size());
  cl::Buffer dr(ctx_, rays.size() * sizeof(Ray));
  dr.write(rays.data(), dr.bytes());
  const int has_ignore = ignore.empty() ? 0 : 1;
  cl::Buffer di(ctx_, std::max<size_t>(1, ignore.size()) * sizeof(int));
  if (has_ignore) di.write(ignore.data(), di.bytes());
  cl::Buffer dt(ctx_, size_t(n) * sizeof(float)), df(ctx_, size_t(n) * sizeof(int));
  auto k = ctx_.kernel("geom/raycast", "raycast_closest");
  event_ = ctx_.run(k, {size_t(n), 1}, nodes_, tris_, face_, dr, di, has_ignore, n, dt, df);
  std::vector<float> t(static_cast<size_t>(n));
  std::vector<int> f(static_cast<size_t>(n));
  dt.read(t.data(), dt.bytes());
  df.read(f.data(), df.bytes());
  for (size_t i = 0; i < out.size(); ++i) out[i] = {t[i], f[i]};
  return out;
}

}  // namespace retex::geom
