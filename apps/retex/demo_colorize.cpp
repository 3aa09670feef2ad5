// `retex demo`, the colorization part (Liu et al. 2017; lib/pipelines/colorize): the bundled
// sample photo colorizes its proxy mesh at small sizes (a few seconds), written under
// out/colorize/, with out/colorize/beside_transfer.png: the transfer's novel-view render
// (left) beside the colorization's (right).
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "core/summary.h"
#include "demo_pipelines.h"
#include "geom/camera.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/colorize/pipeline.h"
#include "sample.h"

namespace retex::app {

void runDemoColorize(cl::Context& ctx, const cv::Mat& photo_rgba, std::uint64_t seed, const fs::path& out, Summary& summary) {
  ScopedStage stage(summary, "colorize");
  const io::Mesh shape = io::buildMesh(io::parseObj(sample::file("pello_permissive/proxy.obj"), "pello_permissive/proxy.obj"),
                                       {}, "pello_permissive/proxy.obj");
  const geom::Camera cam = geom::cameraFromJson(
      nlohmann::json::parse(std::string(sample::file("pello_permissive/camera.json"))), "pello_permissive/camera.json");
  colorize::ColorizeOptions o;
  o.up = {0, 0, 1};  // the sample is z-up
  o.seed = seed;
  o.analysis_side = 128;
  o.flatten.working_side = 128;
  o.views.synthesis_size = 128;
  o.flatten.iterations = 20;
  o.projection.atlas_size = 256;
  o.inputs = {{"image", "pello_permissive/photo.png (bundled)"},
              {"shape", "pello_permissive/proxy.obj (bundled)"},
              {"camera", "pello_permissive/camera.json (bundled)"}};
  colorize::ColorizeResult r = colorize::colorizeShape(ctx, photo_rgba, {}, shape, &cam, o);
  colorize::writeColorizeOutputs(ctx, r, o, out / "colorize");
  summary.addQuality("colorize_regions", r.regions.count);
  summary.addQuality("colorize_unseen_faces", r.projection.unseen_faces);
  summary.addOutput("colorize: textured shape (glTF binary)", "colorize/shape.glb");
  summary.addOutput("colorize: render from the photo's camera", "colorize/renders/estimated_view.png");
  summary.addOutput("colorize: render from a novel view", "colorize/renders/novel_view.png");
  summary.addOutput("colorize: summary", "colorize/summary.json");
  const fs::path transfer_view = out / "transfer" / "renders" / "novel_view.png";
  if (fs::exists(transfer_view)) {
    const cv::Mat a = io::readImage(transfer_view, {.channels = 3});
    cv::Mat b = io::readImage(out / "colorize" / "renders" / "novel_view.png", {.channels = 3});
    if (b.size() != a.size()) cv::resize(b, b, a.size());
    cv::Mat both;
    cv::hconcat(a, b, both);
    io::writeImage(out / "colorize" / "beside_transfer.png", both);
    summary.addOutput("colorize: transfer (left) beside colorize (right), novel view", "colorize/beside_transfer.png");
  }
}

}  // namespace retex::app
