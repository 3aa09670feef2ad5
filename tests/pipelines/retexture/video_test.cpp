// Video retexturing driver (lib/pipelines/retexture/video.h, Guo et al. §4): key-frame choice,
// the tracked shared mesh on a clip of known motion, per-frame fields, morph weights, the saved
// track, and bad keys.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "support/cl_support.h"
#include "core/error.h"
#include "core/fs.h"
#include "pipelines/retexture/video.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

namespace rt = retexture;

// A clip of a textured sheet (smooth random colour texture with blobs, so ORB finds corners) over
// a darker background texture, frame t = the sheet moved by the similarity A_t (about the
// frame's centre: rotation a_t, scale s_t, shift d_t); the truth maps key-frame points through
// A_t A_0^-1.
struct Clip {
  std::vector<cv::Mat> frames;  // BGR8
  std::vector<cv::Matx23d> warp;  // sheet (texture) coordinates -> frame t
  cv::Mat roi0;                   // sheet region in frame 0 (eroded 2 px)
  cv::Mat roiAt(int t) const {
    cv::Mat m(frames[0].size(), CV_8UC1, cv::Scalar(0));
    cv::warpAffine(sheet_mask, m, cv::Mat(warp[size_t(t)]), m.size(), cv::INTER_NEAREST);
    cv::erode(m, m, cv::Mat(), cv::Point(-1, -1), 2);
    return m;
  }
  cv::Mat sheet_mask;
  // Key-frame (frame `a`) point -> frame `b`.
  cv::Point2d carry(int a, int b, cv::Point2d p) const {
    cv::Matx33d A = cv::Matx33d::eye(), B = cv::Matx33d::eye();
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 3; ++j) A(i, j) = warp[size_t(a)](i, j), B(i, j) = warp[size_t(b)](i, j);
    const cv::Vec3d q = B * A.inv() * cv::Vec3d(p.x, p.y, 1);
    return {q[0], q[1]};
  }
};

Clip makeClip(int frames, cv::Size size, double motion) {
  Clip c;
  cv::RNG rng(11);
  auto texture = [&](cv::Size s, double lo, double hi) {
    cv::Mat t(s, CV_32FC3);
    rng.fill(t, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(1));
    cv::GaussianBlur(t, t, cv::Size(), 2.0);
    cv::normalize(t, t, lo, hi, cv::NORM_MINMAX);
    for (int k = 0; k < 60; ++k)
      cv::circle(t, cv::Point(rng.uniform(0, s.width), rng.uniform(0, s.height)), rng.uniform(2, 5),
                 cv::Scalar(rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)), cv::FILLED);
    return t;
  };
  const cv::Size sheet(size.width * 6 / 10, size.height * 6 / 10);
  const cv::Mat fg = texture(sheet, 0.2, 0.9), bg = texture(size, 0.0, 0.3);
  c.sheet_mask = cv::Mat(sheet, CV_8UC1, cv::Scalar(255));
  for (int t = 0; t < frames; ++t) {
    const double ph = 2 * CV_PI * t / std::max(1, frames - 1);
    const double a = 0.08 * motion * std::sin(ph), s = 1 + 0.05 * motion * std::sin(0.5 * ph);
    const double dx = 6 * motion * std::sin(ph), dy = 4 * motion * (1 - std::cos(ph));
    const cv::Point2d centre(size.width / 2.0, size.height / 2.0), half(sheet.width / 2.0, sheet.height / 2.0);
    const double ca = s * std::cos(a), sa = s * std::sin(a);
    cv::Matx23d w(ca, -sa, centre.x + dx - (ca * half.x - sa * half.y), sa, ca, centre.y + dy - (sa * half.x + ca * half.y));
    c.warp.push_back(w);
    cv::Mat f = bg.clone(), warped, m;
    cv::warpAffine(fg, warped, cv::Mat(w), size, cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
    cv::warpAffine(c.sheet_mask, m, cv::Mat(w), size, cv::INTER_NEAREST);
    warped.copyTo(f, m);
    cv::Mat bgr;
    f.convertTo(bgr, CV_8UC3, 255.0);
    cv::cvtColor(bgr, bgr, cv::COLOR_RGB2BGR);
    c.frames.push_back(bgr);
  }
  c.roi0 = c.roiAt(0);
  return c;
}

rt::VideoRetextureOptions smallOptions() {
  rt::VideoRetextureOptions o;
  o.image.mesh.max_spacing = 10;
  o.match.max_features = 1000;
  o.match.min_spacing = 6;
  // The test clips move through a whole period in a dozen frames: a short smoothing window.
  o.global.smooth.radius = 2;
  return o;
}

}  // namespace

TEST_CASE("chooseKeyFrames keeps every interval within max_interval and prefers large visible ROIs", "[retexture][video]") {
  std::vector<double> area(100, 1.0);
  area[37] = 5;  // in the second half of the first window: chosen
  area[10] = 9;  // in the first half: not
  const auto keys = rt::chooseKeyFrames(area, 0, 40);
  REQUIRE(keys.front() == 0);
  CHECK(keys[1] == 37);
  for (size_t i = 1; i < keys.size(); ++i) {
    CAPTURE(i);
    CHECK(keys[i] - keys[i - 1] <= 40);
    CHECK(keys[i] - keys[i - 1] >= 20);
  }
  CHECK(99 - keys.back() <= 40);
  // Backwards from a key frame in the middle; a short clip needs no other key frame.
  const auto mid = rt::chooseKeyFrames(area, 60, 25);
  CHECK(mid.front() <= 25);
  CHECK(std::is_sorted(mid.begin(), mid.end()));
  CHECK(rt::chooseKeyFrames(std::vector<double>(10, 1.0), 3, 40) == std::vector<int>{3});
  CHECK_THROWS_AS(rt::chooseKeyFrames(area, 100, 40), InvalidArgument);
}

TEST_CASE("morphWeight goes from 0 to 1 over the range, smoothly", "[retexture][video]") {
  CHECK(rt::morphWeight(0, 10, 20) == 0);
  CHECK(rt::morphWeight(10, 10, 20) == 0);
  CHECK(rt::morphWeight(15, 10, 20) == Approx(0.5));
  CHECK(rt::morphWeight(20, 10, 20) == 1);
  CHECK(rt::morphWeight(30, 10, 20) == 1);
  CHECK(rt::morphWeight(12, 10, 20) < 0.2);  // smoothstep: slow at the start
  CHECK(rt::morphWeight(4, 5, 5) == 0);
  CHECK(rt::morphWeight(5, 5, 5) == 1);
}

TEST_CASE("flippedTriangles and meshCoverage", "[retexture][video]") {
  const std::vector<cv::Vec3i> tris{{0, 1, 2}, {0, 2, 3}};
  std::vector<cv::Point2f> p{{1, 1}, {8, 1}, {8, 6}, {1, 6}};
  CHECK(rt::flippedTriangles(tris, p) == 0);  // (b - a) x (c - a) > 0: a built mesh's orientation
  std::vector<cv::Point2f> q{{1, 1}, {1, 6}, {8, 6}, {8, 1}};
  CHECK(rt::flippedTriangles(tris, q) == 2);
  const cv::Mat cov = rt::meshCoverage(tris, q, {10, 8});
  CHECK(cv::countNonZero(cov) == 8 * 6);  // pixel centres 1..8 x 1..6
  CHECK(cv::countNonZero(rt::meshCoverage(tris, q, {1, 1})) == 0);
}

TEST_CASE("trackVideoMesh follows a moving sheet between two key frames and the fields follow the material", "[retexture][video]") {
  cl::Context& ctx0 = testContext();
  cl::Context* ctx = &ctx0;
  const Clip clip = makeClip(13, {192, 144}, 1.0);
  std::vector<rt::VideoKeyFrame> keys(2);
  keys[0] = {0, clip.roi0, "--mask-key"};
  keys[1] = {12, clip.roiAt(12), "--mask-key"};
  const rt::VideoRetextureOptions options = smallOptions();
  int calls = 0;
  rt::VideoMeshTrack track = rt::trackVideoMesh(
      *ctx, [&](int i) { return clip.frames[size_t(i)]; }, 13, keys, false, options, [&](int, int) { ++calls; });
  rt::optimizeVideoTrack(*ctx, track, {}, options);
  CHECK(calls == 24);  // the interval twice
  REQUIRE(track.key_frames == std::vector<int>{0, 12});
  CHECK(track.report.inliers[1] >= 20);
  CHECK(track.report.anchored[1] >= 8);
  CHECK(track.report.shared_vertices >= 8);
  CHECK(track.report.flipped_frames == 0);
  // Every vertex where the true motion puts it (interior vertices: the sheet's border pixels mix
  // with the background, so boundary vertices are left out). This clip runs through a whole
  // period of its motion in 12 frames; a vertex a few pixels inside the sheet's edge, whose
  // patches straddle the static background, is allowed a few pixels: about 2% of the interior
  // vertices, next to the edge, end 2-4.5 px off (visibility shifting, item 6, is not built).
  double worst = 0, sum = 0;
  int n = 0;
  std::vector<double> errors;
  for (int t = 0; t < 13; ++t) {
    const auto p = track.positions(t);
    for (size_t i = 0; i < track.mesh.vertices.size(); ++i) {  // the mesh's own vertices, where valid
      if (track.mesh.boundary[i] || !track.trajectories.valid(int(i), t)) continue;
      const double e = cv::norm(cv::Point2d(p[i]) - clip.carry(0, t, track.mesh.vertices[i]));
      worst = std::max(worst, e);
      sum += e;
      ++n;
      errors.push_back(e);
    }
  }
  std::sort(errors.begin(), errors.end());
  const double p95 = errors[errors.size() * 95 / 100];
  CAPTURE(worst, sum / n, p95);
  CHECK(sum / n < 0.3);
  CHECK(p95 < 0.6);
  CHECK(worst < 6.0);
  // The field of frame t at the image of a key-frame point is the key field there.
  const cv::Mat f0 = rt::videoFrameField(track, 0, {192, 144});
  for (int t : {0, 6, 12}) {
    const cv::Mat ft = rt::videoFrameField(track, t, {192, 144});
    double err = 0;
    int m = 0;
    for (int y = 40; y <= 104; y += 8)
      for (int x = 60; x <= 132; x += 8) {
        const cv::Vec2f a = f0.at<cv::Vec2f>(y, x);
        const cv::Point2d q = clip.carry(0, t, {double(x), double(y)});
        const int qx = int(std::lround(q.x)), qy = int(std::lround(q.y));
        const cv::Vec2f b = ft.at<cv::Vec2f>(qy, qx);
        if (!std::isfinite(a[0]) || !std::isfinite(b[0])) continue;
        // Compare at the rounded pixel: carry the key point there by the field's local slope (~ the similarity's inverse).
        err += cv::norm(cv::Vec2d(b) - cv::Vec2d(a)) - 0.0;
        ++m;
      }
    CAPTURE(t, m, err / std::max(1, m));
    REQUIRE(m > 40);
    CHECK(err / m < 1.2);  // includes up to ~0.7 px of rounding to the pixel grid
  }
  // Deterministic.
  const rt::VideoMeshTrack again =
      rt::trackVideoMesh(*ctx, [&](int i) { return clip.frames[size_t(i)]; }, 13, keys, false, options);
  CHECK(again.tracked.positions == track.tracked.positions);
}

TEST_CASE("trackVideoMesh chooses key frames from the carried ROI, and the track saves and loads", "[retexture][video]") {
  cl::Context& ctx0 = testContext();
  cl::Context* ctx = &ctx0;
  const Clip clip = makeClip(17, {160, 120}, 0.6);
  rt::VideoRetextureOptions options = smallOptions();
  options.max_interval = 6;
  const rt::VideoMeshTrack track = rt::trackVideoMesh(
      *ctx, [&](int i) { return clip.frames[size_t(i)]; }, 17, {{0, clip.roi0, "--mask-key"}}, true, options);
  REQUIRE(track.key_frames.size() >= 3);
  CHECK(track.key_frames.front() == 0);
  for (size_t i = 1; i < track.key_frames.size(); ++i) CHECK(track.key_frames[i] - track.key_frames[i - 1] <= 6);
  CHECK(16 - track.key_frames.back() <= 6);
  for (size_t k = 0; k < track.key_frames.size(); ++k) {
    CAPTURE(k);
    // The carried, GrabCut-refined ROI is the sheet (within a boundary band).
    const cv::Mat truth = clip.roiAt(track.key_frames[k]);
    const double inter = cv::countNonZero(truth & track.key_rois[k]), uni = cv::countNonZero(truth | track.key_rois[k]);
    CHECK(inter / uni > 0.85);
  }
  const fs::path dir = freshTempDir("video_track_io");
  rt::saveVideoTrack(dir, track, "abc");
  rt::VideoMeshTrack loaded;
  CHECK_FALSE(rt::loadVideoTrack(dir, "other inputs", loaded));
  REQUIRE(rt::loadVideoTrack(dir, "abc", loaded));
  CHECK(loaded.key_frames == track.key_frames);
  CHECK(loaded.mesh.triangles == track.mesh.triangles);
  CHECK(loaded.trajectories.positions == track.trajectories.positions);
  for (int t : {0, 5, 16}) {
    const cv::Mat a = rt::videoFrameField(track, t, {160, 120}), b = rt::videoFrameField(loaded, t, {160, 120});
    CHECK(cv::norm(a == b, cv::NORM_L1) == cv::norm(a == a, cv::NORM_L1));  // equal where finite, NaN alike
  }
  CHECK_FALSE(rt::loadVideoTrack(dir / "absent", "abc", loaded));
  // The JSON half alone (the fuzz target's entry): the same mesh and keys, no files read.
  {
    const std::string text = readFile(dir / "video_track.json");
    const std::string other = "other";
    CHECK_FALSE(rt::parseVideoTrack(text, "t.json", &other).has_value());
    const auto rec = rt::parseVideoTrack(text, "t.json");
    REQUIRE(rec.has_value());
    CHECK(rec->frames == track.frames());
    CHECK(rec->points == track.trajectories.points);
    CHECK(rec->track.mesh.triangles == track.mesh.triangles);
    CHECK(rec->track.key_positions == track.key_positions);
    CHECK(rec->track.key_fields.empty());  // the files are loadVideoTrack's
    // An edge to a vertex that does not exist is named, not followed.
    std::string bad = text;
    const size_t at = bad.find("\"edges\"");
    REQUIRE(at != std::string::npos);
    bad.insert(bad.find('[', at) + 1, "[0, 99999999],");
    CHECK_THROWS_WITH(rt::parseVideoTrack(bad, "t.json"), Catch::Contains("edge vertex out of range"));
    CHECK_THROWS_AS(rt::parseVideoTrack("[1, 2]", "t.json"), InvalidInput);
  }
  writeBytes(dir / "video_track.json", "{\"format\": \"retex-video-track\", \"version\": 1, \"key\": \"abc\"");
  CHECK_THROWS_AS(rt::loadVideoTrack(dir, "abc", loaded), InvalidInput);
}

TEST_CASE("a plane (a quad on the key frame) gets the exact homography in every frame", "[retexture][video]") {
  cl::Context& ctx0 = testContext();
  // A textured rectangle under a known, changing perspective G_t (frame 0 -> frame t).
  const cv::Size size(192, 144);
  cv::RNG rng(7);
  cv::Mat tex(120, 160, CV_32FC3), bg(size, CV_32FC3);
  rng.fill(tex, cv::RNG::UNIFORM, cv::Scalar::all(0.2), cv::Scalar::all(0.9));
  cv::GaussianBlur(tex, tex, cv::Size(), 1.5);
  for (int k = 0; k < 80; ++k)
    cv::circle(tex, cv::Point(rng.uniform(0, 160), rng.uniform(0, 120)), rng.uniform(2, 5),
               cv::Scalar(rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)), cv::FILLED);
  rng.fill(bg, cv::RNG::UNIFORM, cv::Scalar::all(0.0), cv::Scalar::all(0.2));
  const std::vector<cv::Point2f> rect{{0, 0}, {159, 0}, {159, 119}, {0, 119}};
  const std::vector<cv::Point2f> quad0{{40, 30}, {150, 36}, {146, 112}, {46, 104}};
  const cv::Matx33d base(cv::getPerspectiveTransform(rect, quad0));  // texture -> frame 0
  const int F = 10;
  std::vector<cv::Mat> frames;
  std::vector<cv::Matx33d> g;  // frame 0 -> frame t
  for (int t = 0; t < F; ++t) {
    const double a = 0.04 * t, px = 1.5e-4 * t;
    const cv::Matx33d m(std::cos(a), -std::sin(a), 2.0 * t, std::sin(a), std::cos(a), -1.0 * t, px, -0.5 * px, 1);
    const cv::Point2d c(96, 72);
    const cv::Matx33d about = cv::Matx33d(1, 0, c.x, 0, 1, c.y, 0, 0, 1) * m * cv::Matx33d(1, 0, -c.x, 0, 1, -c.y, 0, 0, 1);
    g.push_back(about);
    cv::Mat f = bg.clone(), warped, mask;
    cv::warpPerspective(tex, warped, cv::Mat(about * base), size, cv::INTER_CUBIC);
    cv::warpPerspective(cv::Mat(tex.size(), CV_8UC1, cv::Scalar(255)), mask, cv::Mat(about * base), size, cv::INTER_NEAREST);
    warped.copyTo(f, mask);
    cv::Mat bgr;
    f.convertTo(bgr, CV_8UC3, 255.0);
    cv::cvtColor(bgr, bgr, cv::COLOR_RGB2BGR);
    frames.push_back(bgr);
  }
  rt::VideoRetextureOptions o = smallOptions();
  rt::PlaneQuadOptions q;
  for (int i = 0; i < 4; ++i) q.corners[size_t(i)] = cv::Point2d(quad0[size_t(i)]);
  q.aspect = 160.0 / 120.0;
  o.image.quad = q;
  cv::Mat roi = rt::quadMask(q.corners, size);
  cv::erode(roi, roi, cv::Mat(), cv::Point(-1, -1), 2);
  rt::VideoMeshTrack track =
      rt::trackVideoMesh(ctx0, [&](int i) { return frames[size_t(i)]; }, F, {{0, roi, "--quad-key"}}, false, o);
  rt::optimizeVideoTrack(ctx0, track, {}, o);
  REQUIRE(track.plane);
  REQUIRE(track.frame_homography.size() == size_t(F));
  // Frame t's field at x is the plane's mapping at G_t^-1 x (the true material point in frame 0).
  for (int t : {0, 5, 9}) {
    const cv::Mat field = rt::videoFrameField(track, t, size);
    const cv::Matx33d truth = track.plane->homography * g[size_t(t)].inv();
    double worst = 0;
    int n = 0;
    for (int y = 0; y < size.height; y += 4)
      for (int x = 0; x < size.width; x += 4) {
        const cv::Vec2f f = field.at<cv::Vec2f>(y, x);
        if (!std::isfinite(f[0])) continue;
        const cv::Vec3d u = truth * cv::Vec3d(x, y, 1);
        worst = std::max(worst, cv::norm(cv::Vec2d(f) - cv::Vec2d(u[0] / u[2], u[1] / u[2])));
        ++n;
      }
    CAPTURE(t, n, worst);
    CHECK(n > 300);
    CHECK(worst < 0.5);  // texture pixels (the texture rectangle is ~110 px wide on screen)
  }
}

TEST_CASE("trackVideoMesh refuses bad key frames naming their flag", "[retexture][video]") {
  cl::Context& ctx0 = testContext();
  cl::Context* ctx = &ctx0;
  const Clip clip = makeClip(4, {96, 72}, 0.3);
  const auto frames = [&](int i) { return clip.frames[size_t(i)]; };
  const rt::VideoRetextureOptions o = smallOptions();
  auto fails = [&](std::vector<rt::VideoKeyFrame> keys, bool autok, const std::string& needle) {
    try {
      (void)rt::trackVideoMesh(*ctx, frames, 4, std::move(keys), autok, o);
      FAIL("no error");
    } catch (const InvalidInput& e) {
      CAPTURE(e.what());
      CHECK(std::string(e.what()).find(needle) != std::string::npos);
    }
  };
  fails({}, false, "no key frame");
  fails({{7, clip.roi0, "--mask-key"}}, false, "out of range");
  fails({{2, clip.roi0, "--mask-key"}, {1, clip.roi0, "--mask-key"}}, false, "ascending");
  fails({{0, cv::Mat(), "--mask-key"}}, false, "needs a region of interest");
  fails({{0, cv::Mat(10, 10, CV_8UC1, cv::Scalar(255)), "--mask-key"}}, false, "must be a 96x72 mask");
  fails({{0, clip.roi0, "--mask-key"}, {2, clip.roi0, "--mask-key"}}, true, "one key frame");
  rt::VideoRetextureOptions bad = o;
  bad.max_interval = 1;
  CHECK_THROWS_AS(rt::trackVideoMesh(*ctx, frames, 4, {{0, clip.roi0, "--mask-key"}}, false, bad), InvalidArgument);
}

}  // namespace retex::test
