#include "geom/camera.h"

#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "core/memory.h"
#include "core/fs.h"

namespace retex::geom {

cv::Vec3d Camera::project(const cv::Vec3d& world) const {
  const cv::Vec3d c = toCamera(world);
  double x = c[0], y = c[1];
  if (!orthographic) {
    x /= c[2];
    y /= c[2];
  }
  return {K(0, 0) * x + K(0, 1) * y + K(0, 2), K(1, 1) * y + K(1, 2), c[2]};
}

cv::Vec3d Camera::unproject(double u, double v, double depth) const {
  const double y = (v - K(1, 2)) / K(1, 1);
  const double x = (u - K(0, 2) - K(0, 1) * y) / K(0, 0);
  const cv::Vec3d c = orthographic ? cv::Vec3d(x, y, depth) : cv::Vec3d(x * depth, y * depth, depth);
  return R.t() * (c - t);
}

void Camera::check(const std::string& subject) const {
  RETEX_CHECK_INPUT(width > 0 && height > 0, subject, "camera size must be positive, got {}x{}", width, height);
  RETEX_CHECK_INPUT(width <= kMaxImageSide && height <= kMaxImageSide, subject,
                    "camera size {}x{} exceeds the largest supported side, {} pixels (the limit of --size)", width,
                    height, kMaxImageSide);
  for (int i = 0; i < 9; ++i)
    RETEX_CHECK_INPUT(std::isfinite(K.val[i]) && std::isfinite(R.val[i]), subject, "camera K and R must be finite");
  for (int i = 0; i < 3; ++i) RETEX_CHECK_INPUT(std::isfinite(t[i]), subject, "camera t must be finite");
  RETEX_CHECK_INPUT(K(0, 0) > 0 && K(1, 1) > 0, subject, "camera fx and fy must be positive, got {} and {}", K(0, 0),
                    K(1, 1));
  RETEX_CHECK_INPUT(K(1, 0) == 0 && K(2, 0) == 0 && K(2, 1) == 0 && K(2, 2) == 1, subject,
                    "camera K must have the form [[fx,s,cx],[0,fy,cy],[0,0,1]]");
  const cv::Matx33d e = R.t() * R - cv::Matx33d::eye();
  double worst = 0;
  for (int i = 0; i < 9; ++i) worst = std::max(worst, std::abs(e.val[i]));
  RETEX_CHECK_INPUT(worst < 1e-4, subject, "camera R is not orthonormal (|R^T R - I| = {:.3g})", worst);
  RETEX_CHECK_INPUT(cv::determinant(R) > 0, subject, "camera R is a reflection (det -1), not a rotation");
}

Camera lookAt(const cv::Vec3d& eye, const cv::Vec3d& target, const cv::Vec3d& up) {
  const cv::Vec3d f = target - eye;
  RETEX_CHECK_ARG(cv::norm(f) > 0, "eye", "lookAt: eye and target coincide");
  const cv::Vec3d z = f / cv::norm(f);
  // Camera y points down on screen: minus the part of `up` orthogonal to the view.
  const cv::Vec3d down = -(up - up.dot(z) * z);
  RETEX_CHECK_ARG(cv::norm(down) > 1e-9 * std::max(1.0, cv::norm(up)), "up",
                  "lookAt: up vector is zero or parallel to the viewing direction");
  const cv::Vec3d y = down / cv::norm(down);
  const cv::Vec3d x = y.cross(z);  // right-handed: x = y x z
  Camera cam;
  cam.R = cv::Matx33d(x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]);
  cam.t = -(cam.R * eye);
  return cam;
}

namespace {

double number(const nlohmann::json& j, const std::string& what, const std::string& subject) {
  RETEX_CHECK_INPUT(j.is_number(), subject, "camera field {} must be a number", what);
  return j.get<double>();
}

cv::Matx33d matrix3(const nlohmann::json& j, const char* name, const std::string& subject) {
  RETEX_CHECK_INPUT(j.contains(name), subject, "camera has no \"{}\"", name);
  const auto& m = j.at(name);
  RETEX_CHECK_INPUT(m.is_array() && m.size() == 3, subject, "camera \"{}\" must be a 3x3 array of numbers", name);
  cv::Matx33d out;
  for (int r = 0; r < 3; ++r) {
    RETEX_CHECK_INPUT(m[r].is_array() && m[r].size() == 3, subject, "camera \"{}\" must be a 3x3 array of numbers",
                      name);
    for (int c = 0; c < 3; ++c) out(r, c) = number(m[r][c], fmt::format("{}[{}][{}]", name, r, c), subject);
  }
  return out;
}

int positiveInt(const nlohmann::json& j, const char* name, const std::string& subject) {
  RETEX_CHECK_INPUT(j.contains(name), subject, "camera has no \"{}\"", name);
  const auto& v = j.at(name);
  RETEX_CHECK_INPUT(v.is_number_integer(), subject, "camera \"{}\" must be an integer", name);
  const auto n = v.get<long long>();
  RETEX_CHECK_INPUT(n > 0 && n <= (1 << 20), subject, "camera \"{}\" must be in [1, 1048576], got {}", name, n);
  return static_cast<int>(n);
}

}  // namespace

Camera cameraFromJson(const nlohmann::json& j, const std::string& subject) {
  RETEX_CHECK_INPUT(j.is_object(), subject, "a camera must be a JSON object");
  Camera cam;
  cam.width = positiveInt(j, "width", subject);
  cam.height = positiveInt(j, "height", subject);
  cam.K = matrix3(j, "K", subject);
  cam.R = matrix3(j, "R", subject);
  RETEX_CHECK_INPUT(j.contains("t"), subject, "camera has no \"t\"");
  const auto& t = j.at("t");
  RETEX_CHECK_INPUT(t.is_array() && t.size() == 3, subject, "camera \"t\" must be an array of 3 numbers");
  for (int i = 0; i < 3; ++i) cam.t[i] = number(t[i], fmt::format("t[{}]", i), subject);
  if (j.contains("orthographic")) {
    RETEX_CHECK_INPUT(j.at("orthographic").is_boolean(), subject, "camera \"orthographic\" must be true or false");
    cam.orthographic = j.at("orthographic").get<bool>();
  }
  cam.check(subject);
  return cam;
}

nlohmann::json cameraToJson(const Camera& cam) {
  auto rows = [](const cv::Matx33d& m) {
    nlohmann::json a = nlohmann::json::array();
    for (int r = 0; r < 3; ++r) a.push_back({m(r, 0), m(r, 1), m(r, 2)});
    return a;
  };
  nlohmann::json j{{"width", cam.width},
                   {"height", cam.height},
                   {"K", rows(cam.K)},
                   {"R", rows(cam.R)},
                   {"t", {cam.t[0], cam.t[1], cam.t[2]}}};
  if (cam.orthographic) j["orthographic"] = true;
  return j;
}

Camera readCamera(const fs::path& path) {
  const std::string text = readFile(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(fmt::format("camera file is not valid JSON: {}", e.what()), path.string());
  }
  return cameraFromJson(j, path.string());
}

void writeCamera(const fs::path& path, const Camera& camera) {
  camera.check(path.string());
  // nlohmann writes doubles with enough digits to round-trip.
  writeFileAtomic(path, cameraToJson(camera).dump(1) + "\n");
}

}  // namespace retex::geom
