// End-to-end tests of `retex render`: previews and AOV EXRs from standard views and camera
// files, an analytic camera, bad inputs, and the bundled sample against its photo's mask.
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/image.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// The unit cube [0,1]^3 with UVs and two groups: "body" (part 0, faces 0-9 after
// triangulation) and "lid" (part 1, the z = 1 side, faces 10-11).
const char* kRenderCubeObj =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "g body\n"
    "f 1/1 4/4 3/3 2/2\nf 1/1 2/2 6/3 5/4\nf 2/1 3/2 7/3 6/4\nf 3/1 4/2 8/3 7/4\nf 4/1 1/2 5/3 8/4\n"
    "g lid\n"
    "f 5/1 6/2 7/3 8/4\n";

// A 100x80 pinhole camera at (0.5, 0.5, 5) looking down -z (world +y up on screen),
// f = 200: the lid (z = 1, depth 4) covers exactly pixels [25, 75) x [15, 65).
const char* kTopCameraJson =
    R"({"width": 100, "height": 80, "K": [[200, 0, 50], [0, 200, 40], [0, 0, 1]],
        "R": [[1, 0, 0], [0, -1, 0], [0, 0, -1]], "t": [-0.5, 0.5, 5]})";

// Checks the AOV EXR's invariants; returns the number of covered pixels.
size_t checkAovs(const io::ExrImage& exr) {
  const std::set<std::string> names(exr.channels.begin(), exr.channels.end());
  CHECK(names == std::set<std::string>{"alpha", "depth", "face", "normal.X", "normal.Y", "normal.Z", "part", "u", "v"});
  const cv::Mat alpha = exr.channel("alpha"), depth = exr.channel("depth"), part = exr.channel("part"),
                face = exr.channel("face"), u = exr.channel("u"), v = exr.channel("v"), nx = exr.channel("normal.X"),
                ny = exr.channel("normal.Y"), nz = exr.channel("normal.Z");
  size_t covered = 0, bad_depth = 0, bad_part = 0, bad_uv = 0, bad_normal = 0;
  for (int y = 0; y < alpha.rows; ++y)
    for (int x = 0; x < alpha.cols; ++x) {
      const float a = alpha.at<float>(y, x);
      const bool hit = a == 1.0f;
      if (!hit && a != 0.0f) ++bad_depth;
      if (std::isfinite(depth.at<float>(y, x)) != hit) ++bad_depth;
      if (!hit) {
        if (!std::isinf(depth.at<float>(y, x)) || part.at<float>(y, x) != -1 || face.at<float>(y, x) != -1) ++bad_part;
        continue;
      }
      ++covered;
      const int f = int(face.at<float>(y, x));
      if (f < 0 || f > 11 || part.at<float>(y, x) != (f >= 10 ? 1.0f : 0.0f)) ++bad_part;  // the OBJ's groups
      const float uu = u.at<float>(y, x), vv = v.at<float>(y, x);
      if (!(uu >= 0 && uu <= 1 && vv >= 0 && vv <= 1)) ++bad_uv;
      const double len = std::sqrt(double(nx.at<float>(y, x)) * nx.at<float>(y, x) +
                                   double(ny.at<float>(y, x)) * ny.at<float>(y, x) +
                                   double(nz.at<float>(y, x)) * nz.at<float>(y, x));
      if (std::abs(len - 1) > 1e-3) ++bad_normal;
    }
  CHECK(bad_depth == 0);
  CHECK(bad_part == 0);
  CHECK(bad_uv == 0);
  CHECK(bad_normal == 0);
  return covered;
}

}  // namespace

TEST_CASE("render a cube from a standard view to a PNG preview and an AOV EXR", "[cli][render]") {
  const fs::path dir = freshTempDir("render_view");
  writeBytes(dir / "cube.obj", kRenderCubeObj);

  auto png = retexIn(dir, "render --mesh cube.obj --view 0 --size 96x64 -o cube.png --json --quiet");
  INFO(png.err);
  REQUIRE(png.exit_code == 0);
  const nlohmann::json j = parseJson(png.out);
  CHECK(j["width"] == 96);
  CHECK(j["height"] == 64);
  CHECK(j["view"] == 0);
  const double coverage = j["coverage"].get<double>();
  CHECK(coverage > 0.05);
  CHECK(coverage < 0.9);
  CHECK(j["timings_ms"].contains("rasterize"));
  const cv::Mat preview = io::readImage(dir / "cube.png");
  REQUIRE(preview.channels() == 4);
  CHECK(preview.cols == 96);
  CHECK(preview.rows == 64);
  std::vector<cv::Mat> rgba;
  cv::split(preview, rgba);
  CHECK(cv::mean(rgba[3])[0] == Approx(coverage).margin(1e-6));  // alpha is the coverage mask
  double lo = 0, hi = 0;
  cv::minMaxLoc(rgba[0], &lo, &hi, nullptr, nullptr, rgba[3] > 0.5);
  CHECK(hi > lo);  // shaded, not flat

  auto exr = retexIn(dir, "render --mesh cube.obj --view 0 --size 96x64 -o cube.exr --json --quiet");
  INFO(exr.err);
  REQUIRE(exr.exit_code == 0);
  const io::ExrImage maps = io::readExr(dir / "cube.exr");
  CHECK(maps.width() == 96);
  CHECK(maps.height() == 64);
  const size_t covered = checkAovs(maps);
  CHECK(double(covered) / (96 * 64) == Approx(coverage).margin(1e-6));
  // View 0 looks from +z (and +y): the lid (part 1) and the body are both visible.
  double pmax = 0;
  cv::minMaxLoc(maps.channel("part"), nullptr, &pmax);
  CHECK(pmax == 1.0);
  CHECK(cv::countNonZero(maps.channel("part") == 0.0f) > 0);

  // --aov picks channels (alpha always comes along).
  auto some = retexIn(dir, "render --mesh cube.obj --view 5 --orthographic -o some.exr --aov depth,part --quiet");
  REQUIRE(some.exit_code == 0);
  const std::vector<std::string> names = io::readExr(dir / "some.exr").channels;
  CHECK(std::set<std::string>(names.begin(), names.end()) == std::set<std::string>{"alpha", "depth", "part"});
}

TEST_CASE("render with a camera file matches the analytic lid square, and --size scales the camera",
          "[cli][render]") {
  const fs::path dir = freshTempDir("render_camera");
  writeBytes(dir / "cube.obj", kRenderCubeObj);
  writeBytes(dir / "top.json", kTopCameraJson);
  for (const auto& [size, scale] : std::vector<std::pair<std::string, int>>{{"", 1}, {" --size 200x160", 2}}) {
    CAPTURE(size);
    auto r = retexIn(dir, "render --mesh cube.obj --camera top.json -o top.exr --quiet" + size);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const io::ExrImage maps = io::readExr(dir / "top.exr");
    REQUIRE(maps.width() == 100 * scale);
    REQUIRE(maps.height() == 80 * scale);
    CHECK(checkAovs(maps) == size_t(2500 * scale * scale));
    const cv::Mat alpha = maps.channel("alpha"), depth = maps.channel("depth"), part = maps.channel("part");
    for (int y = 0; y < alpha.rows; ++y)
      for (int x = 0; x < alpha.cols; ++x) {
        const bool inside = x >= 25 * scale && x < 75 * scale && y >= 15 * scale && y < 65 * scale;
        if (inside != (alpha.at<float>(y, x) == 1.0f)) FAIL_CHECK("coverage differs at " << x << "," << y);
        if (inside && (std::abs(depth.at<float>(y, x) - 4.0f) > 1e-4f || part.at<float>(y, x) != 1.0f))
          FAIL_CHECK("depth/part wrong at " << x << "," << y);
      }
  }
}

TEST_CASE("render rejects bad views, sizes, meshes and cameras with exit 2 and writes nothing",
          "[cli][render]") {
  const fs::path dir = freshTempDir("render_bad");
  writeBytes(dir / "cube.obj", kRenderCubeObj);
  writeBytes(dir / "nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  writeBytes(dir / "empty.obj", "# nothing\n");
  writeBytes(dir / "inf.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n");
  writeBytes(dir / "faceless.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  writeBytes(dir / "nouv.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  io::writeImage(dir / "tex.png", cv::Mat(4, 4, CV_32FC3, cv::Scalar(1, 0, 0)));
  writeBytes(dir / "corrupt.png", "\x89PNG garbage");
  writeBytes(dir / "corrupt.json", "{\"width\": 10, \"height\": ");
  writeBytes(dir / "top.json", kTopCameraJson);
  const auto before = listDir(dir);
  struct Case {
    std::string args, subject, needle;
  };
  const std::vector<Case> cases = {
      {"--mesh cube.obj --view 60 -o out.png", "--view", "0..59"},
      {"--mesh cube.obj --view -1 -o out.png", "--view", "0..59"},
      {"--mesh cube.obj --view 1 --size 0x5 -o out.png", "--size", "0x5"},
      {"--mesh cube.obj --view 1 --size 12 -o out.png", "--size", "WxH"},
      {"--mesh cube.obj --view 1 --size 20000x10 -o out.png", "--size", "16384"},
      {"--mesh cube.obj --camera top.json --orthographic -o out.png", "--orthographic", "--view"},
      {"--mesh nan.obj --view 1 -o out.exr", "nan.obj", "non-finite"},
      {"--mesh empty.obj --view 1 -o out.exr", "empty.obj", "no"},
      {"--mesh cube.obj --camera missing.json -o out.png", "missing.json", "missing"},
      {"--mesh cube.obj --camera corrupt.json -o out.png", "corrupt.json", ""},
      {"--mesh cube.obj --camera top.json --view 2 -o out.png", "--camera", "exactly one"},
      {"--mesh cube.obj -o out.png", "--camera", "exactly one"},
      {"--mesh cube.obj --view 1 -o out.png --aov depth", "--aov", "--aov applies only to an .exr output"},
      {"--mesh cube.obj --view 1 -o out.exr --aov depth,albedo", "--aov", "albedo"},
      {"--mesh cube.obj --view 1 -o out.jpg", "-o", ".png"},
      {"--mesh inf.obj --view 1 -o out.png", "inf.obj", "non-finite"},
      {"--mesh faceless.obj --view 1 -o out.png", "faceless.obj", "no"},
      {"--mesh cube.obj --view 100 --lights 4 -o out.exr", "--view", "0..59"},
      {"--mesh cube.obj --view abc -o out.png", "command line", "--view"},
      {"--mesh cube.obj --view 1 --lights 0 -o out.png", "--lights", "1..10000"},
      {"--mesh cube.obj --view 1 --lights -3 -o out.png", "--lights", "1..10000"},
      {"--mesh cube.obj --view 1 --lights 20000 -o out.exr", "--lights", "1..10000"},
      {"--mesh cube.obj --view 1 --no-shadows -o out.png", "--no-shadows", "--no-shadows applies only to --lights N"},
      {"--mesh cube.obj --view 1 --texture missing.png -o out.png", "missing.png", ""},
      {"--mesh cube.obj --view 1 --texture corrupt.png -o out.png", "corrupt.png", ""},
      {"--mesh nouv.obj --view 1 --texture tex.png -o out.png", "nouv.obj", "no UVs"},
      {"--mesh nan.obj --view 1 --lights 3 --texture tex.png -o out.png", "nan.obj", "non-finite"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    requireBadInput(retexIn(dir, "render " + c.args), c.subject, c.needle);
    CHECK(listDir(dir) == before);
  }
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("render warns on a non-manifold mesh and on u/v asked of a mesh without UVs", "[cli][render]") {
  const fs::path dir = freshTempDir("render_warn");
  // Three triangles on one edge (non-manifold), no UVs.
  writeBytes(dir / "fin.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n");
  auto r = retexIn(dir, "render --mesh fin.obj --view 3 -o fin.exr --aov uv,depth");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.find("not manifold") != std::string::npos);
  CHECK(r.err.find("no UVs") != std::string::npos);
  const io::ExrImage maps = io::readExr(dir / "fin.exr");
  CHECK(cv::countNonZero(maps.channel("alpha")) > 0);
  CHECK(cv::countNonZero(maps.channel("u")) == 0);
  CHECK(cv::countNonZero(maps.channel("v")) == 0);
}

TEST_CASE("render the bundled sample proxy with its camera: coverage and overlap with the photo's mask",
          "[cli][render]") {
  const fs::path sample = sourceDir() / "apps/retex/sample/pello_permissive";
  const fs::path dir = freshTempDir("render_sample");
  auto r = retex("render --mesh " + quote(sample / "proxy.obj") + " --camera " + quote(sample / "camera.json") +
                 " -o " + quote(dir / "proxy.png") + " --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["coverage"].get<double>() > 0.05);
  const cv::Mat rendered = io::readImage(dir / "proxy.png");
  const cv::Mat photo = io::readImage(sample / "photo.png");
  REQUIRE(rendered.channels() == 4);
  REQUIRE(photo.channels() == 4);
  REQUIRE(rendered.size() == photo.size());
  std::vector<cv::Mat> a, b;
  cv::split(rendered, a);
  cv::split(photo, b);
  const cv::Mat ma = a[3] > 0.5, mb = b[3] > 0.5;
  const double inter = cv::countNonZero(ma & mb), uni = cv::countNonZero(ma | mb);
  REQUIRE(uni > 0);
  const double iou = inter / uni;
  WARN("sample proxy vs photo alpha: IoU " << iou << ", coverage " << j["coverage"].get<double>());
  // Measured 0.862 (proxy.obj is the true mesh scaled x0.93, y1.07, z1.04, so it cannot be
  // exact); the bound leaves a small margin below that.
  CHECK(iou > 0.83);
}

TEST_CASE("render with --texture and --lights: textured preview, shading basis channels, sky-lit preview",
          "[cli][render]") {
  const fs::path dir = freshTempDir("render_texture");
  writeBytes(dir / "cube.obj", kRenderCubeObj);
  // Left half red, right half blue: every UV of the cube is in [0,1], so both show up.
  cv::Mat tex(16, 16, CV_32FC3, cv::Scalar(1, 0, 0));
  tex(cv::Rect(8, 0, 8, 16)).setTo(cv::Scalar(0, 0, 1));
  io::writeImage(dir / "tex.png", tex);

  auto r = retexIn(dir, "render --mesh cube.obj --view 0 --size 80x60 --texture tex.png -o tex_out.png --json --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(parseJson(r.out)["texture"] == "tex.png");
  const cv::Mat t = io::readImage(dir / "tex_out.png");
  REQUIRE(t.channels() == 4);
  std::vector<cv::Mat> c;
  cv::split(t, c);
  const cv::Mat covered = c[3] > 0.5;
  CHECK(cv::countNonZero(covered) > 500);
  CHECK(cv::countNonZero(c[1] > 0.01f) == 0);  // no green anywhere: only texture colours
  CHECK(cv::countNonZero((c[0] > 0.1f) & covered) > 50);
  CHECK(cv::countNonZero((c[2] > 0.1f) & covered) > 50);

  auto b = retexIn(dir, "render --mesh cube.obj --view 0 --size 80x60 --lights 6 -o basis.exr --aov depth --json --quiet");
  INFO(b.err);
  REQUIRE(b.exit_code == 0);
  const nlohmann::json j = parseJson(b.out);
  CHECK(j["lights"] == 6);
  CHECK(j["timings_ms"].contains("shading_basis"));
  const io::ExrImage exr = io::readExr(dir / "basis.exr");
  const std::set<std::string> names(exr.channels.begin(), exr.channels.end());
  CHECK(names == std::set<std::string>{"alpha", "depth", "shading.000", "shading.001", "shading.002", "shading.003",
                                       "shading.004", "shading.005"});
  const cv::Mat alpha = exr.channel("alpha");
  int lit = 0;
  for (int i = 0; i < 6; ++i) {
    const cv::Mat s = exr.channel(fmt::format("shading.{:03d}", i));
    double lo = 0, hi = 0;
    cv::minMaxLoc(s, &lo, &hi);
    CHECK(lo >= 0.0);
    CHECK(hi <= 1.0);
    CHECK(cv::countNonZero((s != 0.0f) & (alpha == 0.0f)) == 0);  // 0 off the mesh
    lit += hi > 0;
  }
  CHECK(lit >= 2);  // a spiral of 6 lights lights the visible sides from several directions
  CHECK(j["black_lights"].size() == size_t(6 - lit));

  auto ao = retexIn(dir, "render --mesh cube.obj --view 3 --size 40x30 --lights 2 --ambient-occlusion --no-shadows "
                         "--texture tex.png -o ao.exr --aov part --quiet");
  INFO(ao.err);
  REQUIRE(ao.exit_code == 0);
  const std::vector<std::string> aon = io::readExr(dir / "ao.exr").channels;
  CHECK(std::set<std::string>(aon.begin(), aon.end()) ==
        std::set<std::string>{"alpha", "part", "R", "G", "B", "shading.000", "shading.001", "ao"});

  auto sky = retexIn(dir, "render --mesh cube.obj --view 0 --size 80x60 --lights 20 --texture tex.png -o sky.png --quiet");
  INFO(sky.err);
  REQUIRE(sky.exit_code == 0);
  const cv::Mat s = io::readImage(dir / "sky.png");
  std::vector<cv::Mat> sc;
  cv::split(s, sc);
  CHECK(cv::countNonZero(sc[3] > 0.5) == cv::countNonZero(covered));  // same view, same coverage
  CHECK(cv::countNonZero(sc[1] > 0.01f) == 0);
}

TEST_CASE("render warns on degenerate and zero-area faces and on a mesh without parts, and renders it",
          "[cli][render]") {
  const fs::path dir = freshTempDir("render_degenerate");
  // No groups; face 2 repeats a vertex (dropped at load), face 3 is collinear (zero area).
  writeBytes(dir / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\nf 1 2 4\n");
  auto r = retexIn(dir, "render --mesh bad.obj --view 0 --size 64x64 -o bad.exr --aov part,face --json");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.find("degenerate faces") != std::string::npos);
  CHECK(r.err.find("zero area") != std::string::npos);
  CHECK(r.err.find("no part groups") != std::string::npos);
  const io::ExrImage maps = io::readExr(dir / "bad.exr");
  const cv::Mat alpha = maps.channel("alpha"), part = maps.channel("part"), face = maps.channel("face");
  CHECK(cv::countNonZero(alpha) > 0);
  // Defined behaviour: every covered pixel is part 0 and the non-degenerate face 0.
  CHECK(cv::countNonZero((alpha == 1.0f) & (part != 0.0f)) == 0);
  CHECK(cv::countNonZero((alpha == 1.0f) & (face != 0.0f)) == 0);
}

}  // namespace retex::test
