// The pipeline stages of `retex demo` on the bundled sample (pello_permissive: a
// path-traced photo of the PELLO chair with alpha, its camera, and a proxy mesh):
//   synthesis  : the cushion fabric cropped from the photo, grown by image quilting and by
//                texture optimization (lib/synth);
//   completion : a blob punched into the seat back, filled by PatchMatch completion;
//   retexturing: the chair in the photo retextured with a checkerboard (Guo et al.:
//                feature mesh, stretch parameterization, Poisson refinement by the OpenCL
//                multigrid, lighting transfer);
//   UV + render: per-part UV charts of the proxy mesh, rendered textured from the photo's
//                camera and from a turntable view, exported as .obj/.mtl/.png and .glb.
// Each stage is timed in summary.json and leaves its PNG previews in the demo folder.
#include "demo_pipelines.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/log.h"
#include "geom/camera.h"
#include "geom/textured.h"
#include "geom/textured_shape.h"
#include "geom/uv_charts.h"
#include "geom/views.h"
#include "io/mesh_io.h"
#include "pipelines/retexture/retexture.h"
#include "sample.h"
#include "synth/inpaint.h"
#include "synth/metrics.h"
#include "synth/optimize.h"
#include "synth/quilt.h"

namespace retex::app {

namespace {

// The sample's cushion fabric: a square inside the seat back (photo pixels).
const cv::Rect kFabricCrop{196, 150, 64, 64};

// A two-colour checkerboard with thin stripes: distortion of the texture shows at a glance.
cv::Mat checkerTexture(int side, int check) {
  cv::Mat t(side, side, CV_32FC3);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const bool odd = ((x / check) + (y / check)) % 2 == 1;
      const bool stripe = (x % check) < 2 || (y % check) < 2;
      t.at<cv::Vec3f>(y, x) = stripe ? cv::Vec3f(0.1f, 0.1f, 0.12f) : odd ? cv::Vec3f(0.85f, 0.3f, 0.2f) : cv::Vec3f(0.95f, 0.9f, 0.8f);
    }
  return t;
}

// RGB with the sample's alpha put back (previews keep the transparent background).
cv::Mat withAlpha(const cv::Mat& rgb, const cv::Mat& alpha_f) {
  std::vector<cv::Mat> c;
  cv::split(rgb, c);
  c.push_back(alpha_f);
  cv::Mat out;
  cv::merge(c, out);
  return out;
}

cv::Mat rgbOf(const cv::Mat& rgba) {
  cv::Mat rgb;
  cv::cvtColor(rgba, rgb, cv::COLOR_RGBA2RGB);
  return rgb;
}

}  // namespace

void runDemoPipelines(cl::Context& ctx, const cv::Mat& photo_rgba, std::uint64_t seed, const fs::path& out,
                      Summary& summary, const DemoSave& save) {
  const cv::Mat photo = rgbOf(photo_rgba);
  std::vector<cv::Mat> ch;
  cv::split(photo_rgba, ch);
  const cv::Mat alpha = ch[3] > 0.5f;  // CV_8UC1, 255 on the chair

  cv::Mat fabric = photo(kFabricCrop).clone(), quilted;
  {
    ScopedStage stage(summary, "synth_quilt");
    save("exemplar", "synth_exemplar.png", fabric);
    QuiltOptions qo;
    qo.seed = seed;
    const QuiltResult q = quilt(ctx, fabric, {256, 256}, qo);
    quilted = q.image;
    save("quilted texture (256x256 from the 64x64 crop)", "synth_quilt.png", quilted);
    const BdsResult b = bidirectionalSimilarity(ctx, quilted, fabric);
    summary.addQuality("quilt_bds", b.bds);
    summary.addQuality("quilt_tiling_share", q.tilingShare(fabric.size()));
  }
  {
    ScopedStage stage(summary, "synth_optimize");
    const OptimizeResult r = synthesizeTexture(ctx, fabric, {160, 160}, OptimizeOptions{}, seed);
    save("texture optimization (160x160)", "synth_optimize.png", r.image);
    summary.addQuality("optimize_bds", bidirectionalSimilarity(ctx, r.image, fabric).bds);
  }
  {
    ScopedStage stage(summary, "inpaint");
    cv::Mat hole = cv::Mat::zeros(photo.size(), CV_8UC1);
    cv::ellipse(hole, {228, 200}, {22, 16}, 25, 0, 360, cv::Scalar(255), cv::FILLED);
    cv::Mat punched = photo.clone();
    punched.setTo(cv::Scalar(1, 0, 1), hole);
    save("photo with a hole (magenta)", "inpaint_input.png", withAlpha(punched, ch[3]));
    // The hole lies in the regular fabric: copy from the hole's own region (not the wooden
    // frame) and start from the pattern's period and phase (issue 20 item 1; bench/README.md).
    InpaintOptions io;
    io.source_region = true;
    io.periodic_start = true;
    const InpaintResult r = inpaint(ctx, photo, hole, io, seed);
    save("completed photo", "inpaint.png", withAlpha(r.image, ch[3]));
    const InpaintQuality q = inpaintQuality(ctx, r.image, photo, hole);
    summary.addQuality("inpaint_psnr_db", q.psnr);
    summary.addQuality("inpaint_sharpness", q.sharpness);
    summary.addQuality("inpaint_known_unchanged", q.known_unchanged ? 1.0 : 0.0);
  }
  {
    ScopedStage stage(summary, "retexture");
    retexture::RetextureOptions ro;
    const retexture::UvFieldResult f = retexture::computeUvField(ctx, photo, alpha, cv::Mat(), ro, "sample alpha");
    const cv::Mat result = retexture::applyTexture(ctx, photo, f.field, checkerTexture(256, 16), ro);
    save("photo retextured with a checkerboard (shape from shading)", "retexture.png", withAlpha(result, ch[3]));
    save("retexturing feature mesh", "retexture_mesh.png", retexture::meshOverlay(photo, f.mesh));
    summary.addQuality("retexture_field_coverage", f.coverage);
    summary.addQuality("retexture_poisson_cycles", double(f.poisson.cycles));
  }
  {
    ScopedStage stage(summary, "uv_render_export");
    io::Mesh mesh = io::buildMesh(io::parseObj(sample::file("pello_permissive/proxy.obj"), "pello_permissive/proxy.obj"), {},
                                  "pello_permissive/proxy.obj");
    geom::UvChartOptions uo;
    uo.auto_atlas_size = 512;
    uo.up = {0, 0, 1};  // the sample is z-up (scene.json texture_up_world)
    const geom::UvAtlas atlas = geom::computeUvCharts(mesh, uo);
    summary.addQuality("uv_charts", double(atlas.charts.size()));
    save("UV layout of the proxy mesh", "uv_layout.png", geom::uvLayoutImage(mesh, atlas, 512));
    cv::Mat texture;
    cv::resize(quilted, texture, {atlas.width, atlas.height}, 0, 0, cv::INTER_LINEAR);
    const geom::Camera cam =
        geom::cameraFromJson(nlohmann::json::parse(std::string(sample::file("pello_permissive/camera.json"))),
                             "pello_permissive/camera.json");
    save("textured proxy from the photo's camera", "render_estimated_view.png",
         geom::renderTextured(ctx, mesh, cam, texture));
    geom::ViewOptions turntable;
    turntable.up = {0, 0, 1};
    save("textured proxy from a novel view (turntable frame 3 of 8, 20 degrees up)", "render_novel_view.png",
         geom::renderTextured(ctx, mesh, geom::turntableCameras(mesh, 8, 20.0, turntable)[3], texture));
    geom::exportTexturedShape(out, mesh, texture, {0, 0, 1});  // the sample is z-up
    summary.addOutput("textured proxy mesh (OBJ)", "shape.obj");
    summary.addOutput("textured proxy mesh (glTF binary)", "shape.glb");
  }
}

}  // namespace retex::app
