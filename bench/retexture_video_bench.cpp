// Video retexturing ground truth (lib/pipelines/retexture/video_eval.h, issue 22 item 8):
// drift after 100 frames and warping error of the mesh trackers on three synthetic clips
// with exact ground truth, 100 frames each, `--sizes` = frame width (height 3/4 of it;
// widths above 1280 skipped):
//   retexture_video_deforming  textures/skimage_gravel.png as a sheet under a smooth global
//                              perspective motion and local waves / bumps (makeDeformingSequence)
//   retexture_video_occluded   the same with a textured disc sliding over it (frames 25-75)
//   retexture_video_analytic   the folded sheet of tests/pipelines/retexture/scenes.h, rotating and
//                              changing depth, albedo textures/qt3d_walnut_512.png (video_scenes.h)
// The key frame's mesh is retexture::buildMesh on the key ROI (default MeshOptions); its
// texture coordinates are the key field at the vertices (a flat mapping u = x, v = y on the
// deforming sheets, the scene's true UV on the fold); the warping error retextures with
// textures/qt3d_ceramic_diamond_512.png at scale 1. Each method's drift is measured against
// its own key-frame field (field_at(0)), on a grid of material points 8 px apart.
// Methods: one line each in videoMethods() below (the video driver adds its own).
//   retex-bench --filter retexture_video --sizes 640
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench.h"
#include "pipelines/retexture/mesh.h"
#include "pipelines/retexture/poisson.h"
#include "pipelines/retexture/scenes.h"
#include "pipelines/retexture/video.h"
#include "pipelines/retexture/video_eval.h"
#include "pipelines/retexture/video_scenes.h"

namespace retex::bench {

namespace {

namespace fs = std::filesystem;
namespace rt = retexture;

fs::path dataDir() {
  if (const char* env = std::getenv("RETEX_DATA_DIR"); env && *env) return fs::path(env);
  return fs::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data";
}

// What a method gets: the clip and the key frame's mesh with its texture coordinates.
struct VideoBenchInput {
  const rt::VideoGroundTruth& seq;
  const rt::RoiMesh& mesh;             // buildMesh on the key ROI
  const std::vector<cv::Point2d>& uv;  // texture coordinates of the mesh's vertices (the key field there)
  const cv::Mat& key_field;            // the key frame's field the uv came from (CV_32FC2)
};

// What a method gives back.
struct VideoMethodRun {
  rt::FieldProvider field_at;                        // its texture-coordinate field per frame
  rt::RoiMesh mesh;                                  // the mesh `positions` belong to (empty: the input mesh)
  std::vector<std::vector<cv::Point2d>> positions;   // per frame, its vertex positions (empty: no flip count)
  std::vector<int> lost;                             // per frame, vertices lost so far (optional)
  std::function<int(int)> flips_at;                  // per frame, flipped triangles (optional: else from mesh and positions)
};

struct VideoMethod {
  std::string name;
  std::function<VideoMethodRun(cl::Context&, const VideoBenchInput&)> run;
};

VideoMethodRun fromTracks(const VideoBenchInput& in, rt::VertexTracks tracks) {
  VideoMethodRun r;
  r.field_at = rt::meshFieldProvider(in.mesh, in.uv, tracks, in.seq.size());
  r.positions = std::move(tracks.positions);
  r.lost = std::move(tracks.lost);
  return r;
}

// The video driver (retexture::trackVideoMesh + optimizeVideoTrack, default options): key
// frame 0 alone, or key frames 0 and the last (its ROI: the key ROI's points visible there).
VideoMethodRun driverRun(cl::Context& ctx, const VideoBenchInput& in, bool two_keys, bool optimize,
                         bool visibility = false) {
  const int F = in.seq.frameCount();
  std::vector<rt::VideoKeyFrame> keys{{0, in.seq.key_roi, "bench key 0"}};
  if (two_keys) {
    cv::Mat last = in.seq.visible[size_t(F - 1)].clone();
    cv::erode(last, last, cv::Mat(), cv::Point(-1, -1), 2);
    keys.push_back({F - 1, last, "bench key last"});
  }
  rt::VideoRetextureOptions o;
  o.local_optimize = optimize;
  o.global_optimize = optimize;
  o.visibility.enabled = visibility;
  auto track = std::make_shared<rt::VideoMeshTrack>(
      rt::trackVideoMesh(ctx, [&](int i) { return in.seq.frames[size_t(i)]; }, F, keys, false, o));
  rt::optimizeVideoTrack(ctx, *track, {}, o);
  VideoMethodRun r;
  const cv::Size size = in.seq.size();
  r.field_at = [track, size](int t) { return rt::videoFrameField(*track, t, size); };
  r.mesh = track->mesh;
  // Visibility shifting changes the mesh per frame: its own triangles and valid points.
  r.flips_at = [track](int t) { return rt::flippedTriangles(track->triangles(t), track->positions(t)); };
  std::cerr << "driver: " << track->trajectories.points << " points, deleted " << track->report.deleted
            << ", inserted " << track->report.inserted << ", refused " << track->report.insertions_refused
            << ", frames with hidden pixels " << track->report.hidden_frames << "\n";
  for (int t = 0; t < F; ++t) {
    std::vector<cv::Point2d> p;
    for (const auto& q : track->positions(t)) p.emplace_back(q);
    r.positions.push_back(std::move(p));
  }
  return r;
}

// The compared methods, one line each.
std::vector<VideoMethod> videoMethods() {
  return {
      {"chained_dis", [](cl::Context&, const VideoBenchInput& in) {
         return fromTracks(in, rt::trackVerticesChainedDis(in.seq.frames, in.mesh.vertices));
       }},
      {"chained_pyrlk", [](cl::Context&, const VideoBenchInput& in) {
         return fromTracks(in, rt::trackVerticesChainedPyrLk(in.seq.frames, in.mesh.vertices));
       }},
      {"retex_track_points", [](cl::Context& ctx, const VideoBenchInput& in) {
         return fromTracks(in, rt::trackVerticesRetex(ctx, in.seq.frames, in.mesh.vertices));
       }},
      {"retex_video_1key", [](cl::Context& ctx, const VideoBenchInput& in) { return driverRun(ctx, in, false, true); }},
      {"retex_video_1key_no_optimization",
       [](cl::Context& ctx, const VideoBenchInput& in) { return driverRun(ctx, in, false, false); }},
      {"retex_video_2keys", [](cl::Context& ctx, const VideoBenchInput& in) { return driverRun(ctx, in, true, true); }},
      {"retex_video_1key_visibility",
       [](cl::Context& ctx, const VideoBenchInput& in) { return driverRun(ctx, in, false, true, true); }},
      {"retex_video_2keys_visibility",
       [](cl::Context& ctx, const VideoBenchInput& in) { return driverRun(ctx, in, true, true, true); }},
  };
}

double round3(double v) { return std::round(v * 1000) / 1000; }

nlohmann::json driftJson(const rt::DriftStats& d) {
  return {{"mean", round3(d.mean)},     {"median", round3(d.median)}, {"p95", round3(d.p95)},
          {"max", round3(d.max)},       {"points", d.points},         {"occluded", d.occluded},
          {"lost", d.lost},             {"unresolved", d.unresolved}};
}

cv::Mat readRgb(const fs::path& p) {
  const cv::Mat bgr = cv::imread(p.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) return {};
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb, CV_32FC3, 1 / 255.0);
  return rgb;
}

enum class Clip { Deforming, Occluded, Analytic };

nlohmann::json runVideo(cl::Context& ctx, int width, Clip clip, const char* name) {
  if (width > 1280) return nullptr;
  const int height = width * 3 / 4;
  const fs::path data = dataDir();
  const fs::path tex_path = data / "textures" / "qt3d_ceramic_diamond_512.png";
  const fs::path sheet_path = data / "textures" / "skimage_gravel.png";
  const fs::path albedo_path = data / "textures" / "qt3d_walnut_512.png";
  const cv::Mat texture = readRgb(tex_path);
  if (texture.empty()) {
    std::cerr << name << ": skipped, " << tex_path << " not found\n";
    return nullptr;
  }
  const auto t_gen = std::chrono::steady_clock::now();
  rt::VideoGroundTruth seq;
  cv::Mat key_field;
  if (clip == Clip::Analytic) {
    cv::Mat albedo = readRgb(albedo_path);
    if (albedo.empty()) {
      std::cerr << name << ": skipped, " << albedo_path << " not found\n";
      return nullptr;
    }
    cv::resize(albedo, albedo, {}, 1.5, 1.5, cv::INTER_LINEAR);  // fewer tile seams across the frame
    test::AnalyticSequenceOptions o;
    const double s = width / 256.0;
    o.scene.width = width;
    o.scene.height = height;
    o.scene.amplitude *= s;
    o.scene.wavelength *= s;
    o.scene.roi_margin = 12 * s;
    o.frames = 100;
    seq = test::makeAnalyticSequence(o, test::photoAlbedo(albedo));
    key_field = seq.key_uv;
  } else {
    const cv::Mat photo = cv::imread(sheet_path.string(), cv::IMREAD_COLOR);
    if (photo.empty()) {
      std::cerr << name << ": skipped, " << sheet_path << " not found\n";
      return nullptr;
    }
    rt::DeformingSequenceOptions o;
    o.size = {width, height};
    o.frames = 100;
    o.occluder = clip == Clip::Occluded;
    seq = rt::makeDeformingSequence(photo, o);
    key_field = test::flatField(seq.key_roi);
  }
  const double gen_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_gen).count();
  cv::Mat key_img;
  seq.frames[0].convertTo(key_img, CV_32FC3, 1 / 255.0);
  cv::cvtColor(key_img, key_img, cv::COLOR_BGR2RGB);
  const rt::RoiMesh mesh = rt::buildMesh(key_img, seq.key_roi, "key ROI");
  const std::vector<cv::Point2d> uv = rt::vertexUv(key_field, mesh.vertices);
  const VideoBenchInput in{seq, mesh, uv, key_field};

  nlohmann::json methods = nlohmann::json::object();
  double track_ms = 0;
  // RETEX_VIDEO_METHODS=a,b runs only the methods whose names are listed (all when unset).
  const char* only = std::getenv("RETEX_VIDEO_METHODS");
  for (const VideoMethod& m : videoMethods()) {
    if (only && *only && ("," + std::string(only) + ",").find("," + m.name + ",") == std::string::npos) continue;
    const auto t0 = std::chrono::steady_clock::now();
    const VideoMethodRun run = m.run(ctx, in);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() /
                      (seq.frameCount() - 1);
    if (m.name == "retex_track_points") track_ms = ms;
    const cv::Mat own_key = run.field_at(0);
    const rt::SequenceEvaluation ev = rt::evaluateSequence(seq, run.field_at, own_key, texture, 1.0);
    nlohmann::json j;
    j["drift_px_last"] = driftJson(ev.last().drift);
    j["mean_drift_px"] = round3(ev.mean_drift);
    j["warping_error_last"] = round3(ev.last().warping_error);
    j["mean_warping_error"] = round3(ev.mean_warping_error);
    j["coverage_last"] = round3(ev.last().coverage);
    j["ms_per_frame"] = round3(ms);
    if (!run.positions.empty()) {
      const rt::RoiMesh& fm = run.mesh.triangles.empty() ? mesh : run.mesh;
      int max_flips = 0, frames_with_flips = 0, last_flips = 0;
      for (size_t t = 0; t < run.positions.size(); ++t) {
        const int f = run.flips_at ? run.flips_at(int(t)) : rt::countFlippedTriangles(fm, run.positions[t]);
        max_flips = std::max(max_flips, f);
        frames_with_flips += f > 0;
        last_flips = f;
      }
      j["flipped_triangles_last"] = last_flips;
      j["flipped_triangles_max"] = max_flips;
      j["frames_with_flips"] = frames_with_flips;
    }
    if (!run.lost.empty()) j["lost_vertices_last"] = run.lost.back();
    nlohmann::json dc = nlohmann::json::array(), pc = nlohmann::json::array(), wc = nlohmann::json::array();
    for (const auto& f : ev.frames) {
      dc.push_back(round3(f.drift.mean));
      pc.push_back(round3(f.drift.p95));
      wc.push_back(round3(f.warping_error));
    }
    j["drift_curve"] = dc;
    j["drift_p95_curve"] = pc;
    j["warping_error_curve"] = wc;
    methods[m.name] = j;
    std::cerr << name << " " << m.name << ": drift at frame " << seq.frameCount() - 1 << " "
              << ev.last().drift.mean << " px (median " << ev.last().drift.median << ", p95 " << ev.last().drift.p95
              << ", points " << ev.last().drift.points << "), warping error " << ev.last().warping_error << ", coverage "
              << ev.last().coverage << ", flips max " << j.value("flipped_triangles_max", -1) << "\n";
  }
  nlohmann::json j = record(name, width, height, 3, ctx, track_ms, 0, 0, 0);
  j.erase("twin_ms");
  j.erase("twin_over_kernel");
  j["frames"] = seq.frameCount();
  j["last_frame"] = seq.frameCount() - 1;
  j["sequence"] = seq.name;
  j["generate_s"] = round3(gen_s);
  j["mesh_vertices"] = mesh.vertices.size();
  j["mesh_triangles"] = mesh.triangles.size();
  j["key_roi_pixels"] = cv::countNonZero(seq.key_roi);
  j["methods"] = methods;
  j["note"] = "kernel_ms = retex_track_points ms per frame (wall); drift in key-frame pixels (points excluded while "
              "occluded or outside the ROI), warping error in texture intensity 0..1 (RGB mean)";
  return j;
}

}  // namespace

std::vector<Case> retextureVideoCases() {
  return {{"retexture_video_deforming",
           [](cl::Context& c, int n, const BenchConfig&) { return runVideo(c, n, Clip::Deforming, "retexture_video_deforming"); }},
          {"retexture_video_occluded",
           [](cl::Context& c, int n, const BenchConfig&) { return runVideo(c, n, Clip::Occluded, "retexture_video_occluded"); }},
          {"retexture_video_analytic",
           [](cl::Context& c, int n, const BenchConfig&) { return runVideo(c, n, Clip::Analytic, "retexture_video_analytic"); }}};
}

}  // namespace retex::bench
