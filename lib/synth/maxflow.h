#pragma once
// Max-flow / min-cut for the relabelling's alpha-expansion moves (inpaint.cpp): the
// Boykov-Kolmogorov algorithm (Boykov & Kolmogorov 2004, "An experimental comparison of
// min-cut/max-flow algorithms for energy minimization in vision", PAMI 26(9)): a search tree
// from the source and one from the sink grow over non-saturated arcs until they touch, the
// path is augmented, and the trees are kept and repaired (orphan adoption, with the
// timestamp / distance heuristic of Kolmogorov's maxflow-v3) instead of rebuilt.
//
// The graph's topology is fixed once (the relabelling's hole pixels and their 4-neighbour
// edges, the same for every expansion); each solve sets all capacities anew, so the arc
// arrays are allocated once per relabelling instead of once per expansion (OpenCV's
// GCGraph, used before, rebuilds its lists for every graph). Nodes whose arcs and terminal
// capacities are all 0 are never visited (an expansion restricted to part of the hole).
//
//   MaxFlow g(n, edges);                 // edges: (i, j) node pairs
//   g.setEdge(e, cap_ij, cap_ji);        // every edge, every solve
//   g.setTerminal(i, source, sink);      // every node, every solve
//   double flow = g.solve();
//   bool s = g.inSourceSegment(i);       // node i on the source side of a minimum cut
// Nodes that neither tree reaches (free) are on the source side (Kolmogorov's default).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace retex::synth_detail {

class MaxFlow {
 public:
  MaxFlow(int nodes, const std::vector<std::pair<int, int>>& edges);
  int nodes() const { return n_; }
  // Capacities of edge e (as given to the constructor): i -> j and j -> i, each >= 0.
  void setEdge(std::size_t e, double cap_ij, double cap_ji) {
    cap_[std::size_t(edge_arc_[e])] = cap_ij;
    cap_[std::size_t(sister_[std::size_t(edge_arc_[e])])] = cap_ji;
  }
  // Terminal capacities of node i: source -> i and i -> sink, each >= 0.
  void setTerminal(int i, double source, double sink) { tr_[std::size_t(i)] = source - sink, base_[std::size_t(i)] = std::min(source, sink); }
  // Runs the max-flow on the capacities set since the last solve; returns the flow value
  // (terminal capacities' common part included).
  double solve();
  bool inSourceSegment(int i) const { return parent_[std::size_t(i)] == kNone || !sink_[std::size_t(i)]; }

 private:
  static constexpr int kNone = -1, kTerminal = -2, kOrphan = -3;
  void setActive(int i);
  int nextActive();
  void augment(int middle);
  void adopt(int i, bool in_sink);  // orphan i of the source (false) or sink (true) tree
  int n_ = 0;
  std::vector<int> first_;     // CSR: node i's arcs are first_[i] .. first_[i + 1] - 1
  std::vector<int> head_;      // arc -> node it points to
  std::vector<int> sister_;    // arc -> reverse arc
  std::vector<int> tail_;      // arc -> node it starts from
  std::vector<int> edge_arc_;  // edge e -> its i -> j arc
  std::vector<double> cap_;    // residual capacity per arc
  std::vector<double> tr_;     // residual terminal capacity: > 0 from the source, < 0 to the sink
  std::vector<double> base_;   // the part of the two terminal capacities that flows straight through
  std::vector<int> parent_;    // arc to the parent (kNone free, kTerminal a tree root, kOrphan)
  std::vector<char> sink_;     // tree of the node: 1 = sink tree
  std::vector<char> queued_;   // in the active queue
  std::vector<int> ts_, dist_; // timestamp and distance to the terminal (Kolmogorov's heuristic)
  std::vector<int> active_, orphans_;
  std::size_t active_head_ = 0;
  int time_ = 0;
  double flow_ = 0;
};

}  // namespace retex::synth_detail
