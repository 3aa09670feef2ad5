// C++ twin of kernels/synth/patchmatch.cl: the same passes, the same hash-based random
// numbers and the same summation order (this file is compiled with -ffp-contract=off),
// so on the same features it produces the same field as the kernels.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/hash.h"
#include "imgproc/color.h"
#include "synth/patchmatch.h"
#include "synth/patchmatch_detail.h"

namespace retex::ref {

namespace {

struct Features {
  const float* data = nullptr;  // 4 * nf4 floats per pixel
  int w = 0, h = 0, nf = 4;     // nf = floats per pixel
  const float* px(int x, int y) const { return data + (std::size_t(y) * w + x) * nf; }
};

// Patch descriptors of the lower-bound filter (pm_desc_rows / pm_desc_cols): per pixel
// 16 * nf4 projections and the norms (r, s); see kernels/synth/patchmatch.cl.
struct Descriptors {
  std::vector<float> desc;  // 16 * nf4 per pixel
  std::vector<float> norm;  // (r, s) per pixel
};

Descriptors describe(const Features& f, int patch) {
  const std::vector<float> w = detail::descriptorWeights(patch);
  const int r = patch / 2, nf = f.nf, nf4 = nf / 4;
  const std::size_t n = std::size_t(f.w) * f.h;
  // Rows: per pixel and float, c0, c1, energy.
  std::vector<float> tmp(n * nf * 3);
  for (int y = 0; y < f.h; ++y)
    for (int x = 0; x < f.w; ++x)
      for (int c = 0; c < nf; ++c) {
        float c0 = 0, c1 = 0, e = 0;
        for (int k = 0; k < patch; ++k) {
          const float v = f.px(std::clamp(x + k - r, 0, f.w - 1), y)[c];
          c0 += w[std::size_t(k)] * v;
          c1 += w[std::size_t(patch + k)] * v;
          e += v * v;
        }
        float* t = &tmp[((std::size_t(y) * f.w + x) * nf + c) * 3];
        t[0] = c0;
        t[1] = c1;
        t[2] = e;
      }
  Descriptors d{std::vector<float>(n * 16 * nf4), std::vector<float>(n * 2)};
  for (int y = 0; y < f.h; ++y)
    for (int x = 0; x < f.w; ++x) {
      const std::size_t i = std::size_t(y) * f.w + x;
      double energy = 0, proj = 0;
      for (int c = 0; c < nf; ++c) {
        float k00 = 0, k01 = 0, k10 = 0, k11 = 0, e = 0;
        for (int k = 0; k < patch; ++k) {
          const float* t = &tmp[((std::size_t(std::clamp(y + k - r, 0, f.h - 1)) * f.w + x) * nf + c) * 3];
          k00 += w[std::size_t(k)] * t[0];
          k01 += w[std::size_t(k)] * t[1];
          k10 += w[std::size_t(patch + k)] * t[0];
          k11 += w[std::size_t(patch + k)] * t[1];
          e += t[2];
        }
        // Lane order of the kernel's float16 per float4 group: k00[4], k01[4], k10[4], k11[4].
        float* out = &d.desc[i * 16 * nf4 + std::size_t(c / 4) * 16];
        out[c % 4] = k00;
        out[4 + c % 4] = k01;
        out[8 + c % 4] = k10;
        out[12 + c % 4] = k11;
        energy += e;
        proj += double(k00) * k00 + double(k01) * k01 + double(k10) * k10 + double(k11) * k11;
      }
      d.norm[2 * i] = float(std::sqrt(std::max(energy - proj, 0.0)));
      d.norm[2 * i + 1] = float(std::sqrt(1e-5 * energy));
    }
  return d;
}

// below_bound: false when the candidate's SSD certainly exceeds `bd` (skip it).
bool belowBound(const Descriptors& s, std::size_t si, const Descriptors& t, std::size_t ti, int nf4, float bd) {
  if (std::isinf(bd)) return true;
  double lb = 0;
  const float* a = &s.desc[si * 16 * nf4];
  const float* b = &t.desc[ti * 16 * nf4];
  for (int k = 0; k < 16 * nf4; ++k) lb += double(a[k] - b[k]) * (a[k] - b[k]);
  const double sa = s.norm[2 * si + 1], sb = t.norm[2 * ti + 1];
  const double dr = double(s.norm[2 * si]) - t.norm[2 * ti];
  lb += dr * dr;
  const double bound = std::sqrt(double(bd)) + sa + sb;
  return lb <= bound * bound + sa * sa + sb * sb;
}

struct Problem {
  cv::Mat sfm, tfm, usable, tmask;  // features (kept alive), usable centres, target mask bytes (may be empty)
  Features sf, tf;
  Descriptors sd, td;
  std::vector<int> list;
  int r = 3, patch = 7;
};

cv::Mat maskBytes(const cv::Mat& mask) {
  cv::Mat m(mask.size(), CV_8UC1);
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) m.at<uchar>(y, x) = mask.at<float>(y, x) > 0.5f ? 1 : 0;
  return m;
}

cv::Mat asFloat(const cv::Mat& m) { return m.empty() ? m : cl::toFloatMat(m); }

// descriptors: the lower-bound filter's (exactNnf only; the passes evaluate every candidate).
Problem prepare(const cv::Mat& source_in, const cv::Mat& target_in, const PatchMatchOptions& options,
                const PatchMatchInputs& inputs_in, bool descriptors) {
  options.check();
  const cv::Mat source = asFloat(source_in), target = asFloat(target_in);
  const PatchMatchInputs inputs{asFloat(inputs_in.source_guide), asFloat(inputs_in.target_guide),
                                asFloat(inputs_in.source_mask), asFloat(inputs_in.target_mask)};
  using detail::shapeOf;
  const detail::FeatureLayout layout = detail::checkProblem(
      {shapeOf(source), shapeOf(target), shapeOf(inputs.source_guide), shapeOf(inputs.target_guide),
       shapeOf(inputs.source_mask), shapeOf(inputs.target_mask)},
      options);
  Problem p;
  p.sfm = patchFeatures(source, inputs.source_guide, options, layout.nf4);
  p.tfm = patchFeatures(target, inputs.target_guide, options, layout.nf4);
  p.sf = {p.sfm.ptr<float>(), source.cols, source.rows, 4 * layout.nf4};
  p.tf = {p.tfm.ptr<float>(), target.cols, target.rows, 4 * layout.nf4};
  p.usable = usableCentres(inputs.source_mask, source.size(), options.patch_size);
  p.list = usableCentreList(p.usable);
  if (!inputs.target_mask.empty()) p.tmask = maskBytes(inputs.target_mask);
  p.patch = options.patch_size;
  p.r = options.patch_size / 2;
  if (descriptors) {
    p.sd = describe(p.sf, p.patch);
    p.td = describe(p.tf, p.patch);
  }
  return p;
}

// load_target_patch
std::vector<float> targetPatch(const Problem& p, int x, int y) {
  std::vector<float> tp;
  tp.reserve(std::size_t(p.patch) * p.patch * p.tf.nf);
  for (int dy = -p.r; dy <= p.r; ++dy) {
    const int ty = std::clamp(y + dy, 0, p.tf.h - 1);
    for (int dx = -p.r; dx <= p.r; ++dx) {
      const float* q = p.tf.px(std::clamp(x + dx, 0, p.tf.w - 1), ty);
      tp.insert(tp.end(), q, q + p.tf.nf);
    }
  }
  return tp;
}

// The kernel's horizontal sum (hsum4 in patchmatch.cl), in the same order.
float hsum4(const float* v) { return (v[0] + v[2]) + (v[1] + v[3]); }

// patch_ssd: per patch row, two 4-lane sums of squared differences (even and odd
// float4 units of the row), their sum added to the 4-lane total; early exit once the
// total's horizontal sum reaches `best`. Lane-wise the same operations as the kernel.
float patchSsd(const Problem& p, const std::vector<float>& tp, int cx, int cy, float best) {
  float acc[4] = {0, 0, 0, 0};
  const int units = p.patch * p.sf.nf / 4;
  const float* t = tp.data();
  for (int dy = -p.r; dy <= p.r; ++dy, t += 4 * units) {
    const float* s = p.sf.px(cx - p.r, cy + dy);
    float ra[4] = {0, 0, 0, 0}, rb[4] = {0, 0, 0, 0};
    int k = 0;
    for (; k + 2 <= units; k += 2)
      for (int i = 0; i < 4; ++i) {
        const float a = t[4 * k + i] - s[4 * k + i], b = t[4 * k + 4 + i] - s[4 * k + 4 + i];
        ra[i] = ra[i] + a * a;
        rb[i] = rb[i] + b * b;
      }
    if (k < units)
      for (int i = 0; i < 4; ++i) {
        const float a = t[4 * k + i] - s[4 * k + i];
        ra[i] = ra[i] + a * a;
      }
    for (int i = 0; i < 4; ++i) acc[i] = acc[i] + (ra[i] + rb[i]);
    const float total = hsum4(acc);
    if (total >= best) return total;
  }
  return hsum4(acc);
}

bool usable(const Problem& p, int cx, int cy) {
  return cx >= p.r && cy >= p.r && cx <= p.sf.w - 1 - p.r && cy <= p.sf.h - 1 - p.r && p.usable.at<uchar>(cy, cx);
}

bool maskedOut(const Problem& p, int x, int y) { return !p.tmask.empty() && p.tmask.at<uchar>(y, x) == 0; }

NnfMat emptyField(cv::Size s) { return {cv::Mat(s, CV_32SC2), cv::Mat(s, CV_32FC1)}; }

}  // namespace

// The value pm_pack stores (vstore_half_rte: round to nearest even) and the kernels read back:
// binary16's 11 significant bits (subnormal below 2^-14, infinity from 65520 on), rounded in
// software so that every compiler builds it (clang 14 has no _Float16 on x86-64; checked equal
// to GCC's _Float16 conversion on every 7th float32 bit pattern).
static float toHalfPrecision(float v) {
  if (!std::isfinite(v)) return v;
  const float a = std::fabs(v);
  if (a >= 65520.0f) return std::copysign(INFINITY, v);
  if (a < 6.103515625e-05f) return std::copysign(std::nearbyint(a * 16777216.0f) / 16777216.0f, v);  // step 2^-24
  int e = 0;
  (void)std::frexp(a, &e);  // a in [2^(e-1), 2^e): the step is 2^(e-11)
  const float scale = std::ldexp(1.0f, 11 - e);
  return std::copysign(std::nearbyint(a * scale) / scale, v);
}

cv::Mat patchFeatures(const cv::Mat& image_in, const cv::Mat& guide_in, const PatchMatchOptions& options, int nf4) {
  const cv::Mat image = asFloat(image_in), guide = asFloat(guide_in);
  cv::Mat colour = options.convert_to_lab ? convertColor(image, ColorConversion::RgbToLab) : image;
  const int cc = options.convert_to_lab ? 3 : image.channels(), ch = colour.channels();
  const int gch = guide.empty() ? 0 : guide.channels();
  const float gscale = std::sqrt(options.guide_weight);
  cv::Mat feat = cv::Mat::zeros(image.size(), CV_32FC(4 * nf4));
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      float* out = feat.ptr<float>(y) + std::size_t(x) * 4 * nf4;
      const float* c = colour.ptr<float>(y) + std::size_t(x) * ch;
      for (int k = 0; k < cc; ++k) out[k] = toHalfPrecision(c[k]);
      if (gch) {
        const float* g = guide.ptr<float>(y) + std::size_t(x) * gch;
        for (int k = 0; k < gch; ++k) out[cc + k] = toHalfPrecision(g[k] * gscale);
      }
    }
  return feat;
}

NnfMat patchmatch(const cv::Mat& source, const cv::Mat& target, const PatchMatchOptions& options, Rng& rng,
                  const PatchMatchInputs& inputs, const NnfMat* initial, const std::vector<PatchMatchPass>* schedule,
                  bool skip_tested) {
  Problem p = prepare(source, target, options, inputs, false);
  if (initial)
    RETEX_CHECK_INPUT(initial->match.size() == target.size() && initial->match.type() == CV_32SC2, "initial",
                      "initial field must be CV_32SC2 of the target's size");
  const std::uint32_t seed = rng.nextU32();
  const int tw = target.cols, th = target.rows, sw = source.cols, sh = source.rows, r = p.r;
  NnfMat a = emptyField(target.size()), b = emptyField(target.size());
  // pm_init
  for (int y = 0; y < th; ++y)
    for (int x = 0; x < tw; ++x) {
      if (maskedOut(p, x, y)) {
        a.match.at<cv::Vec2i>(y, x) = {-1, -1};
        a.distance.at<float>(y, x) = 0.0f;
        continue;
      }
      cv::Vec2i c{-1, -1};
      if (initial) {
        const cv::Vec2i m = initial->match.at<cv::Vec2i>(y, x);
        const cv::Vec2i cm{std::clamp(m[0], r, sw - 1 - r), std::clamp(m[1], r, sh - 1 - r)};
        if (m[0] >= 0 && usable(p, cm[0], cm[1])) c = cm;
      }
      if (c[0] < 0) {
        const int v = p.list[hashBelow(hash32x4(seed, x, y, 0xffffffffU), std::uint32_t(p.list.size()))];
        c = {v % sw, v / sw};
      }
      a.match.at<cv::Vec2i>(y, x) = c;
      a.distance.at<float>(y, x) = patchSsd(p, targetPatch(p, x, y), c[0], c[1], std::numeric_limits<float>::infinity());
    }
  // pm_pass, one per schedule entry (Jacobi: read a, write b); stamp: 1 + the last pass
  // that changed a pixel's match (0: none), for the repeat skip.
  cv::Mat stamp_a = cv::Mat::zeros(target.size(), CV_32SC1), stamp_b(target.size(), CV_32SC1);
  // Per pixel the 5x5 window of centres around its best already tested (try_candidate).
  std::vector<std::uint32_t> tested_all(std::size_t(tw) * th, 0u);
  auto windowBit = [](int dx, int dy) {
    return std::abs(dx) <= 2 && std::abs(dy) <= 2 ? std::uint32_t(1) << ((dy + 2) * 5 + (dx + 2)) : 0u;
  };
  int index = 0;
  const std::vector<PatchMatchPass> passes = schedule ? *schedule : patchMatchSchedule(options, source.size());
  for (const PatchMatchPass& s : passes) {
    for (int y = 0; y < th; ++y)
      for (int x = 0; x < tw; ++x) {
        const cv::Vec2i start = a.match.at<cv::Vec2i>(y, x);
        cv::Vec2i best = start;
        float bd = a.distance.at<float>(y, x);
        if (best[0] >= 0) {
          const std::vector<float> tp = targetPatch(p, x, y);
          std::uint32_t& tested = tested_all[std::size_t(y) * tw + x];
          auto tryCandidate = [&](int cx, int cy) {
            const int dx = cx - best[0], dy = cy - best[1];
            const std::uint32_t bit = windowBit(dx, dy);
            if ((dx == 0 && dy == 0) || (skip_tested && (tested & bit))) return;
            if (usable(p, cx, cy)) {
              const float d = patchSsd(p, tp, cx, cy, bd);
              if (d < bd) {
                bd = d;
                best = {cx, cy};
                tested = windowBit(-dx, -dy);
                return;
              }
            }
            tested |= bit;
          };
          if (s.jump > 0) {
            const int dxs[4] = {-s.jump, s.jump, 0, 0}, dys[4] = {0, 0, -s.jump, s.jump};
            cv::Vec2i seen[4];  // proposals already tested in this pass (a repeat changes nothing)
            int n_seen = 0;
            for (int k = 0; k < 4; ++k) {
              const int nx = x + dxs[k], ny = y + dys[k];
              if (nx < 0 || ny < 0 || nx >= tw || ny >= th) continue;
              if (s.repeat_of >= 0 && stamp_a.at<int>(ny, nx) <= s.repeat_of) continue;  // tested then
              const cv::Vec2i m = a.match.at<cv::Vec2i>(ny, nx);
              if (m[0] < 0) continue;
              const cv::Vec2i c{m[0] - dxs[k], m[1] - dys[k]};
              if (std::find(seen, seen + n_seen, c) != seen + n_seen) continue;
              seen[n_seen++] = c;
              tryCandidate(c[0], c[1]);
            }
          }
          for (int k = 0; k < s.n_random + s.n_local; ++k) {
            const int rad = k < s.n_random ? s.radius >> k : s.local_radius >> (k - s.n_random);
            if (rad < 1) continue;
            const int lox = std::max(r, best[0] - rad), hix = std::min(sw - 1 - r, best[0] + rad);
            const int loy = std::max(r, best[1] - rad), hiy = std::min(sh - 1 - r, best[1] + rad);
            const std::uint32_t h = std::uint32_t(index * 64 + k * 2);
            const int cx = lox + int(hashBelow(hash32x4(seed, x, y, h), std::uint32_t(hix - lox + 1)));
            const int cy = loy + int(hashBelow(hash32x4(seed, x, y, h + 1u), std::uint32_t(hiy - loy + 1)));
            tryCandidate(cx, cy);
          }
        }
        b.match.at<cv::Vec2i>(y, x) = best;
        b.distance.at<float>(y, x) = bd;
        stamp_b.at<int>(y, x) = best != start ? index + 1 : stamp_a.at<int>(y, x);
      }
    std::swap(a, b);
    std::swap(stamp_a, stamp_b);
    ++index;
  }
  return a;
}

NnfMat exactNnf(const cv::Mat& source, const cv::Mat& target, const PatchMatchOptions& options,
                const PatchMatchInputs& inputs) {
  Problem p = prepare(source, target, options, inputs, true);
  NnfMat out = emptyField(target.size());
  const int r = p.r;
  cv::parallel_for_(cv::Range(0, target.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < target.cols; ++x) {
        cv::Vec2i best{-1, -1};
        float bd = 0.0f;
        if (!maskedOut(p, x, y)) {
          bd = std::numeric_limits<float>::infinity();
          const std::vector<float> tp = targetPatch(p, x, y);
          const std::size_t ti = std::size_t(y) * target.cols + x;
          for (int cy = r; cy <= source.rows - 1 - r; ++cy)
            for (int cx = r; cx <= source.cols - 1 - r; ++cx) {
              if (!p.usable.at<uchar>(cy, cx)) continue;
              if (!belowBound(p.sd, std::size_t(cy) * source.cols + cx, p.td, ti, p.sf.nf / 4, bd)) continue;
              const float d = patchSsd(p, tp, cx, cy, bd);
              if (d < bd) {
                bd = d;
                best = {cx, cy};
              }
            }
        }
        out.match.at<cv::Vec2i>(y, x) = best;
        out.distance.at<float>(y, x) = bd;
      }
  });
  return out;
}

}  // namespace retex::ref
