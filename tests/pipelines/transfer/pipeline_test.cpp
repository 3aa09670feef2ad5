// The whole photo -> shape transfer (runTransfer) on a generated chair scene.
#include <catch2/catch.hpp>

#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/evaluate.h"
#include "pipelines/transfer/pipeline.h"
#include "synth/metrics.h"
#include "transfer_scene.h"

namespace retex::test {

namespace {

nlohmann::json readJsonFile(const fs::path& p) {
  std::ifstream in(p);
  REQUIRE(in.good());
  return nlohmann::json::parse(in);
}

transfer::TransferOptions smallOptions() { return smallTransferOptions(50, 3); }

}  // namespace

TEST_CASE("transfer: whole chain on a generated chair writes the output layout", "[pipeline]") {
  const TransferScene s = transferScene(256);
  const fs::path dir = freshTempDir("transfer_pipeline");
  const fs::path out = dir / "out";
  transfer::TransferOptions o = smallOptions();
  o.keep_intermediates = (dir / "stages").string();
  const transfer::TransferResult r = transfer::runTransfer(testContext(), s.photo, s.mesh, &s.camera, o, out);
  CAPTURE(r.patches, r.groups, r.successes, r.texels_per_unit, s.real_texture);

  for (const char* f : {"shape.glb", "shape.obj", "shape.mtl", "textures/groups.json", "illumination.json",
                        "shading.exr", "camera.json", "renders/estimated_view.png", "renders/novel_view.png",
                        "summary.json"}) {
    INFO(f);
    CHECK(fs::exists(out / f));
  }
  CHECK(fs::exists(dir / "stages" / "patches.json"));
  CHECK(fs::exists(dir / "stages" / "grouping.json"));
  CHECK(fs::exists(dir / "stages" / "registrations.json"));
  CHECK(fs::exists(dir / "stages" / "shading_basis" / "sky.png"));
  // No temporaries left next to the output.
  for (const auto& e : fs::directory_iterator(dir)) CHECK(e.path().filename().string()[0] != '.');

  const nlohmann::json groups = readJsonFile(out / "textures" / "groups.json");
  REQUIRE(groups["groups"].size() == size_t(r.groups));
  std::set<std::string> parts;
  int seat_group = -1;
  for (const auto& g : groups["groups"]) {
    const fs::path tex = out / "textures" / g["texture"].get<std::string>();
    REQUIRE(fs::exists(tex));
    const cv::Mat t = io::readImage(tex);
    CHECK(t.cols == 256);
    CHECK(t.rows == 256);
    CHECK(g["up"].size() == 3);
    CHECK(g["texels_per_unit"].get<double>() > 0);
    for (const auto& p : g["parts"]) {
      parts.insert(p.get<std::string>());
      if (p == "seat") seat_group = g["id"];
    }
  }
  CHECK(parts.size() == 6);  // every part in exactly one group (ids unique by the set size)
  REQUIRE(seat_group >= 0);
  CHECK(groups["groups"][size_t(seat_group)]["plain_color"].is_null());

  const io::ExrImage shading = io::readExr(out / "shading.exr");
  CHECK(shading.pixels.cols == 256);
  const nlohmann::json summary = readJsonFile(out / "summary.json");
  for (const char* stage : {"patches", "registration", "grouping", "shading_basis", "illumination", "base_textures",
                            "uv_atlas", "total"})
    CHECK(summary["timings_ms"].contains(stage));
  const nlohmann::json illum = readJsonFile(out / "illumination.json");
  CHECK(!illum["lights"].empty());
  const io::Mesh textured = io::readMesh(out / "shape.obj");
  CHECK(textured.has_uvs);
  CHECK(textured.partCount() == 6);

  // The recovered base texture of the seat resembles the true texture at the same texel
  // scale (the true texture resampled to the recovered texels_per_unit), up to a gain.
  const double tpu = groups["groups"][size_t(seat_group)]["texels_per_unit"];
  cv::Mat truth2;
  cv::repeat(s.texture, 2, 2, truth2);
  cv::Mat truth;
  cv::resize(truth2, truth, {}, tpu / s.texels_per_uv, tpu / s.texels_per_uv, cv::INTER_AREA);
  // About one period of the texture (96 texels at texels_per_uv) is enough of the truth.
  const int period = std::min(truth.cols, int(std::ceil(96 * tpu / s.texels_per_uv)) + 8);
  truth = truth(cv::Rect(0, 0, period, period)).clone();
  const cv::Mat rec_full =
      io::readImage(out / "textures" / groups["groups"][size_t(seat_group)]["texture"].get<std::string>(), {3, false});
  const cv::Mat rec = transfer::gainMatched(rec_full(cv::Rect(0, 0, 64, 64)).clone(), truth);
  BdsOptions bo;
  bo.patch_size = 7;
  bo.exact_max_pairs = 1e6;  // PatchMatch (8 iterations) instead of brute force: keeps the test short
  bo.iterations = 8;
  const BdsResult ours = bidirectionalSimilarity(testContext(), rec, truth, bo);
  // Controls: the flat mean colour, and a different texture (a real wood texture when the
  // shared data is present, else a checkerboard), both gain-matched the same way.
  const cv::Mat flat(64, 64, CV_32FC3, cv::mean(truth));
  const BdsResult flat_bds = bidirectionalSimilarity(testContext(), flat, truth, bo);
  cv::Mat other = checkerboard(64, 6);
  if (auto d = dataDir(); d && fs::exists(*d / "textures" / "gimp_wood1.png")) {
    const cv::Mat w = io::readImage(*d / "textures" / "gimp_wood1.png", {3, false});
    cv::resize(w(cv::Rect(0, 0, std::min(w.cols, 160), std::min(w.rows, 160))), other, {64, 64}, 0, 0, cv::INTER_AREA);
  }
  const BdsResult other_bds = bidirectionalSimilarity(testContext(), transfer::gainMatched(other, truth), truth, bo);
  CAPTURE(ours.bds, flat_bds.bds, other_bds.bds, tpu);
  WARN("transfer chair: whole chain " << r.summary["timings_ms"]["total"].get<double>() << " ms; seat texture BDS " << ours.bds << " (flat colour " << flat_bds.bds << ", other texture "
                                           << other_bds.bds << "), texels/unit " << tpu << ", patches " << r.patches);
  CHECK(ours.bds < 0.9 * flat_bds.bds);
  CHECK(ours.bds < 0.9 * other_bds.bds);
}

// Measurement for docs/transfer.md (hidden: two whole runs): ours against the naive
// baseline (the photo's texels without illumination correction) under a point light.
TEST_CASE("transfer: base texture against the naive baseline under a point light", "[pipeline][.measure]") {
  const TransferScene s = transferScene(256, true);
  double bds[2] = {0, 0}, raw_err[2] = {0, 0};
  for (int naive = 0; naive < 2; ++naive) {
    const fs::path out = freshTempDir("transfer_measure") / "out";
    transfer::TransferOptions o = smallOptions();
    o.base.correct_illumination = naive == 0;
    transfer::runTransfer(testContext(), s.photo, s.mesh, &s.camera, o, out);
    std::ifstream in(out / "textures" / "groups.json");
    const nlohmann::json g = nlohmann::json::parse(in);
    for (const auto& grp : g["groups"])
      for (const auto& p : grp["parts"])
        if (p == "seat") {
          const double tpu = grp["texels_per_unit"];
          cv::Mat truth2, truth;
          cv::repeat(s.texture, 2, 2, truth2);
          cv::resize(truth2, truth, {}, tpu / s.texels_per_uv, tpu / s.texels_per_uv, cv::INTER_AREA);
          const cv::Mat rec = io::readImage(out / "textures" / grp["texture"].get<std::string>(), {3, false});
          const cv::Mat crop = rec(cv::Rect(0, 0, 80, 80)).clone();
          bds[naive] = bidirectionalSimilarity(testContext(), transfer::gainMatched(crop, truth), truth).bds;
          // Brightness variation the texture keeps: std of 16x16 block means / mean.
          cv::Mat small;
          cv::resize(rec, small, {16, 16}, 0, 0, cv::INTER_AREA);
          cv::Scalar m, sd;
          cv::meanStdDev(small.reshape(1), m, sd);
          raw_err[naive] = sd[0] / m[0];
        }
  }
  WARN("point light: seat BDS ours " << bds[0] << " naive " << bds[1] << "; low-frequency brightness variation ours "
                                      << raw_err[0] << " naive " << raw_err[1]);
  CHECK(bds[0] > 0);
}

TEST_CASE("transfer: bad inputs are InvalidInput and write nothing", "[pipeline]") {
  const TransferScene s = transferScene(128);
  const fs::path dir = freshTempDir("transfer_bad");
  const transfer::TransferOptions o = smallOptions();
  auto subjectOf = [&](const cv::Mat& photo, const geom::Camera* cam) {
    try {
      transfer::runTransfer(testContext(), photo, s.mesh, cam, o, dir / "out");
    } catch (const InvalidInput& e) {
      return e.subject();
    }
    return std::string("none");
  };
  SECTION("photo without alpha on a noisy background") {
    cv::Mat noisy(128, 128, CV_32FC3);
    cv::randu(noisy, 0, 1);
    CHECK(subjectOf(noisy, &s.camera) == "image");
  }
  SECTION("photo smaller than a patch") {
    CHECK(subjectOf(cv::Mat(16, 16, CV_32FC4, cv::Scalar(0.5, 0.5, 0.5, 1)), nullptr) == "image");
  }
  SECTION("camera that misses the object") {
    geom::Camera away = s.camera;
    away.t += cv::Vec3d(5, 0, 0);
    CHECK(subjectOf(s.photo, &away) == "camera");
  }
  SECTION("camera of another size") {
    geom::Camera other = sceneCamera(64);
    CHECK(subjectOf(s.photo, &other) == "camera");
  }
  CHECK(fs::is_empty(dir));
}

}  // namespace retex::test
