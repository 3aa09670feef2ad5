#pragma once
// Ground-truth scenes for the retexturing tests and benchmarks, rendered analytically:
// an orthographic camera looking down +z at a cylinder or a sinusoidally folded sheet
// (optionally rotated in the image plane), or a pleated sheet whose fold hides a strip of
// the surface behind its front layer (self-occlusion, Guo et al. §5.1), textured by a checkerboard in the surface's
// arc-length coordinates, lit by a directional light (Lambert, optional ambient term).
// Every pixel of the ROI has its true texture coordinates and true unit normal
// (camera frame: x right, y down, z forward, facing the camera: z < 0).
#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace retex::test {

enum class SurfaceKind { Cylinder, Fold, Pleat };

struct SceneSpec {
  SurfaceKind kind = SurfaceKind::Cylinder;
  int width = 256, height = 256;
  double rotation_deg = 0;     // image-plane rotation of the surface's axis
  double radius = 110;         // cylinder radius (pixels)
  double max_angle_deg = 70;   // cylinder: visible half-angle kept in the ROI
  double amplitude = 14;       // fold: depth amplitude (pixels)
  double wavelength = 90;      // fold: period along x' (pixels)
  // Pleat (a Z fold seen from the front): in the sheet's frame (x', z'), a front layer z' = 0
  // for x' <= 0 (the crease at x' = 0), a middle layer back to (-pleat_back, pleat_depth),
  // facing away, and a rear layer z' = pleat_depth for x' >= -pleat_back; the sheet is turned
  // by pleat_tilt_deg about the image's y axis (foreshortening). Arc-length u is continuous
  // on the surface, so the image shows a jump of pleatHiddenLength() across the crease.
  double pleat_crease = -10;   // pleat: x' of the crease relative to the image centre (rotated frame, pixels)
  double pleat_back = 30;      // pleat: how far the middle layer runs back (pixels)
  double pleat_depth = 16;     // pleat: depth between front and rear layers (pixels)
  double pleat_tilt_deg = 25;  // pleat: turn about the y axis, |tan| <= pleat_back / pleat_depth
  double roi_margin = 12;      // fold: ROI inset from the image border (pixels)
  double checker = 16;         // checkerboard period (texture pixels)
  cv::Vec3f albedo_a{0.9f, 0.85f, 0.8f}, albedo_b{0.25f, 0.3f, 0.35f};  // checker colours
  cv::Vec3d light{0, 0, -1};   // unit direction towards the light
  double ambient = 0.0;        // ambient fraction of the shading
  bool hole = false;           // cut a round hole into the ROI
};

struct Scene {
  cv::Mat image;    // CV_32FC3 RGB render
  cv::Mat roi;      // CV_8UC1
  cv::Mat normals;  // CV_32FC3 true normals (0,0,-1 outside)
  cv::Mat uv;       // CV_32FC2 true texture coordinates (NaN outside)
  cv::Mat shading;  // CV_32FC1 Lambert term
};

// The near-uniform-albedo variant of a spec (what shape-from-shading assumes).
inline SceneSpec weaklyTextured(SceneSpec s) {
  s.albedo_a = {0.92f, 0.9f, 0.88f};
  s.albedo_b = {0.86f, 0.84f, 0.83f};
  return s;
}

// Surface length hidden behind the pleat's crease: the middle layer plus the part of the
// rear layer behind the front one.
inline double pleatHiddenLength(const SceneSpec& s) {
  const double t = std::tan(s.pleat_tilt_deg * CV_PI / 180);
  return s.pleat_back + std::hypot(s.pleat_back, s.pleat_depth) - s.pleat_depth * t;
}

// The crease (the occluding boundary) as an image polyline from one side of the image to the other.
inline std::vector<cv::Point2d> pleatBoundary(const SceneSpec& s) {
  const double a = s.rotation_deg * CV_PI / 180, ca = std::cos(a), sa = std::sin(a);
  const cv::Point2d c((s.width - 1) / 2.0, (s.height - 1) / 2.0), o = c + s.pleat_crease * cv::Point2d(ca, sa);
  const double reach = double(s.width + s.height);
  const cv::Point2d dir(-sa, ca);
  return {o - reach * dir, o + reach * dir};
}

namespace detail {
// Surface point at rotated image coordinates (xr, yr) relative to the centre: true (u, v)
// and the normal in the rotated frame; false when outside the surface's visible part.
inline bool surfaceAt(const SceneSpec& s, const std::vector<double>& fold_s, double xr, double yr, cv::Point2d& uv,
                      cv::Vec3d& n) {
  if (s.kind == SurfaceKind::Cylinder) {
    const double sx = xr / s.radius;
    if (std::abs(sx) > std::sin(s.max_angle_deg * CV_PI / 180)) return false;
    const double phi = std::asin(sx);
    uv = {s.radius * phi, yr};
    n = {std::sin(phi), 0, -std::cos(phi)};
    return true;
  }
  if (s.kind == SurfaceKind::Pleat) {
    const double phi = s.pleat_tilt_deg * CV_PI / 180, c = std::cos(phi), sn = std::sin(phi);
    const double x = xr - s.pleat_crease;
    n = {-sn, 0, -c};  // front and rear layers face the camera; the middle layer is never seen
    if (x <= 0) {
      uv = {x / c, yr};  // front layer, arc length from the crease
    } else {
      const double xb = (x - s.pleat_depth * sn) / c;  // rear layer x'
      uv = {std::hypot(s.pleat_back, s.pleat_depth) + s.pleat_back + xb, yr};
    }
    return true;
  }
  const double k = 2 * CV_PI / s.wavelength;
  const double slope = s.amplitude * k * std::cos(k * xr);
  n = cv::normalize(cv::Vec3d(slope, 0, -1));
  // Arc length from the table (step 1/8 px, origin at xr = 0 -> index mid).
  const double pos = xr * 8 + double(fold_s.size() / 2);
  const int i = std::clamp(int(pos), 0, int(fold_s.size()) - 2);
  const double t = pos - i;
  uv = {fold_s[size_t(i)] * (1 - t) + fold_s[size_t(i) + 1] * t, yr};
  return true;
}
}  // namespace detail

// albedo(u, v) of a texture given in texture-pixel coordinates.
using Albedo = std::function<cv::Vec3f(double u, double v)>;

inline Albedo checkerAlbedo(const SceneSpec& s) {
  return [s](double u, double v) {
    const long a = long(std::floor(u / (s.checker / 2))), b = long(std::floor(v / (s.checker / 2)));
    return ((a + b) & 1) ? s.albedo_b : s.albedo_a;
  };
}

// Renders the scene with `albedo` (2x2 supersampled albedo, shading at the pixel centre).
inline Scene renderScene(const SceneSpec& s, const Albedo& albedo_fn = {}) {
  const Albedo albedo = albedo_fn ? albedo_fn : checkerAlbedo(s);
  Scene sc;
  sc.image = cv::Mat(s.height, s.width, CV_32FC3, cv::Scalar(0.2, 0.25, 0.2));
  sc.roi = cv::Mat(s.height, s.width, CV_8UC1, cv::Scalar(0));
  sc.normals = cv::Mat(s.height, s.width, CV_32FC3, cv::Scalar(0, 0, -1));
  sc.uv = cv::Mat(s.height, s.width, CV_32FC2, cv::Scalar(NAN, NAN));
  sc.shading = cv::Mat(s.height, s.width, CV_32FC1, cv::Scalar(0));
  std::vector<double> fold_s;
  if (s.kind == SurfaceKind::Fold) {
    const int half = 8 * (s.width + s.height);
    fold_s.resize(size_t(2 * half + 1));
    const double k = 2 * CV_PI / s.wavelength;
    auto ds = [&](double x) { const double sl = s.amplitude * k * std::cos(k * x); return std::sqrt(1 + sl * sl); };
    fold_s[size_t(half)] = 0;
    for (int i = half + 1; i <= 2 * half; ++i) {
      const double x = (i - half) / 8.0;
      fold_s[size_t(i)] = fold_s[size_t(i) - 1] + (ds(x - 0.125) + ds(x)) / 2 * 0.125;
    }
    for (int i = half - 1; i >= 0; --i) {
      const double x = (i - half) / 8.0;
      fold_s[size_t(i)] = fold_s[size_t(i) + 1] - (ds(x + 0.125) + ds(x)) / 2 * 0.125;
    }
  }
  const double a = s.rotation_deg * CV_PI / 180, ca = std::cos(a), sa = std::sin(a);
  const double cx = (s.width - 1) / 2.0, cy = (s.height - 1) / 2.0;
  auto toRot = [&](double x, double y) {
    const double dx = x - cx, dy = y - cy;
    return cv::Point2d(ca * dx + sa * dy, -sa * dx + ca * dy);
  };
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const cv::Point2d r = toRot(x, y);
      cv::Point2d uv;
      cv::Vec3d nr;
      if (!detail::surfaceAt(s, fold_s, r.x, r.y, uv, nr)) continue;
      // ROI inset from the image border (both kinds), optional hole.
      if (x < s.roi_margin || y < s.roi_margin || x > s.width - 1 - s.roi_margin || y > s.height - 1 - s.roi_margin)
        continue;
      if (s.hole && std::hypot(x - cx - s.width * 0.12, y - cy + s.height * 0.1) < s.width * 0.08) continue;
      // Rotate the normal back to the image frame.
      const cv::Vec3d n(ca * nr[0] - sa * nr[1], sa * nr[0] + ca * nr[1], nr[2]);
      const double lambert = std::max(0.0, n.dot(s.light));
      const double shade = s.ambient + (1 - s.ambient) * lambert;
      cv::Vec3f alb(0, 0, 0);
      for (int sy = 0; sy < 2; ++sy)
        for (int sx = 0; sx < 2; ++sx) {
          const cv::Point2d rs = toRot(x - 0.25 + 0.5 * sx, y - 0.25 + 0.5 * sy);
          cv::Point2d uvs;
          cv::Vec3d ns;
          if (!detail::surfaceAt(s, fold_s, rs.x, rs.y, uvs, ns)) uvs = uv;
          alb += 0.25f * albedo(uvs.x, uvs.y);
        }
      sc.roi.at<unsigned char>(y, x) = 255;
      sc.normals.at<cv::Vec3f>(y, x) = cv::Vec3f(float(n[0]), float(n[1]), float(n[2]));
      sc.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(float(uv.x), float(uv.y));
      sc.shading.at<float>(y, x) = float(shade);
      sc.image.at<cv::Vec3f>(y, x) = alb * float(shade);
    }
  return sc;
}

// Best similarity transform (complex a, b: t ≈ a z + b) from field to truth over `mask`
// pixels where both are finite; returns the mean |a z + b - t| and writes a, b.
struct Similarity {
  std::complex<double> a{1, 0}, b{0, 0};
  double mean_error = 0;
  int pixels = 0;
};

inline Similarity fitSimilarity(const cv::Mat& field, const cv::Mat& truth, const cv::Mat& mask) {
  std::vector<std::complex<double>> z, t;
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<unsigned char>(y, x)) continue;
      const cv::Vec2f f = field.at<cv::Vec2f>(y, x), g = truth.at<cv::Vec2f>(y, x);
      if (!std::isfinite(f[0]) || !std::isfinite(f[1]) || !std::isfinite(g[0]) || !std::isfinite(g[1])) continue;
      z.emplace_back(f[0], f[1]);
      t.emplace_back(g[0], g[1]);
    }
  Similarity s;
  s.pixels = int(z.size());
  if (z.empty()) return s;
  std::complex<double> mz(0), mt(0);
  for (size_t i = 0; i < z.size(); ++i) mz += z[i], mt += t[i];
  mz /= double(z.size());
  mt /= double(z.size());
  std::complex<double> num(0);
  double den = 0;
  for (size_t i = 0; i < z.size(); ++i) {
    num += std::conj(z[i] - mz) * (t[i] - mt);
    den += std::norm(z[i] - mz);
  }
  s.a = den > 0 ? num / den : std::complex<double>(1, 0);
  s.b = mt - s.a * mz;
  double e = 0;
  for (size_t i = 0; i < z.size(); ++i) e += std::abs(s.a * z[i] + s.b - t[i]);
  s.mean_error = e / double(z.size());
  return s;
}

// The flat mapping u = x, v = y over the ROI.
inline cv::Mat flatField(const cv::Mat& roi) {
  cv::Mat f(roi.size(), CV_32FC2, cv::Scalar(NAN, NAN));
  for (int y = 0; y < roi.rows; ++y)
    for (int x = 0; x < roi.cols; ++x)
      if (roi.at<unsigned char>(y, x)) f.at<cv::Vec2f>(y, x) = cv::Vec2f(float(x), float(y));
  return f;
}

// Mean SSIM (Gaussian window, sigma 1.5, constants for [0,1] data) over the RGB channels,
// averaged over `mask` pixels.
inline double meanSsim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  std::vector<cv::Mat> pa, pb;
  cv::split(a, pa);
  cv::split(b, pb);
  double total = 0;
  for (size_t c = 0; c < pa.size(); ++c) {
    cv::Mat x, y;
    pa[c].convertTo(x, CV_64F);
    pb[c].convertTo(y, CV_64F);
    auto blur = [](const cv::Mat& m) {
      cv::Mat o;
      cv::GaussianBlur(m, o, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REFLECT);
      return o;
    };
    const cv::Mat mx = blur(x), my = blur(y);
    const cv::Mat sxx = blur(x.mul(x)) - mx.mul(mx), syy = blur(y.mul(y)) - my.mul(my), sxy = blur(x.mul(y)) - mx.mul(my);
    double sum = 0;
    int n = 0;
    for (int r = 0; r < mask.rows; ++r)
      for (int q = 0; q < mask.cols; ++q) {
        if (!mask.at<unsigned char>(r, q)) continue;
        const double ux = mx.at<double>(r, q), uy = my.at<double>(r, q);
        sum += ((2 * ux * uy + c1) * (2 * sxy.at<double>(r, q) + c2)) /
               ((ux * ux + uy * uy + c1) * (sxx.at<double>(r, q) + syy.at<double>(r, q) + c2));
        ++n;
      }
    total += n ? sum / n : 0;
  }
  return total / double(pa.size());
}

// A colourful test texture (diagonal stripes and dots), tw x th, CV_32FC3.
inline cv::Mat stripeTexture(int tw = 64, int th = 64) {
  cv::Mat t(th, tw, CV_32FC3);
  for (int y = 0; y < th; ++y)
    for (int x = 0; x < tw; ++x) {
      const bool stripe = ((x + y) / 8) % 2 == 0;
      const bool dot = std::hypot((x % 16) - 8.0, (y % 16) - 8.0) < 3.5;
      t.at<cv::Vec3f>(y, x) = dot ? cv::Vec3f(0.95f, 0.9f, 0.2f) : stripe ? cv::Vec3f(0.8f, 0.2f, 0.25f) : cv::Vec3f(0.15f, 0.3f, 0.8f);
    }
  return t;
}

}  // namespace retex::test
