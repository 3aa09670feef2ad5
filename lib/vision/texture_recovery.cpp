// Texture recovery figures (texture_recovery.h): autocorrelation similarity search, BDS at the
// claimed frame, and the naive direct-projection baseline.
#include "vision/texture_recovery.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/angles.h"
#include "core/error.h"

namespace retex::vision {

namespace {

constexpr double kPi = 3.14159265358979323846;

cv::Mat luminance(const cv::Mat& rgb) {
  RETEX_CHECK(rgb.type() == CV_32FC3, "luminance: CV_32FC3 expected");
  cv::Mat l(rgb.size(), CV_32F);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      const cv::Vec3f p = rgb.at<cv::Vec3f>(y, x);
      l.at<float>(y, x) = 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2];
    }
  return l;
}

// |DFT|² -> inverse DFT of a real single-channel CV_32F image of the given (padded) size.
cv::Mat powerToAutocorrelation(const cv::Mat& padded) {
  cv::Mat f;
  cv::dft(padded, f, cv::DFT_COMPLEX_OUTPUT);
  cv::Mat p;
  cv::mulSpectrums(f, f, p, 0, true);  // F · conj(F)
  cv::Mat a;
  cv::idft(p, a, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  return a;
}

// Linear autocorrelation of a mean-removed n×m image, unbiased (divided by the overlap)
// and normalized to 1 at lag 0, as a (2R+1)² map with lag 0 at the centre.
cv::Mat linearAutocorrelation(const cv::Mat& lum, int R) {
  cv::Mat z = lum - cv::mean(lum)[0];
  const int H = cv::getOptimalDFTSize(2 * lum.rows), W = cv::getOptimalDFTSize(2 * lum.cols);
  cv::Mat padded = cv::Mat::zeros(H, W, CV_32F);
  z.copyTo(padded(cv::Rect(0, 0, lum.cols, lum.rows)));
  const cv::Mat a = powerToAutocorrelation(padded);
  cv::Mat out(2 * R + 1, 2 * R + 1, CV_32F);
  const double a0 = a.at<float>(0, 0) / double(lum.rows * lum.cols);
  for (int dy = -R; dy <= R; ++dy)
    for (int dx = -R; dx <= R; ++dx) {
      const double overlap = double(lum.rows - std::abs(dy)) * double(lum.cols - std::abs(dx));
      const float v = a.at<float>((dy + H) % H, (dx + W) % W);
      out.at<float>(dy + R, dx + R) = a0 > 0 ? float(v / overlap / a0) : 0.0f;
    }
  return out;
}

// Circular autocorrelation of a tileable image, normalized to 1 at lag 0 (lag 0 at (0,0)).
cv::Mat circularAutocorrelation(const cv::Mat& lum) {
  cv::Mat z = lum - cv::mean(lum)[0];
  cv::Mat a = powerToAutocorrelation(z);
  const float a0 = a.at<float>(0, 0);
  if (a0 > 0) a /= a0;
  return a;
}

// Bilinear lookup of a periodic map at real coordinates.
float wrapSample(const cv::Mat& a, double x, double y) {
  const int W = a.cols, H = a.rows;
  const double fx = std::floor(x), fy = std::floor(y);
  const double ax = x - fx, ay = y - fy;
  auto at = [&](long xi, long yi) {
    xi %= W;
    yi %= H;
    if (xi < 0) xi += W;
    if (yi < 0) yi += H;
    return a.at<float>(int(yi), int(xi));
  };
  const long x0 = long(fx), y0 = long(fy);
  return float((1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) +
               ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1)));
}


cv::Mat centreCrop(const cv::Mat& img, int n) {
  return img(cv::Rect((img.cols - n) / 2, (img.rows - n) / 2, n, n)).clone();
}

// The native truth low-passed to the resolution of the frame (Gaussian, σ = 0.45 native
// texels per frame texel, on a 3×3 tiling so the result still tiles) when that is coarser.
cv::Mat lowPassedTruth(const TruthFrame& truth) {
  const cv::Matx22d J = truth.J;
  const double k = std::sqrt(std::abs(J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0)));
  if (k <= 1.5) return truth.texture;
  cv::Mat tiled, blurred;
  cv::repeat(truth.texture, 3, 3, tiled);
  cv::GaussianBlur(tiled, blurred, cv::Size(), 0.45 * k, 0.45 * k);
  return blurred(cv::Rect(truth.texture.cols, truth.texture.rows, truth.texture.cols, truth.texture.rows)).clone();
}

}  // namespace

cv::Mat gainMatched(const cv::Mat& img, const cv::Mat& ref) {
  const cv::Scalar a = cv::mean(img), b = cv::mean(ref);
  std::vector<cv::Mat> ch;
  cv::split(img, ch);
  for (int c = 0; c < 3; ++c) ch[size_t(c)] *= b[c] / std::max(1e-6, a[c]);
  cv::Mat out;
  cv::merge(ch, out);
  return out;
}

void RecoveryOptions::check() const {
  RETEX_CHECK_ARG(crop >= 24, "crop", "the measured crop must be at least 24 texels, got {}", crop);
  RETEX_CHECK_ARG(scale_min > 0 && scale_max > scale_min, "scale_min",
                  "the scale range must satisfy 0 < scale_min < scale_max, got {}..{}", scale_min, scale_max);
  RETEX_CHECK_ARG(lag_radius >= 0, "lag_radius", "the lag radius must be >= 0, got {}", lag_radius);
  RETEX_CHECK_ARG(acf_crop >= 0, "acf_crop", "the autocorrelation crop must be >= 0, got {}", acf_crop);
  bds.check();
}

TruthFrame truthAtDensity(const cv::Mat& texture, double true_texels_per_unit, double density) {
  if (texture.empty()) throw InvalidInput("the true texture is empty", "truth");
  if (!(true_texels_per_unit > 0) || !(density > 0))
    throw InvalidInput("texel densities must be positive", "truth");
  TruthFrame t;
  texture.convertTo(t.texture, CV_32FC3);
  const double k = true_texels_per_unit / density;
  t.J = cv::Matx22d(k, 0, 0, k);
  return t;
}

TruthFrame boxProjectedTruth(const cv::Mat& texture, double true_texels_per_unit, double density, const cv::Vec3d& normal,
                             const cv::Vec3d& up) {
  TruthFrame t = truthAtDensity(texture, true_texels_per_unit, density);
  const cv::Vec3d n = normal / cv::norm(normal), u = up / cv::norm(up);
  cv::Vec3d us = u - u.dot(n) * n;
  if (!(cv::norm(us) > 1e-6)) throw InvalidInput("the face normal is parallel to up", "truth");
  us /= cv::norm(us);
  const cv::Vec3d rs = us.cross(n);  // right, seen from outside
  // Blender's box projection (Cycles' svm_node_tex_image_box): the texture plane is the one
  // across the normal's dominant axis, unmirrored seen from outside on every side:
  //   ±x faces (u, v) = (±y, z), ±y faces (∓x, z), ±z faces (∓y, x)
  // — on the vertical faces v is z; on the horizontal ones v runs along x, not y (checked on
  // torsby_brick: the bricks, long along v in the image, lie along the table's x).
  const int ax = std::abs(n[0]) >= std::abs(n[1]) && std::abs(n[0]) >= std::abs(n[2]) ? 0
                 : std::abs(n[1]) >= std::abs(n[2])                                  ? 1
                                                                                     : 2;
  cv::Vec3d pu, pv;
  if (ax == 0) pu = {0, n[0] > 0 ? 1.0 : -1.0, 0}, pv = {0, 0, 1};
  else if (ax == 1) pu = {n[1] > 0 ? -1.0 : 1.0, 0, 0}, pv = {0, 0, 1};
  else pu = {0, n[2] > 0 ? -1.0 : 1.0, 0}, pv = {1, 0, 0};
  // The frame's up can be anything on a face (a horizontal face's frame is the charts' forward):
  // turn (pu, pv) by 180° when v runs against it, which keeps the texture unmirrored (the
  // figures are modulo 180° anyway).
  if (pv.dot(us) + 1e-9 * pu.dot(us) < 0) pu = -pu, pv = -pv;
  // Surface-frame texel (x right, y down) at `density` -> native texel (col right, row down).
  const double k = true_texels_per_unit / density;
  t.J = cv::Matx22d(k * pu.dot(rs), -k * pu.dot(us), -k * pv.dot(rs), k * pv.dot(us));
  return t;
}

cv::Vec2d autocorrelationSimilarity(const cv::Mat& image, const TruthFrame& truth, int R, double scale_min,
                                    double scale_max, double* match) {
  RETEX_CHECK(R >= 3 && image.rows > 2 * R && image.cols > 2 * R, "autocorrelationSimilarity: lag radius too large");
  const cv::Mat ar = linearAutocorrelation(luminance(image), R);
  const cv::Mat at = circularAutocorrelation(luminance(lowPassedTruth(truth)));
  const cv::Matx22d J = truth.J;
  // The compared lags: 2 <= |τ| <= R.
  std::vector<cv::Point> lags;
  std::vector<double> rv;
  const int lag_step = std::max(1, R / 32);
  for (int dy = -(R / lag_step) * lag_step; dy <= R; dy += lag_step)
    for (int dx = -(R / lag_step) * lag_step; dx <= R; dx += lag_step) {
      const int r2 = dx * dx + dy * dy;
      if (r2 < 4 || r2 > R * R) continue;
      lags.push_back({dx, dy});
      rv.push_back(ar.at<float>(dy + R, dx + R));
    }
  double rm = 0;
  for (double v : rv) rm += v;
  rm /= double(rv.size());
  double rss = 0;
  for (double& v : rv) {
    v -= rm;
    rss += v * v;
  }
  auto score = [&](double f, double phi_deg) {
    const double c = std::cos(phi_deg * kPi / 180), s = std::sin(phi_deg * kPi / 180);
    // rec = truth rotated counter-clockwise on screen (x right, y down) by φ and magnified by f:
    // a recovered lag τ is the truth lag R_φᵀ τ / f.
    double sum = 0, sum2 = 0, cross = 0;
    const double n = double(lags.size());
    for (size_t i = 0; i < lags.size(); ++i) {
      const double fx = (c * lags[i].x - s * lags[i].y) / f, fy = (s * lags[i].x + c * lags[i].y) / f;
      const double v = wrapSample(at, J(0, 0) * fx + J(0, 1) * fy, J(1, 0) * fx + J(1, 1) * fy);
      sum += v;
      sum2 += v * v;
      cross += v * rv[i];
    }
    const double var = sum2 - sum * sum / n;
    if (!(var > 1e-12) || !(rss > 1e-12)) return -2.0;
    return cross / std::sqrt(var * rss);  // rv is mean-free, so Σ (v - v̄) rv = Σ v rv
  };
  double best = -3, bf = 1, bphi = 0;
  const double step = 1.03;
  for (double f = scale_min; f <= scale_max * 1.0001; f *= step)
    for (double phi = -90; phi < 90; phi += 2) {
      const double sc = score(f, phi);
      if (sc > best) best = sc, bf = f, bphi = phi;
    }
  const double f0 = bf, p0 = bphi;
  for (int i = -10; i <= 10; ++i)
    for (int j = -8; j <= 8; ++j) {
      const double f = f0 * std::pow(step, i / 10.0), phi = p0 + 0.25 * j;
      const double sc = score(f, phi);
      if (sc > best) best = sc, bf = f, bphi = phi;
    }
  if (match) *match = best;
  return {bf, wrapDegrees(bphi, 180)};
}

cv::Mat truthImage(const TruthFrame& truth, double rotation_deg, double scale, int n) {
  // Output pixel p (centre c) -> surface-frame texel q = R_φᵀ (p - c) / f -> native J q.
  const double a = rotation_deg * kPi / 180, c = std::cos(a), s = std::sin(a);
  const cv::Matx22d Rt(c, -s, s, c);
  const cv::Matx22d A = truth.J * Rt * (1.0 / scale);
  const cv::Vec2d ctr(n / 2.0, n / 2.0);
  const cv::Vec2d off = -(A * ctr);
  const cv::Matx23d M(A(0, 0), A(0, 1), off[0], A(1, 0), A(1, 1), off[1]);
  const cv::Mat src = lowPassedTruth(truth);
  cv::Mat out;
  cv::warpAffine(src, out, M, {n, n}, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_WRAP);
  return out;
}

double truthSymmetryDeg(const TruthFrame& truth, int R) {
  const cv::Mat at = circularAutocorrelation(luminance(lowPassedTruth(truth)));
  const cv::Matx22d J = truth.J;
  auto sample = [&](double x, double y) { return wrapSample(at, J(0, 0) * x + J(0, 1) * y, J(1, 0) * x + J(1, 1) * y); };
  std::vector<double> a, b;
  for (int dy = -R; dy <= R; ++dy)
    for (int dx = -R; dx <= R; ++dx) {
      const int r2 = dx * dx + dy * dy;
      if (r2 < 4 || r2 > R * R) continue;
      a.push_back(sample(dx, dy));
      b.push_back(sample(-dy, dx));  // the lag turned by 90°
    }
  const double n = double(a.size());
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i] / n, mb += b[i] / n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  const double rho = (saa > 0 && sbb > 0) ? sab / std::sqrt(saa * sbb) : 0;
  return rho >= 0.85 ? 90.0 : 180.0;
}

RecoveryFigures measureRecovery(cl::Context& ctx, const cv::Mat& recovered, const TruthFrame& truth,
                                double claimed_rotation_deg, const RecoveryOptions& options) {
  options.check();
  if (recovered.empty() || recovered.type() != CV_32FC3)
    throw InvalidInput("the recovered texture must be a non-empty RGB float image", "recovered");
  if (truth.texture.empty() || truth.texture.type() != CV_32FC3)
    throw InvalidInput("the true texture must be a non-empty RGB float image", "truth");
  const int n = std::min({options.crop, recovered.cols, recovered.rows});
  if (n < 24) throw InvalidInput("the recovered texture is smaller than 24 texels", "recovered");
  RecoveryFigures r;
  r.crop = n;
  const cv::Mat rec = centreCrop(recovered, n);
  // Scale and orientation from the autocorrelation of a (possibly larger) centre crop.
  const int m = std::max(n, std::min({options.acf_crop > 0 ? options.acf_crop : n, recovered.cols, recovered.rows}));
  const int R = options.lag_radius > 0 ? std::min(options.lag_radius, (m - 1) / 2) : m / 3;
  const cv::Vec2d fp =
      autocorrelationSimilarity(m == n ? rec : centreCrop(recovered, m), truth, R, options.scale_min, options.scale_max, &r.match);
  r.scale_ratio = fp[0];
  r.scale_error = std::abs(fp[0] - 1);
  r.symmetry_deg = truthSymmetryDeg(truth, R);
  r.orientation_deg = wrapDegrees(claimed_rotation_deg + fp[1], r.symmetry_deg);
  r.orientation_error_deg = std::abs(r.orientation_deg);
  // The truth in the recovered frame at the claimed claims: rotated by -α, scale 1.
  const cv::Mat t = truthImage(truth, -claimed_rotation_deg, 1.0, n);
  const BdsResult b = bidirectionalSimilarity(ctx, gainMatched(rec, t), t, options.bds);
  r.bds = b.bds;
  r.coherence = b.coherence;
  r.completeness = b.completeness;
  r.bds_min = r.bds_max = r.bds;
  return r;
}

RecoveryFigures measureRecoveryOverCrops(cl::Context& ctx, const cv::Mat& recovered, const TruthFrame& truth,
                                         double claimed_rotation_deg, const RecoveryOptions& options, int grid) {
  options.check();
  RETEX_CHECK_ARG(grid >= 1 && grid <= 16, "grid", "the crop grid must be 1..16 per side, got {}", grid);
  if (recovered.empty()) throw InvalidInput("the recovered texture is empty", "recovered");
  const int n = std::min({options.crop, recovered.cols, recovered.rows});
  if (recovered.cols < 2 * n && recovered.rows < 2 * n)
    return measureRecovery(ctx, recovered, truth, claimed_rotation_deg, options);
  // Each crop is the larger of the BDS and the autocorrelation crops, centred on the grid
  // point (clamped into the image); measureRecovery takes both as its centre crops.
  const int side = std::max(n, std::min({options.acf_crop, recovered.cols, recovered.rows}));
  std::vector<RecoveryFigures> all;
  for (int gy = 1; gy <= grid; ++gy)
    for (int gx = 1; gx <= grid; ++gx) {
      const int cx = gx * recovered.cols / (grid + 1), cy = gy * recovered.rows / (grid + 1);
      const cv::Rect r(std::clamp(cx - side / 2, 0, recovered.cols - side), std::clamp(cy - side / 2, 0, recovered.rows - side),
                       side, side);
      all.push_back(measureRecovery(ctx, recovered(r).clone(), truth, claimed_rotation_deg, options));
    }
  auto median = [&](auto get) {
    std::vector<double> v;
    for (const RecoveryFigures& f : all) v.push_back(get(f));
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  RecoveryFigures m = all[0];
  m.bds = median([](const RecoveryFigures& f) { return f.bds; });
  m.coherence = median([](const RecoveryFigures& f) { return f.coherence; });
  m.completeness = median([](const RecoveryFigures& f) { return f.completeness; });
  m.scale_ratio = median([](const RecoveryFigures& f) { return f.scale_ratio; });
  m.scale_error = std::abs(m.scale_ratio - 1);
  const double err = median([](const RecoveryFigures& f) { return f.orientation_error_deg; });
  for (const RecoveryFigures& f : all)
    if (f.orientation_error_deg == err) {
      m.orientation_deg = f.orientation_deg;
      m.match = f.match;
      m.symmetry_deg = f.symmetry_deg;
      break;
    }
  m.orientation_error_deg = err;
  m.crops = int(all.size());
  m.bds_min = m.bds_max = all[0].bds;
  for (const RecoveryFigures& f : all) m.bds_min = std::min(m.bds_min, f.bds), m.bds_max = std::max(m.bds_max, f.bds);
  return m;
}

NaiveTexture naiveBaseTexture(const cv::Mat& photo_rgb, const cv::Mat& object_mask, const geom::RasterMaps& maps,
                              const std::vector<int>& parts, const cv::Vec3d& up, double max_tilt_deg, int min_side) {
  if (photo_rgb.size() != maps.face.size() || object_mask.size() != maps.face.size())
    throw InvalidInput("photo, mask and raster sizes differ", "image");
  const cv::Vec3d u = up / cv::norm(up);
  const double lim = std::sin(max_tilt_deg * kPi / 180);
  cv::Mat side(maps.face.size(), CV_32S, cv::Scalar(0));
  int best = 0;
  cv::Point best_at;
  for (int y = 0; y < side.rows; ++y)
    for (int x = 0; x < side.cols; ++x) {
      if (maps.face.at<int>(y, x) < 0 || object_mask.at<uchar>(y, x) == 0) continue;
      if (std::find(parts.begin(), parts.end(), maps.part.at<int>(y, x)) == parts.end()) continue;
      const cv::Vec3f nf = maps.face_normal.at<cv::Vec3f>(y, x);
      if (std::abs(nf[0] * u[0] + nf[1] * u[1] + nf[2] * u[2]) > lim) continue;
      const int a = y > 0 ? side.at<int>(y - 1, x) : 0, b = x > 0 ? side.at<int>(y, x - 1) : 0,
                c = (y > 0 && x > 0) ? side.at<int>(y - 1, x - 1) : 0;
      const int s = std::min({a, b, c}) + 1;
      side.at<int>(y, x) = s;
      if (s > best) best = s, best_at = {x, y};
    }
  NaiveTexture t;
  if (best < min_side) return t;
  t.square = cv::Rect(best_at.x - best + 1, best_at.y - best + 1, best, best);
  photo_rgb(t.square).convertTo(t.image, CV_32FC3);
  cv::Vec3d n(0, 0, 0);
  for (int y = t.square.y; y < t.square.br().y; ++y)
    for (int x = t.square.x; x < t.square.br().x; ++x) {
      const cv::Vec3f f = maps.face_normal.at<cv::Vec3f>(y, x);
      n += cv::Vec3d(f[0], f[1], f[2]);
    }
  t.normal = n / cv::norm(n);
  return t;
}

double ciede2000(const cv::Vec3d& a, const cv::Vec3d& b) {
  const double deg = kPi / 180.0;
  const double C1 = std::hypot(a[1], a[2]), C2 = std::hypot(b[1], b[2]), Cm = (C1 + C2) / 2;
  const double G = 0.5 * (1 - std::sqrt(std::pow(Cm, 7) / (std::pow(Cm, 7) + std::pow(25.0, 7))));
  const double a1 = (1 + G) * a[1], a2 = (1 + G) * b[1];
  const double C1p = std::hypot(a1, a[2]), C2p = std::hypot(a2, b[2]);
  auto hue = [&](double x, double y) {
    if (x == 0 && y == 0) return 0.0;
    const double h = std::atan2(y, x) / deg;
    return h < 0 ? h + 360 : h;
  };
  const double h1 = hue(a1, a[2]), h2 = hue(a2, b[2]);
  const double dL = b[0] - a[0], dC = C2p - C1p;
  double dh = 0;
  if (C1p * C2p != 0) dh = std::abs(h2 - h1) <= 180 ? h2 - h1 : (h2 - h1 > 180 ? h2 - h1 - 360 : h2 - h1 + 360);
  const double dH = 2 * std::sqrt(C1p * C2p) * std::sin(dh / 2 * deg);
  const double Lm = (a[0] + b[0]) / 2, Cmp = (C1p + C2p) / 2;
  double hm = h1 + h2;
  if (C1p * C2p != 0)
    hm = std::abs(h1 - h2) <= 180 ? (h1 + h2) / 2 : (h1 + h2 < 360 ? (h1 + h2 + 360) / 2 : (h1 + h2 - 360) / 2);
  const double T = 1 - 0.17 * std::cos((hm - 30) * deg) + 0.24 * std::cos(2 * hm * deg) +
                   0.32 * std::cos((3 * hm + 6) * deg) - 0.20 * std::cos((4 * hm - 63) * deg);
  const double dTheta = 30 * std::exp(-std::pow((hm - 275) / 25, 2));
  const double Rc = 2 * std::sqrt(std::pow(Cmp, 7) / (std::pow(Cmp, 7) + std::pow(25.0, 7)));
  const double Sl = 1 + 0.015 * (Lm - 50) * (Lm - 50) / std::sqrt(20 + (Lm - 50) * (Lm - 50));
  const double Sc = 1 + 0.045 * Cmp, Sh = 1 + 0.015 * Cmp * T;
  const double Rt = -std::sin(2 * dTheta * deg) * Rc;
  return std::sqrt(std::pow(dL / Sl, 2) + std::pow(dC / Sc, 2) + std::pow(dH / Sh, 2) + Rt * (dC / Sc) * (dH / Sh));
}

cv::Vec3d labOfLinearRgb(const cv::Vec3d& rgb) {
  const double r = std::clamp(rgb[0], 0.0, 1.0), g = std::clamp(rgb[1], 0.0, 1.0), b = std::clamp(rgb[2], 0.0, 1.0);
  // sRGB primaries, D65 white.
  const double X = 0.4124564 * r + 0.3575761 * g + 0.1804375 * b;
  const double Y = 0.2126729 * r + 0.7151522 * g + 0.0721750 * b;
  const double Z = 0.0193339 * r + 0.1191920 * g + 0.9503041 * b;
  auto f = [](double t) { return t > 216.0 / 24389 ? std::cbrt(t) : (24389.0 / 27 * t + 16) / 116; };
  const double fx = f(X / 0.95047), fy = f(Y), fz = f(Z / 1.08883);
  return {116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)};
}

}  // namespace retex::vision
