#include "pipelines/retexture/video.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <tuple>
#include <limits>
#include <numeric>

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "io/exr.h"
#include "io/image.h"
#include "pipelines/retexture/video_visibility.h"

namespace retex::retexture {

namespace {

struct Clock {
  std::chrono::steady_clock::time_point t = std::chrono::steady_clock::now();
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - t).count();
    t = now;
    return ms;
  }
};

double area2(const cv::Point2f& a, const cv::Point2f& b, const cv::Point2f& c) {
  return double(b.x - a.x) * double(c.y - a.y) - double(b.y - a.y) * double(c.x - a.x);
}

// Calls f(x, y, triangle, l0, l1, l2) for every pixel centre inside a triangle (positive or
// negative orientation; degenerate ones skipped), barycentric weights summing to 1.
template <typename F>
void rasterize(const std::vector<cv::Vec3i>& triangles, const std::vector<cv::Point2f>& p, cv::Size size, F&& f) {
  for (size_t t = 0; t < triangles.size(); ++t) {
    const cv::Point2f a = p[size_t(triangles[t][0])], b = p[size_t(triangles[t][1])], c = p[size_t(triangles[t][2])];
    const double area = area2(a, b, c);
    if (!(std::abs(area) > 1e-12)) continue;
    const int x0 = std::max(0, int(std::ceil(std::min({a.x, b.x, c.x}) - 1e-6f)));
    const int x1 = std::min(size.width - 1, int(std::floor(std::max({a.x, b.x, c.x}) + 1e-6f)));
    const int y0 = std::max(0, int(std::ceil(std::min({a.y, b.y, c.y}) - 1e-6f)));
    const int y1 = std::min(size.height - 1, int(std::floor(std::max({a.y, b.y, c.y}) + 1e-6f)));
    const double eps = -1e-9;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const cv::Point2f q = {float(x), float(y)};
        const double l0 = area2(b, c, q) / area, l1 = area2(c, a, q) / area;
        const double l2 = 1.0 - l0 - l1;
        if (l0 < eps || l1 < eps || l2 < eps) continue;
        f(x, y, int(t), l0, l1, l2);
      }
  }
}

// Mesh adjacency (1-rings) from the edges.
std::vector<std::vector<int>> adjacency(const RoiMesh& mesh) {
  std::vector<std::vector<int>> adj(mesh.vertices.size());
  for (const auto& e : mesh.edges) {
    adj[size_t(e[0])].push_back(e[1]);
    adj[size_t(e[1])].push_back(e[0]);
  }
  return adj;
}

// Positions of the points marked invalid re-estimated from valid ones: the confidence- and
// inverse-distance-weighted motion (since `prev`) of the valid vertices in the nearest ring
// of the mesh that has any (up to 6 rings), distance measured at `prev`. None found: `prev`.
void fillFromNeighbours(const std::vector<std::vector<int>>& adj, const std::vector<cv::Point2f>& prev,
                        std::vector<video::TrackedPoint>& pts) {
  const size_t n = pts.size();
  std::vector<cv::Point2f> out(n);
  std::vector<int> mark(n, -1);
  for (size_t i = 0; i < n; ++i) {
    if (pts[i].valid) continue;
    std::vector<int> ring{int(i)};
    mark[i] = int(i);
    cv::Point2d sum(0, 0);
    double wsum = 0;
    for (int r = 0; r < 6 && wsum == 0 && !ring.empty(); ++r) {
      std::vector<int> next;
      for (int v : ring)
        for (int u : adj[size_t(v)])
          if (mark[size_t(u)] != int(i)) {
            mark[size_t(u)] = int(i);
            next.push_back(u);
          }
      for (int u : next) {
        const auto& q = pts[size_t(u)];
        if (!q.valid) continue;
        const double d = std::max(1e-3, double(cv::norm(prev[size_t(u)] - prev[i])));
        const double w = std::max(1e-3, double(q.confidence)) / d;
        sum += w * cv::Point2d(q.pos - prev[size_t(u)]);
        wsum += w;
      }
      ring = std::move(next);
    }
    out[i] = wsum > 0 ? prev[i] + cv::Point2f(float(sum.x / wsum), float(sum.y / wsum)) : prev[i];
  }
  for (size_t i = 0; i < n; ++i)
    if (!pts[i].valid) pts[i].pos = out[i];
}

// Visibility shifting state (§4.2) shared by every pass of one clip. Points are the mesh's
// vertices (0..n0-1) and the re-inserted ones appended after them; each has one validity span.
struct VisState {
  const VisibilityOptions* o = nullptr;
  VisibilityModel model;
  const std::vector<cv::Vec3i>* base_tris = nullptr;  // the key-frame topology over the mesh's vertices
  std::vector<cv::Point2f> base_pos;                   // the mesh's vertices in the base key frame
  int n0 = 0;
  std::vector<int> origin, first, last;                // per point
  std::vector<int> latest;                             // per mesh vertex: the newest point standing for it
  std::vector<std::vector<cv::Point2f>>* key_positions = nullptr;  // per key frame (empty: not made yet), grows with the points
  std::vector<std::vector<cv::Point2d>>* key_uv = nullptr;
  std::vector<cv::Mat> hidden;                         // per frame
  std::vector<float> key_ref;                          // per key-frame triangle: its occupancy on the base key frame (the state it starts from)
  std::map<std::tuple<int, int, int>, float> ref;      // per triangle of points: its occupancy when last visible (set when first seen)
  int deleted = 0, inserted = 0, refused = 0, unmatched = 0;
  std::uint64_t seed = 1;
  int points() const { return int(origin.size()); }
  bool valid(int i, int t) const { return t >= first[size_t(i)] && t <= last[size_t(i)]; }
  void extend(int i, int t) {
    first[size_t(i)] = std::min(first[size_t(i)], t);
    last[size_t(i)] = std::max(last[size_t(i)], t);
  }
  int add(int v) {
    origin.push_back(v);
    first.push_back(std::numeric_limits<int>::max());
    last.push_back(std::numeric_limits<int>::min());
    latest[size_t(v)] = points() - 1;
    return points() - 1;
  }
  // The triangles of the key-frame topology whose vertices all have a point in `active`
  // (a per-mesh-vertex map to point ids, -1 = none), in point ids.
  std::vector<cv::Vec3i> instances(const std::vector<int>& cur, std::vector<int>* which = nullptr) const {
    std::vector<cv::Vec3i> out;
    for (size_t k = 0; k < base_tris->size(); ++k) {
      const auto& t = (*base_tris)[k];
      const int a = cur[size_t(t[0])], b = cur[size_t(t[1])], c = cur[size_t(t[2])];
      if (a >= 0 && b >= 0 && c >= 0) {
        out.emplace_back(a, b, c);
        if (which) which->push_back(int(k));
      }
    }
    return out;
  }
};

bool finitePoint(const cv::Point2f& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

cv::Point2f applyAffine(const cv::Matx23d& a, cv::Point2f p) {
  return {float(a(0, 0) * p.x + a(0, 1) * p.y + a(0, 2)), float(a(1, 0) * p.x + a(1, 1) * p.y + a(1, 2))};
}

// fitAffine, then again without the points whose residual exceeds max(1 px, 2.5 x the median)
// (a dragged or misplaced neighbour does not bend the map).
bool robustAffine(const std::vector<cv::Point2f>& src, const std::vector<cv::Point2f>& dst, const std::vector<int>& idx,
                  cv::Matx23d& a) {
  if (!fitAffine(src, dst, idx, a)) return false;
  std::vector<double> res;
  for (int i : idx) res.push_back(double(cv::norm(applyAffine(a, src[size_t(i)]) - dst[size_t(i)])));
  std::vector<double> sorted = res;
  std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
  const double limit = std::max(1.0, 2.5 * sorted[sorted.size() / 2]);
  std::vector<int> keep;
  for (size_t k = 0; k < idx.size(); ++k)
    if (res[k] <= limit) keep.push_back(idx[k]);
  if (keep.size() == idx.size()) return true;
  cv::Matx23d b;
  if (fitAffine(src, dst, keep, b)) a = b;
  return true;
}

// `q` carried by the affine map src -> dst of the `count` candidates nearest `q` in src
// (least squares); too few or collinear: their mean translation; none: q.
cv::Point2f carryByNeighbours(const std::vector<cv::Point2f>& src, const std::vector<cv::Point2f>& dst,
                              const std::vector<int>& candidates, cv::Point2f q, int count) {
  const std::vector<int> near = nearestPoints(src, candidates, q, count);
  cv::Matx23d a;
  if (robustAffine(src, dst, near, a)) return applyAffine(a, q);
  if (near.empty()) return q;
  cv::Point2f m(0, 0);
  for (int i : near) m += dst[size_t(i)] - src[size_t(i)];
  return q + m * (1.0f / float(near.size()));
}
cv::Point2d carryUv(const std::vector<cv::Point2f>& src, const std::vector<cv::Point2d>& uv,
                    const std::vector<int>& candidates, cv::Point2f q, int count) {
  std::vector<cv::Point2f> dst(src.size());
  for (int i : candidates) dst[size_t(i)] = cv::Point2f(uv[size_t(i)]);
  const std::vector<int> near = nearestPoints(src, candidates, q, count);
  cv::Matx23d a;
  if (fitAffine(src, dst, near, a))
    return {a(0, 0) * q.x + a(0, 1) * q.y + a(0, 2), a(1, 0) * q.x + a(1, 1) * q.y + a(1, 2)};
  if (near.empty()) return {0, 0};
  return uv[size_t(near[0])];
}

// One tracking pass from key frame `from` to frame `to` (either direction): positions and
// confidences of every frame after `from` up to `to` (index |t - from| - 1). A point the
// tracker loses is re-estimated from its neighbours and re-enters with confidence 0.
// With visibility shifting (`vis`), a frame's vectors hold every point known then (NaN where
// not valid); the pass either decides visibility (`guide` null: GrabCut, deletions,
// insertions, spans extended) or follows the spans a deciding pass over the same interval set
// (`guide`), a point joining where its span begins at the position the guide's neighbourhood
// maps it to.
struct Pass {
  int from = 0;
  std::vector<cv::Point2f> start;
  std::vector<std::vector<cv::Point2f>> pos;
  std::vector<std::vector<float>> conf;
  int filled = 0;
  // Positions at frame t (from or a tracked frame); point i missing -> NaN.
  cv::Point2f at(int t, int i) const {
    const std::vector<cv::Point2f>& v = t == from ? start : pos[size_t(std::abs(t - from) - 1)];
    return size_t(i) < v.size() ? v[size_t(i)] : cv::Point2f(NAN, NAN);
  }
};
// With `local` (non-null) every step is followed by the local optimization (§4.1.1) against the
// pass's key frame, its report summed into `local_report`.
Pass trackPass(cl::Context& ctx, const std::function<cv::Mat(int)>& frame_at, int from, int to,
               const std::vector<cv::Point2f>& start, const std::vector<std::vector<int>>& adj,
               const video::TrackOptions& options, const std::function<void()>& stepped,
               const std::vector<cv::Vec3i>* triangles = nullptr, const LocalOptimizeOptions* local = nullptr,
               std::uint64_t seed = 0, LocalOptimizeReport* local_report = nullptr, VisState* vis = nullptr,
               int key_index = -1, const Pass* guide = nullptr) {
  Pass pass;
  pass.from = from;
  pass.start = start;
  if (from == to) return pass;
  video::PointTracker tracker(ctx, options);
  const cv::Mat key_bgr = frame_at(from);
  tracker.start(key_bgr);
  const cv::Mat key_rgb = local ? frameToRgb(key_bgr) : cv::Mat();
  cv::Mat key_grey;
  if (vis) cv::cvtColor(key_bgr, key_grey, cv::COLOR_BGR2GRAY);
  // Every point's state (ids = indices); `active` the ones tracked now.
  std::vector<video::TrackedPoint> state(start.size());
  std::vector<int> active;
  for (size_t i = 0; i < start.size(); ++i) {
    state[i].id = int(i);
    state[i].pos = start[i];
    if (!vis || vis->valid(int(i), from)) active.push_back(int(i));
  }
  std::vector<cv::Point2f> prev_all = start;  // last positions of every point (NaN: not valid then)
  const int dir = to > from ? 1 : -1;
  const bool full_mesh = [&] {  // every mesh vertex, nothing else: the mesh's own topology
    return !vis || (active.size() == start.size() && int(start.size()) == vis->n0);
  }();
  bool pristine = full_mesh;  // no point deleted or inserted yet in this pass
  auto keyPos = [&]() -> const std::vector<cv::Point2f>& {
    return vis ? (*vis->key_positions)[size_t(key_index)] : start;
  };
  for (int t = from + dir; t != to + dir; t += dir) {
    const cv::Mat frame = frame_at(t);
    if (vis && guide) {  // points whose span ends before t leave
      std::vector<int> keep;
      for (int i : active)
        if (vis->valid(i, t)) keep.push_back(i);
      if (keep.size() != active.size()) pristine = false;
      active = std::move(keep);
    }
    // The active points as a mesh of their own (local indices).
    const size_t L = active.size();
    std::vector<video::TrackedPoint> pts(L);
    std::vector<cv::Point2f> prev(L), key_local(L);
    const std::vector<cv::Point2f>& kp = keyPos();
    for (size_t j = 0; j < L; ++j) {
      pts[j] = state[size_t(active[j])];
      prev[j] = prev_all[size_t(active[j])];
      key_local[j] = kp[size_t(active[j])];
    }
    std::vector<cv::Vec3i> tris_local;
    std::vector<std::vector<int>> adj_local;
    if (!pristine) {
      std::vector<int> local_of(size_t(vis->points()), -1), cur(size_t(vis->n0), -1);
      for (size_t j = 0; j < L; ++j) {
        local_of[size_t(active[j])] = int(j);
        cur[size_t(vis->origin[size_t(active[j])])] = active[j];
      }
      for (const auto& tr : vis->instances(cur))
        tris_local.emplace_back(local_of[size_t(tr[0])], local_of[size_t(tr[1])], local_of[size_t(tr[2])]);
      adj_local = detail::vertexRings(int(L), tris_local);
    }
    const std::vector<cv::Vec3i>* tris_now = pristine ? triangles : &tris_local;
    const std::vector<std::vector<int>>& adj_now = pristine ? adj : adj_local;
    tracker.step(frame, pts);
    if (local) {
      const LocalOptimizeReport lr = localOptimize(key_rgb, key_local, prev, frameToRgb(frame), pts, *tris_now, *local,
                                                   seed ^ (std::uint64_t(t) * 0x9E3779B97F4A7C15ull) ^ std::uint64_t(from));
      if (local_report) {
        local_report->unstable += lr.unstable;
        local_report->colour += lr.colour;
        local_report->motion += lr.motion;
        local_report->orientation += lr.orientation;
        local_report->shape += lr.shape;
        local_report->low_confidence += lr.low_confidence;
        local_report->reestimated += lr.reestimated;
        local_report->searched += lr.searched;
        local_report->unresolved_flips += lr.unresolved_flips;
        local_report->no_support += lr.no_support;
        local_report->flipped_before += lr.flipped_before;
        local_report->flipped_after += lr.flipped_after;
      }
    }
    for (auto& p : pts)
      if (!p.valid) ++pass.filled;
    fillFromNeighbours(adj_now, prev, pts);
    for (size_t j = 0; j < L; ++j) {
      if (!pts[j].valid) {
        pts[j].valid = true;  // back in: a fresh reference patch is taken at the filled position
        pts[j].confidence = 0;
      }
      state[size_t(active[j])] = pts[j];
    }
    if (vis && !guide) {  // decide: trimap, GrabCut, deletions and insertions at t
      const VisibilityOptions& vo = *vis->o;
      const int P = vis->points();
      std::vector<cv::Point2f> cur_pos(static_cast<size_t>(P), cv::Point2f(NAN, NAN));
      std::vector<int> cur(size_t(vis->n0), -1);
      for (int i : active) {
        cur_pos[size_t(i)] = state[size_t(i)].pos;
        cur[size_t(vis->origin[size_t(i)])] = i;
      }
      std::vector<int> which;
      const std::vector<cv::Vec3i> inst = vis->instances(cur, &which);
      // Hidden mesh vertices where the affine key -> t map of their nearest visible points puts
      // them; the hidden triangles within hidden_rings of a visible vertex join the unknown band.
      std::vector<cv::Point2f> pred(size_t(vis->n0), cv::Point2f(NAN, NAN));
      std::vector<int> ring(size_t(vis->n0), -1);
      bool any_hidden = false;
      for (int v = 0; v < vis->n0; ++v) {
        if (cur[size_t(v)] >= 0) {
          pred[size_t(v)] = state[size_t(cur[size_t(v)])].pos;
          ring[size_t(v)] = 0;
        } else {
          any_hidden = true;
        }
      }
      std::vector<std::array<cv::Point2f, 3>> hidden_band;
      std::vector<unsigned char> in_hidden_band(vis->base_tris->size(), 0);
      if (any_hidden && !active.empty() && vo.hidden_rings > 0) {
        for (int r = 0; r < vo.hidden_rings; ++r)
          for (const auto& tr : *vis->base_tris) {
            bool touches = false;
            for (int c = 0; c < 3; ++c) touches = touches || ring[size_t(tr[c])] == r;
            if (touches)
              for (int c = 0; c < 3; ++c)
                if (ring[size_t(tr[c])] < 0) ring[size_t(tr[c])] = r + 1;
          }
        for (int v = 0; v < vis->n0; ++v) {
          if (ring[size_t(v)] <= 0) continue;
          const int li = vis->latest[size_t(v)];
          pred[size_t(v)] = carryByNeighbours(kp, cur_pos, active, kp[size_t(li)], vo.ring_points);
        }
        for (size_t k = 0; k < vis->base_tris->size(); ++k) {
          const auto& tr = (*vis->base_tris)[k];
          bool hid = false, ok = true;
          for (int c = 0; c < 3; ++c) {
            hid = hid || cur[size_t(tr[c])] < 0;
            ok = ok && ring[size_t(tr[c])] >= 0 && ring[size_t(tr[c])] <= vo.hidden_rings;
          }
          if (!hid || !ok) continue;
          in_hidden_band[k] = 1;
          hidden_band.push_back({pred[size_t(tr[0])], pred[size_t(tr[1])], pred[size_t(tr[2])]});
        }
      }
      const cv::Mat trimap = visibilityTrimap(inst, cur_pos, frame.size(), vo.band_rings, vo.mirrored, nullptr, &hidden_band);
      const cv::Mat fg = vis->model.label(frame, trimap, vo.crop_margin);
      const cv::Mat band_bg = (trimap == cv::GC_PR_FGD) & (fg == 0);
      cv::Mat hidden(frame.size(), CV_8UC1, cv::Scalar(0));
      // Deletions: a visible triangle whose occupancy fell by more than occupancy_change below
      // its state when last visible; band pixels labelled background are left unpainted in the
      // triangles whose occupancy fell by more than mask_change.
      std::vector<unsigned char> drop(static_cast<size_t>(P), 0);
      for (size_t q = 0; q < inst.size(); ++q) {
        const auto& tr = inst[q];
        const cv::Point2f pa = cur_pos[size_t(tr[0])], pb = cur_pos[size_t(tr[1])], pc = cur_pos[size_t(tr[2])];
        int n = 0;
        const double occ = triangleOccupancy(fg, pa, pb, pc, &n);
        const auto key = std::make_tuple(tr[0], tr[1], tr[2]);
        auto it = vis->ref.find(key);
        if (it == vis->ref.end()) {
          const bool original = tr[0] < vis->n0 && tr[1] < vis->n0 && tr[2] < vis->n0;
          it = vis->ref.emplace(key, original ? vis->key_ref[size_t(which[q])] : float(occ)).first;
        }
        if (n < vo.min_pixels) continue;
        const double fell = double(it->second) - occ;
        if (fell > vo.occupancy_change)
          for (int c = 0; c < 3; ++c) drop[size_t(tr[c])] = 1;
        if (fell > vo.mask_change) {
          cv::Mat tri_mask(frame.size(), CV_8UC1, cv::Scalar(0));
          const cv::Point pts[3] = {cv::Point(int(std::lround(pa.x * 16)), int(std::lround(pa.y * 16))),
                                    cv::Point(int(std::lround(pb.x * 16)), int(std::lround(pb.y * 16))),
                                    cv::Point(int(std::lround(pc.x * 16)), int(std::lround(pc.y * 16)))};
          cv::fillConvexPoly(tri_mask, pts, 3, cv::Scalar(255), cv::LINE_8, 4);
          hidden.setTo(255, tri_mask & band_bg);
        }
      }
      if (cv::countNonZero(hidden) > 0) vis->hidden[size_t(t)] = hidden;
      std::vector<int> keep;
      for (int i : active) {
        if (drop[size_t(i)]) {
          cur[size_t(vis->origin[size_t(i)])] = -1;
          ++vis->deleted;
        } else {
          keep.push_back(i);
        }
      }
      if (keep.size() != active.size()) pristine = false;
      active = std::move(keep);
      // Insertions: a hidden triangle of the band (at its predicted place) whose occupancy rose
      // by more than occupancy_change above its hidden state (0).
      if (!hidden_band.empty() && !active.empty()) {
        std::vector<unsigned char> want(size_t(vis->n0), 0);
        for (size_t k = 0; k < vis->base_tris->size(); ++k) {
          if (!in_hidden_band[k]) continue;
          const auto& tr = (*vis->base_tris)[k];
          bool fresh = false;  // a vertex deleted in this very frame waits
          for (int c = 0; c < 3; ++c) {
            const int li = vis->latest[size_t(tr[c])];
            fresh = fresh || (li >= 0 && drop[size_t(li)]);
          }
          if (fresh) continue;
          int n = 0;
          const double occ = triangleOccupancy(fg, pred[size_t(tr[0])], pred[size_t(tr[1])], pred[size_t(tr[2])], &n);
          if (n >= vo.min_pixels && occ > vo.occupancy_change)
            for (int c = 0; c < 3; ++c)
              if (cur[size_t(tr[c])] < 0) want[size_t(tr[c])] = 1;
        }
        // Material seen in the pass's key frame: its key patch, warped by the neighbours'
        // affine map, is searched for around the prediction; found, the point moves there and
        // keeps the material's key positions and coordinates.
        std::vector<unsigned char> matched(size_t(vis->n0), 0);
        if (vo.match_radius > 0) {
          cv::Mat grey;
          cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
          for (int v = 0; v < vis->n0; ++v) {
            if (!want[size_t(v)]) continue;
            const int li = vis->latest[size_t(v)];
            const std::vector<int> near = nearestPoints(kp, active, kp[size_t(li)], vo.ring_points);
            cv::Matx23d a;
            if (!robustAffine(kp, cur_pos, near, a)) continue;
            cv::Point2f found;
            const double score = matchWarpedPatch(key_grey, kp[size_t(li)], a, grey, pred[size_t(v)], vo.match_half,
                                                  vo.match_radius, found);
            if (score >= vo.min_ncc) {
              pred[size_t(v)] = found;
              matched[size_t(v)] = 1;
            } else if (vis->valid(li, from)) {
              want[size_t(v)] = 0;  // seen in the key frame but not found: the insertion waits
              ++vis->unmatched;
            }
          }
        }
        // A restored triangle (all three vertices visible after the insertion, one of them
        // new) must keep between min_area_ratio and max_area_ratio of its key-frame area; else
        // its new vertices wait.
        for (bool changed = true; changed;) {
          changed = false;
          for (const auto& tr : *vis->base_tris) {
            bool involves = false, all = true;
            for (int c = 0; c < 3; ++c) {
              involves = involves || want[size_t(tr[c])];
              all = all && (want[size_t(tr[c])] || cur[size_t(tr[c])] >= 0);
            }
            if (!involves || !all) continue;
            const double a = area2(pred[size_t(tr[0])], pred[size_t(tr[1])], pred[size_t(tr[2])]);
            const double ka = area2(vis->base_pos[size_t(tr[0])], vis->base_pos[size_t(tr[1])], vis->base_pos[size_t(tr[2])]);
            if (a > vo.min_area_ratio * std::max(ka, 0.0) && a > 1e-9 && a < vo.max_area_ratio * ka) continue;
            for (int c = 0; c < 3; ++c)
              if (want[size_t(tr[c])]) {
                want[size_t(tr[c])] = 0;
                ++vis->refused;
                changed = true;
              }
          }
        }
        std::vector<int> added, added_from;
        std::vector<unsigned char> added_matched;
        for (int v = 0; v < vis->n0; ++v) {
          if (!want[size_t(v)]) continue;
          added_from.push_back(vis->latest[size_t(v)]);
          added_matched.push_back(matched[size_t(v)]);
          const int j = vis->add(v);
          video::TrackedPoint tp;
          tp.id = j;
          tp.pos = pred[size_t(v)];
          tp.confidence = 0.5f;
          state.push_back(tp);
          prev_all.push_back(cv::Point2f(NAN, NAN));
          added.push_back(j);
          ++vis->inserted;
        }
        if (!added.empty()) {
          pristine = false;
          // Texture coordinates and key-frame positions fetched across the texture-space
          // boundary: the affine map (frame t -> key frame k) of the nearest visible points.
          std::vector<cv::Point2f> now(size_t(vis->points()), cv::Point2f(NAN, NAN));
          for (int i : active) now[size_t(i)] = state[size_t(i)].pos;
          for (int j : added) now[size_t(j)] = state[size_t(j)].pos;
          for (size_t k = 0; k < vis->key_positions->size(); ++k) {
            auto& kpk = (*vis->key_positions)[k];
            auto& kuv = (*vis->key_uv)[k];
            if (kpk.empty()) continue;
            for (size_t a = 0; a < added.size(); ++a) {
              const cv::Point2f q = now[size_t(added[a])];
              if (added_matched[a]) {  // the same material: the same key positions and coordinates
                const cv::Point2f kq = kpk[size_t(added_from[a])];
                const cv::Point2d uq = kuv[size_t(added_from[a])];
                kpk.push_back(kq);
                kuv.push_back(uq);
                continue;
              }
              kpk.push_back(carryByNeighbours(now, kpk, active, q, vo.ring_points));
              kuv.push_back(kuv.empty() ? cv::Point2d(0, 0) : carryUv(now, kuv, active, q, vo.ring_points));
            }
          }
          for (int j : added) active.push_back(j);
        }
      }
    }
    if (vis && guide) {  // points whose span begins at t join where the guide's neighbourhood puts them
      std::vector<unsigned char> on(size_t(vis->points()), 0);
      for (int i : active) on[size_t(i)] = 1;
      std::vector<cv::Point2f> g(size_t(vis->points())), now(size_t(vis->points()));
      std::vector<int> both;
      for (int i : active) {
        g[size_t(i)] = guide->at(t, i);
        now[size_t(i)] = state[size_t(i)].pos;
        if (finitePoint(g[size_t(i)])) both.push_back(i);
      }
      std::vector<int> joined;
      for (int i = 0; i < vis->points(); ++i) {
        if (on[size_t(i)] || !vis->valid(i, t)) continue;
        const cv::Point2f gi = guide->at(t, i);
        if (!finitePoint(gi)) continue;
        if (size_t(i) >= state.size()) {
          state.resize(size_t(i) + 1);
          prev_all.resize(size_t(i) + 1, cv::Point2f(NAN, NAN));
        }
        state[size_t(i)].id = i;
        state[size_t(i)].pos = carryByNeighbours(g, now, both, gi, vis->o->ring_points);
        state[size_t(i)].valid = true;
        state[size_t(i)].confidence = 0.5f;
        joined.push_back(i);
      }
      if (!joined.empty()) pristine = false;
      for (int i : joined) active.push_back(i);
    }
    const size_t P = vis ? size_t(vis->points()) : state.size();
    if (state.size() < P) state.resize(P);
    prev_all.assign(P, cv::Point2f(NAN, NAN));
    std::vector<cv::Point2f> pos(P, cv::Point2f(NAN, NAN));
    std::vector<float> conf(P, 0.0f);
    for (int i : active) {
      pos[size_t(i)] = state[size_t(i)].pos;
      conf[size_t(i)] = state[size_t(i)].confidence;
      prev_all[size_t(i)] = pos[size_t(i)];
      if (vis && !guide) vis->extend(i, t);
    }
    if (!vis) prev_all = pos;
    pass.pos.push_back(std::move(pos));
    pass.conf.push_back(std::move(conf));
    if (stepped) stepped();
  }
  return pass;
}

cv::Mat eightBitGrey(const cv::Mat& bgr8) {
  cv::Mat g;
  cv::cvtColor(bgr8, g, cv::COLOR_BGR2GRAY);
  return g;
}

// ORB matches between two frames inside their masks (mutual nearest neighbours passing the
// ratio test), filtered by a RANSAC fundamental matrix.
struct KeyMatch {
  std::vector<cv::Point2f> a, b;  // inliers
  int ratio_matches = 0;
};
KeyMatch matchFrames(const cv::Mat& bgr_a, const cv::Mat& mask_a, const cv::Mat& bgr_b, const cv::Mat& mask_b,
                     const KeyMatchOptions& o, std::uint64_t seed) {
  KeyMatch m;
  auto orb = cv::ORB::create(o.max_features);
  std::vector<cv::KeyPoint> ka, kb;
  cv::Mat da, db;
  orb->detectAndCompute(eightBitGrey(bgr_a), mask_a, ka, da);
  orb->detectAndCompute(eightBitGrey(bgr_b), mask_b, kb, db);
  if (ka.size() < 2 || kb.size() < 2) return m;
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> ab, ba;
  matcher.knnMatch(da, db, ab, 2);
  matcher.knnMatch(db, da, ba, 1);
  std::vector<cv::Point2f> pa, pb;
  for (const auto& k : ab) {
    if (k.size() < 2 || !(k[0].distance < o.ratio * k[1].distance)) continue;
    const auto& back = ba[size_t(k[0].trainIdx)];
    if (back.empty() || back[0].trainIdx != k[0].queryIdx) continue;
    pa.push_back(ka[size_t(k[0].queryIdx)].pt);
    pb.push_back(kb[size_t(k[0].trainIdx)].pt);
  }
  m.ratio_matches = int(pa.size());
  if (int(pa.size()) < std::max(8, o.min_matches)) return m;
  cv::setRNGSeed(int(seed & 0x7fffffff));
  std::vector<unsigned char> inlier;
  const cv::Mat F = cv::findFundamentalMat(pa, pb, cv::FM_RANSAC, o.epipolar_px, 0.999, inlier);
  if (F.empty()) return m;
  for (size_t i = 0; i < pa.size(); ++i)
    if (inlier[i]) {
      m.a.push_back(pa[i]);
      m.b.push_back(pb[i]);
    }
  return m;
}

// Inverse-distance (power 2) interpolation of residuals given at `at`, evaluated at p; within
// `radius` only (0 beyond).
cv::Point2f idwResidual(const std::vector<cv::Point2f>& at, const std::vector<cv::Point2f>& r, cv::Point2f p,
                        double radius) {
  cv::Point2d s(0, 0);
  double w = 0;
  for (size_t i = 0; i < at.size(); ++i) {
    const double d = cv::norm(at[i] - p);
    if (d > radius) continue;
    const double wi = 1.0 / (d * d + 1.0) * (1.0 - d / radius);
    s += wi * cv::Point2d(r[i]);
    w += wi;
  }
  return w > 0 ? cv::Point2f(float(s.x / w), float(s.y / w)) : cv::Point2f(0, 0);
}

// Laplacian untangling: vertices of flipped triangles moved towards their 1-ring's mean.
void untangle(const std::vector<cv::Vec3i>& tris, const std::vector<std::vector<int>>& adj,
              std::vector<cv::Point2f>& p, const std::vector<unsigned char>& fixed, int rounds) {
  for (int r = 0; r < rounds; ++r) {
    std::vector<int> bad;
    for (const auto& t : tris)
      if (!(area2(p[size_t(t[0])], p[size_t(t[1])], p[size_t(t[2])]) > 0))
        for (int k = 0; k < 3; ++k) bad.push_back(t[k]);
    if (bad.empty()) return;
    std::sort(bad.begin(), bad.end());
    bad.erase(std::unique(bad.begin(), bad.end()), bad.end());
    for (int v : bad) {
      if (fixed[size_t(v)] || adj[size_t(v)].empty()) continue;
      cv::Point2f mean(0, 0);
      for (int u : adj[size_t(v)]) mean += p[size_t(u)];
      mean *= 1.0f / float(adj[size_t(v)].size());
      p[size_t(v)] = 0.5f * (p[size_t(v)] + mean);
    }
  }
}

// The mesh with its vertices at `p` and only the triangles of positive area (edges rebuilt).
RoiMesh meshAt(const RoiMesh& mesh, const std::vector<cv::Point2f>& p) {
  RoiMesh m;
  m.vertices.resize(p.size());
  for (size_t i = 0; i < p.size(); ++i) m.vertices[i] = cv::Point2d(p[i]);
  m.boundary = mesh.boundary;
  m.feature_points = mesh.feature_points;
  std::vector<cv::Vec2i> edges;
  for (const auto& t : mesh.triangles) {
    if (!(area2(p[size_t(t[0])], p[size_t(t[1])], p[size_t(t[2])]) > 1e-9)) continue;
    m.triangles.push_back(t);
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end(), [](const cv::Vec2i& x, const cv::Vec2i& y) {
    return x[0] != y[0] ? x[0] < y[0] : x[1] < y[1];
  });
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  m.edges = std::move(edges);
  return m;
}

// Texture coordinates project(m * (x, y, 1)) on the ROI pixels (NaN elsewhere and behind the camera).
cv::Mat homographyField(const cv::Matx33d& m, const cv::Mat& roi) {
  cv::Mat f(roi.size(), CV_32FC2, cv::Scalar(NAN, NAN));
  for (int y = 0; y < roi.rows; ++y)
    for (int x = 0; x < roi.cols; ++x) {
      if (!roi.at<unsigned char>(y, x)) continue;
      const cv::Vec3d q = m * cv::Vec3d(x, y, 1);
      if (q[2] > 1e-12) f.at<cv::Vec2f>(y, x) = cv::Vec2f(float(q[0] / q[2]), float(q[1] / q[2]));
    }
  return f;
}

cv::Point2d applyH(const cv::Matx33d& m, cv::Point2d p) {
  const cv::Vec3d q = m * cv::Vec3d(p.x, p.y, 1);
  return {q[0] / q[2], q[1] / q[2]};
}

// The homography taking `from` onto `to` (RANSAC 2 px, refined on the inliers by OpenCV).
cv::Matx33d fitHomography(const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& to) {
  const cv::Mat h = cv::findHomography(from, to, cv::RANSAC, 2.0);
  if (h.empty()) return cv::Matx33d::eye();
  cv::Matx33d m;
  h.convertTo(cv::Mat(3, 3, CV_64F, m.val), CV_64F);
  return m;
}

// A material point of triangle T, barycentric weights (l0, l1, l2), in a mesh whose vertices are
// at `from` with coordinates `uv` and field `field`: the field at sum_i l_i from[T_i] (bilinear),
// or the barycentric uv where the field is NaN there.
cv::Vec2d sampleCarried(const cv::Mat& field, const std::vector<cv::Point2f>& from, const std::vector<cv::Point2d>& uv,
                        const cv::Vec3i& T, double l0, double l1, double l2) {
  const double x = l0 * from[size_t(T[0])].x + l1 * from[size_t(T[1])].x + l2 * from[size_t(T[2])].x;
  const double y = l0 * from[size_t(T[0])].y + l1 * from[size_t(T[1])].y + l2 * from[size_t(T[2])].y;
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  if (x0 >= 0 && y0 >= 0 && x0 + 1 < field.cols && y0 + 1 < field.rows) {
    const double fx = x - x0, fy = y - y0;
    const cv::Vec2f a = field.at<cv::Vec2f>(y0, x0), b = field.at<cv::Vec2f>(y0, x0 + 1),
                    c = field.at<cv::Vec2f>(y0 + 1, x0), d = field.at<cv::Vec2f>(y0 + 1, x0 + 1);
    if (std::isfinite(a[0]) && std::isfinite(b[0]) && std::isfinite(c[0]) && std::isfinite(d[0])) {
      const cv::Vec2d top = cv::Vec2d(a) * (1 - fx) + cv::Vec2d(b) * fx, bot = cv::Vec2d(c) * (1 - fx) + cv::Vec2d(d) * fx;
      return top * (1 - fy) + bot * fy;
    }
  }
  return cv::Vec2d(l0 * uv[size_t(T[0])].x + l1 * uv[size_t(T[1])].x + l2 * uv[size_t(T[2])].x,
                   l0 * uv[size_t(T[0])].y + l1 * uv[size_t(T[1])].y + l2 * uv[size_t(T[2])].y);
}

// The field `field` of a mesh at `from` carried to the same mesh at `to` (sampleCarried per pixel).
cv::Mat carryField(const cv::Mat& field, const std::vector<cv::Point2f>& from, const std::vector<cv::Point2d>& uv,
                   const std::vector<cv::Vec3i>& tris, const std::vector<cv::Point2f>& to, cv::Size size) {
  cv::Mat out(size, CV_32FC2, cv::Scalar(NAN, NAN));
  rasterize(tris, to, size, [&](int x, int y, int tri, double l0, double l1, double l2) {
    const cv::Vec2d v = sampleCarried(field, from, uv, tris[size_t(tri)], l0, l1, l2);
    out.at<cv::Vec2f>(y, x) = cv::Vec2f(float(v[0]), float(v[1]));
  });
  return out;
}

void countFlips(VideoMeshTrack& r) {
  r.report.flipped_frames = 0;
  r.report.max_flipped = 0;
  for (int t = 0; t < r.frames(); ++t) {
    const int f = flippedTriangles(r.triangles(t), r.positions(t));
    r.report.flipped_frames += f > 0;
    r.report.max_flipped = std::max(r.report.max_flipped, f);
  }
}

}  // namespace

void KeyMatchOptions::check() const {
  RETEX_CHECK_ARG(max_features >= 10 && max_features <= 100000, "match.max_features", "must be 10..100000, got {}",
                  max_features);
  RETEX_CHECK_ARG(ratio > 0 && ratio < 1, "match.ratio", "must be in (0, 1), got {}", ratio);
  RETEX_CHECK_ARG(epipolar_px > 0 && epipolar_px <= 50, "match.epipolar_px", "must be in (0, 50], got {}", epipolar_px);
  RETEX_CHECK_ARG(min_matches >= 8, "match.min_matches", "must be >= 8 (the fundamental matrix), got {}", min_matches);
  RETEX_CHECK_ARG(min_spacing >= 1, "match.min_spacing", "must be >= 1 pixel, got {}", min_spacing);
  RETEX_CHECK_ARG(boundary_margin >= 0, "match.boundary_margin", "must be >= 0, got {}", boundary_margin);
  RETEX_CHECK_ARG(max_shared >= 0, "match.max_shared", "must be >= 0, got {}", max_shared);
  RETEX_CHECK_ARG(max_track_gap > 0, "match.max_track_gap", "must be > 0 pixels, got {}", max_track_gap);
  RETEX_CHECK_ARG(min_track_gap >= 0 && min_track_gap < max_track_gap, "match.min_track_gap",
                  "must be in [0, max_track_gap), got {}", min_track_gap);
}

void VideoRetextureOptions::check() const {
  image.check();
  track.check();
  match.check();
  roi.check();
  RETEX_CHECK_ARG(image.parameterize.occlusions.empty(), "image.parameterize.occlusions",
                  "self-occlusion cuts are not tracked in video yet");
  RETEX_CHECK_ARG(max_interval >= 2 && max_interval <= 100000, "max_interval", "must be 2..100000 frames, got {}",
                  max_interval);
  RETEX_CHECK_ARG(grabcut_band >= 1 && grabcut_band <= 200, "grabcut_band", "must be 1..200 pixels, got {}",
                  grabcut_band);
  visibility.check();
  RETEX_CHECK_ARG(!(visibility.enabled && reparameterize_keys), "visibility.enabled",
                  "visibility shifting needs reparameterize_keys false (re-inserted points have no own parameterization)");
}

cv::Mat frameToRgb(const cv::Mat& bgr8) {
  cv::Mat rgb;
  cv::cvtColor(bgr8, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb, CV_32FC3, 1.0 / 255.0);
  return rgb;
}

cv::Mat rgbToFrame(const cv::Mat& rgb) {
  cv::Mat bgr;
  rgb.convertTo(bgr, CV_8UC3, 255.0);
  cv::cvtColor(bgr, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

std::vector<cv::Point2f> VideoMeshTrack::positions(int t) const {
  std::vector<cv::Point2f> p(size_t(trajectories.points));
  for (int i = 0; i < trajectories.points; ++i) {
    const cv::Vec2f v = trajectories.at(i, t);
    p[size_t(i)] = {v[0], v[1]};
  }
  return p;
}

std::vector<cv::Vec3i> VideoMeshTrack::triangles(int t) const {
  if (origin.empty()) return mesh.triangles;
  std::vector<int> cur(mesh.vertices.size(), -1);
  for (int i = 0; i < trajectories.points; ++i)
    if (trajectories.valid(i, t)) cur[size_t(origin[size_t(i)])] = i;
  std::vector<cv::Vec3i> out;
  for (const auto& tr : mesh.triangles) {
    const int a = cur[size_t(tr[0])], b = cur[size_t(tr[1])], c = cur[size_t(tr[2])];
    if (a >= 0 && b >= 0 && c >= 0) out.emplace_back(a, b, c);
  }
  return out;
}

std::vector<cv::Vec3i> VideoMeshTrack::allTriangles() const {
  if (origin.empty()) return mesh.triangles;
  std::vector<cv::Vec3i> all;
  for (int t = 0; t < frames(); ++t) {
    const auto f = triangles(t);
    all.insert(all.end(), f.begin(), f.end());
  }
  auto less = [](const cv::Vec3i& x, const cv::Vec3i& y) {
    return x[0] != y[0] ? x[0] < y[0] : x[1] != y[1] ? x[1] < y[1] : x[2] < y[2];
  };
  std::sort(all.begin(), all.end(), less);
  all.erase(std::unique(all.begin(), all.end()), all.end());
  return all;
}

std::vector<int> chooseKeyFrames(const std::vector<double>& area, int first, int max_interval) {
  const int n = int(area.size());
  RETEX_CHECK_ARG(first >= 0 && first < n, "first", "key frame {} is outside the {} frames", first, n);
  RETEX_CHECK_ARG(max_interval >= 2, "max_interval", "must be >= 2, got {}", max_interval);
  std::vector<int> keys{first};
  for (int k = first; n - 1 - k > max_interval;) {  // forwards
    int best = k + max_interval;
    for (int t = k + max_interval; t >= k + (max_interval + 1) / 2; --t)
      if (area[size_t(t)] > area[size_t(best)]) best = t;
    keys.push_back(best);
    k = best;
  }
  for (int k = first; k > max_interval;) {  // backwards
    int best = k - max_interval;
    for (int t = k - max_interval; t <= k - (max_interval + 1) / 2; ++t)
      if (area[size_t(t)] > area[size_t(best)]) best = t;
    keys.push_back(best);
    k = best;
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

int flippedTriangles(const std::vector<cv::Vec3i>& triangles, const std::vector<cv::Point2f>& p) {
  int n = 0;
  for (const auto& t : triangles) n += !(area2(p[size_t(t[0])], p[size_t(t[1])], p[size_t(t[2])]) > 0);
  return n;
}

cv::Mat meshCoverage(const std::vector<cv::Vec3i>& triangles, const std::vector<cv::Point2f>& positions, cv::Size size) {
  cv::Mat m(size, CV_8UC1, cv::Scalar(0));
  rasterize(triangles, positions, size, [&](int x, int y, int, double, double, double) { m.at<unsigned char>(y, x) = 255; });
  return m;
}

double morphWeight(int t, int from, int to) {
  if (to <= from) return t >= from ? 1.0 : 0.0;
  const double s = std::clamp(double(t - from) / double(to - from), 0.0, 1.0);
  return s * s * (3 - 2 * s);
}

VideoMeshTrack trackVideoMesh(cl::Context& ctx, const std::function<cv::Mat(int)>& frame_at, int frame_count,
                              std::vector<VideoKeyFrame> keys, bool auto_keys, const VideoRetextureOptions& options,
                              const std::function<void(int, int)>& progress) {
  options.check();
  RETEX_CHECK_INPUT(frame_count > 0, "--video", "the clip has no frames");
  RETEX_CHECK_INPUT(!keys.empty(), "--key-frames", "no key frame given");
  RETEX_CHECK_INPUT(!auto_keys || keys.size() == 1, "--key-frames", "automatic key frames start from one key frame");
  for (size_t k = 0; k < keys.size(); ++k) {
    RETEX_CHECK_INPUT(keys[k].frame >= 0 && keys[k].frame < frame_count, "--key-frames",
                      "key frame {} is out of range: the clip has {} frames (0..{})", keys[k].frame, frame_count,
                      frame_count - 1);
    if (k > 0)
      RETEX_CHECK_INPUT(keys[k].frame > keys[k - 1].frame, "--key-frames",
                        "key frames must be distinct and ascending, got {} after {}", keys[k].frame, keys[k - 1].frame);
  }
  const cv::Mat first_bgr = frame_at(keys[0].frame);
  const cv::Size size = first_bgr.size();
  RETEX_CHECK_INPUT(!keys[0].roi.empty(), keys[0].subject.empty() ? "--mask-key" : keys[0].subject,
                    "the first key frame ({}) needs a region of interest", keys[0].frame);
  for (const auto& k : keys)
    if (!k.roi.empty())
      RETEX_CHECK_INPUT(k.roi.size() == size && k.roi.type() == CV_8UC1, k.subject,
                        "the ROI of key frame {} must be a {}x{} mask, got {}x{}", k.frame, size.width, size.height,
                        k.roi.cols, k.roi.rows);

  VideoMeshTrack r;
  Clock clock;
  int done = 0, total = 0;
  auto stepped = [&] {
    ++done;
    if (progress) progress(done, std::max(total, done));
  };

  // Automatic key frames: the first key frame's mesh (no shared vertices yet) carried through
  // the clip with DIS fast as the flow; the carried ROI's area picks the others.
  if (auto_keys) {
    const RoiMesh coarse = buildMesh(frameToRgb(first_bgr), keys[0].roi, keys[0].subject, options.image.mesh);
    const auto adj = adjacency(coarse);
    std::vector<cv::Point2f> start(coarse.vertices.size());
    for (size_t i = 0; i < start.size(); ++i) start[i] = cv::Point2f(coarse.vertices[i]);
    video::TrackOptions quick = options.track;
    quick.flow = video::disFlow(1);  // PRESET_FAST: only areas are needed here
    total = frame_count - 1 + frame_count - 1;
    const Pass fwd = trackPass(ctx, frame_at, keys[0].frame, frame_count - 1, start, adj, quick, stepped);
    const Pass bwd = trackPass(ctx, frame_at, keys[0].frame, 0, start, adj, quick, stepped);
    auto positionsAt = [&](int t) -> const std::vector<cv::Point2f>& {
      if (t == keys[0].frame) return start;
      return t > keys[0].frame ? fwd.pos[size_t(t - keys[0].frame - 1)] : bwd.pos[size_t(keys[0].frame - t - 1)];
    };
    std::vector<double> area(static_cast<size_t>(frame_count));
    for (int t = 0; t < frame_count; ++t)
      area[size_t(t)] = cv::countNonZero(meshCoverage(coarse.triangles, positionsAt(t), size));
    const std::vector<int> chosen = chooseKeyFrames(area, keys[0].frame, options.max_interval);
    std::vector<VideoKeyFrame> all;
    for (int f : chosen) {
      if (f == keys[0].frame) {
        all.push_back(keys[0]);
        continue;
      }
      VideoKeyFrame k;
      k.frame = f;
      k.subject = "--max-interval";
      k.roi = roiFromHint(frameToRgb(frame_at(f)), meshCoverage(coarse.triangles, positionsAt(f), size),
                          options.grabcut_band, options.seed + std::uint64_t(f), k.subject, options.roi);
      all.push_back(std::move(k));
    }
    keys = std::move(all);
    r.report.timings_ms["key_frames"] = clock.lap();
  }
  // The first key frame is the one whose mesh and parameterization all others share: here the
  // user's first key frame (the ROI given), even when automatic ones come before it.
  size_t base = 0;
  for (size_t k = 0; k < keys.size(); ++k)
    if (!keys[k].roi.empty() && keys[k].subject != "--max-interval") {
      base = k;
      break;
    }
  const int K = int(keys.size());
  const int base_frame = keys[base].frame;
  const cv::Mat base_bgr = frame_at(base_frame);
  const cv::Mat base_rgb = frameToRgb(base_bgr);

  // Shared vertices: features of the base key frame matched in every other key frame.
  std::vector<KeyMatch> matches(static_cast<size_t>(K));
  std::vector<cv::Point2f> seeds;
  {
    cv::Mat inner;
    const int m = int(std::ceil(options.match.boundary_margin));
    if (m > 0)
      cv::erode(keys[base].roi, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * m + 1, 2 * m + 1)));
    else
      inner = keys[base].roi.clone();
    r.report.matches.assign(size_t(K), 0);
    r.report.inliers.assign(size_t(K), 0);
    r.report.anchored.assign(size_t(K), 0);
    r.report.snapped.assign(size_t(K), 0);
    if (options.match.max_shared > 0)
      for (int k = 0; k < K; ++k) {
        if (size_t(k) == base) continue;
        matches[size_t(k)] = matchFrames(base_bgr, inner, frame_at(keys[size_t(k)].frame), keys[size_t(k)].roi,
                                         options.match, options.seed + std::uint64_t(k));
        r.report.matches[size_t(k)] = matches[size_t(k)].ratio_matches;
        r.report.inliers[size_t(k)] = int(matches[size_t(k)].a.size());
        for (const auto& p : matches[size_t(k)].a) seeds.push_back(p);
      }
    // Thin to min_spacing (first come first kept; key frames in order), cap the count.
    std::vector<cv::Point2f> kept;
    for (const auto& p : seeds) {
      if (int(kept.size()) >= options.match.max_shared) break;
      bool near = false;
      for (const auto& q : kept) near = near || cv::norm(p - q) < options.match.min_spacing;
      if (!near) kept.push_back(p);
    }
    seeds = std::move(kept);
  }
  MeshOptions mesh_options = options.image.mesh;
  for (const auto& p : seeds) mesh_options.seed_points.emplace_back(p);
  r.mesh = buildMesh(base_rgb, keys[base].roi, keys[base].subject, mesh_options);
  int shared = 0;
  for (int v : r.mesh.seed_vertices) shared += v >= 0;
  r.report.shared_vertices = shared;
  r.report.timings_ms["mesh"] = clock.lap();
  const size_t N = r.mesh.vertices.size();
  const auto adj = adjacency(r.mesh);
  const std::vector<cv::Vec3i>* tris = &r.mesh.triangles;
  const LocalOptimizeOptions* local = options.local_optimize ? &options.local : nullptr;
  // Per key frame, its matched position for each shared vertex (NaN: none).
  std::vector<std::vector<cv::Point2f>> anchors(size_t(K),
                                                std::vector<cv::Point2f>(N, cv::Point2f(NAN, NAN)));
  for (int k = 0; k < K; ++k) {
    if (size_t(k) == base) continue;
    const auto& m = matches[size_t(k)];
    for (size_t s = 0; s < r.mesh.seed_vertices.size(); ++s) {
      const int v = r.mesh.seed_vertices[s];
      if (v < 0) continue;
      for (size_t i = 0; i < m.a.size(); ++i)
        if (cv::norm(m.a[i] - seeds[s]) < 1e-3) anchors[size_t(k)][size_t(v)] = m.b[i];
    }
  }

  // The base key frame's field: the image pipeline (shape from shading, parameterization, Poisson).
  r.key_frames.resize(size_t(K));
  r.key_rois.resize(size_t(K));
  r.key_fields.resize(size_t(K));
  r.key_positions.resize(size_t(K));
  r.key_uv.resize(size_t(K));
  for (int k = 0; k < K; ++k) r.key_frames[size_t(k)] = keys[size_t(k)].frame;
  {
    r.key_rois[base] = keys[base].roi;
    r.base_key = int(base);
    if (options.image.quad) {  // a plane: the quad's exact homography
      r.plane = planeFromQuad(*options.image.quad, size, keys[base].subject);
      r.key_fields[base] = planeField(*r.plane, keys[base].roi);
      for (const auto& v : r.mesh.vertices) r.key_uv[base].push_back(planeUv(*r.plane, v));
    } else {
      RetextureOptions io = options.image;
      io.on_stage = nullptr;
      const UvFieldResult f = computeUvFieldOnMesh(ctx, base_rgb, keys[base].roi, cv::Mat(), r.mesh, io);
      r.key_fields[base] = f.field;
      r.key_uv[base] = f.mesh_uv;
    }
    r.key_positions[base].resize(N);
    for (size_t i = 0; i < N; ++i) r.key_positions[base][i] = cv::Point2f(r.mesh.vertices[i]);
  }
  r.report.timings_ms["key_field"] = clock.lap();

  const int F = frame_count;
  // Visibility shifting (§4.2): the colour models learned once, on the base key frame's trimap.
  const bool use_vis = options.visibility.enabled;
  VisState vis;
  if (use_vis) {
    vis.o = &options.visibility;
    vis.base_tris = &r.mesh.triangles;
    vis.base_pos = r.key_positions[base];
    vis.n0 = int(N);
    vis.latest.assign(N, -1);
    for (size_t i = 0; i < N; ++i) vis.add(int(i));
    vis.key_positions = &r.key_positions;
    vis.key_uv = &r.key_uv;
    vis.hidden.assign(size_t(F), cv::Mat());
    vis.seed = options.seed;
    for (size_t i = 0; i < N; ++i) vis.extend(int(i), base_frame);
    const cv::Mat trimap = visibilityTrimap(r.mesh.triangles, r.key_positions[base], size,
                                            options.visibility.band_rings, options.visibility.mirrored);
    vis.model.learn(base_bgr, trimap, options.visibility.grabcut_iterations, options.seed,
                    options.visibility.learn_margin);
    // Each triangle's starting state: its occupancy on the base key frame under the learned
    // models (a boundary the colours cannot tell apart starts low and is never deleted).
    const cv::Mat fg_key = vis.model.label(base_bgr, trimap, options.visibility.crop_margin);
    for (const auto& t : r.mesh.triangles)
      vis.key_ref.push_back(float(triangleOccupancy(fg_key, r.key_positions[base][size_t(t[0])],
                                                    r.key_positions[base][size_t(t[1])], r.key_positions[base][size_t(t[2])])));
    r.report.timings_ms["visibility_model"] = clock.lap();
  }
  VisState* visp = use_vis ? &vis : nullptr;
  auto pointCount = [&] { return use_vis ? size_t(vis.points()) : N; };
  // Per point, every frame's position and confidence (grows with re-inserted points).
  std::vector<std::vector<cv::Vec2f>> P(N, std::vector<cv::Vec2f>(size_t(F), cv::Vec2f(NAN, NAN)));
  std::vector<std::vector<float>> C(N, std::vector<float>(size_t(F), 0.0f));
  auto store = [&](int t, const std::vector<cv::Point2f>& p, const std::vector<float>& c) {
    while (P.size() < pointCount()) {
      P.emplace_back(size_t(F), cv::Vec2f(NAN, NAN));
      C.emplace_back(size_t(F), 0.0f);
    }
    for (size_t i = 0; i < p.size() && i < P.size(); ++i) {
      if (!finitePoint(p[i])) continue;
      P[i][size_t(t)] = cv::Vec2f(p[i].x, p[i].y);
      C[i][size_t(t)] = c[i];
    }
  };
  const std::vector<float> ones_n(N, 1.0f);
  store(base_frame, r.key_positions[base], ones_n);
  // Frames tracked: every interval twice, the ends once.
  total = done + (keys.back().frame - keys.front().frame) * 2 + keys.front().frame + (F - 1 - keys.back().frame);

  // The points valid at frame t (all without visibility shifting).
  auto validAt = [&](int t) {
    std::vector<int> v;
    for (size_t i = 0; i < pointCount(); ++i)
      if (!use_vis || vis.valid(int(i), t)) v.push_back(int(i));
    return v;
  };
  // The visible mesh at t (point ids) and its adjacency.
  auto meshAtFrame = [&](int t) {
    if (!use_vis) return r.mesh.triangles;
    std::vector<int> cur(N, -1);
    for (int i : validAt(t)) cur[size_t(vis.origin[size_t(i)])] = i;
    return vis.instances(cur);
  };

  // A key frame reached from a neighbouring one: the pass's positions there, matched features
  // snapped to their matches (when the tracked mesh agrees to within max_track_gap) with the
  // residuals spread to nearby vertices, untangled; then its own field with the shared
  // vertices' texture coordinates pinned to the base key frame's. With visibility shifting, a
  // point not valid there gets the position the affine map (from_key -> k) of its nearest
  // valid points gives its from_key position (key positions of every point are defined).
  auto makeKey = [&](int k, std::vector<cv::Point2f> reached, int from_key) {
    const size_t NP = pointCount();
    const int kf = keys[size_t(k)].frame;
    reached.resize(NP, cv::Point2f(NAN, NAN));
    const std::vector<int> valid_k = validAt(kf);
    std::vector<unsigned char> is_valid(NP, use_vis ? 0 : 1);
    for (int i : valid_k) is_valid[size_t(i)] = 1;
    if (use_vis) {
      const auto& kfrom = r.key_positions[size_t(from_key)];
      for (size_t i = 0; i < NP; ++i)
        if (!is_valid[i] || !finitePoint(reached[i]))
          reached[i] = carryByNeighbours(kfrom, reached, valid_k, kfrom[i], options.visibility.ring_points);
    }
    const std::vector<cv::Vec3i> tris_k = meshAtFrame(kf);
    const auto adj_k = use_vis ? detail::vertexRings(int(NP), tris_k) : adj;
    std::vector<cv::Point2f> p = reached;
    std::vector<cv::Point2f> at, res;
    std::vector<unsigned char> fixed(NP, 0), shared_ok(NP, 0);
    int confirmed = 0;
    for (size_t v = 0; v < N; ++v) {
      const cv::Point2f a = anchors[size_t(k)][v];
      if (!std::isfinite(a.x) || !is_valid[v]) continue;
      const double gap = cv::norm(a - reached[v]);
      if (gap > options.match.max_track_gap) continue;
      ++confirmed;
      shared_ok[v] = 1;
      // Within min_track_gap the track agrees (ORB's position is the coarser one): a zero
      // correction there, which also keeps a farther match's correction from spreading over it.
      const bool snap = gap > options.match.min_track_gap;
      at.push_back(reached[v]);
      res.push_back(snap ? a - reached[v] : cv::Point2f(0, 0));
      fixed[v] = snap;
    }
    const double radius = 4 * options.image.mesh.max_spacing;
    std::vector<cv::Point2f> own(NP, cv::Point2f(0, 0));
    for (size_t v = 0, j = 0; v < NP; ++v)
      if (shared_ok[v]) own[v] = res[j++];
    for (size_t v = 0; v < NP; ++v) p[v] = reached[v] + (shared_ok[v] ? own[v] : idwResidual(at, res, reached[v], radius));
    // Anchors in triangles that flip are released, then the rest untangled.
    for (int round = 0; round < 3 && flippedTriangles(tris_k, p) > 0; ++round)
      for (const auto& t : tris_k)
        if (!(area2(p[size_t(t[0])], p[size_t(t[1])], p[size_t(t[2])]) > 0))
          for (int c = 0; c < 3; ++c)
            if (fixed[size_t(t[c])]) {
              fixed[size_t(t[c])] = 0;
              p[size_t(t[c])] = reached[size_t(t[c])];
            }
    untangle(tris_k, adj_k, p, fixed, 30);
    int snapped = 0;
    for (auto f : fixed) snapped += f;
    r.report.anchored[size_t(k)] = confirmed;
    r.report.snapped[size_t(k)] = snapped;
    const int anchored = confirmed;
    r.key_positions[size_t(k)] = p;
    const cv::Mat bgr = frame_at(kf);
    const cv::Mat rgb = frameToRgb(bgr);
    cv::Mat roi = keys[size_t(k)].roi;
    if (roi.empty())
      roi = roiFromHint(rgb, meshCoverage(tris_k, p, size), options.grabcut_band,
                        options.seed + std::uint64_t(kf), "--key-frames", options.roi);
    r.key_rois[size_t(k)] = roi;
    if (!r.plane && !options.reparameterize_keys) {  // the base key frame's coordinates carried
      r.key_fields[size_t(k)] = carryField(r.key_fields[base], r.key_positions[base], r.key_uv[base], tris_k, p, size);
      r.key_uv[size_t(k)] = r.key_uv[base];
      return;
    }
    if (r.plane) {  // the plane's mapping carried by the homography fitted to the key frame's mesh
      std::vector<cv::Point2f> pv, bv;
      for (int i : valid_k) {
        pv.push_back(p[size_t(i)]);
        bv.push_back(r.key_positions[base][size_t(i)]);
      }
      const cv::Matx33d m = r.plane->homography * fitHomography(pv, bv);
      r.key_fields[size_t(k)] = homographyField(m, roi);
      r.key_uv[size_t(k)].clear();
      for (const auto& v : p) r.key_uv[size_t(k)].push_back(applyH(m, cv::Point2d(v)));
      return;
    }
    // (reparameterize_keys: no visibility shifting, VideoRetextureOptions::check.)
    const RoiMesh mk = meshAt(r.mesh, p);
    // Pinned: the anchored shared vertices; with fewer than three, every vertex keeps the
    // neighbouring key frame's coordinates (no reparameterization to pin it down).
    RetextureOptions io = options.image;
    io.on_stage = nullptr;
    const auto& uv_from = r.key_uv[size_t(from_key)];
    const auto& uv_base = r.key_uv[base];
    if (anchored >= 3) {
      for (size_t v = 0; v < N; ++v)
        if (shared_ok[v]) io.parameterize.pinned.push_back({int(v), uv_base[v]});
    } else {
      for (size_t v = 0; v < N; ++v) io.parameterize.pinned.push_back({int(v), uv_from[v]});
    }
    // A vertex on no kept triangle cannot be solved: it keeps its coordinates too.
    std::vector<unsigned char> used(N, 0);
    for (const auto& t : mk.triangles)
      for (int c = 0; c < 3; ++c) used[size_t(t[c])] = 1;
    if (anchored >= 3)
      for (size_t v = 0; v < N; ++v)
        if (!used[v] && !shared_ok[v]) io.parameterize.pinned.push_back({int(v), uv_from[v]});
    const UvFieldResult f = computeUvFieldOnMesh(ctx, rgb, roi, cv::Mat(), mk, io);
    r.key_fields[size_t(k)] = f.field;
    r.key_uv[size_t(k)] = f.mesh_uv;
  };

  auto blendInto = [&](int a, int b, const Pass& fwd, const Pass& bwd) {
    for (int t = a + 1; t < b; ++t) {
      const double s = double(t - a) / double(b - a);
      const auto &pf = fwd.pos[size_t(t - a - 1)], &pb = bwd.pos[size_t(b - t - 1)];
      const auto &cf = fwd.conf[size_t(t - a - 1)], &cb = bwd.conf[size_t(b - t - 1)];
      const size_t NP = pointCount();
      std::vector<cv::Point2f> p(NP, cv::Point2f(NAN, NAN));
      std::vector<float> c(NP, 0.0f);
      for (size_t i = 0; i < NP; ++i) {
        const bool hf = i < pf.size() && finitePoint(pf[i]), hb = i < pb.size() && finitePoint(pb[i]);
        if (use_vis && !vis.valid(int(i), t)) continue;
        if (!hf || !hb) {  // one pass only (should not happen: the second follows the first's spans)
          if (hf) p[i] = pf[i], c[i] = cf[i];
          if (hb) p[i] = pb[i], c[i] = cb[i];
          continue;
        }
        // Confidence-weighted blend, each track weighted also by its nearness in time to its
        // key frame; a filled sample (confidence 0) still counts a little so the blend is defined.
        const double wf = (1 - s) * std::max(1e-3, double(cf[i])), wb = s * std::max(1e-3, double(cb[i]));
        p[i] = cv::Point2f(float((wf * pf[i].x + wb * pb[i].x) / (wf + wb)), float((wf * pf[i].y + wb * pb[i].y) / (wf + wb)));
        c[i] = float((wf * cf[i] + wb * cb[i]) / (wf + wb));
        if (cf[i] == 0 && cb[i] == 0) ++r.report.lost_samples;
      }
      store(t, p, c);
    }
  };
  auto onesFor = [&] { return std::vector<float>(pointCount(), 1.0f); };
  // The key frame's positions with the points not valid there left out (NaN).
  auto keyStart = [&](size_t k) {
    std::vector<cv::Point2f> s = r.key_positions[k];
    if (use_vis)
      for (size_t i = 0; i < s.size(); ++i)
        if (!vis.valid(int(i), keys[k].frame)) s[i] = cv::Point2f(NAN, NAN);
    return s;
  };
  auto pass = [&](int a, int b, size_t k, const Pass* guide) {
    return trackPass(ctx, frame_at, a, b, keyStart(k), adj, options.track, stepped, tris, local, options.seed,
                     &r.report.local, visp, int(k), guide);
  };

  // Intervals after the base key frame, then before it; the first pass over an interval
  // decides visibility, the second follows it.
  for (size_t k = base; k + 1 < size_t(K); ++k) {
    const int a = keys[k].frame, b = keys[k + 1].frame;
    const Pass fwd = pass(a, b, k, nullptr);
    makeKey(int(k + 1), fwd.pos.back(), int(k));
    store(b, keyStart(k + 1), onesFor());
    const Pass bwd = pass(b, a, k + 1, use_vis ? &fwd : nullptr);
    blendInto(a, b, fwd, bwd);
  }
  for (size_t k = base; k > 0; --k) {
    const int a = keys[k - 1].frame, b = keys[k].frame;
    const Pass bwd = pass(b, a, k, nullptr);
    makeKey(int(k - 1), bwd.pos.back(), int(k));
    store(a, keyStart(k - 1), onesFor());
    const Pass fwd = pass(a, b, k - 1, use_vis ? &bwd : nullptr);
    blendInto(a, b, fwd, bwd);
  }
  // The clip's ends beyond the first and last key frames: one direction only.
  {
    const int last = keys.back().frame;
    const Pass tail = pass(last, F - 1, size_t(K - 1), nullptr);
    for (int t = last + 1; t < F; ++t) store(t, tail.pos[size_t(t - last - 1)], tail.conf[size_t(t - last - 1)]);
    const int first = keys.front().frame;
    const Pass head = pass(first, 0, 0, nullptr);
    for (int t = first - 1; t >= 0; --t) store(t, head.pos[size_t(first - t - 1)], head.conf[size_t(first - t - 1)]);
  }
  // Trajectories: spans from visibility shifting (whole clip without); outside its span a
  // point sits at its nearest valid position (finite, ignored by the span-aware stages).
  const size_t NP = pointCount();
  while (P.size() < NP) {
    P.emplace_back(size_t(F), cv::Vec2f(NAN, NAN));
    C.emplace_back(size_t(F), 0.0f);
  }
  r.trajectories = video::Trajectories(int(NP), F);
  r.confidence.assign(NP * size_t(F), 0.0f);
  for (size_t i = 0; i < NP; ++i) {
    int a = 0, b = F - 1;
    if (use_vis) a = vis.first[i], b = vis.last[i];
    if (a > b) a = b = base_frame;  // never valid (cannot happen: a point is inserted where it is valid)
    r.trajectories.first[i] = a;
    r.trajectories.last[i] = b;
    cv::Vec2f fill = P[i][size_t(a)];
    if (!std::isfinite(fill[0])) fill = cv::Vec2f(r.key_positions[base][i].x, r.key_positions[base][i].y);
    for (int t = 0; t < F; ++t) {
      cv::Vec2f v = P[i][size_t(t)];
      const bool in = t >= a && t <= b;
      if (in && std::isfinite(v[0])) fill = v;
      if (!in || !std::isfinite(v[0])) v = t > b ? P[i][size_t(b)] : fill;
      if (!std::isfinite(v[0])) v = fill;
      r.trajectories.at(int(i), t) = v;
      r.confidence[i * size_t(F) + size_t(t)] = in ? C[i][size_t(t)] : 0.0f;
    }
  }
  if (use_vis) {
    r.origin = vis.origin;
    r.hidden = std::move(vis.hidden);
    r.report.deleted = vis.deleted;
    r.report.inserted = vis.inserted;
    r.report.insertions_refused = vis.refused;
    r.report.insertions_unmatched = vis.unmatched;
    for (const auto& h : r.hidden) r.report.hidden_frames += !h.empty();
    // Every key frame's positions and uv for every point.
    for (size_t k = 0; k < size_t(K); ++k) {
      RETEX_CHECK(r.key_positions[k].size() == NP && r.key_uv[k].size() == NP,
                  "trackVideoMesh: key frame {} has {} / {} entries for {} points", k, r.key_positions[k].size(),
                  r.key_uv[k].size(), NP);
    }
  }
  r.report.timings_ms["track"] = clock.lap();
  r.tracked = r.trajectories;
  countFlips(r);
  return r;
}

void optimizeVideoTrack(cl::Context& ctx, VideoMeshTrack& track, const std::vector<TrajectoryCorrection>& corrections,
                        const VideoRetextureOptions& options) {
  options.check();
  const int N = track.tracked.points, F = track.tracked.frames;
  for (const auto& c : corrections) {
    RETEX_CHECK_INPUT(c.frame >= 0 && c.frame < F, "--corrections", "correction at frame {}: the clip has {} frames",
                      c.frame, F);
    RETEX_CHECK_INPUT(c.point >= 0 && c.point < N, "--corrections", "correction of point {}: the mesh has {} vertices",
                      c.point, N);
  }
  Clock clock;
  track.report.global = {};
  if (options.global_optimize) {
    track.trajectories = globalOptimize(ctx, track.tracked, track.allTriangles(), track.key_frames, corrections,
                                        options.global, &track.report.global);
  } else {
    track.trajectories = track.tracked;
    for (const auto& c : corrections) track.trajectories.at(c.point, c.frame) = cv::Vec2f(c.pos.x, c.pos.y);
    track.report.global.corrections = int(corrections.size());
  }
  if (track.plane) {
    const std::vector<cv::Point2f>& base = track.key_positions[size_t(track.base_key)];
    track.frame_homography.resize(size_t(F));
    for (int t = 0; t < F; ++t) {
      const std::vector<cv::Point2f> p = track.positions(t);
      std::vector<cv::Point2f> from, to;
      for (int i = 0; i < N; ++i)
        if (track.trajectories.valid(i, t)) from.push_back(base[size_t(i)]), to.push_back(p[size_t(i)]);
      track.frame_homography[size_t(t)] = fitHomography(from, to);
    }
  }
  track.report.timings_ms["global"] = clock.lap();
  countFlips(track);
}

cv::Mat videoFrameField(const VideoMeshTrack& track, int t, cv::Size size) {
  RETEX_CHECK(t >= 0 && t < track.frames(), "videoFrameField: frame {} out of range", t);
  const auto& keys = track.key_frames;
  // Bracketing key frames and the weight of the later one.
  size_t ka = 0, kb = 0;
  double s = 0;
  if (t <= keys.front()) {
    ka = kb = 0;
  } else if (t >= keys.back()) {
    ka = kb = keys.size() - 1;
  } else {
    kb = size_t(std::upper_bound(keys.begin(), keys.end(), t) - keys.begin());
    ka = kb - 1;
    s = double(t - keys[ka]) / double(keys[kb] - keys[ka]);
    if (t == keys[ka]) s = 0;
  }
  if (track.plane) {
    RETEX_CHECK(track.frame_homography.size() == size_t(track.frames()),
                "videoFrameField: a plane's homographies are fitted by optimizeVideoTrack first");
    const cv::Matx33d back = track.frame_homography[size_t(t)].inv();  // frame t -> base key frame
    const cv::Matx33d m = track.plane->homography * back;
    const cv::Mat& roi = track.key_rois[size_t(track.base_key)];
    cv::Mat field(size, CV_32FC2, cv::Scalar(NAN, NAN));
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        const cv::Point2d q = applyH(back, {double(x), double(y)});
        const int qx = int(std::lround(q.x)), qy = int(std::lround(q.y));
        if (qx < 0 || qy < 0 || qx >= roi.cols || qy >= roi.rows || !roi.at<unsigned char>(qy, qx)) continue;
        const cv::Vec3d u = m * cv::Vec3d(x, y, 1);
        if (u[2] > 1e-12) field.at<cv::Vec2f>(y, x) = cv::Vec2f(float(u[0] / u[2]), float(u[1] / u[2]));
      }
    bool changed = false;
    for (int i = 0; i < track.trajectories.points; ++i)
      changed = changed || track.trajectories.first[size_t(i)] != 0 || track.trajectories.last[size_t(i)] != track.frames() - 1;
    if (!track.origin.empty() && changed) {
      // Visibility shifting changed the mesh: the plane only where the visible mesh is.
      field.setTo(cv::Scalar(NAN, NAN), meshCoverage(track.triangles(t), track.positions(t), size) == 0);
    }
    if (size_t(t) < track.hidden.size() && !track.hidden[size_t(t)].empty())
      field.setTo(cv::Scalar(NAN, NAN), track.hidden[size_t(t)]);
    return field;
  }
  const std::vector<cv::Point2f> p = track.positions(t);
  const std::vector<cv::Vec3i> tris = track.triangles(t);
  cv::Mat field(size, CV_32FC2, cv::Scalar(NAN, NAN));
  auto sample = [&](size_t k, int tri, double l0, double l1, double l2) {
    return sampleCarried(track.key_fields[k], track.key_positions[k], track.key_uv[k], tris[size_t(tri)], l0, l1, l2);
  };
  rasterize(tris, p, size, [&](int x, int y, int tri, double l0, double l1, double l2) {
    cv::Vec2d uv = sample(ka, tri, l0, l1, l2);
    if (kb != ka && s > 0) uv = uv * (1 - s) + sample(kb, tri, l0, l1, l2) * s;
    field.at<cv::Vec2f>(y, x) = cv::Vec2f(float(uv[0]), float(uv[1]));
  });
  // Visibility shifting: band pixels labelled background stay unpainted.
  if (size_t(t) < track.hidden.size() && !track.hidden[size_t(t)].empty() && track.hidden[size_t(t)].size() == size)
    field.setTo(cv::Scalar(NAN, NAN), track.hidden[size_t(t)]);
  return field;
}


// ---- saving and resuming ----

void saveVideoTrack(const std::filesystem::path& dir, const VideoMeshTrack& track, const std::string& key) {
  ensureDirectory(dir);
  nlohmann::json j;
  j["format"] = "retex-video-track";
  j["version"] = 1;
  j["key"] = key;
  j["frames"] = track.frames();
  j["points"] = track.trajectories.points;
  j["mesh_vertices"] = track.mesh.vertices.size();
  j["key_frames"] = track.key_frames;
  j["base_key"] = track.base_key;
  if (track.plane) {
    const auto& h = track.plane->homography;
    j["plane"] = {{"homography", {h(0, 0), h(0, 1), h(0, 2), h(1, 0), h(1, 1), h(1, 2), h(2, 0), h(2, 1), h(2, 2)}},
                  {"focal", track.plane->focal},
                  {"aspect", track.plane->aspect}};
  }
  nlohmann::json tris = nlohmann::json::array();
  for (const auto& t : track.mesh.triangles) tris.push_back({t[0], t[1], t[2]});
  j["triangles"] = tris;
  nlohmann::json edges = nlohmann::json::array();
  for (const auto& e : track.mesh.edges) edges.push_back({e[0], e[1]});
  j["edges"] = edges;
  j["boundary"] = track.mesh.boundary;
  j["feature_points"] = track.mesh.feature_points;
  j["seed_vertices"] = track.mesh.seed_vertices;
  nlohmann::json keys = nlohmann::json::array();
  for (size_t k = 0; k < track.key_frames.size(); ++k) {
    nlohmann::json pk = nlohmann::json::array(), uk = nlohmann::json::array();
    for (const auto& p : track.key_positions[k]) pk.push_back({p.x, p.y});
    for (const auto& u : track.key_uv[k]) uk.push_back({u.x, u.y});
    keys.push_back({{"frame", track.key_frames[k]}, {"positions", pk}, {"uv", uk}});
    const std::string stem = "key_" + std::to_string(track.key_frames[k]);
    io::writeExr(dir / (stem + "_uv.exr"), track.key_fields[k], {"u", "v"});
    io::writeImage(dir / (stem + "_roi.png"), track.key_rois[k]);
  }
  j["keys"] = keys;
  // Visibility shifting: per point its mesh vertex and validity span, per frame the unpainted pixels.
  if (!track.origin.empty()) {
    j["origin"] = track.origin;
    j["first"] = track.tracked.first;
    j["last"] = track.tracked.last;
    std::vector<int> hidden_frames;
    for (size_t t = 0; t < track.hidden.size(); ++t)
      if (!track.hidden[t].empty()) {
        hidden_frames.push_back(int(t));
        io::writeImage(dir / ("hidden_" + std::to_string(t) + ".png"), track.hidden[t]);
      }
    j["hidden_frames"] = hidden_frames;
  }
  const auto& rep = track.report;
  j["report"] = {{"matches", rep.matches},         {"inliers", rep.inliers},
                 {"anchored", rep.anchored},       {"snapped", rep.snapped},
                 {"shared_vertices", rep.shared_vertices},
                 {"lost_samples", rep.lost_samples}, {"flipped_frames", rep.flipped_frames},
                 {"max_flipped", rep.max_flipped}, {"deleted", rep.deleted}, {"inserted", rep.inserted},
                 {"insertions_refused", rep.insertions_refused}, {"insertions_unmatched", rep.insertions_unmatched},
                 {"hidden_frames", rep.hidden_frames}};
  // Trajectories: an EXR of N rows x F columns, channels x, y, confidence (exact floats).
  cv::Mat traj(track.tracked.points, track.frames(), CV_32FC3);
  for (int i = 0; i < track.tracked.points; ++i)
    for (int t = 0; t < track.frames(); ++t) {
      const cv::Vec2f p = track.tracked.at(i, t);
      traj.at<cv::Vec3f>(i, t) = {track.confidence[size_t(i) * size_t(track.frames()) + size_t(t)], p[0], p[1]};  // c, x, y
    }
  io::writeExr(dir / "trajectories.exr", traj, {"c", "x", "y"});
  writeFileAtomic(dir / "video_track.json", j.dump(1));
}

std::optional<VideoTrackRecord> parseVideoTrack(std::string_view text, const std::string& subject,
                                                const std::string* key) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(fmt::format("not a video track file: {}", e.what()), subject);
  }
  try {
    RETEX_CHECK_INPUT(j.is_object(), subject, "not a video track file (not a JSON object)");
    if (j.value("format", "") != "retex-video-track" || j.value("version", 0) != 1)
      throw InvalidInput("not a retex video track file (format/version)", subject);
    if (key && j.value("key", "") != *key) return std::nullopt;  // other inputs or options: recompute
    VideoTrackRecord rec;
    VideoMeshTrack& r = rec.track;
    const int F = j.at("frames").get<int>(), N = j.at("points").get<int>();
    RETEX_CHECK_INPUT(F > 0 && N > 0 && F < 10000000 && N < 10000000, subject, "bad frame or point count");
    RETEX_CHECK_INPUT(int64_t(F) * int64_t(N) <= int64_t(1) << 31, subject,
                      "{} frames x {} points is too large a track", F, N);
    rec.frames = F;
    rec.points = N;
    r.key_frames = j.at("key_frames").get<std::vector<int>>();
    RETEX_CHECK_INPUT(!r.key_frames.empty(), subject, "no key frame");
    for (int k : r.key_frames) RETEX_CHECK_INPUT(k >= 0 && k < F, subject, "key frame {} out of range (0..{})", k, F - 1);
    r.base_key = j.value("base_key", 0);
    RETEX_CHECK_INPUT(r.base_key >= 0 && r.base_key < int(r.key_frames.size()), subject, "base key frame out of range");
    if (j.contains("plane")) {
      const auto h = j.at("plane").at("homography").get<std::vector<double>>();
      RETEX_CHECK_INPUT(h.size() == 9, subject, "a plane homography has 9 entries");
      PlaneMapping pm;
      for (int i = 0; i < 9; ++i) pm.homography.val[i] = h[size_t(i)];
      pm.focal = j.at("plane").at("focal").get<double>();
      pm.aspect = j.at("plane").at("aspect").get<double>();
      r.plane = pm;
    }
    for (const auto& t : j.at("triangles")) {
      const cv::Vec3i tri(t.at(0).get<int>(), t.at(1).get<int>(), t.at(2).get<int>());
      for (int c = 0; c < 3; ++c) RETEX_CHECK_INPUT(tri[c] >= 0 && tri[c] < N, subject, "triangle vertex out of range");
      r.mesh.triangles.push_back(tri);
    }
    for (const auto& e : j.at("edges")) {
      const cv::Vec2i edge(e.at(0).get<int>(), e.at(1).get<int>());
      RETEX_CHECK_INPUT(edge[0] >= 0 && edge[0] < N && edge[1] >= 0 && edge[1] < N, subject, "edge vertex out of range");
      r.mesh.edges.emplace_back(edge[0], edge[1]);
    }
    r.mesh.boundary = j.at("boundary").get<std::vector<unsigned char>>();
    r.mesh.feature_points = j.at("feature_points").get<int>();
    r.mesh.seed_vertices = j.at("seed_vertices").get<std::vector<int>>();
    const auto& keys = j.at("keys");
    RETEX_CHECK_INPUT(keys.is_array() && keys.size() == r.key_frames.size(), subject, "key frame lists disagree");
    for (size_t k = 0; k < keys.size(); ++k) {
      std::vector<cv::Point2f> pk;
      std::vector<cv::Point2d> uk;
      for (const auto& p : keys[k].at("positions")) pk.emplace_back(p.at(0).get<float>(), p.at(1).get<float>());
      for (const auto& u : keys[k].at("uv")) uk.emplace_back(u.at(0).get<double>(), u.at(1).get<double>());
      RETEX_CHECK_INPUT(int(pk.size()) == N && int(uk.size()) == N, subject, "key frame {} has the wrong vertex count", k);
      r.key_positions.push_back(pk);
      r.key_uv.push_back(uk);
    }
    const int n0 = j.value("mesh_vertices", N);
    RETEX_CHECK_INPUT(n0 > 0 && n0 <= N, subject, "mesh_vertices {} out of range (1..{})", n0, N);
    rec.mesh_vertices = n0;
    r.mesh.vertices.resize(size_t(n0));
    // The mesh's own vertices are the base key frame's positions.
    for (int i = 0; i < n0; ++i) r.mesh.vertices[size_t(i)] = cv::Point2d(r.key_positions[size_t(r.base_key)][size_t(i)]);
    if (j.contains("origin")) {
      r.origin = j.at("origin").get<std::vector<int>>();
      rec.first = j.at("first").get<std::vector<int>>();
      rec.last = j.at("last").get<std::vector<int>>();
      RETEX_CHECK_INPUT(int(r.origin.size()) == N && int(rec.first.size()) == N && int(rec.last.size()) == N, subject,
                        "origin / first / last need one entry per point");
      for (int i = 0; i < N; ++i)
        RETEX_CHECK_INPUT(r.origin[size_t(i)] >= 0 && r.origin[size_t(i)] < n0 && (i >= n0 || r.origin[size_t(i)] == i),
                          subject, "point {} stands for a vertex out of range", i);
      rec.hidden_frames = j.at("hidden_frames").get<std::vector<int>>();
      for (int t : rec.hidden_frames) RETEX_CHECK_INPUT(t >= 0 && t < F, subject, "hidden frame {} out of range", t);
    }
    const auto& rep = j.at("report");
    r.report.matches = rep.at("matches").get<std::vector<int>>();
    r.report.inliers = rep.at("inliers").get<std::vector<int>>();
    r.report.anchored = rep.at("anchored").get<std::vector<int>>();
    r.report.snapped = rep.value("snapped", std::vector<int>());
    r.report.shared_vertices = rep.at("shared_vertices").get<int>();
    r.report.lost_samples = rep.at("lost_samples").get<int>();
    r.report.flipped_frames = rep.at("flipped_frames").get<int>();
    r.report.max_flipped = rep.at("max_flipped").get<int>();
    r.report.deleted = rep.value("deleted", 0);
    r.report.inserted = rep.value("inserted", 0);
    r.report.insertions_refused = rep.value("insertions_refused", 0);
    r.report.insertions_unmatched = rep.value("insertions_unmatched", 0);
    r.report.hidden_frames = rep.value("hidden_frames", 0);
    return rec;
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(fmt::format("malformed video track file: {}", e.what()), subject);
  }
}

bool loadVideoTrack(const std::filesystem::path& dir, const std::string& key, VideoMeshTrack& track) {
  const auto path = dir / "video_track.json";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return false;
  const std::string subject = path.string();
  std::optional<VideoTrackRecord> rec = parseVideoTrack(readFile(path), subject, &key);
  if (!rec) return false;
  VideoMeshTrack& r = rec->track;
  const int F = rec->frames, N = rec->points;
  // The files the JSON names: per key frame its uv field and ROI, the trajectories, the hidden masks.
  for (int kf : r.key_frames) {
    const std::string stem = "key_" + std::to_string(kf);
    const io::ExrImage f = io::readExr(dir / (stem + "_uv.exr"));
    cv::Mat uv;
    cv::merge(std::vector<cv::Mat>{f.channel("u"), f.channel("v")}, uv);
    r.key_fields.push_back(uv);
    r.key_rois.push_back(io::readMask(dir / (stem + "_roi.png")));
  }
  const io::ExrImage tr = io::readExr(dir / "trajectories.exr");
  RETEX_CHECK_INPUT(tr.width() == F && tr.height() == N, (dir / "trajectories.exr").string(),
                    "trajectories are {}x{}, expected {}x{}", tr.width(), tr.height(), F, N);
  const cv::Mat x = tr.channel("x"), y = tr.channel("y"), c = tr.channel("c");
  r.trajectories = video::Trajectories(N, F);
  r.confidence.assign(size_t(N) * size_t(F), 0);
  for (int i = 0; i < N; ++i)
    for (int t = 0; t < F; ++t) {
      r.trajectories.at(i, t) = {x.at<float>(i, t), y.at<float>(i, t)};
      r.confidence[size_t(i) * size_t(F) + size_t(t)] = c.at<float>(i, t);
    }
  if (!r.origin.empty()) {
    r.trajectories.first = rec->first;
    r.trajectories.last = rec->last;
    r.hidden.assign(size_t(F), cv::Mat());
    for (int t : rec->hidden_frames) r.hidden[size_t(t)] = io::readMask(dir / ("hidden_" + std::to_string(t) + ".png"));
  }
  r.trajectories.check();
  r.tracked = r.trajectories;
  track = std::move(r);
  return true;
}

}  // namespace retex::retexture
