#include "pipelines/transfer/register.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include <opencv2/flann.hpp>
#include <opencv2/imgproc.hpp>

#include "core/angles.h"
#include "core/error.h"

namespace retex::transfer {

void RegistrationOptions::check() const {
  RETEX_CHECK_ARG(sift_features >= 1, "sift_features", "sift_features must be >= 1, got {}", sift_features);
  RETEX_CHECK_ARG(matches_per_feature >= 1, "matches_per_feature", "matches_per_feature must be >= 1, got {}",
                  matches_per_feature);
  RETEX_CHECK_ARG(std::isfinite(lambda), "lambda", "lambda must be finite");
  RETEX_CHECK_ARG(edge_blur >= 1 && edge_blur % 2 == 1, "edge_blur", "edge_blur must be odd and >= 1, got {}",
                  edge_blur);
  RETEX_CHECK_ARG(canny_low >= 0 && canny_high >= canny_low, "canny_low",
                  "Canny thresholds must satisfy 0 <= low <= high, got {} and {}", canny_low, canny_high);
  RETEX_CHECK_ARG(contrast_std > 0 && contrast_std <= 0.5, "contrast_std", "contrast_std must be in (0, 0.5], got {}",
                  contrast_std);
  RETEX_CHECK_ARG(min_std > 0, "min_std", "min_std must be > 0, got {}", min_std);
  RETEX_CHECK_ARG(window >= 2, "window", "window must be >= 2, got {}", window);
  RETEX_CHECK_ARG(window_tolerance > 0, "window_tolerance", "window_tolerance must be > 0, got {}", window_tolerance);
  RETEX_CHECK_ARG(min_success_fraction > 0 && min_success_fraction <= 1, "min_success_fraction",
                  "min_success_fraction must be in (0, 1], got {}", min_success_fraction);
  RETEX_CHECK_ARG(min_overlap > 0 && min_overlap <= 1, "min_overlap", "min_overlap must be in (0, 1], got {}",
                  min_overlap);
  RETEX_CHECK_ARG(max_trials >= 1, "max_trials", "max_trials must be >= 1, got {}", max_trials);
  RETEX_CHECK_ARG(bin_degrees > 0, "bin_degrees", "bin_degrees must be > 0, got {}", bin_degrees);
  RETEX_CHECK_ARG(bin_px > 0, "bin_px", "bin_px must be > 0, got {}", bin_px);
  RETEX_CHECK_ARG(inlier_px > 0, "inlier_px", "inlier_px must be > 0, got {}", inlier_px);
  RETEX_CHECK_ARG(max_partners >= 1, "max_partners", "max_partners must be >= 1, got {}", max_partners);
  RETEX_CHECK_ARG(votes_per_feature >= 1, "votes_per_feature", "votes_per_feature must be >= 1, got {}",
                  votes_per_feature);
}

namespace {

cv::Matx23d rigid(double degrees, double tx, double ty) {
  const double r = degrees * CV_PI / 180, c = std::cos(r), s = std::sin(r);
  return cv::Matx23d(c, -s, tx, s, c, ty);
}

cv::Point2d apply(const cv::Matx23d& T, const cv::Point2f& p) {
  return {T(0, 0) * p.x + T(0, 1) * p.y + T(0, 2), T(1, 0) * p.x + T(1, 1) * p.y + T(1, 2)};
}

struct Energy {
  double energy = std::numeric_limits<double>::infinity();
  double overlap = 0;
};

Energy energyOf(const PreparedPatch& a, const PreparedPatch& b, const cv::Matx23d& T, const RegistrationOptions& o) {
  cv::Mat g, m;
  cv::warpAffine(b.edges, g, T, a.edges.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::warpAffine(b.mask, m, T, a.mask.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  const cv::Mat both = (m != 0) & (a.mask != 0);
  const int n = cv::countNonZero(both);
  Energy e;
  e.overlap = double(n) / std::max(1, std::min(a.area, b.area));
  if (e.overlap < 0.5 * o.min_overlap || n == 0) return e;
  cv::Mat d = a.edges - g;
  d = d.mul(d);
  d.setTo(0, both == 0);
  const double rms = std::sqrt(cv::sum(d)[0] / n);
  e.energy = rms + o.lambda * e.overlap;
  return e;
}

// Least-squares rigid transform mapping src onto dst (2D Kabsch).
cv::Matx23d fitRigid(const std::vector<cv::Point2d>& src, const std::vector<cv::Point2d>& dst) {
  cv::Point2d cs(0, 0), cd(0, 0);
  for (size_t i = 0; i < src.size(); ++i) {
    cs += src[i];
    cd += dst[i];
  }
  cs *= 1.0 / src.size();
  cd *= 1.0 / src.size();
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    const cv::Point2d p = src[i] - cs, q = dst[i] - cd;
    sxx += p.x * q.x + p.y * q.y;
    sxy += p.x * q.y - p.y * q.x;
  }
  const double th = std::atan2(sxy, sxx), c = std::cos(th), s = std::sin(th);
  return cv::Matx23d(c, -s, cd.x - (c * cs.x - s * cs.y), s, c, cd.y - (s * cs.x + c * cs.y));
}

}  // namespace

PreparedPatch preparePatch(const cv::Mat& image, const cv::Mat& mask, const RegistrationOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(!image.empty() && image.type() == CV_32FC3, "patch", "patch must be an RGB float image");
  RETEX_CHECK_INPUT(mask.size() == image.size() && mask.type() == CV_8UC1, "patch",
                    "patch mask must be 8-bit single-channel of the patch's size");
  PreparedPatch p;
  p.image = image;
  p.mask = mask != 0;
  p.area = cv::countNonZero(p.mask);
  cv::Mat gray, gray8, inner, canny;
  cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
  // Contrast normalization inside the mask (mean 0.5, std contrast_std, gain capped), so
  // low-contrast materials (wood grain: std 6/255) still give SIFT features and Canny
  // edges, and a shading ratio between two patches does not change either.
  cv::Scalar mean, sd;
  cv::meanStdDev(gray, mean, sd, p.mask);
  const double gain = o.contrast_std / std::max(sd[0], o.min_std);
  gray.convertTo(gray8, CV_8U, 255.0 * gain, 255.0 * (0.5 - gain * mean[0]));
  cv::erode(p.mask, inner, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
  if (cv::countNonZero(inner) > 0) {
    auto sift = cv::SIFT::create(o.sift_features);
    sift->detectAndCompute(gray8, inner, p.keypoints, p.descriptors);
  }
  cv::Canny(gray8, canny, o.canny_low, o.canny_high);
  canny.setTo(0, inner == 0);
  canny.convertTo(p.edges, CV_32F, 1.0 / 255);
  const double peak = cv::getGaussianKernel(o.edge_blur, 0, CV_64F).at<double>(o.edge_blur / 2);
  cv::GaussianBlur(p.edges, p.edges, cv::Size(o.edge_blur, o.edge_blur), 0);
  p.edges *= 1.0 / peak;
  p.edges.setTo(0, p.mask == 0);
  return p;
}

void warpInto(const PreparedPatch& a, const PreparedPatch& b, const cv::Matx23d& T, cv::Mat& image, cv::Mat& mask) {
  cv::warpAffine(b.image, image, T, a.image.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  cv::warpAffine(b.mask, mask, T, a.mask.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
}

Registration registerPair(const PreparedPatch& a, const PreparedPatch& b, const RegistrationOptions& o) {
  o.check();
  Registration r;
  r.energy = std::numeric_limits<double>::infinity();
  if (a.keypoints.empty() || b.keypoints.empty()) return r;
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(b.descriptors, a.descriptors, knn, std::min(o.matches_per_feature, int(a.keypoints.size())));
  struct Candidate {
    double angle, tx, ty;
    cv::Point2f pb, pa;
  };
  std::vector<Candidate> cands;
  for (const auto& list : knn)
    for (const cv::DMatch& m : list) {
      const cv::KeyPoint& kb = b.keypoints[m.queryIdx];
      const cv::KeyPoint& ka = a.keypoints[m.trainIdx];
      if (ka.size > 2.0f * kb.size || kb.size > 2.0f * ka.size) continue;  // one texel scale: sizes must agree
      const double ang = wrapDegrees(double(ka.angle) - double(kb.angle));
      const cv::Matx23d R = rigid(ang, 0, 0);
      const cv::Point2d rb = apply(R, kb.pt);
      cands.push_back({ang, ka.pt.x - rb.x, ka.pt.y - rb.y, kb.pt, ka.pt});
    }
  if (cands.empty()) return r;
  // Vote bins, most votes first.
  std::map<std::tuple<long, long, long>, std::vector<int>> bins;
  for (int i = 0; i < int(cands.size()); ++i) {
    const long ka = std::lround(cands[i].angle / o.bin_degrees) % std::lround(360.0 / o.bin_degrees);
    bins[{ka, std::lround(cands[i].tx / o.bin_px), std::lround(cands[i].ty / o.bin_px)}].push_back(i);
  }
  std::vector<const std::vector<int>*> order;
  for (const auto& [k, v] : bins) order.push_back(&v);
  std::stable_sort(order.begin(), order.end(), [](auto* x, auto* y) { return x->size() > y->size(); });
  if (int(order.size()) > o.max_trials) order.resize(o.max_trials);

  cv::Matx23d best_T;
  Energy best;
  for (const std::vector<int>* bin : order) {
    // Mean transform of the bin (angles relative to the first member, so no wrap issue).
    const double a0 = cands[(*bin)[0]].angle;
    double da = 0, tx = 0, ty = 0;
    for (int i : *bin) {
      da += wrapDegrees(cands[i].angle - a0);
      tx += cands[i].tx;
      ty += cands[i].ty;
    }
    const double n = double(bin->size());
    const cv::Matx23d T = rigid(a0 + da / n, tx / n, ty / n);
    const Energy e = energyOf(a, b, T, o);
    ++r.trials;
    if (e.energy < best.energy) {
      best = e;
      best_T = T;
    }
  }
  if (!std::isfinite(best.energy)) return r;
  // Least-squares refinement on the matches the best transform agrees with.
  for (int it = 0; it < 2; ++it) {
    std::vector<cv::Point2d> src, dst;
    for (const Candidate& c : cands) {
      const cv::Point2d q = apply(best_T, c.pb);
      if (std::hypot(q.x - c.pa.x, q.y - c.pa.y) < o.inlier_px) {
        src.push_back(c.pb);
        dst.push_back(c.pa);
      }
    }
    if (src.size() < 3) break;
    const cv::Matx23d T = fitRigid(src, dst);
    const Energy e = energyOf(a, b, T, o);
    ++r.trials;
    if (!(e.energy <= best.energy)) break;
    best = e;
    best_T = T;
  }
  r.transform = best_T;
  r.angle_degrees = std::atan2(best_T(1, 0), best_T(0, 0)) * 180 / CV_PI;
  r.energy = best.energy;
  r.overlap = best.overlap;

  // Success test on window x window cells with the best shading ratio per cell.
  cv::Mat wb, wm;
  warpInto(a, b, best_T, wb, wm);
  const cv::Mat both = (wm != 0) & (a.mask != 0);
  double sab = 0, sbb = 0;
  int cells = 0, agree = 0;
  for (int y = 0; y + o.window <= a.image.rows; y += o.window)
    for (int x = 0; x + o.window <= a.image.cols; x += o.window) {
      const cv::Rect cell(x, y, o.window, o.window);
      if (cv::countNonZero(both(cell)) != cell.area()) continue;
      double ab = 0, bb = 0, aa = 0;
      for (int yy = y; yy < y + o.window; ++yy)
        for (int xx = x; xx < x + o.window; ++xx) {
          const cv::Vec3f p = a.image.at<cv::Vec3f>(yy, xx), q = wb.at<cv::Vec3f>(yy, xx);
          ab += p.dot(q);
          bb += q.dot(q);
          aa += p.dot(p);
        }
      sab += ab;
      sbb += bb;
      ++cells;
      if (aa <= 0) continue;
      const double k = bb > 0 ? ab / bb : 0.0;
      const double res2 = std::max(0.0, aa - 2 * k * ab + k * k * bb);
      if (std::sqrt(res2 / aa) < o.window_tolerance) ++agree;
    }
  r.shading_ratio = sbb > 0 ? sab / sbb : 0.0;
  r.agreeing = cells > 0 ? double(agree) / cells : 0.0;
  r.success = r.overlap >= o.min_overlap && cells > 0 && r.agreeing >= o.min_success_fraction;
  return r;
}

RegistrationGraph registerPatches(const std::vector<PreparedPatch>& patches, const RegistrationOptions& o) {
  o.check();
  const int n = int(patches.size());
  RegistrationGraph g;
  g.candidate_pairs = n * (n - 1) / 2;
  std::vector<std::pair<int, int>> todo;
  if (n <= o.max_partners + 1) {
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) todo.push_back({i, j});
  } else {
    // Descriptor votes through one k-d tree over every patch's descriptors.
    std::vector<int> owner;
    cv::Mat all;
    for (int i = 0; i < n; ++i)
      if (!patches[i].descriptors.empty()) {
        all.push_back(patches[i].descriptors);
        owner.insert(owner.end(), patches[i].descriptors.rows, i);
      }
    std::vector<std::vector<int>> votes(n, std::vector<int>(n, 0));
    if (!all.empty()) {
      const int k = std::min(int(owner.size()), 4 * o.votes_per_feature + 1);
      cv::flann::Index index(all, cv::flann::KDTreeIndexParams(4));
      cv::Mat idx, dist;
      index.knnSearch(all, idx, dist, k, cv::flann::SearchParams(32));
      for (int q = 0; q < idx.rows; ++q) {
        int cast = 0;
        for (int c = 0; c < k && cast < o.votes_per_feature; ++c) {
          const int t = idx.at<int>(q, c);
          if (t < 0 || t >= int(owner.size()) || owner[t] == owner[q]) continue;
          ++votes[owner[q]][owner[t]];
          ++cast;
        }
      }
    }
    std::vector<std::vector<char>> partner(n, std::vector<char>(n, 0));
    for (int i = 0; i < n; ++i) {
      std::vector<int> js;
      for (int j = 0; j < n; ++j)
        if (j != i && votes[i][j] + votes[j][i] > 0) js.push_back(j);
      std::stable_sort(js.begin(), js.end(), [&](int x, int y) {
        return votes[i][x] + votes[x][i] > votes[i][y] + votes[y][i];
      });
      if (int(js.size()) > o.max_partners) js.resize(o.max_partners);
      for (int j : js) partner[i][j] = 1;
    }
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j)
        if (partner[i][j] && partner[j][i]) todo.push_back({i, j});
  }
  g.tried_pairs = int(todo.size());
  g.pairs.resize(todo.size());
  cv::parallel_for_(cv::Range(0, int(todo.size())), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t) {
      Registration r = registerPair(patches[todo[t].first], patches[todo[t].second], o);
      r.a = todo[t].first;
      r.b = todo[t].second;
      g.pairs[t] = r;
    }
  });
  for (const Registration& r : g.pairs) g.successes += r.success;
  return g;
}

}  // namespace retex::transfer
