#include "pipelines/transfer/illumination.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <fmt/format.h>

#include "core/error.h"
#include "imgproc/color.h"
#include "vision/view.h"

namespace retex::transfer {

void IlluminationOptions::check() const {
  RETEX_CHECK_ARG(rounds >= 1 && rounds <= 100, "rounds", "rounds must be in [1, 100], got {}", rounds);
  RETEX_CHECK_ARG(solver_iterations >= 1, "solver_iterations", "solver_iterations must be >= 1, got {}",
                  solver_iterations);
  RETEX_CHECK_ARG(regularization >= 0 && std::isfinite(regularization), "regularization",
                  "regularization must be >= 0, got {}", regularization);
  RETEX_CHECK_ARG(min_intensity >= 0 && min_intensity < 1, "min_intensity", "min_intensity must be in [0, 1), got {}",
                  min_intensity);
  RETEX_CHECK_ARG(min_shading > 0 && std::isfinite(min_shading), "min_shading", "min_shading must be > 0, got {}",
                  min_shading);
  RETEX_CHECK_ARG(max_pairs >= 1, "max_pairs", "max_pairs must be >= 1, got {}", max_pairs);
  RETEX_CHECK_ARG(std::isfinite(stationarity_sigma) && stationarity_sigma >= 0, "stationarity_sigma",
                  "stationarity_sigma must be >= 0, got {}", stationarity_sigma);
  RETEX_CHECK_ARG(stationarity_pairs >= 0, "stationarity_pairs", "stationarity_pairs must be >= 0, got {}",
                  stationarity_pairs);
  RETEX_CHECK_ARG(region_erode >= 0, "region_erode", "region_erode must be >= 0, got {}", region_erode);
  RETEX_CHECK_ARG(clip_level > 0 && clip_level <= 1, "clip_level", "clip_level must be in (0, 1], got {}", clip_level);
  double start_sum = 0;
  for (double v : start) {
    RETEX_CHECK_ARG(std::isfinite(v) && v >= 0, "start", "start coefficients must be finite and >= 0");
    start_sum += v;
  }
  RETEX_CHECK_ARG(start.empty() || start_sum > 0, "start", "start coefficients must not all be 0");
  RETEX_CHECK_ARG(light_falloff == "auto" || light_falloff == "on" || light_falloff == "off", "light_falloff",
                  "must be auto, on or off, got '{}'", light_falloff);
  RETEX_CHECK_ARG(std::isfinite(align_blur_fraction) && align_blur_fraction > 0, "align_blur_fraction",
                  "must be > 0, got {}", align_blur_fraction);
  RETEX_CHECK_ARG(std::isfinite(align_max_scale) && align_max_scale > 0, "align_max_scale", "must be > 0, got {}",
                  align_max_scale);
  RETEX_CHECK_ARG(std::isfinite(align_min_gain) && align_min_gain >= 0, "align_min_gain", "must be >= 0, got {}",
                  align_min_gain);
}

SilhouetteAlignment alignSilhouette(const cv::Mat& coverage, const cv::Mat& mask, const IlluminationOptions& o) {
  RETEX_CHECK_INPUT(coverage.type() == CV_8UC1 && mask.type() == CV_8UC1 && coverage.size() == mask.size(),
                    "coverage", "coverage and mask must be CV_8UC1 of one size");
  SilhouetteAlignment a;
  const cv::Mat cov = coverage != 0, obj = mask != 0;
  a.iou_before = a.iou_after = vision::maskIou(cov, obj);
  if (!o.align_silhouette || cv::countNonZero(cov) < 16 || cv::countNonZero(obj) < 16) return a;
  const cv::Rect box = cv::boundingRect(obj) | cv::boundingRect(cov);
  const double sigma = std::max(1.0, o.align_blur_fraction * std::max(box.width, box.height));
  cv::Mat t, in;
  obj.convertTo(t, CV_32F, 1.0 / 255);
  cov.convertTo(in, CV_32F, 1.0 / 255);
  cv::GaussianBlur(t, t, cv::Size(0, 0), sigma);
  cv::GaussianBlur(in, in, cv::Size(0, 0), sigma);
  cv::Mat w = cv::Mat::eye(2, 3, CV_32F);
  try {
    cv::findTransformECC(t, in, w, cv::MOTION_AFFINE,
                         cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-6), cv::noArray(), 1);
  } catch (const cv::Exception&) {
    return a;  // did not converge: the render as it is
  }
  cv::Matx23d W;
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 3; ++k) W(r, k) = w.at<float>(r, k);
  const cv::Matx22d L(W(0, 0), W(0, 1), W(1, 0), W(1, 1));
  cv::Mat sv;
  cv::SVD::compute(cv::Mat(L), sv, cv::SVD::NO_UV);
  const double smax = sv.at<double>(0), smin = sv.at<double>(1);
  if (!(smin > 1 / (1 + o.align_max_scale) && smax < 1 + o.align_max_scale) || !std::isfinite(W(0, 2) + W(1, 2)))
    return a;
  SilhouetteAlignment trial = a;
  trial.warp = W;
  trial.applied = true;
  const double iou = vision::maskIou(alignImage(coverage, trial, true), obj);
  if (iou < a.iou_before + o.align_min_gain) return a;
  trial.iou_after = iou;
  return trial;
}

cv::Mat alignImage(const cv::Mat& img, const SilhouetteAlignment& alignment, bool nearest, double fill) {
  if (!alignment.applied) return img.clone();
  cv::Mat out;
  cv::warpAffine(img, out, cv::Mat(alignment.warp), img.size(),
                 (nearest ? cv::INTER_NEAREST : cv::INTER_LINEAR) | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT,
                 cv::Scalar::all(fill));
  return out;
}

void applyInverseSquareFalloff(std::vector<cv::Mat>& images, const std::vector<cv::Vec3f>& positions,
                               const cv::Mat& depth, const cv::Mat& coverage, const geom::Camera& camera,
                               double reference) {
  RETEX_CHECK_ARG(std::isfinite(reference) && reference > 0, "reference", "must be > 0, got {}", reference);
  RETEX_CHECK_INPUT(images.size() == positions.size(), "positions", "{} light positions for {} basis images",
                    positions.size(), images.size());
  RETEX_CHECK_INPUT(depth.type() == CV_32FC1 && coverage.type() == CV_8UC1 && depth.size() == coverage.size(),
                    "depth", "depth (CV_32FC1) and coverage (CV_8UC1) must have one size");
  for (const cv::Mat& b : images)
    RETEX_CHECK_INPUT(b.type() == CV_32FC1 && b.size() == depth.size(), "images",
                      "every basis image must be CV_32FC1 of the depth map's size");
  std::vector<cv::Point> px;
  cv::findNonZero(coverage, px);
  std::vector<cv::Vec3d> P(px.size());
  for (size_t i = 0; i < px.size(); ++i)
    P[i] = camera.unproject(px[i].x + 0.5, px[i].y + 0.5, depth.at<float>(px[i]));
  const double r2 = reference * reference;
  for (size_t k = 0; k < images.size(); ++k) {
    const cv::Vec3d l(positions[k][0], positions[k][1], positions[k][2]);
    for (size_t i = 0; i < px.size(); ++i) {
      const cv::Vec3d d = l - P[i];
      images[k].at<float>(px[i]) *= float(r2 / std::max(1e-12, d.dot(d)));
    }
  }
}

cv::Mat srgbToLinear(const cv::Mat& srgb) {
  cv::Mat out = srgb.clone();
  RETEX_CHECK(out.depth() == CV_32F, "srgbToLinear needs a float image");
  // Every float of the image: forEach<float> on a 3-channel Mat would visit only the first
  // third of each row (it steps by elements of the Mat's type, read as one float).
  out.reshape(1).forEach<float>([](float& v, const int*) { v = srgbDecode(v); });
  return out;
}

cv::Mat linearToSrgb(const cv::Mat& linear) {
  cv::Mat out = linear.clone();
  RETEX_CHECK(out.depth() == CV_32F, "linearToSrgb needs a float image");
  out.reshape(1).forEach<float>([](float& v, const int*) { v = srgbEncode(v); });
  return out;
}

std::vector<double> projectToSimplex(const std::vector<double>& v) {
  // Sort-based projection (Held et al. 1974; Duchi et al. 2008).
  std::vector<double> u = v;
  std::sort(u.begin(), u.end(), std::greater<>());
  double css = 0, theta = 0;
  for (size_t i = 0; i < u.size(); ++i) {
    css += u[i];
    const double t = (css - 1.0) / double(i + 1);
    if (u[i] - t > 0) theta = t;
  }
  std::vector<double> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) out[i] = std::max(0.0, v[i] - theta);
  return out;
}

namespace {

// min x^T A x on the simplex, FISTA with restart, from x0.
Eigen::VectorXd solveSimplex(const Eigen::MatrixXd& A, const Eigen::VectorXd& x0, int iterations) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A, Eigen::EigenvaluesOnly);
  const double L = 2.0 * std::max(es.eigenvalues().maxCoeff(), 1e-300);
  auto proj = [](const Eigen::VectorXd& v) {
    const std::vector<double> p = projectToSimplex(std::vector<double>(v.data(), v.data() + v.size()));
    return Eigen::Map<const Eigen::VectorXd>(p.data(), Eigen::Index(p.size())).eval();
  };
  auto f = [&](const Eigen::VectorXd& x) { return x.dot(A * x); };
  Eigen::VectorXd x = proj(x0), y = x;
  double t = 1, fx = f(x);
  for (int it = 0; it < iterations; ++it) {
    const Eigen::VectorXd xn = proj(y - (2.0 / L) * (A * y));
    const double fn = f(xn);
    if (fn > fx) {  // restart the momentum
      y = x;
      t = 1;
      continue;
    }
    const double tn = (1 + std::sqrt(1 + 4 * t * t)) / 2;
    y = xn + ((t - 1) / tn) * (xn - x);
    if ((xn - x).lpNorm<Eigen::Infinity>() < 1e-12) {
      x = xn;
      break;
    }
    x = xn;
    fx = fn;
    t = tn;
  }
  return x;
}

// Normalized Gaussian convolution of `img` (CV_32FC1) inside `weight` (CV_32FC1 0/1).
cv::Mat localMean(const cv::Mat& img, const cv::Mat& weight, const cv::Mat& weight_blur, double sigma) {
  cv::Mat num;
  cv::GaussianBlur(img.mul(weight), num, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
  cv::Mat out;
  cv::divide(num, cv::max(weight_blur, 1e-6), out);
  return out;
}

// Stationarity rows: for every region, sampled pixels with the local means (inside the
// region) of the linear photo and of every basis image; `set` = the region's index.
struct LocalRows {
  std::vector<cv::Vec3f> i;
  std::vector<std::vector<float>> b;  // K values per row
  std::vector<int> set;
};

LocalRows stationarityRows(const cv::Mat& lin, const cv::Mat& srgb, const std::vector<cv::Mat>& basis,
                           const cv::Mat& coverage, const cv::Mat& regions, const IlluminationOptions& o) {
  LocalRows rows;
  double lo = 0, hi = 0;
  cv::minMaxLoc(regions, &lo, &hi);
  if (hi < 0 || o.stationarity_pairs == 0) return rows;
  std::vector<cv::Mat> srgb_ch;
  cv::split(srgb, srgb_ch);
  const cv::Mat unclipped = (srgb_ch[0] < o.clip_level) & (srgb_ch[1] < o.clip_level) & (srgb_ch[2] < o.clip_level);
  std::vector<cv::Mat> lin_ch;
  cv::split(lin, lin_ch);
  const double sigma = o.stationarity_sigma;
  std::vector<cv::Mat> masks;
  std::vector<std::vector<cv::Point>> pixels;
  size_t total = 0;
  for (int g = 0; g <= int(hi); ++g) {
    cv::Mat m = (regions == g) & (coverage != 0);
    if (o.region_erode > 0)
      cv::erode(m, m, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * o.region_erode + 1, 2 * o.region_erode + 1}));
    m &= unclipped;
    std::vector<cv::Point> px;
    cv::findNonZero(m, px);
    total += px.size();
    masks.push_back(m);
    pixels.push_back(std::move(px));
  }
  if (total == 0) return rows;
  cv::RNG rng(o.seed ^ 0x5eed5eedULL);
  const size_t K = basis.size();
  for (size_t g = 0; g < masks.size(); ++g) {
    std::vector<cv::Point> px = pixels[g];
    const int want = int(std::ceil(double(o.stationarity_pairs) * double(px.size()) / double(total)));
    if (px.size() < 2 || want < 2) continue;
    if (int(px.size()) > want) {  // a seeded subsample (partial Fisher-Yates)
      for (int k = 0; k < want; ++k) std::swap(px[size_t(k)], px[size_t(k + rng.uniform(0, int(px.size()) - k))]);
      px.resize(size_t(want));
    }
    cv::Mat w, wb;
    masks[g].convertTo(w, CV_32F, 1.0 / 255.0);
    cv::GaussianBlur(w, wb, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
    std::array<cv::Mat, 3> li;
    for (int c = 0; c < 3; ++c) li[size_t(c)] = localMean(lin_ch[size_t(c)], w, wb, sigma);
    const size_t first = rows.i.size();
    for (const cv::Point& a : px) {
      rows.i.push_back({li[0].at<float>(a), li[1].at<float>(a), li[2].at<float>(a)});
      rows.b.emplace_back(K);
      rows.set.push_back(int(g));
    }
    for (size_t k = 0; k < K; ++k) {
      const cv::Mat bk = localMean(basis[k], w, wb, sigma);
      for (size_t r = 0; r < px.size(); ++r) rows.b[first + r][k] = bk.at<float>(px[r]);
    }
  }
  return rows;
}

// Same-reflectance sets with a free gain each (used when regions are given): rows i with
// linear intensity I_i (one channel), basis values B_i and set j(i); minimizes
//   E(c, a) = Σ_i (w_i (I_i - a_j(i) S_i))² / n,   S = B c,  c >= 0,  Σ c = 1,
// w_i = 1 / I_i (pixel_relative_residual) or 1 / the set's mean I, alternating the
// closed-form gains a_j = Σ w² I S / Σ w² S² with a non-negative least-squares step for c
// (FISTA on the normal equations, ridge μ = regularization × trace / K towards 0), then
// rescaling c onto the simplex (the gains absorb the scale). The residual is relative and
// bounded where the basis is dark: a mix that leaves lit pixels black pays for them
// instead of dividing by a floor.
Eigen::VectorXd solveGains(const Eigen::MatrixXd& B, const Eigen::VectorXd& I, const std::vector<int>& set, int sets,
                           const IlluminationOptions& o, double* energy, double* energy_uniform, double* energy_start) {
  const Eigen::Index n = B.rows(), K = B.cols();
  const Eigen::VectorXd uniform = Eigen::VectorXd::Constant(K, 1.0 / double(K));
  // Row weights: 1 / I_i (pixel-relative residuals) or 1 / the set's mean I (set-relative).
  Eigen::ArrayXd w(n);
  if (o.pixel_relative_residual) {
    w = I.array().inverse();
  } else {
    std::vector<double> sum(size_t(sets), 0.0), cnt(size_t(sets), 0.0);
    for (Eigen::Index i = 0; i < n; ++i) {
      sum[size_t(set[size_t(i)])] += I(i);
      cnt[size_t(set[size_t(i)])] += 1;
    }
    for (Eigen::Index i = 0; i < n; ++i) {
      const size_t j = size_t(set[size_t(i)]);
      w(i) = cnt[j] / std::max(1e-300, sum[j]);
    }
  }
  const Eigen::ArrayXd w2 = w.square();
  auto gainsOf = [&](const Eigen::VectorXd& c) {
    const Eigen::ArrayXd S = (B * c).array();
    std::vector<double> num(size_t(sets), 0.0), den(size_t(sets), 0.0);
    for (Eigen::Index i = 0; i < n; ++i) {
      num[size_t(set[size_t(i)])] += w2(i) * I(i) * S(i);
      den[size_t(set[size_t(i)])] += w2(i) * S(i) * S(i);
    }
    std::vector<double> a(size_t(sets), 0.0);
    for (size_t j = 0; j < a.size(); ++j) a[j] = den[j] > 1e-300 ? num[j] / den[j] : 0.0;
    return a;
  };
  auto energyOf = [&](const Eigen::VectorXd& c) {
    const std::vector<double> a = gainsOf(c);
    const Eigen::ArrayXd S = (B * c).array();
    double e = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d = w(i) * (I(i) - a[size_t(set[size_t(i)])] * S(i));
      e += d * d;
    }
    return e / double(n);
  };
  *energy_uniform = energyOf(uniform);
  Eigen::VectorXd c = uniform;
  if (!o.start.empty()) {
    c = Eigen::Map<const Eigen::VectorXd>(o.start.data(), K);
    c /= c.sum();
  }
  double e_prev = energyOf(c);
  *energy_start = e_prev;
  for (int round = 0; round < 4 * o.rounds; ++round) {
    const std::vector<double> a = gainsOf(c);
    Eigen::VectorXd scale(n);
    for (Eigen::Index i = 0; i < n; ++i) scale(i) = a[size_t(set[size_t(i)])] * w(i);
    const Eigen::MatrixXd A = B.array().colwise() * scale.array();
    Eigen::MatrixXd Q = A.transpose() * A;
    const Eigen::VectorXd q = A.transpose() * (w * I.array()).matrix();
    Q.diagonal().array() += o.regularization * Q.trace() / double(K);
    const double L = std::max(1e-300, Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Q, Eigen::EigenvaluesOnly)
                                          .eigenvalues()
                                          .maxCoeff());
    Eigen::VectorXd x = c, y = c;
    double t = 1;
    for (int it = 0; it < o.solver_iterations; ++it) {
      const Eigen::VectorXd xn = (y - (Q * y - q) / L).cwiseMax(0.0);
      const double tn = (1 + std::sqrt(1 + 4 * t * t)) / 2;
      y = xn + ((t - 1) / tn) * (xn - x);
      const double step = (xn - x).lpNorm<Eigen::Infinity>();
      x = xn;
      t = tn;
      if (step < 1e-9 * std::max(1e-300, x.lpNorm<Eigen::Infinity>())) break;
    }
    const double sum = x.sum();
    if (!(sum > 0)) break;
    x /= sum;
    const double e = energyOf(x);
    if (!(e < e_prev)) break;
    const bool converged = e_prev - e < 1e-7;
    c = x;
    e_prev = e;
    if (converged) break;
  }
  *energy = e_prev;
  return c;
}

}  // namespace

IlluminationEstimate estimateIllumination(const cv::Mat& photo, const std::vector<cv::Mat>& basis,
                                          const cv::Mat& coverage, const std::vector<PixelPair>& pairs,
                                          const IlluminationOptions& o, const cv::Mat& regions) {
  o.check();
  RETEX_CHECK_INPUT(!photo.empty() && photo.type() == CV_32FC3, "photo", "photo must be an RGB float image");
  RETEX_CHECK_INPUT(!basis.empty(), "basis", "the shading basis is empty");
  for (const cv::Mat& b : basis)
    RETEX_CHECK_INPUT(b.size() == photo.size() && b.type() == CV_32FC1, "basis",
                      "every shading basis image must be CV_32FC1 of the photo's size");
  RETEX_CHECK_INPUT(coverage.size() == photo.size() && coverage.type() == CV_8UC1, "coverage",
                    "coverage must be CV_8UC1 of the photo's size");
  const int K = int(basis.size());
  RETEX_CHECK_ARG(o.start.empty() || int(o.start.size()) == K, "start", "start has {} coefficients for {} basis images",
                  o.start.size(), K);
  const cv::Mat lin = srgbToLinear(photo);
  const cv::Rect frame(0, 0, photo.cols, photo.rows);

  std::vector<PixelPair> use;
  for (const PixelPair& pq : pairs) {
    if (!frame.contains(pq.a) || !frame.contains(pq.b) || pq.a == pq.b) continue;
    if (!coverage.at<uchar>(pq.a) || !coverage.at<uchar>(pq.b)) continue;
    const cv::Vec3f ia = lin.at<cv::Vec3f>(pq.a), ib = lin.at<cv::Vec3f>(pq.b);
    bool ok = true;
    for (int c = 0; c < 3; ++c) ok = ok && ia[c] >= o.min_intensity && ib[c] >= o.min_intensity;
    if (ok) use.push_back(pq);
  }
  if (int(use.size()) > o.max_pairs) {
    std::vector<PixelPair> sub;
    for (int i = 0; i < o.max_pairs; ++i) sub.push_back(use[size_t(double(i) * use.size() / o.max_pairs)]);
    use.swap(sub);
  }
  LocalRows local;
  const bool with_regions = !regions.empty() && o.stationarity_sigma > 0;
  if (with_regions) {
    RETEX_CHECK_INPUT(regions.size() == photo.size() && regions.type() == CV_32SC1, "regions",
                      "regions must be CV_32SC1 of the photo's size");
    local = stationarityRows(lin, photo, basis, coverage, regions, o);
    LocalRows kept;  // the same intensity floor as the exact pairs
    for (size_t i = 0; i < local.i.size(); ++i) {
      if (std::min({local.i[i][0], local.i[i][1], local.i[i][2]}) < o.min_intensity) continue;
      kept.i.push_back(local.i[i]);
      kept.b.push_back(std::move(local.b[i]));
      kept.set.push_back(local.set[i]);
    }
    local = std::move(kept);
  }
  const int n_exact = int(use.size()), n_local = int(local.i.size());
  RETEX_CHECK_INPUT(n_exact + n_local > 0, "pairs",
                    "no usable pixel pair (covered, inside the photo, not black) for the illumination");
  const int n = n_exact;
  Eigen::MatrixXd Bp(n, K), Bq(n, K), Ip(n, 3), Iq(n, 3);
  for (int i = 0; i < n_exact; ++i) {
    for (int k = 0; k < K; ++k) {
      Bp(i, k) = basis[k].at<float>(use[i].a);
      Bq(i, k) = basis[k].at<float>(use[i].b);
    }
    const cv::Vec3f ia = lin.at<cv::Vec3f>(use[i].a), ib = lin.at<cv::Vec3f>(use[i].b);
    for (int c = 0; c < 3; ++c) {
      Ip(i, c) = ia[c];
      Iq(i, c) = ib[c];
    }
  }
  const Eigen::VectorXd uniform = Eigen::VectorXd::Constant(K, 1.0 / K);
  // A pair with a pixel the mix leaves (nearly) unlit cannot explain its intensity: it costs
  // the largest relative residual, 4 (otherwise a mix dark at both pixels of many pairs would
  // look like flat shading, I / floor, and cost nothing).
  auto energyOf = [&](int c, const Eigen::VectorXd& x) {
    const Eigen::ArrayXd sp = Bp * x, sq = Bq * x;
    const Eigen::ArrayXd rp = Ip.col(c).array() / sp.max(o.min_shading), rq = Iq.col(c).array() / sq.max(o.min_shading);
    const Eigen::ArrayXd e = ((rp - rq) / ((rp + rq) / 2)).square();
    return (sp.min(sq) < o.min_shading).select(Eigen::ArrayXd::Constant(e.size(), 4.0), e).sum();
  };

  IlluminationEstimate out;
  out.pairs_used = n_exact + n_local;
  out.stationarity_pairs = n_local;
  if (with_regions) {
    // Rows: both pixels of every exact pair (a set each), then the regions' samples (a set
    // per region).
    const int rows = 2 * n_exact + n_local;
    Eigen::MatrixXd B(rows, K);
    B << Bp, Bq, Eigen::MatrixXd::Zero(n_local, K);
    std::vector<int> set_of(static_cast<size_t>(rows), 0);
    for (int i = 0; i < n_exact; ++i) set_of[size_t(i)] = set_of[size_t(n_exact + i)] = i;
    int sets = n_exact, max_region = -1;
    for (int j = 0; j < n_local; ++j) {
      for (int k = 0; k < K; ++k) B(2 * n_exact + j, k) = local.b[size_t(j)][size_t(k)];
      set_of[size_t(2 * n_exact + j)] = n_exact + local.set[size_t(j)];
      max_region = std::max(max_region, local.set[size_t(j)]);
    }
    sets += max_region + 1;
    for (int c = 0; c < 3; ++c) {
      Eigen::VectorXd I(rows);
      I << Ip.col(c), Iq.col(c), Eigen::VectorXd::Zero(n_local);
      for (int j = 0; j < n_local; ++j) I(2 * n_exact + j) = local.i[size_t(j)][c];
      double e = 0, eu = 0, es = 0;
      const Eigen::VectorXd x = solveGains(B, I, set_of, sets, o, &e, &eu, &es);
      out.energy += e;
      out.energy_start += es;
      out.energy_uniform += eu;
      out.coefficients[c].assign(x.data(), x.data() + K);
    }
  }
  for (int c = 0; c < 3 && !with_regions; ++c) {
    out.energy_uniform += energyOf(c, uniform) / n;
    Eigen::VectorXd x = uniform;
    for (int round = 0; round < o.rounds; ++round) {
      const Eigen::ArrayXd sp = (Bp * x).array().max(o.min_shading), sq = (Bq * x).array().max(o.min_shading);
      const Eigen::ArrayXd w = 4.0 / (Ip.col(c).array() * sq + Iq.col(c).array() * sp).square();
      // Rows of V scaled by sqrt(w / n): Q = V^T V.
      const Eigen::MatrixXd V =
          ((Bq.array().colwise() * Ip.col(c).array() - Bp.array().colwise() * Iq.col(c).array()).colwise() *
           (w / double(n)).sqrt())
              .matrix();
      Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(K, K);
      Q.selfadjointView<Eigen::Lower>().rankUpdate(V.transpose());
      Q = Q.selfadjointView<Eigen::Lower>();
      const double mu = o.regularization * Q.trace() / K;
      Q.diagonal().array() += mu;
      const Eigen::VectorXd xn = solveSimplex(Q, x, o.solver_iterations);
      // The quadratic model is only valid near x (weights from x; a light dark at both
      // pixels of many pairs costs nothing in it): step towards its minimizer as far as
      // the true relative energy keeps falling (backtracking on the segment, which stays
      // on the simplex).
      const double e0 = energyOf(c, x);
      bool moved = false;
      for (double t = 1.0; t >= 1.0 / 128 && !moved; t /= 2) {
        const Eigen::VectorXd xt = x + t * (xn - x);
        if (energyOf(c, xt) < e0) {
          x = xt;
          moved = true;
        }
      }
      if (!moved) break;
    }
    out.energy += energyOf(c, x) / n;
    out.coefficients[c].assign(x.data(), x.data() + K);
  }

  out.shading = cv::Mat(photo.size(), CV_32FC3, cv::Scalar::all(std::numeric_limits<float>::quiet_NaN()));
  out.reflectance = cv::Mat(photo.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < photo.rows; ++y)
    for (int xx = 0; xx < photo.cols; ++xx) {
      if (!coverage.at<uchar>(y, xx)) continue;
      cv::Vec3f s(0, 0, 0);
      for (int k = 0; k < K; ++k) {
        const float b = basis[k].at<float>(y, xx);
        for (int c = 0; c < 3; ++c) s[c] += float(out.coefficients[c][k]) * b;
      }
      out.shading.at<cv::Vec3f>(y, xx) = s;
      const cv::Vec3f i = lin.at<cv::Vec3f>(y, xx);
      for (int c = 0; c < 3; ++c) out.reflectance.at<cv::Vec3f>(y, xx)[c] = i[c] / std::max(s[c], float(o.min_shading));
    }
  return out;
}

nlohmann::json lightsToJson(const IlluminationEstimate& e, const std::vector<cv::Vec3f>& directions,
                            double min_coefficient) {
  const size_t K = e.coefficients[0].size();
  RETEX_CHECK(directions.size() == K, "lightsToJson: {} directions for {} coefficients", directions.size(), K);
  std::vector<size_t> idx;
  for (size_t k = 0; k < K; ++k)
    if (std::max({e.coefficients[0][k], e.coefficients[1][k], e.coefficients[2][k]}) > min_coefficient)
      idx.push_back(k);
  auto total = [&](size_t k) { return e.coefficients[0][k] + e.coefficients[1][k] + e.coefficients[2][k]; };
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return total(a) > total(b); });
  nlohmann::json lights = nlohmann::json::array();
  for (size_t k : idx)
    lights.push_back({{"index", k},
                      {"direction", {directions[k][0], directions[k][1], directions[k][2]}},
                      {"rgb", {e.coefficients[0][k], e.coefficients[1][k], e.coefficients[2][k]}}});
  return {{"basis_size", K}, {"lights", lights}, {"pairs", e.pairs_used},
          {"energy", e.energy}, {"energy_uniform", e.energy_uniform}};
}

nlohmann::json basisSettingsJson(const BasisSettings& b) {
  const geom::ShadingOptions& o = b.shading;
  return {{"lights", o.lights},
          {"light_distance", o.light_distance},
          {"shadows", o.shadows},
          {"shadow_map_size", o.shadow_map_size},
          {"ambient_occlusion", o.ambient_occlusion},
          {"ao_directions", o.ao_directions},
          {"shadow_bias", o.shadow_bias},
          {"shadow_slope_bias", o.shadow_slope_bias},
          {"normals", b.normals},
          {"crease_angle_deg", b.crease_angle_deg},
          {"light_falloff", b.light_falloff},
          {"up", {b.up[0], b.up[1], b.up[2]}},
          {"light_rig", {{"center", {b.rig.center[0], b.rig.center[1], b.rig.center[2]}}, {"radius", b.rig.radius}}}};
}

BasisSettings basisSettingsFromJson(const nlohmann::json& ill, const std::string& subject) {
  RETEX_CHECK_INPUT(ill.is_object() && ill.contains("basis"), subject,
                    "illumination.json has no 'basis' record of the shading basis settings (written by a retex "
                    "transfer older than that record): run the transfer again");
  BasisSettings b;
  try {
    const nlohmann::json& j = ill.at("basis");
    geom::ShadingOptions& o = b.shading;
    o.lights = j.at("lights").get<int>();
    o.light_distance = j.at("light_distance").get<float>();
    o.shadows = j.at("shadows").get<bool>();
    o.shadow_map_size = j.at("shadow_map_size").get<int>();
    o.ambient_occlusion = j.at("ambient_occlusion").get<bool>();
    o.ao_directions = j.at("ao_directions").get<int>();
    o.shadow_bias = j.at("shadow_bias").get<float>();
    o.shadow_slope_bias = j.at("shadow_slope_bias").get<float>();
    b.normals = j.at("normals").get<std::string>();
    b.crease_angle_deg = j.at("crease_angle_deg").get<double>();
    b.light_falloff = j.value("light_falloff", false);
    const auto up = j.at("up").get<std::vector<double>>();
    const auto c = j.at("light_rig").at("center").get<std::vector<double>>();
    b.rig.radius = j.at("light_rig").at("radius").get<double>();
    RETEX_CHECK_INPUT(up.size() == 3 && c.size() == 3, subject, "illumination.json: basis 'up' and 'light_rig.center' must be 3 numbers");
    b.up = {up[0], up[1], up[2]};
    b.rig.center = {c[0], c[1], c[2]};
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(fmt::format("illumination.json: the 'basis' record is malformed: {}", e.what()), subject);
  }
  RETEX_CHECK_INPUT(b.normals == "flat" || b.normals == "crease" || b.normals == "vertex", subject,
                    "illumination.json: basis normals must be flat, crease or vertex, got '{}'", b.normals);
  RETEX_CHECK_INPUT(std::isfinite(cv::norm(b.up)) && cv::norm(b.up) > 1e-12, subject,
                    "illumination.json: basis 'up' must be finite and non-zero");
  b.up /= cv::norm(b.up);
  RETEX_CHECK_INPUT(std::isfinite(b.rig.radius) && b.rig.radius > 0 && std::isfinite(cv::norm(b.rig.center)), subject,
                    "illumination.json: basis light_rig needs a finite centre and a radius > 0");
  try {
    b.shading.check();
  } catch (const InvalidArgument& e) {
    throw InvalidInput(fmt::format("illumination.json: basis {}: {}", e.subject(), e.message()), subject);
  }
  return b;
}

std::vector<PixelPair> pairsFromRegistrations(const std::vector<Patch>& patches, const RegistrationGraph& graph,
                                              int stride) {
  RETEX_CHECK_ARG(stride >= 1, "stride", "stride must be >= 1, got {}", stride);
  std::vector<PixelPair> out;
  for (const Registration& r : graph.pairs) {
    if (!r.success) continue;
    RETEX_CHECK(r.a >= 0 && r.b >= 0 && r.a < int(patches.size()) && r.b < int(patches.size()),
                "registration refers to patch {} / {} of {}", r.a, r.b, patches.size());
    const Patch& pa = patches[r.a];
    const Patch& pb = patches[r.b];
    for (int y = 0; y < pb.mask.rows; y += stride)
      for (int x = 0; x < pb.mask.cols; x += stride) {
        if (!pb.mask.at<uchar>(y, x)) continue;
        const cv::Matx23d& T = r.transform;
        const int ax = int(std::lround(T(0, 0) * x + T(0, 1) * y + T(0, 2)));
        const int ay = int(std::lround(T(1, 0) * x + T(1, 1) * y + T(1, 2)));
        if (ax < 0 || ay < 0 || ax >= pa.mask.cols || ay >= pa.mask.rows || !pa.mask.at<uchar>(ay, ax)) continue;
        const cv::Vec2f sa = pa.source.at<cv::Vec2f>(ay, ax), sb = pb.source.at<cv::Vec2f>(y, x);
        out.push_back({cv::Point(int(std::lround(sa[0])), int(std::lround(sa[1]))),
                       cv::Point(int(std::lround(sb[0])), int(std::lround(sb[1])))});
      }
  }
  return out;
}

}  // namespace retex::transfer
