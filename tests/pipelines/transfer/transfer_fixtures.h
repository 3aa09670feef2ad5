#pragma once
// Generated scenes shared by the transfer stage tests: box-built meshes with parts, a
// cylinder, photos synthesized from rasterized maps (texture by UV, Lambert shading).
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include <algorithm>

#include "io/mesh.h"
#include "pipelines/transfer/illumination.h"

namespace retex::test {

struct Box {
  std::string name;
  cv::Vec3f lo, hi;
};

// Boxes (each one part, each side its own vertices so normals are the side's), outward winding.
// UVs are world coordinates along the side's two axes (1 UV unit = 1 world unit).
// `inward`: names of boxes whose faces are wound inward (normals pointing into the box).
// `grid`: each side a grid x grid mesh of quads (2 grid^2 triangles per side); its vertices
// run row by row in serpentine order, so grid 1 gives the 4 corners in the order (0,0), (1,0),
// (1,1), (0,1).
inline io::Mesh boxesMesh(const std::vector<Box>& boxes, const std::vector<std::string>& inward = {}, int grid = 1) {
  io::MeshData d;
  const int n = grid;
  for (size_t b = 0; b < boxes.size(); ++b) {
    d.part_names.push_back(boxes[b].name);
    const cv::Vec3f lo = boxes[b].lo, hi = boxes[b].hi;
    const bool in = std::find(inward.begin(), inward.end(), boxes[b].name) != inward.end();
    for (int axis = 0; axis < 3; ++axis)
      for (int sign : {1, -1}) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        const int base = int(d.positions.size());
        auto coord = [&](int k, int i) { return i == 0 ? lo[k] : i == n ? hi[k] : lo[k] + (hi[k] - lo[k]) * float(i) / float(n); };
        for (int j = 0; j <= n; ++j)
          for (int s = 0; s <= n; ++s) {
            const int i = j % 2 == 0 ? s : n - s;
            OpenMesh::Vec3f p;
            p[axis] = sign > 0 ? hi[axis] : lo[axis];
            p[u] = coord(u, i);
            p[v] = coord(v, j);
            d.positions.push_back(p);
            d.uvs.push_back({p[u], p[v]});
          }
        auto at = [&](int i, int j) { return base + j * (n + 1) + (j % 2 == 0 ? i : n - i); };
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) {
            const int c[4] = {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)};
            std::vector<int> q = (sign > 0) != in ? std::vector<int>{0, 1, 2, 3} : std::vector<int>{0, 3, 2, 1};
            std::vector<int> a{c[q[0]], c[q[1]], c[q[2]]}, e{c[q[0]], c[q[2]], c[q[3]]};
            d.addFace(a, int(b), a);
            d.addFace(e, int(b), e);
          }
      }
  }
  return io::buildMesh(d, {}, "boxes");
}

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

// A Z-up chair: seat, back, four legs (mirror pairs across x and y).
inline std::vector<Box> chairBoxes() {
  const float l = 0.04f;
  return {{"seat", {-0.25f, -0.25f, 0.40f}, {0.25f, 0.25f, 0.48f}},
          {"back", {-0.25f, 0.19f, 0.48f}, {0.25f, 0.25f, 0.95f}},
          {"leg_a", {-0.25f, -0.25f, 0.0f}, {-0.25f + l, -0.25f + l, 0.40f}},
          {"leg_b", {0.25f - l, -0.25f, 0.0f}, {0.25f, -0.25f + l, 0.40f}},
          {"leg_c", {-0.25f, 0.25f - l, 0.0f}, {-0.25f + l, 0.25f, 0.40f}},
          {"leg_d", {0.25f - l, 0.25f - l, 0.0f}, {0.25f, 0.25f, 0.40f}}};
}
inline io::Mesh chairMesh(const std::vector<std::string>& inward = {}) { return boxesMesh(chairBoxes(), inward); }

// Open cylinder side (radius r, z in [0, h], `segments` facets) plus a top cap, parts
// "side" and "cap". UVs: (angle * r, z) on the side, (x, y) on the cap.
inline io::Mesh cylinderMesh(float r, float h, int segments) {
  io::MeshData d;
  d.part_names = {"side", "cap"};
  for (int s = 0; s <= segments; ++s) {
    const double a = 2 * CV_PI * s / segments;
    for (int k = 0; k < 2; ++k) {
      d.positions.push_back({float(r * std::cos(a)), float(r * std::sin(a)), k * h});
      d.uvs.push_back({float(a * r), k * h});
    }
  }
  for (int s = 0; s < segments; ++s) {
    const int i = 2 * s;
    std::vector<int> a{i, i + 2, i + 3}, b{i, i + 3, i + 1};
    d.addFace(a, 0, a);
    d.addFace(b, 0, b);
  }
  const int c = int(d.positions.size());
  d.positions.push_back({0, 0, h});
  d.uvs.push_back({0, 0});
  for (int s = 0; s < segments; ++s) {
    const int base = int(d.positions.size());
    for (int k = 0; k < 2; ++k) {
      const double a = 2 * CV_PI * (s + k) / segments;
      d.positions.push_back({float(r * std::cos(a)), float(r * std::sin(a)), h});
      d.uvs.push_back({float(r * std::cos(a)), float(r * std::sin(a))});
    }
    std::vector<int> f{c, base, base + 1};
    d.addFace(f, 1, f);
  }
  return io::buildMesh(d, {}, "cylinder");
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

// Lambert shading ambient + (1 - ambient) |n.l| (l in mesh coordinates, unit).
inline cv::Mat lambert(const geom::RasterMaps& maps, cv::Vec3f light, float ambient = 0.25f) {
  cv::Mat out(maps.depth.size(), CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x)
      if (maps.face.at<int>(y, x) >= 0)
        out.at<float>(y, x) = ambient + (1 - ambient) * std::abs(maps.normal.at<cv::Vec3f>(y, x).dot(light));
  return out;
}

// The camera the generated scenes photograph the chair with (32° field of view, size x size).
inline geom::Camera sceneCamera(int size) {
  geom::Camera c = geom::lookAt({1.0, -1.5, 1.7}, {0, 0, 0.45}, {0, 0, 1});
  const double f = 0.5 * size / std::tan(0.5 * 32.0 * CV_PI / 180);
  c.K = cv::Matx33d(f, 0, size / 2.0, 0, f, size / 2.0, 0, 0, 1);
  c.width = c.height = size;
  return c;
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

// The same camera with its rotation changed by `degrees` about camera axis `axis`, orbiting `center`.
inline geom::Camera orbit(const geom::Camera& c, const cv::Vec3d& center, int axis, double degrees) {
  cv::Vec3d v(0, 0, 0);
  v[axis] = degrees * CV_PI / 180;
  cv::Matx33d D;
  cv::Rodrigues(v, D);
  geom::Camera o = c;
  const cv::Vec3d cc = c.toCamera(center);
  o.R = D * c.R;
  o.t = cc - o.R * center;
  return o;
}

}  // namespace retex::test
