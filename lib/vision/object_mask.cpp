#include "vision/object_mask.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::vision {

cv::Mat objectMask(const cv::Mat& photo, double tolerance) {
  RETEX_CHECK_INPUT(!photo.empty() && (photo.channels() == 3 || photo.channels() == 4), "image",
                    "photo must be RGB or RGBA");
  std::vector<cv::Mat> ch;
  cv::split(photo, ch);
  cv::Mat mask;
  if (photo.channels() == 4) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(ch[3], &lo, &hi);
    if (hi - lo > 1e-6) mask = ch[3] > 0.5f;
  }
  if (mask.empty()) {
    // Uniform background: the border's median colour.
    std::vector<cv::Vec3f> border;
    for (int x = 0; x < photo.cols; ++x)
      for (int y : {0, photo.rows - 1}) border.push_back({ch[0].at<float>(y, x), ch[1].at<float>(y, x), ch[2].at<float>(y, x)});
    for (int y = 1; y + 1 < photo.rows; ++y)
      for (int x : {0, photo.cols - 1}) border.push_back({ch[0].at<float>(y, x), ch[1].at<float>(y, x), ch[2].at<float>(y, x)});
    cv::Vec3f bg;
    for (int c = 0; c < 3; ++c) {
      std::vector<float> v;
      for (const auto& b : border) v.push_back(b[c]);
      std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
      bg[c] = v[v.size() / 2];
    }
    auto dist = [&](const cv::Vec3f& p) {
      return std::max({std::abs(p[0] - bg[0]), std::abs(p[1] - bg[1]), std::abs(p[2] - bg[2])});
    };
    size_t near = 0;
    for (const auto& b : border) near += dist(b) <= tolerance;
    RETEX_CHECK_INPUT(double(near) >= 0.95 * double(border.size()), "image",
                      "the photo has no alpha channel and its background is not uniform ({:.0f}% of the border "
                      "matches its median colour): give a photo with the background removed (alpha)",
                      100.0 * double(near) / double(border.size()));
    mask = cv::Mat(photo.size(), CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < photo.rows; ++y)
      for (int x = 0; x < photo.cols; ++x)
        if (dist({ch[0].at<float>(y, x), ch[1].at<float>(y, x), ch[2].at<float>(y, x)}) > 1.5 * tolerance)
          mask.at<uchar>(y, x) = 255;
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  }
  RETEX_CHECK_INPUT(cv::countNonZero(mask) > 0, "image", "the photo's object mask is empty");
  return mask;
}

}  // namespace retex::vision
