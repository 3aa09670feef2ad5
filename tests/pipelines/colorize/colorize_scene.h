#pragma once
// A generated colorization scene: the box chair of tests/geom/scene_fixtures.h (Z-up), seat and
// legs one noisy colour, the back another, Lambert-lit, seen by the scene camera; RGBA photo.
#include <opencv2/core.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include "io/mesh.h"
#include "scene_fixtures.h"
#include "support/cl_support.h"

namespace retex::test {

struct ColorizeScene {
  io::Mesh mesh;
  geom::Camera camera;
  cv::Mat photo;                       // CV_32FC4 RGBA
  std::vector<cv::Vec3f> part_colour;  // per part, sRGB
};

inline ColorizeScene colorizeScene(int size) {
  ColorizeScene s;
  s.mesh = chairMesh();
  s.camera = sceneCamera(size);
  const cv::Vec3f red(0.75f, 0.2f, 0.15f), blue(0.15f, 0.3f, 0.75f);
  for (int p = 0; p < s.mesh.partCount(); ++p) s.part_colour.push_back(s.mesh.part_names[size_t(p)] == "back" ? blue : red);
  const geom::RasterMaps maps = geom::rasterize(testContext(), s.mesh, s.camera);
  cv::Vec3f light(0.3f, -0.5f, 0.8f);
  light /= float(cv::norm(light));
  const cv::Mat shade = lambert(maps, light, 0.5f);
  s.photo = cv::Mat(size, size, CV_32FC4, cv::Scalar(1, 1, 1, 0));
  cv::RNG rng(7);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const int part = maps.part.at<int>(y, x);
      if (part < 0) continue;
      const cv::Vec3f c = s.part_colour[size_t(part)];
      const float sh = shade.at<float>(y, x), n = float(rng.gaussian(0.02));
      s.photo.at<cv::Vec4f>(y, x) = cv::Vec4f(std::clamp(c[0] * sh + n, 0.f, 1.f), std::clamp(c[1] * sh + n, 0.f, 1.f),
                                              std::clamp(c[2] * sh + n, 0.f, 1.f), 1.f);
    }
  return s;
}

}  // namespace retex::test
