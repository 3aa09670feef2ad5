#pragma once
// Point tracking (Guo et al. §4.1.1): points (the vertices of a mesh) followed through a
// frame sequence. Each step: an initial position from a dense flow field (any source, by
// default OpenCV's DIS, preset MEDIUM), then pyramidal inverse-compositional Lucas-Kanade
// (translation, previous frame -> next frame), then an affine inverse-compositional
// alignment of the point's reference patch (taken when the point was added) with the next
// frame, which removes the drift of frame-to-frame chaining. Confidence from the
// forward-backward error (track back one frame, compare) and the patch NCC (gain and
// bias invariant). Kernels: kernels/video/track.cl; twins: lib/video/track_ref.cpp.
//
//   video::PointTracker tracker(ctx);
//   tracker.start(frame0);
//   std::vector<video::TrackedPoint> pts = ...;        // ids + positions in frame0
//   for (frame : rest) { tracker.step(frame, pts); /* correct pts, add, remove */ }
//
// Coordinates: pixels, pixel centres at integers (cv::remap's convention).
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/buffer.h"
#include "cl/context.h"
#include "io/points_json.h"
#include "video/flow.h"

namespace retex::video {

// Dense flow from `prev` to `next` (both CV_8UC1 grey, same size): CV_32FC2, (dx, dy) per pixel.
using FlowFunction = std::function<cv::Mat(const cv::Mat& prev, const cv::Mat& next)>;
// OpenCV's DIS optical flow with a preset (cv::DISOpticalFlow::PRESET_*; default MEDIUM).
FlowFunction disFlow(int preset = 2);
// The project's own flow (video::flow, OpenCL variational refinement from DIS fast) on `ctx`,
// which must outlive the function. On frames under 12 pixels a side the field is zero.
FlowFunction retexFlow(cl::Context& ctx, const FlowOptions& options = {});

// Outcome of one alignment of one point (the kernels' status codes).
enum class LkStatus { Tracked = 0, Outside = 1, Flat = 2, Diverged = 3 };

struct TrackOptions {
  FlowFunction flow = disFlow();  // initial displacement source; empty = LK alone from the previous position
  int levels = 3;                 // pyramid levels of the translation LK (1 = no pyramid); fewer on small images
  int half_window = 7;            // translation LK patch half-size: (2r+1)^2 pixels
  int iterations = 20;            // max Gauss-Newton iterations per level (translation and affine)
  float epsilon = 0.01f;          // stop when an update moves the point by less than this (pixels at that level)
  float min_det = 1e-12f;         // translation: det of the per-pixel structure tensor below this = flat patch
  bool affine_reference = true;   // refine against the reference patch with an affine warp (drift-free)
  int affine_half_window = 10;    // reference patch half-size: (2r+1)^2 pixels
  float min_pivot = 1e-9f;        // affine: Cholesky pivot (per pixel) below this = flat patch
  float max_affine_jump = 2.0f;   // affine result farther than this (px) from the translation result is not used
  float fb_sigma = 0.5f;          // forward-backward error scale (px) of the confidence
  float ncc_floor = 0.5f;         // NCC at or below this gives confidence 0 (1 gives 1)
  float min_confidence = 0.2f;    // below this a point is marked lost
  void check() const;
};

// One point of a tracked set.
struct TrackedPoint {
  int id = 0;               // caller's identifier, unique within a set (the tracker keys its state by it)
  cv::Point2f pos;          // position in the current frame
  bool valid = true;        // false = lost (or not yet added): step() leaves it alone
  float confidence = 1.0f;  // of the last step, in [0, 1]
  float fb_error = 0.0f;    // forward-backward error of the last step (px)
  float ncc = 1.0f;         // patch NCC of the last step (reference patch when affine_reference)
};

// A grey pyramid on the device, packed in one buffer (the kernels' layout).
struct DevicePyramid {
  cl::Buffer data;               // all levels, level l at offsets[l] floats
  cl::Buffer info;               // int per level: offset, width, height
  std::vector<cv::Size> sizes;   // level sizes
  std::vector<int> offsets;      // level offsets (floats)
  cl::Buffer level0;             // level 0 alone (the affine kernel's image)
};
// Builds `levels` levels (fewer when the image is too small) from a CV_32FC1 image.
DevicePyramid buildDevicePyramid(cl::Context& ctx, const cv::Mat& grey, int levels);
// Number of pyramid levels used for an image of `size` (at most `levels`, smallest side >= 8).
int trackLevels(cv::Size size, int levels);
// Grey CV_32FC1 in [0, 1] from a CV_8U/16U/32F frame of 1, 3 (BGR) or 4 channels.
cv::Mat toGrey(const cv::Mat& frame);

struct LkResult {
  std::vector<cv::Point2f> pos;   // aligned positions (NaN when diverged)
  std::vector<float> ncc;         // final patch NCC
  std::vector<LkStatus> status;
};

// Kernels (exposed for tests): pyramidal translation LK of the patches of `a` around
// `from` into `b`, starting at `guess`; affine LK of reference patches (each
// (2r+3)^2 floats, see refPatch) into level 0 of `b`, `state` (a11 a12 a21 a22 tx ty per
// point) updated in place.
LkResult lkTranslation(cl::Context& ctx, const DevicePyramid& a, const DevicePyramid& b,
                       const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& guess,
                       const TrackOptions& options);
LkResult lkAffineReference(cl::Context& ctx, const DevicePyramid& b, const std::vector<float>& patches,
                           std::vector<cv::Vec6f>& state, const TrackOptions& options);
// The reference patch of a point: grey bilinear samples (replicated border) on the
// integer grid u in [-r-1, r+1]^2 around `p`, r = half_window; (2r+3)^2 floats, row-major.
std::vector<float> refPatch(const cv::Mat& grey, cv::Point2f p, int half_window);

// Advances a set of points frame by frame; keeps the previous frame's pyramid (device or
// twin) and each point's reference patch and affine shape, keyed by id.
class PointTracker {
 public:
  // OpenCL kernels on `ctx` (which must outlive the tracker).
  explicit PointTracker(cl::Context& ctx, TrackOptions options = {});
  // The C++ twins (no device).
  explicit PointTracker(TrackOptions options = {});
  ~PointTracker();
  PointTracker(PointTracker&&) noexcept;
  PointTracker& operator=(PointTracker&&) noexcept;

  // Sets the current frame (no tracking); forgets every point.
  void start(const cv::Mat& frame);
  // Tracks `points` from the current frame into `next_frame`, which becomes current.
  // Valid points whose id is new (or was lost, or invalid at the last step) are added first:
  // their reference patch is taken from the current frame at their position. Points the
  // caller moved keep their reference. Invalid points are left as they are; ids no longer
  // in `points` are forgotten. A point that leaves the image or whose confidence falls
  // below min_confidence becomes invalid (lost). Duplicate ids -> InvalidInput. The
  // frame must have the size of the first one (InvalidInput).
  void step(const cv::Mat& next_frame, std::vector<TrackedPoint>& points);
  // Number of frames seen since start() (1 after start).
  int frameCount() const;
  const TrackOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The points of a points.json (io::readPoints): ids kept, all valid.
std::vector<TrackedPoint> trackedPoints(const io::PointSet& set);

// Per frame, per point: position, confidence, valid flag (see io/points_json.h).
using Tracks = io::Tracks;

// Tracks `points` (positions in frame `key_frame`; ids kept) forward to the last frame and
// backward to frame 0, each direction with its own PointTracker started at the key
// frame (so both use the key frame's reference patches). A lost point stays lost.
// `frame_at(i)` returns frame i (0 <= i < frame_count), called in the order key, key+1,
// ..., last, key, key-1, ..., 0. `progress(done, total)` is called after each frame.
// Points outside the key frame, an empty set, duplicate ids, a key frame out of range or
// frames of different sizes -> InvalidInput.
Tracks trackPoints(cl::Context& ctx, const std::function<cv::Mat(int)>& frame_at, int frame_count,
                   const std::vector<TrackedPoint>& points, int key_frame, const TrackOptions& options = {},
                   const std::function<void(int, int)>& progress = {});
Tracks trackPoints(cl::Context& ctx, const std::vector<cv::Mat>& frames, const std::vector<TrackedPoint>& points,
                   int key_frame, const TrackOptions& options = {});

}  // namespace retex::video

namespace retex::ref {
// Twins of the track kernels on CV_32FC1 pyramids (level 0 first).
video::LkResult lkTranslation(const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b,
                              const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& guess,
                              const video::TrackOptions& options);
video::LkResult lkAffineReference(const cv::Mat& b, const std::vector<float>& patches, std::vector<cv::Vec6f>& state,
                                  const video::TrackOptions& options);
// trackPoints on the twins.
video::Tracks trackPoints(const std::vector<cv::Mat>& frames, const std::vector<video::TrackedPoint>& points,
                          int key_frame, const video::TrackOptions& options = {});
}  // namespace retex::ref
