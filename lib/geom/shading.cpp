#include "geom/shading.h"

#include "core/memory.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "cl/buffer.h"
#include "core/error.h"
#include "core/log.h"
#include "geom/raster_detail.h"

namespace retex::geom {

std::vector<cv::Vec3f> wangLightDirections(int n) {
  RETEX_CHECK_ARG(n >= 1, "lights", "the number of lights must be at least 1, got {}", n);
  const double pi = 3.14159265358979323846;
  std::vector<cv::Vec3f> dirs;
  dirs.reserve(size_t(n));
  for (int k = 1; k <= n; ++k) {
    const double u = std::asin(1.0 - (2.0 * k - 1.0) / n);
    const double v = u * std::sqrt(n * pi);
    dirs.emplace_back(float(std::cos(u) * std::cos(v)), float(std::cos(u) * std::sin(v)), float(std::sin(u)));
  }
  return dirs;
}

void ShadingOptions::check() const {
  RETEX_CHECK_ARG(lights >= 1 && lights <= 10000, "lights", "lights must be in 1..10000, got {}", lights);
  RETEX_CHECK_ARG(std::isfinite(light_distance) && light_distance >= 0, "light_distance",
                  "light_distance must be 0 (directional) or a positive distance, got {}", light_distance);
  RETEX_CHECK_ARG(shadow_map_size >= 16 && shadow_map_size <= 8192, "shadow_map_size",
                  "shadow_map_size must be in 16..8192, got {}", shadow_map_size);
  RETEX_CHECK_ARG(ao_directions >= 1 && ao_directions <= 4096, "ao_directions",
                  "ao_directions must be in 1..4096, got {}", ao_directions);
  RETEX_CHECK_ARG(std::isfinite(shadow_bias) && shadow_bias >= 0, "shadow_bias",
                  "shadow_bias must be finite and >= 0, got {}", shadow_bias);
  RETEX_CHECK_ARG(std::isfinite(shadow_slope_bias) && shadow_slope_bias >= 0, "shadow_slope_bias",
                  "shadow_slope_bias must be finite and >= 0, got {}", shadow_slope_bias);
}

int ShadingBasis::blackCount() const { return int(std::count(black.begin(), black.end(), true)); }

cv::Mat toGamma(const cv::Mat& linear, float gamma) {
  RETEX_CHECK_ARG(gamma > 0 && std::isfinite(gamma), "gamma", "gamma must be positive, got {}", gamma);
  RETEX_CHECK_ARG(linear.depth() == CV_32F, "linear", "toGamma takes a CV_32F image");
  cv::Mat out = linear.clone();
  const float inv = 1.0f / gamma;
  cv::Mat flat = out.reshape(1);  // shares out's data (a clone is continuous)
  flat.forEach<float>([inv](float& v, const int*) {
    v = v > 0.0f ? (v < 1.0f ? std::pow(v, inv) : 1.0f) : 0.0f;  // also NaN -> 0
  });
  return out;
}

cv::Mat skyShading(const ShadingBasis& basis) {
  RETEX_CHECK_ARG(!basis.images.empty(), "basis", "skyShading needs at least one image");
  cv::Mat sum = cv::Mat::zeros(basis.images[0].size(), CV_32FC1);
  for (const cv::Mat& im : basis.images) sum += im;
  sum *= 4.0 / double(basis.images.size());
  return cv::min(sum, 1.0);
}

namespace detail {

LightRig lightRig(const std::vector<float>& p) {
  RETEX_CHECK_INPUT(!p.empty(), "mesh", "mesh has no faces");
  cv::Vec3d lo(p[0], p[1], p[2]), hi = lo;
  for (size_t i = 0; i + 2 < p.size(); i += 3)
    for (int j = 0; j < 3; ++j) {
      lo[j] = std::min(lo[j], double(p[i + j]));
      hi[j] = std::max(hi[j], double(p[i + j]));
    }
  LightRig rig;
  rig.center = 0.5 * (lo + hi);
  rig.radius = 0.5 * cv::norm(hi - lo);
  RETEX_CHECK_INPUT(std::isfinite(rig.radius) && rig.radius > 0, "mesh", "mesh has zero or non-finite extent");
  return rig;
}

namespace {
constexpr double kFrame = 1.02;  // the bounding sphere grown by 2% fills the shadow map
cv::Vec3d upFor(const cv::Vec3d& dir) { return std::abs(dir[1]) < 0.9 * cv::norm(dir) ? cv::Vec3d(0, 1, 0) : cv::Vec3d(1, 0, 0); }
}  // namespace

Camera directionalShadowCamera(const LightRig& rig, const cv::Vec3f& dir, int size) {
  const cv::Vec3d d = cv::normalize(cv::Vec3d(dir));
  const double r = rig.radius * kFrame;
  Camera c = lookAt(rig.center + 2.0 * r * d, rig.center, upFor(d));
  c.orthographic = true;
  c.width = c.height = size;
  const double f = size / (2.0 * r);
  c.K = cv::Matx33d(f, 0, size / 2.0, 0, f, size / 2.0, 0, 0, 1);
  return c;
}

Camera pointShadowCamera(const LightRig& rig, const cv::Vec3f& pos, int size) {
  const cv::Vec3d p(pos);
  const double dist = cv::norm(p - rig.center);
  const double r = rig.radius * kFrame;
  RETEX_CHECK_ARG(dist > r, "light_distance",
                  "a point light must lie outside the mesh's bounding sphere (radius {:.6g}, light at {:.6g})", r, dist);
  Camera c = lookAt(p, rig.center, upFor(rig.center - p));
  c.width = c.height = size;
  const double f = (size / 2.0) / std::tan(std::asin(r / dist));
  c.K = cv::Matx33d(f, 0, size / 2.0, 0, f, size / 2.0, 0, 0, 1);
  return c;
}

}  // namespace detail

namespace {

cl_float4 f4(float a, float b, float c, float d) { return cl_float4{{a, b, c, d}}; }

struct CamArgs {
  cl_float4 r0, r1, r2, k;
  float skew;
};
CamArgs camArgs(const Camera& cam) {
  const detail::CameraF f = detail::cameraF(cam);
  return {f4(f.r[0][0], f.r[0][1], f.r[0][2], f.r[0][3]), f4(f.r[1][0], f.r[1][1], f.r[1][2], f.r[1][3]),
          f4(f.r[2][0], f.r[2][1], f.r[2][2], f.r[2][3]), f4(f.k[0], f.k[1], f.k[2], f.k[3]), f.skew};
}

void warnBlack(const ShadingBasis& b) {
  const int n = b.blackCount();
  if (n == 0) return;
  std::string list;
  for (size_t i = 0; i < b.black.size(); ++i)
    if (b.black[i]) list += (list.empty() ? "" : ", ") + std::to_string(i);
  log().warn("shading basis: {} of {} images are fully black over the mesh (lights {})", n, b.black.size(), list);
}

}  // namespace

namespace detail {
// Flags images that are 0 on every covered pixel (all of them when nothing is covered).
void flagBlack(ShadingBasis& b) {
  b.black.assign(b.images.size(), true);
  for (size_t i = 0; i < b.images.size(); ++i) {
    double hi = 0;
    if (cv::countNonZero(b.coverage) > 0) cv::minMaxLoc(b.images[i], nullptr, &hi, nullptr, nullptr, b.coverage);
    b.black[i] = !(hi > 0);
  }
  warnBlack(b);
}
}  // namespace detail

void ShadingScene::check(int basis_lights) const {
  std::vector<char> seen(size_t(std::max(0, basis_lights)), 0);
  for (int i : lights) {
    RETEX_CHECK_ARG(i >= 0 && i < basis_lights, "lights", "light index {} is outside 0..{}", i, basis_lights - 1);
    RETEX_CHECK_ARG(!seen[size_t(i)], "lights", "light index {} is listed twice", i);
    seen[size_t(i)] = 1;
  }
  for (const cv::Vec3f& p : point_lights)
    RETEX_CHECK_ARG(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]), "point_lights",
                    "point-light positions must be finite");
  for (const auto* r : {&light_rig, &shadow_frame})
    if (*r)
      RETEX_CHECK_ARG(std::isfinite((*r)->radius) && (*r)->radius > 0 && std::isfinite(cv::norm((*r)->center)),
                      r == &light_rig ? "light_rig" : "shadow_frame", "the rig needs a finite centre and radius > 0");
}

namespace detail {
MeshCorners concatCorners(const MeshCorners& a, const MeshCorners& b) {
  MeshCorners c = a;
  c.positions.insert(c.positions.end(), b.positions.begin(), b.positions.end());
  c.normals.insert(c.normals.end(), b.normals.begin(), b.normals.end());
  c.uvs.insert(c.uvs.end(), b.uvs.begin(), b.uvs.end());
  c.parts.insert(c.parts.end(), b.parts.begin(), b.parts.end());
  c.has_uvs = a.has_uvs && b.has_uvs;
  return c;
}
}  // namespace detail

ShadingBasis renderShadingBasis(cl::Context& ctx, const DeviceMesh& mesh, const Camera& camera,
                                const ShadingOptions& options) {
  return renderShadingBasis(ctx, mesh, camera, options, ShadingScene{});
}

ShadingBasis renderShadingBasis(cl::Context& ctx, const DeviceMesh& mesh, const Camera& camera,
                                const ShadingOptions& options, const ShadingScene& scene) {
  options.check();
  camera.check();
  scene.check(options.lights);
  std::vector<float> positions(size_t(mesh.faces) * 9);
  mesh.positions.read(positions.data(), positions.size() * sizeof(float));
  const bool casters = scene.shadow_casters && scene.shadow_casters->faces() > 0;
  // The shadow maps' geometry: the visible mesh, plus the casters when there are any.
  std::optional<DeviceMesh> combined;
  if (casters) {
    MeshCorners v;
    v.positions = positions;
    v.normals.resize(positions.size());
    mesh.normals.read(v.normals.data(), v.normals.size() * sizeof(float));
    v.uvs.resize(size_t(mesh.faces) * 6);
    mesh.uvs.read(v.uvs.data(), v.uvs.size() * sizeof(float));
    v.parts.resize(size_t(mesh.faces));
    mesh.parts.read(v.parts.data(), v.parts.size() * sizeof(int));
    v.has_uvs = mesh.has_uvs;
    combined = DeviceMesh::upload(ctx, detail::concatCorners(v, *scene.shadow_casters));
  }
  const DeviceMesh& shadow_mesh = casters ? *combined : mesh;
  const detail::LightRig own = detail::lightRig(positions);
  const detail::LightRig rig = scene.light_rig ? *scene.light_rig : own;
  detail::LightRig frame = own;
  if (scene.shadow_frame) {
    frame = *scene.shadow_frame;
  } else if (casters) {
    std::vector<float> all = positions;
    all.insert(all.end(), scene.shadow_casters->positions.begin(), scene.shadow_casters->positions.end());
    frame = detail::lightRig(all);
  }
  std::vector<int> indices = scene.lights;
  if (indices.empty())
    for (int i = 0; i < options.lights; ++i) indices.push_back(i);
  const bool explicit_lights = !scene.point_lights.empty();
  const size_t light_count = explicit_lights ? scene.point_lights.size() : indices.size();
  const std::vector<cv::Vec3f> all_dirs = wangLightDirections(options.lights);
  const int w = camera.width, h = camera.height, s = options.shadow_map_size;
  const size_t npix = size_t(w) * h;
  // Memory before it is spent: one float image per light on the host, the view's maps and
  // a shadow map on the device.
  checkHostMemory(std::uint64_t(light_count + 2) * npix * sizeof(float),
                  fmt::format("the shading basis ({} lights at {}x{})", light_count, w, h), "lights");
  ctx.checkMemory(std::uint64_t(npix) * 16 * sizeof(float) + std::uint64_t(s) * s * 2 * sizeof(float),
                  fmt::format("the shading basis at {}x{} with {}^2 shadow maps", w, h, s), "lights");

  RasterOptions depth_only;
  depth_only.attributes = false;
  const DeviceRaster view = rasterize(mesh, camera);
  cl::Buffer pos(ctx, npix * 3 * sizeof(float)), nrm(ctx, npix * 3 * sizeof(float)),
      fnm(ctx, npix * 3 * sizeof(float));
  const CamArgs ca = camArgs(camera);
  const cl::Range image{size_t(w), size_t(h)};
  auto prep = ctx.kernel("geom/shade", "shade_prepare", {{"ORTHO", camera.orthographic ? "1" : "0"}});
  ctx.run(prep, image, w, h, ca.r0, ca.r1, ca.r2, ca.k, ca.skew, view.face, view.depth, view.normal,
          view.face_normal, pos, nrm, fnm);

  ShadingBasis basis;
  cv::Mat face(h, w, CV_32SC1);
  view.face.read(face.ptr(), npix * sizeof(int));
  basis.coverage = face >= 0;

  const std::size_t steps = light_count + (options.ambient_occlusion ? std::size_t(options.ao_directions) : 0);
  std::size_t done = 0;
  auto stepDone = [&] {
    if (options.on_progress) options.on_progress(++done, steps);
  };
  cl::Buffer ao(ctx, npix * sizeof(float));
  if (options.ambient_occlusion) {
    cl::Buffer den(ctx, npix * sizeof(float));
    ao.fillZero();
    den.fillZero();
    auto acc = ctx.kernel("geom/shade", "shade_ao_accum");
    for (const cv::Vec3f& d : wangLightDirections(options.ao_directions)) {
      const Camera sc = detail::directionalShadowCamera(frame, d, s);
      const DeviceRaster sm = rasterize(shadow_mesh, sc, depth_only);
      const CamArgs la = camArgs(sc);
      ctx.run(acc, image, w, h, view.face, pos, nrm, fnm, f4(d[0], d[1], d[2], 0), la.r0, la.r1, la.r2, la.k,
              sm.depth, s, options.shadow_bias, options.shadow_slope_bias, ao, den);
      stepDone();
    }
    auto fin = ctx.kernel("geom/shade", "shade_ao_finish");
    ctx.run(fin, {npix, 1}, static_cast<cl_int>(npix), ao, den);
    basis.ambient_occlusion.create(h, w, CV_32FC1);
    ao.read(basis.ambient_occlusion.ptr(), npix * sizeof(float));
  }

  auto shade = ctx.kernel("geom/shade", "shade_light");
  cl::Buffer out(ctx, npix * sizeof(float));
  const bool point = explicit_lights || options.light_distance > 0;
  for (size_t li = 0; li < light_count; ++li) {
    const cv::Vec3f d = explicit_lights ? scene.point_lights[li] : all_dirs[size_t(indices[li])];
    const cv::Vec3f p = explicit_lights ? d
                        : point ? cv::Vec3f(cv::Vec3d(rig.center) + double(options.light_distance) * cv::Vec3d(d))
                                : d;
    const Camera sc = point ? detail::pointShadowCamera(frame, p, s) : detail::directionalShadowCamera(frame, d, s);
    const CamArgs la = camArgs(sc);
    const cl_float4 light = f4(p[0], p[1], p[2], point ? 1.0f : 0.0f);
    const cl_int lortho = point ? 0 : 1, use_ao = options.ambient_occlusion ? 1 : 0;
    if (options.shadows) {
      const DeviceRaster sm = rasterize(shadow_mesh, sc, depth_only);
      ctx.run(shade, image, w, h, view.face, pos, nrm, fnm, light, cl_int(1), la.r0, la.r1, la.r2, la.k, lortho,
              sm.depth, s, options.shadow_bias, options.shadow_slope_bias, use_ao, ao, out);
    } else {
      ctx.run(shade, image, w, h, view.face, pos, nrm, fnm, light, cl_int(0), la.r0, la.r1, la.r2, la.k, lortho,
              ao, s, options.shadow_bias, options.shadow_slope_bias, use_ao, ao, out);
    }
    cv::Mat im(h, w, CV_32FC1);
    out.read(im.ptr(), npix * sizeof(float));
    basis.images.push_back(im);
    basis.directions.push_back(p);
    stepDone();
  }
  detail::flagBlack(basis);
  return basis;
}

ShadingBasis renderShadingBasis(cl::Context& ctx, const io::Mesh& mesh, const Camera& camera,
                                const ShadingOptions& options) {
  options.check();
  return renderShadingBasis(ctx, DeviceMesh::upload(ctx, mesh), camera, options);
}

}  // namespace retex::geom
