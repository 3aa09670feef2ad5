// Tests of the retexturing stages one by one: ROI, mesh, normals, parameterization
// (finite-difference gradient, no flips, Newton convergence), Poisson refinement,
// lighting transfer and UV fields.
#include <cmath>
#include <random>

#include <catch2/catch.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "imgproc/color.h"
#include "io/exr.h"
#include "pipelines/retexture/retexture.h"
#include "scenes.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace rt = retexture;

namespace {

// Two components, the first with two holes.
cv::Mat holeyRoi() {
  cv::Mat roi(200, 260, CV_8UC1, cv::Scalar(0));
  cv::rectangle(roi, cv::Rect(10, 10, 150, 170), cv::Scalar(255), cv::FILLED);
  cv::circle(roi, cv::Point(60, 60), 18, cv::Scalar(0), cv::FILLED);
  cv::rectangle(roi, cv::Rect(90, 110, 40, 30), cv::Scalar(0), cv::FILLED);
  cv::ellipse(roi, cv::Point(210, 100), cv::Size(35, 70), 20, 0, 360, cv::Scalar(255), cv::FILLED);
  return roi;
}

double triangleArea(const rt::RoiMesh& m) {
  double a = 0;
  for (size_t t = 0; t < m.triangles.size(); ++t) a += m.signedArea(int(t));
  return a;
}

}  // namespace

TEST_CASE("roi: mask checks and GrabCut from a rectangle", "[pipeline][retexture]") {
  const cv::Mat roi = holeyRoi();
  CHECK(cv::countNonZero(rt::roiFromMask(roi, roi.size(), "--mask")) == cv::countNonZero(roi));
  CHECK_THROWS_AS(rt::roiFromMask(cv::Mat::zeros(roi.size(), CV_8UC1), roi.size(), "--mask"), InvalidInput);
  CHECK_THROWS_AS(rt::roiFromMask(roi, cv::Size(100, 100), "--mask"), InvalidInput);
  CHECK_THROWS_AS(rt::parseRect("1,2,3", "--rect"), InvalidInput);
  CHECK(rt::parseRect("1,2,30,40", "--rect") == cv::Rect(1, 2, 30, 40));

  // A coloured disk on a textured background: GrabCut inside a loose rectangle finds it.
  cv::Mat img(120, 160, CV_32FC3);
  cv::randu(img, cv::Scalar(0.1, 0.3, 0.1), cv::Scalar(0.3, 0.5, 0.3));
  cv::Mat truth(img.size(), CV_8UC1, cv::Scalar(0));
  cv::circle(truth, cv::Point(80, 60), 35, cv::Scalar(255), cv::FILLED);
  img.setTo(cv::Scalar(0.9, 0.2, 0.2), truth);
  const cv::Mat got = rt::roiFromRect(img, cv::Rect(30, 15, 100, 90), 1, "--rect");
  const double iou = double(cv::countNonZero(got & truth)) / cv::countNonZero(got | truth);
  CAPTURE(iou);
  CHECK(iou > 0.9);
  CHECK(cv::norm(got, rt::roiFromRect(img, cv::Rect(30, 15, 100, 90), 1, "--rect"), cv::NORM_INF) == 0);
  CHECK_THROWS_AS(rt::roiFromRect(img, cv::Rect(150, 100, 40, 40), 1, "--rect"), InvalidInput);

  // Scribbles: a red stroke on the disk, a blue one on the background.
  cv::Mat scrib(img.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  cv::line(scrib, cv::Point(70, 60), cv::Point(90, 60), cv::Scalar(1, 0, 0), 3);
  cv::line(scrib, cv::Point(5, 5), cv::Point(150, 110), cv::Scalar(0, 0, 1), 3);
  cv::line(scrib, cv::Point(5, 110), cv::Point(30, 5), cv::Scalar(0, 0, 1), 3);
  scrib.setTo(cv::Scalar(0, 0, 0), truth);  // no blue stroke on the disk
  cv::line(scrib, cv::Point(70, 60), cv::Point(90, 60), cv::Scalar(1, 0, 0), 3);
  const cv::Mat by_scribbles = rt::roiFromScribbles(img, scrib, 1, "--scribbles");
  const double iou_s = double(cv::countNonZero(by_scribbles & truth)) / cv::countNonZero(by_scribbles | truth);
  CAPTURE(iou_s);
  CHECK(iou_s > 0.9);
  CHECK_THROWS_AS(rt::roiFromScribbles(img, cv::Mat(img.size(), CV_32FC3, cv::Scalar(0, 0, 1)), 1, "--scribbles"),
                  InvalidInput);
}

TEST_CASE("roi: GrabCut on a large photo runs coarse to fine and keeps the boundary to a pixel or two",
          "[pipeline][retexture]") {
  // The disk scene at 6x: 960 x 720 (above RoiOptions::grabcut_max_side), noise per pixel.
  cv::Mat img(720, 960, CV_32FC3);
  cv::randu(img, cv::Scalar(0.1, 0.3, 0.1), cv::Scalar(0.3, 0.5, 0.3));
  cv::Mat truth(img.size(), CV_8UC1, cv::Scalar(0));
  cv::circle(truth, cv::Point(480, 360), 210, cv::Scalar(255), cv::FILLED);
  cv::Mat disk(img.size(), CV_32FC3);
  cv::randu(disk, cv::Scalar(0.8, 0.1, 0.1), cv::Scalar(1.0, 0.3, 0.3));
  disk.copyTo(img, truth);
  auto boundaryError = [&](const cv::Mat& got) {  // pixels that differ from the truth, per boundary pixel
    cv::Mat diff = got ^ truth;
    return double(cv::countNonZero(diff)) / (2 * CV_PI * 210);
  };
  const cv::Mat by_rect = rt::roiFromRect(img, cv::Rect(180, 90, 600, 540), 1, "--rect");
  CAPTURE(boundaryError(by_rect));
  CHECK(boundaryError(by_rect) < 1.0);  // under one pixel of error along the boundary, on average
  cv::Mat scrib(img.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  cv::line(scrib, cv::Point(420, 360), cv::Point(540, 360), cv::Scalar(1, 0, 0), 2);  // thin strokes survive the downscale
  cv::line(scrib, cv::Point(20, 20), cv::Point(200, 700), cv::Scalar(0, 0, 1), 2);
  cv::line(scrib, cv::Point(940, 20), cv::Point(760, 700), cv::Scalar(0, 0, 1), 2);
  const cv::Mat by_scribbles = rt::roiFromScribbles(img, scrib, 1, "--scribbles");
  CAPTURE(boundaryError(by_scribbles));
  CHECK(boundaryError(by_scribbles) < 1.0);
  // Deterministic for a seed; the scribbles' hard labels are kept.
  CHECK(cv::norm(by_rect, rt::roiFromRect(img, cv::Rect(180, 90, 600, 540), 1, "--rect"), cv::NORM_INF) == 0);
  CHECK(by_scribbles.at<unsigned char>(360, 420) == 255);
  CHECK(by_scribbles.at<unsigned char>(20, 20) == 0);
  rt::RoiOptions bad;
  bad.grabcut_max_side = 10;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
}

TEST_CASE("mesh: constrained Delaunay respects the ROI boundary, holes and components", "[pipeline][retexture]") {
  const cv::Mat roi = holeyRoi();
  cv::Mat img(roi.size(), CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  cv::line(img, cv::Point(20, 150), cv::Point(150, 20), cv::Scalar(1, 1, 1), 3);  // an edge to find
  rt::MeshOptions opt;
  const rt::RoiMesh m = rt::buildMesh(img, roi, "--mask", opt);
  CAPTURE(m.vertices.size(), m.triangles.size(), m.feature_points);
  REQUIRE(m.triangles.size() > 100);
  CHECK(m.feature_points > 10);
  // Every triangle is positively oriented and lies in the ROI: sample points inside each
  // one fall on a ROI pixel, or within one pixel of one (contours run through boundary pixel centres).
  cv::Mat near_roi;
  cv::dilate(roi, near_roi, cv::Mat());
  int outside = 0, strictly_outside = 0;
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    CHECK(m.signedArea(int(t)) > 0);
    const auto& f = m.triangles[t];
    const cv::Point2d a = m.vertices[size_t(f[0])], b = m.vertices[size_t(f[1])], c = m.vertices[size_t(f[2])];
    for (const cv::Vec3d& w : {cv::Vec3d(1, 1, 1) / 3, cv::Vec3d(0.6, 0.2, 0.2), cv::Vec3d(0.2, 0.6, 0.2), cv::Vec3d(0.2, 0.2, 0.6)}) {
      const cv::Point2d p = w[0] * a + w[1] * b + w[2] * c;
      const cv::Point ip(int(std::lround(p.x)), int(std::lround(p.y)));
      if (!roi.at<unsigned char>(ip)) ++outside;
      if (!near_roi.at<unsigned char>(ip)) ++strictly_outside;
    }
  }
  CHECK(strictly_outside == 0);
  CHECK(outside < int(m.triangles.size()) / 50);
  // No triangle inside the holes: the hole centres are more than a pixel from every triangle.
  for (const cv::Point2d hole : {cv::Point2d(60, 60), cv::Point2d(110, 125)})
    for (const auto& f : m.triangles) {
      const cv::Point2d a = m.vertices[size_t(f[0])], b = m.vertices[size_t(f[1])], c = m.vertices[size_t(f[2])];
      const double d0 = rt::signedArea(hole, b, c), d1 = rt::signedArea(a, hole, c), d2 = rt::signedArea(a, b, hole);
      CHECK(!(d0 > 0 && d1 > 0 && d2 > 0));
    }
  // The triangles cover the ROI's area (to within the half-pixel boundary band).
  const double area = triangleArea(m), pixels = cv::countNonZero(roi);
  CAPTURE(area, pixels);
  CHECK(area > 0.93 * pixels);
  CHECK(area < pixels);
  // Spacing: no edge much longer than the maximum spacing allows.
  double longest = 0;
  for (const auto& e : m.edges) longest = std::max(longest, cv::norm(m.vertices[size_t(e[0])] - m.vertices[size_t(e[1])]));
  CHECK(longest < 2.5 * opt.max_spacing);
  // Both components are meshed.
  int right = 0;
  for (const auto& v : m.vertices) right += v.x > 170;
  CHECK(right > 20);
  // Too small: a few pixels, or a one-pixel-thin line.
  cv::Mat tiny(50, 50, CV_8UC1, cv::Scalar(0));
  tiny.row(20).colRange(5, 45).setTo(255);
  CHECK_THROWS_AS(rt::buildMesh(cv::Mat(50, 50, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5)), tiny, "--mask"), InvalidInput);
}

TEST_CASE("normals: shape-from-shading on a weakly textured cylinder, and normal map files", "[pipeline][retexture]") {
  const Scene sc = renderScene(weaklyTextured(SceneSpec{}));
  const cv::Mat n = rt::shapeFromShading(sc.image, sc.roi);
  double sum = 0;
  int count = 0;
  cv::Mat inner;
  cv::erode(sc.roi, inner, cv::Mat(), cv::Point(-1, -1), 6);
  for (int y = 0; y < n.rows; ++y)
    for (int x = 0; x < n.cols; ++x) {
      if (!inner.at<unsigned char>(y, x)) continue;
      const double c = std::clamp(double(n.at<cv::Vec3f>(y, x).dot(sc.normals.at<cv::Vec3f>(y, x))), -1.0, 1.0);
      sum += std::acos(c) * 180 / CV_PI;
      ++count;
    }
  const double mean_deg = sum / count;
  CAPTURE(mean_deg);
  CHECK(mean_deg < 12);  // the residual checker (albedo 0.86 vs 0.92) alone tilts frontal pixels by up to ~20 deg

  const fs::path dir = freshTempDir("retexture_normals");
  io::writeExr(dir / "n.exr", sc.normals * 3.0, {"X", "Y", "Z"});  // not unit: renormalized
  const cv::Mat back = rt::readNormalMap((dir / "n.exr").string(), sc.roi.size(), sc.roi, "--normals");
  CHECK(maxAbsDiff(back, sc.normals) < 1e-5);
  io::writeExr(dir / "rgb.exr", sc.normals, {"R", "G", "B"});
  CHECK(maxAbsDiff(rt::readNormalMap((dir / "rgb.exr").string(), sc.roi.size(), sc.roi, "--normals"), sc.normals) < 1e-5);
  io::writeExr(dir / "ab.exr", sc.normals, {"A", "B", "C"});
  CHECK_THROWS_AS(rt::readNormalMap((dir / "ab.exr").string(), sc.roi.size(), sc.roi, "--normals"), InvalidInput);
  CHECK_THROWS_AS(rt::readNormalMap((dir / "n.exr").string(), cv::Size(10, 10), sc.roi, "--normals"), InvalidInput);
  cv::Mat bad = sc.normals.clone();
  bad.at<cv::Vec3f>(128, 128) = cv::Vec3f(NAN, 0, -1);
  io::writeExr(dir / "nan.exr", bad, {"X", "Y", "Z"});
  CHECK_THROWS_AS(rt::readNormalMap((dir / "nan.exr").string(), sc.roi.size(), sc.roi, "--normals"), InvalidInput);
}

TEST_CASE("normals: the light estimate on a Lambertian sphere", "[pipeline][retexture]") {
  // A sphere of radius 60 px seen orthographically, lit from l, ROI a disc of radius 54 px.
  for (const cv::Vec3d& truth : {cv::Vec3d(0, 0, -1), cv::normalize(cv::Vec3d(0.4, -0.3, -1)),
                                 cv::normalize(cv::Vec3d(-0.5, 0.2, -1))}) {
    cv::Mat img(128, 128, CV_32FC3, cv::Scalar(0, 0, 0)), roi(128, 128, CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < 128; ++y)
      for (int x = 0; x < 128; ++x) {
        const double dx = (x - 63.5) / 60, dy = (y - 63.5) / 60, r2 = dx * dx + dy * dy;
        if (r2 >= 1) continue;
        const cv::Vec3d n(dx, dy, -std::sqrt(1 - r2));
        const float v = float(0.8 * std::max(0.0, n.dot(truth)));
        img.at<cv::Vec3f>(y, x) = cv::Vec3f(v, v, v);
        if (r2 < 0.81) roi.at<unsigned char>(y, x) = 255;
      }
    const cv::Vec3d l = rt::estimateLight(img, roi);
    const double err = std::acos(std::clamp(l.dot(truth), -1.0, 1.0)) * 180 / CV_PI;
    CAPTURE(truth, l, err);
    CHECK(err < 6);
    CHECK(l[2] < 0);
    cv::Vec3d used;
    (void)rt::shapeFromShading(img, roi, {}, &used);
    CHECK(cv::norm(used - l) < 1e-12);
  }
  rt::ShadingOptions o;
  o.max_light_slant_deg = 90;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

TEST_CASE("parameterize: the gradient of Eq. 8 matches finite differences, the printed one does not",
          "[pipeline][retexture]") {
  // A small random mesh with random lengths and a perturbed layout.
  cv::Mat roi(60, 60, CV_8UC1, cv::Scalar(0));
  cv::circle(roi, cv::Point(30, 30), 25, cv::Scalar(255), cv::FILLED);
  rt::MeshOptions mo;
  mo.max_spacing = 8;
  mo.features = false;
  const rt::RoiMesh m = rt::buildMesh(cv::Mat(roi.size(), CV_32FC3, cv::Scalar(0.5, 0.5, 0.5)), roi, "--mask", mo);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  rt::StretchEnergy e;
  e.edges = m.edges;
  for (const auto& ed : m.edges) {
    e.lengths.push_back(cv::norm(m.vertices[size_t(ed[0])] - m.vertices[size_t(ed[1])]) * (1.2 + 0.3 * U(rng)));
    e.weights.push_back(U(rng) > 0.8 ? 10.0 : 1.0);
  }
  Eigen::VectorXd x(2 * m.vertices.size());
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    x[2 * long(i)] = m.vertices[i].x + U(rng);
    x[2 * long(i) + 1] = m.vertices[i].y + U(rng);
  }
  Eigen::VectorXd g;
  e.value(x, &g);
  // The gradient Eqs. 5-6 print: the residual squared.
  Eigen::VectorXd printed = Eigen::VectorXd::Zero(x.size());
  for (size_t k = 0; k < e.edges.size(); ++k) {
    const int i = e.edges[k][0], j = e.edges[k][1];
    const double dx = x[2 * i] - x[2 * j], dy = x[2 * i + 1] - x[2 * j + 1], l2 = e.lengths[k] * e.lengths[k];
    const double r = dx * dx + dy * dy - l2, c = 4 * e.weights[k] * r * r / l2;
    printed[2 * i] += c * dx, printed[2 * i + 1] += c * dy, printed[2 * j] -= c * dx, printed[2 * j + 1] -= c * dy;
  }
  double worst = 0, worst_printed = 0;
  for (int t = 0; t < 40; ++t) {
    const long i = long(std::uniform_int_distribution<int>(0, int(x.size()) - 1)(rng));
    const double h = 1e-5;
    Eigen::VectorXd xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (e.value(xp) - e.value(xm)) / (2 * h);
    const double scale = std::max(1.0, std::abs(fd));
    worst = std::max(worst, std::abs(fd - g[i]) / scale);
    worst_printed = std::max(worst_printed, std::abs(fd - printed[i]) / scale);
  }
  CAPTURE(worst, worst_printed);
  CHECK(worst < 1e-5);
  CHECK(worst_printed > 0.1);
}

TEST_CASE("parameterize: Newton recovers a cylinder's 3D edge lengths without flipped triangles", "[pipeline][retexture]") {
  const Scene sc = renderScene(SceneSpec{});
  const rt::RoiMesh m = rt::buildMesh(sc.image, sc.roi, "--mask");
  const std::vector<double> l = rt::edgeLengths(m, sc.normals);
  // Lengths against the true surface distance (geodesic = |Δuv| on a developable surface, to
  // first order for short edges): within 2% on average.
  double rel = 0;
  for (size_t k = 0; k < m.edges.size(); ++k) {
    const cv::Point2d a = m.vertices[size_t(m.edges[k][0])], b = m.vertices[size_t(m.edges[k][1])];
    const cv::Vec2f ua = sc.uv.at<cv::Vec2f>(int(a.y), int(a.x)), ub = sc.uv.at<cv::Vec2f>(int(b.y), int(b.x));
    rel += std::abs(l[k] / cv::norm(ua - ub) - 1);
  }
  rel /= double(m.edges.size());
  CAPTURE(rel);
  CHECK(rel < 0.02);
  rt::ParameterizeReport rep;
  const std::vector<cv::Point2d> uv = rt::parameterize(m, l, {}, &rep);
  CAPTURE(rep.iterations, rep.initial_energy, rep.energy, rep.mean_relative_stretch);
  CHECK(rep.flipped == 0);
  CHECK(rep.energy < 1e-3 * rep.initial_energy);
  CHECK(rep.mean_relative_stretch < 0.01);
  Eigen::VectorXd x(2 * uv.size());
  for (size_t i = 0; i < uv.size(); ++i) x[2 * long(i)] = uv[i].x, x[2 * long(i) + 1] = uv[i].y;
  CHECK(rt::flippedTriangles(m, x) == 0);

  // Lengths that no layout can meet (random), still no flip.
  std::mt19937 rng(3);
  std::vector<double> wild = l;
  for (auto& v : wild) v *= std::uniform_real_distribution<double>(0.3, 3.0)(rng);
  rt::parameterize(m, wild, {}, &rep);
  CHECK(rep.flipped == 0);
  CHECK(rep.energy < rep.initial_energy);

  // Texton key vectors scale the lengths: a key of scale 2 everywhere doubles them.
  rt::ParameterizeOptions keyed;
  keyed.key_vectors = {{cv::Point2d(0, 0), 2.0}, {cv::Point2d(255, 255), 2.0}};
  const std::vector<double> l2 = rt::edgeLengths(m, sc.normals, keyed);
  CHECK(std::abs(l2[10] / l[10] - 2) < 1e-9);
  keyed.key_vectors = {{cv::Point2d(0, 128), 1.0}, {cv::Point2d(255, 128), 3.0}};
  const std::vector<double> l3 = rt::edgeLengths(m, sc.normals, keyed);
  double left = 0, rightv = 0;
  for (size_t k = 0; k < m.edges.size(); ++k) {
    const double xm = 0.5 * (m.vertices[size_t(m.edges[k][0])].x + m.vertices[size_t(m.edges[k][1])].x);
    (xm < 128 ? left : rightv) += l3[k] / l[k];
  }
  CHECK(rightv > left);
}

TEST_CASE("mesh seed points and pinned vertices: what video key frames share (§4)", "[pipeline][retexture]") {
  const Scene sc = renderScene(SceneSpec{});
  rt::MeshOptions mo;
  mo.seed_points = {{100.25, 90.5}, {140.75, 160.125}, {60.5, 200.0}, {-5, 10}, {300, 300}, {128.0, 128.0}};
  const rt::RoiMesh m = rt::buildMesh(sc.image, sc.roi, "--mask", mo);
  REQUIRE(m.seed_vertices.size() == mo.seed_points.size());
  CHECK(m.seed_vertices[3] == -1);  // outside the image
  CHECK(m.seed_vertices[4] == -1);
  for (size_t i : {0u, 1u, 2u, 5u}) {
    CAPTURE(i);
    REQUIRE(m.seed_vertices[i] >= 0);
    CHECK(m.vertices[size_t(m.seed_vertices[i])] == mo.seed_points[i]);  // exactly where asked
    // No other interior point crowds it.
    for (size_t v = 0; v < m.vertices.size(); ++v)
      if (int(v) != m.seed_vertices[i] && !m.boundary[v]) CHECK(cv::norm(m.vertices[v] - mo.seed_points[i]) >= 3.0);
  }
  mo.seed_points = {{NAN, 3}};
  CHECK_THROWS_AS(mo.check(), InvalidArgument);

  // Pins: the free layout of the cylinder, moved rigidly, with a tenth of its vertices pinned at
  // their moved coordinates, comes back with the pins exact and the rest where they were.
  const std::vector<double> l = rt::edgeLengths(m, sc.normals);
  const std::vector<cv::Point2d> free_uv = rt::parameterize(m, l);
  const double c = std::cos(0.4), s = std::sin(0.4);
  auto moved = [&](const cv::Point2d& p) { return cv::Point2d(c * p.x - s * p.y + 37, s * p.x + c * p.y - 12); };
  rt::ParameterizeOptions po;
  for (size_t v = 0; v < m.vertices.size(); v += 10) po.pinned.push_back({int(v), moved(free_uv[v])});
  rt::ParameterizeReport rep;
  const std::vector<cv::Point2d> uv = rt::parameterize(m, l, po, &rep);
  CHECK(rep.flipped == 0);
  double worst = 0, mean = 0;
  for (size_t v = 0; v < m.vertices.size(); ++v) {
    const double d = cv::norm(uv[v] - moved(free_uv[v]));
    worst = std::max(worst, d);
    mean += d / double(m.vertices.size());
    if (v % 10 == 0) CHECK(uv[v] == moved(free_uv[v]));
  }
  CAPTURE(worst, mean);
  CHECK(mean < 0.05);
  CHECK(worst < 0.5);
  // Pins that disagree with the lengths (no similarity explains them: the right half's pins
  // 4 px further along u): held exactly, the free vertices follow, no flip.
  rt::ParameterizeOptions stretched = po;
  for (auto& p : stretched.pinned)
    if (m.vertices[size_t(p.vertex)].x > 128) p.uv += cv::Point2d(4 * c, 4 * s);
  const std::vector<cv::Point2d> uv2 = rt::parameterize(m, l, stretched, &rep);
  CHECK(rep.flipped == 0);
  for (const auto& p : stretched.pinned) CHECK(uv2[size_t(p.vertex)] == p.uv);
  double right_shift = 0, left_shift = 0;
  int right_n = 0, left_n = 0;
  for (size_t v = 1; v < m.vertices.size(); v += 10) {  // not pinned
    const double d = (uv2[v] - uv[v]).dot(cv::Point2d(c, s));
    if (m.vertices[v].x > 160) right_shift += d, ++right_n;
    if (m.vertices[v].x < 96) left_shift += d, ++left_n;
  }
  CAPTURE(right_shift / right_n, left_shift / left_n);
  CHECK(right_shift / right_n > 2.5);
  CHECK(std::abs(left_shift / left_n) < 1.0);
  rt::ParameterizeOptions bad;
  bad.pinned = {{-1, {0, 0}}};
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
}

TEST_CASE("parameterize: an occlusion cut (§5.1) ending inside the ROI opens a gap of the virtual distance, no flip",
          "[pipeline][retexture]") {
  cv::Mat roi(140, 160, CV_8UC1, cv::Scalar(0));
  cv::rectangle(roi, cv::Rect(10, 10, 140, 120), cv::Scalar(255), cv::FILLED);
  const cv::Mat img(roi.size(), CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  const cv::Mat normals(roi.size(), CV_32FC3, cv::Scalar(0, 0, -1));
  const std::vector<cv::Point2d> line = {{80.3, -30}, {80.3, 60}, {95, 85}};  // from outside, bent, ends inside
  rt::MeshOptions mo;
  const rt::RoiMesh plain = rt::buildMesh(img, roi, "--mask", mo);
  mo.cut_polylines = {line};
  const rt::RoiMesh m = rt::buildMesh(img, roi, "--mask", mo);
  // The cut does not change what is inside: same area, every triangle on the ROI.
  CHECK(std::abs(triangleArea(m) - triangleArea(plain)) < 1e-6 * triangleArea(plain));
  for (size_t t = 0; t < m.triangles.size(); ++t) CHECK(m.signedArea(int(t)) > 0);
  rt::ParameterizeOptions po;
  const double distance = 18;
  po.occlusions = {{line, distance}};
  const std::vector<double> l = rt::edgeLengths(m, normals, po);
  const rt::OcclusionCut cut = rt::cutOcclusions(m, l, po);
  CAPTURE(cut.cut_edges, cut.virtual_points, m.vertices.size(), cut.mesh.vertices.size());
  CHECK(cut.cut_edges >= 7);                        // ~80 px of polyline inside, pieces of <= 10 px
  CHECK(cut.virtual_points == cut.cut_edges);       // every cut vertex but the inner end is split
  CHECK(cut.mesh.triangles.size() == m.triangles.size());
  CHECK(cut.mesh.vertices.size() == m.vertices.size() + size_t(cut.virtual_points));
  CHECK(cut.lengths.size() == cut.mesh.edges.size());
  rt::ParameterizeReport rep;
  const std::vector<cv::Point2d> uv = rt::parameterize(cut.mesh, cut.lengths, po, &rep, cut.virtual_edges);
  CAPTURE(rep.iterations, rep.initial_energy, rep.energy, rep.mean_virtual_gap);
  CHECK(rep.flipped == 0);
  CHECK(rep.virtual_pairs == cut.virtual_points);
  // Far from the inner end (y < 40), the pairs sit the virtual distance apart.
  int far = 0;
  for (size_t k = 0; k < cut.virtual_edges.pairs.size(); ++k) {
    if (cut.virtual_edges.directions[k] == cv::Point2d(0, 0)) continue;
    const int i = cut.virtual_edges.pairs[k][0], j = cut.virtual_edges.pairs[k][1];
    if (cut.mesh.vertices[size_t(i)].y > 40) continue;
    ++far;
    CAPTURE(cut.mesh.vertices[size_t(i)], cv::norm(uv[size_t(i)] - uv[size_t(j)]));
    CHECK(std::abs(cv::norm(uv[size_t(i)] - uv[size_t(j)]) - distance) < 0.2 * distance);
  }
  CHECK(far >= 3);
  // Without the option the same mesh stays closed.
  const rt::OcclusionCut none = rt::cutOcclusions(m, l, {});
  CHECK(none.virtual_points == 0);
  CHECK(none.mesh.vertices.size() == m.vertices.size());

  // Bad options are rejected with the field's name.
  rt::ParameterizeOptions bad;
  bad.occlusions = {{{{1, 1}}, 5.0}};
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad.occlusions = {{{{1, 1}, {1, 1}}, 5.0}};
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad.occlusions = {{line, 0.0}};
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad.occlusions = {{line, std::nan("")}};
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  bad.occlusions = {{{{1, 1}, {std::nan(""), 3}}, 5.0}};
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
  rt::MeshOptions bad_mesh;
  bad_mesh.cut_polylines = {{{2, 2}}};
  CHECK_THROWS_AS(bad_mesh.check(), InvalidArgument);
}

TEST_CASE("poisson: offsets of the normal and the refinement reproduce a tilted plane exactly", "[pipeline][retexture]") {
  // Identity for a fronto-parallel surface.
  cv::Mat flat(4, 4, CV_32FC3, cv::Scalar(0, 0, -1));
  CHECK(maxAbsDiff(rt::textureOffsets(flat), cv::Mat(4, 4, CV_32FC3, cv::Scalar(1, 0, 1))) < 1e-7);
  // A plane z = 0.6 x + 0.3 y: constant normal; J = G^(1/2) with G = I + g g^T, g = (0.6, 0.3).
  const cv::Vec3d nn = cv::normalize(cv::Vec3d(0.6, 0.3, -1));
  const cv::Mat off = rt::textureOffsets(cv::Mat(8, 8, CV_32FC3, cv::Scalar(nn[0], nn[1], nn[2])));
  const cv::Vec3f f = off.at<cv::Vec3f>(3, 3);
  const cv::Matx22d J(f[0], f[1], f[1], f[2]);
  const cv::Matx22d G = cv::Matx22d::eye() + cv::Matx22d(0.36, 0.18, 0.18, 0.09);
  const cv::Matx22d JJ = J.t() * J;
  CHECK(cv::norm(JJ - G) < 1e-6);

  // On a masked plane the exact field is linear, x -> J x: the refinement constrained by a
  // few nodes carrying those values reproduces it everywhere.
  cv::Mat roi(90, 120, CV_8UC1, cv::Scalar(0));
  cv::ellipse(roi, cv::Point(60, 45), cv::Size(55, 40), 10, 0, 360, cv::Scalar(255), cv::FILLED);
  cv::circle(roi, cv::Point(50, 40), 10, cv::Scalar(0), cv::FILLED);
  const cv::Mat normals(roi.size(), CV_32FC3, cv::Scalar(nn[0], nn[1], nn[2]));
  const rt::RoiMesh m = rt::buildMesh(cv::Mat(roi.size(), CV_32FC3, cv::Scalar(0.5, 0.5, 0.5)), roi, "--mask");
  std::vector<cv::Point2d> uv;
  for (const auto& v : m.vertices) uv.push_back({J(0, 0) * v.x + J(0, 1) * v.y, J(1, 0) * v.x + J(1, 1) * v.y});
  const rt::UvProblem p = rt::buildUvProblem(roi, rt::textureOffsets(normals), m, uv);
  CHECK(p.constraints > 20);
  rt::PoissonSolveOptions direct;
  direct.use_multigrid = false;
  rt::PoissonSolveReport rep;
  const cv::Mat field = rt::solveUv(testContext(), p, direct, &rep);
  CHECK(rep.relative_residual < 1e-6);
  double worst = 0;
  for (int y = 0; y < roi.rows; ++y)
    for (int x = 0; x < roi.cols; ++x) {
      const cv::Vec2f q = field.at<cv::Vec2f>(y, x);
      if (!roi.at<unsigned char>(y, x)) {
        CHECK(std::isnan(q[0]));
        continue;
      }
      worst = std::max({worst, std::abs(q[0] - (J(0, 0) * x + J(0, 1) * y)), std::abs(q[1] - (J(1, 0) * x + J(1, 1) * y))});
    }
  CAPTURE(worst);
  CHECK(worst < 1e-3);
#ifdef RETEX_HAVE_SOLVE
  // The OpenCL multigrid (lib/solve) against the Eigen direct solve: within 1e-4 of the range.
  rt::PoissonSolveOptions mg;
  mg.use_multigrid = true;
  const cv::Mat field_mg = rt::solveUv(testContext(), p, mg, &rep);
  CHECK(rep.solver == "multigrid");
  double range_lo = 1e30, range_hi = -1e30, diff = 0;
  for (int y = 0; y < roi.rows; ++y)
    for (int x = 0; x < roi.cols; ++x)
      if (roi.at<unsigned char>(y, x)) {
        const cv::Vec2f a = field.at<cv::Vec2f>(y, x);
        range_lo = std::min({range_lo, double(a[0]), double(a[1])});
        range_hi = std::max({range_hi, double(a[0]), double(a[1])});
        diff = std::max(diff, double(cv::norm(a - field_mg.at<cv::Vec2f>(y, x), cv::NORM_INF)));
      }
  CAPTURE(diff, range_hi - range_lo);
  CHECK(diff < 1e-4 * (range_hi - range_lo));
#endif
}

TEST_CASE("lighting: YCbCr transfer keeps the texture's chroma and mixes the luminance", "[pipeline][retexture]") {
  auto& ctx = testContext();
  const cv::Mat image = randomImage({37, 23}, 3, 1), tex = randomImage({37, 23}, 3, 2);
  cv::Mat valid(image.size(), CV_8UC1, cv::Scalar(0));
  valid(cv::Rect(5, 5, 20, 10)).setTo(255);
  for (double m : {0.0, 0.9, 1.0}) {
    CAPTURE(m);
    const cv::Mat out = rt::transferLighting(ctx, image, tex, valid, m);
    const cv::Mat yi = retex::ref::convertColor(image, retex::ColorConversion::RgbToYCbCr);
    const cv::Mat yt = retex::ref::convertColor(tex, retex::ColorConversion::RgbToYCbCr);
    cv::Mat mixed = yi.clone();
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        const cv::Vec3f a = yi.at<cv::Vec3f>(y, x), t = yt.at<cv::Vec3f>(y, x);
        mixed.at<cv::Vec3f>(y, x) = cv::Vec3f((1 - float(m)) * t[0] + float(m) * a[0], t[1], t[2]);
      }
    cv::Mat expect = retex::ref::convertColor(mixed, retex::ColorConversion::YCbCrToRgb);
    cv::max(expect, 0.0, expect);
    cv::min(expect, 1.0, expect);
    double inside = 0, outside = 0;
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        if (valid.at<unsigned char>(y, x))
          inside = std::max(inside, double(cv::norm(out.at<cv::Vec3f>(y, x) - expect.at<cv::Vec3f>(y, x), cv::NORM_INF)));
        else
          outside = std::max(outside, double(cv::norm(out.at<cv::Vec3f>(y, x) - image.at<cv::Vec3f>(y, x))));
      }
    CHECK(outside == 0);
    CHECK(inside < 1e-4);
  }
  CHECK_THROWS_AS(rt::transferLighting(ctx, image, tex, valid, 1.5), InvalidArgument);
}

TEST_CASE("uv field: EXR round trip with u, v channels and NaN outside, tiled sampling", "[pipeline][retexture]") {
  const fs::path dir = freshTempDir("retexture_uv");
  cv::Mat field(20, 30, CV_32FC2, cv::Scalar(NAN, NAN));
  for (int y = 5; y < 15; ++y)
    for (int x = 3; x < 25; ++x) field.at<cv::Vec2f>(y, x) = cv::Vec2f(x * 1.5f - 100, y * 0.5f + 1000);
  rt::saveUvField((dir / "uv.exr").string(), field);
  const io::ExrImage exr = io::readExr(dir / "uv.exr");
  CHECK(exr.channelIndex("u") >= 0);
  CHECK(exr.channelIndex("v") >= 0);
  const cv::Mat back = rt::loadUvField((dir / "uv.exr").string(), field.size(), "--uv");
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 30; ++x) {
      const cv::Vec2f a = field.at<cv::Vec2f>(y, x), b = back.at<cv::Vec2f>(y, x);
      if (std::isnan(a[0]))
        CHECK(std::isnan(b[0]));
      else
        CHECK(a == b);
    }
  CHECK_THROWS_AS(rt::loadUvField((dir / "uv.exr").string(), cv::Size(5, 5), "--uv"), InvalidInput);
  // Sampling wraps around the texture: coordinates one texture period apart give the same colour.
  const cv::Mat tex = randomImage({16, 8}, 3, 5);
  cv::Mat f2(1, 3, CV_32FC2);
  f2.at<cv::Vec2f>(0, 0) = {3.25f, 2.5f};
  f2.at<cv::Vec2f>(0, 1) = {3.25f + 16 * 7, 2.5f - 8 * 3};
  f2.at<cv::Vec2f>(0, 2) = {NAN, NAN};
  cv::Mat valid;
  const cv::Mat s = rt::sampleTexture(tex, f2, 1.0, &valid);
  CHECK(cv::norm(s.at<cv::Vec3f>(0, 0) - s.at<cv::Vec3f>(0, 1)) < 1e-4);
  CHECK(valid.at<unsigned char>(0, 2) == 0);
  // Scale 2: the texture is magnified, (6.5, 5) at scale 2 is (3.25, 2.5) at scale 1.
  cv::Mat f3(1, 1, CV_32FC2, cv::Scalar(6.5, 5.0));
  CHECK(cv::norm(rt::sampleTexture(tex, f3, 2.0).at<cv::Vec3f>(0, 0) - s.at<cv::Vec3f>(0, 0)) < 1e-5);
}

}  // namespace retex::test
