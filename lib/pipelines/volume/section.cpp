// The cut of a model and its cross-section: region labels, then every region's synthesis.
#include "pipelines/volume/section.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::volume {

PixelSynthOptions SectionOptions::layeredDefaults() {
  PixelSynthOptions o;
  o.shape = PixelNeighborhood::Rect5x3;
  return o;
}

PixelSynthOptions SectionOptions::orientedDefaults() {
  PixelSynthOptions o;
  o.rotate_by_control = false;  // the control map is the slant bin, not a layer field
  o.control_bins = 16;
  return o;
}

void SectionOptions::check() const {
  oriented_synth.check();
  RETEX_CHECK_ARG(top_side >= 32 && top_side <= 256, "top_side", "top_side must be in [32, 256], got {}", top_side);
  RETEX_CHECK_ARG(slice_side >= 16 && slice_side <= 128 && slice_side <= top_side, "slice_side",
                  "slice_side must be in [16, min(128, top_side)], got {}", slice_side);
  RETEX_CHECK_ARG(slant_steps >= 2 && slant_steps <= 64, "slant_steps", "slant_steps must be in [2, 64], got {}",
                  slant_steps);
  RETEX_CHECK_ARG(oriented_synth.control_bins == slant_steps, "oriented_synth",
                  "oriented_synth.control_bins must equal slant_steps ({}), got {}", slant_steps,
                  oriented_synth.control_bins);
  RETEX_CHECK_ARG(atlas_gap >= 0 && atlas_gap <= 32, "atlas_gap", "atlas_gap must be in [0, 32], got {}", atlas_gap);
  synth.check();
  layered_synth.check();
  thin_plate.check();
  RETEX_CHECK_ARG(bound_samples >= 8 && bound_samples <= 5000, "bound_samples",
                  "bound_samples must be in [8, 5000], got {}", bound_samples);
  RETEX_CHECK_ARG(std::isfinite(stroke_spacing) && stroke_spacing >= 0.5f && stroke_spacing <= 64.0f, "stroke_spacing",
                  "stroke_spacing must be in [0.5, 64], got {}", stroke_spacing);
}

VolumeCut cutVolume(const VolumeModelData& model, const std::vector<cv::Vec2d>& stroke, const geom::CutView& view,
                    const geom::CutOptions& options) {
  VolumeCut c;
  c.cut = geom::makeSweptCut(stroke, view, options);
  std::vector<const geom::MeshInside*> meshes;
  std::vector<int> depth;
  for (const LoadedRegion& r : model.regions) {
    meshes.push_back(r.inside.get());
    depth.push_back(r.depth);
  }
  c.labels = geom::cutLabels(c.cut, meshes, depth);
  return c;
}

cv::Mat synthesizeIsotropic(cl::Context& ctx, const LoadedRegion& region, const cv::Mat& mask,
                            const PixelSynthOptions& options, Rng& rng, const PixelLevelCallback& on_level) {
  PixelSynthInputs in;
  in.target_mask = mask;
  const PixelSynthResult r = pixelSynth(ctx, region.image(region.rect), mask.size(), options, rng, in, on_level);
  return r.image;
}

cv::Mat sectionPreview(const VolumeModelData& model, const VolumeCut& cut) {
  cv::Mat frame(cut.labels.size(), CV_32FC4, cv::Scalar(0, 0, 0, 0));
  std::vector<cv::Vec4f> flat;
  for (const LoadedRegion& g : model.regions) {
    const cv::Scalar m = cv::mean(g.image(g.rect));
    flat.push_back({float(m[0]), float(m[1]), float(m[2]), 1.0f});
  }
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      const int l = cut.labels.at<int>(y, x);
      if (l >= 0) frame.at<cv::Vec4f>(y, x) = flat[std::size_t(l)];
    }
  return frame;
}

SectionResult synthesizeSection(cl::Context& ctx, const VolumeModelData& model, const VolumeCut& cut,
                                const SectionOptions& options, Rng& rng, const SectionProgress& progress,
                                const SectionFrameCallback& on_frame) {
  options.check();
  RETEX_CHECK_ARG(cut.labels.size() == cut.cut.size && cut.labels.type() == CV_32SC1, "labels",
                  "the labels must be CV_32SC1 of the cut's size");
  const Rng base(rng.next());
  SectionResult out;
  out.image = cv::Mat(cut.labels.size(), CV_32FC4, cv::Scalar(0, 0, 0, 0));
  out.target_control = cv::Mat(cut.labels.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  // Progressive frames: the label preview (each region flat in its reference rectangle's mean
  // colour), then every level of every region painted over it.
  cv::Mat frame;
  if (on_frame) {
    frame = sectionPreview(model, cut);
    SectionFrame f;
    f.image = &frame;
    on_frame(f);
  }
  for (int i = 0; i < int(model.regions.size()); ++i) {
    const cv::Mat region_mask = cut.labels == i;  // 255 inside
    if (cv::countNonZero(region_mask) == 0) continue;
    const cv::Rect box = cv::boundingRect(region_mask);
    const cv::Mat mask = region_mask(box).clone();
    Rng r = base.fork(std::uint64_t(i));
    const io::VolumeRegion& spec = model.spec.regions[std::size_t(i)];
    cv::Mat rgb, control;
    PixelLevelCallback on_level;
    if (on_frame)
      on_level = [&](const PixelLevel& lv) {
        if (lv.level == 0) return;  // the finest level is painted below, with the final colours
        cv::Mat up;
        cv::resize(lv.image, up, box.size(), 0, 0, cv::INTER_NEAREST);
        for (int y = 0; y < box.height; ++y)
          for (int x = 0; x < box.width; ++x)
            if (mask.at<unsigned char>(y, x)) {
              const cv::Vec3f c = up.at<cv::Vec3f>(y, x);
              frame.at<cv::Vec4f>(box.y + y, box.x + x) = {c[0], c[1], c[2], 1.0f};
            }
        SectionFrame f;
        f.region = i;
        f.level = lv.level;
        f.image = &frame;
        on_frame(f);
      };
    try {
      switch (spec.type) {
        case io::VolumeTexture::Isotropic:
          rgb = synthesizeIsotropic(ctx, model.regions[std::size_t(i)], mask, options.synth, r, on_level);
          break;
        case io::VolumeTexture::Layered:
          rgb = synthesizeLayered(ctx, model, i, cut, box, mask, options, r, &control, on_level);
          break;
        case io::VolumeTexture::Oriented:
          rgb = synthesizeOriented(ctx, model, i, cut, box, mask, options, r, nullptr, on_level);
          break;
      }
    } catch (const InvalidInput& e) {
      if (e.subject() == model.file.string()) throw;
      throw InvalidInput(fmt::format("region '{}': {} ({})", spec.name, e.message(), e.subject()), model.file.string());
    }
    for (int y = 0; y < box.height; ++y)
      for (int x = 0; x < box.width; ++x) {
        if (!mask.at<unsigned char>(y, x)) continue;
        const cv::Vec3f c = rgb.at<cv::Vec3f>(y, x);
        out.image.at<cv::Vec4f>(box.y + y, box.x + x) = {c[0], c[1], c[2], 1.0f};
        if (on_frame) frame.at<cv::Vec4f>(box.y + y, box.x + x) = {c[0], c[1], c[2], 1.0f};
        if (!control.empty()) out.target_control.at<float>(box.y + y, box.x + x) = control.at<float>(y, x);
      }
    out.regions_drawn.push_back(i);
    if (progress) progress(i, out.image);
    if (on_frame) {
      SectionFrame f;
      f.region = i;
      f.level = 0;
      f.image = &frame;
      on_frame(f);
    }
  }
  if (on_frame) {
    SectionFrame f;
    f.final = true;
    f.image = &out.image;
    on_frame(f);
  }
  return out;
}

}  // namespace retex::volume
