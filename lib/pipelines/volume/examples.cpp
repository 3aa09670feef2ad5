#include "pipelines/volume/examples.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/rng.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "io/volume_model.h"
#include "pipelines/volume/model.h"

namespace retex::volume {

namespace {

constexpr double kPi = 3.14159265358979323846;

io::Mesh build(const io::MeshData& d) { return io::buildMesh(d, io::MeshBuildOptions{}, "generated mesh"); }

// Smooth value noise in [0, 1]: octaves of bilinearly upsampled random grids.
cv::Mat valueNoise(int side, Rng& rng, int base_cells, int octaves) {
  cv::Mat acc(side, side, CV_32F, cv::Scalar(0));
  float amp = 1.0f, total = 0.0f;
  for (int o = 0, cells = base_cells; o < octaves; ++o, cells *= 2, amp *= 0.5f) {
    cv::Mat g(cells + 1, cells + 1, CV_32F);
    for (int y = 0; y < g.rows; ++y)
      for (int x = 0; x < g.cols; ++x) g.at<float>(y, x) = rng.uniform();
    cv::Mat up;
    cv::resize(g, up, {side, side}, 0, 0, cv::INTER_CUBIC);
    acc += amp * up;
    total += amp;
  }
  acc /= total;
  cv::Mat c;
  cv::min(cv::max(acc, 0.0), 1.0, c);
  return c;
}

cv::Mat colourize(const cv::Mat& t, const cv::Vec3f& a, const cv::Vec3f& b) {
  cv::Mat out(t.size(), CV_32FC3);
  for (int y = 0; y < t.rows; ++y)
    for (int x = 0; x < t.cols; ++x) {
      const float v = t.at<float>(y, x);
      out.at<cv::Vec3f>(y, x) = a * (1 - v) + b * v;
    }
  return out;
}

// Dark spots (seeds) of radius r on a background.
void spots(cv::Mat& img, Rng& rng, int count, int r, const cv::Vec3f& colour) {
  for (int i = 0; i < count; ++i) {
    const cv::Point c(rng.uniformInt(0, img.cols - 1), rng.uniformInt(0, img.rows - 1));
    cv::ellipse(img, c, {r, std::max(1, r * 2 / 3)}, rng.uniform() * 180, 0, 360,
                cv::Scalar(colour[0], colour[1], colour[2]), -1, cv::LINE_AA);
  }
}

}  // namespace

io::Mesh ellipsoidMesh(const cv::Vec3d& c, const cv::Vec3d& r, int stacks, int slices) {
  RETEX_CHECK_ARG(stacks >= 3 && slices >= 3, "stacks", "an ellipsoid needs >= 3 stacks and slices");
  io::MeshData d;
  auto add = [&](double th, double ph) {
    d.positions.push_back(OpenMesh::Vec3f(float(c[0] + r[0] * std::sin(th) * std::cos(ph)), float(c[1] + r[1] * std::cos(th)),
                                          float(c[2] + r[2] * std::sin(th) * std::sin(ph))));
  };
  add(0, 0);  // north pole (+Y)
  for (int i = 1; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) add(kPi * i / stacks, 2 * kPi * j / slices);
  add(kPi, 0);  // south pole
  const int south = int(d.positions.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * slices + ((j % slices) + slices) % slices; };
  for (int j = 0; j < slices; ++j) d.addFace({0, ring(1, j + 1), ring(1, j)});
  for (int i = 1; i + 1 < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      d.addFace({ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)});
      d.addFace({ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)});
    }
  for (int j = 0; j < slices; ++j) d.addFace({south, ring(stacks - 1, j), ring(stacks - 1, j + 1)});
  return build(d);
}

io::Mesh cylinderMesh(double radius, double y0, double y1, int slices) {
  RETEX_CHECK_ARG(slices >= 3 && radius > 0 && y1 > y0, "slices", "a cylinder needs >= 3 slices, radius > 0, y1 > y0");
  io::MeshData d;
  for (double y : {y0, y1})
    for (int j = 0; j < slices; ++j) {
      const double a = 2 * kPi * j / slices;
      d.positions.push_back(OpenMesh::Vec3f(float(radius * std::cos(a)), float(y), float(radius * std::sin(a))));
    }
  d.positions.push_back(OpenMesh::Vec3f(0, float(y0), 0));
  d.positions.push_back(OpenMesh::Vec3f(0, float(y1), 0));
  const int cb = 2 * slices, ct = 2 * slices + 1;
  d.part_names = {"side", "caps"};
  for (int j = 0; j < slices; ++j) {
    const int a = j, b = (j + 1) % slices, at = a + slices, bt = b + slices;
    d.addFace({a, at, bt}, 0);
    d.addFace({a, bt, b}, 0);
    d.addFace({cb, a, b}, 1);
    d.addFace({ct, bt, at}, 1);
  }
  return build(d);
}

fs::path writeExampleModel(const std::string& name, const fs::path& dir, int side, std::uint64_t seed) {
  RETEX_CHECK_ARG(side >= 64 && side <= 1024, "side", "side must be in [64, 1024], got {}", side);
  RETEX_CHECK_ARG(name == "fruit" || name == "log" || name == "muscle", "name",
                  "unknown example '{}' (fruit, log, muscle)", name);
  fs::create_directories(dir);
  Rng rng(seed);
  io::VolumeModel m;
  auto region = [&](const std::string& n, const std::string& parent, io::VolumeTexture t, const cv::Vec3f& colour) {
    io::VolumeRegion r;
    r.name = n;
    r.mesh = n + ".obj";
    r.parent = parent;
    r.type = t;
    r.image = n + ".png";
    r.color = colour;
    return r;
  };
  io::MeshWriteOptions wo;
  if (name == "fruit") {
    io::writeMesh(dir / "skin.obj", ellipsoidMesh({0, 0, 0}, {1.0, 0.92, 1.0}, 20, 32), wo);
    io::writeMesh(dir / "flesh.obj", ellipsoidMesh({0, 0, 0}, {0.9, 0.82, 0.9}, 20, 32), wo);
    io::writeMesh(dir / "core.obj", ellipsoidMesh({0, 0.05, 0}, {0.32, 0.42, 0.32}, 14, 20), wo);
    io::writeImage(dir / "skin.png", colourize(valueNoise(side, rng, 6, 4), {0.35f, 0.02f, 0.04f}, {0.85f, 0.15f, 0.1f}));
    cv::Mat flesh = colourize(valueNoise(side, rng, 10, 3), {0.93f, 0.88f, 0.62f}, {0.98f, 0.96f, 0.8f});
    spots(flesh, rng, side / 2, 1, {0.8f, 0.72f, 0.45f});
    io::writeImage(dir / "flesh.png", flesh);
    cv::Mat core = colourize(valueNoise(side, rng, 8, 3), {0.85f, 0.78f, 0.55f}, {0.75f, 0.66f, 0.42f});
    spots(core, rng, side / 12, std::max(3, side / 24), {0.25f, 0.12f, 0.05f});
    io::writeImage(dir / "core.png", core);
    m.regions.push_back(region("skin", "", io::VolumeTexture::Isotropic, {0.7f, 0.1f, 0.08f}));
    m.regions.push_back(region("flesh", "skin", io::VolumeTexture::Isotropic, {0.95f, 0.9f, 0.7f}));
    m.regions.push_back(region("core", "flesh", io::VolumeTexture::Isotropic, {0.6f, 0.45f, 0.3f}));
  } else if (name == "muscle") {
    io::writeMesh(dir / "fascia.obj", ellipsoidMesh({0, 0, 0}, {1.0, 0.45, 0.45}, 20, 32), wo);
    io::writeMesh(dir / "fibres.obj", ellipsoidMesh({0, 0, 0}, {0.94, 0.4, 0.4}, 20, 32), wo);
    io::writeImage(dir / "fascia.png", colourize(valueNoise(side, rng, 8, 3), {0.85f, 0.8f, 0.75f}, {0.95f, 0.92f, 0.88f}));
    // Fibre bundles in cross-section: packed round cells, dark red with pale boundaries.
    cv::Mat cells(side, side, CV_32FC3, cv::Scalar(0.85, 0.7, 0.65));
    const cv::Mat shade = valueNoise(side, rng, 6, 2);
    for (int i = 0; i < side * side / 40; ++i) {
      const cv::Point c(rng.uniformInt(0, side - 1), rng.uniformInt(0, side - 1));
      const float v = shade.at<float>(c.y, c.x);
      cv::circle(cells, c, std::max(2, side / 40), cv::Scalar(0.45 + 0.2 * v, 0.08 + 0.05 * v, 0.08), -1, cv::LINE_AA);
    }
    io::writeImage(dir / "fibres.png", cells);
    m.regions.push_back(region("fascia", "", io::VolumeTexture::Isotropic, {0.9f, 0.85f, 0.8f}));
    io::VolumeRegion fib = region("fibres", "fascia", io::VolumeTexture::Oriented, {0.6f, 0.15f, 0.12f});
    // Fibres along the long axis, converging towards the ends.
    fib.arrows = {{{-0.7f, 0.2f, 0}, {1, -0.25f, 0}}, {{-0.7f, -0.2f, 0}, {1, 0.25f, 0}}, {{0, 0, 0}, {1, 0, 0}},
                  {{0, 0.3f, 0}, {1, 0, 0}},          {{0, 0, 0.3f}, {1, 0, 0}},          {{0, 0, -0.3f}, {1, 0, 0}},
                  {{0.7f, 0.2f, 0}, {1, 0.25f, 0}},   {{0.7f, -0.2f, 0}, {1, -0.25f, 0}}, {{0.7f, 0, 0.2f}, {1, 0, 0.25f}}};
    m.regions.push_back(fib);
  } else {
    io::writeMesh(dir / "bark.obj", cylinderMesh(1.0, -1.0, 1.0, 48), wo);
    io::writeMesh(dir / "wood.obj", cylinderMesh(0.88, -0.98, 0.98, 48), wo);
    io::writeMesh(dir / "pith.obj", cylinderMesh(0.08, -0.96, 0.96, 16), wo);
    cv::Mat bark = colourize(valueNoise(side, rng, 5, 4), {0.18f, 0.11f, 0.06f}, {0.42f, 0.3f, 0.18f});
    io::writeImage(dir / "bark.png", bark);
    // Growth rings: bands across the image height (8 rings), light early wood, dark late wood,
    // with grain noise; the bound strokes run along the top and bottom rows.
    const cv::Mat grain = valueNoise(side, rng, 12, 3);
    cv::Mat rings(side, side, CV_32FC3);
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) {
        const double ph = 8.0 * y / side + 0.15 * (grain.at<float>(y, x) - 0.5);
        const double f = ph - std::floor(ph);
        const float dark = float(std::pow(f, 4.0));
        const float g = 0.08f * (grain.at<float>(y, x) - 0.5f);
        rings.at<cv::Vec3f>(y, x) = cv::Vec3f(0.86f, 0.66f, 0.42f) * (1 - dark) + cv::Vec3f(0.5f, 0.3f, 0.15f) * dark +
                                    cv::Vec3f(g, g, g);
      }
    io::writeImage(dir / "wood.png", rings);
    io::writeImage(dir / "pith.png", colourize(valueNoise(side, rng, 8, 3), {0.45f, 0.3f, 0.16f}, {0.6f, 0.42f, 0.25f}));
    m.regions.push_back(region("bark", "", io::VolumeTexture::Isotropic, {0.3f, 0.2f, 0.1f}));
    io::VolumeRegion wood = region("wood", "bark", io::VolumeTexture::Layered, {0.8f, 0.6f, 0.4f});
    const float s = float(side);
    wood.stroke0 = {{0, 0.5f}, {s, 0.5f}};
    wood.stroke1 = {{0, s - 0.5f}, {s, s - 0.5f}};
    wood.bound0.surface = "pith";  // the pith's and the wood's sides (not their end caps)
    wood.bound0.part = "side";
    wood.bound1.surface = "wood";
    wood.bound1.part = "side";
    m.regions.push_back(wood);
    m.regions.push_back(region("pith", "wood", io::VolumeTexture::Isotropic, {0.5f, 0.35f, 0.2f}));
  }
  const fs::path file = dir / "model.json";
  saveVolumeModel(file, m);
  return file;
}

}  // namespace retex::volume
