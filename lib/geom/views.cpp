#include "geom/views.h"

#include <cmath>

#include "core/error.h"

namespace retex::geom {

void ViewOptions::check() const {
  RETEX_CHECK_ARG(width > 0 && width <= (1 << 16), "width", "view width must be in [1, 65536], got {}", width);
  RETEX_CHECK_ARG(height > 0 && height <= (1 << 16), "height", "view height must be in [1, 65536], got {}", height);
  RETEX_CHECK_ARG(fov_degrees > 0 && fov_degrees < 170, "fov_degrees", "view fov_degrees must be in (0, 170), got {}",
                  fov_degrees);
  RETEX_CHECK_ARG(margin >= 0 && std::isfinite(margin), "margin", "view margin must be >= 0, got {}", margin);
  RETEX_CHECK_ARG(std::isfinite(cv::norm(up)) && cv::norm(up) > 0, "up", "view up vector must be non-zero and finite");
}

std::vector<cv::Vec3d> truncatedIcosahedronDirections() {
  const double phi = (1 + std::sqrt(5.0)) / 2;
  const cv::Vec3d base[3] = {{0, 1, 3 * phi}, {1, 2 + phi, 2 * phi}, {phi, 2, phi * phi * phi}};
  std::vector<cv::Vec3d> out;
  for (const cv::Vec3d& b : base)
    for (int k = 0; k < 3; ++k)
      for (int s = 0; s < 8; ++s) {
        cv::Vec3d v = b;
        bool skip = false;
        for (int i = 0; i < 3; ++i)
          if (s & (1 << i)) {
            if (v[i] == 0) skip = true;
            v[i] = -v[i];
          }
        if (skip) continue;
        // Cyclic shift k: component j of the result is component (j - k) mod 3 of v.
        cv::Vec3d w;
        for (int j = 0; j < 3; ++j) w[j] = v[(j - k + 3) % 3];
        out.push_back(w / cv::norm(w));
      }
  return out;
}

BoundingSphere boundingSphere(const io::Mesh& mesh) {
  RETEX_CHECK_INPUT(mesh.vertexCount() > 0, "mesh", "mesh has no vertices");
  auto [lo, hi] = mesh.bounds();
  BoundingSphere s;
  s.center = cv::Vec3d((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0);
  s.radius = 0.5 * std::sqrt(double(hi[0] - lo[0]) * (hi[0] - lo[0]) + double(hi[1] - lo[1]) * (hi[1] - lo[1]) +
                             double(hi[2] - lo[2]) * (hi[2] - lo[2]));
  RETEX_CHECK_INPUT(s.radius > 0 && std::isfinite(s.radius), "mesh", "mesh has zero or non-finite extent");
  return s;
}

namespace {

Camera frame(const BoundingSphere& sphere, const cv::Vec3d& dir, const ViewOptions& o) {
  const double r = sphere.radius * (1 + o.margin);
  const double half_side = std::min(o.width, o.height) / 2.0;
  const cv::Vec3d up = o.up / cv::norm(o.up);
  // Looking along ±up: the coordinate axis least aligned with up stands in.
  cv::Vec3d fallback(0, 0, 0);
  {
    int k = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(up[i]) < std::abs(up[k])) k = i;
    fallback[k] = 1;
  }
  const cv::Vec3d chosen_up = std::abs(up.dot(dir)) > 0.999 ? fallback : up;
  double f, dist;
  if (o.orthographic) {
    f = half_side / r;
    dist = 2 * r;
  } else {
    const double half = o.fov_degrees * CV_PI / 360.0;
    f = half_side / std::tan(half);
    dist = r / std::sin(half);
  }
  Camera cam = lookAt(sphere.center + dist * dir, sphere.center, chosen_up);
  cam.width = o.width;
  cam.height = o.height;
  cam.orthographic = o.orthographic;
  cam.K = cv::Matx33d(f, 0, o.width / 2.0, 0, f, o.height / 2.0, 0, 0, 1);
  return cam;
}

}  // namespace

Camera viewCamera(const io::Mesh& mesh, int index, const ViewOptions& options) {
  options.check();
  RETEX_CHECK_ARG(index >= 0 && index < kViewCount, "view", "view index must be in [0, {}], got {}", kViewCount - 1,
                  index);
  return frame(boundingSphere(mesh), truncatedIcosahedronDirections()[index], options);
}

std::vector<Camera> viewCameras(const io::Mesh& mesh, const ViewOptions& options) {
  options.check();
  const BoundingSphere s = boundingSphere(mesh);
  std::vector<Camera> out;
  for (const cv::Vec3d& d : truncatedIcosahedronDirections()) out.push_back(frame(s, d, options));
  return out;
}

}  // namespace retex::geom
