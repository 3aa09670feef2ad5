// C++ twin of kernels/synth/inpaint.cl (same formula, float arithmetic; exp may differ
// from the device's in the last bits: tests allow a relative 1e-5).
#include <algorithm>
#include <cmath>

#include "synth/inpaint.h"

namespace retex::ref {

cv::Mat completionWeights(const NnfMat& nnf, const cv::Mat& depth, float sigma2, float gamma) {
  RETEX_CHECK_INPUT(!nnf.match.empty() && nnf.distance.size() == nnf.match.size(), "nnf", "weights need a non-empty field");
  RETEX_CHECK_INPUT(depth.type() == CV_32FC1 && depth.size() == nnf.match.size(), "depth",
                    "depth must be CV_32FC1 of the field's size");
  RETEX_CHECK_ARG(std::isfinite(sigma2) && sigma2 > 0.0f, "sigma2", "sigma2 must be finite and > 0, got {}", sigma2);
  RETEX_CHECK_ARG(std::isfinite(gamma) && gamma >= 1.0f, "gamma", "gamma must be finite and >= 1, got {}", gamma);
  const float inv_two_sigma2 = 1.0f / (2.0f * sigma2), log_gamma = std::log(gamma);
  cv::Mat w(nnf.match.size(), CV_32FC1);
  for (int y = 0; y < w.rows; ++y)
    for (int x = 0; x < w.cols; ++x) {
      if (nnf.match.at<cv::Vec2i>(y, x)[0] < 0) {
        w.at<float>(y, x) = 0.0f;
        continue;
      }
      const float e = -nnf.distance.at<float>(y, x) * inv_two_sigma2 - depth.at<float>(y, x) * log_gamma;
      w.at<float>(y, x) = std::exp(std::max(e, -80.0f));
    }
  return w;
}

}  // namespace retex::ref
