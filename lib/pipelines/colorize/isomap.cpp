#include "pipelines/colorize/isomap.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/rng.h"

namespace retex::colorize {

void IsomapOptions::check() const {
  RETEX_CHECK_ARG(neighbors >= 1 && neighbors <= 256, "neighbors", "neighbors must be in [1, 256], got {}", neighbors);
  RETEX_CHECK_ARG(landmarks >= 2 && landmarks <= 10000, "landmarks", "landmarks must be in [2, 10000], got {}", landmarks);
}

std::vector<double> isomap1d(const std::vector<std::vector<float>>& points, const IsomapOptions& o) {
  o.check();
  const int n = int(points.size());
  std::vector<double> out(static_cast<size_t>(n), 0.0);
  if (n < 2) return out;
  const size_t dim = points[0].size();
  for (const auto& p : points) RETEX_CHECK_INPUT(p.size() == dim, "descriptors", "descriptors of unequal length");
  auto dist = [&](int a, int b) {
    double s = 0;
    for (size_t k = 0; k < dim; ++k) {
      const double d = double(points[size_t(a)][k]) - points[size_t(b)][k];
      s += d * d;
    }
    return std::sqrt(s);
  };
  // Symmetric kNN graph.
  const int k = std::min(o.neighbors, n - 1);
  std::vector<std::vector<std::pair<int, double>>> adj(static_cast<size_t>(n));
  {
    std::vector<std::pair<double, int>> cand(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) cand[size_t(j)] = {j == i ? std::numeric_limits<double>::infinity() : dist(i, j), j};
      std::partial_sort(cand.begin(), cand.begin() + k, cand.end());
      for (int t = 0; t < k; ++t) {
        adj[size_t(i)].push_back({cand[size_t(t)].second, cand[size_t(t)].first});
        adj[size_t(cand[size_t(t)].second)].push_back({i, cand[size_t(t)].first});
      }
    }
  }
  // Join components by their closest pair until connected.
  for (;;) {
    std::vector<int> comp(static_cast<size_t>(n), -1);
    int nc = 0;
    for (int s = 0; s < n; ++s) {
      if (comp[size_t(s)] >= 0) continue;
      std::vector<int> stack{s};
      comp[size_t(s)] = nc;
      while (!stack.empty()) {
        const int v = stack.back();
        stack.pop_back();
        for (auto [w, d] : adj[size_t(v)])
          if (comp[size_t(w)] < 0) comp[size_t(w)] = nc, stack.push_back(w);
      }
      ++nc;
    }
    if (nc == 1) break;
    double best = std::numeric_limits<double>::infinity();
    int ba = -1, bb = -1;
    for (int a = 0; a < n; ++a)
      if (comp[size_t(a)] == 0)
        for (int b = 0; b < n; ++b)
          if (comp[size_t(b)] != 0) {
            const double d = dist(a, b);
            if (d < best) best = d, ba = a, bb = b;
          }
    adj[size_t(ba)].push_back({bb, best});
    adj[size_t(bb)].push_back({ba, best});
  }
  auto dijkstra = [&](int src) {
    std::vector<double> d(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
    d[size_t(src)] = 0;
    q.push({0, src});
    while (!q.empty()) {
      auto [dv, v] = q.top();
      q.pop();
      if (dv > d[size_t(v)]) continue;
      for (auto [w, e] : adj[size_t(v)])
        if (dv + e < d[size_t(w)]) d[size_t(w)] = dv + e, q.push({dv + e, w});
    }
    return d;
  };
  // Landmarks: farthest points by geodesic distance.
  const int L = std::min(n, o.landmarks);
  std::vector<int> lm;
  std::vector<std::vector<double>> geo;
  if (L == n) {
    lm.resize(size_t(n));
    std::iota(lm.begin(), lm.end(), 0);
    for (int i = 0; i < n; ++i) geo.push_back(dijkstra(i));
  } else {
    Rng rng(o.seed);
    lm.push_back(int(rng.next() % std::uint64_t(n)));
    std::vector<double> mind(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
    while (int(lm.size()) < L) {
      geo.push_back(dijkstra(lm.back()));
      for (int i = 0; i < n; ++i) mind[size_t(i)] = std::min(mind[size_t(i)], geo.back()[size_t(i)]);
      lm.push_back(int(std::max_element(mind.begin(), mind.end()) - mind.begin()));
    }
    geo.push_back(dijkstra(lm.back()));
  }
  // Classical MDS of the landmarks.
  Eigen::MatrixXd D2(L, L);
  for (int a = 0; a < L; ++a)
    for (int b = 0; b < L; ++b) D2(a, b) = geo[size_t(a)][size_t(lm[size_t(b)])] * geo[size_t(a)][size_t(lm[size_t(b)])];
  D2 = 0.5 * (D2 + D2.transpose()).eval();
  const Eigen::VectorXd mean_col = D2.colwise().mean().transpose();
  const double mean_all = mean_col.mean();
  Eigen::MatrixXd B(L, L);
  for (int a = 0; a < L; ++a)
    for (int b = 0; b < L; ++b) B(a, b) = -0.5 * (D2(a, b) - mean_col(a) - mean_col(b) + mean_all);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(B);
  const double lambda1 = es.eigenvalues()(L - 1);
  if (!(lambda1 > 1e-12)) return out;
  const Eigen::VectorXd e1 = es.eigenvectors().col(L - 1);
  // Triangulation: y_x = -1/2 e1^T (delta_x - mean_col) / sqrt(lambda1) (landmarks included).
  for (int i = 0; i < n; ++i) {
    double v = 0;
    for (int a = 0; a < L; ++a) {
      const double g = geo[size_t(a)][size_t(i)];
      v += e1(a) * (g * g - mean_col(a));
    }
    out[size_t(i)] = -0.5 * v / std::sqrt(lambda1);
  }
  // Sign fixed so the result is deterministic: the first point maps to the lower half.
  const auto [mn, mx] = std::minmax_element(out.begin(), out.end());
  const double lo = *mn, hi = *mx;
  if (hi - lo < 1e-12) return std::vector<double>(size_t(n), 0.0);
  for (double& v : out) v = (v - lo) / (hi - lo);
  if (out[0] > 0.5)
    for (double& v : out) v = 1.0 - v;
  return out;
}

}  // namespace retex::colorize
