// Issue 24 item 7: the synthesized cut of a model textured from one POV-Ray slice of a solid
// texture against the true slice at another position (BDS), beside the pasted-reference
// baseline. Needs ../shared/data/solid and povray; skips with a message otherwise.
#include <catch2/catch.hpp>

#include "core/error.h"
#include "io/image.h"
#include "pipelines/volume/ground_truth.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("ground-truth options and case names are checked", "[volume]") {
  auto subject = [](const volume::GroundTruthOptions& o) {
    try {
      o.check();
    } catch (const InvalidArgument& e) {
      return e.subject();
    }
    return std::string("accepted");
  };
  volume::GroundTruthOptions o;
  CHECK(subject(o) == "accepted");
  o.oriented_slant_deg = 5;
  CHECK(subject(o) == "oriented_slant_deg");
  o = {};
  o.section.top_side = 8;
  CHECK(subject(o) == "top_side");
  auto& ctx = testContext();
  try {
    (void)volume::runGroundTruth(ctx, "marble", "/nonexistent", freshTempDir("volume_gt_bad"), 1);
    FAIL("accepted an unknown case");
  } catch (const InvalidArgument& e) {
    CHECK(e.subject() == "which");
  }
}

TEST_CASE("POV-Ray slices are the solid's planar cross-sections", "[volume][data]") {
  RETEX_REQUIRE_DATA(data, "solid/povray_woods.inc");
  if (!volume::povrayAvailable()) {
    WARN("SKIPPED: povray is not installed (setup.sh installs it)");
    return;
  }
  const fs::path dir = freshTempDir("volume_pov");
  const volume::PovSolid wood{"povray_woods.inc", "T_Wood1", 4.0, {90, 0, 0}, ""};
  const double px = 1.0 / 256;
  // The same plane rendered as one slice and as two halves agrees pixel for pixel.
  const cv::Mat whole = volume::renderPovSlice(wood, data / "solid", {-0.1, 0, -0.1}, {px, 0, 0}, {0, 0, px}, {64, 32}, dir);
  const cv::Mat right = volume::renderPovSlice(wood, data / "solid", {-0.1 + 32 * px, 0, -0.1}, {px, 0, 0}, {0, 0, px},
                                               {32, 32}, dir);
  CHECK(cv::norm(whole(cv::Rect(32, 0, 32, 32)), right, cv::NORM_INF) < 1.5 / 255);
  // Wood rings are about the (rotated) axis: the slice across the axis varies with the radius only,
  // so the mirrored slice (x -> -x) is the same image up to turbulence.
  const cv::Mat a = volume::renderPovSlice(wood, data / "solid", {-0.25, 0, -0.25}, {px, 0, 0}, {0, 0, px}, {128, 128}, dir);
  cv::Mat flipped;
  cv::flip(a, flipped, 1);
  const cv::Mat b = volume::renderPovSlice(wood, data / "solid", {-0.25, 0, 0.05}, {px, 0, 0}, {0, 0, px}, {128, 128}, dir);
  CHECK(cv::norm(a, flipped, cv::NORM_L1) < cv::norm(a, b, cv::NORM_L1));
}

TEST_CASE("a synthesized layered cut is closer to the true slice than the pasted reference", "[volume][data][slow]") {
  RETEX_REQUIRE_DATA(data, "solid/povray_stones2.inc");
  if (!volume::povrayAvailable()) {
    WARN("SKIPPED: povray is not installed (setup.sh installs it)");
    return;
  }
  auto& ctx = testContext();
  // The layered case (rings across the cut from stripes along the axis); the isotropic one, where
  // the pasted reference is itself a true slice of the same stationary solid, is in the bench
  // (bench/README.md "Volumetric illustration").
  for (const char* which : {"layered"}) {
    const fs::path dir = freshTempDir(std::string("volume_gt_") + which);
    const volume::GroundTruthResult r = volume::runGroundTruth(ctx, which, data / "solid", dir, 1);
    CAPTURE(which, r.bds, r.baseline_bds);
    WARN(which << ": BDS " << r.bds << " vs pasted-reference baseline " << r.baseline_bds << " (render " << r.render_ms
               << " ms, synthesis " << r.synth_ms << " ms, BDS " << r.bds_ms << " ms)");
    io::writeImage(dir / "synthesized.png", r.synthesized);
    io::writeImage(dir / "truth.png", r.truth);
    io::writeImage(dir / "baseline.png", r.baseline);
    CHECK(r.bds < r.baseline_bds);
  }
}

TEST_CASE("a synthesized oriented cut at a slant is closer to the true slice than the pasted, rotated reference",
          "[volume][data][slow]") {
  RETEX_REQUIRE_DATA(data, "solid/povray_woods.inc");
  if (!volume::povrayAvailable()) {
    WARN("SKIPPED: povray is not installed (setup.sh installs it)");
    return;
  }
  auto& ctx = testContext();
  // POV wood is constant along its axis: the cut at 30 degrees to it shows the cross-section's
  // rings stretched by 2 along the projected axis (§4.3's slanted slice), which the pasted
  // reference (random offset and rotation) does not.
  const fs::path dir = freshTempDir("volume_gt_oriented");
  volume::GroundTruthOptions go;
  go.crop_side = 64;  // the bench compares 128² (PatchMatch BDS); 64² is brute force and 4x cheaper
  const volume::GroundTruthResult r = volume::runGroundTruth(ctx, "oriented", data / "solid", dir, 1, go);
  CAPTURE(r.bds, r.baseline_bds);
  WARN("oriented: BDS " << r.bds << " vs pasted-rotated-reference baseline " << r.baseline_bds << " (render "
                         << r.render_ms << " ms, synthesis " << r.synth_ms << " ms, BDS " << r.bds_ms << " ms)");
  io::writeImage(dir / "synthesized.png", r.synthesized);
  io::writeImage(dir / "truth.png", r.truth);
  io::writeImage(dir / "baseline.png", r.baseline);
  io::writeImage(dir / "reference.png", r.reference);
  CHECK(r.bds < r.baseline_bds);
}

}  // namespace retex::test
