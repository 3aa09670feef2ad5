// OpenCL multigrid solver: levels built on the host once, every cycle on the device
// (kernels/solve/multigrid.cl); only the coarsest level (<= coarsest_cells cells) and the
// per-cycle scalars (norms, dot products) travel to the host.
#include <chrono>
#include <cmath>
#include <limits>

#include "cl/buffer.h"
#include "core/error.h"
#include "solve/multigrid_detail.h"

namespace retex::solve {
namespace {

using namespace detail;

constexpr const char* kFile = "solve/multigrid";

// Enqueues with an explicit local size (kernels with local memory) and records the event
// for RETEX_PROFILE like Context::launch.
void enqueue(cl::Context& ctx, ::cl::Kernel& k, const ::cl::NDRange& global, const ::cl::NDRange& local,
             const char* name) {
  ::cl::Event ev;
  cl::check(ctx.queue().enqueueNDRangeKernel(k, ::cl::NullRange, global, local, nullptr, &ev),
            "clEnqueueNDRangeKernel");
  if (ctx.profiler().enabled()) ctx.profiler().record(name, ev);
}

// The device buffers of one solve: taken from `pool` when one is given and handed back to it
// when the solve ends (also when it throws), so that the next solve of the same size reuses them.
class Scratch {
 public:
  Scratch(cl::Context& ctx, cl::BufferPool* pool) : ctx_(ctx), pool_(pool) {}
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  ~Scratch() {
    if (pool_)
      for (cl::Buffer& b : taken_) pool_->give(std::move(b));
  }
  cl::Buffer get(std::size_t bytes) {
    if (!pool_) return cl::Buffer(ctx_, bytes);
    taken_.push_back(pool_->take(ctx_, bytes));
    return taken_.back();
  }

 private:
  cl::Context& ctx_;
  cl::BufferPool* pool_;
  std::vector<cl::Buffer> taken_;
};

class DeviceOps : public CycleOps {
 public:
  DeviceOps(cl::Context& ctx, const std::vector<Level>& levels, const CoarseSolver& coarse, Scratch& scratch)
      : ctx_(ctx), L(levels), coarse_(coarse) {
    for (std::size_t l = 0; l < L.size(); ++l) {
      const Level& lv = L[l];
      const std::size_t n = lv.cells();
      e.push_back(scratch.get(n * 4));
      e2.push_back(scratch.get(n * 4));
      b.push_back(scratch.get(n * 4));
      kind.push_back(scratch.get(n));
      kind.back().write(lv.transfer.data, n);
      if (lv.fine) {
        op.push_back(scratch.get(n));
        op.back().write(lv.code.data, n);
      } else {
        const cv::Mat planes = coarsePlanes(lv);
        op.push_back(scratch.get(n * 16));
        op.back().write(planes.data, n * 16);
      }
    }
    std::size_t ring = 1;  // the largest pass's (a post-smoothing pass of kMaxPassSweeps with the prolongation)
    for (std::size_t l = 0; l < L.size(); ++l) {
      const Level& lv = L[l];
      ring = std::max(ring, passRingFloats(lv.w, lv.h, passBand(lv.h), kMaxPassSweeps, true));
      if (l + 1 < L.size()) ring = std::max(ring, restrictRingFloats(lv.w, L[l + 1].h, passBand(L[l + 1].h)));
    }
    ring_ = scratch.get(ring * 4);
    host_b_.resize(L.back().cells());
    host_e_.resize(L.back().cells());
  }
  ::cl::Kernel k(const char* name) { return ctx_.kernel(kFile, name); }
  cl::Range range(const Level& lv) const { return {std::size_t(lv.w), std::size_t(lv.h)}; }
  cl::Range rows(const Level& lv) const { return rowRange(lv.w, lv.h); }

  // Half-sweeps ping-pong between e and e2 (the result equals the in-place sweep).
  void smooth(int l, int color, bool zg) override {
    const Level& lv = L[l];
    auto kern = k(lv.fine ? "mg_smooth_fine" : "mg_smooth_coarse");
    ctx_.run(kern, rows(lv), op[l], e[l], e2[l], b[l], lv.w, lv.h, color, int(zg), kSegment);
    std::swap(e[l], e2[l]);
    bytes += smoothBytes(lv, zg);
  }
  // The arguments both sweep kernel families start with (operator, source and destination
  // iterate, right-hand side, size, zero-guess flag); returns the next argument index.
  cl_uint setSweepArgs(::cl::Kernel& kern, int l, bool zg) {
    const Level& lv = L[l];
    cl_uint i = 0;
    ctx_.setArg(kern, i++, op[l]);
    ctx_.setArg(kern, i++, e[l]);
    ctx_.setArg(kern, i++, e2[l]);
    ctx_.setArg(kern, i++, b[l]);
    ctx_.setArg(kern, i++, lv.w);
    ctx_.setArg(kern, i++, lv.h);
    ctx_.setArg(kern, i++, int(zg));
    return i;
  }
  // One smoothing pass (mg_smooth_rows_*): e_l (+ P e_{l+1} with prolong) -> `sweeps` sweeps.
  void smoothPass(int l, const SmoothPass& pass, bool dots) {
    const Level& lv = L[l];
    const char* name = lv.fine ? "mg_smooth_rows_fine" : "mg_smooth_rows_coarse";
    auto kern = k(name);
    const int band = passBand(lv.h);
    const bool pro = pass.prolong;
    cl_uint i = setSweepArgs(kern, l, pass.zero_guess);
    ctx_.setArg(kern, i++, pass.sweeps);
    ctx_.setArg(kern, i++, int(pro));
    ctx_.setArg(kern, i++, pro ? e[l + 1] : e[l]);  // ec (not read without prolong)
    ctx_.setArg(kern, i++, pro ? L[l + 1].w : 1);
    ctx_.setArg(kern, i++, pro ? L[l + 1].h : 1);
    ctx_.setArg(kern, i++, kind[l]);  // transfer bytes
    ctx_.setArg(kern, i++, band);
    ctx_.setArg(kern, i++, ring_);
    ctx_.setArg(kern, i++, rold_ ? *rold_ : b[l]);  // not read without dots
    ctx_.setArg(kern, i++, partial_ ? *partial_ : ring_);
    ctx_.setArg(kern, i++, int(dots));
    // one work-item per work-group: tens of bands for the device to spread over its cores
    // (left to choose the group size, PoCL ran the fine sweep ~1.6x slower)
    enqueue(ctx_, kern, ::cl::NDRange(bands(lv.h, band)), ::cl::NDRange(1), name);
    std::swap(e[l], e2[l]);
    bytes += smoothPassBytes(lv, pro ? &L[l + 1] : nullptr, pass, dots);
  }
  void sweep(int l, bool zg) override {
    const Level& lv = L[l];
    if (!fused_) {
      SmoothPass pass;
      pass.zero_guess = zg;
      smoothPass(l, pass, false);
      return;
    }
    auto kern = k(lv.fine ? "mg_sweep_fine" : "mg_sweep_coarse");
    const ::cl::NDRange local = ctx_.localSize(kern, range(lv));
    const std::size_t lx = local[0], ly = local[1];
    cl_uint i = setSweepArgs(kern, l, zg);
    cl::check(kern.setArg(i++, ::cl::Local((lx + 4) * (ly + 4) * 4)), "clSetKernelArg");
    const ::cl::NDRange global((lv.w + lx - 1) / lx * lx, (lv.h + ly - 1) / ly * ly);
    enqueue(ctx_, kern, global, local, lv.fine ? "mg_sweep_fine" : "mg_sweep_coarse");
    std::swap(e[l], e2[l]);
    bytes += sweepBytes(lv, zg);
  }
  void presmooth(int l, int sweeps, bool zg) override {
    if (fused_) return CycleOps::presmooth(l, sweeps, zg);
    for (const SmoothPass& pass : smoothPasses(sweeps, zg, false)) smoothPass(l, pass, false);
  }
  void postsmooth(int l, int sweeps) override {
    if (fused_ || sweeps == 0) return CycleOps::postsmooth(l, sweeps);
    const std::vector<SmoothPass> passes = smoothPasses(sweeps, false, true);
    // the fine level's last pass of the cycle forms (z.r, z.rold) for the outer loop
    for (std::size_t i = 0; i < passes.size(); ++i)
      smoothPass(l, passes[i], l == 0 && dots_in_sweep_ && i + 1 == passes.size());
  }
  void zero(int l) override { e[l].fillZero(); }
  // b_{l+1} = R (b_l - A_l e_l) in one pass (mg_residual_restrict_*: bands of coarse rows, the
  // scaled residual rows in a ring)
  void residualRestrict(int l) override {
    const Level &f = L[l], &c = L[l + 1];
    const char* name = f.fine ? "mg_residual_restrict_fine" : "mg_residual_restrict_coarse";
    auto kern = k(name);
    const int band = passBand(c.h);
    cl_uint i = 0;
    ctx_.setArg(kern, i++, op[l]);
    ctx_.setArg(kern, i++, e[l]);
    ctx_.setArg(kern, i++, b[l]);
    ctx_.setArg(kern, i++, f.w);
    ctx_.setArg(kern, i++, f.h);
    ctx_.setArg(kern, i++, kind[l]);
    ctx_.setArg(kern, i++, kind[l + 1]);
    ctx_.setArg(kern, i++, b[l + 1]);
    ctx_.setArg(kern, i++, c.w);
    ctx_.setArg(kern, i++, c.h);
    ctx_.setArg(kern, i++, band);
    ctx_.setArg(kern, i++, ring_);
    enqueue(ctx_, kern, ::cl::NDRange(bands(c.h, band)), ::cl::NDRange(1), name);
    bytes += residualRestrictBytes(f, c);
  }
  void prolong(int l) override {
    const Level &f = L[l], &c = L[l + 1];
    auto kern = k("mg_prolong");
    ctx_.run(kern, rows(f), e[l + 1], c.w, c.h, kind[l], e[l], f.w, f.h, kSegment);
    bytes += prolongBytes(f, c);
  }
  void coarseSolve(int l) override {
    b[l].read(host_b_.data(), host_b_.size() * 4);
    coarse_.solve(host_b_.data(), host_e_.data());
    e[l].write(host_e_.data(), host_e_.size() * 4);
    bytes += 8.0 * double(L[l].cells());
  }

  cl::Context& ctx_;
  const std::vector<Level>& L;
  const CoarseSolver& coarse_;
  bool fused_ = false;
  // the outer loop's (z.r, z.rold) come from the fine level's last smoothing pass (not with
  // fused_ sweeps or without post-smoothing: then a separate mg_dot2 pass forms them)
  bool dots_in_sweep_ = false;
  const cl::Buffer* rold_ = nullptr;
  const cl::Buffer* partial_ = nullptr;  // one float2 per fine row
  std::vector<cl::Buffer> e, e2, b, kind, op;  // e2: the other half of e's ping-pong
  cl::Buffer ring_;
  std::vector<float> host_b_, host_e_;
  double bytes = 0;
};

// Sums of float2 partials in double (one read).
std::pair<double, double> sumPartials(const cl::Buffer& buf, std::size_t n) {
  std::vector<float> v(n * 2);
  buf.read(v.data(), v.size() * 4);
  double s0 = 0, s1 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    s0 += v[2 * i];
    s1 += v[2 * i + 1];
  }
  return {s0, s1};
}

}  // namespace

MultigridReport solvePoisson(cl::Context& ctx, const PoissonProblem& problem, cv::Mat& x,
                             const MultigridOptions& options, cl::BufferPool* pool) {
  const auto t0 = std::chrono::steady_clock::now();
  options.check();
  Scratch scratch(ctx, pool);  // declared before every buffer user: hands the buffers back last
  Prepared P = prepare(problem, false);  // rhs and value go straight into the device buffers below
  std::vector<Level> levels = buildLevels(P.kind, options.coarsest_cells);
  CoarseSolver coarse(levels.back());
  MultigridReport rep;
  rep.levels = int(levels.size());
  rep.unknowns = P.unknowns;
  rep.pinned = P.pinned;
  DeviceOps ops(ctx, levels, coarse, scratch);
  ops.fused_ = options.fused_sweeps;
  const Level& fine = levels[0];
  const int w = fine.w, h = fine.h, n = int(fine.cells());
  const bool mixed = options.mixed_precision;

  cl::Buffer xh = scratch.get(std::size_t(n) * 4), xl = scratch.get(std::size_t(n) * 4),
             rhs = scratch.get(std::size_t(n) * 4);
  {
    // the masked rhs and initial x written through mapped buffers in parallel row stripes (no
    // host copies), pinned pixels as fixed
    const std::size_t bytes = std::size_t(n) * 4;
    cl_int err = CL_SUCCESS;
    float* vh = static_cast<float*>(ctx.queue().enqueueMapBuffer(xh.get(), CL_TRUE, CL_MAP_WRITE_INVALIDATE_REGION, 0,
                                                                 bytes, nullptr, nullptr, &err));
    cl::check(err, "clEnqueueMapBuffer");
    float* vr = static_cast<float*>(ctx.queue().enqueueMapBuffer(rhs.get(), CL_TRUE, CL_MAP_WRITE_INVALIDATE_REGION,
                                                                 0, bytes, nullptr, nullptr, &err));
    cl::check(err, "clEnqueueMapBuffer");
    cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
      for (int y = rows.start; y < rows.end; ++y)
        maskValues(problem, P.kind, y, vr + std::size_t(y) * w, vh + std::size_t(y) * w);
    });
    cl::check(ctx.queue().enqueueUnmapMemObject(xh.get(), vh), "clEnqueueUnmapMemObject");
    cl::check(ctx.queue().enqueueUnmapMemObject(rhs.get(), vr), "clEnqueueUnmapMemObject");
  }
  xl.fillZero();
  // p and r_old need no clearing: the first cycle's direction reads p = z with beta = 0
  // (z + 0 z = z), and r_old is only read from the second cycle on (after the swap below)
  cl::Buffer pvec = scratch.get(std::size_t(n) * 4), rold = scratch.get(std::size_t(n) * 4);

  auto resid = ctx.kernel(kFile, "mg_outer_residual");
  auto direction = ctx.kernel(kFile, "mg_cg_direction");
  auto update = ctx.kernel(kFile, "mg_cg_update");
  auto dot = ctx.kernel(kFile, "mg_dot2");
  // one float2 partial sum per fine row (and per kChunk elements for mg_dot2)
  constexpr int kChunk = 1024;
  const std::size_t dg = (std::size_t(n) + kChunk - 1) / kChunk;
  cl::Buffer partial = scratch.get(std::max<std::size_t>(std::size_t(h), dg) * 8);
  cl::Buffer qrow = scratch.get(bands(h) * std::size_t(w) * 4);  // mg_cg_direction's A p' rows
  const ::cl::NDRange band_range(bands(h));
  ops.dots_in_sweep_ = !options.fused_sweeps && options.post_smooth > 0 && options.krylov;
  ops.rold_ = &rold;
  ops.partial_ = &partial;
  rep.setup_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  auto launchBands = [&](::cl::Kernel& kern, const char* name, auto&&... args) {
    cl_uint i = 0;
    (ctx.setArg(kern, i++, args), ...);
    enqueue(ctx, kern, band_range, ::cl::NDRange(1), name);
  };
  auto rowSums = [&]() { return sumPartials(partial, std::size_t(h)); };
  auto residual = [&]() -> double {
    launchBands(resid, "mg_outer_residual", ops.op[0], xh, xl, rhs, ops.b[0], w, h, int(mixed), kBand, partial);
    rep.bytes_moved += outerResidualBytes(fine, mixed);
    return std::sqrt(rowSums().first);
  };

  const double norm0 = residual();
  rep.relative_residual = norm0 == 0 ? 0.0 : 1.0;
  double rz_old = 0;
  while (norm0 > 0 && rep.cycles < options.max_cycles && rep.relative_residual > options.tolerance) {
    cycle(ops, rep.levels, 0, true, options.cycle, options);
    const bool recursive = recursiveResidual(options, rep.cycles);
    if (options.krylov) {
      // r = b[0] (the residual the cycle was given), z = e[0]; (z.r, z.rold) from the last sweep
      std::pair<double, double> zr;
      if (ops.dots_in_sweep_) {
        zr = rowSums();
      } else {
        ctx.run(dot, {dg, 1}, ops.e[0], ops.b[0], rold, n, kChunk, partial);
        rep.bytes_moved += 12.0 * n;
        zr = sumPartials(partial, dg);
      }
      const auto [rz, zrold] = zr;
      const double beta = rz_old > 0 ? std::max(0.0, (rz - zrold) / rz_old) : 0.0;
      rz_old = rz;
      // p' = z + beta p into e2[0] (free after the cycle), which then becomes p; (p'.A p', p'.r)
      launchBands(direction, "mg_cg_direction", ops.op[0], ops.e[0], rep.cycles == 0 ? ops.e[0] : pvec, ops.e2[0],
                  ops.b[0], float(beta), w, h, kBand, qrow, partial);
      std::swap(pvec, ops.e2[0]);
      const auto [pq, pr] = rowSums();
      const float alpha = pq > 0 ? float(pr / pq) : 1.f;
      // keep r as r_old by swapping buffers (the update or the next outer residual overwrites b[0])
      std::swap(rold, ops.b[0]);
      rep.bytes_moved += outerDirectionBytes(fine);
      // x += alpha p'; with a recursive cycle also b[0] = r_old - alpha A p' and its norm
      launchBands(update, "mg_cg_update", ops.op[0], xh, xl, pvec, alpha, w, h, int(mixed), rold, ops.b[0],
                  int(recursive), kBand, partial);
    } else {
      launchBands(update, "mg_cg_update", ops.op[0], xh, xl, ops.e[0], 1.0f, w, h, int(mixed), rold, ops.b[0], 0,
                  kBand, partial);
    }
    rep.bytes_moved += outerUpdateBytes(fine, mixed, options.krylov && recursive);
    ++rep.cycles;
    if (options.krylov && recursive) {
      rep.relative_residual = std::sqrt(rowSums().first) / norm0;
      // converged by the recursive estimate: confirm with the true residual
      if (rep.relative_residual <= options.tolerance) rep.relative_residual = residual() / norm0;
    } else {
      rep.relative_residual = residual() / norm0;
    }
    rep.history.push_back(rep.relative_residual);
    if (!std::isfinite(rep.relative_residual)) throw Error("multigrid diverged: residual is not finite");
  }
  rep.bytes_moved += ops.bytes;
  // x = hi + lo (in double), NaN outside the domain, in one pass (finishSolution's convention),
  // read through mapped buffers (no host copies on a CPU device) in parallel row stripes
  const std::size_t bytes = std::size_t(n) * 4;
  cl_int err = CL_SUCCESS;
  const float* hi = static_cast<const float*>(
      ctx.queue().enqueueMapBuffer(xh.get(), CL_TRUE, CL_MAP_READ, 0, bytes, nullptr, nullptr, &err));
  cl::check(err, "clEnqueueMapBuffer");
  const float* lo = static_cast<const float*>(
      ctx.queue().enqueueMapBuffer(xl.get(), CL_TRUE, CL_MAP_READ, 0, bytes, nullptr, nullptr, &err));
  cl::check(err, "clEnqueueMapBuffer");
  x.create(h, w, options.double_output ? CV_64FC1 : CV_32FC1);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* hr = hi + std::size_t(y) * w;
      const float* lr = lo + std::size_t(y) * w;
      const std::uint8_t* k = P.kind.ptr<std::uint8_t>(y);
      if (options.double_output) {
        double* o = x.ptr<double>(y);
        for (int i = 0; i < w; ++i)
          o[i] = k[i] == kOutside ? std::numeric_limits<double>::quiet_NaN() : double(hr[i]) + double(lr[i]);
      } else {
        float* o = x.ptr<float>(y);
        for (int i = 0; i < w; ++i)
          o[i] = k[i] == kOutside ? std::numeric_limits<float>::quiet_NaN() : float(double(hr[i]) + double(lr[i]));
      }
    }
  });
  cl::check(ctx.queue().enqueueUnmapMemObject(xh.get(), const_cast<float*>(hi)), "clEnqueueUnmapMemObject");
  cl::check(ctx.queue().enqueueUnmapMemObject(xl.get(), const_cast<float*>(lo)), "clEnqueueUnmapMemObject");
  ctx.finish();
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace retex::solve
