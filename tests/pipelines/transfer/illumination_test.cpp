// Stage 5: illumination estimation from same-reflectance pixel pairs on a shading basis.
#include <catch2/catch.hpp>

#include <array>
#include <map>
#include <sstream>

#include <Eigen/Dense>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "geom/mesh_fixtures.h"
#include "geom/shading.h"
#include "geom/views.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/gt_scenes.h"
#include "pipelines/transfer/illumination.h"
#include "pipelines/transfer/transfer_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

double pearson(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) { return pearsonOver(a, b, mask); }

cv::Mat luminance(const cv::Mat& rgb) {
  cv::Mat g;
  cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);
  return g;
}

// Relative L1 error of `x` against `albedo` after the best per-channel scale.
double reflectanceError(const cv::Mat& x, const cv::Mat& albedo, const cv::Mat& mask) {
  double err = 0, norm = 0;
  for (int c = 0; c < 3; ++c) {
    double xa = 0, xx = 0;
    for (int y = 0; y < x.rows; ++y)
      for (int i = 0; i < x.cols; ++i)
        if (mask.at<uchar>(y, i)) {
          const double u = x.at<cv::Vec3f>(y, i)[c], v = albedo.at<cv::Vec3f>(y, i)[c];
          xa += u * v;
          xx += u * u;
        }
    const double s = xa / xx;
    for (int y = 0; y < x.rows; ++y)
      for (int i = 0; i < x.cols; ++i)
        if (mask.at<uchar>(y, i)) {
          err += std::abs(s * x.at<cv::Vec3f>(y, i)[c] - albedo.at<cv::Vec3f>(y, i)[c]);
          norm += std::abs(albedo.at<cv::Vec3f>(y, i)[c]);
        }
  }
  return err / norm;
}

struct SphereScene {
  geom::RasterMaps maps;
  geom::ShadingBasis basis;
  cv::Mat albedo, label, mask;
};

// A UV sphere with a repeated three-colour cell pattern (16 x 8 cells over the UV square).
SphereScene sphereScene() {
  SphereScene s;
  const io::Mesh sphere = sphereMesh(48, 96);
  geom::ViewOptions vo;
  vo.width = vo.height = 160;
  const geom::Camera cam = geom::viewCamera(sphere, 3, vo);
  s.maps = geom::rasterize(testContext(), sphere, cam);
  geom::ShadingOptions so;
  so.lights = 100;
  so.shadows = false;  // a convex sphere casts no shadow on itself
  s.basis = geom::renderShadingBasis(testContext(), sphere, cam, so);
  const cv::Vec3f colors[3] = {{0.7f, 0.3f, 0.2f}, {0.2f, 0.5f, 0.7f}, {0.8f, 0.8f, 0.6f}};
  s.albedo = cv::Mat(s.maps.depth.size(), CV_32FC3, cv::Scalar::all(0));
  s.label = cv::Mat(s.maps.depth.size(), CV_8UC1, cv::Scalar(255));
  for (int y = 0; y < s.albedo.rows; ++y)
    for (int x = 0; x < s.albedo.cols; ++x) {
      if (s.maps.face.at<int>(y, x) < 0) continue;
      const cv::Vec2f uv = s.maps.uv.at<cv::Vec2f>(y, x);
      const int l = (int(uv[0] * 16) + 2 * int(uv[1] * 8)) % 3;
      s.label.at<uchar>(y, x) = uchar(l);
      s.albedo.at<cv::Vec3f>(y, x) = colors[l];
    }
  s.mask = s.maps.face >= 0;
  return s;
}

// Random pairs of pixels with the same cell colour, away from cell borders.
std::vector<transfer::PixelPair> samePairs(const cv::Mat& label, int count, std::uint64_t seed) {
  std::vector<std::vector<cv::Point>> by(3);
  for (int y = 1; y + 1 < label.rows; ++y)
    for (int x = 1; x + 1 < label.cols; ++x) {
      const uchar l = label.at<uchar>(y, x);
      if (l > 2) continue;
      bool inner = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) inner = inner && label.at<uchar>(y + dy, x + dx) == l;
      if (inner) by[l].push_back({x, y});
    }
  cv::RNG rng(seed);
  std::vector<transfer::PixelPair> out;
  for (int i = 0; i < count; ++i) {
    const auto& v = by[i % 3];
    out.push_back({v[rng.uniform(0, int(v.size()))], v[rng.uniform(0, int(v.size()))]});
  }
  return out;
}

}  // namespace

TEST_CASE("simplex projection", "[pipeline]") {
  const std::vector<double> p = transfer::projectToSimplex({0.5, 2.0, -1.0, 0.1});
  CHECK(p[0] + p[1] + p[2] + p[3] == Approx(1.0));
  CHECK(p[1] == Approx(1.0));
  const std::vector<double> q = transfer::projectToSimplex({0.2, 0.3, 0.5});
  CHECK(q[0] == Approx(0.2));
  CHECK(q[2] == Approx(0.5));
  const cv::Mat v(1, 3, CV_32FC1, cv::Scalar(0.3f));
  CHECK(transfer::linearToSrgb(transfer::srgbToLinear(v)).at<float>(0, 1) == Approx(0.3f).epsilon(1e-5));
}

TEST_CASE("sRGB decoding and encoding reach every channel of every pixel", "[pipeline]") {
  // A regression test: forEach<float> on a 3-channel Mat visited only the first third of
  // each row, so the photo the illumination was fitted to was two-thirds sRGB-encoded.
  for (const int channels : {1, 3, 4}) {
    cv::Mat v(3, 7, CV_32FC(channels), cv::Scalar::all(0.5));
    const cv::Mat lin = transfer::srgbToLinear(v);
    const cv::Mat back = transfer::linearToSrgb(lin);
    CAPTURE(channels);
    const float* l = lin.ptr<float>(0);
    const float* b = back.ptr<float>(0);
    for (int i = 0; i < 3 * 7 * channels; ++i) {
      CHECK(l[i] == Approx(0.21404f).epsilon(1e-4));  // IEC 61966-2-1: 0.5 -> 0.214041
      CHECK(b[i] == Approx(0.5f).epsilon(1e-5));
    }
  }
}

TEST_CASE("silhouette alignment maps S's coverage onto the object mask", "[pipeline]") {
  // The object: an ellipse; S's coverage: the same ellipse scaled by 1.06 / 0.95 and shifted.
  // The fitted map (photo pixel -> render pixel) must carry the one onto the other.
  const cv::Size size(161, 143);
  const cv::Point2d c(80, 70);
  cv::Mat mask(size, CV_8UC1, cv::Scalar(0)), coverage(size, CV_8UC1, cv::Scalar(0));
  cv::ellipse(mask, cv::Point(int(c.x), int(c.y)), {40, 30}, 20, 0, 360, 255, cv::FILLED);
  const double sx = 1.06, sy = 0.95, tx = 4, ty = -3;
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      // coverage(q) = mask(A^-1 q) with A q = (s (q - c) + c + t)
      const cv::Point2d q(x, y);
      const cv::Point2d p((q.x - c.x - tx) / sx + c.x, (q.y - c.y - ty) / sy + c.y);
      const cv::Point pi(int(std::lround(p.x)), int(std::lround(p.y)));
      if (pi.inside(cv::Rect({}, size)) && mask.at<uchar>(pi)) coverage.at<uchar>(y, x) = 255;
    }
  transfer::IlluminationOptions o;
  const transfer::SilhouetteAlignment a = transfer::alignSilhouette(coverage, mask, o);
  CAPTURE(a.iou_before, a.iou_after, a.warp);
  REQUIRE(a.applied);
  CHECK(a.iou_before < 0.85);
  CHECK(a.iou_after > 0.95);
  // The warp takes photo pixel p to render pixel A p.
  for (const cv::Point2d p : {c, c + cv::Point2d(30, 10), c + cv::Point2d(-20, 15)}) {
    const cv::Point2d want(sx * (p.x - c.x) + c.x + tx, sy * (p.y - c.y) + c.y + ty);
    const cv::Point2d got(a.warp(0, 0) * p.x + a.warp(0, 1) * p.y + a.warp(0, 2),
                          a.warp(1, 0) * p.x + a.warp(1, 1) * p.y + a.warp(1, 2));
    CHECK(cv::norm(got - want) < 1.0);
  }
  // alignImage resamples the render on the photo grid: the aligned coverage is the mask.
  const cv::Mat aligned = transfer::alignImage(coverage, a, true);
  CHECK(cv::countNonZero(aligned != mask) < 0.03 * cv::countNonZero(mask));

  // Already aligned: nothing to gain, the identity.
  const transfer::SilhouetteAlignment same = transfer::alignSilhouette(mask, mask, o);
  CHECK_FALSE(same.applied);
  CHECK(same.iou_after == Approx(1.0));
  // Switched off, or more distortion than allowed: the render as it is.
  o.align_silhouette = false;
  CHECK_FALSE(transfer::alignSilhouette(coverage, mask, o).applied);
  o.align_silhouette = true;
  o.align_max_scale = 0.03;
  CHECK_FALSE(transfer::alignSilhouette(coverage, mask, o).applied);
  // Empty coverage: identity, no throw; wrong types: an error naming the input.
  CHECK_FALSE(transfer::alignSilhouette(cv::Mat(size, CV_8UC1, cv::Scalar(0)), mask, {}).applied);
  CHECK_THROWS_AS(transfer::alignSilhouette(cv::Mat(size, CV_32FC1, cv::Scalar(0)), mask, {}), InvalidInput);
  o = {};
  o.align_blur_fraction = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

TEST_CASE("inverse-square falloff of point-light basis images", "[pipeline]") {
  // Identity camera at the origin looking down +z; a fronto-parallel plane at depth 2.
  geom::Camera cam;
  cam.width = 7;
  cam.height = 5;
  cam.K = cv::Matx33d(10, 0, 3.5, 0, 10, 2.5, 0, 0, 1);
  cv::Mat depth(5, 7, CV_32FC1, cv::Scalar(2.0f)), coverage(5, 7, CV_8UC1, cv::Scalar(255));
  coverage.at<uchar>(0, 0) = 0;
  std::vector<cv::Mat> images{cv::Mat(5, 7, CV_32FC1, cv::Scalar(0.5f)), cv::Mat(5, 7, CV_32FC1, cv::Scalar(1.0f))};
  const std::vector<cv::Vec3f> lights{{0, 0, 0}, {1, -1, 5}};
  transfer::applyInverseSquareFalloff(images, lights, depth, coverage, cam, 3.0);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) {
      CAPTURE(x, y);
      const cv::Vec3d P = cam.unproject(x + 0.5, y + 0.5, 2.0);
      for (size_t k = 0; k < 2; ++k) {
        const cv::Vec3d d = cv::Vec3d(lights[k][0], lights[k][1], lights[k][2]) - P;
        const double want = (k ? 1.0 : 0.5) * (x == 0 && y == 0 ? 1.0 : 9.0 / d.dot(d));
        CHECK(images[k].at<float>(y, x) == Approx(want).epsilon(1e-5));
      }
    }
  CHECK_THROWS_AS(transfer::applyInverseSquareFalloff(images, lights, depth, coverage, cam, 0.0), InvalidArgument);
  CHECK_THROWS_AS(transfer::applyInverseSquareFalloff(images, {lights[0]}, depth, coverage, cam, 1.0), InvalidInput);
  CHECK_THROWS_AS(transfer::applyInverseSquareFalloff(images, lights, depth(cv::Rect(0, 0, 3, 3)).clone(), coverage,
                                                      cam, 1.0),
                  InvalidInput);
  transfer::IlluminationOptions o;
  o.light_falloff = "sometimes";
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

TEST_CASE("illumination estimation recovers known lights on a textured sphere", "[pipeline]") {
  const SphereScene s = sphereScene();
  const int K = int(s.basis.images.size());
  // Pick two visible basis lights: the brightest on the object and one ~60-100 degrees from it.
  std::vector<double> mean(K);
  for (int k = 0; k < K; ++k) mean[k] = cv::mean(s.basis.images[k], s.mask)[0];
  const int k1 = int(std::max_element(mean.begin(), mean.end()) - mean.begin());
  int k2 = -1;
  for (int k = 0; k < K; ++k) {
    const double c = s.basis.directions[k].dot(s.basis.directions[k1]);
    if (c < 0.5 && c > -0.2 && mean[k] > 0.2 && (k2 < 0 || mean[k] > mean[k2])) k2 = k;
  }
  REQUIRE(k2 >= 0);
  // Coloured lights: warm key, cool fill; per channel the weights sum to 1.
  const double w1[3] = {0.8, 0.65, 0.5};
  cv::Mat shading(s.albedo.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < shading.rows; ++y)
    for (int x = 0; x < shading.cols; ++x)
      for (int c = 0; c < 3; ++c)
        shading.at<cv::Vec3f>(y, x)[c] =
            float(w1[c] * s.basis.images[k1].at<float>(y, x) + (1 - w1[c]) * s.basis.images[k2].at<float>(y, x));
  const cv::Mat photo = transfer::linearToSrgb(s.albedo.mul(shading));
  const auto pairs = samePairs(s.label, 10000, 7);
  const transfer::IlluminationEstimate e =
      transfer::estimateIllumination(photo, s.basis.images, s.basis.coverage, pairs);
  cv::Mat lit = s.mask & (luminance(shading) > 0.02f);
  const double r = pearson(luminance(e.shading), luminance(shading), lit);
  const double err_ours = reflectanceError(e.reflectance, s.albedo, lit);
  const double err_raw = reflectanceError(transfer::srgbToLinear(photo), s.albedo, lit);
  CAPTURE(k1, k2, r, err_ours, err_raw, e.energy, e.energy_uniform, e.pairs_used, e.coefficients[0][k1],
          e.coefficients[0][k2]);
  WARN("in-basis lights: shading Pearson " << r << ", reflectance error " << err_ours << " vs raw " << err_raw);
  CHECK(r >= 0.9);
  CHECK(err_ours < 0.5 * err_raw);
  CHECK(e.energy < e.energy_uniform);
  for (int c = 0; c < 3; ++c) {
    double sum = 0;
    for (double v : e.coefficients[c]) {
      CHECK(v >= 0);
      sum += v;
    }
    CHECK(sum == Approx(1.0).epsilon(1e-6));
  }
  const nlohmann::json j = transfer::lightsToJson(e, s.basis.directions);
  REQUIRE(!j["lights"].empty());
  CHECK(j["basis_size"] == K);
  CHECK(j["lights"][0]["rgb"].size() == 3);
}

TEST_CASE("illumination estimation approximates an off-basis light with ambient", "[pipeline]") {
  const SphereScene s = sphereScene();
  cv::Vec3f l(0.35f, -0.8f, 0.45f);
  l /= cv::norm(l);
  const cv::Mat S1 = lambert(s.maps, l, 0.0f);
  cv::Mat shading(s.albedo.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < shading.rows; ++y)
    for (int x = 0; x < shading.cols; ++x) {
      // Back-facing normals get no light (the sphere's outward normals; lambert takes |n.l|).
      const float d = s.maps.normal.at<cv::Vec3f>(y, x).dot(l);
      const float v = 0.15f + 0.85f * (d > 0 ? S1.at<float>(y, x) : 0.0f);
      shading.at<cv::Vec3f>(y, x) = cv::Vec3f::all(s.mask.at<uchar>(y, x) ? v : 0.0f);
    }
  const cv::Mat photo = transfer::linearToSrgb(s.albedo.mul(shading));
  const transfer::IlluminationEstimate e =
      transfer::estimateIllumination(photo, s.basis.images, s.basis.coverage, samePairs(s.label, 10000, 11));
  const double r = pearson(luminance(e.shading), luminance(shading), s.mask);
  const double err_ours = reflectanceError(e.reflectance, s.albedo, s.mask);
  const double err_raw = reflectanceError(transfer::srgbToLinear(photo), s.albedo, s.mask);
  CAPTURE(r, err_ours, err_raw);
  WARN("off-basis light + ambient: shading Pearson " << r << ", reflectance error " << err_ours << " vs raw "
                                                     << err_raw);
  CHECK(r >= 0.9);
  CHECK(err_ours < err_raw);
}

TEST_CASE("illumination estimation rejects bad inputs", "[pipeline]") {
  cv::Mat photo(8, 8, CV_32FC3, cv::Scalar::all(0.5)), cov(8, 8, CV_8UC1, cv::Scalar(255));
  std::vector<cv::Mat> basis{cv::Mat(8, 8, CV_32FC1, cv::Scalar(1))};
  CHECK_THROWS_AS(transfer::estimateIllumination(photo, basis, cov, {}), InvalidInput);
  CHECK_THROWS_AS(transfer::estimateIllumination(photo, {cv::Mat(4, 4, CV_32FC1)}, cov, {{{0, 0}, {1, 1}}}),
                  InvalidInput);
  transfer::IlluminationOptions bad;
  bad.rounds = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
}

}  // namespace retex::test

namespace retex::test {

// Same-reflectance pairs from the scene's true albedo (photo / true shading, linear): pixels
// more than 20 px apart whose albedo agrees within 2% per channel. This isolates stage 5 on
// real path-traced shading (soft shadows, interreflection, point lights, a rescaled proxy
// for the basis) from the quality of the patch correspondences.
std::vector<transfer::PixelPair> albedoPairs(const cv::Mat& albedo, const cv::Mat& eval, int count, std::uint64_t seed) {
  std::map<std::array<int, 3>, std::vector<cv::Point>> bins;
  for (int y = 0; y < albedo.rows; ++y)
    for (int x = 0; x < albedo.cols; ++x) {
      if (!eval.at<uchar>(y, x)) continue;
      const cv::Vec3f a = albedo.at<cv::Vec3f>(y, x);
      if (std::min({a[0], a[1], a[2]}) < 0.02f) continue;
      std::array<int, 3> key;
      for (int c = 0; c < 3; ++c) key[size_t(c)] = int(std::floor(std::log(a[c]) / 0.02));
      bins[key].push_back({x, y});
    }
  std::vector<const std::vector<cv::Point>*> usable;
  for (const auto& [k, v] : bins)
    if (v.size() >= 2) usable.push_back(&v);
  cv::RNG rng(seed);
  std::vector<transfer::PixelPair> out;
  for (int tries = 0; tries < 20 * count && int(out.size()) < count && !usable.empty(); ++tries) {
    const auto& v = *usable[size_t(rng.uniform(0, int(usable.size())))];
    const cv::Point a = v[size_t(rng.uniform(0, int(v.size())))], b = v[size_t(rng.uniform(0, int(v.size())))];
    if (cv::norm(a - b) > 20) out.push_back({a, b});
  }
  return out;
}

// HIDDEN ([.]): a measurement that FAILS today and is recorded in docs/transfer.md (on these
// scenes even the uniform mix of the proxy's basis divides the photo into a worse reflectance
// than the raw photo; the estimate does not beat it). Run it by name to reproduce the figures.
TEST_CASE("illumination on the ground-truth product photos against the true shading", "[.][pipeline][data]") {
  RETEX_REQUIRE_DATA(data, "transfer_scenes/pello");
  for (const char* scene : {"pello", "red_chair"}) {
    const fs::path dir = data / "transfer_scenes" / scene;
    const cv::Mat rgba = io::readImage(dir / "photo.png", {.channels = 4});
    cv::Mat photo, alpha;
    cv::cvtColor(rgba, photo, cv::COLOR_RGBA2RGB);
    cv::extractChannel(rgba, alpha, 3);
    const cv::Mat mask = alpha > 0.5f;
    const cv::Mat true_shading =
        transfer::srgbToLinear(io::readImage(dir / "shading.png", {.channels = 3, .keep_alpha = false}));
    const io::Mesh proxy = io::readMesh(dir / "proxy.obj");
    const geom::Camera camera = geom::readCamera(dir / "camera.json");
    const geom::ShadingBasis basis = geom::renderShadingBasis(testContext(), proxy, camera);
    // The white-albedo render clips at 1 on most lit surfaces: only unclipped pixels carry
    // the true shading (and a true albedo).
    cv::Mat shading_max;
    cv::reduce(true_shading.reshape(1, int(true_shading.total())), shading_max, 1, cv::REDUCE_MAX);
    shading_max = shading_max.reshape(1, true_shading.rows);
    // Diffuse textured parts only (the untextured chrome is specular, outside the Lambertian
    // basis), away from the silhouette (the proxy is rescaled, so its edges miss the photo's).
    const geom::RasterMaps maps = geom::rasterize(testContext(), proxy, camera, {.attributes = false});
    const nlohmann::json sj = nlohmann::json::parse(readBytes(dir / "scene.json"));
    cv::Mat diffuse = cv::Mat::zeros(photo.size(), CV_8UC1);
    for (const auto& [name, part] : sj["parts"].items())
      if (!part["texture"].is_null() && proxy.findPart(name) >= 0) diffuse |= maps.part == proxy.findPart(name);
    cv::Mat object = mask & (basis.coverage != 0) & diffuse;
    cv::erode(object, object, cv::getStructuringElement(cv::MORPH_RECT, {7, 7}));
    const cv::Mat eval = object & (luminance(true_shading) > 0.01f) & (shading_max < 0.97f);
    const cv::Mat albedo = transfer::srgbToLinear(photo) / (true_shading + cv::Scalar::all(1e-6));
    const std::vector<transfer::PixelPair> pairs = albedoPairs(albedo, eval, 20000, 5);
    const transfer::IlluminationEstimate e = transfer::estimateIllumination(photo, basis.images, basis.coverage, pairs);
    cv::Mat uniform(photo.size(), CV_32FC1, cv::Scalar(0));
    for (const cv::Mat& b : basis.images) uniform += b / double(basis.images.size());
    const double r = pearson(luminance(e.shading), luminance(true_shading), eval);
    const double r_uniform = pearson(uniform, luminance(true_shading), eval);
    const double err_ours = reflectanceError(e.reflectance, albedo, eval);
    const double err_raw = reflectanceError(transfer::srgbToLinear(photo), albedo, eval);
    {
      std::vector<float> ratio;
      const cv::Mat tl = luminance(true_shading);
      for (int y = 0; y < eval.rows; ++y)
        for (int x = 0; x < eval.cols; ++x)
          if (eval.at<uchar>(y, x)) ratio.push_back(uniform.at<float>(y, x) / tl.at<float>(y, x));
      std::sort(ratio.begin(), ratio.end());
      auto q = [&](double f) { return ratio[size_t(f * (ratio.size() - 1))]; };
      WARN(scene << ": uniform-mix / true shading quantiles 1% " << q(0.01) << " 10% " << q(0.1) << " 50% " << q(0.5)
                 << " 90% " << q(0.9) << " 99% " << q(0.99) << " over " << ratio.size() << " px");
    }
    const nlohmann::json lights = transfer::lightsToJson(e, basis.directions, 0.02);
    CAPTURE(scene, pairs.size(), e.pairs_used, r, r_uniform, err_ours, err_raw, lights.dump());
    WARN(scene << ": " << e.pairs_used << " albedo pairs; shading Pearson " << r << " (uniform mix " << r_uniform
               << "), reflectance error " << err_ours << " vs raw " << err_raw << "; lights " << lights["lights"].dump());
    CHECK(r > r_uniform);
    CHECK(err_ours < err_raw);
  }
}

}  // namespace retex::test

namespace retex::test {

namespace {

// Normalized Gaussian mean of `img` inside `m` (0/255).
cv::Mat meanInside(const cv::Mat& img, const cv::Mat& m, double sigma) {
  cv::Mat w, num, den, out;
  m.convertTo(w, CV_32F, 1.0 / 255);
  cv::GaussianBlur(img.mul(w), num, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
  cv::GaussianBlur(w, den, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
  cv::divide(num, cv::max(den, 1e-6), out);
  return out;
}

// Mean and standard deviation of log(img) over m.
std::pair<double, double> logStats(const cv::Mat& img, const cv::Mat& m) {
  double s = 0, ss = 0, n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      if (m.at<uchar>(y, x) && img.at<float>(y, x) > 1e-6f) {
        const double v = std::log(double(img.at<float>(y, x)));
        s += v, ss += v * v, n += 1;
      }
  if (n < 2) return {0, 0};
  return {s / n, std::sqrt(std::max(0.0, ss / n - s * s / n / n))};
}

}  // namespace

// Diagnostic (issue 17 item 5): on each ground-truth scene, how much of the true shading's
// variation the stationarity sets see against the texture's own slow variation, what the
// estimator gives on the photo and on a photo of constant reflectance (0.5 x the true
// shading), per part, and the oracle. RETEX_DIAG_PROXY=1: the proxy instead of the true
// mesh; RETEX_DUMP=dir: images.
TEST_CASE("scenes: illumination diagnostics per part", "[.][data]") {
  const char* only = std::getenv("RETEX_SCENE");
  for (const fs::path& dir : gtSceneDirs()) {
    if (only && dir.filename() != only) continue;
    auto sc = loadGtScene(dir);
    if (!sc || (sc->holdout && !std::getenv("RETEX_INCLUDE_HOLDOUT"))) continue;
    GtScene& s = *sc;
    const bool proxy = std::getenv("RETEX_DIAG_PROXY") != nullptr;
    const io::Mesh& mesh = proxy ? s.proxy : s.truth_mesh;
    const geom::RasterMaps maps = geom::rasterize(testContext(), mesh, s.camera, {.attributes = false});
    cv::Mat eval = s.mask & (maps.face >= 0);
    cv::erode(eval, eval, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
    geom::ShadingOptions so;
    const auto [lo, hi] = mesh.bounds();
    const double radii = std::getenv("RETEX_LIGHT_RADII") ? std::atof(std::getenv("RETEX_LIGHT_RADII")) : 4.0;
    so.light_distance = float(radii * 0.5 * (hi - lo).norm());
    const double radius = 0.5 * (hi - lo).norm();
    const geom::ShadingBasis basis0 =
        geom::renderShadingBasis(testContext(), geom::DeviceMesh::upload(testContext(), mesh, 0.0), s.camera, so);
    geom::ShadingBasis basis1 = basis0;
    for (cv::Mat& b : basis1.images) b = b.clone();
    transfer::applyInverseSquareFalloff(basis1.images, basis1.directions, maps.depth, basis1.coverage, s.camera,
                                        so.light_distance);
    cv::Mat regions(maps.part.size(), CV_32SC1, cv::Scalar(-1));
    maps.part.copyTo(regions, s.mask);
    cv::Mat photo;
    cv::cvtColor(s.photo, photo, cv::COLOR_RGBA2RGB);
    const cv::Mat lin = transfer::srgbToLinear(photo);
    const cv::Mat L = luminance(lin);
    const cv::Mat& T = s.true_shading;
    transfer::IlluminationOptions io;
    if (const char* n = std::getenv("RETEX_ILLUM_REG")) io.regularization = std::atof(n);
    if (const char* n = std::getenv("RETEX_STAT_SIGMA")) io.stationarity_sigma = std::atof(n);
    cv::Mat flat_photo;  // constant reflectance 0.5 under the true shading (white albedo 0.8)
    {
      cv::Mat t3;
      cv::merge(std::vector<cv::Mat>{T, T, T}, t3);
      flat_photo = transfer::linearToSrgb(cv::min(t3 * (0.5 / 0.8), 1.0));
    }
    std::ostringstream os;
    os << s.name << (proxy ? " proxy" : " truth") << ": radius " << radius << ", lights at " << so.light_distance
       << ", sigma " << io.stationarity_sigma << ", log-std of T " << logStats(T, eval).second;
    for (int fo = 0; fo < 2; ++fo) {
      const geom::ShadingBasis& basis = fo ? basis1 : basis0;
      const transfer::IlluminationEstimate est =
          transfer::estimateIllumination(photo, basis.images, basis.coverage, {}, io, regions);
      const transfer::IlluminationEstimate est_flat = std::getenv("RETEX_DIAG_FAST")
          ? est : transfer::estimateIllumination(flat_photo, basis.images, basis.coverage, {}, io, regions);
      const cv::Mat E = luminance(est.shading), EF = luminance(est_flat.shading);
      std::vector<cv::Point> px;
      cv::findNonZero(eval, px);
      Eigen::MatrixXd B(px.size(), basis.images.size());
      Eigen::VectorXd t(px.size());
      for (size_t i = 0; i < px.size(); ++i) {
        for (size_t k = 0; k < basis.images.size(); ++k) B(long(i), long(k)) = basis.images[k].at<float>(px[i]);
        t(long(i)) = T.at<float>(px[i]);
      }
      const Eigen::VectorXd c = nnlsFit(B, t);
      cv::Mat O(T.size(), CV_32F, cv::Scalar(0));
      for (size_t i = 0; i < px.size(); ++i) O.at<float>(px[i]) = float(B.row(long(i)).dot(c));
      os << "\n [" << (fo ? "falloff" : "cos only") << "] estimate r " << pearson(E, T, eval) << " E " << est.energy
         << " (uniform " << est.energy_uniform << "), constant-reflectance r " << pearson(EF, T, eval) << ", oracle r "
         << pearson(O, T, eval);
      for (int p = 0; p < mesh.partCount(); ++p) {
        const cv::Mat m = eval & (maps.part == p);
        const int n = cv::countNonZero(m);
        if (n < 20) {
          if (fo == 0) os << "\n  part " << mesh.part_names[size_t(p)] << ": " << n << " eval px";
          continue;
        }
        os << "\n  part " << mesh.part_names[size_t(p)];
        if (fo == 0) {
          cv::Mat reg = (regions == p);
          cv::erode(reg, reg, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
          const cv::Mat reg_eval = reg & eval;
          const cv::Mat Lm = meanInside(L, reg, io.stationarity_sigma), Tm = meanInside(T, reg, io.stationarity_sigma);
          cv::Mat Rm, Rpx;
          cv::divide(Lm, cv::max(Tm, 1e-6), Rm);
          cv::divide(L, cv::max(T, 1e-6), Rpx);
          const auto [tmu, tsd] = logStats(T, m);
          os << " (" << s.material_of[s.proxy_to_true.count(mesh.part_names[size_t(p)]) ? s.proxy_to_true[mesh.part_names[size_t(p)]] : mesh.part_names[size_t(p)]] << "): " << n
             << " eval px, T mean " << std::exp(tmu) << " log-std " << tsd << "; local means: log-std of T "
             << logStats(Tm, reg_eval).second << ", of photo/T (texture's slow variation) " << logStats(Rm, reg_eval).second
             << "; pixel photo/T log-std " << logStats(Rpx, m).second << ";";
        }
        os << " r estimate " << pearson(E, T, m) << ", constant-reflectance " << pearson(EF, T, m) << ", oracle "
           << pearson(O, T, m);
      }
      if (const char* d = std::getenv("RETEX_DUMP")) {
        const fs::path out = fs::path(d) / (s.name + (proxy ? "_proxy" : "_truth"));
        fs::create_directories(out);
        auto norm = [&](const cv::Mat& img, const cv::Mat& m) {
          double mx = 0;
          cv::Mat z = img.clone();
          cv::patchNaNs(z, 0);
          z.setTo(0, ~m);
          cv::minMaxLoc(z, nullptr, &mx, nullptr, nullptr, m);
          return cv::Mat(z / std::max(mx, 1e-9));
        };
        const cv::Mat obj = s.mask & (maps.face >= 0);
        const std::string v = fo ? "_falloff" : "_cos";
        io::writeImage(out / ("estimate" + v + ".png"), norm(E, obj));
        io::writeImage(out / ("estimate_constant_reflectance" + v + ".png"), norm(EF, obj));
        io::writeImage(out / ("oracle" + v + ".png"), norm(O, eval));
        if (fo == 0) {
          io::writeImage(out / "true_shading.png", norm(T, obj));
          io::writeImage(out / "photo_linear.png", norm(L, obj));
          cv::Mat R;
          cv::divide(L, cv::max(T, 1e-6), R);
          io::writeImage(out / "photo_over_truth.png", norm(R, eval));
          io::writeImage(out / "eval.png", eval);
        }
      }
    }
    WARN(os.str());
  }
}

}  // namespace retex::test
