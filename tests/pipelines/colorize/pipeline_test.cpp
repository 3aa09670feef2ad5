// The whole colorization on a generated two-colour chair (known camera, and estimated), and
// its bad inputs.
#include <catch2/catch.hpp>

#include "colorize_scene.h"
#include "core/error.h"
#include "pipelines/colorize/pipeline.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

colorize::ColorizeOptions smallOptions() {
  colorize::ColorizeOptions o;
  o.analysis_side = 128;
  o.flatten.working_side = 128;
  o.views.synthesis_size = 128;
  o.projection.atlas_size = 256;
  o.view.render_size = 96;
  o.view.refine_rounds = 2;
  return o;
}

}  // namespace

TEST_CASE("colorize: the chair's parts get their photo colours", "[colorize][pipeline]") {
  const ColorizeScene s = colorizeScene(160);
  const colorize::ColorizeOptions o = smallOptions();
  colorize::ColorizeResult r = colorize::colorizeShape(testContext(), s.photo, {}, s.mesh, &s.camera, o);
  CAPTURE(r.regions.count, r.patches.size(), r.projection.unseen_faces);
  CHECK(r.regions.count >= 2);
  REQUIRE(r.views.size() == 6);
  // The seat and the back are matched to different regions.
  const int seat = s.mesh.findPart("seat"), back = s.mesh.findPart("back");
  CHECK(r.correspondence.segment_region[size_t(seat)] != r.correspondence.segment_region[size_t(back)]);
  // Mean atlas colour per part, over every texel a view gave a colour (all six views: the
  // bottom view's seat came out in the background's white until lib/synth stopped rescaling
  // the caller's guides in place), against the part's colour (up to one global gain).
  std::vector<cv::Vec3d> sum(size_t(s.mesh.partCount()), cv::Vec3d(0, 0, 0));
  std::vector<int> n(size_t(s.mesh.partCount()), 0);
  std::vector<int> part_of_face;
  for (auto f : r.projection.uv_mesh.tri.faces()) part_of_face.push_back(r.projection.uv_mesh.partOf(f));
  const cv::Mat& tex = r.projection.texture;
  for (int y = 0; y < tex.rows; ++y)
    for (int x = 0; x < tex.cols; ++x) {
      const int f = r.projection.texel_face.at<int>(y, x);
      if (f < 0 || r.projection.texel_view.at<int>(y, x) < 0) continue;
      const int p = part_of_face[size_t(f)];
      const cv::Vec3f c = tex.at<cv::Vec3f>(y, x);
      sum[size_t(p)] += cv::Vec3d(c[0], c[1], c[2]);
      ++n[size_t(p)];
    }
  for (int p : {seat, back}) {
    REQUIRE(n[size_t(p)] > 0);
    const cv::Vec3d m = sum[size_t(p)] / n[size_t(p)];
    const cv::Vec3f t = s.part_colour[size_t(p)];
    // Chromaticity (colour up to the illumination's gain).
    const cv::Vec3d mc = m / (m[0] + m[1] + m[2]), tc = cv::Vec3d(t[0], t[1], t[2]) / double(t[0] + t[1] + t[2]);
    CAPTURE(p, m, t);
    CHECK(cv::norm(mc - tc) < 0.08);
  }
  // The estimated view keeps the photo where it sees the surface (known camera: the view's
  // direction is the photo's), and those pixels are the photo's reflectance.
  REQUIRE(!r.views[0].known.empty());
  const int object = cv::countNonZero(r.views[0].maps.face >= 0);
  const int kept = cv::countNonZero(r.views[0].known & (r.views[0].maps.face >= 0));
  CAPTURE(object, kept, cv::countNonZero(r.photo_known));
  CHECK(kept > object / 3);
  CHECK(r.views[0].guide_fidelity > 0.9);
  CHECK(r.seams.mean_jump_after <= r.seams.mean_jump_before + 1e-9);
  CHECK(r.summary["timings_ms"].contains("view_synthesis"));
  // Outputs.
  const fs::path dir = freshTempDir("colorize_out");
  colorize::writeColorizeOutputs(testContext(), r, o, dir / "out", dir / "keep");
  for (const char* f : {"shape.glb", "shape.obj", "shape.mtl", "views/estimated.png", "views/back.png", "views/top.png",
                        "renders/estimated_view.png", "renders/novel_view.png", "segmentation.png", "parts.png",
                        "summary.json"}) {
    INFO(f);
    CHECK(fs::exists(dir / "out" / f));
  }
  CHECK(fs::exists(dir / "keep" / "reflectance.png"));
}

TEST_CASE("colorize: estimated camera on the chair", "[colorize][pipeline]") {
  const ColorizeScene s = colorizeScene(160);
  colorize::ColorizeOptions o = smallOptions();
  o.views.extra_views = false;
  const colorize::ColorizeResult r = colorize::colorizeShape(testContext(), s.photo, {}, s.mesh, nullptr, o);
  CHECK(r.camera_estimated);
  CHECK(r.view_estimate.silhouette_iou > 0.6);
  CHECK(r.views.size() == 2);
  // The second opinion (silhouette + edges) was taken and recorded.
  REQUIRE(r.summary.contains("second_opinion"));
  CHECK(r.summary["second_opinion"]["angle_deg"].get<double>() >= 0);
}

TEST_CASE("colorize: bad inputs are refused before any work", "[colorize]") {
  const ColorizeScene s = colorizeScene(64);
  cl::Context& ctx = testContext();
  const colorize::ColorizeOptions o = smallOptions();
  // No object: a uniform image (no alpha).
  const cv::Mat plain(64, 64, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  CHECK_THROWS_AS(colorize::colorizeShape(ctx, plain, {}, s.mesh, &s.camera, o), InvalidInput);
  // Mask of another size.
  try {
    colorize::checkColorizeInputs(s.photo, cv::Mat(32, 32, CV_8UC1, cv::Scalar(255)), s.mesh, &s.camera);
    FAIL("no error");
  } catch (const InvalidInput& e) {
    CHECK(e.subject() == "mask");
  }
  // A mesh without faces.
  try {
    colorize::checkColorizeInputs(s.photo, {}, io::Mesh(), &s.camera);
    FAIL("no error");
  } catch (const InvalidInput& e) {
    CHECK(e.subject() == "shape");
  }
  // A camera of another size.
  geom::Camera c = s.camera;
  c.width = 100;
  try {
    colorize::checkColorizeInputs(s.photo, {}, s.mesh, &c);
    FAIL("no error");
  } catch (const InvalidInput& e) {
    CHECK(e.subject() == "camera");
  }
  colorize::ColorizeOptions bad = o;
  bad.analysis_side = 4;
  CHECK_THROWS_WITH(bad.check(), Catch::Contains("analysis_side"));
}

}  // namespace retex::test
