// Layered regions (Owada et al. 2004 §4.2): the exemplar carved between two bound strokes
// with a 2D thin-plate control map, the 3D thin-plate field from the bound surfaces / strokes
// sampled on the cut, synthesis with control maps and rotated 5x3 neighbourhoods.
//
// Pass order: the paper visits the cut's pixels in order of depth (control value), so each
// pixel sees already synthesized shallower neighbours. pixelSynth's parallel passes keep
// their order (interleaved sub-grids over the whole region, coarse to fine): every pixel
// sees all its neighbours' current values, and the control bins, not the order, keep the
// layers in place. What it changes: no sweep of causality from one bound to the other (a
// pixel may be matched against deeper neighbours that are not final yet), which the
// correction passes and the coarse-to-fine levels make up for; in exchange every pass is one
// parallel launch. The sequential twin ref::pixelSynthSequential is the paper's ordering.
#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "pipelines/volume/section.h"

namespace retex::volume {

namespace {

// A polyline resampled every `spacing` (its end points kept).
std::vector<cv::Point2f> resample(const std::vector<cv::Point2f>& s, float spacing) {
  std::vector<cv::Point2f> out{s.front()};
  for (std::size_t i = 1; i < s.size(); ++i) {
    const cv::Point2f a = s[i - 1], b = s[i];
    const float len = float(cv::norm(b - a));
    const int n = std::max(1, int(std::ceil(len / spacing)));
    for (int k = 1; k <= n; ++k) out.push_back(a + (b - a) * (float(k) / float(n)));
  }
  return out;
}

void addBound(const VolumeModelData& model, const io::VolumeBound& b, double value, int samples,
              std::vector<double>& pts, std::vector<double>& vals) {
  std::vector<cv::Vec3d> p;
  if (!b.surface.empty()) {
    // Area-uniform deterministic samples of the surface (stratified over the cumulative
    // triangle area, Halton (2, 3) barycentrics): its vertices alone can miss whole faces.
    const io::Mesh& mesh = model.regions[std::size_t(model.findRegion(b.surface))].mesh;
    const io::TriMesh& tri = mesh.tri;
    const int part = b.part.empty() ? -1 : mesh.findPart(b.part);
    RETEX_CHECK_INPUT(b.part.empty() || part >= 0, model.file.string(), "the bound surface '{}' has no part '{}'",
                      b.surface, b.part);
    std::vector<std::array<cv::Vec3d, 3>> tris;
    std::vector<double> cum;
    double total = 0;
    for (auto f : tri.faces()) {
      if (part >= 0 && mesh.partOf(f) != part) continue;
      std::array<cv::Vec3d, 3> t;
      int k = 0;
      for (auto v : tri.fv_range(f)) {
        const auto& q = tri.point(v);
        t[std::size_t(k++)] = {q[0], q[1], q[2]};
      }
      total += 0.5 * cv::norm((t[1] - t[0]).cross(t[2] - t[0]));
      tris.push_back(t);
      cum.push_back(total);
    }
    auto halton = [](int i, int base) {
      double f = 1, r = 0;
      for (; i > 0; i /= base) {
        f /= base;
        r += f * (i % base);
      }
      return r;
    };
    for (int k = 0; k < samples && total > 0; ++k) {
      const double at = (k + 0.5) / samples * total;
      const std::size_t t = std::min(tris.size() - 1, std::size_t(std::lower_bound(cum.begin(), cum.end(), at) - cum.begin()));
      double u = halton(k + 1, 2), w = halton(k + 1, 3);
      if (u + w > 1) {
        u = 1 - u;
        w = 1 - w;
      }
      p.push_back(tris[t][0] + u * (tris[t][1] - tris[t][0]) + w * (tris[t][2] - tris[t][0]));
    }
  } else {
    // Model coordinates -> unit box; the polyline densified to ~samples points.
    std::vector<cv::Vec3d> u;
    for (const cv::Vec3f& q : b.points) u.push_back(model.to_unit.apply({q[0], q[1], q[2]}));
    double total = 0;
    for (std::size_t i = 1; i < u.size(); ++i) total += cv::norm(u[i] - u[i - 1]);
    const double step = total > 0 ? total / samples : 1.0;
    p.push_back(u.front());
    for (std::size_t i = 1; i < u.size(); ++i) {
      const int n = std::max(1, int(std::ceil(cv::norm(u[i] - u[i - 1]) / step)));
      for (int k = 1; k <= n; ++k) p.push_back(u[i - 1] + (u[i] - u[i - 1]) * (double(k) / n));
    }
  }
  const std::size_t stride = std::max<std::size_t>(1, p.size() / std::size_t(samples));
  for (std::size_t i = 0; i < p.size(); i += stride) {
    for (int d = 0; d < 3; ++d) pts.push_back(p[i][d]);
    vals.push_back(value);
  }
}

}  // namespace

LayeredExemplar layeredExemplar(const LoadedRegion& region, const io::VolumeRegion& spec, const SectionOptions& o) {
  RETEX_CHECK_INPUT(spec.stroke0.size() >= 2 && spec.stroke1.size() >= 2, "strokes",
                    "a layered region needs two bound strokes of >= 2 points");
  LayeredExemplar e;
  e.image = region.image(region.rect).clone();
  const cv::Point2f origin(float(region.rect.x), float(region.rect.y));
  // The carved polygon: stroke 0, then stroke 1 reversed (the end points joined by straight lines).
  std::vector<cv::Point> poly;
  for (const auto& p : spec.stroke0) poly.push_back(cv::Point(int(std::lround(p.x - origin.x)), int(std::lround(p.y - origin.y))));
  for (auto it = spec.stroke1.rbegin(); it != spec.stroke1.rend(); ++it)
    poly.push_back(cv::Point(int(std::lround(it->x - origin.x)), int(std::lround(it->y - origin.y))));
  e.mask = cv::Mat(e.image.size(), CV_8UC1, cv::Scalar(0));
  cv::fillPoly(e.mask, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255));
  RETEX_CHECK_INPUT(cv::countNonZero(e.mask) >= 64, "strokes",
                    "the region between the bound strokes inside the reference rectangle is too small ({} pixels)",
                    cv::countNonZero(e.mask));
  // 2D thin-plate control: 0 on stroke 0, 1 on stroke 1 (rectangle pixel coordinates).
  std::vector<double> pts, vals;
  for (int s = 0; s < 2; ++s)
    for (const cv::Point2f& p : resample(s == 0 ? spec.stroke0 : spec.stroke1, o.stroke_spacing)) {
      pts.push_back(p.x - origin.x);
      pts.push_back(p.y - origin.y);
      vals.push_back(double(s));
    }
  const solve::ThinPlate tp = solve::fitThinPlate(pts, vals, 2, o.thin_plate);
  e.control.create(e.image.size(), CV_32FC1);
  for (int y = 0; y < e.image.rows; ++y)
    for (int x = 0; x < e.image.cols; ++x)
      e.control.at<float>(y, x) = float(std::clamp(tp.eval({double(x), double(y)}), 0.0, 1.0));
  return e;
}

solve::ThinPlate layeredField(const VolumeModelData& model, int region, const SectionOptions& o) {
  const io::VolumeRegion& spec = model.spec.regions[std::size_t(region)];
  std::vector<double> pts, vals;
  addBound(model, spec.bound0, 0.0, o.bound_samples, pts, vals);
  addBound(model, spec.bound1, 1.0, o.bound_samples, pts, vals);
  return solve::fitThinPlate(pts, vals, 3, o.thin_plate);
}

cv::Mat layeredTargetControl(const solve::ThinPlate& field, const VolumeCut& cut, const cv::Rect& box,
                             const cv::Mat& mask) {
  cv::Mat target(box.size(), CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < box.height; ++y)
    for (int x = 0; x < box.width; ++x) {
      if (!mask.at<unsigned char>(y, x)) continue;
      const cv::Vec3d p = cut.cut.point(box.x + x + 0.5, box.y + y + 0.5);
      target.at<float>(y, x) = float(std::clamp(field.eval({p[0], p[1], p[2]}), 0.0, 1.0));
    }
  // Outside the mask (not synthesized, not read) the control map only shapes the frames at the
  // region's edge: extend it by its nearest inside value so the gradients there stay the field's.
  cv::Mat inv = mask == 0, dist, lab;
  cv::distanceTransform(inv, dist, lab, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  std::vector<float> by_label(std::size_t(box.area()) + 1, 0.0f);
  for (int y = 0; y < box.height; ++y)
    for (int x = 0; x < box.width; ++x)
      if (mask.at<unsigned char>(y, x)) by_label[std::size_t(lab.at<int>(y, x))] = target.at<float>(y, x);
  for (int y = 0; y < box.height; ++y)
    for (int x = 0; x < box.width; ++x)
      if (!mask.at<unsigned char>(y, x)) target.at<float>(y, x) = by_label[std::size_t(lab.at<int>(y, x))];
  return target;
}

cv::Mat synthesizeLayered(cl::Context& ctx, const VolumeModelData& model, int region, const VolumeCut& cut,
                          const cv::Rect& box, const cv::Mat& mask, const SectionOptions& o, Rng& rng,
                          cv::Mat* control_out, const PixelLevelCallback& on_level) {
  RETEX_CHECK_ARG(model.spec.regions[std::size_t(region)].type == io::VolumeTexture::Layered, "region",
                  "region {} is not layered", region);
  const RegionPlan plan = buildRegionPlan(ctx, model, region, o, rng);
  RegionRun run = startRegion(ctx, plan, cut, box, mask, rng);
  const cv::Mat rgb = finishRegion(run, on_level);
  if (control_out) *control_out = run.control;
  return rgb;
}

}  // namespace retex::volume
