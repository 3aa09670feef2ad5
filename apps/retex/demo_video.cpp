// `retex demo`, video retexturing (Guo et al. §4): a 24-frame clip made here from the bundled
// sample photo (the chair under a known smooth similarity plus a small non-rigid wiggle, over a
// plain background), retextured from key frames 0 and 23 (their masks: the photo's alpha
// carried by the known motion). Writes retexture_video.mp4 (a PNG frame folder when the FFmpeg
// module is missing) and retexture_video_sheet.png (input and output frames side by side), and
// reports the tracked vertices' distance to where the known motion puts them.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/log.h"
#include "demo_pipelines.h"
#include "io/video.h"
#include "pipelines/retexture/video.h"

namespace retex::app {

namespace {

constexpr int kFrames = 24;
constexpr int kSide = 256;

// Frame t's map from the (downscaled) photo to the frame: a similarity about the centre.
cv::Matx23d frameWarp(int t) {
  const double ph = 2 * CV_PI * t / (kFrames - 1);
  const double a = 0.06 * std::sin(ph), s = 1 + 0.04 * std::sin(0.5 * ph);
  const double dx = 10 * std::sin(ph), dy = 6 * (1 - std::cos(ph));
  const double c = s * std::cos(a), sn = s * std::sin(a), h = kSide / 2.0;
  return {c, -sn, h + dx - (c * h - sn * h), sn, c, h + dy - (sn * h + c * h)};
}

// The non-rigid part: a smooth travelling wave of at most 1.5 px (frame coordinates).
cv::Point2d wiggle(int t, double x, double y) {
  return {1.5 * std::sin(y / 23.0 + t / 5.0), 1.0 * std::cos(x / 29.0 + t / 7.0)};
}

// Where photo pixel p is in frame t (the similarity, then the wave at the result: solved by
// fixed-point iteration, since the wave is applied by backward sampling).
cv::Point2d carry(int t, cv::Point2d p) {
  const cv::Matx23d w = frameWarp(t);
  const cv::Point2d q(w(0, 0) * p.x + w(0, 1) * p.y + w(0, 2), w(1, 0) * p.x + w(1, 1) * p.y + w(1, 2));
  cv::Point2d r = q;
  for (int i = 0; i < 20; ++i) r = q - wiggle(t, r.x, r.y);  // frame(r) samples warped(r + wiggle(r)) = warped(q)
  return r;
}

cv::Mat stripes(int side) {
  cv::Mat t(side, side, CV_32FC3);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const bool a = ((x + y) / 12) % 2 == 0, b = ((x - y + 4 * side) / 12) % 2 == 0;
      t.at<cv::Vec3f>(y, x) = a == b ? cv::Vec3f(0.95f, 0.8f, 0.2f) : cv::Vec3f(0.15f, 0.35f, 0.75f);
    }
  return t;
}

}  // namespace

void runDemoVideo(cl::Context& ctx, const cv::Mat& photo_rgba, std::uint64_t seed, const fs::path& out,
                  Summary& summary, const DemoSave& save) {
  ScopedStage stage(summary, "retexture_video");
  // The chair's square bounding box (alpha), with a margin, at kSide x kSide.
  std::vector<cv::Mat> full;
  cv::split(photo_rgba, full);
  cv::Rect box = cv::boundingRect(full[3] > 0.5f);
  const int side = std::min({std::max(box.width, box.height) * 6 / 5, photo_rgba.cols, photo_rgba.rows});
  const int cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  box = cv::Rect(std::clamp(cx - side / 2, 0, photo_rgba.cols - side), std::clamp(cy - side / 2, 0, photo_rgba.rows - side),
                 side, side);
  cv::Mat small;
  cv::resize(photo_rgba(box), small, cv::Size(kSide, kSide), 0, 0, cv::INTER_AREA);
  std::vector<cv::Mat> ch;
  cv::split(small, ch);
  cv::Mat rgb;
  cv::merge(std::vector<cv::Mat>{ch[0], ch[1], ch[2]}, rgb);
  cv::Mat map_x(kSide, kSide, CV_32FC1), map_y(kSide, kSide, CV_32FC1);
  std::vector<cv::Mat> frames(kFrames), alphas(kFrames);
  for (int t = 0; t < kFrames; ++t) {
    cv::Mat warped, alpha;
    cv::warpAffine(rgb, warped, cv::Mat(frameWarp(t)), rgb.size(), cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    cv::warpAffine(ch[3], alpha, cv::Mat(frameWarp(t)), rgb.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    for (int y = 0; y < kSide; ++y)
      for (int x = 0; x < kSide; ++x) {
        const cv::Point2d d = wiggle(t, x, y);
        map_x.at<float>(y, x) = float(x + d.x);
        map_y.at<float>(y, x) = float(y + d.y);
      }
    cv::remap(warped, warped, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    cv::remap(alpha, alpha, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    // Over a soft grey gradient.
    cv::Mat bg(rgb.size(), CV_32FC3);
    for (int y = 0; y < kSide; ++y)
      for (int x = 0; x < kSide; ++x) bg.at<cv::Vec3f>(y, x) = cv::Vec3f::all(0.55f + 0.25f * float(x + y) / (2 * kSide));
    cv::Mat a3;
    cv::merge(std::vector<cv::Mat>{alpha, alpha, alpha}, a3);
    frames[size_t(t)] = retexture::rgbToFrame(warped.mul(a3) + bg.mul(cv::Scalar::all(1) - a3));
    alphas[size_t(t)] = alpha;
  }
  auto maskAt = [&](int t) {
    cv::Mat m = alphas[size_t(t)] > 0.5f;
    cv::erode(m, m, cv::Mat(), cv::Point(-1, -1), 1);
    return m;
  };
  retexture::VideoRetextureOptions o;
  o.image.mesh.max_spacing = 12;
  o.seed = seed;
  const std::vector<retexture::VideoKeyFrame> keys{{0, maskAt(0), "demo mask 0"},
                                                   {kFrames - 1, maskAt(kFrames - 1), "demo mask 23"}};
  const retexture::VideoMeshTrack track =
      retexture::trackVideoMesh(ctx, [&](int i) { return frames[size_t(i)]; }, kFrames, keys, false, o);
  // Output frames: the stripes through each frame's field, the photo's lighting kept.
  const cv::Mat tex = stripes(128);
  std::vector<cv::Mat> outs(kFrames);
  for (int t = 0; t < kFrames; ++t) {
    const cv::Mat image = retexture::frameToRgb(frames[size_t(t)]);
    const cv::Mat field = retexture::videoFrameField(track, t, frames[0].size());
    outs[size_t(t)] = retexture::applyTexture(ctx, image, field, tex, o.image);
  }
  auto writeVideo = [&](const std::string& file) {
    io::VideoWriteOptions w;
    w.fps = 12;
    auto sink = io::openFrameSink(out / file, frames[0].size(), w);
    for (const auto& f : outs) sink->write(retexture::rgbToFrame(f));
    sink->close();
  };
  std::string video_file = "retexture_video.mp4";
  try {
    writeVideo(video_file);
  } catch (const Error& e) {  // no FFmpeg module: frames instead
    log().warn("demo: no MP4 ({}); writing the video retexturing frames as PNGs", e.what());
    video_file = "retexture_video";
    writeVideo(video_file);
  }
  summary.addOutput("video retexturing (24 frames, key frames 0 and 23)", video_file);
  // Contact sheet: frames 0, 8, 16, 23, input above, output below.
  std::vector<cv::Mat> top, bottom;
  for (int t : {0, 8, 16, kFrames - 1}) {
    top.push_back(retexture::frameToRgb(frames[size_t(t)]));
    bottom.push_back(outs[size_t(t)]);
  }
  cv::Mat a, b, sheet;
  cv::hconcat(top, a);
  cv::hconcat(bottom, b);
  cv::vconcat(a, b, sheet);
  save("video retexturing contact sheet (frames 0, 8, 16, 23: input above, output below)", "retexture_video_sheet.png",
       sheet);
  // The tracked interior vertices against the known motion (frame 0's warp is the identity, so
  // frame-0 pixel v shows photo pixel v + wiggle(0, v)).
  double sum = 0;
  int n = 0;
  for (int t = 0; t < kFrames; ++t) {
    const auto p = track.positions(t);
    for (size_t i = 0; i < track.mesh.vertices.size(); ++i) {  // the mesh's own vertices, where valid
      if (track.mesh.boundary[i] || !track.trajectories.valid(int(i), t)) continue;
      const cv::Point2d v = track.mesh.vertices[i];
      sum += cv::norm(cv::Point2d(p[i]) - carry(t, v + wiggle(0, v.x, v.y)));
      ++n;
    }
  }
  summary.addQuality("retexture_video_mean_vertex_error_px", n ? sum / n : 0.0);
  summary.addQuality("retexture_video_shared_vertices", double(track.report.shared_vertices));
  summary.addQuality("retexture_video_flipped_frames", double(track.report.flipped_frames));
}

}  // namespace retex::app
