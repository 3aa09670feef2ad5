#pragma once
// Repeating-pattern detection (issue 20 items 3 and 4): the lattice of a regular texture
// from the normalized autocorrelation of its luminance.
//
// The luminance g (Rec. 601 weights of RGB) of the valid pixels, minus its mean there, is
// autocorrelated through a zero-padded DFT together with the valid mask m:
//   rho(d) = sum_x m(x) m(x+d) g(x) g(x+d) / (sum_x m(x) m(x+d) * var)
// (the mean over the valid pairs at lag d; 0 where fewer than min_overlap of the valid
// pixels have a valid partner at d). A lattice vector is a lag d with 3 <= |d| <= max_lag
// that is a strict local maximum of rho over its 3x3 neighbours, with rho(d) >= threshold,
// and that is a *separate* peak: rho falls to at most rho(d) - valley somewhere on the
// segment from 0 to d (a stochastic texture's elongated central lobe, e.g. wood grain, has
// no such dip). t1 is the shortest such lag (ties: the higher rho), t2 the shortest one at
// least 30 degrees off t1's direction; the pair is Gauss-reduced (shortest basis of the
// same lattice) and refined to sub-pixel positions by a parabola through each axis' 3
// samples. `periodic` needs both; a 1-D repetition (stripes, planks) has t1 only.
//
//   PeriodEstimate e = detectPeriod(rgb);           // whole image valid
//   if (e.periodic) block = std::max(block, int(std::ceil(e.extent())));
#include <opencv2/core.hpp>

namespace retex {

struct PeriodOptions {
  int max_lag = 0;          // largest |lag| searched, px; 0 = auto: min(width, height) / 2
  float threshold = 0.3f;   // least autocorrelation of a lattice peak, (0, 1]
  float valley = 0.2f;      // rho must dip by this much between 0 and a peak, (0, 1]
  float min_overlap = 0.25f;  // least share of valid pixels with a valid partner at a lag, (0, 1]
  void check() const;       // throws InvalidArgument naming the field
};

struct PeriodEstimate {
  bool periodic = false;   // two lattice vectors found (a 2-D repeating pattern)
  bool has_t1 = false;     // at least one (1-D repetition)
  cv::Vec2f t1{0, 0}, t2{0, 0};  // lattice basis, px (x, y); t1 the shorter; y >= 0 (a lag and its negative are the same)
  float rho1 = 0, rho2 = 0;      // autocorrelation at t1, t2
  // Side of the square that holds one repeat cell: the largest component of t1, t2
  // (after reduction); 0 when not periodic.
  float extent() const;
};

// `image`: RGB(A)/gray, float [0,1] or 8/16-bit; `valid`: CV_8UC1 of its size (nonzero =
// use) or empty (all). Throws InvalidInput "image"/"valid" (empty, size mismatch, fewer
// than 16 valid pixels).
PeriodEstimate detectPeriod(const cv::Mat& image, const cv::Mat& valid = {}, const PeriodOptions& options = {});

// The normalized autocorrelation rho above as a CV_32FC1 image of (2 R + 1)² lags, lag
// (0, 0) at the centre (R = the resolved max_lag): for tests and inspection.
cv::Mat autocorrelation(const cv::Mat& image, const cv::Mat& valid, const PeriodOptions& options = {});

}  // namespace retex
