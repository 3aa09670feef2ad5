#include "pipelines/transfer/orientation.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "geom/uv_charts.h"

namespace retex::transfer {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrapDeg(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0) a += 360.0;
  return a - 180.0;
}

}  // namespace

void OrientationOptions::check() const {
  RETEX_CHECK_ARG(inlier_deg > 0 && inlier_deg <= 90, "inlier_deg", "inlier angle must be in (0, 90], got {}",
                  inlier_deg);
  RETEX_CHECK_ARG(min_inlier_fraction >= 0 && min_inlier_fraction <= 1, "min_inlier_fraction",
                  "must be in [0, 1], got {}", min_inlier_fraction);
}

cv::Vec3d patchTextureUp(const Patch& patch, double theta) {
  const cv::Vec3d u = -std::sin(theta) * patch.axis_x - std::cos(theta) * patch.axis_y;
  const double n = cv::norm(u);
  return n > 1e-12 ? u / n : u;
}

double patchTextureRotationDeg(const Patch& patch, double theta, const geom::UvChartOptions& charts,
                               bool* uses_forward) {
  const cv::Vec3d u = patchTextureUp(patch, theta);
  // Camera-facing normal: axis_x (image right) x axis_y (image down) points away from the camera.
  cv::Vec3d n = -patch.axis_x.cross(patch.axis_y);
  n /= std::max(1e-300, cv::norm(n));
  const cv::Vec3d up = charts.up / cv::norm(charts.up);
  const bool fwd = std::abs(n.dot(up)) > std::cos(charts.up_fallback_deg * kPi / 180);
  if (uses_forward) *uses_forward = fwd;
  const cv::Vec3d dir = fwd ? charts.forwardDirection() : up;
  cv::Vec3d r = dir - dir.dot(n) * n;
  r /= std::max(1e-300, cv::norm(r));
  return std::atan2(r.cross(u).dot(n), r.dot(u)) * 180 / kPi;
}

namespace {

// Area-weighted RANSAC over one kind's α_i (degrees), refined by the inliers' circular mean.
KindRotation vote(const std::vector<double>& alpha, const std::vector<double>& area, const OrientationOptions& o) {
  KindRotation k;
  k.voters = int(alpha.size());
  k.patch_rotation_deg = alpha;
  if (alpha.empty()) return k;
  double total = 0;
  for (double a : area) total += a;
  auto inlierArea = [&](double h) {
    double s = 0;
    for (size_t i = 0; i < alpha.size(); ++i)
      if (std::abs(wrapDeg(alpha[i] - h)) <= o.inlier_deg) s += area[i];
    return s;
  };
  double best = alpha[0], best_score = -1;
  for (double h : alpha) {
    const double s = inlierArea(h);
    if (s > best_score) {
      best_score = s;
      best = h;
    }
  }
  for (int rep = 0; rep < 2; ++rep) {
    double sx = 0, sy = 0;
    for (size_t i = 0; i < alpha.size(); ++i) {
      const double d = wrapDeg(alpha[i] - best);
      if (std::abs(d) <= o.inlier_deg) {
        sx += area[i] * std::cos(d * kPi / 180);
        sy += area[i] * std::sin(d * kPi / 180);
      }
    }
    if (sx != 0 || sy != 0) best = wrapDeg(best + std::atan2(sy, sx) * 180 / kPi);
  }
  for (double a : alpha) k.inliers += std::abs(wrapDeg(a - best)) <= o.inlier_deg;
  k.inlier_area_fraction = inlierArea(best) / total;
  if (k.inlier_area_fraction < o.min_inlier_fraction) return k;
  k.rotation_deg = best;
  k.source = "patches";
  return k;
}

}  // namespace

GroupOrientation groupOrientation(const MaterialGroup& group, const std::vector<Patch>& patches,
                                  const BaseTexture& texture, const geom::UvChartOptions& charts,
                                  const OrientationOptions& options) {
  options.check();
  charts.check();
  GroupOrientation out;
  if (!options.enabled || texture.plain || texture.reference_patch < 0) return out;
  std::vector<double> alpha[2], area[2];  // [0] up kind, [1] forward kind
  auto add = [&](int patch_index, double theta) {
    RETEX_CHECK(patch_index >= 0 && patch_index < int(patches.size()), "patch {} out of range", patch_index);
    const Patch& p = patches[size_t(patch_index)];
    if (cv::norm(p.axis_x.cross(p.axis_y)) < 1e-12) return;
    bool fwd = false;
    const double a = patchTextureRotationDeg(p, theta, charts, &fwd);
    alpha[fwd ? 1 : 0].push_back(a);
    area[fwd ? 1 : 0].push_back(std::max(1e-12, p.area_world));
    ++out.voters;
  };
  add(texture.reference_patch, 0.0);
  for (const Registration& r : texture.trust.registrations) {
    if (!r.success || r.b < 0 || r.b >= int(group.patches.size())) continue;
    add(group.patches[size_t(r.b)], std::atan2(r.transform(1, 0), r.transform(0, 0)));
  }
  out.up = vote(alpha[0], area[0], options);
  out.forward = vote(alpha[1], area[1], options);
  // A kind without voters continues the other across a fold (a seat meeting its back):
  // "up" on the back runs on as "backwards" = -forward on the seat, i.e. 180° apart.
  if (out.up.voters == 0 && out.forward.source == "patches") {
    out.up.rotation_deg = wrapDeg(out.forward.rotation_deg + 180.0);
    out.up.source = "continued";
  } else if (out.forward.voters == 0 && out.up.source == "patches") {
    out.forward.rotation_deg = wrapDeg(out.up.rotation_deg + 180.0);
    out.forward.source = "continued";
  }
  return out;
}

}  // namespace retex::transfer
