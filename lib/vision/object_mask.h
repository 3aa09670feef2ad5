#pragma once
// Object masks of photos whose background is removed (alpha) or uniform: the first step of
// the photo -> shape transfer (Wang et al. 2016 §4 assumes a segmented photo).
#include <opencv2/core.hpp>

namespace retex::vision {

// The object mask of a photo (CV_8UC1 0/255): alpha > 0.5 when the photo has a
// non-constant alpha channel; else, when at least 95% of the border pixels lie within
// `tolerance` of their median colour (a uniform background), the pixels farther than
// 1.5 x tolerance from it (opened by 3x3). InvalidInput (subject "image") otherwise, or
// when the mask is empty.
cv::Mat objectMask(const cv::Mat& photo, double tolerance = 0.08);

}  // namespace retex::vision
