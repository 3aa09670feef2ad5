// Volumetric illustration (lib/pipelines/volume, issue 24): the time of one ~300x300 cut of
// the generated fruit model (labels, synthesis), and the POV-Ray ground truth (item 7): BDS of
// the synthesized cut against the true slice beside the pasted-reference baseline.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>

#include "bench.h"
#include "core/rng.h"
#include "pipelines/volume/examples.h"
#include "pipelines/volume/ground_truth.h"
#include "pipelines/volume/model.h"
#include "pipelines/volume/section.h"

namespace retex::bench {

namespace {

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

std::vector<Case> volumeCases() {
  std::vector<Case> cases;
  for (const char* example : {"fruit", "log"}) {
    const std::string name = std::string("volume_cut_300_") + example;
    cases.push_back({name, [name, example](cl::Context& ctx, int, const BenchConfig& cfg) -> nlohmann::json {
                       const auto dir = std::filesystem::temp_directory_path() / ("retex_bench_" + name);
                       const auto file = volume::writeExampleModel(example, dir, 128);
                       const auto t0 = std::chrono::steady_clock::now();
                       const volume::VolumeModelData d = volume::loadVolumeModel(file);
                       const double load_ms = msSince(t0);
                       geom::CutOptions co;
                       co.pixel_size = 1.0 / 300;
                       std::vector<double> cut_ms, synth_ms;
                       cv::Size size;
                       for (int rep = 0; rep < std::max(1, cfg.twin_reps); ++rep) {
                         auto t = std::chrono::steady_clock::now();
                         const volume::VolumeCut cut = volume::cutVolume(d, {{0.211, 0.5}, {0.789, 0.5}}, {0, 0}, co);
                         cut_ms.push_back(msSince(t));
                         size = cut.cut.size;
                         t = std::chrono::steady_clock::now();
                         Rng rng(1);
                         (void)volume::synthesizeSection(ctx, d, cut, volume::SectionOptions{}, rng);
                         synth_ms.push_back(msSince(t));
                       }
                       std::sort(cut_ms.begin(), cut_ms.end());
                       std::sort(synth_ms.begin(), synth_ms.end());
                       const double c = cut_ms[cut_ms.size() / 2], s = synth_ms[synth_ms.size() / 2];
                       std::filesystem::remove_all(dir);
                       return {{"name", name},          {"width", size.width},   {"height", size.height},
                               {"device", ctx.info().name}, {"load_ms", load_ms}, {"labels_ms", c},
                               {"synth_ms", s},         {"cut_total_ms", c + s}};
                     }});
  }
  // The ground truth: each case with the pipeline's defaults, and the variants bench/README.md
  // discusses (3 levels for the oriented region, the default before; a fourth level and a 7x7
  // neighbourhood for the isotropic stone).
  struct GtCase {
    const char* name;
    const char* which;
    std::function<void(volume::SectionOptions&)> edit;
  };
  const std::vector<GtCase> gt = {
      {"isotropic", "isotropic", {}},
      {"layered", "layered", {}},
      {"oriented", "oriented", {}},
      {"oriented_levels3", "oriented", [](volume::SectionOptions& s) { s.oriented_synth.levels = 3; }},
      {"isotropic_levels4", "isotropic", [](volume::SectionOptions& s) { s.synth.levels = 4; }},
      {"isotropic_neighborhood7", "isotropic", [](volume::SectionOptions& s) { s.synth.neighborhood = 7; }},
  };
  for (const GtCase& g : gt) {
    const std::string name = std::string("volume_ground_truth_") + g.name;
    cases.push_back({name, [name, g](cl::Context& ctx, int, const BenchConfig&) -> nlohmann::json {
                       const std::filesystem::path solid =
                           std::filesystem::path(RETEX_BENCH_SOURCE_DIR) / ".." / "shared" / "data" / "solid";
                       if (!std::filesystem::exists(solid) || !volume::povrayAvailable()) return nullptr;
                       const auto dir = std::filesystem::temp_directory_path() / ("retex_bench_" + name);
                       std::filesystem::remove_all(dir);
                       volume::GroundTruthOptions go;
                       if (g.edit) g.edit(go.section);
                       nlohmann::json per = nlohmann::json::array();
                       double sum = 0, base = 0;
                       int wins = 0;
                       for (std::uint64_t seed = 1; seed <= 3; ++seed) {
                         const volume::GroundTruthResult r = volume::runGroundTruth(ctx, g.which, solid, dir, seed, go);
                         per.push_back({{"seed", seed}, {"bds", r.bds}, {"baseline_bds", r.baseline_bds},
                                        {"render_ms", r.render_ms}, {"synth_ms", r.synth_ms}, {"bds_ms", r.bds_ms}});
                         sum += r.bds;
                         base += r.baseline_bds;
                         wins += r.bds < r.baseline_bds;
                       }
                       std::filesystem::remove_all(dir);
                       return {{"name", name}, {"device", ctx.info().name}, {"mean_bds", sum / 3},
                               {"mean_baseline_bds", base / 3}, {"seeds_below_baseline", wins}, {"per_seed", per}};
                     }});
  }
  return cases;
}

}  // namespace retex::bench
