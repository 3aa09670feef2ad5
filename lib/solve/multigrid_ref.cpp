// C++ twin of kernels/solve/multigrid.cl and of the device solver's cycles. Each function
// performs the kernel's float operations in the kernel's order (compiled without FP
// contraction), so kernel and twin agree to rounding.
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "solve/multigrid_detail.h"

namespace retex::solve {
namespace detail {

namespace {

int popcount4(std::uint8_t c) { return (c & 1) + ((c >> 1) & 1) + ((c >> 2) & 1) + ((c >> 3) & 1); }
// The smoothers multiply by the reciprocal of the diagonal (as the kernels do): on the fine level
// the neighbour count's, on coarse levels the stored reciprocal plane's (inverseDiagonal).
float invCount(int n) { return n == 1 ? 1.f : n == 2 ? 0.5f : n == 3 ? 1.f / 3.f : 0.25f; }

// Sum of weight * neighbour and the diagonal of cell (x, y) (an unknown).
inline void stencil(const Level& L, const cv::Mat& v, int x, int y, float& s, float& diag) {
  s = 0.f;
  if (L.fine) {
    const std::uint8_t c = L.code.at<std::uint8_t>(y, x);
    if (c & kN) s += v.at<float>(y - 1, x);
    if (c & kS) s += v.at<float>(y + 1, x);
    if (c & kW) s += v.at<float>(y, x - 1);
    if (c & kE) s += v.at<float>(y, x + 1);
    diag = float(popcount4(c));
  } else {
    const cv::Vec4f k = L.coef.at<cv::Vec4f>(y, x);
    if (y > 0) s += L.coef.at<cv::Vec4f>(y - 1, x)[1] * v.at<float>(y - 1, x);
    if (y + 1 < L.h) s += k[1] * v.at<float>(y + 1, x);
    if (x > 0) s += L.coef.at<cv::Vec4f>(y, x - 1)[0] * v.at<float>(y, x - 1);
    if (x + 1 < L.w) s += k[0] * v.at<float>(y, x + 1);
    diag = k[2];
  }
}

inline bool isFree(const Level& L, int x, int y) { return L.kind.at<std::uint8_t>(y, x) == kFree; }

}  // namespace

void smoothRef(const Level& L, cv::Mat& v, const cv::Mat& b, int color, bool zero_guess) {
  for (int y = 0; y < L.h; ++y)
    for (int x = 0; x < L.w; ++x) {
      if (((x + y) & 1) != color || !isFree(L, x, y)) {
        if (zero_guess) v.at<float>(y, x) = 0.f;
        continue;
      }
      float s, diag;
      if (zero_guess) {
        s = 0.f;
        diag = L.fine ? float(popcount4(L.code.at<std::uint8_t>(y, x))) : L.coef.at<cv::Vec4f>(y, x)[2];
      } else {
        stencil(L, v, x, y, s, diag);
      }
      v.at<float>(y, x) = (b.at<float>(y, x) + s) * (L.fine ? invCount(int(diag)) : inverseDiagonal(diag));
    }
}

void residualRef(const Level& L, const cv::Mat& v, const cv::Mat& b, cv::Mat& r) {
  r.create(L.h, L.w, CV_32FC1);
  for (int y = 0; y < L.h; ++y)
    for (int x = 0; x < L.w; ++x) {
      if (!isFree(L, x, y)) {
        r.at<float>(y, x) = 0.f;
        continue;
      }
      float s, diag;
      stencil(L, v, x, y, s, diag);
      r.at<float>(y, x) = b.at<float>(y, x) - (diag * v.at<float>(y, x) - s);
    }
}

cv::Mat restrictScaleRef(const Level& f, const Level&, const cv::Mat& r) {
  cv::Mat sc(f.h, f.w, CV_32FC1);
  for (int fy = 0; fy < f.h; ++fy)
    for (int fx = 0; fx < f.w; ++fx) {
      if (!isFree(f, fx, fy)) {
        sc.at<float>(fy, fx) = 0.f;
        continue;
      }
      const int norm = transferNorm(f.transfer.at<std::uint8_t>(fy, fx));
      sc.at<float>(fy, fx) = r.at<float>(fy, fx) / float(norm);
    }
  return sc;
}

void restrictRef(const Level& f, const Level& c, const cv::Mat& r, cv::Mat& bc) {
  const cv::Mat sc = restrictScaleRef(f, c, r);
  bc.create(c.h, c.w, CV_32FC1);
  static const float kW1[4] = {1.f, 3.f, 3.f, 1.f};
  for (int cy = 0; cy < c.h; ++cy)
    for (int cx = 0; cx < c.w; ++cx) {
      float acc = 0.f;
      if (isFree(c, cx, cy)) {
        for (int j = 0; j < 4; ++j) {
          const int fy = 2 * cy - 1 + j;
          if (fy < 0 || fy >= f.h) continue;
          float row = 0.f;
          for (int i = 0; i < 4; ++i) {
            const int fx = 2 * cx - 1 + i;
            if (fx < 0 || fx >= f.w) continue;
            // R = P^T: a fine cell whose stencil leaves this cell out adds nothing
            const bool in = inStencil(f.transfer.at<std::uint8_t>(fy, fx), i == 1 || i == 2, j == 1 || j == 2);
            row += (in ? kW1[i] : 0.f) * sc.at<float>(fy, fx);
          }
          acc += kW1[j] * row;
        }
      }
      bc.at<float>(cy, cx) = acc;
    }
}

void prolongRef(const Level& f, const Level&, const cv::Mat& ec, cv::Mat& xf) {
  for (int fy = 0; fy < f.h; ++fy)
    for (int fx = 0; fx < f.w; ++fx) {
      if (!isFree(f, fx, fy)) continue;
      const int px = fx >> 1, py = fy >> 1;
      const int sx = (fx & 1) ? px + 1 : px - 1, sy = (fy & 1) ? py + 1 : py - 1;
      const std::uint8_t t = f.transfer.at<std::uint8_t>(fy, fx);
      const bool ap = !(t & kTransferDetached), ax = t & kTransferX, ay = t & kTransferY, axy = t & kTransferXY;
      // corrections are 0 at non-free coarse cells; out-of-grid sides read the parent with weight 0
      const float ex = ax ? ec.at<float>(py, sx) : 0.f, ey = ay ? ec.at<float>(sy, px) : 0.f,
                  exy = axy ? ec.at<float>(sy, sx) : 0.f;
      const float num = (((ap ? 9.f : 0.f) * ec.at<float>(py, px) + 3.f * ex) + 3.f * ey) + exy;
      const int norm = transferNorm(t);
      xf.at<float>(fy, fx) += num / float(norm);
    }
}

void cycle(CycleOps& ops, int levels, int l, bool zero_guess, MultigridOptions::Cycle type,
           const MultigridOptions& o) {
  if (l == levels - 1) {
    ops.coarseSolve(l);
    return;
  }
  if (o.pre_smooth == 0 && zero_guess) ops.zero(l);
  if (o.pre_smooth > 0) ops.presmooth(l, o.pre_smooth, zero_guess);
  ops.residualRestrict(l);
  cycle(ops, levels, l + 1, true, type, o);
  if (type == MultigridOptions::Cycle::F && l + 1 < levels - 1)
    cycle(ops, levels, l + 1, false, MultigridOptions::Cycle::V, o);
  ops.postsmooth(l, o.post_smooth);
}

namespace {

class HostOps : public CycleOps {
 public:
  HostOps(const std::vector<Level>& levels, const CoarseSolver& coarse) : L(levels), coarse_(coarse) {
    for (const Level& lv : L) {
      e.push_back(cv::Mat::zeros(lv.h, lv.w, CV_32FC1));
      b.push_back(cv::Mat::zeros(lv.h, lv.w, CV_32FC1));
    }
  }
  void smooth(int l, int color, bool zg) override {
    smoothRef(L[l], e[l], b[l], color, zg);
    bytes += smoothBytes(L[l], zg);
  }
  // the device's smoothing passes (for the same bytes model), computed sweep by sweep
  void presmooth(int l, int sweeps, bool zg) override {
    for (const SmoothPass& pass : smoothPasses(sweeps, zg, false)) {
      for (int s = 0; s < pass.sweeps; ++s) {
        smoothRef(L[l], e[l], b[l], 0, pass.zero_guess && s == 0);
        smoothRef(L[l], e[l], b[l], 1, false);
      }
      bytes += smoothPassBytes(L[l], nullptr, pass, false);
    }
  }
  void postsmooth(int l, int sweeps) override {
    prolongRef(L[l], L[l + 1], e[l + 1], e[l]);
    if (sweeps == 0) bytes += prolongBytes(L[l], L[l + 1]);
    const std::vector<SmoothPass> passes = smoothPasses(sweeps, false, true);
    for (std::size_t i = 0; i < passes.size(); ++i) {
      for (int s = 0; s < passes[i].sweeps; ++s) {
        smoothRef(L[l], e[l], b[l], 0, false);
        smoothRef(L[l], e[l], b[l], 1, false);
      }
      // the fine level's last pass also forms (z.r, z.rold) on the device
      const bool dots = l == 0 && dots_in_last_pass && i + 1 == passes.size();
      bytes += smoothPassBytes(L[l], &L[l + 1], passes[i], dots);
    }
  }
  void zero(int l) override { e[l].setTo(0); }
  void residualRestrict(int l) override {
    residualRef(L[l], e[l], b[l], r_);
    restrictRef(L[l], L[l + 1], r_, b[l + 1]);
    bytes += residualRestrictBytes(L[l], L[l + 1]);  // the device's fused pass
  }
  void prolong(int l) override {
    prolongRef(L[l], L[l + 1], e[l + 1], e[l]);
    bytes += prolongBytes(L[l], L[l + 1]);
  }
  void coarseSolve(int l) override {
    coarse_.solve(b[l].ptr<float>(), e[l].ptr<float>());
    bytes += 8.0 * double(L[l].cells());
  }
  const std::vector<Level>& L;
  const CoarseSolver& coarse_;
  std::vector<cv::Mat> e, b;
  cv::Mat r_;
  double bytes = 0;
  bool dots_in_last_pass = false;  // the device forms (z.r, z.rold) in the fine level's last pass
};

}  // namespace
}  // namespace detail

namespace ref {

MultigridReport solvePoisson(const PoissonProblem& problem, cv::Mat& x, const MultigridOptions& options) {
  using namespace detail;
  const auto t0 = std::chrono::steady_clock::now();
  options.check();
  Prepared P = prepare(problem);
  std::vector<Level> levels = buildLevels(P.kind, options.coarsest_cells);
  CoarseSolver coarse(levels.back());
  MultigridReport rep;
  rep.levels = int(levels.size());
  rep.unknowns = P.unknowns;
  rep.pinned = P.pinned;
  rep.setup_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  HostOps ops(levels, coarse);
  ops.dots_in_last_pass = options.krylov && options.post_smooth > 0;
  const Level& fine = levels[0];

  cv::Mat xd, xf;  // double iterate (mixed) or float iterate
  P.value.convertTo(xd, CV_64FC1);
  xf = P.value.clone();
  cv::Mat rd;
  auto residual = [&]() -> double {
    if (options.mixed_precision) {
      const double n = residualDouble(P, xd, &rd);
      rd.convertTo(ops.b[0], CV_32FC1);
      return n;
    }
    residualRef(fine, xf, P.rhs, ops.b[0]);
    return cv::norm(ops.b[0], cv::NORM_L2);
  };
  const double norm0 = residual();
  double bytes_krylov = outerResidualBytes(fine, options.mixed_precision);  // the initial residual
  rep.relative_residual = norm0 == 0 ? 0.0 : 1.0;
  // Krylov acceleration (flexible preconditioned CG, Polak-Ribiere beta) in double.
  Prepared P0 = P;
  P0.rhs = cv::Mat(P.rhs.size(), CV_32FC1, cv::Scalar(0));  // a new buffer (P.rhs stays)
  cv::Mat pd = cv::Mat::zeros(P.kind.size(), CV_64FC1), rold, zd, rnext;
  double rz_old = 0;
  while (norm0 > 0 && rep.cycles < options.max_cycles && rep.relative_residual > options.tolerance) {
    cycle(ops, rep.levels, 0, true, options.cycle, options);
    ops.e[0].convertTo(zd, CV_64FC1);
    cv::Mat rcur;
    ops.b[0].convertTo(rcur, CV_64FC1);  // the residual the cycle was given
    const bool recursive = recursiveResidual(options, rep.cycles);
    if (options.krylov) {
      const double rz = rcur.dot(zd);
      const double beta = rz_old > 0 && !rold.empty() ? std::max(0.0, zd.dot(rcur - rold) / rz_old) : 0.0;
      pd = zd + beta * pd;
      rz_old = rz;
      rold = rcur;
      cv::Mat q;
      residualDouble(P0, pd, &q);  // q = -A p
      const double pq = -pd.dot(q);
      const double alpha = pq > 0 ? pd.dot(rcur) / pq : 1.0;
      zd = alpha * pd;
      if (recursive) rnext = rcur + alpha * q;  // r - alpha A p
      bytes_krylov += outerDirectionBytes(fine) + (options.post_smooth > 0 ? 0.0 : 12.0 * double(fine.cells()));
    }
    if (options.mixed_precision) {
      for (int y = 0; y < fine.h; ++y)
        for (int xx = 0; xx < fine.w; ++xx)
          if (isFree(fine, xx, y)) xd.at<double>(y, xx) += zd.at<double>(y, xx);
    } else {
      for (int y = 0; y < fine.h; ++y)
        for (int xx = 0; xx < fine.w; ++xx)
          if (isFree(fine, xx, y)) xf.at<float>(y, xx) += float(zd.at<double>(y, xx));
    }
    ++rep.cycles;
    // the device's update and residual passes, so both report the same model
    bytes_krylov += outerUpdateBytes(fine, options.mixed_precision, recursive) +
                    (recursive ? 0.0 : outerResidualBytes(fine, options.mixed_precision));
    if (recursive) {
      rnext.convertTo(ops.b[0], CV_32FC1);
      rep.relative_residual = cv::norm(rnext, cv::NORM_L2) / norm0;
      if (rep.relative_residual <= options.tolerance) {  // confirm with the true residual
        rep.relative_residual = residual() / norm0;
        bytes_krylov += outerResidualBytes(fine, options.mixed_precision);
      }
    } else {
      rep.relative_residual = residual() / norm0;
    }
    rep.history.push_back(rep.relative_residual);
    if (!std::isfinite(rep.relative_residual)) throw Error("multigrid (twin) diverged: residual is not finite");
  }
  rep.bytes_moved = ops.bytes + bytes_krylov;
  x = options.double_output ? finishSolutionDouble(P, options.mixed_precision ? xd : xf)
                             : finishSolution(P, options.mixed_precision ? xd : xf);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace ref
}  // namespace retex::solve
