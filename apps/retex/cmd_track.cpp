// retex track: points followed through a video or a folder of frames, forward and backward
// from a key frame (video::trackPoints: flow initialisation, pyramidal and reference-patch
// Lucas-Kanade, forward-backward confidence; docs/video.md "Point tracking").
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/memory.h"
#include "core/progress.h"
#include "core/summary.h"
#include "io/io_util.h"
#include "io/points_json.h"
#include "io/video.h"
#include "video/track.h"

namespace retex::app {

namespace {

namespace fs = std::filesystem;

struct TrackCliOptions {
  std::string video;      // --video: video file or folder of numbered frames
  std::string points;     // --points: points.json (positions in the key frame)
  int from_frame = 0;     // --from-frame: the key frame the points are given in
  std::string output;     // -o: tracks.json
  std::string viz;        // --viz: folder of frames (or .mp4) with the tracks drawn
  std::string method = "retex";  // --method: flow initialisation, retex (video::flow) or dis (OpenCV DIS medium)
  double min_confidence = 0.2;   // --min-confidence: below this a point is lost
  void check() const;
};

void TrackCliOptions::check() const {
  RETEX_CHECK_INPUT(!output.empty(), "-o", "an output file is required");
  RETEX_CHECK_INPUT(io::detail::lowerExtension(output) == ".json", "-o", "the tracks are written as .json, got '{}'",
                    output);
  RETEX_CHECK_INPUT(method == "retex" || method == "dis", "--method", "method must be retex or dis, got '{}'", method);
  RETEX_CHECK_INPUT(from_frame >= 0, "--from-frame", "the key frame must be >= 0, got {}", from_frame);
  RETEX_CHECK_INPUT(min_confidence >= 0 && min_confidence < 1, "--min-confidence",
                    "minimum confidence must be in [0, 1), got {}", min_confidence);
}

// The tracks drawn on a frame: a dot per valid point, green (confident) to red, with its
// path over the last 10 frames.
cv::Mat drawTracks(const cv::Mat& bgr, const io::Tracks& tracks, int frame) {
  cv::Mat out = bgr.clone();
  const int radius = std::max(2, std::min(bgr.cols, bgr.rows) / 160);
  for (size_t p = 0; p < tracks.ids.size(); ++p) {
    const io::TrackSample& s = tracks.samples[size_t(frame)][p];
    if (!s.valid) continue;
    for (int f = std::max(0, frame - 10); f < frame; ++f) {
      const io::TrackSample &a = tracks.samples[size_t(f)][p], &b = tracks.samples[size_t(f + 1)][p];
      if (a.valid && b.valid) cv::line(out, a.pos, b.pos, cv::Scalar(255, 200, 0), 1, cv::LINE_AA);
    }
    const double c = std::clamp(double(s.confidence), 0.0, 1.0);
    cv::circle(out, s.pos, radius, cv::Scalar(0, 255 * c, 255 * (1 - c)), cv::FILLED, cv::LINE_AA);
  }
  return out;
}

void runTrack(const CommonFlags& flags, const TrackCliOptions& o) {
  applyCommonFlags(flags);
  o.check();
  {
    const std::vector<NamedPath> inputs{{o.video, "--video"}, {o.points, "--points"}};
    checkOutputSparesInputs(o.output, "-o", inputs);
    checkOutputSparesInputs(o.viz, "--viz", inputs);
  }
  Summary summary("track");
  Stopwatch total, sw;
  // Inputs first: the frames' source, the points, their range.
  auto source = readFor("--video", [&] { return io::openFrameSource(o.video); });
  const io::VideoInfo info = source->info();
  RETEX_CHECK_INPUT(info.frame_count > 0, "--video", "{} has no frames", o.video);
  RETEX_CHECK_INPUT(o.from_frame < info.frame_count, "--from-frame", "frame {} is out of range: {} has {} frames (0..{})",
                    o.from_frame, o.video, info.frame_count, info.frame_count - 1);
  const io::PointSet set = readFor("--points", [&] { return io::readPoints(o.points); });
  RETEX_CHECK_INPUT(!set.points.empty(), "--points", "{} holds no points", o.points);
  for (size_t i = 0; i < set.points.size(); ++i) {
    const cv::Point2f p = set.points[i];
    RETEX_CHECK_INPUT(p.x >= 0 && p.y >= 0 && p.x <= info.width - 1 && p.y <= info.height - 1, "--points",
                      "point {} at ({}, {}) is outside the {}x{} frames of {}", set.ids[i], p.x, p.y, info.width,
                      info.height, o.video);
  }
  // Every frame is decoded once and kept (grey for tracking; colour too for --viz): the
  // tracker visits key..last, then key..0.
  const bool viz = !o.viz.empty();
  checkHostMemory(std::uint64_t(info.frame_count) * std::uint64_t(info.width) * std::uint64_t(info.height) * (viz ? 4 : 1),
                  fmt::format("{} frames of {}x{}", info.frame_count, info.width, info.height), "--video");
  std::vector<cv::Mat> grey, colour;
  grey.reserve(size_t(info.frame_count));
  {
    Progress decoding("decode", size_t(info.frame_count));
    cv::Mat frame;
    while (source->read(frame)) {
      RETEX_CHECK_INPUT(frame.cols == info.width && frame.rows == info.height, "--video",
                        "frame {} is {}x{}, the first is {}x{}", grey.size(), frame.cols, frame.rows, info.width,
                        info.height);
      cv::Mat g;
      cv::cvtColor(frame, g, cv::COLOR_BGR2GRAY);
      grey.push_back(g);
      if (viz) colour.push_back(frame.clone());
      decoding.advance();
    }
    decoding.finish();
  }
  summary.addTiming("decode", sw.ms());

  auto ctx = openContext(flags);
  video::TrackOptions options;
  options.min_confidence = float(o.min_confidence);
  if (o.method == "dis") options.flow = video::disFlow();
  else options.flow = video::retexFlow(*ctx);
  std::vector<video::TrackedPoint> points;
  for (size_t i = 0; i < set.points.size(); ++i) {
    video::TrackedPoint p;
    p.id = set.ids[i];
    p.pos = set.points[i];
    points.push_back(p);
  }
  sw.reset();
  Progress progress("track", grey.size() + 1);
  const io::Tracks tracks = video::trackPoints(
      *ctx, [&](int i) { return grey[size_t(i)]; }, int(grey.size()), points, o.from_frame, options,
      [&](int, int) { progress.advance(); });
  summary.addTiming("track", sw.ms());

  // Figures: points still tracked at the clip's ends, mean confidence.
  auto validAt = [&](int f) {
    int n = 0;
    for (const auto& s : tracks.samples[size_t(f)]) n += s.valid;
    return n;
  };
  double conf = 0;
  long samples = 0;
  for (const auto& row : tracks.samples)
    for (const auto& s : row)
      if (s.valid) conf += s.confidence, ++samples;

  sw.reset();
  if (viz) {
    auto sink = io::openFrameSink(o.viz, cv::Size(info.width, info.height), [&] {
      io::VideoWriteOptions w;
      w.fps = info.fps > 0 ? info.fps : 25;
      return w;
    }());
    for (int f = 0; f < int(colour.size()); ++f) sink->write(drawTracks(colour[size_t(f)], tracks, f));
    sink->close();
    summary.addOutput("viz", o.viz);
  }
  io::writeTracks(o.output, tracks);
  summary.addOutput("tracks", o.output);
  progress.advance();
  progress.finish();
  summary.addTiming("write", sw.ms());
  summary.addTiming("total", total.ms());
  nlohmann::json& j = summary.json();
  j["video"] = o.video;
  j["points_file"] = o.points;
  j["frames"] = int(grey.size());
  j["width"] = info.width;
  j["height"] = info.height;
  j["key_frame"] = o.from_frame;
  j["method"] = o.method;
  j["points"] = int(points.size());
  j["valid_first_frame"] = validAt(0);
  j["valid_last_frame"] = validAt(int(grey.size()) - 1);
  j["mean_confidence"] = samples ? conf / double(samples) : 0.0;
  j["device"] = deviceJson(ctx->info());
  j["output"] = o.output;
  if (flags.json)
    std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex track: wrote {} ({} points over {} frames from key frame {}; {} tracked to the first frame, {} "
               "to the last)\n",
               o.output, points.size(), grey.size(), o.from_frame, validAt(0), validAt(int(grey.size()) - 1));
}

}  // namespace

void addTrackCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  auto o = std::make_shared<TrackCliOptions>();
  CLI::App* cmd =
      app.add_subcommand("track", "Follow points through a video, forward and backward from a key frame")
          ->footer(
              "Example:\n"
              "  retex track --video clip.mp4 --points corners.json --from-frame 0 -o tracks.json\n"
              "  retex track --video frames/ --points p.json --from-frame 40 --viz tracks.mp4 -o tracks.json --json\n"
              "points.json: {\"points\": [[x, y], ...]} or {\"points\": [{\"id\": 3, \"x\": 10.5, \"y\": 20}, ...]}\n"
              "tracks.json: per point one [x, y, confidence] or null (lost) per frame (docs/video.md)");
  addCommonFlags(cmd, *flags);
  cmd->add_option("--video", o->video, "Video file (.mp4 .avi .mov .mkv ...) or a folder of numbered frames")->required();
  cmd->add_option("--points", o->points, "points.json: the points' positions in the key frame (pixels)")->required();
  cmd->add_option("--from-frame", o->from_frame, "The key frame the points are given in (0-based)")->capture_default_str();
  cmd->add_option("-o,--output", o->output, "tracks.json")->required();
  cmd->add_option("--viz", o->viz, "Frames with the tracks drawn: a folder of PNGs, or an .mp4");
  cmd->add_option("--method", o->method, "Flow that starts each step: retex (video::flow) or dis (OpenCV DIS medium)")
      ->capture_default_str();
  cmd->add_option("--min-confidence", o->min_confidence, "A point whose confidence falls below this is lost")
      ->capture_default_str();
  cmd->callback([flags, o] { runTrack(*flags, *o); });
}

}  // namespace retex::app
