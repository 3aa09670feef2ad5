// C++ twin of kernels/geom/raster.cl: a plain scanline rasterizer, triangle by
// triangle, row by row over each clipped bounding box, with the kernel's coverage,
// depth and tie rules and the same float operations in the same order.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "core/error.h"
#include "geom/raster.h"
#include "geom/raster_detail.h"

namespace retex::geom::ref {

namespace {

constexpr std::uint32_t kEmpty = 0xffffffffu;

struct V2 {
  float x, y;
};
struct V3 {
  float x, y, z;
};
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 cross3(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
float dot3(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

std::uint32_t asUint(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}
float asFloat(std::uint32_t u) {
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
std::uint32_t depthKey(float z) {
  const std::uint32_t b = asUint(z);
  return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}
float keyDepth(std::uint32_t k) { return asFloat((k & 0x80000000u) ? (k & 0x7fffffffu) : ~k); }

struct Cam {
  detail::CameraF f;
  bool ortho;
  V3 toCam(V3 p) const {
    const auto& r = f.r;
    return {r[0][0] * p.x + r[0][1] * p.y + r[0][2] * p.z + r[0][3],
            r[1][0] * p.x + r[1][1] * p.y + r[1][2] * p.z + r[1][3],
            r[2][0] * p.x + r[2][1] * p.y + r[2][2] * p.z + r[2][3]};
  }
  V2 project(V3 c) const {
    float x = c.x, y = c.y;
    if (!ortho) {
      x = c.x / c.z;
      y = c.y / c.z;
    }
    return {f.k[0] * x + f.skew * y + f.k[2], f.k[1] * y + f.k[3]};
  }
  V2 ray(float px, float py) const {
    const float yn = (py - f.k[3]) / f.k[1];
    const float xn = (px - f.k[2] - f.skew * yn) / f.k[0];
    return {xn, yn};
  }
};

V3 load3(const std::vector<float>& a, size_t f, int corner) {
  const float* p = a.data() + f * 9 + corner * 3;
  return {p[0], p[1], p[2]};
}

struct Tri {
  V2 p[4];
  int n = 0;
  float s = 1;
  int tie[4] = {0, 0, 0, 0};
  float zmin = 0, zmax = 0;
  V3 nrm{};
  float d = 0;
  int x0 = 0, x1 = -1, y0 = 0, y1 = -1;
};

bool setup(const std::vector<float>& pos, size_t f, const Cam& cam, float near, int w, int h, Tri& t) {
  V3 c[3];
  for (int i = 0; i < 3; ++i) c[i] = cam.toCam(load3(pos, f, i));
  V3 q[4];
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const V3 a = c[i], b = c[(i + 1) % 3];
    const bool ain = a.z >= near, bin = b.z >= near;
    if (ain) q[n++] = a;
    if (ain != bin) {
      const V3 in = ain ? a : b, out = ain ? b : a;
      const float u = (near - in.z) / (out.z - in.z);
      q[n++] = {in.x + u * (out.x - in.x), in.y + u * (out.y - in.y), near};
    }
  }
  if (n < 3) return false;
  t.n = n;
  t.zmin = t.zmax = q[0].z;
  for (int i = 0; i < n; ++i) {
    t.p[i] = cam.project(q[i]);
    t.zmin = std::fmin(t.zmin, q[i].z);
    t.zmax = std::fmax(t.zmax, q[i].z);
  }
  float area = 0.0f;
  for (int i = 0; i < n; ++i) {
    const V2 a = t.p[i], b = t.p[(i + 1) % n];
    area += a.x * b.y - a.y * b.x;
  }
  if (!(area != 0.0f)) return false;
  t.s = area > 0.0f ? 1.0f : -1.0f;
  float minx = t.p[0].x, maxx = t.p[0].x, miny = t.p[0].y, maxy = t.p[0].y;
  for (int i = 0; i < n; ++i) {
    const V2 a = t.p[i], b = t.p[(i + 1) % n];
    const float gx = t.s * (a.y - b.y), gy = t.s * (b.x - a.x);
    t.tie[i] = (gx == 0.0f && gy == 0.0f) ? 2 : (gx > 0.0f || (gx == 0.0f && gy > 0.0f)) ? 1 : 0;
    minx = std::fmin(minx, a.x);
    maxx = std::fmax(maxx, a.x);
    miny = std::fmin(miny, a.y);
    maxy = std::fmax(maxy, a.y);
  }
  t.x0 = int(std::fmin(std::fmax(std::ceil(minx - 0.5f), 0.0f), float(w)));
  t.x1 = int(std::fmax(std::fmin(std::floor(maxx - 0.5f), float(w - 1)), -1.0f));
  t.y0 = int(std::fmin(std::fmax(std::ceil(miny - 0.5f), 0.0f), float(h)));
  t.y1 = int(std::fmax(std::fmin(std::floor(maxy - 0.5f), float(h - 1)), -1.0f));
  if (t.x0 > t.x1 || t.y0 > t.y1) return false;
  t.nrm = cross3(c[1] - c[0], c[2] - c[0]);
  t.d = dot3(t.nrm, c[0]);
  return true;
}

bool covers(const Tri& t, float px, float py) {
  for (int i = 0; i < t.n; ++i) {
    if (t.tie[i] == 2) continue;
    const V2 a = t.p[i], b = t.p[(i + 1) % t.n];
    const float e = t.s * ((a.x - px) * (b.y - py) - (a.y - py) * (b.x - px));
    if (e < 0.0f || (e == 0.0f && t.tie[i] == 0)) return false;
  }
  return true;
}

float depthAt(const Tri& t, V2 r, bool ortho) {
  float z = ortho ? (t.d - t.nrm.x * r.x - t.nrm.y * r.y) / t.nrm.z : t.d / (t.nrm.x * r.x + t.nrm.y * r.y + t.nrm.z);
  if (!(z >= t.zmin)) z = t.zmin;
  if (!(z <= t.zmax)) z = t.zmax;
  return z;
}

}  // namespace

RasterMaps rasterize(const MeshCorners& mc, const Camera& camera, const RasterOptions& options) {
  detail::checkRasterInputs(camera, options);
  RETEX_CHECK_INPUT(mc.faces() > 0, "mesh", "mesh has no faces");
  const int w = camera.width, h = camera.height;
  const Cam cam{detail::cameraF(camera), camera.orthographic};
  const float near = options.near_plane;
  std::vector<std::uint32_t> zkey(size_t(w) * h, kEmpty), face(size_t(w) * h, kEmpty);

  // Z-buffer: faces in increasing order, strictly nearer wins, so an exact tie keeps the smaller id.
  for (size_t f = 0; f < mc.faces(); ++f) {
    Tri t;
    if (!setup(mc.positions, f, cam, near, w, h, t)) continue;
    for (int y = t.y0; y <= t.y1; ++y)
      for (int x = t.x0; x <= t.x1; ++x) {
        const float px = float(x) + 0.5f, py = float(y) + 0.5f;
        if (!covers(t, px, py)) continue;
        const std::uint32_t key = depthKey(depthAt(t, cam.ray(px, py), cam.ortho));
        const size_t i = size_t(y) * w + x;
        if (key < zkey[i]) {
          zkey[i] = key;
          face[i] = std::uint32_t(f);
        }
      }
  }

  RasterMaps m;
  m.depth.create(h, w, CV_32FC1);
  m.face.create(h, w, CV_32SC1);
  m.part.create(h, w, CV_32SC1);
  if (options.attributes) {
    m.bary = cv::Mat::zeros(h, w, CV_32FC2);
    m.normal = cv::Mat::zeros(h, w, CV_32FC3);
    m.face_normal = cv::Mat::zeros(h, w, CV_32FC3);
    if (mc.has_uvs) m.uv = cv::Mat::zeros(h, w, CV_32FC2);
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * w + x;
      const std::uint32_t fu = face[i];
      if (fu == kEmpty) {
        m.depth.at<float>(y, x) = std::numeric_limits<float>::infinity();
        m.face.at<int>(y, x) = -1;
        m.part.at<int>(y, x) = -1;
        continue;
      }
      const size_t f = fu;
      const float z = keyDepth(zkey[i]);
      m.depth.at<float>(y, x) = z;
      m.face.at<int>(y, x) = int(fu);
      m.part.at<int>(y, x) = mc.parts[f];
      if (!options.attributes) continue;
      const V3 w0 = load3(mc.positions, f, 0), w1 = load3(mc.positions, f, 1), w2 = load3(mc.positions, f, 2);
      const V3 c0 = cam.toCam(w0), c1 = cam.toCam(w1), c2 = cam.toCam(w2);
      const V2 r = cam.ray(float(x) + 0.5f, float(y) + 0.5f);
      const V3 P = cam.ortho ? V3{r.x, r.y, z} : V3{z * r.x, z * r.y, z};
      const V3 e1 = c1 - c0, e2 = c2 - c0, n = cross3(e1, e2), q = P - c0;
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
      m.bary.at<cv::Vec2f>(y, x) = {b1, b2};
      const V3 n0 = load3(mc.normals, f, 0), n1 = load3(mc.normals, f, 1), n2 = load3(mc.normals, f, 2);
      V3 ni{b0 * n0.x + b1 * n1.x + b2 * n2.x, b0 * n0.y + b1 * n1.y + b2 * n2.y, b0 * n0.z + b1 * n1.z + b2 * n2.z};
      const float li = std::sqrt(dot3(ni, ni));
      if (li > 0.0f) ni = {ni.x / li, ni.y / li, ni.z / li};
      V3 fn = cross3(w1 - w0, w2 - w0);
      const float lf = std::sqrt(dot3(fn, fn));
      if (lf > 0.0f) fn = {fn.x / lf, fn.y / lf, fn.z / lf};
      m.normal.at<cv::Vec3f>(y, x) = {ni.x, ni.y, ni.z};
      m.face_normal.at<cv::Vec3f>(y, x) = {fn.x, fn.y, fn.z};
      if (mc.has_uvs) {
        const float* t = mc.uvs.data() + f * 6;
        m.uv.at<cv::Vec2f>(y, x) = {b0 * t[0] + b1 * t[2] + b2 * t[4], b0 * t[1] + b1 * t[3] + b2 * t[5]};
      }
    }
  return m;
}

RasterMaps rasterize(const io::Mesh& mesh, const Camera& camera, const RasterOptions& options) {
  return rasterize(flattenCorners(mesh), camera, options);
}

}  // namespace retex::geom::ref
