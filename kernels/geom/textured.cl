// Textured rendering: bilinear atlas lookup at the rasterizer's UVs, times a shading factor.
// Rules: lib/geom/textured.h. Twin: lib/geom/textured_ref.cpp (same float operations in the
// same order, contraction off).
// tex: tw x th RGBA floats (row 0 at the top); uv: 2 floats per pixel; normal: 3 floats per
// pixel (mesh coordinates); face: 0xffffffff where nothing is hit.
// mode: 0 none, 1 light (light.w = 1: headlight), 2 shading image.
#pragma OPENCL FP_CONTRACT OFF

#ifndef ORTHO
#define ORTHO 0
#endif

inline float4 tx_fetch(__global const float* tex, int tw, int x, int y) {
  __global const float* p = tex + 4 * ((size_t)y * tw + x);
  return (float4)(p[0], p[1], p[2], p[3]);
}

__kernel void textured_shade(int w, int h, float4 r0, float4 r1, float4 r2, float4 k, float skew,
                             __global const uint* face, __global const float* uv, __global const float* normal,
                             __global const float* tex, int tw, int th, int mode, float4 light, float ambient,
                             __global const float* shading, float4 background, __global float* out) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  float4 c = background;
  if (face[i] != 0xffffffffu) {
    const float tu = uv[2 * i] * (float)tw - 0.5f, tv = (1.0f - uv[2 * i + 1]) * (float)th - 0.5f;
    const float fx0 = floor(tu), fy0 = floor(tv);
    const float ax = tu - fx0, ay = tv - fy0;
    const int x0 = clamp((int)fx0, 0, tw - 1), x1 = clamp((int)fx0 + 1, 0, tw - 1);
    const int y0 = clamp((int)fy0, 0, th - 1), y1 = clamp((int)fy0 + 1, 0, th - 1);
    const float4 t00 = tx_fetch(tex, tw, x0, y0), t10 = tx_fetch(tex, tw, x1, y0);
    const float4 t01 = tx_fetch(tex, tw, x0, y1), t11 = tx_fetch(tex, tw, x1, y1);
    const float4 top = t00 + ax * (t10 - t00), bot = t01 + ax * (t11 - t01);
    const float4 t = top + ay * (bot - top);
    float f = 1.0f;
    if (mode == 1) {
      const float yn = ((float)y + 0.5f - k.w) / k.y;
      const float xn = ((float)x + 0.5f - k.z - skew * yn) / k.x;
#if ORTHO
      const float3 vc = (float3)(0.0f, 0.0f, 1.0f);
#else
      const float3 vc = (float3)(xn, yn, 1.0f);
#endif
      // View ray direction in world coordinates: R^T vc.
      const float3 v = (float3)(r0.x * vc.x + r1.x * vc.y + r2.x * vc.z, r0.y * vc.x + r1.y * vc.y + r2.y * vc.z,
                                r0.z * vc.x + r1.z * vc.y + r2.z * vc.z);
      float3 n = (float3)(normal[3 * i], normal[3 * i + 1], normal[3 * i + 2]);
      if (n.x * v.x + n.y * v.y + n.z * v.z > 0.0f) n = -n;
      float3 l = light.xyz;
      if (light.w != 0.0f) {
        const float len = sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
        l = (float3)(-v.x / len, -v.y / len, -v.z / len);
      }
      const float d = n.x * l.x + n.y * l.y + n.z * l.z;
      f = ambient + (1.0f - ambient) * fmax(d, 0.0f);
    } else if (mode == 2) {
      f = shading[i];
    }
    c = (float4)(t.x * f, t.y * f, t.z * f, t.w);
  }
  out[4 * i] = c.x;
  out[4 * i + 1] = c.y;
  out[4 * i + 2] = c.z;
  out[4 * i + 3] = c.w;
}
