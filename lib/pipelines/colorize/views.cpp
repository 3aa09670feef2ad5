#include "pipelines/colorize/views.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/log.h"
#include "geom/views.h"

namespace retex::colorize {

void ViewSynthesisOptions::check() const {
  RETEX_CHECK_ARG(synthesis_size >= 64 && synthesis_size <= 4096, "synthesis_size",
                  "synthesis_size must be in [64, 4096], got {}", synthesis_size);
  RETEX_CHECK_ARG(fov_degrees > 0 && fov_degrees < 170, "fov_degrees", "fov_degrees must be in (0, 170), got {}", fov_degrees);
  RETEX_CHECK_ARG(margin >= 0 && margin <= 2, "margin", "margin must be in [0, 2], got {}", margin);
  RETEX_CHECK_ARG(known_cos >= 0 && known_cos <= 1, "known_cos", "known_cos must be in [0, 1], got {}", known_cos);
  RETEX_CHECK_ARG(source_erode >= 0 && source_erode <= 16, "source_erode", "source_erode must be in [0, 16], got {}",
                  source_erode);
  RETEX_CHECK_ARG(source_keep >= 0 && source_keep <= 1, "source_keep", "source_keep must be in [0, 1], got {}", source_keep);
  RETEX_CHECK_ARG(photo_margin >= 0 && photo_margin <= 16, "photo_margin", "photo_margin must be in [0, 16], got {}",
                  photo_margin);
  RETEX_CHECK_ARG(min_known_pixels >= 0, "min_known_pixels", "min_known_pixels must be >= 0, got {}", min_known_pixels);
  optimize.check();
  inpaint.check();
}

namespace {

cv::Vec3d rotateAbout(const cv::Vec3d& v, const cv::Vec3d& axis, double deg) {
  const double a = deg * CV_PI / 180.0, c = std::cos(a), s = std::sin(a);
  return v * c + axis.cross(v) * s + axis * (axis.dot(v)) * (1 - c);
}

// A camera at centre + dir * distance looking at the centre.
geom::Camera framed(const geom::BoundingSphere& sphere, const cv::Vec3d& dir, const cv::Vec3d& up, int size, double fov,
                    double margin) {
  const double dist = sphere.radius * (1 + margin) / std::sin(fov * CV_PI / 360.0);
  cv::Vec3d u = up;
  if (std::abs(dir.dot(up)) > 0.999 * cv::norm(dir) * cv::norm(up)) {
    // Looking along up: the screen's up is the horizontal axis least aligned with up.
    const cv::Vec3d axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    int best = 0;
    for (int k = 1; k < 3; ++k)
      if (std::abs(axes[k].dot(up)) < std::abs(axes[best].dot(up))) best = k;
    u = axes[best];
  }
  geom::Camera c = geom::lookAt(sphere.center + dir * dist, sphere.center, u);
  const double f = (size / 2.0) / std::tan(fov * CV_PI / 360.0);
  c.width = c.height = size;
  c.K = cv::Matx33d(f, 0, size / 2.0, 0, f, size / 2.0, 0, 0, 1);
  return c;
}

cv::Mat labelGuide(const geom::RasterMaps& maps, const std::vector<int>& segment_region, int K) {
  cv::Mat g(maps.part.size(), CV_32SC1, cv::Scalar(K));
  for (int y = 0; y < g.rows; ++y)
    for (int x = 0; x < g.cols; ++x) {
      const int p = maps.part.at<int>(y, x);
      if (p >= 0) g.at<int>(y, x) = p < int(segment_region.size()) ? segment_region[size_t(p)] : 0;
    }
  return g;
}

// The guide with background pixels (label K) within `band` px (chessboard distance; < 0: all
// of them) of the object given the label of their nearest object pixel (multi-source BFS,
// 4-neighbours). A target patch over a thin part then asks for that part's region on all of
// its pixels, not for a mostly-background pattern that only the source's background (or its
// eroded rim, label K) has.
cv::Mat fillBackgroundLabels(const cv::Mat& guide, int K, int band) {
  cv::Mat out = guide.clone();
  cv::Mat dist(guide.size(), CV_32SC1, cv::Scalar(-1));
  std::vector<cv::Point> queue;
  for (int y = 0; y < guide.rows; ++y)
    for (int x = 0; x < guide.cols; ++x)
      if (guide.at<int>(y, x) != K) dist.at<int>(y, x) = 0, queue.emplace_back(x, y);
  for (size_t i = 0; i < queue.size(); ++i) {
    const cv::Point p = queue[i];
    const int d = dist.at<int>(p);
    if (band >= 0 && d >= band) continue;
    for (const cv::Point off : {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
      const cv::Point q = p + off;
      if (q.x < 0 || q.y < 0 || q.x >= guide.cols || q.y >= guide.rows || dist.at<int>(q) >= 0) continue;
      dist.at<int>(q) = d + 1;
      out.at<int>(q) = out.at<int>(p);
      queue.push_back(q);
    }
  }
  return out;
}

cv::Mat toFloat(const cv::Mat& labels) {
  cv::Mat f;
  labels.convertTo(f, CV_32F);
  return f;
}

cv::Vec3f bilinear(const cv::Mat& img, double x, double y) {
  x = std::clamp(x - 0.5, 0.0, double(img.cols - 1));
  y = std::clamp(y - 0.5, 0.0, double(img.rows - 1));
  const int x0 = int(x), y0 = int(y), x1 = std::min(x0 + 1, img.cols - 1), y1 = std::min(y0 + 1, img.rows - 1);
  const float fx = float(x - x0), fy = float(y - y0);
  return (img.at<cv::Vec3f>(y0, x0) * (1 - fx) + img.at<cv::Vec3f>(y0, x1) * fx) * (1 - fy) +
         (img.at<cv::Vec3f>(y1, x0) * (1 - fx) + img.at<cv::Vec3f>(y1, x1) * fx) * fy;
}

}  // namespace

cv::Mat photoKnownMask(const cv::Mat& regions, const cv::Mat& segment_map, const std::vector<int>& segment_region,
                       int margin) {
  RETEX_CHECK_INPUT(regions.type() == CV_32SC1 && segment_map.type() == CV_32SC1 && regions.size() == segment_map.size(), "mask",
                    "region labels and segment map must be int32 of one size");
  RETEX_CHECK_ARG(margin >= 0, "photo_margin", "photo_margin must be >= 0, got {}", margin);
  // Per pixel its agreed region (image region == its segment's matched region), else -1.
  cv::Mat agreed(regions.size(), CV_32SC1, cv::Scalar(-1));
  int K = 0;
  for (int y = 0; y < regions.rows; ++y)
    for (int x = 0; x < regions.cols; ++x) {
      const int l = regions.at<int>(y, x), s = segment_map.at<int>(y, x);
      if (l < 0 || s < 0 || s >= int(segment_region.size()) || segment_region[size_t(s)] != l) continue;
      agreed.at<int>(y, x) = l;
      K = std::max(K, l + 1);
    }
  cv::Mat out(regions.size(), CV_8UC1, cv::Scalar(0));
  for (int l = 0; l < K; ++l) {
    cv::Mat m = agreed == l;
    if (margin > 0) cv::erode(m, m, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}), {-1, -1}, margin, cv::BORDER_CONSTANT, 0);
    out |= m;
  }
  return out;
}

cv::Mat absorbUnclaimedRegions(const cv::Mat& regions, const cv::Mat& segment_map, const std::vector<int>& segment_region) {
  RETEX_CHECK_INPUT(regions.type() == CV_32SC1 && segment_map.type() == CV_32SC1 && regions.size() == segment_map.size(), "mask",
                    "region labels and segment map must be int32 of one size");
  std::vector<char> claimed;
  for (const int r : segment_region)
    if (r >= 0) {
      if (size_t(r) >= claimed.size()) claimed.resize(size_t(r) + 1, 0);
      claimed[size_t(r)] = 1;
    }
  cv::Mat out = regions.clone();
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const int l = out.at<int>(y, x), s = segment_map.at<int>(y, x);
      if (l < 0 || (size_t(l) < claimed.size() && claimed[size_t(l)])) continue;
      if (s >= 0 && s < int(segment_region.size()) && segment_region[size_t(s)] >= 0) out.at<int>(y, x) = segment_region[size_t(s)];
    }
  return out;
}

cv::Mat erodeSourceLabels(const cv::Mat& labels, int K, int erode, double keep) {
  cv::Mat out = labels.clone();
  if (erode <= 0) return out;
  // Chessboard distance of every object pixel to the background (label K).
  cv::Mat obj = labels != K, dist;
  cv::distanceTransform(obj, dist, cv::DIST_C, 3, CV_32F);
  for (int l = 0; l < K; ++l) {
    const cv::Mat region = labels == l;
    const int n = cv::countNonZero(region);
    if (n == 0) continue;
    int e = erode;
    // A pixel at distance d is kept by erosion e when d > e.
    while (e > 0 && cv::countNonZero(region & (dist > float(e))) < keep * n) --e;
    if (e > 0) out.setTo(K, region & (dist <= float(e)));
  }
  return out;
}

std::vector<geom::Camera> colorizationCameras(const io::Mesh& mesh, const geom::Camera& estimated, const cv::Vec3d& up_in,
                                              const ViewSynthesisOptions& o) {
  o.check();
  const geom::BoundingSphere sphere = geom::boundingSphere(mesh);
  const cv::Vec3d up = up_in / cv::norm(up_in);
  cv::Vec3d d = estimated.center() - sphere.center;
  if (cv::norm(d) < 1e-12) d = -estimated.forward();
  d /= cv::norm(d);
  const int S = o.synthesis_size;
  std::vector<geom::Camera> cams;
  cams.push_back(framed(sphere, d, up, S, o.fov_degrees, o.margin));
  cams.push_back(framed(sphere, rotateAbout(d, up, 180), up, S, o.fov_degrees, o.margin));
  cams.push_back(framed(sphere, up, up, S, o.fov_degrees, o.margin));
  cams.push_back(framed(sphere, -up, up, S, o.fov_degrees, o.margin));
  cv::Vec3d h = d - up * up.dot(d);  // horizontal part of the view direction
  if (cv::norm(h) < 1e-6) h = std::abs(up[0]) < 0.9 ? up.cross(cv::Vec3d(1, 0, 0)) : up.cross(cv::Vec3d(0, 1, 0));
  h /= cv::norm(h);
  cams.push_back(framed(sphere, rotateAbout(h, up, 90), up, S, o.fov_degrees, o.margin));
  cams.push_back(framed(sphere, rotateAbout(h, up, -90), up, S, o.fov_degrees, o.margin));
  return cams;
}

std::vector<SynthesizedView> synthesizeViews(cl::Context& ctx, const io::Mesh& mesh, const geom::Camera& estimated,
                                             const cv::Vec3d& up, const cv::Mat& reflectance, const cv::Mat& regions,
                                             int K, const std::vector<int>& segment_region,
                                             const ViewSynthesisOptions& o, std::uint64_t seed, const cv::Mat& photo_known) {
  o.check();
  RETEX_CHECK_INPUT(!reflectance.empty() && reflectance.type() == CV_32FC3, "image", "reflectance must be RGB float");
  RETEX_CHECK_INPUT(regions.type() == CV_32SC1 && regions.size() == reflectance.size(), "mask",
                    "region labels must be int32 of the image's size");
  RETEX_CHECK_INPUT(photo_known.empty() || (photo_known.type() == CV_8UC1 && photo_known.size() == regions.size()), "mask",
                    "the photo-known mask must be 8-bit of the image's size");
  static const char* names[6] = {"estimated", "back", "top", "bottom", "left", "right"};
  const std::vector<geom::Camera> cams = colorizationCameras(mesh, estimated, up, o);
  const geom::DeviceMesh dm = geom::DeviceMesh::upload(ctx, mesh);
  std::vector<SynthesizedView> views;
  const int count = o.extra_views ? 6 : 2;
  for (int v = 0; v < count; ++v) {
    SynthesizedView sv;
    sv.name = names[v];
    sv.camera = cams[size_t(v)];
    sv.maps = geom::rasterize(dm, sv.camera).download();
    sv.guide = labelGuide(sv.maps, segment_region, K);
    views.push_back(std::move(sv));
  }
  // The source: the photo's reflectance around the object at the estimated view's scale.
  std::vector<cv::Point> pts;
  cv::findNonZero(regions >= 0, pts);
  RETEX_CHECK_INPUT(!pts.empty(), "mask", "the photo has no object pixels");
  std::vector<cv::Point> rpts;
  cv::findNonZero(views[0].maps.face >= 0, rpts);
  RETEX_CHECK_INPUT(!rpts.empty(), "mesh", "the mesh is not visible in the estimated view");
  const cv::Rect pbox = cv::boundingRect(pts), rbox = cv::boundingRect(rpts);
  const double scale = std::hypot(rbox.width, rbox.height) / std::hypot(pbox.width, pbox.height);
  const int grow = int(std::ceil(0.05 * std::max(pbox.width, pbox.height)));
  const cv::Rect crop = cv::Rect(pbox.x - grow, pbox.y - grow, pbox.width + 2 * grow, pbox.height + 2 * grow) &
                        cv::Rect(0, 0, reflectance.cols, reflectance.rows);
  const int pmin = std::max(o.optimize.patch_size, o.inpaint.patch_size) + 1;
  // The guides reach the synthesis as k / K (labels scaled to [0, 1]): two labels one apart
  // differ by 1/K², so the weights (per one-label step, views.h) are multiplied by K².
  OptimizeOptions optimize = o.optimize;
  InpaintOptions inpaint_options = o.inpaint;
  if (o.optimize.guide_weight > 0) optimize.guide_weight = o.optimize.guide_weight * float(K) * float(K);
  if (o.inpaint.guide_weight > 0) inpaint_options.guide_weight = o.inpaint.guide_weight * float(K) * float(K);
  if (o.periodic) inpaint_options.periodic_start = true;
  const cv::Size ssize(std::max(pmin, int(std::lround(crop.width * scale))), std::max(pmin, int(std::lround(crop.height * scale))));
  cv::Mat source, slabels;
  cv::resize(reflectance(crop), source, ssize, 0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::resize(regions(crop), slabels, ssize, 0, 0, cv::INTER_NEAREST);
  slabels.setTo(K, slabels < 0);
  slabels = erodeSourceLabels(slabels, K, o.source_erode, o.source_keep);
  const cv::Mat sguide = toFloat(slabels);
  // Photo px -> source px.
  const double sx = double(ssize.width) / crop.width, sy = double(ssize.height) / crop.height;
  const double radius = geom::boundingSphere(mesh).radius;

  // A view synthesized whole from the photo by guided texture optimization; `trusted` where
  // the match lies on a source pixel of the target's label.
  auto synthesizeWhole = [&](SynthesizedView& sv, std::uint64_t s, cv::Mat& trusted, NnfMat* field) {
    const OptimizeResult r =
        synthesizeTexture(ctx, source, sv.maps.part.size(), optimize, s, sguide, toFloat(fillBackgroundLabels(sv.guide, K, -1)));
    trusted = cv::Mat(sv.guide.size(), CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < sv.guide.rows; ++y)
      for (int x = 0; x < sv.guide.cols; ++x) {
        const cv::Vec2i m = r.nnf.match.at<cv::Vec2i>(y, x);
        const int ml = m[0] >= 0 ? slabels.at<int>(m[1], m[0]) : -1;
        if (ml == sv.guide.at<int>(y, x)) trusted.at<uchar>(y, x) = 255;
      }
    if (field) *field = r.nnf;
    return r.image;
  };
  // The object pixels of `sv` not in sv.known (the background is known) completed: guided
  // completion from the view's own known pixels, or — when a hole region has fewer than
  // min_known_pixels known pixels of its label — the view synthesized whole from the photo
  // (the known pixels stay). Sets sv.trusted: known pixels (and the background) and completed
  // pixels whose match carries their label.
  auto complete = [&](SynthesizedView& sv, std::uint64_t s) {
    const cv::Mat hole = sv.known == 0;
    sv.trusted = (sv.maps.face >= 0);
    if (cv::countNonZero(hole) == 0) return;
    // The background next to the object (within a patch side) joins the hole with its nearest
    // object label (fillBackgroundLabels): it is no source then, and a hole patch over a thin
    // part asks for its region on every pixel; the background beyond stays known, label K.
    const int band = std::max(o.inpaint.patch_size, o.optimize.patch_size);
    const cv::Mat filled = fillBackgroundLabels(sv.guide, K, band);
    const cv::Mat work_hole = hole | ((sv.maps.face < 0) & (filled != K));
    std::vector<int> known_count(size_t(K + 1), 0), hole_count(size_t(K + 1), 0);
    for (int y = 0; y < sv.guide.rows; ++y)
      for (int x = 0; x < sv.guide.cols; ++x) {
        const int l = std::clamp(sv.guide.at<int>(y, x), 0, K);
        (hole.at<uchar>(y, x) ? hole_count : known_count)[size_t(l)]++;
      }
    bool self = true;
    for (int l = 0; l < K; ++l)
      if (hole_count[size_t(l)] > 0 && known_count[size_t(l)] < o.min_known_pixels) self = false;
    NnfMat field;
    cv::Mat whole_trusted;
    if (self) {
      InpaintGuides guides;
      guides.target = toFloat(filled) / std::max(1, K);  // scaled k / K as synthesizeTexture scales a label map
      const InpaintResult r = inpaint(ctx, sv.image, work_hole, inpaint_options, s, {}, guides);
      r.image.copyTo(sv.image, hole);
      field = r.nnf;
    } else {
      synthesizeWhole(sv, s, whole_trusted, &field).copyTo(sv.image, hole);
    }
    for (int y = 0; y < sv.guide.rows; ++y)
      for (int x = 0; x < sv.guide.cols; ++x) {
        if (!hole.at<uchar>(y, x) || sv.maps.face.at<int>(y, x) < 0) continue;
        const cv::Vec2i m = field.match.at<cv::Vec2i>(y, x);
        const int ml = m[0] < 0 ? -1 : self ? sv.guide.at<int>(m[1], m[0]) : slabels.at<int>(m[1], m[0]);
        if (ml != sv.guide.at<int>(y, x)) sv.trusted.at<uchar>(y, x) = 0;
      }
    retex::log().debug("colorize view {}: {} hole px, {}", sv.name, cv::countNonZero(hole), self ? "self" : "from the photo");
  };
  auto objectShare = [](const SynthesizedView& sv) {
    const int object = cv::countNonZero(sv.maps.face >= 0);
    return object ? double(cv::countNonZero(sv.trusted & (sv.maps.face >= 0))) / double(object) : 1.0;
  };

  // Estimated view: the photo's own reflectance where the photo sees the surface and agrees
  // (photo_known), completed elsewhere; else (or when the photo gives no pixel) synthesized whole.
  {
    SynthesizedView& sv = views[0];
    bool done = false;
    if (o.photo_known && !photo_known.empty() && cv::countNonZero(photo_known) > 0) {
      const geom::RasterMaps pmaps = geom::rasterize(dm, estimated).download();
      sv.image = cv::Mat(sv.camera.height, sv.camera.width, CV_32FC3, cv::Scalar(0, 0, 0));
      sv.known = cv::Mat(sv.camera.height, sv.camera.width, CV_8UC1, cv::Scalar(0));
      long known_object = 0;
      for (int y = 0; y < sv.camera.height; ++y)
        for (int x = 0; x < sv.camera.width; ++x) {
          if (sv.maps.face.at<int>(y, x) < 0) {
            sv.known.at<uchar>(y, x) = 255;
            continue;
          }
          const cv::Vec3d P = sv.camera.unproject(x + 0.5, y + 0.5, sv.maps.depth.at<float>(y, x));
          const cv::Vec3d q = estimated.project(P);
          if (!(q[2] > 0) || q[0] < 0 || q[1] < 0 || q[0] >= estimated.width || q[1] >= estimated.height) continue;
          const int qx = int(q[0]), qy = int(q[1]);
          if (!photo_known.at<uchar>(qy, qx)) continue;
          if (pmaps.face.at<int>(qy, qx) != sv.maps.face.at<int>(y, x) &&
              std::abs(pmaps.depth.at<float>(qy, qx) - q[2]) > 0.01 * radius)
            continue;
          sv.image.at<cv::Vec3f>(y, x) = bilinear(source, (q[0] - crop.x) * sx, (q[1] - crop.y) * sy);
          sv.known.at<uchar>(y, x) = 255;
          ++known_object;
        }
      if (known_object > 0) {
        complete(sv, seed);
        sv.guide_fidelity = objectShare(sv);
        done = true;
        retex::log().debug("colorize view estimated: {} px from the photo", known_object);
      } else {
        sv.known.release();
      }
    }
    if (!done) {
      sv.image = synthesizeWhole(sv, seed, sv.trusted, nullptr);
      sv.trusted.setTo(0, sv.maps.face < 0);
      sv.guide_fidelity = objectShare(sv);
    }
    sv.image.setTo(cv::Scalar::all(0), sv.maps.face < 0);
  }
  // Back view: guided texture optimization from the photo (it sees what the photo does not).
  {
    SynthesizedView& sv = views[1];
    sv.image = synthesizeWhole(sv, seed + 1, sv.trusted, nullptr);
    sv.trusted.setTo(0, sv.maps.face < 0);
    sv.image.setTo(cv::Scalar::all(0), sv.maps.face < 0);
    sv.guide_fidelity = objectShare(sv);
    retex::log().debug("colorize view back: fidelity {:.3f}", sv.guide_fidelity);
  }
  // Extra views: known pixels from the done views, the rest completed.
  for (int v = 2; v < count; ++v) {
    SynthesizedView& sv = views[size_t(v)];
    const int S = sv.camera.width;
    sv.image = cv::Mat(sv.camera.height, S, CV_32FC3, cv::Scalar(0, 0, 0));
    sv.known = cv::Mat(sv.camera.height, S, CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < sv.camera.height; ++y)
      for (int x = 0; x < S; ++x) {
        if (sv.maps.face.at<int>(y, x) < 0) {
          sv.known.at<uchar>(y, x) = 255;  // background: known (its own guide label keeps it out of the object)
          continue;
        }
        const cv::Vec3d P = sv.camera.unproject(x + 0.5, y + 0.5, sv.maps.depth.at<float>(y, x));
        const cv::Vec3f n = sv.maps.normal.at<cv::Vec3f>(y, x);
        double best = o.known_cos;
        for (int u = 0; u < v; ++u) {
          const SynthesizedView& dv = views[size_t(u)];
          const cv::Vec3d q = dv.camera.project(P);
          if (!(q[2] > 0) || q[0] < 0 || q[1] < 0 || q[0] >= dv.camera.width || q[1] >= dv.camera.height) continue;
          const int qx = int(q[0]), qy = int(q[1]);
          if (std::abs(dv.maps.depth.at<float>(qy, qx) - q[2]) > 0.01 * radius) continue;
          if (!dv.trusted.at<uchar>(qy, qx)) continue;
          cv::Vec3d ray = P - dv.camera.center();
          ray /= cv::norm(ray);
          const double c = std::abs(ray.dot(cv::Vec3d(n[0], n[1], n[2])));
          if (c < best) continue;
          best = c;
          sv.image.at<cv::Vec3f>(y, x) = bilinear(dv.image, q[0], q[1]);
          sv.known.at<uchar>(y, x) = 255;
        }
      }
    complete(sv, seed + std::uint64_t(v));
  }
  return views;
}

}  // namespace retex::colorize
