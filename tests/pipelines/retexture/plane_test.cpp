// Planes in perspective (issue 22 item 13): a quad on a plane -> the exact homography field.
// Ground truth: synthetic pinhole views of a textured rectangle (every pixel's true surface
// coordinates known), and the graffiti wall of ../shared/data/flow (graf1 -> graf3 with the
// true homography H1to3p).
#include <cmath>
#include <iostream>

#include <catch2/catch.hpp>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/image.h"
#include "pipelines/retexture/retexture.h"
#include "scenes.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

namespace rt = retexture;

cv::Matx33d rotX(double deg) {
  const double a = deg * CV_PI / 180, c = std::cos(a), s = std::sin(a);
  return {1, 0, 0, 0, c, -s, 0, s, c};
}
cv::Matx33d rotY(double deg) {
  const double a = deg * CV_PI / 180, c = std::cos(a), s = std::sin(a);
  return {c, 0, s, 0, 1, 0, -s, 0, c};
}

// A pinhole camera (square pixels, principal point at the image centre) looking at an A × B
// rectangle of a plane: plane point (s, t) -> X = R (s - A/2, t - B/2, 0) + T.
struct PlaneView {
  cv::Size size{320, 240};
  double f = 420;
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d T{0, 0, 8};
  double A = 4, B = 3;

  cv::Point2d centre() const { return {(size.width - 1) / 2.0, (size.height - 1) / 2.0}; }
  cv::Point2d project(double s, double t) const {
    const cv::Vec3d X = R * cv::Vec3d(s - A / 2, t - B / 2, 0) + T;
    return {f * X[0] / X[2] + centre().x, f * X[1] / X[2] + centre().y};
  }
  std::array<cv::Point2d, 4> quad() const { return {project(0, 0), project(A, 0), project(A, B), project(0, B)}; }
  // The plane coordinates seen at pixel p (false when the ray misses the plane's front).
  bool surfaceAt(const cv::Point2d& p, cv::Point2d& st, double* grazing = nullptr) const {
    const cv::Vec3d d((p.x - centre().x) / f, (p.y - centre().y) / f, 1.0);
    const cv::Vec3d nw = R * cv::Vec3d(0, 0, 1);
    const double den = nw.dot(d);
    if (grazing) *grazing = std::abs(den) / cv::norm(d);
    if (std::abs(den) < 1e-12) return false;
    const double lambda = nw.dot(T) / den;
    if (lambda <= 0) return false;
    const cv::Vec3d local = R.t() * (lambda * d - T);
    st = {local[0] + A / 2, local[1] + B / 2};
    return true;
  }
  // The camera-frame normal facing the camera.
  cv::Vec3d facingNormal() const {
    cv::Vec3d n = R * cv::Vec3d(0, 0, 1);
    return n.dot(T) > 0 ? -n : n;
  }
  // A checkerboard with a smooth shading ramp on the plane (background grey), CV_32FC3.
  cv::Mat render() const {
    cv::Mat img(size, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        cv::Point2d st;
        if (!surfaceAt({double(x), double(y)}, st) || st.x < -A || st.y < -B || st.x > 2 * A || st.y > 2 * B) continue;
        const bool dark = (int(std::floor(st.x * 2)) + int(std::floor(st.y * 2))) % 2 != 0;
        const float v = dark ? 0.25f : 0.8f;
        img.at<cv::Vec3f>(y, x) = {v, v * 0.9f, v * 0.7f};
      }
    return img;
  }
  // True plane coordinates over `mask` (NaN elsewhere), CV_32FC2.
  cv::Mat truth(const cv::Mat& mask) const {
    cv::Mat t(size, CV_32FC2, cv::Scalar(NAN, NAN));
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        cv::Point2d st;
        if (mask.at<unsigned char>(y, x) && surfaceAt({double(x), double(y)}, st))
          t.at<cv::Vec2f>(y, x) = {float(st.x), float(st.y)};
      }
    return t;
  }
};

// Largest |field - k truth| over `mask` relative to k·size, k fitted by least squares (the two
// share origin and axes: corner 0, u along edge 0-1).
double maxScaledError(const cv::Mat& field, const cv::Mat& truth, const cv::Mat& mask, double size, double* k_out = nullptr) {
  double num = 0, den = 0;
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<unsigned char>(y, x)) continue;
      const cv::Vec2f f = field.at<cv::Vec2f>(y, x), t = truth.at<cv::Vec2f>(y, x);
      num += double(f[0]) * t[0] + double(f[1]) * t[1];
      den += double(t[0]) * t[0] + double(t[1]) * t[1];
    }
  const double k = num / den;
  if (k_out) *k_out = k;
  double worst = 0;
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<unsigned char>(y, x)) continue;
      const cv::Vec2f f = field.at<cv::Vec2f>(y, x), t = truth.at<cv::Vec2f>(y, x);
      if (!std::isfinite(f[0]) || !std::isfinite(f[1])) return INFINITY;
      worst = std::max(worst, std::hypot(f[0] - k * t[0], f[1] - k * t[1]));
    }
  return worst / (k * size);
}

// The smaller singular value of the field's Jacobian at p (central differences of planeUv).
double smallestStretch(const rt::PlaneMapping& plane, const cv::Point2d& p) {
  const double h = 1e-3;
  const cv::Point2d ux = (rt::planeUv(plane, p + cv::Point2d(h, 0)) - rt::planeUv(plane, p - cv::Point2d(h, 0))) / (2 * h);
  const cv::Point2d uy = (rt::planeUv(plane, p + cv::Point2d(0, h)) - rt::planeUv(plane, p - cv::Point2d(0, h))) / (2 * h);
  cv::Mat sv;
  cv::SVD::compute(cv::Mat(cv::Matx22d(ux.x, uy.x, ux.y, uy.y)), sv, cv::SVD::NO_UV);
  return sv.at<double>(1);
}

rt::PlaneQuadOptions quadOf(const std::array<cv::Point2d, 4>& q) {
  rt::PlaneQuadOptions o;
  o.corners = q;
  return o;
}

}  // namespace

TEST_CASE("A rectangle on a plane in general position gives the exact homography, focal length and aspect", "[pipeline]") {
  PlaneView view;
  view.R = rotY(25) * rotX(-50);
  const auto q = view.quad();
  const rt::PlaneMapping plane = rt::planeFromQuad(quadOf(q), view.size, "--quad");
  CHECK(plane.focal_source == "vanishing points");
  CHECK(plane.focal == Approx(view.f).epsilon(1e-6));
  CHECK(plane.aspect_source == "view");
  CHECK(plane.aspect == Approx(view.A / view.B).epsilon(1e-6));
  CHECK(plane.normal.dot(view.facingNormal()) > 1 - 1e-9);
  CHECK(plane.normal[2] < 0);
  CHECK(plane.tilt_deg > 40);
  // The texture unit: one texture pixel per image pixel along the least-stretched direction at
  // the corners' centroid; the rectangle's size in texture pixels matches the field.
  CHECK(smallestStretch(plane, (q[0] + q[1] + q[2] + q[3]) / 4) == Approx(1).epsilon(1e-4));
  const cv::Point2d far = rt::planeUv(plane, q[2]);
  CHECK(far.x == Approx(plane.texture_size.width).epsilon(1e-6));
  CHECK(far.y == Approx(plane.texture_size.height).epsilon(1e-6));

  const cv::Mat roi = rt::quadMask(q, view.size);
  REQUIRE(cv::countNonZero(roi) > 5000);
  const cv::Mat field = rt::planeField(plane, roi);
  double k = 0;
  const double error = maxScaledError(field, view.truth(roi), roi, view.A, &k);
  CAPTURE(k, plane.focal, plane.aspect);
  CHECK(error < 1e-5);  // float32 rounding only
  CHECK(k * view.B == Approx(plane.texture_size.height).epsilon(1e-5));
}

TEST_CASE("A floor seen with one vanishing point: the focal length is not observable, given it is exact", "[pipeline]") {
  PlaneView view;
  view.R = rotX(-80);     // receding upward: the rectangle's top and bottom stay horizontal in the image
  view.T = {0, 1.5, 8};
  const auto q = view.quad();
  const rt::PlaneMapping guessed = rt::planeFromQuad(quadOf(q), view.size, "--quad");
  CHECK(guessed.focal_source == "default");
  CHECK(guessed.focal == Approx(1.2 * 320));
  rt::PlaneQuadOptions given = quadOf(q);
  given.focal = view.f;
  const rt::PlaneMapping exact = rt::planeFromQuad(given, view.size, "--quad");
  CHECK(exact.focal_source == "given");
  CHECK(exact.aspect == Approx(view.A / view.B).epsilon(1e-6));
  CHECK(exact.normal.dot(view.facingNormal()) > 1 - 1e-9);
  // The guessed focal length still gives a projective field that is right up to the aspect.
  CAPTURE(guessed.aspect, exact.aspect);
  CHECK(std::abs(guessed.aspect / exact.aspect - 1) < 0.3);

  // Over the whole image the plane ends at its horizon: NaN above it, its coordinates below.
  const cv::Mat all(view.size, CV_8UC1, cv::Scalar(255));
  const cv::Mat field = rt::planeField(exact, all);
  double k = 0;
  const cv::Mat roi = rt::quadMask(q, view.size);
  CHECK(maxScaledError(rt::planeField(exact, roi), view.truth(roi), roi, view.A, &k) < 1e-5);
  int wrong = 0, beyond = 0;
  for (int y = 0; y < view.size.height; ++y)
    for (int x = 0; x < view.size.width; ++x) {
      cv::Point2d st;
      double grazing = 0;
      const bool hit = view.surfaceAt({double(x), double(y)}, st, &grazing);
      if (grazing < 1e-2) continue;  // within a pixel or so of the horizon
      const cv::Vec2f f = field.at<cv::Vec2f>(y, x);
      beyond += !hit;
      if (hit != std::isfinite(f[0])) ++wrong;
      else if (hit && std::hypot(f[0] - k * st.x, f[1] - k * st.y) > 1e-3 * k * std::max(1.0, cv::norm(st)))
        ++wrong;
    }
  CHECK(beyond > 1000);  // the horizon is inside the image
  CHECK(wrong == 0);
}

TEST_CASE("A fronto-parallel rectangle maps pixels one to one", "[pipeline]") {
  const std::array<cv::Point2d, 4> q{cv::Point2d(10, 20), {110, 20}, {110, 80}, {10, 80}};
  const rt::PlaneMapping plane = rt::planeFromQuad(quadOf(q), {128, 96}, "--quad");
  CHECK(plane.aspect == Approx(100.0 / 60.0));
  CHECK(plane.tilt_deg == Approx(0).margin(1e-9));
  CHECK(plane.normal[2] == Approx(-1));
  CHECK(plane.texture_size.width == Approx(100));
  const cv::Mat roi = rt::quadMask(q, {128, 96});
  CHECK(cv::countNonZero(roi) == 101 * 61);
  const cv::Mat field = rt::planeField(plane, roi);
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 128; ++x) {
      const cv::Vec2f f = field.at<cv::Vec2f>(y, x);
      if (!roi.at<unsigned char>(y, x)) {
        CHECK(std::isnan(f[0]));
        continue;
      }
      CHECK(f[0] == Approx(x - 10).margin(1e-4));
      CHECK(f[1] == Approx(y - 20).margin(1e-4));
    }
  // A counter-clockwise order mirrors the texture: u still runs from corner 0 to corner 1.
  const std::array<cv::Point2d, 4> ccw{q[0], q[3], q[2], q[1]};
  const rt::PlaneMapping mirrored = rt::planeFromQuad(quadOf(ccw), {128, 96}, "--quad");
  const cv::Point2d uv = rt::planeUv(mirrored, {10, 50});
  CHECK(uv.x == Approx(30).margin(1e-6));
  CHECK(uv.y == Approx(0).margin(1e-6));
}

TEST_CASE("Bad quads and quad text are refused naming the flag", "[pipeline]") {
  auto refuses = [](const std::array<cv::Point2d, 4>& q, const std::string& what) {
    CAPTURE(what);
    try {
      (void)rt::planeFromQuad(quadOf(q), {100, 100}, "--quad");
      FAIL("accepted");
    } catch (const InvalidInput& e) {
      CHECK(e.subject() == "--quad");
      CHECK_THAT(e.message(), Catch::Contains(what));
    }
  };
  refuses({cv::Point2d(0, 0), {60, 50}, {60, 0}, {0, 40}}, "not convex");  // a bow-tie
  refuses({cv::Point2d(0, 0), {10, 10}, {20, 20}, {30, 30}}, "area");      // collinear
  refuses({cv::Point2d(0, 0), {40, 0}, {40, 0}, {0, 40}}, "coincide");
  refuses({cv::Point2d(0, 0), {1, 0}, {1, 1}, {0, 1}}, "area");            // 1 px²
  for (const std::string text : {"1,2,3,4,5,6,7", "1,2,3,4,5,6,7,8,9", "a,2,3,4,5,6,7,8", "1,2,3,4,5,6,7,nan",
                                 "1,2,3,4,5,6,7,inf", "1,2,3,4,5,6,7,8x", "", "1e9,0,1,0,1,1,0,1"}) {
    CAPTURE(text);
    CHECK_THROWS_AS(rt::parseQuad(text, "--quad"), InvalidInput);
  }
  const auto q = rt::parseQuad("1.5,2,30,2,30,40,1.5,40", "--quad");
  CHECK(q[0] == cv::Point2d(1.5, 2));
  CHECK(q[2] == cv::Point2d(30, 40));
  rt::PlaneQuadOptions o = quadOf(q);
  o.aspect = -1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o.aspect = 0;
  o.focal = -5;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

TEST_CASE("computeUvField with a quad: the plane's normals, its homography at mesh nodes and pixels, against shape from shading",
          "[pipeline]") {
  PlaneView view;
  view.R = rotY(25) * rotX(-50);
  const auto q = view.quad();
  const cv::Mat image = view.render();
  const cv::Mat roi = rt::quadMask(q, view.size);
  rt::RetextureOptions options;
  options.quad = quadOf(q);
  int stages = 0;
  options.on_stage = [&stages] { ++stages; };
  auto& ctx = testContext();
  const rt::UvFieldResult r = rt::computeUvField(ctx, image, roi, {}, options, "--quad");
  CHECK(stages == rt::uvFieldStages(options.refine));
  REQUIRE(r.plane);
  CHECK(r.poisson.solver == "homography");
  CHECK(r.parameterize.flipped == 0);
  CHECK(r.coverage == Approx(1));
  REQUIRE(r.mesh_uv.size() == r.mesh.vertices.size());
  REQUIRE(r.mesh.triangles.size() > 20);
  for (size_t i = 0; i < r.mesh.vertices.size(); ++i) {
    const cv::Point2d uv = rt::planeUv(*r.plane, r.mesh.vertices[i]);
    CHECK(r.mesh_uv[i].x == Approx(uv.x));
    CHECK(r.mesh_uv[i].y == Approx(uv.y));
  }
  const cv::Vec3f n = r.normals.at<cv::Vec3f>(int(q[0].y + q[2].y) / 2, int(q[0].x + q[2].x) / 2);
  CHECK(cv::Vec3d(n).dot(view.facingNormal()) > 1 - 1e-6);
  const cv::Mat truth = view.truth(roi);
  const double quad_error = maxScaledError(r.field, truth, roi, view.A);
  CHECK(quad_error < 1e-5);

  // Shape from shading sees a uniformly lit plane as fronto-parallel: the best similarity
  // leaves an error of several percent of the rectangle (the perspective it cannot see).
  rt::RetextureOptions sfs;
  const rt::UvFieldResult baseline = rt::computeUvField(ctx, image, roi, {}, sfs, "--mask");
  const Similarity s_sfs = fitSimilarity(baseline.field, truth, roi);
  const Similarity s_quad = fitSimilarity(r.field, truth, roi);
  std::cout << "plane 50/25 deg tilt, mean texture-coordinate error after the best similarity (fraction of the "
               "rectangle's width): quad "
            << s_quad.mean_error / view.A << ", shape from shading " << s_sfs.mean_error / view.A << "\n";
  CHECK(s_quad.mean_error / view.A < 1e-5);
  CHECK(s_sfs.mean_error / view.A > 0.02);
}

TEST_CASE("Graffiti wall: a quad on graf3 against the true homography from the frontal graf1", "[pipeline][data]") {
  RETEX_REQUIRE_DATA(data, "flow/opencv_H1to3p.xml");
  cv::Mat h13;
  {
    cv::FileStorage fsr((data / "flow/opencv_H1to3p.xml").string(), cv::FileStorage::READ);
    fsr["H13"] >> h13;
  }
  REQUIRE(h13.rows == 3);
  const cv::Matx33d H(h13), Hinv = H.inv();
  io::ImageReadOptions rgb;
  rgb.channels = 3;
  rgb.keep_alpha = false;
  const cv::Mat graf3 = io::readImage(data / "flow/opencv_graf3.png", rgb);
  // A 400 × 300 rectangle of the painted wall in graf1 (taken as fronto-parallel), seen in graf3.
  const std::array<cv::Point2d, 4> q1{cv::Point2d(200, 150), {600, 150}, {600, 450}, {200, 450}};
  std::array<cv::Point2d, 4> q3;
  auto map = [](const cv::Matx33d& m, const cv::Point2d& p) {
    const cv::Vec3d t = m * cv::Vec3d(p.x, p.y, 1);
    return cv::Point2d(t[0] / t[2], t[1] / t[2]);
  };
  for (int i = 0; i < 4; ++i) q3[i] = map(H, q1[i]);
  const cv::Mat roi = rt::quadMask(q3, graf3.size());
  cv::Mat truth(graf3.size(), CV_32FC2, cv::Scalar(NAN, NAN));
  for (int y = 0; y < roi.rows; ++y)
    for (int x = 0; x < roi.cols; ++x)
      if (roi.at<unsigned char>(y, x)) {
        const cv::Point2d p = map(Hinv, {double(x), double(y)}) - q1[0];
        truth.at<cv::Vec2f>(y, x) = {float(p.x), float(p.y)};
      }
  rt::PlaneQuadOptions given = quadOf(q3);
  given.aspect = 4.0 / 3.0;
  const rt::PlaneMapping exact = rt::planeFromQuad(given, graf3.size(), "--quad");
  const rt::PlaneMapping estimated = rt::planeFromQuad(quadOf(q3), graf3.size(), "--quad");
  const Similarity s_given = fitSimilarity(rt::planeField(exact, roi), truth, roi);
  const Similarity s_view = fitSimilarity(rt::planeField(estimated, roi), truth, roi);
  auto& ctx = testContext();
  const rt::UvFieldResult baseline = rt::computeUvField(ctx, graf3, roi, {}, rt::RetextureOptions{}, "--mask");
  const Similarity s_sfs = fitSimilarity(baseline.field, truth, roi);
  std::cout << "graf3 quad (tilt " << estimated.tilt_deg << " deg, focal " << estimated.focal << " px from "
            << estimated.focal_source << ", aspect " << estimated.aspect << " vs 4:3): mean texture-coordinate error "
            << "after the best similarity, graf1 pixels (of a 400 px rectangle): aspect given " << s_given.mean_error
            << ", aspect from the view " << s_view.mean_error << ", shape from shading " << s_sfs.mean_error << "\n";
  CHECK(s_given.mean_error < 0.05);
  CHECK(s_view.mean_error < 0.5 * s_sfs.mean_error);  // 9.4 vs 30.2 px measured: the aspect is 16% off (docs/retexture.md)
  CHECK(s_sfs.mean_error > 5);
}

}  // namespace retex::test
