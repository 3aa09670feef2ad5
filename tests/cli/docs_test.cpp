// Issue 19, item 7: every `--json` output has the keys docs/cli.md lists (its ```keys
// blocks, read here) and no others; transfer, propagate, retexture image and render --lights
// draw progress on a terminal (none with --quiet); COLMAP text models work as --camera.
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cli_support.h"
#include "geom/camera.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/insert.h"
#include "support/cl_support.h"
#include "scenes.h"
#include "support/test_support.h"
#include "transfer_scene.h"

namespace retex::test {

namespace {

using nlohmann::json;

const char* kCube =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "g box\nf 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\ng lid\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\n"
    "f 4 5 8\n";

const char* kFastTransfer = " --texture-size 128 --lights 36 --shadow-map-size 256 --patch-grid 20";

// One documented list: the keys always present and those present in some runs only (`key?`).
struct DocKeys {
  std::set<std::string> required, optional;
  std::string ref;  // "@camera": the keys are those of another path
};

// The ```keys blocks of docs/cli.md: path -> keys.
std::map<std::string, DocKeys> documentedKeys() {
  std::istringstream in(readBytes(sourceDir() / "docs" / "cli.md"));
  std::map<std::string, DocKeys> out;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("```", 0) == 0) {
      inside = !inside && line == "```keys";
      continue;
    }
    if (!inside) continue;
    const size_t colon = line.find(':');
    REQUIRE(colon != std::string::npos);
    DocKeys& d = out[line.substr(0, colon)];
    std::istringstream words(line.substr(colon + 1));
    for (std::string w; words >> w;) {
      if (w[0] == '@')
        d.ref = w.substr(1);
      else if (w.back() == '?')
        d.optional.insert(w.substr(0, w.size() - 1));
      else
        d.required.insert(w);
    }
  }
  return out;
}

class KeyChecker {
 public:
  KeyChecker() : doc_(documentedKeys()) {}

  // Compares `j` with the documented path `path` and, recursively, every documented
  // nested path under it ("path.key", "path.key[]": each object of the array).
  void check(const std::string& path, const json& j) {
    CAPTURE(path);
    REQUIRE(doc_.count(path));
    std::string keys_path = path;
    while (!doc_.at(keys_path).ref.empty()) keys_path = doc_.at(keys_path).ref;
    const DocKeys& d = doc_.at(keys_path);
    REQUIRE(j.is_object());
    std::set<std::string> emitted;
    for (const auto& [k, v] : j.items()) emitted.insert(k);
    for (const auto& k : emitted) {
      CAPTURE(k);
      CHECK((d.required.count(k) || d.optional.count(k)));  // emitted but not documented
      seen_[keys_path].insert(k);
    }
    for (const auto& k : d.required) {
      CAPTURE(k);
      CHECK(emitted.count(k));  // documented but not emitted
    }
    std::vector<std::string> bases{path};
    if (keys_path != path) bases.push_back(keys_path);
    for (const std::string& base : bases)
      for (const auto& [k, v] : j.items()) {
        if (doc_.count(base + "." + k) && v.is_object()) check(base + "." + k, v);
        if (doc_.count(base + "." + k + "[]") && v.is_array())
          for (const auto& item : v) check(base + "." + k + "[]", item);
      }
    checked_.insert(path);
    checked_.insert(keys_path);
  }

  // Every documented path was checked, and every optional key was seen in some run.
  void checkCoverage(const std::set<std::string>& optional_not_run) {
    for (const auto& [path, d] : doc_) {
      CAPTURE(path);
      CHECK(checked_.count(path));
      if (!d.ref.empty()) continue;
      for (const auto& k : d.optional) {
        CAPTURE(k);
        if (!optional_not_run.count(path + "." + k)) CHECK(seen_[path].count(k));
      }
    }
  }

 private:
  std::map<std::string, DocKeys> doc_;
  std::set<std::string> checked_;
  std::map<std::string, std::set<std::string>> seen_;
};

// A small retexturing scene: the photo (as `photo`), its ROI roi.png and texture.png.
void writeRetextureScene(const fs::path& dir, const std::string& photo) {
  SceneSpec spec = weaklyTextured(SceneSpec{});
  spec.width = 96;
  spec.height = 72;
  spec.radius = 40;
  spec.roi_margin = 6;
  const Scene sc = renderScene(spec);
  io::writeImage(dir / photo, sc.image);
  io::writeImage(dir / "roi.png", sc.roi);
  io::writeImage(dir / "texture.png", stripeTexture());
}

json runJson(const fs::path& dir, const std::string& args) {
  const CommandResult r = retexIn(dir, args + " --json");
  CAPTURE(args);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  return parseJson(r.out);
}

// The unit quaternion (w, x, y, z) of a rotation matrix (w >= 0).
cv::Vec4d quaternion(const cv::Matx33d& R) {
  cv::Vec4d q;
  const double tr = R(0, 0) + R(1, 1) + R(2, 2);
  if (tr > 0) {
    const double s = 2 * std::sqrt(1 + tr);
    q = {s / 4, (R(2, 1) - R(1, 2)) / s, (R(0, 2) - R(2, 0)) / s, (R(1, 0) - R(0, 1)) / s};
  } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
    const double s = 2 * std::sqrt(1 + R(0, 0) - R(1, 1) - R(2, 2));
    q = {(R(2, 1) - R(1, 2)) / s, s / 4, (R(0, 1) + R(1, 0)) / s, (R(0, 2) + R(2, 0)) / s};
  } else if (R(1, 1) > R(2, 2)) {
    const double s = 2 * std::sqrt(1 + R(1, 1) - R(0, 0) - R(2, 2));
    q = {(R(0, 2) - R(2, 0)) / s, (R(0, 1) + R(1, 0)) / s, s / 4, (R(1, 2) + R(2, 1)) / s};
  } else {
    const double s = 2 * std::sqrt(1 + R(2, 2) - R(0, 0) - R(1, 1));
    q = {(R(1, 0) - R(0, 1)) / s, (R(0, 2) + R(2, 0)) / s, (R(1, 2) + R(2, 1)) / s, s / 4};
  }
  return q[0] < 0 ? -q : q;
}

// `cam` as a COLMAP text model in `dir` (cameras.txt, images.txt), image `name` (and a
// second image, so the name matters). fx = fy is required (SIMPLE_PINHOLE); `model` picks it.
void writeColmap(const fs::path& dir, const geom::Camera& cam, const std::string& name,
                 const std::string& model = "PINHOLE") {
  fs::create_directories(dir);
  const std::string params =
      model == "SIMPLE_RADIAL"
          ? fmt::format("{:.17g} {:.17g} {:.17g} 0.05", cam.K(0, 0), cam.K(0, 2), cam.K(1, 2))
          : fmt::format("{:.17g} {:.17g} {:.17g} {:.17g}", cam.K(0, 0), cam.K(1, 1), cam.K(0, 2), cam.K(1, 2));
  writeBytes(dir / "cameras.txt", fmt::format("# Camera list with one line of data per camera:\n"
                                              "1 {} {} {} {}\n2 SIMPLE_PINHOLE 10 10 5 5 5\n",
                                              model, cam.width, cam.height, params));
  const cv::Vec4d q = quaternion(cam.R);
  writeBytes(dir / "images.txt",
             fmt::format("# Image list with two lines of data per image:\n"
                         "7 1 0 0 0 0 0 0 2 other.jpg\n\n"
                         "3 {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} 1 {}\n1.5 2.5 -1 3 4 12\n",
                         q[0], q[1], q[2], q[3], cam.t[0], cam.t[1], cam.t[2], name));
}

// Whether `script` (util-linux) can give a command a pseudo-terminal.
bool haveScript() {
  if (runCommand("command -v script").exit_code == 0) return true;
  WARN("SKIPPED the terminal checks: util-linux `script` not installed");
  return false;
}

// `retex <args>` run on a pseudo-terminal in `dir`; its transcript (stdout and stderr).
CommandResult onTerminal(const fs::path& dir, const std::string& args) {
  return runCommand("cd " + quote(dir) + " && script -qec " + quote(retexBinary().string() + " " + args) +
                    " /dev/null");
}

}  // namespace

TEST_CASE("every --json output has exactly the keys docs/cli.md lists", "[cli][docs][slow]") {
  const fs::path dir = freshTempDir("docs_keys");
  cv::Mat ex(32, 32, CV_32FC3);
  cv::randu(ex, 0, 1);
  io::writeImage(dir / "ex.png", ex);
  cv::Mat mask(32, 32, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(12, 12, 8, 8)).setTo(255);
  io::writeImage(dir / "mask.png", mask);
  writeBytes(dir / "cube.obj", kCube);
  KeyChecker keys;

  keys.check("devices", runJson(dir, "devices"));
  fs::create_directories(dir / "frames");  // a frame folder: the video keys of info
  io::writeImage(dir / "frames" / "f_0.png", ex);
  keys.check("info", runJson(dir, "info ex.png cube.obj frames"));
  keys.check("convert", runJson(dir, "convert ex.png c.png"));
  keys.check("convert", runJson(dir, "convert cube.obj c.ply"));
  keys.check("convert", runJson(dir, "convert cube.obj c.glb"));
  keys.check("convert", runJson(dir, "convert ex.png c.exr"));
  keys.check("convert", runJson(dir, "convert c.exr back.png"));
  keys.check("uv", runJson(dir, "uv --mesh cube.obj -o cube_uv.obj --preview layout.png --quiet"));
  keys.check("render", runJson(dir, "render --mesh cube.obj --view 1 --size 32x32 -o r.png"));
  keys.check("render", runJson(dir, "render --mesh cube.obj --view 2 --size 32x32 --orthographic -o o.png"));
  const json textured = runJson(dir, "render --mesh cube_uv.obj --view 3 --size 32x32 --texture ex.png --lights 2 "
                                     "-o t.exr --quiet");
  keys.check("render", textured);
  writeBytes(dir / "cam.json", textured["camera"].dump());
  keys.check("render", runJson(dir, "render --mesh cube.obj --camera cam.json -o c.exr --aov depth"));
  keys.check("inpaint", runJson(dir, "inpaint --image ex.png --mask mask.png -o i.png"));
  keys.check("inpaint", runJson(dir, "inpaint --image ex.png --mask mask.png --source ex.png -o i2.png"));
  keys.check("synth", runJson(dir, "synth --exemplar ex.png --size 32x32 --method quilt --metrics -o q.png"));
  keys.check("synth", runJson(dir, "synth --exemplar ex.png --size 32x32 --method optimize -o p.png"));
  keys.check("synth", runJson(dir, "synth --exemplar ex.png --size 32x32 --method pixel --levels 2 -o x.png"));
  keys.check("flow", runJson(dir, "flow --from ex.png --to ex.png -o f.flo --backward-check occ.png"));
  keys.check("flow", runJson(dir, "flow --from ex.png --to ex.png -o f.exr --method dis"));
  io::writeImage(dir / "frames" / "f_1.png", ex);
  writeBytes(dir / "points.json", "{\"points\": [[10, 12], [20, 16]]}");
  keys.check("track", runJson(dir, "track --video frames --points points.json -o tracks.json"));
  keys.check("volume_example", runJson(dir, "volume example fruit -o vfruit --side 64"));
  keys.check("volume_cut", runJson(dir, "volume cut vfruit/model.json --stroke 0.2,0.5,0.8,0.5 --pixel-size 1/150 -o vcut.png"));
  keys.check("volume_cut", runJson(dir, "volume cut vfruit/model.json --stroke 0.2,0.5,0.8,0.5 --pixel-size 1/150 -o vcut2.png "
                                        "--mesh-out vcut.glb"));
  keys.check("volume_serve", runJson(dir, "volume serve vfruit/model.json --stop-after 0.2"));

  // retexture image: a computed field, then the saved one.
  writeRetextureScene(dir, "photo.png");
  keys.check("retexture_image", runJson(dir, "retexture image --image photo.png --mask roi.png --texture texture.png "
                                             "--save-uv uv.exr -o rt.png --quiet"));
  keys.check("retexture_image",
             runJson(dir, "retexture image --image photo.png --uv uv.exr --texture texture.png -o rt2.png --quiet"));
  keys.check("retexture_image", runJson(dir, "retexture image --image photo.png --quad 10,10,80,12,78,60,12,58 "
                                             "--texture texture.png -o rt3.png --quiet"));
  // retexture video: three copies of the scene's photo, two key frames, a morph.
  for (int t = 0; t < 3; ++t) {
    fs::create_directories(dir / "clip");
    fs::copy_file(dir / "photo.png", dir / "clip" / fmt::format("f_{}.png", t), fs::copy_options::overwrite_existing);
  }
  keys.check("retexture_video", runJson(dir, "retexture video --video clip --key-frames 0,2 --mask-key 0:roi.png "
                                             "--mask-key 2:roi.png --texture texture.png --morph 0:1 -o rv --quiet"));

  // transfer (a given camera, and an estimated one), then propagate.
  writeTransferScene(dir, 128);
  const json tj = runJson(dir, std::string("transfer --image photo.png --shape chair.obj --camera camera.json -o out "
                                           "--quiet") + kFastTransfer);
  keys.check("transfer", tj);
  keys.check("camera", parseJson(readBytes(dir / "out" / "camera.json")));  // the file as written
  keys.check("transfer", runJson(dir, std::string("transfer --image photo.png --shape chair.obj -o out_est --quiet") +
                                          kFastTransfer));
  fs::copy_file(dir / "chair.obj", dir / "other.obj");
  keys.check("propagate", runJson(dir, "propagate --from out --shapes other.obj -o coll --quiet"));
  keys.check("colorize", runJson(dir, "colorize --image photo.png --shape chair.obj --camera camera.json -o col --quiet "
                                      "--view-size 64 --atlas-size 128"));
  keys.check("colorize", runJson(dir, "colorize --image photo.png --shape chair.obj -o col_est --quiet --view-size 64 "
                                      "--atlas-size 128"));
  keys.check("colorize", runJson(dir, "colorize --image photo.png --shape chair.obj --camera camera.json -o col_sdf --quiet "
                                      "--view-size 64 --atlas-size 128 --segment sdf"));  // sdf_segmentation
  {  // insert: a box on the chair of that transfer
    const transfer::InsertSource src = transfer::loadInsertSource(dir / "out");
    const cv::Point at = transfer::upFacingPixel(testContext(), src.shape, src.camera, src.basis.up);
    io::writeMesh(dir / "box.obj", transfer::boxMesh(cv::Vec3d::all(0.06 * src.basis.rig.radius)));
    keys.check("insert", runJson(dir, fmt::format("insert --from out --image photo.png --object box.obj --at {},{} "
                                                  "-o inserted.png --quiet", at.x, at.y)));
  }
  keys.check("demo", runJson(dir, "demo -o demo --quiet"));
  keys.check("camera", geom::cameraToJson(geom::readCamera(dir / "cam.json")));
  // batch (issue 25): a run with a failing job (exit 1), a shard, a dry run.
  writeBytes(dir / "batch.json", R"({"retex_batch": 1, "jobs": [
      {"name": "a", "command": "synth", "options": {"--exemplar": "ex.png", "--size": "16x16"}},
      {"name": "b", "command": "synth", "options": {"--exemplar": "ex.png", "--size": "16x16", "--method": "nope"}}]})");
  {
    const CommandResult r = retexIn(dir, "batch batch.json -o batch_out --quiet --json");
    CHECK(r.exit_code == 1);
    keys.check("batch", parseJson(r.out));
  }
  keys.check("batch", runJson(dir, "batch batch.json -o batch_shard --shard 0/2 --quiet"));
  keys.check("batch", runJson(dir, "batch batch.json -o batch_dry --dry-run"));
  keys.checkCoverage({});
}

TEST_CASE("transfer, propagate, retexture image and render --lights draw progress on a terminal, none with --quiet",
          "[cli][progress][slow]") {
  if (!haveScript()) return;
  const fs::path dir = freshTempDir("progress_tty");
  writeBytes(dir / "cube.obj", kCube);
  struct Case {
    std::string args, label;
  };
  writeRetextureScene(dir, "photo_rt.png");
  writeTransferScene(dir, 128);
  const std::vector<Case> cases = {
      {"render --mesh cube.obj --view 1 --size 32x32 --lights 3 -o lit{}.exr", "render"},
      {"retexture image --image photo_rt.png --mask roi.png --texture texture.png -o rt{}.png", "retexture"},
      {std::string("transfer --image photo.png --shape chair.obj --camera camera.json -o out{}") + kFastTransfer,
       "transfer"},
      {"propagate --from out --shapes chair.obj -o coll{}", "propagate"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const CommandResult tty = onTerminal(dir, fmt::format(fmt::runtime(c.args), ""));
    INFO(tty.out);
    REQUIRE(tty.exit_code == 0);
    CHECK(tty.out.find("\r" + c.label + " [") != std::string::npos);
    const CommandResult quiet = onTerminal(dir, fmt::format(fmt::runtime(c.args), "_q") + " --quiet");
    INFO(quiet.out);
    REQUIRE(quiet.exit_code == 0);
    CHECK(quiet.out.find("\r" + c.label + " [") == std::string::npos);
    // Not a terminal: no progress either.
    const CommandResult piped = retexIn(dir, fmt::format(fmt::runtime(c.args), "_p"));
    REQUIRE(piped.exit_code == 0);
    CHECK(piped.err.find("\r" + c.label) == std::string::npos);
  }
}

TEST_CASE("a COLMAP text model is a --camera: render and transfer, by folder, images.txt or #NAME",
          "[cli][colmap]") {
  const fs::path dir = freshTempDir("colmap_cli");
  writeTransferScene(dir, 128);
  const geom::Camera cam = geom::readCamera(dir / "camera.json");
  writeColmap(dir / "sparse", cam, "frames/photo.png");
  // The JSON camera's render is the reference.
  const std::string render = "render --mesh chair.obj -o {} --aov depth,face --quiet --camera ";
  REQUIRE(retexIn(dir, fmt::format(fmt::runtime(render), "json.exr") + "camera.json").exit_code == 0);
  const io::ExrImage ref = io::readExr(dir / "json.exr");
  for (const std::string& spec : {std::string("sparse --camera-image frames/photo.png"),
                                  std::string("sparse/ --camera-image photo.png"),
                                  std::string("sparse/images.txt#frames/photo.png"),
                                  std::string("sparse/cameras.txt --camera-image photo.png")}) {
    CAPTURE(spec);
    const CommandResult r = retexIn(dir, fmt::format(fmt::runtime(render), "colmap.exr") + spec);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const io::ExrImage got = io::readExr(dir / "colmap.exr");
    // The same pixels (the rotation went through a quaternion: a rounding may move an edge pixel).
    CHECK(cv::countNonZero(got.channel("face") != ref.channel("face")) <= 2);
    cv::Mat d0 = ref.channel("depth"), d1 = got.channel("depth");
    cv::patchNaNs(d0, 0);
    cv::patchNaNs(d1, 0);
    d0.setTo(0, d0 > 1e30);
    d1.setTo(0, d1 > 1e30);
    CHECK(cv::countNonZero(cv::abs(d0 - d1) > 1e-4) <= 2);
  }
  // Distortion: warned about, the pinhole part used.
  writeColmap(dir / "radial", cam, "photo.png", "SIMPLE_RADIAL");
  const CommandResult radial = retexIn(dir, fmt::format(fmt::runtime(render), "radial.exr") + "radial#photo.png");
  INFO(radial.err);
  CHECK(radial.exit_code == 0);
  CHECK(radial.err.find("distortion [0.05], which is ignored") != std::string::npos);
  // transfer takes it too (the same figures as with the JSON camera).
  const CommandResult t = retexIn(dir, std::string("transfer --image photo.png --shape chair.obj --camera "
                                                   "sparse/images.txt --camera-image photo.png -o out --json --quiet") +
                                           kFastTransfer);
  INFO(t.err);
  REQUIRE(t.exit_code == 0);
  const json tj = parseJson(t.out);
  CHECK_FALSE(tj["camera_estimated"].get<bool>());
  CHECK(std::abs(tj["camera"]["K"][0][0].get<double>() - cam.K(0, 0)) < 1e-9);

  // Bad models: exit 2 naming the file, nothing written.
  fs::create_directories(dir / "bad");
  fs::copy_file(dir / "sparse" / "cameras.txt", dir / "bad" / "cameras.txt");
  writeBytes(dir / "bad" / "images.txt", "3 1 0 0 0 0 0 3 1 photo.png\n");  // truncated: no points line
  fs::create_directories(dir / "lonely");
  fs::copy_file(dir / "sparse" / "images.txt", dir / "lonely" / "images.txt");
  fs::create_directories(dir / "fisheye");
  writeBytes(dir / "fisheye" / "cameras.txt", "1 OPENCV_FISHEYE 128 128 100 100 64 64 0 0 0 0\n");
  writeBytes(dir / "fisheye" / "images.txt", "3 1 0 0 0 0 0 3 1 photo.png\n\n");
  const auto before = listDir(dir);
  struct Case {
    std::string spec, subject, needle;
  };
  const std::string bad = (dir / "bad" / "images.txt").string();
  const std::vector<Case> cases = {
      {"bad", bad, "truncated"},
      {"lonely --camera-image frames/photo.png", (dir / "lonely" / "cameras.txt").string(), "does not exist"},
      {"missing/images.txt", (dir / "missing" / "images.txt").string(), "does not exist"},
      {"sparse", (dir / "sparse" / "images.txt").string(), "choose one with --camera-image"},
      {"sparse#nope.png", (dir / "sparse" / "images.txt").string(), "no image named 'nope.png'"},
      {"sparse#photo.png --camera-image photo.png", "--camera-image", "chosen twice"},
      {"fisheye", (dir / "fisheye" / "cameras.txt").string(), "OPENCV_FISHEYE"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.spec);
    // Absolute paths, so the message names the file as the test knows it.
    const std::string spec = quote(dir / c.spec.substr(0, c.spec.find(' '))) +
                             (c.spec.find(' ') == std::string::npos ? "" : c.spec.substr(c.spec.find(' ')));
    requireBadInput(retexIn(dir, "render --mesh chair.obj -o fail.exr --camera " + spec), c.subject, c.needle);
    CHECK(listDir(dir) == before);
  }
}

}  // namespace retex::test
