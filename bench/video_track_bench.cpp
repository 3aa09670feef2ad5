// Point tracking (lib/video/track.h) on the synthetic exact-warp sequence of
// tests/video/synthetic_sequence.h (textures/skimage_gravel.png, 101 frames, noise sigma 1):
// drift after 100 frames and time per frame for the retex tracker (with the DIS-medium
// initialisation, LK alone, and without the affine reference stage), its C++ twin, chained OpenCV PyrLK (21x21, 4 levels) and
// chained DIS-medium fields, 1000 points (a 40x25 grid). `--sizes` is the frame width
// (height = 3/4 of it; widths above 1280 are skipped). Motion scales with the width: about
// 2-8 px per frame at 640x480; video_track_fast: the same path 3x faster (about 6-24 px per frame
// at 640x480), where the flow initialisation matters.
//   retex-bench --filter video_track --sizes 640 --twin-reps 1
#include <chrono>
#include <filesystem>
#include <iostream>

#include <opencv2/imgcodecs.hpp>

#include "bench.h"
#include "video/synthetic_sequence.h"
#include "video/track.h"

namespace retex::bench {

namespace {

namespace fs = std::filesystem;

fs::path dataDir() {
  if (const char* env = std::getenv("RETEX_DATA_DIR"); env && *env) return fs::path(env);
  return fs::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data";
}

double wallMs(const std::function<void()>& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

nlohmann::json runTrack(cl::Context& ctx, int width, const BenchConfig& cfg, double speed, const char* name) {
  if (width > 1280) return nullptr;
  const fs::path tex_path = dataDir() / "textures" / "skimage_gravel.png";
  const cv::Mat tex = cv::imread(tex_path.string(), cv::IMREAD_GRAYSCALE);
  if (tex.empty()) {
    std::cerr << "video_track: skipped, " << tex_path << " not found\n";
    return nullptr;
  }
  const int F = 101, height = width * 3 / 4;
  const auto seq = test::makeSyntheticSequence(tex, {width, height}, F, 1.0, 7, speed);
  const auto grid = test::gridPoints(seq.size, 40, 25, 40.0f * width / 640.0f);
  std::vector<bool> inside(grid.size(), true);
  std::vector<cv::Point2d> truth(grid.size());
  for (size_t i = 0; i < grid.size(); ++i)
    for (int t = 0; t < F; ++t) {
      const cv::Point2d p = seq.truePosition(t, grid[i]);
      if (p.x < 8 || p.y < 8 || p.x > width - 9 || p.y > height - 9) inside[i] = false;
      if (t == F - 1) truth[i] = p;
    }
  int n_inside = 0;
  for (bool b : inside) n_inside += b;
  struct Drift {
    double px = 0;
    int used = 0, lost = 0;
  };
  auto drift = [&](const std::vector<cv::Point2f>& last, const std::vector<bool>& lost) {
    Drift d;
    for (size_t i = 0; i < grid.size(); ++i) {
      if (!inside[i]) continue;
      if (lost[i]) {
        ++d.lost;
        continue;
      }
      d.px += cv::norm(cv::Point2d(last[i]) - truth[i]);
      ++d.used;
    }
    d.px = d.used ? d.px / d.used : -1;
    return d;
  };
  std::vector<video::TrackedPoint> pts;
  for (size_t i = 0; i < grid.size(); ++i) pts.push_back({int(i), grid[i]});
  auto retex = [&](const video::TrackOptions& o, double* ms) {
    video::PointTracker warm(ctx, o);  // program build / cache load
    warm.start(seq.frames[0]);
    auto w = pts;
    warm.step(seq.frames[1], w);
    video::PointTracker tr(ctx, o);
    auto p = pts;
    *ms = wallMs([&] {
            tr.start(seq.frames[0]);
            for (int t = 1; t < F; ++t) tr.step(seq.frames[t], p);
          }) /
          (F - 1);
    std::vector<cv::Point2f> last;
    std::vector<bool> lost;
    for (const auto& q : p) {
      last.push_back(q.pos);
      lost.push_back(!q.valid);
    }
    return drift(last, lost);
  };
  double ms_flow = 0, ms_lk = 0;
  const Drift d_flow = retex(video::TrackOptions{}, &ms_flow);
  video::TrackOptions lk_only;
  lk_only.flow = {};
  const Drift d_lk = retex(lk_only, &ms_lk);
  // Without the affine reference stage: chained translation LK (flow init), as PyrLK chains.
  video::TrackOptions chained;
  chained.affine_reference = false;
  double ms_chained = 0;
  const Drift d_chained = retex(chained, &ms_chained);
  // The twin (with the flow initialisation) on the first 10 steps.
  double twin_ms = 0;
  if (cfg.twin_reps > 0) {
    video::PointTracker tw{video::TrackOptions{}};
    auto p = pts;
    twin_ms = wallMs([&] {
                tw.start(seq.frames[0]);
                for (int t = 1; t <= 10; ++t) tw.step(seq.frames[t], p);
              }) /
              10;
  }
  std::vector<bool> pyr_lost;
  std::vector<std::vector<cv::Point2f>> pyr, dis;
  const double pyr_ms = wallMs([&] { pyr = test::chainPyrLK(seq.frames, grid, pyr_lost); }) / (F - 1);
  const double dis_ms = wallMs([&] { dis = test::chainDIS(seq.frames, grid); }) / (F - 1);
  const Drift d_pyr = drift(pyr.back(), pyr_lost);
  const Drift d_dis = drift(dis.back(), std::vector<bool>(grid.size(), false));
  nlohmann::json j = record(name, width, height, 1, ctx, ms_flow, cfg.twin_reps > 0 ? twin_ms : 0,
                            pyr_ms, 0);
  if (cfg.twin_reps == 0) {
    j["twin_ms"] = nullptr;
    j["twin_over_kernel"] = nullptr;
  }
  j["frames"] = F;
  j["speed"] = speed;
  j["points"] = grid.size();
  j["points_inside"] = n_inside;
  auto put = [&](const char* key, const Drift& d, double ms) {
    j[key] = {{"drift_px", d.px}, {"used", d.used}, {"lost", d.lost}, {"ms_per_frame", ms}};
  };
  put("retex_dis_init", d_flow, ms_flow);
  put("retex_lk_only", d_lk, ms_lk);
  put("retex_no_affine_reference", d_chained, ms_chained);
  put("opencv_pyrlk_chained", d_pyr, pyr_ms);
  put("opencv_dis_medium_chained", d_dis, dis_ms);
  j["note"] = "kernel_ms = retex ms per frame (DIS init included, wall); twin_ms = twin ms per frame (first 10 "
              "steps); opencv_ms = chained PyrLK ms per frame";
  return j;
}

}  // namespace

std::vector<Case> videoTrackCases() {
  return {{"video_track", [](cl::Context& c, int n, const BenchConfig& cfg) { return runTrack(c, n, cfg, 1.0, "video_track"); }},
          // The same deformation path 3x faster.
          {"video_track_fast",
           [](cl::Context& c, int n, const BenchConfig& cfg) { return runTrack(c, n, cfg, 3.0, "video_track_fast"); }}};
}

}  // namespace retex::bench
