// Benchmarks for lib/pipelines/transfer (host stages, no kernels): the pruned patch
// registration of n synthetic rectified patches ("kernel_ms" = registerPatches with the
// descriptor-vote pruning; "twin_ms" = all n(n-1)/2 pairs, extrapolated from timing
// min(60, all) unpruned pairs), and view estimation (lib/vision) of an n x n photo of the
// test chair (60 views + refinement + fit; no twin).
#include <chrono>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "bench.h"
#include "pipelines/transfer/pipeline.h"
#include "pipelines/transfer/propagate.h"
#include "pipelines/transfer/register.h"
#include "pipelines/transfer/transfer_fixtures.h"  // tests/pipelines/transfer
#include "core/fs.h"
#include "geom/views.h"
#include "vision/view.h"

namespace retex::bench {

namespace {

double wallMs(const std::function<void()>& fn) {
  const auto a = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
}

// Four procedural "materials" (blurred noise at different scales and tints), 64x64 crops
// rotated at random: a patch set like stage 2's output at the paper's minimum patch size.
std::vector<transfer::PreparedPatch> syntheticPatches(int n) {
  std::vector<cv::Mat> materials;
  for (int m = 0; m < 4; ++m) {
    cv::Mat noise(512, 512, CV_32FC3);
    cv::RNG rng(100 + m);
    rng.fill(noise, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::GaussianBlur(noise, noise, cv::Size(), 1.0 + m);
    cv::normalize(noise, noise, 0.1, 0.9, cv::NORM_MINMAX);
    materials.push_back(noise);
  }
  cv::RNG rng(7);
  std::vector<transfer::PreparedPatch> out;
  const cv::Mat mask(64, 64, CV_8UC1, cv::Scalar(255));
  for (int i = 0; i < n; ++i) {
    const double a = rng.uniform(0.0, 2 * CV_PI);
    const cv::Point2d at(rng.uniform(150.0, 362.0), rng.uniform(150.0, 362.0));
    const double c = std::cos(a), s = std::sin(a), h = 31.5;
    const cv::Matx23d M(c, -s, at.x - (c * h - s * h), s, c, at.y - (s * h + c * h));
    cv::Mat crop;
    cv::warpAffine(materials[size_t(i % 4)], crop, M, cv::Size(64, 64), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP);
    out.push_back(transfer::preparePatch(crop, mask));
  }
  return out;
}

// The test chair (transfer_fixtures.h chairBoxes: seat, back, four legs) with every box side
// an n x n grid of quads (72 n^2 triangles in all): the same surface, as many triangles as a
// scanned or modelled product mesh. `scale` stretches the chair per axis (the collection's
// other members).
io::Mesh gridChair(int n, cv::Vec3f scale = {1, 1, 1}) {
  std::vector<test::Box> boxes = test::chairBoxes();
  for (test::Box& b : boxes)
    for (int k = 0; k < 3; ++k) {
      b.lo[k] *= scale[k];
      b.hi[k] *= scale[k];
    }
  return test::boxesMesh(boxes, {}, n);
}

}  // namespace

std::vector<Case> transferCases() {
  std::vector<Case> cases;
  cases.push_back({"transfer_register_patches", [](cl::Context& ctx, int n, const BenchConfig&) {
                     const std::vector<transfer::PreparedPatch> patches = syntheticPatches(n);
                     transfer::RegistrationGraph g;
                     const double pruned = wallMs([&] { g = transfer::registerPatches(patches); });
                     const int all = n * (n - 1) / 2, sample = std::min(60, all);
                     int done = 0;
                     const double sampled = wallMs([&] {
                       for (int i = 0; i < n && done < sample; ++i)
                         for (int j = i + 1; j < n && done < sample; ++j, ++done)
                           (void)transfer::registerPair(patches[size_t(i)], patches[size_t(j)]);
                     });
                     const double all_pairs = sample > 0 ? sampled / sample * all : 0.0;
                     auto j = record("transfer_register_patches", n, 1, 3, ctx, pruned, all_pairs, 0, 0);
                     j["kernel"] = "registerPatches (vote-pruned, cv::parallel_for_)";
                     j["twin"] = "all pairs, serial, extrapolated from " + std::to_string(sample) + " pairs";
                     j["patches"] = n;
                     j["candidate_pairs"] = g.candidate_pairs;
                     j["tried_pairs"] = g.tried_pairs;
                     j["successes"] = g.successes;
                     int cross = 0;  // successes between patches of different materials (i % 4)
                     for (const auto& r : g.pairs) cross += r.success && r.a % 4 != r.b % 4;
                     j["cross_material_successes"] = cross;
                     return j;
                   }});
  cases.push_back({"transfer_view_estimation", [](cl::Context& ctx, int n, const BenchConfig&) {
                     const io::Mesh chair = test::chairMesh();
                     geom::ViewOptions vo;
                     vo.width = vo.height = n;
                     vo.up = {0, 0, 1};
                     const geom::Camera truth =
                         test::orbit(geom::viewCamera(chair, 7, vo), geom::boundingSphere(chair).center, 1, 9.0);
                     const geom::RasterMaps maps = geom::rasterize(ctx, chair, truth);
                     const cv::Mat mask = maps.face >= 0;
                     cv::Mat photo;
                     cv::cvtColor(test::lambert(maps, cv::Vec3f(0, 0, 1)), photo, cv::COLOR_GRAY2RGB);
                     vision::ViewEstimate e;
                     const double ms = wallMs([&] { e = vision::estimateView(ctx, chair, mask, photo); });
                     auto j = record("transfer_view_estimation", n, n, 3, ctx, ms, 0, 0, 0);
                     j["kernel"] = "estimateView (rasterizer renders + HOG on the host)";
                     j["rotation_error_degrees"] = vision::rotationErrorDegrees(e.camera, truth);
                     j["silhouette_iou"] = e.silhouette_iou;
                     return j;
                   }});
  // Item 12's performance target: the whole transfer of an n x n photo onto a ~50k-triangle
  // mesh (< 60 s for 1 Mpx) and the propagation to two other meshes of the collection (< 5 s
  // per mesh), default options (2048^2 base textures), the photo's camera given. The photo:
  // the woven chair rendered by the rasterizer, Lambert light + ambient (as in the tests).
  cases.push_back({"transfer_whole", [](cl::Context& ctx, int n, const BenchConfig&) {
                     const io::Mesh S = gridChair(27);  // 52 488 triangles
                     const geom::Camera cam = test::sceneCamera(n);
                     const geom::RasterMaps maps = geom::rasterize(ctx, S, cam);
                     cv::Vec3f light(0.3f, -0.5f, 0.8f);
                     light /= float(cv::norm(light));
                     const cv::Mat photo =
                         test::shadedPhoto(maps, test::weaveTexture(), 120, test::lambert(maps, light, 0.3f));
                     const fs::path root = fs::temp_directory_path() / fmt::format("retex-bench-transfer-{}", n);
                     fs::remove_all(root);
                     transfer::TransferOptions to;
                     transfer::TransferResult tr;
                     const double transfer_ms =
                         wallMs([&] { tr = transfer::runTransfer(ctx, photo, S, &cam, to, root / "transfer"); });
                     const io::Mesh wide = gridChair(27, {1.25f, 1.0f, 0.9f}), tall = gridChair(27, {0.9f, 1.1f, 1.2f});
                     const transfer::TransferOutput from = transfer::loadTransferOutput(root / "transfer");
                     const std::vector<transfer::NamedMesh> ms{{"wide", "generated", &wide}, {"tall", "generated", &tall}};
                     const double propagate_ms =
                         wallMs([&] { (void)transfer::runPropagate(ctx, from, ms, {}, root / "propagate"); });
                     auto j = record("transfer_whole", n, n, 4, ctx, transfer_ms, 0, 0, 0);
                     j["kernel"] = "runTransfer (known camera, 2048^2 base textures) + runPropagate to 2 meshes";
                     j["triangles"] = S.tri.n_faces();
                     j["photo_pixels"] = n * n;
                     j["patches"] = tr.patches;
                     j["groups"] = tr.groups;
                     j["registrations"] = tr.registrations;
                     j["propagate_ms_per_mesh"] = propagate_ms / double(ms.size());
                     if (tr.summary.contains("timings_ms")) j["stage_ms"] = tr.summary["timings_ms"];
                     fs::remove_all(root);
                     return j;
                   }});
  return cases;
}

}  // namespace retex::bench
