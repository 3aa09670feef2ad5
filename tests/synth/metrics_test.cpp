#include <opencv2/imgproc.hpp>

#include "synth/metrics.h"
#include "synth_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {
cv::Mat tile(const cv::Mat& ex, int nx, int ny) {
  cv::Mat out(ex.rows * ny, ex.cols * nx, ex.type());
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) ex.copyTo(out(cv::Rect(i * ex.cols, j * ex.rows, ex.cols, ex.rows)));
  return out;
}
}  // namespace

TEST_CASE("BDS of an image with itself is 0 with tiling share 1", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat tex = generatedTexture({53, 47}, 31);  // no two patches alike
  const BdsResult k = bidirectionalSimilarity(ctx, tex, tex), t = ref::bidirectionalSimilarity(tex, tex);
  for (const BdsResult& r : {k, t}) {
    CHECK(r.exact);
    CHECK(r.coherence == 0.0);
    CHECK(r.completeness == 0.0);
    CHECK(r.bds == 0.0);
    // Every output patch's nearest neighbour is itself: all at offset 0. An exact copy is a tiling.
    CHECK(r.tiling_share == 1.0);
  }
  // The PatchMatch path finds the same (exact_max_pairs = 0 forces it).
  BdsOptions pm;
  pm.exact_max_pairs = 0;
  const BdsResult p = bidirectionalSimilarity(ctx, tex, tex, pm);
  CHECK_FALSE(p.exact);
  CHECK(p.bds < 0.05);
  CHECK(p.tiling_share > 0.97);
}

TEST_CASE("a tiled copy of an exemplar has tiling share near 1", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat ex = generatedTexture({40, 36}, 32);
  const cv::Mat out = tile(ex, 2, 2);  // 80x72
  const BdsResult k = bidirectionalSimilarity(ctx, out, ex), t = ref::bidirectionalSimilarity(out, ex);
  // Only patches straddling a seam (6 of 74 columns, 6 of 66 rows) have no exact copy.
  const double clean = (1 - 6.0 / 74) * (1 - 6.0 / 66);
  for (const BdsResult& r : {k, t}) {
    CAPTURE(r.tiling_share, r.coherence, r.completeness);
    CHECK(r.tiling_share >= clean - 1e-9);
    CHECK(r.tiling_share <= 1.0);
    CHECK(r.completeness == 0.0);  // every exemplar patch appears in the output
    CHECK(r.coherence > 0.0);      // seam patches are not in the exemplar
  }
  CHECK(std::abs(k.bds - t.bds) <= 1e-3 * std::max(1.0, t.bds));
  CHECK(std::abs(k.tiling_share - t.tiling_share) <= 0.01);
  // A fresh crop of the same kind of texture is not a tiling.
  const cv::Mat other = generatedTexture({80, 72}, 33);
  CHECK(ref::bidirectionalSimilarity(other, ex).tiling_share < 0.3);
}

TEST_CASE("BDS of noise against a texture is large", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat tex = generatedTexture({120, 60}, 34);
  const cv::Mat ex = tex(cv::Rect(0, 0, 60, 60)).clone(), similar = tex(cv::Rect(60, 0, 60, 60)).clone();
  const cv::Mat noise = randomImage({60, 60}, 3, 35);
  const BdsResult near = bidirectionalSimilarity(ctx, similar, ex), far = bidirectionalSimilarity(ctx, noise, ex);
  CAPTURE(near.bds, far.bds);
  CHECK(far.bds > 3 * near.bds);
  CHECK(far.bds > 20.0);  // RMS Lab distance: random colours are far from any texture patch
  CHECK(far.coherence > near.coherence);
  CHECK(far.completeness > near.completeness);
}

TEST_CASE("BDS by PatchMatch is within 2 percent of the exact BDS", "[kernel][synth]") {
  auto& ctx = testContext();
  const cv::Mat tex = generatedTexture({192, 96}, 36);
  const cv::Mat ex = tex(cv::Rect(0, 0, 96, 96)).clone(), out = tex(cv::Rect(96, 0, 96, 96)).clone();
  BdsOptions pm;
  pm.exact_max_pairs = 0;
  const BdsResult e = bidirectionalSimilarity(ctx, out, ex), p = bidirectionalSimilarity(ctx, out, ex, pm);
  CAPTURE(e.bds, p.bds);
  CHECK(e.exact);
  CHECK(p.bds >= e.bds - 1e-6);
  CHECK(p.bds <= 1.02 * e.bds);
}

TEST_CASE("BDS figures of real textures", "[kernel][synth][data]") {
  RETEX_REQUIRE_DATA(data, "textures");
  auto& ctx = testContext();
  for (const auto& [name, tex] : realTextures(data, 96)) {
    const cv::Mat ex = tex(cv::Rect(0, 0, 64, 64)).clone(), out = tex(cv::Rect(tex.cols - 64, tex.rows - 64, 64, 64)).clone();
    const BdsResult self = bidirectionalSimilarity(ctx, ex, ex), r = bidirectionalSimilarity(ctx, out, ex);
    CAPTURE(name, r.coherence, r.completeness, r.tiling_share);
    CHECK(self.bds == 0.0);
    CHECK(self.tiling_share >= 0.95);  // duplicate (flat) patches may tie with an earlier copy
    CHECK(r.bds > 0.0);
    CHECK(r.tiling_share < 0.3);  // another crop of the texture is no tiling
  }
}

TEST_CASE("BDS options and inputs are checked", "[synth]") {
  BdsOptions o;
  o.patch_size = 4;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.iterations = 0;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  const cv::Mat small = randomImage({6, 30}, 3, 1), ok = randomImage({30, 30}, 3, 2);
  CHECK_THROWS_AS(ref::bidirectionalSimilarity(small, ok), InvalidInput);
  CHECK_THROWS_AS(ref::bidirectionalSimilarity(ok, small), InvalidInput);
  CHECK_THROWS_AS(ref::bidirectionalSimilarity(randomImage({30, 30}, 1, 3), ok), InvalidInput);
}

}  // namespace retex::test
