#pragma once
// Shading removal by L1 image flattening (Bi et al. 2015, "An L1 image transform for
// edge-preserving smoothing and scene-level intrinsic decomposition"), Liu et al. 2017 §2.2's
// first step.
//
// On the object's pixels at a working resolution, in CIELab scaled to ~[0, 1] (L/100, a/100,
// b/100), the flattened image s minimizes
//     sum_i |s_i - c_i|^2 + lambda * sum_{(i,j) in N} w_ij |s_i - s_j|_1        (per channel)
// N = the 8-neighbourhood inside the mask, w_ij = exp(-|chroma_i - chroma_j|^2 / 2 sigma_c^2
// - (L_i - L_j)^2 / 2 sigma_l^2) of the input (shading changes L smoothly and keeps chroma, so
// edges of chroma or of strong L steps are kept and the rest flattens). Solved by ADMM
// (z = D s): the s-step's matrix I + rho D^T W D is factored once by Eigen's SimplicialLDLT;
// z is a soft threshold. Bi et al.'s intrinsic step then reads the reflectance from the
// flattened image and the shading as the ratio of linear luminances Y(I) / Y(flat) at the
// working resolution, smoothed inside the mask by a Gaussian of shading_sigma working pixels
// (normalized convolution) so that the texture's own fine luminance stays in the reflectance,
// upsampled, and normalized to mean 1 over the object (grey shading).
#include <filesystem>

#include <opencv2/core.hpp>

namespace retex::colorize {

struct FlattenOptions {
  int working_side = 192;       // longer side (px) of the object's bounding box during the solve (16..2048)
  double lambda = 1.5;          // weight of the L1 neighbour term (> 0)
  double sigma_chroma = 0.04;   // sigma_c of the edge weights, in a/100, b/100 units (> 0)
  double sigma_luminance = 0.25;// sigma_l of the edge weights, in L/100 units (> 0)
  double rho = 4.0;             // ADMM penalty (> 0)
  int iterations = 40;          // ADMM iterations (1..1000)
  double max_shading = 4.0;     // shading clamped into [1/max_shading, max_shading] (> 1)
  double shading_sigma = 3.0;   // Gaussian smoothing of the shading ratio, px at the working size (>= 0)
  void check() const;           // throws InvalidArgument naming the field
};

struct Flattening {
  cv::Mat flat;         // CV_32FC3 RGB in [0, 1], image size (the input outside the mask)
  cv::Mat shading;      // CV_32FC1, image size: Y(I) / Y(flat), mean 1 on the mask, 1 outside
  cv::Mat reflectance;  // CV_32FC3 RGB: the input divided by the shading (sRGB, clamped to [0, 1])
  cv::Mat luminance;    // CV_32FC1: the input's linear luminance (the "no decomposition" reference)
};

// `photo` CV_32FC3 RGB [0, 1]; `mask` CV_8UC1 of its size (non-zero = object).
// InvalidInput ("photo" / "mask") for empty, mismatched or maskless inputs.
Flattening flattenImage(const cv::Mat& photo, const cv::Mat& mask, const FlattenOptions& options);

// Region-aware shading (issue 23, item 8a's finding; docs/colorize.md): the shading ratio
// Y(I) / Y(flat) at the photo's size smoothed within each image region only (normalized
// convolution with a Gaussian of `sigma_px` photo pixels whose weights are that region's
// pixels), then scaled to mean 1 over each region, clamped into [1/max_shading, max_shading];
// the reflectance recomputed as I / shading (linear RGB). The flattening's own shading is
// smoothed across region borders and normalized over the whole object, so it carries part of
// the albedo step between two regions (the darker wood's darkness went into its shading and
// out of its colour); a region's mean shading and its albedo are ambiguous, and this reads
// them as every region lit alike on average - the assumption a direct projection makes - while
// the shading within a region is still removed. `labels` CV_32SC1 of the photo's size
// (-1 outside the object), `regions` their count. InvalidInput for mismatched sizes.
void applyRegionShading(Flattening& flattening, const cv::Mat& photo, const cv::Mat& labels, int regions, double sigma_px,
                        double max_shading);

// Pearson correlation of two CV_32FC1 maps over the mask's pixels (0 when either is constant).
double shadingCorrelation(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);
// A ground-truth shading.exr (render_gt.py: linear, unclipped) as CV_32FC1 (mean of its channels).
cv::Mat readShading(const std::filesystem::path& path);

}  // namespace retex::colorize
