#include "pipelines/retexture/roi.h"

#include <sstream>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::retexture {

void RoiOptions::check() const {
  RETEX_CHECK_ARG(grabcut_iterations >= 1 && grabcut_iterations <= 50, "grabcut_iterations",
                  "grabcut_iterations must be 1..50, got {}", grabcut_iterations);
  RETEX_CHECK_ARG(min_pixels >= 1, "min_pixels", "min_pixels must be >= 1, got {}", min_pixels);
}

cv::Mat roiFromMask(const cv::Mat& mask, cv::Size image_size, const std::string& subject, const RoiOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!mask.empty(), subject, "mask is empty");
  RETEX_CHECK_INPUT(mask.size() == image_size, subject, "mask is {}x{} but the image is {}x{}", mask.cols, mask.rows,
                    image_size.width, image_size.height);
  cv::Mat gray = mask;
  if (gray.channels() != 1) {
    std::vector<cv::Mat> planes;
    cv::split(mask, planes);
    gray = planes[0];
  }
  cv::Mat roi = gray != 0;
  const int n = cv::countNonZero(roi);
  RETEX_CHECK_INPUT(n > 0, subject, "mask is empty");
  RETEX_CHECK_INPUT(n >= options.min_pixels, subject, "ROI too small to mesh: {} pixels (at least {})", n,
                    options.min_pixels);
  return roi;
}

cv::Mat roiFromRect(const cv::Mat& image, const cv::Rect& rect, std::uint64_t seed, const std::string& subject,
                    const RoiOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(rect.width > 0 && rect.height > 0 && rect.x >= 0 && rect.y >= 0 &&
                        rect.x + rect.width <= image.cols && rect.y + rect.height <= image.rows,
                    subject, "rectangle {},{},{},{} is not inside the {}x{} image", rect.x, rect.y, rect.width,
                    rect.height, image.cols, image.rows);
  RETEX_CHECK_INPUT(rect.area() >= options.min_pixels, subject, "ROI too small to mesh: {} pixels (at least {})",
                    rect.area(), options.min_pixels);
  cv::Mat bgr8;
  cv::Mat rgb3 = image;
  if (image.channels() == 4) cv::cvtColor(image, rgb3, cv::COLOR_RGBA2RGB);
  if (image.channels() == 1) cv::cvtColor(image, rgb3, cv::COLOR_GRAY2RGB);
  rgb3.convertTo(bgr8, CV_8UC3, 255.0);
  cv::cvtColor(bgr8, bgr8, cv::COLOR_RGB2BGR);
  cv::Mat labels(image.size(), CV_8UC1, cv::Scalar(cv::GC_BGD)), bgd, fgd;
  cv::setRNGSeed(int(seed & 0x7fffffff));  // GrabCut's k-means draws from theRNG()
  if (rect.width < image.cols || rect.height < image.rows) {
    cv::grabCut(bgr8, labels, rect, bgd, fgd, options.grabcut_iterations, cv::GC_INIT_WITH_RECT);
  } else {
    // A rectangle covering the whole image leaves GrabCut no background sample: the ROI is the rectangle.
    labels.setTo(cv::GC_FGD);
  }
  cv::Mat roi = (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
  const int n = cv::countNonZero(roi);
  RETEX_CHECK_INPUT(n >= options.min_pixels, subject, "ROI too small to mesh: GrabCut kept {} pixels (at least {})",
                    n, options.min_pixels);
  return roi;
}

namespace {
cv::Mat toBgr8(const cv::Mat& image) {
  cv::Mat rgb3 = image, bgr8;
  if (image.channels() == 4) cv::cvtColor(image, rgb3, cv::COLOR_RGBA2RGB);
  if (image.channels() == 1) cv::cvtColor(image, rgb3, cv::COLOR_GRAY2RGB);
  rgb3.convertTo(bgr8, CV_8UC3, 255.0);
  cv::cvtColor(bgr8, bgr8, cv::COLOR_RGB2BGR);
  return bgr8;
}
}  // namespace

cv::Mat roiFromScribbles(const cv::Mat& image, const cv::Mat& scribbles, std::uint64_t seed, const std::string& subject,
                         const RoiOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(scribbles.size() == image.size() && scribbles.type() == CV_32FC3, subject,
                    "scribbles must be an RGB image of the photo's size ({}x{})", image.cols, image.rows);
  cv::Mat labels(image.size(), CV_8UC1, cv::Scalar(cv::GC_PR_BGD));
  int fg = 0, bg = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3f c = scribbles.at<cv::Vec3f>(y, x);
      if (c[0] > 0.5f && c[1] < 0.3f && c[2] < 0.3f) {
        labels.at<unsigned char>(y, x) = cv::GC_FGD;
        ++fg;
      } else if (c[2] > 0.5f && c[0] < 0.3f && c[1] < 0.3f) {
        labels.at<unsigned char>(y, x) = cv::GC_BGD;
        ++bg;
      }
    }
  RETEX_CHECK_INPUT(fg > 0, subject, "no foreground (red) scribble");
  RETEX_CHECK_INPUT(bg > 0, subject, "no background (blue) scribble");
  cv::Mat bgd, fgd;
  cv::setRNGSeed(int(seed & 0x7fffffff));
  cv::grabCut(toBgr8(image), labels, cv::Rect(), bgd, fgd, options.grabcut_iterations, cv::GC_INIT_WITH_MASK);
  cv::Mat roi = (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
  const int n = cv::countNonZero(roi);
  RETEX_CHECK_INPUT(n >= options.min_pixels, subject, "ROI too small to mesh: GrabCut kept {} pixels (at least {})",
                    n, options.min_pixels);
  return roi;
}

cv::Rect parseRect(const std::string& text, const std::string& subject) {
  std::vector<int> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    RETEX_CHECK_INPUT(!item.empty() && item.size() <= 6 && item.find_first_not_of("0123456789") == std::string::npos,
                      subject, "rectangle must be x,y,w,h with non-negative integers, got '{}'", text);
    v.push_back(std::stoi(item));
  }
  RETEX_CHECK_INPUT(v.size() == 4, subject, "rectangle must be x,y,w,h, got '{}'", text);
  return {v[0], v[1], v[2], v[3]};
}

}  // namespace retex::retexture
