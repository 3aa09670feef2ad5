#include "pipelines/retexture/plane.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/parse.h"

namespace retex::retexture {

void PlaneQuadOptions::check() const {
  for (const auto& p : corners)
    RETEX_CHECK_ARG(std::isfinite(p.x) && std::isfinite(p.y) && std::abs(p.x) < 1e6 && std::abs(p.y) < 1e6, "corners",
                    "quad corner ({}, {}) is not a finite image position", p.x, p.y);
  RETEX_CHECK_ARG(aspect == 0 || (aspect > 1e-3 && aspect < 1e3), "aspect",
                  "quad aspect must be 0 (from the view) or in (0.001, 1000), got {}", aspect);
  RETEX_CHECK_ARG(focal == 0 || (focal > 0 && focal < 1e7), "focal", "focal length must be 0 (estimated) or in (0, 1e7) pixels, got {}",
                  focal);
  RETEX_CHECK_ARG(default_focal_factor > 0 && default_focal_factor < 100, "default_focal_factor",
                  "default focal factor must be in (0, 100), got {}", default_focal_factor);
}

namespace {

cv::Vec3d homogeneous(const cv::Point2d& p) { return {p.x, p.y, 1.0}; }

// A vanishing point (centred image coordinates) at infinity when it lies farther than this many
// image sizes from the centre: its direction (x, y, 0) is used instead.
constexpr double kFarAway = 1e4;

cv::Vec3d vanishingPoint(const cv::Vec3d& a0, const cv::Vec3d& a1, const cv::Vec3d& b0, const cv::Vec3d& b1, double size,
                         bool* finite) {
  cv::Vec3d la = a0.cross(a1), lb = b0.cross(b1);
  la /= std::hypot(la[0], la[1]);
  lb /= std::hypot(lb[0], lb[1]);
  cv::Vec3d v = la.cross(lb);
  const double planar = std::hypot(v[0], v[1]);
  *finite = std::abs(v[2]) * kFarAway * size > planar;
  if (*finite) return v / v[2];
  // Parallel in the image: the direction of the edges (both lines' mean).
  cv::Vec3d d = (a1 - a0) / cv::norm(a1 - a0) + ((b1 - b0).dot(a1 - a0) >= 0 ? 1.0 : -1.0) * (b1 - b0) / cv::norm(b1 - b0);
  return {d[0], d[1], 0.0};
}

}  // namespace

PlaneMapping planeFromQuad(const PlaneQuadOptions& options, cv::Size image_size, const std::string& subject) {
  options.check();
  RETEX_CHECK(image_size.width > 0 && image_size.height > 0, "planeFromQuad: empty image size");
  const auto& q = options.corners;
  for (int i = 0; i < 4; ++i)
    RETEX_CHECK_INPUT(cv::norm(q[i] - q[(i + 1) % 4]) >= 1, subject, "quad corners {} and {} coincide", i + 1, (i + 1) % 4 + 1);
  // Convex and not degenerate: the four turns have one sign, the area is at least 4 px².
  double area = 0;
  int positive = 0, negative = 0;
  for (int i = 0; i < 4; ++i) {
    const cv::Point2d a = q[i], b = q[(i + 1) % 4], c = q[(i + 2) % 4];
    const double turn = (b - a).cross(c - b);
    positive += turn > 0;
    negative += turn < 0;
    area += a.cross(b) / 2;
  }
  RETEX_CHECK_INPUT(std::abs(area) >= 4, subject, "the quad's area is {:.3g} px²: give four distinct corners around the region",
                    std::abs(area));
  RETEX_CHECK_INPUT(positive == 4 || negative == 4, subject,
                    "the quad is not convex: give the corners in order around it (top-left, top-right, bottom-right, "
                    "bottom-left of the texture)");

  const cv::Point2d centre((image_size.width - 1) / 2.0, (image_size.height - 1) / 2.0);
  const double size = std::max(image_size.width, image_size.height);
  std::array<cv::Vec3d, 4> p;
  for (int i = 0; i < 4; ++i) p[i] = homogeneous(q[i] - centre);
  bool finite1 = false, finite2 = false;
  const cv::Vec3d v1 = vanishingPoint(p[0], p[1], p[3], p[2], size, &finite1);  // edges 0-1 and 3-2 (texture u)
  const cv::Vec3d v2 = vanishingPoint(p[0], p[3], p[1], p[2], size, &finite2);  // edges 0-3 and 1-2 (texture v)

  PlaneMapping m;
  if (options.focal > 0) {
    m.focal = options.focal;
    m.focal_source = "given";
  } else {
    const double f2 = finite1 && finite2 ? -(v1[0] * v2[0] + v1[1] * v2[1]) : 0.0;
    const double f = f2 > 0 ? std::sqrt(f2) : 0.0;
    if (f > 0.1 * size && f < 50 * size) {
      m.focal = f;
      m.focal_source = "vanishing points";
    } else {
      m.focal = options.default_focal_factor * size;
      m.focal_source = "default";
    }
  }
  const double f = m.focal;
  // The vanishing line and the plane normal n = Kᵀ l (centred coordinates: K = diag(f, f, 1)).
  const cv::Vec3d l = v1.cross(v2);
  cv::Vec3d n(f * l[0], f * l[1], l[2]);
  RETEX_CHECK_INPUT(cv::norm(n) > 0, subject, "the quad's edges give no plane (its vanishing points coincide)");
  // The corners back-projected onto n·X = 1: all on the plane's visible side.
  std::array<cv::Vec3d, 4> X;
  int front = 0, back = 0;
  for (int i = 0; i < 4; ++i) {
    const cv::Vec3d ray(p[i][0] / f, p[i][1] / f, 1.0);
    const double d = n.dot(ray);
    front += d > 0;
    back += d < 0;
    X[i] = ray;
  }
  // The vanishing line of a convex quad never crosses it (it joins the diagonal points of the
  // complete quadrilateral, both outside), so all four corners are on one side.
  RETEX_CHECK(front == 4 || back == 4, "planeFromQuad: a convex quad's corners on both sides of its horizon");
  if (back == 4) n = -n;
  for (auto& x : X) x /= n.dot(x);
  const double width = (cv::norm(X[1] - X[0]) + cv::norm(X[2] - X[3])) / 2;
  const double height = (cv::norm(X[3] - X[0]) + cv::norm(X[2] - X[1])) / 2;
  if (options.aspect > 0) {
    m.aspect = options.aspect;
    m.aspect_source = "given";
  } else {
    m.aspect = width / height;
    m.aspect_source = "view";
  }
  m.normal = -n / cv::norm(n);
  m.tilt_deg = std::acos(std::min(1.0, std::abs(m.normal[2]))) * 180 / CV_PI;

  // The homography onto the rectangle (aspect × 1), then the texture unit.
  const std::vector<cv::Point2f> src{q[0], q[1], q[2], q[3]};
  const auto a = float(m.aspect);
  const std::vector<cv::Point2f> dst{{0, 0}, {a, 0}, {a, 1}, {0, 1}};
  cv::Matx33d h = cv::Matx33d(cv::getPerspectiveTransform(src, dst));
  const cv::Point2d mid = (q[0] + q[1] + q[2] + q[3]) / 4;
  const cv::Vec3d t = h * homogeneous(mid);
  if (t[2] < 0) h = -h;
  const double w = std::abs(t[2]), u = t[0] / t[2], v = t[1] / t[2];
  // Jacobian of (u, v) at the centroid; its smaller singular value -> one texture pixel per image pixel.
  const cv::Matx22d jac((h(0, 0) - u * h(2, 0)) / w, (h(0, 1) - u * h(2, 1)) / w, (h(1, 0) - v * h(2, 0)) / w,
                        (h(1, 1) - v * h(2, 1)) / w);
  cv::Mat sv;
  cv::SVD::compute(cv::Mat(jac), sv, cv::SVD::NO_UV);
  const double smallest = sv.at<double>(1);
  RETEX_CHECK_INPUT(smallest > 0 && std::isfinite(smallest), subject, "the quad gives a degenerate homography");
  const double scale = 1.0 / smallest;
  m.homography = cv::Matx33d(scale, 0, 0, 0, scale, 0, 0, 0, 1) * h;
  m.texture_size = {scale * m.aspect, scale};
  return m;
}

cv::Point2d planeUv(const PlaneMapping& plane, const cv::Point2d& p) {
  const cv::Vec3d t = plane.homography * homogeneous(p);
  if (!(t[2] > 1e-12)) return {NAN, NAN};
  return {t[0] / t[2], t[1] / t[2]};
}

cv::Mat planeField(const PlaneMapping& plane, const cv::Mat& roi) {
  RETEX_CHECK(roi.type() == CV_8UC1, "planeField: roi must be CV_8UC1");
  cv::Mat field(roi.size(), CV_32FC2, cv::Scalar(NAN, NAN));
  for (int y = 0; y < roi.rows; ++y) {
    const auto* r = roi.ptr<unsigned char>(y);
    auto* f = field.ptr<cv::Vec2f>(y);
    for (int x = 0; x < roi.cols; ++x)
      if (r[x]) {
        const cv::Point2d uv = planeUv(plane, {double(x), double(y)});
        f[x] = {float(uv.x), float(uv.y)};
      }
  }
  return field;
}

cv::Mat quadMask(const std::array<cv::Point2d, 4>& corners, cv::Size size) {
  cv::Mat mask(size, CV_8UC1, cv::Scalar(0));
  constexpr int kShift = 4;  // sub-pixel corners
  std::vector<cv::Point> pts;
  for (const auto& c : corners)
    pts.emplace_back(int(std::lround(c.x * (1 << kShift))), int(std::lround(c.y * (1 << kShift))));
  cv::fillConvexPoly(mask, pts, cv::Scalar(255), cv::LINE_8, kShift);
  return mask;
}

std::array<cv::Point2d, 4> parseQuad(const std::string& text, const std::string& subject) {
  const std::string form = "quad must be x1,y1,x2,y2,x3,y3,x4,y4 (image pixels: the texture's top-left, top-right, "
                           "bottom-right, bottom-left corners)";
  const std::optional<std::vector<double>> list = parseNumberList(text);
  RETEX_CHECK_INPUT(list.has_value(), subject, "{}, got '{}'", form, text);
  const std::vector<double>& v = *list;
  for (double x : v) RETEX_CHECK_INPUT(std::isfinite(x) && std::abs(x) < 1e6, subject, "{}, got '{}'", form, text);
  RETEX_CHECK_INPUT(v.size() == 8, subject, "{}: eight numbers, got {} in '{}'", form, v.size(), text);
  std::array<cv::Point2d, 4> q;
  for (int i = 0; i < 4; ++i) q[i] = {v[2 * i], v[2 * i + 1]};
  return q;
}

}  // namespace retex::retexture
