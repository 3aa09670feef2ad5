// `retex demo`, object insertion (Wang et al. 2016 §7.1): a small generated box ("cushion")
// is placed on the seat of the bundled chair in its photo and lit by the illumination the
// demo's transfer estimated (out/transfer/), so it casts its shadow onto the chair. Written
// under out/insert/ (edited.png; intermediates/ holds I_S, I_S*, C as EXR).
#include "demo_pipelines.h"
#include "io/image.h"
#include "io/mesh.h"
#include "pipelines/transfer/insert.h"

namespace retex::app {

void runDemoInsert(cl::Context& ctx, const cv::Mat& photo_rgba, const fs::path& out, Summary& summary) {
  ScopedStage stage(summary, "insert");
  const transfer::InsertSource src = transfer::loadInsertSource(out / "transfer");
  const double r = src.basis.rig.radius;
  const io::Mesh box = transfer::boxMesh({0.22 * r, 0.18 * r, 0.06 * r});
  transfer::InsertOptions o;
  o.at = cv::Point2d(transfer::upFacingPixel(ctx, src.shape, src.camera, src.basis.up));
  o.rotate_deg = 20;
  o.color = {0.9f, 0.3f, 0.25f};   // a red cushion
  o.min_coefficient = 0.05;        // the demo keeps to a few seconds: lights under 5% of the strongest are left out
  o.keep_intermediates = (out / "insert" / "intermediates").string();
  const transfer::InsertResult res = transfer::insertObject(ctx, src, photo_rgba, box, cv::Mat(), o);
  io::writeImage(out / "insert" / "edited.png", res.edited);
  summary.addQuality("insert_object_pixels", res.summary["object_pixels"].get<double>());
  summary.addQuality("insert_shadow_pixels", res.shadow_pixels);
  summary.addQuality("insert_lights_rendered", res.lights_rendered);
  summary.addOutput("insert: the photo with a box inserted on the chair", "insert/edited.png");
  summary.addOutput("insert: I_S, the shading of the chair alone (EXR)", "insert/intermediates/I_S.exr");
  summary.addOutput("insert: I_S*, with the box casting shadows (EXR)", "insert/intermediates/I_S_star.exr");
  summary.addOutput("insert: C = I_S* / I_S (EXR)", "insert/intermediates/C.exr");
}

}  // namespace retex::app
