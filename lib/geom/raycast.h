#pragma once
// Ray casting against a triangle mesh: a bounding-volume hierarchy built on the host (binned
// surface-area heuristic), traversed by an OpenCL kernel (kernels/geom/raycast.cl), the
// closest hit per ray (distance and face). Twin: ref::castRays (lib/geom/raycast_ref.cpp).
//
// Rules (kernel and twin share them, float32):
//  - Triangle k of the BVH is (v0, e1 = v1 - v0, e2 = v2 - v0), computed once on the host;
//    the ray (o, d) meets it by Moller-Trumbore: p = d x e2, det = e1 . p (0: parallel or
//    degenerate, never hit), u = (o - v0) . p / det in [0, 1], q = (o - v0) x e1,
//    v = d . q / det >= 0 with u + v <= 1, t = e2 . q / det. Both sides of a triangle count.
//  - A hit needs tmin < t < tmax and a face other than the ray's `ignore` face; the closest
//    such hit wins (t is in units of |d|: d need not be unit length). On equal t the
//    traversal order decides (the same in kernel and twin).
//  - Traversal: depth first from the root, at an inner node the child whose box the ray
//    enters first (slab test, entry distance clamped to tmin) goes first, the other waits on
//    a stack with its entry distance and is skipped once a hit nearer than that is known.
//  - No hit: t = -1, face = -1.
#include <cstdint>
#include <vector>

#include "cl/buffer.h"
#include "cl/context.h"
#include "io/mesh.h"

namespace retex::geom {

struct BvhOptions {
  int leaf_size = 4;  // a node with at most this many triangles becomes a leaf (1..64)
  int bins = 16;      // SAH bins per axis over the centroid bounds (2..256)
  void check() const; // throws InvalidArgument naming the field
};

// One node as the kernel reads it (two float4). count > 0: a leaf over the BVH triangles
// [first, first + count); count == 0: an inner node whose left child is the next node and
// whose right child is node `first`.
struct BvhNode {
  float lo[3];
  std::int32_t first;
  float hi[3];
  std::int32_t count;
};
static_assert(sizeof(BvhNode) == 32, "BvhNode is two float4");

constexpr int kBvhMaxDepth = 64;  // deepest node the build makes (the kernel's stack size)

struct Bvh {
  std::vector<BvhNode> nodes;      // depth first, root at 0
  std::vector<float> triangles;    // 12 floats per BVH triangle: v0, e1, e2 (x, y, z, 0)
  std::vector<std::int32_t> face;  // mesh face of each BVH triangle
  int depth = 0;                   // levels (a single leaf: 1), at most kBvhMaxDepth
  float diagonal = 0;              // bounding-box diagonal of the mesh
  int faces() const { return int(face.size()); }
};

// Builds the hierarchy over 9 floats per face (as MeshCorners::positions). InvalidInput
// ("mesh") for no faces, a size not a multiple of 9 or non-finite positions.
Bvh buildBvh(const std::vector<float>& positions, const BvhOptions& options = {});
Bvh buildBvh(const io::Mesh& mesh, const BvhOptions& options = {});

// A ray; hits count for tmin < t < tmax (t in units of |dir|).
struct Ray {
  float origin[3];
  float tmin;
  float dir[3];
  float tmax;
};
static_assert(sizeof(Ray) == 32, "Ray is two float4");

struct RayHit {
  float t = -1;  // distance along the ray (units of |dir|), -1: no hit
  int face = -1; // mesh face hit, -1: none
};

// The BVH on a device; cast() many times.
class RayCaster {
 public:
  RayCaster(cl::Context& ctx, const Bvh& bvh);
  // Closest hits; `ignore` empty or one face per ray (-1: none). InvalidArgument when
  // ignore's size is neither. An empty ray list gives an empty result.
  std::vector<RayHit> cast(const std::vector<Ray>& rays, const std::vector<int>& ignore = {});
  // The event of the last cast's kernel (device time in benches).
  const ::cl::Event& lastEvent() const { return event_; }

 private:
  cl::Context& ctx_;
  cl::Buffer nodes_, tris_, face_;
  int faces_ = 0;
  ::cl::Event event_;
};

namespace ref {
// Twin of RayCaster::cast.
std::vector<RayHit> castRays(const Bvh& bvh, const std::vector<Ray>& rays, const std::vector<int>& ignore = {});
}  // namespace ref

}  // namespace retex::geom
