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
  RETEX_CHECK_ARG(grabcut_max_side >= 64, "grabcut_max_side", "grabcut_max_side must be >= 64, got {}", grabcut_max_side);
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

namespace {

// cv::grabCut on a photo whose larger side exceeds `max_side`: run at the scale that brings it
// to max_side, then one iteration at full resolution in a band around the upsampled boundary
// (pixels farther from it keep the coarse label as a hard constraint, the user's own hard
// labels — scribbles, outside the rectangle — stay hard). OpenCV's max-flow on a whole
// low-contrast photo is superlinear (a 640 × 480 plank: 8.6 s, 1024 × 768: 372 s); the band
// leaves it a thin strip. `labels` holds the initial labels (GC_INIT_WITH_MASK) or receives
// them (GC_INIT_WITH_RECT).
void grabCutCoarseToFine(const cv::Mat& bgr8, cv::Mat& labels, const cv::Rect& rect, int iterations, int mode,
                         int max_side) {
  cv::Mat bgd, fgd;
  const int side = std::max(bgr8.cols, bgr8.rows);
  if (side <= max_side) {
    cv::grabCut(bgr8, labels, rect, bgd, fgd, iterations, mode);
    return;
  }
  const double s = double(max_side) / side;
  const cv::Size small(std::max(1, int(std::lround(bgr8.cols * s))), std::max(1, int(std::lround(bgr8.rows * s))));
  cv::Mat img_s;
  cv::resize(bgr8, img_s, small, 0, 0, cv::INTER_AREA);
  // The user's hard labels at full resolution (kept through the refinement).
  cv::Mat hard_fg, hard_bg;
  cv::Mat lab_s;
  cv::Rect rect_s;
  if (mode == cv::GC_INIT_WITH_RECT) {
    hard_fg = cv::Mat::zeros(bgr8.size(), CV_8UC1);
    hard_bg = cv::Mat(bgr8.size(), CV_8UC1, cv::Scalar(255));
    hard_bg(rect).setTo(0);
    const int x0 = int(std::floor(rect.x * s)), y0 = int(std::floor(rect.y * s));
    const int x1 = std::min(small.width, int(std::ceil((rect.x + rect.width) * s)));
    const int y1 = std::min(small.height, int(std::ceil((rect.y + rect.height) * s)));
    rect_s = cv::Rect(x0, y0, std::max(1, x1 - x0), std::max(1, y1 - y0));
    lab_s = cv::Mat(small, CV_8UC1, cv::Scalar(cv::GC_BGD));
  } else {
    hard_fg = labels == cv::GC_FGD;
    hard_bg = labels == cv::GC_BGD;
    // Thin strokes survive the downscale: a coarse pixel touching a stroke takes its label.
    cv::Mat fg_s, bg_s;
    cv::resize(hard_fg, fg_s, small, 0, 0, cv::INTER_AREA);
    cv::resize(hard_bg, bg_s, small, 0, 0, cv::INTER_AREA);
    lab_s = cv::Mat(small, CV_8UC1, cv::Scalar(cv::GC_PR_BGD));
    lab_s.setTo(cv::GC_BGD, bg_s > 0);
    lab_s.setTo(cv::GC_FGD, fg_s > 0);
  }
  cv::grabCut(img_s, lab_s, rect_s, bgd, fgd, iterations, mode);
  cv::Mat fg_small = (lab_s == cv::GC_FGD) | (lab_s == cv::GC_PR_FGD), fg_up;
  cv::resize(fg_small, fg_up, bgr8.size(), 0, 0, cv::INTER_LINEAR);
  const cv::Mat fg = fg_up > 127;
  // The band: within `band` pixels of the coarse boundary (a coarse pixel's size plus 2).
  const int band = int(std::ceil(1.0 / s)) + 2;
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * band + 1, 2 * band + 1));
  cv::Mat grown, shrunk;
  cv::dilate(fg, grown, kernel);
  cv::erode(fg, shrunk, kernel);
  const cv::Mat unsure = grown & ~shrunk;
  cv::Mat full(bgr8.size(), CV_8UC1, cv::Scalar(cv::GC_BGD));
  full.setTo(cv::GC_FGD, fg);
  full.setTo(cv::GC_PR_BGD, unsure & ~fg);
  full.setTo(cv::GC_PR_FGD, unsure & fg);
  full.setTo(cv::GC_BGD, hard_bg);
  full.setTo(cv::GC_FGD, hard_fg);
  if (cv::countNonZero(full == cv::GC_FGD) + cv::countNonZero(full == cv::GC_PR_FGD) == 0 ||
      cv::countNonZero(full == cv::GC_BGD) + cv::countNonZero(full == cv::GC_PR_BGD) == 0) {
    labels = full;  // one class only: nothing to refine (grabCut needs samples of both)
    return;
  }
  cv::Mat bgd2, fgd2;
  cv::grabCut(bgr8, full, cv::Rect(), bgd2, fgd2, 1, cv::GC_INIT_WITH_MASK);
  labels = full;
}

}  // namespace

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
  cv::Mat labels(image.size(), CV_8UC1, cv::Scalar(cv::GC_BGD));
  cv::setRNGSeed(int(seed & 0x7fffffff));  // GrabCut's k-means draws from theRNG()
  if (rect.width < image.cols || rect.height < image.rows) {
    grabCutCoarseToFine(bgr8, labels, rect, options.grabcut_iterations, cv::GC_INIT_WITH_RECT, options.grabcut_max_side);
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
  cv::setRNGSeed(int(seed & 0x7fffffff));
  grabCutCoarseToFine(toBgr8(image), labels, cv::Rect(), options.grabcut_iterations, cv::GC_INIT_WITH_MASK,
                      options.grabcut_max_side);
  cv::Mat roi = (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
  const int n = cv::countNonZero(roi);
  RETEX_CHECK_INPUT(n >= options.min_pixels, subject, "ROI too small to mesh: GrabCut kept {} pixels (at least {})",
                    n, options.min_pixels);
  return roi;
}

cv::Mat roiFromHint(const cv::Mat& image, const cv::Mat& hint, int band, std::uint64_t seed, const std::string& subject,
                    const RoiOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(hint.type() == CV_8UC1 && hint.size() == image.size(), subject,
                    "the ROI hint must be a mask of the photo's size ({}x{})", image.cols, image.rows);
  RETEX_CHECK_INPUT(band >= 1 && band <= 1000, subject, "the GrabCut band must be 1..1000 pixels, got {}", band);
  const cv::Mat inside = hint != 0;
  RETEX_CHECK_INPUT(cv::countNonZero(inside) > 0, subject, "the ROI hint is empty");
  const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * band + 1, 2 * band + 1));
  cv::Mat core, reach;
  cv::erode(inside, core, disc);
  cv::dilate(inside, reach, disc);
  cv::Mat labels(image.size(), CV_8UC1, cv::Scalar(cv::GC_BGD));
  labels.setTo(cv::GC_PR_BGD, reach);
  labels.setTo(cv::GC_PR_FGD, inside);
  labels.setTo(cv::GC_FGD, core);
  cv::Mat roi;
  if (cv::countNonZero(labels == cv::GC_BGD) + cv::countNonZero(labels == cv::GC_PR_BGD) == 0) {
    roi = inside.clone();  // the hint covers the frame: no background sample to learn from
  } else {
    cv::setRNGSeed(int(seed & 0x7fffffff));
    grabCutCoarseToFine(toBgr8(image), labels, cv::Rect(), options.grabcut_iterations, cv::GC_INIT_WITH_MASK,
                        options.grabcut_max_side);
    roi = (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
  }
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
