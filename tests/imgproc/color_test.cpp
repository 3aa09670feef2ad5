#include <opencv2/imgproc.hpp>

#include "imgproc/color.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

static cv::Mat onePixel(float r, float g, float b) { return cv::Mat(1, 1, CV_32FC3, cv::Scalar(r, g, b)); }

TEST_CASE("colour kernels match their twins on odd sizes", "[kernel][imgproc]") {
  auto& ctx = testContext();
  for (cv::Size s : oddSizes())
    for (int ch : {3, 4})
      for (bool linear : {false, true}) {
        cv::Mat rgb = randomImage(s, ch, 21 + s.area());
        ColorOptions co;
        co.linear_rgb = linear;
        auto d = cl::DeviceImage::upload(ctx, rgb);
        CAPTURE(sizeLabel(s, ch), linear, ctx.info().name);
        cv::Mat lab = convertColor(d, ColorConversion::RgbToLab, co).download();
        CHECK(maxAbsDiff(lab, ref::convertColor(rgb, ColorConversion::RgbToLab, co)) <= 2e-3);  // L in [0,100]
        cv::Mat back = convertColor(cl::DeviceImage::upload(ctx, lab), ColorConversion::LabToRgb, co).download();
        CHECK(maxAbsDiff(back, ref::convertColor(lab, ColorConversion::LabToRgb, co)) <= 1e-4);
        CHECK(maxAbsDiff(back, rgb) <= 1e-3);  // round trip
        cv::Mat ycc = convertColor(d, ColorConversion::RgbToYCbCr, co).download();
        CHECK(maxAbsDiff(ycc, ref::convertColor(rgb, ColorConversion::RgbToYCbCr, co)) <= 1e-6);
        cv::Mat ycc_back = convertColor(cl::DeviceImage::upload(ctx, ycc), ColorConversion::YCbCrToRgb, co).download();
        CHECK(maxAbsDiff(ycc_back, ref::convertColor(ycc, ColorConversion::YCbCrToRgb, co)) <= 1e-6);
        CHECK(maxAbsDiff(ycc_back, rgb) <= 1e-5);
      }
}

TEST_CASE("CIELab of reference colours", "[imgproc]") {
  cv::Vec3f white = ref::convertColor(onePixel(1, 1, 1), ColorConversion::RgbToLab).at<cv::Vec3f>(0, 0);
  CHECK(white[0] == Approx(100.0f).margin(0.01));
  CHECK(std::abs(white[1]) < 0.01);
  CHECK(std::abs(white[2]) < 0.01);
  cv::Vec3f red = ref::convertColor(onePixel(1, 0, 0), ColorConversion::RgbToLab).at<cv::Vec3f>(0, 0);
  CHECK(red[0] == Approx(53.24).margin(0.05));
  CHECK(red[1] == Approx(80.09).margin(0.1));
  CHECK(red[2] == Approx(67.20).margin(0.1));
  cv::Vec3f black = ref::convertColor(onePixel(0, 0, 0), ColorConversion::RgbToLab).at<cv::Vec3f>(0, 0);
  CHECK(cv::norm(black) < 1e-4);
}

TEST_CASE("colour twins agree with cv::cvtColor", "[imgproc]") {
  cv::Mat rgb = randomImage({64, 32}, 3, 5);
  cv::Mat cv_lab, cv_ycrcb;
  cv::cvtColor(rgb, cv_lab, cv::COLOR_RGB2Lab);
  CHECK(maxAbsDiff(ref::convertColor(rgb, ColorConversion::RgbToLab), cv_lab) <= 0.5);  // OpenCV splines its gamma curve
  cv::cvtColor(rgb, cv_ycrcb, cv::COLOR_RGB2YCrCb);
  std::vector<cv::Mat> ch;
  cv::split(cv_ycrcb, ch);
  std::swap(ch[1], ch[2]);  // OpenCV stores Y Cr Cb
  cv::Mat cv_ycbcr;
  cv::merge(ch, cv_ycbcr);
  CHECK(maxAbsDiff(ref::convertColor(rgb, ColorConversion::RgbToYCbCr), cv_ycbcr) <= 2e-3);
}

TEST_CASE("colour conversion keeps alpha and rejects 1- or 2-channel images", "[kernel][imgproc]") {
  auto& ctx = testContext();
  cv::Mat rgba(3, 3, CV_32FC4, cv::Scalar(0.2, 0.4, 0.6, 0.7));
  cv::Mat lab = convertColor(cl::DeviceImage::upload(ctx, rgba), ColorConversion::RgbToLab).download();
  CHECK(lab.at<cv::Vec4f>(1, 1)[3] == 0.7f);
  auto gray = cl::DeviceImage::upload(ctx, randomImage({3, 3}, 1, 1));
  CHECK_THROWS_AS(convertColor(gray, ColorConversion::RgbToLab), InvalidInput);
  CHECK_THROWS_AS(ref::convertColor(randomImage({3, 3}, 2, 1), ColorConversion::RgbToYCbCr), InvalidInput);
}

}  // namespace retex::test
