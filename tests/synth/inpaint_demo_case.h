#pragma once
// The completion case of `retex demo` (issue 20 item 1): the bundled chair photo with the
// demo's magenta ellipse in the fabric of the chair's back, and the figures the issue asks
// for. Shared by tests/synth/inpaint_demo_test.cpp and bench/em_bench.cpp (`inpaint_demo`).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "io/image.h"

namespace retex::test {

// The demo's hole (apps/retex/demo_pipelines.cpp): ellipse centre (228, 200), axes 22 x 16,
// turned 25 degrees, in the 512² sample photo.
inline cv::Mat demoHole(cv::Size size) {
  cv::Mat hole = cv::Mat::zeros(size, CV_8UC1);
  cv::ellipse(hole, {228, 200}, {22, 16}, 25, 0, 360, cv::Scalar(255), cv::FILLED);
  return hole;
}

// The sample photo as the demo completes it: RGB float [0, 1] (alpha dropped).
inline cv::Mat demoPhoto(const std::filesystem::path& source_dir) {
  io::ImageReadOptions ro;
  ro.channels = 3;
  return io::readImage(source_dir / "apps" / "retex" / "sample" / "pello_permissive" / "photo.png", ro);
}

struct DemoFillFigures {
  double psnr = 0;        // dB inside the hole, RGB [0, 1], peak 1
  double far_share = 0;   // share of fill pixels farther than 12 (8-bit CIELab, Euclidean) from every colour within 32 px of the hole
  double dark_iou = 0;    // intersection over union of the dark pixels (8-bit L < 100: the diamonds) of fill and original in the hole
};

inline cv::Mat lab8(const cv::Mat& rgb) {
  cv::Mat u8, lab;
  rgb.convertTo(u8, CV_8UC3, 255.0);
  cv::cvtColor(u8, lab, cv::COLOR_RGB2Lab);
  return lab;
}

inline DemoFillFigures demoFillFigures(const cv::Mat& result, const cv::Mat& original, const cv::Mat& hole_in) {
  const cv::Mat hole = hole_in != 0;
  DemoFillFigures f;
  double se = 0;
  std::size_t n = 0;
  for (int y = 0; y < hole.rows; ++y)
    for (int x = 0; x < hole.cols; ++x)
      if (hole.at<uchar>(y, x)) {
        const cv::Vec3f a = result.at<cv::Vec3f>(y, x), b = original.at<cv::Vec3f>(y, x);
        for (int c = 0; c < 3; ++c) se += double(a[c] - b[c]) * double(a[c] - b[c]);
        n += 3;
      }
  f.psnr = se > 0 ? 10.0 * std::log10(double(n) / se) : 99.0;
  const cv::Mat lr = lab8(result), lo = lab8(original);
  cv::Mat dt;
  cv::distanceTransform(hole == 0, dt, cv::DIST_L2, 5);
  std::vector<cv::Vec3b> palette;
  for (int y = 0; y < hole.rows; ++y)
    for (int x = 0; x < hole.cols; ++x)
      if (!hole.at<uchar>(y, x) && dt.at<float>(y, x) <= 32.0f) palette.push_back(lo.at<cv::Vec3b>(y, x));
  std::sort(palette.begin(), palette.end(), [](const cv::Vec3b& a, const cv::Vec3b& b) {
    return std::lexicographical_compare(a.val, a.val + 3, b.val, b.val + 3);
  });
  palette.erase(std::unique(palette.begin(), palette.end()), palette.end());
  std::size_t far = 0, fill = 0, dark_and = 0, dark_or = 0;
  for (int y = 0; y < hole.rows; ++y)
    for (int x = 0; x < hole.cols; ++x) {
      if (!hole.at<uchar>(y, x)) continue;
      ++fill;
      const cv::Vec3b c = lr.at<cv::Vec3b>(y, x);
      int best = 1 << 30;
      for (const cv::Vec3b& q : palette) {
        const int d0 = int(c[0]) - q[0], d1 = int(c[1]) - q[1], d2 = int(c[2]) - q[2];
        best = std::min(best, d0 * d0 + d1 * d1 + d2 * d2);
        if (best <= 144) break;
      }
      if (best > 144) ++far;
      const bool dr = c[0] < 100, d_o = lo.at<cv::Vec3b>(y, x)[0] < 100;
      dark_and += dr && d_o;
      dark_or += dr || d_o;
    }
  f.far_share = fill ? double(far) / double(fill) : 0.0;
  f.dark_iou = dark_or ? double(dark_and) / double(dark_or) : 1.0;
  return f;
}

}  // namespace retex::test
