#pragma once
// Video retexturing (Guo et al. 2008 §4.1): the local and the global optimization of a tracked
// mesh's trajectories. docs/retexture.md "Video: local and global optimization" gives the
// rules, the thresholds and why.
//
// Local (§4.1.1), once per frame after the tracker's step: every vertex is tested for colour
// inconsistency (its patch against its key-frame patch), motion inconsistency (its motion
// against its 1-ring's) and orientation inconsistency (a flipped or strongly rotated triangle
// against the key frame); those and the tracker's lost / low-confidence points are unstable and
// re-estimated from stable points by inverse-distance interpolation of their motion (Eqs.
// 21-22), then checked for flipped triangles and, where one remains, moved by a small seeded
// random search.
//
// Global (§4.1.2), once per clip: hand corrections, bilateral smoothing
// (video::smoothTrajectories), Eq. 23 per point and interval between key frames in closed
// form, then the no-flip constraint by incremental perturbation.
//
// Host code: the work is O(points x frames) with small constants (a few thousand vertices); the
// one heavy piece, the bilateral smoothing, runs on video::smoothTrajectories' kernel.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "io/corrections_json.h"
#include "video/track.h"
#include "video/trajectory.h"

namespace retex::retexture {

// ---------------------------------------------------------------- item 4: local optimization

struct LocalOptimizeOptions {
  float min_confidence = 0.25f;      // a valid point whose tracker confidence is below this is unstable ([0, 1])
  bool test_colour = true;           // run the colour-inconsistency test
  int colour_half_size = 3;          // colour patch half-size r: (2r+1)^2 samples around the point ([1, 15])
  float colour_threshold = 0.2f;     // gain-normalised mean abs. patch difference above this is inconsistent (> 0)
  float colour_median_factor = 3.0f; // ... and only when also above this many times the frame's median cost (>= 1)
  float dark_floor = 0.02f;          // patch mean below this is taken as this in the gain normalisation (> 0)
  bool test_motion = true;           // run the motion-inconsistency test
  float motion_threshold = 2.0f;     // motion deviation (from the 1-ring's median motion or its affine step, the smaller) above this (px) ... (> 0)
  float motion_relative = 0.25f;     // ... plus this fraction of |1-ring median motion| is inconsistent (>= 0)
  bool test_shape = true;            // run the shape-inconsistency test (slow drift: not in the paper, docs/retexture.md)
  float shape_threshold = 2.0f;      // distance (px) from the 1-ring's key -> frame affine prediction above this is inconsistent (> 0)
  bool test_orientation = true;      // run the orientation-inconsistency test
  float rotation_threshold_deg = 45.0f;  // a triangle rotated (vs the key frame) this much more than the frame's median rotation is inconsistent ((0, 180])
  float min_area_ratio = 0.01f;      // a triangle whose signed area is at most this times its key-frame area counts as flipped ([0, 1))
  int max_rings = 3;                 // re-estimation sources: stable points in the 1-ring, else 2-ring, ... up to this ring ([1, 16])
  int fallback_neighbours = 6;       // then the nearest this many stable points, any distance (0 = none: the point stays unresolved)
  float min_distance = 0.5f;         // inverse-distance weights use max(d, this) (px, > 0)
  float repaired_confidence = 0.5f;  // a re-estimated point's confidence: this times its sources' weighted confidence ((0, 1])
  float search_radius = 4.0f;        // random search: candidates uniformly in a disc of this radius (px) around the re-estimate (> 0)
  int search_tries = 64;             // random search: number of candidates ([1, 100000])
  void check() const;                // throws InvalidArgument naming the field
};

// Per-point flags of LocalOptimizeReport::flags.
enum LocalFlag : std::uint8_t {
  kFlagColour = 1,          // colour inconsistency
  kFlagMotion = 2,          // motion inconsistency
  kFlagOrientation = 4,     // blamed for a flipped / over-rotated triangle
  kFlagLowConfidence = 8,   // lost by the tracker, non-finite, or confidence < min_confidence
  kFlagReestimated = 16,    // moved by the inverse-distance interpolation
  kFlagSearched = 32,       // a flipped triangle remained: random search
  kFlagUnresolved = 64,     // a flipped triangle remained after the search, or no stable source was found
  kFlagShape = 128,         // shape inconsistency: away from where its ring's key -> frame affine map puts it
};

struct LocalOptimizeReport {
  int unstable = 0;          // points found unstable (any test)
  int colour = 0;            // ... by the colour test (a point can count in several tests)
  int motion = 0;            // ... by the motion test
  int orientation = 0;       // ... blamed for an inconsistent triangle
  int shape = 0;             // ... away from its ring's affine prediction (slow drift)
  int low_confidence = 0;    // ... lost, or below min_confidence
  int reestimated = 0;       // unstable points moved by interpolation (Eqs. 21-22)
  int searched = 0;          // re-estimated points that needed the random search
  int unresolved_flips = 0;  // points still on a flipped triangle after the search
  int no_support = 0;        // unstable points with no stable source at all (left as they were)
  int flipped_before = 0;    // triangles flipped (signed area <= min_area_ratio x key area) in the tracker's result
  int flipped_after = 0;     // ... after the repair
  std::vector<std::uint8_t> flags;  // per point: LocalFlag bits
};

// One frame of the local optimization (§4.1.1). Vertex i of the mesh is points[i] (its id is
// not used). key_image and image: CV_32FC3 RGB in [0, 1] (any sizes). A point whose key or
// previous position is not finite is not part of this frame's mesh: left as given, flag 0.
// Unstable points are moved (pos), made valid, and given confidence repaired_confidence x their
// sources' weighted confidence; a point with no stable source keeps its state. Deterministic
// given `seed` (each point's search has its own stream). Size mismatches, a triangle index out
// of range, a wrong image type -> InvalidInput.
LocalOptimizeReport localOptimize(const cv::Mat& key_image, const std::vector<cv::Point2f>& key_pos,
                                  const std::vector<cv::Point2f>& prev_pos, const cv::Mat& image,
                                  std::vector<video::TrackedPoint>& points, const std::vector<cv::Vec3i>& triangles,
                                  const LocalOptimizeOptions& options, std::uint64_t seed);

// --------------------------------------------------------------- item 5: global optimization

// A hand-dragged position (the --corrections file's entry, io/corrections_json.h).
using TrajectoryCorrection = io::TrajectoryCorrection;

struct GlobalOptimizeOptions {
  video::TrajectorySmoothOptions smooth;  // the bilateral smoothing giving P~
  bool propagate_corrections = true;  // spread a correction's offset linearly to the nearest anchors (key frames, other corrections) of its point; false: only the sample itself
  float min_sigma = 0.05f;            // sigma_i of Eq. 24 is at least this (px, > 0)
  float min_area_ratio = 0.01f;       // a triangle whose signed area is at most this times its reference area (nearest key frame) counts as flipped ([0, 1))
  float area_margin = 2.0f;           // the perturbation keeps a moved triangle's area above this times its flip threshold (+ 1e-3 px^2) ([1, 100])
  int grow_rounds = 4;                // no-flip start: rings of vertices added to the moved set before the whole-mesh fallback ([0, 64])
  int perturb_iterations = 30;        // no-flip: Gauss-Seidel sweeps moving vertices toward Eq. 23's optimum ([1, 10000])
  float perturb_tolerance = 1e-3f;    // ... stop when no vertex moves more than this (px, > 0)
  void check() const;                 // throws InvalidArgument naming the field
};

struct GlobalOptimizeReport {
  int corrections = 0;         // corrections applied
  int corrected_samples = 0;   // samples moved by the corrections (with propagation)
  int flipped_tracked = 0;     // (frame, triangle) pairs flipped in the input (after corrections)
  int flipped_before = 0;      // ... after smoothing and Eq. 23, before the no-flip constraint
  int flipped_after = 0;       // ... in the result (non-zero where fixed samples flip, or no flip-free start existed, e.g. new points)
  int perturbed_frames = 0;    // frames the no-flip constraint changed
  int perturbed_samples = 0;   // (frame, point) samples it moved away from Eq. 23's optimum
  double mean_lambda = 0;      // mean lambda of Eq. 24 over the free samples
  double mean_shift_px = 0;    // mean |result - tracked| over the valid samples
  double max_shift_px = 0;     // largest |result - tracked|
};

// Global optimization (§4.1.2) of one clip's trajectories. `tracked`: N x F, spans = validity;
// `triangles`: vertex indices (positive signed area in the key frames); `key_frames`: frames
// whose samples stay fixed (any order, duplicates ignored); `corrections`: applied first, and
// fixed. The result has the input's sizes and spans; samples outside spans are copied.
// Malformed trajectories, a triangle index, key frame or correction out of range, a correction
// outside its point's span, or the same correction twice -> InvalidInput.
video::Trajectories globalOptimize(cl::Context& ctx, const video::Trajectories& tracked,
                                   const std::vector<cv::Vec3i>& triangles, const std::vector<int>& key_frames,
                                   const std::vector<TrajectoryCorrection>& corrections,
                                   const GlobalOptimizeOptions& options, GlobalOptimizeReport* report = nullptr);

namespace detail {
// Signed area of (a, b, c): ((b - a) x (c - a)) / 2, > 0 for a key-frame triangle.
inline double area(const cv::Point2f& a, const cv::Point2f& b, const cv::Point2f& c) {
  return 0.5 * (double(b.x - a.x) * double(c.y - a.y) - double(b.y - a.y) * double(c.x - a.x));
}
// Gain-normalised colour cost of the patch around `pos` in `image` against the patch around
// `key` in `key_image`, the key patch sampled through `inv_affine` (current offset -> key
// offset): mean over samples and channels of |I / mean(I) - K / mean(K)|.
double colourCost(const cv::Mat& key_image, cv::Point2f key, const cv::Mat& image, cv::Point2f pos,
                  const cv::Matx22f& inv_affine, int half_size, float dark_floor);
// Vertex adjacency (sorted, unique) of a triangle list over n vertices.
std::vector<std::vector<int>> vertexRings(int n, const std::vector<cv::Vec3i>& triangles);
// Number of (frame, triangle) pairs of `t` whose three vertices are valid and whose signed area is
// at most min_area_ratio times the triangle's area in its nearest key frame (0 without one).
int countFlips(const video::Trajectories& t, const std::vector<cv::Vec3i>& triangles, const std::vector<int>& key_frames,
               float min_area_ratio);
}  // namespace detail

}  // namespace retex::retexture
