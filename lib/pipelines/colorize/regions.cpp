#include "pipelines/colorize/regions.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Sparse>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::colorize {

void RegionOptions::check() const {
  RETEX_CHECK_ARG(gamma > 0 && std::isfinite(gamma), "gamma", "gamma must be > 0, got {}", gamma);
  RETEX_CHECK_ARG(data_weight > 0 && std::isfinite(data_weight), "data_weight", "data_weight must be > 0, got {}", data_weight);
  RETEX_CHECK_ARG(edge_threshold > 0 && std::isfinite(edge_threshold), "edge_threshold", "edge_threshold must be > 0, got {}",
                  edge_threshold);
  RETEX_CHECK_ARG(regions >= 0 && regions <= 32, "regions", "regions must be in [0, 32], got {}", regions);
  RETEX_CHECK_ARG(max_regions >= 1 && max_regions <= 32, "max_regions", "max_regions must be in [1, 32], got {}", max_regions);
  RETEX_CHECK_ARG(split_fraction > 0 && split_fraction < 1, "split_fraction", "split_fraction must be in (0, 1), got {}",
                  split_fraction);
  RETEX_CHECK_ARG(min_region_fraction >= 0 && min_region_fraction <= 0.5, "min_region_fraction",
                  "min_region_fraction must be in [0, 0.5], got {}", min_region_fraction);
}

std::vector<double> kmeans1d(const std::vector<double>& values, int k, double* within_ss) {
  RETEX_CHECK(k >= 1, "kmeans1d: k must be >= 1");
  if (values.empty()) {
    if (within_ss) *within_ss = 0;
    return {};
  }
  const auto [mnp, mxp] = std::minmax_element(values.begin(), values.end());
  const double lo = *mnp, hi = *mxp;
  constexpr int B = 256;
  std::vector<double> cnt(B, 0), sum(B, 0), sq(B, 0);
  const double span = std::max(hi - lo, 1e-12);
  for (double v : values) {
    const int b = std::min(B - 1, int((v - lo) / span * B));
    cnt[size_t(b)] += 1, sum[size_t(b)] += v, sq[size_t(b)] += v * v;
  }
  std::vector<double> C(B + 1, 0), S(B + 1, 0), Q(B + 1, 0);
  for (int b = 0; b < B; ++b) C[size_t(b + 1)] = C[size_t(b)] + cnt[size_t(b)], S[size_t(b + 1)] = S[size_t(b)] + sum[size_t(b)],
                              Q[size_t(b + 1)] = Q[size_t(b)] + sq[size_t(b)];
  auto cost = [&](int a, int b) {  // bins [a, b)
    const double c = C[size_t(b)] - C[size_t(a)];
    if (c <= 0) return 0.0;
    const double s = S[size_t(b)] - S[size_t(a)];
    return std::max(0.0, Q[size_t(b)] - Q[size_t(a)] - s * s / c);
  };
  k = std::min(k, B);
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> dp(size_t(k + 1), std::vector<double>(B + 1, inf));
  std::vector<std::vector<int>> arg(size_t(k + 1), std::vector<int>(B + 1, 0));
  dp[0][0] = 0;
  for (int c = 1; c <= k; ++c)
    for (int b = 1; b <= B; ++b)
      for (int a = c - 1; a < b; ++a) {
        if (dp[size_t(c - 1)][size_t(a)] == inf) continue;
        const double v = dp[size_t(c - 1)][size_t(a)] + cost(a, b);
        if (v < dp[size_t(c)][size_t(b)]) dp[size_t(c)][size_t(b)] = v, arg[size_t(c)][size_t(b)] = a;
      }
  if (within_ss) *within_ss = dp[size_t(k)][B];
  std::vector<double> th;
  int b = B;
  for (int c = k; c > 1; --c) {
    b = arg[size_t(c)][size_t(b)];
    th.push_back(lo + span * b / B);
  }
  std::reverse(th.begin(), th.end());
  return th;
}

ImageRegions segmentRegions(const cv::Mat& flat, const cv::Mat& mask, const std::vector<Patch>& patches,
                            const std::vector<double>& values, const RegionOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(!flat.empty() && flat.type() == CV_32FC3, "image", "flattened image must be RGB float");
  RETEX_CHECK_INPUT(mask.type() == CV_8UC1 && mask.size() == flat.size(), "mask", "mask must be 8-bit of the image's size");
  RETEX_CHECK_INPUT(patches.size() == values.size(), "patches", "one value per patch needed");
  const int W = flat.cols, H = flat.rows;
  cv::Mat index(flat.size(), CV_32SC1, cv::Scalar(-1));
  int n = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      if (mask.at<uchar>(y, x)) index.at<int>(y, x) = n++;
  RETEX_CHECK_INPUT(n > 0, "mask", "mask is empty (no object)");
  cv::Mat lab, clamped;
  cv::min(cv::max(flat, 0.0), 1.0, clamped);
  cv::cvtColor(clamped, lab, cv::COLOR_RGB2Lab);
  std::vector<double> wdata(static_cast<size_t>(n), 0.0), g(static_cast<size_t>(n), 0.0);
  for (size_t p = 0; p < patches.size(); ++p) {
    const cv::Rect r = patches[p].rect & cv::Rect(0, 0, W, H);
    for (int y = r.y; y < r.br().y; ++y)
      for (int x = r.x; x < r.br().x; ++x) {
        const int i = index.at<int>(y, x);
        if (i >= 0) wdata[size_t(i)] = o.data_weight, g[size_t(i)] = values[p];
      }
  }
  double gmean = 0, wsum = 0;
  for (int i = 0; i < n; ++i) gmean += wdata[size_t(i)] * g[size_t(i)], wsum += wdata[size_t(i)];
  gmean = wsum > 0 ? gmean / wsum : 0.5;
  constexpr double ridge = 1e-6;
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::VectorXd rhs(n);
  for (int i = 0; i < n; ++i) {
    trip.emplace_back(i, i, wdata[size_t(i)] + ridge);
    rhs(i) = wdata[size_t(i)] * g[size_t(i)] + ridge * gmean;
  }
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int i = index.at<int>(y, x);
      if (i < 0) continue;
      for (int k = 0; k < 2; ++k) {
        const int xx = x + (k == 0), yy = y + (k == 1);
        if (xx >= W || yy >= H) continue;
        const int j = index.at<int>(yy, xx);
        if (j < 0) continue;
        if (cv::norm(lab.at<cv::Vec3f>(y, x) - lab.at<cv::Vec3f>(yy, xx)) > o.edge_threshold) continue;
        trip.emplace_back(i, i, o.gamma);
        trip.emplace_back(j, j, o.gamma);
        trip.emplace_back(i, j, -o.gamma);
        trip.emplace_back(j, i, -o.gamma);
      }
    }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  RETEX_CHECK(ldlt.info() == Eigen::Success, "region smoothing: factorization failed");
  const Eigen::VectorXd f = ldlt.solve(rhs);

  ImageRegions out;
  out.field = cv::Mat(flat.size(), CV_32FC1, cv::Scalar(0));
  std::vector<double> fv(static_cast<size_t>(n));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int i = index.at<int>(y, x);
      if (i >= 0) out.field.at<float>(y, x) = float(f(i)), fv[size_t(i)] = f(i);
    }
  // Region count.
  std::vector<double> th;
  if (o.regions > 0) {
    th = kmeans1d(fv, o.regions);
  } else {
    double m = 0;
    for (double v : fv) m += v;
    m /= n;
    double total = 0;
    for (double v : fv) total += (v - m) * (v - m);
    for (int k = 1; k <= o.max_regions; ++k) {
      double wss = 0;
      th = kmeans1d(fv, k, &wss);
      if (wss <= o.split_fraction * total) break;
    }
  }
  out.labels = cv::Mat(flat.size(), CV_32SC1, cv::Scalar(-1));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int i = index.at<int>(y, x);
      if (i < 0) continue;
      out.labels.at<int>(y, x) = int(std::upper_bound(th.begin(), th.end(), fv[size_t(i)]) - th.begin());
    }
  // Small connected components take the label their boundary touches most.
  const int min_px = int(std::ceil(o.min_region_fraction * n));
  for (int pass = 0; pass < 3 && min_px > 0; ++pass) {
    cv::Mat comp(flat.size(), CV_32SC1, cv::Scalar(-1));
    int nc = 0;
    bool changed = false;
    for (int y0 = 0; y0 < H; ++y0)
      for (int x0 = 0; x0 < W; ++x0) {
        const int l = out.labels.at<int>(y0, x0);
        if (l < 0 || comp.at<int>(y0, x0) >= 0) continue;
        std::vector<cv::Point> px{{x0, y0}}, stack{{x0, y0}};
        comp.at<int>(y0, x0) = nc;
        std::map<int, int> border;
        while (!stack.empty()) {
          const cv::Point p = stack.back();
          stack.pop_back();
          const cv::Point nb[4] = {{p.x + 1, p.y}, {p.x - 1, p.y}, {p.x, p.y + 1}, {p.x, p.y - 1}};
          for (const cv::Point& q : nb) {
            if (q.x < 0 || q.y < 0 || q.x >= W || q.y >= H) continue;
            const int lq = out.labels.at<int>(q);
            if (lq < 0) continue;
            if (lq != l) {
              ++border[lq];
              continue;
            }
            if (comp.at<int>(q) >= 0) continue;
            comp.at<int>(q) = nc;
            px.push_back(q);
            stack.push_back(q);
          }
        }
        ++nc;
        if (int(px.size()) < min_px && !border.empty()) {
          const int to = std::max_element(border.begin(), border.end(),
                                          [](const auto& a, const auto& b) { return a.second < b.second; })->first;
          for (const cv::Point& p : px) out.labels.at<int>(p) = to;
          changed = true;
        }
      }
    if (!changed) break;
  }
  // Compact the labels (0..count-1 in order of first appearance by value).
  std::map<int, int> remap;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int l = out.labels.at<int>(y, x);
      if (l >= 0) remap.emplace(l, 0);
    }
  int next = 0;
  for (auto& [from, to] : remap) to = next++;
  out.count = next;
  out.mean_rgb.assign(size_t(next), cv::Vec3f(0, 0, 0));
  out.area.assign(size_t(next), 0.0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      int& l = out.labels.at<int>(y, x);
      if (l < 0) continue;
      l = remap[l];
      out.mean_rgb[size_t(l)] += flat.at<cv::Vec3f>(y, x);
      out.area[size_t(l)] += 1;
    }
  for (int l = 0; l < next; ++l) {
    if (out.area[size_t(l)] > 0) out.mean_rgb[size_t(l)] /= float(out.area[size_t(l)]);
    out.area[size_t(l)] /= n;
  }
  return out;
}

cv::Mat labelImage(const cv::Mat& labels) {
  static const cv::Vec3f palette[12] = {{0.90f, 0.30f, 0.25f}, {0.25f, 0.60f, 0.90f}, {0.30f, 0.80f, 0.35f},
                                        {0.95f, 0.80f, 0.20f}, {0.65f, 0.35f, 0.85f}, {0.95f, 0.55f, 0.15f},
                                        {0.20f, 0.85f, 0.85f}, {0.85f, 0.40f, 0.65f}, {0.55f, 0.55f, 0.55f},
                                        {0.60f, 0.80f, 0.20f}, {0.35f, 0.35f, 0.75f}, {0.75f, 0.60f, 0.45f}};
  cv::Mat out(labels.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x) {
      const int l = labels.at<int>(y, x);
      if (l >= 0) out.at<cv::Vec3f>(y, x) = palette[l % 12] * (l >= 12 ? 0.6f : 1.0f);
    }
  return out;
}

}  // namespace retex::colorize
