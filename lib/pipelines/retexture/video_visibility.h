#pragma once
// Video retexturing (Guo et al. 2008 §4.2): visibility shifting. docs/retexture.md "Video:
// visibility shifting" gives the rules, the thresholds and why.
//
// Per frame, a trimap around the boundary of the visible mesh: its boundary triangles (those
// within `band_rings` vertex rings of a boundary edge) and their mirrored triangles (each
// boundary triangle reflected across its boundary edge) are unknown, the rest of the mesh
// known foreground, everything else known background. GrabCut labels the unknown band with
// colour models learned once on the key frame (GC_INIT_WITH_MASK) and kept
// (GC_EVAL_FREEZE_MODEL). A triangle's occupancy is the share of its pixels labelled
// foreground; the driver (video.cpp) deletes the points of a visible triangle whose occupancy
// fell more than `occupancy_change` below 1 (its state when visible) and re-inserts the
// points of a hidden triangle (at its predicted position) whose occupancy rose more than that
// above 0, the mesh around them restored from the key-frame topology, and the re-inserted
// points' texture coordinates (and key-frame positions) fetched across the texture-space
// boundary by the affine map of their visible neighbours.
#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace retex::retexture {

struct VisibilityOptions {
  bool enabled = false;             // run visibility shifting in the video driver (false: every vertex visible in every frame; off by default: it erodes ROIs whose boundary is no colour boundary, docs/retexture.md)
  int band_rings = 3;               // unknown band: the visible mesh's triangles within this many vertex rings of its boundary ([1, 16]; the paper's "boundary triangles" = 1)
  bool mirrored = true;             // the boundary triangles reflected across their boundary edges are unknown too (the paper; false: known background)
  double occupancy_change = 0.9;    // a triangle whose occupancy differs from its last visible state (1 visible, 0 hidden) by more than this is deleted / re-inserted ((0, 1))
  double mask_change = 0.2;         // band pixels labelled background stay unpainted in triangles whose occupancy fell by more than this ([0, 1])
  int min_pixels = 3;               // a triangle covering fewer pixels than this keeps its state (>= 1)
  int grabcut_iterations = 3;       // GC_INIT_WITH_MASK iterations on the key frame ([1, 20])
  int crop_margin = 12;             // later frames: GrabCut runs on the unknown band's bounding box grown by this (pixels, >= 1)
  int learn_margin = 40;            // the key frame: the colour models are learned on that box grown by this (pixels, >= 1)
  int ring_points = 12;             // affine maps (prediction of hidden points, fetched coordinates) fit this many nearest visible points ([3, 64])
  double min_area_ratio = 0.05;     // a restored triangle's signed area must exceed this times its key-frame area, else the insertion waits ([0, 1))
  double max_area_ratio = 4.0;      // ... and stay below this times it (> 1)
  int match_half = 7;               // a re-inserted point's key-frame patch ((2h+1)^2, warped by its neighbours' affine map) is matched in the frame ([2, 32]) ...
  int match_radius = 8;             // ... within this distance of its predicted place (pixels, [0, 64]; 0 = no matching)
  double min_ncc = 0.7;             // ... and moved there when the normalized correlation reaches this ([-1, 1]); else, material seen in the key frame waits, unseen material keeps the prediction and fetched coordinates
  int hidden_rings = 2;             // unknown band, hidden side: hidden triangles within this many rings (key-frame topology) of a visible vertex, at their predicted places ([0, 16]; 0 = the mirrored triangles only)
  void check() const;               // throws InvalidArgument naming the field ("visibility.<field>")
};

// GrabCut trimap labels (cv::GC_*) of the visible mesh `triangles` at `positions` in a frame of
// `size`: GC_FGD inside the mesh, GC_PR_FGD on its band triangles (within band_rings rings of
// a boundary edge), GC_PR_BGD on the mirrored triangles outside the mesh (with `mirrored`),
// GC_BGD elsewhere. `band` (optional) receives the bounding box of the unknown pixels (empty
// when there are none). Triangles of non-positive area are skipped. `hidden` (optional): more
// triangles outside the mesh (corner positions; the driver's hidden triangles next to the
// boundary at their predicted places), labelled GC_PR_BGD where the mesh is not.
cv::Mat visibilityTrimap(const std::vector<cv::Vec3i>& triangles, const std::vector<cv::Point2f>& positions,
                         cv::Size size, int band_rings, bool mirrored, cv::Rect* band = nullptr,
                         const std::vector<std::array<cv::Point2f, 3>>* hidden = nullptr);

// The colour models of the visible surface and of what is not it, learned once and kept.
class VisibilityModel {
 public:
  // Learns both models on `bgr8` (CV_8UC3) from `trimap` (visibilityTrimap's labels; needs
  // foreground and background pixels, else InvalidInput) with GC_INIT_WITH_MASK on the unknown
  // band's bounding box grown by `margin` (the whole frame when that crop holds one class only);
  // k-means seeded from `seed`.
  void learn(const cv::Mat& bgr8, const cv::Mat& trimap, int iterations, std::uint64_t seed, int margin);
  bool learned() const { return !bgd_.empty(); }
  // Labels the unknown pixels of `trimap` on `bgr8` with the kept models (GC_EVAL_FREEZE_MODEL,
  // one graph cut on the unknown band's bounding box grown by `margin`); returns CV_8UC1, 255
  // where the pixel is labelled foreground (GC_FGD or GC_PR_FGD).
  cv::Mat label(const cv::Mat& bgr8, const cv::Mat& trimap, int margin) const;

 private:
  cv::Mat bgd_, fgd_;
};

// Share of the pixels of triangle (a, b, c) (pixel centres inside, either orientation) that
// are nonzero in `foreground` (CV_8UC1); `pixels` receives their count. No pixel: 0.
double triangleOccupancy(const cv::Mat& foreground, cv::Point2f a, cv::Point2f b, cv::Point2f c, int* pixels = nullptr);

// Least-squares affine map (2x3) taking src[i] to dst[i] over `idx`; false when fewer than three
// points or nearly collinear (the normal matrix's smaller eigenvalue below 1e-6 times the larger).
bool fitAffine(const std::vector<cv::Point2f>& src, const std::vector<cv::Point2f>& dst, const std::vector<int>& idx,
               cv::Matx23d& affine);

// Where the material at `key_pos` of `key_grey` is in `grey` (both CV_8UC1): its (2 half + 1)^2
// patch, shaped by the linear part of `affine` (key -> frame; the local stretch and rotation),
// searched within `radius` of `predicted` by normalized cross-correlation, then a parabola fit
// per axis. Returns the best score (-1 when the patch or the search window leaves an image),
// `found` the position.
double matchWarpedPatch(const cv::Mat& key_grey, cv::Point2f key_pos, const cv::Matx23d& affine, const cv::Mat& grey,
                        cv::Point2f predicted, int half, int radius, cv::Point2f& found);

// The `count` indices of `candidates` whose points are nearest `p` (ties: lower index first).
std::vector<int> nearestPoints(const std::vector<cv::Point2f>& points, const std::vector<int>& candidates, cv::Point2f p,
                               int count);

}  // namespace retex::retexture
