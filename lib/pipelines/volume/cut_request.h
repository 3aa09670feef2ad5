#pragma once
// One cut request, as `retex volume cut` (one process) and `retex volume serve` (the browser
// interface) both run it: the same stroke, view, pixel size, pyramid levels and seed give the
// same cross-section, whichever of the two made it.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/cut.h"
#include "pipelines/volume/section.h"

namespace retex::volume {

struct CutRequest {
  std::vector<cv::Vec2d> stroke;  // screen points in [0, 1]^2 of the view (geom/cut.h), >= 2
  geom::CutView view;             // yaw, pitch (degrees)
  geom::CutOptions cut;           // pixel size of the cross-section
  int levels = 3;                 // pixel-synthesis pyramid levels of isotropic and layered regions, 1..8
  std::uint64_t seed = 0;         // random seed of the synthesis (Rng(seed), one stream per region)
  void check() const;             // throws InvalidArgument naming the field
  SectionOptions sectionOptions() const;  // the section options these levels give
};

// The cut of `request` (cutVolume): InvalidInput("stroke" / "view" / "pixel_size") for a bad stroke or view.
VolumeCut cutRequest(const VolumeModelData& model, const CutRequest& request);

// Its cross-section (synthesizeSection with a fresh Rng(request.seed)); `cache` (optional: the
// server's) keeps the regions' plans across cuts and does not change the image.
SectionResult synthesizeRequest(cl::Context& ctx, const VolumeModelData& model, const VolumeCut& cut,
                                const CutRequest& request, const SectionProgress& progress = {},
                                const SectionFrameCallback& on_frame = {}, SectionCache* cache = nullptr);

}  // namespace retex::volume
