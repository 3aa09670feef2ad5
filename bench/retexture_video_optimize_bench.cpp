// Video retexturing §4.1 (lib/pipelines/retexture/video_optimize.h): the per-frame local
// optimization and the per-clip global one, host code (the global one's bilateral smoothing on
// video::smoothTrajectories' kernel). Size n: an n x 3n/4 frame with a mesh of spacing 10 px
// (640: 3,072 vertices), 2% of the vertices corrupted (jumps, lost points); the clip: those
// vertices over 100 frames, 0.3 px noise, 1% of the vertices pushed across a neighbour for 20
// frames (flips). No library does these steps: there is no twin or OpenCV column.
//   retex-bench --filter retexture_video --sizes 640 --reps 5
#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "bench.h"
#include "core/rng.h"
#include "pipelines/retexture/video_optimize.h"

namespace retex::bench {

namespace {

struct Mesh {
  std::vector<cv::Point2f> key;
  std::vector<cv::Vec3i> triangles;
};

Mesh grid(int w, int h, float spacing) {
  Mesh m;
  const int cols = int(float(w - 20) / spacing) + 1, rows = int(float(h - 20) / spacing) + 1;
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) m.key.push_back({10 + spacing * float(x), 10 + spacing * float(y)});
  for (int y = 0; y + 1 < rows; ++y)
    for (int x = 0; x + 1 < cols; ++x) {
      const int v = y * cols + x;
      m.triangles.push_back({v, v + 1, v + cols});
      m.triangles.push_back({v + 1, v + cols + 1, v + cols});
    }
  return m;
}

cv::Mat texture(cv::Size size) {
  cv::Mat m(size, CV_32FC3);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      m.at<cv::Vec3f>(y, x) = cv::Vec3f(float(0.5 + 0.3 * std::sin(0.21 * x + 0.13 * y)),
                                        float(0.45 + 0.25 * std::sin(0.09 * x - 0.23 * y + 1.0)),
                                        float(0.3 + 0.2 * std::cos(0.17 * x + 0.05 * y + 2.0)));
  return m;
}

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

nlohmann::json hostRecord(const std::string& name, int w, int h, const cl::Context& ctx, double ms) {
  auto j = record(name, w, h, 3, ctx, ms, 0, 0, 0);
  j["twin_ms"] = nullptr;
  j.erase("twin_over_kernel");
  j["host"] = true;
  return j;
}

}  // namespace

std::vector<Case> videoOptimizeCases() {
  return {
      {"retexture_video_local",
       [](cl::Context& ctx, int n, const BenchConfig& cfg) {
         const int w = n, h = std::max(32, n * 3 / 4);
         const Mesh m = grid(w, h, 10.0f);
         // The frame: the key image moved by (1.5, 0.8) px; the previous frame half way.
         const cv::Mat key = texture({w, h});
         cv::Mat frame;
         const cv::Matx23f shift(1, 0, 1.5f, 0, 1, 0.8f);
         cv::warpAffine(key, frame, shift, key.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
         std::vector<cv::Point2f> prev(m.key.size());
         std::vector<video::TrackedPoint> base(m.key.size());
         Rng rng(3);
         for (std::size_t i = 0; i < m.key.size(); ++i) {
           prev[i] = m.key[i] + cv::Point2f(0.75f, 0.4f);
           base[i] = {int(i), m.key[i] + cv::Point2f(1.5f, 0.8f)};
           base[i].confidence = 0.9f;
           const float u = rng.uniform();
           if (u < 0.01f) base[i].pos += cv::Point2f(7, -6);  // jump
           else if (u < 0.02f) base[i].valid = false;        // lost
         }
         retexture::LocalOptimizeReport r;
         std::vector<double> t;
         for (int k = 0; k < cfg.reps; ++k) {
           auto pts = base;
           const auto t0 = std::chrono::steady_clock::now();
           r = retexture::localOptimize(key, m.key, prev, frame, pts, m.triangles, {}, 1);
           t.push_back(msSince(t0));
         }
         std::sort(t.begin(), t.end());
         auto j = hostRecord("retexture_video_local", w, h, ctx, t[t.size() / 2]);
         j["vertices"] = m.key.size();
         j["triangles"] = m.triangles.size();
         j["unstable"] = r.unstable;
         j["searched"] = r.searched;
         return j;
       }},
      {"retexture_video_global",
       [](cl::Context& ctx, int n, const BenchConfig& cfg) {
         const int w = n, h = std::max(32, n * 3 / 4), frames = 100;
         const Mesh m = grid(w, h, 10.0f);
         const int points = int(m.key.size());
         video::Trajectories tr(points, frames);
         Rng rng(5);
         for (int i = 0; i < points; ++i) {
           const bool flip = rng.uniform() < 0.01f;
           for (int t = 0; t < frames; ++t) {
             const cv::Point2f k = m.key[std::size_t(i)];
             cv::Vec2f p(k.x + 0.5f * float(t) + 2.0f * std::sin(0.1f * float(t)), k.y + 1.5f * std::cos(0.07f * float(t)));
             if (t != 0 && t != frames - 1) p += cv::Vec2f(0.3f * rng.normal(), 0.3f * rng.normal());
             if (flip && t >= 40 && t < 60) p += cv::Vec2f(8, 8);
             tr.at(i, t) = p;
           }
         }
         const std::vector<int> keys{0, frames - 1};
         retexture::GlobalOptimizeReport r;
         (void)retexture::globalOptimize(ctx, tr, m.triangles, keys, {}, {}, &r);  // kernel build / cache load
         std::vector<double> t;
         for (int k = 0; k < cfg.reps; ++k) {
           const auto t0 = std::chrono::steady_clock::now();
           (void)retexture::globalOptimize(ctx, tr, m.triangles, keys, {}, {}, &r);
           t.push_back(msSince(t0));
         }
         std::sort(t.begin(), t.end());
         auto j = hostRecord("retexture_video_global", w, h, ctx, t[t.size() / 2]);
         j["vertices"] = points;
         j["frames"] = frames;
         j["flipped_tracked"] = r.flipped_tracked;
         j["flipped_before"] = r.flipped_before;
         j["flipped_after"] = r.flipped_after;
         j["perturbed_frames"] = r.perturbed_frames;
         return j;
       }},
  };
}

}  // namespace retex::bench
