#pragma once
// The ground-truth transfer scenes (Blender product photos with known textures, lights and
// shading; ../shared/tools/render_gt.py): the three of ../shared/data/transfer_scenes and
// the ones this repository rendered itself under tests/data/transfer_scenes (issue 17,
// item 1; make_scenes.sh there says how). Loaded with their true mesh, proxy, camera, true
// linear shading and true textures (the textures and true meshes live in ../shared/data).
// Shared by the transfer's and the colorization's scene tests (moved here from
// tests/pipelines/transfer/gt_scenes.h by issue 23).
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "geom/camera.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh.h"
#include "io/mesh_io.h"
#include "support/test_support.h"

namespace retex::test {

struct GtScene {
  std::string name;
  fs::path dir;
  bool holdout = false;           // kept out of every tuning decision (reported separately)
  bool shared = false;            // one of ../shared/data/transfer_scenes
  bool has_truth_data = false;    // the true textures and mesh were found in ../shared/data
  nlohmann::json json;            // scene.json
  cv::Mat photo;                  // CV_32FC4 sRGB RGBA
  cv::Mat mask;                   // CV_8UC1 alpha > 0.5
  cv::Mat true_shading;           // CV_32FC1 linear luminance of shading.exr (white albedo 0.8)
  io::Mesh proxy, truth_mesh;     // S, and the mesh the photo was rendered from
  geom::Camera camera;
  // Per true part name: its texture (CV_32FC3 sRGB) and texels per unit; parts without a
  // texture are absent. material_of: part name (of the true mesh) -> material key (the
  // texture file name, or "plain:<part>" for an untextured part).
  std::map<std::string, std::pair<cv::Mat, double>> truths;
  std::map<std::string, std::string> material_of;
  // Proxy part name -> true part name (identity unless the proxy is another mesh).
  std::map<std::string, std::string> proxy_to_true;
};

// The scene folders: shared ones first (when ../shared/data has them), then the repo's.
inline std::vector<fs::path> gtSceneDirs() {
  std::vector<fs::path> out;
  if (auto d = dataDir())
    for (const char* n : {"pello", "red_chair", "pello_permissive"})
      if (fs::exists(*d / "transfer_scenes" / n / "scene.json")) out.push_back(*d / "transfer_scenes" / n);
  std::vector<fs::path> own;
  const fs::path root = sourceDir() / "tests" / "data" / "transfer_scenes";
  if (fs::exists(root))
    for (const auto& e : fs::directory_iterator(root))
      if (e.is_directory() && fs::exists(e.path() / "scene.json")) own.push_back(e.path());
  std::sort(own.begin(), own.end());
  out.insert(out.end(), own.begin(), own.end());
  return out;
}

// Finds a mesh of ../shared/data/meshes by file name.
inline std::optional<fs::path> sharedMesh(const std::string& file) {
  auto d = dataDir();
  if (!d || !fs::exists(*d / "meshes")) return std::nullopt;
  for (const auto& e : fs::recursive_directory_iterator(*d / "meshes"))
    if (e.path().filename() == file) return e.path();
  return std::nullopt;
}

// Loads a scene; nullopt (with a WARN) when the shared data it needs (textures, the true
// mesh) is absent, unless allow_without_shared (then truths and truth_mesh stay empty and
// has_truth_data is false: the photo, proxy, camera, true shading and materials are the
// repo's own).
inline std::optional<GtScene> loadGtScene(const fs::path& dir, bool allow_without_shared = false) {
  GtScene s;
  s.dir = dir;
  s.name = dir.filename().string();
  s.json = nlohmann::json::parse(readBytes(dir / "scene.json"));
  s.holdout = s.json.value("holdout", false);
  auto d = dataDir();
  s.shared = d && fs::exists(*d / "transfer_scenes") && fs::equivalent(dir.parent_path(), *d / "transfer_scenes");
  if (!d && !allow_without_shared) {
    WARN("SKIPPED scene " << s.name << ": ../shared/data (true textures and meshes) not found");
    return std::nullopt;
  }
  for (const auto& [part, p] : s.json["parts"].items()) {
    if (p["texture"].is_null()) {
      s.material_of[part] = "plain:" + part;
      continue;
    }
    const std::string tex = p["texture"].get<std::string>();
    s.material_of[part] = tex;
    if (d && fs::exists(*d / "textures" / tex))
      s.truths[part] = {io::readImage(*d / "textures" / tex, {3, false}), p["texels_per_unit"].get<double>()};
  }
  const auto tm = sharedMesh(s.json["mesh"].get<std::string>());
  if (!tm && !allow_without_shared) {
    WARN("SKIPPED scene " << s.name << ": true mesh " << s.json["mesh"] << " not found in ../shared/data/meshes");
    return std::nullopt;
  }
  if (tm) s.truth_mesh = io::readMesh(*tm);
  s.has_truth_data = tm.has_value() && !s.truths.empty();
  s.proxy = io::readMesh(dir / "proxy.obj");
  s.camera = geom::readCamera(dir / "camera.json");
  s.photo = io::readImage(dir / "photo.png", {4, true});
  cv::Mat alpha;
  cv::extractChannel(s.photo, alpha, 3);
  s.mask = alpha > 0.5f;
  const io::ExrImage ex = io::readExr(dir / "shading.exr");
  s.true_shading = 0.2126 * ex.channel("R") + 0.7152 * ex.channel("G") + 0.0722 * ex.channel("B");
  for (const std::string& n : s.proxy.part_names) s.proxy_to_true[n] = n;
  if (s.json.contains("proxy_parts"))
    for (const auto& [a, b] : s.json["proxy_parts"].items()) s.proxy_to_true[a] = b.get<std::string>();
  return s;
}

// Pearson correlation of two CV_32FC1 images over `mask` (finite pixels only).
inline double pearsonOver(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.at<uchar>(y, x)) continue;
      const double u = a.at<float>(y, x), v = b.at<float>(y, x);
      if (!std::isfinite(u) || !std::isfinite(v)) continue;
      sa += u, sb += v, saa += u * u, sbb += v * v, sab += u * v, n += 1;
    }
  if (n < 2) return 0;
  const double cov = sab / n - sa / n * sb / n;
  const double va = saa / n - sa * sa / n / n, vb = sbb / n - sb * sb / n / n;
  return va > 0 && vb > 0 ? cov / std::sqrt(va * vb) : 0;
}

}  // namespace retex::test
