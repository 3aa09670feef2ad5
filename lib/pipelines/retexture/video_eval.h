#pragma once
// Ground truth and figures for video retexturing (Guo et al. §4; issue 22 item 8).
//
// Sequences: a real texture photo as a sheet under a known smooth, time-varying
// deformation (a global perspective motion times low-frequency sinusoidal and Gaussian-bump
// warps whose amplitude and phase vary with t), rendered by inverse mapping with bilinear
// sampling and sensor noise; optionally a textured disc sliding over it. Each knows, per
// frame, where every key-frame (frame 0) material point is, where every pixel's material
// point was in the key frame, and which points are visible. (The animated analytic scenes
// of tests/pipelines/retexture/scenes.h fill the same struct: tests/pipelines/retexture/video_scenes.h.)
//
// Metrics on a method's per-frame texture-coordinate fields (CV_32FC2 (u, v), NaN outside,
// as in uv_field.h), given the key frame's field:
//  - drift: a material point p of the key ROI, visible at t, is at q = forward_t(p); the
//    method's coordinates there, uv = field_t(q), came from the key-frame position p' with
//    key_field(p') = uv (Newton on the bilinear key field; from the nearest key pixel in uv when
//    Newton from p fails); drift = |p' - p| in key-frame pixels;
//  - warping error: mean |output_t - reference_t| over the visible ROI (texture intensity, 0..1,
//    averaged over RGB), output_t = the texture through field_t, reference_t = the texture through
//    the key field carried by the true warp, key_field(inverse_t(q));
//  - flipped triangles of a mesh at tracked positions.
// Baselines that track a key-frame mesh's vertices frame to frame (chained OpenCV DIS medium,
// chained OpenCV PyrLK) or with video::trackPoints, and the mesh field they give per frame.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "pipelines/retexture/mesh.h"
#include "video/track.h"

namespace retex::retexture {

// A synthetic clip with its exact ground truth. Coordinates: pixels, centres at integers.
struct VideoGroundTruth {
  std::string name;                    // what it is (for reports)
  std::vector<cv::Mat> frames;         // CV_8UC3 BGR (as a decoded video), frame 0 = the key frame
  cv::Mat key_roi;                     // CV_8UC1, the key frame's ROI (material points of interest)
  std::vector<cv::Mat> forward;        // per frame, CV_32FC2 on the key-frame grid: position at t of each key pixel's material point (NaN where none)
  std::vector<cv::Mat> inverse;        // per frame, CV_32FC2 on frame t: key-frame position of the material point seen there (NaN where none)
  std::vector<cv::Mat> visible;        // per frame, CV_8UC1 on frame t: pixel shows an unoccluded material point of the key ROI
  std::vector<cv::Mat> point_visible;  // per frame, CV_8UC1 on the key grid: the key ROI pixel's point is in the frame and unoccluded at t
  cv::Mat key_uv;                      // CV_32FC2 true texture coordinates of the key frame where the scene has them (analytic); else empty
  // Exact maps for sub-pixel positions (the maps above are these at pixel centres): false where undefined.
  std::function<bool(int t, cv::Point2d key, cv::Point2d& at_t)> forward_point;
  std::function<bool(int t, cv::Point2d at_t, cv::Point2d& key)> inverse_point;
  int frameCount() const { return int(frames.size()); }
  cv::Size size() const { return frames.empty() ? cv::Size() : frames[0].size(); }
};

struct DeformingSequenceOptions {
  cv::Size size{640, 480};        // frame size (pixels), both sides >= 32
  int frames = 100;               // number of frames, >= 2 (frame 0 is the key frame)
  double sheet_fraction = 0.6;    // sheet width and height as a fraction of the frame's, 0.2..0.9
  double motion = 1.0;            // multiplies every motion amplitude (global and local), 0..2
  double noise_sigma = 1.0;       // Gaussian sensor noise (8-bit levels), 0..20
  double roi_margin = 8.0;        // key ROI = the sheet inset by this many sheet pixels (at 640 wide; scales with the width), >= 0
  bool occluder = false;          // a textured disc slides across the frame over the sheet
  int occluder_first = 25;        // occluder: frame where its centre is one radius left of the frame (enters), >= 0
  int occluder_last = 75;         // occluder: frame where its centre is one radius right of the frame (has left), > occluder_first
  double occluder_radius = 0.11;  // occluder radius as a fraction of the frame width, 0.02..0.4
  std::uint64_t seed = 1;         // noise and background
  void check() const;             // throws InvalidArgument naming the field
};

// `photo`: CV_8UC1/3/4 (BGR) or CV_32FC3 RGB in [0, 1]; resized to the sheet size (area
// when shrinking). Frame t samples the sheet at M_t^-1(q), M_t = H_t o (s -> s + D_t(s)) with
// H_t a perspective motion (rotation, scale, translation, tilt) and D_t two sinusoidal waves
// plus three Gaussian bumps; |grad D_t| <= 0.31 x motion, so s -> s + D_t(s) is invertible
// (Newton). Off the sheet: a static blurred-noise background. Throws InvalidInput for an
// empty or unsupported photo.
VideoGroundTruth makeDeformingSequence(const cv::Mat& photo, const DeformingSequenceOptions& options = {});

// Frame-t visibility masks from the per-frame maps, for generators that fill forward /
// inverse / an occlusion test: point_visible = key ROI pixels whose forward point is inside
// the frame and not `occluded(t, q)`; visible = frame pixels whose inverse point rounds into the
// key ROI and is not occluded. Used by makeDeformingSequence and the analytic scenes.
void fillVisibility(VideoGroundTruth& seq, const std::function<bool(int t, cv::Point2d q)>& occluded);

// A method's texture-coordinate field at frame t (CV_32FC2, frame size, NaN outside).
using FieldProvider = std::function<cv::Mat(int t)>;

struct EvaluationOptions {
  int grid_step = 8;              // spacing (key pixels) of the material-point grid in the key ROI, >= 1
  int newton_iterations = 10;     // Newton steps per inversion of the key field, >= 1
  double newton_tolerance = 1e-3; // Newton stops when the uv residual is below this (texture pixels), > 0
  double max_residual = 0.5;      // inversion with a larger uv residual: the point counts as unresolved (its drift is still the nearest-uv distance), > 0
  bool warping_error = true;      // compute the warping error (needs the texture)
  void check() const;             // throws InvalidArgument naming the field
};

// Drift statistics of one frame (key-frame pixels).
struct DriftStats {
  double mean = 0, median = 0, p95 = 0, max = 0;
  int points = 0;      // visible material points with a finite field value (the statistics' sample)
  int occluded = 0;    // grid points not visible at t (excluded)
  int lost = 0;        // visible points where the method's field is NaN (excluded)
  int unresolved = 0;  // points whose uv the key field does not reach within max_residual (included, nearest-uv distance)
};

struct FrameEvaluation {
  int frame = 0;
  DriftStats drift;
  double warping_error = 0;  // mean absolute difference (0..1 intensity, RGB mean) over the visible ROI pixels both fields cover
  double coverage = 0;       // fraction of the visible ROI pixels (with a reference) where the method's field is finite
  int warp_pixels = 0;       // pixels in the warping error
};

struct SequenceEvaluation {
  std::vector<FrameEvaluation> frames;  // one per frame, frame 0 first
  double mean_drift = 0;                // mean over frames of the per-frame mean drift
  double mean_warping_error = 0;        // mean over frames 1.. of the warping error
  const FrameEvaluation& last() const { return frames.back(); }
};

// Evaluates `field_at(t)` for every frame of `seq` against `key_field` (the key frame's
// field, CV_32FC2 of the key frame's size; usually field_at(0)). `texture` (CV_32FC3, tiled)
// and `texture_scale` as in sampleTexture; the texture may be empty when
// options.warping_error is false. Throws InvalidInput for fields of the wrong type or size.
SequenceEvaluation evaluateSequence(const VideoGroundTruth& seq, const FieldProvider& field_at, const cv::Mat& key_field,
                                    const cv::Mat& texture, double texture_scale, const EvaluationOptions& options = {});

// One frame's drift alone (what evaluateSequence reports per frame).
DriftStats frameDrift(const VideoGroundTruth& seq, int t, const cv::Mat& field, const cv::Mat& key_field,
                      const EvaluationOptions& options = {});

// The key field carried by the true warp into frame t: key_field(inverse_t(q)) (bilinear, NaN
// where inverse_t is NaN or the key field is NaN around it).
cv::Mat trueField(const VideoGroundTruth& seq, int t, const cv::Mat& key_field);

// Bilinear sample of a CV_32FC2 field at p; NaN neighbours are skipped (weights renormalized);
// false when p is outside the field or all four neighbours are NaN.
bool sampleField(const cv::Mat& field, cv::Point2d p, cv::Vec2d& out);

// Triangles of `mesh` whose signed area at `positions` (one per vertex) is <= 0 (every built
// mesh has them > 0); triangles with a non-finite vertex are not counted.
int countFlippedTriangles(const RoiMesh& mesh, const std::vector<cv::Point2d>& positions);

// Per-frame vertex positions of a tracked key-frame mesh, frame 0 = the key mesh.
struct VertexTracks {
  std::vector<std::vector<cv::Point2d>> positions;  // [frame][vertex]
  std::vector<int> lost;                            // per frame: vertices lost by then (held at their last position)
};

// Chained OpenCV DIS (preset MEDIUM), frame t-1 -> t, each vertex advected by the bilinear
// flow at its position (clamped to the frame).
VertexTracks trackVerticesChainedDis(const std::vector<cv::Mat>& frames, const std::vector<cv::Point2d>& start);

struct PyrLkOptions {
  int window = 21;   // cv::calcOpticalFlowPyrLK window side (pixels), odd >= 3
  int max_level = 3; // pyramid levels above the base, 0..8
  void check() const;  // throws InvalidArgument naming the field
};
// Chained cv::calcOpticalFlowPyrLK, frame t-1 -> t; a vertex whose status is 0 is lost and
// stays at its last position.
VertexTracks trackVerticesChainedPyrLk(const std::vector<cv::Mat>& frames, const std::vector<cv::Point2d>& start,
                                       const PyrLkOptions& options = {});

// video::trackPoints from frame 0 (no local or global optimization); a lost vertex stays at
// its last tracked position.
VertexTracks trackVerticesRetex(cl::Context& ctx, const std::vector<cv::Mat>& frames,
                                const std::vector<cv::Point2d>& start, const video::TrackOptions& options = {});

// uv of the mesh vertices from a key field (bilinear, NaN skipped; a vertex with no finite
// neighbour takes the nearest finite pixel's value within 3 px, else InvalidInput).
std::vector<cv::Point2d> vertexUv(const cv::Mat& key_field, const std::vector<cv::Point2d>& vertices);

// field_at(t) = interpolateMesh(mesh at tracks.positions[t], uv, size).
FieldProvider meshFieldProvider(const RoiMesh& key_mesh, const std::vector<cv::Point2d>& uv, const VertexTracks& tracks,
                                cv::Size size);

}  // namespace retex::retexture
