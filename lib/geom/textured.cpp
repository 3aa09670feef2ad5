#include "geom/textured.h"

#include <cmath>

#include "cl/buffer.h"
#include "core/error.h"
#include "geom/raster_detail.h"

namespace retex::geom {

void TexturedOptions::check() const {
  RETEX_CHECK_ARG(ambient >= 0 && ambient <= 1, "ambient", "ambient must be in [0, 1], got {}", ambient);
  const float len = float(cv::norm(light_direction));
  RETEX_CHECK_ARG(std::isfinite(len), "light_direction", "light_direction must be finite");
  for (int c = 0; c < 4; ++c)
    RETEX_CHECK_ARG(std::isfinite(background[c]), "background", "background must be finite");
  if (shading == TexturedShading::image)
    RETEX_CHECK_ARG(!shading_image.empty() && shading_image.type() == CV_32FC1, "shading_image",
                    "shading `image` needs a CV_32FC1 shading_image");
}

cv::Mat textureRgba(const cv::Mat& texture) {
  RETEX_CHECK_INPUT(!texture.empty(), "texture", "texture is empty");
  const int n = texture.channels(), d = texture.depth();
  RETEX_CHECK_INPUT((n == 1 || n == 3 || n == 4) && (d == CV_8U || d == CV_16U || d == CV_32F), "texture",
                    "texture must have 1, 3 or 4 channels of 8U, 16U or 32F");
  const cv::Mat f = cl::toFloatMat(texture);
  cv::Mat out(f.size(), CV_32FC4);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      const float* p = f.ptr<float>(y) + size_t(x) * n;
      out.at<cv::Vec4f>(y, x) = n == 1   ? cv::Vec4f(p[0], p[0], p[0], 1)
                                : n == 3 ? cv::Vec4f(p[0], p[1], p[2], 1)
                                         : cv::Vec4f(p[0], p[1], p[2], p[3]);
    }
  return out;
}

namespace detail {
void checkTexturedInputs(bool has_uvs, const Camera& camera, const cv::Mat& texture, const TexturedOptions& options) {
  options.check();
  camera.check();
  RETEX_CHECK_INPUT(has_uvs, "mesh", "mesh has no UVs: it cannot be textured");
  RETEX_CHECK_INPUT(!texture.empty(), "texture", "texture is empty");
  if (options.shading == TexturedShading::image)
    RETEX_CHECK_ARG(options.shading_image.cols == camera.width && options.shading_image.rows == camera.height,
                    "shading_image", "shading_image is {}x{}, the camera {}x{}", options.shading_image.cols,
                    options.shading_image.rows, camera.width, camera.height);
}
}  // namespace detail

cv::Mat renderTextured(cl::Context& ctx, const DeviceMesh& mesh, const Camera& camera, const cv::Mat& texture,
                       const TexturedOptions& options) {
  detail::checkTexturedInputs(mesh.has_uvs, camera, texture, options);
  const cv::Mat rgba = textureRgba(texture);
  const int w = camera.width, h = camera.height;
  const size_t npix = size_t(w) * h;
  const DeviceRaster r = rasterize(mesh, camera);
  cl::Buffer tex(ctx, rgba.total() * 4 * sizeof(float), CL_MEM_READ_ONLY);
  tex.write(rgba.ptr(), tex.bytes());
  cl::Buffer shade(ctx, options.shading == TexturedShading::image ? npix * sizeof(float) : sizeof(float));
  if (options.shading == TexturedShading::image) {
    const cv::Mat s = options.shading_image.isContinuous() ? options.shading_image : options.shading_image.clone();
    shade.write(s.ptr(), npix * sizeof(float));
  }
  cl::Buffer out(ctx, npix * 4 * sizeof(float));
  const detail::CameraF f = detail::cameraF(camera);
  auto v4 = [](float a, float b, float c, float d) { return cl_float4{{a, b, c, d}}; };
  const cv::Vec3f ld = options.light_direction;
  const float len = float(cv::norm(ld));
  const bool head = !(len > 0);
  const cl_float4 light = head ? v4(0, 0, 0, 1) : v4(ld[0] / len, ld[1] / len, ld[2] / len, 0);
  const cl_int mode = options.shading == TexturedShading::none ? 0 : options.shading == TexturedShading::light ? 1 : 2;
  const cv::Vec4f bg = options.background;
  auto k = ctx.kernel("geom/textured", "textured_shade", {{"ORTHO", camera.orthographic ? "1" : "0"}});
  ctx.run(k, {size_t(w), size_t(h)}, w, h, v4(f.r[0][0], f.r[0][1], f.r[0][2], f.r[0][3]),
          v4(f.r[1][0], f.r[1][1], f.r[1][2], f.r[1][3]), v4(f.r[2][0], f.r[2][1], f.r[2][2], f.r[2][3]),
          v4(f.k[0], f.k[1], f.k[2], f.k[3]), f.skew, r.face, r.uv, r.normal, tex, rgba.cols, rgba.rows, mode, light,
          options.ambient, shade, v4(bg[0], bg[1], bg[2], bg[3]), out);
  cv::Mat img(h, w, CV_32FC4);
  out.read(img.ptr(), npix * 4 * sizeof(float));
  return img;
}

cv::Mat renderTextured(cl::Context& ctx, const io::Mesh& mesh, const Camera& camera, const cv::Mat& texture,
                       const TexturedOptions& options) {
  detail::checkTexturedInputs(mesh.has_uvs, camera, texture, options);
  return renderTextured(ctx, DeviceMesh::upload(ctx, mesh), camera, texture, options);
}

std::vector<Camera> turntableCameras(const io::Mesh& mesh, int frames, double elevation_degrees,
                                     const ViewOptions& options) {
  options.check();
  RETEX_CHECK_ARG(frames >= 1, "frames", "a turntable needs at least one frame, got {}", frames);
  RETEX_CHECK_ARG(std::abs(elevation_degrees) < 89, "elevation_degrees", "elevation must be within (-89, 89), got {}",
                  elevation_degrees);
  const BoundingSphere s = boundingSphere(mesh);
  const cv::Vec3d up = cv::normalize(options.up);
  cv::Vec3d front = cv::Vec3d(0, 0, 1) - up[2] * up;
  if (cv::norm(front) < 1e-6) front = cv::Vec3d(1, 0, 0) - up[0] * up;
  front = cv::normalize(front);
  const cv::Vec3d side = up.cross(front);
  const double r = s.radius * (1 + options.margin), half_side = std::min(options.width, options.height) / 2.0;
  const double el = elevation_degrees * CV_PI / 180;
  std::vector<Camera> cams;
  for (int i = 0; i < frames; ++i) {
    const double a = 2 * CV_PI * i / frames;
    const cv::Vec3d dir = std::cos(el) * (std::cos(a) * front + std::sin(a) * side) + std::sin(el) * up;
    double f, dist;
    if (options.orthographic) {
      f = half_side / r;
      dist = 2 * r;
    } else {
      const double half = options.fov_degrees * CV_PI / 360.0;
      f = half_side / std::tan(half);
      dist = r / std::sin(half);
    }
    Camera c = lookAt(s.center + dist * dir, s.center, up);
    c.width = options.width;
    c.height = options.height;
    c.orthographic = options.orthographic;
    c.K = cv::Matx33d(f, 0, options.width / 2.0, 0, f, options.height / 2.0, 0, 0, 1);
    cams.push_back(c);
  }
  return cams;
}

}  // namespace retex::geom
