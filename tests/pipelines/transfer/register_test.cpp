// Stage 3: SIFT + E_r registration of rectified patches, success test, pruned pair search.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/image.h"
#include "pipelines/transfer/register.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

cv::Mat loadTexture(const fs::path& data, const char* name) {
  return io::readImage(data / "textures" / name, {.channels = 3});
}

struct Crop {
  cv::Mat image, mask;
  cv::Matx23d to_texture;  // crop pixel -> texture pixel
};

// A size x size crop of `tex` rotated by `degrees` about its centre, centred at `at`
// (texture pixels), times `gain` (a shading change).
Crop cropOf(const cv::Mat& tex, cv::Point2d at, double degrees, int size, float gain = 1.0f) {
  const double r = degrees * CV_PI / 180, c = std::cos(r), s = std::sin(r);
  const double h = (size - 1) / 2.0;
  Crop out;
  out.to_texture = cv::Matx23d(c, -s, at.x - (c * h - s * h), s, c, at.y - (s * h + c * h));
  cv::warpAffine(tex, out.image, out.to_texture, cv::Size(size, size), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REFLECT);
  out.image *= gain;
  out.mask = cv::Mat(size, size, CV_8UC1, cv::Scalar(255));
  return out;
}

cv::Matx33d homog(const cv::Matx23d& m) {
  return cv::Matx33d(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), 0, 0, 1);
}

// True b -> a transform: a^-1 o b (both map crop pixels to texture pixels).
cv::Matx23d truth(const Crop& a, const Crop& b) {
  const cv::Matx33d m = homog(a.to_texture).inv() * homog(b.to_texture);
  return cv::Matx23d(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2));
}

double pointError(const cv::Matx23d& T, const cv::Matx23d& G, cv::Point2d p) {
  const cv::Point2d q(T(0, 0) * p.x + T(0, 1) * p.y + T(0, 2), T(1, 0) * p.x + T(1, 1) * p.y + T(1, 2));
  const cv::Point2d g(G(0, 0) * p.x + G(0, 1) * p.y + G(0, 2), G(1, 0) * p.x + G(1, 1) * p.y + G(1, 2));
  return std::hypot(q.x - g.x, q.y - g.y);
}

}  // namespace

TEST_CASE("two crops of the same real texture register to their known rigid transform", "[pipeline][data]") {
  RETEX_REQUIRE_DATA(data, "textures/qt3d_walnut_512.png");
  for (const char* name : {"qt3d_walnut_512.png", "skimage_brick.png", "blender_archimesh_fabric_diffuse.png"}) {
    const cv::Mat tex = loadTexture(data, name);
    for (double angle : {0.0, 23.0, -70.0}) {
      const Crop a = cropOf(tex, {250, 250}, 0, 140);
      const Crop b = cropOf(tex, {272, 238}, angle, 120, 0.7f);  // darker: shading ratio 1 / 0.7
      const transfer::PreparedPatch pa = transfer::preparePatch(a.image, a.mask);
      const transfer::PreparedPatch pb = transfer::preparePatch(b.image, b.mask);
      const transfer::Registration r = transfer::registerPair(pa, pb);
      const cv::Matx23d g = truth(a, b);
      const double err = pointError(r.transform, g, {59.5, 59.5});
      const double corner_err = pointError(r.transform, g, {0, 0});
      const double angle_err = std::abs(r.angle_degrees - angle);
      CAPTURE(name, angle, r.angle_degrees, err, corner_err, r.energy, r.overlap, r.agreeing, r.shading_ratio, r.trials,
              pa.keypoints.size(), pb.keypoints.size());
      CHECK(err < 2.0);
      CHECK(corner_err < 3.0);
      CHECK(angle_err < 2.0);
      CHECK(r.success);
      CHECK(r.shading_ratio == Approx(1 / 0.7).epsilon(0.05));
      CHECK(r.trials <= transfer::RegistrationOptions{}.max_trials + 2);
    }
  }
}

TEST_CASE("crops of different textures are rejected", "[pipeline][data]") {
  RETEX_REQUIRE_DATA(data, "textures/qt3d_walnut_512.png");
  const char* names[] = {"qt3d_walnut_512.png", "skimage_brick.png", "blender_archimesh_fabric_diffuse.png",
                         "qt3d_ceramic_diamond_512.png"};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      if (i == j) continue;
      const Crop a = cropOf(loadTexture(data, names[i]), {250, 250}, 0, 140);
      const Crop b = cropOf(loadTexture(data, names[j]), {250, 250}, 15, 120);
      const transfer::Registration r =
          transfer::registerPair(transfer::preparePatch(a.image, a.mask), transfer::preparePatch(b.image, b.mask));
      CAPTURE(names[i], names[j], r.energy, r.overlap, r.agreeing, r.shading_ratio);
      CHECK_FALSE(r.success);
    }
}

TEST_CASE("registerPatches prunes pairs by descriptor votes and finds the same-texture pairs", "[pipeline][data]") {
  RETEX_REQUIRE_DATA(data, "textures/qt3d_walnut_512.png");
  const cv::Mat wood = loadTexture(data, "qt3d_walnut_512.png"), brick = loadTexture(data, "skimage_brick.png");
  std::vector<transfer::PreparedPatch> patches;
  std::vector<int> kind;
  for (int k = 0; k < 6; ++k) {
    const bool is_wood = k % 2 == 0;
    const Crop c = cropOf(is_wood ? wood : brick, {230.0 + 9 * k, 240.0 - 7 * k}, 12.0 * k, 100);
    patches.push_back(transfer::preparePatch(c.image, c.mask));
    kind.push_back(is_wood);
  }
  transfer::RegistrationOptions opt;
  opt.max_partners = 3;  // 6 patches > max_partners + 1: the vote pruning is active
  const transfer::RegistrationGraph g = transfer::registerPatches(patches, opt);
  CAPTURE(g.candidate_pairs, g.tried_pairs, g.successes);
  CHECK(g.candidate_pairs == 15);
  CHECK(g.tried_pairs < 15);
  CHECK(g.successes >= 2);
  for (const transfer::Registration& r : g.pairs) {
    CAPTURE(r.a, r.b, r.agreeing);
    if (r.success) CHECK(kind[r.a] == kind[r.b]);
  }
}

TEST_CASE("registration options and inputs are checked", "[pipeline]") {
  transfer::RegistrationOptions bad;
  bad.edge_blur = 14;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  cv::Mat img(10, 10, CV_32FC3, cv::Scalar::all(0.5)), mask(9, 10, CV_8UC1, cv::Scalar(255));
  CHECK_THROWS_AS(transfer::preparePatch(img, mask), InvalidInput);
  // Featureless patches: no candidate, no success.
  const transfer::PreparedPatch flat = transfer::preparePatch(img, cv::Mat(10, 10, CV_8UC1, cv::Scalar(255)));
  const transfer::Registration r = transfer::registerPair(flat, flat);
  CHECK_FALSE(r.success);
  CHECK(std::isinf(r.energy));
}

}  // namespace retex::test
