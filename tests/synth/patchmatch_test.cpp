#include <opencv2/imgproc.hpp>

#include "imgproc/color.h"
#include "synth/patchmatch.h"
#include "synth_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// Source and target crops of one texture (different places).
struct Pair {
  cv::Mat source, target;
};

Pair cropsOf(const cv::Mat& tex, cv::Size source, cv::Size target) {
  return {tex(cv::Rect(0, 0, source.width, source.height)).clone(),
          tex(cv::Rect(tex.cols - target.width, tex.rows - target.height, target.width, target.height)).clone()};
}

cv::Mat labOf(const cv::Mat& rgb) { return ref::convertColor(rgb, ColorConversion::RgbToLab); }

PatchMatchOptions rawFeatures(int patch = 7) {
  PatchMatchOptions o;
  o.patch_size = patch;
  o.convert_to_lab = false;  // the test hands both sides the same (twin-computed) Lab
  return o;
}

bool patchUsable(const cv::Mat& mask, cv::Vec2i c, int r) {
  if (c[0] < r || c[1] < r || c[0] >= mask.cols - r || c[1] >= mask.rows - r) return false;
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if (mask.at<float>(c[1] + dy, c[0] + dx) <= 0.5f) return false;
  return true;
}

}  // namespace

TEST_CASE("patchmatch kernel matches its twin on odd sizes", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat tex = generatedTexture({200, 160}, 3);
  struct Case {
    cv::Size source, target;
    int patch;
  };
  for (const Case& c : {Case{{9, 7}, {1, 1}, 5}, Case{{40, 30}, {17, 13}, 7}, Case{{64, 64}, {64, 64}, 7},
                        Case{{64, 48}, {150, 110}, 9}, Case{{33, 31}, {1, 29}, 3}}) {
    const Pair p = cropsOf(tex, c.source, c.target);
    const cv::Mat ls = labOf(p.source), lt = labOf(p.target);
    PatchMatchOptions o = rawFeatures(c.patch);
    CAPTURE(c.source, c.target, c.patch, ctx.info().name);
    Rng r1(11), r2(11);
    const NnfMat k = patchmatch(cl::DeviceImage::upload(ctx, ls), cl::DeviceImage::upload(ctx, lt), o, r1).download();
    const NnfMat t = ref::patchmatch(ls, lt, o, r2);
    REQUIRE(k.match.size() == c.target);
    const double km = k.meanDistance(), tm = t.meanDistance();
    CAPTURE(km, tm);
    CHECK(std::abs(km - tm) <= 1e-4 * std::max(1.0, tm));
    CHECK(k.sameMatchFraction(t) >= 0.99);
    // Each stored distance is the true SSD of its match (checked against the brute-force twin on 1 patch).
    CHECK(maxAbsDiff(k.distance, t.distance) <= 1e-3 * std::max(1.0, tm));
  }
}

TEST_CASE("patchmatch's skips leave the field unchanged", "[synth]") {
  // Each pass skips proposals from neighbours unchanged since the last pass with the same
  // jump (patchmatch.h, PatchMatchPass::repeat_of), and centres near the best that already
  // lost against it. Run the twin with and without them.
  const cv::Mat tex = generatedTexture({200, 160}, 5);
  const Pair p = cropsOf(tex, {72, 60}, {65, 57});
  cv::Mat tmask(p.target.size(), CV_32FC1, cv::Scalar(1.0f));
  cv::circle(tmask, {30, 30}, 9, cv::Scalar(0.0f), -1);
  for (const bool masked : {false, true}) {
    PatchMatchOptions o;
    o.iterations = 4;
    ref::PatchMatchInputs in;
    if (masked) in.target_mask = tmask;
    std::vector<PatchMatchPass> plain = patchMatchSchedule(o, p.source.size());
    int repeats = 0;
    for (std::size_t i = 0; i < plain.size(); ++i) {
      // Passes of one iteration: jumps 16, 8, 4, 2, 1; the same jump one iteration earlier.
      CHECK(plain[i].repeat_of == (i >= 5 ? int(i) - 5 : -1));
      repeats += plain[i].repeat_of >= 0;
      plain[i].repeat_of = -1;
    }
    CHECK(repeats == 15);
    Rng r1(3), r2(3), r3(3);
    const NnfMat skip = ref::patchmatch(p.source, p.target, o, r1, in);
    const NnfMat no_repeat_skip = ref::patchmatch(p.source, p.target, o, r2, in, nullptr, &plain);
    const NnfMat none = ref::patchmatch(p.source, p.target, o, r3, in, nullptr, &plain, false);
    CAPTURE(masked);
    CHECK(skip.sameMatchFraction(no_repeat_skip) == 1.0);
    CHECK(cv::norm(skip.distance, no_repeat_skip.distance, cv::NORM_INF) == 0.0);
    CHECK(skip.sameMatchFraction(none) == 1.0);
    CHECK(cv::norm(skip.distance, none.distance, cv::NORM_INF) == 0.0);
  }
}

TEST_CASE("patchmatch with Lab conversion on the device agrees with the twin", "[kernel][synth]") {
  auto& ctx = testContext();
  const Pair p = cropsOf(generatedTexture({120, 100}, 5), {64, 64}, {57, 43});
  PatchMatchOptions o;
  Rng r1(2), r2(2);
  const NnfMat k =
      patchmatch(cl::DeviceImage::upload(ctx, p.source), cl::DeviceImage::upload(ctx, p.target), o, r1).download();
  const NnfMat t = ref::patchmatch(p.source, p.target, o, r2);
  // Lab differs by up to 2e-3 between kernel and twin, so near-ties may go either way.
  CHECK(std::abs(k.meanDistance() - t.meanDistance()) <= 0.02 * t.meanDistance());
  CHECK(k.sameMatchFraction(t) >= 0.8);
}

TEST_CASE("exact NNF kernel matches the brute-force twin", "[kernel][synth]") {
  auto& ctx = testContext();
  const Pair p = cropsOf(generatedTexture({90, 80}, 8), {31, 27}, {23, 19});
  const cv::Mat ls = labOf(p.source), lt = labOf(p.target);
  for (int patch : {3, 7}) {
    PatchMatchOptions o = rawFeatures(patch);
    CAPTURE(patch);
    const NnfMat k = exactNnf(cl::DeviceImage::upload(ctx, ls), cl::DeviceImage::upload(ctx, lt), o).download();
    const NnfMat t = ref::exactNnf(ls, lt, o);
    CHECK(k.sameMatchFraction(t) == 1.0);
    CHECK(maxAbsDiff(k.distance, t.distance) <= 1e-3);
    // Brute force is a lower bound of any field, and PatchMatch with many iterations reaches it nearly everywhere.
    // Every pass does the wide search here (the default's later passes refine locally only,
    // which on this 23x19 patch-3 case of near-ties leaves ~6% after 30 iterations).
    o.iterations = 30;
    o.wide_search_passes = 0;
    Rng rng(4);
    const NnfMat pm = ref::patchmatch(ls, lt, o, rng);
    CHECK(pm.meanDistance() >= t.meanDistance() - 1e-3);
    CHECK(pm.meanDistance() <= 1.05 * t.meanDistance());
  }
}

namespace {
// Mean RMS patch distance (sqrt(SSD / values), the BDS's patch distance) of a field.
double meanRms(const NnfMat& f, int values) {
  double s = 0;
  for (int y = 0; y < f.distance.rows; ++y)
    for (int x = 0; x < f.distance.cols; ++x) s += std::sqrt(f.distance.at<float>(y, x) / values);
  return s / double(f.distance.total());
}

// Mean patch distance after 5 iterations against the exact nearest neighbours.
void checkConvergence(const cv::Mat& source, const cv::Mat& target, const std::string& label) {
  auto& ctx = testContext();
  PatchMatchOptions o;  // 7x7, 5 iterations, Lab
  Rng rng(1);
  const auto ds = cl::DeviceImage::upload(ctx, source), dt = cl::DeviceImage::upload(ctx, target);
  const NnfMat pm = patchmatch(ds, dt, o, rng).download(), exact = exactNnf(ds, dt, o).download();
  const double rms = meanRms(pm, 147), exact_rms = meanRms(exact, 147);
  const double ssd = pm.meanDistance(), exact_ssd = exact.meanDistance();
  CAPTURE(label, rms / exact_rms, ssd / exact_ssd);
  CHECK(ssd >= exact_ssd * (1 - 1e-6));
  CHECK(rms <= 1.05 * exact_rms);  // the figure: RMS patch distance within 5%
  CHECK(ssd <= 1.08 * exact_ssd);  // the squared distance (what PatchMatch minimizes) within 8%
}
}  // namespace

TEST_CASE("patchmatch converges within 5 percent of exact nearest neighbours on 64x64 generated textures",
          "[kernel][synth]") {
  for (std::uint64_t seed : {1, 2}) {
    const Pair p = cropsOf(generatedTexture({128, 128}, seed), {64, 64}, {64, 64});
    checkConvergence(p.source, p.target, "generated " + std::to_string(seed));
  }
}

TEST_CASE("patchmatch converges within 5 percent of exact nearest neighbours on 64x64 real textures",
          "[kernel][synth][data]") {
  RETEX_REQUIRE_DATA(data, "textures");
  for (const auto& [name, tex] : realTextures(data, 128)) {
    const Pair p = cropsOf(tex, {64, 64}, {64, 64});
    checkConvergence(p.source, p.target, name);
  }
}

TEST_CASE("patchmatch respects source and target masks", "[kernel][synth]") {
  auto& ctx = testContext();
  const Pair p = cropsOf(generatedTexture({100, 90}, 9), {48, 40}, {37, 29});
  // Source: a disc and a vertical band are unusable; target: only a ring is computed.
  cv::Mat smask(p.source.size(), CV_32FC1, cv::Scalar(1.0f));
  cv::circle(smask, {30, 20}, 9, cv::Scalar(0.0f), cv::FILLED);
  smask(cv::Rect(8, 0, 4, 40)).setTo(0.0f);
  cv::Mat tmask(p.target.size(), CV_32FC1, cv::Scalar(0.0f));
  cv::circle(tmask, {18, 14}, 12, cv::Scalar(1.0f), 5);
  PatchMatchOptions o;
  PatchMatchInputs in;
  in.source_mask = cl::DeviceImage::upload(ctx, smask);
  in.target_mask = cl::DeviceImage::upload(ctx, tmask);
  ref::PatchMatchInputs rin{{}, {}, smask, tmask};
  Rng r1(3), r2(3);
  const NnfMat k = patchmatch(cl::DeviceImage::upload(ctx, p.source), cl::DeviceImage::upload(ctx, p.target), o, r1, in)
                       .download();
  const NnfMat t = ref::patchmatch(p.source, p.target, o, r2, rin);
  const NnfMat e = ref::exactNnf(p.source, p.target, o, rin);
  for (const NnfMat* f : {&k, &t, &e}) {
    int inside = 0, bad = 0, outside_ok = 0, outside = 0;
    for (int y = 0; y < tmask.rows; ++y)
      for (int x = 0; x < tmask.cols; ++x) {
        const cv::Vec2i m = f->match.at<cv::Vec2i>(y, x);
        if (tmask.at<float>(y, x) > 0.5f) {
          ++inside;
          bad += !patchUsable(smask, m, o.patch_size / 2);
        } else {
          ++outside;
          outside_ok += m == cv::Vec2i(-1, -1) && f->distance.at<float>(y, x) == 0.0f;
        }
      }
    CHECK(inside > 100);
    CHECK(bad == 0);
    CHECK(outside_ok == outside);
  }
  CHECK(k.meanDistance() <= 1.1 * e.meanDistance());
  // Without the source mask, matches do land in the masked-out parts (so the check above can fail).
  Rng r3(3);
  const NnfMat free = ref::patchmatch(p.source, p.target, o, r3);
  int in_hole = 0;
  for (int y = 0; y < free.match.rows; ++y)
    for (int x = 0; x < free.match.cols; ++x) in_hole += !patchUsable(smask, free.match.at<cv::Vec2i>(y, x), 3);
  CHECK(in_hole > 20);
  CHECK_THROWS_AS(ref::patchmatch(p.source, p.target, o, r3, {{}, {}, cv::Mat::zeros(p.source.size(), CV_32FC1), {}}),
                  InvalidInput);
}

TEST_CASE("patchmatch is deterministic per seed", "[kernel][synth]") {
  auto& ctx = testContext();
  const Pair p = cropsOf(generatedTexture({90, 90}, 4), {40, 40}, {45, 41});
  const auto ds = cl::DeviceImage::upload(ctx, p.source), dt = cl::DeviceImage::upload(ctx, p.target);
  PatchMatchOptions o;
  o.iterations = 2;
  auto run = [&](std::uint64_t seed) {
    Rng rng(seed);
    return patchmatch(ds, dt, o, rng).download();
  };
  const NnfMat a = run(7), b = run(7), c = run(8);
  CHECK(a.sameMatchFraction(b) == 1.0);
  CHECK(maxAbsDiff(a.distance, b.distance) == 0.0);
  CHECK(a.sameMatchFraction(c) < 0.9);
  // The seed is drawn from the Rng: a second call on the same Rng gives another field.
  Rng rng(7);
  const NnfMat first = patchmatch(ds, dt, o, rng).download(), second = patchmatch(ds, dt, o, rng).download();
  CHECK(first.sameMatchFraction(a) == 1.0);
  CHECK(second.sameMatchFraction(a) < 0.9);
}

TEST_CASE("patchmatch guides keep target regions in their source regions", "[kernel][synth]") {
  auto& ctx = testContext();
  // Source: texture A left, texture B right; guide 0 / 1. Target: a mixed pattern of both.
  const cv::Mat a = generatedTexture({40, 48}, 21), b = generatedTexture({40, 48}, 22);
  cv::Mat source(48, 80, CV_32FC3), sguide(48, 80, CV_32FC1, cv::Scalar(0.0f));
  a.copyTo(source(cv::Rect(0, 0, 40, 48)));
  b.copyTo(source(cv::Rect(40, 0, 40, 48)));
  sguide(cv::Rect(40, 0, 40, 48)).setTo(1.0f);
  cv::Mat tguide(50, 50, CV_32FC1, cv::Scalar(0.0f));
  cv::circle(tguide, {25, 25}, 15, cv::Scalar(1.0f), cv::FILLED);
  const cv::Mat target = generatedTexture({50, 50}, 23);  // colour unlike both, so only the guide decides
  PatchMatchOptions o;
  PatchMatchInputs in;
  in.source_guide = cl::DeviceImage::upload(ctx, sguide);
  in.target_guide = cl::DeviceImage::upload(ctx, tguide);
  auto fidelity = [&](const NnfMat& f) {
    int ok = 0;
    for (int y = 0; y < 50; ++y)
      for (int x = 0; x < 50; ++x) {
        const cv::Vec2i m = f.match.at<cv::Vec2i>(y, x);
        ok += (tguide.at<float>(y, x) > 0.5f) == (m[0] >= 40);
      }
    return ok / 2500.0;
  };
  Rng r1(5), r2(5);
  const NnfMat k = patchmatch(cl::DeviceImage::upload(ctx, source), cl::DeviceImage::upload(ctx, target), o, r1, in)
                       .download();
  const NnfMat t = ref::patchmatch(source, target, o, r2, {sguide, tguide, {}, {}});
  CHECK(fidelity(k) >= 0.9);
  CHECK(fidelity(t) >= 0.9);
  o.guide_weight = 0.0f;  // no guidance: chance level
  Rng r3(5);
  CHECK(fidelity(ref::patchmatch(source, target, o, r3, {sguide, tguide, {}, {}})) < 0.75);
}

TEST_CASE("patchmatch starts from an initial field", "[kernel][synth]") {
  auto& ctx = testContext();
  const Pair p = cropsOf(generatedTexture({80, 80}, 6), {30, 30}, {21, 17});
  PatchMatchOptions o;
  const NnfMat exact = ref::exactNnf(p.source, p.target, o);
  o.iterations = 0;
  Rng r1(1), r2(1);
  const auto ds = cl::DeviceImage::upload(ctx, p.source), dt = cl::DeviceImage::upload(ctx, p.target);
  const Nnf init = Nnf::upload(ctx, exact);
  const NnfMat k = patchmatch(ds, dt, o, r1, {}, &init).download();
  CHECK(k.sameMatchFraction(exact) == 1.0);
  CHECK(std::abs(k.meanDistance() - exact.meanDistance()) <= 0.01 * exact.meanDistance());
  const NnfMat random = patchmatch(ds, dt, o, r2).download();
  CHECK(random.meanDistance() > 1.5 * exact.meanDistance());
}

TEST_CASE("patchmatch on a prepared source gives the same field as on the source", "[kernel][synth]") {
  auto& ctx = testContext();
  for (const cv::Size ts : {cv::Size(1, 1), cv::Size(23, 17), cv::Size(97, 61)}) {
    CAPTURE(ts.width, ts.height, ctx.info().name);
    const Pair p = cropsOf(generatedTexture({160, 120}, 7), {41, 37}, ts);
    cv::Mat smask(p.source.size(), CV_32FC1, cv::Scalar(1.0f)), tmask(p.target.size(), CV_32FC1, cv::Scalar(1.0f));
    cv::circle(smask, {20, 18}, 6, cv::Scalar(0.0f), cv::FILLED);
    if (ts.width > 4) tmask(cv::Rect(0, 0, ts.width / 3, ts.height)).setTo(0.0f);
    PatchMatchInputs in;
    in.source_mask = cl::DeviceImage::upload(ctx, smask);
    in.target_mask = cl::DeviceImage::upload(ctx, tmask);
    const auto ds = cl::DeviceImage::upload(ctx, p.source), dt = cl::DeviceImage::upload(ctx, p.target);
    PatchMatchOptions o;
    o.iterations = 2;
    const PatchMatchSource prepared = preparePatchMatchSource(ds, o, in);
    Rng r1(5), r2(5);
    const NnfMat a = patchmatch(ds, dt, o, r1, in).download();
    const NnfMat b = patchmatch(prepared, dt, o, r2, in).download();
    CHECK(a.sameMatchFraction(b) == 1.0);
    CHECK(cv::norm(a.distance, b.distance, cv::NORM_INF) == 0.0);
    // Another call on the same prepared source, from the first field.
    o.max_jump = 4;
    Rng r3(6), r4(6);
    const Nnf fa = Nnf::upload(ctx, a);
    CHECK(patchmatch(ds, dt, o, r3, in, &fa).download().sameMatchFraction(patchmatch(prepared, dt, o, r4, in, &fa).download()) ==
          1.0);
    PatchMatchOptions bad = o;
    bad.patch_size = 5;
    Rng r5(1);
    CHECK_THROWS_AS(patchmatch(prepared, dt, bad, r5, in), InvalidArgument);
  }
}

TEST_CASE("patchmatch options and inputs are checked", "[synth]") {
  PatchMatchOptions o;
  o.patch_size = 6;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  try {
    o.check();
  } catch (const InvalidArgument& e) {
    CHECK(e.subject() == "patch_size");
  }
  o = {};
  o.iterations = -1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.guide_weight = -1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.max_jump = 3;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  Rng rng(1);
  const cv::Mat small = randomImage({6, 20}, 3, 1), big = randomImage({20, 20}, 3, 2);
  CHECK_THROWS_AS(ref::patchmatch(small, big, o, rng), InvalidInput);                          // source < patch
  CHECK_THROWS_AS(ref::patchmatch(big, randomImage({5, 5}, 1, 1), o, rng), InvalidInput);      // channels differ
  CHECK_THROWS_AS(ref::patchmatch(big, big, o, rng, {randomImage({20, 20}, 1, 3), {}, {}, {}}), InvalidInput);
  CHECK_THROWS_AS(ref::patchmatch(big, big, o, rng, {{}, {}, randomImage({19, 20}, 1, 3), {}}), InvalidInput);
  auto& ctx = testContext();
  CHECK_THROWS_AS(patchmatch(cl::DeviceImage::upload(ctx, small), cl::DeviceImage::upload(ctx, big), o, rng),
                  InvalidInput);
}

}  // namespace retex::test
