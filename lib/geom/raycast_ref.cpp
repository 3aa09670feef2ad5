// Twin of kernels/geom/raycast.cl: the same float operations in the same order (built with
// -ffp-contract=off).
#include <cmath>
#include <limits>

#include "core/error.h"
#include "geom/raycast.h"

namespace retex::geom::ref {

namespace {

struct F3 {
  float x, y, z;
};
inline F3 sub(F3 a, F3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline float dot(F3 a, F3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline F3 cross(F3 a, F3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }

constexpr float kInf = std::numeric_limits<float>::infinity();

inline float box(const BvhNode& n, F3 o, F3 inv, float tnear0, float tfar0) {
  const F3 a{(n.lo[0] - o.x) * inv.x, (n.lo[1] - o.y) * inv.y, (n.lo[2] - o.z) * inv.z};
  const F3 b{(n.hi[0] - o.x) * inv.x, (n.hi[1] - o.y) * inv.y, (n.hi[2] - o.z) * inv.z};
  const F3 mn{std::fmin(a.x, b.x), std::fmin(a.y, b.y), std::fmin(a.z, b.z)};
  const F3 mx{std::fmax(a.x, b.x), std::fmax(a.y, b.y), std::fmax(a.z, b.z)};
  const float tn = std::fmax(std::fmax(std::fmax(mn.x, mn.y), mn.z), tnear0);
  const float tf = std::fmin(std::fmin(std::fmin(mx.x, mx.y), mx.z), tfar0);
  return tn <= tf ? tn : kInf;
}

}  // namespace

std::vector<RayHit> castRays(const Bvh& bvh, const std::vector<Ray>& rays, const std::vector<int>& ignore) {
  RETEX_CHECK_INPUT(bvh.faces() > 0 && !bvh.nodes.empty(), "mesh", "the BVH has no faces");
  RETEX_CHECK_ARG(ignore.empty() || ignore.size() == rays.size(), "ignore", "ignore has {} entries for {} rays", ignore.size(),
                  rays.size());
  std::vector<RayHit> out(rays.size());
  const BvhNode* nodes = bvh.nodes.data();
  const float* tris = bvh.triangles.data();
  for (size_t i = 0; i < rays.size(); ++i) {
    const Ray& ray = rays[i];
    const F3 o{ray.origin[0], ray.origin[1], ray.origin[2]}, d{ray.dir[0], ray.dir[1], ray.dir[2]};
    const float tmin = ray.tmin;
    float best = ray.tmax;
    int best_face = -1;
    const int skip = ignore.empty() ? -1 : ignore[i];
    const F3 inv{1.0f / d.x, 1.0f / d.y, 1.0f / d.z};
    int stack[kBvhMaxDepth];
    float stack_t[kBvhMaxDepth];
    int sp = 0;
    int node = box(nodes[0], o, inv, tmin, best) == kInf ? -1 : 0;
    auto pop = [&] {
      node = -1;
      while (sp > 0 && node < 0) {
        --sp;
        if (stack_t[sp] < best) node = stack[sp];
      }
    };
    while (node >= 0) {
      const BvhNode& nd = nodes[node];
      if (nd.count > 0) {
        for (int k = nd.first; k < nd.first + nd.count; ++k) {
          const float* t = tris + size_t(k) * 12;
          const F3 v0{t[0], t[1], t[2]}, e1{t[4], t[5], t[6]}, e2{t[8], t[9], t[10]};
          const F3 p = cross(d, e2);
          const float det = dot(e1, p);
          if (det == 0.0f) continue;
          const float id = 1.0f / det;
          const F3 s = sub(o, v0);
          const float u = dot(s, p) * id;
          if (u < 0.0f || u > 1.0f) continue;
          const F3 q = cross(s, e1);
          const float v = dot(d, q) * id;
          if (v < 0.0f || u + v > 1.0f) continue;
          const float th = dot(e2, q) * id;
          if (th > tmin && th < best) {
            const int f = bvh.face[size_t(k)];
            if (f != skip) {
              best = th;
              best_face = f;
            }
          }
        }
        pop();
      } else {
        const int l = node + 1, r = nd.first;
        const float tl = box(nodes[l], o, inv, tmin, best);
        const float tr = box(nodes[r], o, inv, tmin, best);
        if (tl == kInf && tr == kInf) {
          pop();
        } else if (tl == kInf) {
          node = r;
        } else if (tr == kInf) {
          node = l;
        } else {
          const int near_child = tl <= tr ? l : r, far_child = tl <= tr ? r : l;
          if (sp < kBvhMaxDepth) {
            stack[sp] = far_child;
            stack_t[sp] = tl <= tr ? tr : tl;
            ++sp;
          }
          node = near_child;
        }
      }
    }
    out[i] = {best_face >= 0 ? best : -1.0f, best_face};
  }
  return out;
}

}  // namespace retex::geom::ref
