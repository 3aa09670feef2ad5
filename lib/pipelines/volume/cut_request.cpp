#include "pipelines/volume/cut_request.h"

#include "core/error.h"
#include "core/rng.h"

namespace retex::volume {

void CutRequest::check() const {
  RETEX_CHECK_ARG(stroke.size() >= 2, "stroke", "the stroke needs at least 2 points, got {}", stroke.size());
  cut.check();
  RETEX_CHECK_ARG(levels >= 1 && levels <= 8, "levels", "levels must be in [1, 8], got {}", levels);
}

SectionOptions CutRequest::sectionOptions() const {
  SectionOptions so;
  so.synth.levels = levels;
  so.layered_synth.levels = levels;
  return so;
}

VolumeCut cutRequest(const VolumeModelData& model, const CutRequest& request) {
  return cutVolume(model, request.stroke, request.view, request.cut);
}

SectionResult synthesizeRequest(cl::Context& ctx, const VolumeModelData& model, const VolumeCut& cut,
                                const CutRequest& request, const SectionProgress& progress,
                                const SectionFrameCallback& on_frame, SectionCache* cache) {
  Rng rng(request.seed);
  return synthesizeSection(ctx, model, cut, request.sectionOptions(), rng, progress, on_frame, cache);
}

}  // namespace retex::volume
