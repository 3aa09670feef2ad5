#pragma once
// Stage 1 of image retexturing (Guo et al. 2008, §3): the region of interest.
// A ROI is a CV_8UC1 mask (255 inside, 0 outside) of the image's size; it may have
// holes and several components. It comes from a mask file or from a rectangle turned
// into a foreground mask by OpenCV's GrabCut.
#include <string>

#include <opencv2/core.hpp>

namespace retex::retexture {

struct RoiOptions {
  int grabcut_iterations = 5;  // GrabCut iterations for a rectangle ROI (1..50)
  int min_pixels = 64;         // fewer ROI pixels than this is "too small" (bad input)
  int grabcut_max_side = 400;  // larger photos: GrabCut at this size, then refined at full size in a boundary band (>= 64)
  void check() const;          // throws InvalidArgument naming the field
};

// Checks a mask against the image size and binarizes it (nonzero -> 255). `subject`
// names the flag or file in errors: a mask of another size or an empty mask is InvalidInput.
cv::Mat roiFromMask(const cv::Mat& mask, cv::Size image_size, const std::string& subject,
                    const RoiOptions& options = {});

// GrabCut foreground inside `rect` (pixels) of `image` (CV_32FC3 RGB in [0,1]),
// initialized with the rectangle; deterministic for a given `seed`. A rectangle not
// inside the image, or a result smaller than options.min_pixels, is InvalidInput(subject).
cv::Mat roiFromRect(const cv::Mat& image, const cv::Rect& rect, std::uint64_t seed, const std::string& subject,
                    const RoiOptions& options = {});

// GrabCut from scribbles: `scribbles` (CV_32FC3 RGB of the image's size) marks foreground
// where red dominates (r > 0.5, g and b < 0.3) and background where blue dominates; every
// other pixel starts as "probably background". No foreground scribble, another size, or a
// result smaller than options.min_pixels is InvalidInput(subject).
cv::Mat roiFromScribbles(const cv::Mat& image, const cv::Mat& scribbles, std::uint64_t seed, const std::string& subject,
                         const RoiOptions& options = {});

// GrabCut refinement of an approximate mask (e.g. a video key frame's ROI carried from another
// frame by the tracked mesh, §4): pixels deeper than `band` inside `hint` start as foreground,
// the band on either side of its boundary as "probably" foreground / background, the rest as
// background. An empty hint, another size, band < 1, or a result smaller than
// options.min_pixels is InvalidInput(subject).
cv::Mat roiFromHint(const cv::Mat& image, const cv::Mat& hint, int band, std::uint64_t seed, const std::string& subject,
                    const RoiOptions& options = {});

// "x,y,w,h" -> cv::Rect; malformed text is InvalidInput(subject).
cv::Rect parseRect(const std::string& text, const std::string& subject);

}  // namespace retex::retexture
