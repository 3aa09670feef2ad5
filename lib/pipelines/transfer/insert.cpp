#include "pipelines/transfer/insert.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "geom/raster.h"
#include "geom/shading.h"
#include "geom/textured.h"
#include "imgproc/color.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"

namespace retex::transfer {

using nlohmann::json;

namespace {

constexpr double kPi = 3.14159265358979323846;

json readJson(const fs::path& path, const std::string& subject) {
  std::ifstream in(path);
  RETEX_CHECK_INPUT(in.good(), subject, "cannot read '{}'", path.string());
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw InvalidInput(fmt::format("'{}' is not valid JSON: {}", path.string(), e.what()), subject);
  }
}

cv::Vec3d vec3(const json& j, const std::string& what, const std::string& subject) {
  RETEX_CHECK_INPUT(j.is_array() && j.size() == 3, subject, "{} must be 3 numbers", what);
  cv::Vec3d v;
  for (int i = 0; i < 3; ++i) {
    RETEX_CHECK_INPUT(j[size_t(i)].is_number(), subject, "{} must be 3 numbers", what);
    v[i] = j[size_t(i)].get<double>();
  }
  RETEX_CHECK_INPUT(std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]), subject, "{} must be finite",
                    what);
  return v;
}

// Rodrigues rotation by `deg` about the unit axis u.
cv::Matx33d rotationAbout(const cv::Vec3d& u, double deg) {
  const double a = deg * kPi / 180.0, c = std::cos(a), s = std::sin(a);
  const cv::Matx33d K(0, -u[2], u[1], u[2], 0, -u[0], -u[1], u[0], 0);
  return cv::Matx33d::eye() + s * K + (1 - c) * (K * K);
}

// The q-th percentile (0..100) of v (not empty; nearest rank).
double percentile(std::vector<double> v, double q) {
  const size_t k = std::min(v.size() - 1, size_t(std::max(0.0, std::ceil(q / 100.0 * double(v.size())) - 1)));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

// Σ_k c_k[ch] B_k + ambient[ch] (× ao), CV_32FC3; 0 where the basis does not cover.
cv::Mat combine(const geom::ShadingBasis& b, const std::vector<cv::Vec3f>& weights, const cv::Vec3f& ambient) {
  const cv::Size size = b.coverage.size();
  cv::Mat out(size, CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      if (!b.coverage.at<uchar>(y, x)) continue;
      cv::Vec3f s(0, 0, 0);
      for (size_t k = 0; k < b.images.size(); ++k) s += weights[k] * b.images[k].at<float>(y, x);
      const float ao = b.ambient_occlusion.empty() ? 1.0f : b.ambient_occlusion.at<float>(y, x);
      s += ambient * ao;
      out.at<cv::Vec3f>(y, x) = s;
    }
  return out;
}

}  // namespace

void InsertOptions::check() const {
  RETEX_CHECK_ARG(std::isfinite(at.x) && std::isfinite(at.y), "at", "the point must be finite");
  RETEX_CHECK_ARG(std::isfinite(scale) && scale > 0, "scale", "scale must be > 0, got {}", scale);
  RETEX_CHECK_ARG(std::isfinite(rotate_deg), "rotate_deg", "rotate_deg must be finite");
  RETEX_CHECK_ARG(std::isfinite(min_shading) && min_shading > 0, "min_shading", "min_shading must be > 0, got {}",
                  min_shading);
  for (int c = 0; c < 3; ++c) {
    RETEX_CHECK_ARG(std::isfinite(ambient[c]) && ambient[c] >= 0, "ambient", "ambient must be finite and >= 0");
    RETEX_CHECK_ARG(std::isfinite(color[c]) && color[c] >= 0 && color[c] <= 1, "color", "color must be in [0, 1]");
  }
  RETEX_CHECK_ARG(std::isfinite(exposure) && exposure > 0, "exposure", "exposure must be > 0, got {}", exposure);
  RETEX_CHECK_ARG(min_coefficient >= 0 && min_coefficient < 1, "min_coefficient",
                  "min_coefficient must be in [0, 1), got {}", min_coefficient);
  RETEX_CHECK_ARG(below_support == BelowSupport::shadowed || below_support == BelowSupport::unshadowed ||
                      below_support == BelowSupport::ambient,
                  "below_support", "below_support must be shadowed, unshadowed or ambient");
  RETEX_CHECK_ARG(exposure_rule == ExposureRule::fixed || exposure_rule == ExposureRule::white, "exposure_rule",
                  "exposure_rule must be fixed or white");
  RETEX_CHECK_ARG(std::isfinite(white_reflectance) && white_reflectance > 0 && white_reflectance <= 1,
                  "white_reflectance", "white_reflectance must be in (0, 1], got {}", white_reflectance);
  RETEX_CHECK_ARG(std::isfinite(white_percentile) && white_percentile > 0 && white_percentile <= 100,
                  "white_percentile", "white_percentile must be in (0, 100], got {}", white_percentile);
}

InsertSource loadInsertSource(const fs::path& dir) {
  const std::string subject = "from";
  RETEX_CHECK_INPUT(fs::is_directory(dir), subject, "'{}' is not a folder", dir.string());
  for (const char* f : {"shape.obj", "camera.json", "illumination.json"})
    RETEX_CHECK_INPUT(fs::exists(dir / f), subject, "'{}' is not a transfer output with illumination: {} is missing",
                      dir.string(), f);
  InsertSource s;
  s.dir = dir;
  const json ill = readJson(dir / "illumination.json", subject);
  s.basis = basisSettingsFromJson(ill, subject);
  const size_t K = size_t(s.basis.shading.lights);
  try {
    const json& c = ill.at("coefficients");
    const char* names[3] = {"R", "G", "B"};
    for (int ch = 0; ch < 3; ++ch) {
      s.lights.coefficients[size_t(ch)] = c.at(names[ch]).get<std::vector<double>>();
      RETEX_CHECK_INPUT(s.lights.coefficients[size_t(ch)].size() == K, subject,
                        "illumination.json: {} {} coefficients for a basis of {} lights", s.lights.coefficients[size_t(ch)].size(),
                        names[ch], K);
      for (double v : s.lights.coefficients[size_t(ch)])
        RETEX_CHECK_INPUT(std::isfinite(v) && v >= 0, subject, "illumination.json: coefficients must be finite and >= 0");
    }
  } catch (const json::exception& e) {
    throw InvalidInput(fmt::format("illumination.json has no usable 'coefficients' (R, G, B): {}", e.what()), subject);
  }
  try {
    s.shape = io::readMesh(dir / "shape.obj");
    s.camera = geom::readCamera(dir / "camera.json");
  } catch (const InvalidInput& e) {
    throw InvalidInput(fmt::format("{}: {}", e.subject(), e.message()), subject);
  }
  RETEX_CHECK_INPUT(s.shape.faceCount() > 0, subject, "shape.obj has no faces");
  return s;
}

InsertLights readPointLights(const json& j, const cv::Vec3d& center, const std::string& subject) {
  InsertLights out;
  RETEX_CHECK_INPUT(j.is_object() && j.contains("lights") && j["lights"].is_array() && !j["lights"].empty(), subject,
                    "a lights file needs a non-empty \"lights\" array");
  for (const json& l : j["lights"]) {
    RETEX_CHECK_INPUT(l.is_object() && l.contains("position"), subject, "every light needs a \"position\"");
    const cv::Vec3d p = vec3(l["position"], "a light's position", subject);
    cv::Vec3d rgb;
    if (l.contains("rgb")) {
      rgb = vec3(l["rgb"], "a light's rgb", subject);
    } else {
      RETEX_CHECK_INPUT(l.contains("watts") && l["watts"].is_number(), subject, "every light needs \"rgb\" or \"watts\"");
      const double d = cv::norm(p - center), w = l["watts"].get<double>();
      RETEX_CHECK_INPUT(std::isfinite(w) && d > 0, subject, "a light's watts must be finite, away from the centre");
      rgb = cv::Vec3d::all(w / (4 * kPi * kPi * d * d));
    }
    RETEX_CHECK_INPUT(rgb[0] >= 0 && rgb[1] >= 0 && rgb[2] >= 0, subject, "a light's intensity must be >= 0");
    out.positions.push_back(cv::Vec3f(p));
    out.rgb.push_back(cv::Vec3f(rgb));
  }
  return out;
}

io::Mesh placeObject(const io::Mesh& object, const cv::Vec3d& hit, const cv::Vec3d& up_in, double scale,
                     double rotate_deg) {
  RETEX_CHECK_INPUT(object.faceCount() > 0, "object", "the object has no faces");
  const cv::Vec3d up = up_in / cv::norm(up_in);
  const auto [lo, hi] = object.bounds();
  const cv::Vec3d c(0.5 * (double(lo[0]) + hi[0]), 0.5 * (double(lo[1]) + hi[1]), 0.5 * (double(lo[2]) + hi[2]));
  const cv::Matx33d R = rotationAbout(up, rotate_deg);
  io::Mesh out = object;
  double low = std::numeric_limits<double>::infinity();
  for (auto v : out.tri.vertices()) {
    const auto p = out.tri.point(v);
    const cv::Vec3d q = scale * (R * (cv::Vec3d(p[0], p[1], p[2]) - c));
    low = std::min(low, q.dot(up));
  }
  const cv::Vec3d shift = hit - low * up;
  for (auto v : out.tri.vertices()) {
    const auto p = out.tri.point(v);
    const cv::Vec3d q = scale * (R * (cv::Vec3d(p[0], p[1], p[2]) - c)) + shift;
    out.tri.set_point(v, {float(q[0]), float(q[1]), float(q[2])});
  }
  if (out.has_normals) {  // the file's normals turn with the object
    auto turn = [&](const OpenMesh::Vec3f& n) {
      const cv::Vec3d r = R * cv::Vec3d(n[0], n[1], n[2]);
      return OpenMesh::Vec3f(float(r[0]), float(r[1]), float(r[2]));
    };
    for (auto h : out.tri.halfedges()) out.tri.set_normal(h, turn(out.tri.normal(h)));
    for (auto v : out.tri.vertices()) out.tri.set_normal(v, turn(out.tri.normal(v)));
  }
  out.updateNormals(out.crease_angle_deg);
  return out;
}

cv::Vec3d castRay(cl::Context& ctx, const io::Mesh& shape, const geom::Camera& camera, cv::Point2d at) {
  const int x = int(std::floor(at.x)), y = int(std::floor(at.y));
  RETEX_CHECK_INPUT(x >= 0 && y >= 0 && x < camera.width && y < camera.height, "at",
                    "the point ({}, {}) is outside the {}x{} photo", at.x, at.y, camera.width, camera.height);
  geom::RasterOptions ro;
  ro.attributes = false;
  const geom::RasterMaps maps = geom::rasterize(ctx, shape, camera, ro);
  RETEX_CHECK_INPUT(maps.face.at<int>(y, x) >= 0, "at",
                    "the point ({}, {}) is not on the shape: its ray misses S (pick a pixel of the object)", at.x, at.y);
  return camera.unproject(x + 0.5, y + 0.5, maps.depth.at<float>(y, x));
}

cv::Mat decodeSrgb(const cv::Mat& srgb) { return srgbToLinear(srgb); }

cv::Mat encodeSrgb(const cv::Mat& linear) { return linearToSrgb(linear); }

io::Mesh boxMesh(const cv::Vec3d& h) {
  RETEX_CHECK_ARG(h[0] > 0 && h[1] > 0 && h[2] > 0, "half_extents", "a box needs positive half extents");
  io::MeshData d;
  d.part_names = {"box"};
  for (int i = 0; i < 8; ++i)
    d.positions.push_back({float(i & 1 ? h[0] : -h[0]), float(i & 2 ? h[1] : -h[1]), float(i & 4 ? h[2] : -h[2])});
  d.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  // Outward winding (counter-clockwise seen from outside).
  const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) d.addFace({f[0], f[1], f[2], f[3]}, 0, {0, 1, 2, 3});
  return io::buildMesh(d, {}, "box");
}

cv::Point upFacingPixel(cl::Context& ctx, const io::Mesh& shape, const geom::Camera& camera, const cv::Vec3d& up_in) {
  const cv::Vec3d up = up_in / cv::norm(up_in);
  const geom::RasterMaps maps = geom::rasterize(ctx, shape, camera);
  const double cos_max = std::cos(25 * kPi / 180);
  std::vector<cv::Point> px;
  for (int y = 0; y < maps.face.rows; ++y)
    for (int x = 0; x < maps.face.cols; ++x) {
      if (maps.face.at<int>(y, x) < 0) continue;
      const cv::Vec3f n = maps.face_normal.at<cv::Vec3f>(y, x);
      const cv::Vec3d p = camera.unproject(x + 0.5, y + 0.5, maps.depth.at<float>(y, x));
      const cv::Vec3d view = camera.orthographic ? camera.forward() : p - camera.center();
      if (std::abs(cv::Vec3d(n).dot(up)) >= cos_max && view.dot(up) < 0) px.push_back({x, y});
    }
  RETEX_CHECK_INPUT(!px.empty(), "at", "the shape shows no upward-facing surface in the photo");
  cv::Point2d c(0, 0);
  for (const cv::Point& p : px) c += cv::Point2d(p);
  c *= 1.0 / double(px.size());
  return *std::min_element(px.begin(), px.end(), [&](const cv::Point& a, const cv::Point& b) {
    return cv::norm(cv::Point2d(a) - c) < cv::norm(cv::Point2d(b) - c);
  });
}

InsertResult insertObject(cl::Context& ctx, const InsertSource& src, const cv::Mat& photo_in, const io::Mesh& object,
                          const cv::Mat& texture, const InsertOptions& o, const InsertLights* lights_in) {
  o.check();
  const geom::Camera& cam = src.camera;
  RETEX_CHECK_INPUT(!photo_in.empty() && (photo_in.channels() == 3 || photo_in.channels() == 4), "image",
                    "the photo must be an RGB or RGBA image");
  RETEX_CHECK_INPUT(photo_in.cols == cam.width && photo_in.rows == cam.height, "image",
                    "the photo is {}x{} but the transfer's camera is {}x{}", photo_in.cols, photo_in.rows, cam.width,
                    cam.height);
  RETEX_CHECK_INPUT(object.faceCount() > 0, "object", "the object has no faces");
  RETEX_CHECK_INPUT(texture.empty() || object.has_uvs, "texture", "the object has no UVs to map the texture with");
  const InsertLights& lights = lights_in ? *lights_in : src.lights;
  const bool explicit_lights = !lights.positions.empty();
  RETEX_CHECK_INPUT(!explicit_lights || lights.rgb.size() == lights.positions.size(), "lights",
                    "{} intensities for {} point lights", lights.rgb.size(), lights.positions.size());
  const size_t K = size_t(src.basis.shading.lights);
  for (const auto& c : lights.coefficients)
    RETEX_CHECK_INPUT(explicit_lights || c.size() == K, "lights", "{} coefficients for a basis of {} lights", c.size(), K);

  cv::Mat photo, photo_alpha;  // photo_alpha: CV_32FC1 of an RGBA photo, else empty
  {
    std::vector<cv::Mat> ch;
    cv::split(photo_in, ch);
    if (ch.size() == 4) ch[3].convertTo(photo_alpha, CV_32F);
    ch.resize(3);
    cv::merge(ch, photo);
    photo.convertTo(photo, CV_32FC3);
  }
  InsertResult r;
  r.hit = castRay(ctx, src.shape, cam, o.at);
  r.object = placeObject(object, r.hit, src.basis.up, o.scale, o.rotate_deg);

  // The lights: the basis lights with a non-zero coefficient, or the explicit point lights.
  geom::ShadingScene scene;
  std::vector<cv::Vec3f> weights;
  if (explicit_lights) {
    scene.point_lights = lights.positions;
    weights = lights.rgb;
  } else {
    std::vector<cv::Vec3f> all(K);
    double strongest = 0;
    for (size_t k = 0; k < K; ++k) {
      cv::Vec3f w(float(lights.coefficients[0][k]), float(lights.coefficients[1][k]), float(lights.coefficients[2][k]));
      if (o.grey_lights) w = cv::Vec3f::all((w[0] + w[1] + w[2]) / 3);
      all[k] = w;
      strongest = std::max(strongest, double(std::max({w[0], w[1], w[2]})));
    }
    const float floor = float(o.min_coefficient * strongest);
    for (size_t k = 0; k < K; ++k) {
      const float top = std::max({all[k][0], all[k][1], all[k][2]});
      if (top > 0 && top > floor) {
        scene.lights.push_back(int(k));
        weights.push_back(all[k]);
      }
    }
  }
  r.lights_rendered = int(weights.size());
  const geom::MeshCorners s_corners = geom::flattenCorners(src.shape, src.basis.crease_angle_deg);
  const geom::MeshCorners e_corners = geom::flattenCorners(r.object);
  {
    std::vector<float> all = s_corners.positions;
    all.insert(all.end(), e_corners.positions.begin(), e_corners.positions.end());
    scene.shadow_frame = geom::detail::lightRig(all);
  }
  scene.light_rig = src.basis.rig;
  geom::ShadingOptions so = src.basis.shading;
  const geom::DeviceMesh s_dev = geom::DeviceMesh::upload(ctx, s_corners);
  const geom::DeviceMesh e_dev = geom::DeviceMesh::upload(ctx, e_corners);
  const bool falloff = src.basis.light_falloff && !explicit_lights && so.light_distance > 0;
  cv::Mat depth_s, depth_e;  // S's and E's depth from the camera, for the falloff
  if (falloff) {
    geom::RasterOptions dro;
    dro.attributes = false;
    depth_s = geom::rasterize(s_dev, cam, dro).download().depth;
    depth_e = geom::rasterize(e_dev, cam, dro).download().depth;
  }
  // One render of `mesh` under the lights of `sc` (scene's indices or point lights) with
  // `w` their weights, combined with `amb`; `coverage` (if given) gets the mesh's coverage.
  auto render = [&](const geom::DeviceMesh& mesh, const geom::MeshCorners* casters, geom::ShadingScene sc,
                    const std::vector<cv::Vec3f>& w, const cv::Vec3f& amb, cv::Mat* coverage) {
    sc.shadow_casters = casters;
    geom::ShadingBasis b;
    if (w.empty()) {  // no light at all: nothing but the ambient term
      sc.lights = {0};
      sc.point_lights.clear();
      b = geom::renderShadingBasis(ctx, mesh, cam, so, sc);
      b.images.clear();
    } else {
      try {
        b = geom::renderShadingBasis(ctx, mesh, cam, so, sc);
      } catch (const InvalidArgument& e) {
        if (e.subject() != "light_distance") throw;
        throw InvalidInput(fmt::format("the object is too large for the light rig: {}", e.message()), "scale");
      }
    }
    // The transfer's basis lights fell off as 1/r² when its record says so: the same here.
    if (falloff && !b.images.empty()) {
      const cv::Mat& depth = &mesh == &s_dev ? depth_s : depth_e;
      applyInverseSquareFalloff(b.images, b.directions, depth, b.coverage, cam, so.light_distance);
    }
    if (coverage) *coverage = b.coverage;
    return combine(b, w, amb);
  };
  // Lights below the support plane (the plane through the hit, normal up) of basis lights.
  const cv::Vec3d up = src.basis.up / cv::norm(src.basis.up);
  std::vector<char> below;  // per rendered basis light
  if (!explicit_lights) {
    const auto dirs = geom::wangLightDirections(src.basis.shading.lights);
    for (int k : scene.lights) {
      const cv::Vec3d d(dirs[size_t(k)]);
      const bool point = so.light_distance > 0;
      const cv::Vec3d p = point ? src.basis.rig.center + double(so.light_distance) * d : d;
      below.push_back(point ? (p - r.hit).dot(up) <= 0 : d.dot(up) <= 0);
    }
  }
  using Below = InsertOptions::BelowSupport;
  const bool split = !explicit_lights && o.below_support != Below::shadowed &&
                     std::find(below.begin(), below.end(), 1) != below.end();
  cv::Mat s_coverage;
  r.shading_s = render(s_dev, nullptr, scene, weights, o.ambient, &s_coverage);
  r.shading_s_star = render(s_dev, o.receive_shadows ? &e_corners : nullptr, scene, weights, o.ambient, nullptr);
  const geom::MeshCorners* e_casters = o.shadows_on_object ? &s_corners : nullptr;
  if (!split) {
    r.shading_e = render(e_dev, e_casters, scene, weights, o.ambient, nullptr);
  } else {
    geom::ShadingScene hi = scene, lo = scene;
    hi.lights.clear();
    lo.lights.clear();
    std::vector<cv::Vec3f> w_hi, w_lo;
    cv::Vec3f mass(0, 0, 0);
    for (size_t i = 0; i < below.size(); ++i) {
      (below[i] ? lo : hi).lights.push_back(scene.lights[i]);
      (below[i] ? w_lo : w_hi).push_back(weights[i]);
      if (below[i]) mass += weights[i];
    }
    if (o.below_support == Below::unshadowed) {
      r.shading_e = render(e_dev, e_casters, hi, w_hi, o.ambient, nullptr) + render(e_dev, nullptr, lo, w_lo, {0, 0, 0}, nullptr);
    } else {  // ambient: a uniform sky of the same total weight lights an open surface with Σ w / 4
      r.shading_e = render(e_dev, e_casters, hi, w_hi, o.ambient + mass * 0.25f, nullptr);
    }
  }

  // Which of S and E the camera sees: the two together, E's faces after S's.
  const geom::MeshCorners both = geom::detail::concatCorners(s_corners, e_corners);
  geom::RasterOptions ro;
  ro.attributes = false;
  const geom::RasterMaps front = geom::rasterize(geom::DeviceMesh::upload(ctx, both), cam, ro).download();
  const int s_faces = int(s_corners.faces());
  r.object_mask = cv::Mat(photo.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat s_visible(photo.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < photo.rows; ++y)
    for (int x = 0; x < photo.cols; ++x) {
      const int f = front.face.at<int>(y, x);
      if (f >= s_faces) r.object_mask.at<uchar>(y, x) = 255;
      else if (f >= 0) s_visible.at<uchar>(y, x) = 255;
    }

  // The ratio C in linear light, guarded where I_S is (nearly) 0.
  r.ratio = cv::Mat(photo.size(), CV_32FC3, cv::Scalar::all(1));
  const float guard = float(o.min_shading);
  for (int y = 0; y < photo.rows; ++y)
    for (int x = 0; x < photo.cols; ++x) {
      if (!s_coverage.at<uchar>(y, x)) continue;
      const cv::Vec3f a = r.shading_s.at<cv::Vec3f>(y, x), b = r.shading_s_star.at<cv::Vec3f>(y, x);
      cv::Vec3f& c = r.ratio.at<cv::Vec3f>(y, x);
      bool guarded = false, shadow = false;
      for (int ch = 0; ch < 3; ++ch) {
        if (a[ch] >= guard) {
          c[ch] = std::min(1.0f, b[ch] / a[ch]);
        } else {
          c[ch] = 1.0f;
          guarded = true;
        }
        shadow = shadow || c[ch] < 0.95f;
      }
      r.guarded_pixels += guarded;
      r.shadow_pixels += shadow && s_visible.at<uchar>(y, x);
    }

  // E's colour: albedo (texture through the UVs, or the plain colour) × its shading.
  cv::Mat albedo(photo.size(), CV_32FC4, cv::Scalar(o.color[0], o.color[1], o.color[2], 1));
  if (!texture.empty()) {
    geom::TexturedOptions to;
    to.shading = geom::TexturedShading::none;
    albedo = geom::renderTextured(ctx, e_dev, cam, texture, to);
  }
  cv::Vec3f flat(0, 0, 0);
  if (o.flat_object) {
    double n = 0;
    cv::Vec3d sum(0, 0, 0);
    for (int y = 0; y < photo.rows; ++y)
      for (int x = 0; x < photo.cols; ++x)
        if (s_coverage.at<uchar>(y, x)) {
          sum += cv::Vec3d(r.shading_s.at<cv::Vec3f>(y, x));
          n += 1;
        }
    if (n > 0) flat = cv::Vec3f(sum / n);
  }
  const cv::Mat lin = decodeSrgb(photo);
  // Step 4: the white-patch exposure (basis lights only; header comment).
  if (!explicit_lights && o.exposure_rule == InsertOptions::ExposureRule::white) {
    std::array<std::vector<double>, 3> lit;
    for (int y = 0; y < photo.rows; ++y)
      for (int x = 0; x < photo.cols; ++x)
        if (s_visible.at<uchar>(y, x))
          for (int ch = 0; ch < 3; ++ch) lit[size_t(ch)].push_back(r.shading_s.at<cv::Vec3f>(y, x)[ch]);
    cv::Vec3d floor(0, 0, 0);
    for (int ch = 0; ch < 3; ++ch)
      floor[ch] = std::max(o.min_shading, lit[size_t(ch)].empty() ? 0.0 : 0.1 * percentile(lit[size_t(ch)], 99));
    std::vector<double> refl;
    for (int y = 0; y < photo.rows; ++y)
      for (int x = 0; x < photo.cols; ++x) {
        if (!s_visible.at<uchar>(y, x)) continue;
        if (!photo_alpha.empty() && !(photo_alpha.at<float>(y, x) >= 0.99f)) continue;
        const cv::Vec3f srgb = photo.at<cv::Vec3f>(y, x), a = r.shading_s.at<cv::Vec3f>(y, x), l = lin.at<cv::Vec3f>(y, x);
        bool ok = true;
        double best = 0;
        for (int ch = 0; ch < 3; ++ch) {
          ok = ok && srgb[ch] < 0.98f && a[ch] >= floor[ch];
          best = std::max(best, double(l[ch]) / double(a[ch]));
        }
        if (ok && std::isfinite(best)) refl.push_back(best);
      }
    r.white_pixels = int(refl.size());
    if (!refl.empty()) {
      const double white = percentile(refl, o.white_percentile);
      if (white > 0) r.auto_exposure = white / o.white_reflectance;
    }
    if (refl.empty()) log().warn("insert: no lit, unclipped pixel of S for the white-patch exposure; exposure 1");
  }
  const double exposure = o.exposure * r.auto_exposure;
  r.edited_linear = lin.mul(r.ratio);
  r.alpha = cv::Mat(photo.size(), CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < photo.rows; ++y)
    for (int x = 0; x < photo.cols; ++x) {
      if (!r.object_mask.at<uchar>(y, x)) continue;
      const cv::Vec4f a = albedo.at<cv::Vec4f>(y, x);
      const cv::Vec3f shade = o.flat_object ? flat : r.shading_e.at<cv::Vec3f>(y, x);
      cv::Vec3f e;
      for (int ch = 0; ch < 3; ++ch) e[ch] = float(srgbDecode(a[ch]) * shade[ch] * exposure);
      const float alpha = std::clamp(a[3], 0.0f, 1.0f);
      r.alpha.at<float>(y, x) = alpha;
      cv::Vec3f& out = r.edited_linear.at<cv::Vec3f>(y, x);
      out = alpha * e + (1.0f - alpha) * out;
    }
  r.edited = encodeSrgb(cv::min(cv::max(r.edited_linear, 0.0), 1.0));

  r.summary = {{"hit_point", {r.hit[0], r.hit[1], r.hit[2]}},
               {"lights_rendered", r.lights_rendered},
               {"explicit_lights", explicit_lights},
               {"object_pixels", cv::countNonZero(r.object_mask)},
               {"shadow_pixels", r.shadow_pixels},
               {"guarded_pixels", r.guarded_pixels},
               {"exposure_rule", explicit_lights || o.exposure_rule == InsertOptions::ExposureRule::fixed ? "fixed" : "white"},
               {"auto_exposure", r.auto_exposure},
               {"white_pixels", r.white_pixels},
               {"object_faces", r.object.faceCount()},
               {"scale", o.scale},
               {"rotate_degrees", o.rotate_deg}};
  {
    const auto [lo, hi] = r.object.bounds();
    r.summary["object_bounds"] = {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
  }
  if (!o.keep_intermediates.empty()) {
    const fs::path keep = o.keep_intermediates;
    ensureDirectory(keep);
    io::writeExr(keep / "I_S.exr", r.shading_s, {"R", "G", "B"});
    io::writeExr(keep / "I_S_star.exr", r.shading_s_star, {"R", "G", "B"});
    io::writeExr(keep / "C.exr", r.ratio, {"R", "G", "B"});
    io::writeExr(keep / "object.exr", r.shading_e, {"R", "G", "B"});
    io::writeImage(keep / "object_mask.png", r.object_mask);
  }
  return r;
}

}  // namespace retex::transfer
