// PatchMatch as time-to-quality (issue 20 item 6): retex's parallel PatchMatch against a
// sequential PatchMatch exactly as Barnes et al. 2009 describe it, side by side in one run.
//
// The baseline: random initialization; per iteration a scan in image order (odd iterations
// reversed), propagation from the left and upper neighbours (right and lower on reversed
// scans), then random search at radii w·α^i, w the larger source side, α = 1/2, down to 1 px;
// 7×7 patches, SSD over the same CIELab features as retex (float, not rounded), with the SSD
// abandoned as soon as it exceeds the current best (as Barnes does); OpenMP over 2 horizontal
// bands, each scanned in order (a band's first row does not propagate from the band above, so
// no thread reads what the other writes); compiled -O2 (bench/CMakeLists.txt).
//
// Both fields are scored by one exact evaluator (float Lab SSD, mean over target pixels), so
// the half-precision features of retex's patch distance do not favour it. Reported: the
// baseline's mean distance and time after each iteration, its SSD evaluations per second, retex's
// mean distance and wall time for 1..5 iterations, and the time retex needs to reach the
// baseline's 5-iteration distance (goal: at most half the baseline's time at 1024²).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <limits>
#include <random>
#include <vector>

#include <omp.h>

#include "bench.h"
#include "imgproc/color.h"
#include "support/cl_support.h"
#include "synth/patchmatch.h"
#include "synth/synth_support.h"  // tests/synth/synth_support.h: generatedTexture

namespace retex::bench {

namespace {

constexpr int kPatch = 7, kR = kPatch / 2;

struct Features {
  int w = 0, h = 0;
  std::vector<float> lab;  // interleaved L, a, b
  const float* at(int x, int y) const { return &lab[(size_t(y) * size_t(w) + size_t(x)) * 3]; }
};

Features labFeatures(const cv::Mat& rgb) {
  const cv::Mat lab = ref::convertColor(rgb, ColorConversion::RgbToLab);
  Features f;
  f.w = lab.cols;
  f.h = lab.rows;
  f.lab.assign(lab.ptr<float>(), lab.ptr<float>() + size_t(lab.total()) * 3);
  return f;
}

// SSD of the target patch at (tx, ty) (clamped coordinates) and the source patch at (sx, sy)
// (fully inside); stops once the sum exceeds `bound`.
inline float patchSsd(const Features& t, const Features& s, int tx, int ty, int sx, int sy, float bound) {
  float sum = 0;
  for (int dy = -kR; dy <= kR; ++dy) {
    const int yy = std::clamp(ty + dy, 0, t.h - 1);
    const float* srow = s.at(sx - kR, sy + dy);
    for (int dx = -kR; dx <= kR; ++dx) {
      const float* a = t.at(std::clamp(tx + dx, 0, t.w - 1), yy);
      const float* b = srow + (dx + kR) * 3;
      const float d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
      sum += d0 * d0 + d1 * d1 + d2 * d2;
    }
    if (sum > bound) return sum;  // early termination, row by row
  }
  return sum;
}

// The exact mean distance of a field (source centres per target pixel).
double meanDistance(const Features& t, const Features& s, const std::vector<cv::Point>& field) {
  double sum = 0;
  for (int y = 0; y < t.h; ++y)
    for (int x = 0; x < t.w; ++x) {
      const cv::Point m = field[size_t(y) * size_t(t.w) + size_t(x)];
      sum += patchSsd(t, s, x, y, m.x, m.y, std::numeric_limits<float>::infinity());
    }
  return sum / (double(t.w) * t.h);
}

struct BarnesResult {
  std::vector<double> ms, mean_distance;  // after each iteration (cumulative time, init included)
  double ssd_evaluations = 0;
  std::vector<cv::Point> field;
};

BarnesResult barnesPatchMatch(const Features& t, const Features& s, int iterations, std::uint32_t seed) {
  const int x_lo = kR, x_hi = s.w - 1 - kR, y_lo = kR, y_hi = s.h - 1 - kR;
  const int wmax = std::max(s.w, s.h);
  std::vector<cv::Point> f(size_t(t.w) * size_t(t.h));
  std::vector<float> d(f.size());
  BarnesResult r;
  const auto t0 = std::chrono::steady_clock::now();
  const int bands = 2;
  const int band_h = (t.h + bands - 1) / bands;
  std::vector<double> evals(size_t(bands), 0.0);
#pragma omp parallel for num_threads(2) schedule(static, 1)
  for (int b = 0; b < bands; ++b) {
    std::mt19937 rng(seed + 977u * std::uint32_t(b));
    std::uniform_int_distribution<int> ux(x_lo, x_hi), uy(y_lo, y_hi);
    for (int y = b * band_h; y < std::min(t.h, (b + 1) * band_h); ++y)
      for (int x = 0; x < t.w; ++x) {
        const size_t i = size_t(y) * size_t(t.w) + size_t(x);
        f[i] = {ux(rng), uy(rng)};
        d[i] = patchSsd(t, s, x, y, f[i].x, f[i].y, std::numeric_limits<float>::infinity());
        evals[size_t(b)] += 1;
      }
  }
  for (int it = 0; it < iterations; ++it) {
    const bool reverse = it % 2 == 1;
#pragma omp parallel for num_threads(2) schedule(static, 1)
    for (int b = 0; b < bands; ++b) {
      std::mt19937 rng(seed + 7919u * std::uint32_t(it + 1) + 977u * std::uint32_t(b));
      std::uniform_real_distribution<float> u(-1.0f, 1.0f);
      const int y0 = b * band_h, y1 = std::min(t.h, (b + 1) * band_h) - 1;
      double n_eval = 0;
      auto tryCandidate = [&](size_t i, int x, int y, int cx, int cy) {
        cx = std::clamp(cx, x_lo, x_hi);
        cy = std::clamp(cy, y_lo, y_hi);
        if (cx == f[i].x && cy == f[i].y) return;
        const float dist = patchSsd(t, s, x, y, cx, cy, d[i]);
        n_eval += 1;
        if (dist < d[i]) {
          d[i] = dist;
          f[i] = {cx, cy};
        }
      };
      const int step = reverse ? -1 : 1;
      for (int y = reverse ? y1 : y0; reverse ? y >= y0 : y <= y1; y += step)
        for (int x = reverse ? t.w - 1 : 0; reverse ? x >= 0 : x < t.w; x += step) {
          const size_t i = size_t(y) * size_t(t.w) + size_t(x);
          // Propagation from the already-visited neighbours of this scan, inside the band.
          const int nx = x - step, ny = y - step;
          if (nx >= 0 && nx < t.w) {
            const cv::Point m = f[size_t(y) * size_t(t.w) + size_t(nx)];
            tryCandidate(i, x, y, m.x + step, m.y);
          }
          if (ny >= y0 && ny <= y1) {
            const cv::Point m = f[size_t(ny) * size_t(t.w) + size_t(x)];
            tryCandidate(i, x, y, m.x, m.y + step);
          }
          // Random search around the current best at radii w, w/2, ..., 1.
          for (float radius = float(wmax); radius >= 1.0f; radius *= 0.5f) {
            const cv::Point c = f[i];
            tryCandidate(i, x, y, c.x + int(std::lround(radius * u(rng))), c.y + int(std::lround(radius * u(rng))));
          }
        }
      evals[size_t(b)] += n_eval;
    }
    r.ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    double sum = 0;
    for (float v : d) sum += v;
    r.mean_distance.push_back(sum / double(d.size()));
  }
  for (double e : evals) r.ssd_evaluations += e;
  r.field = std::move(f);
  return r;
}

std::vector<cv::Point> fieldOf(const NnfMat& n) {
  std::vector<cv::Point> f(size_t(n.match.total()));
  for (int y = 0; y < n.match.rows; ++y)
    for (int x = 0; x < n.match.cols; ++x) {
      const cv::Vec2i m = n.match.at<cv::Vec2i>(y, x);
      f[size_t(y) * size_t(n.match.cols) + size_t(x)] = {m[0], m[1]};
    }
  return f;
}

}  // namespace

std::vector<Case> patchmatchBarnesCases() {
  std::vector<Case> cases;
  cases.push_back({"patchmatch_barnes", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     const cv::Mat tex = test::generatedTexture({2 * n, n}, 1);
                     const cv::Mat source = tex(cv::Rect(0, 0, n, n)).clone(), target = tex(cv::Rect(n, 0, n, n)).clone();
                     const Features fs = labFeatures(source), ft = labFeatures(target);
                     // The baseline: 5 iterations, the median of the runs by total time.
                     std::vector<BarnesResult> runs;
                     for (int k = 0; k < std::max(1, std::min(cfg.twin_reps, 3)); ++k)
                       runs.push_back(barnesPatchMatch(ft, fs, 5, 17u));
                     std::sort(runs.begin(), runs.end(),
                               [](const BarnesResult& a, const BarnesResult& b) { return a.ms.back() < b.ms.back(); });
                     const BarnesResult& barnes = runs[runs.size() / 2];
                     const double barnes_exact = meanDistance(ft, fs, barnes.field);
                     // retex: whole patchmatch() calls of 1..max_it iterations (wall, device finished),
                     // scored like the baseline; `reach_ms` = the first call at or below its 5-iteration distance.
                     const auto ds = cl::DeviceImage::upload(ctx, source), dt = cl::DeviceImage::upload(ctx, target);
                     auto retexCurve = [&](int max_it, int wide_search_passes, double& reach_ms, double& last_ms,
                                           int* reach_it, int max_jump = PatchMatchOptions{}.max_jump) {
                       nlohmann::json curve = nlohmann::json::array();
                       reach_ms = -1;
                       for (int it = 1; it <= max_it; ++it) {
                         PatchMatchOptions o;
                         o.iterations = it;
                         o.wide_search_passes = wide_search_passes;
                         o.max_jump = max_jump;
                         Rng warm(1);
                         (void)patchmatch(ds, dt, o, warm);
                         ctx.finish();
                         Nnf last;
                         const double ms = medianMs(std::max(1, std::min(cfg.reps, 3)), [&] {
                           Rng rng(1);
                           last = patchmatch(ds, dt, o, rng);
                           ctx.finish();
                         });
                         const double dist = meanDistance(ft, fs, fieldOf(last.download()));
                         curve.push_back({{"iterations", it}, {"ms", ms}, {"mean_distance", dist}});
                         if (reach_ms < 0 && dist <= barnes_exact) {
                           reach_ms = ms;
                           if (reach_it) *reach_it = it;
                         }
                         last_ms = ms;
                       }
                       return curve;
                     };
                     double reach_ms = -1, retex5_ms = 0, reach1_ms = -1, unused_ms = 0;
                     int reach_it = -1;
                     const nlohmann::json rx = retexCurve(5, PatchMatchOptions{}.wide_search_passes, reach_ms, retex5_ms,
                                                          &reach_it);
                     // Cheaper first iterations: one wide-search pass per iteration (the default has 2).
                     const nlohmann::json rx1 = retexCurve(2, 1, reach1_ms, unused_ms, nullptr);
                     // Cheaper schedules for one or two iterations (issue 20 item 6: time-to-quality):
                     // fewer jump-flood passes per iteration (max_jump 8: jumps 8, 4, 2, 1; 4: 4, 2, 1)
                     // with one or two wide-search passes; the fastest that reaches the baseline wins.
                     nlohmann::json schedules = nlohmann::json::array();
                     double best_ms = reach_ms > 0 ? reach_ms : -1;
                     std::string best_name = reach_ms > 0 ? "default" : "";
                     for (const auto& [mj, wide] : std::vector<std::pair<int, int>>{{8, 1}, {8, 2}, {4, 1}, {4, 2}}) {
                       double r_ms = -1, l_ms = 0;
                       int r_it = -1;
                       const nlohmann::json c = retexCurve(2, wide, r_ms, l_ms, &r_it, mj);
                       const std::string name = "max_jump=" + std::to_string(mj) + ",wide_search_passes=" + std::to_string(wide);
                       schedules.push_back({{"schedule", name}, {"curve", c}, {"ms_to_reach_baseline_5", r_ms},
                                            {"over_baseline_time_to_quality", r_ms > 0 ? r_ms / barnes.ms.back() : -1.0}});
                       if (r_ms > 0 && (best_ms < 0 || r_ms < best_ms)) {
                         best_ms = r_ms;
                         best_name = name;
                       }
                     }
                     auto j = record("patchmatch_barnes", n, n, 3, ctx, retex5_ms, barnes.ms.back(), 0, 0);
                     j["retex_schedules"] = schedules;
                     j["retex_fastest_schedule_to_reach_baseline_5"] = best_name;
                     j["retex_fastest_over_baseline_time_to_quality"] = best_ms > 0 ? best_ms / barnes.ms.back() : -1.0;
                     double load[3] = {0, 0, 0};
                     if (getloadavg(load, 3) < 1) load[0] = -1;
                     j["load_average_1min"] = load[0];
                     j["retex_one_wide_pass_curve"] = rx1;
                     j["retex_one_wide_pass_ms_to_reach_baseline_5"] = reach1_ms;
                     j["retex_one_wide_pass_over_baseline_time_to_quality"] = reach1_ms > 0 ? reach1_ms / barnes.ms.back() : -1.0;
                     nlohmann::json bx = nlohmann::json::array();
                     for (size_t i = 0; i < barnes.ms.size(); ++i)
                       bx.push_back({{"iterations", i + 1}, {"ms", barnes.ms[i]}, {"mean_distance", barnes.mean_distance[i]}});
                     j["baseline"] = "sequential PatchMatch (Barnes et al. 2009), OpenMP 2 bands, -O2, float Lab SSD with early termination";
                     j["baseline_curve"] = bx;
                     j["baseline_mean_distance_5_exact"] = barnes_exact;
                     j["baseline_ssd_evaluations_per_s"] = barnes.ssd_evaluations / (barnes.ms.back() / 1000.0);
                     j["retex_curve"] = rx;
                     j["retex_iterations_to_reach_baseline_5"] = reach_it;
                     j["retex_ms_to_reach_baseline_5"] = reach_ms;
                     j["retex_over_baseline_time_to_quality"] = reach_ms > 0 ? reach_ms / barnes.ms.back() : -1.0;
                     j["goal"] = "retex reaches the baseline's 5-iteration mean distance in at most half its time at 1024^2";
                     j["omp_max_threads"] = omp_get_max_threads();
                     return j;
                   }});
  return cases;
}

}  // namespace retex::bench
