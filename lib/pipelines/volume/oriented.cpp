// Oriented regions (Owada et al. 2004 §4.3): a 3D flow field by thin-plate interpolation of each
// component from the arrows; the reference volume swept along the flow from a top face
// synthesized from the reference image (the cross-section perpendicular to the flow); slanted
// slices per slant step, their central squares packed into one exemplar atlas; synthesis where
// each pixel draws from the slice of its own slant (control bins select the atlas cell) and is
// oriented by the flow projected onto the cut.
//
// The slices: the volume V(x, y, z) = top(x, y) is constant along the flow axis z. The plane at
// slant theta to the axis, spanned by u = x and w = cos(theta) z + sin(theta) y, meets V in
// slice(s, t) = V(s u + t w) = top(s, t sin(theta)): the top face stretched by 1 / sin(theta)
// along t. So a slice is sampled from the top face directly instead of building the 64^3 volume
// (the same values, no resampling of a voxel grid).
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/hash.h"
#include "pipelines/volume/section.h"

namespace retex::volume {

namespace {

constexpr double kPi = 3.14159265358979323846;

cv::Vec3f bilinearWrap(const cv::Mat& m, double x, double y) {
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  const float fx = float(x - x0), fy = float(y - y0);
  auto at = [&](int xx, int yy) {
    xx = ((xx % m.cols) + m.cols) % m.cols;
    yy = ((yy % m.rows) + m.rows) % m.rows;
    return m.at<cv::Vec3f>(yy, xx);
  };
  return (at(x0, y0) * (1 - fx) + at(x0 + 1, y0) * fx) * (1 - fy) + (at(x0, y0 + 1) * (1 - fx) + at(x0 + 1, y0 + 1) * fx) * fy;
}

}  // namespace

OrientedAtlas orientedAtlas(cl::Context& ctx, const LoadedRegion& region, const SectionOptions& o, Rng& rng) {
  OrientedAtlas a;
  PixelSynthOptions top = o.synth;
  const PixelSynthResult t = pixelSynth(ctx, region.image(region.rect), {o.top_side, o.top_side}, top, rng);
  a.top = t.image;
  const int n = o.slant_steps, cols = int(std::ceil(std::sqrt(double(n)))), rows = (n + cols - 1) / cols;
  const int s = o.slice_side, g = o.atlas_gap, cell = s + g;
  a.image = cv::Mat(rows * cell + g, cols * cell + g, CV_32FC3, cv::Scalar(0, 0, 0));
  a.mask = cv::Mat(a.image.size(), CV_8UC1, cv::Scalar(0));
  a.control = cv::Mat(a.image.size(), CV_32FC1, cv::Scalar(0));
  const double c = std::floor(o.top_side / 2.0), half = std::floor(s / 2.0);  // integer: slice n = a crop
  for (int k = 1; k <= n; ++k) {
    const double theta = k * (kPi / 2) / n, sn = std::sin(theta);
    const int cx = ((k - 1) % cols) * cell + g, cy = ((k - 1) / cols) * cell + g;
    // The cell with half the gap around the slice filled by the slice's own continuation, so the
    // exemplar pyramid blurs each slice with itself; the gap's middle line separates the cells.
    for (int y = -g / 2; y < s + (g + 1) / 2; ++y)
      for (int x = -g / 2; x < s + (g + 1) / 2; ++x) {
        const int ax = cx + x, ay = cy + y;
        if (ax < 0 || ay < 0 || ax >= a.image.cols || ay >= a.image.rows) continue;
        a.image.at<cv::Vec3f>(ay, ax) = bilinearWrap(a.top, c + (x - half), c + (y - half) * sn);
        a.control.at<float>(ay, ax) = float((k - 0.5) / n);
        if (x >= 0 && y >= 0 && x < s && y < s) a.mask.at<unsigned char>(ay, ax) = 255;
      }
  }
  return a;
}

cv::Vec3d FlowField::at(const cv::Vec3d& p, std::uint32_t salt) const {
  const double q[3] = {p[0], p[1], p[2]};
  cv::Vec3d f(x.eval(q), y.eval(q), z.eval(q));
  const double len = cv::norm(f);
  if (len > 1e-6) return f / len;
  // A singular point: a random orientation.
  const double u = double(hash32x4(salt, 1, 2, 3) >> 8) / 16777216.0, v = double(hash32x4(salt, 4, 5, 6) >> 8) / 16777216.0;
  const double zc = 2 * u - 1, r = std::sqrt(std::max(0.0, 1 - zc * zc)), ph = 2 * kPi * v;
  return {r * std::cos(ph), r * std::sin(ph), zc};
}

FlowField orientedFlow(const VolumeModelData& model, int region, const SectionOptions& o) {
  const io::VolumeRegion& spec = model.spec.regions[std::size_t(region)];
  RETEX_CHECK_INPUT(!spec.arrows.empty(), "arrows", "an oriented region needs at least one flow arrow");
  std::vector<double> pts, vx, vy, vz;
  for (const io::VolumeArrow& a : spec.arrows) {
    const cv::Vec3d p = model.to_unit.apply({a.at[0], a.at[1], a.at[2]});
    cv::Vec3d d(a.dir[0], a.dir[1], a.dir[2]);
    d /= cv::norm(d);
    pts.insert(pts.end(), {p[0], p[1], p[2]});
    vx.push_back(d[0]);
    vy.push_back(d[1]);
    vz.push_back(d[2]);
  }
  // Fewer than 4 arrows, or arrows on one plane, cannot fix the affine part of a 3D fit: each
  // component is then constant (the mean), which is what a plane of arrows can say.
  auto fit = [&](const std::vector<double>& v) {
    try {
      return solve::fitThinPlate(pts, v, 3, o.thin_plate);
    } catch (const Error&) {
      double m = 0;
      for (double x : v) m += x;
      m /= double(v.size());
      return solve::fitThinPlate({0, 0, 0}, {m}, 3, o.thin_plate);
    }
  };
  return {fit(vx), fit(vy), fit(vz)};
}

void orientedTarget(const FlowField& flow, const VolumeCut& cut, const cv::Rect& box, const cv::Mat& mask,
                    int n, std::uint32_t salt, cv::Mat& control, cv::Mat& orient, cv::Mat& slant) {
  const cv::Vec3d fv = cut.cut.view.forward(), right = cut.cut.view.right(), down = cut.cut.view.down();
  control = cv::Mat(box.size(), CV_32FC1, cv::Scalar(0.5f));
  orient = cv::Mat(box.size(), CV_32FC2, cv::Scalar(1, 0));
  slant = cv::Mat(box.size(), CV_32SC1, cv::Scalar(0));
  for (int y = 0; y < box.height; ++y) {
    cv::Vec2d t2;
    (void)cut.cut.strokeAt((box.y + y + 0.5) * cut.cut.pixel_size, &t2);
    const cv::Vec3d T = t2[0] * right + t2[1] * down;  // image +y in 3D (along the stroke)
    cv::Vec3d nrm = T.cross(fv);
    nrm /= cv::norm(nrm);
    for (int x = 0; x < box.width; ++x) {
      if (!mask.at<unsigned char>(y, x)) continue;
      const cv::Vec3d p = cut.cut.point(box.x + x + 0.5, box.y + y + 0.5);
      const cv::Vec3d f = flow.at(p, salt ^ std::uint32_t((box.y + y) * 65536 + box.x + x));
      const double theta = std::asin(std::min(1.0, std::abs(f.dot(nrm))));
      const int k = std::clamp(int(std::lround(theta / (kPi / 2) * n)), 1, n);
      slant.at<int>(y, x) = k;
      control.at<float>(y, x) = float((k - 0.5) / n);
      // The exemplar's stretch axis (atlas y) follows the flow projected on the cut: image
      // components (x = along the sweep, y = along the stroke); exemplar x goes to its normal.
      double px = f.dot(fv), py = f.dot(T);
      const double len = std::hypot(px, py);
      if (len < 1e-9) {
        px = 0;
        py = 1;
      } else {
        px /= len;
        py /= len;
      }
      orient.at<cv::Vec2f>(y, x) = {float(py), float(-px)};
    }
  }
}

cv::Mat synthesizeOriented(cl::Context& ctx, const VolumeModelData& model, int region, const VolumeCut& cut,
                           const cv::Rect& box, const cv::Mat& mask, const SectionOptions& o, Rng& rng,
                           cv::Mat* slant_out, const PixelLevelCallback& on_level) {
  RETEX_CHECK_ARG(model.spec.regions[std::size_t(region)].type == io::VolumeTexture::Oriented, "region",
                  "region {} is not oriented", region);
  const RegionPlan plan = buildRegionPlan(ctx, model, region, o, rng);
  RegionRun run = startRegion(ctx, plan, cut, box, mask, rng);
  const cv::Mat rgb = finishRegion(run, on_level);
  if (slant_out) *slant_out = run.slant;
  return rgb;
}

}  // namespace retex::volume
