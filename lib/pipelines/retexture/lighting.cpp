#include "pipelines/retexture/lighting.h"

#include "cl/device_image.h"
#include "core/error.h"
#include "imgproc/color.h"

namespace retex::retexture {

cv::Mat transferLighting(cl::Context& ctx, const cv::Mat& image, const cv::Mat& textured, const cv::Mat& valid,
                         double m) {
  RETEX_CHECK_ARG(m >= 0 && m <= 1, "luminance_mix", "luminance mix must be in [0, 1], got {}", m);
  RETEX_CHECK(image.type() == CV_32FC3 && textured.type() == CV_32FC3 && image.size() == textured.size() &&
                  valid.type() == CV_8UC1 && valid.size() == image.size(),
              "transferLighting: image/textured CV_32FC3 and valid CV_8UC1 of one size required");
  const cv::Mat ycc_image = convertColor(cl::DeviceImage::upload(ctx, image), ColorConversion::RgbToYCbCr).download();
  const cv::Mat ycc_tex = convertColor(cl::DeviceImage::upload(ctx, textured), ColorConversion::RgbToYCbCr).download();
  cv::Mat mixed = ycc_image.clone();
  const float mf = float(m);
  for (int y = 0; y < image.rows; ++y) {
    const unsigned char* v = valid.ptr<unsigned char>(y);
    const cv::Vec3f* a = ycc_image.ptr<cv::Vec3f>(y);
    const cv::Vec3f* t = ycc_tex.ptr<cv::Vec3f>(y);
    cv::Vec3f* o = mixed.ptr<cv::Vec3f>(y);
    for (int x = 0; x < image.cols; ++x)
      if (v[x]) o[x] = cv::Vec3f((1 - mf) * t[x][0] + mf * a[x][0], t[x][1], t[x][2]);
  }
  cv::Mat out = convertColor(cl::DeviceImage::upload(ctx, mixed), ColorConversion::YCbCrToRgb).download();
  cv::max(out, 0.0, out);
  cv::min(out, 1.0, out);
  image.copyTo(out, ~valid);  // outside: the photo exactly (no round trip)
  return out;
}

}  // namespace retex::retexture
