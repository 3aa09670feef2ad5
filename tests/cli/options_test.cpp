// Issue 19, item 5: options that do not apply to the mode chosen are errors in one wording
// ("<flag> applies only to <condition>", exit 2, nothing written); CLI11 usage errors point to
// the (sub)command's help; a render that misses the mesh warns and still writes.
#include <string>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "cli_support.h"
#include "io/image.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

const char* kCube =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "g box\nf 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";

// A camera JSON of 64x48 with R = I and translation t (the cube spans [0,1]^3).
std::string cameraJson(double tx, double ty, double tz) {
  return fmt::format(
      R"({{"width": 64, "height": 48, "K": [[60, 0, 32], [0, 60, 24], [0, 0, 1]],
          "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [{}, {}, {}]}})",
      tx, ty, tz);
}

fs::path writeFixtures(const std::string& tag) {
  const fs::path dir = freshTempDir(tag);
  cv::Mat ex(32, 32, CV_32FC3);
  cv::randu(ex, 0, 1);
  io::writeImage(dir / "ex.png", ex);
  io::writeImage(dir / "mask.png", cv::Mat(32, 32, CV_8UC1, cv::Scalar(255)));
  writeBytes(dir / "cube.obj", kCube);
  writeBytes(dir / "cam.json", cameraJson(-0.5, -0.5, 4));
  return dir;
}

}  // namespace

TEST_CASE("options that do not apply to the mode chosen are errors naming the flag", "[cli][options]") {
  const fs::path dir = writeFixtures("options_unused");
  const auto before = listDir(dir);
  struct Case {
    std::string args, flag, condition;
  };
  const std::string synth = "synth --exemplar ex.png --size 32x32 -o s.png ";
  const std::string render = "render --mesh cube.obj -o r.png ";
  const std::string retexture = "retexture image --image ex.png --texture ex.png -o t.png ";
  const std::vector<Case> cases = {
      {synth + "--method quilt --orientation o.exr", "--orientation", "--method pixel"},
      {synth + "--method pixel --block 8", "--block", "--method quilt"},
      {synth + "--method optimize --overlap 2", "--overlap", "--method quilt"},
      {synth + "--method optimize --tolerance 0.2", "--tolerance", "--method quilt"},
      {synth + "--patch 5", "--patch", "--method optimize"},  // quilt is the default
      {synth + "--method pixel --source-guide ex.png --target-guide ex.png", "--source-guide", "--method optimize"},
      {synth + "--method quilt --target-guide ex.png", "--target-guide", "--method optimize"},
      {synth + "--method optimize --guide-weight 2", "--guide-weight", "guided synthesis"},
      {synth + "--method optimize --levels 2", "--levels", "--method pixel"},
      {synth + "--method quilt --neighborhood 7", "--neighborhood", "--method pixel"},
      {synth + "--method quilt --shape lshaped", "--shape", "--method pixel"},
      {synth + "--method quilt --passes 1", "--passes", "--method pixel"},
      {synth + "--method optimize --coherence-k 2", "--coherence-k", "--method pixel"},
      {synth + "--method quilt --exemplar-control ex.png --target-control ex.png", "--exemplar-control",
       "--method pixel"},
      {synth + "--method quilt --sequential", "--sequential", "--method pixel"},
      {synth + "--method pixel --control-bins 8", "--control-bins", "control maps"},
      {render + "--camera cam.json --orthographic", "--orthographic", "--view"},
      {render + "--view 1 --aov depth", "--aov", "an .exr output"},
      {"render --mesh cube.obj --view 1 -o r.exr --no-shadows", "--no-shadows", "--lights N"},
      {"render --mesh cube.obj --view 1 -o r.exr --ambient-occlusion", "--ambient-occlusion", "--lights N"},
      {render + "--view 1 --camera-image a.jpg", "--camera-image", "--camera"},
      {render + "--camera cam.json --camera-image a.jpg", "--camera-image", "a COLMAP --camera"},
      {retexture + "--uv uv.exr --mesh-spacing 5", "--mesh-spacing", "a computed UV field (without --uv)"},
      {retexture + "--uv uv.exr --light 0,0,-1", "--light", "a computed UV field (without --uv)"},
      {retexture + "--uv uv.exr --normals n.exr", "--normals", "a computed UV field (without --uv)"},
      {retexture + "--uv uv.exr --occlusion 1,1,5,5:3", "--occlusion", "a computed UV field (without --uv)"},
      {retexture + "--mask mask.png --normals n.exr --light 0,0,-1", "--light", "shape-from-shading"},
      {"uv --mesh cube.obj -o u.obj --texels-per-unit 100 --atlas-size 512", "--atlas-size", "--texels-per-unit 0"},
      {"uv --mesh cube.obj -o u.obj --preview-size 256", "--preview-size", "--preview"},
      {"convert ex.png ex.jpg --16bit", "--16bit", "a .png or .tif image output"},
      {"convert cube.obj cube.ply --textured", "--textured", "a mesh converted to .obj"},
      {"convert ex.png ex2.png --textured", "--textured", "a mesh converted to .obj"},
      {"transfer --image ex.png --shape cube.obj --camera-image a.jpg -o out", "--camera-image", "--camera"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const CommandResult r = retexIn(dir, c.args);
    // One wording everywhere: "error: <flag> applies only to <condition> (<flag>)".
    requireBadInput(r, c.flag, c.flag + " applies only to " + c.condition);
    CHECK(startsWith(r.err, "error: " + c.flag + " applies only to "));
    CHECK(listDir(dir) == before);
  }
  CHECK(hiddenFiles(dir).empty());
}

TEST_CASE("flags that apply are accepted: the same flags in their own mode run", "[cli][options]") {
  const fs::path dir = writeFixtures("options_used");
  struct Case {
    std::string args, output;
  };
  const std::vector<Case> cases = {
      {"synth --exemplar ex.png --size 24x24 --method quilt --block 8 --overlap 2 --tolerance 0.2 -o a.png", "a.png"},
      {"synth --exemplar ex.png --size 24x24 --method pixel --levels 2 --passes 1 --coherence-k 2 -o b.png", "b.png"},
      {"render --mesh cube.obj --view 1 --orthographic --size 32x32 -o c.png", "c.png"},
      {"render --mesh cube.obj --view 1 --size 32x32 --lights 2 --no-shadows --aov depth -o d.exr", "d.exr"},
      {"uv --mesh cube.obj --atlas-size 64 --preview e.png --preview-size 64 -o e.obj", "e.obj"},
      {"convert ex.png f.png --16bit", "f.png"},
      {"convert cube.obj g.obj --textured", "g.obj"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const CommandResult r = retexIn(dir, c.args + " --quiet");
    INFO(r.err);
    CHECK(r.exit_code == 0);
    CHECK(fs::exists(dir / c.output));
  }
}

TEST_CASE("usage errors point to the help of the command they happened in", "[cli][options]") {
  const fs::path dir = writeFixtures("options_usage");
  struct Case {
    std::string args, command;
  };
  const std::vector<Case> cases = {
      {"synth --exemplar ex.png --size 8x8 -o s.png --bogus", "retex synth"},   // unknown flag
      {"synth --exemplar ex.png -o s.png", "retex synth"},                      // missing required option
      {"render --mesh cube.obj --view abc -o r.png", "retex render"},           // not a number
      {"retexture image --image", "retex retexture image"},                     // wrong number of values
      {"retexture", "retex retexture"},                                         // a subcommand is required
      {"inpaint --image ex.png", "retex inpaint"},
      {"frobnicate --x", "retex"},                                              // unknown command
      {"", "retex"},                                                            // no command
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const CommandResult r = retexIn(dir, c.args);
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK(startsWith(r.err, "error: "));
    CHECK(firstLine(r.err).find("(command line)") != std::string::npos);
    CHECK(r.err.find("\nrun '" + c.command + " --help' for usage\n") != std::string::npos);
  }
}

TEST_CASE("a render that misses the mesh warns and still writes the output", "[cli][options][render]") {
  const fs::path dir = writeFixtures("options_miss");
  writeBytes(dir / "behind.json", cameraJson(-0.5, -0.5, -10));  // the cube at camera z in [-10, -9]
  writeBytes(dir / "away.json", cameraJson(100, 0, 5));          // in front, far outside the image
  for (const char* cam : {"behind.json", "away.json"}) {
    CAPTURE(cam);
    for (const char* out : {"miss.png", "miss.exr"}) {
      CAPTURE(out);
      const CommandResult r = retexIn(dir, fmt::format("render --mesh cube.obj --camera {} -o {} --json", cam, out));
      INFO(r.err);
      REQUIRE(r.exit_code == 0);
      CHECK(r.err.find("warning: the mesh covers no pixel of the image") != std::string::npos);
      CHECK(r.err.find("(--camera)") != std::string::npos);
      CHECK(parseJson(r.out)["coverage"] == 0.0);
      CHECK(fs::exists(dir / out));
    }
    // With --lights too (the basis is black: warned about as well).
    const CommandResult l = retexIn(dir, fmt::format("render --mesh cube.obj --camera {} --lights 2 -o lit.exr", cam));
    CHECK(l.exit_code == 0);
    CHECK(l.err.find("covers no pixel") != std::string::npos);
  }
  // A render that sees the mesh does not warn.
  const CommandResult hit = retexIn(dir, "render --mesh cube.obj --camera cam.json -o hit.png");
  REQUIRE(hit.exit_code == 0);
  CHECK(hit.err.find("covers no pixel") == std::string::npos);
  const CommandResult view = retexIn(dir, "render --mesh cube.obj --view 5 --size 32x32 -o view.png");
  REQUIRE(view.exit_code == 0);
  CHECK(view.err.find("covers no pixel") == std::string::npos);
}

}  // namespace retex::test
