#include "pipelines/retexture/uv_field.h"

#include <cmath>
#include <vector>

#include "core/error.h"
#include "io/exr.h"

namespace retex::retexture {

void saveUvField(const std::string& path, const cv::Mat& field) {
  RETEX_CHECK(field.type() == CV_32FC2, "saveUvField: field must be CV_32FC2");
  io::writeExr(path, field, {"u", "v"});
}

cv::Mat loadUvField(const std::string& path, cv::Size size, const std::string& subject) {
  const io::ExrImage exr = io::readExr(path);
  RETEX_CHECK_INPUT(exr.channelIndex("u") >= 0 && exr.channelIndex("v") >= 0, subject,
                    "UV field needs channels u and v");
  RETEX_CHECK_INPUT(exr.width() == size.width && exr.height() == size.height, subject,
                    "UV field is {}x{} but the image is {}x{}", exr.width(), exr.height(), size.width, size.height);
  cv::Mat field;
  cv::merge(std::vector<cv::Mat>{exr.channel("u"), exr.channel("v")}, field);
  int finite = 0;
  for (int y = 0; y < field.rows; ++y)
    for (int x = 0; x < field.cols; ++x) {
      cv::Vec2f& p = field.at<cv::Vec2f>(y, x);
      if (std::isfinite(p[0]) && std::isfinite(p[1]))
        ++finite;
      else
        p = cv::Vec2f(NAN, NAN);
    }
  RETEX_CHECK_INPUT(finite > 0, subject, "UV field has no finite pixel");
  return field;
}

cv::Mat sampleTexture(const cv::Mat& texture, const cv::Mat& field, double scale, cv::Mat* valid) {
  RETEX_CHECK(texture.type() == CV_32FC3 && !texture.empty(), "sampleTexture: texture must be CV_32FC3");
  RETEX_CHECK(field.type() == CV_32FC2, "sampleTexture: field must be CV_32FC2");
  RETEX_CHECK_ARG(scale > 0 && std::isfinite(scale), "texture_scale", "texture scale must be > 0, got {}", scale);
  const int tw = texture.cols, th = texture.rows;
  cv::Mat out(field.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  cv::Mat ok(field.size(), CV_8UC1, cv::Scalar(0));
  const float inv = float(1.0 / scale);
  auto wrap = [](int i, int n) { return ((i % n) + n) % n; };
  cv::parallel_for_(cv::Range(0, field.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const cv::Vec2f* f = field.ptr<cv::Vec2f>(y);
      cv::Vec3f* o = out.ptr<cv::Vec3f>(y);
      unsigned char* k = ok.ptr<unsigned char>(y);
      for (int x = 0; x < field.cols; ++x) {
        if (!std::isfinite(f[x][0]) || !std::isfinite(f[x][1])) continue;
        const float u = f[x][0] * inv, v = f[x][1] * inv;
        const float fu = std::floor(u), fv = std::floor(v);
        const float a = u - fu, b = v - fv;
        // Wrap the integer part in double range first (huge coordinates stay finite ints).
        const int u0 = wrap(int(std::fmod(double(fu), double(tw))), tw), v0 = wrap(int(std::fmod(double(fv), double(th))), th);
        const int u1 = (u0 + 1) % tw, v1 = (v0 + 1) % th;
        const cv::Vec3f* r0 = texture.ptr<cv::Vec3f>(v0);
        const cv::Vec3f* r1 = texture.ptr<cv::Vec3f>(v1);
        o[x] = (1 - b) * ((1 - a) * r0[u0] + a * r0[u1]) + b * ((1 - a) * r1[u0] + a * r1[u1]);
        k[x] = 255;
      }
    }
  });
  if (valid) *valid = ok;
  return out;
}

double fieldCoverage(const cv::Mat& field, const cv::Mat& roi) {
  int inside = 0, covered = 0;
  for (int y = 0; y < roi.rows; ++y)
    for (int x = 0; x < roi.cols; ++x) {
      if (!roi.at<unsigned char>(y, x)) continue;
      ++inside;
      const cv::Vec2f p = field.at<cv::Vec2f>(y, x);
      if (std::isfinite(p[0]) && std::isfinite(p[1])) ++covered;
    }
  return inside ? double(covered) / inside : 0.0;
}

}  // namespace retex::retexture
