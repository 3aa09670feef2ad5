// The texture-recovery measure (vision/texture_recovery.h) validated on the true textures
// themselves (issue 17, item 3): a true texture turned and magnified by known amounts with
// cv::warpAffine (independently of the measure's own truthImage) must be measured at that
// rotation (within 2°, modulo the texture's symmetry) and scale (within 3%).
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/image.h"
#include "support/test_support.h"
#include "vision/texture_recovery.h"

namespace retex::test {

namespace {

// The tileable native texture `tex` (CV_32FC3) seen in a frame where one frame texel is `k`
// native texels, turned counter-clockwise on screen (x right, y down) by `deg` and
// magnified by `f`, n×n, centred on native (cx, cy): output pixel p maps to native
// k R_degᵀ (p - c) / f + (cx, cy), read from a 5×5 tiling low-passed to the frame's resolution.
cv::Mat warpedTruth(const cv::Mat& tex, double k, double deg, double f, int n, double cx = 0.37, double cy = 0.61) {
  cv::Mat tiled;
  cv::repeat(tex, 5, 5, tiled);
  const double eff = k / f;  // native texels per output pixel
  if (eff > 1.5) cv::GaussianBlur(tiled, tiled, cv::Size(), 0.45 * eff, 0.45 * eff);
  const double a = deg * CV_PI / 180, c = std::cos(a), s = std::sin(a);
  // p -> native: A (p - n/2) + o, A = (k / f) R_degᵀ, R_deg = [c s; -s c] the counter-clockwise turn on
  // screen (it takes (1, 0) to (c, -s), up and right for deg > 0).
  const cv::Matx22d A = cv::Matx22d(c, -s, s, c) * eff;
  const cv::Vec2d o(2.0 * tex.cols + cx * tex.cols, 2.0 * tex.rows + cy * tex.rows);
  const cv::Vec2d off = o - A * cv::Vec2d(n / 2.0, n / 2.0);
  const cv::Matx23d M(A(0, 0), A(0, 1), off[0], A(1, 0), A(1, 1), off[1]);
  cv::Mat out;
  cv::warpAffine(tiled, out, M, {n, n}, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  return out;
}

// The signed difference a - b wrapped to (-m/2, m/2].
double wrapDiff(double a, double b, double m) {
  double d = std::fmod(a - b, m);
  if (d > m / 2) d -= m;
  if (d <= -m / 2) d += m;
  return d;
}

struct Case {
  std::string file;
  double k;         // native texels per frame texel
  bool oriented;    // the texture has an orientation to recover (false: an isotropic, stochastic one)
};

}  // namespace

TEST_CASE("texture recovery: the measure recovers known rotations and scales of the true regular textures", "[vision][data]") {
  const auto d = dataDir();
  if (!d || !fs::exists(*d / "textures" / "gimp_parque1.png")) {
    WARN("skipped: ../shared/data/textures is absent");
    return;
  }
  // k as on the scenes (true texels per unit / the transfer's density): lack_diamond's octagons
  // at 34.6 frame texels, stefan_parquet's tile at 25, torsby_brick's bricks; the period must
  // be found by a 256² crop whose lags reach 85 (RecoveryOptions::acf_crop; with a 96² crop's
  // R = 32 the octagons' period lies outside the compared lags).
  const std::vector<Case> cases = {
      {"gimp_parque1.png", 2.5, true},            // parquet, basket weave (stefan_parquet)
      {"gimp_brick.png", 2.0, true},              // stone brick bond (holdout_stefan_brick)
      {"skimage_brick.png", 3.5, true},           // a brick wall photo, not tileable (torsby_brick)
      {"qt3d_ceramic_diamond_512.png", 1.85, true},  // octagon tiles with diamonds (lack_diamond)
      {"blender_archimesh_fabric_diffuse.png", 3.0, true},  // basket-woven fabric
      {"gimp_java.png", 2.0, false},              // coffee beans (rolling_java): stochastic, no orientation
  };
  const std::vector<std::pair<double, double>> transforms = {{0, 1}, {12, 1.25}, {30, 0.8}, {45, 1}, {-40, 1.15}};
  const int n = 288, crop = 256, R = crop / 3;
  for (const Case& c : cases) {
    const cv::Mat tex = io::readImage(*d / "textures" / c.file, {3, false});
    const vision::TruthFrame truth = vision::truthAtDensity(tex, c.k, 1.0);
    const double sym = vision::truthSymmetryDeg(truth, R);
    for (const auto& [deg, f] : transforms) {
      const cv::Mat img = warpedTruth(tex, c.k, deg, f, n);
      const cv::Mat centre = img(cv::Rect((n - crop) / 2, (n - crop) / 2, crop, crop)).clone();
      double match = 0;
      const cv::Vec2d r = vision::autocorrelationSimilarity(centre, truth, R, 0.5, 2.0, &match);
      const double err = wrapDiff(r[1], deg, sym);
      CAPTURE(c.file, deg, f, r[0], r[1], sym, err, match);
      CHECK(std::abs(r[0] / f - 1) < 0.03);
      if (c.oriented) CHECK(std::abs(err) < 2.0);
    }
  }
}

TEST_CASE("texture recovery: the box-projected truth follows Blender's axes on every side", "[vision]") {
  const cv::Mat tex(8, 8, CV_32FC3, cv::Scalar::all(0.5));
  const double k = 2.0;  // 2 native texels per frame texel
  // A front face (normal -y), up z: u = x, v = z, the frame's right is +x, so J = k I.
  const vision::TruthFrame front = vision::boxProjectedTruth(tex, 2.0, 1.0, {0, -1, 0}, {0, 0, 1});
  CHECK(front.J(0, 0) == Approx(k));
  CHECK(front.J(1, 1) == Approx(k));
  CHECK(front.J(0, 1) == Approx(0).margin(1e-12));
  // A table top (normal +z) in the UV charts' frame there (up = forward = -y: right -x,
  // down +y): Blender maps (u, v) = (-y, x), so a frame step right (-x) is a native step
  // along the rows (v) and a step down (+y) one along the columns (u): J is a quarter turn
  // (det > 0: unmirrored), not the identity the (x, y) mapping gave before.
  const vision::TruthFrame top = vision::boxProjectedTruth(tex, 2.0, 1.0, {0, 0, 1}, {0, -1, 0});
  CAPTURE(top.J(0, 0), top.J(0, 1), top.J(1, 0), top.J(1, 1));
  CHECK(top.J(0, 0) == Approx(0).margin(1e-9));
  CHECK(top.J(1, 1) == Approx(0).margin(1e-9));
  CHECK(std::abs(top.J(0, 1)) == Approx(k));
  CHECK(std::abs(top.J(1, 0)) == Approx(k));
  CHECK(top.J(0, 0) * top.J(1, 1) - top.J(0, 1) * top.J(1, 0) > 0);
  // Every side is unmirrored seen from outside (det J > 0).
  for (const cv::Vec3d& nrm : {cv::Vec3d(1, 0, 0), cv::Vec3d(-1, 0, 0), cv::Vec3d(0, 1, 0), cv::Vec3d(0, -1, 0)}) {
    const vision::TruthFrame t = vision::boxProjectedTruth(tex, 2.0, 1.0, nrm, {0, 0, 1});
    CAPTURE(nrm);
    CHECK(t.J(0, 0) * t.J(1, 1) - t.J(0, 1) * t.J(1, 0) == Approx(k * k));
  }
  const vision::TruthFrame bottom = vision::boxProjectedTruth(tex, 2.0, 1.0, {0, 0, -1}, {0, -1, 0});
  CHECK(bottom.J(0, 0) * bottom.J(1, 1) - bottom.J(0, 1) * bottom.J(1, 0) == Approx(k * k));
  CHECK_THROWS_AS(vision::boxProjectedTruth(tex, 2.0, 1.0, {0, 0, 1}, {0, 0, 1}), InvalidInput);
}

TEST_CASE("texture recovery: the autocorrelation crop option is checked", "[vision]") {
  vision::RecoveryOptions o;
  o.acf_crop = -1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o.acf_crop = 0;
  CHECK_NOTHROW(o.check());
}

}  // namespace retex::test

namespace retex::test {

TEST_CASE("texture recovery: the octagon tiles are symmetric under a quarter turn in every frame", "[vision][data]") {
  const auto d = dataDir();
  if (!d || !fs::exists(*d / "textures" / "qt3d_ceramic_diamond_512.png")) {
    WARN("skipped: ../shared/data/textures is absent");
    return;
  }
  const cv::Mat tex = io::readImage(*d / "textures" / "qt3d_ceramic_diamond_512.png", {3, false});
  // lack_diamond's top: 700 true texels per unit at the transfer's 378.6, in the charts' frame of a table top.
  for (int R : {32, 85}) {
    CAPTURE(R);
    CHECK(vision::truthSymmetryDeg(vision::truthAtDensity(tex, 700, 378.644), R) == 90);
    CHECK(vision::truthSymmetryDeg(vision::boxProjectedTruth(tex, 700, 378.644, {0, 0, 1}, {0, -1, 0}), R) == 90);
    CHECK(vision::truthSymmetryDeg(vision::boxProjectedTruth(tex, 700, 378.644, {0, -1, 0}, {0, 0, 1}), R) == 90);
  }
}

}  // namespace retex::test
