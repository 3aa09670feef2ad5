#pragma once
// Generated scenes shared by the transfer stage tests: photos synthesized from rasterized
// maps (texture by UV, Lambert shading) of the box-built meshes of geom/scene_fixtures.h.
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include "geom/scene_fixtures.h"  // tests/geom
#include "io/mesh.h"
#include "pipelines/transfer/illumination.h"

namespace retex::test {

// A generated 96x96 two-colour weave with noise (CV_32FC3 sRGB): the scenes' texture when
// the shared data is absent, and the benchmarks'.
inline cv::Mat weaveTexture() {
  cv::Mat t(96, 96, CV_32FC3);
  cv::RNG rng(5);
  for (int y = 0; y < t.rows; ++y)
    for (int x = 0; x < t.cols; ++x) {
      const bool warp = ((x / 6) + (y / 6)) % 2 == 0;
      const float n = float(rng.uniform(-0.05, 0.05));
      t.at<cv::Vec3f>(y, x) = warp ? cv::Vec3f(0.62f + n, 0.45f + n, 0.28f + n) : cv::Vec3f(0.38f + n, 0.26f + n, 0.15f + n);
    }
  return t;
}

// Mean run length of the thresholded checks of `image` along rows (true) or columns,
// inside `mask` eroded by 2.
inline double runLength(const cv::Mat& image, const cv::Mat& mask, bool rows) {
  cv::Mat inner;
  cv::erode(mask, inner, cv::Mat(), {-1, -1}, 2);
  double length = 0, transitions = 0;
  const int outer = rows ? image.rows : image.cols, n = rows ? image.cols : image.rows;
  for (int a = 0; a < outer; ++a) {
    int prev = -1;
    for (int b = 0; b < n; ++b) {
      const int y = rows ? a : b, x = rows ? b : a;
      if (!inner.at<uchar>(y, x)) {
        prev = -1;
        continue;
      }
      const int v = image.at<cv::Vec3f>(y, x)[0] > 0.5f;
      if (prev >= 0) {
        length += 1;
        transitions += v != prev;
      }
      prev = v;
    }
  }
  return transitions > 0 ? length / transitions : 0.0;
}

// The view the cylinder tests share: 448² pixels, 32° field of view, from (2.2, 0.3, 1.0)
// onto the cylinder's middle.
inline geom::Camera cylinderCamera() {
  geom::Camera cam = geom::lookAt({2.2, 0.3, 1.0}, {0, 0, 0.25}, {0, 0, 1});
  cam.width = cam.height = 448;
  const double f = 224 / std::tan(16 * CV_PI / 180);
  cam.K = cv::Matx33d(f, 0, 224, 0, f, 224, 0, 0, 1);
  return cam;
}

// Bilinear, wrap-around lookup of an RGB float texture at texel coordinates (x, y).
inline cv::Vec3f sampleWrap(const cv::Mat& tex, double x, double y) {
  const int W = tex.cols, H = tex.rows;
  const double fx = std::floor(x), fy = std::floor(y);
  const double ax = x - fx, ay = y - fy;
  auto at = [&](long xi, long yi) {
    xi %= W;
    yi %= H;
    if (xi < 0) xi += W;
    if (yi < 0) yi += H;
    return tex.at<cv::Vec3f>(int(yi), int(xi));
  };
  const long x0 = long(fx), y0 = long(fy);
  return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) + ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
}

// Albedo image: the texture at UV * texels_per_uv (wrapping), black off the mesh.
inline cv::Mat albedoFromUv(const geom::RasterMaps& maps, const cv::Mat& texture, double texels_per_uv) {
  cv::Mat out(maps.depth.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      if (maps.face.at<int>(y, x) < 0) continue;
      const cv::Vec2f uv = maps.uv.at<cv::Vec2f>(y, x);
      out.at<cv::Vec3f>(y, x) = sampleWrap(texture, uv[0] * texels_per_uv, uv[1] * texels_per_uv);
    }
  return out;
}

// The photo of a rendered mesh: albedoFromUv(texture) in linear RGB times `shade` (CV_32FC1),
// back to sRGB, alpha = coverage (CV_32FC4).
inline cv::Mat shadedPhoto(const geom::RasterMaps& maps, const cv::Mat& texture, double texels_per_uv,
                           const cv::Mat& shade) {
  const cv::Mat albedo = transfer::srgbToLinear(albedoFromUv(maps, texture, texels_per_uv));
  cv::Mat lit(albedo.size(), CV_32FC3);
  for (int y = 0; y < lit.rows; ++y)
    for (int x = 0; x < lit.cols; ++x) lit.at<cv::Vec3f>(y, x) = albedo.at<cv::Vec3f>(y, x) * shade.at<float>(y, x);
  std::vector<cv::Mat> ch;
  cv::split(transfer::linearToSrgb(lit), ch);
  cv::Mat alpha;
  cv::Mat(maps.face >= 0).convertTo(alpha, CV_32F, 1.0 / 255);
  ch.push_back(alpha);
  cv::Mat photo;
  cv::merge(ch, photo);
  return photo;
}

inline cv::Mat checkerboard(int size, int check) {
  cv::Mat t(size, size, CV_32FC3);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) t.at<cv::Vec3f>(y, x) = cv::Vec3f::all(((x / check + y / check) % 2) ? 0.9f : 0.1f);
  return t;
}

}  // namespace retex::test
