// The volumetric-illustration part of `retex demo` (lib/pipelines/volume): the generated
// fruit model (skin, flesh, core; written to out/volume/fruit/) cut by one stroke, the
// cross-section synthesized and the cut model exported. A few seconds at 1/160 of the box.
#include <opencv2/core.hpp>

#include "demo_pipelines.h"
#include "io/image.h"
#include "pipelines/volume/examples.h"
#include "pipelines/volume/export.h"
#include "pipelines/volume/model.h"
#include "pipelines/volume/section.h"

namespace retex::app {

void runDemoVolume(cl::Context& ctx, std::uint64_t seed, const fs::path& out, Summary& summary) {
  ScopedStage stage(summary, "volume");
  const fs::path dir = out / "volume";
  const fs::path file = volume::writeExampleModel("fruit", dir / "fruit", 96, 1);
  const volume::VolumeModelData model = volume::loadVolumeModel(file);
  geom::CutOptions co;
  co.pixel_size = 1.0 / 160;
  const volume::VolumeCut cut = volume::cutVolume(model, {{0.25, 0.3}, {0.5, 0.55}, {0.75, 0.45}}, {30, 20}, co);
  Rng rng(seed);
  const volume::SectionResult r = volume::synthesizeSection(ctx, model, cut, volume::SectionOptions{}, rng);
  io::writeImage(dir / "cut.png", r.image);
  summary.addOutput("volume_cut", "volume/cut.png");
  volume::writeCutMesh(dir / "cut.glb", model, cut, r.image);
  summary.addOutput("volume_cut_mesh", "volume/cut.glb");
  summary.addQuality("volume_cut_regions", double(r.regions_drawn.size()));
  summary.addQuality("volume_cut_coverage", double(cv::countNonZero(cut.labels >= 0)) / double(cut.labels.total()));
}

}  // namespace retex::app
