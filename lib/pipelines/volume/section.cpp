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
  // A slice at slant theta stretches the top face by 1 / sin(theta): its features are coarser
  // than the reference's, and a fourth level carries them (the ground truth's ring bands:
  // bench/README.md, BDS 2.28 -> 2.09, lower on 3 of 3 seeds).
  o.levels = 4;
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

std::shared_ptr<const RegionPlan> SectionCache::get(const std::string& key, const std::function<RegionPlan()>& build) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = plans_.find(key);
  if (it != plans_.end()) {
    ++hits_;
    return it->second;
  }
  ++misses_;
  auto plan = std::make_shared<const RegionPlan>(build());
  if (plans_.size() >= kMaxEntries) plans_.clear();
  plans_.emplace(key, plan);
  return plan;
}

void SectionCache::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  plans_.clear();
}

std::size_t SectionCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return plans_.size();
}

int SectionCache::hits() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return hits_;
}

int SectionCache::misses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return misses_;
}

namespace {

const PixelSynthOptions& typeSynth(const SectionOptions& o, io::VolumeTexture t) {
  switch (t) {
    case io::VolumeTexture::Layered: return o.layered_synth;
    case io::VolumeTexture::Oriented: return o.oriented_synth;
    case io::VolumeTexture::Isotropic: break;
  }
  return o.synth;
}

std::string synthKey(const PixelSynthOptions& s) {
  return fmt::format("{} {} {} {} {} {} {} {} {} {} {:.9g} {} {:.9g} {:.9g} {} {}", s.levels, s.neighborhood,
                     s.coarse_neighborhood, int(s.shape), s.passes, s.coarse_passes, s.sub_grid, s.k, s.pca_dims,
                     s.random_candidates, s.jitter, s.min_separation, s.init_block, s.kappa, s.control_bins,
                     s.rotate_by_control ? 1 : 0);
}

}  // namespace

std::string regionPlanKey(const VolumeModelData& model, int region, const SectionOptions& o, const Rng& rng) {
  const io::VolumeRegion& spec = model.spec.regions[std::size_t(region)];
  io::VolumeModel one;
  one.regions.push_back(spec);
  std::string key = fmt::format("{}\n{}\n{}\n{}\n", model.file.string(), region, io::formatVolumeModel(one),
                                synthKey(typeSynth(o, spec.type)));
  const cv::Rect& r = model.regions[std::size_t(region)].rect;
  key += fmt::format("rect {} {} {} {}\n", r.x, r.y, r.width, r.height);
  if (spec.type == io::VolumeTexture::Layered)
    key += fmt::format("tp {} {:.9g} {:.9g} bounds {} spacing {:.9g}\n", o.thin_plate.max_points,
                       o.thin_plate.regularization, o.thin_plate.merge_distance, o.bound_samples, o.stroke_spacing);
  if (spec.type == io::VolumeTexture::Oriented) {
    Rng atlas = rng.fork(1);
    key += fmt::format("tp {} {:.9g} {:.9g} top {} slice {} slants {} gap {} {} stream {}\n", o.thin_plate.max_points,
                       o.thin_plate.regularization, o.thin_plate.merge_distance, o.top_side, o.slice_side,
                       o.slant_steps, o.atlas_gap, synthKey(o.synth), atlas.next());
  }
  return key;
}

RegionPlan buildRegionPlan(cl::Context& ctx, const VolumeModelData& model, int region, const SectionOptions& o,
                           const Rng& rng) {
  o.check();
  RETEX_CHECK_ARG(region >= 0 && region < int(model.regions.size()), "region", "no region {}", region);
  const LoadedRegion& g = model.regions[std::size_t(region)];
  const io::VolumeRegion& spec = model.spec.regions[std::size_t(region)];
  RegionPlan p;
  p.region = region;
  p.type = spec.type;
  p.options = o;
  p.synth = typeSynth(o, spec.type);
  PixelSynthInputs in;
  switch (spec.type) {
    case io::VolumeTexture::Isotropic:
      p.exemplar_plan = std::make_shared<const detail::PixelPlan>(detail::buildPixelExemplarPlan(g.image(g.rect), p.synth, in));
      break;
    case io::VolumeTexture::Layered: {
      auto ex = std::make_shared<const LayeredExemplar>(layeredExemplar(g, spec, o));
      p.field = std::make_shared<const solve::ThinPlate>(layeredField(model, region, o));
      in.exemplar_control = ex->control;
      in.exemplar_mask = ex->mask;
      p.exemplar_plan = std::make_shared<const detail::PixelPlan>(detail::buildPixelExemplarPlan(ex->image, p.synth, in));
      p.layered = std::move(ex);
      break;
    }
    case io::VolumeTexture::Oriented: {
      p.flow = std::make_shared<const FlowField>(orientedFlow(model, region, o));
      Rng atlas_rng = rng.fork(1);
      auto atlas = std::make_shared<const OrientedAtlas>(orientedAtlas(ctx, g, o, atlas_rng));
      in.exemplar_control = atlas->control;
      in.exemplar_mask = atlas->mask;
      in.orientation = cv::Mat(1, 1, CV_32FC2, cv::Scalar(1, 0));  // an orientation field will be given
      p.exemplar_plan = std::make_shared<const detail::PixelPlan>(detail::buildPixelExemplarPlan(atlas->image, p.synth, in));
      p.atlas = std::move(atlas);
      break;
    }
  }
  return p;
}

RegionRun startRegion(cl::Context& ctx, const RegionPlan& plan, const VolumeCut& cut,
                      const cv::Rect& box, const cv::Mat& mask, Rng& rng) {
  RETEX_CHECK_ARG(mask.type() == CV_8UC1 && mask.size() == box.size(), "mask", "the mask must be CV_8UC1 of the box's size");
  RegionRun r;
  r.box = box;
  r.mask = mask;
  PixelSynthInputs in;
  in.target_mask = mask;
  switch (plan.type) {
    case io::VolumeTexture::Isotropic: break;
    case io::VolumeTexture::Layered:
      r.control = layeredTargetControl(*plan.field, cut, box, mask);
      in.exemplar_control = plan.layered->control;
      in.target_control = r.control;
      break;
    case io::VolumeTexture::Oriented: {
      const std::uint32_t salt = rng.nextU32();
      cv::Mat control, orient;
      orientedTarget(*plan.flow, cut, box, mask, plan.options.slant_steps, salt, control, orient, r.slant);
      in.exemplar_control = plan.atlas->control;
      in.target_control = control;
      in.orientation = orient;
      break;
    }
  }
  r.run = std::make_unique<PixelSynthRun>(ctx, detail::attachPixelTarget(*plan.exemplar_plan, box.size(), plan.synth, in),
                                          plan.synth, rng);
  return r;
}

cv::Mat finishRegion(RegionRun& run, const PixelLevelCallback& on_level) {
  while (run.run->nextLevel() >= 0) {
    const PixelLevel lv = run.run->step();
    if (on_level) on_level(lv);
  }
  return run.run->result().image;
}

SectionResult synthesizeSection(cl::Context& ctx, const VolumeModelData& model, const VolumeCut& cut,
                                const SectionOptions& options, Rng& rng, const SectionProgress& progress,
                                const SectionFrameCallback& on_frame, SectionCache* cache) {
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
  // The regions on the cut, each with its own stream; started (plan, target) when first stepped.
  struct Pending {
    int region;
    cv::Rect box;
    cv::Mat mask;
    Rng rng;
    int next_level;  // the level it runs next (-1: done)
    RegionRun run;
    bool stepped = false;  // has run a level
  };
  std::vector<Pending> regions;
  for (int i = 0; i < int(model.regions.size()); ++i) {
    const cv::Mat region_mask = cut.labels == i;  // 255 inside
    if (cv::countNonZero(region_mask) == 0) continue;
    const cv::Rect box = cv::boundingRect(region_mask);
    const io::VolumeRegion& spec = model.spec.regions[std::size_t(i)];
    regions.push_back({i, box, region_mask(box).clone(), base.fork(std::uint64_t(i)),
                       typeSynth(options, spec.type).levels - 1, {}, false});
  }
  auto withRegion = [&](const Pending& p, const auto& fn) {
    try {
      fn();
    } catch (const InvalidInput& e) {
      const io::VolumeRegion& spec = model.spec.regions[std::size_t(p.region)];
      if (e.subject() == model.file.string()) throw;
      throw InvalidInput(fmt::format("region '{}': {} ({})", spec.name, e.message(), e.subject()), model.file.string());
    }
  };
  auto paint = [](cv::Mat& dst, const Pending& p, const cv::Mat& rgb) {
    for (int y = 0; y < p.box.height; ++y)
      for (int x = 0; x < p.box.width; ++x)
        if (p.mask.at<unsigned char>(y, x)) {
          const cv::Vec3f c = rgb.at<cv::Vec3f>(y, x);
          dst.at<cv::Vec4f>(p.box.y + y, p.box.x + x) = {c[0], c[1], c[2], 1.0f};
        }
  };
  // Coarsest first across the regions: always step the region whose next level is the
  // coarsest (ties: file order).
  for (;;) {
    Pending* p = nullptr;
    for (Pending& q : regions)
      if (q.next_level >= 0 && (!p || q.next_level > p->next_level)) p = &q;
    if (!p) break;
    PixelLevel lv;
    withRegion(*p, [&] {
      if (!p->run.run) {
        const auto build = [&] { return buildRegionPlan(ctx, model, p->region, options, p->rng); };
        const std::shared_ptr<const RegionPlan> plan =
            cache ? cache->get(regionPlanKey(model, p->region, options, p->rng), build)
                  : std::make_shared<const RegionPlan>(build());
        p->run = startRegion(ctx, *plan, cut, p->box, p->mask, p->rng);
      }
      lv = p->run.run->step();
    });
    p->next_level = p->run.run->nextLevel();
    p->stepped = true;
    if (lv.level > 0) {
      if (on_frame) {
        cv::Mat up;
        cv::resize(lv.image, up, p->box.size(), 0, 0, cv::INTER_NEAREST);
        paint(frame, *p, up);
      }
    } else {
      const cv::Mat rgb = p->run.run->result().image;
      paint(out.image, *p, rgb);
      if (on_frame) paint(frame, *p, rgb);
      const cv::Mat& control = p->run.control;
      if (!control.empty())
        for (int y = 0; y < p->box.height; ++y)
          for (int x = 0; x < p->box.width; ++x)
            if (p->mask.at<unsigned char>(y, x)) out.target_control.at<float>(p->box.y + y, p->box.x + x) = control.at<float>(y, x);
      out.regions_drawn.push_back(p->region);
      p->run.run.reset();  // its device buffers
      if (progress) progress(p->region, out.image);
    }
    if (on_frame) {
      SectionFrame f;
      f.region = p->region;
      f.level = lv.level;
      f.covered = std::all_of(regions.begin(), regions.end(), [](const Pending& q) { return q.stepped; });
      f.image = &frame;
      on_frame(f);
    }
  }
  std::sort(out.regions_drawn.begin(), out.regions_drawn.end());
  if (on_frame) {
    SectionFrame f;
    f.final = true;
    f.image = &out.image;
    on_frame(f);
  }
  return out;
}

}  // namespace retex::volume
