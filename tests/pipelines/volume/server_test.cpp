// `retex volume serve` (lib/pipelines/volume/server.h) through an HTTP client: the request
// checks (forged Host, foreign Origin, non-JSON POSTs, paths outside the served folders,
// malformed strokes and regions: 4xx with a message, the server keeps answering), the
// progressive frames of a cut (the final one equal to the library's cut for the same seed:
// the code path of `retex volume cut`), labels, split, points, region edits and saving.
#include <catch2/catch.hpp>

#include <httplib.h>

#include <chrono>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "io/image.h"
#include "pipelines/volume/cut_request.h"
#include "pipelines/volume/examples.h"
#include "pipelines/volume/model.h"
#include "pipelines/volume/server.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

using json = nlohmann::json;

struct Served {
  fs::path dir, model, three;
  std::unique_ptr<volume::VolumeServer> server;
  std::unique_ptr<httplib::Client> client;
  httplib::Headers origin;
};

std::unique_ptr<Served> serve(const std::string& tag, std::uint64_t seed) {
  auto s = std::make_unique<Served>();
  s->dir = freshTempDir(tag);
  s->model = volume::writeExampleModel("fruit", s->dir / "fruit", 64, 1);
  s->three = s->dir / "three";
  fs::create_directories(s->three);
  writeBytes(s->three / "three.min.js", "// three.js stand-in for the test\n");
  volume::ServerOptions o;
  o.dir = s->dir / "fruit";
  o.three_dir = s->three;
  o.pixel_size = 1.0 / 150;
  o.levels = 3;
  o.seed = seed;
  s->server = std::make_unique<volume::VolumeServer>(testContext(), s->model, o);
  s->server->start();
  s->client = std::make_unique<httplib::Client>("127.0.0.1", s->server->port());
  s->client->set_read_timeout(60, 0);
  s->origin = {{"Origin", "http://127.0.0.1:" + std::to_string(s->server->port())}};
  return s;
}

httplib::Result postJson(Served& s, const std::string& path, const std::string& body) {
  return s.client->Post(path.c_str(), s.origin, body, "application/json");
}

int status(const httplib::Result& r) { return r ? r->status : -1; }

std::string errorOf(const httplib::Result& r) {
  if (!r) return "(no response)";
  const json j = json::parse(r->body, nullptr, false);
  return j.is_object() && j.contains("error") ? j["error"].get<std::string>() : r->body;
}

// Polls a cut's frames to the final one; returns them in order (level, region) and the last PNG.
struct Frames {
  std::vector<std::pair<int, int>> levels;
  std::string final_png;
  double final_ms = 0;
};
Frames pollToFinal(Served& s, int id) {
  Frames f;
  int after = -1;
  for (int tries = 0; tries < 400; ++tries) {
    auto r = s.client->Get(("/api/cut/" + std::to_string(id) + "/frame?after=" + std::to_string(after)).c_str());
    REQUIRE(r);
    if (r->status == 204) continue;
    REQUIRE(r->status == 200);
    after = std::stoi(r->get_header_value("X-Retex-Frame"));
    f.levels.push_back({std::stoi(r->get_header_value("X-Retex-Level")), std::stoi(r->get_header_value("X-Retex-Region"))});
    if (r->get_header_value("X-Retex-Final") == "1") {
      f.final_png = r->body;
      f.final_ms = std::stod(r->get_header_value("X-Retex-Ms"));
      return f;
    }
  }
  FAIL("no final frame");
  return f;
}

}  // namespace

TEST_CASE("volume serve refuses forged hosts, foreign origins, paths outside its folders and bad requests",
          "[volume][serve]") {
  auto s = serve("volume_serve_checks", 1);
  const std::string port = std::to_string(s->server->port());
  CAPTURE(port);
  CHECK(s->server->url() == "http://127.0.0.1:" + port + "/");

  // The page, three.js and the model.
  auto page = s->client->Get("/");
  REQUIRE(status(page) == 200);
  CHECK(page->body.find("/three/three.min.js") != std::string::npos);
  CHECK(status(s->client->Get("/app.js")) == 200);
  CHECK(status(s->client->Get("/three/three.min.js")) == 200);
  CHECK(status(s->client->Get("/files/model.json")) == 200);
  CHECK(status(s->client->Get("/api/model")) == 200);
  CHECK(status(s->client->Get("/localhost-alias", {{"Host", "localhost:" + port}})) == 404);  // allowed host, no route

  // Forged Host (DNS rebinding) and foreign Origin: 403; no Host: 400.
  auto forged = s->client->Get("/api/model", {{"Host", "evil.example:" + port}});
  CHECK(status(forged) == 403);
  CHECK(errorOf(forged).find("Host") != std::string::npos);
  CHECK(status(s->client->Get("/", {{"Host", "127.0.0.1:1"}})) == 403);
  CHECK(status(s->client->Get("/api/model", {{"Origin", "http://evil.example"}})) == 403);
  CHECK(status(s->client->Post("/api/save", {{"Origin", "http://evil.example"}}, "{}", "application/json")) == 403);
  {
    httplib::Client raw("127.0.0.1", s->server->port());  // a request line without any Host header
    httplib::Request req;
    req.method = "GET";
    req.path = "/";
    req.set_header("Host", "");
    auto r = raw.send(req);
    CHECK((status(r) == 400 || status(r) == 403));
  }
  // State-changing requests must be JSON.
  CHECK(status(s->client->Post("/api/save", s->origin, "path=x", "application/x-www-form-urlencoded")) == 415);
  CHECK(status(s->client->Delete("/api/model")) == 405);

  // Paths outside the served folder and the three.js folder.
  for (const char* p : {"/files/../three/three.min.js", "/files/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "/files//etc/passwd",
                        "/three/../fruit/model.json", "/three/%2E%2E/%2E%2E/etc/hostname"}) {
    CAPTURE(p);
    auto r = s->client->Get(p);
    CHECK(status(r) != 200);
    CHECK(status(r) >= 400);
  }
  CHECK(status(s->client->Get("/files/../three/three.min.js")) == 403);
  CHECK(status(s->client->Get("/files/missing.png")) == 404);
  CHECK(status(postJson(*s, "/api/save", R"({"path": "../escape.json"})")) == 403);
  CHECK_FALSE(fs::exists(s->dir / "escape.json"));

  // Malformed strokes: 400 with a message; the server keeps answering.
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"not json", "JSON"},
      {R"({"view": [0, 0]})", "stroke"},
      {R"({"stroke": [[0.1]], "view": [0, 0]})", "stroke"},
      {R"({"stroke": [[0.1, 0.5], ["a", 0.5]], "view": [0, 0]})", "stroke"},
      {R"({"stroke": [[0.1, 0.5], [0.9, 0.5]]})", "view"},
      {R"({"stroke": [[0.1, 0.5], [0.9, 0.5]], "view": [0, 120]})", "view"},
      {R"({"stroke": [[0, 0], [1, 1], [1, 0], [0, 1]], "view": [0, 0]})", "crosses itself"},
      {R"({"stroke": [[0.5, 0.5], [0.5, 0.5]], "view": [0, 0]})", "distinct"},
      {R"({"stroke": [[0.1, 0.5], [9, 0.5]], "view": [0, 0]})", "stroke"},
  };
  for (const auto& [body, why] : bad) {
    CAPTURE(body);
    auto r = postJson(*s, "/api/cut", body);
    CHECK(status(r) == 400);
    CHECK(errorOf(r).rfind("error: ", 0) == 0);
    CHECK(errorOf(r).find(why) != std::string::npos);
  }
  CHECK(status(s->client->Get("/api/cut/999/frame")) == 404);
  CHECK(status(s->client->Get("/api/cube/0/top")) == 400);  // the fruit's skin is not oriented
  CHECK(status(s->client->Get("/api/mesh/99")) == 404);
  // Bad region edits: 400, the model unchanged.
  const json before = json::parse(s->client->Get("/api/model")->body);
  json flesh = before["model"]["regions"][1];
  flesh["rect"] = {40, 40, 60, 60};  // outside the 64x64 image
  CHECK(status(postJson(*s, "/api/region", json{{"region", flesh}}.dump())) == 400);
  flesh["rect"] = {0, 0, 32, 32};
  flesh["type"] = "oriented";  // no arrows
  auto no_arrows = postJson(*s, "/api/region", json{{"region", flesh}}.dump());
  CHECK(status(no_arrows) == 400);
  CHECK(errorOf(no_arrows).find("oriented") != std::string::npos);
  flesh["name"] = "nonexistent";
  CHECK(status(postJson(*s, "/api/region", json{{"region", flesh}}.dump())) == 400);
  CHECK(json::parse(s->client->Get("/api/model")->body)["model"] == before["model"]);
  // Still running.
  CHECK(status(s->client->Get("/api/model")) == 200);
  s->server->stop();
  CHECK_FALSE(s->client->Get("/api/model"));
}

TEST_CASE("volume serve streams a cut coarse to fine, equal to retex volume cut's for the same seed",
          "[volume][serve]") {
  const std::uint64_t seed = 7;
  auto s = serve("volume_serve_cut", seed);
  const json stroke = {{0.2, 0.35}, {0.5, 0.55}, {0.8, 0.45}};
  auto posted = postJson(*s, "/api/cut", json{{"stroke", stroke}, {"view", {30, 20}}}.dump());
  REQUIRE(status(posted) == 200);
  const json info = json::parse(posted->body);
  const int id = info["id"];
  const Frames frames = pollToFinal(*s, id);
  // Polls get the newest frame: at least the final one (levels of each region coarse to fine before it).
  REQUIRE(frames.levels.size() >= 1);
  for (std::size_t k = 1; k < frames.levels.size(); ++k)
    if (frames.levels[k].second == frames.levels[k - 1].second && frames.levels[k].second >= 0)
      CHECK(frames.levels[k].first < frames.levels[k - 1].first);
  const cv::Mat got = io::decodeImage(frames.final_png, "final frame");

  // The same request through the library (the code path of `retex volume cut`).
  const volume::VolumeModelData model = volume::loadVolumeModel(s->model);
  volume::CutRequest req;
  for (const json& p : stroke) req.stroke.push_back({p[0].get<double>(), p[1].get<double>()});
  req.view = {30, 20};
  req.cut.pixel_size = 1.0 / 150;
  req.levels = 3;
  req.seed = seed;
  const volume::VolumeCut cut = volume::cutRequest(model, req);
  const volume::SectionResult direct = volume::synthesizeRequest(testContext(), model, cut, req);
  REQUIRE(got.size() == direct.image.size());
  CHECK(info["width"] == cut.cut.size.width);
  {  // The label preview that comes with the answer (base64 PNG).
    const std::string b64 = info["preview_png"];
    std::string png;
    int val = 0, bits = -8;
    for (char ch : b64) {
      const std::string k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
      const std::size_t d = k.find(ch);
      if (d == std::string::npos) break;
      val = (val << 6) + int(d);
      bits += 6;
      if (bits >= 0) {
        png.push_back(char((val >> bits) & 0xFF));
        bits -= 8;
      }
    }
    const cv::Mat preview = io::decodeImage(png, "preview");
    const cv::Mat expect = io::detail::toEncodable(volume::sectionPreview(model, cut), CV_8U);
    REQUIRE(preview.size() == expect.size());
    CHECK(cv::norm(expect.reshape(1), io::detail::toEncodable(preview, CV_8U).reshape(1), cv::NORM_INF) == 0);
  }
  const cv::Mat want = io::detail::toEncodable(direct.image, CV_8U), have = io::detail::toEncodable(got, CV_8U);
  CHECK(cv::norm(want.reshape(1), have.reshape(1), cv::NORM_INF) == 0);

  // Labels, the split model and 3D points of the cut.
  auto labels = s->client->Get(("/api/cut/" + std::to_string(id) + "/labels").c_str());
  REQUIRE(status(labels) == 200);
  const cv::Mat lab = io::decodeImage(labels->body, "labels");
  int mismatches = 0;
  for (int y = 0; y < lab.rows; ++y)
    for (int x = 0; x < lab.cols; ++x)
      mismatches += std::lround(lab.at<float>(y, x) * 255) != cut.labels.at<int>(y, x) + 1;
  CHECK(mismatches == 0);
  auto split = s->client->Get(("/api/cut/" + std::to_string(id) + "/split").c_str());
  REQUIRE(status(split) == 200);
  const json parts = json::parse(split->body)["parts"];
  REQUIRE(parts.size() == 1);  // one top-level surface (the skin)
  CHECK(parts[0]["kept"]["cap"].size() > 0);
  CHECK(parts[0]["kept"]["cap_uv"].size() * 3 == parts[0]["kept"]["cap"].size() * 2);
  CHECK(parts[0]["removed"]["surface"].size() > 0);
  auto pts = postJson(*s, "/api/cut/" + std::to_string(id) + "/points", R"({"pixels": [[10.5, 20.5]]})");
  REQUIRE(status(pts) == 200);
  const json u = json::parse(pts->body)["unit"][0];
  const cv::Vec3d p = cut.cut.point(10.5, 20.5);
  CHECK(u[0].get<double>() == Approx(p[0]));
  CHECK(u[2].get<double>() == Approx(p[2]));
  CHECK(status(postJson(*s, "/api/cut/" + std::to_string(id) + "/points", R"({"pixels": [[-5, 2]]})")) == 400);

  // A region edit, then save: the saved file loads with the edit.
  json flesh = json::parse(s->client->Get("/api/model")->body)["model"]["regions"][1];
  flesh["rect"] = {8, 4, 40, 36};
  REQUIRE(status(postJson(*s, "/api/region", json{{"region", flesh}}.dump())) == 200);
  auto saved = postJson(*s, "/api/save", "{}");
  REQUIRE(status(saved) == 200);
  const volume::VolumeModelData reloaded = volume::loadVolumeModel(s->model);
  CHECK(reloaded.regions[1].rect == cv::Rect(8, 4, 40, 36));
  REQUIRE(status(postJson(*s, "/api/save", R"({"path": "copy.json"})")) == 200);
  CHECK(volume::loadVolumeModel(s->model.parent_path() / "copy.json").regions[1].rect == cv::Rect(8, 4, 40, 36));

  // A newer cut supersedes one in progress: the old one ends (410 or already final), the new one finishes.
  auto a = postJson(*s, "/api/cut", json{{"stroke", {{0.1, 0.5}, {0.9, 0.5}}}, {"view", {0, 0}}}.dump());
  auto b = postJson(*s, "/api/cut", json{{"stroke", {{0.5, 0.1}, {0.5, 0.9}}}, {"view", {0, 0}}}.dump());
  REQUIRE(status(a) == 200);
  REQUIRE(status(b) == 200);
  const Frames fb = pollToFinal(*s, json::parse(b->body)["id"]);
  CHECK_FALSE(fb.final_png.empty());
  s->server->stop();
}

}  // namespace retex::test

namespace retex::test {

TEST_CASE("retex volume serve: bad input exits 2 with error:, a busy port 1, --stop-after serves and stops",
          "[volume][serve][cli]") {
  const fs::path dir = freshTempDir("volume_serve_cli");
  const fs::path model = volume::writeExampleModel("fruit", dir / "fruit", 64, 1);
  writeBytes(dir / "broken.json", "{\"format\": \"retex-volume-model\", \"version\": 1, \"regions\": [");
  fs::create_directories(dir / "nothree");
  const std::string bin = retexBinary().string(), m = model.string();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"volume serve " + (dir / "missing.json").string(), "does not exist"},
      {"volume serve " + (dir / "broken.json").string(), "broken.json"},
      {"volume serve " + m + " --dir " + (dir / "nope").string(), "--dir"},
      {"volume serve " + m + " --dir " + (dir / "nothree").string(), "outside the served folder"},
      {"volume serve " + m + " --port 70000", "--port"},
      {"volume serve " + m + " --pixel-size 1/1000", "--pixel-size"},
      {"volume serve " + m + " --levels 0", "--levels"},
      {"volume serve " + m + " --stop-after -1", "--stop-after"},
      {"volume serve " + m + " --three-dir " + (dir / "nothree").string(), "libjs-three"},
  };
  for (const auto& [args, why] : bad) {
    CAPTURE(args);
    const CommandResult r = runCommand(bin + " " + args + " --quiet");
    CHECK(r.exit_code == 2);
    CHECK(r.err.find("error: ") != std::string::npos);
    CHECK(r.err.find(why) != std::string::npos);
  }
  // A port already taken: exit 1.
  volume::ServerOptions o;
  o.dir = model.parent_path();
  o.three_dir = dir / "nothree";
  writeBytes(dir / "nothree" / "three.min.js", "//\n");
  volume::VolumeServer busy(testContext(), model, o);
  const CommandResult taken =
      runCommand(bin + " volume serve " + m + " --port " + std::to_string(busy.port()) + " --three-dir " +
                 (dir / "nothree").string() + " --quiet");
  CHECK(taken.exit_code == 1);
  CHECK(taken.err.find("cannot listen") != std::string::npos);
  // --stop-after: prints the URL, serves, stops by itself with exit 0.
  const CommandResult ok = runCommand(bin + " volume serve " + m + " --three-dir " + (dir / "nothree").string() +
                                      " --stop-after 0.3 --quiet");
  CHECK(ok.exit_code == 0);
  CHECK(ok.out.find("http://127.0.0.1:") != std::string::npos);
}

}  // namespace retex::test

namespace retex::test {

TEST_CASE("volume serve draws an oriented region's reference cube: its top face, a side constant along the flow",
          "[volume][serve]") {
  const fs::path dir = freshTempDir("volume_serve_cube");
  const fs::path model = volume::writeExampleModel("muscle", dir / "muscle", 64, 1);
  fs::create_directories(dir / "three");
  writeBytes(dir / "three" / "three.min.js", "//\n");
  volume::ServerOptions o;
  o.three_dir = dir / "three";
  o.seed = 2;
  volume::VolumeServer server(testContext(), model, o);
  server.start();
  httplib::Client c("127.0.0.1", server.port());
  c.set_read_timeout(60, 0);
  const volume::VolumeModelData m = volume::loadVolumeModel(model);
  int oriented = -1;
  for (std::size_t i = 0; i < m.spec.regions.size(); ++i)
    if (m.spec.regions[i].type == io::VolumeTexture::Oriented) oriented = int(i);
  REQUIRE(oriented >= 0);
  auto top = c.Get(("/api/cube/" + std::to_string(oriented) + "/top").c_str());
  auto side = c.Get(("/api/cube/" + std::to_string(oriented) + "/side").c_str());
  REQUIRE(status(top) == 200);
  REQUIRE(status(side) == 200);
  const cv::Mat t = io::decodeImage(top->body, "top"), sd = io::decodeImage(side->body, "side");
  volume::SectionOptions so;
  CHECK(t.size() == cv::Size(so.top_side, so.top_side));
  REQUIRE(sd.size() == t.size());
  // The side face is the top face's edge swept along the flow: every row the same.
  CHECK(cv::norm(sd.row(0), sd.row(sd.rows - 1), cv::NORM_INF) == 0);
  CHECK(cv::norm(sd.row(0), t.row(t.rows - 1), cv::NORM_INF) == 0);
  CHECK(cv::norm(t.row(0), t.row(t.rows / 2), cv::NORM_INF) > 0);  // the top face is a texture
  server.stop();
}

}  // namespace retex::test
