#include "pipelines/transfer/grouping.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::transfer {

void GroupingOptions::check() const {
  RETEX_CHECK_ARG(min_successes >= 1, "min_successes", "min_successes must be >= 1, got {}", min_successes);
  RETEX_CHECK_ARG(thin_radius > 0 && std::isfinite(thin_radius), "thin_radius", "thin_radius must be > 0, got {}",
                  thin_radius);
  RETEX_CHECK_ARG(join_min_color_overlap >= 0 && join_min_color_overlap <= 1, "join_min_color_overlap",
                  "join_min_color_overlap must be in [0, 1], got {}", join_min_color_overlap);
  symmetry.check();
  adjacency.check();
}

namespace {

// Histogram intersection (0..1) of the CIELab colours of the pixels of `a` and of `b`:
// 8 bins of L over [0, 100], 12 of a and of b over [-48, 48] (clamped), each histogram
// normalized to sum 1.
double labHistogramIntersection(const cv::Mat& lab, const cv::Mat& a, const cv::Mat& b) {
  auto hist = [&](const cv::Mat& m) {
    std::vector<double> h(8 * 12 * 12, 0.0);
    double n = 0;
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x) {
        if (!m.at<uchar>(y, x)) continue;
        const cv::Vec3f c = lab.at<cv::Vec3f>(y, x);
        const int l = std::clamp(int(c[0] / 12.5f), 0, 7);
        const int ca = std::clamp(int(std::floor((c[1] + 48.f) / 8.f)), 0, 11);
        const int cb = std::clamp(int(std::floor((c[2] + 48.f) / 8.f)), 0, 11);
        h[size_t((l * 12 + ca) * 12 + cb)] += 1;
        n += 1;
      }
    if (n > 0)
      for (double& v : h) v /= n;
    return h;
  };
  const std::vector<double> ha = hist(a), hb = hist(b);
  double s = 0;
  for (size_t i = 0; i < ha.size(); ++i) s += std::min(ha[i], hb[i]);
  return s;
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(size_t(n)) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) { return parent[size_t(x)] == x ? x : parent[size_t(x)] = find(parent[size_t(x)]); }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[size_t(std::max(a, b))] = std::min(a, b);
  }
};

}  // namespace

Grouping groupMaterials(const io::Mesh& mesh, const std::vector<Patch>& patches, const RegistrationGraph& graph,
                        const cv::Mat& photo, const cv::Mat& mask, const cv::Mat& part_map,
                        const GroupingOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(!photo.empty() && photo.type() == CV_32FC3, "photo", "photo must be an RGB float image");
  RETEX_CHECK_INPUT(mask.size() == photo.size() && mask.type() == CV_8UC1, "mask",
                    "mask must be CV_8UC1 of the photo's size");
  RETEX_CHECK_INPUT(part_map.size() == photo.size() && part_map.type() == CV_32SC1, "part map",
                    "part map must be CV_32SC1 of the photo's size");
  const int n = mesh.partCount();
  for (const Patch& p : patches) RETEX_CHECK_INPUT(p.part >= 0 && p.part < n, "patches", "patch on unknown part {}", p.part);

  Grouping g;
  g.reason.assign(size_t(n), "");
  UnionFind uf(n);
  std::vector<char> patched(static_cast<size_t>(n), 0);
  for (const Patch& p : patches) patched[size_t(p.part)] = 1;
  for (int p = 0; p < n; ++p)
    if (patched[size_t(p)]) g.reason[size_t(p)] = "patched";
  if (o.use_symmetry) {
    const geom::SymmetryGroups sym = geom::symmetricPartGroups(mesh, o.symmetry);
    for (const auto& group : sym.groups)
      for (int p : group) {
        uf.unite(group[0], p);
        if (g.reason[size_t(p)].empty()) g.reason[size_t(p)] = "mirror";
      }
  }
  std::map<std::pair<int, int>, int> successes;
  for (const Registration& r : graph.pairs) {
    if (!r.success) continue;
    RETEX_CHECK(r.a >= 0 && r.b >= 0 && r.a < int(patches.size()) && r.b < int(patches.size()),
                "registration refers to patch {} / {} of {}", r.a, r.b, patches.size());
    const int pa = patches[r.a].part, pb = patches[r.b].part;
    if (pa != pb) ++successes[{std::min(pa, pb), std::max(pa, pb)}];
  }
  for (const auto& [pp, count] : successes)
    if (count >= o.min_successes) uf.unite(pp.first, pp.second);

  // Per root: the largest patch (by square area).
  std::vector<int> largest(static_cast<size_t>(n), -1);
  for (int i = 0; i < int(patches.size()); ++i) {
    const int r = uf.find(patches[i].part);
    if (largest[size_t(r)] < 0 || patches[i].square.area() > patches[largest[size_t(r)]].square.area())
      largest[size_t(r)] = i;
  }
  std::vector<int> patched_roots;
  for (int p = 0; p < n; ++p)
    if (uf.find(p) == p && largest[size_t(p)] >= 0) patched_roots.push_back(p);

  // Patchless sets: visible pixels, thinness, where they go.
  std::vector<std::vector<int>> members(static_cast<size_t>(n));
  for (int p = 0; p < n; ++p) members[size_t(uf.find(p))].push_back(p);
  const std::vector<std::vector<int>> adjacent = geom::partAdjacency(mesh, o.adjacency);
  std::vector<int> final_root(static_cast<size_t>(n));
  for (int p = 0; p < n; ++p) final_root[size_t(p)] = uf.find(p);
  std::map<int, cv::Vec3f> plain_color;  // by root
  const cv::Mat obj = mask != 0;
  cv::Mat lab;
  cv::cvtColor(cv::min(cv::max(photo, 0.0), 1.0), lab, cv::COLOR_RGB2Lab);
  for (int root = 0; root < n; ++root) {
    if (uf.find(root) != root || largest[size_t(root)] >= 0) continue;
    cv::Mat vis = cv::Mat::zeros(photo.size(), CV_8UC1);
    for (int p : members[size_t(root)]) vis |= (part_map == p);
    vis &= obj;
    const int visible = cv::countNonZero(vis);
    bool thin = false;
    if (visible > 0) {
      cv::Mat padded, dist;
      cv::copyMakeBorder(vis, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
      cv::distanceTransform(padded, dist, cv::DIST_L2, 3);
      double mx = 0;
      cv::minMaxLoc(dist, nullptr, &mx);
      thin = mx < o.thin_radius;
    }
    auto meanColor = [&](const cv::Mat& m) {
      cv::Mat inner;
      cv::erode(m, inner, cv::Mat());
      const cv::Scalar c = cv::mean(photo, cv::countNonZero(inner) > 0 ? inner : m);
      return cv::Vec3f(float(c[0]), float(c[1]), float(c[2]));
    };
    if (patched_roots.empty()) {
      plain_color[root] = meanColor(visible > 0 ? vis : obj);
      for (int p : members[size_t(root)]) g.reason[size_t(p)] = "plain";
      continue;
    }
    if (visible > 0 && thin) {
      plain_color[root] = meanColor(vis);
      for (int p : members[size_t(root)]) g.reason[size_t(p)] = "thin";
      continue;
    }
    // Join: the touching patched set with the largest patch, else the largest overall.
    int target = -1;
    for (int p : members[size_t(root)])
      for (int q : adjacent[size_t(p)]) {
        const int r = uf.find(q);
        if (largest[size_t(r)] < 0) continue;
        if (target < 0 || patches[largest[size_t(r)]].square.area() > patches[largest[size_t(target)]].square.area())
          target = r;
      }
    const char* why = visible == 0 ? "invisible" : "adjacent";
    if (target < 0) {
      for (int r : patched_roots)
        if (target < 0 || patches[largest[size_t(r)]].square.area() > patches[largest[size_t(target)]].square.area())
          target = r;
      if (visible > 0) why = "largest";
    }
    if (visible > 0 && o.join_min_color_overlap > 0) {
      // The target's colours: the photo inside its patches' squares (the material as
      // registered), else its visible pixels.
      cv::Mat target_vis = cv::Mat::zeros(photo.size(), CV_8UC1);
      for (const Patch& pt : patches)
        if (uf.find(pt.part) == target) target_vis(pt.square & cv::Rect(0, 0, photo.cols, photo.rows)).setTo(255);
      target_vis &= obj;
      if (cv::countNonZero(target_vis) == 0) {
        for (int p = 0; p < n; ++p)
          if (uf.find(p) == target) target_vis |= (part_map == p);
        target_vis &= obj;
      }
      const double agree = cv::countNonZero(target_vis) > 0 ? labHistogramIntersection(lab, vis, target_vis) : 1.0;
      if (agree < o.join_min_color_overlap) {
        plain_color[root] = meanColor(vis);
        for (int p : members[size_t(root)]) g.reason[size_t(p)] = "unlike";
        continue;
      }
    }
    for (int p : members[size_t(root)]) {
      final_root[size_t(p)] = target;
      g.reason[size_t(p)] = why;
    }
  }
  for (int p = 0; p < n; ++p)
    if (g.reason[size_t(p)].empty()) g.reason[size_t(p)] = "registered";  // patchless, merged by a mirror's registration

  // Groups in order of their smallest part.
  std::map<int, int> index_of_root;
  g.group_of_part.assign(size_t(n), -1);
  for (int p = 0; p < n; ++p) {
    const int r = final_root[size_t(p)];
    auto it = index_of_root.find(r);
    if (it == index_of_root.end()) {
      it = index_of_root.emplace(r, int(g.groups.size())).first;
      MaterialGroup mg;
      if (auto pc = plain_color.find(r); pc != plain_color.end()) {
        mg.plain = true;
        mg.plain_color = pc->second;
      }
      g.groups.push_back(mg);
    }
    g.group_of_part[size_t(p)] = it->second;
    g.groups[size_t(it->second)].parts.push_back(p);
  }
  for (int i = 0; i < int(patches.size()); ++i) g.groups[size_t(g.group_of_part[size_t(patches[i].part)])].patches.push_back(i);
  for (MaterialGroup& mg : g.groups) {
    std::stable_sort(mg.patches.begin(), mg.patches.end(),
                     [&](int a, int b) { return patches[a].square.area() > patches[b].square.area(); });
    mg.largest_patch = mg.patches.empty() ? -1 : mg.patches.front();
  }
  return g;
}

}  // namespace retex::transfer
