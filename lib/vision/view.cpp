#include "vision/view.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "core/error.h"
#include "core/log.h"
#include "geom/raster.h"
#include "geom/views.h"
#include "io/mesh_io.h"

namespace retex::vision {

void ViewEstimationOptions::check() const {
  RETEX_CHECK_ARG(hog_size >= 32 && hog_size % 8 == 0 && hog_size <= 1024, "hog_size",
                  "hog_size must be a multiple of 8 in [32, 1024], got {}", hog_size);
  RETEX_CHECK_ARG(crop_margin >= 0 && crop_margin <= 2, "crop_margin", "crop_margin must be in [0, 2], got {}",
                  crop_margin);
  RETEX_CHECK_ARG(blur_sigma >= 0 && blur_sigma <= 50, "blur_sigma", "blur_sigma must be in [0, 50], got {}",
                  blur_sigma);
  RETEX_CHECK_ARG(edge_weight >= 0 && std::isfinite(edge_weight), "edge_weight", "edge_weight must be >= 0, got {}",
                  edge_weight);
  RETEX_CHECK_ARG(render_size >= 32 && render_size <= 4096, "render_size",
                  "render_size must be in [32, 4096], got {}", render_size);
  RETEX_CHECK_ARG(fov_degrees > 0 && fov_degrees < 170, "fov_degrees", "fov_degrees must be in (0, 170), got {}",
                  fov_degrees);
  RETEX_CHECK_ARG(std::isfinite(cv::norm(up)) && cv::norm(up) > 0, "up", "up must be a non-zero finite vector");
  RETEX_CHECK_ARG(refine_top >= 1 && refine_top <= geom::kViewCount, "refine_top",
                  "refine_top must be in [1, 60], got {}", refine_top);
  RETEX_CHECK_ARG(refine_rounds >= 0 && refine_rounds <= 20, "refine_rounds",
                  "refine_rounds must be in [0, 20], got {}", refine_rounds);
  RETEX_CHECK_ARG(refine_step_degrees > 0 && refine_step_degrees <= 45, "refine_step_degrees",
                  "refine_step_degrees must be in (0, 45], got {}", refine_step_degrees);
  RETEX_CHECK_ARG(fit_rounds >= 0 && fit_rounds <= 20, "fit_rounds", "fit_rounds must be in [0, 20], got {}",
                  fit_rounds);
}

namespace {

cv::Rect maskBounds(const cv::Mat& mask) {
  std::vector<cv::Point> pts;
  cv::findNonZero(mask, pts);
  if (pts.empty()) return {};
  return cv::boundingRect(pts);
}

// The square crop around `box` (grown by margin), resampled to size x size, float [0, 1].
cv::Mat normalizedCrop(const cv::Mat& image8, const cv::Rect& box, int size, double margin) {
  const double side = std::max(box.width, box.height) * (1.0 + margin);
  const double cx = box.x + box.width / 2.0, cy = box.y + box.height / 2.0;
  const double s = size / side;
  // dst = s * (src - (c - side/2)); pre-blur against aliasing when shrinking a lot.
  cv::Mat src;
  image8.convertTo(src, CV_32F, 1.0 / 255.0);
  if (s < 0.5) cv::GaussianBlur(src, src, cv::Size(), 0.5 / s);
  cv::Matx23d A(s, 0, -s * (cx - side / 2.0) - 0.5 + 0.5 * s, 0, s, -s * (cy - side / 2.0) - 0.5 + 0.5 * s);
  cv::Mat out;
  cv::warpAffine(src, out, A, cv::Size(size, size), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  return out;
}

std::vector<float> hogOf(const cv::Mat& image01, const ViewEstimationOptions& o) {
  cv::Mat img = image01;
  if (o.blur_sigma > 0) cv::GaussianBlur(img, img, cv::Size(), o.blur_sigma);
  double mx = 0;
  cv::minMaxLoc(img, nullptr, &mx);
  cv::Mat img8;
  img.convertTo(img8, CV_8U, mx > 0 ? 255.0 / mx : 0.0);
  cv::HOGDescriptor hog(cv::Size(o.hog_size, o.hog_size), cv::Size(16, 16), cv::Size(8, 8), cv::Size(8, 8), 9);
  std::vector<float> d;
  hog.compute(img8, d);
  return d;
}

cv::Mat outline(const cv::Mat& mask8) {
  cv::Mat grad;
  cv::morphologyEx(mask8, grad, cv::MORPH_GRADIENT, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  return grad;
}

ShapeDescriptor describe(const cv::Mat& mask8, const cv::Mat& edges8, const ViewEstimationOptions& o) {
  const cv::Rect box = maskBounds(mask8);
  RETEX_CHECK_INPUT(box.area() > 0, "mask", "mask is empty");
  ShapeDescriptor d;
  d.silhouette = hogOf(normalizedCrop(mask8, box, o.hog_size, o.crop_margin), o);
  d.edges = hogOf(normalizedCrop(edges8, box, o.hog_size, o.crop_margin), o);
  return d;
}

// Lambert mode: one HOG of the shaded (luminance) image, cropped by the mask's bounds.
ShapeDescriptor describeShaded(const cv::Mat& mask8, const cv::Mat& gray8, const ViewEstimationOptions& o) {
  const cv::Rect box = maskBounds(mask8);
  RETEX_CHECK_INPUT(box.area() > 0, "mask", "mask is empty");
  ShapeDescriptor d;
  d.silhouette = hogOf(normalizedCrop(gray8, box, o.hog_size, o.crop_margin), o);
  return d;
}

struct Render {
  cv::Mat coverage;  // CV_8UC1 255 where a face is
  cv::Mat normal;    // CV_32FC3
};

Render render(const geom::DeviceMesh& mesh, const geom::Camera& camera) {
  const geom::RasterMaps maps = geom::rasterize(mesh, camera).download();
  Render r;
  r.coverage = maps.face >= 0;
  r.normal = maps.normal;
  return r;
}

cv::Matx33d smallRotation(int axis, double degrees) {
  cv::Vec3d v(0, 0, 0);
  v[axis] = degrees * CV_PI / 180.0;
  cv::Matx33d R;
  cv::Rodrigues(v, R);
  return R;
}

// A camera looking at `center` with rotation R from distance d, the centre shown offset
// by (ox, oy) pixels from the principal point.
struct Pose {
  cv::Matx33d R;
  double d = 1, ox = 0, oy = 0;
};

geom::Camera poseCamera(const Pose& p, const cv::Vec3d& center, int width, int height, double fov_degrees) {
  geom::Camera c;
  c.width = width;
  c.height = height;
  const double f = (std::min(width, height) / 2.0) / std::tan(fov_degrees * CV_PI / 360.0);
  c.K = cv::Matx33d(f, 0, width / 2.0, 0, f, height / 2.0, 0, 0, 1);
  c.R = p.R;
  c.t = -(p.R * center) + cv::Vec3d(p.ox * p.d / f, p.oy * p.d / f, p.d);
  return c;
}

}  // namespace

ShapeDescriptor describePhoto(const cv::Mat& mask, const cv::Mat& photo, const ViewEstimationOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!mask.empty() && mask.type() == CV_8UC1, "mask", "mask must be a non-empty 8-bit single-channel image");
  cv::Mat m = mask != 0;
  cv::Mat edges = outline(m);
  if (!photo.empty()) {
    RETEX_CHECK_INPUT(photo.size() == mask.size() && photo.type() == CV_32FC3, "photo",
                      "photo must be RGB float of the mask's size");
    cv::Mat gray, gray8, canny, inner;
    cv::cvtColor(photo, gray, cv::COLOR_RGB2GRAY);
    gray.convertTo(gray8, CV_8U, 255.0);
    cv::GaussianBlur(gray8, gray8, cv::Size(), 1.0);
    cv::Canny(gray8, canny, 40, 100);
    cv::erode(m, inner, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
    canny.setTo(0, inner == 0);
    edges |= canny;
  }
  if (options.descriptor != ViewDescriptor::silhouette_edges) {
    RETEX_CHECK_INPUT(!photo.empty(), "photo", "the lambert view descriptors need the photo");
    cv::Mat gray, gray8;
    cv::cvtColor(photo, gray, cv::COLOR_RGB2GRAY);
    gray.convertTo(gray8, CV_8U, 255.0);
    gray8.setTo(0, m == 0);
    ShapeDescriptor d = describeShaded(m, gray8, options);
    if (options.descriptor == ViewDescriptor::lambert_edges) d.edges = describe(m, edges, options).edges;
    return d;
  }
  return describe(m, edges, options);
}

ShapeDescriptor describeRender(const cv::Mat& coverage, const cv::Mat& normal, const geom::Camera& camera,
                               const ViewEstimationOptions& options) {
  options.check();
  cv::Mat m = coverage != 0;
  ShapeDescriptor shaded;
  if (options.descriptor != ViewDescriptor::silhouette_edges) {
    RETEX_CHECK(!normal.empty(), "the lambert view descriptors need the render's normals");
    // Lambert shading under a headlight: the light at the camera, |n . v| per pixel.
    cv::Mat gray8(normal.size(), CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < normal.rows; ++y)
      for (int x = 0; x < normal.cols; ++x) {
        if (!m.at<uchar>(y, x)) continue;
        const cv::Vec3f n = normal.at<cv::Vec3f>(y, x);
        const cv::Vec3d ray = camera.unproject(x + 0.5, y + 0.5, 1.0) - camera.center();
        const cv::Vec3d v = camera.orthographic ? camera.forward() : ray / std::max(1e-12, cv::norm(ray));
        const double s = 0.15 + 0.85 * std::abs(n[0] * v[0] + n[1] * v[1] + n[2] * v[2]);
        gray8.at<uchar>(y, x) = cv::saturate_cast<uchar>(255.0 * s);
      }
    shaded = describeShaded(m, gray8, options);
    if (options.descriptor == ViewDescriptor::lambert) return shaded;
  }
  cv::Mat edges = outline(m);
  if (!normal.empty()) {
    // Normal shading under a light over the viewer's left shoulder, |n.l| (winding-independent).
    cv::Vec3d lc(-0.4, -0.6, -1.0);
    lc /= cv::norm(lc);
    const cv::Vec3d lw = camera.R.t() * lc;
    cv::Mat gray8(normal.size(), CV_8UC1);
    for (int y = 0; y < normal.rows; ++y)
      for (int x = 0; x < normal.cols; ++x) {
        const cv::Vec3f n = normal.at<cv::Vec3f>(y, x);
        const double s = 0.15 + 0.85 * std::abs(n[0] * lw[0] + n[1] * lw[1] + n[2] * lw[2]);
        gray8.at<uchar>(y, x) = m.at<uchar>(y, x) ? cv::saturate_cast<uchar>(255.0 * s) : 0;
      }
    cv::Mat canny, inner;
    cv::Canny(gray8, canny, 40, 100);
    cv::erode(m, inner, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
    canny.setTo(0, inner == 0);
    edges |= canny;
  }
  ShapeDescriptor d = describe(m, edges, options);
  if (options.descriptor == ViewDescriptor::lambert_edges) d.silhouette = std::move(shaded.silhouette);
  return d;
}

double descriptorDistance(const ShapeDescriptor& a, const ShapeDescriptor& b, const ViewEstimationOptions& options) {
  RETEX_CHECK(a.silhouette.size() == b.silhouette.size() && a.edges.size() == b.edges.size(),
              "descriptors of different HOG sizes");
  auto l2 = [](const std::vector<float>& p, const std::vector<float>& q) {
    double s = 0;
    for (size_t i = 0; i < p.size(); ++i) s += double(p[i] - q[i]) * (p[i] - q[i]);
    return std::sqrt(s);
  };
  return l2(a.silhouette, b.silhouette) + options.edge_weight * l2(a.edges, b.edges);
}

double rotationErrorDegrees(const geom::Camera& a, const geom::Camera& b) {
  const cv::Matx33d D = a.R * b.R.t();
  const double c = std::clamp((D(0, 0) + D(1, 1) + D(2, 2) - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / CV_PI;
}

double maskIou(const cv::Mat& a, const cv::Mat& b) {
  RETEX_CHECK(a.size() == b.size(), "maskIou: sizes differ");
  const double inter = cv::countNonZero((a != 0) & (b != 0));
  const double uni = cv::countNonZero((a != 0) | (b != 0));
  return uni > 0 ? inter / uni : 0.0;
}

// The camera of rotation start.R fitted to the photo's mask: distance and lateral offset from
// the mask's bounding box, then the local IoU search over scale and translation (fit_rounds).
geom::Camera fitPose(const geom::DeviceMesh& dm, const geom::BoundingSphere& sphere, const cv::Mat& mask, Pose start,
                     const ViewEstimationOptions& options) {
  // Fit distance and offset to the photo at a working resolution of at most 512 px.
  const int W = mask.cols, H = mask.rows;
  const double ws = std::min(1.0, 512.0 / std::max(W, H));
  const int w = std::max(8, int(std::lround(W * ws))), h = std::max(8, int(std::lround(H * ws)));
  cv::Mat target_small;
  cv::resize(mask != 0, target_small, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  target_small = target_small > 127;
  const cv::Rect pb = maskBounds(target_small);
  RETEX_CHECK_INPUT(pb.area() > 0, "mask", "mask is empty at the working resolution");
  Pose p = start;
  for (int it = 0; it < 4; ++it) {
    const cv::Mat cov = render(dm, poseCamera(p, sphere.center, w, h, options.fov_degrees)).coverage;
    const cv::Rect rb = maskBounds(cov);
    if (rb.area() == 0) {  // moved out of view: back to the centre
      p.ox = p.oy = 0;
      continue;
    }
    const double s = std::sqrt(double(pb.width) * pb.height / (double(rb.width) * rb.height));
    p.d /= s;
    const cv::Point2d pc(pb.x + pb.width / 2.0, pb.y + pb.height / 2.0), rc(rb.x + rb.width / 2.0, rb.y + rb.height / 2.0);
    // The sphere centre projects at principal point + (ox, oy) whatever d is.
    p.ox += pc.x - rc.x;
    p.oy += pc.y - rc.y;
  }
  auto iouOf = [&](const Pose& q) {
    return maskIou(render(dm, poseCamera(q, sphere.center, w, h, options.fov_degrees)).coverage, target_small);
  };
  double iou = iouOf(p);
  double ds = 0.03, dt = 0.02 * std::max(pb.width, pb.height);
  for (int round = 0; round < options.fit_rounds; ++round, ds /= 2, dt /= 2) {
    for (int param = 0; param < 3; ++param)
      for (double sign : {1.0, -1.0}) {
        Pose q = p;
        if (param == 0) q.d *= 1.0 + sign * ds;
        if (param == 1) q.ox += sign * dt;
        if (param == 2) q.oy += sign * dt;
        const double v = iouOf(q);
        if (v > iou) {
          iou = v;
          p = q;
          break;
        }
      }
  }
  p.ox /= ws;
  p.oy /= ws;
  return poseCamera(p, sphere.center, W, H, options.fov_degrees);
}

ViewEstimate estimateView(cl::Context& ctx, const io::Mesh& mesh, const cv::Mat& mask, const cv::Mat& photo,
                          const ViewEstimationOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!mask.empty() && mask.type() == CV_8UC1, "mask", "mask must be a non-empty 8-bit single-channel image");
  const ShapeDescriptor target = describePhoto(mask, photo, options);
  const geom::DeviceMesh dm = geom::DeviceMesh::upload(ctx, mesh);
  const geom::BoundingSphere sphere = geom::boundingSphere(mesh);

  geom::ViewOptions vo;
  vo.width = vo.height = options.render_size;
  vo.fov_degrees = options.fov_degrees;
  vo.up = options.up;
  const std::vector<geom::Camera> views = geom::viewCameras(mesh, vo);

  auto distanceOf = [&](const geom::Camera& cam) {
    const Render r = render(dm, cam);
    if (cv::countNonZero(r.coverage) == 0) return std::numeric_limits<double>::infinity();
    return descriptorDistance(target, describeRender(r.coverage, r.normal, cam, options), options);
  };

  ViewEstimate out;
  out.view_distances.resize(views.size());
  for (size_t k = 0; k < views.size(); ++k) out.view_distances[k] = distanceOf(views[k]);
  std::vector<int> order(views.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return out.view_distances[a] < out.view_distances[b]; });

  // Rotation refinement about the bounding-sphere centre (the view distance kept).
  const double view_d = cv::norm(views[0].center() - sphere.center);
  Pose best_pose;
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < options.refine_top; ++r) {
    const int k = order[r];
    Pose p{views[k].R, view_d, 0, 0};
    double cur = out.view_distances[k];
    double step = options.refine_step_degrees;
    for (int round = 0; round < options.refine_rounds; ++round, step /= 2)
      for (int axis = 0; axis < 3; ++axis)
        for (double sign : {1.0, -1.0}) {
          Pose q = p;
          q.R = smallRotation(axis, sign * step) * p.R;
          const double dq = distanceOf(poseCamera(q, sphere.center, options.render_size, options.render_size,
                                                  options.fov_degrees));
          if (dq < cur) {
            cur = dq;
            p = q;
            break;  // next axis
          }
        }
    if (cur < best) {
      best = cur;
      best_pose = p;
      out.view_index = k;
      out.view_distance = out.view_distances[k];
    }
  }
  out.distance = best;
  {
    geom::Camera a, b;
    a.R = best_pose.R;
    b.R = views[out.view_index].R;
    out.rotation_from_view_degrees = rotationErrorDegrees(a, b);
  }

  out.camera = fitPose(dm, sphere, mask, Pose{best_pose.R, view_d, 0, 0}, options);
  out.silhouette_iou = maskIou(render(dm, out.camera).coverage, mask != 0);
  retex::log().debug("view estimate: view {} distance {:.3f} -> {:.3f}, IoU {:.3f}", out.view_index,
                       out.view_distance, out.distance, out.silhouette_iou);
  return out;
}

RetrievalResult retrieveShape(cl::Context& ctx, const std::vector<fs::path>& meshes, const cv::Mat& mask,
                              const cv::Mat& photo, const ViewEstimationOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(!meshes.empty(), "collection", "no meshes to retrieve from");
  const ShapeDescriptor target = describePhoto(mask, photo, options);
  RetrievalResult out;
  geom::ViewOptions vo;
  vo.width = vo.height = options.render_size;
  vo.fov_degrees = options.fov_degrees;
  vo.up = options.up;
  for (const fs::path& path : meshes) {
    const io::Mesh mesh = io::readMesh(path);
    const geom::DeviceMesh dm = geom::DeviceMesh::upload(ctx, mesh);
    double best = std::numeric_limits<double>::infinity();
    int best_view = -1;
    const std::vector<geom::Camera> views = geom::viewCameras(mesh, vo);
    for (int k = 0; k < int(views.size()); ++k) {
      const Render r = render(dm, views[k]);
      if (cv::countNonZero(r.coverage) == 0) continue;
      const double d = descriptorDistance(target, describeRender(r.coverage, r.normal, views[k], options), options);
      if (d < best) {
        best = d;
        best_view = k;
      }
    }
    out.meshes.push_back(path);
    out.distances.push_back(best);
    out.best_views.push_back(best_view);
  }
  out.best = int(std::min_element(out.distances.begin(), out.distances.end()) - out.distances.begin());
  return out;
}

std::vector<fs::path> collectionMeshes(const fs::path& folder) {
  RETEX_CHECK_INPUT(fs::is_directory(folder), folder.string(), "collection folder does not exist");
  std::vector<fs::path> meshes;
  for (const auto& e : fs::directory_iterator(folder)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".obj" || ext == ".ply" || ext == ".off") meshes.push_back(e.path());
  }
  RETEX_CHECK_INPUT(!meshes.empty(), folder.string(), "collection folder holds no .obj/.ply/.off mesh");
  std::sort(meshes.begin(), meshes.end());
  return meshes;
}

RetrievalResult retrieveShapeFromFolder(cl::Context& ctx, const fs::path& folder, const cv::Mat& mask,
                                        const cv::Mat& photo, const ViewEstimationOptions& options) {
  return retrieveShape(ctx, collectionMeshes(folder), mask, photo, options);
}

}  // namespace retex::vision
