// Video visibility shifting (lib/pipelines/retexture/video_visibility.h and the driver,
// issue 22 item 6): the trimap, the frozen GrabCut models, the affine fits and the patch
// search; on an occluded ground-truth clip the driver deletes and re-inserts points, the drift
// stays below a pixel with no flipped triangle, and the output leaves the occluder unpainted.
#include <cmath>
#include <filesystem>

#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/rng.h"
#include "pipelines/retexture/mesh.h"
#include "pipelines/retexture/video.h"
#include "pipelines/retexture/video_eval.h"
#include "pipelines/retexture/video_visibility.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace rt = retex::retexture;

namespace {

// A w x h grid of `step`-pixel squares from `origin`, each split into two triangles (positive area).
void gridMesh(int w, int h, float step, cv::Point2f origin, std::vector<cv::Vec3i>& tris, std::vector<cv::Point2f>& p) {
  for (int y = 0; y <= h; ++y)
    for (int x = 0; x <= w; ++x) p.push_back(origin + cv::Point2f(x * step, y * step));
  auto id = [&](int x, int y) { return y * (w + 1) + x; };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      tris.emplace_back(id(x, y), id(x + 1, y), id(x + 1, y + 1));  // positive signed area (y down)
      tris.emplace_back(id(x, y), id(x + 1, y + 1), id(x, y + 1));
    }
}

// Grey noise texture (the surface) on a coloured blurred background.
cv::Mat greyTexture(cv::Size size, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat g(size, CV_8UC1);
  rng.fill(g, cv::RNG::UNIFORM, 60, 200);
  cv::GaussianBlur(g, g, cv::Size(0, 0), 0.8);
  cv::Mat bgr;
  cv::cvtColor(g, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

}  // namespace

TEST_CASE("visibility trimap: band triangles unknown, mirrored triangles unknown outside, the rest known",
          "[retexture][video][visibility]") {
  std::vector<cv::Vec3i> tris;
  std::vector<cv::Point2f> p;
  gridMesh(8, 6, 8.0f, {20, 20}, tris, p);  // covers x, y in [20, 84] x [20, 68]
  const cv::Size size(110, 90);
  cv::Rect band;
  const cv::Mat one = rt::visibilityTrimap(tris, p, size, 1, true, &band);
  CAPTURE(band.x, band.y, band.width, band.height);
  CHECK(one.at<unsigned char>(44, 52) == cv::GC_FGD);     // the middle: known foreground
  CHECK(one.at<unsigned char>(22, 52) == cv::GC_PR_FGD);  // next to the top edge: band
  CHECK(one.at<unsigned char>(16, 52) == cv::GC_PR_BGD);  // just outside the top edge: mirrored
  CHECK(one.at<unsigned char>(5, 5) == cv::GC_BGD);       // far outside: known background
  CHECK(one.at<unsigned char>(44, 95) == cv::GC_BGD);
  // The mirrored band reaches one triangle (8 px) outside, no farther.
  CHECK(band.x >= 11);
  CHECK(band.x <= 13);
  CHECK(band.y + band.height - 1 >= 75);
  CHECK(band.y + band.height - 1 <= 77);
  // More rings: a deeper band, the same outside; without mirroring the outside is known.
  const cv::Mat two = rt::visibilityTrimap(tris, p, size, 2, true);
  CHECK(cv::countNonZero(two == cv::GC_PR_FGD) > cv::countNonZero(one == cv::GC_PR_FGD));
  CHECK(cv::countNonZero(two == cv::GC_PR_BGD) == cv::countNonZero(one == cv::GC_PR_BGD));
  const cv::Mat flat = rt::visibilityTrimap(tris, p, size, 1, false);
  CHECK(cv::countNonZero(flat == cv::GC_PR_BGD) == 0);
  // Extra hidden triangles are unknown where the mesh is not.
  const std::vector<std::array<cv::Point2f, 3>> hidden{{cv::Point2f(90, 30), cv::Point2f(105, 30), cv::Point2f(90, 45)}};
  const cv::Mat with_hidden = rt::visibilityTrimap(tris, p, size, 1, true, nullptr, &hidden);
  CHECK(with_hidden.at<unsigned char>(33, 93) == cv::GC_PR_BGD);
  CHECK(one.at<unsigned char>(33, 93) == cv::GC_BGD);
}

TEST_CASE("visibility model: colour models learned once label an occluder as background on a later frame",
          "[retexture][video][visibility]") {
  const cv::Size size(120, 100);
  // Key frame: a grey textured rectangle (the surface) on a coloured background.
  cv::Mat key(size, CV_8UC3);
  cv::RNG rng(3);
  cv::Mat coarse(5, 6, CV_8UC3);
  rng.fill(coarse, cv::RNG::UNIFORM, cv::Scalar(120, 60, 0), cv::Scalar(250, 130, 50));  // bluish, unlike grey
  cv::resize(coarse, key, size, 0, 0, cv::INTER_CUBIC);
  const cv::Rect surface(30, 26, 61, 49);  // the mesh's outline: its boundary is the surface's
  greyTexture(surface.size(), 4).copyTo(key(surface));
  std::vector<cv::Vec3i> tris;
  std::vector<cv::Point2f> p;
  gridMesh(10, 8, 6.0f, {30, 26}, tris, p);  // [30, 90] x [26, 74], inside the surface
  const cv::Mat trimap = rt::visibilityTrimap(tris, p, size, 2, true);
  rt::VisibilityModel model;
  CHECK(!model.learned());
  model.learn(key, trimap, 3, 1, 20);
  REQUIRE(model.learned());
  // A later frame: an orange disc over the mesh's left edge (inside the unknown band).
  cv::Mat later = key.clone();
  const cv::Point centre(36, 50);
  cv::circle(later, centre, 9, cv::Scalar(60, 140, 230), cv::FILLED);
  const cv::Mat fg = model.label(later, trimap, 8);
  cv::Mat disc(size, CV_8UC1, cv::Scalar(0));
  cv::circle(disc, centre, 8, cv::Scalar(255), cv::FILLED);
  const cv::Mat band_px = trimap == cv::GC_PR_FGD;
  const double disc_bg = double(cv::countNonZero(disc & band_px & (fg == 0))) / cv::countNonZero(disc & band_px);
  cv::Mat rest = band_px.clone();
  cv::circle(rest, centre, 13, cv::Scalar(0), cv::FILLED);
  const double rest_fg = double(cv::countNonZero(rest & fg)) / cv::countNonZero(rest);
  const int c0 = cv::countNonZero(trimap == 0), c1 = cv::countNonZero(trimap == 1), c2 = cv::countNonZero(trimap == 2),
            c3 = cv::countNonZero(trimap == 3), cf = cv::countNonZero(fg);
  CAPTURE(disc_bg, rest_fg, c0, c1, c2, c3, cf);
  CHECK(disc_bg > 0.9);
  CHECK(rest_fg > 0.9);
  CHECK(cv::countNonZero((trimap == cv::GC_FGD) & (fg == 0)) == 0);  // known foreground stays
  // Occupancy of a triangle on the disc and one away from it.
  CHECK(rt::triangleOccupancy(fg, {32, 46}, {40, 46}, {36, 54}) < 0.1);
  int n = 0;
  CHECK(rt::triangleOccupancy(fg, {70, 30}, {80, 30}, {75, 40}, &n) > 0.9);
  CHECK(n > 20);
  CHECK(rt::triangleOccupancy(fg, {70, 40}, {70, 40}, {70, 40}, &n) == 0);
  CHECK(n == 0);
  // Errors: no background in the trimap, a frame of the wrong type.
  rt::VisibilityModel other;
  CHECK_THROWS_AS(other.learn(key, cv::Mat(size, CV_8UC1, cv::Scalar(cv::GC_FGD)), 1, 1, 10), retex::InvalidInput);
  CHECK_THROWS_AS(other.learn(cv::Mat(size, CV_32FC3), trimap, 1, 1, 10), retex::InvalidInput);
  CHECK_THROWS_AS(model.label(later, cv::Mat(50, 50, CV_8UC1, cv::Scalar(0)), 8), retex::InvalidInput);
}

TEST_CASE("visibility helpers: affine fit, nearest points, warped patch search", "[retexture][video][visibility]") {
  const cv::Matx23d truth(1.05, 0.2, 7.5, -0.15, 0.95, -3.25);
  std::vector<cv::Point2f> src, dst;
  for (int i = 0; i < 6; ++i) {
    const cv::Point2f s(float(10 + 7 * i % 23), float(5 + 11 * i % 17));
    src.push_back(s);
    dst.emplace_back(float(truth(0, 0) * s.x + truth(0, 1) * s.y + truth(0, 2)),
                     float(truth(1, 0) * s.x + truth(1, 1) * s.y + truth(1, 2)));
  }
  cv::Matx23d a;
  REQUIRE(rt::fitAffine(src, dst, {0, 1, 2, 3, 4, 5}, a));
  for (int k = 0; k < 6; ++k) CHECK(std::abs(a.val[k] - truth.val[k]) < 1e-4);
  CHECK_FALSE(rt::fitAffine(src, dst, {0, 1}, a));
  const std::vector<cv::Point2f> line{{0, 0}, {1, 1}, {2, 2}, {3, 3}};
  CHECK_FALSE(rt::fitAffine(line, line, {0, 1, 2, 3}, a));
  CHECK(rt::nearestPoints(src, {0, 1, 2, 3, 4, 5}, src[3], 2).front() == 3);
  CHECK(rt::nearestPoints(src, {1, 2}, src[3], 5).size() == 2);

  // A textured key image; the frame is it under a known affine map (rotation + scale) and the
  // search starts 3 px away from the truth.
  cv::Mat key = greyTexture({160, 160}, 9), key_grey;
  cv::cvtColor(key, key_grey, cv::COLOR_BGR2GRAY);
  cv::GaussianBlur(key_grey, key_grey, cv::Size(0, 0), 1.0);
  const double ang = 12 * CV_PI / 180, sc = 1.08;
  const cv::Matx23d m(sc * std::cos(ang), -sc * std::sin(ang), 10.3, sc * std::sin(ang), sc * std::cos(ang), -6.6);
  cv::Mat frame;
  cv::warpAffine(key_grey, frame, cv::Mat(m), key_grey.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  const cv::Point2f kp(75.4f, 82.7f);
  const cv::Point2f at(float(m(0, 0) * kp.x + m(0, 1) * kp.y + m(0, 2)), float(m(1, 0) * kp.x + m(1, 1) * kp.y + m(1, 2)));
  cv::Point2f found;
  const double score = rt::matchWarpedPatch(key_grey, kp, m, frame, at + cv::Point2f(2.0f, -2.2f), 7, 6, found);
  CAPTURE(score, found.x, found.y, at.x, at.y);
  CHECK(score > 0.9);
  CHECK(cv::norm(found - at) < 0.35);
  // Out of reach: the search window leaves the frame.
  CHECK(rt::matchWarpedPatch(key_grey, kp, m, frame, {3, 3}, 7, 6, found) == -1);
}

TEST_CASE("visibility options: every field is checked by name", "[retexture][video][visibility]") {
  auto field = [](const rt::VisibilityOptions& o) -> std::string {
    try {
      o.check();
    } catch (const retex::InvalidArgument& e) {
      return e.subject();
    }
    return "";
  };
  rt::VisibilityOptions o;
  CHECK(field(o).empty());
  auto bad = [&](auto&& edit, const std::string& name) {
    rt::VisibilityOptions b;
    edit(b);
    CHECK(field(b) == name);
  };
  bad([](auto& b) { b.band_rings = 0; }, "visibility.band_rings");
  bad([](auto& b) { b.occupancy_change = 1.0; }, "visibility.occupancy_change");
  bad([](auto& b) { b.mask_change = -0.1; }, "visibility.mask_change");
  bad([](auto& b) { b.min_pixels = 0; }, "visibility.min_pixels");
  bad([](auto& b) { b.grabcut_iterations = 0; }, "visibility.grabcut_iterations");
  bad([](auto& b) { b.crop_margin = 0; }, "visibility.crop_margin");
  bad([](auto& b) { b.learn_margin = 0; }, "visibility.learn_margin");
  bad([](auto& b) { b.match_half = 1; }, "visibility.match_half");
  bad([](auto& b) { b.match_radius = -1; }, "visibility.match_radius");
  bad([](auto& b) { b.min_ncc = 2; }, "visibility.min_ncc");
  bad([](auto& b) { b.max_area_ratio = 1; }, "visibility.max_area_ratio");
  bad([](auto& b) { b.hidden_rings = 17; }, "visibility.hidden_rings");
  bad([](auto& b) { b.ring_points = 2; }, "visibility.ring_points");
  bad([](auto& b) { b.min_area_ratio = 1; }, "visibility.min_area_ratio");
  rt::VideoRetextureOptions v;
  CHECK_FALSE(v.visibility.enabled);  // off by default (docs/retexture.md)
  v.visibility.enabled = true;
  v.reparameterize_keys = true;
  try {
    v.check();
    FAIL("reparameterize_keys with visibility shifting accepted");
  } catch (const retex::InvalidArgument& e) {
    CHECK(e.subject() == "visibility.enabled");
  }
  v.visibility.enabled = false;
  CHECK_NOTHROW(v.check());
}

TEST_CASE("video driver, visibility shifting: an occluder's points deleted and re-inserted, sub-pixel drift, "
          "no flip, the occluder left unpainted",
          "[retexture][video][visibility][data]") {
  RETEX_REQUIRE_DATA(data, "textures/skimage_gravel.png");
  const cv::Mat photo = cv::imread((data / "textures" / "skimage_gravel.png").string(), cv::IMREAD_COLOR);
  REQUIRE(!photo.empty());
  rt::DeformingSequenceOptions so;
  so.size = {192, 144};
  so.frames = 36;
  so.occluder = true;
  so.occluder_first = 0;
  so.occluder_last = 26;
  so.occluder_radius = 0.15;
  const rt::VideoGroundTruth seq = rt::makeDeformingSequence(photo, so);
  const int F = seq.frameCount();
  auto& ctx = retex::test::testContext();
  auto run = [&](bool visibility) {
    rt::VideoRetextureOptions o;
    o.visibility.enabled = visibility;
    return rt::trackVideoMesh(ctx, [&](int i) { return seq.frames[size_t(i)]; }, F, {{0, seq.key_roi, "test key"}},
                              false, o);
  };
  rt::VideoMeshTrack on = run(true);
  rt::VideoMeshTrack off = run(false);
  rt::VideoRetextureOptions on_options, off_options;
  on_options.visibility.enabled = true;
  off_options.visibility.enabled = false;
  rt::optimizeVideoTrack(ctx, on, {}, on_options);
  rt::optimizeVideoTrack(ctx, off, {}, off_options);
  const cv::Size size = seq.size();
  const cv::Mat key_on = rt::videoFrameField(on, 0, size), key_off = rt::videoFrameField(off, 0, size);
  const rt::DriftStats d_on = rt::frameDrift(seq, F - 1, rt::videoFrameField(on, F - 1, size), key_on);
  const rt::DriftStats d_off = rt::frameDrift(seq, F - 1, rt::videoFrameField(off, F - 1, size), key_off);
  CAPTURE(on.report.deleted, on.report.inserted, on.report.insertions_refused, on.report.insertions_unmatched,
          on.report.hidden_frames, on.trajectories.points, d_on.mean, d_on.p95, d_on.points, d_off.mean, d_off.p95);
  CHECK(on.report.deleted > 20);
  CHECK(on.report.inserted > 20);
  CHECK(on.trajectories.points == int(on.mesh.vertices.size()) + on.report.inserted);
  CHECK(d_on.points > 100);
  CHECK(d_on.mean < 1.0);
  CHECK(d_on.mean < 0.5 * d_off.mean);
  CHECK(on.report.max_flipped == 0);
  // Spans: a deleted point ends before the clip does; a re-inserted one stands for a mesh vertex.
  int ended = 0;
  for (int i = 0; i < on.trajectories.points; ++i) {
    ended += on.trajectories.last[size_t(i)] < F - 1;
    if (i >= int(on.mesh.vertices.size())) CHECK(on.origin[size_t(i)] < int(on.mesh.vertices.size()));
  }
  CHECK(ended == on.report.deleted);
  // The occluder over the ROI mid-clip: left unpainted (the field is NaN there), while without
  // visibility shifting the mesh is dragged over it.
  const int mid = 13;
  cv::Mat occluder(size, CV_8UC1, cv::Scalar(0));
  const cv::Mat& inv = seq.inverse[size_t(mid)];
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const cv::Vec2f k = inv.at<cv::Vec2f>(y, x);
      if (!std::isfinite(k[0]) || seq.visible[size_t(mid)].at<unsigned char>(y, x)) continue;
      const int kx = int(std::lround(k[0])), ky = int(std::lround(k[1]));
      if (kx >= 0 && ky >= 0 && kx < size.width && ky < size.height && seq.key_roi.at<unsigned char>(ky, kx))
        occluder.at<unsigned char>(y, x) = 255;  // a ROI point under the disc
    }
  const int under = cv::countNonZero(occluder);
  REQUIRE(under > 200);
  auto paintedShare = [&](const rt::VideoMeshTrack& track) {
    const cv::Mat f = rt::videoFrameField(track, mid, size);
    int painted = 0;
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x)
        if (occluder.at<unsigned char>(y, x) && std::isfinite(f.at<cv::Vec2f>(y, x)[0])) ++painted;
    return double(painted) / under;
  };
  const double painted_on = paintedShare(on), painted_off = paintedShare(off);
  CAPTURE(under, painted_on, painted_off);
  CHECK(painted_on < 0.05);
  CHECK(painted_off > 0.5);
  // The output frame keeps the occluder's pixels there.
  rt::RetextureOptions io;
  cv::Mat texture(64, 64, CV_32FC3, cv::Scalar(0.9f, 0.1f, 0.1f));
  const cv::Mat frame = rt::frameToRgb(seq.frames[size_t(mid)]);
  const cv::Mat out = rt::applyTexture(ctx, frame, rt::videoFrameField(on, mid, size), texture, io);
  cv::Mat diff;
  cv::absdiff(out, frame, diff);
  cv::Mat grey_diff;
  cv::cvtColor(diff, grey_diff, cv::COLOR_RGB2GRAY);
  const int kept = cv::countNonZero((grey_diff < 1.0 / 255) & occluder);
  CAPTURE(kept);
  CHECK(kept > 0.95 * under);

  // Saved and loaded: the spans, the re-inserted points' vertices and the unpainted pixels survive.
  const auto dir = retex::test::freshTempDir("video_visibility");
  rt::saveVideoTrack(dir, on, "k");
  rt::VideoMeshTrack loaded;
  REQUIRE(rt::loadVideoTrack(dir, "k", loaded));
  CHECK(loaded.origin == on.origin);
  CHECK(loaded.tracked.first == on.tracked.first);
  CHECK(loaded.tracked.last == on.tracked.last);
  CHECK(loaded.mesh.vertices.size() == on.mesh.vertices.size());
  REQUIRE(loaded.hidden.size() == on.hidden.size());
  for (size_t t = 0; t < on.hidden.size(); ++t) {
    CHECK(loaded.hidden[t].empty() == on.hidden[t].empty());
    if (!on.hidden[t].empty()) CHECK(cv::countNonZero(loaded.hidden[t] != on.hidden[t]) == 0);
  }
  CHECK(loaded.triangles(mid) == on.triangles(mid));
}
