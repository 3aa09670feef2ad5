// Video retexturing §4.1 (lib/pipelines/retexture/video_optimize): the local optimization of
// one tracked frame (detection of injected outliers, repair against the known truth, seeded
// search) and the global optimization of a clip (Eq. 23 in closed form, the no-flip constraint,
// corrections, key frames fixed), on a triangulated grid under a known smooth motion.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/rng.h"
#include "pipelines/retexture/video_optimize.h"
#include "support/cl_support.h"

namespace retex::test {

namespace {

namespace rt = retexture;
using video::Trajectories;

// A smooth colour texture with several wavelengths (7x7 patches are distinctive within ~10 px).
cv::Mat texture(cv::Size size) {
  cv::Mat m(size, CV_32FC3);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const double fx = x, fy = y;
      m.at<cv::Vec3f>(y, x) = cv::Vec3f(float(0.5 + 0.22 * std::sin(0.21 * fx + 0.13 * fy) + 0.12 * std::sin(0.55 * fx - 0.31 * fy)),
                                        float(0.45 + 0.2 * std::sin(0.09 * fx - 0.23 * fy + 1.0) + 0.1 * std::cos(0.41 * fx + 0.47 * fy)),
                                        float(0.3 + 0.15 * std::cos(0.17 * fx + 0.05 * fy + 2.0) + 0.1 * std::sin(0.6 * fy + 0.2 * fx)));
    }
  return m;
}

// The known motion of frame t: rotation about `c`, slow zoom, translation.
struct Motion {
  cv::Point2f c{100, 75};
  double deg_per_frame = 1.5, zoom_per_frame = 0.005;
  cv::Point2f velocity{1.5f, 0.8f};
  cv::Matx22d linear(int t) const {
    const double a = deg_per_frame * t * CV_PI / 180.0, s = 1.0 + zoom_per_frame * t;
    return cv::Matx22d(s * std::cos(a), -s * std::sin(a), s * std::sin(a), s * std::cos(a));
  }
  cv::Point2f apply(cv::Point2f k, int t) const {
    const cv::Vec2d v = linear(t) * cv::Vec2d(k.x - c.x, k.y - c.y);
    return {float(v[0] + c.x + velocity.x * t), float(v[1] + c.y + velocity.y * t)};
  }
  // Frame t of the key image: I_t(x) = K(W_t^-1 x).
  cv::Mat render(const cv::Mat& key, int t) const {
    const cv::Matx22d inv = linear(t).inv();
    cv::Mat mx(key.size(), CV_32FC1), my(key.size(), CV_32FC1);
    for (int y = 0; y < key.rows; ++y)
      for (int x = 0; x < key.cols; ++x) {
        const cv::Vec2d v = inv * cv::Vec2d(x - c.x - velocity.x * t, y - c.y - velocity.y * t);
        mx.at<float>(y, x) = float(v[0] + c.x);
        my.at<float>(y, x) = float(v[1] + c.y);
      }
    cv::Mat out;
    cv::remap(key, out, mx, my, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    return out;
  }
};

// A cols x rows grid of vertices (spacing s, origin o) and its triangles, positive signed area.
struct Grid {
  int cols, rows;
  std::vector<cv::Point2f> key;
  std::vector<cv::Vec3i> triangles;
  Grid(int c, int r, float s, cv::Point2f o) : cols(c), rows(r) {
    for (int y = 0; y < r; ++y)
      for (int x = 0; x < c; ++x) key.push_back(o + cv::Point2f(s * float(x), s * float(y)));
    for (int y = 0; y + 1 < r; ++y)
      for (int x = 0; x + 1 < c; ++x) {
        const int v = y * c + x;
        triangles.push_back({v, v + 1, v + c});
        triangles.push_back({v + 1, v + c + 1, v + c});
      }
  }
  int at(int x, int y) const { return y * cols + x; }
  int size() const { return int(key.size()); }
};

int flippedTriangles(const std::vector<cv::Point2f>& pos, const std::vector<cv::Vec3i>& tris) {
  int n = 0;
  for (const cv::Vec3i& t : tris)
    if (rt::detail::area(pos[std::size_t(t[0])], pos[std::size_t(t[1])], pos[std::size_t(t[2])]) <= 0) ++n;
  return n;
}

// The local test scene: key frame 0, previous frame 2, current frame 3, tracker output = truth
// plus +-0.03 px, confidence 0.9.
struct LocalScene {
  Motion motion;
  Grid grid{9, 7, 14.0f, {38, 30}};
  cv::Mat key_image = texture({200, 150});
  cv::Mat image = motion.render(key_image, 3);
  std::vector<cv::Point2f> prev, truth;
  std::vector<video::TrackedPoint> points;
  explicit LocalScene(double deg_per_frame = 1.5) {
    motion.deg_per_frame = deg_per_frame;
    image = motion.render(key_image, 3);
    Rng rng(7);
    for (int i = 0; i < grid.size(); ++i) {
      prev.push_back(motion.apply(grid.key[std::size_t(i)], 2));
      truth.push_back(motion.apply(grid.key[std::size_t(i)], 3));
      video::TrackedPoint p;
      p.id = i;
      p.pos = truth.back() + cv::Point2f(0.06f * (rng.uniform() - 0.5f), 0.06f * (rng.uniform() - 0.5f));
      p.confidence = 0.9f;
      points.push_back(p);
    }
  }
  rt::LocalOptimizeReport run(const rt::LocalOptimizeOptions& o = {}, std::uint64_t seed = 1) {
    return rt::localOptimize(key_image, grid.key, prev, image, points, grid.triangles, o, seed);
  }
  std::vector<cv::Point2f> positions() const {
    std::vector<cv::Point2f> v;
    for (const auto& p : points) v.push_back(p.pos);
    return v;
  }
  double error(int i) const { return cv::norm(points[std::size_t(i)].pos - truth[std::size_t(i)]); }
};

}  // namespace

TEST_CASE("video local optimize: a jump, a low-confidence point and a colour change are found and repaired",
          "[retexture][video]") {
  LocalScene s;
  const int jump = s.grid.at(2, 2), low = s.grid.at(6, 2), colour = s.grid.at(2, 5);
  s.points[std::size_t(jump)].pos += cv::Point2f(6, -5);
  s.points[std::size_t(low)].confidence = 0.05f;
  s.points[std::size_t(low)].pos += cv::Point2f(3, 3);
  // Paint the colour point's surroundings with its colours permuted (B, R, G).
  const cv::Point2f c = s.truth[std::size_t(colour)];
  for (int y = int(c.y) - 5; y <= int(c.y) + 5; ++y)
    for (int x = int(c.x) - 5; x <= int(c.x) + 5; ++x)
      if (std::hypot(x - c.x, y - c.y) <= 4.5) {
        cv::Vec3f& v = s.image.at<cv::Vec3f>(y, x);
        v = cv::Vec3f(v[2], v[0], v[1]);
      }
  const auto before = s.positions();
  const rt::LocalOptimizeReport r = s.run();
  CAPTURE(r.unstable, r.colour, r.motion, r.orientation, r.low_confidence, r.reestimated, r.searched);
  CHECK(r.unstable == 3);
  CHECK(r.low_confidence == 1);
  CHECK(r.motion == 1);
  CHECK(r.reestimated == 3);
  CHECK(r.unresolved_flips == 0);
  CHECK(r.no_support == 0);
  CHECK(r.flipped_after == 0);
  REQUIRE(r.flags.size() == std::size_t(s.grid.size()));
  CHECK((r.flags[std::size_t(jump)] & rt::kFlagMotion) != 0);
  CHECK((r.flags[std::size_t(low)] & rt::kFlagLowConfidence) != 0);
  CHECK((r.flags[std::size_t(colour)] & rt::kFlagColour) != 0);
  for (int i = 0; i < s.grid.size(); ++i) {
    CAPTURE(i);
    if (i == jump || i == low || i == colour) {
      // Re-estimated from the 1-ring's motion: within 0.3 px of the truth (the motion is affine).
      CHECK(s.error(i) < 0.3);
      CHECK(s.points[std::size_t(i)].valid);
      CHECK(s.points[std::size_t(i)].confidence == Approx(0.45f).margin(1e-4));  // 0.5 x the sources' 0.9
    } else {
      CHECK(r.flags[std::size_t(i)] == 0);
      CHECK(s.points[std::size_t(i)].pos == before[std::size_t(i)]);  // stable points are left alone
    }
  }
}

TEST_CASE("video local optimize: a clean frame under a gain change flags nothing", "[retexture][video]") {
  LocalScene s;
  s.image *= 0.6;  // darker frame: the gain-normalised colour cost does not change
  const auto before = s.positions();
  const rt::LocalOptimizeReport r = s.run();
  CHECK(r.unstable == 0);
  CHECK(r.flipped_before == 0);
  CHECK(s.positions() == before);
  // The frame is rotated 4.5 degrees against the key frame: rotation is judged against the
  // frame's median, so even a 2-degree threshold flags nothing.
  rt::LocalOptimizeOptions tight;
  tight.rotation_threshold_deg = 2.0f;
  CHECK(s.run(tight).orientation == 0);
  // A clean point's cost, with the true local warp, is small although every value is 0.6x.
  const int v = s.grid.at(4, 3);
  const double normalised = rt::detail::colourCost(s.key_image, s.grid.key[std::size_t(v)], s.image, s.truth[std::size_t(v)],
                                                   cv::Matx22f(s.motion.linear(3).inv()), 3, 0.02f);
  CHECK(normalised < 0.05);
}

TEST_CASE("video local optimize: a fast rotation (12 degrees a frame) is no motion inconsistency", "[retexture][video]") {
  // Neighbours' motions differ by up to 2.9 px here (14 px edges x 0.21 rad): the median rule
  // alone would flag them; the ring's affine step explains them. The frame is 36 degrees from
  // the key frame: the colour test compares through the local warp (a corner vertex, 2
  // neighbours, takes it from its 2-ring).
  LocalScene s(12.0);
  const auto before = s.positions();
  const rt::LocalOptimizeReport r = s.run();
  CHECK(r.motion == 0);
  CHECK(r.unstable == 0);
  CHECK(s.positions() == before);
  // A 4 px jump in the same frame is still seen, and repaired from its ring.
  LocalScene j(12.0);
  const int v = j.grid.at(4, 3);
  j.points[std::size_t(v)].pos += cv::Point2f(3, -2.7f);
  const rt::LocalOptimizeReport rj = j.run();
  CHECK((rj.flags[std::size_t(v)] & rt::kFlagMotion) != 0);
  CHECK(rj.unstable == 1);
  CHECK(j.error(v) < 0.3);
}

TEST_CASE("video local optimize: a slowly drifted point that flips a triangle is blamed and searched back",
          "[retexture][video]") {
  LocalScene s;
  const int v = s.grid.at(5, 3);
  const cv::Point2f drift(8, 8);  // across the hypotenuse of the triangle to its lower right: a flip
  s.prev[std::size_t(v)] += drift;
  s.points[std::size_t(v)].pos += drift;  // moves like its neighbours: the motion test cannot see it
  rt::LocalOptimizeOptions o;
  o.test_colour = false;  // the orientation test alone
  o.test_shape = false;
  o.search_radius = 6.0f;
  const double before = s.error(v);
  const rt::LocalOptimizeReport r = s.run(o, 5);
  CAPTURE(r.unstable, r.motion, r.orientation, r.searched, r.flipped_before, before, s.error(v));
  CHECK(r.flipped_before >= 1);
  CHECK(r.motion == 0);
  CHECK(r.orientation == 1);
  CHECK(r.unstable == 1);
  CHECK((r.flags[std::size_t(v)] & rt::kFlagOrientation) != 0);
  CHECK(r.searched == 1);
  CHECK(r.unresolved_flips == 0);
  CHECK(r.flipped_after == 0);
  CHECK(flippedTriangles(s.positions(), s.grid.triangles) == 0);
  // The key-frame colour match pulls it toward the truth (11.3 px away, the disc reaches 6 px).
  CHECK(s.error(v) < before - 3.0);

  // Deterministic by seed.
  LocalScene s2;
  s2.prev[std::size_t(v)] += drift;
  s2.points[std::size_t(v)].pos += drift;
  (void)s2.run(o, 5);
  CHECK(s2.positions() == s.positions());
}

TEST_CASE("video local optimize: a triangle rotated against the frame without flipping blames its drifted vertex",
          "[retexture][video]") {
  LocalScene s;
  const int v = s.grid.at(4, 3);
  const cv::Point2f drift(0, 9);  // 9 px down with its neighbours' motion: triangles turn ~30 degrees, none flips
  s.prev[std::size_t(v)] += drift;
  s.points[std::size_t(v)].pos += drift;
  rt::LocalOptimizeOptions o;
  o.test_colour = false;
  o.test_shape = false;  // the orientation test alone (the shape test below repairs this drift)
  o.rotation_threshold_deg = 20.0f;
  const rt::LocalOptimizeReport r = s.run(o, 3);
  CAPTURE(r.unstable, r.orientation, r.flipped_before);
  CHECK(r.flipped_before == 0);
  CHECK(r.motion == 0);
  CHECK(r.orientation == 1);
  CHECK(r.flags[std::size_t(v)] == (rt::kFlagOrientation | rt::kFlagReestimated));
  // Re-estimated from the previous (drifted) position and the ring's motion: the drift stays
  // (the local step cannot know it), the rotation test's job is to flag it.
  CHECK(s.error(v) == Approx(9.0).margin(0.3));
  // At the default 45 degrees the same frame is consistent.
  LocalScene d;
  d.prev[std::size_t(v)] += drift;
  d.points[std::size_t(v)].pos += drift;
  o.rotation_threshold_deg = 45.0f;
  CHECK(d.run(o, 3).unstable == 0);
}

TEST_CASE("video local optimize: the shape test catches a slow drift and puts the point back where its ring says",
          "[retexture][video]") {
  for (const cv::Point2f drift : {cv::Point2f(0, 9), cv::Point2f(8, 8), cv::Point2f(2.5f, -1.5f)}) {
    CAPTURE(drift.x, drift.y);
    LocalScene s;
    const int v = s.grid.at(4, 3);
    s.prev[std::size_t(v)] += drift;
    s.points[std::size_t(v)].pos += drift;  // moved like its neighbours since the last frame: no motion flag
    rt::LocalOptimizeOptions o;
    o.test_colour = false;
    const rt::LocalOptimizeReport r = s.run(o, 3);
    CAPTURE(r.unstable, r.shape, r.orientation, r.motion);
    CHECK(r.motion == 0);
    CHECK((r.flags[std::size_t(v)] & rt::kFlagShape) != 0);
    CHECK(r.shape == 1);
    CHECK(s.error(v) < 0.3);
    CHECK(flippedTriangles(s.positions(), s.grid.triangles) == 0);
  }
  // Under the threshold nothing is flagged.
  LocalScene q;
  const int v = q.grid.at(4, 3);
  q.prev[std::size_t(v)] += cv::Point2f(1.0f, 0.5f);
  q.points[std::size_t(v)].pos += cv::Point2f(1.0f, 0.5f);
  rt::LocalOptimizeOptions o;
  o.test_colour = false;
  CHECK(q.run(o, 3).unstable == 0);
}

TEST_CASE("video local optimize: a point whose whole 1-ring is unstable falls back to the 2-ring", "[retexture][video]") {
  LocalScene s;
  const int v = s.grid.at(4, 3);
  std::vector<int> cluster{v, s.grid.at(3, 3), s.grid.at(5, 3), s.grid.at(4, 2), s.grid.at(4, 4), s.grid.at(5, 2),
                           s.grid.at(3, 4)};  // v and its 1-ring in this triangulation
  for (int i : cluster) {
    s.points[std::size_t(i)].valid = false;
    s.points[std::size_t(i)].pos = {0, 0};
  }
  const rt::LocalOptimizeReport r = s.run();
  CHECK(r.low_confidence == int(cluster.size()));
  CHECK(r.reestimated == int(cluster.size()));
  for (int i : cluster) {
    CAPTURE(i);
    CHECK(s.error(i) < 0.4);
    CHECK(s.points[std::size_t(i)].valid);
  }
  CHECK(r.flipped_after == 0);

  // No stable point anywhere and no fallback: nothing to interpolate from, the points stay.
  LocalScene all;
  for (auto& p : all.points) p.valid = false;
  const rt::LocalOptimizeReport r2 = all.run();
  CHECK(r2.no_support == all.grid.size());
  CHECK(r2.reestimated == 0);
  for (const auto& p : all.points) CHECK_FALSE(p.valid);
}

TEST_CASE("video local optimize: bad input and options are rejected naming the field", "[retexture][video]") {
  LocalScene s;
  auto expectArg = [&](auto mutate, const std::string& field) {
    rt::LocalOptimizeOptions o;
    mutate(o);
    CAPTURE(field);
    try {
      o.check();
      FAIL("accepted");
    } catch (const InvalidArgument& e) {
      CHECK(e.subject() == field);
    }
  };
  expectArg([](auto& o) { o.min_confidence = 1.5f; }, "min_confidence");
  expectArg([](auto& o) { o.colour_half_size = 0; }, "colour_half_size");
  expectArg([](auto& o) { o.colour_threshold = 0; }, "colour_threshold");
  expectArg([](auto& o) { o.colour_median_factor = 0.5f; }, "colour_median_factor");
  expectArg([](auto& o) { o.dark_floor = 0; }, "dark_floor");
  expectArg([](auto& o) { o.motion_threshold = -1; }, "motion_threshold");
  expectArg([](auto& o) { o.motion_relative = NAN; }, "motion_relative");
  expectArg([](auto& o) { o.rotation_threshold_deg = 200; }, "rotation_threshold_deg");
  expectArg([](auto& o) { o.min_area_ratio = 1; }, "min_area_ratio");
  expectArg([](auto& o) { o.max_rings = 0; }, "max_rings");
  expectArg([](auto& o) { o.fallback_neighbours = -1; }, "fallback_neighbours");
  expectArg([](auto& o) { o.min_distance = 0; }, "min_distance");
  expectArg([](auto& o) { o.repaired_confidence = 0; }, "repaired_confidence");
  expectArg([](auto& o) { o.search_radius = 0; }, "search_radius");
  expectArg([](auto& o) { o.search_tries = 0; }, "search_tries");

  auto subjectOf = [&](auto call) -> std::string {
    try {
      call();
    } catch (const InvalidInput& e) {
      return e.subject();
    }
    return "accepted";
  };
  const rt::LocalOptimizeOptions o;
  auto pts = s.points;
  std::vector<cv::Point2f> short_prev(s.prev.begin(), s.prev.end() - 1);
  CHECK(subjectOf([&] { rt::localOptimize(s.key_image, s.grid.key, short_prev, s.image, pts, s.grid.triangles, o, 1); }) ==
        "prev_pos");
  std::vector<cv::Point2f> short_key(s.grid.key.begin(), s.grid.key.end() - 1);
  CHECK(subjectOf([&] { rt::localOptimize(s.key_image, short_key, s.prev, s.image, pts, s.grid.triangles, o, 1); }) ==
        "key_pos");
  cv::Mat grey;
  cv::cvtColor(s.image, grey, cv::COLOR_RGB2GRAY);
  CHECK(subjectOf([&] { rt::localOptimize(s.key_image, s.grid.key, s.prev, grey, pts, s.grid.triangles, o, 1); }) ==
        "image");
  CHECK(subjectOf([&] { rt::localOptimize(cv::Mat(), s.grid.key, s.prev, s.image, pts, s.grid.triangles, o, 1); }) ==
        "key_image");
  auto tris = s.grid.triangles;
  tris.push_back({0, 1, s.grid.size()});
  CHECK(subjectOf([&] { rt::localOptimize(s.key_image, s.grid.key, s.prev, s.image, pts, tris, o, 1); }) == "triangles");
  tris.back() = {0, 1, 1};
  CHECK(subjectOf([&] { rt::localOptimize(s.key_image, s.grid.key, s.prev, s.image, pts, tris, o, 1); }) == "triangles");
}

TEST_CASE("video local optimize: with the real tracker, a point occluded for three frames is carried through",
          "[retexture][video]") {
  // 12 frames of the known motion; frames 4..6 have a grey disc over vertex v's true position.
  auto& ctx = testContext();
  Motion motion;
  const Grid grid(9, 7, 14.0f, {38, 30});
  const cv::Mat key = texture({200, 150});
  const int v = grid.at(4, 3), frames = 12;
  std::vector<cv::Mat> images;
  for (int t = 0; t < frames; ++t) {
    cv::Mat img = motion.render(key, t);
    if (t >= 4 && t <= 6) cv::circle(img, motion.apply(grid.key[std::size_t(v)], t), 7, cv::Scalar(0.5, 0.5, 0.5), -1);
    images.push_back(img);
  }
  struct Run {
    double worst_v = 0, worst_near = 0, worst_far = 0;  // px: v, its 1- and 2-ring, the rest
    bool v_valid_at_end = false;
    int flipped = 0, unstable_elsewhere = 0;
  };
  auto run = [&](bool optimize) {
    Run out;
    video::PointTracker tracker(ctx);
    tracker.start(images[0]);
    std::vector<video::TrackedPoint> pts;
    for (int i = 0; i < grid.size(); ++i) pts.push_back({i, grid.key[std::size_t(i)]});
    std::vector<cv::Point2f> prev = grid.key;
    for (int t = 1; t < frames; ++t) {
      tracker.step(images[std::size_t(t)], pts);
      if (optimize) {
        const rt::LocalOptimizeReport r =
            rt::localOptimize(key, grid.key, prev, images[std::size_t(t)], pts, grid.triangles, {}, std::uint64_t(t));
        for (int i = 0; i < grid.size(); ++i)
          if (r.flags[std::size_t(i)] && cv::norm(grid.key[std::size_t(i)] - grid.key[std::size_t(v)]) > 25)
            ++out.unstable_elsewhere;
      }
      std::vector<cv::Point2f> cur;
      for (const auto& p : pts) cur.push_back(p.pos);
      out.flipped += flippedTriangles(cur, grid.triangles);
      for (int i = 0; i < grid.size(); ++i) {
        const double e = cv::norm(pts[std::size_t(i)].pos - motion.apply(grid.key[std::size_t(i)], t));
        if (i == v) out.worst_v = std::max(out.worst_v, pts[std::size_t(i)].valid ? e : 1e9);
        else if (cv::norm(grid.key[std::size_t(i)] - grid.key[std::size_t(v)]) > 25) out.worst_far = std::max(out.worst_far, e);
        else out.worst_near = std::max(out.worst_near, e);
      }
      prev = cur;
    }
    out.v_valid_at_end = pts[std::size_t(v)].valid;
    return out;
  };
  const Run plain = run(false), opt = run(true);
  CAPTURE(plain.worst_v, plain.worst_near, plain.worst_far, plain.v_valid_at_end);
  CAPTURE(opt.worst_v, opt.worst_near, opt.worst_far, opt.unstable_elsewhere);
  // Without the optimization the occluded point and a neighbour whose patch the disc covers
  // are lost (a lost point keeps its last position: 14.8 px off by frame 11).
  CHECK_FALSE(plain.v_valid_at_end);
  CHECK(plain.worst_near > 5.0);
  // With it every point stays valid and close: v within 0.5 px (0.12 measured), its rings
  // within 0.6 px (0.49: a neighbour the tracker drags by half a pixel near the disc's edge,
  // under the motion threshold), the rest at the tracker's own accuracy.
  CHECK(opt.v_valid_at_end);
  CHECK(opt.worst_v < 0.5);
  CHECK(opt.worst_near < 0.6);
  CHECK(opt.worst_far < 0.1);
  CHECK(opt.flipped == 0);
  CHECK(opt.unstable_elsewhere == 0);  // no false alarm on the tracker's clean points
}

// ------------------------------------------------------------------------- global

namespace {

// 40 frames of a 7 x 5 grid under a smooth motion with a wobble; tracked = truth + N(0, 0.3 px)
// except on the key frames 0 and 39, where tracked = truth.
struct GlobalScene {
  Grid grid{7, 5, 12.0f, {60, 50}};
  int frames = 40;
  std::vector<int> keys{0, 39};
  Trajectories truth, tracked;
  GlobalScene() {
    truth = Trajectories(grid.size(), frames);
    Motion m;
    m.deg_per_frame = 0.5;
    m.zoom_per_frame = 0.002;
    m.velocity = {0.7f, 0.3f};
    Rng rng(11);
    for (int i = 0; i < grid.size(); ++i)
      for (int t = 0; t < frames; ++t) {
        const cv::Point2f k = grid.key[std::size_t(i)];
        cv::Point2f p = m.apply(k, t);
        p += cv::Point2f(float(2.0 * std::sin(0.15 * t + 0.02 * k.x)), float(1.5 * std::cos(0.11 * t + 0.03 * k.y)));
        truth.at(i, t) = cv::Vec2f(p.x, p.y);
      }
    tracked = truth;
    for (int i = 0; i < grid.size(); ++i)
      for (int t = 0; t < frames; ++t)
        if (t != 0 && t != frames - 1) tracked.at(i, t) += cv::Vec2f(0.3f * rng.normal(), 0.3f * rng.normal());
  }
  std::vector<cv::Point2f> frame(const Trajectories& tr, int t) const {
    std::vector<cv::Point2f> v;
    for (int i = 0; i < tr.points; ++i) v.push_back(cv::Point2f(tr.at(i, t)));
    return v;
  }
};

double rmsError(const Trajectories& p, const Trajectories& truth) {
  double s = 0;
  std::size_t n = 0;
  for (int i = 0; i < p.points; ++i)
    for (int t = p.first[std::size_t(i)]; t <= p.last[std::size_t(i)]; ++t, ++n) {
      const cv::Vec2f d = p.at(i, t) - truth.at(i, t);
      s += double(d.dot(d));
    }
  return std::sqrt(s / double(std::max<std::size_t>(1, n)));
}

}  // namespace

TEST_CASE("video global optimize: Eq. 23 in closed form, key frames fixed, spans kept, noise reduced",
          "[retexture][video]") {
  auto& ctx = testContext();
  GlobalScene s;
  // Two points inserted / deleted mid-clip (visibility): spans 10..30 and 0..25.
  const int inserted = s.grid.at(0, 0), deleted = s.grid.at(6, 4);
  s.tracked.first[std::size_t(inserted)] = 10;
  s.tracked.last[std::size_t(inserted)] = 30;
  s.tracked.last[std::size_t(deleted)] = 25;
  for (int t = 0; t < s.frames; ++t)
    if (!s.tracked.valid(inserted, t)) s.tracked.at(inserted, t) = cv::Vec2f(-7, -7);
  s.truth.first = s.tracked.first;
  s.truth.last = s.tracked.last;
  const rt::GlobalOptimizeOptions o;
  rt::GlobalOptimizeReport r;
  const Trajectories x = rt::globalOptimize(ctx, s.tracked, s.grid.triangles, s.keys, {}, o, &r);
  REQUIRE(x.points == s.tracked.points);
  REQUIRE(x.frames == s.frames);
  CHECK(x.first == s.tracked.first);
  CHECK(x.last == s.tracked.last);
  CHECK(r.flipped_tracked == 0);
  CHECK(r.flipped_before == 0);
  CHECK(r.flipped_after == 0);
  CHECK(r.perturbed_frames == 0);
  // The oracle: X = (lambda P + P~) / (1 + lambda) with lambda from the stated sigma_i.
  const Trajectories smooth = video::smoothTrajectories(ctx, s.tracked, o.smooth);
  double max_diff = 0;
  for (int i = 0; i < x.points; ++i) {
    double sum = 0;
    int count = 0;
    for (int t = std::max(1, x.first[std::size_t(i)]); t <= std::min(38, x.last[std::size_t(i)]); ++t, ++count) {
      const cv::Vec2f off = s.tracked.at(i, t) - smooth.at(i, t);
      sum += double(off.dot(off));
    }
    const double sigma2 = std::max(sum / std::max(1, count), 0.05 * 0.05);
    for (int t = 0; t < s.frames; ++t) {
      if (!x.valid(i, t)) {
        CHECK(x.at(i, t) == s.tracked.at(i, t));
        continue;
      }
      if (t == 0 || t == 39) {
        CHECK(x.at(i, t) == s.tracked.at(i, t));  // key frames exactly
        continue;
      }
      const cv::Vec2f off = s.tracked.at(i, t) - smooth.at(i, t);
      const double lambda = std::exp(-double(off.dot(off)) / (2 * sigma2));
      const cv::Vec2f want = (float(lambda) * s.tracked.at(i, t) + smooth.at(i, t)) / float(1 + lambda);
      max_diff = std::max(max_diff, double(cv::norm(x.at(i, t) - want)));
    }
  }
  CHECK(max_diff < 1e-4);
  const double before = rmsError(s.tracked, s.truth), after = rmsError(x, s.truth);
  CAPTURE(before, after, r.mean_lambda, r.mean_shift_px);
  CHECK(after < 0.75 * before);
  CHECK(r.mean_lambda > 0.3);
  CHECK(r.mean_lambda < 1.0);
}

TEST_CASE("video global optimize: no flipped triangle after a tracked vertex crosses its neighbours",
          "[retexture][video]") {
  auto& ctx = testContext();
  GlobalScene s;
  const int v = s.grid.at(3, 2);
  // A tracking failure that the smoother keeps (a plateau of 20 frames): v crosses the
  // hypotenuse of the triangle to its lower right, and comes back.
  for (int t = 10; t < 30; ++t) s.tracked.at(v, t) += cv::Vec2f(9, 9);
  const rt::GlobalOptimizeOptions o;
  rt::GlobalOptimizeReport r;
  const Trajectories x = rt::globalOptimize(ctx, s.tracked, s.grid.triangles, s.keys, {}, o, &r);
  CAPTURE(r.flipped_tracked, r.flipped_before, r.flipped_after, r.perturbed_frames, r.perturbed_samples);
  REQUIRE(r.flipped_tracked > 0);
  REQUIRE(r.flipped_before > 0);  // the case does flip after smoothing and Eq. 23
  CHECK(r.flipped_after == 0);
  CHECK(r.perturbed_frames > 0);
  for (int t = 0; t < s.frames; ++t) {
    CAPTURE(t);
    CHECK(flippedTriangles(s.frame(x, t), s.grid.triangles) == 0);
  }
  for (int i = 0; i < x.points; ++i) {
    CHECK(x.at(i, 0) == s.tracked.at(i, 0));
    CHECK(x.at(i, 39) == s.tracked.at(i, 39));
  }
  // Only the neighbourhood of v is touched: a far vertex keeps Eq. 23's result exactly.
  rt::GlobalOptimizeReport clean_r;
  GlobalScene clean;
  const Trajectories xc = rt::globalOptimize(ctx, clean.tracked, clean.grid.triangles, clean.keys, {}, o, &clean_r);
  const int far = s.grid.at(0, 0);
  for (int t = 0; t < s.frames; ++t) CHECK(x.at(far, t) == xc.at(far, t));
}

TEST_CASE("video global optimize: no flip when neighbouring vertices cross together, across the reference switch",
          "[retexture][video]") {
  auto& ctx = testContext();
  GlobalScene s;
  // Four vertices of a 2 x 2 block pushed the same way over frames 8..31 (past frame 19/20,
  // where the nearest key frame, so the reference area, changes), one more pushed the other way.
  for (int t = 8; t < 32; ++t) {
    for (int v : {s.grid.at(2, 1), s.grid.at(3, 1), s.grid.at(2, 2), s.grid.at(3, 2)}) s.tracked.at(v, t) += cv::Vec2f(8, 9);
    s.tracked.at(s.grid.at(5, 3), t) += cv::Vec2f(-10, -9);
  }
  rt::GlobalOptimizeReport r;
  const Trajectories x = rt::globalOptimize(ctx, s.tracked, s.grid.triangles, s.keys, {}, {}, &r);
  CAPTURE(r.flipped_tracked, r.flipped_before, r.flipped_after, r.perturbed_frames, r.perturbed_samples);
  REQUIRE(r.flipped_before > 0);
  CHECK(r.flipped_after == 0);  // with area_margin = 1 one flip is left (a start carried from the frame before)
  for (int t = 0; t < s.frames; ++t) {
    CAPTURE(t);
    CHECK(flippedTriangles(s.frame(x, t), s.grid.triangles) == 0);
  }
}

TEST_CASE("video global optimize: corrections are applied, fixed and spread to the key frames", "[retexture][video]") {
  auto& ctx = testContext();
  GlobalScene s;
  const int v = s.grid.at(2, 2);
  // Drift that grows from key frame 0 to frame 20 (6 px) and shrinks to key frame 39.
  for (int t = 1; t < 39; ++t) {
    const float d = t <= 20 ? 0.3f * float(t) : 0.3f * 20.0f * float(39 - t) / 19.0f;
    s.tracked.at(v, t) += cv::Vec2f(d, -0.5f * d);
  }
  const cv::Vec2f truth20 = s.truth.at(v, 20);
  const std::vector<rt::TrajectoryCorrection> corr{{20, v, cv::Point2f(truth20[0], truth20[1])}};
  rt::GlobalOptimizeOptions o;
  rt::GlobalOptimizeReport r;
  const Trajectories x = rt::globalOptimize(ctx, s.tracked, s.grid.triangles, s.keys, corr, o, &r);
  CHECK(r.corrections == 1);
  CHECK(r.corrected_samples == 38);  // frames 1..38 (0 and 39 are the key frames' zero offset)
  CHECK(x.at(v, 20) == truth20);      // the hand position exactly
  double worst = 0, worst_raw = 0;
  for (int t = 0; t < s.frames; ++t) {
    worst = std::max(worst, double(cv::norm(x.at(v, t) - s.truth.at(v, t))));
    worst_raw = std::max(worst_raw, double(cv::norm(s.tracked.at(v, t) - s.truth.at(v, t))));
  }
  CAPTURE(worst, worst_raw);
  CHECK(worst_raw > 6.0);
  CHECK(worst < 1.2);

  // Without propagation only the sample moves (and stays fixed); its neighbours keep their drift.
  o.propagate_corrections = false;
  const Trajectories y = rt::globalOptimize(ctx, s.tracked, s.grid.triangles, s.keys, corr, o, &r);
  CHECK(r.corrected_samples == 1);
  CHECK(y.at(v, 20) == truth20);
  CHECK(cv::norm(y.at(v, 15) - s.truth.at(v, 15)) > 3.0);
}

TEST_CASE("video global and local optimize: empty and one-frame inputs", "[retexture][video]") {
  auto& ctx = testContext();
  rt::GlobalOptimizeReport r;
  const Trajectories empty = rt::globalOptimize(ctx, Trajectories(0, 5), {}, {0}, {}, {}, &r);
  CHECK(empty.points == 0);
  CHECK(r.flipped_after == 0);
  Trajectories one(3, 1);
  one.at(0, 0) = {0, 0};
  one.at(1, 0) = {10, 0};
  one.at(2, 0) = {0, 10};
  const Trajectories o = rt::globalOptimize(ctx, one, {{0, 1, 2}}, {}, {{0, 2, {1, 11}}}, {}, &r);
  CHECK(o.at(2, 0) == cv::Vec2f(1, 11));
  CHECK(o.at(0, 0) == one.at(0, 0));
  Trajectories never(2, 4);
  never.first = {0, 3};
  never.last = {3, 2};  // point 1 is never valid
  never.at(1, 0) = {NAN, NAN};
  const Trajectories nv = rt::globalOptimize(ctx, never, {}, {0}, {}, {}, &r);
  CHECK(std::isnan(nv.at(1, 0)[0]));

  std::vector<video::TrackedPoint> none;
  const cv::Mat img(4, 4, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  const rt::LocalOptimizeReport lr = rt::localOptimize(img, {}, {}, img, none, {}, {}, 1);
  CHECK(lr.unstable == 0);
  // A point outside this frame's mesh (no key position) is left alone and not counted.
  std::vector<video::TrackedPoint> one_pt{{0, {1, 1}}};
  one_pt[0].valid = false;
  const rt::LocalOptimizeReport lr2 =
      rt::localOptimize(img, {cv::Point2f(NAN, NAN)}, {cv::Point2f(1, 1)}, img, one_pt, {}, {}, 1);
  CHECK(lr2.unstable == 0);
  CHECK_FALSE(one_pt[0].valid);
}

TEST_CASE("video global optimize: bad input and options are rejected naming the field", "[retexture][video]") {
  auto& ctx = testContext();
  GlobalScene s;
  const rt::GlobalOptimizeOptions o;
  auto subjectOf = [&](const Trajectories& t, const std::vector<cv::Vec3i>& tris, const std::vector<int>& keys,
                       const std::vector<rt::TrajectoryCorrection>& c, const rt::GlobalOptimizeOptions& opt) {
    try {
      (void)rt::globalOptimize(ctx, t, tris, keys, c, opt);
    } catch (const InvalidInput& e) {
      return e.subject();
    }
    return std::string("accepted");
  };
  const auto& tris = s.grid.triangles;
  CHECK(subjectOf(s.tracked, tris, {0, 40}, {}, o) == "key_frames");
  CHECK(subjectOf(s.tracked, tris, {-1}, {}, o) == "key_frames");
  CHECK(subjectOf(s.tracked, tris, s.keys, {{40, 0, {1, 1}}}, o) == "corrections");
  CHECK(subjectOf(s.tracked, tris, s.keys, {{3, s.grid.size(), {1, 1}}}, o) == "corrections");
  CHECK(subjectOf(s.tracked, tris, s.keys, {{3, 1, {1, 1}}, {3, 1, {2, 2}}}, o) == "corrections");
  CHECK(subjectOf(s.tracked, tris, s.keys, {{3, 1, {NAN, 1}}}, o) == "corrections");
  Trajectories partial = s.tracked;
  partial.first[1] = 5;
  CHECK(subjectOf(partial, tris, s.keys, {{3, 1, {1, 1}}}, o) == "corrections");  // outside its span
  auto bad_tris = tris;
  bad_tris.push_back({0, 1, -1});
  CHECK(subjectOf(s.tracked, bad_tris, s.keys, {}, o) == "triangles");
  Trajectories broken = s.tracked;
  broken.positions.pop_back();
  CHECK(subjectOf(broken, tris, s.keys, {}, o) == "positions");

  auto expectArg = [&](auto mutate, const std::string& field) {
    rt::GlobalOptimizeOptions g;
    mutate(g);
    CAPTURE(field);
    CHECK(subjectOf(s.tracked, tris, s.keys, {}, g) == field);
    CHECK_THROWS_AS(g.check(), InvalidArgument);
  };
  expectArg([](auto& g) { g.min_sigma = 0; }, "min_sigma");
  expectArg([](auto& g) { g.min_area_ratio = -0.1f; }, "min_area_ratio");
  expectArg([](auto& g) { g.area_margin = 0.5f; }, "area_margin");
  expectArg([](auto& g) { g.grow_rounds = -1; }, "grow_rounds");
  expectArg([](auto& g) { g.perturb_iterations = 0; }, "perturb_iterations");
  expectArg([](auto& g) { g.perturb_tolerance = 0; }, "perturb_tolerance");
  expectArg([](auto& g) { g.smooth.radius = 0; }, "radius");  // the smoothing's own check
}

}  // namespace retex::test
