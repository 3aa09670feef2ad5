#include "synth/maxflow.h"

#include <climits>

#include "core/error.h"

namespace retex::synth_detail {

MaxFlow::MaxFlow(int nodes, const std::vector<std::pair<int, int>>& edges) : n_(nodes) {
  RETEX_CHECK(nodes >= 0, "MaxFlow: negative node count");
  const std::size_t n = std::size_t(nodes);
  std::vector<int> degree(n + 1, 0);
  for (const auto& [i, j] : edges) {
    RETEX_CHECK(i >= 0 && j >= 0 && i < nodes && j < nodes && i != j, "MaxFlow: bad edge");
    ++degree[std::size_t(i)];
    ++degree[std::size_t(j)];
  }
  first_.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) first_[i + 1] = first_[i] + degree[i];
  const std::size_t arcs = std::size_t(first_[n]);
  head_.resize(arcs);
  sister_.resize(arcs);
  tail_.resize(arcs);
  cap_.assign(arcs, 0.0);
  edge_arc_.resize(edges.size());
  std::vector<int> fill(first_.begin(), first_.end() - 1);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const int i = edges[e].first, j = edges[e].second;
    const int a = fill[std::size_t(i)]++, b = fill[std::size_t(j)]++;
    head_[std::size_t(a)] = j;
    tail_[std::size_t(a)] = i;
    head_[std::size_t(b)] = i;
    tail_[std::size_t(b)] = j;
    sister_[std::size_t(a)] = b;
    sister_[std::size_t(b)] = a;
    edge_arc_[e] = a;
  }
  tr_.assign(n, 0.0);
  base_.assign(n, 0.0);
  parent_.assign(n, kNone);
  sink_.assign(n, 0);
  queued_.assign(n, 0);
  ts_.assign(n, 0);
  dist_.assign(n, 0);
}

void MaxFlow::setActive(int i) {
  if (queued_[std::size_t(i)]) return;
  queued_[std::size_t(i)] = 1;
  active_.push_back(i);
}

int MaxFlow::nextActive() {
  while (active_head_ < active_.size()) {
    const int i = active_[active_head_++];
    queued_[std::size_t(i)] = 0;
    if (parent_[std::size_t(i)] != kNone) return i;
  }
  active_.clear();
  active_head_ = 0;
  return -1;
}

// Pushes the path's bottleneck through `middle` (an arc from a source-tree node to a
// sink-tree node) and the two tree paths; saturated tree arcs make orphans.
void MaxFlow::augment(int middle) {
  const int s = tail_[std::size_t(middle)], t = head_[std::size_t(middle)];
  double b = cap_[std::size_t(middle)];
  int i = s;
  for (; parent_[std::size_t(i)] != kTerminal; i = head_[std::size_t(parent_[std::size_t(i)])])
    b = std::min(b, cap_[std::size_t(sister_[std::size_t(parent_[std::size_t(i)])])]);
  b = std::min(b, tr_[std::size_t(i)]);
  for (i = t; parent_[std::size_t(i)] != kTerminal; i = head_[std::size_t(parent_[std::size_t(i)])])
    b = std::min(b, cap_[std::size_t(parent_[std::size_t(i)])]);
  b = std::min(b, -tr_[std::size_t(i)]);
  cap_[std::size_t(sister_[std::size_t(middle)])] += b;
  cap_[std::size_t(middle)] -= b;
  for (i = s;;) {
    const int a = parent_[std::size_t(i)];
    if (a == kTerminal) break;
    const std::size_t sa = std::size_t(sister_[std::size_t(a)]);
    cap_[std::size_t(a)] += b;
    cap_[sa] -= b;
    if (cap_[sa] <= 0) {
      cap_[sa] = 0;
      parent_[std::size_t(i)] = kOrphan;
      orphans_.push_back(i);
    }
    i = head_[std::size_t(a)];
  }
  tr_[std::size_t(i)] -= b;
  if (tr_[std::size_t(i)] <= 0) {
    tr_[std::size_t(i)] = 0;
    parent_[std::size_t(i)] = kOrphan;
    orphans_.push_back(i);
  }
  for (i = t;;) {
    const int a = parent_[std::size_t(i)];
    if (a == kTerminal) break;
    const std::size_t sa = std::size_t(sister_[std::size_t(a)]);
    cap_[sa] += b;
    cap_[std::size_t(a)] -= b;
    if (cap_[std::size_t(a)] <= 0) {
      cap_[std::size_t(a)] = 0;
      parent_[std::size_t(i)] = kOrphan;
      orphans_.push_back(i);
    }
    i = head_[std::size_t(a)];
  }
  tr_[std::size_t(i)] += b;
  if (tr_[std::size_t(i)] >= 0) {
    tr_[std::size_t(i)] = 0;
    parent_[std::size_t(i)] = kOrphan;
    orphans_.push_back(i);
  }
  flow_ += b;
}

// A new parent for orphan i of the source tree: a neighbour j in the source tree with
// residual capacity j -> i whose own path leads to the source (shortest such path, by
// the timestamped distances); none: i becomes free and its children orphans.
// The sink tree (in_sink) likewise, with a neighbour j of residual capacity i -> j.
void MaxFlow::adopt(int i, bool in_sink) {
  // The residual capacity that lets j's tree reach i through arc a0 (i -> j): j -> i for the
  // source tree (the sister arc), i -> j for the sink tree.
  auto towards = [&](int a0) { return cap_[std::size_t(in_sink ? a0 : sister_[std::size_t(a0)])]; };
  int best = -1, dmin = INT_MAX;
  for (int a0 = first_[std::size_t(i)]; a0 < first_[std::size_t(i) + 1]; ++a0) {
    if (towards(a0) <= 0) continue;
    const int j = head_[std::size_t(a0)];
    if (bool(sink_[std::size_t(j)]) != in_sink || parent_[std::size_t(j)] == kNone) continue;
    int d = 0, k = j;
    for (;;) {
      if (ts_[std::size_t(k)] == time_) {
        d += dist_[std::size_t(k)];
        break;
      }
      const int a = parent_[std::size_t(k)];
      ++d;
      if (a == kTerminal) {
        ts_[std::size_t(k)] = time_;
        dist_[std::size_t(k)] = 1;
        break;
      }
      if (a == kOrphan) {
        d = INT_MAX;
        break;
      }
      k = head_[std::size_t(a)];
    }
    if (d == INT_MAX) continue;
    if (d < dmin) {
      best = a0;
      dmin = d;
    }
    for (k = j; ts_[std::size_t(k)] != time_; k = head_[std::size_t(parent_[std::size_t(k)])]) {
      ts_[std::size_t(k)] = time_;
      dist_[std::size_t(k)] = d--;
    }
  }
  if (best >= 0) {
    parent_[std::size_t(i)] = best;
    ts_[std::size_t(i)] = time_;
    dist_[std::size_t(i)] = dmin + 1;
    return;
  }
  parent_[std::size_t(i)] = kNone;
  for (int a0 = first_[std::size_t(i)]; a0 < first_[std::size_t(i) + 1]; ++a0) {
    const int j = head_[std::size_t(a0)];
    const int a = parent_[std::size_t(j)];
    if (bool(sink_[std::size_t(j)]) != in_sink || a == kNone) continue;
    if (towards(a0) > 0) setActive(j);
    if (a >= 0 && head_[std::size_t(a)] == i) {
      parent_[std::size_t(j)] = kOrphan;
      orphans_.push_back(j);
    }
  }
}

double MaxFlow::solve() {
  flow_ = 0;
  active_.clear();
  active_head_ = 0;
  orphans_.clear();
  time_ = 0;
  for (std::size_t i = 0; i < std::size_t(n_); ++i) {
    flow_ += base_[i];
    queued_[i] = 0;
    ts_[i] = 0;
    sink_[i] = 0;
    if (tr_[i] != 0) {
      parent_[i] = kTerminal;
      sink_[i] = tr_[i] < 0;
      dist_[i] = 1;
      setActive(int(i));
    } else {
      parent_[i] = kNone;
      dist_[i] = 0;
    }
  }
  for (int i = nextActive(); i >= 0; i = nextActive()) {
    // Grow from i until its tree meets the other one; after each augmentation go on from
    // i while it is still in a tree (Kolmogorov keeps the current node).
    while (parent_[std::size_t(i)] != kNone) {
      int middle = -1;
      const int ai = first_[std::size_t(i)], ae = first_[std::size_t(i) + 1];
      if (!sink_[std::size_t(i)]) {
        for (int a = ai; a < ae; ++a) {
          if (cap_[std::size_t(a)] <= 0) continue;
          const int j = head_[std::size_t(a)];
          if (parent_[std::size_t(j)] == kNone) {
            sink_[std::size_t(j)] = 0;
            parent_[std::size_t(j)] = sister_[std::size_t(a)];
            ts_[std::size_t(j)] = ts_[std::size_t(i)];
            dist_[std::size_t(j)] = dist_[std::size_t(i)] + 1;
            setActive(j);
          } else if (sink_[std::size_t(j)]) {
            middle = a;
            break;
          } else if (ts_[std::size_t(j)] <= ts_[std::size_t(i)] && dist_[std::size_t(j)] > dist_[std::size_t(i)]) {
            parent_[std::size_t(j)] = sister_[std::size_t(a)];
            ts_[std::size_t(j)] = ts_[std::size_t(i)];
            dist_[std::size_t(j)] = dist_[std::size_t(i)] + 1;
          }
        }
      } else {
        for (int a = ai; a < ae; ++a) {
          if (cap_[std::size_t(sister_[std::size_t(a)])] <= 0) continue;
          const int j = head_[std::size_t(a)];
          if (parent_[std::size_t(j)] == kNone) {
            sink_[std::size_t(j)] = 1;
            parent_[std::size_t(j)] = sister_[std::size_t(a)];
            ts_[std::size_t(j)] = ts_[std::size_t(i)];
            dist_[std::size_t(j)] = dist_[std::size_t(i)] + 1;
            setActive(j);
          } else if (!sink_[std::size_t(j)]) {
            middle = sister_[std::size_t(a)];
            break;
          } else if (ts_[std::size_t(j)] <= ts_[std::size_t(i)] && dist_[std::size_t(j)] > dist_[std::size_t(i)]) {
            parent_[std::size_t(j)] = sister_[std::size_t(a)];
            ts_[std::size_t(j)] = ts_[std::size_t(i)];
            dist_[std::size_t(j)] = dist_[std::size_t(i)] + 1;
          }
        }
      }
      if (middle < 0) break;
      ++time_;
      augment(middle);
      for (std::size_t k = 0; k < orphans_.size(); ++k) {
        const int o = orphans_[k];
        adopt(o, bool(sink_[std::size_t(o)]));
      }
      orphans_.clear();
    }
  }
  return flow_;
}

}  // namespace retex::synth_detail
