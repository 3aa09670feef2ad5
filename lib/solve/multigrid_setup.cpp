// Problem checks, singular-component pinning, the level hierarchy, the coarsest-level
// sparse Cholesky, the Eigen direct solve and the double-precision residual.
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <unordered_set>

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "solve/multigrid_detail.h"

namespace retex::solve {

void PoissonProblem::check() const {
  RETEX_CHECK_ARG(!domain.empty(), "domain", "Poisson domain is empty (no image)");
  RETEX_CHECK_ARG(domain.type() == CV_8UC1, "domain", "Poisson domain must be CV_8UC1, got type {}", domain.type());
  const cv::Size s = domain.size();
  auto same = [&](const cv::Mat& m, const char* name, int type) {
    if (m.empty()) return;
    RETEX_CHECK_ARG(m.type() == type, name, "Poisson {} must be {}, got type {}", name,
                    type == CV_8UC1 ? "CV_8UC1" : "CV_32FC1", m.type());
    RETEX_CHECK_ARG(m.size() == s, name, "Poisson {} is {}x{} but the domain is {}x{}", name, m.cols, m.rows,
                    s.width, s.height);
  };
  same(fixed, "fixed", CV_8UC1);
  same(rhs, "rhs", CV_32FC1);
  same(value, "value", CV_32FC1);
  RETEX_CHECK_ARG(cv::countNonZero(domain) > 0, "domain", "Poisson domain has no pixel inside ({}x{} all zero)",
                  s.width, s.height);
  // One pass over the rows (in parallel stripes): fixed pixels outside the domain, non-finite
  // rhs anywhere, non-finite value inside the domain (value may be NaN outside: a previous solution).
  std::atomic<int> fixed_outside{0};
  std::atomic<bool> rhs_bad{false}, value_bad{false};
  auto bad = [](float v) { return !(v >= -1e30f && v <= 1e30f); };  // NaN, inf or beyond +-1e30
  cv::parallel_for_(cv::Range(0, s.height), [&](const cv::Range& rows) {
    int fo = 0;
    bool rb = false, vb = false;
    for (int y = rows.start; y < rows.end; ++y) {
      const std::uint8_t* d = domain.ptr<std::uint8_t>(y);
      const std::uint8_t* f = fixed.empty() ? nullptr : fixed.ptr<std::uint8_t>(y);
      const float* r = rhs.empty() ? nullptr : rhs.ptr<float>(y);
      const float* v = value.empty() ? nullptr : value.ptr<float>(y);
      for (int x = 0; x < s.width; ++x) {
        if (f && f[x] && !d[x]) ++fo;
        if (r && bad(r[x])) rb = true;
        if (v && d[x] && bad(v[x])) vb = true;
      }
    }
    fixed_outside += fo;
    if (rb) rhs_bad = true;
    if (vb) value_bad = true;
  });
  RETEX_CHECK_ARG(fixed_outside == 0, "fixed", "{} fixed pixels lie outside the domain", fixed_outside);
  RETEX_CHECK_ARG(!rhs_bad, "rhs", "Poisson rhs holds NaN or infinite values");
  RETEX_CHECK_ARG(!value_bad, "value", "Poisson value holds NaN or infinite values");
}

void MultigridOptions::check() const {
  RETEX_CHECK_ARG(pre_smooth >= 0 && pre_smooth <= 20, "pre_smooth", "pre_smooth must be in [0, 20], got {}",
                  pre_smooth);
  RETEX_CHECK_ARG(post_smooth >= 0 && post_smooth <= 20, "post_smooth", "post_smooth must be in [0, 20], got {}",
                  post_smooth);
  RETEX_CHECK_ARG(pre_smooth + post_smooth >= 1, "pre_smooth", "pre_smooth + post_smooth must be >= 1");
  RETEX_CHECK_ARG(max_cycles >= 1 && max_cycles <= 1000, "max_cycles", "max_cycles must be in [1, 1000], got {}",
                  max_cycles);
  RETEX_CHECK_ARG(tolerance > 0 && tolerance < 1, "tolerance", "tolerance must be in (0, 1), got {}", tolerance);
  RETEX_CHECK_ARG(true_residual_every >= 1 && true_residual_every <= 1000, "true_residual_every",
                  "true_residual_every must be in [1, 1000], got {}", true_residual_every);
  RETEX_CHECK_ARG(coarsest_cells >= 1, "coarsest_cells", "coarsest_cells must be >= 1, got {}", coarsest_cells);
}

namespace detail {

void maskValues(const PoissonProblem& problem, const cv::Mat& kind, int y, float* pr, float* pv) {
  const float* r = problem.rhs.empty() ? nullptr : problem.rhs.ptr<float>(y);
  const float* v = problem.value.empty() ? nullptr : problem.value.ptr<float>(y);
  const std::uint8_t* k = kind.ptr<std::uint8_t>(y);
  for (int x = 0; x < kind.cols; ++x) {
    pr[x] = k[x] == kFree && r ? r[x] : 0.f;
    pv[x] = k[x] != kOutside && v ? v[x] : 0.f;
  }
}

Prepared prepare(const PoissonProblem& problem, bool with_values) {
  problem.check();
  const cv::Size s = problem.size();
  Prepared p;
  // kind, rhs (0 where not free) and value (0 outside the domain) in one pass (parallel stripes)
  p.kind.create(s, CV_8UC1);
  if (with_values) {
    p.rhs.create(s, CV_32FC1);
    p.value.create(s, CV_32FC1);
  }
  std::atomic<int> free_cells{0};
  cv::parallel_for_(cv::Range(0, s.height), [&](const cv::Range& rows) {
    int nf = 0;
    for (int y = rows.start; y < rows.end; ++y) {
      const std::uint8_t* d = problem.domain.ptr<std::uint8_t>(y);
      const std::uint8_t* f = problem.fixed.empty() ? nullptr : problem.fixed.ptr<std::uint8_t>(y);
      std::uint8_t* k = p.kind.ptr<std::uint8_t>(y);
      for (int x = 0; x < s.width; ++x) {
        const std::uint8_t kk = !d[x] ? kOutside : (f && f[x]) ? kFixed : kFree;
        k[x] = kk;
        nf += kk == kFree;
      }
      if (with_values) maskValues(problem, p.kind, y, p.rhs.ptr<float>(y), p.value.ptr<float>(y));
    }
    free_cells += nf;
  });
  // Pin the first pixel (raster order) of every 4-connected component without a fixed pixel.
  cv::Mat labels;
  const int n = cv::connectedComponents(problem.domain, labels, 4, CV_32S);
  // per stripe of rows: which components hold a fixed pixel, and each one's first pixel
  const int stripes = std::max(1, std::min(s.height, 2 * cv::getNumThreads()));
  std::vector<std::vector<char>> has_fixed(stripes);
  std::vector<std::vector<std::int64_t>> first(stripes);
  cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range& r) {
    for (int st = r.start; st < r.end; ++st) {
      std::vector<char>& hf = has_fixed[st];
      std::vector<std::int64_t>& fi = first[st];
      hf.assign(n, 0);
      fi.assign(n, -1);
      const int y0 = int(std::int64_t(s.height) * st / stripes), y1 = int(std::int64_t(s.height) * (st + 1) / stripes);
      for (int y = y0; y < y1; ++y) {
        const int* l = labels.ptr<int>(y);
        const std::uint8_t* k = p.kind.ptr<std::uint8_t>(y);
        for (int x = 0; x < s.width; ++x) {
          if (l[x] == 0) continue;
          if (k[x] == kFixed) hf[l[x]] = 1;
          if (fi[l[x]] < 0) fi[l[x]] = std::int64_t(y) * s.width + x;
        }
      }
    }
  });
  for (int c = 1; c < n; ++c) {
    bool fixed = false;
    std::int64_t at = -1;
    for (int st = 0; st < stripes; ++st) {  // stripes in raster order: the first one seen wins
      fixed = fixed || has_fixed[st][c];
      if (at < 0) at = first[st][c];
    }
    if (fixed) continue;
    const cv::Point q(int(at % s.width), int(at / s.width));
    p.kind.at<std::uint8_t>(q) = kFixed;
    if (with_values) p.rhs.at<float>(q) = 0;
    ++p.pinned;
  }
  p.unknowns = free_cells - p.pinned;  // every pinned pixel was free
  return p;
}

cv::Mat coarsePlanes(const Level& L) {
  cv::Mat planes(4 * L.h, L.w, CV_32FC1);
  cv::parallel_for_(cv::Range(0, L.h), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const cv::Vec4f* c = L.coef.ptr<cv::Vec4f>(y);
      float* e = planes.ptr<float>(y);
      float* s = planes.ptr<float>(L.h + y);
      float* d = planes.ptr<float>(2 * L.h + y);
      float* inv = planes.ptr<float>(3 * L.h + y);
      for (int x = 0; x < L.w; ++x) {
        e[x] = c[x][0];
        s[x] = c[x][1];
        d[x] = c[x][2];
        inv[x] = inverseDiagonal(c[x][2]);
      }
    }
  });
  return planes;
}

cv::Size coarseSize(cv::Size s) { return {(s.width + 1) / 2, (s.height + 1) / 2}; }

Level fineLevel(const cv::Mat& kind) {
  Level L;
  L.w = kind.cols;
  L.h = kind.rows;
  L.fine = true;
  L.code.create(kind.size(), CV_8UC1);
  L.kind = kind.clone();
  L.transfer = kind.clone();
  std::atomic<int> unknowns{0};
  cv::parallel_for_(cv::Range(0, L.h), [&](const cv::Range& rows) {
    int nu = 0;
    for (int y = rows.start; y < rows.end; ++y) {
      const std::uint8_t* k = kind.ptr<std::uint8_t>(y);
      const std::uint8_t* up = y > 0 ? kind.ptr<std::uint8_t>(y - 1) : nullptr;
      const std::uint8_t* down = y + 1 < L.h ? kind.ptr<std::uint8_t>(y + 1) : nullptr;
      std::uint8_t* code = L.code.ptr<std::uint8_t>(y);
      for (int x = 0; x < L.w; ++x) {
        if (k[x] != kFree) {
          code[x] = 0;
          continue;
        }
        std::uint8_t c = kUnknown;
        if (up && up[x] != kOutside) c |= kN;
        if (down && down[x] != kOutside) c |= kS;
        if (x > 0 && k[x - 1] != kOutside) c |= kW;
        if (x + 1 < L.w && k[x + 1] != kOutside) c |= kE;
        code[x] = std::uint8_t(c | (((c & kN ? 1 : 0) + (c & kS ? 1 : 0) + (c & kW ? 1 : 0) + (c & kE ? 1 : 0))
                                    << kCountShift));
        ++nu;
      }
    }
    unknowns += nu;
  });
  L.unknowns = unknowns;
  return L;
}

namespace {

// Weight of the face to the east / south neighbour when both cells are free (0 otherwise;
// also for a cell outside the level: the last row / column of an odd-sized level's coarse
// block has no children there, found by AddressSanitizer).
float freeFaceE(const Level& L, int x, int y) {
  if (y >= L.h || x + 1 >= L.w || L.kind.at<std::uint8_t>(y, x) != kFree || L.kind.at<std::uint8_t>(y, x + 1) != kFree) return 0.f;
  return L.fine ? 1.f : L.coef.at<cv::Vec4f>(y, x)[0];
}
float freeFaceS(const Level& L, int x, int y) {
  if (x >= L.w || y + 1 >= L.h || L.kind.at<std::uint8_t>(y, x) != kFree || L.kind.at<std::uint8_t>(y + 1, x) != kFree) return 0.f;
  return L.fine ? 1.f : L.coef.at<cv::Vec4f>(y, x)[1];
}

// A Dirichlet coupling d seen from the coarse cell's centre: the child's resistance 1/d in
// series with the extra resistance rho of going up one level.
float lifted(float d, float rho) { return d / (1.f + rho * d); }

// Dirichlet couplings of a free cell seen from its coarse cell, split into wall-like (from fixed
// pixels with a fixed 4-neighbour) and point-like (isolated fixed pixels) parts.
std::pair<float, float> coarseDirichlet(const Level& L, int x, int y) {
  // Walls: each level puts half a cell in series (1D spreading). Points: the 2D spreading
  // resistance of a point grows by ln(2) / (2 pi) per doubling of the scale.
  constexpr float rho_point = 0.6931472f / 6.2831853f;
  if (!L.fine) return {lifted(L.coef.at<cv::Vec4f>(y, x)[3], 0.5f), lifted(L.dpoint.at<float>(y, x), rho_point)};
  float dw = 0, dp = 0;
  auto fixedAt = [&](int xx, int yy) {
    return xx >= 0 && yy >= 0 && xx < L.w && yy < L.h && L.kind.at<std::uint8_t>(yy, xx) == kFixed;
  };
  // A fixed neighbour in the same 2x2 block lies half a child spacing from the coarse centre
  // (coupling 1 / 0.5), one in another block one and a half (coupling 1 / 1.5).
  for (auto [dx, dy] : {std::pair{0, -1}, {0, 1}, {-1, 0}, {1, 0}}) {
    const int qx = x + dx, qy = y + dy;
    if (!fixedAt(qx, qy)) continue;
    const float c = (qx / 2 == x / 2 && qy / 2 == y / 2) ? 2.f : 1.f / 1.5f;
    const bool isolated = !fixedAt(qx - 1, qy) && !fixedAt(qx + 1, qy) && !fixedAt(qx, qy - 1) && !fixedAt(qx, qy + 1);
    (isolated ? dp : dw) += c;
  }
  return {dw, dp};
}

}  // namespace

namespace {

// Whose coarse cell a fine cell's correction belongs to: its own block's (kOwnParent) or, for a
// detached group, the 4-neighbouring block's it joins.
// kOwnNone: a group with no face leaving its block (a whole component of the domain, or the
// last piece of one, inside the block's children) has no coarse cell: merging it with another
// group would tie two independent pieces to one coarse value; the smoother alone solves it.
enum : std::uint8_t { kOwnParent = 0, kOwnW = 1, kOwnE = 2, kOwnN = 3, kOwnS = 4, kOwnNone = 5 };
constexpr int kOwnDx[6] = {0, -1, 1, 0, 0, 0}, kOwnDy[6] = {0, 0, 0, -1, 1, 0};

// Weight of the face from free cell (x, y) to its neighbour in direction d (kOwnW..kOwnS), 0
// when either is not free or the neighbour is off the grid.
float faceTo(const Level& L, int x, int y, int d) {
  switch (d) {
    case kOwnW: return x > 0 ? freeFaceE(L, x - 1, y) : 0.f;
    case kOwnE: return freeFaceE(L, x, y);
    case kOwnN: return y > 0 ? freeFaceS(L, x, y - 1) : 0.f;
    default: return freeFaceS(L, x, y);
  }
}

// The free children of block (cx, cy) in groups connected inside the block by nonzero faces.
// group[k] for child k = (x offset) + 2 (y offset): -1 (not free) or the group's index; main:
// the largest group (ties: the larger face weight leaving the block, then the first child).
struct BlockGroups {
  int group[4] = {-1, -1, -1, -1};
  int groups = 0, main = -1;
  float out[4] = {0, 0, 0, 0};  // per group: the face weight leaving the block
};
BlockGroups blockGroups(const Level& f, int cx, int cy) {
  BlockGroups g;
  int parent[4] = {0, 1, 2, 3};
  bool free_child[4];
  for (int k = 0; k < 4; ++k) {
    const int x = 2 * cx + (k & 1), y = 2 * cy + (k >> 1);
    free_child[k] = x < f.w && y < f.h && f.kind.at<std::uint8_t>(y, x) == kFree;
  }
  auto root = [&](int k) {
    while (parent[k] != k) k = parent[k];
    return k;
  };
  auto join = [&](int a, int b, float w) {
    if (free_child[a] && free_child[b] && w > 0.f) parent[root(b)] = root(a);
  };
  join(0, 1, freeFaceE(f, 2 * cx, 2 * cy));
  join(2, 3, freeFaceE(f, 2 * cx, 2 * cy + 1));
  join(0, 2, freeFaceS(f, 2 * cx, 2 * cy));
  join(1, 3, freeFaceS(f, 2 * cx + 1, 2 * cy));
  int index_of_root[4] = {-1, -1, -1, -1}, size[4] = {0, 0, 0, 0};
  float* out = g.out;
  for (int k = 0; k < 4; ++k) {
    if (!free_child[k]) continue;
    const int r = root(k);
    if (index_of_root[r] < 0) index_of_root[r] = g.groups++;
    const int gi = g.group[k] = index_of_root[r];
    ++size[gi];
    const int x = 2 * cx + (k & 1), y = 2 * cy + (k >> 1);
    out[gi] += faceTo(f, x, y, (k & 1) ? kOwnE : kOwnW) + faceTo(f, x, y, (k >> 1) ? kOwnS : kOwnN);
  }
  for (int gi = 0; gi < g.groups; ++gi)
    if (g.main < 0 || size[gi] > size[g.main] || (size[gi] == size[g.main] && out[gi] > out[g.main])) g.main = gi;
  return g;
}

// Coarse cell (x, y) of c in the grid.
bool inGrid(const Level& c, int x, int y) { return x >= 0 && y >= 0 && x < c.w && y < c.h; }
std::uint8_t kindAt(const Level& c, int x, int y) { return inGrid(c, x, y) ? c.kind.at<std::uint8_t>(y, x) : kOutside; }
// The coarse face between 4-adjacent cells a and b (0 unless both are free).
float coarseFace(const Level& c, int ax, int ay, int bx, int by) {
  if (kindAt(c, ax, ay) != kFree || kindAt(c, bx, by) != kFree) return 0.f;
  if (ay == by) return c.coef.at<cv::Vec4f>(ay, std::min(ax, bx))[0];
  return c.coef.at<cv::Vec4f>(std::min(ay, by), ax)[1];
}
float& coarseFaceRef(Level& c, int ax, int ay, int bx, int by) {
  if (ay == by) return c.coef.at<cv::Vec4f>(ay, std::min(ax, bx))[0];
  return c.coef.at<cv::Vec4f>(std::min(ay, by), ax)[1];
}

}  // namespace

static Level coarsenWith(const Level& f, const cv::Mat& keep, cv::Mat* fine_transfer,
                         std::vector<cv::Point>* dropped) {
  Level c;
  const cv::Size cs = coarseSize({f.w, f.h});
  c.w = cs.width;
  c.h = cs.height;
  c.fine = false;
  c.coef = cv::Mat(cs, CV_32FC4, cv::Scalar::all(0));
  c.kind = cv::Mat::zeros(cs, CV_8UC1);
  c.dpoint = cv::Mat::zeros(cs, CV_32FC1);
  // Groups (blockGroups): the main group's cells and, per fine cell, its owner. Most blocks are
  // trivially connected (checked from the kinds and internal faces); only the others are split.
  cv::Mat own(f.h, f.w, CV_8UC1, cv::Scalar(kOwnParent));
  cv::Mat main_group;  // nonzero = free and in its block's main group
  cv::compare(f.kind, kFree, main_group, cv::CMP_EQ);
  std::vector<std::vector<cv::Point>> detached_rows(c.h);
  std::vector<std::vector<std::pair<int, BlockGroups>>> split_rows(c.h);  // (cx, its groups) of split blocks
  cv::parallel_for_(cv::Range(0, c.h), [&](const cv::Range& crows) {
    for (int cy = crows.start; cy < crows.end; ++cy) {
      const int y0 = 2 * cy, y1 = 2 * cy + 1;
      const std::uint8_t* k0 = f.kind.ptr<std::uint8_t>(y0);
      const std::uint8_t* k1 = y1 < f.h ? f.kind.ptr<std::uint8_t>(y1) : nullptr;
      for (int cx = 0; cx < c.w; ++cx) {
        const int x0 = 2 * cx, x1 = 2 * cx + 1;
        const bool has_x1 = x1 < f.w;
        const bool fa = k0[x0] == kFree, fb = has_x1 && k0[x1] == kFree, fc = k1 && k1[x0] == kFree,
                   fd = k1 && has_x1 && k1[x1] == kFree;
        const int n = fa + fb + fc + fd;
        if (n <= 1) continue;
        bool connected = n >= 3 || !((fa && fd) || (fb && fc));  // any 3 cells of a 2x2 block touch
        if (connected && !f.fine) {  // coarse faces may be 0 between free cells
          const cv::Vec4f* c0 = f.coef.ptr<cv::Vec4f>(y0);
          const cv::Vec4f* c1 = k1 ? f.coef.ptr<cv::Vec4f>(y1) : nullptr;
          connected = (!(fa && fb) || c0[x0][0] > 0.f) && (!(fc && fd) || c1[x0][0] > 0.f) &&
                      (!(fa && fc) || c0[x0][1] > 0.f) && (!(fb && fd) || c0[x1][1] > 0.f);
        }
        if (connected) continue;
        const BlockGroups g = blockGroups(f, cx, cy);
        if (g.groups <= 1) continue;
        split_rows[cy].emplace_back(cx, g);
        for (int k = 0; k < 4; ++k)
          if (g.group[k] >= 0 && g.group[k] != g.main) main_group.at<std::uint8_t>(2 * cy + (k >> 1), 2 * cx + (k & 1)) = 0;
      }
    }
  });
  // Where group gi of block (cx, cy) goes: kOwnNone (no face leaves the block), the neighbour
  // on the side of all its children with the most face weight to that neighbour's main group,
  // or kOwnParent (no such neighbour).
  auto ownerFor = [&](const BlockGroups& g, int gi, int cx, int cy) {
    if (g.out[gi] == 0.f) return int(kOwnNone);
    bool side[5] = {false, true, true, true, true};  // the sides every child has in its stencil
    for (int k = 0; k < 4; ++k) {
      if (g.group[k] != gi) continue;
      side[(k & 1) ? kOwnW : kOwnE] = false;
      side[(k >> 1) ? kOwnN : kOwnS] = false;
    }
    int best = kOwnParent;
    float best_w = 0.f;
    for (int d = kOwnW; d <= kOwnS; ++d) {
      if (!side[d]) continue;
      float w = 0.f;
      for (int k = 0; k < 4; ++k) {
        if (g.group[k] != gi) continue;
        const int x = 2 * cx + (k & 1), y = 2 * cy + (k >> 1);
        const float fw = faceTo(f, x, y, d);
        if (fw > 0.f && main_group.at<std::uint8_t>(y + kOwnDy[d], x + kOwnDx[d])) w += fw;
      }
      if (w > best_w) best = d, best_w = w;
    }
    return best;
  };
  cv::parallel_for_(cv::Range(0, c.h), [&](const cv::Range& crows) {
    for (int cy = crows.start; cy < crows.end; ++cy)
      for (const auto& [cx, g] : split_rows[cy]) {
        if (!keep.empty() && keep.at<std::uint8_t>(cy, cx)) continue;
        for (int gi = 0; gi < g.groups; ++gi) {
          if (gi == g.main) continue;
          const int best = ownerFor(g, gi, cx, cy);
          if (best == kOwnParent) continue;
          for (int k = 0; k < 4; ++k) {
            if (g.group[k] != gi) continue;
            const cv::Point p(2 * cx + (k & 1), 2 * cy + (k >> 1));
            own.at<std::uint8_t>(p) = std::uint8_t(best);
            detached_rows[cy].push_back(p);
          }
        }
      }
  });
  // Row pointers; the Dirichlet lookup only where a coupling exists (a fixed 4-neighbour on the
  // fine level, a nonzero coupling on coarser ones): it adds exactly 0 everywhere else. Parallel
  // over coarse rows (each one gathers its two fine rows in order, so the sums do not depend on
  // the stripes). Faces and couplings of detached cells are added after, in order.
  cv::parallel_for_(cv::Range(0, c.h), [&](const cv::Range& crows) {
    for (int y = 2 * crows.start; y < std::min(f.h, 2 * crows.end); ++y) {
      const std::uint8_t* kr = f.kind.ptr<std::uint8_t>(y);
      const std::uint8_t* ku = y > 0 ? f.kind.ptr<std::uint8_t>(y - 1) : nullptr;
      const std::uint8_t* kd = y + 1 < f.h ? f.kind.ptr<std::uint8_t>(y + 1) : nullptr;
      const std::uint8_t* orow = own.ptr<std::uint8_t>(y);
      const std::uint8_t* odown = y + 1 < f.h ? own.ptr<std::uint8_t>(y + 1) : nullptr;
      const cv::Vec4f* fc = f.fine ? nullptr : f.coef.ptr<cv::Vec4f>(y);
      const float* fdp = f.fine ? nullptr : f.dpoint.ptr<float>(y);
      std::uint8_t* ckr = c.kind.ptr<std::uint8_t>(y / 2);
      cv::Vec4f* cc = c.coef.ptr<cv::Vec4f>(y / 2);
      float* cdp = c.dpoint.ptr<float>(y / 2);
      for (int x = 0; x < f.w; ++x) {
        const std::uint8_t k = kr[x];
        if (k == kOutside) continue;
        const int cx = x / 2;
        std::uint8_t& ck = ckr[cx];
        // free if any child is free, else fixed if any child is fixed
        if (k == kFree) ck = kFree;
        else if (ck == kOutside) ck = kFixed;
        if (k != kFree) continue;
        cv::Vec4f& w = cc[cx];
        // the east face (the west child's is internal); faces between two free cells
        if ((x & 1) && x + 1 < f.w && kr[x + 1] == kFree && !orow[x] && !orow[x + 1])
          w[0] += kCoarseScale * (f.fine ? 1.f : fc[x][0]);
        if ((y & 1) && kd && kd[x] == kFree && !orow[x] && !odown[x]) w[1] += kCoarseScale * (f.fine ? 1.f : fc[x][1]);
        if (orow[x]) continue;
        const bool coupled = f.fine ? ((ku && ku[x] == kFixed) || (kd && kd[x] == kFixed) ||
                                       (x > 0 && kr[x - 1] == kFixed) || (x + 1 < f.w && kr[x + 1] == kFixed))
                                    : (fc[x][3] != 0.f || fdp[x] != 0.f);
        if (!coupled) continue;
        const auto [dw, dp] = coarseDirichlet(f, x, y);
        w[3] += dw;
        cdp[cx] += dp;
      }
    }
  });
  // Detached cells: their Dirichlet couplings go to their owner, their faces across block
  // boundaries join the face between the two owners (dropped where the owners are not
  // 4-adjacent, internal where they are the same cell).
  auto ownerOf = [&](int x, int y) {
    const int d = own.at<std::uint8_t>(y, x);
    return cv::Point(x / 2 + kOwnDx[d], y / 2 + kOwnDy[d]);
  };
  for (const auto& row : detached_rows)
    for (const cv::Point p : row) {
      if (own.at<std::uint8_t>(p) == kOwnNone) continue;
      const cv::Point a = ownerOf(p.x, p.y);
      const auto [dw, dp] = coarseDirichlet(f, p.x, p.y);
      c.coef.at<cv::Vec4f>(a)[3] += dw;
      c.dpoint.at<float>(a) += dp;
      for (int d = kOwnW; d <= kOwnS; ++d) {
        const int nx = p.x + kOwnDx[d], ny = p.y + kOwnDy[d];
        if (nx / 2 == p.x / 2 && ny / 2 == p.y / 2) continue;  // inside the block: same group
        const float fw = faceTo(f, p.x, p.y, d);
        if (fw <= 0.f) continue;
        // a face between two detached cells is added once, from the first in raster order
        if (own.at<std::uint8_t>(ny, nx) != kOwnParent && (ny < p.y || (ny == p.y && nx < p.x))) continue;
        const cv::Point b = ownerOf(nx, ny);
        if (std::abs(a.x - b.x) + std::abs(a.y - b.y) == 2 && a.x != b.x && a.y != b.y) {
          // Diagonal owners: route the face through the common neighbour that neither end was
          // detached from (the one a detached end left is across the obstacle from it).
          const cv::Point pp(p.x / 2, p.y / 2), pg(nx / 2, ny / 2);
          const bool g_moved = own.at<std::uint8_t>(ny, nx) != kOwnParent;
          bool routed = false;
          for (const cv::Point via : {cv::Point(a.x, b.y), cv::Point(b.x, a.y)}) {
            if (via == pp || (g_moved && via == pg) || c.kind.at<std::uint8_t>(via) != kFree) continue;
            coarseFaceRef(c, a.x, a.y, via.x, via.y) += kCoarseScale * fw;
            coarseFaceRef(c, via.x, via.y, b.x, b.y) += kCoarseScale * fw;
            routed = true;
            break;
          }
          if (routed) continue;
        }
        if (std::abs(a.x - b.x) + std::abs(a.y - b.y) != 1) {
          if (dropped) {
            dropped->push_back(a);
            dropped->push_back(b);
          }
          continue;
        }
        coarseFaceRef(c, a.x, a.y, b.x, b.y) += kCoarseScale * fw;
      }
    }
  std::atomic<int> unknowns{0};
  cv::parallel_for_(cv::Range(0, c.h), [&](const cv::Range& rows) {
    int nu = 0;
    for (int y = rows.start; y < rows.end; ++y) {
      cv::Vec4f* row = c.coef.ptr<cv::Vec4f>(y);
      const cv::Vec4f* above = y > 0 ? c.coef.ptr<cv::Vec4f>(y - 1) : nullptr;
      const std::uint8_t* kr = c.kind.ptr<std::uint8_t>(y);
      const float* dp = c.dpoint.ptr<float>(y);
      for (int x = 0; x < c.w; ++x) {
        if (kr[x] != kFree) continue;
        ++nu;
        cv::Vec4f& w = row[x];
        const float wW = x > 0 ? row[x - 1][0] : 0.f;
        const float wN = above ? above[x][1] : 0.f;
        w[2] = w[0] + w[1] + wW + wN + w[3] + dp[x];
      }
    }
    unknowns += nu;
  });
  c.unknowns = unknowns;
  // Transfer bytes of the fine cells: which cells of each one's bilinear stencil take part.
  // A side cell counts if the cell owning the fine cell reaches it through a nonzero coarse face
  // (or it is fixed); the diagonal if a counted side reaches it; a detached cell drops its
  // parent and keeps its owner (a side of its stencil) and the diagonal next to the owner.
  // link: per free coarse cell, bit d - 1 = it reaches its neighbour in direction d (kOwnW..kOwnS)
  // through a nonzero face, or that neighbour is fixed (a Dirichlet cell the correction goes to 0 at).
  cv::Mat link(c.h, c.w, CV_8UC1);
  cv::parallel_for_(cv::Range(0, c.h), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      std::uint8_t* l = link.ptr<std::uint8_t>(y);
      const std::uint8_t* k = c.kind.ptr<std::uint8_t>(y);
      const std::uint8_t* ku = y > 0 ? c.kind.ptr<std::uint8_t>(y - 1) : nullptr;
      const std::uint8_t* kd = y + 1 < c.h ? c.kind.ptr<std::uint8_t>(y + 1) : nullptr;
      const cv::Vec4f* w = c.coef.ptr<cv::Vec4f>(y);
      const cv::Vec4f* wu = y > 0 ? c.coef.ptr<cv::Vec4f>(y - 1) : nullptr;
      // the neighbour fixed, or free with a nonzero face (faces are 0 unless both are free)
      auto to = [](std::uint8_t kn, float face) { return kn == kFixed || face > 0.f; };
      for (int x = 0; x < c.w; ++x) {
        if (k[x] != kFree) {
          l[x] = 0;
          continue;
        }
        std::uint8_t bits = 0;
        if (x > 0 && to(k[x - 1], w[x - 1][0])) bits |= 1u << (kOwnW - 1);
        if (x + 1 < c.w && to(k[x + 1], w[x][0])) bits |= 1u << (kOwnE - 1);
        if (ku && to(ku[x], wu[x][1])) bits |= 1u << (kOwnN - 1);
        if (kd && to(kd[x], w[x][1])) bits |= 1u << (kOwnS - 1);
        l[x] = bits;
      }
    }
  });
  auto linkTo = [](std::uint8_t bits, int d) { return (bits >> (d - 1)) & 1u; };
  cv::Mat t(f.h, f.w, CV_8UC1);
  std::vector<std::vector<cv::Point>> omitting_rows(f.h);  // free cells leaving a free coarse cell out
  cv::parallel_for_(cv::Range(0, f.h), [&](const cv::Range& rows) {
    for (int fy = rows.start; fy < rows.end; ++fy) {
      const std::uint8_t* kind = f.kind.ptr<std::uint8_t>(fy);
      const std::uint8_t* orow = own.ptr<std::uint8_t>(fy);
      std::uint8_t* out = t.ptr<std::uint8_t>(fy);
      const int py = fy >> 1, sy = (fy & 1) ? py + 1 : py - 1;
      const bool sy_in = sy >= 0 && sy < c.h;
      const int dy = (fy & 1) ? kOwnS : kOwnN;
      const std::uint8_t* lp = link.ptr<std::uint8_t>(py);
      const std::uint8_t* ls = sy_in ? link.ptr<std::uint8_t>(sy) : nullptr;
      const std::uint8_t* kp = c.kind.ptr<std::uint8_t>(py);
      const std::uint8_t* ks = sy_in ? c.kind.ptr<std::uint8_t>(sy) : nullptr;
      for (int fx = 0; fx < f.w; ++fx) {
        std::uint8_t bits = kind[fx];
        if (kind[fx] == kFree) {
          const int px = fx >> 1, sx = (fx & 1) ? px + 1 : px - 1;
          const bool sx_in = sx >= 0 && sx < c.w;
          const int dx = (fx & 1) ? kOwnE : kOwnW;
          const int d = orow[fx];
          bool ax = false, ay = false, axy = false, excluded = d != kOwnParent;
          if (d == kOwnParent) {
            ax = linkTo(lp[px], dx);
            ay = linkTo(lp[px], dy);
            axy = sx_in && sy_in && ks[sx] != kOutside && ((ax && linkTo(lp[sx], dy)) || (ay && linkTo(ls[px], dx)));
          } else if (d == kOwnW || d == kOwnE) {  // owner: the x side
            ax = true;
            axy = sy_in && linkTo(lp[sx], dy);
          } else if (d != kOwnNone) {  // owner: the y side
            ay = true;
            axy = sx_in && linkTo(ls[px], dx);
          }  // kOwnNone: no stencil at all: no correction, its residual goes nowhere
          bits = std::uint8_t(bits | (excluded ? kTransferDetached : 0) | (ax ? kTransferX : 0) |
                              (ay ? kTransferY : 0) | (axy ? kTransferXY : 0));
          const bool omits = excluded || (sx_in && !ax && kp[sx] == kFree) || (sy_in && !ay && ks[px] == kFree) ||
                             (sx_in && sy_in && !axy && ks[sx] == kFree);
          if (omits) omitting_rows[fy].emplace_back(fx, fy);
        }
        out[fx] = bits;
      }
    }
  });
  // Coarse cells whose restriction must skip a fine cell of its 4x4 window (one whose stencil
  // leaves this cell out): kTransferMasked.
  c.transfer = c.kind.clone();
  for (const auto& row : omitting_rows)
    for (const cv::Point p : row) {
      const std::uint8_t b = t.at<std::uint8_t>(p);
      const int px = p.x >> 1, py = p.y >> 1, sx = (p.x & 1) ? px + 1 : px - 1, sy = (p.y & 1) ? py + 1 : py - 1;
      const int cxs[4] = {px, sx, px, sx}, cys[4] = {py, py, sy, sy};
      for (int slot = 0; slot < 4; ++slot) {
        const int cx = cxs[slot], cy = cys[slot];
        if (kindAt(c, cx, cy) != kFree || inStencil(b, slot == 0 || slot == 2, slot < 2)) continue;
        c.transfer.at<std::uint8_t>(cy, cx) |= kTransferMasked;
      }
    }
  if (fine_transfer) *fine_transfer = t;
  return c;
}

namespace {

// Coarse cells of components (connected through nonzero faces) with no Dirichlet coupling
// among those holding one of `starts`, as a mask (empty when there are none). The fine level
// never has one (prepare pins them) and merging 2x2 blocks cannot make one; moving detached
// groups can, where a dropped face was a component's only link. Each search stops at the first
// coupled cell it reaches (Dirichlet points are everywhere in a usual problem).
cv::Mat floatingCells(const Level& c, const std::vector<cv::Point>& starts) {
  cv::Mat mask;
  std::unordered_set<int> seen_all;
  for (const cv::Point s0 : starts) {
    if (kindAt(c, s0.x, s0.y) != kFree || seen_all.count(s0.y * c.w + s0.x)) continue;
    std::unordered_set<int> seen{s0.y * c.w + s0.x};
    std::vector<cv::Point> stack{s0}, visited;
    bool coupled = false;
    while (!stack.empty() && !coupled) {
      const cv::Point q = stack.back();
      stack.pop_back();
      visited.push_back(q);
      const cv::Vec4f& k = c.coef.at<cv::Vec4f>(q);
      if (k[3] + c.dpoint.at<float>(q) > 0.f) coupled = true;
      for (int d = kOwnW; d <= kOwnS; ++d) {
        const int nx = q.x + kOwnDx[d], ny = q.y + kOwnDy[d];
        if (coarseFace(c, q.x, q.y, nx, ny) <= 0.f || !seen.insert(ny * c.w + nx).second) continue;
        stack.emplace_back(nx, ny);
      }
    }
    if (coupled) continue;
    if (mask.empty()) mask = cv::Mat::zeros(c.h, c.w, CV_8UC1);
    for (const cv::Point q : visited) {
      mask.at<std::uint8_t>(q) = 1;
      seen_all.insert(q.y * c.w + q.x);
    }
  }
  return mask;
}

}  // namespace

Level coarsen(const Level& f, cv::Mat* fine_transfer) {
  // Only a dropped face (between owners that are not 4-adjacent) can cut a component off its
  // Dirichlet couplings. Blocks near a floating component keep their groups together; after a
  // few rounds, all do.
  cv::Mat keep;
  for (int round = 0;; ++round) {
    std::vector<cv::Point> dropped;  // the owners at both ends of each dropped face
    Level c = coarsenWith(f, keep, fine_transfer, &dropped);
    if (dropped.empty()) return c;
    const cv::Mat floating = floatingCells(c, dropped);
    if (floating.empty()) return c;
    if (round == 3) return coarsenWith(f, cv::Mat(c.h, c.w, CV_8UC1, cv::Scalar(1)), fine_transfer, nullptr);
    cv::Mat grown;
    cv::dilate(floating, grown, cv::Mat::ones(5, 5, CV_8UC1));
    if (keep.empty()) keep = grown;
    else cv::bitwise_or(keep, grown, keep);
  }
}

std::vector<Level> buildLevels(const cv::Mat& kind, int coarsest_cells) {
  std::vector<Level> levels;
  levels.push_back(fineLevel(kind));
  while (levels.back().cells() > std::size_t(coarsest_cells) && (levels.back().w > 1 || levels.back().h > 1)) {
    cv::Mat t;
    Level c = coarsen(levels.back(), &t);
    cv::bitwise_or(levels.back().transfer, t, levels.back().transfer);
    levels.push_back(std::move(c));
  }
  return levels;
}

// ---- coarsest-level direct solver ----------------------------------------------------
struct CoarseSolver::Impl {
  std::vector<int> index;  // cell -> unknown index or -1
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  int n = 0;
};

// Assembles the operator of `L` on its free cells: off-diagonals to free neighbours, the
// diagonal as the kernels use it (fine: in-domain neighbour count; coarse: coef[2]).
static Eigen::SparseMatrix<double> assemble(const Level& L, std::vector<int>& index) {
  index.assign(L.cells(), -1);
  int n = 0;
  for (int y = 0; y < L.h; ++y)
    for (int x = 0; x < L.w; ++x)
      if (L.kind.at<std::uint8_t>(y, x) == kFree) index[std::size_t(y) * L.w + x] = n++;
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(std::size_t(n) * 5);
  auto idx = [&](int x, int y) { return index[std::size_t(y) * L.w + x]; };
  for (int y = 0; y < L.h; ++y)
    for (int x = 0; x < L.w; ++x) {
      const int i = idx(x, y);
      if (i < 0) continue;
      if (x + 1 < L.w && idx(x + 1, y) >= 0) t.emplace_back(i, idx(x + 1, y), -double(freeFaceE(L, x, y)));
      if (y + 1 < L.h && idx(x, y + 1) >= 0) t.emplace_back(i, idx(x, y + 1), -double(freeFaceS(L, x, y)));
      if (x > 0 && idx(x - 1, y) >= 0) t.emplace_back(i, idx(x - 1, y), -double(freeFaceE(L, x - 1, y)));
      if (y > 0 && idx(x, y - 1) >= 0) t.emplace_back(i, idx(x, y - 1), -double(freeFaceS(L, x, y - 1)));
      double diag;
      if (L.fine) {
        const std::uint8_t c = L.code.at<std::uint8_t>(y, x);
        diag = double((c & kN ? 1 : 0) + (c & kS ? 1 : 0) + (c & kW ? 1 : 0) + (c & kE ? 1 : 0));
      } else {
        diag = L.coef.at<cv::Vec4f>(y, x)[2];
      }
      t.emplace_back(i, i, diag);
    }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

CoarseSolver::CoarseSolver(const Level& level) : impl_(std::make_unique<Impl>()) {
  Eigen::SparseMatrix<double> A = assemble(level, impl_->index);
  impl_->n = int(A.rows());
  if (impl_->n == 0) return;
  impl_->ldlt.compute(A);
  RETEX_CHECK(impl_->ldlt.info() == Eigen::Success, "multigrid: coarsest-level factorization failed ({} unknowns)",
              impl_->n);
}

CoarseSolver::~CoarseSolver() = default;

void CoarseSolver::solve(const float* b, float* x) const {
  const std::size_t cells = impl_->index.size();
  if (impl_->n == 0) {
    std::fill(x, x + cells, 0.f);
    return;
  }
  Eigen::VectorXd rhs(impl_->n);
  for (std::size_t c = 0; c < cells; ++c)
    if (impl_->index[c] >= 0) rhs[impl_->index[c]] = b[c];
  Eigen::VectorXd sol = impl_->ldlt.solve(rhs);
  for (std::size_t c = 0; c < cells; ++c) x[c] = impl_->index[c] >= 0 ? float(sol[impl_->index[c]]) : 0.f;
}

// ---- bytes model ---------------------------------------------------------------------
// Each array a kernel touches counts once per launch (rows of neighbours stay in cache).
static double opBytes(const Level& L) { return L.fine ? 1.0 : 12.0; }  // code byte or the three coef planes
// op, x read, b read, x written (cache lines hold both colours: the whole array moves)
double smoothBytes(const Level& L, bool zg) { return double(L.cells()) * (opBytes(L) + (zg ? 0 : 4) + 4 + 4); }
double sweepBytes(const Level& L, bool zg) { return smoothBytes(L, zg); }  // one pass: each array read once, one write
// op, b, the old iterate (not with zero_guess) read, the result written; with the prolongation
// also the transfer byte and the coarse correction; with dots r_old
double smoothPassBytes(const Level& L, const Level* coarse, const SmoothPass& pass, bool dots) {
  double b = double(L.cells()) * (opBytes(L) + 4 + 4 + (pass.zero_guess ? 0 : 4) + (pass.prolong ? 1 : 0) + (dots ? 4 : 0));
  if (pass.prolong && coarse) b += 4.0 * double(coarse->cells());
  return b;
}

std::vector<SmoothPass> smoothPasses(int sweeps, bool zero_guess, bool prolong) {
  std::vector<SmoothPass> passes;
  for (int done = 0; done < sweeps;) {
    SmoothPass p;
    p.sweeps = std::min(kMaxPassSweeps, sweeps - done);
    p.zero_guess = zero_guess && done == 0;
    p.prolong = prolong && done == 0;
    passes.push_back(p);
    done += p.sweeps;
  }
  return passes;
}
// op, x, b, transfer byte read, scaled residual written
double residualBytes(const Level& L) { return double(L.cells()) * (opBytes(L) + 4 + 4 + 1 + 4); }
// op, x, b, transfer byte of the fine level read; the coarse kind read and b written
double residualRestrictBytes(const Level& f, const Level& c) {
  return double(f.cells()) * (opBytes(f) + 4 + 4 + 1) + double(c.cells()) * (1 + 4);
}
double restrictBytes(const Level& f, const Level& c) { return double(f.cells()) * 4 + double(c.cells()) * (1 + 4); }
double prolongBytes(const Level& f, const Level& c) { return double(f.cells()) * (1 + 4 + 4) + double(c.cells()) * 4; }
// code, x (hi + lo when mixed), b read; r written (its row norms leave from cache)
double outerResidualBytes(const Level& f, bool mixed) { return double(f.cells()) * (1 + 4 + (mixed ? 4 : 0) + 4 + 4); }
// code, z, p, r read; p' written
double outerDirectionBytes(const Level& f) { return double(f.cells()) * 17; }
// code, p read; x read and written; recursive: r_old read, r written
double outerUpdateBytes(const Level& f, bool mixed, bool recursive) {
  return double(f.cells()) * (1 + 4 + (mixed ? 16 : 8) + (recursive ? 8 : 0));
}

double residualDouble(const Prepared& p, const cv::Mat& x, cv::Mat* r) {
  const int w = p.kind.cols, h = p.kind.rows;
  if (r) *r = cv::Mat::zeros(p.kind.size(), CV_64FC1);
  double sum = 0;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* k = p.kind.ptr<std::uint8_t>(y);
    const double* xr = x.ptr<double>(y);
    for (int xx = 0; xx < w; ++xx) {
      if (k[xx] != kFree) continue;
      double ax = 0;
      auto nb = [&](int qx, int qy) {
        if (qx < 0 || qy < 0 || qx >= w || qy >= h || p.kind.at<std::uint8_t>(qy, qx) == kOutside) return;
        ax += xr[xx] - x.at<double>(qy, qx);
      };
      nb(xx, y - 1);
      nb(xx, y + 1);
      nb(xx - 1, y);
      nb(xx + 1, y);
      const double res = double(p.rhs.at<float>(y, xx)) - ax;
      if (r) r->at<double>(y, xx) = res;
      sum += res * res;
    }
  }
  return std::sqrt(sum);
}

cv::Mat finishSolution(const Prepared& p, const cv::Mat& x) {
  cv::Mat out;
  x.convertTo(out, CV_32FC1);
  out.setTo(std::numeric_limits<float>::quiet_NaN(), p.kind == kOutside);
  return out;
}

cv::Mat finishSolutionDouble(const Prepared& p, const cv::Mat& x) {
  cv::Mat out;
  x.convertTo(out, CV_64FC1);
  out.setTo(std::numeric_limits<double>::quiet_NaN(), p.kind == kOutside);
  return out;
}

}  // namespace detail

namespace {

// The linear system on the free pixels: A (the masked 5-point operator) and b (rhs plus the
// couplings to Dirichlet neighbours).
struct System {
  detail::Prepared p;
  std::vector<int> index;
  Eigen::SparseMatrix<double> A;
  Eigen::VectorXd b;
};

System buildSystem(const PoissonProblem& problem) {
  using namespace detail;
  System S;
  S.p = prepare(problem);
  const Prepared& p = S.p;
  Level L = fineLevel(p.kind);
  S.A = assemble(L, S.index);
  S.b.resize(S.A.rows());
  const int w = L.w, h = L.h;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int i = S.index[std::size_t(y) * w + x];
      if (i < 0) continue;
      double v = p.rhs.at<float>(y, x);
      auto nb = [&](int qx, int qy) {
        if (qx < 0 || qy < 0 || qx >= w || qy >= h) return;
        if (p.kind.at<std::uint8_t>(qy, qx) == kFixed) v += p.value.at<float>(qy, qx);
      };
      nb(x, y - 1);
      nb(x, y + 1);
      nb(x - 1, y);
      nb(x + 1, y);
      S.b[i] = v;
    }
  return S;
}

cv::Mat scatter(const System& S, const Eigen::VectorXd& sol) {
  cv::Mat xd;
  S.p.value.convertTo(xd, CV_64FC1);
  const int w = S.p.kind.cols;
  for (int y = 0; y < S.p.kind.rows; ++y)
    for (int x = 0; x < w; ++x)
      if (int i = S.index[std::size_t(y) * w + x]; i >= 0) xd.at<double>(y, x) = sol[i];
  return detail::finishSolution(S.p, xd);
}

}  // namespace

cv::Mat solvePoissonDirect(const PoissonProblem& problem) {
  System S = buildSystem(problem);
  if (S.A.rows() == 0) return scatter(S, Eigen::VectorXd());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(S.A);
  RETEX_CHECK(ldlt.info() == Eigen::Success, "direct Poisson solve: factorization failed");
  return scatter(S, ldlt.solve(S.b));
}

cv::Mat solvePoissonEigenCG(const PoissonProblem& problem, double tolerance, EigenCGReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  System S = buildSystem(problem);
  EigenCGReport rep;
  Eigen::VectorXd sol = Eigen::VectorXd::Zero(S.A.rows());
  if (S.A.rows() > 0) {
    const auto t1 = std::chrono::steady_clock::now();
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper,
                             Eigen::IncompleteCholesky<double>>
        cg;
    cg.setTolerance(tolerance);
    cg.setMaxIterations(100000);
    cg.compute(S.A);
    const auto t2 = std::chrono::steady_clock::now();
    sol = cg.solve(S.b);
    const auto t3 = std::chrono::steady_clock::now();
    rep.iterations = int(cg.iterations());
    rep.error = cg.error();
    rep.assemble_seconds = std::chrono::duration<double>(t1 - t0).count();
    rep.setup_seconds = std::chrono::duration<double>(t2 - t1).count();
    rep.solve_seconds = std::chrono::duration<double>(t3 - t2).count();
  }
  if (report) *report = rep;
  return scatter(S, sol);
}

double relativeResidual(const PoissonProblem& problem, const cv::Mat& x, const cv::Mat& x0) {
  using namespace detail;
  Prepared p = prepare(problem);
  auto toDouble = [&](const cv::Mat& m) {
    cv::Mat d;
    if (m.empty())
      d = cv::Mat::zeros(p.kind.size(), CV_64FC1);
    else {
      RETEX_CHECK_ARG(m.size() == p.kind.size() && m.channels() == 1, "x", "relativeResidual: x must be {}x{} single-channel",
                      p.kind.cols, p.kind.rows);
      m.convertTo(d, CV_64FC1);
    }
    d.setTo(0, p.kind == kOutside);
    // Dirichlet pixels hold their values whatever x says.
    cv::Mat v;
    p.value.convertTo(v, CV_64FC1);
    v.copyTo(d, p.kind == kFixed);
    return d;
  };
  const double num = residualDouble(p, toDouble(x));
  const double den = residualDouble(p, toDouble(x0));
  if (num == 0) return 0.0;
  if (den == 0) return std::numeric_limits<double>::infinity();
  return num / den;
}

}  // namespace retex::solve
