// Triangle rasterizer with a correct z-buffer from 32-bit atomics (OpenCL 1.2).
// Rules: lib/geom/raster.h. Twin: lib/geom/raster_ref.cpp (same float operations in
// the same order; contraction into fma is off so both round alike).
//
// Camera arguments: r0, r1, r2 = rows of [R | t] (xyz = R row, w = t component);
// k = (fx, fy, cx, cy); skew = K(0,1). ORTHO (0/1) selects the projection.
// Mesh: pos / nrm = 9 floats per face (3 corners x xyz), uvs = 6 floats per face,
// parts = 1 int per face.
#pragma OPENCL FP_CONTRACT OFF

#ifndef ORTHO
#define ORTHO 0
#endif

#ifndef RT_INT64
#define RT_INT64 0
#endif

#define RT_EMPTY 0xffffffffu

// Order-preserving map float -> uint (for atomic_min on depths of any sign).
inline uint depth_key(float z) {
  const uint b = as_uint(z);
  return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}
inline float key_depth(uint k) { return as_float((k & 0x80000000u) ? (k & 0x7fffffffu) : ~k); }

inline float3 load3(__global const float* a, int f, int corner) {
  __global const float* p = a + (size_t)f * 9 + corner * 3;
  return (float3)(p[0], p[1], p[2]);
}

inline float3 to_cam(float4 r0, float4 r1, float4 r2, float3 p) {
  return (float3)(r0.x * p.x + r0.y * p.y + r0.z * p.z + r0.w, r1.x * p.x + r1.y * p.y + r1.z * p.z + r1.w,
                  r2.x * p.x + r2.y * p.y + r2.z * p.z + r2.w);
}

inline float2 project(float4 k, float skew, float3 c) {
#if ORTHO
  const float x = c.x, y = c.y;
#else
  const float x = c.x / c.z, y = c.y / c.z;
#endif
  return (float2)(k.x * x + skew * y + k.z, k.y * y + k.w);
}

// (x, y) of the camera-space ray through pixel centre (px, py): the ray is
// t * (x, y, 1) for a pinhole camera and (x, y, t) for an orthographic one.
inline float2 ray_xy(float4 k, float skew, float px, float py) {
  const float yn = (py - k.w) / k.y;
  const float xn = (px - k.z - skew * yn) / k.x;
  return (float2)(xn, yn);
}

inline float3 cross3(float3 a, float3 b) {
  return (float3)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
inline float dot3(float3 a, float3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

typedef struct {
  float2 p[4];        // projected clipped polygon
  int n;              // its vertex count (3 or 4)
  float s;            // +1 / -1: orientation, so that inside means every edge value > 0
  int tie[4];         // per edge: 1 = a centre exactly on it is inside, 0 = outside, 2 = zero-length edge (ignored)
  float zmin, zmax;   // camera z range of the clipped polygon
  float3 nrm;         // plane of the (unclipped) triangle in camera space: dot(nrm, X) = d
  float d;
  int x0, x1, y0, y1; // pixel bounding box (inclusive), clamped to the image
} Tri;

// Sets up face f; returns 0 when it covers no pixel centre for sure (clipped away,
// zero area, outside the image).
inline int setup(__global const float* pos, int f, float4 r0, float4 r1, float4 r2, float4 k, float skew,
                 float znear, int w, int h, Tri* t) {
  float3 c[3];
  for (int i = 0; i < 3; ++i) c[i] = to_cam(r0, r1, r2, load3(pos, f, i));
  // Clip against z >= znear; an intersection is interpolated from the inside vertex, so
  // two triangles sharing the edge compute the same point.
  float3 q[4];
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const float3 a = c[i], b = c[(i + 1) % 3];
    const int ain = a.z >= znear, bin = b.z >= znear;
    if (ain) q[n++] = a;
    if (ain != bin) {
      const float3 in = ain ? a : b, out = ain ? b : a;
      const float u = (znear - in.z) / (out.z - in.z);
      q[n++] = (float3)(in.x + u * (out.x - in.x), in.y + u * (out.y - in.y), znear);
    }
  }
  if (n < 3) return 0;
  t->n = n;
  t->zmin = q[0].z;
  t->zmax = q[0].z;
  for (int i = 0; i < n; ++i) {
    t->p[i] = project(k, skew, q[i]);
    t->zmin = fmin(t->zmin, q[i].z);
    t->zmax = fmax(t->zmax, q[i].z);
  }
  float area = 0.0f;
  for (int i = 0; i < n; ++i) {
    const float2 a = t->p[i], b = t->p[(i + 1) % n];
    area += a.x * b.y - a.y * b.x;
  }
  if (!(area != 0.0f)) return 0;  // zero or NaN
  t->s = area > 0.0f ? 1.0f : -1.0f;
  float minx = t->p[0].x, maxx = t->p[0].x, miny = t->p[0].y, maxy = t->p[0].y;
  for (int i = 0; i < n; ++i) {
    const float2 a = t->p[i], b = t->p[(i + 1) % n];
    const float gx = t->s * (a.y - b.y), gy = t->s * (b.x - a.x);  // inward normal of edge a -> b
    t->tie[i] = (gx == 0.0f && gy == 0.0f) ? 2 : (gx > 0.0f || (gx == 0.0f && gy > 0.0f)) ? 1 : 0;
    minx = fmin(minx, a.x);
    maxx = fmax(maxx, a.x);
    miny = fmin(miny, a.y);
    maxy = fmax(maxy, a.y);
  }
  t->x0 = (int)fmin(fmax(ceil(minx - 0.5f), 0.0f), (float)w);
  t->x1 = (int)fmax(fmin(floor(maxx - 0.5f), (float)(w - 1)), -1.0f);
  t->y0 = (int)fmin(fmax(ceil(miny - 0.5f), 0.0f), (float)h);
  t->y1 = (int)fmax(fmin(floor(maxy - 0.5f), (float)(h - 1)), -1.0f);
  if (t->x0 > t->x1 || t->y0 > t->y1) return 0;
  const float3 e1 = c[1] - c[0], e2 = c[2] - c[0];
  t->nrm = cross3(e1, e2);
  t->d = dot3(t->nrm, c[0]);
  return 1;
}

inline int covers(const Tri* t, float px, float py) {
  for (int i = 0; i < t->n; ++i) {
    if (t->tie[i] == 2) continue;
    const float2 a = t->p[i], b = t->p[(i + 1) % t->n];
    const float e = t->s * ((a.x - px) * (b.y - py) - (a.y - py) * (b.x - px));
    if (e < 0.0f || (e == 0.0f && t->tie[i] == 0)) return 0;
  }
  return 1;
}

inline float depth_at(const Tri* t, float2 r) {
#if ORTHO
  float z = (t->d - t->nrm.x * r.x - t->nrm.y * r.y) / t->nrm.z;
#else
  float z = t->d / (t->nrm.x * r.x + t->nrm.y * r.y + t->nrm.z);
#endif
  if (!(z >= t->zmin)) z = t->zmin;  // also NaN
  if (!(z <= t->zmax)) z = t->zmax;
  return z;
}

// Fills zkey and face with RT_EMPTY.
__kernel void raster_clear(__global uint* zkey, __global uint* face, int npix) {
  const int i = get_global_id(0);
  if (i >= npix) return;
  zkey[i] = RT_EMPTY;
  face[i] = RT_EMPTY;
}

// Pass 1, one work item per face: nearest depth key per pixel.
__kernel void raster_depth(__global const float* pos, int nfaces, float4 r0, float4 r1, float4 r2, float4 k,
                           float skew, float znear, int w, int h, __global uint* zkey) {
  const int f = get_global_id(0);
  if (f >= nfaces) return;
  Tri t;
  if (!setup(pos, f, r0, r1, r2, k, skew, znear, w, h, &t)) return;
  for (int y = t.y0; y <= t.y1; ++y)
    for (int x = t.x0; x <= t.x1; ++x) {
      const float px = (float)x + 0.5f, py = (float)y + 0.5f;
      if (!covers(&t, px, py)) continue;
      atomic_min(zkey + (size_t)y * w + x, depth_key(depth_at(&t, ray_xy(k, skew, px, py))));
    }
}

// Pass 2, one work item per face: the smallest face id among those at the nearest depth.
__kernel void raster_face(__global const float* pos, int nfaces, float4 r0, float4 r1, float4 r2, float4 k,
                          float skew, float znear, int w, int h, __global const uint* zkey, __global uint* face) {
  const int f = get_global_id(0);
  if (f >= nfaces) return;
  Tri t;
  if (!setup(pos, f, r0, r1, r2, k, skew, znear, w, h, &t)) return;
  for (int y = t.y0; y <= t.y1; ++y)
    for (int x = t.x0; x <= t.x1; ++x) {
      const float px = (float)x + 0.5f, py = (float)y + 0.5f;
      if (!covers(&t, px, py)) continue;
      const size_t i = (size_t)y * w + x;
      if (depth_key(depth_at(&t, ray_xy(k, skew, px, py))) == zkey[i]) atomic_min(face + i, (uint)f);
    }
}

#if RT_INT64
// One-pass variant (devices with cl_khr_int64_extended_atomics): a 64-bit key
// (depth key << 32 | face id) per pixel; its atom_min is the nearest depth and, on an exact
// tie, the smallest face id: the same winner as raster_depth + raster_face, in one loop.
#pragma OPENCL EXTENSION cl_khr_int64_base_atomics : enable
#pragma OPENCL EXTENSION cl_khr_int64_extended_atomics : enable

__kernel void raster_clear64(__global ulong* zf, int npix) {
  const int i = get_global_id(0);
  if (i >= npix) return;
  zf[i] = 0xfffffffffffffffful;
}

__kernel void raster_depth_face(__global const float* pos, int nfaces, float4 r0, float4 r1, float4 r2, float4 k,
                                float skew, float znear, int w, int h, __global ulong* zf) {
  const int f = get_global_id(0);
  if (f >= nfaces) return;
  Tri t;
  if (!setup(pos, f, r0, r1, r2, k, skew, znear, w, h, &t)) return;
  for (int y = t.y0; y <= t.y1; ++y)
    for (int x = t.x0; x <= t.x1; ++x) {
      const float px = (float)x + 0.5f, py = (float)y + 0.5f;
      if (!covers(&t, px, py)) continue;
      const ulong key = ((ulong)depth_key(depth_at(&t, ray_xy(k, skew, px, py))) << 32) | (ulong)(uint)f;
      atom_min(zf + (size_t)y * w + x, key);
    }
}

// Splits the 64-bit keys into the depth-key and face buffers the resolve passes read.
__kernel void raster_split64(__global const ulong* zf, int npix, __global uint* zkey, __global uint* face) {
  const int i = get_global_id(0);
  if (i >= npix) return;
  const ulong v = zf[i];
  zkey[i] = (uint)(v >> 32);
  face[i] = (uint)v;
}
#endif

// Pass 3 (depth only): depth (+inf where empty) and part (-1).
__kernel void raster_resolve_depth(__global const int* parts, int w, int h, __global const uint* zkey,
                                   __global const uint* face, __global float* depth, __global int* part) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const uint f = face[i];
  depth[i] = f == RT_EMPTY ? INFINITY : key_depth(zkey[i]);
  part[i] = f == RT_EMPTY ? -1 : parts[f];
}

// Pass 3: every attribute of the winning face.
__kernel void raster_resolve(__global const float* pos, __global const float* nrm, __global const float* uvs,
                             __global const int* parts, float4 r0, float4 r1, float4 r2, float4 k, float skew, int w,
                             int h, __global const uint* zkey, __global const uint* face, __global float* depth,
                             __global int* part, __global float* bary, __global float* normal,
                             __global float* face_normal, __global float* uv) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  const uint fu = face[i];
  if (fu == RT_EMPTY) {
    depth[i] = INFINITY;
    part[i] = -1;
    bary[2 * i] = bary[2 * i + 1] = 0.0f;
    uv[2 * i] = uv[2 * i + 1] = 0.0f;
    for (int c = 0; c < 3; ++c) normal[3 * i + c] = face_normal[3 * i + c] = 0.0f;
    return;
  }
  const int f = (int)fu;
  const float z = key_depth(zkey[i]);
  depth[i] = z;
  part[i] = parts[f];
  const float3 w0 = load3(pos, f, 0), w1 = load3(pos, f, 1), w2 = load3(pos, f, 2);
  const float3 c0 = to_cam(r0, r1, r2, w0), c1 = to_cam(r0, r1, r2, w1), c2 = to_cam(r0, r1, r2, w2);
  const float2 r = ray_xy(k, skew, (float)x + 0.5f, (float)y + 0.5f);
#if ORTHO
  const float3 P = (float3)(r.x, r.y, z);
#else
  const float3 P = (float3)(z * r.x, z * r.y, z);
#endif
  const float3 e1 = c1 - c0, e2 = c2 - c0, n = cross3(e1, e2), q = P - c0;
  const float nn = dot3(n, n);
  float b1 = dot3(cross3(q, e2), n) / nn, b2 = dot3(cross3(e1, q), n) / nn;
  if (!(b1 >= 0.0f)) b1 = 0.0f;
  if (!(b2 >= 0.0f)) b2 = 0.0f;
  if (b1 > 1.0f) b1 = 1.0f;
  if (b2 > 1.0f) b2 = 1.0f;
  if (b1 + b2 > 1.0f) {
    const float sum = b1 + b2;
    b1 = b1 / sum;
    b2 = b2 / sum;
  }
  const float b0 = 1.0f - b1 - b2;
  bary[2 * i] = b1;
  bary[2 * i + 1] = b2;
  const float3 n0 = load3(nrm, f, 0), n1 = load3(nrm, f, 1), n2 = load3(nrm, f, 2);
  float3 ni = (float3)(b0 * n0.x + b1 * n1.x + b2 * n2.x, b0 * n0.y + b1 * n1.y + b2 * n2.y,
                       b0 * n0.z + b1 * n1.z + b2 * n2.z);
  const float li = sqrt(dot3(ni, ni));
  if (li > 0.0f) ni = ni / li;
  float3 fn = cross3(w1 - w0, w2 - w0);
  const float lf = sqrt(dot3(fn, fn));
  if (lf > 0.0f) fn = fn / lf;
  normal[3 * i] = ni.x;
  normal[3 * i + 1] = ni.y;
  normal[3 * i + 2] = ni.z;
  face_normal[3 * i] = fn.x;
  face_normal[3 * i + 1] = fn.y;
  face_normal[3 * i + 2] = fn.z;
  __global const float* t = uvs + (size_t)f * 6;
  uv[2 * i] = b0 * t[0] + b1 * t[2] + b2 * t[4];
  uv[2 * i + 1] = b0 * t[1] + b1 * t[3] + b2 * t[5];
}
