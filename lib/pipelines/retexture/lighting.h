#pragma once
// Stage 6 (Guo et al. §3.4): lighting transfer in YCbCr (BT.601 full range, lib/imgproc).
// Inside the retextured region the result keeps the new texture's chroma (Cb, Cr) and mixes
// the luminance, Y = (1 - m)·Y_texture + m·Y_image (m = 0.9 by default), so the photo's
// shading survives; elsewhere the photo is unchanged.
#include <opencv2/core.hpp>

#include "cl/context.h"

namespace retex::retexture {

// image, textured: CV_32FC3 RGB of one size; valid: CV_8UC1 (nonzero = retextured pixel).
// Runs the colour conversions on ctx's device. m in [0, 1] (InvalidArgument "luminance_mix" otherwise).
cv::Mat transferLighting(cl::Context& ctx, const cv::Mat& image, const cv::Mat& textured, const cv::Mat& valid,
                         double m = 0.9);

}  // namespace retex::retexture
