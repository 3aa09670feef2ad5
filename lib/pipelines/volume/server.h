#pragma once
// `retex volume serve`: the browser interface of the volumetric illustration (Owada et al.
// 2004 §3, §5). A loopback-only HTTP server (cpp-httplib) serving the page in
// lib/pipelines/volume/web/ (embedded into the binary at build time) and three.js from
// Debian's libjs-three, and the JSON API the page drives (docs/volume.md "Browser interface"):
//
//   GET  /                       the page (index.html, app.js, style.css)
//   GET  /three/<file>           three.js files under ServerOptions::three_dir
//   GET  /files/<path>           a file under ServerOptions::dir (403 outside it)
//   GET  /api/model              the model file's JSON, each region's image size, the unit-box frame
//   GET  /api/mesh/<i>           region i's surface in unit-box coordinates
//   GET  /api/image/<i>          region i's reference image (PNG)
//   GET  /api/cube/<i>/<face>    oriented region i's reference volume faces (PNG, face = top | side)
//   POST /api/cut                {"stroke": [[x, y], ...], "view": [yaw, pitch]} -> {"id", "width", "height"}
//   GET  /api/cut/<id>/frame?after=N  long poll: the newest progressive frame after N (PNG;
//                                headers X-Retex-Frame, -Level, -Region, -Final, -Covered, -Ms)
//   GET  /api/cut/<id>/labels    region labels (8-bit PNG: 0 outside, region index + 1)
//   GET  /api/cut/<id>/split     the cut model: kept part (cap with cut UVs) and removed part per top-level surface
//   POST /api/cut/<id>/points    {"pixels": [[x, y], ...]} -> their 3D points (model and unit-box coordinates)
//   POST /api/region             {"region": {...}}: replaces the region of that name (file syntax), reloads
//   POST /api/save               {"path": "rel.json"} (optional, under dir): writes the model file
//
// Every request must carry Host 127.0.0.1:PORT or localhost:PORT (else 403; none: 400), an
// Origin, when present, of the same host (else 403); POSTs must be application/json (415).
// Bad requests get 400 with {"error": "error: <what> (<subject>)"}; the server keeps running.
// Cuts run one at a time on one worker thread through volume::cutRequest / synthesizeRequest,
// the code path of `retex volume cut`: the same stroke, view and seed give the same image. A
// new cut cancels the one in progress (its frame requests then get 410).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "cl/context.h"

namespace retex::volume {

namespace fs = std::filesystem;

struct ServerOptions {
  int port = 0;                        // loopback port to listen on, 0 = a free one chosen by the system, 0..65535
  fs::path dir;                        // the folder the server reads (/files) and saves into ("" = the model file's folder)
  fs::path three_dir = "/usr/share/javascript/three";  // three.js (Debian libjs-three); must hold three.min.js
  double pixel_size = 1.0 / 256;       // cross-section pixel side in unit-box units, [1/400, 1/150]
  int levels = 3;                      // pixel-synthesis pyramid levels, 1..8
  std::uint64_t seed = 0;              // synthesis seed of every cut (the same as `retex volume cut --seed`)
  int poll_timeout_ms = 15000;         // longest wait of a frame long poll before it answers 204, 100..120000
  void check() const;                  // throws InvalidArgument naming the field
};

class VolumeServer {
 public:
  // Loads the model (InvalidInput naming it, as loadVolumeModel) and binds 127.0.0.1:port
  // (Error when it cannot). `ctx` must outlive the server.
  VolumeServer(cl::Context& ctx, const fs::path& model_file, const ServerOptions& options);
  ~VolumeServer();  // stop()s
  VolumeServer(const VolumeServer&) = delete;
  VolumeServer& operator=(const VolumeServer&) = delete;
  int port() const;
  std::string url() const;  // http://127.0.0.1:PORT/
  void start();             // serves on a background thread (returns once it accepts connections)
  void stop();              // cancels the cut in progress, stops serving, joins the threads (idempotent)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retex::volume
