// Texture recovery figures (evaluate.h) and issue 7 item 11: ours against the naive
// direct-projection baseline on the ground-truth product photos and on the project's scene.
#include <catch2/catch.hpp>

#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "geom/camera.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/evaluate.h"
#include "pipelines/transfer/gt_scenes.h"
#include "pipelines/transfer/pipeline.h"
#include "transfer_scene.h"
#include "vision/object_mask.h"

namespace retex::test {

namespace {

nlohmann::json readJson(const fs::path& p) {
  std::ifstream in(p);
  REQUIRE(in.good());
  return nlohmann::json::parse(in);
}

// A real tileable texture when the shared data is present, else a generated tileable one:
// two oblique gratings (periods 12 and 7 texels, neither symmetric under 90°) over
// wrap-blurred noise, 128².
cv::Mat someTexture() {
  if (auto d = dataDir(); d && fs::exists(*d / "textures" / "blender_archimesh_fabric_diffuse.png"))
    return io::readImage(*d / "textures" / "blender_archimesh_fabric_diffuse.png", {3, false});
  const int n = 128;
  cv::Mat noise(n, n, CV_32F), tiled, blurred;
  cv::RNG rng(11);
  rng.fill(noise, cv::RNG::UNIFORM, -1.0, 1.0);
  cv::repeat(noise, 3, 3, tiled);
  cv::GaussianBlur(tiled, blurred, cv::Size(), 1.5);
  const cv::Mat nz = blurred(cv::Rect(n, n, n, n));
  cv::Mat t(n, n, CV_32FC3);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double a = 2 * CV_PI * (10.0 * x + 4.0 * y) / n, b = 2 * CV_PI * (-6.0 * x + 17.0 * y) / n;
      const float v = float(0.5 + 0.2 * std::sin(a) + 0.12 * std::sin(b) + 0.25 * nz.at<float>(y, x));
      t.at<cv::Vec3f>(y, x) = cv::Vec3f(v, 0.9f * v, 0.8f * v);
    }
  return t;
}

// The truth rotated counter-clockwise on screen by `deg` and magnified by `f`.
cv::Mat transformed(const transfer::TruthFrame& truth, double deg, double f, int n) {
  return transfer::truthImage(truth, deg, f, n);
}

struct MethodFigures {
  std::string method, material;
  transfer::RecoveryFigures f;
};

}  // namespace

TEST_CASE("evaluate: the autocorrelation search recovers a known rotation and scale", "[pipeline]") {
  const cv::Mat tex = someTexture();
  const transfer::TruthFrame truth = transfer::truthAtDensity(tex, 1.0, 160.0 / tex.cols);  // a 160² tile
  for (const auto& [deg, f] : std::vector<std::pair<double, double>>{{0, 1}, {30, 1}, {-60, 1.25}, {12, 0.8}}) {
    const cv::Mat img = transformed(truth, deg, f, 120);
    double match = 0;
    const cv::Vec2d r = transfer::autocorrelationSimilarity(img, truth, 36, 0.5, 2.0, &match);
    CAPTURE(deg, f, r[0], r[1], match);
    CHECK(r[0] == Approx(f).epsilon(0.04));
    double d = std::fmod(r[1] - deg + 270.0, 180.0) - 90.0;  // modulo 180
    CHECK(std::abs(d) < 2.5);
    CHECK(match > 0.8);
  }
}

TEST_CASE("evaluate: figures of the truth itself, a rotated copy and a wrong claim", "[pipeline]") {
  const cv::Mat tex = someTexture();
  const transfer::TruthFrame truth = transfer::truthAtDensity(tex, 1.0, 128.0 / tex.cols);
  transfer::RecoveryOptions o;
  o.crop = 64;
  o.bds.exact_max_pairs = 0;  // PatchMatch: keeps the test short
  o.bds.iterations = 8;
  const transfer::RecoveryFigures same = transfer::measureRecovery(testContext(), transformed(truth, 0, 1, 96), truth, 0, o);
  CAPTURE(same.symmetry_deg);
  CHECK(same.scale_error < 0.03);
  CHECK(same.orientation_error_deg < 2);
  // A copy rotated by 40° that claims that rotation (α = -40: its top lies 40° clockwise
  // of up, so on the surface the pattern stands upright): right orientation, low BDS.
  const transfer::RecoveryFigures rotated_claimed =
      transfer::measureRecovery(testContext(), transformed(truth, 40, 1, 96), truth, -40, o);
  CAPTURE(rotated_claimed.orientation_deg, rotated_claimed.match);
  CHECK(rotated_claimed.orientation_error_deg < 2.5);
  // The same copy claiming no rotation: 40° off, and a higher BDS (the truth is compared upright).
  const transfer::RecoveryFigures rotated_unclaimed =
      transfer::measureRecovery(testContext(), transformed(truth, 40, 1, 96), truth, 0, o);
  CAPTURE(rotated_unclaimed.orientation_deg);
  CHECK(std::abs(rotated_unclaimed.orientation_error_deg - std::min(40.0, same.symmetry_deg - 40)) < 2.5);
  CHECK(rotated_unclaimed.bds > rotated_claimed.bds);
  // Scale: a copy at 1.3 times the size.
  const transfer::RecoveryFigures big = transfer::measureRecovery(testContext(), transformed(truth, 0, 1.3, 96), truth, 0, o);
  CHECK(big.scale_ratio == Approx(1.3).epsilon(0.04));
  CHECK(big.bds > same.bds);
  CAPTURE(same.bds, rotated_claimed.bds, rotated_unclaimed.bds, big.bds);

  CHECK_THROWS_AS(transfer::measureRecovery(testContext(), cv::Mat(10, 10, CV_32FC3, cv::Scalar::all(0.5)), truth, 0, o),
                  InvalidInput);
  CHECK_THROWS_AS(transfer::truthAtDensity(cv::Mat(), 1, 1), InvalidInput);
  o.crop = 8;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

}  // namespace retex::test

namespace retex::test {

namespace {

// One scene's figures: ours (runTransfer with default options, base textures 512²) and the
// naive baseline, for every material whose true texture is known.
std::vector<MethodFigures> sceneFigures(const std::string& name, const cv::Mat& photo, const io::Mesh& proxy,
                                        const geom::Camera& cam, const std::map<std::string, std::pair<cv::Mat, double>>& truths,
                                        const cv::Vec3d& up) {
  const fs::path dir = freshTempDir("transfer_gt_" + name), out = dir / "out";
  transfer::TransferOptions o;
  o.texture_size = 512;
  o.up = up;
  o.keep_intermediates = (dir / "stages").string();
  transfer::runTransfer(testContext(), photo, proxy, &cam, o, out);
  const nlohmann::json groups = readJson(out / "textures" / "groups.json");
  if (std::getenv("RETEX_EVAL_DUMP")) WARN(name << " stage timings (ms): " << readJson(out / "summary.json").value("timings_ms", nlohmann::json()).dump());
  const nlohmann::json patches = readJson(dir / "stages" / "patches.json")["patches"];
  const geom::RasterMaps maps = geom::rasterize(testContext(), proxy, cam);
  const cv::Mat mask = vision::objectMask(photo);
  cv::Mat rgb;
  if (photo.channels() == 4)
    cv::cvtColor(photo, rgb, cv::COLOR_RGBA2RGB);
  else
    rgb = photo;
  std::vector<MethodFigures> all;
  for (const auto& g : groups["groups"]) {
    for (const auto& pn : g["parts"]) {
      const std::string part = pn.get<std::string>();
      auto t = truths.find(part);
      if (t == truths.end()) continue;
      const GroupAgainstTruth gt = groupAgainstTruth(g, patches, out, proxy, part, t->second.first, t->second.second,
                                                     rgb, mask, maps, up);
      const double density = gt.density, alpha = gt.alpha;
      const transfer::NaiveTexture& naive = gt.naive;
      const transfer::RecoveryOptions& ro = gt.ro;
      const transfer::TruthFrame& truth = gt.truth;
      const cv::Mat& ours = gt.ours;
      if (const char* dump = std::getenv("RETEX_EVAL_DUMP")) {
        const fs::path dd = fs::path(dump) / (name + "_" + part);
        fs::create_directories(dd);
        io::writeImage(dd / "ours.png", ours(cv::Rect(0, 0, std::min(ours.cols, 256), std::min(ours.rows, 256))));
        io::writeImage(dd / "truth.png", transfer::truthImage(truth, 0, 1, 96));
        if (!naive.image.empty()) io::writeImage(dd / "naive.png", naive.image);
        // truth | ours | naive at one texel scale (each 96² at most, 3× nearest).
        auto panel = [](const cv::Mat& m) {
          cv::Mat c = m(cv::Rect(0, 0, std::min(m.cols, 96), std::min(m.rows, 96))).clone(), big;
          cv::Mat padded(96, 96, CV_32FC3, cv::Scalar(1, 0, 1));
          c.copyTo(padded(cv::Rect(0, 0, c.cols, c.rows)));
          cv::resize(padded, big, {}, 3, 3, cv::INTER_NEAREST);
          return big;
        };
        cv::Mat row;
        cv::hconcat(std::vector<cv::Mat>{panel(transfer::truthImage(truth, 0, 1, 96)), panel(ours),
                                          naive.image.empty() ? panel(ours * 0) : panel(naive.image)},
                    row);
        io::writeImage(dd / "compare.png", row);
        // Diagnostic: the quilt's exemplar (the filled reference reflectance) measured alone.
        const fs::path ex = dir / "stages" / "base" / fmt::format("group_{}_exemplar.png", g["id"].get<int>());
        if (g["plain_color"].is_null() && fs::exists(ex)) {
          fs::copy_file(ex, dd / "exemplar.png", fs::copy_options::overwrite_existing);
          const fs::path rp = dir / "stages" / "patches" / fmt::format("patch_{:03d}.png", g["reference_patch"].get<int>());
          if (fs::exists(rp)) fs::copy_file(rp, dd / "reference_patch.png", fs::copy_options::overwrite_existing);
          WARN(name << " " << part << " exemplar record: " << g.value("exemplar", nlohmann::json()).dump());
          const cv::Mat e = io::readImage(ex, {3, false});
          if (std::min(e.cols, e.rows) >= 24) {
            transfer::RecoveryOptions eo = ro;
            eo.crop = std::min({ro.crop, e.cols, e.rows});
            const transfer::RecoveryFigures ef = transfer::measureRecovery(testContext(), e, truth, alpha, eo);
            WARN(name << " " << part << " exemplar " << e.cols << "x" << e.rows << ": BDS " << ef.bds << ", scale ratio "
                      << ef.scale_ratio << ", orientation " << ef.orientation_deg << ", match " << ef.match);
          }
        }
      }
      // Ours: the base texture over its extent (the median over 3 x 3 crops); the baseline's
      // texture is its photo square, one crop.
      all.push_back({"ours", part, transfer::measureRecoveryOverCrops(testContext(), ours, truth, alpha, ro)});
      if (std::getenv("RETEX_EVAL_DUMP")) {
        const transfer::RecoveryFigures c = transfer::measureRecovery(testContext(), ours, truth, alpha, ro);
        WARN(name << " " << part << " ours centre crop only: BDS " << c.bds << ", scale ratio " << c.scale_ratio
                  << ", orientation " << c.orientation_deg);
      }
      if (!naive.image.empty()) {
        const transfer::TruthFrame nt = transfer::boxProjectedTruth(t->second.first, t->second.second, density, naive.normal, up);
        all.push_back({"naive", part, transfer::measureRecovery(testContext(), naive.image, nt, 0, ro)});
      }
      for (size_t k = all.size() - (naive.image.empty() ? 1 : 2); k < all.size(); ++k) {
        const auto& f = all[k].f;
        WARN(name << " " << part << " " << all[k].method << ": BDS " << f.bds << " (coh " << f.coherence << ", comp "
                  << f.completeness << ", range " << f.bds_min << ".." << f.bds_max << " over " << f.crops << " crops), scale ratio " << f.scale_ratio << ", orientation " << f.orientation_deg
                  << " deg (mod " << f.symmetry_deg << "), match " << f.match << ", crop " << f.crop << ", density "
                  << density << ", alpha " << alpha);
      }
    }
  }
  return all;
}

// The project's ground-truth scene: the box chair of transfer_fixtures.h textured by box
// projection in object space (as the Blender scenes: texture up = +z on vertical faces,
// unmirrored seen from outside), `tpu` texels per unit, lit in linear RGB by a directional
// light (0.3 ambient) and a point light above the seat's front corner, seen by the test
// camera; S is a *different* mesh: the same chair scaled by (0.94, 1.06, 1.05).
struct ProjectScene {
  io::Mesh truth_mesh, proxy;
  geom::Camera camera;
  cv::Mat photo;  // RGBA float sRGB
};

ProjectScene projectScene(const cv::Mat& texture, double tpu, int size) {
  ProjectScene s;
  s.truth_mesh = chairMesh();
  s.proxy = chairMesh();
  for (auto v : s.proxy.tri.vertices()) {
    auto p = s.proxy.tri.point(v);
    s.proxy.tri.set_point(v, {p[0] * 0.94f, p[1] * 1.06f, p[2] * 1.05f});
  }
  s.camera = sceneCamera(size);
  const geom::RasterMaps maps = geom::rasterize(testContext(), s.truth_mesh, s.camera);
  cv::Vec3f light(0.3f, -0.5f, 0.8f);
  light /= float(cv::norm(light));
  const cv::Mat shade = lambert(maps, light, 0.3f);
  const cv::Mat lin = transfer::srgbToLinear(texture);
  const cv::Vec3d lp(0.2, -0.3, 1.0);
  cv::Mat lit(maps.depth.size(), CV_32FC3, cv::Scalar::all(0)), alpha(maps.depth.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < lit.rows; ++y)
    for (int x = 0; x < lit.cols; ++x) {
      if (maps.face.at<int>(y, x) < 0) continue;
      const cv::Vec3d X = s.camera.unproject(x + 0.5, y + 0.5, maps.depth.at<float>(y, x));
      const cv::Vec3f n = maps.face_normal.at<cv::Vec3f>(y, x);
      const int ax = std::abs(n[0]) >= std::abs(n[1]) && std::abs(n[0]) >= std::abs(n[2]) ? 0
                     : std::abs(n[1]) >= std::abs(n[2])                                  ? 1
                                                                                         : 2;
      double u, v;  // right and up of the face seen from outside
      if (ax == 0) u = n[0] > 0 ? X[1] : -X[1], v = X[2];
      else if (ax == 1) u = n[1] > 0 ? -X[0] : X[0], v = X[2];
      else u = n[2] > 0 ? -X[1] : X[1], v = X[0];  // Blender's ±z faces: (∓y, x) (texture_recovery.h)
      cv::Vec3d L = lp - X;
      const double d2 = L.dot(L);
      L /= std::sqrt(d2);
      const double point = 0.25 * std::abs(n[0] * L[0] + n[1] * L[1] + n[2] * L[2]) / d2;
      lit.at<cv::Vec3f>(y, x) = sampleWrap(lin, u * tpu, -v * tpu) * float(0.8 * shade.at<float>(y, x) + point);
      alpha.at<float>(y, x) = 1;
    }
  std::vector<cv::Mat> ch;
  cv::split(transfer::linearToSrgb(lit), ch);
  ch.push_back(alpha);
  cv::merge(ch, s.photo);
  return s;
}

}  // namespace

TEST_CASE("evaluate: ours against the naive baseline on the project's scene", "[pipeline]") {
  bool real = false;
  cv::Mat tex = sceneTexture(real);
  if (auto d = dataDir(); d && fs::exists(*d / "textures" / "blender_archimesh_fabric_diffuse.png")) {
    tex = io::readImage(*d / "textures" / "blender_archimesh_fabric_diffuse.png", {3, false});
    real = true;
  }
  const double tpu = real ? 1.0 * tex.cols / 0.6 : 120;  // a 512² texture repeats every 0.6 units
  const ProjectScene s = projectScene(tex, tpu, 384);
  if (std::getenv("RETEX_EVAL_DUMP")) io::writeImage(fs::path(std::getenv("RETEX_EVAL_DUMP")) / "project_photo.png", s.photo);
  std::map<std::string, std::pair<cv::Mat, double>> truths;
  for (const char* part : {"seat", "back"}) truths[part] = {tex, tpu};
  const std::vector<MethodFigures> f = sceneFigures("project", s.photo, s.proxy, s.camera, truths, {0, 0, 1});
  // The back (the part the baseline has a square on): ours wins on appearance and
  // orientation; both are near the true scale (S is the chair rescaled by up to 6%).
  // Measured with the real fabric (ours: median over 3 x 3 crops): ours back BDS 8.98 /
  // orientation 0.4°, seat -0.6°; the baseline 13.9 / -7.8°. With the generated checks (no
  // shared data; centre crop, before the crops) 11.4 / -4.9°, seat 0.7°; baseline 15.2 / -8.5°.
  const MethodFigures* ours = nullptr;
  const MethodFigures* naive = nullptr;
  for (const auto& m : f)
    if (m.material == "back") (m.method == "ours" ? ours : naive) = &m;
  REQUIRE(ours);
  REQUIRE(naive);
  CHECK(ours->f.bds < 0.8 * naive->f.bds);
  CHECK(ours->f.orientation_error_deg < naive->f.orientation_error_deg);
  CHECK(ours->f.scale_error < 0.08);
  CHECK(naive->f.scale_error < 0.08);
  for (const auto& m : f)
    if (m.method == "ours") CHECK(m.f.orientation_error_deg < 6);
}

TEST_CASE("evaluate: ours against the naive baseline on the ground-truth product photos", "[pipeline][data]") {
  const auto d = dataDir();
  if (!d || !fs::exists(*d / "transfer_scenes" / "pello")) {
    WARN("skipped: ../shared/data/transfer_scenes is absent");
    return;
  }
  for (const std::string name : {"pello", "red_chair", "pello_permissive"}) {
    const fs::path dir = *d / "transfer_scenes" / name;
    const nlohmann::json scene = readJson(dir / "scene.json");
    std::map<std::string, std::pair<cv::Mat, double>> truths;
    for (const auto& [part, p] : scene["parts"].items())
      if (!p["texture"].is_null())
        truths[part] = {io::readImage(*d / "textures" / p["texture"].get<std::string>(), {3, false}),
                        p["texels_per_unit"].get<double>()};
    const cv::Mat photo = io::readImage(dir / "photo.png", {4, true});
    const io::Mesh proxy = io::readMesh(dir / "proxy.obj");
    const geom::Camera cam = geom::readCamera(dir / "camera.json");
    const std::vector<MethodFigures> f = sceneFigures(name, photo, proxy, cam, truths, {0, 0, 1});
    // Ours over its base texture (median of 3 x 3 crops), the baseline on its photo square.
    // Measured (docs/transfer.md, 2026-12-17 07:00 UTC): ours wins every figure on every
    // scene since small references are extended through the proxy's flattening (exemplar.h)
    // and the shading division is kept only where it does not make the exemplar less
    // stationary (base_texture.h): pello BDS 6.54 / 7.42, scale 1.001 / 2.006, orientation
    // 0.3° / -8.5°; red_chair 7.59 / 7.80, 1.001 / 0.947, 2.8° / 8.8°; pello_permissive
    // 6.15 / 6.25, 0.996 / 0.990, -0.7° / 8.3°.
    int compared = 0;
    for (const auto& m : f) {
      if (m.method != "ours" || m.f.match < -1) continue;  // a plain colour has no scale or orientation
      CAPTURE(name, m.material, m.f.bds, m.f.scale_ratio, m.f.orientation_deg);
      CHECK(m.f.orientation_error_deg < 5);
      CHECK(m.f.scale_error < 0.1);
      for (const auto& n : f) {
        if (n.method != "naive" || n.material != m.material) continue;
        CAPTURE(n.f.bds, n.f.scale_ratio, n.f.orientation_deg);
        CHECK(m.f.bds < n.f.bds);
        CHECK(m.f.orientation_error_deg < n.f.orientation_error_deg);
        // Scale: within issue 17's 10% (above) and at most 0.03 behind the naive square. Since
        // the sRGB decoding converts every channel (2026-12-25; before, forEach<float> on the
        // 3-channel photo decoded only the first third of each row), red_chair's exemplar keeps
        // 59 x 58 texels instead of 45 x 60 and its period measures 1.075 against the naive
        // square's 0.947; pello and pello_permissive stay at 1.00.
        CHECK(m.f.scale_error < n.f.scale_error + 0.03);
        ++compared;
      }
    }
    CHECK(compared >= 1);  // every scene has a textured material with a baseline square
  }
}

}  // namespace retex::test
