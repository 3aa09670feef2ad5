// C++ twin of kernels/geom/shade.cl: the view and the shadow maps from ref::rasterize, then
// per pixel the same float32 operations in the same order as the kernels.
#include <cmath>
#include <vector>

#include "core/error.h"
#include "geom/raster_detail.h"
#include "geom/shading.h"

namespace retex::geom::ref {

namespace {

struct V3 {
  float x, y, z;
};
float dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 neg(V3 a) { return {-a.x, -a.y, -a.z}; }

struct CamF {
  detail::CameraF f;
  V3 toCam(V3 p) const {
    const auto& r = f.r;
    return {r[0][0] * p.x + r[0][1] * p.y + r[0][2] * p.z + r[0][3],
            r[1][0] * p.x + r[1][1] * p.y + r[1][2] * p.z + r[1][3],
            r[2][0] * p.x + r[2][1] * p.y + r[2][2] * p.z + r[2][3]};
  }
  V3 rotT(V3 v) const {
    const auto& r = f.r;
    return {r[0][0] * v.x + r[1][0] * v.y + r[2][0] * v.z, r[0][1] * v.x + r[1][1] * v.y + r[2][1] * v.z,
            r[0][2] * v.x + r[1][2] * v.y + r[2][2] * v.z};
  }
};

// Per-pixel geometry of the view (kernel shade_prepare).
struct Geometry {
  int w = 0, h = 0;
  std::vector<int> face;
  std::vector<V3> pos, nrm, fnm;
};

Geometry prepare(const RasterMaps& m, const Camera& camera) {
  const CamF cam{detail::cameraF(camera)};
  const float* k = cam.f.k;
  Geometry g;
  g.w = camera.width;
  g.h = camera.height;
  const size_t npix = size_t(g.w) * g.h;
  g.face.resize(npix);
  g.pos.assign(npix, {0, 0, 0});
  g.nrm.assign(npix, {0, 0, 0});
  g.fnm.assign(npix, {0, 0, 0});
  for (int y = 0; y < g.h; ++y)
    for (int x = 0; x < g.w; ++x) {
      const size_t i = size_t(y) * g.w + x;
      g.face[i] = m.face.at<int>(y, x);
      if (g.face[i] < 0) continue;
      const float z = m.depth.at<float>(y, x);
      const float yn = (float(y) + 0.5f - k[3]) / k[1];
      const float xn = (float(x) + 0.5f - k[2] - cam.f.skew * yn) / k[0];
      const V3 pc = camera.orthographic ? V3{xn, yn, z} : V3{z * xn, z * yn, z};
      const V3 vdir = camera.orthographic ? V3{0.0f, 0.0f, 1.0f} : pc;
      const auto& r = cam.f.r;
      const V3 p = cam.rotT({pc.x - r[0][3], pc.y - r[1][3], pc.z - r[2][3]});
      const V3 v = cam.rotT(vdir);
      const cv::Vec3f nv = m.normal.at<cv::Vec3f>(y, x), fv = m.face_normal.at<cv::Vec3f>(y, x);
      V3 n{nv[0], nv[1], nv[2]}, f{fv[0], fv[1], fv[2]};
      if (dot(n, v) > 0.0f) n = neg(n);
      if (dot(f, v) > 0.0f) f = neg(f);
      g.pos[i] = p;
      g.nrm[i] = n;
      g.fnm[i] = f;
    }
  return g;
}

// A light camera and its shadow map (kernel sh_visible).
struct Shadow {
  CamF cam;
  bool ortho = true;
  cv::Mat depth;  // CV_32FC1, s x s
  int s = 0;
  float bias_c = 0, bias_s = 0;
  float visible(V3 p, V3 f, V3 l) const {
    const V3 q = cam.toCam(p);
    const float* k = cam.f.k;
    float u, v;
    if (ortho) {
      u = k[0] * q.x + k[2];
      v = k[1] * q.y + k[3];
    } else {
      u = k[0] * (q.x / q.z) + k[2];
      v = k[1] * (q.y / q.z) + k[3];
    }
    const float fs = float(s);
    if (!(u >= 0.0f && u < fs && v >= 0.0f && v < fs)) return 1.0f;
    const int tx = std::min(int(std::floor(u)), s - 1), ty = std::min(int(std::floor(v)), s - 1);
    const float c = std::fmax(std::fabs(dot(f, l)), 1e-3f);
    const float tn = std::fmin(std::sqrt(std::fmax(1.0f - c * c, 0.0f)) / c, 10.0f);
    const float texel = ortho ? 1.0f / k[0] : q.z / k[0];
    const float bias = texel * (bias_c + bias_s * tn);
    return q.z - bias <= depth.at<float>(ty, tx) ? 1.0f : 0.0f;
  }
};

Shadow shadowMap(const MeshCorners& mc, const Camera& sc, const ShadingOptions& o) {
  RasterOptions depth_only;
  depth_only.attributes = false;
  Shadow sh;
  sh.cam = CamF{detail::cameraF(sc)};
  sh.ortho = sc.orthographic;
  sh.depth = rasterize(mc, sc, depth_only).depth;
  sh.s = sc.width;
  sh.bias_c = o.shadow_bias;
  sh.bias_s = o.shadow_slope_bias;
  return sh;
}

}  // namespace

ShadingBasis renderShadingBasis(const MeshCorners& mc, const Camera& camera, const ShadingOptions& options) {
  return renderShadingBasis(mc, camera, options, ShadingScene{});
}

ShadingBasis renderShadingBasis(const MeshCorners& mc, const Camera& camera, const ShadingOptions& options,
                                const ShadingScene& scene) {
  options.check();
  camera.check();
  scene.check(options.lights);
  const bool casters = scene.shadow_casters && scene.shadow_casters->faces() > 0;
  const MeshCorners combined = casters ? detail::concatCorners(mc, *scene.shadow_casters) : MeshCorners{};
  const MeshCorners& shadow_mesh = casters ? combined : mc;
  const detail::LightRig own = detail::lightRig(mc.positions);
  const detail::LightRig rig = scene.light_rig ? *scene.light_rig : own;
  const detail::LightRig frame =
      scene.shadow_frame ? *scene.shadow_frame : casters ? detail::lightRig(combined.positions) : own;
  std::vector<int> indices = scene.lights;
  if (indices.empty())
    for (int i = 0; i < options.lights; ++i) indices.push_back(i);
  const bool explicit_lights = !scene.point_lights.empty();
  const size_t light_count = explicit_lights ? scene.point_lights.size() : indices.size();
  const std::vector<cv::Vec3f> all_dirs = wangLightDirections(options.lights);
  const int s = options.shadow_map_size;
  const Geometry g = prepare(rasterize(mc, camera), camera);
  const size_t npix = size_t(g.w) * g.h;

  ShadingBasis basis;
  basis.coverage.create(g.h, g.w, CV_8UC1);
  for (size_t i = 0; i < npix; ++i) basis.coverage.data[i] = g.face[i] >= 0 ? 255 : 0;

  std::vector<float> ao(npix, 0.0f);
  if (options.ambient_occlusion) {
    std::vector<float> den(npix, 0.0f);
    for (const cv::Vec3f& dv : wangLightDirections(options.ao_directions)) {
      const Shadow sh = shadowMap(shadow_mesh, detail::directionalShadowCamera(frame, dv, s), options);
      const V3 d{dv[0], dv[1], dv[2]};
      for (size_t i = 0; i < npix; ++i) {
        if (g.face[i] < 0) continue;
        const float c = dot(g.nrm[i], d);
        if (!(c > 0.0f)) continue;
        ao[i] = ao[i] + c * sh.visible(g.pos[i], g.fnm[i], d);
        den[i] = den[i] + c;
      }
    }
    for (size_t i = 0; i < npix; ++i) ao[i] = den[i] > 0.0f ? ao[i] / den[i] : 1.0f;
    basis.ambient_occlusion = cv::Mat(g.h, g.w, CV_32FC1, ao.data()).clone();
  }

  const bool point = explicit_lights || options.light_distance > 0;
  for (size_t li = 0; li < light_count; ++li) {
    const cv::Vec3f dv = explicit_lights ? scene.point_lights[li] : all_dirs[size_t(indices[li])];
    const cv::Vec3f p = explicit_lights ? dv
                        : point ? cv::Vec3f(cv::Vec3d(rig.center) + double(options.light_distance) * cv::Vec3d(dv))
                                : dv;
    const Camera sc = point ? detail::pointShadowCamera(frame, p, s) : detail::directionalShadowCamera(frame, dv, s);
    Shadow sh;
    if (options.shadows) sh = shadowMap(shadow_mesh, sc, options);
    cv::Mat im = cv::Mat::zeros(g.h, g.w, CV_32FC1);
    float* out = im.ptr<float>();
    for (size_t i = 0; i < npix; ++i) {
      if (g.face[i] < 0) continue;
      const V3 pp = g.pos[i], n = g.nrm[i], f = g.fnm[i];
      V3 l{p[0], p[1], p[2]};
      if (point) {
        const V3 d{p[0] - pp.x, p[1] - pp.y, p[2] - pp.z};
        const float len = std::sqrt(dot(d, d));
        l = len > 0.0f ? V3{d.x / len, d.y / len, d.z / len} : V3{0, 0, 0};
      }
      float c = dot(n, l);
      if (!(c > 0.0f)) continue;
      if (options.shadows) c = c * sh.visible(pp, f, l);
      if (options.ambient_occlusion) c = c * ao[i];
      out[i] = c;
    }
    basis.images.push_back(im);
    basis.directions.push_back(p);
  }
  detail::flagBlack(basis);
  return basis;
}

ShadingBasis renderShadingBasis(const io::Mesh& mesh, const Camera& camera, const ShadingOptions& options) {
  options.check();
  return renderShadingBasis(flattenCorners(mesh), camera, options);
}

}  // namespace retex::geom::ref
