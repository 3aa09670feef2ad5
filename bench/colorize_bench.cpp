// Colorization (lib/pipelines/colorize, issue 23): the two view descriptors on the known
// cameras of the ground-truth scenes, the L1 flattening's shading against the scenes' true
// shading, and the whole pipeline's stage timings (a 1-Mpx image onto a 50k-triangle mesh).
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>

#include <opencv2/imgproc.hpp>

#include "bench.h"
#include "geom/camera.h"
#include <cmath>
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "vision/view.h"
#include "pipelines/colorize/evaluate.h"
#include "pipelines/colorize/flatten.h"
#include "pipelines/colorize/pipeline.h"

namespace retex::bench {
namespace {

namespace fs = std::filesystem;

struct Scene {
  std::string name;
  cv::Mat photo, mask;
  io::Mesh proxy;
  geom::Camera truth;
  fs::path dir;
};

std::vector<Scene> scenes() {
  std::vector<Scene> out;
  const char* env = std::getenv("RETEX_DATA_DIR");
  const fs::path data = env ? fs::path(env) : fs::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data";
  if (!fs::is_directory(data / "transfer_scenes")) return out;
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(data / "transfer_scenes"))
    if (fs::exists(e.path() / "camera.json")) dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  for (const fs::path& dir : dirs) {
    Scene s;
    s.name = dir.filename().string();
    s.dir = dir;
    const cv::Mat rgba = io::readImage(dir / "photo.png", {.channels = 4});
    cv::Mat alpha;
    cv::cvtColor(rgba, s.photo, cv::COLOR_RGBA2RGB);
    cv::extractChannel(rgba, alpha, 3);
    s.mask = alpha > 0.5f;
    s.proxy = io::readMesh(dir / "proxy.obj");
    s.truth = geom::readCamera(dir / "camera.json");
    out.push_back(std::move(s));
  }
  return out;
}



// Midpoint subdivision (every triangle into four, one new vertex per edge), parts kept, UVs
// dropped: the way to a 50k-triangle mesh of the scenes' shapes (none of ../shared/data has one
// with a photo and camera).
io::Mesh subdivided(const io::Mesh& m) {
  io::MeshData d;
  d.part_names = m.part_names;
  for (auto v : m.tri.vertices()) d.positions.push_back(m.tri.point(v));
  std::map<std::pair<int, int>, int> mid;
  auto midpoint = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    d.positions.push_back(0.5f * (d.positions[size_t(a)] + d.positions[size_t(b)]));
    return mid[key] = int(d.positions.size()) - 1;
  };
  for (auto f : m.tri.faces()) {
    std::vector<int> v;
    for (auto fv : m.tri.fv_range(f)) v.push_back(fv.idx());
    const int ab = midpoint(v[0], v[1]), bc = midpoint(v[1], v[2]), ca = midpoint(v[2], v[0]);
    const int part = m.partOf(f);
    for (const std::vector<int>& t : {std::vector<int>{v[0], ab, ca}, {ab, v[1], bc}, {ca, bc, v[2]}, {ab, bc, ca}})
      d.addFace(t, part);
  }
  return io::buildMesh(d, {}, "subdivided");
}

}  // namespace

std::vector<Case> colorizeCases() {
  std::vector<Case> cases;
  // Item 2: silhouette + edge HOG against the paper's Lambert-shaded renders.
  cases.push_back({"colorize_view_descriptor", [](cl::Context& ctx, int, const BenchConfig&) {
                     nlohmann::json j;
                     j["name"] = "colorize_view_descriptor";
                     for (const Scene& s : scenes())
                       for (auto d : {vision::ViewDescriptor::silhouette_edges, vision::ViewDescriptor::lambert,
                                      vision::ViewDescriptor::lambert_edges}) {
                         vision::ViewEstimationOptions o;
                         o.descriptor = d;
                         const auto t0 = std::chrono::steady_clock::now();
                         const vision::ViewEstimate e = vision::estimateView(ctx, s.proxy, s.mask, s.photo, o);
                         const double ms =
                             std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
                         const std::string key = d == vision::ViewDescriptor::lambert         ? "lambert"
                                                 : d == vision::ViewDescriptor::lambert_edges ? "lambert_edges"
                                                                                              : "silhouette_edges";
                         j[s.name][key] = {{"rotation_error_deg", vision::rotationErrorDegrees(e.camera, s.truth)},
                                           {"iou", e.silhouette_iou}, {"view", e.view_index}, {"ms", ms}};
                       }
                     return j;
                   }});
  // Item 3: the flattening's shading (luminance / flattened luminance) against shading.exr.
  cases.push_back({"colorize_flatten_shading", [](cl::Context&, int, const BenchConfig&) {
                     nlohmann::json j;
                     j["name"] = "colorize_flatten_shading";
                     for (const Scene& s : scenes()) {
                       const cv::Mat truth = colorize::readShading(s.dir / "shading.exr");
                       const auto t0 = std::chrono::steady_clock::now();
                       const colorize::Flattening f = colorize::flattenImage(s.photo, s.mask, {});
                       const double ms =
                           std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
                       j[s.name] = {{"correlation", colorize::shadingCorrelation(f.shading, truth, s.mask)},
                                    {"correlation_luminance", colorize::shadingCorrelation(f.luminance, truth, s.mask)},
                                    {"ms", ms}};
                     }
                     return j;
                   }});
  // Item 9: the whole chain on the first scene's photo upscaled to ~1 Mpx (its proxy mesh as
  // it is: the face count is in the record), known camera scaled alike; stage timings.
  cases.push_back({"colorize_pipeline", [](cl::Context& ctx, int, const BenchConfig&) {
                     nlohmann::json j;
                     j["name"] = "colorize_pipeline";
                     const std::vector<Scene> all = scenes();
                     if (all.empty()) return j;
                     const Scene& s = all.front();
                     const double f = std::sqrt(1.0e6 / double(s.photo.total()));
                     cv::Mat photo, mask;
                     cv::resize(s.photo, photo, cv::Size(), f, f, cv::INTER_LINEAR);
                     cv::resize(s.mask, mask, photo.size(), 0, 0, cv::INTER_NEAREST);
                     geom::Camera cam = s.truth;
                     cam.width = photo.cols;
                     cam.height = photo.rows;
                     cam.K(0, 0) *= double(photo.cols) / s.photo.cols;
                     cam.K(0, 2) *= double(photo.cols) / s.photo.cols;
                     cam.K(1, 1) *= double(photo.rows) / s.photo.rows;
                     cam.K(1, 2) *= double(photo.rows) / s.photo.rows;
                     colorize::ColorizeOptions o;
                     const colorize::ColorizeResult r = colorize::colorizeShape(ctx, photo, mask, s.proxy, &cam, o);
                     j["scene"] = s.name;
                     j["width"] = photo.cols;
                     j["height"] = photo.rows;
                     j["faces"] = s.proxy.faceCount();
                     j["timings_ms"] = r.summary["timings_ms"];
                     return j;
                   }});
  // Item 9 at the size: the red_chair scene's photo upscaled to ~1 Mpx onto its proxy
  // midpoint-subdivided to >= 50k triangles (known camera scaled alike), default options.
  // With $RETEX_COLORIZE_DENSE_DIR the inputs are written there too (photo.png, mask.png,
  // mesh.obj, camera.json), for timing the whole `retex colorize` process on them.
  cases.push_back({"colorize_pipeline_dense", [](cl::Context& ctx, int, const BenchConfig&) {
                     nlohmann::json j;
                     j["name"] = "colorize_pipeline_dense";
                     const std::vector<Scene> all = scenes();
                     const Scene* sp = nullptr;
                     for (const Scene& s : all)
                       if (s.name == "red_chair") sp = &s;
                     if (!sp) return j;
                     const Scene& s = *sp;
                     io::Mesh mesh = s.proxy;
                     while (mesh.faceCount() < 50000) mesh = subdivided(mesh);
                     const double f = std::sqrt(1.0e6 / double(s.photo.total()));
                     cv::Mat photo, mask;
                     cv::resize(s.photo, photo, cv::Size(), f, f, cv::INTER_LINEAR);
                     cv::resize(s.mask, mask, photo.size(), 0, 0, cv::INTER_NEAREST);
                     geom::Camera cam = s.truth;
                     cam.width = photo.cols;
                     cam.height = photo.rows;
                     cam.K(0, 0) *= double(photo.cols) / s.photo.cols;
                     cam.K(0, 2) *= double(photo.cols) / s.photo.cols;
                     cam.K(1, 1) *= double(photo.rows) / s.photo.rows;
                     cam.K(1, 2) *= double(photo.rows) / s.photo.rows;
                     if (const char* dir = std::getenv("RETEX_COLORIZE_DENSE_DIR")) {
                       fs::create_directories(dir);
                       io::writeImage(fs::path(dir) / "photo.png", photo);
                       io::writeImage(fs::path(dir) / "mask.png", mask);
                       io::writeMesh(fs::path(dir) / "mesh.obj", mesh);
                       geom::writeCamera(fs::path(dir) / "camera.json", cam);
                     }
                     colorize::ColorizeOptions o;
                     const auto t0 = std::chrono::steady_clock::now();
                     const colorize::ColorizeResult r = colorize::colorizeShape(ctx, photo, mask, mesh, &cam, o);
                     j["ms"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
                     j["scene"] = s.name;
                     j["width"] = photo.cols;
                     j["height"] = photo.rows;
                     j["faces"] = mesh.faceCount();
                     j["timings_ms"] = r.summary["timings_ms"];
                     return j;
                   }});
  // Item 8(a), in part: per-part mean-colour CIEDE2000 against the true texture's mean (after
  // one global gain in linear RGB, the illumination scale being ambiguous), colorization vs
  // the naive projection baseline, known cameras, 256² views, 512 atlas.
  cases.push_back({"colorize_gt_colour", [](cl::Context& ctx, int, const BenchConfig&) {
                     nlohmann::json j;
                     j["name"] = "colorize_gt_colour";
                     const char* env = std::getenv("RETEX_DATA_DIR");
                     const fs::path data = env ? fs::path(env) : fs::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data";
                     for (const Scene& s : scenes()) {
                       const nlohmann::json sj = nlohmann::json::parse(std::ifstream(s.dir / "scene.json"));
                       const int P = s.proxy.partCount();
                       std::vector<cv::Vec3d> truth(static_cast<size_t>(P), cv::Vec3d(-1, -1, -1));
                       for (int p = 0; p < P; ++p) {
                         const std::string name = s.proxy.part_names[size_t(p)];
                         if (!sj["parts"].contains(name) || !sj["parts"][name].contains("texture") ||
                             !sj["parts"][name]["texture"].is_string())
                           continue;
                         truth[size_t(p)] = colorize::textureMeanLinear(
                             io::readImage(data / "textures" / sj["parts"][name]["texture"].get<std::string>(), {.channels = 3}));
                       }
                       colorize::ColorizeOptions o;
                       o.views.synthesis_size = 256;
                       o.projection.atlas_size = 512;
                       const colorize::ColorizeResult r = colorize::colorizeShape(ctx, s.photo, s.mask, s.proxy, &s.truth, o);
                       const colorize::Projection naive =
                           colorize::naiveProjection(ctx, s.proxy, s.photo, s.truth, o.up, o.projection);
                       std::vector<char> measured;
                       for (int p = 0; p < P; ++p) measured.push_back(truth[size_t(p)][0] >= 0);
                       auto score = [&](const std::vector<cv::Vec3d>& rec) {
                         const std::vector<double> de = colorize::gainMatchedDe00(rec, truth, measured);
                         nlohmann::json out;
                         for (int p = 0; p < P; ++p)
                           if (measured[size_t(p)]) out[s.proxy.part_names[size_t(p)]] = de[size_t(p)];
                         return out;
                       };
                       j[s.name] = {{"colorize_de00", score(colorize::partMeanColours(r.projection))},
                                    {"naive_de00", score(colorize::partMeanColours(naive))},
                                    {"part_label_agreement", r.correspondence.label_agreement}};
                     }
                     return j;
                   }});
  return cases;
}

}  // namespace retex::bench
