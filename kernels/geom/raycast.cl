// Ray casting: the closest hit of each ray against a triangle mesh through a BVH built on the
// host (lib/geom/raycast.h has the layout and the rules). Twin: lib/geom/raycast_ref.cpp (the
// same float operations in the same order; contraction into fma is off so both round alike).
//
// nodes: 2 float4 per node: (lo.xyz, first) and (hi.xyz, count) with first/count int bits;
//        count > 0: a leaf over triangles [first, first + count); count == 0: an inner node,
//        left child = this + 1, right child = first.
// tris:  3 float4 per triangle in BVH order: v0, e1 = v1 - v0, e2 = v2 - v0 (w unused).
// tri_face: the mesh face of each BVH triangle.
// rays:  2 float4 per ray: (origin.xyz, tmin) and (dir.xyz, tmax); a hit needs tmin < t < tmax.
// ignore: per ray a face that never counts as a hit (-1: none); read only when has_ignore.
// Output per ray: t (-1 when nothing is hit) and the face (-1 when nothing is hit).
#pragma OPENCL FP_CONTRACT OFF

#define RC_STACK 64

inline float rc_dot(float3 a, float3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline float3 rc_cross(float3 a, float3 b) {
  return (float3)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

// Slab test: the entry distance of the ray into the box, or INFINITY when it misses or
// enters beyond tfar. fmin / fmax drop the NaN of 0 * inf (origin on a slab plane).
inline float rc_box(float3 lo, float3 hi, float3 o, float3 inv, float tnear0, float tfar0) {
  const float3 a = (lo - o) * inv;
  const float3 b = (hi - o) * inv;
  const float3 mn = fmin(a, b), mx = fmax(a, b);
  const float tn = fmax(fmax(fmax(mn.x, mn.y), mn.z), tnear0);
  const float tf = fmin(fmin(fmin(mx.x, mx.y), mx.z), tfar0);
  return tn <= tf ? tn : INFINITY;
}

__kernel void raycast_closest(__global const float4* nodes, __global const float4* tris, __global const int* tri_face,
                              __global const float4* rays, __global const int* ignore, int has_ignore, int n,
                              __global float* out_t, __global int* out_face) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float4 r0 = rays[2 * i], r1 = rays[2 * i + 1];
  const float3 o = r0.xyz, d = r1.xyz;
  const float tmin = r0.w;
  float best = r1.w;
  int best_face = -1;
  const int skip = has_ignore ? ignore[i] : -1;
  const float3 inv = (float3)(1.0f / d.x, 1.0f / d.y, 1.0f / d.z);
  int stack[RC_STACK];
  float stack_t[RC_STACK];  // the entry distance of each waiting node: skipped once a nearer hit is found
  int sp = 0;
  int node = 0;
  if (rc_box(nodes[0].xyz, nodes[1].xyz, o, inv, tmin, best) == INFINITY) node = -1;
  while (node >= 0) {
    const float4 a = nodes[2 * node], b = nodes[2 * node + 1];
    const int first = as_int(a.w), count = as_int(b.w);
    if (count > 0) {
      for (int k = first; k < first + count; ++k) {
        const float3 v0 = tris[3 * k].xyz, e1 = tris[3 * k + 1].xyz, e2 = tris[3 * k + 2].xyz;
        const float3 p = rc_cross(d, e2);
        const float det = rc_dot(e1, p);
        if (det == 0.0f) continue;
        const float id = 1.0f / det;
        const float3 s = o - v0;
        const float u = rc_dot(s, p) * id;
        if (u < 0.0f || u > 1.0f) continue;
        const float3 q = rc_cross(s, e1);
        const float v = rc_dot(d, q) * id;
        if (v < 0.0f || u + v > 1.0f) continue;
        const float t = rc_dot(e2, q) * id;
        if (t > tmin && t < best) {
          const int f = tri_face[k];
          if (f != skip) {
            best = t;
            best_face = f;
          }
        }
      }
      node = -1;
      while (sp > 0 && node < 0) {
        --sp;
        if (stack_t[sp] < best) node = stack[sp];
      }
    } else {
      const int l = node + 1, r = first;
      const float tl = rc_box(nodes[2 * l].xyz, nodes[2 * l + 1].xyz, o, inv, tmin, best);
      const float tr = rc_box(nodes[2 * r].xyz, nodes[2 * r + 1].xyz, o, inv, tmin, best);
      if (tl == INFINITY && tr == INFINITY) {
        node = -1;
        while (sp > 0 && node < 0) {
          --sp;
          if (stack_t[sp] < best) node = stack[sp];
        }
      } else if (tl == INFINITY) {
        node = r;
      } else if (tr == INFINITY) {
        node = l;
      } else {
        // Nearer child first; the farther one waits (the host bounds the depth by RC_STACK).
        const int near_child = tl <= tr ? l : r, far_child = tl <= tr ? r : l;
        if (sp < RC_STACK) {
          stack[sp] = far_child;
          stack_t[sp] = tl <= tr ? tr : tl;
          ++sp;
        }
        node = near_child;
      }
    }
  }
  out_t[i] = best_face >= 0 ? best : -1.0f;
  out_face[i] = best_face;
}
