#pragma once
// Generated scenes shared by the vision and transfer tests (and the benchmarks): box-built
// meshes with parts (a Z-up chair), a cylinder with a cap, Lambert shading of rasterized
// maps, the chair's scene camera and small camera orbits.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include "io/mesh.h"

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
