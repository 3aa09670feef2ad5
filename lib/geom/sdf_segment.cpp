#include "geom/sdf_segment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include <opencv2/core.hpp>
#include <opencv2/imgproc/detail/gcgraph.hpp>  // cv::detail::GCGraph (header only)

#include "core/error.h"
#include "core/rng.h"

namespace retex::geom {

void SdfSegmentOptions::check() const {
  sdf.check();
  RETEX_CHECK_ARG(clusters >= 1 && clusters <= 32, "clusters", "clusters must be in [1, 32], got {}", clusters);
  RETEX_CHECK_ARG(std::isfinite(log_alpha) && log_alpha > 0, "log_alpha", "log_alpha must be > 0, got {}", log_alpha);
  RETEX_CHECK_ARG(em_iterations >= 1 && em_iterations <= 10000, "em_iterations", "em_iterations must be in [1, 10000], got {}",
                  em_iterations);
  RETEX_CHECK_ARG(std::isfinite(em_tolerance) && em_tolerance >= 0, "em_tolerance", "em_tolerance must be >= 0, got {}",
                  em_tolerance);
  RETEX_CHECK_ARG(kmeans_runs >= 1 && kmeans_runs <= 100, "kmeans_runs", "kmeans_runs must be in [1, 100], got {}", kmeans_runs);
  RETEX_CHECK_ARG(std::isfinite(lambda) && lambda >= 0, "lambda", "lambda must be >= 0, got {}", lambda);
  RETEX_CHECK_ARG(convex_factor > 0 && convex_factor <= 1, "convex_factor", "convex_factor must be in (0, 1], got {}",
                  convex_factor);
  RETEX_CHECK_ARG(max_sweeps >= 1 && max_sweeps <= 100, "max_sweeps", "max_sweeps must be in [1, 100], got {}", max_sweeps);
}

namespace {
constexpr double kSigmaFloor = 1e-4;
constexpr double kProbabilityFloor = 5e-6;  // CGAL's epsilon for probabilities and edge angles
double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}
double density(double x, double m, double s) { return std::exp(-0.5 * (x - m) * (x - m) / (s * s)) / (s * 2.5066282746310002); }
}  // namespace

std::vector<double> GaussianMixture1d::posteriors(double x) const {
  std::vector<double> p(mean.size());
  double s = 0;
  for (size_t c = 0; c < mean.size(); ++c) s += p[c] = weight[c] * density(x, mean[c], sigma[c]);
  if (!(s > 0)) {
    // Far from every component (underflow): the nearest in standard deviations takes it.
    size_t best = 0;
    for (size_t c = 1; c < mean.size(); ++c)
      if (std::abs(x - mean[c]) / sigma[c] < std::abs(x - mean[best]) / sigma[best]) best = c;
    std::fill(p.begin(), p.end(), 0.0);
    p[best] = 1;
    return p;
  }
  for (double& v : p) v /= s;
  return p;
}

GaussianMixture1d fitGaussianMixture1d(const std::vector<double>& x, int k_in, int iterations, double tolerance, int runs,
                                       std::uint64_t seed) {
  RETEX_CHECK_INPUT(!x.empty(), "values", "no values to cluster");
  const size_t n = x.size();
  std::vector<double> distinct = x;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  const int k = std::max(1, std::min<int>(k_in, int(distinct.size())));
  // k-means++ runs; the least squared error seeds EM.
  Rng rng(seed);
  std::vector<double> best_centers;
  double best_sse = std::numeric_limits<double>::infinity();
  std::vector<int> assign(n);
  std::vector<double> d2(n);
  for (int run = 0; run < runs; ++run) {
    std::vector<double> centers{x[size_t(rng.uniformInt(0, int(n) - 1))]};
    while (int(centers.size()) < k) {
      double total = 0;
      for (size_t i = 0; i < n; ++i) {
        double m = std::numeric_limits<double>::infinity();
        for (double c : centers) m = std::min(m, (x[i] - c) * (x[i] - c));
        d2[i] = m;
        total += m;
      }
      if (!(total > 0)) break;
      double r = rng.uniformDouble() * total;
      size_t pick = n - 1;
      for (size_t i = 0; i < n; ++i) {
        r -= d2[i];
        if (r < 0) {
          pick = i;
          break;
        }
      }
      centers.push_back(x[pick]);
    }
    std::sort(centers.begin(), centers.end());
    double sse = 0;
    for (int it = 0; it < 100; ++it) {
      bool changed = false;
      sse = 0;
      for (size_t i = 0; i < n; ++i) {
        int b = 0;
        for (int c = 1; c < int(centers.size()); ++c)
          if (std::abs(x[i] - centers[size_t(c)]) < std::abs(x[i] - centers[size_t(b)])) b = c;
        if (it == 0 || assign[i] != b) changed = true;
        assign[i] = b;
        sse += (x[i] - centers[size_t(b)]) * (x[i] - centers[size_t(b)]);
      }
      if (!changed) break;
      std::vector<double> s(centers.size(), 0);
      std::vector<size_t> cnt(centers.size(), 0);
      for (size_t i = 0; i < n; ++i) s[size_t(assign[i])] += x[i], ++cnt[size_t(assign[i])];
      for (size_t c = 0; c < centers.size(); ++c)
        if (cnt[c]) centers[c] = s[c] / double(cnt[c]);
    }
    if (sse < best_sse) best_sse = sse, best_centers = centers;
  }
  // Initial components from the k-means clusters (empty ones dropped).
  GaussianMixture1d g;
  {
    const std::vector<double>& c = best_centers;
    std::vector<double> s2(c.size(), 0);
    std::vector<size_t> cnt(c.size(), 0);
    for (size_t i = 0; i < n; ++i) {
      size_t b = 0;
      for (size_t j = 1; j < c.size(); ++j)
        if (std::abs(x[i] - c[j]) < std::abs(x[i] - c[b])) b = j;
      s2[b] += (x[i] - c[b]) * (x[i] - c[b]);
      ++cnt[b];
    }
    for (size_t j = 0; j < c.size(); ++j) {
      if (!cnt[j]) continue;
      g.mean.push_back(c[j]);
      g.sigma.push_back(std::max(kSigmaFloor, std::sqrt(s2[j] / double(cnt[j]))));
      g.weight.push_back(double(cnt[j]) / double(n));
    }
  }
  const size_t kc = g.mean.size();
  std::vector<double> resp(n * kc);
  auto estep = [&] {
    double ll = 0;
    for (size_t i = 0; i < n; ++i) {
      double s = 0;
      for (size_t c = 0; c < kc; ++c) s += resp[i * kc + c] = g.weight[c] * density(x[i], g.mean[c], g.sigma[c]);
      if (s > 0) {
        for (size_t c = 0; c < kc; ++c) resp[i * kc + c] /= s;
        ll += std::log(s);
      } else {
        const std::vector<double> p = g.posteriors(x[i]);
        std::copy(p.begin(), p.end(), resp.begin() + long(i * kc));
        ll += std::log(std::numeric_limits<double>::min());
      }
    }
    return ll;
  };
  double ll = estep();
  for (int it = 0; it < iterations; ++it) {
    for (size_t c = 0; c < kc; ++c) {
      double sr = 0, sx = 0;
      for (size_t i = 0; i < n; ++i) sr += resp[i * kc + c], sx += resp[i * kc + c] * x[i];
      if (!(sr > 1e-12)) continue;  // an empty component keeps its parameters
      const double m = sx / sr;
      double sv = 0;
      for (size_t i = 0; i < n; ++i) sv += resp[i * kc + c] * (x[i] - m) * (x[i] - m);
      g.mean[c] = m;
      g.sigma[c] = std::max(kSigmaFloor, std::sqrt(sv / sr));
      g.weight[c] = sr / double(n);
    }
    const double next = estep();
    g.iterations = it + 1;
    const double gain = next - ll;
    ll = next;
    if (gain < tolerance * std::abs(ll)) break;
  }
  g.log_likelihood = ll;
  // Sort by mean.
  std::vector<size_t> order(kc);
  std::iota(order.begin(), order.end(), size_t(0));
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return g.mean[a] < g.mean[b]; });
  GaussianMixture1d s = g;
  for (size_t c = 0; c < kc; ++c) s.mean[c] = g.mean[order[c]], s.sigma[c] = g.sigma[order[c]], s.weight[c] = g.weight[order[c]];
  return s;
}

FaceGraph sdfFaceGraph(const io::Mesh& mesh, double lambda, double convex_factor, bool weld) {
  const auto& tri = mesh.tri;
  FaceGraph g;
  auto P = [&](int v) {
    const auto& p = tri.point(io::TriMesh::VertexHandle(v));
    return cv::Vec3d(p[0], p[1], p[2]);
  };
  for (const detail::FaceEdge& e : detail::weldedFaceEdges(mesh, weld)) {
    // CGAL's approximate_dihedral_angle(a, b, c, d) of the edge as f1 runs it.
    const cv::Vec3d a = P(e.a), b = P(e.b), c = P(e.c), d = P(e.d);
    const cv::Vec3d ab = b - a, ac = c - a, ad = d - a;
    const cv::Vec3d abad = ab.cross(ad);
    const double x = ab.cross(ac).dot(abad), y = cv::norm(ab) * ac.dot(abad);
    const double theta = std::atan2(y, x) * 180.0 / 3.14159265358979323846;
    const double na = theta / 180.0;
    const bool concave = na > 0;
    double angle = 1 - std::abs(na);
    if (!concave) angle *= convex_factor;
    g.edges.emplace_back(e.f1, e.f2);
    g.weight.push_back(100.0 * lambda * -std::log(std::max(angle, kProbabilityFloor)));
    g.dihedral_deg.push_back(theta);
  }
  return g;
}

double pottsEnergy(const std::vector<double>& cost, int k, const std::vector<std::pair<int, int>>& edges,
                   const std::vector<double>& weight, const std::vector<int>& labels) {
  double e = 0;
  for (size_t f = 0; f < labels.size(); ++f) e += cost[f * size_t(k) + size_t(labels[f])];
  for (size_t i = 0; i < edges.size(); ++i)
    if (labels[size_t(edges[i].first)] != labels[size_t(edges[i].second)]) e += weight[i];
  return e;
}

double alphaExpansion(const std::vector<double>& cost, int k, const std::vector<std::pair<int, int>>& edges,
                      const std::vector<double>& weight, std::vector<int>& labels, int max_sweeps, int* sweeps) {
  const int n = int(labels.size());
  RETEX_CHECK_ARG(k >= 1 && cost.size() == size_t(n) * size_t(k), "cost", "cost has {} entries for {} nodes x {} labels",
                  cost.size(), n, k);
  RETEX_CHECK_ARG(weight.size() == edges.size(), "weight", "{} weights for {} edges", weight.size(), edges.size());
  if (sweeps) *sweeps = 0;
  if (n == 0) return 0;
  if (edges.empty()) {  // no pairs: each node its cheapest label (GCGraph needs edges)
    for (int f = 0; f < n; ++f)
      labels[size_t(f)] = int(std::min_element(cost.begin() + long(f) * k, cost.begin() + long(f + 1) * k) -
                              (cost.begin() + long(f) * k));
    return pottsEnergy(cost, k, edges, weight, labels);
  }
  double energy = pottsEnergy(cost, k, edges, weight, labels);
  constexpr double kHuge = 1e18;
  std::vector<int> aux(edges.size());
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    if (sweeps) *sweeps = sweep + 1;
    bool improved = false;
    for (int alpha = 0; alpha < k; ++alpha) {
      // Source side: keep the current label; sink side: take alpha.
      cv::detail::GCGraph<double> g(unsigned(n + int(edges.size())), unsigned(4 * edges.size()));
      for (int f = 0; f < n; ++f) {
        g.addVtx();
        const int l = labels[size_t(f)];
        g.addTermWeights(f, cost[size_t(f) * size_t(k) + size_t(alpha)], l == alpha ? kHuge : cost[size_t(f) * size_t(k) + size_t(l)]);
      }
      size_t added = 0;
      for (size_t i = 0; i < edges.size(); ++i) {
        const int a = edges[i].first, b = edges[i].second;
        const int la = labels[size_t(a)], lb = labels[size_t(b)];
        const double w = weight[i];
        if (la == lb) {
          if (la != alpha) g.addEdges(a, b, w, w), ++added;
        } else {
          ++added;
          const int m = g.addVtx();
          g.addEdges(m, a, la == alpha ? 0 : w, la == alpha ? 0 : w);
          g.addEdges(m, b, lb == alpha ? 0 : w, lb == alpha ? 0 : w);
          g.addTermWeights(m, 0, w);
        }
      }
      std::vector<int> next = labels;
      if (added == 0) {
        // Every pair already alpha-alpha: the move is independent per node (GCGraph needs edges).
        for (int f = 0; f < n; ++f)
          if (cost[size_t(f) * size_t(k) + size_t(alpha)] < cost[size_t(f) * size_t(k) + size_t(labels[size_t(f)])])
            next[size_t(f)] = alpha;
      } else {
        g.maxFlow();
        for (int f = 0; f < n; ++f)
          if (!g.inSourceSegment(f)) next[size_t(f)] = alpha;
      }
      const double e = pottsEnergy(cost, k, edges, weight, next);
      if (e < energy - 1e-10 * std::abs(energy)) {
        energy = e;
        labels.swap(next);
        improved = true;
      }
    }
    if (!improved) break;
  }
  return energy;
}

SdfSegmentation segmentFromSdf(const io::Mesh& mesh, ShapeDiameter sdf, const SdfSegmentOptions& o) {
  o.check();
  const size_t nf = mesh.faceCount();
  RETEX_CHECK_INPUT(nf > 0, "mesh", "mesh has no faces (nothing to segment)");
  RETEX_CHECK_ARG(sdf.values.size() == nf, "sdf", "{} SDF values for {} faces", sdf.values.size(), nf);
  SdfSegmentation s;
  const auto t0 = std::chrono::steady_clock::now();
  s.normalized.resize(nf);
  for (size_t f = 0; f < nf; ++f) s.normalized[f] = std::log(double(sdf.values[f]) * o.log_alpha + 1) / std::log(o.log_alpha + 1);
  s.mixture = fitGaussianMixture1d(s.normalized, o.clusters, o.em_iterations, o.em_tolerance, o.kmeans_runs, o.seed);
  const int k = int(s.mixture.mean.size());
  std::vector<double> cost(nf * size_t(k));
  s.cluster.resize(nf);
  for (size_t f = 0; f < nf; ++f) {
    const std::vector<double> p = s.mixture.posteriors(s.normalized[f]);
    s.cluster[f] = int(std::max_element(p.begin(), p.end()) - p.begin());
    for (int c = 0; c < k; ++c) cost[f * size_t(k) + size_t(c)] = -std::log(std::max(p[size_t(c)], kProbabilityFloor));
  }
  s.cluster_ms = msSince(t0);
  const auto t1 = std::chrono::steady_clock::now();
  const FaceGraph graph = sdfFaceGraph(mesh, o.lambda, o.convex_factor, o.sdf.weld_vertices);
  s.energy_initial = pottsEnergy(cost, k, graph.edges, graph.weight, s.cluster);
  s.energy_final = alphaExpansion(cost, k, graph.edges, graph.weight, s.cluster, o.max_sweeps, &s.sweeps);
  // Connected components of equal labels, numbered by ascending mean SDF value.
  std::vector<std::vector<int>> adj(nf);
  for (const auto& [a, b] : graph.edges)
    if (s.cluster[size_t(a)] == s.cluster[size_t(b)]) adj[size_t(a)].push_back(b), adj[size_t(b)].push_back(a);
  std::vector<int> comp(nf, -1);
  std::vector<double> mean_sdf;
  std::vector<int> queue;
  for (size_t f = 0; f < nf; ++f) {
    if (comp[f] >= 0) continue;
    const int id = int(mean_sdf.size());
    queue.assign(1, int(f));
    comp[f] = id;
    double sum = 0;
    for (size_t h = 0; h < queue.size(); ++h) {
      const int g = queue[h];
      sum += sdf.values[size_t(g)];
      for (int nb : adj[size_t(g)])
        if (comp[size_t(nb)] < 0) comp[size_t(nb)] = id, queue.push_back(nb);
    }
    mean_sdf.push_back(sum / double(queue.size()));
  }
  std::vector<int> order(mean_sdf.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return mean_sdf[size_t(a)] < mean_sdf[size_t(b)]; });
  std::vector<int> rank(order.size());
  for (size_t i = 0; i < order.size(); ++i) rank[size_t(order[i])] = int(i);
  s.segment.resize(nf);
  for (size_t f = 0; f < nf; ++f) s.segment[f] = rank[size_t(comp[f])];
  s.segments = int(order.size());
  s.cut_ms = msSince(t1);
  s.sdf = std::move(sdf);
  return s;
}

SdfSegmentation segmentBySdf(cl::Context& ctx, const io::Mesh& mesh, const SdfSegmentOptions& o) {
  o.check();
  const auto t0 = std::chrono::steady_clock::now();
  ShapeDiameter sdf = shapeDiameter(ctx, mesh, o.sdf);
  const double sdf_ms = msSince(t0);
  SdfSegmentation s = segmentFromSdf(mesh, std::move(sdf), o);
  s.sdf_ms = sdf_ms;
  return s;
}

io::Mesh meshWithSegments(const io::Mesh& mesh, const std::vector<int>& segment, int segments, const std::string& prefix) {
  RETEX_CHECK_ARG(segment.size() == mesh.faceCount(), "segment", "{} segment ids for {} faces", segment.size(),
                  mesh.faceCount());
  RETEX_CHECK_ARG(segments >= 1, "segments", "at least one segment, got {}", segments);
  io::Mesh out = mesh;
  out.part_names.clear();
  out.part_materials.clear();
  for (int i = 0; i < segments; ++i) out.part_names.push_back(prefix + std::to_string(i)), out.part_materials.emplace_back();
  for (auto f : out.tri.faces()) {
    const int s = segment[size_t(f.idx())];
    RETEX_CHECK_ARG(s >= 0 && s < segments, "segment", "segment id {} outside 0..{}", s, segments - 1);
    out.setPart(f, s);
  }
  return out;
}

double randIndex(const std::vector<int>& a, const std::vector<int>& b) {
  RETEX_CHECK_ARG(a.size() == b.size(), "labels", "labellings of {} and {} items", a.size(), b.size());
  const double n = double(a.size());
  if (a.size() < 2) return 1;
  std::map<std::pair<int, int>, double> nij;
  std::map<int, double> na, nb;
  for (size_t i = 0; i < a.size(); ++i) nij[{a[i], b[i]}] += 1, na[a[i]] += 1, nb[b[i]] += 1;
  auto c2 = [](double x) { return x * (x - 1) / 2; };
  double sij = 0, sa = 0, sb = 0;
  for (const auto& [key, v] : nij) sij += c2(v);
  for (const auto& [key, v] : na) sa += c2(v);
  for (const auto& [key, v] : nb) sb += c2(v);
  const double pairs = c2(n);
  return (pairs + 2 * sij - sa - sb) / pairs;
}

}  // namespace retex::geom
