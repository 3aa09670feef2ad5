// Ground-truth figures of a colorization (evaluate.h).
#include "pipelines/colorize/evaluate.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "geom/raster.h"
#include "geom/textured.h"
#include "geom/views.h"
#include "core/fs.h"
#include "io/image.h"
#include <fmt/format.h>

namespace retex::colorize {

void GtFigureOptions::check() const {
  recovery.check();
  RETEX_CHECK_ARG(azimuths >= 1 && azimuths <= 36, "azimuths", "azimuths must be in [1, 36], got {}", azimuths);
  RETEX_CHECK_ARG(max_tilt_deg >= 1 && max_tilt_deg <= 89, "max_tilt_deg", "max_tilt_deg must be in [1, 89], got {}",
                  max_tilt_deg);
  RETEX_CHECK_ARG(min_side >= 24, "min_side", "min_side must be at least 24, got {}", min_side);
}

namespace {

double toLinear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

// Rotation by `deg` about the unit axis `a` (Rodrigues).
cv::Matx33d rotation(const cv::Vec3d& a, double deg) {
  const double t = deg * CV_PI / 180, c = std::cos(t), s = std::sin(t);
  const cv::Matx33d K(0, -a[2], a[1], a[2], 0, -a[0], -a[1], a[0], 0);
  return cv::Matx33d::eye() + s * K + (1 - c) * K * K;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The largest axis-aligned square of pixels showing part `part` on faces within `tilt_deg` of
// vertical (`vertical`) or of horizontal (else) with respect to the unit `up`.
cv::Rect largestSquare(const geom::RasterMaps& maps, int part, const cv::Vec3d& up, bool vertical, double tilt_deg) {
  const double lim = std::sin(tilt_deg * CV_PI / 180), lim_h = std::cos(tilt_deg * CV_PI / 180);
  cv::Mat side(maps.face.size(), CV_32S, cv::Scalar(0));
  int best = 0;
  cv::Point at;
  for (int y = 0; y < side.rows; ++y)
    for (int x = 0; x < side.cols; ++x) {
      if (maps.face.at<int>(y, x) < 0 || maps.part.at<int>(y, x) != part) continue;
      const cv::Vec3f nf = maps.face_normal.at<cv::Vec3f>(y, x);
      const double c = std::abs(nf[0] * up[0] + nf[1] * up[1] + nf[2] * up[2]);
      if (vertical ? c > lim : c < lim_h) continue;
      const int a = y > 0 ? side.at<int>(y - 1, x) : 0, b = x > 0 ? side.at<int>(y, x - 1) : 0,
                d = (y > 0 && x > 0) ? side.at<int>(y - 1, x - 1) : 0;
      const int s = std::min({a, b, d}) + 1;
      side.at<int>(y, x) = s;
      if (s > best) best = s, at = {x, y};
    }
  return best > 0 ? cv::Rect(at.x - best + 1, at.y - best + 1, best, best) : cv::Rect();
}

}  // namespace

std::vector<geom::Camera> turnedCameras(const io::Mesh& mesh, const geom::Camera& camera, const cv::Vec3d& up_in, int count) {
  RETEX_CHECK_ARG(count >= 1, "azimuths", "at least one camera, got {}", count);
  RETEX_CHECK_ARG(cv::norm(up_in) > 0, "up", "up must be non-zero");
  const cv::Vec3d up = up_in / cv::norm(up_in);
  const cv::Vec3d c = geom::boundingSphere(mesh).center;
  std::vector<geom::Camera> out;
  for (int k = 0; k < count; ++k) {
    const cv::Matx33d Q = rotation(up, 360.0 * k / count);
    geom::Camera cam = camera;
    const cv::Vec3d centre = c + Q * (camera.center() - c);
    cam.R = camera.R * Q.t();
    cam.t = -(cam.R * centre);
    out.push_back(cam);
  }
  return out;
}

vision::TruthFrame truthInView(const cv::Mat& texture, double tpu, const geom::Camera& cam, const cv::Point2d& at, double depth,
                               const cv::Vec3d& normal_in, const cv::Vec3d& up) {
  const cv::Vec3d n = normal_in / cv::norm(normal_in);
  // The box projection's frame at density 1: surface offsets (right, down) -> native texels.
  vision::TruthFrame t = vision::boxProjectedTruth(texture, tpu, 1.0, n, up);
  cv::Vec3d us = up / cv::norm(up);
  us -= us.dot(n) * n;
  us /= cv::norm(us);
  const cv::Vec3d rs = us.cross(n);
  // The plane through the square's centre point, intersected with the rays of the pixels
  // half a pixel to either side: the image -> surface Jacobian.
  const cv::Vec3d P = cam.unproject(at.x, at.y, depth);
  auto onPlane = [&](double u, double v) {
    const cv::Vec3d a = cam.unproject(u, v, 1.0);
    const cv::Vec3d o = cam.orthographic ? cam.unproject(u, v, 0.0) : cam.center();
    const cv::Vec3d d = a - o;
    const double den = d.dot(n);
    if (std::abs(den) < 1e-12) throw InvalidInput("the face is seen edge-on", "camera");
    return o + d * ((P - o).dot(n) / den);
  };
  const cv::Vec3d Xu = onPlane(at.x + 0.5, at.y) - onPlane(at.x - 0.5, at.y);
  const cv::Vec3d Xv = onPlane(at.x, at.y + 0.5) - onPlane(at.x, at.y - 0.5);
  const cv::Matx22d B(rs.dot(Xu), rs.dot(Xv), -us.dot(Xu), -us.dot(Xv));
  t.J = t.J * B;
  return t;
}

std::vector<cv::Vec3d> partMeanColours(const Projection& p) {
  const int parts = p.uv_mesh.partCount();
  std::vector<cv::Vec3d> sum(static_cast<size_t>(parts), cv::Vec3d(0, 0, 0));
  std::vector<double> n(static_cast<size_t>(parts), 0);
  std::vector<int> part_of;
  for (auto f : p.uv_mesh.tri.faces()) part_of.push_back(p.uv_mesh.partOf(f));
  for (int y = 0; y < p.texture.rows; ++y)
    for (int x = 0; x < p.texture.cols; ++x) {
      const int f = p.texel_face.at<int>(y, x);
      if (f < 0 || f >= int(part_of.size())) continue;
      const cv::Vec3f c = p.texture.at<cv::Vec3f>(y, x);
      const int k = part_of[size_t(f)];
      if (k < 0 || k >= parts) continue;
      sum[size_t(k)] += cv::Vec3d(toLinear(c[0]), toLinear(c[1]), toLinear(c[2]));
      n[size_t(k)] += 1;
    }
  for (size_t k = 0; k < sum.size(); ++k)
    if (n[k] > 0) sum[k] /= n[k];
  return sum;
}

cv::Vec3d textureMeanLinear(const cv::Mat& srgb) {
  RETEX_CHECK_INPUT(!srgb.empty() && srgb.type() == CV_32FC3, "truth", "the true texture must be CV_32FC3");
  cv::Vec3d m(0, 0, 0);
  for (int y = 0; y < srgb.rows; ++y)
    for (int x = 0; x < srgb.cols; ++x) {
      const cv::Vec3f c = srgb.at<cv::Vec3f>(y, x);
      m += cv::Vec3d(toLinear(c[0]), toLinear(c[1]), toLinear(c[2]));
    }
  return m / double(srgb.total());
}

std::vector<double> gainMatchedDe00(const std::vector<cv::Vec3d>& rec, const std::vector<cv::Vec3d>& truth,
                                    const std::vector<char>& measured) {
  RETEX_CHECK_INPUT(rec.size() == truth.size() && rec.size() == measured.size(), "truth", "per-part sizes differ");
  double st = 0, sr = 0;
  for (size_t p = 0; p < rec.size(); ++p)
    if (measured[p]) st += truth[p][0] + truth[p][1] + truth[p][2], sr += rec[p][0] + rec[p][1] + rec[p][2];
  const double g = sr > 0 ? st / sr : 1;
  std::vector<double> out(rec.size(), -1);
  for (size_t p = 0; p < rec.size(); ++p)
    if (measured[p]) out[p] = vision::ciede2000(vision::labOfLinearRgb(rec[p] * g), vision::labOfLinearRgb(truth[p]));
  return out;
}

std::vector<PartFigures> evaluateAgainstTruth(cl::Context& ctx, const Projection& p, const std::vector<PartTruth>& truths,
                                              const geom::Camera& camera, const cv::Vec3d& up, const GtFigureOptions& o) {
  o.check();
  const int P = p.uv_mesh.partCount();
  RETEX_CHECK_INPUT(int(truths.size()) == P, "truth", "{} part truths for {} parts", truths.size(), P);
  std::vector<PartFigures> out(static_cast<size_t>(P));
  // Colour.
  const std::vector<cv::Vec3d> means = partMeanColours(p);
  std::vector<cv::Vec3d> tm(static_cast<size_t>(P), cv::Vec3d(0, 0, 0));
  std::vector<char> measured(static_cast<size_t>(P), 0);
  for (int k = 0; k < P; ++k)
    if (!truths[size_t(k)].texture.empty()) tm[size_t(k)] = textureMeanLinear(truths[size_t(k)].texture), measured[size_t(k)] = 1;
  const std::vector<double> de = gainMatchedDe00(means, tm, measured);
  for (int k = 0; k < P; ++k) out[size_t(k)].de00 = de[size_t(k)], out[size_t(k)].mean_linear = means[size_t(k)];
  // Texture, render by render.
  const geom::DeviceMesh dm = geom::DeviceMesh::upload(ctx, p.uv_mesh);
  geom::TexturedOptions to;
  to.shading = geom::TexturedShading::none;
  const cv::Vec3d u = up / cv::norm(up);
  // The frame's up on horizontal faces: the world axis most perpendicular to up.
  cv::Vec3d forward(0, 0, 0);
  {
    int a = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(u[i]) < std::abs(u[a])) a = i;
    if (a == 0 && std::abs(u[1]) <= std::abs(u[0])) a = 1;  // prefer y (the box projection's v on top faces)
    forward[a] = 1;
    forward -= forward.dot(u) * u;
    forward /= cv::norm(forward);
  }
  std::vector<std::vector<double>> bds(static_cast<size_t>(P)), scale(static_cast<size_t>(P)), orient(static_cast<size_t>(P));
  int render_index = 0;
  for (const geom::Camera& cam : turnedCameras(p.uv_mesh, camera, up, o.azimuths)) {
    const geom::RasterMaps maps = geom::rasterize(dm, cam).download();
    const cv::Mat rgba = geom::renderTextured(ctx, dm, cam, p.texture, to);
    cv::Mat rgb;
    cv::cvtColor(rgba, rgb, cv::COLOR_RGBA2RGB);
    cv::Mat shown;
    std::string notes;
    if (!o.dump_prefix.empty()) shown = rgb.clone();
    for (int k = 0; k < P; ++k) {
      const PartTruth& t = truths[size_t(k)];
      if (t.texture.empty()) continue;
      for (const bool vertical : {true, false}) {
        const cv::Rect sq = largestSquare(maps, k, u, vertical, o.max_tilt_deg);
        if (sq.width < o.min_side) continue;
        cv::Vec3d n(0, 0, 0);
        for (int y = sq.y; y < sq.br().y; ++y)
          for (int x = sq.x; x < sq.br().x; ++x) {
            const cv::Vec3f fn = maps.face_normal.at<cv::Vec3f>(y, x);
            n += cv::Vec3d(fn[0], fn[1], fn[2]);
          }
        n /= cv::norm(n);
        const cv::Point2d centre(sq.x + 0.5 * sq.width, sq.y + 0.5 * sq.height);
        const double depth = maps.depth.at<float>(int(centre.y), int(centre.x));
        const vision::TruthFrame frame =
            truthInView(t.texture, t.texels_per_unit, cam, centre, depth, n, vertical ? u : forward);
        vision::RecoveryOptions ro = o.recovery;
        ro.crop = std::min(ro.crop, sq.width);
        const vision::RecoveryFigures f = vision::measureRecovery(ctx, rgb(sq).clone(), frame, 0, ro);
        if (!shown.empty()) {
          cv::rectangle(shown, sq, vertical ? cv::Scalar(1, 0, 0) : cv::Scalar(0, 0, 1));
          notes += fmt::format("part {} {} square {}x{} at ({}, {}): bds {:.3f} scale {:.2f} orientation {:.0f}\n", k,
                               vertical ? "vertical" : "horizontal", sq.width, sq.height, sq.x, sq.y, f.bds, f.scale_ratio,
                               f.orientation_error_deg);
        }
        bds[size_t(k)].push_back(f.bds);
        scale[size_t(k)].push_back(f.scale_ratio);
        orient[size_t(k)].push_back(f.orientation_error_deg);
      }
    }
    if (!shown.empty()) {
      const std::string base = fmt::format("{}_r{}", o.dump_prefix, render_index);
      io::writeImage(base + ".png", shown);
      writeFileAtomic(base + ".txt", notes);
    }
    ++render_index;
  }
  for (int k = 0; k < P; ++k) {
    PartFigures& f = out[size_t(k)];
    f.squares = int(bds[size_t(k)].size());
    if (f.squares == 0) continue;
    f.bds = median(bds[size_t(k)]);
    f.scale_ratio = median(scale[size_t(k)]);
    f.orientation_error_deg = median(orient[size_t(k)]);
  }
  return out;
}

}  // namespace retex::colorize
