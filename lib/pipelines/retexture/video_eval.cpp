// Ground truth and figures for video retexturing (see video_eval.h).
#include "pipelines/retexture/video_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "core/error.h"
#include "pipelines/retexture/poisson.h"
#include "pipelines/retexture/uv_field.h"

namespace retex::retexture {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

bool finite2(const cv::Vec2f& v) { return std::isfinite(v[0]) && std::isfinite(v[1]); }

// The deformation of makeDeformingSequence at one frame: sheet-centred r -> frame position.
struct Deformation {
  struct Wave {
    cv::Vec2d k;     // wave vector (radians per pixel)
    cv::Vec2d e;     // displacement direction (unit)
    double a = 0;    // amplitude (pixels)
    double phi = 0;  // phase
  };
  struct Bump {
    cv::Vec2d mu;     // centre (sheet-centred pixels)
    cv::Vec2d e;      // displacement direction (unit)
    double b = 0;     // amplitude (pixels)
    double sigma = 1; // width (pixels)
  };
  Wave waves[2];
  Bump bumps[3];
  cv::Point2d c;      // frame centre
  cv::Matx22d A;      // rotation * scale
  cv::Vec2d T, g;     // translation, perspective row (per pixel)

  // D(r) and its Jacobian.
  cv::Vec2d local(const cv::Vec2d& r, cv::Matx22d* J) const {
    cv::Vec2d d(0, 0);
    cv::Matx22d j = cv::Matx22d::zeros();
    for (const Wave& w : waves) {
      const double arg = w.k.dot(r) + w.phi;
      d += w.a * std::sin(arg) * w.e;
      const double ca = w.a * std::cos(arg);
      j += cv::Matx22d(ca * w.e[0] * w.k[0], ca * w.e[0] * w.k[1], ca * w.e[1] * w.k[0], ca * w.e[1] * w.k[1]);
    }
    for (const Bump& b : bumps) {
      const cv::Vec2d q = r - b.mu;
      const double gsn = b.b * std::exp(-q.dot(q) / (2 * b.sigma * b.sigma));
      d += gsn * b.e;
      const double f = -gsn / (b.sigma * b.sigma);
      j += cv::Matx22d(f * b.e[0] * q[0], f * b.e[0] * q[1], f * b.e[1] * q[0], f * b.e[1] * q[1]);
    }
    if (J) *J = j;
    return d;
  }

  // M(r): frame position of sheet-centred point r.
  cv::Point2d map(const cv::Vec2d& r) const {
    const cv::Vec2d d = r + local(r, nullptr);
    const cv::Vec2d y = (A * d + T) * (1.0 / (1.0 + g.dot(d)));
    return {c.x + y[0], c.y + y[1]};
  }

  // M^-1(q): false when Newton does not converge (never for the amplitudes used).
  bool unmap(const cv::Point2d& q, cv::Vec2d& r) const {
    const cv::Vec2d e(q.x - c.x, q.y - c.y);
    // (A - e g^T) d = e - T.
    const cv::Matx22d M(A(0, 0) - e[0] * g[0], A(0, 1) - e[0] * g[1], A(1, 0) - e[1] * g[0], A(1, 1) - e[1] * g[1]);
    const double det = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
    if (std::abs(det) < 1e-12) return false;
    const cv::Vec2d rhs = e - T;
    const cv::Vec2d d((M(1, 1) * rhs[0] - M(0, 1) * rhs[1]) / det, (-M(1, 0) * rhs[0] + M(0, 0) * rhs[1]) / det);
    if (1.0 + g.dot(d) <= 0.05) return false;
    // Solve r + D(r) = d.
    r = d;
    for (int it = 0; it < 30; ++it) {
      cv::Matx22d J;
      const cv::Vec2d res = r + local(r, &J) - d;
      if (res.dot(res) < 1e-20) return true;
      J(0, 0) += 1;
      J(1, 1) += 1;
      const double dj = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
      const cv::Vec2d step((J(1, 1) * res[0] - J(0, 1) * res[1]) / dj, (-J(1, 0) * res[0] + J(0, 0) * res[1]) / dj);
      r -= step;
    }
    const cv::Vec2d res = r + local(r, nullptr) - d;
    return res.dot(res) < 1e-12;
  }
};

// The deformation at frame t (see DeformingSequenceOptions; amplitudes scale with the width).
Deformation deformationAt(int t, cv::Size size, double motion) {
  const double sc = size.width / 640.0, m = motion, tt = double(t);
  Deformation D;
  D.c = {(size.width - 1) / 2.0, (size.height - 1) / 2.0};
  // Waves: a transverse bend along x and a slanted compression wave; |a k| <= 0.114 and 0.111 per unit motion.
  const double L0 = 220 * sc, L1 = 170 * sc;
  D.waves[0] = {cv::Vec2d(2 * kPi / L0, 0), cv::Vec2d(0, 1), m * 4.0 * sc * (0.6 + 0.4 * std::sin(2 * kPi * tt / 83 + 0.3)),
                0.4 + 2 * kPi * tt / 140};
  D.waves[1] = {cv::Vec2d(0.6, 0.8) * (2 * kPi / L1), cv::Vec2d(0.8, -0.6),
                m * 3.0 * sc * (0.6 + 0.4 * std::cos(2 * kPi * tt / 67)), 1.1 - 2 * kPi * tt / 95};
  // Gaussian bumps orbiting slowly, their push direction turning; |grad| <= b / sigma * e^-1/2 = 0.081 per unit motion.
  const double sigma = 45 * sc, b = 6.0 * sc * m;
  const cv::Vec2d mu0[3] = {cv::Vec2d(-100, -50) * sc, cv::Vec2d(90, -40) * sc, cv::Vec2d(0, 70) * sc};
  for (int j = 0; j < 3; ++j) {
    const double w = 2 * kPi * tt / (110.0 + 17 * j), beta = 0.7 * j + 2 * kPi * tt / (150.0 - 20 * j);
    D.bumps[j].mu = mu0[j] + 18 * sc * cv::Vec2d(std::cos(w + j), std::sin(w + j));
    D.bumps[j].e = cv::Vec2d(std::cos(beta), std::sin(beta));
    D.bumps[j].b = b * std::sin(2 * kPi * tt / (90.0 + 13 * j) + 1.0 + j);
    D.bumps[j].sigma = sigma;
  }
  // Global motion: rotation, scale, translation, tilt.
  const double th = m * 0.12 * std::sin(2 * kPi * tt / 100), s = 1 + m * 0.08 * std::sin(2 * kPi * tt / 80 + 0.4);
  D.A = cv::Matx22d(s * std::cos(th), -s * std::sin(th), s * std::sin(th), s * std::cos(th));
  D.T = m * sc * cv::Vec2d(45 * std::sin(2 * kPi * tt / 120), 28 * std::sin(2 * kPi * tt / 90 + 0.5));
  D.g = (m / sc) * cv::Vec2d(1.5e-4 * std::sin(2 * kPi * tt / 70), 1.2e-4 * std::cos(2 * kPi * tt / 85));
  return D;
}

// Bilinear sample of a CV_32FC3 image (replicated border).
cv::Vec3f bilinear3(const cv::Mat& img, double x, double y) {
  x = std::clamp(x, 0.0, double(img.cols - 1));
  y = std::clamp(y, 0.0, double(img.rows - 1));
  const int x0 = std::min(int(x), img.cols - 1), y0 = std::min(int(y), img.rows - 1);
  const int x1 = std::min(x0 + 1, img.cols - 1), y1 = std::min(y0 + 1, img.rows - 1);
  const float ax = float(x - x0), ay = float(y - y0);
  const cv::Vec3f* r0 = img.ptr<cv::Vec3f>(y0);
  const cv::Vec3f* r1 = img.ptr<cv::Vec3f>(y1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x1]) + ay * ((1 - ax) * r1[x0] + ax * r1[x1]);
}

cv::Mat photoToFloatBgr(const cv::Mat& photo) {
  RETEX_CHECK_INPUT(!photo.empty(), "photo", "empty texture photo");
  cv::Mat f;
  if (photo.type() == CV_32FC3) {
    cv::cvtColor(photo, f, cv::COLOR_RGB2BGR);
    f *= 255.0;
  } else if (photo.type() == CV_8UC3) {
    photo.convertTo(f, CV_32FC3);
  } else if (photo.type() == CV_8UC1) {
    cv::Mat c;
    cv::cvtColor(photo, c, cv::COLOR_GRAY2BGR);
    c.convertTo(f, CV_32FC3);
  } else if (photo.type() == CV_8UC4) {
    cv::Mat c;
    cv::cvtColor(photo, c, cv::COLOR_BGRA2BGR);
    c.convertTo(f, CV_32FC3);
  } else {
    throw InvalidInput("texture photo must be 8-bit 1/3/4 channels or CV_32FC3", "photo");
  }
  return f;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, size_t(std::floor(q * double(v.size() - 1) + 0.5)));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

// Nearest key pixel in uv space (uniform buckets over the key field's finite values).
class UvBuckets {
 public:
  explicit UvBuckets(const cv::Mat& field) {
    double u0 = 1e300, v0 = 1e300, u1 = -1e300, v1 = -1e300;
    for (int y = 0; y < field.rows; ++y)
      for (int x = 0; x < field.cols; ++x) {
        const cv::Vec2f f = field.at<cv::Vec2f>(y, x);
        if (!finite2(f)) continue;
        pts_.push_back({cv::Point2f(float(x), float(y)), f});
        u0 = std::min(u0, double(f[0])), u1 = std::max(u1, double(f[0]));
        v0 = std::min(v0, double(f[1])), v1 = std::max(v1, double(f[1]));
      }
    if (pts_.empty()) return;
    lo_ = {u0, v0};
    const double area = std::max(1e-6, (u1 - u0) * (v1 - v0));
    cell_ = std::max(1e-3, std::sqrt(area / double(pts_.size()) * 4.0));
    nu_ = std::max(1, int((u1 - u0) / cell_) + 1);
    nv_ = std::max(1, int((v1 - v0) / cell_) + 1);
    start_.assign(size_t(nu_) * size_t(nv_) + 1, 0);
    std::vector<int> cellOf(pts_.size());
    for (size_t i = 0; i < pts_.size(); ++i) {
      cellOf[i] = cellIndex(pts_[i].uv);
      ++start_[size_t(cellOf[i]) + 1];
    }
    for (size_t i = 1; i < start_.size(); ++i) start_[i] += start_[i - 1];
    order_.resize(pts_.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < pts_.size(); ++i) order_[size_t(fill[size_t(cellOf[i])]++)] = int(i);
  }

  // Key pixel whose uv is nearest to `uv`; false when the field has no finite pixel.
  bool nearest(const cv::Vec2d& uv, cv::Point2d& p) const {
    if (pts_.empty()) return false;
    const int cu = std::clamp(int((uv[0] - lo_[0]) / cell_), 0, nu_ - 1);
    const int cv_ = std::clamp(int((uv[1] - lo_[1]) / cell_), 0, nv_ - 1);
    double best = 1e300;
    int bi = -1;
    const int max_ring = std::max(nu_, nv_);
    for (int ring = 0; ring <= max_ring; ++ring) {
      // Every point in a ring >= `ring` is at least (ring - 1) cells away from uv's cell border.
      if (bi >= 0 && (ring - 1) * cell_ > std::sqrt(best)) break;
      for (int j = cv_ - ring; j <= cv_ + ring; ++j)
        for (int i = cu - ring; i <= cu + ring; ++i) {
          if (std::max(std::abs(i - cu), std::abs(j - cv_)) != ring) continue;
          if (i < 0 || j < 0 || i >= nu_ || j >= nv_) continue;
          const size_t c = size_t(j) * size_t(nu_) + size_t(i);
          for (int k = start_[c]; k < start_[c + 1]; ++k) {
            const Entry& e = pts_[size_t(order_[size_t(k)])];
            const double du = e.uv[0] - uv[0], dv = e.uv[1] - uv[1], d = du * du + dv * dv;
            if (d < best) best = d, bi = order_[size_t(k)];
          }
        }
    }
    if (bi < 0) return false;
    p = cv::Point2d(pts_[size_t(bi)].p);
    return true;
  }

 private:
  struct Entry {
    cv::Point2f p;
    cv::Vec2f uv;
  };
  int cellIndex(const cv::Vec2f& uv) const {
    const int i = std::clamp(int((uv[0] - lo_[0]) / cell_), 0, nu_ - 1);
    const int j = std::clamp(int((uv[1] - lo_[1]) / cell_), 0, nv_ - 1);
    return j * nu_ + i;
  }
  std::vector<Entry> pts_;
  std::vector<int> start_, order_;
  cv::Vec2d lo_{0, 0};
  double cell_ = 1;
  int nu_ = 1, nv_ = 1;
};

// Newton on the bilinear key field from `p`: K(p) = uv. Returns the final uv residual (inf on failure).
double invertField(const cv::Mat& key, const cv::Vec2d& uv, cv::Point2d& p, const EvaluationOptions& o) {
  double res = std::numeric_limits<double>::infinity();
  for (int it = 0; it <= o.newton_iterations; ++it) {
    cv::Vec2d k;
    if (!sampleField(key, p, k)) return std::numeric_limits<double>::infinity();
    const cv::Vec2d r = k - uv;
    res = std::sqrt(r.dot(r));
    if (res < o.newton_tolerance || it == o.newton_iterations) break;
    // Jacobian by central differences (one-sided where a side is undefined).
    const double h = 0.5;
    cv::Vec2d col[2];
    for (int a = 0; a < 2; ++a) {
      const cv::Point2d dp = a == 0 ? cv::Point2d(h, 0) : cv::Point2d(0, h);
      cv::Vec2d kp, km;
      const bool okp = sampleField(key, p + dp, kp), okm = sampleField(key, p - dp, km);
      if (okp && okm) col[a] = (kp - km) / (2 * h);
      else if (okp) col[a] = (kp - k) / h;
      else if (okm) col[a] = (k - km) / h;
      else return res;
    }
    const double det = col[0][0] * col[1][1] - col[1][0] * col[0][1];
    if (std::abs(det) < 1e-12) return res;
    cv::Point2d step((col[1][1] * r[0] - col[1][0] * r[1]) / det, (-col[0][1] * r[0] + col[0][0] * r[1]) / det);
    const double n = std::hypot(step.x, step.y);
    if (n > 4.0) step *= 4.0 / n;  // trust region: a few pixels per step
    p -= step;
  }
  return res;
}

void checkField(const cv::Mat& f, cv::Size size, const char* what) {
  RETEX_CHECK_INPUT(f.type() == CV_32FC2 && f.size() == size, what, "{} must be CV_32FC2 of the frame size {}x{}",
                    what, size.width, size.height);
}

std::vector<cv::Point2f> toFloat(const std::vector<cv::Point2d>& p) {
  std::vector<cv::Point2f> o(p.size());
  for (size_t i = 0; i < p.size(); ++i) o[i] = cv::Point2f(p[i]);
  return o;
}

std::vector<cv::Mat> greyFrames(const std::vector<cv::Mat>& frames) {
  std::vector<cv::Mat> g(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].type() == CV_8UC1) g[i] = frames[i];
    else if (frames[i].type() == CV_8UC3) cv::cvtColor(frames[i], g[i], cv::COLOR_BGR2GRAY);
    else throw InvalidInput("frames must be CV_8UC1 or CV_8UC3 (BGR)", "frames");
  }
  return g;
}

}  // namespace

void DeformingSequenceOptions::check() const {
  RETEX_CHECK_ARG(size.width >= 32 && size.height >= 32 && size.width <= 8192 && size.height <= 8192, "size",
                  "size must be 32..8192 per side, got {}x{}", size.width, size.height);
  RETEX_CHECK_ARG(frames >= 2 && frames <= 100000, "frames", "frames must be 2..100000, got {}", frames);
  RETEX_CHECK_ARG(sheet_fraction >= 0.2 && sheet_fraction <= 0.9, "sheet_fraction", "sheet_fraction must be 0.2..0.9, got {}",
                  sheet_fraction);
  RETEX_CHECK_ARG(motion >= 0 && motion <= 2, "motion", "motion must be 0..2, got {}", motion);
  RETEX_CHECK_ARG(noise_sigma >= 0 && noise_sigma <= 20, "noise_sigma", "noise_sigma must be 0..20, got {}", noise_sigma);
  RETEX_CHECK_ARG(roi_margin >= 0 && roi_margin * size.width / 640.0 < 0.25 * sheet_fraction * std::min(size.width, size.height),
                  "roi_margin", "roi_margin must be >= 0 and leave a ROI, got {}", roi_margin);
  RETEX_CHECK_ARG(occluder_first >= 0, "occluder_first", "occluder_first must be >= 0, got {}", occluder_first);
  RETEX_CHECK_ARG(occluder_last > occluder_first, "occluder_last", "occluder_last must be > occluder_first, got {}",
                  occluder_last);
  RETEX_CHECK_ARG(occluder_radius >= 0.02 && occluder_radius <= 0.4, "occluder_radius",
                  "occluder_radius must be 0.02..0.4, got {}", occluder_radius);
}

void EvaluationOptions::check() const {
  RETEX_CHECK_ARG(grid_step >= 1 && grid_step <= 1000, "grid_step", "grid_step must be 1..1000, got {}", grid_step);
  RETEX_CHECK_ARG(newton_iterations >= 1 && newton_iterations <= 100, "newton_iterations",
                  "newton_iterations must be 1..100, got {}", newton_iterations);
  RETEX_CHECK_ARG(newton_tolerance > 0 && newton_tolerance < 10, "newton_tolerance",
                  "newton_tolerance must be in (0, 10), got {}", newton_tolerance);
  RETEX_CHECK_ARG(max_residual > 0 && max_residual < 1e6, "max_residual", "max_residual must be > 0, got {}", max_residual);
}

void PyrLkOptions::check() const {
  RETEX_CHECK_ARG(window >= 3 && window % 2 == 1 && window <= 101, "window", "window must be odd 3..101, got {}", window);
  RETEX_CHECK_ARG(max_level >= 0 && max_level <= 8, "max_level", "max_level must be 0..8, got {}", max_level);
}

void fillVisibility(VideoGroundTruth& seq, const std::function<bool(int t, cv::Point2d q)>& occluded) {
  const int F = seq.frameCount();
  const cv::Size size = seq.size();
  seq.visible.assign(size_t(F), cv::Mat());
  seq.point_visible.assign(size_t(F), cv::Mat());
  cv::parallel_for_(cv::Range(0, F), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t) {
      cv::Mat pv(size, CV_8UC1, cv::Scalar(0)), vis(size, CV_8UC1, cv::Scalar(0));
      for (int y = 0; y < size.height; ++y)
        for (int x = 0; x < size.width; ++x) {
          if (seq.key_roi.at<unsigned char>(y, x)) {
            const cv::Vec2f q = seq.forward[size_t(t)].at<cv::Vec2f>(y, x);
            if (finite2(q) && q[0] >= 0 && q[1] >= 0 && q[0] <= size.width - 1 && q[1] <= size.height - 1 &&
                !(occluded && occluded(t, {q[0], q[1]})))
              pv.at<unsigned char>(y, x) = 255;
          }
          const cv::Vec2f k = seq.inverse[size_t(t)].at<cv::Vec2f>(y, x);
          if (!finite2(k)) continue;
          const int kx = int(std::lround(k[0])), ky = int(std::lround(k[1]));
          if (kx < 0 || ky < 0 || kx >= size.width || ky >= size.height || !seq.key_roi.at<unsigned char>(ky, kx)) continue;
          if (occluded && occluded(t, {double(x), double(y)})) continue;
          vis.at<unsigned char>(y, x) = 255;
        }
      seq.point_visible[size_t(t)] = pv;
      seq.visible[size_t(t)] = vis;
    }
  });
}

VideoGroundTruth makeDeformingSequence(const cv::Mat& photo, const DeformingSequenceOptions& o) {
  o.check();
  const cv::Mat photo_f = photoToFloatBgr(photo);
  const cv::Size size = o.size;
  const int W = size.width, H = size.height, F = o.frames;
  const double sc = W / 640.0;
  const int Sw = std::max(8, int(std::lround(o.sheet_fraction * W))), Sh = std::max(8, int(std::lround(o.sheet_fraction * H)));
  cv::Mat sheet;
  cv::resize(photo_f, sheet, cv::Size(Sw, Sh), 0, 0, photo_f.cols >= Sw && photo_f.rows >= Sh ? cv::INTER_AREA : cv::INTER_LINEAR);
  const cv::Vec2d sc0((Sw - 1) / 2.0, (Sh - 1) / 2.0);
  std::vector<Deformation> defs;
  for (int t = 0; t < F; ++t) defs.push_back(deformationAt(t, size, o.motion));
  const double margin = o.roi_margin * sc;
  auto onSheet = [sc0, Sw, Sh](const cv::Vec2d& r, double m) {  // by value: kept by forward_point / inverse_point
    const double sx = r[0] + sc0[0], sy = r[1] + sc0[1];
    return sx >= m && sy >= m && sx <= Sw - 1 - m && sy <= Sh - 1 - m;
  };
  // Occluder: centre crosses from one radius left of the frame to one radius right of it.
  const double R = o.occluder_radius * W;
  auto occluderCentre = [=](int t) {
    const double a = double(t - o.occluder_first) / double(o.occluder_last - o.occluder_first);
    return cv::Point2d(-R + a * (W - 1 + 2 * R), 0.52 * (H - 1) + 0.08 * H * std::sin(2 * kPi * a));
  };
  auto occluded = [=](int t, cv::Point2d q) {
    if (!o.occluder || t < o.occluder_first || t > o.occluder_last) return false;
    const cv::Point2d c = occluderCentre(t);
    return std::hypot(q.x - c.x, q.y - c.y) < R;
  };

  VideoGroundTruth seq;
  seq.name = o.occluder ? "deforming_occluded" : "deforming";
  seq.forward_point = [defs, onSheet](int t, cv::Point2d key, cv::Point2d& at) {
    if (t < 0 || t >= int(defs.size())) return false;
    cv::Vec2d r;
    if (!defs[0].unmap(key, r) || !onSheet(r, -1e-3)) return false;  // (float-rounded map values on the sheet's edge)
    at = defs[size_t(t)].map(r);
    return true;
  };
  seq.inverse_point = [defs, onSheet](int t, cv::Point2d q, cv::Point2d& key) {
    if (t < 0 || t >= int(defs.size())) return false;
    cv::Vec2d r;
    if (!defs[size_t(t)].unmap(q, r) || !onSheet(r, -1e-3)) return false;
    key = defs[0].map(r);
    return true;
  };

  // Key frame: sheet coordinates of every key pixel, and the ROI.
  cv::Mat key_r(size, CV_64FC2, cv::Scalar(NAN, NAN));
  seq.key_roi = cv::Mat(size, CV_8UC1, cv::Scalar(0));
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < W; ++x) {
        cv::Vec2d r;
        if (!defs[0].unmap({double(x), double(y)}, r) || !onSheet(r, 0)) continue;
        key_r.at<cv::Vec2d>(y, x) = r;
        if (onSheet(r, margin)) seq.key_roi.at<unsigned char>(y, x) = 255;
      }
  });

  // Static background: blurred coloured noise (coarse and fine), dimmed.
  cv::Mat background(size, CV_32FC3);
  {
    cv::RNG rng(o.seed * 7919 + 11);
    cv::Mat coarse(std::max(2, H / 24), std::max(2, W / 24), CV_32FC3);
    rng.fill(coarse, cv::RNG::UNIFORM, 40, 140);
    cv::resize(coarse, background, size, 0, 0, cv::INTER_CUBIC);
    cv::Mat fine(size, CV_32FC3);
    rng.fill(fine, cv::RNG::NORMAL, 0, 18);
    cv::GaussianBlur(fine, fine, cv::Size(0, 0), 1.2);
    background += fine;
  }
  const cv::Mat occluder_tex = [&] {
    // The occluder's own texture: rings and stripes (in its moving frame), a warm colour.
    const int n = int(std::ceil(2 * R)) + 3;
    cv::Mat m(n, n, CV_32FC3);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double dx = x - n / 2.0, dy = y - n / 2.0, rr = std::hypot(dx, dy);
        const double v = 0.5 + 0.3 * std::sin(rr / (3.0 * sc)) + 0.2 * std::sin((dx + 0.5 * dy) / (2.0 * sc));
        m.at<cv::Vec3f>(y, x) = cv::Vec3f(float(60 + 80 * v), float(90 + 100 * v), float(140 + 100 * v));
      }
    return m;
  }();

  seq.frames.resize(size_t(F));
  seq.forward.resize(size_t(F));
  seq.inverse.resize(size_t(F));
  std::vector<cv::RNG> rngs;
  for (int t = 0; t < F; ++t) rngs.emplace_back(o.seed * 1000003ull + std::uint64_t(t) * 7777ull + 1);
  cv::parallel_for_(cv::Range(0, F), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t) {
      const Deformation& D = defs[size_t(t)];
      cv::Mat fwd(size, CV_32FC2, cv::Scalar(kNaNf, kNaNf)), inv(size, CV_32FC2, cv::Scalar(kNaNf, kNaNf));
      cv::Mat img(size, CV_32FC3);
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
          const cv::Vec2d kr = key_r.at<cv::Vec2d>(y, x);
          if (std::isfinite(kr[0])) {
            const cv::Point2d q = D.map(kr);
            fwd.at<cv::Vec2f>(y, x) = cv::Vec2f(float(q.x), float(q.y));
          }
          cv::Vec3f colour = background.at<cv::Vec3f>(y, x);
          cv::Vec2d r;
          if (D.unmap({double(x), double(y)}, r) && onSheet(r, 0)) {
            colour = bilinear3(sheet, r[0] + sc0[0], r[1] + sc0[1]);
            const cv::Point2d k = defs[0].map(r);
            inv.at<cv::Vec2f>(y, x) = cv::Vec2f(float(k.x), float(k.y));
          }
          if (occluded(t, {double(x), double(y)})) {
            const cv::Point2d c = occluderCentre(t);
            colour = bilinear3(occluder_tex, x - c.x + occluder_tex.cols / 2.0, y - c.y + occluder_tex.rows / 2.0);
          }
          img.at<cv::Vec3f>(y, x) = colour;
        }
      if (o.noise_sigma > 0) {
        cv::Mat noise(size, CV_32FC3);
        rngs[size_t(t)].fill(noise, cv::RNG::NORMAL, 0, o.noise_sigma);
        img += noise;
      }
      img.convertTo(seq.frames[size_t(t)], CV_8UC3);
      seq.forward[size_t(t)] = fwd;
      seq.inverse[size_t(t)] = inv;
    }
  });
  fillVisibility(seq, o.occluder ? std::function<bool(int, cv::Point2d)>(occluded) : std::function<bool(int, cv::Point2d)>());
  return seq;
}

bool sampleField(const cv::Mat& field, cv::Point2d p, cv::Vec2d& out) {
  if (!(p.x >= -0.5 && p.y >= -0.5 && p.x <= field.cols - 0.5 && p.y <= field.rows - 0.5)) return false;
  const double x = std::clamp(p.x, 0.0, double(field.cols - 1)), y = std::clamp(p.y, 0.0, double(field.rows - 1));
  const int x0 = std::min(int(x), field.cols - 1), y0 = std::min(int(y), field.rows - 1);
  const int x1 = std::min(x0 + 1, field.cols - 1), y1 = std::min(y0 + 1, field.rows - 1);
  const double ax = x - x0, ay = y - y0;
  const double w[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
  const cv::Vec2f v[4] = {field.at<cv::Vec2f>(y0, x0), field.at<cv::Vec2f>(y0, x1), field.at<cv::Vec2f>(y1, x0),
                          field.at<cv::Vec2f>(y1, x1)};
  double sw = 0;
  cv::Vec2d acc(0, 0);
  bool any = false;
  for (int i = 0; i < 4; ++i) {
    if (!finite2(v[i])) continue;
    any = true;
    sw += w[i];
    acc += w[i] * cv::Vec2d(v[i][0], v[i][1]);
  }
  if (!any) return false;
  if (sw < 1e-12) {
    // p sits on a pixel whose own value is NaN with only zero-weight finite neighbours.
    for (int i = 0; i < 4; ++i)
      if (finite2(v[i])) {
        out = cv::Vec2d(v[i][0], v[i][1]);
        return true;
      }
  }
  out = acc / sw;
  return true;
}

cv::Mat trueField(const VideoGroundTruth& seq, int t, const cv::Mat& key_field) {
  RETEX_CHECK(t >= 0 && t < seq.frameCount(), "trueField: frame {} out of range", t);
  checkField(key_field, seq.size(), "key field");
  const cv::Mat& inv = seq.inverse[size_t(t)];
  cv::Mat out(inv.size(), CV_32FC2, cv::Scalar(kNaNf, kNaNf));
  cv::parallel_for_(cv::Range(0, inv.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < inv.cols; ++x) {
        const cv::Vec2f k = inv.at<cv::Vec2f>(y, x);
        cv::Vec2d v;
        if (finite2(k) && sampleField(key_field, {k[0], k[1]}, v)) out.at<cv::Vec2f>(y, x) = cv::Vec2f(float(v[0]), float(v[1]));
      }
  });
  return out;
}

namespace {
DriftStats driftWith(const VideoGroundTruth& seq, int t, const cv::Mat& field, const cv::Mat& key_field,
                     const UvBuckets& buckets, const EvaluationOptions& o) {
  DriftStats s;
  std::vector<double> d;
  const cv::Mat& roi = seq.key_roi;
  for (int y = 0; y < roi.rows; y += o.grid_step)
    for (int x = 0; x < roi.cols; x += o.grid_step) {
      if (!roi.at<unsigned char>(y, x) || !finite2(key_field.at<cv::Vec2f>(y, x))) continue;
      if (!seq.point_visible[size_t(t)].at<unsigned char>(y, x)) {
        ++s.occluded;
        continue;
      }
      const cv::Vec2f q = seq.forward[size_t(t)].at<cv::Vec2f>(y, x);
      cv::Vec2d uv;
      if (!sampleField(field, {q[0], q[1]}, uv)) {
        ++s.lost;
        continue;
      }
      const cv::Point2d p0(x, y);
      cv::Point2d p = p0;
      double res = invertField(key_field, uv, p, o);
      if (!(res < o.newton_tolerance)) {
        cv::Point2d n;
        if (buckets.nearest(uv, n)) {
          cv::Point2d pn = n;
          const double rn = invertField(key_field, uv, pn, o);
          if (rn < res) res = rn, p = pn;
          if (!(res < o.max_residual)) {
            // Unreachable uv: the nearest-uv pixel stands for it.
            cv::Vec2d kn;
            sampleField(key_field, n, kn);
            const double dn = cv::norm(kn - uv);
            if (!(dn < res)) p = n, res = dn;
            if (!std::isfinite(res)) p = n;
          }
        }
      }
      if (!(res < o.max_residual)) ++s.unresolved;
      d.push_back(std::hypot(p.x - p0.x, p.y - p0.y));
    }
  s.points = int(d.size());
  if (!d.empty()) {
    double sum = 0;
    for (double v : d) sum += v;
    s.mean = sum / double(d.size());
    s.median = percentile(d, 0.5);
    s.p95 = percentile(d, 0.95);
    s.max = *std::max_element(d.begin(), d.end());
  }
  return s;
}
}  // namespace

DriftStats frameDrift(const VideoGroundTruth& seq, int t, const cv::Mat& field, const cv::Mat& key_field,
                      const EvaluationOptions& options) {
  options.check();
  RETEX_CHECK(t >= 0 && t < seq.frameCount(), "frameDrift: frame {} out of range", t);
  checkField(field, seq.size(), "field");
  checkField(key_field, seq.size(), "key field");
  const UvBuckets buckets(key_field);
  return driftWith(seq, t, field, key_field, buckets, options);
}

SequenceEvaluation evaluateSequence(const VideoGroundTruth& seq, const FieldProvider& field_at, const cv::Mat& key_field,
                                    const cv::Mat& texture, double texture_scale, const EvaluationOptions& o) {
  o.check();
  RETEX_CHECK(seq.frameCount() >= 1 && seq.forward.size() == seq.frames.size() && seq.inverse.size() == seq.frames.size() &&
                  seq.visible.size() == seq.frames.size() && seq.point_visible.size() == seq.frames.size(),
              "evaluateSequence: incomplete ground truth");
  RETEX_CHECK(bool(field_at), "evaluateSequence: no field provider");
  checkField(key_field, seq.size(), "key field");
  if (o.warping_error)
    RETEX_CHECK_INPUT(texture.type() == CV_32FC3 && !texture.empty(), "texture", "texture must be CV_32FC3");
  const UvBuckets buckets(key_field);
  SequenceEvaluation ev;
  double drift_sum = 0, warp_sum = 0;
  int warp_frames = 0;
  for (int t = 0; t < seq.frameCount(); ++t) {
    const cv::Mat field = field_at(t);
    checkField(field, seq.size(), "field");
    FrameEvaluation fe;
    fe.frame = t;
    fe.drift = driftWith(seq, t, field, key_field, buckets, o);
    if (o.warping_error) {
      cv::Mat ok_ref, ok_out;
      const cv::Mat ref = sampleTexture(texture, trueField(seq, t, key_field), texture_scale, &ok_ref);
      const cv::Mat out = sampleTexture(texture, field, texture_scale, &ok_out);
      double sum = 0;
      int base = 0, covered = 0;
      for (int y = 0; y < ref.rows; ++y)
        for (int x = 0; x < ref.cols; ++x) {
          if (!seq.visible[size_t(t)].at<unsigned char>(y, x) || !ok_ref.at<unsigned char>(y, x)) continue;
          ++base;
          if (!ok_out.at<unsigned char>(y, x)) continue;
          ++covered;
          const cv::Vec3f a = out.at<cv::Vec3f>(y, x), b = ref.at<cv::Vec3f>(y, x);
          sum += (std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2])) / 3.0;
        }
      fe.warp_pixels = covered;
      fe.warping_error = covered ? sum / covered : 0;
      fe.coverage = base ? double(covered) / base : 0;
      if (t > 0) warp_sum += fe.warping_error, ++warp_frames;
    }
    drift_sum += fe.drift.mean;
    ev.frames.push_back(fe);
  }
  ev.mean_drift = drift_sum / seq.frameCount();
  ev.mean_warping_error = warp_frames ? warp_sum / warp_frames : 0;
  return ev;
}

int countFlippedTriangles(const RoiMesh& mesh, const std::vector<cv::Point2d>& positions) {
  RETEX_CHECK(positions.size() == mesh.vertices.size(), "countFlippedTriangles: {} positions for {} vertices",
              positions.size(), mesh.vertices.size());
  int flipped = 0;
  for (const auto& tri : mesh.triangles) {
    const cv::Point2d& a = positions[size_t(tri[0])];
    const cv::Point2d& b = positions[size_t(tri[1])];
    const cv::Point2d& c = positions[size_t(tri[2])];
    if (!std::isfinite(a.x + a.y + b.x + b.y + c.x + c.y)) continue;
    if (signedArea(a, b, c) <= 0) ++flipped;
  }
  return flipped;
}

VertexTracks trackVerticesChainedDis(const std::vector<cv::Mat>& frames, const std::vector<cv::Point2d>& start) {
  RETEX_CHECK_INPUT(!frames.empty(), "frames", "no frames");
  const std::vector<cv::Mat> g = greyFrames(frames);
  auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
  VertexTracks tr;
  tr.positions.push_back(start);
  tr.lost.push_back(0);
  for (size_t t = 1; t < g.size(); ++t) {
    cv::Mat flow;
    dis->calc(g[t - 1], g[t], flow);
    std::vector<cv::Point2d> next = tr.positions.back();
    for (auto& p : next) {
      const double x = std::clamp(p.x, 0.0, double(flow.cols - 1)), y = std::clamp(p.y, 0.0, double(flow.rows - 1));
      const int x0 = std::min(int(x), flow.cols - 1), y0 = std::min(int(y), flow.rows - 1);
      const int x1 = std::min(x0 + 1, flow.cols - 1), y1 = std::min(y0 + 1, flow.rows - 1);
      const double ax = x - x0, ay = y - y0;
      const cv::Vec2f a = flow.at<cv::Vec2f>(y0, x0), b = flow.at<cv::Vec2f>(y0, x1), c = flow.at<cv::Vec2f>(y1, x0),
                      d = flow.at<cv::Vec2f>(y1, x1);
      p.x += (1 - ay) * ((1 - ax) * a[0] + ax * b[0]) + ay * ((1 - ax) * c[0] + ax * d[0]);
      p.y += (1 - ay) * ((1 - ax) * a[1] + ax * b[1]) + ay * ((1 - ax) * c[1] + ax * d[1]);
    }
    tr.positions.push_back(std::move(next));
    tr.lost.push_back(0);
  }
  return tr;
}

VertexTracks trackVerticesChainedPyrLk(const std::vector<cv::Mat>& frames, const std::vector<cv::Point2d>& start,
                                       const PyrLkOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!frames.empty(), "frames", "no frames");
  const std::vector<cv::Mat> g = greyFrames(frames);
  VertexTracks tr;
  tr.positions.push_back(start);
  tr.lost.push_back(0);
  std::vector<unsigned char> lost(start.size(), 0);
  int n_lost = 0;
  std::vector<cv::Point2f> cur = toFloat(start);
  for (size_t t = 1; t < g.size(); ++t) {
    std::vector<cv::Point2f> next;
    std::vector<unsigned char> status;
    std::vector<float> err;
    if (!cur.empty())
      cv::calcOpticalFlowPyrLK(g[t - 1], g[t], cur, next, status, err, cv::Size(options.window, options.window),
                               options.max_level);
    std::vector<cv::Point2d> pos = tr.positions.back();
    for (size_t i = 0; i < cur.size(); ++i) {
      if (lost[i]) continue;
      if (!status[i] || !std::isfinite(next[i].x) || !std::isfinite(next[i].y)) {
        lost[i] = 1;
        ++n_lost;
        continue;
      }
      pos[i] = cv::Point2d(next[i]);
      cur[i] = next[i];
    }
    tr.positions.push_back(std::move(pos));
    tr.lost.push_back(n_lost);
  }
  return tr;
}

VertexTracks trackVerticesRetex(cl::Context& ctx, const std::vector<cv::Mat>& frames, const std::vector<cv::Point2d>& start,
                                const video::TrackOptions& options) {
  RETEX_CHECK_INPUT(!frames.empty(), "frames", "no frames");
  std::vector<video::TrackedPoint> pts(start.size());
  for (size_t i = 0; i < start.size(); ++i) {
    pts[i].id = int(i);
    pts[i].pos = cv::Point2f(start[i]);
  }
  const video::Tracks tracks = video::trackPoints(ctx, frames, pts, 0, options);
  VertexTracks tr;
  std::vector<cv::Point2d> last = start;
  for (int t = 0; t < tracks.frames; ++t) {
    int n_lost = 0;
    for (size_t i = 0; i < start.size(); ++i) {
      const io::TrackSample& s = tracks.samples[size_t(t)][i];
      if (s.valid) last[i] = cv::Point2d(s.pos);
      else ++n_lost;
    }
    tr.positions.push_back(last);
    tr.lost.push_back(n_lost);
  }
  return tr;
}

std::vector<cv::Point2d> vertexUv(const cv::Mat& key_field, const std::vector<cv::Point2d>& vertices) {
  RETEX_CHECK_INPUT(key_field.type() == CV_32FC2, "key field", "key field must be CV_32FC2");
  std::vector<cv::Point2d> uv(vertices.size());
  for (size_t i = 0; i < vertices.size(); ++i) {
    cv::Vec2d v;
    if (sampleField(key_field, vertices[i], v)) {
      uv[i] = {v[0], v[1]};
      continue;
    }
    double best = 1e300;
    const int cx = int(std::lround(vertices[i].x)), cy = int(std::lround(vertices[i].y));
    for (int y = std::max(0, cy - 3); y <= std::min(key_field.rows - 1, cy + 3); ++y)
      for (int x = std::max(0, cx - 3); x <= std::min(key_field.cols - 1, cx + 3); ++x) {
        const cv::Vec2f f = key_field.at<cv::Vec2f>(y, x);
        const double d = std::hypot(x - vertices[i].x, y - vertices[i].y);
        if (finite2(f) && d < best) best = d, uv[i] = {f[0], f[1]};
      }
    RETEX_CHECK_INPUT(best < 1e300, "key field", "no finite key-field value within 3 px of vertex {} ({}, {})", i,
                      vertices[i].x, vertices[i].y);
  }
  return uv;
}

FieldProvider meshFieldProvider(const RoiMesh& key_mesh, const std::vector<cv::Point2d>& uv, const VertexTracks& tracks,
                                cv::Size size) {
  RETEX_CHECK(uv.size() == key_mesh.vertices.size(), "meshFieldProvider: {} uvs for {} vertices", uv.size(),
              key_mesh.vertices.size());
  for (const auto& p : tracks.positions)
    RETEX_CHECK(p.size() == key_mesh.vertices.size(), "meshFieldProvider: {} positions for {} vertices", p.size(),
                key_mesh.vertices.size());
  return [key_mesh, uv, tracks, size](int t) {
    RETEX_CHECK(t >= 0 && t < int(tracks.positions.size()), "meshFieldProvider: frame {} out of range", t);
    RoiMesh m = key_mesh;
    m.vertices = tracks.positions[size_t(t)];
    return interpolateMesh(m, uv, size);
  };
}

}  // namespace retex::retexture
