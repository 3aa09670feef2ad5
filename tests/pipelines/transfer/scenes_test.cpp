// The transfer on the ground-truth scenes (issue 17): shared ones and the repo's own.
#include <catch2/catch.hpp>

#include <fstream>
#include <set>
#include <sstream>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "geom/raster.h"
#include "geom/shading.h"
#include "pipelines/transfer/evaluate.h"
#include "pipelines/transfer/pipeline.h"
#include "pipelines/transfer/gt_scenes.h"
#include "support/cl_support.h"

namespace retex::test {

namespace {

// The K basis values at each pixel of `px` (one row per pixel).
Eigen::MatrixXd basisRows(const geom::ShadingBasis& basis, const std::vector<cv::Point>& px) {
  const int K = int(basis.images.size());
  Eigen::MatrixXd B(px.size(), K);
  for (size_t i = 0; i < px.size(); ++i)
    for (int k = 0; k < K; ++k) B(long(i), k) = basis.images[size_t(k)].at<float>(px[i]);
  return B;
}

// `img` (CV_32FC1) at each pixel of `px`.
Eigen::VectorXd valuesAt(const cv::Mat& img, const std::vector<cv::Point>& px) {
  Eigen::VectorXd v(px.size());
  for (size_t i = 0; i < px.size(); ++i) v(long(i)) = img.at<float>(px[i]);
  return v;
}

// The scenes the hidden measuring tests loop over: every ground-truth scene whose shared
// data is present, only $RETEX_SCENE (a name or a comma-separated list) when set, and without the held-out ones unless
// $RETEX_INCLUDE_HOLDOUT is set (they are measured by the asserting [scenes] tests only).
std::vector<GtScene> measuredScenes() {
  const char* only = std::getenv("RETEX_SCENE");
  std::vector<GtScene> out;
  for (const fs::path& dir : gtSceneDirs()) {
    if (only && ("," + std::string(only) + ",").find("," + dir.filename().string() + ",") == std::string::npos) continue;
    auto s = loadGtScene(dir);
    if (!s || (s->holdout && !std::getenv("RETEX_INCLUDE_HOLDOUT"))) continue;
    out.push_back(std::move(*s));
  }
  return out;
}

// Pearson of the best non-negative fit of `truth` by the basis (+ a constant ambient column
// unless RETEX_ORACLE_NOAMB) over `eval`.
double oracleFit(const geom::ShadingBasis& basis, const cv::Mat& truth, const cv::Mat& eval) {
  std::vector<cv::Point> px;
  cv::findNonZero(eval, px);
  const bool amb = !std::getenv("RETEX_ORACLE_NOAMB");
  Eigen::MatrixXd B = basisRows(basis, px);
  if (amb) {
    B.conservativeResize(Eigen::NoChange, B.cols() + 1);
    B.col(B.cols() - 1).setOnes();
  }
  const Eigen::VectorXd c = nnlsFit(B, valuesAt(truth, px));
  cv::Mat f(truth.size(), CV_32F, cv::Scalar(0));
  for (size_t i = 0; i < px.size(); ++i) f.at<float>(px[i]) = float(B.row(long(i)).dot(c));
  return pearsonOver(f, truth, eval);
}

}  // namespace

TEST_CASE("scenes: oracle fits of the shading basis to the true shading", "[.][data]") {
  for (GtScene& scene : measuredScenes()) {
    GtScene* s = &scene;
    for (int which = 0; which < 2; ++which) {
      const io::Mesh& mesh = which ? s->proxy : s->truth_mesh;
      const geom::RasterMaps maps = geom::rasterize(testContext(), mesh, s->camera, {.attributes = false});
      cv::Mat eval = s->mask & (maps.face >= 0);
      cv::erode(eval, eval, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
      // Variants: (flat normals?, light distance in bounding radii, 0 = directional).
      // Flat = face normals at every corner (the scenes are rendered flat-shaded), whatever
      // the file says; otherwise the mesh's vertex normals (the old basis).
      const std::vector<std::pair<bool, double>> variants = {{false, 0}, {true, 0}, {true, 3}, {true, 4}, {true, 5}};
      const auto [lo, hi] = mesh.bounds();
      const double radius = 0.5 * (hi - lo).norm();
      for (const auto& [flat, radii] : variants) {
        geom::MeshCorners corners = geom::flattenCorners(mesh);
        if (flat) corners.normals = geom::creaseCornerNormals(mesh, 0);
        geom::ShadingOptions so;
        so.light_distance = float(radii * radius);
        const geom::ShadingBasis basis =
            geom::renderShadingBasis(testContext(), geom::DeviceMesh::upload(testContext(), corners), s->camera, so);
        cv::Mat uniform(s->photo.size(), CV_32F, cv::Scalar(0));
        for (const cv::Mat& b : basis.images) uniform += b;
        WARN(s->name << (which ? " proxy" : " truth") << (flat ? " flat" : " vertex") << " normals, lights at "
                     << (radii > 0 ? fmt::format("{:g} radii", radii) : std::string("infinity")) << ": oracle Pearson "
                     << oracleFit(basis, s->true_shading, eval) << ", uniform mix "
                     << pearsonOver(uniform, s->true_shading, eval) << ", px " << cv::countNonZero(eval));
      }
    }
  }
}

}  // namespace retex::test

namespace retex::test {

namespace {

nlohmann::json readJsonFile(const fs::path& p) { return nlohmann::json::parse(readBytes(p)); }

cv::Mat lumOf(const cv::Mat& rgb) {
  std::vector<cv::Mat> ch;
  cv::split(rgb, ch);
  return 0.2126 * ch[0] + 0.7152 * ch[1] + 0.0722 * ch[2];
}

struct PartFigures {
  std::string part, material;
  bool plain = false;
  transfer::RecoveryFigures ours, ideal, naive;
  bool has_naive = false;
};

struct SceneFigures {
  double shading_r = 0;        // Pearson of the estimated shading's luminance with the truth's on the object
  int groups = 0, pure_groups = 0, divided = 0, textured = 0;
  double dark_share = 0;       // estimated-view render pixels > 30% darker than the photo (both blurred σ 2 px)
  std::string normals;
  std::vector<PartFigures> parts;
};

SceneFigures transferFigures(const GtScene& s, const transfer::TransferOptions& base, const std::string& tag) {
  const fs::path dir = freshTempDir("scene_" + s.name + tag), out = dir / "out";
  transfer::TransferOptions o = base;
  o.keep_intermediates = (dir / "stages").string();
  transfer::runTransfer(testContext(), s.photo, s.proxy, &s.camera, o, out);
  SceneFigures f;
  const geom::RasterMaps maps = geom::rasterize(testContext(), s.proxy, s.camera);
  cv::Mat eval = s.mask & (maps.face >= 0);
  cv::erode(eval, eval, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
  const io::ExrImage est = io::readExr(out / "shading.exr");
  cv::Mat est_rgb;
  cv::merge(std::vector<cv::Mat>{est.channel("R"), est.channel("G"), est.channel("B")}, est_rgb);
  f.shading_r = pearsonOver(lumOf(est_rgb), s.true_shading, eval);
  f.normals = readJsonFile(out / "illumination.json").value("basis_normals", "");
  // Render against photo.
  {
    cv::Mat render = io::readImage(out / "renders" / "estimated_view.png", {3, false}), photo_rgb;
    cv::cvtColor(s.photo, photo_rgb, cv::COLOR_RGBA2RGB);
    cv::Mat a = lumOf(render), b = lumOf(photo_rgb);
    cv::GaussianBlur(a, a, {0, 0}, 2);
    cv::GaussianBlur(b, b, {0, 0}, 2);
    double dark = 0, n = 0;
    for (int y = 0; y < a.rows; ++y)
      for (int x = 0; x < a.cols; ++x)
        if (eval.at<uchar>(y, x)) {
          n += 1;
          dark += a.at<float>(y, x) < 0.7f * b.at<float>(y, x);
        }
    f.dark_share = n > 0 ? dark / n : 0;
  }
  const nlohmann::json groups = readJsonFile(out / "textures" / "groups.json");
  const nlohmann::json patches = readJsonFile(dir / "stages" / "patches.json")["patches"];
  // Diagnostic: RETEX_EVAL_DUMP=<folder> keeps the run's outputs and stages there.
  const char* dump = std::getenv("RETEX_EVAL_DUMP");
  if (dump) {
    const fs::path dd = fs::path(dump) / (s.name + tag);
    fs::remove_all(dd);
    fs::create_directories(dd);
    fs::copy(dir, dd, fs::copy_options::recursive);
  }
  cv::Mat rgb;
  cv::cvtColor(s.photo, rgb, cv::COLOR_RGBA2RGB);
  const cv::Vec3d up(0, 0, 1);
  for (const auto& g : groups["groups"]) {
    ++f.groups;
    std::set<std::string> mats;
    for (const auto& pn : g["parts"]) mats.insert(s.material_of.at(s.proxy_to_true.at(pn.get<std::string>())));
    f.pure_groups += mats.size() == 1;
    const bool plain = !g["plain_color"].is_null();
    if (!plain) {
      ++f.textured;
      f.divided += g["exemplar"].value("shading_divided", false);
    }
    for (const auto& pn : g["parts"]) {
      const std::string part = pn.get<std::string>(), true_part = s.proxy_to_true.at(part);
      auto t = s.truths.find(true_part);
      if (t == s.truths.end()) continue;
      PartFigures pf;
      pf.part = part;
      pf.material = t->first;
      pf.plain = plain;
      const GroupAgainstTruth gt = groupAgainstTruth(g, patches, out, s.proxy, part, t->second.first, t->second.second,
                                                     rgb, s.mask, maps, up);
      const double density = gt.density;
      const transfer::NaiveTexture& naive = gt.naive;
      const transfer::RecoveryOptions& ro = gt.ro;
      const transfer::TruthFrame& truth = gt.truth;
      pf.ours = transfer::measureRecoveryOverCrops(testContext(), gt.ours, truth, gt.alpha, ro);
      if (dump) {
        // truth in the claimed frame (turned by -α) | ours | naive, 96² each, 3× nearest.
        auto panel = [](const cv::Mat& m) {
          cv::Mat padded(96, 96, CV_32FC3, cv::Scalar(1, 0, 1)), big;
          m(cv::Rect(0, 0, std::min(m.cols, 96), std::min(m.rows, 96))).copyTo(padded(cv::Rect(0, 0, std::min(m.cols, 96), std::min(m.rows, 96))));
          cv::resize(padded, big, {}, 3, 3, cv::INTER_NEAREST);
          return big;
        };
        cv::Mat row;
        cv::hconcat(std::vector<cv::Mat>{panel(transfer::truthImage(truth, -gt.alpha, 1, 96)), panel(gt.ours),
                                          panel(naive.image.empty() ? cv::Mat(96, 96, CV_32FC3, cv::Scalar(1, 0, 1)) : naive.image)},
                    row);
        io::writeImage(fs::path(dump) / (s.name + tag) / ("compare_" + part + ".png"), row);
      }
      // The ideal: a shifted crop of the truth itself, in the same frame.
      const cv::Mat big = transfer::truthImage(truth, 0, 1, 3 * ro.crop);
      const cv::Mat ideal = big(cv::Rect(ro.crop / 2 + 7, ro.crop / 3 + 3, ro.crop, ro.crop)).clone();
      pf.ideal = transfer::measureRecovery(testContext(), ideal, truth, 0, ro);
      if (!naive.image.empty()) {
        const transfer::TruthFrame nt =
            transfer::boxProjectedTruth(t->second.first, t->second.second, density, naive.normal, up);
        pf.naive = transfer::measureRecovery(testContext(), naive.image, nt, 0, ro);
        pf.has_naive = true;
      }
      f.parts.push_back(pf);
    }
  }
  return f;
}

void report(const GtScene& s, const SceneFigures& f, const std::string& tag) {
  std::ostringstream os;
  os << s.name << (s.holdout ? " [holdout]" : "") << " " << tag << ": shading r " << f.shading_r << " (" << f.normals
     << "), groups " << f.groups << " pure " << f.pure_groups << ", divided " << f.divided << "/" << f.textured
     << ", dark share " << f.dark_share;
  for (const auto& p : f.parts)
    os << "\n   " << p.part << " (" << p.material << (p.plain ? ", plain" : "") << "): BDS " << p.ours.bds << " ideal "
       << p.ideal.bds << " ratio " << p.ours.bds / std::max(1e-9, p.ideal.bds) << " naive "
       << (p.has_naive ? std::to_string(p.naive.bds) : "-") << "; scale " << p.ours.scale_ratio << " orient "
       << p.ours.orientation_deg << " (mod " << p.ours.symmetry_deg << ")";
  WARN(os.str());
  if (const char* dump = std::getenv("RETEX_EVAL_DUMP")) {
    std::ofstream(fs::path(dump) / "figures.txt", std::ios::app) << os.str() << "\n";
  }
}

}  // namespace

TEST_CASE("scenes: transfer figures on every ground-truth scene", "[.][data]") {
  for (GtScene& scene : measuredScenes()) {
    GtScene* s = &scene;
    if (std::getenv("RETEX_USE_TRUE_MESH")) {
      s->proxy = s->truth_mesh;
      s->proxy_to_true.clear();
      for (const std::string& n : s->proxy.part_names) s->proxy_to_true[n] = n;
    }
    transfer::TransferOptions o;
    o.texture_size = 512;
    if (const char* n = std::getenv("RETEX_BASIS_NORMALS")) o.basis_normals = n;
    if (const char* n = std::getenv("RETEX_LIGHT_RADII")) o.light_distance_radii = std::atof(n);
    if (const char* n = std::getenv("RETEX_STAT_SIGMA")) o.illumination.stationarity_sigma = std::atof(n);
    if (const char* n = std::getenv("RETEX_ILLUM_REG")) o.illumination.regularization = std::atof(n);
    if (const char* n = std::getenv("RETEX_LIGHT_FALLOFF")) o.illumination.light_falloff = n;  // on | off | auto
    if (const char* n = std::getenv("RETEX_CREASE")) o.crease_angle_deg = std::atof(n);
    if (std::getenv("RETEX_NO_STATIONARITY_CHECK")) o.base.stationarity.enabled = false;
    report(*s, transferFigures(*s, o, ""), "");
  }
}

}  // namespace retex::test

namespace retex::test {

namespace {

// The checks every repo scene must pass (issue 17, items 2 and 4), with the figures of
// item 5 printed. Needs only the repo's own scene files (no ../shared/data).
void sceneChecks(const std::string& name) {
  const fs::path dir = sourceDir() / "tests" / "data" / "transfer_scenes" / name;
  REQUIRE(fs::exists(dir / "scene.json"));
  auto s = loadGtScene(dir, true);
  REQUIRE(s);
  const fs::path tmp = freshTempDir("scene_check_" + name), out = tmp / "out";
  transfer::TransferOptions o;
  o.texture_size = 256;  // the size changes only the extent (docs/transfer.md)
  o.keep_intermediates = (tmp / "stages").string();
  transfer::runTransfer(testContext(), s->photo, s->proxy, &s->camera, o, out);
  CAPTURE(name);

  // Item 2: no exemplar texel taken from the photo lies within 3 px of a depth
  // discontinuity of S (4-neighbour depth step > 2% of the nearer depth, or S's silhouette),
  // computed here independently of the pipeline's own map.
  const geom::RasterMaps maps = geom::rasterize(testContext(), s->proxy, s->camera, {.attributes = false});
  cv::Mat jump(maps.depth.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < jump.rows; ++y)
    for (int x = 0; x < jump.cols; ++x)
      for (const cv::Point d : {cv::Point(1, 0), cv::Point(0, 1)}) {
        const int x1 = x + d.x, y1 = y + d.y;
        if (x1 >= jump.cols || y1 >= jump.rows) continue;
        const bool c0 = maps.face.at<int>(y, x) >= 0, c1 = maps.face.at<int>(y1, x1) >= 0;
        bool edge = c0 != c1;
        if (c0 && c1) {
          const float d0 = maps.depth.at<float>(y, x), d1 = maps.depth.at<float>(y1, x1);
          edge = std::abs(d0 - d1) > 0.02f * std::min(d0, d1);
        }
        if (edge) jump.at<uchar>(y, x) = jump.at<uchar>(y1, x1) = 255;
      }
  cv::dilate(jump, jump, cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7}));
  const nlohmann::json groups = readJsonFile(out / "textures" / "groups.json");
  int exemplars = 0;
  for (const auto& g : groups["groups"]) {
    if (!g["plain_color"].is_null()) continue;
    const fs::path src = tmp / "stages" / "base" / fmt::format("group_{}_exemplar_source.exr", g["id"].get<int>());
    REQUIRE(fs::exists(src));
    const io::ExrImage ex = io::readExr(src);
    const cv::Mat X = ex.channel("X"), Y = ex.channel("Y"), known = ex.channel("known");
    int bad = 0, taken = 0;
    for (int y = 0; y < X.rows; ++y)
      for (int x = 0; x < X.cols; ++x) {
        if (known.at<float>(y, x) < 0.5f || X.at<float>(y, x) < 0) continue;
        ++taken;
        const int px = int(std::floor(X.at<float>(y, x))), py = int(std::floor(Y.at<float>(y, x)));
        for (int dy = 0; dy <= 1; ++dy)
          for (int dx = 0; dx <= 1; ++dx) {
            const cv::Point p(px + dx, py + dy);
            if (p.x >= 0 && p.y >= 0 && p.x < jump.cols && p.y < jump.rows && jump.at<uchar>(p)) {
              ++bad;
              dx = dy = 2;
            }
          }
      }
    ++exemplars;
    CAPTURE(g["id"].get<int>(), g["exemplar"].dump(), taken);
    CHECK(taken > 0);
    CHECK(bad == 0);
  }

  // Item 4: every group holds parts of one true material. Parts the photo does not show
  // (grouping reason "invisible") join the group with the largest patch (the paper's rule):
  // nothing in the photo says what they are made of, so they are not counted.
  const nlohmann::json reasons = readJsonFile(tmp / "stages" / "grouping.json")["reason"];
  for (const auto& g : groups["groups"]) {
    std::set<std::string> mats;
    for (const auto& pn : g["parts"])
      if (reasons.value(pn.get<std::string>(), "") != "invisible")
        mats.insert(s->material_of.at(s->proxy_to_true.at(pn.get<std::string>())));
    CAPTURE(g["parts"].dump());
    CHECK(mats.size() <= 1);
  }

  // Item 5's figure (printed; docs/transfer.md has the table): the estimated shading against
  // the true one on the object.
  cv::Mat eval = s->mask & (maps.face >= 0);
  cv::erode(eval, eval, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
  const io::ExrImage est = io::readExr(out / "shading.exr");
  cv::Mat est_rgb;
  cv::merge(std::vector<cv::Mat>{est.channel("R"), est.channel("G"), est.channel("B")}, est_rgb);
  const double r = pearsonOver(lumOf(est_rgb), s->true_shading, eval);
  const nlohmann::json il = readJsonFile(out / "illumination.json");
  int divided = 0, textured = 0;
  for (const auto& g : groups["groups"])
    if (g["plain_color"].is_null()) {
      ++textured;
      divided += g["exemplar"].value("shading_divided", false);
    }
  WARN(name << (s->holdout ? " [holdout]" : "") << ": shading Pearson " << r << " (" << il.value("basis_normals", "")
            << " normals), division kept on " << divided << " of " << textured << " textured groups, " << exemplars
            << " exemplars checked");
}

}  // namespace

#define RETEX_SCENE_CHECK(scene)                                                                         \
  TEST_CASE("scenes: " scene ": exemplars are texture and groups follow materials", "[pipeline][scenes]") { \
    sceneChecks(scene);                                                                                  \
  }

RETEX_SCENE_CHECK("stefan_parquet")
RETEX_SCENE_CHECK("torsby_brick")
RETEX_SCENE_CHECK("rolling_java")
RETEX_SCENE_CHECK("stool_woods")
RETEX_SCENE_CHECK("lack_diamond")
RETEX_SCENE_CHECK("desk_granite")
RETEX_SCENE_CHECK("red_chair_as_pello")
RETEX_SCENE_CHECK("kitchen_walnut")
RETEX_SCENE_CHECK("holdout_stefan_brick")
RETEX_SCENE_CHECK("holdout_torsby_diamond")

}  // namespace retex::test

namespace retex::test {

// Diagnostic: is the illumination estimate limited by its solver (a local minimum) or by its
// energy (the truth is not its minimum)? The oracle's coefficients (the best non-negative fit
// of the true shading) against the estimate from the uniform mix and from the oracle.
TEST_CASE("scenes: illumination estimate against the oracle", "[.][data]") {
  for (GtScene& scene : measuredScenes()) {
    GtScene* s = &scene;
    for (int which = 0; which < 2; ++which) {
      const io::Mesh& mesh = which ? s->proxy : s->truth_mesh;
      const geom::RasterMaps maps = geom::rasterize(testContext(), mesh, s->camera, {.attributes = false});
      geom::ShadingOptions so;
      const auto [lo, hi] = mesh.bounds();
      so.light_distance = float(4 * 0.5 * (hi - lo).norm());
      const geom::DeviceMesh dm = geom::DeviceMesh::upload(testContext(), mesh, 0.0);
      const geom::ShadingBasis basis = geom::renderShadingBasis(testContext(), dm, s->camera, so);
      cv::Mat eval = s->mask & (maps.face >= 0);
      cv::erode(eval, eval, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
      std::vector<cv::Point> px;
      cv::findNonZero(eval, px);
      const int K = int(basis.images.size());
      const Eigen::VectorXd cstar = nnlsFit(basisRows(basis, px), valuesAt(s->true_shading, px));
      cv::Mat regions(maps.part.size(), CV_32SC1, cv::Scalar(-1));
      maps.part.copyTo(regions, s->mask);
      cv::Mat photo;
      cv::cvtColor(s->photo, photo, cv::COLOR_RGBA2RGB);
      transfer::IlluminationOptions io;
      io.pixel_relative_residual = std::getenv("RETEX_PIXEL_RELATIVE") != nullptr;
      if (const char* n = std::getenv("RETEX_STAT_SIGMA")) io.stationarity_sigma = std::atof(n);
      const transfer::IlluminationEstimate a = transfer::estimateIllumination(photo, basis.images, basis.coverage, {}, io, regions);
      io.start.assign(cstar.data(), cstar.data() + K);
      const transfer::IlluminationEstimate b = transfer::estimateIllumination(photo, basis.images, basis.coverage, {}, io, regions);
      WARN(s->name << (which ? " proxy" : " truth") << ": from uniform r " << pearsonOver(lumOf(a.shading), s->true_shading, eval)
                   << " E " << a.energy << " (E uniform " << a.energy_uniform << "); from oracle r "
                   << pearsonOver(lumOf(b.shading), s->true_shading, eval) << " E " << b.energy << " (E oracle "
                   << b.energy_start << ")");
    }
  }
}

}  // namespace retex::test
