#include "synth/inpaint.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <map>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "core/error.h"
#include "imgproc/pyramid.h"
#include "synth/backends.h"
#include "synth/maxflow.h"
#include "synth/period.h"
#include "synth/optimize.h"
#include "synth/vote.h"

namespace retex {

void InpaintOptions::check() const {
  RETEX_CHECK_ARG(patch_size >= 3 && patch_size <= 15 && patch_size % 2 == 1, "patch_size",
                  "patch_size must be odd and in [3, 15], got {}", patch_size);
  RETEX_CHECK_ARG(levels >= 0 && levels <= 16, "levels", "levels must be in [0, 16], got {}", levels);
  RETEX_CHECK_ARG(em_iterations >= 0 && em_iterations <= 100, "em_iterations",
                  "em_iterations must be in [0, 100], got {}", em_iterations);
  RETEX_CHECK_ARG(pm_iterations >= 0 && pm_iterations <= 100, "pm_iterations",
                  "pm_iterations must be in [0, 100], got {}", pm_iterations);
  RETEX_CHECK_ARG(weight_percentile > 0.0f && weight_percentile <= 1.0f, "weight_percentile",
                  "weight_percentile must be in (0, 1], got {}", weight_percentile);
  RETEX_CHECK_ARG(fine_weight_percentile > 0.0f && fine_weight_percentile <= 1.0f, "fine_weight_percentile",
                  "fine_weight_percentile must be in (0, 1], got {}", fine_weight_percentile);
  RETEX_CHECK_ARG(std::isfinite(confidence_gamma) && confidence_gamma >= 1.0f && confidence_gamma <= 10.0f,
                  "confidence_gamma", "confidence_gamma must be in [1, 10], got {}", confidence_gamma);
  RETEX_CHECK_ARG(std::isfinite(blend_falloff) && blend_falloff >= 0.0f, "blend_falloff",
                  "blend_falloff must be finite and >= 0, got {}", blend_falloff);
  RETEX_CHECK_ARG(relabel_labels >= 1 && relabel_labels <= 4096, "relabel_labels",
                  "relabel_labels must be in [1, 4096], got {}", relabel_labels);
  RETEX_CHECK_ARG(relabel_cycles >= 1 && relabel_cycles <= 100, "relabel_cycles",
                  "relabel_cycles must be in [1, 100], got {}", relabel_cycles);
  RETEX_CHECK_ARG(relabel_band >= 0, "relabel_band", "relabel_band must be >= 0, got {}", relabel_band);
  RETEX_CHECK_ARG(std::isfinite(relabel_lambda) && relabel_lambda >= 0.0f, "relabel_lambda",
                  "relabel_lambda must be finite and >= 0, got {}", relabel_lambda);
  RETEX_CHECK_ARG(std::isfinite(guide_weight) && guide_weight >= 0.0f, "guide_weight",
                  "guide_weight must be finite and >= 0, got {}", guide_weight);
  RETEX_CHECK_ARG(std::isfinite(min_coarse_depth) && min_coarse_depth >= 0.0f, "min_coarse_depth",
                  "min_coarse_depth must be finite and >= 0, got {}", min_coarse_depth);
  RETEX_CHECK_ARG(region_clusters >= 2 && region_clusters <= 16, "region_clusters",
                  "region_clusters must be in [2, 16], got {}", region_clusters);
}

namespace {

cv::Mat holeF(const cv::Mat& hole) {
  cv::Mat f;
  hole.convertTo(f, CV_32F, 1.0 / 255.0);
  return f;
}

cv::Mat knownF(const cv::Mat& hole) {
  cv::Mat f;
  cv::Mat known = hole == 0;
  known.convertTo(f, CV_32F, 1.0 / 255.0);
  return f;
}

int usableCount(const cv::Mat& hole, int p) { return cv::countNonZero(usableCentres(knownF(hole), hole.size(), p)); }
// The same for a mask of the pixels that may be copied (255 = yes).
int usableAllowed(const cv::Mat& allow, int p) { return cv::countNonZero(usableCentres(holeF(allow), allow.size(), p)); }

// Poisson (membrane) blending of the seam: the colour offset between the known ring
// around the hole and the synthesis' own continuation there is interpolated
// harmonically into the hole (Laplace equation, Dirichlet on the ring) and added.
// Only hole pixels change. Solved by red-black SOR from a coarse-to-fine initial guess.
void blendSeam(cv::Mat& image, const cv::Mat& continuation, const cv::Mat& hole, float falloff) {
  cv::Mat ring;
  cv::dilate(hole, ring, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  ring = ring & (hole == 0);
  cv::Mat offset(image.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (ring.at<uchar>(y, x)) offset.at<cv::Vec3f>(y, x) = image.at<cv::Vec3f>(y, x) - continuation.at<cv::Vec3f>(y, x);
  // Initial guess: normalized blur of the ring offsets at a few scales (fills smoothly).
  cv::Mat w, ringf;
  ring.convertTo(ringf, CV_32F, 1.0 / 255.0);
  cv::Mat guess = offset.clone();
  {
    cv::Mat num, den;
    const double sigma = std::max(2.0, std::sqrt(double(cv::countNonZero(hole))) / 4.0);
    cv::GaussianBlur(offset, num, {0, 0}, sigma);
    cv::GaussianBlur(ringf, den, {0, 0}, sigma);
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x)
        if (hole.at<uchar>(y, x)) {
          const float d = den.at<float>(y, x);
          guess.at<cv::Vec3f>(y, x) = d > 1e-8f ? num.at<cv::Vec3f>(y, x) / d : cv::Vec3f(0, 0, 0);
        }
  }
  // Red-black SOR on the hole pixels (neighbours outside the image are skipped:
  // Neumann at the image border).
  std::vector<cv::Point> pts;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (hole.at<uchar>(y, x)) pts.push_back({x, y});
  const int iters = 300;
  const float omega = 1.9f;
  for (int it = 0; it < iters; ++it)
    for (int colour = 0; colour < 2; ++colour)
      for (const cv::Point& p : pts) {
        if (((p.x + p.y) & 1) != colour) continue;
        cv::Vec3f sum(0, 0, 0);
        int n = 0;
        const int dx[4] = {-1, 1, 0, 0}, dy[4] = {0, 0, -1, 1};
        for (int k = 0; k < 4; ++k) {
          const int qx = p.x + dx[k], qy = p.y + dy[k];
          if (qx < 0 || qy < 0 || qx >= image.cols || qy >= image.rows) continue;
          sum += guess.at<cv::Vec3f>(qy, qx);
          ++n;
        }
        if (n == 0) continue;
        cv::Vec3f& g = guess.at<cv::Vec3f>(p.y, p.x);
        g += omega * (sum / float(n) - g);
      }
  // The offset fades with the depth into the hole: it hides the seam at the boundary and
  // leaves the interior an exact copy of known texture (a smooth offset there makes its
  // patches differ from every known one).
  cv::Mat depth;
  cv::distanceTransform(hole, depth, cv::DIST_L2, 3);
  for (const cv::Point& p : pts) {
    const float d = depth.at<float>(p.y, p.x);
    const float f = falloff > 0 ? std::exp(-d * d / (2 * falloff * falloff)) : 1.0f;
    image.at<cv::Vec3f>(p.y, p.x) += f * guess.at<cv::Vec3f>(p.y, p.x);
  }
}

// Shift-map style relabelling of the finest field (Pritch et al. 2009; labels as in He
// and Sun 2012, the dominant offsets): every hole pixel x takes a source position
// x + o(x), o from a label set, minimizing by alpha-expansion (Boykov et al. 2001)
//   sum_x  wd |L(x + o) - F(x)|²                                    stay near the EM result F
//        + wk / p² sum over known y in x's patch |L(y + o) - L(y)|²   continue the known side
//        + lambda sum over known 4-neighbours y |L(y + o) - L(y)|²
//   + lambda sum over hole 4-neighbour pairs (x, y) with o(x) != o(y) of the seam cost
//          |L(x + o(x)) - L(x + o(y))|² + |L(y + o(x)) - L(y + o(y))|²
// L the Lab image (known pixels exact, hole = F). A label is valid at x when x + o is a
// usable patch centre (its patch lies in the known region, so every term reads known
// pixels). Starts from the field's own offsets; labels: the `labels` most frequent
// offsets of the field. Returns the source positions (CV_32SC2, hole pixels set).
// The `n` most frequent offsets (match - position) of a field, ties by value (deterministic).
std::vector<cv::Point> dominantOffsets(const NnfMat& field, int n) {
  std::map<std::pair<int, int>, int> hist;
  for (int y = 0; y < field.match.rows; ++y)
    for (int x = 0; x < field.match.cols; ++x) {
      const cv::Vec2i m = field.match.at<cv::Vec2i>(y, x);
      if (m[0] >= 0) ++hist[{m[0] - x, m[1] - y}];
    }
  std::vector<std::pair<int, std::pair<int, int>>> ranked;
  for (const auto& [o, c] : hist) ranked.push_back({-c, o});
  std::sort(ranked.begin(), ranked.end());
  if (int(ranked.size()) > n) ranked.resize(std::size_t(n));
  std::vector<cv::Point> out;
  for (const auto& rk : ranked) out.push_back({rk.second.first, rk.second.second});
  return out;
}

// Every hole pixel of `current` (RGB float) takes the pixel its label (x, y of the source) names
// in `base`, the image as it was before any of them changed (a copy, not `current` itself).
void copyFromLabels(cv::Mat& current, const cv::Mat& base, const cv::Mat& labels, const cv::Mat& hole) {
  for (int y = 0; y < current.rows; ++y)
    for (int x = 0; x < current.cols; ++x)
      if (hole.at<uchar>(y, x)) {
        const cv::Vec2i s = labels.at<cv::Vec2i>(y, x);
        current.at<cv::Vec3f>(y, x) = base.at<cv::Vec3f>(s[1], s[0]);
      }
}

// This thread's CPU time (RETEX_PROFILE's relabelling figures; wall time lies on a shared machine).
double threadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

cv::Mat expansionLabels(const cv::Mat& lab, const cv::Mat& hole, const cv::Mat& usable, const NnfMat& field, int p,
                        float wd, float wk, float lambda, const std::vector<cv::Point>& label_set, int cycles,
                        int band) {
  const double t_start = threadCpuSeconds();
  const int w = lab.cols, h = lab.rows, r = p / 2;
  auto L = [&](int x, int y) -> const cv::Vec3f& { return lab.at<cv::Vec3f>(y, x); };
  auto d2 = [](const cv::Vec3f& a, const cv::Vec3f& b) {
    const cv::Vec3f d = a - b;
    return double(d.dot(d));
  };
  auto isKnown = [&](int x, int y) { return x >= 0 && y >= 0 && x < w && y < h && !hole.at<uchar>(y, x); };
  std::vector<cv::Point> pts;
  cv::Mat index(h, w, CV_32S, cv::Scalar(-1));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (hole.at<uchar>(y, x)) {
        index.at<int>(y, x) = int(pts.size());
        pts.push_back({x, y});
      }
  const int n = int(pts.size());
  cv::Mat near_known;
  cv::dilate(hole == 0, near_known, cv::getStructuringElement(cv::MORPH_RECT, {p, p}));
  // Current offsets.
  std::vector<cv::Point> off(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const cv::Vec2i m = field.match.at<cv::Vec2i>(pts[i].y, pts[i].x);
    off[std::size_t(i)] = {m[0] - pts[i].x, m[1] - pts[i].y};
  }
  auto valid = [&](const cv::Point& q, const cv::Point& o) {
    const int sx = q.x + o.x, sy = q.y + o.y;
    return sx >= 0 && sy >= 0 && sx < w && sy < h && usable.at<uchar>(sy, sx);
  };
  const int dx4[4] = {-1, 1, 0, 0}, dy4[4] = {0, 0, -1, 1};
  auto unary = [&](int i, const cv::Point& o) {
    const cv::Point q = pts[std::size_t(i)];
    double e = wd * d2(L(q.x + o.x, q.y + o.y), L(q.x, q.y));
    if (near_known.at<uchar>(q.y, q.x)) {
      double k = 0;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx)
          if (isKnown(q.x + dx, q.y + dy)) k += d2(L(q.x + o.x + dx, q.y + o.y + dy), L(q.x + dx, q.y + dy));
      e += wk * k / double(p * p);
      for (int k4 = 0; k4 < 4; ++k4)
        if (isKnown(q.x + dx4[k4], q.y + dy4[k4]))
          e += lambda * d2(L(q.x + o.x + dx4[k4], q.y + o.y + dy4[k4]), L(q.x + dx4[k4], q.y + dy4[k4]));
    }
    return e;
  };
  // Seam cost between pixel a (offset oa) and its neighbour b = a + d (offset ob).
  auto pair = [&](const cv::Point& a, const cv::Point& d, const cv::Point& oa, const cv::Point& ob) {
    if (oa == ob) return 0.0;
    const cv::Point b = a + d;
    return lambda * (d2(L(a.x + oa.x, a.y + oa.y), L(a.x + ob.x, a.y + ob.y)) +
                     d2(L(b.x + oa.x, b.y + oa.y), L(b.x + ob.x, b.y + ob.y)));
  };
  // Hole edges (right and down neighbours).
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < n; ++i) {
    const cv::Point q = pts[std::size_t(i)];
    if (q.x + 1 < w && index.at<int>(q.y, q.x + 1) >= 0) edges.push_back({i, index.at<int>(q.y, q.x + 1)});
    if (q.y + 1 < h && index.at<int>(q.y + 1, q.x) >= 0) edges.push_back({i, index.at<int>(q.y + 1, q.x)});
  }
  // Alpha-expansion (Boykov et al. 2001) with the Boykov-Kolmogorov max-flow (synth/maxflow.h)
  // on a graph built once. In each move only the pixels that can change take part: those
  // that may take alpha (a usable source) and do not have it already; the others keep their
  // offset, and their pair terms with the moving pixels are folded into those pixels' unary
  // terms (exact). With band > 0 a move is further restricted (Pritch et al.'s and He & Sun's
  // observation that the copies only change near their seams): to the pixels within `band` px
  // of a seam of the current labelling (a 4-neighbour in the hole with another offset) or of a
  // pixel whose patch reaches known pixels, and from the second cycle on to those within `band`
  // px of pixels whose offset changed since the label's previous move (none changed: the move
  // is skipped; it would return the same labelling). band = 0: every move over the whole hole.
  std::vector<double> u_cur(static_cast<std::size_t>(n)), u_alpha(static_cast<std::size_t>(n));
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& rg) {
    for (int i = rg.start; i < rg.end; ++i) u_cur[std::size_t(i)] = unary(i, off[std::size_t(i)]);
  });
  double e_cur = 0;
  for (int i = 0; i < n; ++i) e_cur += u_cur[std::size_t(i)];
  for (const auto& [i, j] : edges)
    e_cur += pair(pts[std::size_t(i)], pts[std::size_t(j)] - pts[std::size_t(i)], off[std::size_t(i)], off[std::size_t(j)]);
  const double inf = 1e12;
  std::vector<double> c0(static_cast<std::size_t>(n)), c1(static_cast<std::size_t>(n));
  std::vector<char> act(static_cast<std::size_t>(n)), to_alpha(static_cast<std::size_t>(n));
  std::vector<int> changed_at(static_cast<std::size_t>(n), 0), expanded_at(label_set.size(), -1);
  synth_detail::MaxFlow graph(n, edges);
  cv::Mat near_changed(h, w, CV_8UC1), near_seam(h, w, CV_8UC1);
  const cv::Rect roi = cv::boundingRect(hole);  // the band maps are dilated only over the hole's box
  bool seams_dirty = true;
  const cv::Mat band_kernel = cv::getStructuringElement(cv::MORPH_RECT, {2 * band + 1, 2 * band + 1});
  std::size_t band_nodes = 0;
  const bool profile = std::getenv("RETEX_PROFILE") != nullptr;
  double flow_s = 0;
  int moves = 0, skipped = 0;
  std::size_t moved_nodes = 0;
  int counter = 0;
  for (int cycle = 0; cycle < cycles; ++cycle) {
    bool improved = false;
    for (std::size_t k = 0; k < label_set.size(); ++k) {
      const cv::Point alpha = label_set[k];
      ++counter;
      const bool banded = cycle > 0 && band > 0;
      if (banded) {
        near_changed.setTo(0);
        bool anyc = false;
        for (int i = 0; i < n; ++i)
          if (changed_at[std::size_t(i)] > expanded_at[k]) {
            near_changed.at<uchar>(pts[std::size_t(i)].y, pts[std::size_t(i)].x) = 255;
            anyc = true;
          }
        if (!anyc) {
          expanded_at[k] = counter;
          ++skipped;
          continue;
        }
        cv::dilate(near_changed(roi), near_changed(roi), band_kernel);
      }
      if (band > 0 && seams_dirty) {
        near_seam.setTo(0);
        for (int i = 0; i < n; ++i) {
          const cv::Point q = pts[std::size_t(i)];
          bool seed = near_known.at<uchar>(q.y, q.x) != 0;
          for (int k4 = 0; k4 < 4 && !seed; ++k4) {
            const int qx = q.x + dx4[k4], qy = q.y + dy4[k4];
            if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            const int j = index.at<int>(qy, qx);
            seed = j >= 0 && off[std::size_t(j)] != off[std::size_t(i)];
          }
          if (seed) near_seam.at<uchar>(q.y, q.x) = 255;
        }
        cv::dilate(near_seam(roi), near_seam(roi), band_kernel);
        seams_dirty = false;
      }
      expanded_at[k] = counter;
      cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& rg) {
        for (int i = rg.start; i < rg.end; ++i) {
          const std::size_t si = std::size_t(i);
          const cv::Point q = pts[si];
          act[si] = off[si] != alpha && valid(q, alpha) && (band <= 0 || near_seam.at<uchar>(q.y, q.x)) &&
                    (!banded || near_changed.at<uchar>(q.y, q.x));
          c0[si] = u_cur[si];
          u_alpha[si] = act[si] ? unary(i, alpha) : inf;
          c1[si] = u_alpha[si];
        }
      });
      std::size_t n_act = 0;
      for (int i = 0; i < n; ++i) n_act += act[std::size_t(i)] ? 1 : 0;
      band_nodes += n_act;
      if (n_act == 0) continue;
      for (std::size_t e = 0; e < edges.size(); ++e) {
        const int i = edges[e].first, j = edges[e].second;
        const std::size_t si = std::size_t(i), sj = std::size_t(j);
        const bool ai = act[si] != 0, aj = act[sj] != 0;
        if (!ai && !aj) {
          graph.setEdge(e, 0.0, 0.0);
          continue;
        }
        const cv::Point a = pts[si], d = pts[sj] - a;
        const cv::Point fi = off[si], fj = off[sj];
        double A = pair(a, d, fi, fj);
        if (ai && aj) {
          const double B = pair(a, d, fi, alpha), C = pair(a, d, alpha, fj);
          double K = B + C - A;
          if (K < 0) {  // not submodular: truncate A (Rother et al. 2005)
            A = B + C;
            K = 0;
          }
          c0[si] += A;  // constant A on the pair: charged to "keep" of i and
          c1[si] += C;  // C - A + A to "switch" of i (E = A + (C-A) xi - C xj + K (1-xi) xj)
          c1[sj] -= C;
          graph.setEdge(e, K, 0.0);
        } else if (ai) {  // j keeps fj
          c0[si] += A;
          c1[si] += pair(a, d, alpha, fj);
          graph.setEdge(e, 0.0, 0.0);
        } else {  // i keeps fi
          c0[sj] += A;
          c1[sj] += pair(a, d, fi, alpha);
          graph.setEdge(e, 0.0, 0.0);
        }
      }
      for (int i = 0; i < n; ++i) {
        const std::size_t si = std::size_t(i);
        if (!act[si]) {
          graph.setTerminal(i, 0.0, 0.0);
          continue;
        }
        const double m = std::min(c0[si], c1[si]);
        graph.setTerminal(i, c1[si] - m, c0[si] - m);
      }
      const double t0 = threadCpuSeconds();
      graph.solve();
      flow_s += threadCpuSeconds() - t0;
      ++moves;
      // The energy change of the move: the moved pixels' unary terms and their edges' pair terms.
      double delta = 0;
      bool any = false;
      for (int i = 0; i < n; ++i) {
        const std::size_t si = std::size_t(i);
        to_alpha[si] = act[si] && !graph.inSourceSegment(i);
        if (to_alpha[si]) {
          delta += u_alpha[si] - u_cur[si];
          any = true;
        }
      }
      if (!any) continue;
      auto after = [&](std::size_t i) { return to_alpha[i] ? alpha : off[i]; };
      for (const auto& [i, j] : edges) {
        const std::size_t si = std::size_t(i), sj = std::size_t(j);
        if (!to_alpha[si] && !to_alpha[sj]) continue;
        const cv::Point a = pts[si], d = pts[sj] - a;
        delta += pair(a, d, after(si), after(sj)) - pair(a, d, off[si], off[sj]);
      }
      if (delta < -1e-9 * std::abs(e_cur)) {
        for (int i = 0; i < n; ++i) {
          const std::size_t si = std::size_t(i);
          if (!to_alpha[si]) continue;
          off[si] = alpha;
          u_cur[si] = u_alpha[si];
          changed_at[si] = counter;
          ++moved_nodes;
        }
        e_cur += delta;
        improved = true;
        seams_dirty = true;
      }
    }
    if (!improved) break;
  }
  if (profile)
    std::fprintf(stderr, "relabel: %d hole pixels, %d labels, %d moves (%d skipped), %.0f moving pixels per move, %zu pixel changes, max-flow %.3f s CPU, all %.3f s CPU "
                 "(this thread), energy %.6g\n",
                 n, int(label_set.size()), moves, skipped, double(band_nodes) / std::max(1, moves + skipped), moved_nodes, flow_s, threadCpuSeconds() - t_start, e_cur);
  cv::Mat labels = field.match.clone();
  for (int i = 0; i < n; ++i)
    labels.at<cv::Vec2i>(pts[std::size_t(i)].y, pts[std::size_t(i)].x) = {pts[std::size_t(i)].x + off[std::size_t(i)].x,
                                                                          pts[std::size_t(i)].y + off[std::size_t(i)].y};
  return labels;
}

}  // namespace

namespace {

// The completion driver on a backend (synth/backends.h): the device, or the host twins.
template <class B>
InpaintResult inpaintWith(const B& be, const cv::Mat& image_in, const cv::Mat& mask, const InpaintOptions& options,
                          std::uint64_t seed, const cv::Mat& source_in, const InpaintGuides& guides = {}) {
  using Image = typename B::Image;
  options.check();
  const int p = options.patch_size;
  const cv::Mat image = toRgb32(image_in, "image");
  RETEX_CHECK_INPUT(!mask.empty() && mask.type() == CV_8UC1, "mask", "mask must be a non-empty 8-bit one-channel image");
  RETEX_CHECK_INPUT(mask.size() == image.size(), "mask", "mask {}x{} differs from the image {}x{}", mask.cols, mask.rows,
                    image.cols, image.rows);
  RETEX_CHECK_INPUT(image.cols >= p && image.rows >= p, "image", "image {}x{} is smaller than the {}x{} patch",
                    image.cols, image.rows, p, p);
  const cv::Mat hole0 = (mask != 0);
  RETEX_CHECK_INPUT(cv::countNonZero(hole0) > 0, "mask", "mask is empty (nothing to fill)");
  const bool self = source_in.empty();
  cv::Mat source;
  if (self) {
    RETEX_CHECK_INPUT(usableCount(hole0, p) > 0, "mask", "the mask leaves no {}x{} patch fully in the known region", p, p);
  } else {
    source = toRgb32(source_in, "source_image");
    RETEX_CHECK_INPUT(source.cols >= p && source.rows >= p, "source_image", "source image {}x{} is smaller than the {}x{} patch",
                      source.cols, source.rows, p, p);
  }

  const bool guided = !guides.target.empty();
  if (guided) {
    RETEX_CHECK_INPUT(guides.target.depth() == CV_32F && guides.target.channels() <= 4 && guides.target.size() == image.size(),
                      "target_guide", "the target guide must be float with 1-4 channels at the image's size");
    if (!self)
      RETEX_CHECK_INPUT(guides.source.depth() == CV_32F && guides.source.channels() == guides.target.channels() &&
                            guides.source.size() == source.size(),
                        "source_guide", "the source guide must be float with the target guide's channels at the source's size");
  }
  // The pixels that may be copied (255), at the source's size (self: the image's): the known
  // ones, within the source mask and (option) the hole's own region. Empty = every source pixel.
  cv::Mat allow0;
  if (!guides.source_mask.empty()) {
    const cv::Size want = self ? image.size() : source.size();
    RETEX_CHECK_INPUT(guides.source_mask.type() == CV_8UC1 && guides.source_mask.size() == want, "source_mask",
                      "the source mask must be 8-bit one-channel at the {} size {}x{}", self ? "image's" : "source's",
                      want.width, want.height);
    allow0 = guides.source_mask != 0;
  }
  if (self) {
    cv::Mat a = hole0 == 0;
    if (!allow0.empty()) {
      a &= allow0;
      RETEX_CHECK_INPUT(usableAllowed(a, p) > 0, "source_mask", "the source mask leaves no {}x{} patch to copy", p, p);
    }
    if (options.source_region) {
      // Kept only when it leaves enough patches (a quarter of the hole's pixels, at least 64).
      const cv::Mat r = holeRegionMask(image, hole0, options.region_clusters, seed) & a;
      if (usableAllowed(r, p) >= std::max(64, cv::countNonZero(hole0) / 4)) a = r;
    }
    allow0 = a;
  } else if (!allow0.empty()) {
    RETEX_CHECK_INPUT(usableAllowed(allow0, p) > 0, "source_mask", "the source mask leaves no {}x{} patch to copy", p, p);
  }
  // The repeating pattern around the hole (periodic_start): a window of the hole's box
  // grown by its larger side on every side, the copyable pixels in it.
  PeriodEstimate period;
  if (options.periodic_start && self) {
    const cv::Rect bb = cv::boundingRect(hole0);
    const int grow = std::max(bb.width, bb.height);
    const cv::Rect win = cv::Rect(bb.x - grow, bb.y - grow, bb.width + 2 * grow, bb.height + 2 * grow) &
                         cv::Rect(0, 0, image.cols, image.rows);
    if (cv::countNonZero(allow0(win)) >= 16) {
      // Large windows are searched at most 512 px on the longer side (area-reduced; a pixel
      // counts when all its fine pixels do); the vectors are scaled back.
      const double f = std::min(1.0, 512.0 / double(std::max(win.width, win.height)));
      cv::Mat wi = image(win), wv = allow0(win);
      if (f < 1.0) {
        cv::resize(image(win), wi, {}, f, f, cv::INTER_AREA);
        cv::Mat vf;
        allow0(win).convertTo(vf, CV_32F, 1.0 / 255.0);
        cv::resize(vf, vf, wi.size(), 0, 0, cv::INTER_AREA);
        wv = vf > 0.999f;
      }
      if (cv::countNonZero(wv) >= 16) {
        PeriodOptions po;
        po.max_lag = std::max(4, std::min(wi.cols, wi.rows) / 2);
        period = detectPeriod(wi, wv, po);
        period.t1 /= float(f);
        period.t2 /= float(f);
      }
    }
  }
  // Pyramids: image (hole zeroed), hole, source, copyable pixels.
  std::vector<cv::Mat> img{image.clone()}, hole{hole0}, src{source}, allow{allow0};
  img[0].setTo(cv::Scalar::all(0), hole0);
  const int max_levels = options.levels > 0 ? options.levels : 16;
  const int min_side = options.levels > 0 ? p : std::max(24, 3 * p);
  while (int(img.size()) < max_levels) {
    const cv::Size next = pyrDownSize(img.back().size());
    if (std::min(next.width, next.height) < min_side) break;
    cv::Mat nh = ref::pyrDown(holeF(hole.back())) > 1e-6f;
    // A coarse pixel may be copied when every fine pixel under its filter may.
    cv::Mat na;
    if (!allow.back().empty()) na = (ref::pyrDown(holeF(allow.back() == 0)) > 1e-6f) == 0;
    if (self && usableAllowed(na, p) < std::max(64, int(nh.total() / 50))) break;
    if (options.levels == 0 && options.min_coarse_depth > 0) {
      // A level whose hole is thinner than this is left out: its fill (Telea, then EM
      // with patches as wide as the hole) is a blurrier start than one level finer.
      cv::Mat dt;
      cv::distanceTransform(nh, dt, cv::DIST_L2, 3);
      double dmax = 0;
      cv::minMaxLoc(dt, nullptr, &dmax);
      if (dmax < double(options.min_coarse_depth)) break;
    }
    cv::Mat ns;
    if (!self) {
      const cv::Size s2 = pyrDownSize(src.back().size());
      if (std::min(s2.width, s2.height) < p) break;
      cv::pyrDown(src.back(), ns);
    }
    cv::Mat ni;
    cv::pyrDown(img.back(), ni);
    ni.setTo(cv::Scalar::all(0), nh);
    img.push_back(ni);
    hole.push_back(nh);
    src.push_back(ns);
    allow.push_back(na);
  }
  const int L = int(img.size());
  // Guide pyramids (area-downsampled to every level's size).
  std::vector<cv::Mat> tguide, sguide;
  if (guided)
    for (int l = 0; l < L; ++l) {
      cv::Mat t, sg;
      cv::resize(guides.target, t, img[size_t(l)].size(), 0, 0, cv::INTER_AREA);
      tguide.push_back(t);
      if (!self) cv::resize(guides.source, sg, src[size_t(l)].size(), 0, 0, cv::INTER_AREA);
      sguide.push_back(self ? t : sg);
    }
  const auto emIterations = [&](int l) { return options.em_iterations > 0 ? options.em_iterations : (l == L - 1 ? 8 : 5); };
  // Lattice shifts of the detected period at level l (periodic_start): a t1 + b t2 scaled to
  // the level, rounded, no longer than the hole's larger side + two periods, shortest first.
  const auto latticeLabels = [&](int l, std::size_t max_n) {
    std::vector<cv::Point> out;
    if (!period.periodic) return out;
    const double f = double(img[std::size_t(l)].cols) / double(image.cols);
    const cv::Rect bb = cv::boundingRect(hole[std::size_t(l)]);
    const double reach = std::max(bb.width, bb.height) + 2.0 * double(period.extent()) * f;
    const double tmin = std::min(cv::norm(period.t1), cv::norm(period.t2)) * f;
    const int K = std::min(12, int(std::ceil(reach / std::max(1.0, tmin))) + 1);
    std::vector<std::pair<double, std::pair<int, int>>> cand;
    for (int b = -K; b <= K; ++b)
      for (int a = -K; a <= K; ++a) {
        const double vx = f * (a * double(period.t1[0]) + b * double(period.t2[0]));
        const double vy = f * (a * double(period.t1[1]) + b * double(period.t2[1]));
        const double len = std::hypot(vx, vy);
        const int qx = int(std::lround(vx)), qy = int(std::lround(vy));
        if ((qx == 0 && qy == 0) || len > reach) continue;
        cand.push_back({len, {qx, qy}});
      }
    std::sort(cand.begin(), cand.end());
    for (const auto& c : cand) {
      const cv::Point q(c.second.first, c.second.second);
      if (std::find(out.begin(), out.end(), q) == out.end()) out.push_back(q);
      if (out.size() >= max_n) break;
    }
    return out;
  };
  // Vote quantiles: per level (the finest sharper), or annealed over every step (anneal).
  std::size_t total_steps = 0, step_index = 0;
  for (int l = 0; l < L; ++l) total_steps += std::size_t(1 + emIterations(l));
  // Progress units: a step at level l weighs its pixels (in 1024s, at least 1).
  std::vector<std::size_t> unit(static_cast<std::size_t>(L));
  std::size_t total_units = 0, done_units = 0;
  for (int l = 0; l < L; ++l) {
    unit[std::size_t(l)] = std::max<std::size_t>(1, img[std::size_t(l)].total() / 1024);
    total_units += unit[std::size_t(l)] * std::size_t(1 + emIterations(l));
  }
  const bool relabels = options.relabel && self;
  if (relabels) total_units += 3 * unit[0];
  const auto stepDone = [&](std::size_t units) {
    done_units += units;
    if (options.on_progress) options.on_progress(done_units, total_units);
  };

  Rng rng(seed);
  InpaintResult result;
  typename B::Field nnf;
  cv::Mat current;  // filled image at the current level
  const cv::Mat dil_kernel = cv::getStructuringElement(cv::MORPH_RECT, {p, p});
  for (int l = L - 1; l >= 0; --l) {
    const cv::Size ts = img[l].size();
    cv::Mat band;
    cv::dilate(hole[l], band, dil_kernel);
    typename B::Inputs in;
    in.target_mask = be.upload(holeF(band));
    const Image dsrc = be.upload(self ? img[l] : src[l]);
    if (!allow[std::size_t(l)].empty()) in.source_mask = be.upload(holeF(allow[std::size_t(l)]));
    if (guided) {
      in.target_guide = be.upload(tguide[size_t(l)]);
      in.source_guide = be.upload(sguide[size_t(l)]);
    }
    const typename B::Mask vmask = be.byteMask(hole[l]);
    // Depth of every pixel into the hole (0 on known pixels): Wexler's confidence.
    cv::Mat depth;
    cv::distanceTransform(hole[l], depth, cv::DIST_L2, 3);
    const Image ddepth = be.upload(depth);
    float quantile = l == 0 ? options.fine_weight_percentile : options.weight_percentile;
    // The completion weights of the current field, then the vote where `mask` is set.
    auto weightedVote = [&](const Image& base, const typename B::Mask& mask) {
      const float sigma2 = distanceQuantile(be.fieldMat(nnf), quantile);
      const typename B::Weights w = be.weights(nnf, ddepth, sigma2, options.confidence_gamma);
      return be.voteWeighted(dsrc, nnf, w, p, base, mask);
    };
    auto mstep = [&](const Image& base) {  // hole pixels only
      if (options.anneal) {
        const double t = total_steps > 1 ? double(step_index) / double(total_steps - 1) : 1.0;
        quantile = float(std::exp(std::log(double(options.weight_percentile)) +
                                  t * (std::log(double(options.fine_weight_percentile)) -
                                       std::log(double(options.weight_percentile)))));
      }
      ++step_index;
      return weightedVote(base, vmask);
    };
    PatchMatchOptions pm;
    pm.patch_size = p;
    if (guided) pm.guide_weight = options.guide_weight;
    // The level's source (features, usable centres) is packed once for all its match calls.
    const typename B::Source psrc = be.prepare(dsrc, pm, in);
    const bool coarsest = l == L - 1;
    Image dimg;
    if (coarsest) {
      // A smooth first guess of the hole (Telea), 8-bit at the coarsest level only.
      cv::Mat u8, filled, back;
      img[l].convertTo(u8, CV_8UC3, 255.0);
      cv::inpaint(u8, hole[l], filled, 3, cv::INPAINT_TELEA);
      filled.convertTo(back, CV_32FC3, 1.0 / 255.0);
      current = img[l].clone();
      back.copyTo(current, hole[l]);
      dimg = be.upload(current);
      // Matches of the smooth guess, each hole pixel copying its own match: a start
      // with texture (a mean vote of them stays smooth, and EM keeps it smooth).
      pm.iterations = 5;
      nnf = be.match(psrc, dimg, pm, rng, in, nullptr);
      const std::vector<cv::Point> lattice = latticeLabels(l, 256);
      if (!lattice.empty()) {
        // Repeating pattern: the relabelling chooses per hole pixel a lattice shift (the
        // pattern's period and phase) near the smooth guess and seamless with its
        // neighbours and the known side; each hole pixel copies it.
        cv::Mat labc;
        cv::cvtColor(current, labc, cv::COLOR_RGB2Lab);
        NnfMat f = be.fieldMat(nnf);
        const cv::Mat usable = usableCentres(holeF(allow[std::size_t(l)]), ts, p);
        const cv::Mat labels =
            expansionLabels(labc, hole[l], usable, f, p, 1.0f, 1.0f, options.relabel_lambda, lattice, options.relabel_cycles,
                            options.relabel_band);
        copyFromLabels(current, current.clone(), labels, hole[l]);
        labels.copyTo(f.match, hole[l]);
        dimg = be.upload(current);
        pm.iterations = 0;
        const typename B::Field init = be.field(f);
        nnf = be.match(psrc, dimg, pm, rng, in, &init);
      } else {
        VoteOptions copy;
        copy.patch_size = 1;
        dimg = be.vote(dsrc, nnf, copy, dimg, vmask);
      }
    } else {
      cv::Mat up;
      cv::pyrUp(current, up, ts);
      current = img[l].clone();
      up.copyTo(current, hole[l]);
      const Image dup = be.upload(current);
      const NnfMat coarse_nnf = be.fieldMat(nnf);
      const typename B::Field init = be.field(upsampleNnf(coarse_nnf, ts, (self ? img[l] : src[l]).size(), p));
      pm.iterations = 0;
      nnf = be.match(psrc, dup, pm, rng, in, &init);
      dimg = mstep(dup);
    }
    stepDone(unit[std::size_t(l)]);
    const int em = emIterations(l);
    for (int it = 0; it < em; ++it) {
      pm.iterations = options.pm_iterations > 0 ? options.pm_iterations : 2;
      pm.max_jump = 8;
      nnf = be.match(psrc, dimg, pm, rng, in, &nnf);
      dimg = mstep(dimg);
      stepDone(unit[std::size_t(l)]);
    }
    if (l == 0) {
      cv::Mat continuation;
      const bool relabel = relabels;
      if (options.blend && !relabel) {
        // The synthesis' continuation onto the known ring (all votes, no mask).
        cv::Mat ring;
        cv::dilate(hole[l], ring, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
        continuation = be.download(weightedVote(dimg, be.byteMask(ring)));
      }
      if (relabel) {
        // Shift-map style relabelling (expansionLabels), then each hole pixel copies its label.
        current = be.download(dimg);
        cv::Mat lab;
        cv::cvtColor(current, lab, cv::COLOR_RGB2Lab);
        NnfMat f = be.fieldMat(nnf);
        const cv::Mat usable = usableCentres(holeF(allow[std::size_t(l)]), ts, p);
        std::vector<cv::Point> label_set = dominantOffsets(f, options.relabel_labels);
        for (const cv::Point& q : latticeLabels(0, 24))
          if (std::find(label_set.begin(), label_set.end(), q) == label_set.end()) label_set.push_back(q);
        const cv::Mat labels = expansionLabels(lab, hole[l], usable, f, p, 1.0f, 1.0f, options.relabel_lambda, label_set,
                                               options.relabel_cycles, options.relabel_band);
        const cv::Mat base = current.clone();
        copyFromLabels(current, base, labels, hole[l]);
        labels.copyTo(f.match, hole[l]);
        nnf = be.field(f);
        stepDone(3 * unit[0]);
        if (options.blend) {
          // The copies' own continuation onto the known ring: mean over the hole 4-neighbours.
          continuation = current.clone();
          const int dx4[4] = {-1, 1, 0, 0}, dy4[4] = {0, 0, -1, 1};
          for (int y = 0; y < ts.height; ++y)
            for (int x = 0; x < ts.width; ++x) {
              if (hole[l].at<uchar>(y, x)) continue;
              cv::Vec3f sum(0, 0, 0);
              int n = 0;
              for (int k = 0; k < 4; ++k) {
                const int hx = x + dx4[k], hy = y + dy4[k];
                if (hx < 0 || hy < 0 || hx >= ts.width || hy >= ts.height || !hole[l].at<uchar>(hy, hx)) continue;
                const cv::Vec2i s = labels.at<cv::Vec2i>(hy, hx);
                sum += base.at<cv::Vec3f>(s[1] - dy4[k], s[0] - dx4[k]);
                ++n;
              }
              if (n) continuation.at<cv::Vec3f>(y, x) = sum / float(n);
            }
        }
      } else {
        if (options.final_copy) {
          VoteOptions copy;
          copy.patch_size = 1;
          dimg = be.vote(dsrc, nnf, copy, dimg, vmask);
        }
        current = be.download(dimg);
      }
      if (options.blend) {
        blendSeam(current, continuation, hole[l], options.blend_falloff);
        // The added offset can overshoot the colour range where the continuation and the
        // ring disagree strongly; images are [0, 1] (known pixels are restored below).
        cv::max(current, 0.0, current);
        cv::min(current, 1.0, current);
      }
    } else {
      current = be.download(dimg);
    }
    result.scales.push_back(current.clone());
  }
  result.image = current;
  image.copyTo(result.image, hole0 == 0);  // known pixels exactly as given
  result.scales.back() = result.image.clone();
  result.nnf = be.fieldMat(nnf);
  return result;
}

}  // namespace

InpaintResult inpaint(cl::Context& ctx, const cv::Mat& image, const cv::Mat& mask, const InpaintOptions& options,
                      std::uint64_t seed, const cv::Mat& source_image) {
  return inpaintWith(synth_detail::DeviceBackend{ctx}, image, mask, options, seed, source_image);
}

InpaintResult inpaint(cl::Context& ctx, const cv::Mat& image, const cv::Mat& mask, const InpaintOptions& options,
                      std::uint64_t seed, const cv::Mat& source_image, const InpaintGuides& guides) {
  return inpaintWith(synth_detail::DeviceBackend{ctx}, image, mask, options, seed, source_image, guides);
}

namespace ref {
InpaintResult inpaint(const cv::Mat& image, const cv::Mat& mask, const InpaintOptions& options, std::uint64_t seed,
                      const cv::Mat& source_image) {
  return inpaintWith(synth_detail::HostBackend{}, image, mask, options, seed, source_image);
}
InpaintResult inpaint(const cv::Mat& image, const cv::Mat& mask, const InpaintOptions& options, std::uint64_t seed,
                      const cv::Mat& source_image, const InpaintGuides& guides) {
  return inpaintWith(synth_detail::HostBackend{}, image, mask, options, seed, source_image, guides);
}
}  // namespace ref

float distanceQuantile(const NnfMat& nnf, float quantile) {
  RETEX_CHECK_ARG(quantile > 0.0f && quantile <= 1.0f, "quantile", "quantile must be in (0, 1], got {}", quantile);
  std::vector<float> d;
  d.reserve(nnf.match.total());
  for (int y = 0; y < nnf.match.rows; ++y)
    for (int x = 0; x < nnf.match.cols; ++x)
      if (nnf.match.at<cv::Vec2i>(y, x)[0] >= 0) d.push_back(nnf.distance.at<float>(y, x));
  if (d.empty()) return 1.0f;
  const std::size_t k = std::min(d.size() - 1, std::size_t(double(quantile) * double(d.size())));
  std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(k), d.end());
  return std::max(1e-3f, d[k]);
}

cl::Buffer completionWeights(const Nnf& nnf, const cl::DeviceImage& depth, float sigma2, float gamma) {
  RETEX_CHECK_INPUT(nnf.width > 0 && nnf.height > 0, "nnf", "weights need a non-empty field");
  RETEX_CHECK_INPUT(depth.width() == nnf.width && depth.height() == nnf.height && depth.channels() == 1, "depth",
                    "depth {}x{}x{} differs from the field {}x{}", depth.width(), depth.height(), depth.channels(),
                    nnf.width, nnf.height);
  RETEX_CHECK_ARG(std::isfinite(sigma2) && sigma2 > 0.0f, "sigma2", "sigma2 must be finite and > 0, got {}", sigma2);
  RETEX_CHECK_ARG(std::isfinite(gamma) && gamma >= 1.0f, "gamma", "gamma must be finite and >= 1, got {}", gamma);
  cl::Context& ctx = depth.context();
  const int n = nnf.width * nnf.height;
  cl::Buffer w(ctx, std::size_t(n) * sizeof(float));
  auto k = ctx.kernel("synth/inpaint", "inpaint_weights", {});
  ctx.run(k, {std::size_t(n), 1}, nnf.match, nnf.distance, depth, n, 1.0f / (2.0f * sigma2), std::log(gamma), w);
  return w;
}

InpaintQuality inpaintQuality(cl::Context& ctx, const cv::Mat& result_in, const cv::Mat& original_in, const cv::Mat& mask) {
  const cv::Mat result = toRgb32(result_in, "result"), original = toRgb32(original_in, "original");
  RETEX_CHECK_INPUT(result.size() == original.size() && mask.size() == result.size() && mask.type() == CV_8UC1, "mask",
                    "result, original and mask must have the same size");
  const cv::Mat hole = mask != 0;
  InpaintQuality q;
  // PSNR inside the hole.
  double se = 0;
  std::size_t n = 0;
  bool same = true;
  for (int y = 0; y < result.rows; ++y)
    for (int x = 0; x < result.cols; ++x) {
      const cv::Vec3f a = result.at<cv::Vec3f>(y, x), b = original.at<cv::Vec3f>(y, x);
      if (hole.at<uchar>(y, x)) {
        for (int c = 0; c < 3; ++c) se += double(a[c] - b[c]) * (a[c] - b[c]);
        n += 3;
      } else if (a != b) {
        same = false;
      }
    }
  q.known_unchanged = same;
  const double mse = n ? se / double(n) : 0.0;
  q.psnr = mse > 0 ? 10.0 * std::log10(1.0 / mse) : 99.0;
  // Sharpness: mean Sobel gradient magnitude of the luminance inside / outside.
  cv::Mat gray, gx, gy, mag;
  cv::cvtColor(result, gray, cv::COLOR_RGB2GRAY);
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, mag);
  const double in = cv::mean(mag, hole)[0], out = cv::mean(mag, hole == 0)[0];
  q.sharpness = out > 0 ? in / out : 0.0;
  // Coherence: hole-centred patches (fully inside the image) to patches fully in the known region.
  const int p = 7, r = p / 2;
  cv::Mat centres = cv::Mat::zeros(hole.size(), CV_8UC1);
  if (hole.cols > 2 * r && hole.rows > 2 * r)
    hole(cv::Rect(r, r, hole.cols - 2 * r, hole.rows - 2 * r)).copyTo(centres(cv::Rect(r, r, hole.cols - 2 * r, hole.rows - 2 * r)));
  PatchMatchOptions pm;
  pm.patch_size = p;
  pm.iterations = 16;
  PatchMatchInputs pin;
  pin.source_mask = cl::DeviceImage::upload(ctx, knownF(hole));
  pin.target_mask = cl::DeviceImage::upload(ctx, holeF(centres));
  const cl::DeviceImage d = cl::DeviceImage::upload(ctx, result);
  const double pairs = double(cv::countNonZero(centres)) * double(cv::countNonZero(usableCentres(knownF(hole), hole.size(), p)));
  Rng rng(1);
  const NnfMat f = (pairs <= 1e8 ? exactNnf(d, d, pm, pin) : patchmatch(d, d, pm, rng, pin)).download();
  cv::Mat inner;  // centres whose whole patch lies in the hole
  cv::erode(hole, inner, cv::getStructuringElement(cv::MORPH_RECT, {p, p}), {-1, -1}, 1, cv::BORDER_CONSTANT, 0);
  double sum = 0, sum_seam = 0;
  std::size_t m = 0, m_seam = 0;
  for (int y = 0; y < f.match.rows; ++y)
    for (int x = 0; x < f.match.cols; ++x)
      if (f.match.at<cv::Vec2i>(y, x)[0] >= 0) {
        const double e = std::sqrt(double(f.distance.at<float>(y, x)) / double(p * p * 3));
        sum += e;
        ++m;
        if (!inner.at<uchar>(y, x)) {
          sum_seam += e;
          ++m_seam;
        }
      }
  q.coherence = m ? sum / double(m) : 0.0;
  q.coherence_seam = m_seam ? sum_seam / double(m_seam) : 0.0;
  q.coherence_interior = m > m_seam ? (sum - sum_seam) / double(m - m_seam) : 0.0;
  return q;
}

}  // namespace retex

namespace retex {

cv::Mat holeRegionMask(const cv::Mat& image_in, const cv::Mat& hole_in, int clusters, std::uint64_t seed) {
  RETEX_CHECK_ARG(clusters >= 2 && clusters <= 16, "clusters", "clusters must be in [2, 16], got {}", clusters);
  const cv::Mat image = toRgb32(image_in, "image");
  RETEX_CHECK_INPUT(!hole_in.empty() && hole_in.type() == CV_8UC1 && hole_in.size() == image.size(), "mask",
                    "the hole must be 8-bit one-channel at the image's size");
  const cv::Mat hole_full = hole_in != 0;
  RETEX_CHECK_INPUT(cv::countNonZero(hole_full) > 0, "mask", "the hole is empty");
  // Working copy, at most 256 px on the longer side.
  const double s = std::min(1.0, 256.0 / double(std::max(image.cols, image.rows)));
  cv::Mat img, hole;
  if (s < 1.0) {
    cv::resize(image, img, {}, s, s, cv::INTER_AREA);
    cv::Mat hf;
    hole_full.convertTo(hf, CV_32F, 1.0 / 255.0);
    cv::resize(hf, hf, img.size(), 0, 0, cv::INTER_AREA);
    hole = hf > 1e-6f;  // a working pixel touching the hole is hole
  } else {
    img = image;
    hole = hole_full;
  }
  if (cv::countNonZero(hole) == int(hole.total())) return cv::Mat::zeros(image.size(), CV_8UC1);
  cv::Mat lab;
  cv::cvtColor(img, lab, cv::COLOR_RGB2Lab);
  cv::Mat known;
  cv::Mat(hole == 0).convertTo(known, CV_32F, 1.0 / 255.0);
  // Normalized Gaussian windows over the known pixels: local mean Lab and std of L.
  const double sigma = 3.0;
  cv::Mat kb;
  cv::GaussianBlur(known, kb, {0, 0}, sigma);
  cv::max(kb, 1e-6, kb);
  std::vector<cv::Mat> ch;
  cv::split(lab, ch);
  cv::Mat feats[4];
  for (int c = 0; c < 3; ++c) {
    cv::Mat b;
    cv::GaussianBlur(ch[std::size_t(c)].mul(known), b, {0, 0}, sigma);
    feats[c] = b / kb;
  }
  {
    cv::Mat b;
    cv::GaussianBlur(ch[0].mul(ch[0]).mul(known), b, {0, 0}, sigma);
    cv::Mat var = b / kb - feats[0].mul(feats[0]);
    cv::max(var, 0.0, var);
    cv::sqrt(var, feats[3]);
  }
  std::vector<cv::Point> pts;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      if (!hole.at<uchar>(y, x)) pts.push_back({x, y});
  const int n = int(pts.size());
  const int k = std::min(clusters, n);
  cv::Mat samples(n, 4, CV_32F);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 4; ++c) samples.at<float>(i, c) = feats[c].at<float>(pts[std::size_t(i)].y, pts[std::size_t(i)].x);
  cv::Mat assign, centres;
  {
    const std::uint64_t saved = cv::theRNG().state;
    cv::theRNG().state = seed ? seed : 1;
    cv::kmeans(samples, k, assign, cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.1), 2,
               cv::KMEANS_PP_CENTERS, centres);
    cv::theRNG().state = saved;
  }
  cv::Mat label(img.size(), CV_32S, cv::Scalar(-1));
  for (int i = 0; i < n; ++i) label.at<int>(pts[std::size_t(i)].y, pts[std::size_t(i)].x) = assign.at<int>(i);
  // The ring of known pixels around the hole, as wide as the hole's largest depth (>= 4 px).
  cv::Mat dt_in, dt_out;
  cv::distanceTransform(hole, dt_in, cv::DIST_L2, 3);
  double depth = 0;
  cv::minMaxLoc(dt_in, nullptr, &depth);
  cv::distanceTransform(hole == 0, dt_out, cv::DIST_L2, 3);
  const float ring_w = float(std::max(4.0, depth));
  const cv::Mat ring = (dt_out <= ring_w) & (hole == 0);
  std::vector<int> count(std::size_t(k), 0);
  int ring_n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      if (ring.at<uchar>(y, x)) {
        ++count[std::size_t(label.at<int>(y, x))];
        ++ring_n;
      }
  std::vector<char> mine(std::size_t(k), 0);
  for (int c = 0; c < k; ++c) mine[std::size_t(c)] = ring_n > 0 && count[std::size_t(c)] >= 0.1 * ring_n;
  cv::Mat region(img.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const int c = label.at<int>(y, x);
      if (c >= 0 && mine[std::size_t(c)]) region.at<uchar>(y, x) = 255;
    }
  // Only the connected parts that touch the ring.
  cv::Mat comp;
  const int ncomp = cv::connectedComponents(region, comp, 8, CV_32S);
  std::vector<char> touch(std::size_t(ncomp), 0);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      if (ring.at<uchar>(y, x) && region.at<uchar>(y, x)) touch[std::size_t(comp.at<int>(y, x))] = 1;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      if (region.at<uchar>(y, x) && !touch[std::size_t(comp.at<int>(y, x))]) region.at<uchar>(y, x) = 0;
  cv::Mat out;
  if (s < 1.0)
    cv::resize(region, out, image.size(), 0, 0, cv::INTER_NEAREST);
  else
    out = region;
  out.setTo(0, hole_full);
  return out;
}

}  // namespace retex
