// lib/vision/view: view estimation and shape retrieval by HOG distance.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "geom/scene_fixtures.h"
#include "geom/views.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "support/cl_support.h"
#include "support/test_support.h"
#include "vision/view.h"

namespace retex::test {

namespace {

// A shaded "photo" (per-part grey levels x Lambert) and its mask, seen by `camera`.
std::pair<cv::Mat, cv::Mat> photoOf(const io::Mesh& mesh, const geom::Camera& camera) {
  const geom::RasterMaps maps = geom::rasterize(testContext(), mesh, camera);
  cv::Vec3f l(-0.3f, -0.5f, 0.8f);
  l /= cv::norm(l);
  const cv::Mat shade = lambert(maps, l);
  cv::Mat photo(maps.depth.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < photo.rows; ++y)
    for (int x = 0; x < photo.cols; ++x) {
      const int p = maps.part.at<int>(y, x);
      if (p < 0) continue;
      const float albedo = 0.35f + 0.1f * float(p % 4);
      photo.at<cv::Vec3f>(y, x) = cv::Vec3f(0.9f, 0.7f, 0.5f) * (albedo * shade.at<float>(y, x));
    }
  return {photo, maps.face >= 0};
}

}  // namespace

TEST_CASE("view estimation recovers a camera between the standard views", "[pipeline]") {
  const io::Mesh chair = chairMesh();
  vision::ViewEstimationOptions opt;
  geom::ViewOptions vo;
  vo.width = vo.height = 256;
  vo.fov_degrees = opt.fov_degrees;
  vo.up = opt.up;
  const geom::BoundingSphere sphere = geom::boundingSphere(chair);
  for (int view : {7, 40}) {
    // 9 degrees of yaw and 6 of pitch away from the standard view, off-centre in the frame.
    geom::Camera truth = orbit(orbit(geom::viewCamera(chair, view, vo), sphere.center, 1, 9.0), sphere.center, 0, 6.0);
    truth.K(0, 2) += 12;
    const auto [photo, mask] = photoOf(chair, truth);
    const vision::ViewEstimate est = vision::estimateView(testContext(), chair, mask, photo, opt);
    const double err = vision::rotationErrorDegrees(est.camera, truth);
    CAPTURE(view, est.view_index, est.view_distance, est.distance, err, est.silhouette_iou);
    CHECK(est.distance <= est.view_distance);
    CHECK(err < 6.0);
    CHECK(est.silhouette_iou > 0.85);
    CHECK(est.camera.width == 256);
  }
}

TEST_CASE("the lambert_edges descriptor is the Lambert HOG plus the edge HOG", "[pipeline]") {
  const io::Mesh chair = chairMesh();
  geom::ViewOptions vo;
  vo.width = vo.height = 128;
  const geom::Camera cam = geom::viewCamera(chair, 7, vo), other = geom::viewCamera(chair, 30, vo);
  const auto [photo, mask] = photoOf(chair, cam);
  const geom::RasterMaps maps = geom::rasterize(testContext(), chair, other);
  vision::ViewEstimationOptions le, l, se;
  le.descriptor = vision::ViewDescriptor::lambert_edges;
  l.descriptor = vision::ViewDescriptor::lambert;
  se.descriptor = vision::ViewDescriptor::silhouette_edges;
  const cv::Mat cov = maps.face >= 0;
  auto dist = [&](const vision::ViewEstimationOptions& o) {
    return vision::descriptorDistance(vision::describePhoto(mask, photo, o), vision::describeRender(cov, maps.normal, other, o), o);
  };
  const vision::ShapeDescriptor a = vision::describePhoto(mask, photo, le), b = vision::describePhoto(mask, photo, l),
                                c = vision::describePhoto(mask, photo, se);
  CHECK(a.silhouette == b.silhouette);  // the Lambert (luminance) HOG
  CHECK(a.edges == c.edges);            // the silhouette_edges edge HOG
  CHECK(b.edges.empty());
  // D = lambert's + edge_weight x the edge part of silhouette_edges'.
  const vision::ShapeDescriptor re = vision::describeRender(cov, maps.normal, other, se);
  double e2 = 0;
  for (size_t i = 0; i < c.edges.size(); ++i) e2 += double(c.edges[i] - re.edges[i]) * (c.edges[i] - re.edges[i]);
  CHECK(dist(le) == Approx(dist(l) + le.edge_weight * std::sqrt(e2)).epsilon(1e-6));
}

TEST_CASE("view estimation rejects an empty mask", "[pipeline]") {
  const io::Mesh chair = chairMesh();
  cv::Mat mask = cv::Mat::zeros(64, 64, CV_8UC1);
  CHECK_THROWS_AS(vision::estimateView(testContext(), chair, mask, cv::Mat(), {}), InvalidInput);
  vision::ViewEstimationOptions bad;
  bad.hog_size = 30;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
}

TEST_CASE("shape retrieval picks the photographed mesh from a collection folder", "[pipeline]") {
  const fs::path dir = freshTempDir("vision_retrieval");
  const io::Mesh chair = chairMesh();
  io::writeMesh(dir / "a_cylinder.obj", cylinderMesh(0.3f, 0.9f, 32));
  io::writeMesh(dir / "b_chair.obj", chair);
  io::writeMesh(dir / "c_slab.obj", boxesMesh({{"slab", {-0.5f, -0.3f, 0.0f}, {0.5f, 0.3f, 0.2f}}}));
  geom::ViewOptions vo;
  vo.width = vo.height = 200;
  vo.up = {0, 0, 1};
  const geom::Camera truth = orbit(geom::viewCamera(chair, 20, vo), geom::boundingSphere(chair).center, 1, 10.0);
  const auto [photo, mask] = photoOf(chair, truth);
  const vision::RetrievalResult r = vision::retrieveShapeFromFolder(testContext(), dir, mask, photo);
  REQUIRE(r.meshes.size() == 3);
  CAPTURE(r.distances[0], r.distances[1], r.distances[2]);
  CHECK(r.meshes[r.best].filename() == "b_chair.obj");
  CHECK_THROWS_AS(vision::retrieveShapeFromFolder(testContext(), dir / "missing", mask, photo), InvalidInput);
}

TEST_CASE("view estimation on the ground-truth product photos", "[pipeline][data]") {
  RETEX_REQUIRE_DATA(data, "transfer_scenes/pello");
  for (const char* scene : {"pello", "red_chair"}) {
    const fs::path dir = data / "transfer_scenes" / scene;
    const cv::Mat rgba = io::readImage(dir / "photo.png", {.channels = 4});
    cv::Mat photo, alpha;
    cv::cvtColor(rgba, photo, cv::COLOR_RGBA2RGB);
    cv::extractChannel(rgba, alpha, 3);
    const cv::Mat mask = alpha > 0.5f;
    const io::Mesh proxy = io::readMesh(dir / "proxy.obj");
    const geom::Camera truth = geom::readCamera(dir / "camera.json");
    const vision::ViewEstimate est = vision::estimateView(testContext(), proxy, mask, photo, {});
    const double err = vision::rotationErrorDegrees(est.camera, truth);
    CAPTURE(scene, est.view_index, est.view_distance, est.distance, err, est.silhouette_iou);
    WARN(scene << ": rotation error " << err << " deg, IoU " << est.silhouette_iou);
    CHECK(err < 12.0);
    CHECK(est.silhouette_iou > 0.7);  // measured 0.87 (pello) and 0.75 (red_chair): the proxy is rescaled per axis
  }
}

}  // namespace retex::test
