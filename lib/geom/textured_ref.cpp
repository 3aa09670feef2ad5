// C++ twin of kernels/geom/textured.cl: ref::rasterize, then per pixel the same float32
// bilinear lookup and shading as the kernel.
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "geom/raster_detail.h"
#include "geom/textured.h"

namespace retex::geom::ref {

cv::Mat renderTextured(const MeshCorners& mc, const Camera& camera, const cv::Mat& texture,
                       const TexturedOptions& options) {
  detail::checkTexturedInputs(mc.has_uvs, camera, texture, options);
  const cv::Mat tex = textureRgba(texture);
  const int w = camera.width, h = camera.height, tw = tex.cols, th = tex.rows;
  const RasterMaps m = rasterize(mc, camera);
  const detail::CameraF cf = detail::cameraF(camera);
  const auto& r = cf.r;
  const float* k = cf.k;
  const cv::Vec3f ld = options.light_direction;
  const float len0 = float(cv::norm(ld));
  const bool head = !(len0 > 0);
  const cv::Vec3f light = head ? cv::Vec3f(0, 0, 0) : cv::Vec3f(ld[0] / len0, ld[1] / len0, ld[2] / len0);
  cv::Mat out(h, w, CV_32FC4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      cv::Vec4f c = options.background;
      if (m.face.at<int>(y, x) >= 0) {
        const cv::Vec2f uv = m.uv.at<cv::Vec2f>(y, x);
        const float tu = uv[0] * float(tw) - 0.5f, tv = (1.0f - uv[1]) * float(th) - 0.5f;
        const float fx0 = std::floor(tu), fy0 = std::floor(tv);
        const float ax = tu - fx0, ay = tv - fy0;
        const int x0 = std::clamp(int(fx0), 0, tw - 1), x1 = std::clamp(int(fx0) + 1, 0, tw - 1);
        const int y0 = std::clamp(int(fy0), 0, th - 1), y1 = std::clamp(int(fy0) + 1, 0, th - 1);
        const cv::Vec4f t00 = tex.at<cv::Vec4f>(y0, x0), t10 = tex.at<cv::Vec4f>(y0, x1);
        const cv::Vec4f t01 = tex.at<cv::Vec4f>(y1, x0), t11 = tex.at<cv::Vec4f>(y1, x1);
        cv::Vec4f t;
        for (int ch = 0; ch < 4; ++ch) {
          const float top = t00[ch] + ax * (t10[ch] - t00[ch]), bot = t01[ch] + ax * (t11[ch] - t01[ch]);
          t[ch] = top + ay * (bot - top);
        }
        float f = 1.0f;
        if (options.shading == TexturedShading::light) {
          const float yn = (float(y) + 0.5f - k[3]) / k[1];
          const float xn = (float(x) + 0.5f - k[2] - cf.skew * yn) / k[0];
          const cv::Vec3f vc = camera.orthographic ? cv::Vec3f(0.0f, 0.0f, 1.0f) : cv::Vec3f(xn, yn, 1.0f);
          const cv::Vec3f v(r[0][0] * vc[0] + r[1][0] * vc[1] + r[2][0] * vc[2],
                            r[0][1] * vc[0] + r[1][1] * vc[1] + r[2][1] * vc[2],
                            r[0][2] * vc[0] + r[1][2] * vc[1] + r[2][2] * vc[2]);
          cv::Vec3f n = m.normal.at<cv::Vec3f>(y, x);
          if (n[0] * v[0] + n[1] * v[1] + n[2] * v[2] > 0.0f) n = -n;
          cv::Vec3f l = light;
          if (head) {
            const float len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            l = cv::Vec3f(-v[0] / len, -v[1] / len, -v[2] / len);
          }
          const float d = n[0] * l[0] + n[1] * l[1] + n[2] * l[2];
          f = options.ambient + (1.0f - options.ambient) * std::fmax(d, 0.0f);
        } else if (options.shading == TexturedShading::image) {
          f = options.shading_image.at<float>(y, x);
        }
        c = cv::Vec4f(t[0] * f, t[1] * f, t[2] * f, t[3]);
      }
      out.at<cv::Vec4f>(y, x) = c;
    }
  return out;
}

cv::Mat renderTextured(const io::Mesh& mesh, const Camera& camera, const cv::Mat& texture,
                       const TexturedOptions& options) {
  detail::checkTexturedInputs(mesh.has_uvs, camera, texture, options);
  return renderTextured(flattenCorners(mesh), camera, texture, options);
}

}  // namespace retex::geom::ref
