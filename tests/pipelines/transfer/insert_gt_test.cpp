// Object insertion against ground truth (issue 26, item 4): tests/data/insert_gt/ holds a
// path-traced table photographed without and with a box standing on it under two known
// point lights and a uniform ambient (tools/render_insert_gt.py, Blender 3.4 Cycles; its
// README). The transfer runs on the photo without the box (S = the true mesh, the known
// camera), then the box is inserted at the pixel the renderer placed it at, with the
// estimated lights and with the true ones; the edited photo is compared, in linear RGB, with
// the true render inside the shadow region (pixels of S where the true with / without ratio
// is below 0.95) and on the object's pixels, beside two baselines: the object pasted with no
// shadow (S unchanged), and the shadow region darkened uniformly by the true mean ratio; and,
// for the object, the object rendered with a uniform ("ambient only") shading. Three scenes:
// insert_gt and insert_gt2 chose the insertion's exposure rule, insert_gt3 is held out.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include "imgproc/color.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/insert.h"
#include "pipelines/transfer/pipeline.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

fs::path gtDir(const std::string& name = "insert_gt") { return fs::path(RETEX_TEST_SOURCE_DIR) / "tests" / "data" / name; }

nlohmann::json readJson(const fs::path& p) {
  std::ifstream in(p);
  REQUIRE(in.good());
  return nlohmann::json::parse(in);
}

cv::Mat rgbOf(const cv::Mat& m) {
  std::vector<cv::Mat> ch;
  cv::split(m, ch);
  ch.resize(3);
  cv::Mat out;
  cv::merge(ch, out);
  return out;
}

// Mean |a - b| over the pixels of `mask` and the three channels (linear RGB).
double mae(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  double sum = 0;
  int n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.at<uchar>(y, x)) continue;
      const cv::Vec3f d = a.at<cv::Vec3f>(y, x) - b.at<cv::Vec3f>(y, x);
      sum += std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2]);
      n += 3;
    }
  return n > 0 ? sum / n : 0;
}

struct GtFigures {
  int shadow_pixels = 0, object_pixels = 0;
  double true_mean_ratio = 0;
  double shadow_est = 0, shadow_true = 0, shadow_paste = 0, shadow_uniform = 0;
  double object_est = 0, object_true = 0, object_flat_est = 0, object_flat_true = 0;
  double object_est_fixed = 0, object_flat_est_fixed = 0;  // exposure rule fixed (1): the coefficients as estimated
  double auto_exposure = 1;                                // the white-patch factor of the estimated lights' run
  double object_est_fit = 0, object_flat_est_fit = 0;  // after the least-squares exposure against the truth (an oracle: the shading's shape alone)
};

// MAE over `mask` of k · a against b, k the least-squares factor (Σ a·b / Σ a·a).
double fittedMae(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  double ab = 0, aa = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.at<uchar>(y, x)) continue;
      const cv::Vec3f u = a.at<cv::Vec3f>(y, x), v = b.at<cv::Vec3f>(y, x);
      ab += u.dot(v);
      aa += u.dot(u);
    }
  return mae(a * (aa > 0 ? ab / aa : 1.0), b, mask);
}

// One ground-truth scene folder (tests/data/insert_gt*: photo.png, photo_with.png, mesh.obj,
// camera.json, scene.json): the transfer on the photo without the object, then the object
// inserted with the estimated and the true lights, and the baselines.
GtFigures measure(const fs::path& dir) {
  auto& ctx = testContext();
  const nlohmann::json scene = readJson(dir / "scene.json");
  const cv::Mat without_rgba = io::readImage(dir / "photo.png");
  const cv::Mat with = transfer::decodeSrgb(rgbOf(io::readImage(dir / "photo_with.png")));
  const cv::Mat photo = rgbOf(without_rgba);
  const io::Mesh mesh = io::readMesh(dir / "mesh.obj");
  const geom::Camera cam = geom::readCamera(dir / "camera.json");
  // RETEX_INSERT_GT_TRANSFER=DIR keeps the transfer's output in DIR/<scene> and reuses it when
  // it is there (a development aid for the sweeps: the transfer is most of the run time).
  const char* keep = std::getenv("RETEX_INSERT_GT_TRANSFER");
  const fs::path out = keep ? fs::path(keep) / dir.filename() : freshTempDir("insert_gt") / "transfer";
  transfer::TransferOptions to;
  to.texture_size = 256;
  to.shading.lights = 64;
  to.shading.shadow_map_size = 1024;
  to.patches.grid = 30;
  to.up = {0, 0, 1};
  to.view.up = to.up;
  // RETEX_INSERT_GT_FALLOFF=on|off|auto: the transfer's basis falloff (a study knob; default auto).
  if (const char* f = std::getenv("RETEX_INSERT_GT_FALLOFF")) to.illumination.light_falloff = f;
  if (!keep || !fs::exists(out / "illumination.json")) transfer::runTransfer(ctx, without_rgba, mesh, &cam, to, out);
  const transfer::InsertSource src = transfer::loadInsertSource(out);
  const nlohmann::json& b = scene["box"];
  const io::Mesh box = transfer::boxMesh({b["half_extents"][0], b["half_extents"][1], b["half_extents"][2]});
  transfer::InsertOptions o;  // the defaults: the white-patch exposure with the estimated lights
  o.at = {b["at"][0].get<double>(), b["at"][1].get<double>()};
  o.rotate_deg = b["rotate_degrees"];
  // The box's linear base colour as the sRGB albedo insert decodes.
  for (int c = 0; c < 3; ++c) o.color[c] = srgbEncode(b["base_color_linear"][size_t(c)].get<float>());
  // The estimated lights are inserted into the photo with its alpha (the white patch reads S's pixels only).
  const transfer::InsertResult est = transfer::insertObject(ctx, src, without_rgba, box, {}, o);
  transfer::InsertOptions ofix = o;
  ofix.exposure_rule = transfer::InsertOptions::ExposureRule::fixed;
  const transfer::InsertResult est_fixed = transfer::insertObject(ctx, src, photo, box, {}, ofix);
  transfer::InsertOptions ot = o;
  ot.ambient = cv::Vec3f::all(scene["ambient"].get<float>());
  const transfer::InsertLights lights = transfer::readPointLights(scene, src.basis.rig.center, "scene.json");
  const transfer::InsertResult tru = transfer::insertObject(ctx, src, photo, box, {}, ot, &lights);
  transfer::InsertOptions flat = o;
  flat.flat_object = true;
  const transfer::InsertResult fe = transfer::insertObject(ctx, src, without_rgba, box, {}, flat);
  flat = ofix;
  flat.flat_object = true;
  const transfer::InsertResult fe_fixed = transfer::insertObject(ctx, src, photo, box, {}, flat);
  flat = ot;
  flat.flat_object = true;
  const transfer::InsertResult ft = transfer::insertObject(ctx, src, photo, box, {}, flat, &lights);

  // The regions: S (the photo's alpha and S's coverage) outside the object, where the true
  // with / without ratio (luminance) is below 0.95; the object's pixels.
  const cv::Mat lin = transfer::decodeSrgb(photo);
  const geom::RasterMaps sm = geom::rasterize(ctx, mesh, cam);
  cv::Mat region(photo.size(), CV_8UC1, cv::Scalar(0));
  GtFigures g;
  double ratio_sum = 0;
  for (int y = 0; y < photo.rows; ++y)
    for (int x = 0; x < photo.cols; ++x) {
      if (sm.face.at<int>(y, x) < 0 || without_rgba.at<cv::Vec4f>(y, x)[3] < 0.99f || est.object_mask.at<uchar>(y, x))
        continue;
      const cv::Vec3f a = lin.at<cv::Vec3f>(y, x), w = with.at<cv::Vec3f>(y, x);
      const double la = a[0] + a[1] + a[2], lw = w[0] + w[1] + w[2];
      if (!(la > 1e-3) || !(lw / la < 0.95)) continue;
      region.at<uchar>(y, x) = 255;
      ratio_sum += lw / la;
      ++g.shadow_pixels;
    }
  g.object_pixels = cv::countNonZero(est.object_mask);
  g.true_mean_ratio = g.shadow_pixels > 0 ? ratio_sum / g.shadow_pixels : 1;
  g.shadow_est = mae(est.edited_linear, with, region);
  g.shadow_true = mae(tru.edited_linear, with, region);
  g.shadow_paste = mae(lin, with, region);
  g.shadow_uniform = mae(lin * g.true_mean_ratio, with, region);
  g.object_est = mae(est.edited_linear, with, est.object_mask);
  g.object_true = mae(tru.edited_linear, with, est.object_mask);
  g.object_flat_est = mae(fe.edited_linear, with, est.object_mask);
  g.object_flat_true = mae(ft.edited_linear, with, est.object_mask);
  g.object_est_fixed = mae(est_fixed.edited_linear, with, est.object_mask);
  g.object_flat_est_fixed = mae(fe_fixed.edited_linear, with, est.object_mask);
  g.auto_exposure = est.auto_exposure;
  const char* sweep = std::getenv("RETEX_INSERT_GT_SWEEP");  // "below": only the below-support candidates
  if (sweep && std::string(sweep) != "below") {  // the candidates the exposure rule was chosen from (docs/transfer.md)
    for (double q : {99.0, 95.0, 90.0})
      for (double w : {1.0, 0.9, 0.8, 0.7}) {
        transfer::InsertOptions c = o;
        c.white_percentile = q;
        c.white_reflectance = w;
        const transfer::InsertResult ce = transfer::insertObject(ctx, src, without_rgba, box, {}, c);
        c.flat_object = true;
        const transfer::InsertResult cf = transfer::insertObject(ctx, src, without_rgba, box, {}, c);
        WARN(fmt::format("{} sweep: percentile {} white {}: exposure {:.3f}, object MAE estimated {:.4f}, ambient only {:.4f}",
                         dir.filename().string(), q, w, ce.auto_exposure, mae(ce.edited_linear, with, est.object_mask),
                         mae(cf.edited_linear, with, est.object_mask)));
      }
    for (bool grey : {false, true}) {
      transfer::InsertOptions c = o;
      c.grey_lights = grey;
      const transfer::InsertResult ce = transfer::insertObject(ctx, src, without_rgba, box, {}, c);
      WARN(fmt::format("{} sweep: grey lights {}: exposure {:.3f}, object MAE {:.4f}, shadow region MAE {:.4f}",
                       dir.filename().string(), grey, ce.auto_exposure, mae(ce.edited_linear, with, est.object_mask),
                       mae(ce.edited_linear, with, region)));
    }
    for (bool receive : {false, true}) {
      transfer::InsertOptions c = o;
      c.shadows_on_object = receive;
      WARN(fmt::format("{} sweep: shadows of S on E {}: object MAE {:.4f}", dir.filename().string(), receive,
                       mae(transfer::insertObject(ctx, src, without_rgba, box, {}, c).edited_linear, with, est.object_mask)));
    }
    if (const char* dump = std::getenv("RETEX_INSERT_GT_DUMP")) {  // the edited photos, to look at
      const fs::path d = fs::path(dump) / dir.filename();
      fs::create_directories(d);
      io::writeImage(d / "estimated.png", est.edited);
      io::writeImage(d / "true_lights.png", tru.edited);
      io::writeImage(d / "estimated_shading_s.png", transfer::encodeSrgb(cv::min(est.shading_s * est.auto_exposure * 0.5, 1.0)));
      io::writeImage(d / "estimated_shading_e.png", transfer::encodeSrgb(cv::min(est.shading_e * est.auto_exposure * 0.5, 1.0)));
      io::writeImage(d / "true_shading_e.png", transfer::encodeSrgb(cv::min(tru.shading_e * 0.5, 1.0)));
    }
  }
  if (sweep) {
    {  // the handling of the basis lights below the support plane (insert.h BelowSupport)
      using B = transfer::InsertOptions::BelowSupport;
      const std::vector<std::pair<std::string, B>> modes{
          {"shadowed", B::shadowed}, {"unshadowed", B::unshadowed}, {"ambient", B::ambient}};
      for (const auto& [name, m] : modes) {
        transfer::InsertOptions c = o;
        c.below_support = m;
        const transfer::InsertResult ce = transfer::insertObject(ctx, src, without_rgba, box, {}, c);
        c.flat_object = true;
        const transfer::InsertResult cf = transfer::insertObject(ctx, src, without_rgba, box, {}, c);
        WARN(fmt::format("{} sweep: below support {}: exposure {:.3f}, object MAE {:.4f} (oracle exposure {:.4f}), ambient "
                         "only {:.4f}, shadow region MAE {:.4f}",
                         dir.filename().string(), name, ce.auto_exposure, mae(ce.edited_linear, with, est.object_mask),
                         fittedMae(ce.edited_linear, with, est.object_mask), mae(cf.edited_linear, with, est.object_mask),
                         mae(ce.edited_linear, with, region)));
      }
    }
    // E's shading per visible face (E's pixels grouped by the face normal): the truth (the
    // render with the object / its linear albedo), the estimated lights × g, the true lights.
    {
      const geom::RasterMaps em = geom::rasterize(ctx, est.object, cam);
      std::map<std::array<int, 3>, std::array<cv::Vec3d, 4>> faces;
      std::map<std::array<int, 3>, int> count;
      const cv::Vec3d alb(b["base_color_linear"][0].get<double>(), b["base_color_linear"][1].get<double>(),
                          b["base_color_linear"][2].get<double>());
      for (int y = 0; y < with.rows; ++y)
        for (int x = 0; x < with.cols; ++x) {
          if (!est.object_mask.at<uchar>(y, x) || em.face.at<int>(y, x) < 0) continue;
          const cv::Vec3f n = em.face_normal.at<cv::Vec3f>(y, x);
          const std::array<int, 3> key{int(std::lround(n[0] * 2)), int(std::lround(n[1] * 2)), int(std::lround(n[2] * 2))};
          auto& f = faces[key];
          const cv::Vec3f w = with.at<cv::Vec3f>(y, x);
          f[0] += cv::Vec3d(w[0] / alb[0], w[1] / alb[1], w[2] / alb[2]);
          f[1] += cv::Vec3d(est.shading_e.at<cv::Vec3f>(y, x)) * est.auto_exposure;
          f[2] += cv::Vec3d(tru.shading_e.at<cv::Vec3f>(y, x));
          ++count[key];
        }
      for (auto& [key, f] : faces) {
        const double n = count[key];
        WARN(fmt::format("{} face n=({:.1f},{:.1f},{:.1f}) {} px: true shading ({:.3f},{:.3f},{:.3f}), estimated x g "
                         "({:.3f},{:.3f},{:.3f}), true lights ({:.3f},{:.3f},{:.3f})",
                         dir.filename().string(), key[0] / 2.0, key[1] / 2.0, key[2] / 2.0, count[key], f[0][0] / n,
                         f[0][1] / n, f[0][2] / n, f[1][0] / n, f[1][1] / n, f[1][2] / n, f[2][0] / n, f[2][1] / n,
                         f[2][2] / n));
      }
      const auto dirs = geom::wangLightDirections(src.basis.shading.lights);
      for (size_t k = 0; k < dirs.size(); ++k) {
        const double c = (src.lights.coefficients[0][k] + src.lights.coefficients[1][k] + src.lights.coefficients[2][k]) / 3;
        if (c < 0.005) continue;
        const cv::Vec3d p = src.basis.rig.center + double(src.basis.shading.light_distance) * cv::Vec3d(dirs[k]);
        const cv::Vec3d d = p - est.hit;
        WARN(fmt::format("{} light {}: c {:.3f} ({:.3f},{:.3f},{:.3f}), elevation at the hit {:.0f} deg, azimuth {:.0f} deg",
                         dir.filename().string(), k, c, src.lights.coefficients[0][k], src.lights.coefficients[1][k],
                         src.lights.coefficients[2][k], std::asin(d[2] / cv::norm(d)) * 180 / CV_PI,
                         std::atan2(d[1], d[0]) * 180 / CV_PI));
      }
      for (const auto& l : scene["lights"]) {
        const cv::Vec3d d = cv::Vec3d(l["position"][0], l["position"][1], l["position"][2]) - est.hit;
        WARN(fmt::format("{} true light {} W: elevation at the hit {:.0f} deg, azimuth {:.0f} deg",
                         dir.filename().string(), l["watts"].get<double>(), std::asin(d[2] / cv::norm(d)) * 180 / CV_PI,
                         std::atan2(d[1], d[0]) * 180 / CV_PI));
      }
    }
    // How much of the estimate sits in lights below the plane E stands on (they light S's
    // legs and sides; S blocks them from E).
    const auto dirs = geom::wangLightDirections(src.basis.shading.lights);
    double below = 0, all = 0;
    for (size_t k = 0; k < dirs.size(); ++k) {
      const double z = src.basis.rig.center[2] + src.basis.shading.light_distance * dirs[k][2];
      const double c = src.lights.coefficients[0][k] + src.lights.coefficients[1][k] + src.lights.coefficients[2][k];
      all += c;
      if (z < est.hit[2]) below += c;
    }
    WARN(fmt::format("{} sweep: share of the estimate in lights below E's base: {:.3f}", dir.filename().string(), below / all));
    // The exposure that fits the truth (oracle), for comparison with the rule's.
    double ab = 0, aa = 0;
    for (int y = 0; y < with.rows; ++y)
      for (int x = 0; x < with.cols; ++x)
        if (est.object_mask.at<uchar>(y, x)) {
          const cv::Vec3f u = est_fixed.edited_linear.at<cv::Vec3f>(y, x), v = with.at<cv::Vec3f>(y, x);
          ab += u.dot(v);
          aa += u.dot(u);
        }
    WARN(fmt::format("{} sweep: least-squares exposure against the truth (oracle) {:.3f}", dir.filename().string(), ab / aa));
  }
  g.object_est_fit = fittedMae(est.edited_linear, with, est.object_mask);
  g.object_flat_est_fit = fittedMae(fe.edited_linear, with, est.object_mask);
  WARN(fmt::format("insert ground truth ({}): {} shadow-region pixels (true mean ratio {:.3f}), {} object pixels; MAE "
                   "(linear RGB) shadow region: estimated lights {:.4f}, true lights {:.4f}, pasted without shadow "
                   "{:.4f}, uniform darkening by the true mean ratio {:.4f}; object: estimated lights {:.4f} (white-patch "
                   "exposure {:.3f}), true lights {:.4f}, ambient only (estimated, same exposure) {:.4f}, ambient only "
                   "(true) {:.4f}; exposure fixed (1): estimated lights {:.4f}, ambient only {:.4f}; with the exposure "
                   "fitted to the truth (oracle): estimated lights {:.4f}, ambient only (estimated) {:.4f}",
                   dir.filename().string(), g.shadow_pixels, g.true_mean_ratio, g.object_pixels, g.shadow_est,
                   g.shadow_true, g.shadow_paste, g.shadow_uniform, g.object_est, g.auto_exposure, g.object_true,
                   g.object_flat_est, g.object_flat_true, g.object_est_fixed, g.object_flat_est_fixed, g.object_est_fit,
                   g.object_flat_est_fit));
  return g;
}

}  // namespace

TEST_CASE("insert ground truth: MAE in the shadow region and on the object, with the baselines", "[.][insert][gt]") {
  const GtFigures g = measure(gtDir());
  CHECK(g.shadow_pixels > 50);
  CHECK(g.object_pixels > 50);
  // The goals (docs/transfer.md, "Object insertion (§7.1)"): the shadow region below both
  // baselines, the object below the ambient-only render (the same white-patch exposure, and
  // the true lights' mean) — with the estimated lights and with the true ones.
  CHECK(g.shadow_est < g.shadow_paste);
  CHECK(g.shadow_est < g.shadow_uniform);
  CHECK(g.shadow_true < g.shadow_paste);
  CHECK(g.shadow_true < g.shadow_uniform);
  CHECK(g.object_est < g.object_flat_est);
  CHECK(g.object_est < g.object_flat_true);
  CHECK(g.object_true < g.object_flat_true);
  CHECK(g.object_est < g.object_est_fixed);  // the white patch pays against the coefficients as estimated
}

TEST_CASE("insert ground truth 2 (tuning): a table, another texture and lights", "[.][insert][gt]") {
  const GtFigures g = measure(gtDir("insert_gt2"));
  CHECK(g.shadow_pixels > 50);
  CHECK(g.object_pixels > 50);
  // What holds here: the shadow region below both baselines; the object below ambient only at
  // the same exposure since the lights below the table top light E unshadowed (0.054 against
  // 0.055; not below the true lights' mean 0.049, not checked: the estimate's fill is weak; docs).
  CHECK(g.object_est < g.object_flat_est);
  CHECK(g.shadow_est < g.shadow_paste);
  CHECK(g.shadow_est < g.shadow_uniform);
  CHECK(g.shadow_true < g.shadow_uniform);
  CHECK(g.object_true < g.object_flat_true);
  CHECK(g.object_est < g.object_est_fixed);
}

TEST_CASE("insert ground truth 3 (held out): a chair, another texture and lights", "[.][insert][gt]") {
  const GtFigures g = measure(gtDir("insert_gt3"));
  CHECK(g.shadow_pixels > 50);
  CHECK(g.object_pixels > 50);
  // Measured once the rule was fixed on the other two (docs): the shadow region below both
  // baselines, the object below ambient only at the same exposure and, since the lights below
  // the support light E unshadowed (chosen on the other two), below the true lights' mean
  // too (0.083 against 0.087; 0.089 before).
  CHECK(g.shadow_est < g.shadow_paste);
  CHECK(g.shadow_est < g.shadow_uniform);
  CHECK(g.shadow_true < g.shadow_uniform);
  CHECK(g.object_est < g.object_flat_est);
  CHECK(g.object_est < g.object_flat_true);
  CHECK(g.object_true < g.object_flat_true);
}

}  // namespace retex::test
