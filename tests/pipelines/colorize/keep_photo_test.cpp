// What the estimated view keeps of the photo (issue 23 item 8a): the photo-known mask (seen,
// label-consistent, inside), unclaimed regions absorbed by their segment, the per-region rim
// erosion that leaves thin parts their source pixels, and the projection trying the photo first.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "geom/raster.h"
#include "io/mesh.h"
#include "pipelines/colorize/pipeline.h"
#include "pipelines/colorize/project.h"
#include "pipelines/colorize/views.h"
#include "support/cl_support.h"

namespace retex::test {

TEST_CASE("colorize: the photo-known mask keeps agreed pixels inside their region", "[colorize]") {
  // 40x30: background border of 5 px; left half region 0 on segment 0, right half region 1 on
  // segment 1; a 6x6 patch of region 1 inside segment 0 (the render and the photo disagree).
  cv::Mat regions(30, 40, CV_32SC1, cv::Scalar(-1)), segs(30, 40, CV_32SC1, cv::Scalar(-1));
  regions(cv::Rect(5, 5, 15, 20)).setTo(0);
  regions(cv::Rect(20, 5, 15, 20)).setTo(1);
  regions(cv::Rect(8, 12, 6, 6)).setTo(1);
  segs(cv::Rect(5, 5, 15, 20)).setTo(0);
  segs(cv::Rect(20, 5, 15, 20)).setTo(1);
  for (const int margin : {0, 1, 2}) {
    CAPTURE(margin);
    const cv::Mat k = colorize::photoKnownMask(regions, segs, {0, 1}, margin);
    REQUIRE(k.type() == CV_8UC1);
    CHECK(k.at<uchar>(20, 27) == 255);                   // inside region 1 on segment 1
    CHECK(k.at<uchar>(8, 16) == 255);                    // inside region 0 on segment 0
    CHECK(k.at<uchar>(14, 10) == 0);                     // the disagreeing patch
    CHECK(k.at<uchar>(2, 2) == 0);                       // background
    CHECK((k.at<uchar>(5 + margin, 27) == 255) == true); // exactly margin px inside the silhouette is kept
    if (margin > 0) {
      CHECK(k.at<uchar>(5 + margin - 1, 27) == 0);       // nearer the silhouette is not
      CHECK(k.at<uchar>(15, 19) == 0);                   // at the region border
      CHECK(k.at<uchar>(12 - margin, 10) == 0);          // next to the disagreeing patch
    }
  }
  // A segment matched to the other region: none of its pixels agree.
  const cv::Mat swapped = colorize::photoKnownMask(regions, segs, {1, 1}, 1);
  CHECK(swapped.at<uchar>(8, 16) == 0);
  CHECK(swapped.at<uchar>(14, 10) == 255);
  CHECK(swapped.at<uchar>(20, 27) == 255);
  CHECK_THROWS_AS(colorize::photoKnownMask(regions, segs(cv::Rect(0, 0, 10, 10)).clone(), {0, 1}, 1), InvalidInput);
}

TEST_CASE("colorize: regions no segment claims join the segment they lie in", "[colorize]") {
  // One segment over a tile pattern whose grout (region 1) and a shadow (region 2) no segment
  // is matched to; a photo pixel the render shows as background keeps its label.
  cv::Mat regions(20, 20, CV_32SC1, cv::Scalar(0)), segs(20, 20, CV_32SC1, cv::Scalar(0));
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x)
      if (x % 5 == 0 || y % 5 == 0) regions.at<int>(y, x) = 1;
  regions(cv::Rect(12, 12, 4, 4)).setTo(2);
  segs.at<int>(0, 0) = -1;
  const cv::Mat out = colorize::absorbUnclaimedRegions(regions, segs, {0});
  CHECK(out.at<int>(0, 0) == 1);  // rendered as background: kept
  cv::Mat rest = out.clone();
  rest.at<int>(0, 0) = 0;
  CHECK(cv::countNonZero(rest != 0) == 0);
  // Claimed regions stay: two segments on regions 0 and 1 leave every label as it was.
  segs(cv::Rect(0, 10, 20, 10)).setTo(1);
  const cv::Mat two = colorize::absorbUnclaimedRegions(regions, segs, {0, 1});
  CHECK(two.at<int>(5, 0) == 1);
  CHECK(two.at<int>(6, 6) == 0);
  CHECK(two.at<int>(13, 13) == 1);  // region 2 on segment 1 -> region 1
}

TEST_CASE("colorize: the source's rim erosion leaves a thin part its pixels", "[colorize]") {
  const int K = 2;
  cv::Mat labels(40, 60, CV_32SC1, cv::Scalar(K));
  labels(cv::Rect(5, 5, 30, 30)).setTo(0);   // a thick block
  labels(cv::Rect(45, 5, 3, 30)).setTo(1);   // a 3-px frame
  const cv::Mat old_rule = colorize::erodeSourceLabels(labels, K, 2, 0.0);
  CHECK(cv::countNonZero(old_rule == 1) == 0);  // a plain 2-px erosion leaves the frame nothing
  const cv::Mat kept = colorize::erodeSourceLabels(labels, K, 2, 0.5);
  CHECK(cv::countNonZero(kept == 1) == 3 * 30);             // no erosion keeps >= 50% of a 3-px bar (1 px keeps a third)
  CHECK(cv::countNonZero(kept == 0) == 26 * 26);            // the block loses its 2-px rim
  CHECK(kept.at<int>(5, 5) == K);
  CHECK(kept.at<int>(7, 7) == 0);
  CHECK(cv::countNonZero(colorize::erodeSourceLabels(labels, K, 0, 0.5) != labels) == 0);
}

TEST_CASE("colorize: the projection takes a first view's trusted pixels before the ranking", "[colorize]") {
  io::MeshData d;
  d.part_names = {"plane"};
  d.positions = {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}};
  d.addFace({0, 1, 2}, 0);
  d.addFace({0, 2, 3}, 0);
  const io::Mesh mesh = io::buildMesh(d, {}, "plane");
  geom::Camera near = geom::lookAt({0.5, -1.5, 0.5}, {0.5, 0, 0.5}, {0, 0, 1});
  near.width = near.height = 96;
  near.K = cv::Matx33d(100, 0, 48, 0, 100, 48, 0, 0, 1);
  geom::Camera far = geom::lookAt({0.5, -3.0, 0.5}, {0.5, 0, 0.5}, {0, 0, 1});
  far.width = far.height = 64;
  far.K = cv::Matx33d(60, 0, 32, 0, 60, 32, 0, 0, 1);
  const geom::RasterMaps mn = geom::rasterize(testContext(), mesh, near), mf = geom::rasterize(testContext(), mesh, far);
  const cv::Mat red(96, 96, CV_32FC3, cv::Scalar(1, 0, 0)), green(64, 64, CV_32FC3, cv::Scalar(0, 1, 0));
  cv::Mat trusted(64, 64, CV_8UC1, cv::Scalar(0));
  trusted(cv::Rect(0, 0, 32, 64)).setTo(255);  // the left half only
  colorize::ProjectionOptions po;
  po.atlas_size = 64;
  auto share = [&](bool first, const cv::Mat& t) {
    const colorize::Projection p = colorize::projectViews(mesh, {{near, &mn, red, {}}, {far, &mf, green, t, first}}, {0, 0, 1}, po);
    long g = 0, n = 0;
    for (int y = 0; y < p.texture.rows; ++y)
      for (int x = 0; x < p.texture.cols; ++x)
        if (p.texel_view.at<int>(y, x) >= 0) ++n, g += p.texel_view.at<int>(y, x) == 1;
    REQUIRE(n > 0);
    return double(g) / double(n);
  };
  CHECK(share(false, trusted) < 0.1);             // ranked: the near view wins (but for a few edge texels it misses)
  const double s = share(true, trusted);          // first: its trusted half comes from it
  CHECK(s > 0.35);
  CHECK(s < 0.65);
  CHECK(share(true, cv::Mat(64, 64, CV_8UC1, cv::Scalar(0))) < 0.1);  // nothing trusted: the ranking as before
}

TEST_CASE("colorize: the photo-keeping options name their bad field", "[colorize]") {
  colorize::ViewSynthesisOptions v;
  v.source_keep = 1.5;
  CHECK_THROWS_WITH(v.check(), Catch::Contains("source_keep"));
  v = {};
  v.photo_margin = -1;
  CHECK_THROWS_WITH(v.check(), Catch::Contains("photo_margin"));
  v.photo_margin = 17;
  CHECK_THROWS_WITH(v.check(), Catch::Contains("photo_margin"));
  colorize::ColorizeOptions o;
  o.second_opinion_degrees = 200;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("second_opinion_degrees"));
  o.second_opinion_degrees = -1;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("second_opinion_degrees"));
}

}  // namespace retex::test
