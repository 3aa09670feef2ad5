// Ground truth and metrics for video retexturing (lib/pipelines/retexture/video_eval.h,
// issue 22 item 8): the synthetic sequences are exact, the drift and warping error measure
// what they claim, visibility excludes occluded points, the baselines run.
#include <cmath>

#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>

#include "support/cl_support.h"
#include "core/error.h"
#include "pipelines/retexture/mesh.h"
#include "pipelines/retexture/poisson.h"
#include "pipelines/retexture/uv_field.h"
#include "pipelines/retexture/video_eval.h"
#include "pipelines/retexture/video_scenes.h"
#include "support/test_support.h"

namespace rt = retex::retexture;
using retex::test::flatField;

namespace {

// A small deforming clip from a real photo (bench: 640x480, 100 frames).
rt::VideoGroundTruth smallDeforming(const std::filesystem::path& data, bool occluder, double noise = 1.0, int frames = 12) {
  const cv::Mat photo = cv::imread((data / "textures" / "gimp_brick.png").string(), cv::IMREAD_COLOR);
  REQUIRE(!photo.empty());
  rt::DeformingSequenceOptions o;
  o.size = {192, 144};
  o.frames = frames;
  o.noise_sigma = noise;
  o.occluder = occluder;
  o.occluder_first = 0;
  o.occluder_last = frames - 1;
  o.occluder_radius = 0.15;
  // Motion scaled so that 12 frames cover a good part of the bench's path.
  o.motion = 1.5;
  return rt::makeDeformingSequence(photo, o);
}

retex::test::AnalyticSequenceOptions smallAnalytic(int frames = 12) {
  retex::test::AnalyticSequenceOptions o;
  o.scene.width = 128;
  o.scene.height = 112;
  o.scene.wavelength = 60;
  o.scene.amplitude = 8;
  o.scene.roi_margin = 8;
  o.frames = frames;
  o.rotation_amp_deg = 40;  // fast: 12 frames of a much larger motion than the bench's
  o.depth_variation = 0.5;
  o.persistent_roi = false;  // points leave the ROI: visibility is tested
  return o;
}

// The key field carried by the true inverse map, shifted by `shift` key pixels.
cv::Mat shiftedTrueField(const rt::VideoGroundTruth& seq, int t, const cv::Mat& key, cv::Point2d shift) {
  const cv::Mat& inv = seq.inverse[size_t(t)];
  cv::Mat out(inv.size(), CV_32FC2, cv::Scalar(NAN, NAN));
  for (int y = 0; y < inv.rows; ++y)
    for (int x = 0; x < inv.cols; ++x) {
      const cv::Vec2f k = inv.at<cv::Vec2f>(y, x);
      cv::Vec2d v;
      if (std::isfinite(k[0]) && rt::sampleField(key, cv::Point2d(k[0], k[1]) + shift, v))
        out.at<cv::Vec2f>(y, x) = cv::Vec2f(float(v[0]), float(v[1]));
    }
  return out;
}

void checkExact(const rt::VideoGroundTruth& seq) {
  const cv::Size size = seq.size();
  REQUIRE(seq.forward.size() == seq.frames.size());
  REQUIRE(seq.inverse.size() == seq.frames.size());
  double worst_fi = 0, worst_if = 0, worst_map = 0;
  int checked = 0;
  for (int t = 0; t < seq.frameCount(); t += 3)
    for (int y = 1; y < size.height; y += 5)
      for (int x = 2; x < size.width; x += 7) {
        // forward(inverse(q)) == q
        const cv::Vec2f k = seq.inverse[size_t(t)].at<cv::Vec2f>(y, x);
        if (std::isfinite(k[0])) {
          cv::Point2d q;
          const bool ok = seq.forward_point(t, {k[0], k[1]}, q);
          CAPTURE(t, x, y, k[0], k[1]);
          REQUIRE(ok);
          worst_fi = std::max(worst_fi, std::hypot(q.x - x, q.y - y));
          ++checked;
        }
        // inverse(forward(p)) == p for key ROI points still seen at t; the map equals the exact function.
        if (!seq.point_visible[size_t(t)].at<unsigned char>(y, x)) continue;
        const cv::Vec2f f = seq.forward[size_t(t)].at<cv::Vec2f>(y, x);
        cv::Point2d q, p;
        REQUIRE(seq.forward_point(t, {double(x), double(y)}, q));
        worst_map = std::max(worst_map, std::hypot(q.x - f[0], q.y - f[1]));
        if (seq.inverse_point(t, q, p)) worst_if = std::max(worst_if, std::hypot(p.x - x, p.y - y));
      }
  CAPTURE(seq.name, checked);
  CHECK(checked > 100);
  CHECK(worst_fi < 1e-3);
  CHECK(worst_if < 1e-3);
  CHECK(worst_map < 1e-3);
  // The key frame's forward map is the identity.
  double worst_id = 0;
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      if (!seq.key_roi.at<unsigned char>(y, x)) continue;
      const cv::Vec2f f = seq.forward[0].at<cv::Vec2f>(y, x);
      worst_id = std::max(worst_id, std::hypot(double(f[0]) - x, double(f[1]) - y));
    }
  CHECK(worst_id < 1e-3);
}

// Mean |frame_t(q) - key(inverse_t(q))| over the visible pixels (0..255), and the same
// without the warp (key(q)) as the control.
std::pair<double, double> resampleError(const rt::VideoGroundTruth& seq, int t) {
  cv::Mat key, cur;
  seq.frames[0].convertTo(key, CV_32FC3);
  seq.frames[size_t(t)].convertTo(cur, CV_32FC3);
  cv::Mat map(key.size(), CV_32FC2, cv::Scalar(-100, -100));
  seq.inverse[size_t(t)].copyTo(map, seq.visible[size_t(t)]);
  cv::Mat warped;
  cv::remap(key, warped, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  double e = 0, c = 0;
  int n = 0;
  for (int y = 0; y < key.rows; ++y)
    for (int x = 0; x < key.cols; ++x) {
      if (!seq.visible[size_t(t)].at<unsigned char>(y, x)) continue;
      e += cv::norm(cur.at<cv::Vec3f>(y, x) - warped.at<cv::Vec3f>(y, x), cv::NORM_L1) / 3;
      c += cv::norm(cur.at<cv::Vec3f>(y, x) - key.at<cv::Vec3f>(y, x), cv::NORM_L1) / 3;
      ++n;
    }
  REQUIRE(n > 0);
  return {e / n, c / n};
}

}  // namespace

TEST_CASE("deforming sequence is exact: maps invert each other, frames resample the key frame", "[retexture][video][data]") {
  RETEX_REQUIRE_DATA(data, "textures/gimp_brick.png");
  const auto seq = smallDeforming(data, false, 0.0);
  checkExact(seq);
  const auto [err, control] = resampleError(seq, seq.frameCount() - 1);
  CAPTURE(err, control);
  INFO("resampled through the inverse map: " << err << " levels, unwarped: " << control);
  // Bilinear re-interpolation of an already bilinear render: a few levels; the unwarped control is far off.
  CHECK(err < 6.0);
  CHECK(control > 4 * err);
  // Deterministic given the seed.
  const auto again = smallDeforming(data, false, 0.0);
  CHECK(cv::norm(again.frames.back(), seq.frames.back(), cv::NORM_INF) == 0);
}

TEST_CASE("analytic fold sequence is exact and its UV is the scene's", "[retexture][video]") {
  const auto seq = retex::test::makeAnalyticSequence(smallAnalytic());
  checkExact(seq);
  // The key field carried by the true warp is the scene's own UV at frame t.
  const auto o = smallAnalytic();
  retex::test::SceneSpec s = o.scene;
  const int t = seq.frameCount() - 1;
  s.rotation_deg += o.rotation_amp_deg * std::sin(2 * CV_PI * t / 100.0);
  s.amplitude *= 1 + o.depth_variation * std::sin(2 * CV_PI * t / 70.0);
  const auto sc = retex::test::renderScene(s);
  const cv::Mat carried = rt::trueField(seq, t, seq.key_uv);
  // Away from the key ROI's border (where the bilinear sample of the key UV has NaN neighbours).
  cv::Mat inner;
  cv::erode(seq.key_roi, inner, cv::Mat(), cv::Point(-1, -1), 2);
  double worst = 0;
  int n = 0;
  for (int y = 0; y < sc.roi.rows; ++y)
    for (int x = 0; x < sc.roi.cols; ++x) {
      if (!seq.visible[size_t(t)].at<unsigned char>(y, x)) continue;
      const cv::Vec2f k = seq.inverse[size_t(t)].at<cv::Vec2f>(y, x);
      if (!inner.at<unsigned char>(int(std::lround(k[1])), int(std::lround(k[0])))) continue;
      const cv::Vec2f a = carried.at<cv::Vec2f>(y, x), b = sc.uv.at<cv::Vec2f>(y, x);
      if (!std::isfinite(a[0])) continue;
      worst = std::max(worst, double(cv::norm(a - b)));
      ++n;
    }
  CAPTURE(n, worst);
  CHECK(n > 1000);
  CHECK(worst < 0.05);  // bilinear interpolation of the key UV between pixel centres
  // Motion is real: some key points are far from where they started, some leave the ROI.
  const auto ev_static = rt::frameDrift(seq, t, seq.key_uv, seq.key_uv);
  CHECK(ev_static.mean > 3.0);
  CHECK(ev_static.occluded > 0);
  // The persistent key ROI: every one of its points stays in view in every frame.
  auto po = smallAnalytic();
  po.persistent_roi = true;
  const auto pseq = retex::test::makeAnalyticSequence(po);
  const int kept = cv::countNonZero(pseq.key_roi), all = cv::countNonZero(seq.key_roi);
  CAPTURE(kept, all);
  CHECK(kept > all / 5);
  CHECK(kept < all);
  for (int s2 = 0; s2 < pseq.frameCount(); ++s2) CHECK(cv::countNonZero(pseq.point_visible[size_t(s2)]) == kept);
}

TEST_CASE("drift and warping error of the true field are zero, of a 2 px shift are 2 px", "[retexture][video]") {
  const auto seq = retex::test::makeAnalyticSequence(smallAnalytic());
  const cv::Mat key = seq.key_uv;
  const cv::Mat tex = retex::test::stripeTexture();
  rt::EvaluationOptions eo;
  eo.grid_step = 4;
  const auto truth = rt::evaluateSequence(seq, [&](int t) { return rt::trueField(seq, t, key); }, key, tex, 1.0, eo);
  REQUIRE(truth.frames.size() == size_t(seq.frameCount()));
  const auto& last = truth.last();
  CAPTURE(last.drift.mean, last.drift.p95, last.drift.points, last.warping_error, last.coverage);
  CHECK(last.drift.points > 200);
  CHECK(last.drift.mean < 0.02);
  CHECK(last.drift.p95 < 0.05);
  CHECK(last.drift.unresolved == 0);
  CHECK(last.drift.occluded > 0);  // points that left the ROI box
  CHECK(last.warping_error < 0.01);
  CHECK(last.coverage > 0.99);
  CHECK(truth.frames[0].drift.mean < 1e-3);

  for (const cv::Point2d shift : {cv::Point2d(2, 0), cv::Point2d(0, -2), cv::Point2d(1.2, 1.6)}) {
    const auto ev = rt::evaluateSequence(seq, [&](int t) { return shiftedTrueField(seq, t, key, shift); }, key, tex, 1.0, eo);
    CAPTURE(shift, ev.last().drift.mean, ev.last().drift.p95, ev.last().drift.max, ev.last().warping_error);
    CHECK(ev.last().drift.mean == Approx(2.0).margin(0.03));
    CHECK(ev.last().drift.p95 < 2.06);
    CHECK(ev.frames[0].drift.median == Approx(2.0).margin(0.03));
    CHECK(ev.last().warping_error > 0.05);  // a 2 px shift of a 8 px stripe texture shows
  }
  // The key field kept still (no tracking at all): large drift and warping error.
  const auto still = rt::evaluateSequence(seq, [&](int) { return key; }, key, tex, 1.0, eo);
  CHECK(still.last().drift.mean > 3.0);
  CHECK(still.last().warping_error > 0.1);
}

TEST_CASE("drift of a flat key field on the deforming sheet, visibility excludes occluded points", "[retexture][video][data]") {
  RETEX_REQUIRE_DATA(data, "textures/gimp_brick.png");
  const auto seq = smallDeforming(data, true);
  const cv::Mat key = flatField(seq.key_roi);
  const int t = seq.frameCount() / 2;  // the occluder's centre mid-frame
  int occluded = 0, roi = 0;
  for (int y = 0; y < key.rows; ++y)
    for (int x = 0; x < key.cols; ++x)
      if (seq.key_roi.at<unsigned char>(y, x)) {
        ++roi;
        occluded += !seq.point_visible[size_t(t)].at<unsigned char>(y, x);
      }
  CAPTURE(occluded, roi);
  CHECK(occluded > roi / 20);
  // A field that is wrong (uv + 30 px) exactly where the occluder is: the drift does not see it.
  // (2 px inside the hidden region, so that the bilinear samples of visible points never touch it.)
  cv::Mat field = rt::trueField(seq, t, key), hidden;
  cv::erode(255 - seq.visible[size_t(t)], hidden, cv::Mat(), cv::Point(-1, -1), 2);
  int corrupted = 0;
  for (int y = 0; y < field.rows; ++y)
    for (int x = 0; x < field.cols; ++x) {
      cv::Vec2f& f = field.at<cv::Vec2f>(y, x);
      if (std::isfinite(f[0]) && hidden.at<unsigned char>(y, x)) {
        f += cv::Vec2f(30, 30);
        ++corrupted;
      }
    }
  CHECK(corrupted > 100);
  rt::EvaluationOptions eo;
  eo.grid_step = 3;
  const auto d = rt::frameDrift(seq, t, field, key, eo);
  CAPTURE(d.mean, d.max, d.points, d.occluded);
  CHECK(d.occluded > 0);
  CHECK(d.points > 300);
  CHECK(d.mean < 0.02);
  CHECK(d.p95 < 0.1);  // border points are > 5% of this small ROI
  CHECK(d.max < 1.0);  // the ROI border: bilinear samples with NaN neighbours skipped (the corruption is 42 px)
  // The same field judged without the occluder (every point counted) shows the corruption.
  rt::VideoGroundTruth no_occ = seq;
  for (auto& m : no_occ.point_visible) m = seq.key_roi.clone();
  for (int y = 0; y < key.rows; ++y)
    for (int x = 0; x < key.cols; ++x) {
      const cv::Vec2f q = seq.forward[size_t(t)].at<cv::Vec2f>(y, x);
      if (!(q[0] >= 0 && q[1] >= 0 && q[0] <= key.cols - 1 && q[1] <= key.rows - 1))
        no_occ.point_visible[size_t(t)].at<unsigned char>(y, x) = 0;
    }
  const auto d_all = rt::frameDrift(no_occ, t, field, key, eo);
  CHECK(d_all.max > 20);
  // The warping error of the true field is small on the deforming sheet too.
  const cv::Mat tex = retex::test::stripeTexture();
  const auto ev = rt::evaluateSequence(seq, [&](int s) { return rt::trueField(seq, s, key); }, key, tex, 1.0);
  CHECK(ev.last().warping_error < 0.01);
  CHECK(ev.last().drift.mean < 0.02);
}

TEST_CASE("flipped-triangle counter", "[retexture][video]") {
  cv::Mat roi(60, 80, CV_8UC1, cv::Scalar(0));
  cv::rectangle(roi, cv::Rect(10, 10, 60, 40), cv::Scalar(255), cv::FILLED);
  cv::Mat img(roi.size(), CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  rt::MeshOptions mo;
  mo.features = false;
  const auto mesh = rt::buildMesh(img, roi, "roi", mo);
  REQUIRE(mesh.triangles.size() > 10);
  CHECK(rt::countFlippedTriangles(mesh, mesh.vertices) == 0);
  // Mirrored: every triangle flips.
  std::vector<cv::Point2d> mirrored = mesh.vertices;
  for (auto& p : mirrored) p.x = 100 - p.x;
  CHECK(rt::countFlippedTriangles(mesh, mirrored) == int(mesh.triangles.size()));
  // One vertex of one triangle pushed across the opposite edge flips it.
  std::vector<cv::Point2d> moved = mesh.vertices;
  const cv::Vec3i t = mesh.triangles[mesh.triangles.size() / 2];
  const cv::Point2d a = moved[size_t(t[0])], b = moved[size_t(t[1])], c = moved[size_t(t[2])];
  moved[size_t(t[0])] = b + c - a;  // a reflected through the midpoint of bc
  const int flipped = rt::countFlippedTriangles(mesh, moved);
  CHECK(flipped >= 1);
  CHECK(flipped < int(mesh.triangles.size()));
  CHECK_THROWS_AS(rt::countFlippedTriangles(mesh, std::vector<cv::Point2d>(3)), retex::Error);
}

TEST_CASE("baselines track the key mesh: chained DIS, chained PyrLK, video::trackPoints", "[retexture][video]") {
  cv::Mat albedo = retex::test::randomImage({96, 96}, 3, 5);
  cv::GaussianBlur(albedo, albedo, cv::Size(0, 0), 1.0);  // a trackable random texture
  const auto seq = retex::test::makeAnalyticSequence(smallAnalytic(10), retex::test::photoAlbedo(albedo));
  cv::Mat img;
  seq.frames[0].convertTo(img, CV_32FC3, 1 / 255.0);
  rt::MeshOptions mo;
  mo.max_spacing = 12;
  mo.features = false;
  const auto mesh = rt::buildMesh(img, seq.key_roi, "key roi", mo);
  const auto uv = rt::vertexUv(seq.key_uv, mesh.vertices);
  const cv::Mat tex = retex::test::stripeTexture();
  const rt::VertexTracks dis = rt::trackVerticesChainedDis(seq.frames, mesh.vertices);
  const rt::VertexTracks lk = rt::trackVerticesChainedPyrLk(seq.frames, mesh.vertices);
  const rt::VertexTracks own = rt::trackVerticesRetex(retex::test::testContext(), seq.frames, mesh.vertices);
  // The true vertex positions: an upper bound for any tracker's error and a lower one for "still".
  rt::VertexTracks truth;
  for (int t = 0; t < seq.frameCount(); ++t) {
    std::vector<cv::Point2d> p(mesh.vertices.size());
    for (size_t i = 0; i < p.size(); ++i) REQUIRE(seq.forward_point(t, mesh.vertices[i], p[i]));
    truth.positions.push_back(p);
    truth.lost.push_back(0);
  }
  const cv::Mat key = rt::meshFieldProvider(mesh, uv, truth, seq.size())(0);
  for (const rt::VertexTracks* tr : std::initializer_list<const rt::VertexTracks*>{&dis, &lk, &own, &truth}) {
    REQUIRE(tr->positions.size() == seq.frames.size());
    const auto ev = rt::evaluateSequence(seq, rt::meshFieldProvider(mesh, uv, *tr, seq.size()), key, tex, 1.0);
    const int flips = rt::countFlippedTriangles(mesh, tr->positions.back());
    CAPTURE(ev.last().drift.mean, ev.last().drift.p95, ev.last().warping_error, ev.last().coverage, flips, tr->lost.back());
    CHECK(ev.frames[0].drift.mean < 1e-3);
    CHECK(ev.frames[0].warping_error < 2e-3);
    CHECK(std::isfinite(ev.last().drift.mean));
    CHECK(ev.last().drift.mean < 3.0);  // all follow the motion (the still field drifts > 3 px)
    CHECK(ev.last().coverage > 0.8);
    if (tr == &truth) {
      // Mesh at the true positions: only the piecewise-linear error of the fold's motion.
      CHECK(ev.last().drift.mean < 0.3);
      CHECK(flips == 0);
    }
  }
}

TEST_CASE("video evaluation rejects bad options and inputs", "[retexture][video]") {
  auto field = [](const rt::DeformingSequenceOptions& o) {
    try {
      o.check();
    } catch (const retex::InvalidArgument& e) {
      return e.subject();
    }
    return std::string();
  };
  rt::DeformingSequenceOptions o;
  CHECK(field(o).empty());
  o.frames = 1;
  CHECK(field(o) == "frames");
  o = {};
  o.size = {8, 8};
  CHECK(field(o) == "size");
  o = {};
  o.motion = 5;
  CHECK(field(o) == "motion");
  o = {};
  o.sheet_fraction = 1.5;
  CHECK(field(o) == "sheet_fraction");
  o = {};
  o.noise_sigma = -1;
  CHECK(field(o) == "noise_sigma");
  o = {};
  o.occluder_last = o.occluder_first;
  CHECK(field(o) == "occluder_last");
  o = {};
  o.occluder_radius = 0.9;
  CHECK(field(o) == "occluder_radius");
  o = {};
  o.roi_margin = 1000;
  CHECK(field(o) == "roi_margin");
  rt::EvaluationOptions eo;
  eo.grid_step = 0;
  CHECK_THROWS_AS(eo.check(), retex::InvalidArgument);
  eo = {};
  eo.newton_tolerance = 0;
  CHECK_THROWS_AS(eo.check(), retex::InvalidArgument);
  rt::PyrLkOptions lo;
  lo.window = 4;
  CHECK_THROWS_AS(lo.check(), retex::InvalidArgument);
  CHECK_THROWS_AS(rt::makeDeformingSequence(cv::Mat()), retex::InvalidInput);
  CHECK_THROWS_AS(rt::makeDeformingSequence(cv::Mat(8, 8, CV_16UC3)), retex::InvalidInput);
  const auto seq = retex::test::makeAnalyticSequence(smallAnalytic(3));
  const cv::Mat tex = retex::test::stripeTexture();
  CHECK_THROWS_AS(rt::evaluateSequence(seq, [](int) { return cv::Mat(4, 4, CV_32FC2); }, seq.key_uv, tex, 1.0),
                  retex::InvalidInput);
  CHECK_THROWS_AS(rt::evaluateSequence(seq, [&](int) { return seq.key_uv; }, cv::Mat(4, 4, CV_32FC2), tex, 1.0),
                  retex::InvalidInput);
  CHECK_THROWS_AS(rt::evaluateSequence(seq, [&](int) { return seq.key_uv; }, seq.key_uv, cv::Mat(), 1.0),
                  retex::InvalidInput);
  CHECK_THROWS_AS(rt::vertexUv(cv::Mat(10, 10, CV_32FC2, cv::Scalar(NAN, NAN)), {{5, 5}}), retex::InvalidInput);
}
