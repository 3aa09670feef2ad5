// Object insertion (Wang et al. 2016 §7.1, insert.h): placement on S, the shadow the object
// casts where geometry says with the ratio a / (a + c cos θ), its own shading, occlusion by
// S, the basis record of a real transfer run, and the bad inputs.
#include <catch2/catch.hpp>

#include <fstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "geom/raster.h"
#include "imgproc/color.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/insert.h"
#include "pipelines/transfer/pipeline.h"
#include "support/cl_support.h"
#include "support/test_support.h"
#include "transfer_scene.h"

namespace retex::test {

namespace {

// A floor quad |x|, |y| <= 1 at z = 0 (part "floor") and, optionally, a wall x in
// [-0.6, 0], y = -0.35, z in [0, height] (part "wall").
io::Mesh floorScene(double wall_height = 0) {
  io::MeshData d;
  d.part_names = {"floor", "wall"};
  d.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  d.addFace({0, 1, 2, 3}, 0);
  if (wall_height > 0) {
    const float h = float(wall_height);
    d.positions.insert(d.positions.end(), {{-0.6f, -0.35f, 0}, {0.0f, -0.35f, 0}, {0.0f, -0.35f, h}, {-0.6f, -0.35f, h}});
    d.addFace({4, 5, 6, 7}, 1);
  }
  return io::buildMesh(d, {}, "floor");
}

geom::Camera floorCamera() {
  geom::Camera c = geom::lookAt({0, -2.5, 2.0}, {0, 0, 0}, {0, 0, 1});
  c.width = 161;
  c.height = 121;
  c.K = cv::Matx33d(300, 0, 80.5, 0, 300, 60.5, 0, 0, 1);
  return c;
}

constexpr int kLights = 24;

// The basis light that is high but oblique and behind the scene (+y, away from the camera),
// so an object's shadow falls towards the camera, in view.
int obliqueLight(int n = kLights) {
  const auto dirs = geom::wangLightDirections(n);
  int best = -1;
  for (int k = 0; k < n; ++k) {
    const cv::Vec3f d = dirs[size_t(k)];
    if (d[2] > 0.45f && d[2] < 0.85f && d[1] > 0.2f && (best < 0 || d[2] > dirs[size_t(best)][2])) best = k;
  }
  REQUIRE(best >= 0);
  return best;
}

// An insertion source by hand: S, a camera, a kLights-light point basis with one light on.
transfer::InsertSource floorSource(const io::Mesh& shape, int light, cv::Vec3d rgb) {
  transfer::InsertSource s;
  s.shape = shape;
  s.camera = floorCamera();
  s.basis.shading.lights = kLights;
  s.basis.shading.shadow_map_size = 512;
  s.basis.normals = "flat";
  s.basis.crease_angle_deg = 0;
  s.basis.up = {0, 0, 1};
  s.basis.rig = geom::detail::lightRig(geom::flattenCorners(shape, 0).positions);
  s.basis.shading.light_distance = float(4 * s.basis.rig.radius);
  for (int c = 0; c < 3; ++c) {
    s.lights.coefficients[size_t(c)].assign(kLights, 0.0);
    s.lights.coefficients[size_t(c)][size_t(light)] = rgb[c];
  }
  return s;
}

cv::Mat greyPhoto(const geom::Camera& c, float v = 0.5f) { return cv::Mat(c.height, c.width, CV_32FC3, cv::Scalar::all(v)); }

// Does the segment p -> q pass through the axis-aligned box [lo, hi]?
bool segmentHitsBox(cv::Vec3d p, cv::Vec3d q, cv::Vec3d lo, cv::Vec3d hi) {
  const cv::Vec3d d = q - p;
  double t0 = 1e-9, t1 = 1;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (p[a] < lo[a] || p[a] > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - p[a]) / d[a], tb = (hi[a] - p[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

std::pair<cv::Vec3d, cv::Vec3d> boundsOf(const io::Mesh& m) {
  const auto [lo, hi] = m.bounds();
  return {cv::Vec3d(lo[0], lo[1], lo[2]), cv::Vec3d(hi[0], hi[1], hi[2])};
}

void writeJson(const fs::path& p, const nlohmann::json& j) {
  std::ofstream out(p);
  out << j.dump(1);
}

}  // namespace

TEST_CASE("insert: the sRGB conversions reach every channel of every pixel", "[insert]") {
  // (forEach<float> on the RGB Mat itself would visit only the first third of each row.)
  cv::Mat rgb(7, 13, CV_32FC3, cv::Scalar(0.5, 0.25, 0.75));
  const cv::Mat lin = transfer::decodeSrgb(rgb);
  const cv::Mat back = transfer::encodeSrgb(lin);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        CAPTURE(x, y, c);
        REQUIRE(lin.at<cv::Vec3f>(y, x)[c] == Approx(srgbDecode(rgb.at<cv::Vec3f>(y, x)[c])).epsilon(1e-6));
        REQUIRE(back.at<cv::Vec3f>(y, x)[c] == Approx(rgb.at<cv::Vec3f>(y, x)[c]).epsilon(1e-5));
      }
}

TEST_CASE("insert: the object stands on S at the pixel, scaled and turned about up", "[insert]") {
  auto& ctx = testContext();
  const io::Mesh floor = floorScene();
  const geom::Camera cam = floorCamera();
  const cv::Vec3d hit = transfer::castRay(ctx, floor, cam, {100.2, 70.9});
  CHECK(hit[2] == Approx(0).margin(1e-5));
  const cv::Vec3d uv = cam.project(hit);
  CHECK(uv[0] == Approx(100.5).margin(1e-3));  // the pixel centre's ray
  CHECK(uv[1] == Approx(70.5).margin(1e-3));
  const io::Mesh box = transfer::boxMesh({0.2, 0.1, 0.05});
  const auto [lo, hi] = boundsOf(transfer::placeObject(box, hit, {0, 0, 1}, 1, 0));
  CHECK(lo[2] == Approx(hit[2]).margin(1e-5));  // the lowest point on the hit
  CHECK(hi[2] - lo[2] == Approx(0.1).margin(1e-5));
  CHECK((lo[0] + hi[0]) / 2 == Approx(hit[0]).margin(1e-5));
  CHECK((lo[1] + hi[1]) / 2 == Approx(hit[1]).margin(1e-5));
  CHECK(hi[0] - lo[0] == Approx(0.4).margin(1e-5));
  // Turned 90° about z and scaled 2: x and y extents swap and double.
  const auto [lo2, hi2] = boundsOf(transfer::placeObject(box, hit, {0, 0, 1}, 2, 90));
  CHECK(hi2[0] - lo2[0] == Approx(0.4).margin(1e-4));
  CHECK(hi2[1] - lo2[1] == Approx(0.8).margin(1e-4));
  CHECK(lo2[2] == Approx(hit[2]).margin(1e-5));
  // Another up: the object stands along +y.
  const auto [lo3, hi3] = boundsOf(transfer::placeObject(box, {1, 2, 3}, {0, 1, 0}, 1, 0));
  CHECK(lo3[1] == Approx(2).margin(1e-5));
  CHECK(hi3[1] - lo3[1] == Approx(0.2).margin(1e-5));
  // A ray off S, or a pixel off the photo.
  CHECK_THROWS_AS(transfer::castRay(ctx, floor, cam, {2, 2}), InvalidInput);
  CHECK_THROWS_AS(transfer::castRay(ctx, floor, cam, {-1, 50}), InvalidInput);
  CHECK_THROWS_AS(transfer::castRay(ctx, floor, cam, {80, 121}), InvalidInput);
}

TEST_CASE("insert: the shadow falls where geometry says, C = a / (a + c cos), E is lit like S", "[insert]") {
  auto& ctx = testContext();
  const io::Mesh floor = floorScene();
  const int light = obliqueLight();
  const cv::Vec3d rgb(0.9, 0.7, 0.5);
  const transfer::InsertSource src = floorSource(floor, light, rgb);
  const geom::Camera& cam = src.camera;
  const cv::Vec3f ambient(0.1f, 0.2f, 0.3f);
  transfer::InsertOptions o;
  o.at = {80, 60};
  o.ambient = ambient;
  o.color = {0.8f, 0.5f, 0.3f};
  o.exposure_rule = transfer::InsertOptions::ExposureRule::fixed;  // the coefficients as given (the white patch: below)
  o.grey_lights = false;  // per-channel coefficients as given
  const fs::path keep = freshTempDir("insert_keep");
  o.keep_intermediates = keep.string();
  const cv::Mat photo = greyPhoto(cam);
  const transfer::InsertResult r = transfer::insertObject(ctx, src, photo, transfer::boxMesh({0.15, 0.1, 0.2}), {}, o);
  CHECK(r.lights_rendered == 1);
  const cv::Vec3d lpos = src.basis.rig.center +
                         double(src.basis.shading.light_distance) * cv::Vec3d(geom::wangLightDirections(kLights)[size_t(light)]);
  const auto [blo, bhi] = boundsOf(r.object);
  const geom::RasterMaps fm = geom::ref::rasterize(floor, cam);
  const float lin = srgbDecode(0.5f);
  int shadowed = 0, lit = 0, wrong_c = 0, wrong_px = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      if (fm.face.at<int>(y, x) < 0 || r.object_mask.at<uchar>(y, x)) continue;
      const cv::Vec3d p = cam.unproject(x + 0.5, y + 0.5, fm.depth.at<float>(y, x));
      const bool s = segmentHitsBox(p, lpos, blo, bhi);
      bool clear = true;  // away from the shadow's outline (0.03 is several shadow-map texels)
      for (cv::Vec3d e : {cv::Vec3d(0.03, 0, 0), cv::Vec3d(-0.03, 0, 0), cv::Vec3d(0, 0.03, 0), cv::Vec3d(0, -0.03, 0)})
        clear &= segmentHitsBox(p + e, lpos, blo, bhi) == s;
      if (!clear) continue;
      const double cosl = cv::normalize(lpos - p)[2];
      const cv::Vec3f c = r.ratio.at<cv::Vec3f>(y, x);
      for (int ch = 0; ch < 3; ++ch) {
        const double expect = s ? ambient[ch] / (ambient[ch] + rgb[ch] * cosl) : 1.0;
        wrong_c += std::abs(c[ch] - expect) > 2e-3;
        wrong_px += std::abs(r.edited_linear.at<cv::Vec3f>(y, x)[ch] - lin * expect) > 2e-3;
      }
      (s ? shadowed : lit)++;
    }
  CAPTURE(shadowed, lit);
  CHECK(shadowed > 150);
  CHECK(lit > 5000);
  CHECK(wrong_c == 0);
  CHECK(wrong_px == 0);
  CHECK(r.shadow_pixels >= shadowed);
  // E's pixels: albedo × (c cos + ambient) on the box's top (normal +z, facing the light).
  const geom::RasterMaps em = geom::ref::rasterize(r.object, cam);
  int top = 0, wrong_e = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      if (!r.object_mask.at<uchar>(y, x) || std::abs(em.face_normal.at<cv::Vec3f>(y, x)[2]) < 0.99f) continue;
      const cv::Vec3d p = cam.unproject(x + 0.5, y + 0.5, em.depth.at<float>(y, x));
      const double cosl = cv::normalize(lpos - p)[2];
      ++top;
      for (int ch = 0; ch < 3; ++ch) {
        const double expect = srgbDecode(o.color[ch]) * (rgb[ch] * cosl + ambient[ch]);
        wrong_e += std::abs(r.edited_linear.at<cv::Vec3f>(y, x)[ch] - expect) > 2e-3;
      }
    }
  CHECK(top > 100);
  CHECK(wrong_e == 0);
  // The written intermediates.
  for (const char* f : {"I_S.exr", "I_S_star.exr", "C.exr", "object.exr", "object_mask.png"}) {
    INFO(f);
    CHECK(fs::exists(keep / f));
  }
  const io::ExrImage c = io::readExr(keep / "C.exr");
  CHECK(c.pixels.cols == cam.width);
  CHECK(c.pixels.channels() == 3);
  // Baselines: pasted without a shadow leaves S as it was; a flat object is one colour.
  transfer::InsertOptions paste = o;
  paste.keep_intermediates.clear();
  paste.receive_shadows = false;
  paste.flat_object = true;
  const transfer::InsertResult p = transfer::insertObject(ctx, src, photo, transfer::boxMesh({0.15, 0.1, 0.2}), {}, paste);
  CHECK(p.shadow_pixels == 0);
  CHECK(cv::norm(p.edited_linear, transfer::decodeSrgb(photo), cv::NORM_INF, ~p.object_mask) < 1e-6);
  double lo = 0, hi = 0;
  std::vector<cv::Mat> ch;
  cv::split(p.edited_linear, ch);
  cv::minMaxLoc(ch[0], &lo, &hi, nullptr, nullptr, p.object_mask);
  CHECK(hi - lo < 1e-6);
}

TEST_CASE("insert: the white-patch exposure puts the object on the photo's exposure", "[insert]") {
  auto& ctx = testContext();
  const transfer::InsertSource src = floorSource(floorScene(), obliqueLight(), {0.8, 0.8, 0.8});
  const geom::Camera& cam = src.camera;
  const io::Mesh box = transfer::boxMesh({0.15, 0.1, 0.2});
  transfer::InsertOptions o;
  o.at = {80, 60};
  o.ambient = {0.1f, 0.1f, 0.1f};
  o.color = {0.8f, 0.5f, 0.3f};
  o.exposure_rule = transfer::InsertOptions::ExposureRule::fixed;
  const transfer::InsertResult fixed = transfer::insertObject(ctx, src, greyPhoto(cam), box, {}, o);
  CHECK(fixed.auto_exposure == 1);
  // A photo of S = reflectance × k × I_S: reflectance 0.3, 0.35 on the right third, and a
  // clipped (white) speck column every 16 pixels that the rule must leave out.
  const double k = 2.5;
  cv::Mat photo = greyPhoto(cam);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const cv::Vec3f s = fixed.shading_s.at<cv::Vec3f>(y, x);
      const double rho = x > 2 * cam.width / 3 ? 0.35 : 0.3;
      for (int ch = 0; ch < 3; ++ch)
        photo.at<cv::Vec3f>(y, x)[ch] = x % 16 == 3 ? 1.0f : srgbEncode(float(rho * k * s[ch]));
    }
  o.exposure_rule = transfer::InsertOptions::ExposureRule::white;
  o.white_reflectance = 0.35;
  const transfer::InsertResult r = transfer::insertObject(ctx, src, photo, box, {}, o);
  CAPTURE(r.white_pixels);
  CHECK(r.white_pixels > 5000);
  CHECK(r.auto_exposure == Approx(k).epsilon(2e-3));
  CHECK(r.summary["exposure_rule"] == "white");
  // E = albedo × I_E × k; S's pixels are the photo's × C as before (the ratio has no scale).
  int wrong = 0, n = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      if (!r.object_mask.at<uchar>(y, x)) continue;
      ++n;
      for (int ch = 0; ch < 3; ++ch) {
        const double expect = srgbDecode(o.color[ch]) * r.shading_e.at<cv::Vec3f>(y, x)[ch] * k;
        wrong += std::abs(r.edited_linear.at<cv::Vec3f>(y, x)[ch] - expect) > 2e-3 + 3e-3 * expect;
      }
    }
  CHECK(n > 100);
  CHECK(wrong == 0);
  CHECK(cv::norm(r.ratio, fixed.ratio, cv::NORM_INF) < 1e-6);
  // White reflectance 0.7 (the default): the exposure is 0.5 k. Explicit lights: absolute, 1.
  o.white_reflectance = 0.7;
  CHECK(transfer::insertObject(ctx, src, photo, box, {}, o).auto_exposure == Approx(0.5 * k).epsilon(2e-3));
  transfer::InsertLights lights;
  lights.positions = {cv::Vec3f(1.5f, -1.0f, 3.0f)};
  lights.rgb = {cv::Vec3f(0.8f, 0.8f, 0.8f)};
  const transfer::InsertResult ex = transfer::insertObject(ctx, src, photo, box, {}, o, &lights);
  CHECK(ex.auto_exposure == 1);
  CHECK(ex.summary["exposure_rule"] == "fixed");
  // Options.
  transfer::InsertOptions bad = o;
  bad.white_reflectance = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad.white_reflectance = 1.5;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad = o;
  bad.white_percentile = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
}

TEST_CASE("insert: S in front hides the object, explicit point lights light it", "[insert]") {
  auto& ctx = testContext();
  const io::Mesh scene = floorScene(0.6);
  transfer::InsertSource src = floorSource(scene, obliqueLight(), {1, 1, 1});
  transfer::InsertOptions o;
  const cv::Vec3d behind = src.camera.project({0.1, 0.3, 0});  // beside the wall's end: the wall hides the box's left
  o.at = {behind[0], behind[1]};
  transfer::InsertLights lights;
  lights.positions = {cv::Vec3f(1.5f, -1.0f, 3.0f)};
  lights.rgb = {cv::Vec3f(0.8f, 0.8f, 0.8f)};
  const transfer::InsertResult r =
      transfer::insertObject(ctx, src, greyPhoto(src.camera), transfer::boxMesh({0.2, 0.15, 0.15}), {}, o, &lights);
  CHECK(r.lights_rendered == 1);
  CHECK(r.summary["explicit_lights"] == true);
  const geom::RasterMaps em = geom::ref::rasterize(r.object, src.camera), sm = geom::ref::rasterize(scene, src.camera);
  int hidden = 0, wrong = 0, seen = 0;
  for (int y = 0; y < src.camera.height; ++y)
    for (int x = 0; x < src.camera.width; ++x) {
      if (em.face.at<int>(y, x) < 0) {
        wrong += r.object_mask.at<uchar>(y, x) != 0;
        continue;
      }
      const float de = em.depth.at<float>(y, x), ds = sm.depth.at<float>(y, x);
      if (std::abs(de - ds) < 1e-3f) continue;  // the box's base on the floor: a tie
      const bool front = de < ds;
      wrong += (r.object_mask.at<uchar>(y, x) != 0) != front;
      (front ? seen : hidden)++;
    }
  CAPTURE(seen, hidden);
  CHECK(hidden > 100);  // the wall hides the box's lower part
  CHECK(seen > 100);
  CHECK(wrong == 0);
}

TEST_CASE("insert: bad input is InvalidInput naming it, options check", "[insert]") {
  auto& ctx = testContext();
  const transfer::InsertSource src = floorSource(floorScene(), obliqueLight(), {1, 1, 1});
  const io::Mesh box = transfer::boxMesh({0.1, 0.1, 0.1});
  const cv::Mat photo = greyPhoto(src.camera);
  auto subjectOf = [&](const cv::Mat& ph, const io::Mesh& obj, const cv::Mat& tex, transfer::InsertOptions o) {
    try {
      transfer::insertObject(ctx, src, ph, obj, tex, o);
    } catch (const InvalidInput& e) {
      return e.subject();
    }
    return std::string("none");
  };
  transfer::InsertOptions o;
  o.at = {80, 60};
  CHECK(subjectOf(photo, box, {}, o) == "none");
  transfer::InsertOptions off = o;
  off.at = {1, 1};  // the floor does not reach the corner
  CHECK(subjectOf(photo, box, {}, off) == "at");
  off.at = {500, 60};
  CHECK(subjectOf(photo, box, {}, off) == "at");
  CHECK(subjectOf(photo, io::Mesh(), {}, o) == "object");
  io::Mesh no_uv = box;
  no_uv.has_uvs = false;
  CHECK(subjectOf(photo, no_uv, cv::Mat(4, 4, CV_32FC3, cv::Scalar::all(0.5)), o) == "texture");
  CHECK(subjectOf(cv::Mat(10, 10, CV_32FC3, cv::Scalar::all(0.5)), box, {}, o) == "image");
  CHECK(subjectOf(photo, transfer::boxMesh({40, 40, 40}), {}, o) == "scale");  // a light inside the frame
  transfer::InsertOptions bad = o;
  bad.scale = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad = o;
  bad.min_shading = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad = o;
  bad.ambient = {-1, 0, 0};
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad = o;
  bad.exposure = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad = o;
  bad.min_coefficient = 1;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad = o;
  bad.below_support = transfer::InsertOptions::BelowSupport(7);
  CHECK_THROWS_AS(bad.check(), InvalidArgument);

  // Point-light files.
  const cv::Vec3d c(0, 0, 0);
  CHECK_THROWS_AS(transfer::readPointLights(nlohmann::json::object(), c, "--lights"), InvalidInput);
  CHECK_THROWS_AS(transfer::readPointLights({{"lights", {{{"position", {1, 2}}}}}}, c, "--lights"), InvalidInput);
  CHECK_THROWS_AS(transfer::readPointLights({{"lights", {{{"position", {1, 2, 3}}}}}}, c, "--lights"), InvalidInput);
  const transfer::InsertLights w =
      transfer::readPointLights({{"lights", {{{"position", {0, 0, 2}}, {"watts", 100}}}}}, c, "--lights");
  REQUIRE(w.rgb.size() == 1);
  CHECK(w.rgb[0][0] == Approx(100 / (4 * 3.14159265358979 * 3.14159265358979 * 4)).epsilon(1e-5));
}

TEST_CASE("insert: a transfer records its basis, insert renders that basis, older outputs are refused", "[insert]") {
  auto& ctx = testContext();
  const TransferScene s = transferScene(160);
  const fs::path dir = freshTempDir("insert_transfer");
  transfer::TransferOptions to = smallTransferOptions(36, 3);
  to.texture_size = 128;
  to.patches.grid = 20;
  transfer::runTransfer(ctx, s.photo, s.mesh, &s.camera, to, dir / "out");
  const transfer::InsertSource src = transfer::loadInsertSource(dir / "out");
  CHECK(src.basis.shading.lights == 36);
  CHECK(src.basis.shading.shadow_map_size == 256);
  CHECK(src.basis.shading.shadows == to.shading.shadows);
  CHECK(src.basis.shading.ambient_occlusion == to.shading.ambient_occlusion);
  CHECK(cv::norm(src.basis.up - cv::normalize(to.up)) < 1e-9);
  const auto [lo, hi] = s.mesh.bounds();
  CHECK(src.basis.rig.radius == Approx(0.5 * (hi - lo).norm()).epsilon(1e-5));
  CHECK(src.basis.shading.light_distance == Approx(to.light_distance_radii * src.basis.rig.radius).epsilon(1e-5));
  CHECK((src.basis.normals == "flat" || src.basis.normals == "crease"));

  transfer::InsertOptions o;
  o.at = cv::Point2d(transfer::upFacingPixel(ctx, src.shape, src.camera, src.basis.up));
  o.grey_lights = false;  // the coefficients per channel, as the transfer's shading.exr
  const transfer::InsertResult r =
      transfer::insertObject(ctx, src, s.photo, transfer::boxMesh(cv::Vec3d::all(0.05 * src.basis.rig.radius)), {}, o);
  CHECK(r.lights_rendered > 0);
  CHECK(r.summary["object_pixels"].get<int>() > 20);
  int nonzero = 0;
  for (size_t k = 0; k < 36; ++k)
    nonzero += std::max({src.lights.coefficients[0][k], src.lights.coefficients[1][k], src.lights.coefficients[2][k]}) > 0;
  CHECK(r.lights_rendered == nonzero);  // every light with a non-zero coefficient, no other
  transfer::InsertOptions few = o;
  few.min_coefficient = 0.5;
  const int strong =
      transfer::insertObject(ctx, src, s.photo, transfer::boxMesh(cv::Vec3d::all(0.05 * src.basis.rig.radius)), {}, few)
          .lights_rendered;
  CHECK(strong >= 1);
  CHECK(strong < r.lights_rendered);
  // I_S is the transfer's own estimated shading (shading.exr), up to the shadow maps' frame.
  const io::ExrImage est = io::readExr(dir / "out" / "shading.exr");
  const int idx[3] = {est.channelIndex("R"), est.channelIndex("G"), est.channelIndex("B")};
  REQUIRE(std::min({idx[0], idx[1], idx[2]}) >= 0);
  std::vector<float> diff;
  for (int y = 0; y < est.pixels.rows; ++y)
    for (int x = 0; x < est.pixels.cols; ++x) {
      const float* e = est.pixels.ptr<float>(y) + size_t(x) * 3;
      const cv::Vec3f i = r.shading_s.at<cv::Vec3f>(y, x);
      if (!std::isfinite(e[0])) continue;
      for (int ch = 0; ch < 3; ++ch) diff.push_back(std::abs(e[idx[ch]] - i[ch]));
    }
  REQUIRE(diff.size() > 1000);
  std::nth_element(diff.begin(), diff.begin() + long(diff.size() * 9 / 10), diff.end());
  CHECK(diff[diff.size() * 9 / 10] < 1e-3);  // 90% of the values within 0.001 (the rest: shadow-map texels)

  // Older output: illumination.json without the basis record.
  nlohmann::json ill;
  {
    std::ifstream in(dir / "out" / "illumination.json");
    ill = nlohmann::json::parse(in);
  }
  ill.erase("basis");
  writeJson(dir / "out" / "illumination.json", ill);
  try {
    transfer::loadInsertSource(dir / "out");
    FAIL("no error");
  } catch (const InvalidInput& e) {
    CHECK(e.subject() == "from");
    CHECK(std::string(e.what()).find("older") != std::string::npos);
  }
  fs::remove(dir / "out" / "illumination.json");
  CHECK_THROWS_AS(transfer::loadInsertSource(dir / "out"), InvalidInput);
  CHECK_THROWS_AS(transfer::loadInsertSource(dir / "nothing"), InvalidInput);
}

}  // namespace retex::test

namespace retex::test {

TEST_CASE("insert: a basis light below the support lights E's sides unshadowed, S's ratio keeps it as fitted", "[insert]") {
  auto& ctx = testContext();
  const io::Mesh floor = floorScene();
  // A light below the floor's plane, in front of the scene (towards the camera, -y).
  const auto dirs = geom::wangLightDirections(kLights);
  int light = -1;
  for (int k = 0; k < kLights; ++k)
    if (dirs[size_t(k)][2] < -0.25f && dirs[size_t(k)][2] > -0.7f && dirs[size_t(k)][1] < -0.5f) light = k;
  REQUIRE(light >= 0);
  const cv::Vec3d rgb(0.9, 0.7, 0.5);
  const transfer::InsertSource src = floorSource(floor, light, rgb);
  const geom::Camera& cam = src.camera;
  transfer::InsertOptions o;
  o.at = {80, 60};
  o.color = {0.8f, 0.5f, 0.3f};
  o.exposure_rule = transfer::InsertOptions::ExposureRule::fixed;
  o.grey_lights = false;
  CHECK(o.below_support == transfer::InsertOptions::BelowSupport::unshadowed);  // the default
  const cv::Mat photo = greyPhoto(cam);
  const io::Mesh box = transfer::boxMesh({0.15, 0.1, 0.2});
  const transfer::InsertResult un = transfer::insertObject(ctx, src, photo, box, {}, o);
  transfer::InsertOptions os = o;
  os.below_support = transfer::InsertOptions::BelowSupport::shadowed;
  const transfer::InsertResult sh = transfer::insertObject(ctx, src, photo, box, {}, os);
  transfer::InsertOptions oa = o;
  oa.below_support = transfer::InsertOptions::BelowSupport::ambient;
  const transfer::InsertResult am = transfer::insertObject(ctx, src, photo, box, {}, oa);
  // I_S, I_S* and the edited S are the same in every mode (the estimate as fitted).
  for (const transfer::InsertResult* r : {&sh, &am}) {
    CHECK(cv::norm(r->shading_s, un.shading_s, cv::NORM_INF) == 0);
    CHECK(cv::norm(r->shading_s_star, un.shading_s_star, cv::NORM_INF) == 0);
    CHECK(cv::norm(r->edited_linear, un.edited_linear, cv::NORM_INF, ~un.object_mask) == 0);
  }
  // E's front face (normal -y, facing the light): albedo × c × cos unshadowed, 0 shadowed by
  // the floor, albedo × c / 4 as ambient; E's top (the light is below it): 0 unshadowed.
  const cv::Vec3d lpos = src.basis.rig.center + double(src.basis.shading.light_distance) * cv::Vec3d(dirs[size_t(light)]);
  const geom::RasterMaps em = geom::ref::rasterize(un.object, cam);
  int front = 0, top = 0, wrong_un = 0, wrong_sh = 0, wrong_am = 0, wrong_top = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      if (!un.object_mask.at<uchar>(y, x)) continue;
      const cv::Vec3f n = em.face_normal.at<cv::Vec3f>(y, x);
      const cv::Vec3d p = cam.unproject(x + 0.5, y + 0.5, em.depth.at<float>(y, x));
      if (std::abs(n[2]) > 0.99f) {
        ++top;
        for (int ch = 0; ch < 3; ++ch) wrong_top += std::abs(un.edited_linear.at<cv::Vec3f>(y, x)[ch]) > 2e-3;
        continue;
      }
      // (away from the face's bottom and top edges, where the shadow maps' texels and bias let light through)
      if (std::abs(n[1]) < 0.99f || p[2] < 0.03 || p[2] > 0.37) continue;
      ++front;
      const double cosl = cv::normalize(lpos - p)[1] * -1.0;
      for (int ch = 0; ch < 3; ++ch) {
        const double a = srgbDecode(o.color[ch]);
        wrong_un += std::abs(un.edited_linear.at<cv::Vec3f>(y, x)[ch] - a * rgb[ch] * cosl) > 2e-3;
        wrong_sh += std::abs(sh.edited_linear.at<cv::Vec3f>(y, x)[ch]) > 2e-3;
        wrong_am += std::abs(am.edited_linear.at<cv::Vec3f>(y, x)[ch] - a * rgb[ch] / 4) > 2e-3;
      }
    }
  CAPTURE(front, top, light);
  CHECK(front > 300);
  CHECK(top > 100);
  CHECK(wrong_un == 0);
  CHECK(wrong_sh == 0);
  CHECK(wrong_am == 0);
  CHECK(wrong_top == 0);
}

}  // namespace retex::test
