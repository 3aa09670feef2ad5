#pragma once
// Video retexturing (Guo et al., "Mesh-guided optimized retexturing for image and video", §4):
// key frames -> one feature mesh shared by every key frame (feature matches between key frames
// inserted as vertices, pinned in texture space) -> the mesh tracked forward and backward from
// each key frame (video::PointTracker), the two tracks of an interval blended by confidence ->
// per-frame texture-coordinate fields (each pixel takes its key frames' fields at the position
// its triangle had there) -> texture and lighting transfer per frame (the image stages).
//
//   VideoMeshTrack track = trackVideoMesh(ctx, frames, keys, options);
//   for (t ...) { cv::Mat field = videoFrameField(track, t, size); out = applyTexture(ctx, frame_t, field, T, ...); }
//
// The rules (key-frame choice, match filters, the blend) are in docs/retexture.md "Video".
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "pipelines/retexture/retexture.h"
#include "pipelines/retexture/video_optimize.h"
#include "pipelines/retexture/video_visibility.h"
#include "video/track.h"
#include "video/trajectory.h"

namespace retex::retexture {

// A key frame and its region of interest.
struct VideoKeyFrame {
  int frame = 0;        // frame index in the clip
  cv::Mat roi;          // CV_8UC1 of the frame size (nonzero inside); empty: carried from the first key frame
  std::string subject;  // the flag or file naming it in errors ("--mask-key")
};

// Feature correspondences between key frames (§4), inserted as shared mesh vertices.
struct KeyMatchOptions {
  int max_features = 2000;         // ORB keypoints detected per key frame inside its ROI
  double ratio = 0.8;              // Lowe's ratio test on the two nearest Hamming distances (< 1)
  double epipolar_px = 2.0;        // RANSAC fundamental-matrix inlier distance to the epipolar line (pixels, > 0)
  int min_matches = 15;            // fewer ratio-test matches than this: no F can be trusted, no shared vertex
  double min_spacing = 8.0;        // shared vertices at least this far apart in the first key frame (pixels)
  double boundary_margin = 3.0;    // and at least this far inside its ROI (pixels)
  int max_shared = 300;            // at most this many shared vertices
  double min_track_gap = 1.5;      // a match nearer than this to the tracked vertex only confirms it: the vertex keeps the (sub-pixel) track (pixels, >= 0)
  double max_track_gap = 8.0;      // a match farther than this from where the tracked mesh put its vertex is refused (pixels)
  void check() const;              // throws InvalidArgument naming the field
};

struct VideoRetextureOptions {
  RetextureOptions image;          // the image stages on key frames (mesh, shape from shading, parameterization, Poisson, texture scale, m)
  video::TrackOptions track;       // the per-frame point tracker
  KeyMatchOptions match;           // shared vertices between key frames
  int max_interval = 60;           // automatic key frames: no interval between key frames longer than this (frames, >= 2)
  int grabcut_band = 6;            // a carried ROI is GrabCut-refined within this distance of its boundary (pixels, >= 1)
  RoiOptions roi;                  // GrabCut settings for carried ROIs
  bool reparameterize_keys = false;  // later key frames: true = their own stretch parameterization with the shared vertices pinned (the paper); false = every vertex keeps the base key frame's coordinates (the base field carried; measured better, docs/retexture.md)
  bool local_optimize = true;      // §4.1.1 after every tracking step (video_optimize.h)
  LocalOptimizeOptions local;      // its tests and thresholds
  bool global_optimize = true;     // §4.1.2 on the blended trajectories (optimizeVideoTrack)
  GlobalOptimizeOptions global;    // bilateral smoothing, Eq. 23, the no-flip constraint
  VisibilityOptions visibility;    // §4.2 visibility shifting (video_visibility.h; needs reparameterize_keys false)
  std::uint64_t seed = 1;          // GrabCut's k-means and the local random search (deterministic given the seed)
  void check() const;              // throws InvalidArgument naming the field
};

// What trackVideoMesh did, for summaries.
struct VideoTrackReport {
  std::vector<int> matches;        // per key frame after the first: ratio-test matches with the first key frame
  std::vector<int> inliers;        // ... of them consistent with the fundamental matrix
  std::vector<int> anchored;       // ... of them that became shared vertices within max_track_gap of the tracked mesh there
  std::vector<int> snapped;        // ... of those farther than min_track_gap: the vertex moved to its match
  int shared_vertices = 0;         // vertices inserted from matches (before the agreement check)
  LocalOptimizeReport local;       // summed over every frame of every pass (flags: empty)
  GlobalOptimizeReport global;     // of optimizeVideoTrack
  int lost_samples = 0;            // (point, frame) samples lost by the tracker in both directions and filled from neighbours
  int deleted = 0;                 // visibility shifting: points deleted (their triangle's occupancy fell)
  int inserted = 0;                // ... points re-inserted (a hidden triangle's occupancy rose), new trajectories
  int insertions_refused = 0;      // ... insertions postponed because a restored triangle would flip
  int insertions_unmatched = 0;    // ... insertions postponed because the key-frame patch of material seen there was not found
  int hidden_frames = 0;           // ... frames with pixels of the mesh labelled background (left unpainted)
  int flipped_frames = 0;          // frames with at least one flipped triangle in the result
  int max_flipped = 0;             // most flipped triangles in one frame
  std::map<std::string, double> timings_ms;  // per stage
};

// The tracked mesh of a clip and every key frame's texture coordinates.
struct VideoMeshTrack {
  RoiMesh mesh;                                          // topology; vertices at their first-key-frame positions
  std::vector<int> key_frames;                           // ascending
  std::vector<cv::Mat> key_rois;                         // per key frame: CV_8UC1 ROI used
  std::vector<cv::Mat> key_fields;                       // per key frame: CV_32FC2 texture-coordinate field (NaN outside)
  std::vector<std::vector<cv::Point2f>> key_positions;   // per key frame: every vertex's position there
  std::vector<std::vector<cv::Point2d>> key_uv;          // per key frame: every vertex's texture coordinates
  int base_key = 0;                                      // index (into key_frames) of the key frame whose mesh and parameterization all share
  std::optional<PlaneMapping> plane;                     // with a quad (options.image.quad): the base key frame's image -> texture homography
  std::vector<cv::Matx33d> frame_homography;             // plane only, per frame: base key frame -> frame t, fitted to the tracked vertices (optimizeVideoTrack)
  video::Trajectories tracked;                           // every vertex's position in every frame as tracked and blended (spans: whole clip)
  video::Trajectories trajectories;                      // the final positions: `tracked` after the global optimization (or a copy)
  std::vector<float> confidence;                         // N x F point-major: the blended tracker confidence (0 = filled)
  std::vector<int> origin;                               // per point: the vertex of `mesh` it stands for (points past mesh.vertices: re-inserted by visibility shifting); empty = identity
  std::vector<cv::Mat> hidden;                           // per frame: CV_8UC1, 255 where visibility shifting labelled a pixel of the mesh background (left unpainted); empty Mat = none
  VideoTrackReport report;
  int frames() const { return trajectories.frames; }
  // Vertex positions in frame t (a point outside its validity span: its nearest valid position).
  std::vector<cv::Point2f> positions(int t) const;
  // The visible mesh of frame t: the triangles of `mesh` whose three vertices are stood for by
  // points valid at t, in those points' indices (without visibility shifting: mesh.triangles).
  std::vector<cv::Vec3i> triangles(int t) const;
  // Every triangle of any frame (the union of triangles(t), each once).
  std::vector<cv::Vec3i> allTriangles() const;
};

// A decoded frame (8-bit BGR, io/video.h) as the image stages take it (CV_32FC3 RGB in [0, 1]),
// and back (clamped, rounded).
cv::Mat frameToRgb(const cv::Mat& bgr8);
cv::Mat rgbToFrame(const cv::Mat& rgb);

// Automatic key frames (§4): after `first`, repeatedly the frame of largest visible ROI area
// among the second half of the next max_interval frames (ties: the later), until the clip's end
// is within max_interval; before `first` the same backwards. `area` has one entry per frame.
std::vector<int> chooseKeyFrames(const std::vector<double>& area, int first, int max_interval);

// Number of triangles of `triangles` whose signed area at `positions` is <= 0.
int flippedTriangles(const std::vector<cv::Vec3i>& triangles, const std::vector<cv::Point2f>& positions);

// Pixels (CV_8UC1, 255) covered by the triangles at `positions`.
cv::Mat meshCoverage(const std::vector<cv::Vec3i>& triangles, const std::vector<cv::Point2f>& positions, cv::Size size);

// Tracks the mesh of keys[0] through the clip (into `tracked`; `trajectories` is a copy until
// optimizeVideoTrack). `frame_at(i)` returns frame i (8-bit BGR, all one
// size); frames are asked for in any order. keys: at least one, ascending, distinct, in range;
// keys[0] needs a ROI; later keys without one get the first key frame's ROI carried by the
// tracked mesh and GrabCut-refined. With `auto_keys`, keys holds the first key frame only and
// the others are chosen by chooseKeyFrames on the carried ROI's area. `progress(done, total)`
// after each tracked frame. Bad keys or ROIs -> InvalidInput naming their subject.
VideoMeshTrack trackVideoMesh(cl::Context& ctx, const std::function<cv::Mat(int)>& frame_at, int frame_count,
                              std::vector<VideoKeyFrame> keys, bool auto_keys, const VideoRetextureOptions& options,
                              const std::function<void(int, int)>& progress = {});

// The global optimization (§4.1.2) of a tracked mesh: `corrections` (frame, vertex, position)
// applied and fixed, then smoothing, Eq. 23 and the no-flip constraint (globalOptimize) from
// track.tracked into track.trajectories, keeping the key frames fixed; with
// options.global_optimize false, trajectories = tracked (corrections still applied). The flip
// counts are redone; a plane's per-frame homographies are fitted (RANSAC, 2 px, then least
// squares on the inliers) to the final vertex positions. A correction out of range -> InvalidInput("--corrections").
void optimizeVideoTrack(cl::Context& ctx, VideoMeshTrack& track, const std::vector<TrajectoryCorrection>& corrections,
                        const VideoRetextureOptions& options);

// The texture-coordinate field of frame t (CV_32FC2, NaN outside the mesh). A plane (a quad on
// the base key frame): the exact homography, the plane's texture mapping composed with the
// inverse of frame_homography[t], on the pixels that map into the base key frame's ROI.
// Otherwise: a pixel in triangle
// T with barycentric weights b takes, from each key frame k bracketing t, key_fields[k] at
// sum_i b_i key_positions[k][T_i] (the key's barycentric uv where that field is NaN), blended
// linearly in time between the two key frames.
cv::Mat videoFrameField(const VideoMeshTrack& track, int t, cv::Size size);

// Metamorphosis (Guo et al. Fig. 17): the weight of the new texture at frame t for a morph from
// frame `from` (0) to frame `to` (1), smoothstep in between; from == to: a cut at that frame.
double morphWeight(int t, int from, int to);

// Writes `track` (its tracked trajectories, not the optimized ones) into `dir` (video_track.json + per key frame key_<f>_uv.exr and key_<f>_roi.png)
// with `key` (a hash of the inputs and options) for loadVideoTrack.
void saveVideoTrack(const std::filesystem::path& dir, const VideoMeshTrack& track, const std::string& key);
// The track saved in `dir` when its key equals `key`; false when absent or for other inputs.
// A damaged file is InvalidInput naming it.
bool loadVideoTrack(const std::filesystem::path& dir, const std::string& key, VideoMeshTrack& track);

// The JSON half of a saved track (video_track.json), before the EXR / PNG files it names are
// read: `track` holds everything but key_fields, key_rois, trajectories, confidence and hidden.
struct VideoTrackRecord {
  VideoMeshTrack track;
  int frames = 0, points = 0, mesh_vertices = 0;
  std::vector<int> first, last;    // validity spans (visibility shifting), empty when absent
  std::vector<int> hidden_frames;  // frames with a hidden_<t>.png mask
};
// Parses video_track.json's text (loadVideoTrack's first step; the fuzz target drives it).
// `key` given and different from the file's: nullopt (other inputs). A damaged file is
// InvalidInput naming `subject`.
std::optional<VideoTrackRecord> parseVideoTrack(std::string_view text, const std::string& subject,
                                                const std::string* key = nullptr);

}  // namespace retex::retexture
