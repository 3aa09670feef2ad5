// End-to-end tests of the retex CLI: help/version, exit codes and error lines,
// device selection, the demo's outputs, and `info` / `convert` on good and bad files.
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "io/exr.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "cli_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A 16x12 RGB gradient with a blue ramp (8-bit exact values).
cv::Mat testImage() {
  cv::Mat img(12, 16, CV_32FC3);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      img.at<cv::Vec3f>(y, x) = {float(x * 16) / 255.0f, float(y * 20) / 255.0f, float((x + y) * 7) / 255.0f};
  return img;
}

// A unit cube with two groups: "lid" (top, 2 triangles) and "body" (the rest, 10 triangles), with UVs.
const char* kCubeObj =
    "# cube with two parts\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "g body\n"
    "f 1/1 4/4 3/3 2/2\n"
    "f 1/1 2/2 6/3 5/4\n"
    "f 2/1 3/2 7/3 6/4\n"
    "f 3/1 4/2 8/3 7/4\n"
    "f 4/1 1/2 5/3 8/4\n"
    "g lid\n"
    "f 5/1 6/2 7/3 8/4\n";

struct Fixtures {
  fs::path dir, png, exr, obj;
};

Fixtures goodFixtures(const std::string& tag) {
  Fixtures f;
  f.dir = freshTempDir(tag);
  f.png = f.dir / "image.png";
  f.exr = f.dir / "depth.exr";
  f.obj = f.dir / "cube.obj";
  io::writeImage(f.png, testImage());
  cv::Mat depth(8, 10, CV_32FC2);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) depth.at<cv::Vec2f>(y, x) = {float(x) * 0.5f - 1.0f, 100.0f + float(y)};
  io::writeExr(f.exr, depth, {"depth", "z.mask"});
  writeBytes(f.obj, kCubeObj);
  return f;
}

}  // namespace

// ---------------------------------------------------------------- help, version, parse errors

TEST_CASE("retex --help lists every command and --version prints the version", "[cli]") {
  auto help = retex("--help");
  CHECK(help.exit_code == 0);
  for (const char* cmd : {"devices", "demo", "info", "convert", "render"}) {
    INFO(cmd);
    CHECK(help.out.find(std::string("  ") + cmd) != std::string::npos);
  }
  auto version = retex("--version");
  CHECK(version.exit_code == 0);
  CHECK(version.out.find("retex 0.1.0") != std::string::npos);
}

TEST_CASE("every subcommand has --help with an example and the common flags", "[cli]") {
  for (const char* cmd : {"devices", "demo", "info", "convert", "render"}) {
    INFO(cmd);
    auto r = retex(std::string(cmd) + " --help");
    CHECK(r.exit_code == 0);
    CHECK(r.out.find("Example") != std::string::npos);
    CHECK(r.out.find(std::string("retex ") + cmd) != std::string::npos);
    for (const char* flag : {"--device", "--seed", "--quiet", "--json"}) CHECK(r.out.find(flag) != std::string::npos);
  }
}

TEST_CASE("unknown subcommands, unknown flags and missing arguments exit 2 with an error line", "[cli]") {
  for (const char* args : {"no-such-command", "devices --no-such-flag", "demo --bogus 3", "", "info",
                           "convert only-one.png", "devices --seed notanumber"}) {
    INFO("retex " << args);
    auto r = retex(args);
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 2);
    CHECK(startsWith(r.err, "error: "));
  }
}

// ---------------------------------------------------------------- devices

TEST_CASE("retex devices lists devices and the auto pick, as text and as JSON", "[cli]") {
  auto text = retex("devices");
  INFO("stderr: " << text.err);
  REQUIRE(text.exit_code == 0);
  CHECK(text.out.find("platform 0:") != std::string::npos);
  CHECK(text.out.find("auto picks ") != std::string::npos);

  auto json = retex("devices --json");
  REQUIRE(json.exit_code == 0);
  nlohmann::json j = parseJson(json.out);
  REQUIRE(j["devices"].is_array());
  REQUIRE(!j["devices"].empty());
  REQUIRE(j["auto"].is_string());
  bool auto_listed = false;
  for (const auto& d : j["devices"]) {
    CHECK(!d["name"].get<std::string>().empty());
    CHECK(d["compute_units"].get<int>() > 0);
    auto_listed = auto_listed || d["id"] == j["auto"];
  }
  CHECK(auto_listed);
  CHECK(text.out.find("auto picks " + j["auto"].get<std::string>()) != std::string::npos);
}

TEST_CASE("an unknown --device or RETEX_DEVICE is bad input naming its source and listing devices", "[cli]") {
  auto listing = retex("devices --json");
  REQUIRE(listing.exit_code == 0);
  const std::string some_device = parseJson(listing.out)["devices"][0]["name"].get<std::string>();
  const fs::path dir = freshTempDir("cli_bad_device");

  for (const std::string& cmd : std::vector<std::string>{"devices", "demo --quiet -o " + quote(dir / "demo")}) {
    INFO(cmd);
    auto flag = retex(cmd + " --device no-such-device");
    INFO("stderr: " << flag.err);
    CHECK(flag.exit_code == 2);
    CHECK(firstLine(flag.err) == "error: no OpenCL device matches 'no-such-device' (--device)");
    CHECK(flag.err.find("available devices:") != std::string::npos);
    CHECK(flag.err.find(some_device) != std::string::npos);

    auto env = runCommand("RETEX_DEVICE=no-such-device " + quote(retexBinary()) + " " + cmd);
    INFO("stderr: " << env.err);
    CHECK(env.exit_code == 2);
    CHECK(firstLine(env.err) == "error: no OpenCL device matches 'no-such-device' (RETEX_DEVICE)");
    CHECK(env.err.find(some_device) != std::string::npos);
  }
  // --device wins over RETEX_DEVICE.
  auto both = runCommand("RETEX_DEVICE=no-such-device " + quote(retexBinary()) + " devices --device auto");
  CHECK(both.exit_code == 0);
  // The demo failed before producing anything.
  CHECK(!fs::exists(dir / "demo" / "summary.json"));
}

TEST_CASE("no OpenCL platform at all is a clean runtime error", "[cli]") {
  const fs::path empty = freshTempDir("cli_no_icd");
  for (const char* cmd : {"devices", "demo --quiet"}) {
    INFO(cmd);
    auto r = runCommand("cd " + quote(empty) + " && OCL_ICD_VENDORS=" + quote(empty) + " " + quote(retexBinary()) +
                        " " + cmd);
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 1);
    CHECK(startsWith(r.err, "error: no OpenCL platform found"));
    CHECK(r.err.find("OCL_ICD_VENDORS") != std::string::npos);
  }
}

// ---------------------------------------------------------------- demo

TEST_CASE("retex demo writes its outputs and a summary, deterministically", "[cli]") {
  const fs::path work = freshTempDir("cli_demo");
  auto first = retexIn(work, "demo --quiet");
  INFO("stderr: " << first.err);
  REQUIRE(first.exit_code == 0);
  CHECK(first.err.find("[retex] info:") == std::string::npos);  // --quiet
  CHECK(first.out.find("retex demo: wrote") != std::string::npos);

  const fs::path out = work / "out" / "demo";
  REQUIRE(fs::is_regular_file(out / "summary.json"));
  nlohmann::json s = parseJson(readBytes(out / "summary.json"));
  CHECK(s["device"]["name"].is_string());
  REQUIRE(s["timings_ms"].is_object());
  for (const char* stage : {"pyramid", "color", "remap"}) {
    INFO(stage);
    REQUIRE(s["timings_ms"].contains(stage));
    CHECK(s["timings_ms"][stage].get<double>() >= 0.0);
  }
  REQUIRE(s["quality"].is_object());
  int twins = 0;
  for (auto it = s["quality"].begin(); it != s["quality"].end(); ++it) {
    if (it.key().find("kernel_vs_twin") == std::string::npos) continue;
    INFO(it.key());
    CHECK(it.value().get<double>() < 1e-3);
    ++twins;
  }
  CHECK(twins >= 4);
  // The main job: the photo -> shape transfer and its propagation to the generated collection.
  for (const char* f : {"transfer/shape.glb", "transfer/textures/groups.json", "transfer/illumination.json",
                        "transfer/shading.exr", "transfer/renders/estimated_view.png", "collection/wide.obj",
                        "collection/tapered.obj", "propagate/summary.json", "propagate/wide/shape.glb",
                        "propagate/tapered/renders/novel_view.png"}) {
    INFO(f);
    CHECK(fs::exists(out / f));
  }
  CHECK(s["quality"]["transfer_material_groups"].get<double>() >= 1);
  CHECK(s["quality"]["propagate_meshes"].get<double>() == 2);
  CHECK(first.out.find("transfer/renders/estimated_view.png") != std::string::npos);
  REQUIRE(s["outputs"].is_object());
  CHECK(s["outputs"].size() >= 8);
  for (auto it = s["outputs"].begin(); it != s["outputs"].end(); ++it) {
    const fs::path file = out / it.value().get<std::string>();
    INFO(it.key() << " -> " << file);
    REQUIRE(fs::is_regular_file(file));
    CHECK(fs::file_size(file) > 0);
  }
  CHECK(hiddenFiles(work).empty());

  // Interrupted (issue 18): nothing of a fresh output appears, a previous output stays as it was.
  const std::string before = readBytes(out / "summary.json");
  for (const char* point : {"demo.remap:INT", "demo.synth_quilt:TERM"}) {
    INFO(point);
    const std::string env = std::string("RETEX_TEST_STOP_AT=") + point + " ";
    auto fresh = runCommand("cd " + quote(work) + " && " + env + quote(retexBinary()) + " demo --quiet -o cut");
    CHECK((fresh.exit_code == 130 || fresh.exit_code == 143));
    CHECK_FALSE(fs::exists(work / "cut"));
    auto again = runCommand("cd " + quote(work) + " && " + env + quote(retexBinary()) + " demo --quiet");
    CHECK(again.exit_code == fresh.exit_code);
    CHECK(readBytes(out / "summary.json") == before);
    CHECK(fs::is_regular_file(out / "propagate" / "wide" / "shape.glb"));
    CHECK(hiddenFiles(work).empty());
    CHECK(hiddenFiles(out).empty());
  }

  // -o elsewhere, --json on stdout, logs on stderr without --quiet; same quality figures.
  const fs::path other = work / "elsewhere" / "nested";
  auto second = retexIn(work, "demo --json -o " + quote(other));
  INFO("stderr: " << second.err);
  REQUIRE(second.exit_code == 0);
  CHECK(second.err.find("[retex] info:") != std::string::npos);
  nlohmann::json printed = parseJson(second.out);
  nlohmann::json s2 = parseJson(readBytes(other / "summary.json"));
  CHECK(printed == s2);
  CHECK(s2["quality"] == s["quality"]);
  CHECK(fs::file_size(other / "input.png") == fs::file_size(out / "input.png"));
  CHECK(hiddenFiles(other).empty());
}

TEST_CASE("retex demo with an output directory that cannot be created is a runtime failure", "[cli]") {
  auto r = retex("demo --quiet -o /proc/retex-nope/demo");
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 1);
  CHECK(startsWith(r.err, "error: "));
  CHECK(firstLine(r.err).find("/proc/retex-nope") != std::string::npos);
  CHECK(!fs::exists("/proc/retex-nope"));
}

// ---------------------------------------------------------------- info and convert: bad input

TEST_CASE("info and convert reject every kind of bad file with exit 2 and leave no output", "[cli]") {
  const Fixtures good = goodFixtures("cli_bad");
  const fs::path dir = good.dir / "bad";
  fs::create_directories(dir);
  const std::string png_bytes = readBytes(good.png);
  const std::string exr_bytes = readBytes(good.exr);
  REQUIRE(png_bytes.size() > 40);

  fs::create_directories(dir / "folder.png");
  writeBytes(dir / "empty.png", "");
  writeBytes(dir / "empty.obj", "");
  writeBytes(dir / "truncated.png", png_bytes.substr(0, png_bytes.size() / 2));
  writeBytes(dir / "text.png", "this is not a picture\n");
  writeBytes(dir / "garbage.exr", std::string("\x76\x2f\x31\x01", 4) + std::string(200, '\x5a'));
  writeBytes(dir / "truncated.exr", exr_bytes.substr(0, exr_bytes.size() / 2));
  writeBytes(dir / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
  writeBytes(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  writeBytes(dir / "nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  {
    const fs::path ply = dir / "whole.ply";
    io::writeMesh(ply, io::readMesh(good.obj));  // binary little-endian by default
    const std::string bytes = readBytes(ply);
    const size_t header = bytes.find("end_header\n") + 11;
    REQUIRE(bytes.find("binary_little_endian") != std::string::npos);
    REQUIRE(bytes.size() > header + 20);
    writeBytes(dir / "truncated.ply", bytes.substr(0, header + (bytes.size() - header) / 2));
    fs::remove(ply);
  }
  writeBytes(dir / "notes.txt", "hello\n");

  struct Case {
    std::string file;      // under dir
    std::string subject;   // what the error names (file, or file:line)
    std::string needle;    // part of the message
  };
  const std::vector<Case> cases = {
      {"missing.png", "missing.png", "does not exist"},
      {"missing.obj", "missing.obj", "does not exist"},
      {"folder.png", "folder.png", "directory"},
      {"empty.png", "empty.png", "empty"},
      {"empty.obj", "empty.obj", "empty"},
      {"truncated.png", "truncated.png", "truncated PNG"},
      {"text.png", "text.png", "not a recognised image"},
      {"garbage.exr", "garbage.exr", "OpenEXR"},
      {"truncated.exr", "truncated.exr", "OpenEXR"},
      {"nan.obj", "nan.obj:2", "nan"},
      {"range.obj", "range.obj", "7"},
      {"nofaces.obj", "nofaces.obj", "mesh has no faces"},
      {"truncated.ply", "truncated.ply", "truncated"},
      {"notes.txt", "notes.txt", "unsupported"},
  };
  const fs::path out_dir = good.dir / "converted";
  fs::create_directories(out_dir);
  for (const auto& c : cases) {
    const fs::path file = dir / c.file;
    INFO("file: " << c.file);
    {
      INFO("retex info");
      requireBadInput(retex("info " + quote(file)), (dir / c.subject).string(), c.needle);
    }
    {
      INFO("retex info --json with a good file first");
      auto r = retex("info --json " + quote(good.png) + " " + quote(file));
      requireBadInput(r, (dir / c.subject).string(), c.needle);
      CHECK(r.out.empty());  // no half JSON document
    }
    const bool mesh = c.file.ends_with(".obj") || c.file.ends_with(".ply");
    const std::vector<std::string> exts =
        mesh ? std::vector<std::string>{".ply", ".glb", ".obj"} : std::vector<std::string>{".exr", ".png"};
    for (const auto& ext : exts) {
      const fs::path target = out_dir / (fs::path(c.file).stem().string() + "-out" + ext);
      INFO("retex convert -> " << target);
      // --textured only where it applies (a mesh to .obj): elsewhere it is an error of its own.
      const std::string flag = mesh && ext == ".obj" ? "--textured " : "";
      requireBadInput(retex("convert " + flag + quote(file) + " " + quote(target)), (dir / c.subject).string(),
                      c.needle);
    }
  }
  CHECK(listDir(out_dir).empty());  // no output, no temporaries, no .mtl
}

TEST_CASE("convert rejects unsupported format pairs, naming the output", "[cli]") {
  const Fixtures f = goodFixtures("cli_pairs");
  const fs::path out = f.dir / "out";
  struct Pair {
    fs::path in;
    std::string out_name, message;
  };
  const std::vector<Pair> pairs = {
      {f.png, "x.obj", "cannot convert .png to .obj"},
      {f.exr, "x.glb", "cannot convert .exr to .glb"},
      {f.obj, "x.png", "cannot convert .obj to .png"},
      {f.obj, "x.gltf", "cannot convert .obj to .gltf"},
      {f.png, "noext", "cannot convert .png to (no extension)"},
  };
  for (const auto& p : pairs) {
    INFO(p.in << " -> " << p.out_name);
    auto r = retex("convert " + quote(p.in) + " " + quote(out / p.out_name));
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 2);
    CHECK(firstLine(r.err) == "error: " + p.message + " (" + (out / p.out_name).string() + ")");
  }
  // Unknown input type names the input.
  writeBytes(f.dir / "a.bmp", "BM");
  requireBadInput(retex("convert " + quote(f.dir / "a.bmp") + " " + quote(out / "a.png")), (f.dir / "a.bmp").string(),
                  "unsupported input file type '.bmp'");
  // Converting a file onto itself is refused and leaves it intact.
  const std::string before = readBytes(f.obj);
  requireBadInput(retex("convert " + quote(f.obj) + " " + quote(f.obj)), f.obj.string(), "is the input file");
  CHECK(readBytes(f.obj) == before);
  CHECK(!fs::exists(out));
}

// ---------------------------------------------------------------- info and convert: good input

TEST_CASE("retex info describes images, EXR channels and meshes with parts", "[cli]") {
  const Fixtures f = goodFixtures("cli_info");
  auto text = retex("info " + quote(f.png) + " " + quote(f.exr) + " " + quote(f.obj));
  INFO("stderr: " << text.err);
  REQUIRE(text.exit_code == 0);
  CHECK(text.out.find(f.png.string() + ": image") != std::string::npos);
  CHECK(text.out.find("16 x 12, 3 channels") != std::string::npos);
  CHECK(text.out.find("z.mask") != std::string::npos);
  CHECK(text.out.find(f.obj.string() + ": mesh") != std::string::npos);
  CHECK(text.out.find("8 vertices, 12 faces, 2 parts") != std::string::npos);
  CHECK(text.out.find("manifold") != std::string::npos);

  auto json = retex("info --json " + quote(f.png) + " " + quote(f.exr) + " " + quote(f.obj));
  REQUIRE(json.exit_code == 0);
  nlohmann::json j = parseJson(json.out);
  REQUIRE(j["files"].size() == 3);

  const auto& png = j["files"][0];
  CHECK(png["kind"] == "image");
  CHECK(png["file"] == f.png.string());
  CHECK(png["width"] == 16);
  CHECK(png["height"] == 12);
  REQUIRE(png["channels"].size() == 3);
  CHECK(png["channels"][0]["name"] == "R");
  CHECK(png["channels"][0]["min"].get<double>() == Approx(0.0));
  CHECK(png["channels"][0]["max"].get<double>() == Approx(240.0 / 255.0));
  CHECK(png["channels"][1]["max"].get<double>() == Approx(220.0 / 255.0));

  const auto& exr = j["files"][1];
  CHECK(exr["kind"] == "image");
  CHECK(exr["format"] == "exr");
  CHECK(exr["width"] == 10);
  CHECK(exr["height"] == 8);
  REQUIRE(exr["channels"].size() == 2);
  CHECK(exr["channels"][0]["name"] == "depth");
  CHECK(exr["channels"][0]["min"].get<double>() == Approx(-1.0));
  CHECK(exr["channels"][0]["max"].get<double>() == Approx(3.5));
  CHECK(exr["channels"][1]["name"] == "z.mask");
  CHECK(exr["channels"][1]["min"].get<double>() == Approx(100.0));
  CHECK(exr["channels"][1]["max"].get<double>() == Approx(107.0));

  const auto& obj = j["files"][2];
  CHECK(obj["kind"] == "mesh");
  CHECK(obj["vertices"] == 8);
  CHECK(obj["faces"] == 12);
  CHECK(obj["has_uvs"] == true);
  CHECK(obj["has_normals"] == false);
  CHECK(obj["manifold"] == true);
  CHECK(obj["load"]["polygons_triangulated"] == 6);
  REQUIRE(obj["parts"].size() == 2);
  CHECK(obj["parts"][0]["name"] == "body");
  CHECK(obj["parts"][0]["faces"] == 10);
  CHECK(obj["parts"][1]["name"] == "lid");
  CHECK(obj["parts"][1]["faces"] == 2);
  CHECK(obj["bounds"]["min"] == nlohmann::json::array({0.0, 0.0, 0.0}));
  CHECK(obj["bounds"]["max"] == nlohmann::json::array({1.0, 1.0, 1.0}));
}

TEST_CASE("retex info reports a non-manifold mesh", "[cli]") {
  const fs::path dir = freshTempDir("cli_info_nonmanifold");
  // Two triangles touching at a single vertex (a bow tie): not manifold.
  writeBytes(dir / "bowtie.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv -1 0 0\nv 0 -1 0\nf 1 2 3\nf 1 4 5\n");
  auto r = retex("info --json " + quote(dir / "bowtie.obj"));
  INFO("stderr: " << r.err);
  REQUIRE(r.exit_code == 0);
  nlohmann::json j = parseJson(r.out);
  CHECK(j["files"][0]["manifold"] == false);
  CHECK(!j["files"][0]["manifold_report"].get<std::string>().empty());
  auto text = retex("info " + quote(dir / "bowtie.obj"));
  CHECK(text.out.find("not manifold") != std::string::npos);
}

TEST_CASE("convert round-trips PNG -> EXR -> PNG exactly", "[cli]") {
  const Fixtures f = goodFixtures("cli_convert_image");
  const fs::path exr = f.dir / "out" / "image.exr", png = f.dir / "out" / "back.png";
  auto a = retex("convert --json " + quote(f.png) + " " + quote(exr));
  INFO("stderr: " << a.err);
  REQUIRE(a.exit_code == 0);
  nlohmann::json j = parseJson(a.out);
  CHECK(j["input"] == f.png.string());
  CHECK(j["output"] == exr.string());
  CHECK(j["kind"] == "image");
  CHECK(j["written"] == nlohmann::json::array({exr.string()}));
  const io::ExrImage e = io::readExr(exr);
  CHECK(e.channels == std::vector<std::string>{"B", "G", "R"});

  auto b = retex("convert " + quote(exr) + " " + quote(png));
  REQUIRE(b.exit_code == 0);
  CHECK(b.out.find("wrote " + png.string()) != std::string::npos);
  const cv::Mat original = io::readImage(f.png), back = io::readImage(png);
  REQUIRE(back.size() == original.size());
  REQUIRE(back.type() == original.type());
  CHECK(cv::norm(original, back, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(original, testImage(), cv::NORM_INF) < 1e-6);
  CHECK(hiddenFiles(f.dir).empty());
}

TEST_CASE("convert turns meshes into PLY, OFF, GLB and textured OBJ, keeping parts", "[cli]") {
  const Fixtures f = goodFixtures("cli_convert_mesh");
  const fs::path out = f.dir / "out";

  auto ply = retex("convert --json " + quote(f.obj) + " " + quote(out / "cube.ply"));
  INFO("stderr: " << ply.err);
  REQUIRE(ply.exit_code == 0);
  CHECK(parseJson(ply.out)["parts"] == nlohmann::json::array({"body", "lid"}));
  const io::Mesh m = io::readMesh(out / "cube.ply");
  CHECK(m.part_names == std::vector<std::string>{"body", "lid"});
  CHECK(m.partFaceCounts() == std::vector<size_t>{10, 2});
  CHECK(m.has_uvs);
  CHECK(m.vertexCount() == 8);

  REQUIRE(retex("convert " + quote(out / "cube.ply") + " " + quote(out / "cube.off")).exit_code == 0);
  CHECK(io::readMesh(out / "cube.off").faceCount() == 12);

  auto glb = retex("convert " + quote(f.obj) + " " + quote(out / "cube.glb"));
  REQUIRE(glb.exit_code == 0);
  const std::string bytes = readBytes(out / "cube.glb");
  REQUIRE(bytes.size() > 20);
  CHECK(bytes.substr(0, 4) == "glTF");
  CHECK(bytes.find("\"lid\"") != std::string::npos);

  auto textured = retex("convert --textured --json " + quote(out / "cube.ply") + " " + quote(out / "tex" / "cube.obj"));
  INFO("stderr: " << textured.err);
  REQUIRE(textured.exit_code == 0);
  nlohmann::json j = parseJson(textured.out);
  CHECK(j["kind"] == "textured_mesh");
  CHECK(j["written"].size() == 2);
  REQUIRE(fs::is_regular_file(out / "tex" / "cube.mtl"));
  CHECK(readBytes(out / "tex" / "cube.obj").find("mtllib cube.mtl") != std::string::npos);
  CHECK(readBytes(out / "tex" / "cube.mtl").find("newmtl lid") != std::string::npos);
  CHECK(io::readMesh(out / "tex" / "cube.obj").part_names == std::vector<std::string>{"body", "lid"});
  CHECK(hiddenFiles(f.dir).empty());
}

TEST_CASE("convert into a location that cannot be written is a runtime failure with no output", "[cli]") {
  const Fixtures f = goodFixtures("cli_convert_unwritable");
  writeBytes(f.dir / "plain-file", "x");
  for (const char* name : {"a.exr", "a.png", "a.ply", "a.glb"}) {
    const fs::path target = f.dir / "plain-file" / name;  // parent is a regular file
    const std::string_view n = name;
    const fs::path in = n.ends_with(".exr") || n.ends_with(".png") ? f.png : f.obj;
    INFO(in << " -> " << target);
    auto r = retex("convert " + quote(in) + " " + quote(target));
    INFO("stderr: " << r.err);
    CHECK(r.exit_code == 1);
    CHECK(startsWith(r.err, "error: "));
    CHECK(firstLine(r.err).find(f.dir.string() + "/plain-file") != std::string::npos);
  }
  CHECK(readBytes(f.dir / "plain-file") == "x");
  CHECK(listDir(f.dir) == std::set<std::string>{"cube.obj", "depth.exr", "image.png", "plain-file"});
}

TEST_CASE("the quiet flag suppresses info log lines", "[cli]") {
  const Fixtures f = goodFixtures("cli_quiet");
  auto loud = retex("convert " + quote(f.png) + " " + quote(f.dir / "a.exr"));
  REQUIRE(loud.exit_code == 0);
  CHECK(loud.err.find("[retex] info:") != std::string::npos);
  auto quiet = retex("convert --quiet " + quote(f.png) + " " + quote(f.dir / "b.exr"));
  REQUIRE(quiet.exit_code == 0);
  CHECK(quiet.err.find("[retex] info:") == std::string::npos);
  CHECK(fs::is_regular_file(f.dir / "b.exr"));
}

TEST_CASE("RETEX_PROFILE prints per-kernel device times at exit", "[cli]") {
  const fs::path work = freshTempDir("cli_profile");
  auto r = runCommand("cd " + quote(work) + " && RETEX_PROFILE=1 " + quote(retexBinary()) + " demo --quiet");
  INFO("stderr: " << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.find("retex profile (device time per kernel)") != std::string::npos);
  for (const char* k : {"pyr_down", "pyr_up", "remap_bilinear", "rgb_to_lab", "ycbcr_to_rgb"}) {
    CAPTURE(k);
    CHECK(r.err.find(k) != std::string::npos);
  }
  auto quiet = retexIn(work, "demo --quiet -o again");
  CHECK(quiet.err.find("retex profile") == std::string::npos);  // off unless asked for
}

TEST_CASE("a kernel that fails to build is a runtime failure carrying the build log", "[cli]") {
  const fs::path work = freshTempDir("cli_buildfail");
  const fs::path kernels = work / "kernels";
  fs::copy(sourceDir() / "kernels", kernels, fs::copy_options::recursive);
  {
    std::ofstream broken(kernels / "imgproc" / "pyramid.cl", std::ios::app);
    broken << "\n__kernel void oops(__global float* a) { a[0] = not_declared_anywhere; }\n";
  }
  auto r = runCommand("cd " + quote(work) + " && RETEX_CL_CACHE=0 RETEX_KERNEL_DIR=" + quote(kernels) + " " +
                      quote(retexBinary()) + " demo --quiet");
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 1);
  // (PoCL's compiler prints its own "N error generated." line first.)
  CHECK(r.err.find("error: OpenCL program 'imgproc/pyramid' failed to build with options [-cl-std=CL1.2 -DCH=4]") !=
        std::string::npos);
  CHECK(r.err.find("not_declared_anywhere") != std::string::npos);  // the build log
  CHECK(r.err.find("pyramid.cl") != std::string::npos);             // #line markers name the file
  CHECK_FALSE(fs::exists(work / "out" / "demo" / "summary.json"));
}

TEST_CASE("progress is drawn on a terminal and never when stderr is a file or with --quiet", "[cli]") {
  const fs::path work = freshTempDir("cli_progress");
  auto plain = retexIn(work, "demo -o a");
  REQUIRE(plain.exit_code == 0);
  CHECK(plain.err.find('\r') == std::string::npos);  // not a TTY: no progress line
  // `script` gives the command a pseudo-terminal; its transcript shows what a user would see.
  if (runCommand("command -v script").exit_code != 0) {
    WARN("SKIPPED the TTY half: util-linux `script` not installed");
    return;
  }
  auto tty = runCommand("cd " + quote(work) + " && script -qec " + quote(retexBinary().string() + " demo -o b") +
                        " /dev/null");
  REQUIRE(tty.exit_code == 0);
  CHECK(tty.out.find("\rdemo [") != std::string::npos);
  auto tty_quiet = runCommand("cd " + quote(work) + " && script -qec " +
                              quote(retexBinary().string() + " demo --quiet -o c") + " /dev/null");
  REQUIRE(tty_quiet.exit_code == 0);
  CHECK(tty_quiet.out.find("\rdemo [") == std::string::npos);
}

}  // namespace retex::test
