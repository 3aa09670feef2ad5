#include "geom/up_axis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::geom {

void UpDetectOptions::check() const {
  RETEX_CHECK_ARG(slab > 0 && slab < 0.5, "slab", "must be in (0, 0.5), got {}", slab);
  RETEX_CHECK_ARG(margin >= 0 && margin < 1, "margin", "must be in [0, 1), got {}", margin);
}

std::string UpDetection::describe() const {
  const char* axis = up[2] > 0.5 ? "+Z" : "+Y";
  return fmt::format("{} ({}support +Z {:.2f}, +Y {:.2f})", axis, ambiguous ? "ambiguous, the default; " : "",
                     support_z, support_y);
}

double supportRatio(const io::Mesh& mesh, const cv::Vec3d& d_in, double slab) {
  RETEX_CHECK_INPUT(mesh.faceCount() > 0, "mesh", "mesh has no faces");
  const cv::Vec3d d = d_in / cv::norm(d_in);
  // An orthonormal frame (e0, e1) of the plane perpendicular to d.
  const cv::Vec3d helper = std::abs(d[0]) < 0.9 ? cv::Vec3d(1, 0, 0) : cv::Vec3d(0, 1, 0);
  const cv::Vec3d e0 = cv::normalize(helper - helper.dot(d) * d);
  const cv::Vec3d e1 = d.cross(e0);
  const auto& tri = mesh.tri;
  const double inf = std::numeric_limits<double>::infinity();
  double lo = inf, hi = -inf, a0 = inf, b0 = -inf, a1 = inf, b1 = -inf;
  for (auto v : tri.vertices()) {
    const auto& q = tri.point(v);
    const cv::Vec3d p(q[0], q[1], q[2]);
    lo = std::min(lo, p.dot(d));
    hi = std::max(hi, p.dot(d));
    a0 = std::min(a0, p.dot(e0));
    b0 = std::max(b0, p.dot(e0));
    a1 = std::min(a1, p.dot(e1));
    b1 = std::max(b1, p.dot(e1));
  }
  const double section = (b0 - a0) * (b1 - a1);
  if (!(hi > lo) || !(section > 0)) return 0;
  const double top = lo + slab * (hi - lo);
  std::vector<cv::Point2f> base;
  for (auto v : tri.vertices()) {
    const auto& q = tri.point(v);
    const cv::Vec3d p(q[0], q[1], q[2]);
    if (p.dot(d) <= top) base.emplace_back(float((p.dot(e0) - a0) / (b0 - a0)), float((p.dot(e1) - a1) / (b1 - a1)));
  }
  if (base.size() < 3) return 0;
  std::vector<cv::Point2f> hull;
  cv::convexHull(base, hull);
  const double area = cv::contourArea(hull);  // in the unit square: already divided by the section
  if (!(area > 0)) return 0;
  // The area-weighted surface centroid must stand over the support polygon.
  cv::Vec3d centroid(0, 0, 0);
  double total = 0;
  for (auto f : tri.faces()) {
    auto it = tri.cfv_iter(f);
    const auto p0 = tri.point(*it), p1 = tri.point(*++it), p2 = tri.point(*++it);
    const double a = 0.5 * double(((p1 - p0) % (p2 - p0)).norm());
    const auto c = (p0 + p1 + p2) / 3.0f;
    centroid += a * cv::Vec3d(c[0], c[1], c[2]);
    total += a;
  }
  if (!(total > 0)) return 0;
  centroid /= total;
  const cv::Point2f c2(float((centroid.dot(e0) - a0) / (b0 - a0)), float((centroid.dot(e1) - a1) / (b1 - a1)));
  // A small tolerance (1% of the footprint) for centroids on the hull's edge.
  if (cv::pointPolygonTest(hull, c2, true) < -0.01) return 0;
  return std::min(area, 1.0);
}

UpDetection detectUp(const io::Mesh& mesh, const UpDetectOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(mesh.faceCount() > 0, "mesh", "mesh has no faces");
  UpDetection r;
  r.support_z = supportRatio(mesh, {0, 0, 1}, options.slab);
  r.support_y = supportRatio(mesh, {0, 1, 0}, options.slab);
  if (r.support_y > r.support_z + options.margin) {
    r.up = {0, 1, 0};
  } else {
    r.up = {0, 0, 1};
    r.ambiguous = r.support_z <= r.support_y + options.margin;
  }
  return r;
}

}  // namespace retex::geom
