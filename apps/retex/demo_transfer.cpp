// `retex demo`, the main job: the photo -> shape texture transfer (Wang et al. 2016 §4) on
// the bundled sample (the path-traced PELLO chair photo, its camera, and a rescaled proxy
// mesh with two parts), then shape -> shape propagation (§5) to two meshes of a small
// generated "collection": the proxy widened and lowered (same part names: matched by
// name), and the proxy tapered and raised with other part names (matched by position and
// size). Written under out/transfer/, out/collection/ (the two input meshes) and
// out/propagate/<mesh>/.
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/fs.h"
#include "core/log.h"
#include "demo_pipelines.h"
#include "geom/camera.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/pipeline.h"
#include "pipelines/transfer/propagate.h"
#include "sample.h"

namespace retex::app {

namespace {

// The proxy with x scaled by sx * (1 + taper * z) and z by sz; parts renamed when names given.
io::Mesh variant(const io::Mesh& m, float sx, float taper, float sz, const std::vector<std::string>& names) {
  io::Mesh out = m;
  for (auto v : out.tri.vertices()) {
    const auto p = out.tri.point(v);
    out.tri.set_point(v, {p[0] * sx * (1 + taper * p[2]), p[1], p[2] * sz});
  }
  if (!names.empty()) out.part_names = names;
  out.updateNormals();
  return out;
}

}  // namespace

void runDemoTransfer(cl::Context& ctx, const cv::Mat& photo_rgba, std::uint64_t seed, const fs::path& out,
                     const fs::path& final_out, Summary& summary) {
  const io::Mesh shape = io::buildMesh(io::parseObj(sample::file("pello_permissive/proxy.obj"), "pello_permissive/proxy.obj"),
                                       {}, "pello_permissive/proxy.obj");
  const geom::Camera cam = geom::cameraFromJson(
      nlohmann::json::parse(std::string(sample::file("pello_permissive/camera.json"))), "pello_permissive/camera.json");
  {
    ScopedStage stage(summary, "transfer");
    transfer::TransferOptions o;
    o.texture_size = 1024;
    o.up = {0, 0, 1};  // the sample is z-up
    o.view.up = o.up;
    o.seed = seed;
    o.inputs = {{"image", "pello_permissive/photo.png (bundled)"},
                {"shape", "pello_permissive/proxy.obj (bundled)"},
                {"camera", "pello_permissive/camera.json (bundled)"}};
    const transfer::TransferResult r = transfer::runTransfer(ctx, photo_rgba, shape, &cam, o, out / "transfer");
    summary.addQuality("transfer_patches", r.patches);
    summary.addQuality("transfer_material_groups", r.groups);
    summary.addQuality("transfer_successful_registrations", r.successes);
    summary.addQuality("transfer_texels_per_unit", r.texels_per_unit);
    summary.addOutput("transfer: textured shape (glTF binary)", "transfer/shape.glb");
    summary.addOutput("transfer: textured shape (OBJ)", "transfer/shape.obj");
    summary.addOutput("transfer: base textures and groups", "transfer/textures/groups.json");
    summary.addOutput("transfer: estimated illumination", "transfer/illumination.json");
    summary.addOutput("transfer: render from the photo's camera", "transfer/renders/estimated_view.png");
    summary.addOutput("transfer: render from a novel view", "transfer/renders/novel_view.png");
    summary.addOutput("transfer: summary", "transfer/summary.json");
  }
  {
    ScopedStage stage(summary, "propagate");
    const io::Mesh wide = variant(shape, 1.25f, 0.0f, 0.9f, {});
    const io::Mesh tall = variant(shape, 0.9f, 0.4f, 1.15f, {"frame", "seat_cushion"});
    ensureDirectory(out / "collection");
    io::writeMesh(out / "collection" / "wide.obj", wide);
    io::writeMesh(out / "collection" / "tapered.obj", tall);
    transfer::TransferOutput from = transfer::loadTransferOutput(out / "transfer");
    from.dir = final_out / "transfer";  // where propagate's summary will find it once the demo is committed
    transfer::PropagateOptions po;
    po.seed = seed;
    const nlohmann::json j = transfer::runPropagate(
        ctx, from, {{"wide", "collection/wide.obj", &wide}, {"tapered", "collection/tapered.obj", &tall}}, po,
        out / "propagate");
    double worst = 0;
    for (const auto& m : j["meshes"]) {
      const std::string name = m["name"].get<std::string>();
      worst = std::max(worst, m["total_ms"].get<double>());
      summary.addOutput("propagate: " + name + " (glTF binary)", "propagate/" + name + "/shape.glb");
      summary.addOutput("propagate: " + name + " render", "propagate/" + name + "/renders/estimated_view.png");
    }
    summary.addQuality("propagate_meshes", double(j["meshes"].size()));
    summary.json()["propagate_max_ms_per_mesh"] = worst;  // a timing: not among the (deterministic) quality figures
    summary.json()["propagate_parts"] = j["meshes"];
  }
}

}  // namespace retex::app
