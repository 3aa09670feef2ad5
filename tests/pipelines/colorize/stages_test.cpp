// The image-analysis stages of the colorization (flattening, quad-tree, ISOMAP, Eq. 2 +
// clustering), the correspondence vote, guided completion and seam levelling, on small
// generated inputs whose answer is known.
#include <catch2/catch.hpp>

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "pipelines/colorize/correspondence.h"
#include "pipelines/colorize/flatten.h"
#include "pipelines/colorize/isomap.h"
#include "pipelines/colorize/quadtree.h"
#include "pipelines/colorize/regions.h"
#include "pipelines/colorize/seams.h"
#include "support/cl_support.h"
#include "synth/inpaint.h"
#include "synth/optimize.h"

namespace retex::test {

namespace {

// Two colours (left / right) under a smooth vertical shading ramp; returns the true shading.
cv::Mat twoColourShaded(int w, int h, cv::Mat& shading) {
  cv::Mat img(h, w, CV_32FC3);
  shading = cv::Mat(h, w, CV_32FC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float s = 0.45f + 0.55f * float(y) / float(h - 1);
      shading.at<float>(y, x) = s;
      const cv::Vec3f c = x < w / 2 ? cv::Vec3f(0.8f, 0.25f, 0.2f) : cv::Vec3f(0.2f, 0.6f, 0.3f);
      img.at<cv::Vec3f>(y, x) = c * s;
    }
  return img;
}

}  // namespace

TEST_CASE("colorize: L1 flattening removes a shading ramp and keeps the colour edge", "[colorize]") {
  cv::Mat truth;
  const cv::Mat img = twoColourShaded(80, 60, truth);
  const cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(255));
  const colorize::Flattening f = colorize::flattenImage(img, mask, {});
  // The shading tracks the ramp (the linear luminance of an sRGB ramp is monotone in it).
  const double corr = colorize::shadingCorrelation(f.shading, truth, mask);
  CAPTURE(corr);
  CHECK(corr > 0.9);
  // The flattened image varies less within each half than the input, and keeps both colours apart.
  cv::Mat lab_in, lab_flat;
  cv::cvtColor(img, lab_in, cv::COLOR_RGB2Lab);
  cv::cvtColor(f.flat, lab_flat, cv::COLOR_RGB2Lab);
  cv::Scalar m_in, s_in, m_fl, s_fl;
  cv::meanStdDev(lab_in(cv::Rect(0, 0, 40, 60)), m_in, s_in);
  cv::meanStdDev(lab_flat(cv::Rect(0, 0, 40, 60)), m_fl, s_fl);
  CAPTURE(s_in[0], s_fl[0]);
  CHECK(s_fl[0] < 0.5 * s_in[0]);
  const cv::Vec3f left = f.flat.at<cv::Vec3f>(30, 10), right = f.flat.at<cv::Vec3f>(30, 70);
  CHECK(left[0] > right[0]);
  CHECK(right[1] > left[1]);
}

TEST_CASE("colorize: flattening rejects bad inputs and options", "[colorize]") {
  const cv::Mat img(10, 10, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  CHECK_THROWS_AS(colorize::flattenImage(img, cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), {}), InvalidInput);
  CHECK_THROWS_AS(colorize::flattenImage(img, cv::Mat(9, 10, CV_8UC1, cv::Scalar(255)), {}), InvalidInput);
  colorize::FlattenOptions o;
  o.lambda = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("lambda"));
  o = {};
  o.iterations = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("iterations"));
}

TEST_CASE("colorize: quad-tree patches are homogeneous and follow the threshold", "[colorize]") {
  cv::Mat truth;
  cv::Mat img = twoColourShaded(64, 64, truth);
  img = img / 0.8;  // brighter, same structure
  const cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(255));
  colorize::QuadTreeOptions o;
  o.variance_threshold = 60;
  const auto patches = colorize::quadTreePatches(img, mask, o);
  REQUIRE(!patches.empty());
  for (const auto& p : patches) {
    // No leaf straddles the colour edge at x = 32.
    CHECK((p.rect.br().x <= 32 || p.rect.x >= 32));
    float sum = 0;
    for (float h : p.histogram) sum += h;
    CHECK(sum == Approx(3.0f).epsilon(1e-4));  // three normalized histograms
  }
  o.variance_threshold = 0;
  o.min_patch = 4;
  const auto fine = colorize::quadTreePatches(img, mask, o);
  CHECK(fine.size() < patches.size() * 64);
  for (const auto& p : fine) CHECK(p.rect.width <= 64);
  o.min_coverage = 0;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("min_coverage"));
}

TEST_CASE("colorize: ISOMAP unrolls a curve to its arc length order", "[colorize]") {
  // Points on a spiral arc (a 1-D manifold in 2-D whose Euclidean order is not the arc order).
  std::vector<std::vector<float>> pts;
  const int n = 120;
  for (int i = 0; i < n; ++i) {
    const double t = 1.0 + 3.0 * i / (n - 1);
    pts.push_back({float(t * std::cos(2.2 * t)), float(t * std::sin(2.2 * t))});
  }
  for (int landmarks : {300, 20}) {
    colorize::IsomapOptions o;
    o.neighbors = 4;
    o.landmarks = landmarks;
    const std::vector<double> v = colorize::isomap1d(pts, o);
    int monotone = 0;
    for (int i = 1; i < n; ++i) monotone += v[size_t(i)] > v[size_t(i - 1)];
    CAPTURE(landmarks, monotone);
    CHECK(monotone >= n - 3);
    CHECK(v.front() == Approx(0.0).margin(0.02));
    CHECK(v.back() == Approx(1.0).margin(0.02));
  }
  CHECK_THROWS_AS(colorize::isomap1d({{1.f, 2.f}, {1.f}}, {}), InvalidInput);
}

TEST_CASE("colorize: 1-D k-means finds separated clusters", "[colorize]") {
  std::vector<double> v;
  for (int i = 0; i < 50; ++i) v.push_back(0.1 + 0.001 * i), v.push_back(0.5 + 0.001 * i), v.push_back(0.9 + 0.001 * i);
  double wss = 0;
  const std::vector<double> th = colorize::kmeans1d(v, 3, &wss);
  REQUIRE(th.size() == 2);
  CHECK(th[0] > 0.148);
  CHECK(th[0] < 0.5);
  CHECK(th[1] > 0.55);
  CHECK(th[1] < 0.9);
  CHECK(wss < 0.05);  // three clusters of spread 0.049: 3 x 50 x 0.049² / 12
}

TEST_CASE("colorize: Eq. 2 smoothing and clustering give the colour regions", "[colorize]") {
  // Three vertical bands of distinct colours, each shaded by a ramp, a circular object mask.
  const int W = 96, H = 72;
  cv::Mat img(H, W, CV_32FC3), mask(H, W, CV_8UC1, cv::Scalar(0)), truth(H, W, CV_32SC1, cv::Scalar(-1));
  const cv::Vec3f cols[3] = {{0.8f, 0.2f, 0.2f}, {0.2f, 0.7f, 0.3f}, {0.2f, 0.3f, 0.85f}};
  cv::ellipse(mask, {W / 2, H / 2}, {W / 2 - 2, H / 2 - 2}, 0, 0, 360, cv::Scalar(255), -1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int b = std::min(2, x * 3 / W);
      img.at<cv::Vec3f>(y, x) = cols[b] * (0.6f + 0.4f * float(y) / float(H));
      if (mask.at<uchar>(y, x)) truth.at<int>(y, x) = b;
    }
  const colorize::Flattening f = colorize::flattenImage(img, mask, {});
  const auto patches = colorize::quadTreePatches(f.flat, mask, {});
  std::vector<std::vector<float>> desc;
  for (const auto& p : patches) desc.push_back(p.histogram);
  const std::vector<double> values = colorize::isomap1d(desc, {});
  const colorize::ImageRegions r = colorize::segmentRegions(f.flat, mask, patches, values, {});
  CAPTURE(patches.size(), r.count);
  CHECK(r.count == 3);
  // Each true band maps to one region label (purity over the object).
  int agree = 0, total = 0;
  std::vector<std::vector<int>> conf(3, std::vector<int>(size_t(std::max(1, r.count)), 0));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int t = truth.at<int>(y, x), l = r.labels.at<int>(y, x);
      CHECK((t < 0) == (l < 0));
      if (t >= 0 && l >= 0 && l < r.count) ++conf[size_t(t)][size_t(l)], ++total;
    }
  for (const auto& row : conf) agree += *std::max_element(row.begin(), row.end());
  CHECK(double(agree) / total > 0.95);
  colorize::RegionOptions o;
  o.gamma = -1;
  CHECK_THROWS_WITH(o.check(), Catch::Contains("gamma"));
}

TEST_CASE("colorize: region correspondence votes each segment onto its region", "[colorize]") {
  // Segments: two rectangles; the photo's regions: the same rectangles shifted and scaled a little.
  cv::Mat seg(100, 120, CV_32SC1, cv::Scalar(-1)), reg(100, 120, CV_32SC1, cv::Scalar(-1));
  seg(cv::Rect(20, 20, 40, 60)).setTo(0);
  seg(cv::Rect(60, 20, 40, 60)).setTo(1);
  reg(cv::Rect(26, 24, 38, 56)).setTo(1);  // region 1 is segment 0's
  reg(cv::Rect(64, 24, 40, 56)).setTo(0);
  const colorize::Correspondence c = colorize::matchRegions(testContext(), seg, 2, reg, 2, {});
  REQUIRE(c.segment_region.size() == 2);
  CHECK(c.segment_region[0] == 1);
  CHECK(c.segment_region[1] == 0);
  CHECK(c.label_agreement > 0.8);
  colorize::CorrespondenceOptions rigid;
  rigid.nonrigid = false;
  const colorize::Correspondence r = colorize::matchRegions(testContext(), seg, 2, reg, 2, rigid);
  CAPTURE(c.label_agreement, r.label_agreement);
  CHECK(c.label_agreement >= r.label_agreement);
  CHECK_THROWS_AS(colorize::matchRegions(testContext(), cv::Mat(100, 120, CV_32SC1, cv::Scalar(-1)), 2, reg, 2, {}),
                  InvalidInput);
}

TEST_CASE("colorize: guided completion takes each hole pixel's patches from its guide's region", "[colorize]") {
  // Top half a red stripe texture, bottom half a blue one; the guide says which; a hole
  // across the boundary at another place is filled by label.
  const int W = 96, H = 96;
  cv::Mat img(H, W, CV_32FC3), guide(H, W, CV_32FC1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const bool top = (x < 48) ? y < 48 : y < 30;  // the boundary steps down on the left
      const float s = ((x / 3) % 2) ? 1.0f : 0.7f;
      img.at<cv::Vec3f>(y, x) = top ? cv::Vec3f(0.9f * s, 0.1f, 0.1f) : cv::Vec3f(0.1f, 0.1f, 0.9f * s);
      guide.at<float>(y, x) = top ? 0.0f : 1.0f;
    }
  cv::Mat hole(H, W, CV_8UC1, cv::Scalar(0));
  hole(cv::Rect(52, 16, 30, 30)).setTo(255);  // straddles the right half's boundary at y = 30
  InpaintOptions io;
  const InpaintResult g = inpaint(testContext(), img, hole, io, 3, {}, InpaintGuides{guide, {}});
  int right = 0, n = 0;
  for (int y = 16; y < 46; ++y)
    for (int x = 52; x < 82; ++x) {
      const cv::Vec3f c = g.image.at<cv::Vec3f>(y, x);
      const bool top = y < 30;
      right += top ? c[0] > c[2] : c[2] > c[0];
      ++n;
    }
  CAPTURE(right, n);
  CHECK(double(right) / n > 0.9);
  // Guides of the wrong size are refused.
  CHECK_THROWS_AS(inpaint(testContext(), img, hole, io, 3, {}, InpaintGuides{cv::Mat(10, 10, CV_32FC1), {}}), InvalidInput);
}

TEST_CASE("colorize: seam levelling reduces the colour jump between views", "[colorize]") {
  const int W = 64, H = 48;
  cv::Mat tex(H, W, CV_32FC3), view(H, W, CV_32SC1, cv::Scalar(-1));
  for (int y = 4; y < H - 4; ++y)
    for (int x = 4; x < W - 4; ++x) {
      const bool a = x < W / 2;
      view.at<int>(y, x) = a ? 0 : 1;
      const float t = 0.3f + 0.2f * float(y) / float(H);
      tex.at<cv::Vec3f>(y, x) = a ? cv::Vec3f(t, t, t) : cv::Vec3f(t + 0.2f, t + 0.15f, t + 0.1f);
    }
  cv::Mat before = tex.clone();
  const colorize::SeamReport r = colorize::levelSeams(testContext(), tex, view, {});
  CAPTURE(r.mean_jump_before, r.mean_jump_after, r.seam_texels);
  CHECK(r.seam_texels > 0);
  CHECK(r.mean_jump_after < 0.2 * r.mean_jump_before);
  // Texels outside every view are untouched.
  CHECK(tex.at<cv::Vec3f>(0, 0) == before.at<cv::Vec3f>(0, 0));
  colorize::SeamOptions off;
  off.enabled = false;
  cv::Mat t2 = before.clone();
  const colorize::SeamReport r2 = colorize::levelSeams(testContext(), t2, view, off);
  CHECK(r2.mean_jump_after == r2.mean_jump_before);
  CHECK(cv::norm(t2, before, cv::NORM_INF) == 0);
}

}  // namespace retex::test

namespace retex::test {

// The colorization synthesizes the estimated and the back view from one source guide: a
// guided synthesis must leave the caller's guides as they were (lib/synth rescaled a CV_32F
// guide in place, so the second view saw the labels pre-scaled and matched its seat to the
// background).
TEST_CASE("colorize: a guided synthesis leaves the caller's guides unchanged", "[colorize]") {
  cv::Mat src(48, 64, CV_32FC3, cv::Scalar(0.8, 0.1, 0.1)), sl(48, 64, CV_32F, cv::Scalar(0));
  src(cv::Rect(32, 0, 32, 48)).setTo(cv::Scalar(1, 1, 1));
  sl(cv::Rect(32, 0, 32, 48)).setTo(2);
  src(cv::Rect(10, 10, 12, 12)).setTo(cv::Scalar(0.1, 0.1, 0.8));
  sl(cv::Rect(10, 10, 12, 12)).setTo(1);
  cv::Mat noise(src.size(), CV_32FC3);
  cv::RNG(3).fill(noise, cv::RNG::NORMAL, 0, 0.03);
  src += noise;
  // Target: labels 0 and 1 only (no 2): label 1 must come from the blue square.
  cv::Mat tl(48, 48, CV_32F, cv::Scalar(0));
  tl(cv::Rect(24, 0, 24, 48)).setTo(1);
  const cv::Mat sl_before = sl.clone(), tl_before = tl.clone();
  OptimizeOptions o;
  o.guide_weight = 3e4f;
  for (int call = 0; call < 2; ++call) {
    CAPTURE(call);
    const OptimizeResult r = synthesizeTexture(testContext(), src, tl.size(), o, std::uint64_t(call), sl, tl);
    CHECK(cv::norm(sl, sl_before, cv::NORM_INF) == 0);
    CHECK(cv::norm(tl, tl_before, cv::NORM_INF) == 0);
    CHECK(guideFidelity(r.nnf, sl, tl) > 0.95);
    const cv::Scalar right = cv::mean(r.image(cv::Rect(28, 4, 16, 40)));
    CHECK(right[2] > 0.6);  // blue, not the white of label 2
    CHECK(right[1] < 0.3);
  }
}

}  // namespace retex::test

namespace retex::test {

TEST_CASE("colorize: region shading has mean 1 per region and follows the ramp inside it", "[colorize]") {
  const int n = 64;
  cv::Mat photo(n, n, CV_32FC3), labels(n, n, CV_32SC1), mask(n, n, CV_8UC1, cv::Scalar(255));
  cv::Mat ramp(n, n, CV_32FC1);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const float s = 0.5f + 0.8f * float(x) / n;  // linear shading
      const bool left = x < n / 2;
      const cv::Vec3f albedo = left ? cv::Vec3f(0.6f, 0.2f, 0.1f) : cv::Vec3f(0.1f, 0.2f, 0.5f);
      cv::Vec3f c;
      for (int k = 0; k < 3; ++k) c[k] = std::pow(std::min(1.f, albedo[k] * s), 1 / 2.2f);
      photo.at<cv::Vec3f>(y, x) = c;
      labels.at<int>(y, x) = left ? 0 : 1;
      ramp.at<float>(y, x) = s;
    }
  colorize::Flattening f = colorize::flattenImage(photo, mask, {});
  colorize::applyRegionShading(f, photo, labels, 2, 2.0, 4.0);
  for (int r = 0; r < 2; ++r) {
    CAPTURE(r);
    const cv::Mat in = labels == r;
    CHECK(cv::mean(f.shading, in)[0] == Approx(1).margin(0.02));
    CHECK(colorize::shadingCorrelation(f.shading, ramp, in) > 0.8);
  }
  CHECK_THROWS_AS(colorize::applyRegionShading(f, photo, labels(cv::Rect(0, 0, 32, 32)).clone(), 2, 2.0, 4.0), InvalidInput);
  CHECK_THROWS_WITH(colorize::applyRegionShading(f, photo, labels, 2, -1.0, 4.0), Catch::Contains("shading_sigma"));
}

}  // namespace retex::test
