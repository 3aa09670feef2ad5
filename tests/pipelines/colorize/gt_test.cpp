// The colorization's ground-truth figures (issue 23, item 8a): the evaluation itself on a
// generated textured plane (no data needed), CIEDE2000 against Sharma et al.'s test pairs,
// the per-scene table (hidden: `colorize_tests "[.][gt]"`, every scene, minutes) and one
// asserting scene ([data], skipped visibly without ../shared/data).
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdlib>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "gt_figures.h"
#include "io/mesh.h"

namespace retex::test {

namespace {

// Tileable anisotropic texture: wrap-blurred noise stretched along one oblique direction
// (an anisotropic Gaussian autocorrelation: scale and orientation both identifiable), n².
cv::Mat anisotropicTexture(int n) {
  cv::Mat noise(n, n, CV_32F), tiled, blurred;
  cv::RNG rng(5);
  rng.fill(noise, cv::RNG::UNIFORM, -1.0, 1.0);
  cv::repeat(noise, 3, 3, tiled);
  cv::Mat k = cv::Mat::zeros(15, 15, CV_32F);
  for (int i = -7; i <= 7; ++i) k.at<float>(7 + i / 3, 7 + i) = 1;  // a line ~18° from horizontal
  k /= cv::sum(k)[0];
  cv::filter2D(tiled, blurred, -1, k, {-1, -1}, 0, cv::BORDER_WRAP);
  cv::GaussianBlur(blurred, blurred, cv::Size(), 1.0);
  const cv::Mat nz = blurred(cv::Rect(n, n, n, n));
  double lo, hi;
  cv::minMaxLoc(nz, &lo, &hi);
  cv::Mat t(n, n, CV_32FC3);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const float v = float(0.2 + 0.6 * (nz.at<float>(y, x) - lo) / (hi - lo));
      t.at<cv::Vec3f>(y, x) = cv::Vec3f(v, 0.8f * v, 0.6f * v);
    }
  return t;
}

// A 1×1 vertical square in the plane y = 0 (normal -y, x right, z up), its UVs the box
// projection of a texture tiled `tiles`² times over it: a Projection of it whose atlas is that
// tiling (so the atlas is exactly the box-projected truth at tiles·tile texels per unit).
colorize::Projection texturedPlane(const cv::Mat& tile, int tiles) {
  io::MeshData d;
  d.part_names = {"plane"};
  d.positions = {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}};
  d.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  d.addFace({0, 1, 2}, 0, {0, 1, 2});
  d.addFace({0, 2, 3}, 0, {0, 2, 3});
  colorize::Projection p;
  p.uv_mesh = io::buildMesh(d, {}, "plane");
  cv::repeat(tile, tiles, tiles, p.texture);
  p.texel_face = cv::Mat(p.texture.size(), CV_32SC1, cv::Scalar(0));
  p.texel_view = cv::Mat(p.texture.size(), CV_32SC1, cv::Scalar(0));
  return p;
}

geom::Camera obliqueCamera(int size, double azimuth_deg) {
  const double a = azimuth_deg * CV_PI / 180;
  const cv::Vec3d target(0.5, 0, 0.5), eye = target + 1.6 * cv::Vec3d(std::sin(a), -std::cos(a), 0.25);
  geom::Camera c = geom::lookAt(eye, target, {0, 0, 1});
  c.width = c.height = size;
  c.K = cv::Matx33d(size * 1.1, 0, size / 2.0, 0, size * 1.1, size / 2.0, 0, 0, 1);
  return c;
}

colorize::Segmentation segmentFromEnv() {
  const char* e = std::getenv("RETEX_COLORIZE_SEGMENT");
  const std::string s = e ? e : "parts";
  if (s == "parts") return colorize::Segmentation::parts;
  if (s == "sdf") return colorize::Segmentation::sdf;
  FAIL("RETEX_COLORIZE_SEGMENT: unknown segmentation " << s);
  return colorize::Segmentation::parts;
}

}  // namespace

TEST_CASE("colorize evaluate: the truth seen obliquely has scale 1 and orientation 0", "[colorize]") {
  const cv::Mat tile = anisotropicTexture(64);
  const double tpu = 4 * 64;  // the plane carries 4 tiles per unit
  colorize::GtFigureOptions o;
  o.azimuths = 1;
  o.recovery.crop = 64;
  for (const double az : {0.0, 35.0}) {
    CAPTURE(az);
    const geom::Camera cam = obliqueCamera(200, az);
    // The truth itself: scale ~1, orientation ~0, small BDS.
    const colorize::Projection truth = texturedPlane(tile, 4);
    const auto f = colorize::evaluateAgainstTruth(testContext(), truth, {{tile, tpu}}, cam, {0, 0, 1}, o);
    REQUIRE(f.size() == 1);
    CAPTURE(f[0].bds, f[0].scale_ratio, f[0].orientation_error_deg, f[0].de00);
    REQUIRE(f[0].squares == 1);
    CHECK(f[0].scale_ratio == Approx(1).margin(0.1));
    CHECK(f[0].orientation_error_deg < 6);
    CHECK(f[0].de00 < 0.5);
    // Features twice as large (2 tiles per unit), and turned by 90° (the tile transposed).
    const auto big = colorize::evaluateAgainstTruth(testContext(), texturedPlane(tile, 2), {{tile, tpu}}, cam, {0, 0, 1}, o);
    CAPTURE(big[0].bds, big[0].scale_ratio);
    CHECK(big[0].scale_ratio == Approx(2).margin(0.25));
    CHECK(big[0].bds > f[0].bds);
    cv::Mat turned;
    cv::rotate(tile, turned, cv::ROTATE_90_CLOCKWISE);
    const auto rot = colorize::evaluateAgainstTruth(testContext(), texturedPlane(turned, 4), {{tile, tpu}}, cam, {0, 0, 1}, o);
    CAPTURE(rot[0].bds, rot[0].orientation_error_deg);
    CHECK(rot[0].orientation_error_deg > 60);
    CHECK(rot[0].bds > f[0].bds);
  }
}

TEST_CASE("colorize evaluate: one global gain, then CIEDE2000 per part", "[colorize]") {
  // Sharma, Wu & Dalal (2005), Table 1: pairs 1, 7, 17, 25.
  CHECK(vision::ciede2000({50, 2.6772, -79.7751}, {50, 0, -82.7485}) == Approx(2.0425).margin(1e-4));
  CHECK(vision::ciede2000({50, 0, 0}, {50, -1, 2}) == Approx(2.3669).margin(1e-4));
  CHECK(vision::ciede2000({50, 2.5, 0}, {73, 25, -18}) == Approx(27.1492).margin(1e-4));
  CHECK(vision::ciede2000({60.2574, -34.0099, 36.2677}, {60.4626, -34.1751, 39.4387}) == Approx(1.2644).margin(1e-4));
  const cv::Vec3d white = vision::labOfLinearRgb({1, 1, 1});
  CHECK(white[0] == Approx(100).margin(0.01));
  CHECK(std::abs(white[1]) < 0.01);
  CHECK(std::abs(white[2]) < 0.01);
  // A recovered set off by one gain matches exactly; a wrong hue does not.
  const std::vector<cv::Vec3d> truth{{0.3, 0.1, 0.05}, {0.05, 0.1, 0.3}, {0.2, 0.2, 0.2}};
  std::vector<cv::Vec3d> rec{truth[0] * 0.5, truth[1] * 0.5, {0, 0, 0}};
  const std::vector<double> de = colorize::gainMatchedDe00(rec, truth, {1, 1, 0});
  CHECK(de[0] < 1e-6);
  CHECK(de[1] < 1e-6);
  CHECK(de[2] == -1);
  rec[1] = cv::Vec3d(0.3, 0.1, 0.05) * 0.5;
  CHECK(colorize::gainMatchedDe00(rec, truth, {1, 1, 0})[1] > 30);
  CHECK_THROWS_AS(colorize::gainMatchedDe00(rec, truth, {1, 1}), InvalidInput);
  colorize::GtFigureOptions o;
  o.azimuths = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("azimuths"));
  o = {};
  o.min_side = 10;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("min_side"));
  o = {};
  o.max_tilt_deg = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("max_tilt_deg"));
}

// One asserting scene (the shared red_chair: one fabric part), known camera, small views: the
// colorization's mean colour is within 10 ΔE00 of the truth and closer than the naive
// projection's (whose unseen faces take the seen side's shading), its texture at the truth's
// scale, and the projection's part labels right.
TEST_CASE("colorize: ground truth of the red chair beats the naive projection in colour", "[colorize][data]") {
  RETEX_REQUIRE_DATA(data, "transfer_scenes/red_chair/scene.json");
  auto s = loadGtScene(data / "transfer_scenes" / "red_chair");
  if (!s) return;
  colorize::ColorizeOptions o;
  o.views.synthesis_size = 192;
  o.projection.atlas_size = 384;
  colorize::GtFigureOptions go;
  go.azimuths = 2;
  const GtSceneRow row = colorizeGtScene(*s, o, segmentFromEnv(), true, go);
  INFO(formatRow(row));
  REQUIRE(row.parts.size() == 1);
  const GtPartRow& p = row.parts[0];
  CHECK(p.ours.de00 < 10);
  CHECK(p.ours.de00 < p.naive.de00);
  REQUIRE(p.ours.squares > 0);
  CHECK(p.ours.scale_ratio == Approx(1).margin(0.3));
  CHECK(row.label_accuracy > 0.95);
}

// The table of docs/colorize.md: every ground-truth scene (RETEX_SCENE: only that one), the
// segmentation of RETEX_COLORIZE_SEGMENT (parts), known cameras with RETEX_KNOWN_CAMERA, view
// and atlas sizes RETEX_SYNTHESIS_SIZE / RETEX_ATLAS_SIZE, the region-aware shading with
// RETEX_REGION_SHADING, the views synthesized from the photo itself with RETEX_FROM_PHOTO;
// rows to the log and, as JSON lines, to $RETEX_GT_OUT when set.
TEST_CASE("colorize: ground-truth figures on every scene", "[.][gt]") {
  const colorize::Segmentation seg = segmentFromEnv();
  const char* only = std::getenv("RETEX_SCENE");
  const char* out = std::getenv("RETEX_GT_OUT");
  int done = 0;
  for (const fs::path& dir : gtSceneDirs()) {
    if (only && dir.filename() != only) continue;
    auto s = loadGtScene(dir);
    if (!s) continue;
    colorize::ColorizeOptions o;
    if (const char* v = std::getenv("RETEX_SYNTHESIS_SIZE")) o.views.synthesis_size = std::atoi(v);
    if (const char* v = std::getenv("RETEX_ATLAS_SIZE")) o.projection.atlas_size = std::atoi(v);
    if (std::getenv("RETEX_REGION_SHADING")) o.region_shading = true;
    if (std::getenv("RETEX_FROM_PHOTO")) o.synthesize_from_reflectance = false;
    if (const char* v = std::getenv("RETEX_SHADING_SIGMA")) o.flatten.shading_sigma = std::atof(v);
    if (const char* v = std::getenv("RETEX_SECOND_OPINION")) o.second_opinion = std::string(v) == "1";
    if (const char* v = std::getenv("RETEX_VIEW_DESCRIPTOR"))
      o.view.descriptor = std::string(v) == "lambert"         ? vision::ViewDescriptor::lambert
                          : std::string(v) == "lambert_edges" ? vision::ViewDescriptor::lambert_edges
                                                              : vision::ViewDescriptor::silhouette_edges;
    const GtSceneRow row = colorizeGtScene(*s, o, seg, std::getenv("RETEX_KNOWN_CAMERA") != nullptr);
    WARN(formatRow(row));
    if (out) {
      nlohmann::json j = {{"scene", row.scene}, {"holdout", row.holdout}, {"segment", row.segment},
                          {"rotation_error_deg", row.rotation_error_deg}, {"label_accuracy", row.label_accuracy},
                          {"naive_label_accuracy", row.naive_label_accuracy}, {"seconds", row.seconds},
                          {"synthesis_size", o.views.synthesis_size}, {"atlas_size", o.projection.atlas_size}};
      for (const GtPartRow& p : row.parts)
        j["parts"].push_back({{"part", p.part}, {"material", p.material},
                              {"bds", p.ours.bds}, {"naive_bds", p.naive.bds}, {"squares", p.ours.squares},
                              {"naive_squares", p.naive.squares}, {"scale", p.ours.scale_ratio},
                              {"naive_scale", p.naive.scale_ratio}, {"orientation_error", p.ours.orientation_error_deg},
                              {"naive_orientation_error", p.naive.orientation_error_deg}, {"de00", p.ours.de00},
                              {"naive_de00", p.naive.de00}});
      j["timings_ms"] = row.summary["timings_ms"];
      j["regions"] = row.summary["image_analysis"]["regions"];
      if (row.summary.contains("second_opinion")) j["second_opinion"] = row.summary["second_opinion"];
      std::ofstream(out, std::ios::app) << j.dump() << "\n";
    }
    ++done;
  }
  if (!done) WARN("SKIPPED: no ground-truth scene with its shared data (../shared/data) found");
}

// The view descriptors on the known cameras of every ground-truth scene (issue 23 item 2 and
// the front/back flip of item 8a): rotation error of estimateView's camera per descriptor, the
// colorization's view options (hidden: `colorize_tests "[.][gt_view]"`, a few minutes).
TEST_CASE("colorize: view descriptors on every ground-truth scene", "[.][gt_view]") {
  const std::vector<std::pair<const char*, vision::ViewDescriptor>> kinds = {
      {"silhouette_edges", vision::ViewDescriptor::silhouette_edges},
      {"lambert", vision::ViewDescriptor::lambert},
      {"lambert_edges", vision::ViewDescriptor::lambert_edges}};
  std::map<std::string, std::vector<double>> errors;
  for (const fs::path& dir : gtSceneDirs()) {
    auto s = loadGtScene(dir);
    if (!s || (s->holdout && !std::getenv("RETEX_WITH_HOLDOUT"))) continue;  // held out unless asked (measured once, at the end)
    cv::Mat rgb;
    cv::cvtColor(s->photo, rgb, cv::COLOR_RGBA2RGB);
    std::string line = s->name + (s->holdout ? " (holdout)" : "") + ":";
    for (const auto& [name, d] : kinds) {
      colorize::ColorizeOptions co;  // the colorization's view options, descriptor replaced
      vision::ViewEstimationOptions vo = co.view;
      vo.up = co.up;
      vo.descriptor = d;
      const vision::ViewEstimate e = vision::estimateView(testContext(), s->proxy, s->mask, rgb, vo);
      const double err = vision::rotationErrorDegrees(e.camera, s->camera);
      if (!s->holdout) errors[name].push_back(err);
      line += fmt::format(" {} {:.1f}° (IoU {:.3f})", name, err, e.silhouette_iou);
    }
    WARN(line);
  }
  for (const auto& [name, v] : errors) {
    double sum = 0;
    int over = 0;
    for (double e : v) sum += e, over += e > 20;
    WARN(fmt::format("{}: mean {:.2f}° over {} tuning scenes, {} above 20°", name, v.empty() ? 0.0 : sum / v.size(), v.size(), over));
  }
}

}  // namespace retex::test
