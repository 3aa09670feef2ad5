// C++ twin of kernels/synth/pixel.cl (the parallel Lefebvre-Hoppe scheme with
// k-coherence: same candidates in the same order, same hash-based random numbers,
// same float operations in the same order, no contraction into fma), and the exact
// sequential Wei-Levoy synthesis used as the quality reference.
#pragma GCC optimize("fp-contract=off")
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "core/hash.h"
#include "synth/pixel.h"

namespace retex {

namespace {

using detail::PixelLevelPlan;
using detail::PixelPlan;

int clampi(int v, int lo, int hi) { return std::min(std::max(v, lo), hi); }
int roundf_(float v) { return int(std::floor(v + 0.5f)); }

class RefBackend final : public detail::PixelBackend {
 public:
  explicit RefBackend(const PixelPlan& plan) : plan_(plan), s_(plan.levels.size()) {}

  void init(int level, std::uint32_t seed, int block) override {
    const PixelLevelPlan& L = plan_.levels[level];
    cv::Mat& s = s_[level];
    s.create(L.tgt_size, CV_32SC2);
    const int ew = L.ex_size.width, eh = L.ex_size.height, m = L.margin;
    for (int y = 0; y < s.rows; ++y)
      for (int x = 0; x < s.cols; ++x) {
        const std::uint32_t h0 = hash32x4(seed, x, y, detail::pixelDraw(level, 255, 255, 0));
        const std::uint32_t h1 = hash32x4(seed, x, y, detail::pixelDraw(level, 255, 255, 1));
        int ex, ey;
        if (plan_.control) {
          const int b = L.tgt_bin[std::size_t(y) * s.cols + x];
          const int start = L.bin_start[b], count = L.bin_start[b + 1] - start;
          const int e = L.bin_pixels[start + int(hashBelow(h0, count))];
          ex = e % ew;
          ey = e / ew;
        } else if (block > 0) {
          const int bx = x / block, by = y / block;
          const std::uint32_t g0 = hash32x4(seed, bx, by, detail::pixelDraw(level, 255, 254, 0));
          const std::uint32_t g1 = hash32x4(seed, bx, by, detail::pixelDraw(level, 255, 254, 1));
          const int tw = std::min(block, ew - 2 * m), th = std::min(block, eh - 2 * m);
          ex = std::min(m + int(hashBelow(g0, ew - 2 * m - tw + 1)) + (x - bx * block), ew - 1 - m);
          ey = std::min(m + int(hashBelow(g1, eh - 2 * m - th + 1)) + (y - by * block), eh - 1 - m);
        } else {
          ex = m + int(hashBelow(h0, ew - 2 * m));
          ey = m + int(hashBelow(h1, eh - 2 * m));
        }
        s.at<cv::Vec2i>(y, x) = {ex, ey};
      }
  }

  void upsample(int level, std::uint32_t seed, float jitter) override {
    const PixelLevelPlan& L = plan_.levels[level];
    const PixelLevelPlan& P = plan_.levels[level + 1];
    const cv::Mat& parent = s_[level + 1];
    cv::Mat& s = s_[level];
    s.create(L.tgt_size, CV_32SC2);
    const int ew = L.ex_size.width, eh = L.ex_size.height, m = L.margin, pw = P.ex_size.width;
    for (int y = 0; y < s.rows; ++y)
      for (int x = 0; x < s.cols; ++x) {
        const int px = x / 2, py = y / 2;
        const cv::Vec2i sp = parent.at<cv::Vec2i>(py, px);
        int ex, ey;
        if (plan_.frames) {
          const cv::Vec2f e = P.ex_frame[std::size_t(sp[1]) * pw + sp[0]];
          const cv::Vec2f t = P.tgt_frame[std::size_t(py) * parent.cols + px];
          const float c = e[0] * t[0] + e[1] * t[1], sn = e[1] * t[0] - e[0] * t[1];
          const float ox = float(x - 2 * px) - 0.5f, oy = float(y - 2 * py) - 0.5f;
          const float rx = c * ox - sn * oy, ry = sn * ox + c * oy;
          ex = int(std::floor(float(2 * sp[0]) + 0.5f + rx));
          ey = int(std::floor(float(2 * sp[1]) + 0.5f + ry));
        } else {
          ex = 2 * sp[0] + (x - 2 * px);
          ey = 2 * sp[1] + (y - 2 * py);
        }
        if (jitter > 0.0f) {
          const std::uint32_t h0 = hash32x4(seed, x, y, detail::pixelDraw(level, 254, 0, 0));
          const std::uint32_t h1 = hash32x4(seed, x, y, detail::pixelDraw(level, 254, 0, 1));
          const float u0 = float(h0 >> 8) * (1.0f / 16777216.0f), u1 = float(h1 >> 8) * (1.0f / 16777216.0f);
          ex += roundf_(jitter * (2.0f * u0 - 1.0f));
          ey += roundf_(jitter * (2.0f * u1 - 1.0f));
        }
        s.at<cv::Vec2i>(y, x) = {clampi(ex, m, ew - 1 - m), clampi(ey, m, eh - 1 - m)};
      }
  }

  void correct(int level, int pass, int sub, int sub_grid, std::uint32_t seed, int n_random,
               float kappa_scale) override {
    const PixelLevelPlan& L = plan_.levels[level];
    cv::Mat& s = s_[level];
    const cv::Mat in = s.clone();
    const int w = s.cols, h = s.rows, ew = L.ex_size.width, eh = L.ex_size.height, m = L.margin, D = L.dims;
    const int n = int(L.offsets.size()), k = plan_.k;
    const int ox0 = sub % sub_grid, oy0 = sub / sub_grid;
    const bool masked = !L.tgt_mask.empty();
    std::vector<float> acc(D);
    for (int y = oy0; y < h; y += sub_grid)
      for (int x = ox0; x < w; x += sub_grid) {
        const std::size_t p = std::size_t(y) * w + x;
        if (masked && !L.tgt_mask[p]) continue;
        float fc = 1.0f, fs = 0.0f;
        if (plan_.frames) {
          fc = L.tgt_frame[p][0];
          fs = L.tgt_frame[p][1];
        }
        std::fill(acc.begin(), acc.end(), 0.0f);
        for (int j = 0; j < n; ++j) {
          const float ox = L.offsets[j][0], oy = L.offsets[j][1];
          int qx, qy;
          if (plan_.frames) {
            const float rx = fc * ox - fs * oy, ry = fs * ox + fc * oy;
            qx = x + roundf_(rx);
            qy = y + roundf_(ry);
          } else {
            qx = x + int(ox);
            qy = y + int(oy);
          }
          qx = clampi(qx, 0, w - 1);
          qy = clampi(qy, 0, h - 1);
          if (masked && !L.tgt_mask[std::size_t(qy) * w + qx]) {  // mirror through the centre, else the centre
            const int mx = clampi(2 * x - qx, 0, w - 1), my = clampi(2 * y - qy, 0, h - 1);
            const bool inside = L.tgt_mask[std::size_t(my) * w + mx] != 0;
            qx = inside ? mx : x;
            qy = inside ? my : y;
          }
          const cv::Vec2i sq = in.at<cv::Vec2i>(qy, qx);
          const cv::Vec4f lab = L.ex_lab[std::size_t(sq[1]) * ew + sq[0]];
          for (int c = 0; c < 3; ++c) {
            const float v = lab[c] - L.mean[3 * j + c];
            const float* pr = &L.projection[std::size_t(3 * j + c) * D];
            for (int d = 0; d < D; ++d) acc[d] += pr[d] * v;
          }
        }
        const int tbin = plan_.control ? L.tgt_bin[p] : 0;
        int best = -1;
        float best_d = std::numeric_limits<float>::infinity();
        auto eval = [&](int cand, float scale) {
          if (plan_.control && L.ex_bin[cand] != tbin) return;
          const float* f = &L.ex_feat[std::size_t(cand) * D];
          float dist = 0.0f;
          for (int d = 0; d < D; ++d) {
            const float t = acc[d] - f[d];
            dist += t * t;
          }
          dist *= scale;
          if (dist < best_d) {
            best_d = dist;
            best = cand;
          }
        };
        const cv::Vec2i cur = in.at<cv::Vec2i>(y, x);
        eval(cur[1] * ew + cur[0], 1.0f);
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            if (dx == 0 && dy == 0) continue;
            const int qx = x + dx, qy = y + dy;
            if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            if (masked && !L.tgt_mask[std::size_t(qy) * w + qx]) continue;
            const cv::Vec2i sq = in.at<cv::Vec2i>(qy, qx);
            int cx, cy;
            if (plan_.frames) {
              const cv::Vec2f e = L.ex_frame[std::size_t(sq[1]) * ew + sq[0]];
              const cv::Vec2f t = L.tgt_frame[std::size_t(qy) * w + qx];
              const float c = e[0] * t[0] + e[1] * t[1], sn = e[1] * t[0] - e[0] * t[1];
              const float rx = c * float(dx) - sn * float(dy), ry = sn * float(dx) + c * float(dy);
              cx = sq[0] - roundf_(rx);
              cy = sq[1] - roundf_(ry);
            } else {
              cx = sq[0] - dx;
              cy = sq[1] - dy;
            }
            cx = clampi(cx, m, ew - 1 - m);
            cy = clampi(cy, m, eh - 1 - m);
            const int* set = &L.sim[(std::size_t(cy) * ew + cx) * k];
            eval(set[0], 1.0f);
            for (int j = 1; j < k; ++j) eval(set[j], kappa_scale);
          }
        for (int r = 0; r < n_random; ++r) {
          const std::uint32_t h0 = hash32x4(seed, x, y, detail::pixelDraw(level, pass, sub, 2 * r));
          if (plan_.control) {
            const int start = L.bin_start[tbin], count = L.bin_start[tbin + 1] - start;
            eval(L.bin_pixels[start + int(hashBelow(h0, count))], kappa_scale);
          } else {
            const std::uint32_t h1 = hash32x4(seed, x, y, detail::pixelDraw(level, pass, sub, 2 * r + 1));
            const int cx = m + int(hashBelow(h0, ew - 2 * m)), cy = m + int(hashBelow(h1, eh - 2 * m));
            eval(cy * ew + cx, kappa_scale);
          }
        }
        if (best >= 0) s.at<cv::Vec2i>(y, x) = {best % ew, best / ew};
      }
  }

  cv::Mat coords(int level) override { return s_[level].clone(); }

 private:
  const PixelPlan& plan_;
  std::vector<cv::Mat> s_;
};

}  // namespace

namespace ref {

PixelSynthResult pixelSynth(const cv::Mat& exemplar, cv::Size size, const PixelSynthOptions& options, Rng& rng,
                            const PixelSynthInputs& inputs, const PixelLevelCallback& on_level) {
  const PixelPlan plan = detail::buildPixelPlan(exemplar, size, options, inputs);
  const std::uint32_t seed = rng.nextU32();
  RefBackend backend(plan);
  return detail::runPixelSynth(plan, options, seed, backend, on_level);
}

PixelSynthResult pixelSynthSequential(const cv::Mat& exemplar, cv::Size size, const PixelSynthOptions& options,
                                      Rng& rng, const PixelSynthInputs& inputs) {
  RETEX_CHECK_INPUT(inputs.exemplar_mask.empty(), "exemplar_mask", "the sequential synthesis takes no masks");
  RETEX_CHECK_INPUT(inputs.target_mask.empty(), "target_mask", "the sequential synthesis takes no masks");
  PixelSynthOptions o = options;
  o.k = 1;  // no similarity sets: the search is exhaustive
  const PixelPlan plan = detail::buildPixelPlan(exemplar, size, o, inputs);
  const int levels = int(plan.levels.size());
  std::vector<cv::Mat> out(levels);
  // Target control values per level (visiting order with control maps).
  std::vector<cv::Mat> tctl(levels);
  if (plan.control) {
    for (int l = 0; l < levels; ++l) {
      cv::Mat t = inputs.target_control;
      if (t.size() != plan.levels[l].tgt_size) cv::resize(inputs.target_control, t, plan.levels[l].tgt_size, 0, 0, cv::INTER_AREA);
      tctl[l] = t;
    }
  }
  for (int l = levels - 1; l >= 0; --l) {
    const PixelLevelPlan& L = plan.levels[l];
    const int w = L.tgt_size.width, h = L.tgt_size.height, ew = L.ex_size.width, eh = L.ex_size.height, m = L.margin;
    const bool coarsest = l == levels - 1;
    const int side = coarsest ? o.coarse_neighborhood : o.neighborhood, r = side / 2;
    // Current-level offsets.
    std::vector<cv::Point> cur;
    if (o.shape == PixelNeighborhood::LShaped) {
      for (int dy = -r; dy <= 0; ++dy)
        for (int dx = -r; dx <= r; ++dx)
          if (dy < 0 || dx < 0) cur.push_back({dx, dy});
    } else {
      for (const auto& v : L.offsets) cur.push_back({int(v[0]), int(v[1])});
    }
    std::vector<cv::Point> par;
    if (!coarsest) {
      const int pr = o.coarse_neighborhood / 2;
      for (int dy = -pr; dy <= pr; ++dy)
        for (int dx = -pr; dx <= pr; ++dx) par.push_back({dx, dy});
    }
    std::vector<int> cands;  // valid exemplar pixels
    for (int y = m; y < eh - m; ++y)
      for (int x = m; x < ew - m; ++x) cands.push_back(y * ew + x);
    // Noise start: random (bin-matching) exemplar pixels.
    cv::Mat& s = out[l];
    s.create(h, w, CV_32SC2);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        int e;
        if (plan.control) {
          const int b = L.tgt_bin[std::size_t(y) * w + x];
          e = L.bin_pixels[L.bin_start[b] + rng.uniformInt(0, L.bin_start[b + 1] - L.bin_start[b] - 1)];
        } else {
          e = cands[rng.uniformInt(0, int(cands.size()) - 1)];
        }
        s.at<cv::Vec2i>(y, x) = {e % ew, e / ew};
      }
    std::vector<int> order(std::size_t(w) * h);
    std::iota(order.begin(), order.end(), 0);
    if (plan.control)
      std::stable_sort(order.begin(), order.end(),
                       [&](int a, int b) { return tctl[l].at<float>(a / w, a % w) < tctl[l].at<float>(b / w, b % w); });
    std::vector<unsigned char> done(order.size(), 0);
    const bool masked = plan.control;  // non-scanline order: only already synthesized pixels count
    const PixelLevelPlan* P = coarsest ? nullptr : &plan.levels[l + 1];
    std::vector<cv::Vec3f> tv;
    std::vector<cv::Point> to;
    for (int p : order) {
      const int x = p % w, y = p / w;
      tv.clear();
      to.clear();
      for (const auto& d : cur) {
        const int qx = ((x + d.x) % w + w) % w, qy = ((y + d.y) % h + h) % h;
        if (masked && !done[std::size_t(qy) * w + qx]) continue;
        const cv::Vec2i sq = s.at<cv::Vec2i>(qy, qx);
        const cv::Vec4f c = L.ex_lab[std::size_t(sq[1]) * ew + sq[0]];
        tv.push_back({c[0], c[1], c[2]});
        to.push_back(d);
      }
      const std::size_t n_cur = tv.size();
      if (P) {
        const int pw = P->tgt_size.width, ph = P->tgt_size.height;
        for (const auto& d : par) {
          const int qx = ((x / 2 + d.x) % pw + pw) % pw, qy = ((y / 2 + d.y) % ph + ph) % ph;
          const cv::Vec2i sq = out[l + 1].at<cv::Vec2i>(qy, qx);
          const cv::Vec4f c = P->ex_lab[std::size_t(sq[1]) * P->ex_size.width + sq[0]];
          tv.push_back({c[0], c[1], c[2]});
          to.push_back(d);
        }
      }
      const int tbin = plan.control ? L.tgt_bin[p] : 0;
      int best = -1;
      if (tv.empty()) {
        best = plan.control ? L.bin_pixels[L.bin_start[tbin] + rng.uniformInt(0, L.bin_start[tbin + 1] - L.bin_start[tbin] - 1)]
                            : cands[rng.uniformInt(0, int(cands.size()) - 1)];
      } else {
        double best_d = std::numeric_limits<double>::infinity();
        const int* first = plan.control ? &L.bin_pixels[L.bin_start[tbin]] : cands.data();
        const int count = plan.control ? L.bin_start[tbin + 1] - L.bin_start[tbin] : int(cands.size());
        for (int ci = 0; ci < count; ++ci) {
          const int e = first[ci], ex = e % ew, ey = e / ew;
          double dist = 0;
          for (std::size_t i = 0; i < tv.size() && dist < best_d; ++i) {
            cv::Vec4f c;
            if (i < n_cur) {
              c = L.ex_lab[std::size_t(clampi(ey + to[i].y, 0, eh - 1)) * ew + clampi(ex + to[i].x, 0, ew - 1)];
            } else {
              const int pw = P->ex_size.width, ph = P->ex_size.height;
              c = P->ex_lab[std::size_t(clampi(ey / 2 + to[i].y, 0, ph - 1)) * pw + clampi(ex / 2 + to[i].x, 0, pw - 1)];
            }
            for (int k = 0; k < 3; ++k) dist += double(c[k] - tv[i][k]) * double(c[k] - tv[i][k]);
          }
          if (dist < best_d) {
            best_d = dist;
            best = e;
          }
        }
      }
      s.at<cv::Vec2i>(y, x) = {best % ew, best / ew};
      done[p] = 1;
    }
  }
  PixelSynthResult r;
  r.coords = out[0];
  r.image = detail::pixelLevelImage(plan.levels[0], r.coords);
  r.levels = levels;
  return r;
}

}  // namespace ref
}  // namespace retex
