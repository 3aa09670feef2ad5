// retex retexture video: replace the texture of a moving surface in a clip (Guo et al. 2008, §4).
//
//   key frames (--key-frames, ROIs from --mask-key / --rect-key / --scribbles-key; or
//   --auto-keys from the first one) -> one feature mesh shared by the key frames (ORB matches
//   pinned in texture space) -> the mesh tracked forward and backward from each key frame and
//   blended -> per-frame texture-coordinate fields -> texture + lighting per frame -> MP4.
// --keep-intermediates DIR holds the tracked mesh; a rerun with the same inputs and options
// reuses it (only the texture is applied again).
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "cl/kernel_source.h"
#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/memory.h"
#include "core/progress.h"
#include "core/summary.h"
#include "io/exr.h"
#include "io/corrections_json.h"
#include "io/image.h"
#include "io/video.h"
#include "pipelines/retexture/video.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;
namespace rt = retexture;

struct RetextureVideoOptions {
  std::string video;                     // --video: clip (file or folder of frames)
  std::string key_frames;                // --key-frames: K1,K2,... frame indices
  bool auto_keys = false;                // --auto-keys: choose key frames after the first one
  int max_interval = 60;                 // --max-interval: longest interval between automatic key frames
  std::vector<std::string> mask_keys;    // --mask-key K:M.png
  std::vector<std::string> rect_keys;    // --rect-key K:x,y,w,h
  std::vector<std::string> scribble_keys;  // --scribbles-key K:S.png
  std::string quad_key;                  // --quad-key K:x1,y1,...,x4,y4: a rectangle on a planar surface in key frame K (the first)
  double quad_aspect = 0;                // --quad-aspect: its width / height on the surface (0 = from the view)
  double focal = 0;                      // --focal: focal length in pixels for --quad-key (0 = estimated)
  std::string texture;                   // --texture
  double texture_scale = 1;              // --texture-scale
  double luminance_mix = 0.9;            // --luminance-mix
  double mesh_spacing = 12;              // --mesh-spacing
  std::string morph;                     // --morph FROM:TO
  std::string save_uv;                   // --save-uv DIR: per-frame uv_NNNNNN.exr
  std::string keep;                      // --keep-intermediates DIR
  std::string method = "dis";            // --method: tracker's flow (dis | retex)
  std::string corrections;               // --corrections C.json: hand-dragged positions (frame, point, x, y)
  bool no_local = false;                 // --no-local-optimize
  bool no_global = false;                // --no-global-optimize
  bool visibility = false;               // --visibility: visibility shifting (§4.2)
  std::string output;                    // -o: .mp4 or a frame folder
  void check() const;
};

void RetextureVideoOptions::check() const {
  RETEX_CHECK_INPUT(!video.empty(), "--video", "an input video is required");
  RETEX_CHECK_INPUT(!texture.empty(), "--texture", "a texture is required");
  RETEX_CHECK_INPUT(!output.empty(), "-o", "an output video is required");
  RETEX_CHECK_INPUT(!key_frames.empty(), "--key-frames", "give at least one key frame (--key-frames 0,40)");
  RETEX_CHECK_INPUT(texture_scale > 0 && texture_scale <= 1000, "--texture-scale",
                    "texture scale must be in (0, 1000], got {}", texture_scale);
  RETEX_CHECK_INPUT(luminance_mix >= 0 && luminance_mix <= 1, "--luminance-mix",
                    "luminance mix must be in [0, 1], got {}", luminance_mix);
  RETEX_CHECK_INPUT(mesh_spacing >= 2 && mesh_spacing <= 1000, "--mesh-spacing",
                    "mesh spacing must be 2..1000 pixels, got {}", mesh_spacing);
  RETEX_CHECK_INPUT(max_interval >= 2 && max_interval <= 100000, "--max-interval",
                    "the interval must be 2..100000 frames, got {}", max_interval);
  RETEX_CHECK_INPUT(method == "dis" || method == "retex", "--method", "method must be dis or retex, got '{}'", method);
  RETEX_CHECK_INPUT(io::isVideoExtension(output) || fs::path(output).extension().empty(), "-o",
                    "output must be a video file (.mp4) or a folder for frames, got '{}'", output);
}

// "K1,K2,..." -> ascending distinct frame indices.
std::vector<int> parseKeyFrames(const std::string& text) {
  std::vector<int> keys;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    RETEX_CHECK_INPUT(!item.empty() && item.size() <= 9 && item.find_first_not_of("0123456789") == std::string::npos,
                      "--key-frames", "key frames must be non-negative frame numbers K1,K2,..., got '{}'", text);
    keys.push_back(std::stoi(item));
  }
  RETEX_CHECK_INPUT(!keys.empty(), "--key-frames", "no key frame in '{}'", text);
  for (size_t i = 1; i < keys.size(); ++i)
    RETEX_CHECK_INPUT(keys[i] > keys[i - 1], "--key-frames", "key frames must be ascending and distinct, got '{}'", text);
  return keys;
}

// "K:rest" -> (K, rest).
std::pair<int, std::string> parseKeyed(const std::string& text, const std::string& flag, const std::string& what) {
  const size_t colon = text.find(':');
  const std::string k = colon == std::string::npos ? "" : text.substr(0, colon);
  RETEX_CHECK_INPUT(!k.empty() && k.size() <= 9 && k.find_first_not_of("0123456789") == std::string::npos &&
                        colon + 1 < text.size(),
                    flag, "expected K:{} (a key frame number, ':', {}), got '{}'", what, what, text);
  return {std::stoi(k), text.substr(colon + 1)};
}

// "FROM:TO" frame numbers.
std::pair<int, int> parseMorph(const std::string& text) {
  const auto [from, rest] = parseKeyed(text, "--morph", "TO");
  RETEX_CHECK_INPUT(rest.find_first_not_of("0123456789") == std::string::npos && rest.size() <= 9, "--morph",
                    "morph must be FROM:TO frame numbers, got '{}'", text);
  const int to = std::stoi(rest);
  RETEX_CHECK_INPUT(to >= from, "--morph", "morph must end at or after it starts, got '{}'", text);
  return {from, to};
}

// A hash of everything the tracked mesh depends on (inputs' bytes and the options that steer it).
std::string trackKey(const std::vector<std::string>& files, const std::string& settings) {
  std::uint64_t h = cl::fnv1a64(settings);
  for (const auto& f : files) {
    std::error_code ec;
    if (fs::is_directory(f, ec)) {
      std::vector<fs::path> entries;
      for (const auto& e : fs::directory_iterator(f)) entries.push_back(e.path());
      std::sort(entries.begin(), entries.end());
      for (const auto& e : entries) h = cl::fnv1a64(e.filename().string() + readFile(e), h);
    } else {
      h = cl::fnv1a64(readFile(f), h);
    }
  }
  return fmt::format("{:016x}", h);
}

void runRetextureVideo(const CLI::App& cmd, const CommonFlags& flags, const RetextureVideoOptions& o) {
  applyCommonFlags(flags);
  o.check();
  rejectUnless(cmd, "--max-interval", o.auto_keys, "--auto-keys");
  std::vector<NamedPath> inputs{{o.video, "--video"}, {o.texture, "--texture"}};
  if (!o.corrections.empty()) inputs.push_back({o.corrections, "--corrections"});
  Summary summary("retexture video");
  Stopwatch total, sw;

  // Every input is read and checked before any device work or output.
  const std::vector<int> key_list = parseKeyFrames(o.key_frames);
  RETEX_CHECK_INPUT(!o.auto_keys || key_list.size() == 1, "--auto-keys",
                    "--auto-keys starts from one key frame, got {}", key_list.size());
  std::map<int, std::pair<std::string, std::string>> roi_spec;  // key -> (flag, value)
  auto addSpec = [&](const std::vector<std::string>& items, const std::string& flag, const std::string& what) {
    for (const auto& s : items) {
      const auto [k, v] = parseKeyed(s, flag, what);
      RETEX_CHECK_INPUT(std::find(key_list.begin(), key_list.end(), k) != key_list.end(), flag,
                        "frame {} is not one of the key frames ({})", k, o.key_frames);
      RETEX_CHECK_INPUT(!roi_spec.count(k), flag, "key frame {} has two ROIs", k);
      roi_spec[k] = {flag, v};
      if (flag != "--rect-key") inputs.push_back({v, flag});
    }
  };
  addSpec(o.mask_keys, "--mask-key", "M.png");
  addSpec(o.rect_keys, "--rect-key", "x,y,w,h");
  addSpec(o.scribble_keys, "--scribbles-key", "S.png");
  std::optional<rt::PlaneQuadOptions> quad;
  if (!o.quad_key.empty()) {
    const auto [k, corners] = parseKeyed(o.quad_key, "--quad-key", "x1,y1,...,x4,y4");
    RETEX_CHECK_INPUT(k == key_list.front(), "--quad-key", "the quad must be on the first key frame ({}), got frame {}",
                      key_list.front(), k);
    rt::PlaneQuadOptions q;
    q.corners = rt::parseQuad(corners, "--quad-key");
    q.aspect = o.quad_aspect;
    q.focal = o.focal;
    quad = q;
    if (!roi_spec.count(k)) roi_spec[k] = {"--quad-key", corners};
  }
  RETEX_CHECK_INPUT(o.quad_aspect >= 0 && o.quad_aspect < 1000, "--quad-aspect", "must be in [0, 1000), got {}", o.quad_aspect);
  RETEX_CHECK_INPUT(o.focal >= 0 && o.focal < 1e7, "--focal", "focal length must be in [0, 1e7) pixels, got {}", o.focal);
  RETEX_CHECK_INPUT(roi_spec.count(key_list.front()), "--mask-key",
                    "the first key frame ({}) needs a ROI: --mask-key {}:M.png, --rect-key or --scribbles-key",
                    key_list.front(), key_list.front());
  checkOutputSparesInputs(o.output, "-o", inputs);
  if (!o.save_uv.empty()) checkOutputSparesInputs(o.save_uv, "--save-uv", inputs);
  if (!o.keep.empty()) checkOutputSparesInputs(o.keep, "--keep-intermediates", inputs);
  const auto morph = o.morph.empty() ? std::optional<std::pair<int, int>>() : std::optional(parseMorph(o.morph));

  auto source = readFor("--video", [&] { return io::openFrameSource(o.video); });
  const io::VideoInfo info = source->info();
  RETEX_CHECK_INPUT(info.frame_count > 0, "--video", "{} has no frames", o.video);
  for (int k : key_list)
    RETEX_CHECK_INPUT(k < info.frame_count, "--key-frames", "key frame {} is out of range: {} has {} frames (0..{})", k,
                      o.video, info.frame_count, info.frame_count - 1);
  if (morph)
    RETEX_CHECK_INPUT(morph->first < info.frame_count, "--morph", "morph starts at frame {}, after the clip's last ({})",
                      morph->first, info.frame_count - 1);
  RETEX_CHECK_INPUT(!io::isVideoExtension(o.output) || (info.width % 2 == 0 && info.height % 2 == 0), "-o",
                    "an MP4 needs even frame sides (4:2:0), the clip is {}x{}: write a frame folder instead",
                    info.width, info.height);
  checkHostMemory(std::uint64_t(info.frame_count) * std::uint64_t(info.width) * std::uint64_t(info.height) * 3 +
                      std::uint64_t(info.width) * std::uint64_t(info.height) * 200,
                  fmt::format("{} frames of {}x{}", info.frame_count, info.width, info.height), "--video");
  std::vector<cv::Mat> frames;
  frames.reserve(size_t(info.frame_count));
  {
    Progress decoding("decode", size_t(info.frame_count));
    cv::Mat frame;
    while (source->read(frame)) {
      RETEX_CHECK_INPUT(frame.cols == info.width && frame.rows == info.height, "--video",
                        "frame {} is {}x{}, the first is {}x{}", frames.size(), frame.cols, frame.rows, info.width,
                        info.height);
      frames.push_back(frame.clone());
      decoding.advance();
    }
    decoding.finish();
  }
  const cv::Size size(info.width, info.height);
  // Corrections name mesh vertices (video_track.json of an earlier run): their range is checked
  // once the mesh exists, their frames now.
  const std::vector<rt::TrajectoryCorrection> corrections =
      o.corrections.empty() ? std::vector<rt::TrajectoryCorrection>()
                            : readFor("--corrections", [&] {
                                return io::readCorrections(o.corrections, io::CorrectionLimits{int(frames.size()), -1});
                              });
  io::ImageReadOptions rgb;
  rgb.channels = 3;
  rgb.keep_alpha = false;
  const cv::Mat texture = readFor("--texture", [&] { return io::readImage(o.texture, rgb); });
  std::vector<rt::VideoKeyFrame> keys;
  for (int k : key_list) {
    rt::VideoKeyFrame key;
    key.frame = k;
    auto it = roi_spec.find(k);
    if (it != roi_spec.end()) {
      const auto& [flag, value] = it->second;
      key.subject = flag;
      if (flag == "--mask-key") {
        const cv::Mat m = readFor(flag, [&] { return io::readImage(value); });
        key.roi = rt::roiFromMask(maskPlane(m), size, flag);
      } else if (flag == "--quad-key") {
        key.roi = rt::quadMask(quad->corners, size);
      } else if (flag == "--rect-key") {
        key.roi = rt::roiFromRect(rt::frameToRgb(frames[size_t(k)]), rt::parseRect(value, flag), flags.seed, flag);
      } else {
        const cv::Mat s = readFor(flag, [&] { return io::readImage(value, rgb); });
        key.roi = rt::roiFromScribbles(rt::frameToRgb(frames[size_t(k)]), s, flags.seed, flag);
      }
    }
    keys.push_back(std::move(key));
  }
  summary.addTiming("load", sw.ms());

  rt::VideoRetextureOptions opt;
  opt.image.texture_scale = o.texture_scale;
  opt.image.luminance_mix = o.luminance_mix;
  opt.image.mesh.max_spacing = o.mesh_spacing;
  opt.image.mesh.feature_spacing = std::min(opt.image.mesh.feature_spacing, o.mesh_spacing);
  opt.max_interval = o.max_interval;
  opt.seed = flags.seed;
  if (quad) {
    (void)rt::planeFromQuad(*quad, size, "--quad-key");  // bad corners fail here, before any work
    opt.image.quad = quad;
  }
  opt.local_optimize = !o.no_local;
  opt.global_optimize = !o.no_global;
  opt.visibility.enabled = o.visibility;
  auto ctx = openContext(flags);
  if (o.method == "retex") opt.track.flow = video::retexFlow(*ctx);
  opt.check();

  // The tracked mesh: reused from --keep-intermediates when the inputs and options are the same.
  std::vector<std::string> key_files{o.video};
  std::string settings = fmt::format("v3|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}", o.key_frames, o.auto_keys, o.max_interval,
                                     o.mesh_spacing, o.method, flags.seed, o.texture_scale, o.no_local, o.quad_key,
                                     o.quad_aspect, o.focal);
  settings += fmt::format("|visibility:{}", o.visibility);
  for (const auto& [k, spec] : roi_spec) {
    settings += fmt::format("|{}:{}", k, spec.first);
    if (spec.first == "--rect-key" || spec.first == "--quad-key") settings += spec.second;
    else key_files.push_back(spec.second);
  }
  const std::string key = o.keep.empty() ? std::string() : trackKey(key_files, settings);
  rt::VideoMeshTrack track;
  bool reused = false;
  sw.reset();
  if (!o.keep.empty()) reused = readFor("--keep-intermediates", [&] { return rt::loadVideoTrack(o.keep, key, track); });
  if (reused) {
    RETEX_CHECK_INPUT(track.frames() == int(frames.size()), "--keep-intermediates",
                      "the saved track has {} frames, the clip {}", track.frames(), frames.size());
  } else {
    Progress progress("track", 0);
    size_t shown = 0;
    track = rt::trackVideoMesh(
        *ctx, [&](int i) { return frames[size_t(i)]; }, int(frames.size()), keys, o.auto_keys, opt,
        [&](int done, int) {
          progress.advance(size_t(done) - shown);
          shown = size_t(done);
        });
    progress.finish();
    for (const auto& [stage, ms] : track.report.timings_ms) summary.addTiming(stage, ms);
    if (!o.keep.empty()) rt::saveVideoTrack(o.keep, track, key);
  }
  summary.addTiming(reused ? "track_reused" : "track_total", sw.ms());
  // The global optimization always runs (on the tracked trajectories, saved or not): corrections
  // change it alone.
  rt::optimizeVideoTrack(*ctx, track, corrections, opt);
  summary.addTiming("global", track.report.timings_ms["global"]);

  // Per frame: field, texture + lighting, morph, write.
  sw.reset();
  io::VideoWriteOptions w;
  w.fps = info.fps > 0 ? info.fps : 25;
  auto sink = io::openFrameSink(o.output, size, w);
  std::optional<StagedDir> uv_dir;
  if (!o.save_uv.empty()) {
    uv_dir.emplace(o.save_uv, "--save-uv", "uv_000000.exr", true);
    uv_dir->create();
  }
  double coverage = 0;
  {
    Progress progress("render", frames.size());
    for (int t = 0; t < int(frames.size()); ++t) {
      const cv::Mat field = rt::videoFrameField(track, t, size);
      const cv::Mat image = rt::frameToRgb(frames[size_t(t)]);
      cv::Mat out = rt::applyTexture(*ctx, image, field, texture, opt.image);
      if (morph) {
        const double a = rt::morphWeight(t, morph->first, morph->second);
        cv::addWeighted(out, a, image, 1 - a, 0, out);
      }
      sink->write(rt::rgbToFrame(out));
      if (uv_dir) io::writeExr(uv_dir->create() / fmt::format("uv_{:06d}.exr", t), field, {"u", "v"});
      cv::Mat finite = field == field;  // per channel: not NaN
      std::vector<cv::Mat> ch;
      cv::split(finite, ch);
      coverage += double(cv::countNonZero(ch[0])) / double(size.area());
      progress.advance();
    }
    progress.finish();
  }
  sink->close();
  if (uv_dir) uv_dir->commit();
  summary.addTiming("render", sw.ms());
  summary.addOutput("video", o.output);
  if (uv_dir) summary.addOutput("uv", o.save_uv);
  summary.addTiming("total", total.ms());

  nlohmann::json& j = summary.json();
  j["video"] = o.video;
  j["texture"] = o.texture;
  j["frames"] = int(frames.size());
  j["width"] = size.width;
  j["height"] = size.height;
  j["key_frames"] = track.key_frames;
  j["track_reused"] = reused;
  j["mesh"] = {{"vertices", track.trajectories.points},
               {"triangles", track.mesh.triangles.size()},
               {"shared_vertices", track.report.shared_vertices}};
  j["matches"] = {{"ratio_test", track.report.matches},
                  {"fundamental_inliers", track.report.inliers},
                  {"anchored", track.report.anchored},
                  {"snapped", track.report.snapped}};
  j["lost_samples"] = track.report.lost_samples;
  j["visibility"] = {{"enabled", opt.visibility.enabled},
                     {"deleted", track.report.deleted},
                     {"inserted", track.report.inserted},
                     {"insertions_refused", track.report.insertions_refused},
                     {"insertions_unmatched", track.report.insertions_unmatched},
                     {"hidden_frames", track.report.hidden_frames}};
  j["plane"] = bool(track.plane);
  const rt::LocalOptimizeReport& lr = track.report.local;
  j["local"] = {{"enabled", opt.local_optimize},
                {"unstable", lr.unstable},
                {"colour", lr.colour},
                {"motion", lr.motion},
                {"orientation", lr.orientation},
                {"shape", lr.shape},
                {"low_confidence", lr.low_confidence},
                {"reestimated", lr.reestimated},
                {"searched", lr.searched},
                {"unresolved_flips", lr.unresolved_flips}};
  const rt::GlobalOptimizeReport& gr = track.report.global;
  j["global"] = {{"enabled", opt.global_optimize},     {"corrections", gr.corrections},
                 {"flipped_tracked", gr.flipped_tracked}, {"flipped_before", gr.flipped_before},
                 {"flipped_after", gr.flipped_after},   {"mean_shift_px", gr.mean_shift_px},
                 {"max_shift_px", gr.max_shift_px}};
  j["flipped_frames"] = track.report.flipped_frames;
  j["max_flipped_triangles"] = track.report.max_flipped;
  j["mean_coverage"] = coverage / double(frames.size());
  if (morph) {
    const int from = morph->first, to = morph->second;
    j["morph"] = {from, to};
  }
  j["device"] = deviceJson(ctx->info());
  j["output"] = o.output;
  if (!o.keep.empty()) summary.write(fs::path(o.keep) / "summary.json");
  if (flags.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex retexture video: wrote {} ({} frames of {}x{}, key frames {}, {} mesh vertices{})\n", o.output,
               frames.size(), size.width, size.height, fmt::join(track.key_frames, ","), track.trajectories.points,
               reused ? ", tracked mesh reused" : "");
}

}  // namespace

void addRetextureVideoCommand(CLI::App& group) {
  auto flags = std::make_shared<CommonFlags>();
  auto o = std::make_shared<RetextureVideoOptions>();
  CLI::App* cmd =
      group.add_subcommand("video", "Retexture a moving surface through a clip (Guo et al. 2008 §4)")
          ->footer(
              "Example:\n"
              "  retex retexture video --video clip.mp4 --key-frames 0,40 --mask-key 0:m0.png --mask-key 40:m40.png "
              "--texture t.png -o out.mp4\n"
              "  retex retexture video --video frames/ --key-frames 0 --auto-keys --max-interval 30 --rect-key "
              "0:40,30,200,160 --texture t.png -o out.mp4\n"
              "  retex retexture video --video clip.mp4 --key-frames 0 --mask-key 0:m.png --texture t.png "
              "--morph 10:30 --keep-intermediates work -o morph.mp4\n"
              "A rerun with the same --keep-intermediates folder and inputs reuses the tracked mesh.");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--video", o->video, "Input clip: a video file (.mp4 .avi ...) or a folder of numbered frames")->required();
  cmd->add_option("--key-frames", o->key_frames, "Key frames K1,K2,... (frame numbers, ascending)")->required();
  cmd->add_flag("--auto-keys", o->auto_keys,
                "Choose further key frames from the first one's ROI carried through the clip (largest visible ROI, "
                "no interval over --max-interval)");
  cmd->add_option("--max-interval", o->max_interval, "With --auto-keys: longest interval between key frames (frames)")
      ->capture_default_str();
  cmd->add_option("--mask-key", o->mask_keys, "K:M.png: the ROI of key frame K as a mask image; repeatable")
      ->allow_extra_args(false);
  cmd->add_option("--rect-key", o->rect_keys, "K:x,y,w,h: the ROI of key frame K from a rectangle (GrabCut); repeatable")
      ->allow_extra_args(false);
  cmd->add_option("--scribbles-key", o->scribble_keys,
                  "K:S.png: the ROI of key frame K from scribbles (red object, blue background; GrabCut); repeatable")
      ->allow_extra_args(false);
  cmd->add_option("--quad-key", o->quad_key,
                  "K:x1,y1,...,x4,y4: corners of a rectangle on a planar surface in the first key frame (texture "
                  "top-left, top-right, bottom-right, bottom-left): each frame gets the plane's exact homography, "
                  "fitted to the tracked mesh; the ROI is the quad unless a mask/rectangle/scribbles gives it");
  cmd->add_option("--quad-aspect", o->quad_aspect, "The quad's width / height on the surface (0 = from the view)");
  cmd->add_option("--focal", o->focal, "Camera focal length in pixels for --quad-key (0 = estimated)");
  cmd->add_option("--texture", o->texture, "The new texture (tiled over the surface)")->required();
  cmd->add_option("--texture-scale", o->texture_scale, "Texture magnification (2 = textons twice as large)")->capture_default_str();
  cmd->add_option("--luminance-mix", o->luminance_mix, "m in Y = (1-m) Y_texture + m Y_image")->capture_default_str();
  cmd->add_option("--mesh-spacing", o->mesh_spacing, "Largest distance between mesh points (pixels)")->capture_default_str();
  cmd->add_option("--morph", o->morph, "FROM:TO: blend from the original to the new texture over these frames (Fig. 17)");
  cmd->add_option("--save-uv", o->save_uv, "Folder for every frame's texture-coordinate field (uv_NNNNNN.exr)");
  cmd->add_option("--keep-intermediates", o->keep,
                  "Folder for the tracked mesh (video_track.json, trajectories.exr, key frames' uv/ROI) and "
                  "summary.json; a rerun reuses the track");
  cmd->add_option("--method", o->method, "Flow that starts each tracking step: dis (OpenCV DIS) or retex (video::flow)")
      ->capture_default_str();
  cmd->add_option("--corrections", o->corrections,
                  "Hand corrections {\"corrections\": [{\"frame\", \"point\", \"x\", \"y\"}]} (point: a vertex of "
                  "video_track.json), applied before the global optimization (§4.1.2)");
  cmd->add_flag("--no-local-optimize", o->no_local, "Skip the per-frame local optimization (§4.1.1)");
  cmd->add_flag("--no-global-optimize", o->no_global, "Skip the global optimization (§4.1.2; corrections still apply)");
  cmd->add_flag("--visibility", o->visibility,
                "Visibility shifting (§4.2): GrabCut around the mesh boundary, occluded points deleted and re-inserted "
                "(for an occluder or an object boundary; off by default)");
  cmd->add_option("-o,--output", o->output, "Output: .mp4 (H.264) or a folder for PNG frames")->required();
  cmd->callback([cmd, flags, o] { runRetextureVideo(*cmd, *flags, *o); });
}

}  // namespace retex::app
