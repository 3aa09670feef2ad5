// The relabelling's Boykov-Kolmogorov max-flow (lib/synth/maxflow.h) against OpenCV's GCGraph
// (the max-flow it replaced) on random graphs, and its cut against its flow value.
#include <random>

#include <cstring>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc/detail/gcgraph.hpp>

#include "synth/maxflow.h"

namespace retex::test {

namespace {

struct RandomGraph {
  int n = 0;
  std::vector<std::pair<int, int>> edges;
  std::vector<double> cij, cji, src, snk;
};

// A w x h 4-connected grid (plus a few long edges when `extra`), random capacities, some
// zero, terminal capacities on a random share of the nodes.
RandomGraph randomGraph(int w, int h, unsigned seed, bool extra, bool integral) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  auto cap = [&] {
    double c = rng() % 4 == 0 ? 0.0 : u(rng);
    return integral ? std::floor(c) : c;
  };
  RandomGraph g;
  g.n = w * h;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (x + 1 < w) g.edges.push_back({y * w + x, y * w + x + 1});
      if (y + 1 < h) g.edges.push_back({y * w + x, (y + 1) * w + x});
    }
  if (extra && g.n > 2)
    for (int k = 0; k < g.n / 4; ++k) {
      const int i = int(rng() % unsigned(g.n)), j = int(rng() % unsigned(g.n));
      if (i != j) g.edges.push_back({i, j});
    }
  for (std::size_t e = 0; e < g.edges.size(); ++e) {
    g.cij.push_back(cap());
    g.cji.push_back(rng() % 2 ? 0.0 : cap());
  }
  for (int i = 0; i < g.n; ++i) {
    const unsigned r = rng() % 5;
    g.src.push_back(r == 0 ? 3.0 * cap() : (r == 1 ? 1e12 : 0.0));
    g.snk.push_back(r == 2 ? 3.0 * cap() : (r == 3 && i % 7 == 0 ? 1e12 : (r == 4 ? cap() : 0.0)));
  }
  return g;
}

}  // namespace

TEST_CASE("MaxFlow gives GCGraph's flow and a cut of that cost", "[synth]") {
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{1, 1}, {2, 1}, {5, 3}, {17, 13}, {64, 48}})
    for (unsigned seed = 1; seed <= 6; ++seed) {
      const bool extra = seed % 2 == 0, integral = seed % 3 == 0;
      CAPTURE(w, h, seed, extra, integral);
      const RandomGraph g = randomGraph(w, h, seed, extra, integral);
      synth_detail::MaxFlow mf(g.n, g.edges);
      // Twice on the same object: the second solve must not see the first one's residuals.
      for (int round = 0; round < 2; ++round) {
        for (std::size_t e = 0; e < g.edges.size(); ++e) mf.setEdge(e, g.cij[e], g.cji[e]);
        for (int i = 0; i < g.n; ++i) mf.setTerminal(i, g.src[std::size_t(i)], g.snk[std::size_t(i)]);
        const double flow = mf.solve();
        double expect = 0;
        if (!g.edges.empty()) {
          cv::detail::GCGraph<double> gc(unsigned(g.n), unsigned(2 * g.edges.size()));
          for (int i = 0; i < g.n; ++i) gc.addVtx();
          for (std::size_t e = 0; e < g.edges.size(); ++e) gc.addEdges(g.edges[e].first, g.edges[e].second, g.cij[e], g.cji[e]);
          for (int i = 0; i < g.n; ++i) gc.addTermWeights(i, g.src[std::size_t(i)], g.snk[std::size_t(i)]);
          expect = gc.maxFlow();
        } else {
          for (int i = 0; i < g.n; ++i) expect += std::min(g.src[std::size_t(i)], g.snk[std::size_t(i)]);
        }
        CHECK(flow == Approx(expect).epsilon(1e-9));
        // The cut's cost: source links of sink-side nodes, sink links of source-side nodes,
        // edges from the source side to the sink side.
        double cut = 0;
        for (int i = 0; i < g.n; ++i)
          cut += mf.inSourceSegment(i) ? g.snk[std::size_t(i)] : g.src[std::size_t(i)];
        for (std::size_t e = 0; e < g.edges.size(); ++e) {
          const bool si = mf.inSourceSegment(g.edges[e].first), sj = mf.inSourceSegment(g.edges[e].second);
          if (si && !sj) cut += g.cij[e];
          if (sj && !si) cut += g.cji[e];
        }
        CHECK(cut == Approx(flow).epsilon(1e-9));
      }
    }
}

TEST_CASE("MaxFlow leaves nodes without capacities on the source side", "[synth]") {
  synth_detail::MaxFlow mf(3, {{0, 1}, {1, 2}});
  mf.setEdge(0, 0.0, 0.0);
  mf.setEdge(1, 5.0, 0.0);
  mf.setTerminal(0, 0.0, 0.0);
  mf.setTerminal(1, 2.0, 0.0);
  mf.setTerminal(2, 0.0, 3.0);
  CHECK(mf.solve() == Approx(2.0));
  CHECK(mf.inSourceSegment(0));   // no capacity at all: free, source side
  CHECK(!mf.inSourceSegment(1));  // its source link is saturated, it still reaches the sink through 1 -> 2
  CHECK(!mf.inSourceSegment(2));
}

}  // namespace retex::test
