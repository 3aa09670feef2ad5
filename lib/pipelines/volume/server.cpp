// The browser interface's server (server.h): routes, request checks, the cut worker.
#include "pipelines/volume/server.h"

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cl/embedded.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/rng.h"
#include "io/codecs.h"
#include "io/image.h"
#include "pipelines/volume/cut_request.h"
#include "pipelines/volume/model.h"

namespace retex::volume {

namespace web {
extern const ::retex::cl::detail::EmbeddedFile kBlobs[];
extern const std::size_t kBlobCount;
}  // namespace web

void ServerOptions::check() const {
  RETEX_CHECK_ARG(port >= 0 && port <= 65535, "port", "port must be in [0, 65535], got {}", port);
  RETEX_CHECK_ARG(std::isfinite(pixel_size) && pixel_size >= 1.0 / 400 - 1e-12 && pixel_size <= 1.0 / 150 + 1e-12,
                  "pixel_size", "pixel_size must be in [1/400, 1/150], got {}", pixel_size);
  RETEX_CHECK_ARG(levels >= 1 && levels <= 8, "levels", "levels must be in [1, 8], got {}", levels);
  RETEX_CHECK_ARG(poll_timeout_ms >= 100 && poll_timeout_ms <= 120000, "poll_timeout_ms",
                  "poll_timeout_ms must be in [100, 120000], got {}", poll_timeout_ms);
}

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

struct Cancelled {};  // thrown from the frame callback when a newer cut supersedes this one

// A bad request: answered 400 with its message.
struct BadRequest {
  int status;
  std::string message;
};

double round5(double v) { return std::round(v * 1e5) / 1e5; }

std::string pngBytes(const cv::Mat& image, const std::string& subject) {
  return io::detail::encodePng(io::detail::toEncodable(image, CV_8U), 1, subject);
}

std::string base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < in.size(); i += 3) {
    const unsigned a = (unsigned char)in[i], b = i + 1 < in.size() ? (unsigned char)in[i + 1] : 0u,
                   c = i + 2 < in.size() ? (unsigned char)in[i + 2] : 0u;
    const unsigned v = (a << 16) | (b << 8) | c;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += i + 1 < in.size() ? k[(v >> 6) & 63] : '=';
    out += i + 2 < in.size() ? k[v & 63] : '=';
  }
  return out;
}

void sendError(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(json{{"error", message}}.dump(), "application/json");
}

// `rel` inside `root` (both resolved through symlinks); the resolved path or empty.
fs::path insideFolder(const fs::path& root, const std::string& rel) {
  if (rel.empty() || rel.find('\0') != std::string::npos) return {};
  const fs::path r = fs::path(rel);
  if (r.is_absolute()) return {};
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(root, ec);
  if (ec) return {};
  const fs::path p = fs::weakly_canonical(base / r, ec);
  if (ec) return {};
  const auto [a, b] = std::mismatch(base.begin(), base.end(), p.begin(), p.end());
  if (a != base.end()) return {};
  return p;
}

std::string contentType(const fs::path& p) {
  const std::string e = p.extension().string();
  if (e == ".html") return "text/html; charset=utf-8";
  if (e == ".js") return "text/javascript; charset=utf-8";
  if (e == ".css") return "text/css; charset=utf-8";
  if (e == ".json") return "application/json";
  if (e == ".png") return "image/png";
  if (e == ".jpg" || e == ".jpeg") return "image/jpeg";
  return "application/octet-stream";
}

struct CutJob {
  int id = 0;
  CutRequest request;
  std::shared_ptr<const VolumeModelData> model;
  VolumeCut cut;
  Clock::time_point posted;
  std::atomic<bool> cancelled{false};
  std::mutex m;
  std::condition_variable cv;
  int frame_index = -1;   // newest frame
  int frame_level = -1, frame_region = -1;
  bool frame_final = false;
  bool frame_covered = false;  // every region painted at some level
  double frame_ms = 0;    // server time from the POST to this frame
  cv::Mat frame;          // CV_8UC4 RGBA
  bool done = false;      // finished, failed or cancelled
  std::string error;      // a failure's message
  std::string split;      // the split JSON, made on first request
};

}  // namespace

struct VolumeServer::Impl {
  cl::Context& ctx;
  fs::path model_file, dir;
  ServerOptions opt;
  httplib::Server svr;
  int bound_port = 0;
  std::thread listener, worker;
  std::mutex model_m;  // guards model
  std::shared_ptr<const VolumeModelData> model;
  SectionCache plans;  // the regions' synthesis plans across cuts (cleared when the model changes)
  std::mutex jobs_m;   // guards jobs, pending, next_id, stopping
  std::condition_variable jobs_cv;
  std::map<int, std::shared_ptr<CutJob>> jobs;
  std::shared_ptr<CutJob> pending, running;
  int next_id = 1;
  std::atomic<bool> stopping{false};
  bool started = false, stopped = false;
  std::mutex ctx_m;    // one synthesis on the device at a time

  Impl(cl::Context& c, const fs::path& file, const ServerOptions& o) : ctx(c), model_file(file), opt(o) {}

  std::shared_ptr<const VolumeModelData> currentModel() {
    std::lock_guard<std::mutex> l(model_m);
    return model;
  }

  // --- request checks ---
  bool hostAllowed(const std::string& host) const {
    return host == fmt::format("127.0.0.1:{}", bound_port) || host == fmt::format("localhost:{}", bound_port);
  }
  httplib::Server::HandlerResponse preRoute(const httplib::Request& req, httplib::Response& res) {
    if (!req.has_header("Host")) {
      sendError(res, 400, "error: the request has no Host header");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!hostAllowed(req.get_header_value("Host"))) {
      sendError(res, 403, fmt::format("error: forbidden Host header '{}' (this server answers 127.0.0.1:{} only)",
                                      req.get_header_value("Host"), bound_port));
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.has_header("Origin")) {
      const std::string o = req.get_header_value("Origin");
      if (o != fmt::format("http://127.0.0.1:{}", bound_port) && o != fmt::format("http://localhost:{}", bound_port)) {
        sendError(res, 403, fmt::format("error: forbidden Origin '{}'", o));
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (req.method == "POST") {
      const std::string ct = req.get_header_value("Content-Type");
      if (ct.rfind("application/json", 0) != 0) {
        sendError(res, 415, "error: POST bodies must be application/json");
        return httplib::Server::HandlerResponse::Handled;
      }
    } else if (req.method != "GET" && req.method != "HEAD") {
      sendError(res, 405, fmt::format("error: method {} is not allowed", req.method));
      return httplib::Server::HandlerResponse::Handled;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Content-Type-Options", "nosniff");
    return httplib::Server::HandlerResponse::Unhandled;
  }

  static json parseBody(const httplib::Request& req) {
    json j = json::parse(req.body, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw BadRequest{400, "error: the request body is not a JSON object"};
    return j;
  }

  int regionIndex(const httplib::Request& req, const VolumeModelData& m) const {
    const int i = std::atoi(req.matches[1].str().c_str());
    if (i < 0 || i >= int(m.regions.size()))
      throw BadRequest{404, fmt::format("error: no region {} (the model has {})", i, m.regions.size())};
    return i;
  }

  std::shared_ptr<CutJob> findJob(const httplib::Request& req) {
    const int id = std::atoi(req.matches[1].str().c_str());
    std::lock_guard<std::mutex> l(jobs_m);
    auto it = jobs.find(id);
    if (it == jobs.end()) throw BadRequest{404, fmt::format("error: no cut {}", id)};
    return it->second;
  }

  // Runs a handler body, turning BadRequest / InvalidInput into 400s and anything else into 500.
  template <class F>
  void guarded(httplib::Response& res, F&& f) {
    try {
      f();
    } catch (const BadRequest& e) {
      sendError(res, e.status, e.message);
    } catch (const InvalidInput& e) {  // InvalidArgument too
      sendError(res, 400, std::string("error: ") + e.what());
    } catch (const std::exception& e) {
      sendError(res, 500, std::string("error: ") + e.what());
    }
  }

  // --- the API ---
  json modelJson(const VolumeModelData& m) const {
    json j;
    j["model"] = json::parse(io::formatVolumeModel(m.spec));
    j["file"] = fs::relative(m.file, dir).generic_string();
    j["unit"] = {{"scale", m.to_unit.scale},
                 {"translation", {m.to_unit.translation[0], m.to_unit.translation[1], m.to_unit.translation[2]}}};
    json regions = json::array();
    for (std::size_t i = 0; i < m.regions.size(); ++i) {
      const LoadedRegion& g = m.regions[i];
      json parts = json::array();
      for (const std::string& p : g.mesh.part_names) parts.push_back(p);
      regions.push_back({{"index", i},
                         {"image_size", {g.image.cols, g.image.rows}},
                         {"rect", {g.rect.x, g.rect.y, g.rect.width, g.rect.height}},
                         {"depth", g.depth},
                         {"parts", parts}});
    }
    j["regions"] = regions;
    j["seed"] = opt.seed;
    j["pixel_size"] = opt.pixel_size;
    j["levels"] = opt.levels;
    j["screen_side"] = geom::kCutScreenSide;
    return j;
  }

  static json meshJson(const io::Mesh& mesh) {
    json pos = json::array(), idx = json::array();
    for (auto v : mesh.tri.vertices()) {
      const auto& p = mesh.tri.point(v);
      for (int k = 0; k < 3; ++k) pos.push_back(round5(p[k]));
    }
    for (auto f : mesh.tri.faces())
      for (auto v : mesh.tri.fv_range(f)) idx.push_back(v.idx());
    return {{"positions", pos}, {"indices", idx}};
  }

  // One split surface as non-indexed triangles: the surface part and the cap (with UVs).
  static json splitJson(const io::Mesh& part) {
    json surf = json::array(), cap = json::array(), uv = json::array();
    for (auto f : part.tri.faces()) {
      const bool is_cap = part.partOf(f) == 1;
      for (auto h : part.tri.fh_range(f)) {
        const auto& p = part.tri.point(part.tri.to_vertex_handle(h));
        json& dst = is_cap ? cap : surf;
        for (int k = 0; k < 3; ++k) dst.push_back(round5(p[k]));
        if (is_cap) {
          const auto t = part.tri.texcoord2D(h);
          uv.push_back(round5(t[0]));
          uv.push_back(round5(t[1]));
        }
      }
    }
    return {{"surface", surf}, {"cap", cap}, {"cap_uv", uv}};
  }

  void postCut(const httplib::Request& req, httplib::Response& res) {
    const json j = parseBody(req);
    if (!j.contains("stroke") || !j["stroke"].is_array())
      throw BadRequest{400, "error: the cut needs \"stroke\": [[x, y], ...] (stroke)"};
    const json& s = j["stroke"];
    if (s.size() < 2 || s.size() > 100000)
      throw BadRequest{400, fmt::format("error: the stroke needs 2..100000 points, got {} (stroke)", s.size())};
    CutRequest r;
    for (const json& p : s) {
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        throw BadRequest{400, "error: every stroke point must be [x, y] with numbers (stroke)"};
      r.stroke.push_back({p[0].get<double>(), p[1].get<double>()});
    }
    if (!j.contains("view") || !j["view"].is_array() || j["view"].size() != 2 || !j["view"][0].is_number() ||
        !j["view"][1].is_number())
      throw BadRequest{400, "error: the cut needs \"view\": [yaw, pitch] in degrees (view)"};
    r.view = {j["view"][0].get<double>(), j["view"][1].get<double>()};
    r.cut.pixel_size = opt.pixel_size;
    r.levels = opt.levels;
    r.seed = opt.seed;
    auto job = std::make_shared<CutJob>();
    job->posted = Clock::now();
    job->request = r;
    job->model = currentModel();
    job->cut = cutRequest(*job->model, r);  // InvalidInput (bad stroke / view) -> 400
    {
      std::lock_guard<std::mutex> l(jobs_m);
      job->id = next_id++;
      jobs[job->id] = job;
      while (jobs.size() > 8) jobs.erase(jobs.begin());
      if (pending) {
        pending->cancelled = true;
        finishJob(*pending, "cancelled by a newer cut");
      }
      if (running) running->cancelled = true;
      pending = job;
    }
    jobs_cv.notify_all();
    // The label preview rides on the answer (the worker's frame 0 is the same image): one round
    // trip less before the first paint.
    const std::string preview = pngBytes(sectionPreview(*job->model, job->cut), "preview");
    json out = {{"id", job->id}, {"width", job->cut.cut.size.width}, {"height", job->cut.cut.size.height},
                {"seed", r.seed}, {"pixel_size", r.cut.pixel_size}, {"levels", r.levels},
                {"preview_png", base64(preview)}};
    res.set_content(out.dump(), "application/json");
  }

  static void finishJob(CutJob& job, const std::string& error) {
    {
      std::lock_guard<std::mutex> l(job.m);
      job.done = true;
      if (job.error.empty()) job.error = error;
    }
    job.cv.notify_all();
  }

  void getFrame(const httplib::Request& req, httplib::Response& res) {
    auto job = findJob(req);
    const int after = req.has_param("after") ? std::atoi(req.get_param_value("after").c_str()) : -1;
    std::unique_lock<std::mutex> l(job->m);
    job->cv.wait_for(l, std::chrono::milliseconds(opt.poll_timeout_ms), [&] {
      return job->frame_index > after || job->done || stopping;
    });
    if (job->frame_index <= after) {
      if (job->cancelled) throw BadRequest{410, fmt::format("error: cut {} was superseded by a newer cut", job->id)};
      if (!job->error.empty()) throw BadRequest{500, "error: " + job->error};
      res.status = 204;  // nothing new yet: poll again
      return;
    }
    const cv::Mat frame = job->frame;
    res.set_header("X-Retex-Frame", std::to_string(job->frame_index));
    res.set_header("X-Retex-Level", std::to_string(job->frame_level));
    res.set_header("X-Retex-Region", std::to_string(job->frame_region));
    res.set_header("X-Retex-Final", job->frame_final ? "1" : "0");
    res.set_header("X-Retex-Covered", job->frame_covered ? "1" : "0");
    res.set_header("X-Retex-Ms", fmt::format("{:.1f}", job->frame_ms));
    l.unlock();
    res.set_content(pngBytes(frame, "frame"), "image/png");
  }

  void runJob(const std::shared_ptr<CutJob>& job) {
    auto publish = [&](const SectionFrame& f) {
      if (job->cancelled || stopping) throw Cancelled{};
      cv::Mat rgba = io::detail::toEncodable(*f.image, CV_8U);
      {
        std::lock_guard<std::mutex> l(job->m);
        job->frame = rgba;
        ++job->frame_index;
        job->frame_level = f.level;
        job->frame_region = f.region;
        job->frame_final = f.final;
        job->frame_covered = f.covered || f.final;
        job->frame_ms = std::chrono::duration<double, std::milli>(Clock::now() - job->posted).count();
      }
      job->cv.notify_all();
    };
    try {
      std::lock_guard<std::mutex> l(ctx_m);
      (void)synthesizeRequest(ctx, *job->model, job->cut, job->request, {}, publish, &plans);
      finishJob(*job, "");
    } catch (const Cancelled&) {
      finishJob(*job, "cancelled by a newer cut");
    } catch (const std::exception& e) {
      log().warn("volume serve: cut {} failed: {}", job->id, e.what());
      finishJob(*job, e.what());
    }
  }

  void workerLoop() {
    for (;;) {
      std::shared_ptr<CutJob> job;
      {
        std::unique_lock<std::mutex> l(jobs_m);
        jobs_cv.wait(l, [&] { return stopping || pending; });
        if (stopping) return;
        job = pending;
        pending.reset();
        running = job;
      }
      runJob(job);
      std::lock_guard<std::mutex> l(jobs_m);
      running.reset();
    }
  }

  void getSplit(const httplib::Request& req, httplib::Response& res) {
    auto job = findJob(req);
    {
      std::lock_guard<std::mutex> l(job->m);
      if (!job->split.empty()) {
        res.set_content(job->split, "application/json");
        return;
      }
    }
    // The removed side: the same sweep with the stroke reversed keeps the other side.
    CutRequest rev = job->request;
    std::reverse(rev.stroke.begin(), rev.stroke.end());
    const geom::SweptCut other = geom::makeSweptCut(rev.stroke, rev.view, rev.cut);
    json parts = json::array();
    const VolumeModelData& m = *job->model;
    for (std::size_t i = 0; i < m.regions.size(); ++i) {
      if (m.regions[i].depth != 0) continue;
      json p = {{"region", i}};
      for (const auto& [key, c] : {std::pair<const char*, const geom::SweptCut*>{"kept", &job->cut.cut},
                                   std::pair<const char*, const geom::SweptCut*>{"removed", &other}}) {
        try {
          p[key] = splitJson(geom::splitByCut(m.regions[i].mesh, *c));
        } catch (const InvalidInput&) {
          p[key] = nullptr;  // wholly on the other side
        }
      }
      parts.push_back(p);
    }
    const json out = {{"id", job->id}, {"parts", parts}};
    std::lock_guard<std::mutex> l(job->m);
    job->split = out.dump();
    res.set_content(job->split, "application/json");
  }

  void postPoints(const httplib::Request& req, httplib::Response& res) {
    auto job = findJob(req);
    const json j = parseBody(req);
    if (!j.contains("pixels") || !j["pixels"].is_array() || j["pixels"].size() > 100000)
      throw BadRequest{400, "error: \"pixels\" must be [[x, y], ...] (pixels)"};
    const geom::SweptCut& c = job->cut.cut;
    const VolumeModelData& m = *job->model;
    json model_pts = json::array(), unit_pts = json::array();
    for (const json& p : j["pixels"]) {
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        throw BadRequest{400, "error: every pixel must be [x, y] with numbers (pixels)"};
      const double x = p[0].get<double>(), y = p[1].get<double>();
      if (!(x >= 0 && y >= 0 && x <= c.size.width && y <= c.size.height))
        throw BadRequest{400, fmt::format("error: pixel ({}, {}) is outside the {}x{} cut (pixels)", x, y,
                                          c.size.width, c.size.height)};
      const cv::Vec3d u = c.point(x, y);
      const cv::Vec3d q = (u - m.to_unit.translation) / m.to_unit.scale;
      unit_pts.push_back({u[0], u[1], u[2]});
      model_pts.push_back({q[0], q[1], q[2]});
    }
    res.set_content(json{{"model", model_pts}, {"unit", unit_pts}}.dump(), "application/json");
  }

  void postRegion(const httplib::Request& req, httplib::Response& res) {
    const json j = parseBody(req);
    if (!j.contains("region") || !j["region"].is_object() || !j["region"].contains("name") ||
        !j["region"]["name"].is_string())
      throw BadRequest{400, "error: the body needs \"region\": {\"name\": ..., ...} (region)"};
    auto cur = currentModel();
    json file = json::parse(io::formatVolumeModel(cur->spec));
    bool found = false;
    for (json& r : file["regions"])
      if (r["name"] == j["region"]["name"]) {
        r = j["region"];
        found = true;
      }
    if (!found) throw BadRequest{400, fmt::format("error: no region '{}' (region)", j["region"]["name"].get<std::string>())};
    const io::VolumeModel spec = io::parseVolumeModel(file.dump(), model_file.string());  // InvalidInput -> 400
    auto next = std::make_shared<VolumeModelData>(loadVolumeModel(spec, model_file));
    {
      std::lock_guard<std::mutex> l(model_m);
      model = next;
    }
    plans.clear();
    res.set_content(modelJson(*next).dump(), "application/json");
  }

  void postSave(const httplib::Request& req, httplib::Response& res) {
    const json j = parseBody(req);
    fs::path target = model_file;
    if (j.contains("path")) {
      if (!j["path"].is_string()) throw BadRequest{400, "error: \"path\" must be a string (path)"};
      const std::string rel = j["path"].get<std::string>();
      target = insideFolder(dir, rel);
      if (target.empty()) throw BadRequest{403, fmt::format("error: '{}' is outside the served folder (path)", rel)};
      if (target.extension() != ".json") throw BadRequest{400, fmt::format("error: '{}' is not a .json file (path)", rel)};
      // The files the model names are relative to its folder: only save beside the model file.
      if (fs::weakly_canonical(target.parent_path()) != fs::weakly_canonical(model_file.parent_path()))
        throw BadRequest{400, fmt::format("error: '{}' is not in the model file's folder (path)", rel)};
    }
    auto cur = currentModel();
    saveVolumeModel(target, cur->spec);
    res.set_content(json{{"saved", fs::relative(target, fs::weakly_canonical(dir)).generic_string()}}.dump(),
                    "application/json");
  }

  void getCube(const httplib::Request& req, httplib::Response& res) {
    auto m = currentModel();
    const int i = regionIndex(req, *m);
    const std::string face = req.matches[2].str();
    if (m->spec.regions[std::size_t(i)].type != io::VolumeTexture::Oriented)
      throw BadRequest{400, fmt::format("error: region {} is not oriented (cube)", i)};
    // The reference volume of the cuts: the same random streams as synthesizeSection's (and
    // the same cached region plan the cuts use).
    Rng r0(opt.seed);
    const Rng base(r0.next());
    const Rng region_rng = base.fork(std::uint64_t(i));
    CutRequest cr;
    cr.levels = opt.levels;
    const SectionOptions so = cr.sectionOptions();
    std::shared_ptr<const RegionPlan> plan;
    {
      std::lock_guard<std::mutex> l(ctx_m);
      plan = plans.get(regionPlanKey(*m, i, so, region_rng), [&] { return buildRegionPlan(ctx, *m, i, so, region_rng); });
    }
    const OrientedAtlas& atlas = *plan->atlas;
    const cv::Mat& top = atlas.top;  // the face perpendicular to the flow
    cv::Mat out;
    if (face == "top") {
      out = top;
    } else {
      // A side face of the volume constant along the flow: the top face's last row swept along it.
      out = cv::Mat(top.rows, top.cols, CV_32FC3);
      for (int y = 0; y < out.rows; ++y) top.row(top.rows - 1).copyTo(out.row(y));
    }
    res.set_content(pngBytes(out, "cube"), "image/png");
  }

  void serveFile(const fs::path& root, const std::string& rel, httplib::Response& res) {
    const fs::path p = insideFolder(root, rel);
    if (p.empty()) throw BadRequest{403, fmt::format("error: '{}' is outside the served folder", rel)};
    if (!fs::is_regular_file(p)) throw BadRequest{404, fmt::format("error: '{}' does not exist", rel)};
    res.set_content(readFile(p), contentType(p));
  }

  void routes() {
    svr.set_pre_routing_handler([this](const httplib::Request& q, httplib::Response& s) { return preRoute(q, s); });
    // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, which would let a second process
    // bind the same loopback port (and share its connections) instead of failing.
    svr.set_socket_options([](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<void*>(&yes), sizeof(yes));
    });
    svr.set_payload_max_length(16u << 20);
    svr.set_keep_alive_timeout(2);
    auto asset = [this](const std::string& name) {
      return [this, name](const httplib::Request&, httplib::Response& res) {
        for (std::size_t i = 0; i < web::kBlobCount; ++i)
          if (name == web::kBlobs[i].name) {
            res.set_content(std::string(web::kBlobs[i].data, web::kBlobs[i].size), contentType(name));
            return;
          }
        sendError(res, 404, "error: no asset " + name);
      };
    };
    svr.Get("/", asset("index.html"));
    svr.Get("/index.html", asset("index.html"));
    svr.Get("/app.js", asset("app.js"));
    svr.Get("/style.css", asset("style.css"));
    svr.Get(R"(/three/(.+))", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] { serveFile(opt.three_dir, q.matches[1].str(), s); });
    });
    svr.Get(R"(/files/(.+))", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] { serveFile(dir, q.matches[1].str(), s); });
    });
    svr.Get("/api/model", [this](const httplib::Request&, httplib::Response& s) {
      guarded(s, [&] { s.set_content(modelJson(*currentModel()).dump(), "application/json"); });
    });
    svr.Get(R"(/api/mesh/(\d+))", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] {
        auto m = currentModel();
        s.set_content(meshJson(m->regions[std::size_t(regionIndex(q, *m))].mesh).dump(), "application/json");
      });
    });
    svr.Get(R"(/api/image/(\d+))", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] {
        auto m = currentModel();
        s.set_content(pngBytes(m->regions[std::size_t(regionIndex(q, *m))].image, "image"), "image/png");
      });
    });
    svr.Get(R"(/api/cube/(\d+)/(top|side))", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] { getCube(q, s); });
    });
    svr.Post("/api/cut", [this](const httplib::Request& q, httplib::Response& s) { guarded(s, [&] { postCut(q, s); }); });
    svr.Get(R"(/api/cut/(\d+)/frame)", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] { getFrame(q, s); });
    });
    svr.Get(R"(/api/cut/(\d+)/labels)", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] {
        auto job = findJob(q);
        cv::Mat lab(job->cut.labels.size(), CV_8UC1);
        for (int y = 0; y < lab.rows; ++y)
          for (int x = 0; x < lab.cols; ++x)
            lab.at<unsigned char>(y, x) = (unsigned char)(job->cut.labels.at<int>(y, x) + 1);
        s.set_content(io::detail::encodePng(lab, 1, "labels"), "image/png");
      });
    });
    svr.Get(R"(/api/cut/(\d+)/split)", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] { getSplit(q, s); });
    });
    svr.Post(R"(/api/cut/(\d+)/points)", [this](const httplib::Request& q, httplib::Response& s) {
      guarded(s, [&] { postPoints(q, s); });
    });
    svr.Post("/api/region", [this](const httplib::Request& q, httplib::Response& s) { guarded(s, [&] { postRegion(q, s); }); });
    svr.Post("/api/save", [this](const httplib::Request& q, httplib::Response& s) { guarded(s, [&] { postSave(q, s); }); });
  }
};

VolumeServer::VolumeServer(cl::Context& ctx, const fs::path& model_file, const ServerOptions& options)
    : impl_(std::make_unique<Impl>(ctx, model_file, options)) {
  options.check();
  Impl& d = *impl_;
  d.dir = options.dir.empty() ? model_file.parent_path() : options.dir;
  if (d.dir.empty()) d.dir = ".";
  RETEX_CHECK_INPUT(fs::is_directory(d.dir), d.dir.string(), "the served folder does not exist");
  RETEX_CHECK_INPUT(!insideFolder(d.dir, fs::relative(fs::absolute(model_file), fs::absolute(d.dir)).string()).empty(),
                    model_file.string(), "the model file is outside the served folder '{}'", d.dir.string());
  RETEX_CHECK_INPUT(fs::is_regular_file(options.three_dir / "three.min.js"), options.three_dir.string(),
                    "three.js (three.min.js) is not there: install Debian's libjs-three");
  d.model = std::make_shared<VolumeModelData>(loadVolumeModel(model_file));
  d.routes();
  if (options.port == 0) {
    d.bound_port = d.svr.bind_to_any_port("127.0.0.1");
  } else {
    d.bound_port = d.svr.bind_to_port("127.0.0.1", options.port) ? options.port : -1;
  }
  if (d.bound_port <= 0) throw Error(fmt::format("cannot listen on 127.0.0.1:{}", options.port), "--port");
}

VolumeServer::~VolumeServer() { stop(); }

int VolumeServer::port() const { return impl_->bound_port; }

std::string VolumeServer::url() const { return fmt::format("http://127.0.0.1:{}/", impl_->bound_port); }

void VolumeServer::start() {
  Impl& d = *impl_;
  if (d.started) return;
  d.started = true;
  d.worker = std::thread([&d] { d.workerLoop(); });
  d.listener = std::thread([&d] { d.svr.listen_after_bind(); });
  for (int i = 0; i < 2000 && !d.svr.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

void VolumeServer::stop() {
  Impl& d = *impl_;
  if (d.stopped) return;
  d.stopped = true;
  {
    std::lock_guard<std::mutex> l(d.jobs_m);
    d.stopping = true;
    if (d.running) d.running->cancelled = true;
    for (auto& [id, job] : d.jobs) job->cv.notify_all();
  }
  d.jobs_cv.notify_all();
  {
    std::lock_guard<std::mutex> l(d.jobs_m);
    for (auto& [id, job] : d.jobs) {
      std::lock_guard<std::mutex> jl(job->m);
      job->cv.notify_all();
    }
  }
  d.svr.stop();
  if (d.listener.joinable()) d.listener.join();
  if (d.worker.joinable()) d.worker.join();
}

}  // namespace retex::volume
