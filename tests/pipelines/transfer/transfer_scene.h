#pragma once
// A generated photo -> shape transfer scene shared by the pipeline and CLI tests: the
// part-segmented chair of transfer_fixtures.h (Z-up, UVs = world lengths on each side),
// textured with a real texture (../shared/data/textures, when present) or a generated
// weave, Lambert-lit by one light plus ambient in linear RGB, seen by a known camera.
#include <cmath>
#include <filesystem>
#include <string>

#include <opencv2/imgproc.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/illumination.h"
#include "pipelines/transfer/pipeline.h"
#include "pipelines/transfer/transfer_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

struct TransferScene {
  io::Mesh mesh;
  geom::Camera camera;
  cv::Mat texture;        // CV_32FC3 sRGB true texture (texels_per_uv texels per world unit)
  double texels_per_uv = 0;
  cv::Mat photo;          // CV_32FC4 sRGB RGBA (alpha = coverage)
  bool real_texture = false;
};

// The true texture: a 96x96 crop of gimp_burlap.png (a fabric) when the shared data is
// present, else a generated two-colour weave with noise.
inline cv::Mat sceneTexture(bool& real) {
  real = false;
  if (auto d = dataDir()) {
    const fs::path p = *d / "textures" / "gimp_burlap.png";
    if (fs::exists(p)) {
      cv::Mat t = io::readImage(p, {3, false});
      cv::Mat c = t(cv::Rect(0, 0, std::min(t.cols, 192), std::min(t.rows, 192))).clone();
      cv::resize(c, c, {96, 96}, 0, 0, cv::INTER_AREA);
      real = true;
      return c;
    }
  }
  return weaveTexture();
}

// Small, fast transfer options for the generated scenes: 256² base textures, `lights` basis
// lights with 256² shadow maps, a 24 x 24 seed grid.
inline transfer::TransferOptions smallTransferOptions(int lights, std::uint64_t seed) {
  transfer::TransferOptions o;
  o.texture_size = 256;
  o.shading.lights = lights;
  o.shading.shadow_map_size = 256;
  o.patches.grid = 24;
  o.seed = seed;
  return o;
}

// point_light: a point light 0.6 above the seat's front corner instead of the directional
// light (shading varies across every face, so dividing by S matters within a patch).
// texture: replaces the default texture when given (CV_32FC3 sRGB).
inline TransferScene transferScene(int size = 256, bool point_light = false, const cv::Mat& texture = {}) {
  TransferScene s;
  s.mesh = chairMesh();
  s.camera = sceneCamera(size);
  s.texture = texture.empty() ? sceneTexture(s.real_texture) : texture;
  s.texels_per_uv = 120;  // 96 texels = 0.8 world units: a few repeats per side, features a few photo pixels wide
  const geom::RasterMaps maps = geom::rasterize(testContext(), s.mesh, s.camera);
  cv::Vec3f light(0.3f, -0.5f, 0.8f);
  light /= float(cv::norm(light));
  cv::Mat shade = lambert(maps, light, 0.3f);
  if (point_light) {
    const cv::Vec3d lp(0.2, -0.3, 1.0);
    for (int y = 0; y < shade.rows; ++y)
      for (int x = 0; x < shade.cols; ++x) {
        if (maps.face.at<int>(y, x) < 0) continue;
        const cv::Vec3d P = s.camera.unproject(x + 0.5, y + 0.5, maps.depth.at<float>(y, x));
        cv::Vec3d L = lp - P;
        const double d2 = L.dot(L);
        L /= std::sqrt(d2);
        const cv::Vec3f n = maps.normal.at<cv::Vec3f>(y, x);
        const double c = std::abs(n[0] * L[0] + n[1] * L[1] + n[2] * L[2]);
        shade.at<float>(y, x) = float(std::min(1.0, 0.1 + 0.35 * c / d2));
      }
  }
  s.photo = shadedPhoto(maps, s.texture, s.texels_per_uv, shade);
  return s;
}

// Writes the scene as the CLI takes it: dir/photo.png, dir/chair.obj, dir/camera.json.
inline std::filesystem::path writeTransferScene(const std::filesystem::path& dir, int size) {
  const TransferScene s = transferScene(size);
  io::writeImage(dir / "photo.png", s.photo);
  io::writeMesh(dir / "chair.obj", s.mesh);
  geom::writeCamera(dir / "camera.json", s.camera);
  return dir;
}

}  // namespace retex::test
