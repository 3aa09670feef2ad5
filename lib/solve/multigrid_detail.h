#pragma once
// Internals shared by the OpenCL wrapper (multigrid.cpp), the C++ twin (multigrid_ref.cpp)
// and the kernel-vs-twin tests: the level hierarchy, the coarsest-level direct solver and
// the twin of every kernel of kernels/solve/multigrid.cl (same operations in the same order).
#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "solve/multigrid.h"

namespace retex::solve::detail {

// Finest-level cell code (one byte): which 4-neighbours are in the domain, whether the cell
// itself is an unknown, and (bits 5-7, unknowns only) how many in-domain neighbours it has (the
// diagonal, so the smoother needs no popcount). Fixed and outside cells are 0; fixed neighbours
// are in-domain neighbours (they hold their value in x and 0 in a correction).
constexpr std::uint8_t kN = 1, kS = 2, kW = 4, kE = 8, kUnknown = 16;
constexpr int kCountShift = 5;
// Cell kinds of the prepared problem.
constexpr std::uint8_t kOutside = 0, kFree = 1, kFixed = 2;

// Weight of a coarse face = kCoarseScale * (sum of the fine face weights crossing it). 1/2 is the
// finite-volume scaling of the 2D graph Laplacian under 2x2 coarsening (the face has two fine
// edges, the cell centres are twice as far apart).
constexpr float kCoarseScale = 0.5f;

// The problem after checks and pinning.
struct Prepared {
  cv::Mat kind;   // CV_8UC1: kOutside / kFree / kFixed (pinned pixels are kFixed)
  cv::Mat rhs;    // CV_32FC1 (0 where empty)
  cv::Mat value;  // CV_32FC1 Dirichlet values and initial guess (0 where empty)
  int unknowns = 0, pinned = 0;
};
// with_values = false leaves rhs and value empty (the device solver writes them into its
// buffers itself, maskValues).
Prepared prepare(const PoissonProblem& problem, bool with_values = true);
// Row y of the prepared rhs / value: rhs at free cells (0 elsewhere), value in the domain (0 outside).
void maskValues(const PoissonProblem& problem, const cv::Mat& kind, int y, float* rhs_row, float* value_row);

// One grid level. Every level has a kind mask (kOutside / kFree / kFixed); a coarse cell is
// fixed if any child is fixed, else free if any child is free. Level 0 (fine) stores the cell
// code; coarser levels store float4 coefficients (wE, wS, diag, 0): the weight of the east /
// south face (kCoarseScale x the fine face weights crossing it; faces between two in-domain
// cells) and the diagonal (sum of the four face weights, 0 at cells that are not free).
// Corrections are 0 at fixed cells, so a face to a fixed neighbour is a Dirichlet coupling.
struct Level {
  int w = 0, h = 0;
  bool fine = false;
  cv::Mat code;     // CV_8UC1 (fine only)
  cv::Mat coef;     // CV_32FC4 (coarse only)
  cv::Mat kind;     // CV_8UC1: kOutside / kFree / kFixed
  cv::Mat dpoint;   // CV_32FC1 (coarse only, host side): the point-like part of the Dirichlet coupling
  cv::Mat transfer; // CV_8UC1 transfer bytes (kind | kTransfer* bits; see below)
  int unknowns = 0;
  std::size_t cells() const { return std::size_t(w) * std::size_t(h); }
};
// The device form of a coarse level's operator: the planes wE, wS, diag of `coef` and the
// reciprocal diagonal stacked (CV_32FC1, 4h x w; the host-only fourth component of `coef`
// stays on the host). Smoothers multiply by the reciprocal (0 where the diagonal is 0).
cv::Mat coarsePlanes(const Level& level);
inline float inverseDiagonal(float diag) { return diag > 0.f ? 1.f / diag : 0.f; }
cv::Size coarseSize(cv::Size fine);  // ((w + 1) / 2, (h + 1) / 2)
Level fineLevel(const cv::Mat& kind);
// Coarsening by 2x2 blocks that follows the domain's connectivity: the free children of a block
// that are not connected inside it (a thin obstacle or a narrow gap crosses the block) are not
// merged into one coarse unknown. The largest connected group stays with the block's cell; each
// other group joins the 4-neighbouring block it is connected to (on its side of the obstacle):
// its faces and Dirichlet couplings go to that cell and its correction comes from it. Writes
// the fine level's transfer bits (relative to the returned level) to *fine_transfer.
Level coarsen(const Level& fine, cv::Mat* fine_transfer = nullptr);
std::vector<Level> buildLevels(const cv::Mat& kind, int coarsest_cells);

// Sparse Cholesky of one level's operator (the coarsest), factorized once.
class CoarseSolver {
 public:
  explicit CoarseSolver(const Level& level);
  ~CoarseSolver();
  // x = A^-1 b on the unknown cells, 0 elsewhere; b and x hold level.cells() floats.
  void solve(const float* b, float* x) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- twins of the kernels (float32) -------------------------------------------------
// One red (color 0: (x + y) even) or black (color 1) Gauss-Seidel half-sweep, in place.
// zero_guess (color 0 only): x is taken as 0 and every cell not updated is written 0.
void smoothRef(const Level& level, cv::Mat& x, const cv::Mat& b, int color, bool zero_guess);
// r = b - A x at unknowns, 0 elsewhere.
void residualRef(const Level& level, const cv::Mat& x, const cv::Mat& b, cv::Mat& r);
// The restriction in two steps (as on the device): each free fine cell's residual divided by
// its prolongation normalization (transferNorm of its transfer byte), then the 4x4 tensor
// stencil (1 3 3 1) x (1 3 3 1) gathered at every free coarse cell, each fine cell counted only
// where its stencil holds that cell (inStencil).
cv::Mat restrictScaleRef(const Level& fine, const Level& coarse, const cv::Mat& r);
// Transfer byte of each cell (Level::transfer, built by buildLevels): bits 0-1 its kind;
// relative to the next coarser level: bit 3 (kTransferDetached) = its correction does not come
// from its parent (a detached group), bits 4 / 5 / 6 = the side cells (x side, y side, diagonal)
// of its bilinear stencil take part (in the domain and connected to the cell's owner);
// relative to the next finer level: bit 2 (kTransferMasked) = some fine cell of this cell's
// 4x4 restriction window leaves this cell out of its stencil (the restriction masks it).
constexpr std::uint8_t kTransferMasked = 4, kTransferDetached = 8, kTransferX = 16, kTransferY = 32,
                       kTransferXY = 64;
// Whether a fine cell with transfer byte t has the coarse cell in its stencil slot: the parent
// (parent column and row), the x side (side column, parent row), the y side, or the diagonal.
inline bool inStencil(std::uint8_t t, bool parent_col, bool parent_row) {
  if (parent_col && parent_row) return !(t & kTransferDetached);
  if (parent_row) return t & kTransferX;
  if (parent_col) return t & kTransferY;
  return t & kTransferXY;
}
// The bilinear weight total of a fine cell's stencil: 9 (parent) + 3 + 3 + 1 over its slots; 1
// for a cell with an empty stencil (a group without a coarse cell: nothing is added or restricted).
inline int transferNorm(std::uint8_t t) {
  return std::max(1, ((t & kTransferDetached) ? 0 : 9) + ((t & kTransferX) ? 3 : 0) + ((t & kTransferY) ? 3 : 0) +
                         ((t & kTransferXY) ? 1 : 0));
}
// bc = R r (full weighting, R = P^T), 0 at coarse cells that are not free.
void restrictRef(const Level& fine, const Level& coarse, const cv::Mat& r, cv::Mat& bc);
// xf += P ec at the fine unknowns (bilinear over the stencil cells its transfer byte keeps, renormalized).
void prolongRef(const Level& fine, const Level& coarse, const cv::Mat& ec, cv::Mat& xf);

// The per-cell kernels run one work-item per row segment of kSegment cells (kernels/solve/
// multigrid.cl): launch them over rowRange(w, h) with kSegment as their last argument.
constexpr int kSegment = 128;
inline cl::Range rowRange(int w, int h) {
  return {std::size_t((w + kSegment - 1) / kSegment), std::size_t(h)};
}

// mg_smooth_rows_* (smoothing passes): one work-item per band of passBand(h) rows; each pass
// runs up to kMaxPassSweeps red-black sweeps (after the prolongation, in a post-smoothing pass),
// with a ring of 3 rows per intermediate stage and band in a scratch buffer.
constexpr int kBand = 16;  // rows per band of the outer-loop kernels
constexpr int kMaxPassSweeps = 2;
inline std::size_t bands(int h, int band = kBand) { return std::size_t((h + band - 1) / band); }
inline int passBand(int h) { return std::max(16, std::min(64, h / 8)); }
// scratch floats of one pass of `sweeps` sweeps (+ the prolongation stage) on a w x h level
inline std::size_t passRingFloats(int w, int h, int band, int sweeps, bool prolong) {
  return bands(h, band) * 3 * std::size_t(2 * sweeps + (prolong ? 1 : 0) - 1) * std::size_t(w);
}
// mg_residual_restrict_*: 4 fine rows (of width fw) per band of coarse rows (ch rows in all)
inline std::size_t restrictRingFloats(int fw, int ch, int band) { return bands(ch, band) * 4 * std::size_t(fw); }
struct SmoothPass {
  int sweeps = 1;           // red-black sweeps in the pass (1..kMaxPassSweeps)
  bool zero_guess = false;  // the first half-sweep starts from 0
  bool prolong = false;     // stage 0 adds the prolonged coarse correction
};
// How `sweeps` sweeps of one level split into passes (shared by the device and the twin's bytes).
std::vector<SmoothPass> smoothPasses(int sweeps, bool zero_guess, bool prolong);

// Modelled device bytes of each kernel on a level of `cells` cells (docs/kernels.md). A
// zero-guess sweep does not read the old iterate.
double smoothBytes(const Level& level, bool zero_guess = false);  // one half-sweep
double sweepBytes(const Level& level, bool zero_guess = false);   // one red-black sweep in one pass
// one smoothing pass (coarse: the level below, for the prolongation's reads); dots: + r_old
double smoothPassBytes(const Level& level, const Level* coarse, const SmoothPass& pass, bool dots);
double residualBytes(const Level& level);  // residual of a level into the scratch
double restrictBytes(const Level& fine, const Level& coarse);
double residualRestrictBytes(const Level& fine, const Level& coarse);  // the fused pass
double prolongBytes(const Level& fine, const Level& coarse);
double outerResidualBytes(const Level& fine, bool mixed);  // mg_outer_residual (its norm included)
double outerDirectionBytes(const Level& fine);             // mg_cg_direction (p', its two dot products)
// mg_cg_update: x += alpha p (float-float when mixed); recursive: also r = r_old - alpha A p and its norm
double outerUpdateBytes(const Level& fine, bool mixed, bool recursive);

// Whether cycle number `done + 1` (1-based) updates the residual recursively (r -= alpha A p)
// instead of evaluating b - A x: only with krylov, never on every true_residual_every-th cycle
// nor on the last allowed one. Shared by the device solver and the twin.
inline bool recursiveResidual(const MultigridOptions& o, int done) {
  const int c = done + 1;
  return o.krylov && o.true_residual_every > 1 && c % o.true_residual_every != 0 && c < o.max_cycles;
}

// The cycle recursion shared by the device solver and the twin: level l holds a correction
// e_l and a right-hand side b_l (level 0: the outer residual).
struct CycleOps {
  virtual ~CycleOps() = default;
  virtual void smooth(int l, int color, bool zero_guess) = 0;  // one half-sweep of e_l
  // One red then black sweep (the device fuses it into one pass).
  virtual void sweep(int l, bool zero_guess) {
    smooth(l, 0, zero_guess);
    smooth(l, 1, false);
  }
  // `sweeps` (>= 1) sweeps of e_l before the coarse correction (the device runs them in
  // passes of several sweeps each)
  virtual void presmooth(int l, int sweeps, bool zero_guess) {
    for (int s = 0; s < sweeps; ++s) sweep(l, zero_guess && s == 0);
  }
  // e_l += P e_{l+1}, then `sweeps` (>= 0) sweeps (the device fuses the prolongation into the
  // first pass)
  virtual void postsmooth(int l, int sweeps) {
    prolong(l);
    for (int s = 0; s < sweeps; ++s) sweep(l, false);
  }
  virtual void zero(int l) = 0;                                // e_l = 0
  virtual void residualRestrict(int l) = 0;                    // b_{l+1} = R (b_l - A_l e_l)
  virtual void prolong(int l) = 0;                             // e_l += P e_{l+1}
  virtual void coarseSolve(int l) = 0;                         // e_l = A_l^-1 b_l (the last level)
};
// One cycle of `type` on level l (of `levels`), starting from e_l = 0 when zero_guess.
void cycle(CycleOps& ops, int levels, int l, bool zero_guess, MultigridOptions::Cycle type,
           const MultigridOptions& options);

// Residual b - A x of the prepared problem in double at unknowns (x: CV_64FC1, fixed cells
// hold their values), 0 elsewhere; returns the 2-norm.
double residualDouble(const Prepared& p, const cv::Mat& x, cv::Mat* r = nullptr);
// The output convention: CV_32FC1, NaN outside the domain.
cv::Mat finishSolution(const Prepared& p, const cv::Mat& x);
cv::Mat finishSolutionDouble(const Prepared& p, const cv::Mat& x);  // CV_64FC1, NaN outside

}  // namespace retex::solve::detail
