// lib/pipelines/volume: the model file (syntax, loading, every bad-input case), isotropic
// cross-sections against their reference images, and layered cross-sections against the
// ring profile the 3D field predicts (a ground truth: the log's rings are radial).
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "io/mesh_io.h"
#include "io/volume_model.h"
#include "pipelines/volume/examples.h"
#include "pipelines/volume/model.h"
#include "pipelines/volume/section.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

std::string subjectOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const InvalidInput& e) {
    return e.subject() + ": " + e.message();
  }
  return "accepted";
}

const char* kMinimal = R"({"format": "retex-volume-model", "version": 1, "regions": [
  {"name": "a", "mesh": "a.obj", "type": "isotropic", "image": "a.png"}]})";

}  // namespace

TEST_CASE("volume model files parse, round-trip and reject bad input", "[volume]") {
  const io::VolumeModel m = io::parseVolumeModel(kMinimal, "m.json");
  REQUIRE(m.regions.size() == 1);
  CHECK(m.regions[0].type == io::VolumeTexture::Isotropic);
  const std::string text = io::formatVolumeModel(m);
  CHECK(io::formatVolumeModel(io::parseVolumeModel(text, "m.json")) == text);
  auto bad = [](const std::string& s) { return subjectOf([&] { (void)io::parseVolumeModel(s, "m.json"); }); };
  auto region = [](const std::string& r) {
    return std::string(R"({"format": "retex-volume-model", "version": 1, "regions": [)") + r + "]}";
  };
  const std::string a = R"({"name": "a", "mesh": "a.obj", "type": "isotropic", "image": "a.png"})";
  for (const std::string& s : {
           std::string("{not json"), std::string("[]"), std::string(R"({"format": "x", "version": 1, "regions": []})"),
           std::string(R"({"format": "retex-volume-model", "version": 2, "regions": [)") + a + "]}",
           std::string(R"({"format": "retex-volume-model", "version": 1, "regions": []})"),
           region(a + "," + a),                                                               // duplicate name
           region(R"({"name": "b", "mesh": "b.obj", "type": "isotropic", "image": "b.png", "parent": "zz"})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "isotropic", "image": "b.png", "parent": "c"},
                    {"name": "c", "mesh": "c.obj", "type": "isotropic", "image": "c.png", "parent": "b"})"),  // cycle
           region(R"({"name": "b", "mesh": "b.obj", "type": "marble", "image": "b.png"})"),
           region(R"({"name": "b", "mesh": "", "type": "isotropic", "image": "b.png"})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "isotropic"})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "isotropic", "image": "b.png", "rect": [0, 0, 0, 5]})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "isotropic", "image": "b.png", "rect": [0, 0, 5]})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "layered", "image": "b.png"})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "layered", "image": "b.png", "layered": {"strokes":
                    [[[0, 0]], [[0, 1], [1, 1]]], "bounds": [{"surface": "b"}, {"surface": "b"}]}})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "layered", "image": "b.png", "layered": {"strokes":
                    [[[0, 0], [1, 0]], [[0, 1], [1, 1]]], "bounds": [{"surface": "nope"}, {"surface": "b"}]}})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "oriented", "image": "b.png",
                    "oriented": {"arrows": [{"at": [0, 0, 0], "dir": [0, 0, 0]}]}})"),
           region(R"({"name": "b", "mesh": "b.obj", "type": "oriented", "image": "b.png",
                    "oriented": {"arrows": [{"at": [0, 0, 1e400], "dir": [1, 0, 0]}]}})"),
       }) {
    CAPTURE(s);
    const std::string got = bad(s);
    CHECK(got.rfind("m.json: ", 0) == 0);
  }
}

TEST_CASE("volume models load with their checks: missing image, open surface, region outside its parent",
          "[volume]") {
  const fs::path dir = freshTempDir("volume_model");
  const fs::path file = volume::writeExampleModel("fruit", dir / "fruit", 64);
  const volume::VolumeModelData d = volume::loadVolumeModel(file);
  REQUIRE(d.regions.size() == 3);
  CHECK(d.regions[0].depth == 0);
  CHECK(d.regions[2].depth == 2);
  const auto [lo, hi] = d.regions[0].mesh.bounds();
  CHECK(std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}) == Approx(1.0f));
  // Save and load again.
  volume::saveVolumeModel(dir / "fruit" / "copy.json", d.spec);
  CHECK(volume::loadVolumeModel(dir / "fruit" / "copy.json").regions.size() == 3);

  auto withModel = [&](const std::function<void(io::VolumeModel&, const fs::path&)>& edit) {
    const fs::path sub = freshTempDir("volume_bad");
    const fs::path f = volume::writeExampleModel("fruit", sub, 64);
    io::VolumeModel m = io::parseVolumeModel(readFile(f), f.string());
    edit(m, sub);
    writeFileAtomic(f, io::formatVolumeModel(m));
    return subjectOf([&] { (void)volume::loadVolumeModel(f); });
  };
  const std::string missing = withModel([](io::VolumeModel& m, const fs::path&) { m.regions[1].image = "gone.png"; });
  CHECK(missing.find("does not exist") != std::string::npos);
  const std::string open = withModel([](io::VolumeModel& m, const fs::path& sub) {
    io::Mesh s = volume::ellipsoidMesh({0, 0, 0}, {0.5, 0.5, 0.5}, 8, 8);
    s.tri.request_face_status();
    s.tri.delete_face(*s.tri.faces_begin(), false);
    s.tri.garbage_collection();
    io::writeMesh(sub / "open.obj", s);
    m.regions[2].mesh = "open.obj";
  });
  CHECK(open.find("not a closed surface") != std::string::npos);
  const std::string outside = withModel([](io::VolumeModel& m, const fs::path& sub) {
    io::writeMesh(sub / "far.obj", volume::ellipsoidMesh({0.95, 0, 0}, {0.3, 0.3, 0.3}, 8, 8));
    m.regions[2].mesh = "far.obj";
  });
  CHECK(outside.find("not inside its parent") != std::string::npos);
  const std::string rect = withModel([](io::VolumeModel& m, const fs::path&) { m.regions[0].rect = {40, 40, 64, 64}; });
  CHECK(rect.find("outside the") != std::string::npos);
  CHECK(subjectOf([&] { (void)volume::loadVolumeModel(dir / "none.json"); }) != "accepted");
}

TEST_CASE("isotropic cross-sections are drawn from each region's reference image", "[volume][pipeline]") {
  auto& ctx = testContext();
  const fs::path dir = freshTempDir("volume_iso");
  const volume::VolumeModelData d = volume::loadVolumeModel(volume::writeExampleModel("fruit", dir, 64));
  geom::CutOptions co;
  co.pixel_size = 1.0 / 150;
  const volume::VolumeCut cut = volume::cutVolume(d, {{0.1, 0.5}, {0.9, 0.52}}, {20, 15}, co);
  Rng rng(5);
  const volume::SectionResult r = volume::synthesizeSection(ctx, d, cut, volume::SectionOptions{}, rng);
  REQUIRE(r.regions_drawn.size() == 3);
  for (int i : r.regions_drawn) {
    CAPTURE(i);
    const cv::Mat mask = cut.labels == i;
    const cv::Scalar got = cv::mean(r.image, mask);
    const cv::Scalar want = cv::mean(d.regions[std::size_t(i)].image);
    CHECK(got[3] == Approx(1.0));
    for (int c = 0; c < 3; ++c) CHECK(std::abs(got[c] - want[c]) < 0.04);
    // The nearest reference mean is this region's.
    for (int j : r.regions_drawn) {
      if (j == i) continue;
      const cv::Scalar other = cv::mean(d.regions[std::size_t(j)].image);
      CHECK(cv::norm(got - want) < cv::norm(got - other));
    }
  }
  // Outside the model: transparent.
  CHECK(cv::mean(r.image, cut.labels < 0)[3] == Approx(0.0));
  // Deterministic per seed.
  Rng again(5);
  const volume::SectionResult r2 = volume::synthesizeSection(ctx, d, cut, volume::SectionOptions{}, again);
  CHECK(maxAbsDiff(r.image, r2.image) == 0.0);
}

TEST_CASE("layered cross-sections follow the rings of the 3D field", "[volume][pipeline]") {
  auto& ctx = testContext();
  const fs::path dir = freshTempDir("volume_layered");
  const int side = 96;
  const volume::VolumeModelData d = volume::loadVolumeModel(volume::writeExampleModel("log", dir, side));
  const int wood = d.findRegion("wood");
  REQUIRE(wood >= 0);
  volume::SectionOptions so;
  // The 3D field is 0 on the pith and 1 on the wood's surface, growing with the radius.
  const solve::ThinPlate field = volume::layeredField(d, wood, so);
  double prev = -1;
  for (double r = 0.06; r < 0.42; r += 0.06) {
    const double v = field.eval({r, 0.0, 0.0});
    CAPTURE(r, v);
    CHECK(v > prev);
    prev = v;
  }
  CHECK(field.eval({0.04, 0.1, 0.0}) == Approx(0).margin(0.05));
  CHECK(field.eval({0.0, 0.0, 0.44}) == Approx(1).margin(0.05));
  // The 2D control map: 0 on the top stroke, 1 on the bottom one, growing down the image.
  const volume::LayeredExemplar ex = volume::layeredExemplar(d.regions[std::size_t(wood)], d.spec.regions[std::size_t(wood)], so);
  CHECK(ex.control.at<float>(0, side / 2) == Approx(0).margin(0.02));
  CHECK(ex.control.at<float>(side - 1, side / 2) == Approx(1).margin(0.02));
  CHECK(ex.control.at<float>(side / 2, side / 3) == Approx(0.5).margin(0.03));
  // A cut across the log's axis: the synthesized wood follows the ring profile of the exemplar
  // rows at each pixel's control value (the exemplar's mean luminance per row).
  geom::CutOptions co;
  co.pixel_size = 1.0 / 160;
  const volume::VolumeCut cut = volume::cutVolume(d, {{0.0, 0.5}, {1.0, 0.5}}, {0, 0}, co);
  Rng rng(9);
  const volume::SectionResult r = volume::synthesizeSection(ctx, d, cut, so, rng);
  cv::Mat gray;
  cv::cvtColor(ex.image, gray, cv::COLOR_RGB2GRAY);
  cv::Mat row_mean;
  cv::reduce(gray, row_mean, 1, cv::REDUCE_AVG);
  std::vector<double> a, b, shifted;
  for (int y = 0; y < cut.labels.rows; ++y)
    for (int x = 0; x < cut.labels.cols; ++x) {
      if (cut.labels.at<int>(y, x) != wood) continue;
      const float t = r.target_control.at<float>(y, x);
      REQUIRE(std::isfinite(t));
      const cv::Vec4f c = r.image.at<cv::Vec4f>(y, x);
      a.push_back(0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]);
      b.push_back(row_mean.at<float>(std::min(side - 1, int(t * side))));
      // The naive baseline: the exemplar pasted onto the cut (the cut's pixel rows as exemplar rows).
      shifted.push_back(row_mean.at<float>((y + 17) % side));
    }
  auto corr = [](const std::vector<double>& p, const std::vector<double>& q) {
    double mp = 0, mq = 0;
    for (std::size_t i = 0; i < p.size(); ++i) mp += p[i], mq += q[i];
    mp /= double(p.size());
    mq /= double(q.size());
    double spq = 0, spp = 0, sqq = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      spq += (p[i] - mp) * (q[i] - mq);
      spp += (p[i] - mp) * (p[i] - mp);
      sqq += (q[i] - mq) * (q[i] - mq);
    }
    return spq / std::sqrt(spp * sqq + 1e-30);
  };
  const double rings = corr(a, b), naive = corr(a, shifted);
  CAPTURE(a.size(), rings, naive);
  CHECK(a.size() > 5000);
  CHECK(rings > 0.5);
  CHECK(std::abs(naive) < 0.3);
}

}  // namespace retex::test

namespace retex::test {

namespace {

// Mean |d/dx| over mean |d/dy| of the luminance on `mask`.
double gradientRatio(const cv::Mat& rgba, const cv::Mat& mask) {
  cv::Mat g, gx, gy;
  cv::cvtColor(rgba, g, cv::COLOR_RGBA2GRAY);
  cv::Sobel(g, gx, CV_32F, 1, 0, 3);
  cv::Sobel(g, gy, CV_32F, 0, 1, 3);
  cv::Mat inner;
  cv::erode(mask, inner, cv::Mat(), {-1, -1}, 3);
  return cv::mean(cv::abs(gx), inner)[0] / std::max(1e-9, cv::mean(cv::abs(gy), inner)[0]);
}

}  // namespace

TEST_CASE("oriented slices are the swept reference volume's planar slices", "[volume][pipeline]") {
  auto& ctx = testContext();
  const fs::path dir = freshTempDir("volume_oriented_atlas");
  const volume::VolumeModelData d = volume::loadVolumeModel(volume::writeExampleModel("muscle", dir, 64));
  const int fib = d.findRegion("fibres");
  volume::SectionOptions so;
  Rng rng(2);
  const volume::OrientedAtlas a = volume::orientedAtlas(ctx, d.regions[std::size_t(fib)], so, rng);
  // The reference volume swept along the flow axis z from the top face, as voxels.
  const int n = so.top_side;
  std::vector<cv::Mat> vol(std::size_t(n), a.top);
  auto voxel = [&](double x, double y, double z) {  // trilinear, wrapping in x / y
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y)), z0 = std::clamp(int(std::floor(z)), 0, n - 2);
    const double fx = x - x0, fy = y - y0, fz = std::clamp(z - z0, 0.0, 1.0);
    cv::Vec3d acc(0, 0, 0);
    for (int k = 0; k < 8; ++k) {
      const int xx = ((x0 + (k & 1)) % n + n) % n, yy = ((y0 + ((k >> 1) & 1)) % n + n) % n, zz = z0 + (k >> 2);
      const double w = ((k & 1) ? fx : 1 - fx) * (((k >> 1) & 1) ? fy : 1 - fy) * ((k >> 2) ? fz : 1 - fz);
      acc += w * cv::Vec3d(vol[std::size_t(zz)].at<cv::Vec3f>(yy, xx));
    }
    return acc;
  };
  const int s = so.slice_side, g = so.atlas_gap, cols = int(std::ceil(std::sqrt(double(so.slant_steps))));
  double worst = 0;
  for (int k = 1; k <= so.slant_steps; ++k) {
    const double theta = k * (CV_PI / 2) / so.slant_steps;
    const int cx = ((k - 1) % cols) * (s + g) + g, cy = ((k - 1) / cols) * (s + g) + g;
    for (int y = 0; y < s; ++y)
      for (int x = 0; x < s; ++x) {
        // The plane through the volume's centre spanned by u = x and w = cos(theta) z + sin(theta) y.
        const double t = y - s / 2;
        const cv::Vec3d want = voxel(n / 2 + (x - s / 2), n / 2 + t * std::sin(theta), n / 2 + t * std::cos(theta));
        worst = std::max(worst, cv::norm(want - cv::Vec3d(a.image.at<cv::Vec3f>(cy + y, cx + x)), cv::NORM_INF));
        REQUIRE(a.mask.at<unsigned char>(cy + y, cx + x) != 0);
        REQUIRE(a.control.at<float>(cy + y, cx + x) == Approx((k - 0.5) / so.slant_steps));
      }
  }
  CHECK(worst < 1e-5);  // tolerance: float rounding of the two bilinear paths
  // The unslanted slice is the top face itself.
  CHECK(cv::norm(a.top(cv::Rect(n / 2 - s / 2, n / 2 - s / 2, s, s)),
                 a.image(cv::Rect((so.slant_steps - 1) % cols * (s + g) + g, (so.slant_steps - 1) / cols * (s + g) + g, s, s)),
                 cv::NORM_INF) < 1e-6);
}

TEST_CASE("oriented cross-sections follow the flow: stripes along it, dots across it", "[volume][pipeline]") {
  auto& ctx = testContext();
  const fs::path dir = freshTempDir("volume_oriented");
  const volume::VolumeModelData d = volume::loadVolumeModel(volume::writeExampleModel("muscle", dir, 96));
  const int fib = d.findRegion("fibres");
  geom::CutOptions co;
  co.pixel_size = 1.0 / 150;
  volume::SectionOptions so;
  // Along the fibres (the plane y = 0 holds the long axis x; image y runs along x).
  const volume::VolumeCut along = volume::cutVolume(d, {{0.1, 0.5}, {0.9, 0.5}}, {0, 0}, co);
  // Across them (the plane x = 0).
  const volume::VolumeCut across = volume::cutVolume(d, {{0.5, 0.3}, {0.5, 0.7}}, {0, 0}, co);
  Rng r1(4), r2(4);
  const volume::SectionResult a = volume::synthesizeSection(ctx, d, along, so, r1);
  const volume::SectionResult b = volume::synthesizeSection(ctx, d, across, so, r2);
  // Slants: in the plane of the fibres almost 0 (the first bins), across them pi/2 (the last).
  const cv::Rect box_a = cv::boundingRect(along.labels == fib), box_b = cv::boundingRect(across.labels == fib);
  cv::Mat slant_a, slant_b, control, orient;
  const volume::FlowField flow = volume::orientedFlow(d, fib, so);
  const cv::Mat in_a = along.labels == fib, in_b = across.labels == fib;
  volume::orientedTarget(flow, along, box_a, in_a(box_a), so.slant_steps, 4, control, orient, slant_a);
  volume::orientedTarget(flow, across, box_b, in_b(box_b), so.slant_steps, 4, control, orient, slant_b);
  const double mean_a = cv::mean(slant_a, slant_a > 0)[0], mean_b = cv::mean(slant_b, slant_b > 0)[0];
  CAPTURE(mean_a, mean_b);
  CHECK(mean_a < 4);
  CHECK(mean_b > so.slant_steps - 3);
  const double ratio_along = gradientRatio(a.image, along.labels == fib), ratio_across = gradientRatio(b.image, across.labels == fib);
  CAPTURE(ratio_along, ratio_across);
  // Along: stripes run along image y (the fibre direction), so the luminance varies across x.
  CHECK(ratio_along > 1.8);
  CHECK(ratio_across < 1.4);
  CHECK(ratio_across > 0.7);
}

TEST_CASE("cached region plans and the coarse-first schedule give the same cut as pixelSynth",
          "[volume][pipeline]") {
  auto& ctx = testContext();
  const fs::path dir = freshTempDir("volume_cache");
  // The log with its pith made oriented (arrows along the axis): all three types on one cut.
  const fs::path file = volume::writeExampleModel("log", dir, 64);
  io::VolumeModel spec = volume::loadVolumeModel(file).spec;
  const volume::VolumeModelData log = volume::loadVolumeModel(file);
  const int pith = log.findRegion("pith");
  REQUIRE(pith >= 0);
  spec.regions[std::size_t(pith)].type = io::VolumeTexture::Oriented;
  spec.regions[std::size_t(pith)].arrows = {{{0, 0, 0}, {0, 1, 0.2f}}};
  const volume::VolumeModelData d = volume::loadVolumeModel(spec, file);
  geom::CutOptions co;
  co.pixel_size = 1.0 / 150;
  const volume::VolumeCut cut = volume::cutVolume(d, {{0.1, 0.45}, {0.9, 0.55}}, {20, 25}, co);
  const volume::VolumeCut other = volume::cutVolume(d, {{0.3, 0.5}, {0.7, 0.52}}, {-10, 60}, co);
  const volume::SectionOptions so;
  // A cut through a cache, cold (every plan built), recording its frames' order.
  volume::SectionCache cache;
  std::vector<std::pair<int, int>> frames;  // (region, level) in order
  bool covered_before_fine = false;
  auto on_frame = [&](const volume::SectionFrame& f) {
    if (f.final || f.region < 0) return;
    frames.push_back({f.region, f.level});
    if (f.covered && f.level > 0) covered_before_fine = true;
  };
  Rng cold_rng(9);
  const volume::SectionResult cold = volume::synthesizeSection(ctx, d, cut, so, cold_rng, {}, on_frame, &cache);
  REQUIRE(cold.regions_drawn.size() == 3);
  CHECK(cache.misses() == 3);
  CHECK(cache.hits() == 0);
  // The isotropic region's pixels are pixelSynth's own (the exemplar plan + attached target +
  // level-by-level run equal one pixelSynth call on the same stream).
  {
    const int iso = d.findRegion("bark");
    REQUIRE(d.spec.regions[std::size_t(iso)].type == io::VolumeTexture::Isotropic);
    Rng seed_rng(9);
    const Rng base(seed_rng.next());
    Rng r = base.fork(std::uint64_t(iso));
    const cv::Mat full = cut.labels == iso;
    const cv::Rect box = cv::boundingRect(full);
    const cv::Mat mask = full(box).clone();
    const cv::Mat direct = volume::synthesizeIsotropic(ctx, d.regions[std::size_t(iso)], mask, so.synth, r);
    cv::Mat got(box.size(), CV_32FC3, cv::Scalar(0, 0, 0));
    for (int y = 0; y < box.height; ++y)
      for (int x = 0; x < box.width; ++x)
        if (mask.at<unsigned char>(y, x)) {
          const cv::Vec4f c = cold.image.at<cv::Vec4f>(box.y + y, box.x + x);
          got.at<cv::Vec3f>(y, x) = {c[0], c[1], c[2]};
        }
    CHECK(maxAbsDiff(direct, got) == 0.0);
  }
  // The same cut again, warm (after another cut): the same image from the kept plans.
  Rng other_rng(9);
  (void)volume::synthesizeSection(ctx, d, other, so, other_rng, {}, {}, &cache);
  CHECK(cache.hits() >= 1);
  Rng warm_rng(9);
  const int hits_before = cache.hits();
  const volume::SectionResult warm = volume::synthesizeSection(ctx, d, cut, so, warm_rng, {}, {}, &cache);
  CHECK(cache.hits() - hits_before == 3);
  CHECK(cache.size() == 3);
  CHECK(maxAbsDiff(cold.image, warm.image) == 0.0);
  {
    cv::Mat a = cold.target_control.clone(), b = warm.target_control.clone();  // NaN off the layered region
    cv::patchNaNs(a, -1);
    cv::patchNaNs(b, -1);
    CHECK(maxAbsDiff(a, b) == 0.0);
  }
  CHECK(cold.regions_drawn == warm.regions_drawn);
  // Coarse first across the regions: levels never increase along the frames, and the whole
  // cut is covered before any region's finer levels.
  REQUIRE(frames.size() == std::size_t(so.synth.levels + so.layered_synth.levels + so.oriented_synth.levels));
  for (std::size_t k = 1; k < frames.size(); ++k) CHECK(frames[k].second <= frames[k - 1].second);
  CHECK(covered_before_fine);
  // The keys: another seed gives the oriented region another atlas stream, the isotropic one
  // the same plan; an edited rectangle another key.
  const int bark = d.findRegion("bark");
  const Rng s1(1), s2(2);
  CHECK(volume::regionPlanKey(d, pith, so, s1) != volume::regionPlanKey(d, pith, so, s2));
  CHECK(volume::regionPlanKey(d, bark, so, s1) == volume::regionPlanKey(d, bark, so, s2));
  io::VolumeModel edited = spec;
  edited.regions[std::size_t(bark)].rect = {0, 0, 40, 40};
  const volume::VolumeModelData e = volume::loadVolumeModel(edited, file);
  CHECK(volume::regionPlanKey(e, bark, so, s1) != volume::regionPlanKey(d, bark, so, s1));
  cache.clear();
  CHECK(cache.size() == 0);
}

}  // namespace retex::test
