#include "video/track.h"

#include <cmath>
#include <limits>
#include <set>
#include <unordered_map>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "cl/device_image.h"
#include "core/error.h"
#include "imgproc/pyramid.h"

namespace retex::video {

void TrackOptions::check() const {
  RETEX_CHECK_ARG(levels >= 1 && levels <= 8, "levels", "levels must be in [1, 8], got {}", levels);
  RETEX_CHECK_ARG(half_window >= 1 && half_window <= 12, "half_window",
                  "half_window must be in [1, 12] (the kernel's private patch), got {}", half_window);
  RETEX_CHECK_ARG(iterations >= 1 && iterations <= 1000, "iterations", "iterations must be in [1, 1000], got {}",
                  iterations);
  RETEX_CHECK_ARG(std::isfinite(epsilon) && epsilon > 0.0f, "epsilon", "epsilon must be > 0, got {}", epsilon);
  RETEX_CHECK_ARG(std::isfinite(min_det) && min_det >= 0.0f, "min_det", "min_det must be >= 0, got {}", min_det);
  RETEX_CHECK_ARG(affine_half_window >= 1 && affine_half_window <= 32, "affine_half_window",
                  "affine_half_window must be in [1, 32], got {}", affine_half_window);
  RETEX_CHECK_ARG(std::isfinite(min_pivot) && min_pivot >= 0.0f, "min_pivot", "min_pivot must be >= 0, got {}",
                  min_pivot);
  RETEX_CHECK_ARG(std::isfinite(max_affine_jump) && max_affine_jump > 0.0f, "max_affine_jump",
                  "max_affine_jump must be > 0, got {}", max_affine_jump);
  RETEX_CHECK_ARG(std::isfinite(fb_sigma) && fb_sigma > 0.0f, "fb_sigma", "fb_sigma must be > 0, got {}", fb_sigma);
  RETEX_CHECK_ARG(std::isfinite(ncc_floor) && ncc_floor >= -1.0f && ncc_floor < 1.0f, "ncc_floor",
                  "ncc_floor must be in [-1, 1), got {}", ncc_floor);
  RETEX_CHECK_ARG(std::isfinite(min_confidence) && min_confidence >= 0.0f && min_confidence <= 1.0f,
                  "min_confidence", "min_confidence must be in [0, 1], got {}", min_confidence);
}

FlowFunction disFlow(int preset) {
  RETEX_CHECK_ARG(preset >= cv::DISOpticalFlow::PRESET_ULTRAFAST && preset <= cv::DISOpticalFlow::PRESET_MEDIUM,
                  "preset", "DIS preset must be 0 (ultrafast), 1 (fast) or 2 (medium), got {}", preset);
  cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(preset);
  return [dis](const cv::Mat& prev, const cv::Mat& next) {
    cv::Mat f;
    // DIS needs a side of at least 12 pixels; below that the field is zero (LK alone).
    if (std::max(prev.cols, prev.rows) < 12) return cv::Mat(prev.size(), CV_32FC2, cv::Scalar(0, 0));
    dis->calc(prev, next, f);
    return f;
  };
}

FlowFunction retexFlow(cl::Context& ctx, const FlowOptions& options) {
  options.check();
  return [&ctx, options](const cv::Mat& prev, const cv::Mat& next) {
    if (std::max(prev.cols, prev.rows) < 12) return cv::Mat(prev.size(), CV_32FC2, cv::Scalar(0, 0));
    return flow(ctx, prev, next, options);
  };
}

cv::Mat toGrey(const cv::Mat& frame) {
  RETEX_CHECK_INPUT(!frame.empty(), "frame", "empty frame");
  const int ch = frame.channels();
  RETEX_CHECK_INPUT(ch == 1 || ch == 3 || ch == 4, "frame", "a frame has 1, 3 or 4 channels, got {}", ch);
  double scale = 1.0;
  switch (frame.depth()) {
    case CV_8U: scale = 1.0 / 255.0; break;
    case CV_16U: scale = 1.0 / 65535.0; break;
    case CV_32F: case CV_64F: break;
    default: throw InvalidInput(fmt::format("unsupported frame depth {}", frame.depth()), "frame");
  }
  cv::Mat f;
  frame.convertTo(f, CV_MAKETYPE(CV_32F, ch), scale);
  if (ch == 3) cv::cvtColor(f, f, cv::COLOR_BGR2GRAY);
  if (ch == 4) cv::cvtColor(f, f, cv::COLOR_BGRA2GRAY);
  if (!f.isContinuous()) f = f.clone();
  return f;
}

int trackLevels(cv::Size size, int levels) {
  int n = 1;
  cv::Size s = size;
  while (n < levels) {
    const cv::Size next = pyrDownSize(s);
    if (std::min(next.width, next.height) < 8) break;
    s = next;
    ++n;
  }
  return n;
}

DevicePyramid buildDevicePyramid(cl::Context& ctx, const cv::Mat& grey, int levels) {
  RETEX_CHECK(grey.type() == CV_32FC1, "buildDevicePyramid: grey CV_32FC1 expected");
  const int n = trackLevels(grey.size(), levels);
  PyramidOptions po;
  po.levels = n;
  const auto pyr = gaussianPyramid(cl::DeviceImage::upload(ctx, grey), po);
  DevicePyramid d;
  size_t total = 0;
  std::vector<cl_int> info;
  for (const auto& level : pyr) {
    d.sizes.push_back(level.size());
    d.offsets.push_back(static_cast<int>(total));
    info.insert(info.end(), {static_cast<cl_int>(total), level.width(), level.height()});
    total += level.pixels();
  }
  RETEX_CHECK(total < size_t(std::numeric_limits<int>::max()), "pyramid too large for int offsets");
  d.data = cl::Buffer(ctx, total * sizeof(float));
  for (size_t l = 0; l < pyr.size(); ++l)
    cl::check(ctx.queue().enqueueCopyBuffer(pyr[l].buffer().get(), d.data.get(), 0, d.offsets[l] * sizeof(float),
                                            pyr[l].bytes()),
              "clEnqueueCopyBuffer");
  d.info = cl::Buffer(ctx, info.size() * sizeof(cl_int));
  d.info.write(info.data(), info.size() * sizeof(cl_int));
  d.level0 = pyr[0].buffer();
  return d;
}

namespace {

std::vector<cl_float> flatten(const std::vector<cv::Point2f>& p) {
  std::vector<cl_float> f(2 * p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    f[2 * i] = p[i].x;
    f[2 * i + 1] = p[i].y;
  }
  return f;
}

cl::Buffer uploadFloats(cl::Context& ctx, const std::vector<cl_float>& v) {
  cl::Buffer b(ctx, std::max<size_t>(1, v.size()) * sizeof(cl_float));
  if (!v.empty()) b.write(v.data(), v.size() * sizeof(cl_float));
  return b;
}

}  // namespace

LkResult lkTranslation(cl::Context& ctx, const DevicePyramid& a, const DevicePyramid& b,
                       const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& guess,
                       const TrackOptions& options) {
  options.check();
  RETEX_CHECK(from.size() == guess.size(), "lkTranslation: {} points but {} guesses", from.size(), guess.size());
  RETEX_CHECK(a.sizes == b.sizes && !a.sizes.empty(), "lkTranslation: pyramids of different shapes");
  const size_t n = from.size();
  LkResult res;
  res.pos.resize(n);
  res.ncc.resize(n);
  res.status.resize(n);
  if (n == 0) return res;
  cl::Buffer d_from = uploadFloats(ctx, flatten(from)), d_guess = uploadFloats(ctx, flatten(guess));
  cl::Buffer d_out(ctx, n * 2 * sizeof(cl_float)), d_ncc(ctx, n * sizeof(cl_float)), d_st(ctx, n * sizeof(cl_int));
  auto k = ctx.kernel("video/track", "lk_translation");
  ctx.run(k, {n}, a.data, b.data, a.info, static_cast<cl_int>(a.sizes.size()), d_from, d_guess, static_cast<cl_int>(n),
          static_cast<cl_int>(options.half_window), static_cast<cl_int>(options.iterations), options.epsilon,
          options.min_det, d_out, d_ncc, d_st);
  std::vector<cl_float> out(2 * n);
  std::vector<cl_int> st(n);
  d_out.read(out.data(), out.size() * sizeof(cl_float));
  d_ncc.read(res.ncc.data(), n * sizeof(cl_float));
  d_st.read(st.data(), n * sizeof(cl_int));
  for (size_t i = 0; i < n; ++i) {
    res.pos[i] = {out[2 * i], out[2 * i + 1]};
    res.status[i] = static_cast<LkStatus>(st[i]);
  }
  return res;
}

LkResult lkAffineReference(cl::Context& ctx, const DevicePyramid& b, const std::vector<float>& patches,
                           std::vector<cv::Vec6f>& state, const TrackOptions& options) {
  options.check();
  const int side = 2 * options.affine_half_window + 3;
  const size_t n = state.size();
  RETEX_CHECK(patches.size() == n * side * side, "lkAffineReference: {} patch floats for {} points", patches.size(),
              n);
  LkResult res;
  res.pos.resize(n);
  res.ncc.resize(n);
  res.status.resize(n);
  if (n == 0) return res;
  cl::Buffer d_patch = uploadFloats(ctx, patches);
  std::vector<cl_float> s(6 * n);
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 6; ++c) s[6 * i + c] = state[i][c];
  cl::Buffer d_state = uploadFloats(ctx, s);
  cl::Buffer d_ncc(ctx, n * sizeof(cl_float)), d_st(ctx, n * sizeof(cl_int));
  auto k = ctx.kernel("video/track", "lk_affine_ref");
  ctx.run(k, {n}, b.level0, static_cast<cl_int>(b.sizes[0].width), static_cast<cl_int>(b.sizes[0].height), d_patch,
          static_cast<cl_int>(options.affine_half_window), d_state, static_cast<cl_int>(n),
          static_cast<cl_int>(options.iterations), options.epsilon, options.min_pivot, d_ncc, d_st);
  std::vector<cl_int> st(n);
  d_state.read(s.data(), s.size() * sizeof(cl_float));
  d_ncc.read(res.ncc.data(), n * sizeof(cl_float));
  d_st.read(st.data(), n * sizeof(cl_int));
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 6; ++c) state[i][c] = s[6 * i + c];
    res.pos[i] = {state[i][4], state[i][5]};
    res.status[i] = static_cast<LkStatus>(st[i]);
  }
  return res;
}

std::vector<float> refPatch(const cv::Mat& grey, cv::Point2f p, int half_window) {
  RETEX_CHECK(grey.type() == CV_32FC1 && !grey.empty(), "refPatch: grey CV_32FC1 expected");
  const int side = 2 * half_window + 3, w = grey.cols, h = grey.rows;
  std::vector<float> out(static_cast<size_t>(side) * side);
  for (int v = 0; v < side; ++v)
    for (int u = 0; u < side; ++u) {
      float x = std::clamp(p.x + static_cast<float>(u - half_window - 1), 0.0f, static_cast<float>(w - 1));
      float y = std::clamp(p.y + static_cast<float>(v - half_window - 1), 0.0f, static_cast<float>(h - 1));
      const float fx = std::floor(x), fy = std::floor(y);
      const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
      const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
      const float ax = x - fx, ay = y - fy;
      const float* r0 = grey.ptr<float>(y0);
      const float* r1 = grey.ptr<float>(y1);
      const float top = r0[x0] + ax * (r0[x1] - r0[x0]);
      const float bot = r1[x0] + ax * (r1[x1] - r1[x0]);
      out[static_cast<size_t>(v) * side + u] = top + ay * (bot - top);
    }
  return out;
}

// ---------------------------------------------------------------------------------------
// PointTracker

struct PointTracker::Impl {
  cl::Context* ctx = nullptr;  // null: twins
  TrackOptions opt;
  int frames = 0;
  cv::Size size;
  cv::Mat grey, grey8;                 // current frame
  DevicePyramid dpyr;                  // current pyramid (device)
  std::vector<cv::Mat> hpyr;           // current pyramid (twin)
  struct State {
    std::vector<float> patch;  // reference patch
    cv::Matx22f A = cv::Matx22f::eye();
    bool lost = false;
  };
  std::unordered_map<int, State> states;

  void setFrame(const cv::Mat& g, DevicePyramid&& d, std::vector<cv::Mat>&& h) {
    grey = g;
    grey.convertTo(grey8, CV_8U, 255.0);
    dpyr = std::move(d);
    hpyr = std::move(h);
  }
  void build(const cv::Mat& g, DevicePyramid& d, std::vector<cv::Mat>& h) const {
    if (ctx) {
      d = buildDevicePyramid(*ctx, g, opt.levels);
    } else {
      PyramidOptions po;
      po.levels = trackLevels(g.size(), opt.levels);
      h = ref::gaussianPyramid(g, po);
      for (auto& m : h)
        if (!m.isContinuous()) m = m.clone();
    }
  }
  LkResult translate(bool forward, const DevicePyramid& dnext, const std::vector<cv::Mat>& hnext,
                     const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& guess) const {
    if (ctx) return forward ? lkTranslation(*ctx, dpyr, dnext, from, guess, opt)
                            : lkTranslation(*ctx, dnext, dpyr, from, guess, opt);
    return forward ? ref::lkTranslation(hpyr, hnext, from, guess, opt) : ref::lkTranslation(hnext, hpyr, from, guess, opt);
  }
};

PointTracker::PointTracker(cl::Context& ctx, TrackOptions options) : impl_(std::make_unique<Impl>()) {
  options.check();
  impl_->ctx = &ctx;
  impl_->opt = std::move(options);
}
PointTracker::PointTracker(TrackOptions options) : impl_(std::make_unique<Impl>()) {
  options.check();
  impl_->opt = std::move(options);
}
PointTracker::~PointTracker() = default;
PointTracker::PointTracker(PointTracker&&) noexcept = default;
PointTracker& PointTracker::operator=(PointTracker&&) noexcept = default;

int PointTracker::frameCount() const { return impl_->frames; }
const TrackOptions& PointTracker::options() const { return impl_->opt; }

void PointTracker::start(const cv::Mat& frame) {
  Impl& m = *impl_;
  cv::Mat g = toGrey(frame);
  DevicePyramid d;
  std::vector<cv::Mat> h;
  m.build(g, d, h);
  m.size = g.size();
  m.setFrame(g, std::move(d), std::move(h));
  m.states.clear();
  m.frames = 1;
}

namespace {

cv::Point2f sampleFlow(const cv::Mat& flow, cv::Point2f p) {
  const int w = flow.cols, h = flow.rows;
  const float x = std::clamp(p.x, 0.0f, static_cast<float>(w - 1)), y = std::clamp(p.y, 0.0f, static_cast<float>(h - 1));
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const float ax = x - static_cast<float>(x0), ay = y - static_cast<float>(y0);
  const cv::Vec2f a = flow.at<cv::Vec2f>(y0, x0), b = flow.at<cv::Vec2f>(y0, x1);
  const cv::Vec2f c = flow.at<cv::Vec2f>(y1, x0), d = flow.at<cv::Vec2f>(y1, x1);
  const cv::Vec2f v = (a * (1 - ax) + b * ax) * (1 - ay) + (c * (1 - ax) + d * ax) * ay;
  return {v[0], v[1]};
}

bool inside(cv::Point2f p, cv::Size s) {
  return std::isfinite(p.x) && std::isfinite(p.y) && p.x >= 0.0f && p.y >= 0.0f &&
         p.x <= static_cast<float>(s.width - 1) && p.y <= static_cast<float>(s.height - 1);
}

void checkIds(const std::vector<TrackedPoint>& points) {
  std::set<int> ids;
  for (const auto& p : points)
    RETEX_CHECK_INPUT(ids.insert(p.id).second, "points", "duplicate point id {}", p.id);
}

}  // namespace

void PointTracker::step(const cv::Mat& next_frame, std::vector<TrackedPoint>& points) {
  Impl& m = *impl_;
  RETEX_CHECK(m.frames > 0, "PointTracker::step before start()");
  checkIds(points);
  cv::Mat g = toGrey(next_frame);
  RETEX_CHECK_INPUT(g.size() == m.size, "frame", "frame {} is {}x{}, the first frame was {}x{}", m.frames, g.cols,
                    g.rows, m.size.width, m.size.height);
  const TrackOptions& o = m.opt;

  // Forget ids no longer in the set; add new / re-validated points.
  std::set<int> present;
  for (const auto& p : points) present.insert(p.id);
  for (auto it = m.states.begin(); it != m.states.end();)
    it = present.count(it->first) ? std::next(it) : m.states.erase(it);
  std::vector<size_t> active;
  for (size_t i = 0; i < points.size(); ++i) {
    TrackedPoint& p = points[i];
    auto it = m.states.find(p.id);
    if (!p.valid) {
      if (it != m.states.end()) it->second.lost = true;
      continue;
    }
    if (it == m.states.end() || it->second.lost) {
      if (!inside(p.pos, m.size)) {
        p.valid = false;
        p.confidence = 0.0f;
        if (it != m.states.end()) it->second.lost = true;
        continue;
      }
      Impl::State s;
      if (o.affine_reference) s.patch = refPatch(m.grey, p.pos, o.affine_half_window);
      m.states[p.id] = std::move(s);
    }
    active.push_back(i);
  }

  DevicePyramid dnext;
  std::vector<cv::Mat> hnext;
  m.build(g, dnext, hnext);
  cv::Mat g8;
  g.convertTo(g8, CV_8U, 255.0);

  if (!active.empty()) {
    const size_t n = active.size();
    std::vector<cv::Point2f> from(n), guess(n);
    cv::Mat flow;
    if (o.flow) {
      flow = o.flow(m.grey8, g8);
      RETEX_CHECK(flow.type() == CV_32FC2 && flow.size() == m.size, "the flow source returned a {}x{} field of type {}, "
                  "expected CV_32FC2 {}x{}", flow.cols, flow.rows, flow.type(), m.size.width, m.size.height);
    }
    for (size_t k = 0; k < n; ++k) {
      from[k] = points[active[k]].pos;
      guess[k] = flow.empty() ? from[k] : from[k] + sampleFlow(flow, from[k]);
    }
    const LkResult fwd = m.translate(true, dnext, hnext, from, guess);
    std::vector<cv::Point2f> final_pos = fwd.pos;
    std::vector<float> ncc = fwd.ncc;
    std::vector<bool> ok(n);
    for (size_t k = 0; k < n; ++k) ok[k] = fwd.status[k] == LkStatus::Tracked;
    if (o.affine_reference) {
      const int side = 2 * o.affine_half_window + 3;
      std::vector<float> patches(n * side * side);
      std::vector<cv::Vec6f> st(n);
      for (size_t k = 0; k < n; ++k) {
        const Impl::State& s = m.states[points[active[k]].id];
        std::copy(s.patch.begin(), s.patch.end(), patches.begin() + k * side * side);
        const cv::Point2f t = std::isfinite(fwd.pos[k].x) ? fwd.pos[k] : guess[k];
        st[k] = cv::Vec6f(s.A(0, 0), s.A(0, 1), s.A(1, 0), s.A(1, 1), t.x, t.y);
      }
      const LkResult aff = m.ctx ? lkAffineReference(*m.ctx, dnext, patches, st, o)
                                 : ref::lkAffineReference(g, patches, st, o);
      for (size_t k = 0; k < n; ++k) {
        ncc[k] = aff.ncc[k];
        const bool aff_ok = aff.status[k] == LkStatus::Tracked;
        const bool near = !ok[k] || cv::norm(aff.pos[k] - fwd.pos[k]) <= o.max_affine_jump;
        if (aff_ok && near) {
          final_pos[k] = aff.pos[k];
          ok[k] = true;
          m.states[points[active[k]].id].A = cv::Matx22f(st[k][0], st[k][1], st[k][2], st[k][3]);
        } else if (aff.status[k] != LkStatus::Tracked) {
          ok[k] = false;
        }
      }
    }
    // Forward-backward check: track the final positions back into the current frame,
    // starting from the reversed initial displacement.
    std::vector<cv::Point2f> back_guess(n);
    for (size_t k = 0; k < n; ++k) back_guess[k] = final_pos[k] - (guess[k] - from[k]);
    std::vector<cv::Point2f> back_from = final_pos;
    for (auto& p : back_from)
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) p = {0.0f, 0.0f};
    for (auto& p : back_guess)
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) p = {0.0f, 0.0f};
    const LkResult back = m.translate(false, dnext, hnext, back_from, back_guess);
    for (size_t k = 0; k < n; ++k) {
      TrackedPoint& p = points[active[k]];
      const cv::Point2f q = final_pos[k];
      const bool in = inside(q, m.size);
      const float fb = (back.status[k] == LkStatus::Diverged || !in) ? std::numeric_limits<float>::infinity()
                                                                      : static_cast<float>(cv::norm(back.pos[k] - from[k]));
      const float g_fb = std::exp(-0.5f * (fb / o.fb_sigma) * (fb / o.fb_sigma));
      const float g_ncc = std::clamp((ncc[k] - o.ncc_floor) / (1.0f - o.ncc_floor), 0.0f, 1.0f);
      const float conf = (ok[k] && in) ? g_fb * g_ncc : 0.0f;
      p.fb_error = fb;
      p.ncc = ncc[k];
      p.confidence = conf;
      if (in) p.pos = q;
      if (!in || !(conf >= o.min_confidence)) {
        p.valid = false;
        m.states[p.id].lost = true;
      }
    }
  }
  m.setFrame(g, std::move(dnext), std::move(hnext));
  ++m.frames;
}

// ---------------------------------------------------------------------------------------
// Whole sequences

std::vector<TrackedPoint> trackedPoints(const io::PointSet& set) {
  RETEX_CHECK(set.ids.size() == set.points.size(), "point set: {} ids for {} points", set.ids.size(),
              set.points.size());
  std::vector<TrackedPoint> out(set.points.size());
  for (size_t i = 0; i < out.size(); ++i) {
    out[i].id = set.ids[i];
    out[i].pos = set.points[i];
  }
  return out;
}

namespace {

template <typename MakeTracker>
Tracks trackSequence(MakeTracker make, const std::function<cv::Mat(int)>& frame_at, int frame_count,
                     const std::vector<TrackedPoint>& points, int key_frame,
                     const std::function<void(int, int)>& progress) {
  RETEX_CHECK_INPUT(frame_count >= 1, "frames", "no frames");
  RETEX_CHECK_INPUT(key_frame >= 0 && key_frame < frame_count, "key_frame", "key frame {} is outside [0, {})",
                    key_frame, frame_count);
  RETEX_CHECK_INPUT(!points.empty(), "points", "no points to track");
  checkIds(points);
  Tracks t;
  t.key_frame = key_frame;
  t.frames = frame_count;
  for (const auto& p : points) t.ids.push_back(p.id);
  t.samples.assign(frame_count, std::vector<io::TrackSample>(points.size()));
  const cv::Mat key = frame_at(key_frame);
  RETEX_CHECK_INPUT(!key.empty(), "frames", "frame {} is empty", key_frame);
  for (size_t i = 0; i < points.size(); ++i) {
    const cv::Point2f p = points[i].pos;
    RETEX_CHECK_INPUT(inside(p, key.size()), "points", "point {} ({}, {}) is outside the {}x{} key frame",
                      points[i].id, p.x, p.y, key.cols, key.rows);
    t.samples[key_frame][i] = {p, 1.0f, true};
  }
  int done = 1;
  if (progress) progress(done, frame_count);
  for (int dir : {+1, -1}) {
    PointTracker tracker = make();
    tracker.start(key);
    std::vector<TrackedPoint> pts = points;
    for (auto& p : pts) p.valid = true;
    for (int f = key_frame + dir; f >= 0 && f < frame_count; f += dir) {
      const cv::Mat frame = frame_at(f);
      RETEX_CHECK_INPUT(frame.size() == key.size(), "frames", "frame {} is {}x{}, the key frame {}x{}", f, frame.cols,
                        frame.rows, key.cols, key.rows);
      tracker.step(frame, pts);
      for (size_t i = 0; i < pts.size(); ++i) t.samples[f][i] = {pts[i].pos, pts[i].confidence, pts[i].valid};
      if (progress) progress(++done, frame_count);
    }
  }
  return t;
}

}  // namespace

Tracks trackPoints(cl::Context& ctx, const std::function<cv::Mat(int)>& frame_at, int frame_count,
                   const std::vector<TrackedPoint>& points, int key_frame, const TrackOptions& options,
                   const std::function<void(int, int)>& progress) {
  options.check();
  return trackSequence([&] { return PointTracker(ctx, options); }, frame_at, frame_count, points, key_frame, progress);
}

Tracks trackPoints(cl::Context& ctx, const std::vector<cv::Mat>& frames, const std::vector<TrackedPoint>& points,
                   int key_frame, const TrackOptions& options) {
  return trackPoints(
      ctx, [&](int i) { return frames[i]; }, static_cast<int>(frames.size()), points, key_frame, options);
}

}  // namespace retex::video

namespace retex::ref {
video::Tracks trackPoints(const std::vector<cv::Mat>& frames, const std::vector<video::TrackedPoint>& points,
                          int key_frame, const video::TrackOptions& options) {
  options.check();
  return video::trackSequence([&] { return video::PointTracker(options); }, [&](int i) { return frames[i]; },
                              static_cast<int>(frames.size()), points, key_frame, {});
}
}  // namespace retex::ref
