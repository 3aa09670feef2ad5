#pragma once
// The cross-section of a cut (Owada et al. 2004 §4): the cut surface and its per-pixel
// region labels (`cutVolume`), then each region's texture synthesized on its pixels
// (`synthesizeSection`): isotropic regions by pixelSynth from the reference rectangle
// (isotropic.cpp), layered regions with a 2D thin-plate control map on the carved exemplar
// and a 3D thin-plate field sampled on the cut (layered.cpp).
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "core/rng.h"
#include "geom/cut.h"
#include "pipelines/volume/model.h"
#include "solve/thin_plate.h"
#include "synth/pixel.h"

namespace retex::volume {

// A cut of a model: the swept surface and the region of every pixel.
struct VolumeCut {
  geom::SweptCut cut;  // parameterization (image x = depth from the nearest box corner, y = along the stroke)
  cv::Mat labels;      // CV_32SC1 region index per pixel, -1 outside the model
};

// `stroke`: screen points in [0, 1]^2 of the view (geom/cut.h).
VolumeCut cutVolume(const VolumeModelData& model, const std::vector<cv::Vec2d>& stroke, const geom::CutView& view,
                    const geom::CutOptions& options);

struct SectionOptions {
  PixelSynthOptions synth;                 // pixel synthesis of isotropic regions
  PixelSynthOptions layered_synth = layeredDefaults();  // of layered regions (control maps, 5x3 rotated neighbourhoods)
  solve::ThinPlateOptions thin_plate;      // the 2D and 3D thin-plate fits
  int bound_samples = 300;                 // points per 3D bound (a surface's vertices subsampled), 8..5000
  float stroke_spacing = 2.0f;             // layered bound strokes resampled every this many image pixels, 0.5..64
  PixelSynthOptions oriented_synth = orientedDefaults();  // of oriented regions (slant bins, flow-oriented frames, 4 levels)
  int top_side = 64;                       // oriented: side of the reference volume's top face, 32..256
  int slice_side = 45;                     // oriented: central square of each slanted slice, 16..128
  int slant_steps = 16;                    // oriented: slants k (pi/2) / slant_steps, k = 1..slant_steps (pi/32), 2..64
  int atlas_gap = 12;                      // oriented: pixels between the slices in the exemplar atlas, 0..32
  void check() const;                      // throws InvalidArgument naming the field
  static PixelSynthOptions layeredDefaults();
  static PixelSynthOptions orientedDefaults();
};

// Called after each region is synthesized (region index, its pixels' colours so far).
using SectionProgress = std::function<void(int region, const cv::Mat& image)>;

// A progressive frame of the cross-section (what `retex volume serve` streams): after every
// pyramid level of every region, the whole image so far. The levels are scheduled coarsest
// first across the regions: every region's coarsest level (in file order), then every
// region's next level, ..., then every region's finest level — so the whole cut is coarse
// early; the final image does not depend on this order (each region has its own stream).
struct SectionFrame {
  int region = -1;   // the region whose level just finished (-1: the label preview, before any synthesis)
  int level = -1;    // its pyramid level (0 = finest; -1: the label preview)
  bool final = false;  // true once: the finished image (equal to SectionResult::image)
  bool covered = false;  // every region on the cut is painted at some level (none is flat any more)
  const cv::Mat* image = nullptr;  // CV_32FC4 RGBA of the cut's size: every region at its latest finished level
                                   // (nearest-upsampled; the finest in its final colours), regions not started
                                   // yet flat in their reference rectangle's mean colour; alpha 1 on the model
};
using SectionFrameCallback = std::function<void(const SectionFrame&)>;

// The label preview (the first SectionFrame): CV_32FC4, every labelled pixel its region's
// reference-rectangle mean colour, alpha 1; alpha 0 outside the model.
cv::Mat sectionPreview(const VolumeModelData& model, const VolumeCut& cut);

struct SectionResult {
  cv::Mat image;                     // CV_32FC4 RGBA, alpha 1 on the model, 0 outside
  std::vector<int> regions_drawn;    // indices of the regions present on the cut
  cv::Mat target_control;            // CV_32FC1: the layered regions' sampled 3D field (NaN elsewhere)
};

struct LayeredExemplar;
struct OrientedAtlas;
struct FlowField;

// The cut-independent part of a region's synthesis: the pixelSynth plan's exemplar half
// (exemplar pyramid, PCA, k-coherence sets, control bins) and the type's own fits — layered:
// the carved exemplar with its 2D control map and the 3D field; oriented: the flow field and
// the slice atlas (the top face synthesized from the region's random stream).
struct RegionPlan {
  int region = -1;                                  // the region's index in the model
  io::VolumeTexture type = io::VolumeTexture::Isotropic;  // its texture type
  SectionOptions options;                           // the section options it was built with
  PixelSynthOptions synth;                          // the pixel-synthesis options of its type (one of options')
  std::shared_ptr<const detail::PixelPlan> exemplar_plan;  // detail::buildPixelExemplarPlan of the type's exemplar
  std::shared_ptr<const LayeredExemplar> layered;   // layered only
  std::shared_ptr<const solve::ThinPlate> field;    // layered only
  std::shared_ptr<const FlowField> flow;            // oriented only
  std::shared_ptr<const OrientedAtlas> atlas;       // oriented only
};

// Builds region `region`'s plan; `rng` is the region's stream (synthesizeSection's fork of
// the seed): oriented regions take their atlas stream from it (rng.fork(1), rng unchanged).
RegionPlan buildRegionPlan(cl::Context& ctx, const VolumeModelData& model, int region, const SectionOptions& options,
                           const Rng& rng);

// What a region's plan depends on: the model file, the region (index, its file syntax: type,
// image, reference rectangle, strokes, bounds, arrows), the section options of its type and,
// for oriented regions, its atlas stream.
std::string regionPlanKey(const VolumeModelData& model, int region, const SectionOptions& options, const Rng& rng);

// Region plans kept across cuts (`retex volume serve` holds one per loaded model and clears it
// when the model changes; a one-off cut needs none). Thread-safe; at most kMaxEntries plans
// (all dropped when full).
class SectionCache {
 public:
  static constexpr std::size_t kMaxEntries = 64;
  // The plan for `key`: the kept one, or build() kept.
  std::shared_ptr<const RegionPlan> get(const std::string& key, const std::function<RegionPlan()>& build);
  void clear();
  std::size_t size() const;
  int hits() const;    // get() calls answered from the cache
  int misses() const;  // get() calls that built

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const RegionPlan>> plans_;
  int hits_ = 0, misses_ = 0;
};

// Synthesizes every region's pixels of `cut`. Draws one 64-bit seed from rng; regions get
// independent streams (the same seed gives the same image, with or without a cache, whatever
// the level order). `on_frame` (optional) receives the progressive frames; an exception it
// throws (a cancelled request) stops the synthesis and propagates. `cache` (optional) keeps
// the regions' plans across calls.
SectionResult synthesizeSection(cl::Context& ctx, const VolumeModelData& model, const VolumeCut& cut,
                                const SectionOptions& options, Rng& rng, const SectionProgress& progress = {},
                                const SectionFrameCallback& on_frame = {}, SectionCache* cache = nullptr);

// A region's synthesis on one cut, ready to run level by level: the plan's target half
// attached (the box's size, target mask, the type's target control / orientation), the
// run's seed drawn from `rng` (the region's stream, after the type's own draws).
struct RegionRun {
  cv::Rect box;             // the region's bounding box on the cut
  cv::Mat mask;             // CV_8UC1 over box: the region's pixels
  cv::Mat control;          // layered: the sampled 3D field over the box (else empty)
  cv::Mat slant;            // oriented: the slant bin per box pixel (else empty)
  std::unique_ptr<PixelSynthRun> run;  // the region's synthesis, stepped level by level
};
RegionRun startRegion(cl::Context& ctx, const RegionPlan& plan, const VolumeCut& cut,
                      const cv::Rect& box, const cv::Mat& mask, Rng& rng);
// Runs the remaining levels (on_level after each); the region's CV_32FC3 colours over its box.
cv::Mat finishRegion(RegionRun& run, const PixelLevelCallback& on_level = {});

// --- the per-type stages (isotropic.cpp, layered.cpp) ---

// Isotropic: pixelSynth from the region's reference rectangle into the pixels of `mask`
// (CV_8UC1 over `box` of the cut). Returns CV_32FC3 of box size (0 outside the mask).
cv::Mat synthesizeIsotropic(cl::Context& ctx, const LoadedRegion& region, const cv::Mat& mask,
                            const PixelSynthOptions& options, Rng& rng, const PixelLevelCallback& on_level = {});

// Layered exemplar: the reference rectangle, its mask carved between the two bound strokes
// (end points joined by straight lines), and the 2D thin-plate control map (0 on stroke 0,
// 1 on stroke 1, clamped to [0, 1]).
struct LayeredExemplar {
  cv::Mat image;    // CV_32FC3, the reference rectangle
  cv::Mat mask;     // CV_8UC1, the carved region
  cv::Mat control;  // CV_32FC1 in [0, 1]
};
LayeredExemplar layeredExemplar(const LoadedRegion& region, const io::VolumeRegion& spec, const SectionOptions& options);

// The 3D thin-plate field of a layered region in unit-box coordinates: 0 on bound 0, 1 on bound 1.
solve::ThinPlate layeredField(const VolumeModelData& model, int region, const SectionOptions& options);

// Layered: the field sampled at the cut's pixels of `mask` (over `box`) as the target control
// map, pixelSynth with control maps. Returns CV_32FC3 of box size; `control_out` (optional) the
// sampled field over the box.
cv::Mat synthesizeLayered(cl::Context& ctx, const VolumeModelData& model, int region, const VolumeCut& cut,
                          const cv::Rect& box, const cv::Mat& mask, const SectionOptions& options, Rng& rng,
                          cv::Mat* control_out = nullptr, const PixelLevelCallback& on_level = {});

// Oriented (§4.3): the reference volume's top face (pixelSynth from the reference rectangle, an
// image of the cross-section perpendicular to the flow), its slanted slices — a slice at slant
// theta of a volume constant along the flow is the top face stretched by 1 / sin(theta) across
// (docs/volume.md) — one per slant step, their central squares packed into one exemplar atlas
// with gaps (control value = slant bin, exemplar mask = the squares).
struct OrientedAtlas {
  cv::Mat top;      // CV_32FC3 top_side^2
  cv::Mat image;    // CV_32FC3 atlas
  cv::Mat mask;     // CV_8UC1 the slices' squares
  cv::Mat control;  // CV_32FC1 (k - 0.5) / slant_steps on slice k's cell
};
OrientedAtlas orientedAtlas(cl::Context& ctx, const LoadedRegion& region, const SectionOptions& options, Rng& rng);

// The 3D flow field: one thin-plate fit per component through the arrows (unit directions).
struct FlowField {
  solve::ThinPlate x, y, z;
  // Unit flow at p; a random unit direction (hash of `salt`) where the field vanishes.
  cv::Vec3d at(const cv::Vec3d& p, std::uint32_t salt) const;
};
FlowField orientedFlow(const VolumeModelData& model, int region, const SectionOptions& options);

// Layered: the field sampled at the cut's pixels of `mask` (over `box`), clamped to [0, 1], and
// extended outside the mask by its nearest inside value (the target control map).
cv::Mat layeredTargetControl(const solve::ThinPlate& field, const VolumeCut& cut, const cv::Rect& box,
                             const cv::Mat& mask);

// Oriented: the target control map (slant bin value), orientation field (the stretch axis along
// the projected flow) and slant bin (1..slant_steps, 0 outside the mask) over `box`; `salt`
// seeds the random directions at the flow's singular points.
void orientedTarget(const FlowField& flow, const VolumeCut& cut, const cv::Rect& box, const cv::Mat& mask,
                    int slant_steps, std::uint32_t salt, cv::Mat& control, cv::Mat& orientation, cv::Mat& slant);

// Oriented: per pixel the slant of the flow to the cut surface selects its slice (control bin),
// the flow projected on the cut orients its neighbourhood. `slant_out` (optional): the slant bin
// per box pixel (1..slant_steps, 0 outside the mask).
cv::Mat synthesizeOriented(cl::Context& ctx, const VolumeModelData& model, int region, const VolumeCut& cut,
                           const cv::Rect& box, const cv::Mat& mask, const SectionOptions& options, Rng& rng,
                           cv::Mat* slant_out = nullptr, const PixelLevelCallback& on_level = {});

}  // namespace retex::volume
