// Colorization (lib/pipelines/colorize, issue 23): the two view descriptors on the known
// cameras of the ground-truth scenes, the L1 flattening's shading against the scenes' true
// shading, and the whole pipeline's stage timings (a 1-Mpx image onto a 50k-triangle mesh).
#include <chrono>
#include <cstdlib>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "bench.h"
#include "geom/camera.h"
#include <cmath>
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "vision/view.h"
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


// CIEDE2000 (Sharma et al. 2005) between two CIELab colours.
double ciede2000(const cv::Vec3d& a, const cv::Vec3d& b) {
  const double kPi = CV_PI, deg = kPi / 180.0;
  const double C1 = std::hypot(a[1], a[2]), C2 = std::hypot(b[1], b[2]), Cm = (C1 + C2) / 2;
  const double G = 0.5 * (1 - std::sqrt(std::pow(Cm, 7) / (std::pow(Cm, 7) + std::pow(25.0, 7))));
  const double a1 = (1 + G) * a[1], a2 = (1 + G) * b[1];
  const double C1p = std::hypot(a1, a[2]), C2p = std::hypot(a2, b[2]);
  auto hue = [&](double x, double y) {
    if (x == 0 && y == 0) return 0.0;
    double h = std::atan2(y, x) / deg;
    return h < 0 ? h + 360 : h;
  };
  const double h1 = hue(a1, a[2]), h2 = hue(a2, b[2]);
  const double dL = b[0] - a[0], dC = C2p - C1p;
  double dh = 0;
  if (C1p * C2p != 0) dh = std::abs(h2 - h1) <= 180 ? h2 - h1 : (h2 - h1 > 180 ? h2 - h1 - 360 : h2 - h1 + 360);
  const double dH = 2 * std::sqrt(C1p * C2p) * std::sin(dh / 2 * deg);
  const double Lm = (a[0] + b[0]) / 2, Cmp = (C1p + C2p) / 2;
  double hm = h1 + h2;
  if (C1p * C2p != 0) hm = std::abs(h1 - h2) <= 180 ? (h1 + h2) / 2 : (h1 + h2 < 360 ? (h1 + h2 + 360) / 2 : (h1 + h2 - 360) / 2);
  const double T = 1 - 0.17 * std::cos((hm - 30) * deg) + 0.24 * std::cos(2 * hm * deg) + 0.32 * std::cos((3 * hm + 6) * deg) -
                   0.20 * std::cos((4 * hm - 63) * deg);
  const double dTheta = 30 * std::exp(-std::pow((hm - 275) / 25, 2));
  const double Rc = 2 * std::sqrt(std::pow(Cmp, 7) / (std::pow(Cmp, 7) + std::pow(25.0, 7)));
  const double Sl = 1 + 0.015 * (Lm - 50) * (Lm - 50) / std::sqrt(20 + (Lm - 50) * (Lm - 50));
  const double Sc = 1 + 0.045 * Cmp, Sh = 1 + 0.015 * Cmp * T;
  const double Rt = -std::sin(2 * dTheta * deg) * Rc;
  return std::sqrt(std::pow(dL / Sl, 2) + std::pow(dC / Sc, 2) + std::pow(dH / Sh, 2) + Rt * (dC / Sc) * (dH / Sh));
}

double toLinear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }
double toSrgb(double c) { c = std::clamp(c, 0.0, 1.0); return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055; }
cv::Vec3d labOf(const cv::Vec3d& srgb) {
  cv::Mat m(1, 1, CV_32FC3, cv::Scalar(srgb[0], srgb[1], srgb[2])), lab;
  cv::cvtColor(m, lab, cv::COLOR_RGB2Lab);
  const cv::Vec3f v = lab.at<cv::Vec3f>(0, 0);
  return {v[0], v[1], v[2]};
}

// Per part: the linear mean colour of the atlas texels of its faces.
std::vector<cv::Vec3d> partMeans(const colorize::Projection& p, int parts) {
  std::vector<cv::Vec3d> sum(static_cast<size_t>(parts), cv::Vec3d(0, 0, 0));
  std::vector<double> n(static_cast<size_t>(parts), 0);
  std::vector<int> part_of;
  for (auto f : p.uv_mesh.tri.faces()) part_of.push_back(p.uv_mesh.partOf(f));
  for (int y = 0; y < p.texture.rows; ++y)
    for (int x = 0; x < p.texture.cols; ++x) {
      const int f = p.texel_face.at<int>(y, x);
      if (f < 0) continue;
      const cv::Vec3f c = p.texture.at<cv::Vec3f>(y, x);
      const size_t k = size_t(part_of[size_t(f)]);
      sum[k] += cv::Vec3d(toLinear(c[0]), toLinear(c[1]), toLinear(c[2]));
      n[k] += 1;
    }
  for (size_t k = 0; k < sum.size(); ++k)
    if (n[k] > 0) sum[k] /= n[k];
  return sum;
}

}  // namespace

std::vector<Case> colorizeCases() {
  std::vector<Case> cases;
  // Item 2: silhouette + edge HOG against the paper's Lambert-shaded renders.
  cases.push_back({"colorize_view_descriptor", [](cl::Context& ctx, int, const BenchConfig&) {
                     nlohmann::json j;
                     j["name"] = "colorize_view_descriptor";
                     for (const Scene& s : scenes())
                       for (auto d : {vision::ViewDescriptor::silhouette_edges, vision::ViewDescriptor::lambert}) {
                         vision::ViewEstimationOptions o;
                         o.descriptor = d;
                         const auto t0 = std::chrono::steady_clock::now();
                         const vision::ViewEstimate e = vision::estimateView(ctx, s.proxy, s.mask, s.photo, o);
                         const double ms =
                             std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
                         const std::string key = d == vision::ViewDescriptor::lambert ? "lambert" : "silhouette_edges";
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
                         const cv::Mat t = io::readImage(data / "textures" / sj["parts"][name]["texture"].get<std::string>(), {.channels = 3});
                         cv::Vec3d m(0, 0, 0);
                         for (int y = 0; y < t.rows; ++y)
                           for (int x = 0; x < t.cols; ++x) {
                             const cv::Vec3f c = t.at<cv::Vec3f>(y, x);
                             m += cv::Vec3d(toLinear(c[0]), toLinear(c[1]), toLinear(c[2]));
                           }
                         truth[size_t(p)] = m / double(t.total());
                       }
                       colorize::ColorizeOptions o;
                       o.views.synthesis_size = 256;
                       o.projection.atlas_size = 512;
                       const colorize::ColorizeResult r = colorize::colorizeShape(ctx, s.photo, s.mask, s.proxy, &s.truth, o);
                       const colorize::Projection naive =
                           colorize::naiveProjection(ctx, s.proxy, s.photo, s.truth, o.up, o.projection);
                       auto score = [&](const std::vector<cv::Vec3d>& rec) {
                         double st = 0, sr = 0;
                         for (int p = 0; p < P; ++p)
                           if (truth[size_t(p)][0] >= 0) st += cv::sum(truth[size_t(p)])[0], sr += cv::sum(rec[size_t(p)])[0];
                         const double g = sr > 0 ? st / sr : 1;
                         nlohmann::json out;
                         for (int p = 0; p < P; ++p) {
                           if (truth[size_t(p)][0] < 0) continue;
                           const cv::Vec3d a = rec[size_t(p)] * g, t = truth[size_t(p)];
                           out[s.proxy.part_names[size_t(p)]] =
                               ciede2000(labOf({toSrgb(a[0]), toSrgb(a[1]), toSrgb(a[2])}), labOf({toSrgb(t[0]), toSrgb(t[1]), toSrgb(t[2])}));
                         }
                         return out;
                       };
                       j[s.name] = {{"colorize_de00", score(partMeans(r.projection, P))},
                                    {"naive_de00", score(partMeans(naive, P))},
                                    {"part_label_agreement", r.correspondence.label_agreement}};
                     }
                     return j;
                   }});
  return cases;
}

}  // namespace retex::bench
