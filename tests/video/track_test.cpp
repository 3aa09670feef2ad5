// Point tracking (lib/video/track): kernels vs twins, the per-frame step (points appearing,
// disappearing, leaving the frame, occluded), backward tracking from a key frame, and the
// drift after 100 frames on a synthetic exact-warp sequence against chained PyrLK and DIS.
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "imgproc/pyramid.h"
#include "support/cl_support.h"
#include "support/test_support.h"
#include "video/synthetic_sequence.h"
#include "video/track.h"

namespace retex::test {

namespace {

using video::LkStatus;
using video::TrackedPoint;
using video::TrackOptions;

// A smooth random texture (blurred noise) in [0, 1].
cv::Mat smoothTexture(cv::Size s, std::uint64_t seed) {
  cv::Mat m = randomImage(s, 1, seed);
  if (s.width >= 3 && s.height >= 3) cv::GaussianBlur(m, m, {0, 0}, 1.5);
  cv::normalize(m, m, 0, 1, cv::NORM_MINMAX);
  return m;
}

// The same image shifted by (dx, dy) (content moves by +d), bilinear, replicated border.
cv::Mat shifted(const cv::Mat& img, float dx, float dy) {
  cv::Mat out;
  cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::warpAffine(img, out, M, img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

std::vector<cv::Mat> hostPyramid(const cv::Mat& g, int levels) {
  PyramidOptions po;
  po.levels = video::trackLevels(g.size(), levels);
  auto p = ref::gaussianPyramid(g, po);
  for (auto& m : p)
    if (!m.isContinuous()) m = m.clone();
  return p;
}

std::vector<cv::Point2f> randomPoints(int n, cv::Size s, std::uint64_t seed, float outside = 0.0f) {
  cv::RNG rng(seed);
  std::vector<cv::Point2f> p(n);
  for (auto& q : p)
    q = {rng.uniform(-outside, s.width - 1 + outside), rng.uniform(-outside, s.height - 1 + outside)};
  return p;
}

std::optional<cv::Mat> loadGravel() {
  auto d = dataDir();
  if (!d) return std::nullopt;
  const auto path = *d / "textures" / "skimage_gravel.png";
  if (!std::filesystem::exists(path)) return std::nullopt;
  cv::Mat t = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
  if (t.empty()) return std::nullopt;
  return t;
}

}  // namespace

TEST_CASE("lk_translation kernel matches its twin on odd point counts, borders and tiny images", "[kernel][video]") {
  auto& ctx = testContext();
  TrackOptions o;
  o.flow = {};
  for (cv::Size s : {cv::Size(1, 1), cv::Size(2, 3), cv::Size(17, 13), cv::Size(257, 131)}) {
    for (int n : {1, 13, 1000}) {
      CAPTURE(s.width, s.height, n, ctx.info().name);
      const cv::Mat a = smoothTexture(s, 3 + s.area());
      const cv::Mat b = shifted(a, 1.3f, -0.7f);
      const auto pa = video::buildDevicePyramid(ctx, a, o.levels), pb = video::buildDevicePyramid(ctx, b, o.levels);
      const auto ha = hostPyramid(a, o.levels), hb = hostPyramid(b, o.levels);
      REQUIRE(pa.sizes.size() == ha.size());
      // Points over the image and a margin outside it (patches at and across the borders).
      const auto from = randomPoints(n, s, 11 + n, 3.0f);
      std::vector<cv::Point2f> guess = from;
      for (auto& g : guess) g += cv::Point2f(1.0f, -0.5f);
      const auto k = video::lkTranslation(ctx, pa, pb, from, guess, o);
      const auto t = ref::lkTranslation(ha, hb, from, guess, o);
      int differ_status = 0;
      double max_d = 0.0;
      for (int i = 0; i < n; ++i) {
        if (k.status[i] != t.status[i]) {
          ++differ_status;
          continue;
        }
        if (k.status[i] == LkStatus::Diverged) continue;
        max_d = std::max(max_d, cv::norm(k.pos[i] - t.pos[i]));
        CHECK(std::fabs(k.ncc[i] - t.ncc[i]) <= 2e-3);
      }
      // Iterative: float rounding may flip an early stop; tolerate it on at most 1% of points.
      // On images smaller than the patch (all border) the alignment is ill-posed and float
      // rounding differences grow: there only the outcome must be defined (no crash, finite).
      const bool tiny = s.width < 2 * o.half_window + 1 || s.height < 2 * o.half_window + 1;
      if (!tiny) {
        CHECK(differ_status <= n / 100);
        CHECK(max_d <= 2e-3);
      }
      for (int i = 0; i < n; ++i)
        if (k.status[i] != LkStatus::Diverged) CHECK((std::isfinite(k.pos[i].x) && std::isfinite(k.pos[i].y)));
      if (s.area() == 1) {
        for (int i = 0; i < n; ++i) CHECK(k.status[i] != LkStatus::Tracked);  // a 1x1 image is flat
      }
    }
  }
}

TEST_CASE("lk_translation recovers a known subpixel shift", "[kernel][video]") {
  auto& ctx = testContext();
  TrackOptions o;
  const cv::Mat a = smoothTexture({161, 119}, 5);
  const cv::Mat b = shifted(a, 2.6f, -1.8f);
  const auto pa = video::buildDevicePyramid(ctx, a, o.levels), pb = video::buildDevicePyramid(ctx, b, o.levels);
  const auto from = gridPoints(a.size(), 5, 4, 20.0f);
  const auto r = video::lkTranslation(ctx, pa, pb, from, from, o);  // LK alone, no initial guess
  for (size_t i = 0; i < from.size(); ++i) {
    CAPTURE(i);
    REQUIRE(r.status[i] == LkStatus::Tracked);
    CHECK(std::fabs(r.pos[i].x - from[i].x - 2.6f) < 0.05f);
    CHECK(std::fabs(r.pos[i].y - from[i].y + 1.8f) < 0.05f);
    CHECK(r.ncc[i] > 0.98f);
  }
}

TEST_CASE("lk_affine_ref kernel matches its twin and recovers a rotation", "[kernel][video]") {
  auto& ctx = testContext();
  TrackOptions o;
  for (cv::Size s : {cv::Size(1, 1), cv::Size(17, 13), cv::Size(257, 131)}) {
    for (int n : {1, 13, 1000}) {
      CAPTURE(s.width, s.height, n, ctx.info().name);
      const cv::Mat a = smoothTexture(s, 21 + s.area());
      // b = a rotated by 3 degrees about the centre and shifted.
      const cv::Point2f c(0.5f * (s.width - 1), 0.5f * (s.height - 1));
      cv::Mat M = cv::getRotationMatrix2D(c, 3.0, 1.0);
      M.at<double>(0, 2) += 0.8;
      M.at<double>(1, 2) -= 0.4;
      cv::Mat b;
      cv::warpAffine(a, b, M, s, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      const auto pb = video::buildDevicePyramid(ctx, b, 1);
      const auto from = randomPoints(n, s, 31 + n, 2.0f);
      const int side = 2 * o.affine_half_window + 3;
      std::vector<float> patches;
      std::vector<cv::Vec6f> st;
      for (const auto& p : from) {
        auto patch = video::refPatch(a, p, o.affine_half_window);
        REQUIRE(patch.size() == size_t(side * side));
        patches.insert(patches.end(), patch.begin(), patch.end());
        st.push_back({1, 0, 0, 1, p.x + 0.8f, p.y - 0.4f});
      }
      auto sk = st, stw = st;
      const auto k = video::lkAffineReference(ctx, pb, patches, sk, o);
      const auto t = ref::lkAffineReference(b, patches, stw, o);
      int differ = 0;
      double max_d = 0.0;
      for (int i = 0; i < n; ++i) {
        if (k.status[i] != t.status[i]) {
          ++differ;
          continue;
        }
        for (int c6 = 0; c6 < 6; ++c6) max_d = std::max(max_d, double(std::fabs(sk[i][c6] - stw[i][c6])));
        CHECK(std::fabs(k.ncc[i] - t.ncc[i]) <= 2e-3);
      }
      CHECK(differ <= n / 100);
      CHECK(max_d <= 2e-3);
      if (s.width == 257 && n == 13) {
        // Interior points: the true warp maps p to M p.
        for (int i = 0; i < n; ++i) {
          const cv::Point2f p = from[i];
          if (p.x < 15 || p.y < 15 || p.x > s.width - 16 || p.y > s.height - 16) continue;
          const cv::Point2f truth(float(M.at<double>(0, 0) * p.x + M.at<double>(0, 1) * p.y + M.at<double>(0, 2)),
                                  float(M.at<double>(1, 0) * p.x + M.at<double>(1, 1) * p.y + M.at<double>(1, 2)));
          CAPTURE(i, p.x, p.y);
          CHECK(k.status[i] == LkStatus::Tracked);
          CHECK(cv::norm(k.pos[i] - truth) < 0.05);
          CHECK(std::fabs(sk[i][1] - float(M.at<double>(0, 1))) < 0.01f);
        }
      }
    }
  }
}

TEST_CASE("TrackOptions check names the field", "[video]") {
  TrackOptions o;
  o.half_window = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("half_window"));
  o = {};
  o.min_confidence = 2.0f;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("min_confidence"));
  o = {};
  o.levels = 9;
  CHECK_THROWS_AS(video::PointTracker(o), InvalidArgument);
}

TEST_CASE("PointTracker: points appear and disappear across steps, duplicates rejected", "[video]") {
  auto& ctx = testContext();
  const cv::Mat a = smoothTexture({120, 90}, 7);
  cv::Mat f8;
  a.convertTo(f8, CV_8U, 255.0);
  for (bool device : {true, false}) {
    CAPTURE(device);
    video::PointTracker tr = device ? video::PointTracker(ctx) : video::PointTracker();
    tr.start(f8);
    std::vector<TrackedPoint> pts{{1, {40, 40}}, {2, {60, 50}}};
    tr.step(shifted(f8, 1.0f, 0.5f), pts);
    REQUIRE(pts[0].valid);
    REQUIRE(pts[1].valid);
    CHECK(cv::norm(pts[0].pos - cv::Point2f(41.0f, 40.5f)) < 0.1);
    // Remove point 1, add point 7, and step again.
    pts.erase(pts.begin());
    pts.push_back({7, {30, 60}});
    tr.step(shifted(f8, 2.0f, 1.0f), pts);
    REQUIRE(pts.size() == 2);
    CHECK(pts[0].id == 2);
    CHECK(pts[0].valid);
    CHECK(cv::norm(pts[0].pos - cv::Point2f(62.0f, 51.0f)) < 0.1);
    CHECK(pts[1].valid);
    CHECK(cv::norm(pts[1].pos - cv::Point2f(31.0f, 60.5f)) < 0.1);
    CHECK(pts[1].confidence > 0.5f);
    CHECK(tr.frameCount() == 3);
    // A caller correction between steps is used as the next start.
    pts[0].pos += cv::Point2f(0.3f, 0.0f);
    pts[0].valid = true;
    tr.step(shifted(f8, 3.0f, 1.5f), pts);
    CHECK(pts[0].valid);
    // Duplicate ids are bad input; a frame of another size too.
    std::vector<TrackedPoint> dup{{4, {10, 10}}, {4, {20, 20}}};
    CHECK_THROWS_AS(tr.step(f8, dup), InvalidInput);
    cv::Mat small(20, 20, CV_8UC1, cv::Scalar(0));
    CHECK_THROWS_AS(tr.step(small, pts), InvalidInput);
  }
}

TEST_CASE("PointTracker: a point leaving the frame or occluded is lost, and may be re-added", "[video]") {
  auto& ctx = testContext();
  const cv::Mat a = smoothTexture({120, 90}, 9);
  cv::Mat f8;
  a.convertTo(f8, CV_8U, 255.0);
  const cv::Mat other = [&] {
    cv::Mat o8;
    smoothTexture({120, 90}, 99).convertTo(o8, CV_8U, 255.0);
    return o8;
  }();
  for (bool device : {true, false}) {
    CAPTURE(device);
    video::PointTracker tr = device ? video::PointTracker(ctx) : video::PointTracker();
    tr.start(f8);
    std::vector<TrackedPoint> pts{{0, {116.0f, 45.0f}}, {1, {50.0f, 45.0f}}, {2, {80.0f, 30.0f}}};
    // Move the content 6 px right: point 0 leaves the frame.
    cv::Mat next = shifted(f8, 6.0f, 0.0f);
    // Occlude point 2: paste a patch of another texture over it.
    other(cv::Rect(70, 20, 24, 24)).copyTo(next(cv::Rect(76, 18, 24, 24)));
    tr.step(next, pts);
    CHECK_FALSE(pts[0].valid);
    CHECK(pts[1].valid);
    CHECK(cv::norm(pts[1].pos - cv::Point2f(56.0f, 45.0f)) < 0.1);
    CHECK_FALSE(pts[2].valid);
    CHECK(pts[2].confidence < tr.options().min_confidence);
    // Lost points are left alone by later steps...
    const cv::Point2f kept = pts[2].pos;
    tr.step(shifted(f8, 7.0f, 0.0f), pts);
    CHECK_FALSE(pts[2].valid);
    CHECK(pts[2].pos == kept);
    // ... until the caller re-adds one (new reference patch taken from the current frame).
    pts[2].valid = true;
    pts[2].pos = {87.0f, 30.0f};
    tr.step(shifted(f8, 8.0f, 0.0f), pts);
    CHECK(pts[2].valid);
    CHECK(cv::norm(pts[2].pos - cv::Point2f(88.0f, 30.0f)) < 0.1);
  }
}

TEST_CASE("PointTracker on a 1x1 and a 2x3 image does not crash", "[video]") {
  auto& ctx = testContext();
  for (cv::Size s : {cv::Size(1, 1), cv::Size(2, 3)}) {
    CAPTURE(s.width, s.height);
    cv::Mat f(s, CV_8UC1, cv::Scalar(100));
    video::PointTracker tr(ctx);
    tr.start(f);
    std::vector<TrackedPoint> pts{{0, {0.0f, 0.0f}}};
    tr.step(f, pts);
    CHECK_FALSE(pts[0].valid);  // flat: no texture to track
    CHECK(pts[0].confidence == 0.0f);
  }
}

TEST_CASE("trackPoints forward and backward from a key frame in the middle", "[video][data]") {
  auto tex = loadGravel();
  if (!tex) {
    WARN("SKIPPED: shared data not found (textures/skimage_gravel.png); set RETEX_DATA_DIR or place ../shared/data");
    return;
  }
  auto& ctx = testContext();
  const auto seq = makeSyntheticSequence(*tex, {320, 240}, 21, 1.0, 3);
  const int key = 10;
  std::vector<TrackedPoint> pts;
  const auto grid = gridPoints(seq.size, 5, 4, 50.0f);
  for (size_t i = 0; i < grid.size(); ++i) pts.push_back({int(100 + i), grid[i]});
  const auto tracks = video::trackPoints(ctx, seq.frames, pts, key, {});
  REQUIRE(tracks.frames == 21);
  REQUIRE(tracks.key_frame == key);
  REQUIRE(tracks.ids.size() == pts.size());
  CHECK(tracks.ids[3] == 103);
  for (int f : {0, 5, key, 15, 20}) {
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const auto& s = tracks.samples[f][i];
      const cv::Point2d truth = seq.truePosition(f, pts[i].pos, key);
      if (truth.x < 3 || truth.y < 3 || truth.x > seq.size.width - 4 || truth.y > seq.size.height - 4) continue;
      if (!s.valid) continue;
      sum += cv::norm(cv::Point2d(s.pos) - truth);
      ++n;
    }
    CAPTURE(f, n);
    CHECK(n >= int(pts.size()) * 3 / 4);
    CHECK(sum / std::max(n, 1) < 0.2);
  }
  CHECK(tracks.samples[key][0].pos == pts[0].pos);
  // tracks.json of the result: lost samples are null, the key frame's entry is the input.
  const auto back = io::parseTracks(io::tracksToJson(tracks), "tracks.json");
  CHECK(back.ids == tracks.ids);
  CHECK(back.samples[key][3].pos == pts[3].pos);
  // points.json -> tracked points (ids kept).
  const auto set = io::parsePoints(R"({"points": [{"id": 5, "x": 60, "y": 70}, {"x": 100, "y": 80}]})", "p.json");
  const auto from_json = video::trackedPoints(set);
  REQUIRE(from_json.size() == 2);
  CHECK(from_json[0].id == 5);
  CHECK(from_json[1].id == 1);
  CHECK(from_json[1].pos == cv::Point2f(100, 80));
  CHECK(from_json[1].valid);
  // The twin gives the same tracks.
  const auto twin = ref::trackPoints(seq.frames, pts, key, {});
  double max_d = 0;
  for (int f = 0; f < 21; ++f)
    for (size_t i = 0; i < pts.size(); ++i)
      if (twin.samples[f][i].valid && tracks.samples[f][i].valid)
        max_d = std::max(max_d, cv::norm(twin.samples[f][i].pos - tracks.samples[f][i].pos));
  CHECK(max_d < 0.01);
  // Bad input.
  CHECK_THROWS_AS(video::trackPoints(ctx, seq.frames, pts, 21, {}), InvalidInput);
  CHECK_THROWS_AS(video::trackPoints(ctx, seq.frames, {}, 0, {}), InvalidInput);
  auto outside = pts;
  outside[2].pos = {-1.0f, 5.0f};
  CHECK_THROWS_WITH(video::trackPoints(ctx, seq.frames, outside, 0, {}), Catch::Contains("outside"));
  auto frames = seq.frames;
  frames[4] = cv::Mat(50, 50, CV_8UC1, cv::Scalar(0));
  CHECK_THROWS_AS(video::trackPoints(ctx, frames, pts, 10, {}), InvalidInput);
}

TEST_CASE("drift after 100 frames is below chained PyrLK and chained DIS", "[video][data]") {
  auto tex = loadGravel();
  if (!tex) {
    WARN("SKIPPED: shared data not found (textures/skimage_gravel.png); set RETEX_DATA_DIR or place ../shared/data");
    return;
  }
  auto& ctx = testContext();
  const int F = 101;  // frame 0 + 100 tracked frames
  const auto seq = makeSyntheticSequence(*tex, {320, 240}, F, 1.0, 7);
  const auto grid = gridPoints(seq.size, 14, 10, 40.0f);  // 140 points
  // Points whose true track stays inside the frame in every frame, with a margin of 8 px
  // (a point whose patch is mostly outside the image cannot be tracked by any method).
  std::vector<bool> inside(grid.size(), true);
  std::vector<cv::Point2d> truth(grid.size());
  for (size_t i = 0; i < grid.size(); ++i)
    for (int t = 0; t < F; ++t) {
      const cv::Point2d p = seq.truePosition(t, grid[i]);
      if (p.x < 8 || p.y < 8 || p.x > seq.size.width - 9 || p.y > seq.size.height - 9) inside[i] = false;
      if (t == F - 1) truth[i] = p;
    }
  int n_inside = 0;
  for (bool b : inside) n_inside += b;
  REQUIRE(n_inside >= 60);

  auto drift = [&](const std::vector<cv::Point2f>& last, const std::vector<bool>& lost, int* used) {
    double s = 0;
    int n = 0;
    for (size_t i = 0; i < grid.size(); ++i)
      if (inside[i] && !lost[i]) {
        s += cv::norm(cv::Point2d(last[i]) - truth[i]);
        ++n;
      }
    *used = n;
    return n ? s / n : 1e9;
  };
  std::vector<TrackedPoint> pts;
  for (size_t i = 0; i < grid.size(); ++i) pts.push_back({int(i), grid[i]});
  auto ours = [&](const TrackOptions& o, int* used, int* lost_inside) {
    const auto tracks = video::trackPoints(ctx, seq.frames, pts, 0, o);
    std::vector<cv::Point2f> last(grid.size());
    std::vector<bool> lost(grid.size());
    *lost_inside = 0;
    for (size_t i = 0; i < grid.size(); ++i) {
      last[i] = tracks.samples[F - 1][i].pos;
      lost[i] = !tracks.samples[F - 1][i].valid;
      if (inside[i] && lost[i]) ++*lost_inside;
    }
    return drift(last, lost, used);
  };
  int used_flow = 0, lost_flow = 0, used_lk = 0, lost_lk = 0, used_pyr = 0, used_dis = 0;
  const double d_flow = ours(TrackOptions{}, &used_flow, &lost_flow);
  TrackOptions no_flow;
  no_flow.flow = {};
  const double d_lk = ours(no_flow, &used_lk, &lost_lk);
  std::vector<bool> pyr_lost;
  const auto pyr = chainPyrLK(seq.frames, grid, pyr_lost);
  const double d_pyr = drift(pyr.back(), pyr_lost, &used_pyr);
  const auto dis = chainDIS(seq.frames, grid);
  const double d_dis = drift(dis.back(), std::vector<bool>(grid.size(), false), &used_dis);
  std::printf("track drift after 100 frames (320x240, %d of %zu points inside): retex+DIS %.3f px (%d used, %d lost), "
              "retex LK only %.3f px (%d used, %d lost), chained PyrLK %.3f px (%d), chained DIS %.3f px (%d)\n",
              n_inside, grid.size(), d_flow, used_flow, lost_flow, d_lk, used_lk, lost_lk, d_pyr, used_pyr, d_dis,
              used_dis);
  CAPTURE(d_flow, d_lk, d_pyr, d_dis, lost_flow, lost_lk, n_inside);
  CHECK(d_flow < d_pyr);
  CHECK(d_flow < d_dis);
  CHECK(d_lk < d_pyr);
  // Hard points may not be dropped to look good: at most 5% of the inside points lost.
  CHECK(lost_flow <= n_inside / 20);
  CHECK(lost_lk <= n_inside / 20);
}

TEST_CASE("under fast motion the flow initialisation keeps points that LK alone loses", "[video][data]") {
  auto tex = loadGravel();
  if (!tex) {
    WARN("SKIPPED: shared data not found (textures/skimage_gravel.png); set RETEX_DATA_DIR or place ../shared/data");
    return;
  }
  auto& ctx = testContext();
  const int F = 11;
  const auto seq = makeSyntheticSequence(*tex, {320, 240}, F, 1.0, 5, 6.0);  // ~6-24 px per frame
  std::vector<TrackedPoint> pts;
  const auto grid = gridPoints(seq.size, 6, 4, 70.0f);
  for (size_t i = 0; i < grid.size(); ++i) pts.push_back({int(i), grid[i]});
  double max_motion = 0;
  for (int t = 1; t < F; ++t)
    max_motion = std::max(max_motion, cv::norm(seq.truePosition(t, grid[0]) - seq.truePosition(t - 1, grid[0])));
  std::vector<bool> inside(grid.size(), true);  // true track >= 8 px inside in every frame
  int n_inside = 0;
  for (size_t i = 0; i < grid.size(); ++i) {
    for (int t = 0; t < F; ++t) {
      const cv::Point2d p = seq.truePosition(t, grid[i]);
      if (p.x < 8 || p.y < 8 || p.x > seq.size.width - 9 || p.y > seq.size.height - 9) inside[i] = false;
    }
    n_inside += inside[i];
  }
  REQUIRE(n_inside >= 12);
  auto run = [&](const TrackOptions& o, int* valid, double* err) {
    const auto tracks = video::trackPoints(ctx, seq.frames, pts, 0, o);
    *valid = 0;
    *err = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const auto& s = tracks.samples[F - 1][i];
      if (!s.valid || !inside[i]) continue;
      ++*valid;
      *err += cv::norm(cv::Point2d(s.pos) - seq.truePosition(F - 1, grid[i]));
    }
    *err = *valid ? *err / *valid : 0;
  };
  int v_flow = 0, v_lk = 0;
  double e_flow = 0, e_lk = 0;
  run(TrackOptions{}, &v_flow, &e_flow);
  TrackOptions lk;
  lk.flow = {};
  run(lk, &v_lk, &e_lk);
  std::printf("fast motion (max %.1f px/frame), 10 frames, %d points inside: with DIS init %d tracked, %.3f px; "
              "LK alone %d tracked, %.3f px\n", max_motion, n_inside, v_flow, e_flow, v_lk, e_lk);
  CAPTURE(max_motion, n_inside, v_flow, e_flow, v_lk, e_lk);
  // Near the bottom edge DIS misses some 20 px steps (content entering the frame); those
  // points are lost (confidence 0), not reported wrong: the tracked ones stay accurate.
  CHECK(v_flow >= n_inside * 3 / 4);
  CHECK(e_flow < 0.2);
  CHECK(v_lk < v_flow / 2);  // lost, not wrong: whatever LK alone still reports is accurate
  if (v_lk > 0) CHECK(e_lk < 0.5);
}

}  // namespace retex::test
