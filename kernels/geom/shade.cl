// Shading basis: Lambertian shading with shadow-map visibility and ambient occlusion.
// Rules: lib/geom/shading.h. Twin: lib/geom/shading_ref.cpp (same float operations in the
// same order; contraction into fma is off so both round alike).
//
// Per-pixel geometry buffers (from shade_prepare): pos, nrm, fnm = 3 floats per pixel
// (world point, interpolated normal and face normal, both facing the camera); face = the
// rasterizer's face id (0xffffffff where nothing is hit).
// Camera arguments as in raster.cl: r0, r1, r2 = rows of [R | t], k = (fx, fy, cx, cy).
#pragma OPENCL FP_CONTRACT OFF

#ifndef ORTHO
#define ORTHO 0
#endif

#define SH_EMPTY 0xffffffffu

inline float sh_dot(float3 a, float3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

inline float3 sh_to_cam(float4 r0, float4 r1, float4 r2, float3 p) {
  return (float3)(r0.x * p.x + r0.y * p.y + r0.z * p.z + r0.w, r1.x * p.x + r1.y * p.y + r1.z * p.z + r1.w,
                  r2.x * p.x + r2.y * p.y + r2.z * p.z + r2.w);
}

// R^T v for the rotation rows r0, r1, r2.
inline float3 sh_rot_t(float4 r0, float4 r1, float4 r2, float3 v) {
  return (float3)(r0.x * v.x + r1.x * v.y + r2.x * v.z, r0.y * v.x + r1.y * v.y + r2.y * v.z,
                  r0.z * v.x + r1.z * v.y + r2.z * v.z);
}

inline float3 sh_load3(__global const float* a, size_t i) { return (float3)(a[3 * i], a[3 * i + 1], a[3 * i + 2]); }
inline void sh_store3(__global float* a, size_t i, float3 v) {
  a[3 * i] = v.x;
  a[3 * i + 1] = v.y;
  a[3 * i + 2] = v.z;
}

// Per pixel: world point, and the interpolated / face normals flipped towards the camera.
__kernel void shade_prepare(int w, int h, float4 r0, float4 r1, float4 r2, float4 k, float skew,
                            __global const uint* face, __global const float* depth, __global const float* normal,
                            __global const float* face_normal, __global float* pos, __global float* nrm,
                            __global float* fnm) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  if (face[i] == SH_EMPTY) {
    sh_store3(pos, i, (float3)(0.0f));
    sh_store3(nrm, i, (float3)(0.0f));
    sh_store3(fnm, i, (float3)(0.0f));
    return;
  }
  const float z = depth[i];
  const float yn = ((float)y + 0.5f - k.w) / k.y;
  const float xn = ((float)x + 0.5f - k.z - skew * yn) / k.x;
#if ORTHO
  const float3 pc = (float3)(xn, yn, z);
  const float3 vdir = (float3)(0.0f, 0.0f, 1.0f);
#else
  const float3 pc = (float3)(z * xn, z * yn, z);
  const float3 vdir = pc;
#endif
  const float3 p = sh_rot_t(r0, r1, r2, (float3)(pc.x - r0.w, pc.y - r1.w, pc.z - r2.w));
  const float3 v = sh_rot_t(r0, r1, r2, vdir);  // points away from the camera: the test is dot(n, v) > 0
  float3 n = sh_load3(normal, i), f = sh_load3(face_normal, i);
  if (sh_dot(n, v) > 0.0f) n = -n;
  if (sh_dot(f, v) > 0.0f) f = -f;
  sh_store3(pos, i, p);
  sh_store3(nrm, i, n);
  sh_store3(fnm, i, f);
}

// Visibility of world point p from the light camera (lr*, lk; lortho 1 = orthographic)
// through its shadow map smap (s x s camera depths, +inf where empty). f: unit face normal,
// l: unit direction to the light, for the slope-scaled bias.
inline float sh_visible(float3 p, float3 f, float3 l, float4 lr0, float4 lr1, float4 lr2, float4 lk, int lortho,
                        __global const float* smap, int s, float bias_c, float bias_s) {
  const float3 q = sh_to_cam(lr0, lr1, lr2, p);
  float u, v;
  if (lortho) {
    u = lk.x * q.x + lk.z;
    v = lk.y * q.y + lk.w;
  } else {
    u = lk.x * (q.x / q.z) + lk.z;
    v = lk.y * (q.y / q.z) + lk.w;
  }
  const float fs = (float)s;
  if (!(u >= 0.0f && u < fs && v >= 0.0f && v < fs)) return 1.0f;  // also NaN
  const int tx = min((int)floor(u), s - 1), ty = min((int)floor(v), s - 1);
  const float c = fmax(fabs(sh_dot(f, l)), 1e-3f);
  const float tn = fmin(sqrt(fmax(1.0f - c * c, 0.0f)) / c, 10.0f);
  const float texel = lortho ? 1.0f / lk.x : q.z / lk.x;
  const float bias = texel * (bias_c + bias_s * tn);
  return q.z - bias <= smap[(size_t)ty * s + tx] ? 1.0f : 0.0f;
}

// One basis image: light = (dir, 0) directional or (position, 1) point light.
// shadows 0: no visibility test (smap unused); use_ao 1: multiply by ao.
__kernel void shade_light(int w, int h, __global const uint* face, __global const float* pos,
                          __global const float* nrm, __global const float* fnm, float4 light, int shadows,
                          float4 lr0, float4 lr1, float4 lr2, float4 lk, int lortho, __global const float* smap,
                          int s, float bias_c, float bias_s, int use_ao, __global const float* ao,
                          __global float* out) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  if (face[i] == SH_EMPTY) {
    out[i] = 0.0f;
    return;
  }
  const float3 p = sh_load3(pos, i), n = sh_load3(nrm, i), f = sh_load3(fnm, i);
  float3 l = light.xyz;
  if (light.w != 0.0f) {
    const float3 d = (float3)(light.x - p.x, light.y - p.y, light.z - p.z);
    const float len = sqrt(sh_dot(d, d));
    l = len > 0.0f ? d / len : (float3)(0.0f);
  }
  float c = sh_dot(n, l);
  if (!(c > 0.0f)) {
    out[i] = 0.0f;
    return;
  }
  if (shadows) c = c * sh_visible(p, f, l, lr0, lr1, lr2, lk, lortho, smap, s, bias_c, bias_s);
  if (use_ao) c = c * ao[i];
  out[i] = c;
}

// Ambient occlusion, one direction d (orthographic shadow map): num += cos * vis, den += cos.
__kernel void shade_ao_accum(int w, int h, __global const uint* face, __global const float* pos,
                             __global const float* nrm, __global const float* fnm, float4 d, float4 lr0, float4 lr1,
                             float4 lr2, float4 lk, __global const float* smap, int s, float bias_c, float bias_s,
                             __global float* num, __global float* den) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  if (face[i] == SH_EMPTY) return;
  const float3 p = sh_load3(pos, i), n = sh_load3(nrm, i), f = sh_load3(fnm, i);
  const float c = sh_dot(n, d.xyz);
  if (!(c > 0.0f)) return;
  num[i] = num[i] + c * sh_visible(p, f, d.xyz, lr0, lr1, lr2, lk, 1, smap, s, bias_c, bias_s);
  den[i] = den[i] + c;
}

// ao = num / den (1 where den is 0); written over num.
__kernel void shade_ao_finish(int npix, __global float* num, __global const float* den) {
  const int i = get_global_id(0);
  if (i >= npix) return;
  num[i] = den[i] > 0.0f ? num[i] / den[i] : 1.0f;
}
