// Benchmarks for lib/solve: the multigrid Poisson solver on irregular masked domains to a
// relative residual of 1e-6, side by side with its C++ twin, Eigen's ConjugateGradient
// (IncompleteCholesky) and cv::seamlessClone (a Poisson solve of the same size), against a
// measured device copy bandwidth.
#include <ctime>
#include <cstdlib>

#include <opencv2/photo.hpp>

#include "bench.h"
#include "cl/buffer.h"
#include "solve/multigrid.h"
#include "solve/poisson_fixture.h"

namespace retex::bench {

namespace {

// Device copy bandwidth (GB/s, read + write) of a clEnqueueCopyBuffer of `bytes`.
double copyBandwidth(cl::Context& ctx, std::size_t bytes, int reps) {
  cl::Buffer a(ctx, bytes), b(ctx, bytes);
  a.fillZero();
  b.fillZero();
  ctx.finish();
  double ms = medianKernelMs(reps, [&] {
    ::cl::Event ev;
    cl::check(ctx.queue().enqueueCopyBuffer(a.get(), b.get(), 0, 0, bytes, nullptr, &ev), "clEnqueueCopyBuffer");
    return ev;
  });
  return 2.0 * double(bytes) / (ms * 1e-3) / 1e9;
}

Case multigridCase(const std::string& name, solve::MultigridOptions::Cycle cycle) {
  return {name, [=](cl::Context& ctx, int n, const BenchConfig& cfg) {
            solve::PoissonProblem p = test::irregularPoissonProblem({n, n}, 42);
            solve::MultigridOptions o;
            o.cycle = cycle;
            o.tolerance = 1e-6;
            // RETEX_BENCH_MG_PRE / _POST / _TRUE_EVERY override the smoothing sweeps and the
            // true-residual cadence (for experiments; the figures in bench/README.md use the defaults).
            auto envInt = [](const char* name, int fallback) {
              const char* v = std::getenv(name);
              return v && *v ? std::atoi(v) : fallback;
            };
            o.pre_smooth = envInt("RETEX_BENCH_MG_PRE", o.pre_smooth);
            o.post_smooth = envInt("RETEX_BENCH_MG_POST", o.post_smooth);
            o.true_residual_every = envInt("RETEX_BENCH_MG_TRUE_EVERY", o.true_residual_every);
            cv::Mat x;
            // The timed solves reuse their device buffers through a pool (as the retexturing's
            // u and v solves do); solves with fresh buffers run interleaved with them for the
            // `fresh_buffers_*` figures. The warm-up builds the programs and fills the pool.
            cl::BufferPool pool;
            (void)solve::solvePoisson(ctx, p, x, o, &pool);
            std::vector<solve::MultigridReport> runs, fresh;
            // process CPU time (all threads, PoCL's included): less sensitive to other processes'
            // load than the wall time
            double cpu_s = 0;
            for (int i = 0; i < std::max(1, cfg.reps / 3); ++i) {
              fresh.push_back(solve::solvePoisson(ctx, p, x, o));
              const std::clock_t c0 = std::clock();
              runs.push_back(solve::solvePoisson(ctx, p, x, o, &pool));
              cpu_s += double(std::clock() - c0) / CLOCKS_PER_SEC;
            }
            const double cpu_ms = 1000.0 * cpu_s / double(runs.size());
            auto bySeconds = [](auto& a, auto& b) { return a.seconds < b.seconds; };
            std::sort(runs.begin(), runs.end(), bySeconds);
            std::sort(fresh.begin(), fresh.end(), bySeconds);
            const solve::MultigridReport r = runs[runs.size() / 2];
            const double best_ms = runs.front().seconds * 1e3;
            const double check = solve::relativeResidual(p, x, p.value);
            cv::Mat xt;
            solve::MultigridReport rt;
            // RETEX_BENCH_SOLVE_TWIN=0 skips the twin (several seconds at 2048^2).
            const char* twin_env = std::getenv("RETEX_BENCH_SOLVE_TWIN");
            const bool twin = !(twin_env && std::string(twin_env) == "0");
            const double twin_ms = twin ? medianMs(1, [&] { rt = solve::ref::solvePoisson(p, xt, o); }) : 0;
            // RETEX_BENCH_SOLVE_REFS=0 skips the (slow) Eigen CG and seamlessClone references.
            const char* refs_env = std::getenv("RETEX_BENCH_SOLVE_REFS");
            const bool refs = !(refs_env && std::string(refs_env) == "0");
            solve::EigenCGReport cg;
            if (refs) (void)solve::solvePoissonEigenCG(p, 1e-6, &cg);
            // cv::seamlessClone: a Poisson blend of an n x n 3-channel image over the same mask
            // (minus a 1-pixel frame, which seamlessClone requires).
            cv::Mat src(n, n, CV_8UC3), dst(n, n, CV_8UC3), out, mask = p.domain.clone();
            cv::randu(src, 0, 255);
            cv::randu(dst, 0, 255);
            cv::rectangle(mask, {0, 0}, {n - 1, n - 1}, 0, 1);
            const double clone_ms =
                refs ? medianMs(1, [&] { cv::seamlessClone(src, dst, mask, {n / 2, n / 2}, out, cv::NORMAL_CLONE); }) : 0;
            const double copy_gbs = copyBandwidth(ctx, std::size_t(n) * n * 4, cfg.reps);
            const double solve_s = r.seconds - r.setup_seconds;
            nlohmann::json j = record(name, n, n, 1, ctx, r.seconds * 1e3, twin_ms, clone_ms, 0);
            j["opencv"] = "seamlessClone NORMAL_CLONE 8UC3";
            j["unknowns"] = r.unknowns;
            j["levels"] = r.levels;
            j["cycles"] = r.cycles;
            j["relative_residual"] = r.relative_residual;
            j["relative_residual_check"] = check;
            j["best_ms"] = best_ms;
            j["runs"] = runs.size();
            j["kernel_cpu_ms"] = cpu_ms;
            j["setup_ms"] = r.setup_seconds * 1e3;
            j["fresh_buffers_ms"] = fresh[fresh.size() / 2].seconds * 1e3;
            j["fresh_buffers_best_ms"] = fresh.front().seconds * 1e3;
            j["fresh_buffers_setup_ms"] = fresh[fresh.size() / 2].setup_seconds * 1e3;
            j["solve_ms"] = solve_s * 1e3;
            j["bytes_per_unknown_per_cycle"] = r.bytes_moved / double(r.unknowns) / std::max(1, r.cycles);
            j["kernel_gb_per_s"] = r.bytes_moved / solve_s / 1e9;
            j["copy_gb_per_s"] = copy_gbs;
            j["twin_cycles"] = rt.cycles;
            j["pre_smooth"] = o.pre_smooth;
            j["post_smooth"] = o.post_smooth;
            std::string hist;
            for (double v : r.history) hist += fmt::format("{:.2e} ", v);
            j["history"] = hist;
            if (!refs) return j;
            j["eigen_cg_iterations"] = cg.iterations;
            j["eigen_cg_setup_ms"] = (cg.assemble_seconds + cg.setup_seconds) * 1e3;
            j["eigen_cg_solve_ms"] = cg.solve_seconds * 1e3;
            j["eigen_cg_over_kernel"] = (cg.assemble_seconds + cg.setup_seconds + cg.solve_seconds) / r.seconds;
            return j;
          }};
}

}  // namespace

std::vector<Case> solveCases() {
  return {multigridCase("multigrid_v", solve::MultigridOptions::Cycle::V),
          multigridCase("multigrid_f", solve::MultigridOptions::Cycle::F)};
}

}  // namespace retex::bench
