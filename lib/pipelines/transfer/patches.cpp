#include "pipelines/transfer/patches.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::transfer {

void PatchOptions::check() const {
  RETEX_CHECK_ARG(grid >= 1 && grid <= 1000, "grid", "grid must be in [1, 1000], got {}", grid);
  RETEX_CHECK_ARG(normal_degrees > 0 && normal_degrees < 90, "normal_degrees",
                  "normal_degrees must be in (0, 90), got {}", normal_degrees);
  RETEX_CHECK_ARG(depth_fraction > 0 && depth_fraction <= 1, "depth_fraction",
                  "depth_fraction must be in (0, 1], got {}", depth_fraction);
  RETEX_CHECK_ARG(min_area >= 1, "min_area", "min_area must be >= 1, got {}", min_area);
  RETEX_CHECK_ARG(max_side >= 3 && max_side <= 4095, "max_side", "max_side must be in [3, 4095], got {}", max_side);
  RETEX_CHECK_ARG(max_overlap > 0 && max_overlap <= 1, "max_overlap", "max_overlap must be in (0, 1], got {}",
                  max_overlap);
  RETEX_CHECK_ARG(texels_per_unit >= 0 && std::isfinite(texels_per_unit), "texels_per_unit",
                  "texels_per_unit must be >= 0 (0 = automatic), got {}", texels_per_unit);
  RETEX_CHECK_ARG(max_rectified_side >= 8 && max_rectified_side <= 8192, "max_rectified_side",
                  "max_rectified_side must be in [8, 8192], got {}", max_rectified_side);
}

namespace {

double cross2(const cv::Point2d& a, const cv::Point2d& b) { return a.x * b.y - a.y * b.x; }

// The 3D corners, the unfolded plane corners and the frame of a square (no sampling).
bool patchGeometry(Patch& p, const geom::RasterMaps& maps, const geom::Camera& camera) {
  const int x0 = p.square.x, y0 = p.square.y, s = p.square.width;
  const cv::Point2d corner_px[4] = {{double(x0), double(y0)}, {double(x0 + s), double(y0)},
                                    {double(x0 + s), double(y0 + s)}, {double(x0), double(y0 + s)}};
  const cv::Point near_px[4] = {{x0, y0}, {x0 + s - 1, y0}, {x0 + s - 1, y0 + s - 1}, {x0, y0 + s - 1}};
  for (int c = 0; c < 4; ++c) {
    const cv::Point q = near_px[c];
    const float depth = maps.depth.at<float>(q);
    if (maps.face.at<int>(q) < 0 || !std::isfinite(depth)) return false;
    const cv::Vec3d X = camera.unproject(q.x + 0.5, q.y + 0.5, depth);
    const cv::Vec3f nf = maps.face_normal.at<cv::Vec3f>(q);
    const cv::Vec3d n(nf[0], nf[1], nf[2]);
    const cv::Vec3d o = camera.unproject(corner_px[c].x, corner_px[c].y, 0.0);
    const cv::Vec3d d = camera.unproject(corner_px[c].x, corner_px[c].y, 1.0) - o;
    const double dn = d.dot(n);
    if (std::abs(dn) < 1e-12 * cv::norm(d)) return false;
    const double t = (X - o).dot(n) / dn;
    if (!(t > 0) || !std::isfinite(t)) return false;
    p.corners[c] = o + t * d;
  }
  const cv::Vec3d e1 = p.corners[1] - p.corners[0], e2 = p.corners[2] - p.corners[0], e3 = p.corners[3] - p.corners[0];
  const double l1 = cv::norm(e1);
  if (!(l1 > 0)) return false;
  const cv::Vec3d ex = e1 / l1;
  cv::Vec3d ey = e2 - e2.dot(ex) * ex;
  if (!(cv::norm(ey) > 1e-12 * l1)) return false;
  ey /= cv::norm(ey);
  p.axis_x = ex;
  p.axis_y = ey;
  p.unfolded[0] = {0, 0};
  p.unfolded[1] = {l1, 0};
  p.unfolded[2] = {e2.dot(ex), e2.dot(ey)};
  // Triangle 2 (TL, BR, BL) unfolded about TL-BR onto the side opposite TR, edge lengths kept.
  const cv::Point2d q2 = p.unfolded[2];
  const double e = std::hypot(q2.x, q2.y), a = cv::norm(e3), b = cv::norm(p.corners[3] - p.corners[2]);
  const cv::Point2d u = q2 * (1.0 / e);
  cv::Point2d w(-u.y, u.x);
  const double along = (a * a - b * b + e * e) / (2 * e);
  const double h = std::sqrt(std::max(0.0, a * a - along * along));
  if (cross2(q2, w) * cross2(q2, p.unfolded[1]) > 0) w = -w;
  p.unfolded[3] = u * along + w * h;
  p.area_world = 0.5 * cv::norm(e1.cross(e2)) + 0.5 * cv::norm(e2.cross(e3));
  return p.area_world > 0;
}

}  // namespace

double photoDensity(const Patch& patch) {
  return patch.area_world > 0 ? std::sqrt(double(patch.square.area()) / patch.area_world) : 0.0;
}

bool rectifyPatch(Patch& patch, const cv::Mat& photo, const cv::Mat& mask, const geom::RasterMaps& maps,
                  const geom::Camera& camera, double tpu, int max_side) {
  Patch p = patch;
  if (!patchGeometry(p, maps, camera)) return false;
  double minx = 0, miny = 0, maxx = 0, maxy = 0;
  for (const cv::Point2d& q : p.unfolded) {
    minx = std::min(minx, q.x);
    miny = std::min(miny, q.y);
    maxx = std::max(maxx, q.x);
    maxy = std::max(maxy, q.y);
  }
  const int w = int(std::ceil((maxx - minx) * tpu)), h = int(std::ceil((maxy - miny) * tpu));
  if (w < 1 || h < 1 || w > max_side || h > max_side) return false;
  p.origin = {minx, miny};
  cv::Mat map(h, w, CV_32FC2, cv::Scalar(-1, -1));
  p.mask = cv::Mat::zeros(h, w, CV_8UC1);
  const int tri[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const cv::Point2d q(minx + (x + 0.5) / tpu, miny + (y + 0.5) / tpu);
      for (const auto& t : tri) {
        const cv::Point2d a = p.unfolded[t[0]], b = p.unfolded[t[1]], c = p.unfolded[t[2]];
        const double area = cross2(b - a, c - a);
        if (std::abs(area) < 1e-300) continue;
        const double wb = cross2(q - a, c - a) / area, wc = cross2(b - a, q - a) / area, wa = 1 - wb - wc;
        const double eps = -1e-9;
        if (wa < eps || wb < eps || wc < eps) continue;
        const cv::Vec3d X = wa * p.corners[t[0]] + wb * p.corners[t[1]] + wc * p.corners[t[2]];
        const cv::Vec3d uvz = camera.project(X);
        if (!(uvz[2] > 0)) break;
        const float sx = float(uvz[0] - 0.5), sy = float(uvz[1] - 0.5);
        map.at<cv::Vec2f>(y, x) = {sx, sy};
        const int px = int(std::floor(uvz[0])), py = int(std::floor(uvz[1]));
        if (px >= 0 && py >= 0 && px < mask.cols && py < mask.rows && mask.at<uchar>(py, px))
          p.mask.at<uchar>(y, x) = 255;
        break;
      }
    }
  cv::remap(photo, p.image, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  p.image.setTo(cv::Scalar::all(0), p.mask == 0);
  p.source = map;
  patch = std::move(p);
  return true;
}

PatchSet extractPatches(const cv::Mat& photo, const cv::Mat& mask, const geom::RasterMaps& maps,
                        const geom::Camera& camera, const PatchOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!photo.empty() && photo.type() == CV_32FC3, "photo", "photo must be an RGB float image");
  RETEX_CHECK_INPUT(mask.size() == photo.size() && mask.type() == CV_8UC1, "mask",
                    "mask must be 8-bit single-channel of the photo's size");
  RETEX_CHECK_INPUT(maps.depth.size() == photo.size() && !maps.normal.empty() && !maps.face_normal.empty(), "camera",
                    "the render of the shape must have the photo's size and normals");
  const int W = photo.cols, H = photo.rows;
  // Surface points of every covered pixel.
  cv::Mat points(H, W, CV_32FC3, cv::Scalar::all(0));
  cv::Mat valid = cv::Mat::zeros(H, W, CV_8UC1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const float d = maps.depth.at<float>(y, x);
      const cv::Vec3f n = maps.normal.at<cv::Vec3f>(y, x);
      if (maps.face.at<int>(y, x) < 0 || !std::isfinite(d) || !mask.at<uchar>(y, x) || cv::norm(n) < 0.5) continue;
      points.at<cv::Vec3f>(y, x) = cv::Vec3f(camera.unproject(x + 0.5, y + 0.5, d));
      valid.at<uchar>(y, x) = 1;
    }
  PatchSet out;
  std::vector<cv::Point> nz;
  cv::findNonZero(mask, nz);
  RETEX_CHECK_INPUT(!nz.empty(), "mask", "mask is empty");
  const cv::Rect box = cv::boundingRect(nz);
  const double cos_eta = std::cos(options.normal_degrees * CV_PI / 180.0);
  std::vector<Patch> grown;
  for (int gy = 0; gy < options.grid; ++gy)
    for (int gx = 0; gx < options.grid; ++gx) {
      const int sx = box.x + int((gx + 0.5) * box.width / options.grid);
      const int sy = box.y + int((gy + 0.5) * box.height / options.grid);
      if (!valid.at<uchar>(sy, sx)) continue;
      ++out.seeds;
      const int part = maps.part.at<int>(sy, sx);
      const cv::Vec3f n0 = maps.normal.at<cv::Vec3f>(sy, sx);
      const cv::Vec3f X0 = points.at<cv::Vec3f>(sy, sx);
      const double tol = options.depth_fraction * maps.depth.at<float>(sy, sx);
      auto ok = [&](int x, int y) {
        if (x < 0 || y < 0 || x >= W || y >= H || !valid.at<uchar>(y, x)) return false;
        if (maps.part.at<int>(y, x) != part) return false;
        if (double(n0.dot(maps.normal.at<cv::Vec3f>(y, x))) < cos_eta) return false;
        return std::abs(double((points.at<cv::Vec3f>(y, x) - X0).dot(n0))) <= tol;
      };
      int r = 0;
      while (2 * (r + 1) + 1 <= options.max_side) {
        const int q = r + 1;
        bool good = true;
        for (int x = sx - q; x <= sx + q && good; ++x) good = ok(x, sy - q) && ok(x, sy + q);
        for (int y = sy - q + 1; y < sy + q && good; ++y) good = ok(sx - q, y) && ok(sx + q, y);
        if (!good) break;
        r = q;
      }
      const int side = 2 * r + 1;
      if (side * side <= options.min_area) continue;
      Patch p;
      p.square = cv::Rect(sx - r, sy - r, side, side);
      p.seed = {sx, sy};
      p.part = part;
      p.normal = cv::Vec3d(n0[0], n0[1], n0[2]);
      grown.push_back(std::move(p));
    }
  out.grown = int(grown.size());
  std::stable_sort(grown.begin(), grown.end(),
                   [](const Patch& a, const Patch& b) { return a.square.area() > b.square.area(); });
  cv::Mat taken = cv::Mat::zeros(H, W, CV_8UC1);
  std::vector<Patch> kept;
  for (Patch& p : grown) {
    const double overlap = double(cv::countNonZero(taken(p.square))) / p.square.area();
    if (overlap > options.max_overlap) continue;
    if (!patchGeometry(p, maps, camera)) continue;
    taken(p.square).setTo(1);
    kept.push_back(std::move(p));
  }
  double tpu = options.texels_per_unit;
  if (tpu == 0 && !kept.empty()) {
    std::vector<double> dens;
    for (const Patch& p : kept) dens.push_back(photoDensity(p));
    std::nth_element(dens.begin(), dens.begin() + dens.size() / 2, dens.end());
    tpu = dens[dens.size() / 2];
  }
  out.texels_per_unit = tpu;
  for (Patch& p : kept)
    if (rectifyPatch(p, photo, mask, maps, camera, tpu, options.max_rectified_side)) out.patches.push_back(std::move(p));
  return out;
}

}  // namespace retex::transfer
